"""The fill contract (``base``; its records, ``results``), the gap kinds and the classical and causal fills.

``METHODS`` holds the fills of this package by name; the registry of every fill, the default
one and the networks among them, is :mod:`mocapfill.methods` (``get_method``), a layer above
this package, :mod:`mocapfill.nn` and :mod:`mocapfill.ensemble`.
"""

from __future__ import annotations

from .averaging import ModelAveragingFill
from .base import FillMethod
from .causal import CausalFill
from .interpolation import LinearFill
from .kalman import KalmanFill
from .pattern import PatternFill
from .pca import PCAFill
from .results import HELD, FillResult, LeftGap
from .rigid import RigidFill
from .similar import SimilarFill
from .spline import SplineFill
from .tits import TitsFill
from .woltring import WoltringFill

#: The classical and causal fills, by name (``fill --method NAME``).
METHODS: dict[str, type[FillMethod]] = {
    cls.name: cls for cls in (LinearFill, SplineFill, WoltringFill, PCAFill, KalmanFill, RigidFill, PatternFill, SimilarFill, ModelAveragingFill, TitsFill, CausalFill)
}

__all__ = ["HELD", "METHODS", "FillMethod", "FillResult", "LeftGap"]
