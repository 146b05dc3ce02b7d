"""Fill methods, by name. ``get_method(name, **params)`` builds one."""

from __future__ import annotations

from .base import FillMethod, FillResult, LeftGap
from .interpolation import LinearFill
from .kalman import KalmanFill
from .pattern import PatternFill
from .pca import PCAFill
from .rigid import RigidFill
from .spline import SplineFill

METHODS: dict[str, type[FillMethod]] = {
    cls.name: cls for cls in (LinearFill, SplineFill, PCAFill, KalmanFill, RigidFill, PatternFill)
}


def get_method(name: str, **params) -> FillMethod:
    try:
        cls = METHODS[name]
    except KeyError:
        raise ValueError(f"unknown fill method {name!r}; choose from {', '.join(METHODS)}") from None
    return cls(**params)


__all__ = ["FillMethod", "FillResult", "LeftGap", "METHODS", "get_method"]
