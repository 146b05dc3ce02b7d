"""Every fill method, by name: ``get_method(name, **params)`` builds one.

The registry sits above the packages whose fills it names: the classical and causal fills
(:mod:`mocapfill.fill`), the networks (:mod:`mocapfill.nn`) and the default fill that blends
them all (:mod:`mocapfill.ensemble`), so that none of those has to import it back.
"""

from __future__ import annotations

from .ensemble.auto import AutoFill
from .fill import HELD, METHODS, FillMethod

#: The paper's networks, filled with a trained model file (``fill --method lstm --model MODEL``).
NETWORKS = ("lstm", "window")
#: The offline gap network (``nn.bidir_fill``): shipped, or another one with ``--model``.
GAP_NETWORK = "bidir"
#: Every name a fill's result can give as the method of a filled sample (``FillResult.method``
#: and ``source_names``): the default fill and the online default, each method, the networks
#: (the default fill's members among them) and the samples ``edges="hold"`` held. A file that
#: names each sample's method (the σ file) is read against it, so that it names only these.
METHOD_NAMES: frozenset[str] = frozenset({"auto", "online", *METHODS, *NETWORKS, GAP_NETWORK, HELD})


def get_method(name: str, **params) -> FillMethod:
    """The fill method called ``name`` (``"auto"``, the default fill, or one of ``METHODS``),
    built with ``params``.

    Examples
    --------
    >>> from mocapfill.methods import get_method
    >>> get_method("spline", max_gap=0.5).max_gap
    0.5
    >>> get_method("auto", network=None).name
    'auto'
    """
    if name == "auto":
        return AutoFill(**params)
    try:
        cls = METHODS[name]
    except KeyError:
        raise ValueError(f"unknown fill method {name!r}; choose from auto, {', '.join(METHODS)}") from None
    return cls(**params)


__all__ = ["GAP_NETWORK", "METHOD_NAMES", "METHODS", "NETWORKS", "get_method"]
