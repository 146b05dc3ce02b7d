"""Where the files that ship in the package lie: the fitted models, the sample take, the
marker layouts. One place, so that every loader finds its file the same way (through
``importlib.resources``, which also serves an installed wheel) and says the same thing when
an installation lacks one.

Examples
--------
>>> from mocapfill.shipped import BLEND, shipped
>>> shipped(BLEND).name
'blend.json'
>>> shipped("models/no-such-model.pt") is None
True
"""

from __future__ import annotations

from importlib.resources import files
from pathlib import Path

#: The default fill's blend (``ensemble.blend_model.BlendModel``), its card in ``blend.md``.
BLEND = "models/blend.json"
#: The online default's weights (``ensemble.online_model.OnlineBlendModel``).
ONLINE_BLEND = "models/online-blend.json"
#: The σ calibration (``ensemble.uncertainty.UncertaintyModel``).
UNCERTAINTY = "models/uncertainty.json"
#: The paper's LSTM (``nn.network_fill.NetworkFill``), trained on the CMU 41-marker set.
LSTM = "models/lstm-cmu41.pt"
#: The offline gap network (``nn.bidir_fill.BidirFill``).
BIDIR = "models/bidir-cmu41.pt"
#: Frames 120-599 of CMU 85_02 (jump turn), 41 markers at 120 Hz (``samples.sample_path``).
SAMPLE = "sample_jumpturn.c3d"


def layout(name: str) -> str:
    """The shipped marker layout ``name`` (``synth.layout``), as :func:`shipped` takes it.

    Examples
    --------
    >>> layout("cmu41-asf")
    'layouts/cmu41-asf.json'
    """
    return f"layouts/{name}.json"


def shipped(name: str) -> Path | None:
    """The shipped file ``name`` (a path under the package's ``data`` folder: :data:`BLEND`,
    :data:`LSTM`, ...), or None where this installation has none.

    Examples
    --------
    >>> shipped(BLEND).name
    'blend.json'
    >>> shipped("models/none.pt") is None
    True
    """
    path = files("mocapfill") / "data" / name
    return Path(str(path)) if path.is_file() else None


def shipped_file(name: str) -> Path:
    """:func:`shipped`, for a file every installation has: its path, or ValueError saying
    which one is missing (a broken installation).

    Examples
    --------
    >>> shipped_file(UNCERTAINTY).name
    'uncertainty.json'
    """
    path = shipped(name)
    if path is None:
        raise ValueError(f"this mocapfill lacks its shipped data/{name}: reinstall it")
    return path
