"""The fill methods' parameters: the constraints each class declares its constructor's
parameters keep (:class:`Interval`, :class:`OneOf`, :class:`InstanceOf`, :class:`Satisfies`,
combined with ``|``), the check that enforces them (:func:`check_params`), and the two
parameters every fill has (``max_gap``: :func:`check_max_gap`; ``edges``: :data:`EDGES`).

Apart from the fill contract (:mod:`mocapfill.fills.base`): a declaration language every method
and the check suite (``fills.checks``) read, with no knowledge of takes or gaps.

Examples
--------
>>> rule = Interval(float, 0, 1, closed="right") | None
>>> str(rule), rule.accepts(0.5), rule.accepts(None), rule.accepts(0)
('a number in (0, 1] or None', True, True, False)
"""

from __future__ import annotations

import importlib
import math
import numbers
from typing import Any, Callable, Mapping

import numpy as np

#: What a fill does with a gap at the take's first or last frame (one observed side only).
EDGES = ("leave", "hold", "fill")


class Constraint:
    """A rule a constructor parameter's value keeps (in the spirit of scikit-learn's
    ``_parameter_constraints``): ``accepts(value)``, what it says of itself (``str``: the words
    after "must be"), and values it refuses, for the check suite (``fills.checks``). Combine
    with ``|``: ``Interval(float, 0, 1, closed="right") | None``.

    Examples
    --------
    >>> rule = Interval(float, 0, 1, closed="right") | None
    >>> rule.accepts(0.5), rule.accepts(None), rule.accepts(0.0)
    (True, True, False)
    >>> str(rule)
    'a number in (0, 1] or None'
    """

    def accepts(self, value: Any) -> bool:
        raise NotImplementedError

    def invalid_examples(self) -> tuple:
        return ()

    def __or__(self, other) -> "Constraint":
        return AnyOf(self, as_constraint(other))

    def __ror__(self, other) -> "Constraint":
        return AnyOf(as_constraint(other), self)


def as_constraint(rule) -> Constraint:
    """``rule`` as a Constraint: None is the value None.

    Examples
    --------
    >>> as_constraint(None).accepts(None), as_constraint(BOOL) is BOOL
    (True, True)
    """
    if rule is None:
        return OneOf(None)
    if not isinstance(rule, Constraint):
        raise TypeError(f"not a parameter constraint: {rule!r}")
    return rule


class Interval(Constraint):
    """A number (``kind`` int: an integer; float: any real number) between ``low`` and ``high``
    (None: unbounded), ``closed`` at "both", "left", "right" or "neither" end. A bool is not a
    number here, nor is NaN; infinity only where a closed end is infinite.

    Examples
    --------
    >>> steps = Interval(int, 1, None)
    >>> steps.accepts(5), steps.accepts(0), steps.accepts(True), steps.accepts(2.0)
    (True, False, False, False)
    >>> str(steps), steps.invalid_examples()
    ('an integer in [1, inf)', ('x', True, 0, 1.5))
    """

    def __init__(self, kind: type, low: float | None = None, high: float | None = None, closed: str = "both") -> None:
        if kind not in (int, float) or closed not in ("both", "left", "right", "neither"):
            raise TypeError("Interval(int or float, low, high, closed='both'|'left'|'right'|'neither')")
        self.kind, self.low, self.high, self.closed = kind, low, high, closed

    def accepts(self, value) -> bool:
        if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Integral if self.kind is int else numbers.Real):
            return False
        if self.low is not None and not (value >= self.low if self.closed in ("both", "left") else value > self.low):
            return False
        if self.high is not None and not (value <= self.high if self.closed in ("both", "right") else value < self.high):
            return False
        return math.isfinite(value) or value in (self.low, self.high)

    def __str__(self) -> str:
        left = "[" if self.closed in ("both", "left") and self.low is not None else "("
        right = "]" if self.closed in ("both", "right") and self.high is not None else ")"
        low = "-inf" if self.low is None else f"{self.low:g}"
        high = "inf" if self.high is None else f"{self.high:g}"
        return f"{'an integer' if self.kind is int else 'a number'} in {left}{low}, {high}{right}"

    def invalid_examples(self) -> tuple:
        out: list = ["x", True]
        step = 1 if self.kind is int else 0.5
        if self.low is not None and math.isfinite(self.low):
            out.append(self.low - step if self.closed in ("both", "left") else self.low)
        if self.high is not None and math.isfinite(self.high):
            out.append(self.high + step if self.closed in ("both", "right") else self.high)
        if self.kind is int:
            out.append(float(self.low if self.low is not None and math.isfinite(self.low) else 0) + 0.5)
        else:
            out.append(float("nan"))
        return tuple(v for v in out if not self.accepts(v))


class OneOf(Constraint):
    """One of ``options`` (compared by identity for None and bools, by equality otherwise).

    Examples
    --------
    >>> edges = OneOf(*EDGES)
    >>> edges.accepts("hold"), edges.accepts("wrap")
    (True, False)
    """

    def __init__(self, *options) -> None:
        self.options = options

    def accepts(self, value) -> bool:
        for option in self.options:
            if option is None or isinstance(option, bool):
                if value is option:
                    return True
            elif type(value) is type(option) and value == option:
                return True
        return False

    def __str__(self) -> str:
        words = [repr(o) for o in self.options]
        return words[0] if len(words) == 1 else "one of " + ", ".join(words)

    def invalid_examples(self) -> tuple:
        return tuple(v for v in ("not-an-option", -1, 3.5) if not self.accepts(v))


