"""Every fill method, by name: the one registry the command line, batches, evaluation and the
benchmark read. ``get_method(name, **params)`` builds one; ``REGISTRY[name]`` says what it is.

The registry sits above the packages whose fills it names: the classical and causal fills
(:mod:`mocapfill.fills`), the networks (:mod:`mocapfill.nn`) and the default fills that blend
them (:mod:`mocapfill.ensemble`), so that none of those has to import it back.

Examples
--------
>>> sorted(n for n, spec in REGISTRY.items() if spec.kind == "network")
['lstm', 'window']
>>> REGISTRY["bidir"].kind, REGISTRY["online"].option
('gap network', '--online')
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

from .ensemble.auto import AutoFill
from .ensemble.online import OnlineBlendFill
from .fills import HELD, METHODS, FillMethod
from .nn.bidir_fill import BidirFill
from .nn.network_fill import NetworkFill

#: The kinds of method, in the order the command line lists them.
KINDS = ("default", "classical", "network", "gap network", "online default")


@dataclass(frozen=True)
class MethodSpec:
    """What a method name stands for: its one-line ``summary``, the ``kind`` of method, the
    ``make`` that builds it from its parameters, whether it needs a trained model file
    (``needs_model``) and the command-line option that asks for it (``fill --method NAME`` for
    all but the online default, which is ``fill --online``).

    Examples
    --------
    >>> spec = REGISTRY["lstm"]
    >>> spec.kind, spec.needs_model, spec.option
    ('network', True, '--method')
    """

    name: str
    kind: str
    summary: str
    make: Callable[..., FillMethod]
    needs_model: bool = False
    option: str = "--method"


def _bidir(**params) -> FillMethod:
    return BidirFill(**{"model": "shipped", **params})


REGISTRY: dict[str, MethodSpec] = {
    "auto": MethodSpec("auto", "default", AutoFill.summary, AutoFill),
    **{name: MethodSpec(name, "classical", cls.summary, cls) for name, cls in METHODS.items()},
    **{name: MethodSpec(name, "network", NetworkFill.summary, NetworkFill, needs_model=True)
       for name in ("lstm", "window")},
    "bidir": MethodSpec("bidir", "gap network", BidirFill.summary, _bidir),
    "online": MethodSpec("online", "online default", OnlineBlendFill.summary, OnlineBlendFill, option="--online"),
}

#: The paper's networks, filled with a trained model file (``fill --method lstm --model MODEL``).
NETWORKS = tuple(n for n, s in REGISTRY.items() if s.kind == "network")
#: The offline gap network (``nn.bidir_fill``): shipped, or another one with ``--model``.
GAP_NETWORK = next(n for n, s in REGISTRY.items() if s.kind == "gap network")
#: The names ``fill --method`` takes (the online default is ``--online``).
FILL_METHODS = tuple(n for n, s in REGISTRY.items() if s.option == "--method")
#: Every name a fill's result can give as the method of a filled sample (``FillResult.method``
#: and ``source_names``): every registered method and the samples ``edges="hold"`` held. A
#: file that names each sample's method (the σ file) is read against it, so that it names only
#: these.
METHOD_NAMES: frozenset[str] = frozenset({*REGISTRY, HELD})


def get_method(name: str, **params) -> FillMethod:
    """The fill method called ``name`` (see :data:`REGISTRY`), built with ``params``; a network
    needs ``model`` (a model file or a loaded model).

    Examples
    --------
    >>> from mocapfill.methods import get_method
    >>> get_method("spline", max_gap=0.5).max_gap
    0.5
    >>> get_method("auto", network=None).name
    'auto'
    >>> get_method("lstm")
    Traceback (most recent call last):
    ...
    ValueError: lstm needs a trained model file (model=...; mocapfill train makes one)
    >>> get_method("nope")
    Traceback (most recent call last):
    ...
    ValueError: unknown fill method 'nope'; choose from auto, linear, ...
    """
    try:
        spec = REGISTRY[name]
    except KeyError:
        raise ValueError(f"unknown fill method {name!r}; choose from {', '.join(REGISTRY)}") from None
    if spec.needs_model and "model" not in params:
        raise ValueError(f"{name} needs a trained model file (model=...; mocapfill train makes one)")
    return spec.make(**params)


def describe(names: tuple[str, ...] = FILL_METHODS) -> str:
    """The methods' names and summaries, a line each, as ``fill --help`` lists them.

    Examples
    --------
    >>> print(describe(("auto", "linear")))
      auto     the default: each gap filled by every method that can, ... (default)
      linear   ...
    """
    return "\n".join(f"  {n:<8} {REGISTRY[n].summary}" + (" (default)" if n == "auto" else "") for n in names)


__all__ = ["FILL_METHODS", "GAP_NETWORK", "KINDS", "METHOD_NAMES", "METHODS", "NETWORKS", "REGISTRY", "MethodSpec",
           "describe", "get_method"]