class InstanceOf(Constraint):
    """An instance of one of ``types``: classes, or "module:Name" strings imported only when a
    value is not one of the others (a network's model class imports torch). ``what`` says it
    in words (default: the types' names).

    Examples
    --------
    >>> path = InstanceOf(str, what="a file name")
    >>> path.accepts("take.c3d"), path.accepts(3), str(path)
    (True, False, 'a file name')
    """

    def __init__(self, *types, what: str | None = None) -> None:
        self.types = types
        self.what = what

    def _resolved(self, lazy: bool) -> tuple[type, ...]:
        out = []
        for t in self.types:
            if isinstance(t, str):
                if lazy:
                    module, name = t.split(":")
                    out.append(getattr(importlib.import_module(module), name))
            else:
                out.append(t)
        return tuple(out)

    def accepts(self, value) -> bool:
        if isinstance(value, self._resolved(False)):
            return not (isinstance(value, (bool, np.bool_)) and bool not in self.types and int in self.types)
        return any(isinstance(t, str) for t in self.types) and isinstance(value, self._resolved(True))

    def __str__(self) -> str:
        if self.what:
            return self.what
        names = [t.split(":")[1] if isinstance(t, str) else t.__name__ for t in self.types]
        return "a " + " or ".join(names)

    def invalid_examples(self) -> tuple:
        return tuple(v for v in (object(), 3.5, "x") if not self.accepts(v))


class Satisfies(Constraint):
    """A value for which ``test(value)`` holds (an exception counts as not), ``what`` in words;
    ``invalid``: values it refuses, for the check suite.

    Examples
    --------
    >>> odd = Satisfies(lambda v: v % 2 == 1, "an odd number", invalid=(2,))
    >>> odd.accepts(3), odd.accepts("x"), odd.invalid_examples()
    (True, False, (2,))
    """

    def __init__(self, test: Callable[[Any], bool], what: str, invalid: tuple = ()) -> None:
        self.test, self.what, self.invalid = test, what, invalid

    def accepts(self, value) -> bool:
        try:
            return bool(self.test(value))
        except Exception:
            return False

    def __str__(self) -> str:
        return self.what

    def invalid_examples(self) -> tuple:
        return self.invalid


class AnyOf(Constraint):
    """A value any of ``constraints`` accepts.

    Examples
    --------
    >>> rule = AnyOf(Interval(int, 0, 10), OneOf("all"))
    >>> rule.accepts(3), rule.accepts("all"), rule.accepts(11)
    (True, True, False)
    """

    def __init__(self, *constraints: Constraint) -> None:
        self.constraints = tuple(c for k in constraints for c in (k.constraints if isinstance(k, AnyOf) else (k,)))

    def accepts(self, value) -> bool:
        return any(c.accepts(value) for c in self.constraints)

    def __str__(self) -> str:
        return " or ".join(str(c) for c in self.constraints)

    def invalid_examples(self) -> tuple:
        return tuple(v for c in self.constraints for v in c.invalid_examples() if not self.accepts(v))


#: A bool (numpy's too).
BOOL = InstanceOf(bool, np.bool_, what="a bool")


def check_params(cls: type, params: Mapping[str, Any]) -> None:
    """ValueError unless every one of ``params`` keeps ``cls.parameter_constraints``, and
    together ``cls._check_together``: "PCAFill: min_cum_sv must be a number in (0, 1], got -3".

    Examples
    --------
    >>> class Smoother:
    ...     parameter_constraints = {"window": Interval(int, 3, None)}
    >>> check_params(Smoother, {"window": 5})
    >>> check_params(Smoother, {"window": 1})
    Traceback (most recent call last):
    ...
    ValueError: Smoother: window must be an integer in [3, inf), got 1
    """
    constraints = getattr(cls, "parameter_constraints", {})
    for name, value in params.items():
        rule = constraints.get(name)
        if rule is not None and not rule.accepts(value):
            raise ValueError(f"{cls.__name__}: {name} must be {rule}, got {value!r}")
    together = getattr(cls, "_check_together", None)
    if together is not None:
        problem = together(params)
        if problem:
            raise ValueError(f"{cls.__name__}: {problem}")


def check_max_gap(max_gap: float | None) -> float | None:
    """``max_gap`` as a limit in seconds (None: no limit); ValueError for anything else.

    Examples
    --------
    >>> check_max_gap(0.5), check_max_gap(None), check_max_gap(float("inf"))
    (0.5, None, None)
    >>> check_max_gap(-1)
    Traceback (most recent call last):
    ...
    ValueError: max_gap must be a positive number of seconds or None, not -1
    """
    if max_gap is None:
        return None
    try:
        value = float(max_gap)
    except (TypeError, ValueError):
        raise ValueError(f"max_gap must be a number of seconds or None, not {max_gap!r}") from None
    if math.isinf(value) and value > 0:
        return None
    if not (math.isfinite(value) and value > 0):
        raise ValueError(f"max_gap must be a positive number of seconds or None, not {max_gap!r}")
    return value


def check_edges(edges: str) -> str:
    """``edges`` if it is one of :data:`EDGES`; ValueError naming them otherwise.

    Examples
    --------
    >>> check_edges("hold")
    'hold'
    >>> check_edges("wrap")
    Traceback (most recent call last):
    ...
    ValueError: edges must be one of leave, hold, fill, not 'wrap'
    """
    if edges not in EDGES:
        raise ValueError(f"edges must be one of {', '.join(EDGES)}, not {edges!r}")
    return edges
