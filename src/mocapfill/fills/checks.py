"""The contract every fill method keeps, as checks anyone can run over a method (in the spirit
of scikit-learn's ``check_estimator``): the tests run them over every method of the package
(``tests/test_fill_contract.py``), and a method written elsewhere can be held to them too.

Each check is a function ``check(make, take)``: ``make(**params)`` builds the method (the
parameters a check passes override the factory's own), ``take`` is a take with gaps (small: a
check fills it a few times). A check returns nothing and raises AssertionError saying what
broke. :func:`check_fill_method` runs them all.

Examples
--------
>>> import numpy as np
>>> from mocapfill import read_motion, sample_path
>>> from mocapfill.methods import get_method
>>> from mocapfill.fills.checks import check_fill_method
>>> take = read_motion(sample_path()).frames(0, 200)
>>> pos = take.positions.copy()
>>> pos[80:95, 3] = np.nan
>>> check_fill_method(lambda **p: get_method("linear", **p), take.with_positions(pos))[:3]
['params_declared', 'invalid_params_refused', 'fit_keeps_params']
"""

from __future__ import annotations

import pickle
from typing import Callable, Sequence

import numpy as np

from ..gaps import gap_arrays
from ..motion import Motion
from .base import FillMethod
from .results import FillResult

Factory = Callable[..., FillMethod]


def _same(a, b) -> bool:
    """Whether two parameter values or attributes hold the same (pickled alike)."""
    if a is b:
        return True
    try:
        return pickle.dumps(a) == pickle.dumps(b)
    except Exception:  # not picklable: equality, where it says
        try:
            return bool(a == b)
        except Exception:
            return False


def _state(method: FillMethod) -> dict[str, bytes]:
    """Every attribute of ``method`` but the caches it declares, pickled."""
    return {k: pickle.dumps(v) for k, v in vars(method).items() if k not in type(method).cached}


def _changed(before: dict[str, bytes], after: dict[str, bytes]) -> list[str]:
    return sorted(k for k in before.keys() | after.keys() if before.get(k) != after.get(k))


def _fill(make: Factory, take: Motion, **params) -> FillResult:
    return make(**params).fit_transform(take)


def check_params_declared(make: Factory, take: Motion) -> None:
    """Every constructor parameter is declared in ``parameter_constraints``, held under its own
    name (``get_params``) with a value its constraint accepts; ``type(m)(**m.get_params())`` is the
    same method; ``with_params`` gives a new method and leaves this one as it was.

    Examples
    --------
    >>> from mocapfill import read_motion, sample_path
    >>> from mocapfill.fills import LinearFill
    >>> take = read_motion(sample_path()).frames(0, 60)
    >>> check_params_declared(LinearFill, take)  # holds: nothing to say
    >>> class Undeclared(LinearFill):
    ...     def __init__(self, max_gap=None, edges="leave", width=3):
    ...         super().__init__(max_gap, edges)
    ...         self.width = width
    >>> check_params_declared(Undeclared, take)
    Traceback (most recent call last):
    ...
    AssertionError: Undeclared: no constraint declared for width...
    """
    method = make()
    cls = type(method)
    names = cls.param_names()
    undeclared = [n for n in names if n not in cls.parameter_constraints]
    assert not undeclared, f"{cls.__name__}: no constraint declared for {', '.join(undeclared)}"
    extra = [n for n in cls.parameter_constraints if n not in names]
    assert not extra, f"{cls.__name__}: constraints declared for no parameter: {', '.join(extra)}"
    params = method.get_params()
    assert list(params) == list(names), f"{cls.__name__}: get_params gives {list(params)}, the constructor takes {list(names)}"
    for n, v in params.items():
        assert cls.parameter_constraints[n].accepts(v), \
            f"{cls.__name__}: {n} holds {v!r}, which its constraint ({cls.parameter_constraints[n]}) refuses"
    again = cls(**params).get_params()
    differ = [n for n in names if not _same(params[n], again[n])]
    assert not differ, f"{cls.__name__}: rebuilt from get_params, {', '.join(differ)} differ"
    state = _state(method)
    other = method.with_params(edges="fill")
    assert other is not method and other.edges == "fill", f"{cls.__name__}: with_params(edges='fill') gave no new method"
    assert _changed(state, _state(method)) == [], f"{cls.__name__}: with_params changed the method it was called on"


def check_invalid_params_refused(make: Factory, take: Motion) -> None:
    """For every declared constraint, values it refuses are refused, by construction and by
    ``with_params``, with one ValueError: "<Class>: <parameter> must be <rule>, got <value>".

    Examples
    --------
    >>> from mocapfill import read_motion, sample_path
    >>> from mocapfill.fills import SplineFill
    >>> take = read_motion(sample_path()).frames(0, 60)
    >>> check_invalid_params_refused(SplineFill, take)  # every refusal: "SplineFill: support must be ..."
    >>> SplineFill(support=1)
    Traceback (most recent call last):
    ...
    ValueError: SplineFill: support must be an integer in [2, inf), got 1
    """
    method = make()
    cls = type(method)
    for name, rule in cls.parameter_constraints.items():
        examples = rule.invalid_examples()
        assert examples, f"{cls.__name__}: the constraint of {name} ({rule}) gives no value it refuses"
        for bad in examples:
            for how, build in (("construction", lambda: make(**{name: bad})),
                               ("with_params", lambda: method.with_params(**{name: bad}))):
                try:
                    build()
                except ValueError as exc:
                    message = str(exc)
                    want = f"{cls.__name__}: {name} must be {rule}, got {bad!r}"
                    assert message == want, f"{cls.__name__}: {how} with {name}={bad!r} said {message!r}, not {want!r}"
                else:
                    raise AssertionError(f"{cls.__name__}: {how} accepted {name}={bad!r} ({rule})")


def check_fit_keeps_params(make: Factory, take: Motion) -> None:
    """``fit`` learns from takes and returns the method, its constructor parameters unchanged.

    Examples
    --------
    >>> from mocapfill import read_motion, sample_path
    >>> from mocapfill.fills import LinearFill
    >>> take = read_motion(sample_path()).frames(0, 60)
    >>> check_fit_keeps_params(LinearFill, take)
    >>> class Restless(LinearFill):
    ...     def fit(self, motions=(), distances=None):
    ...         self.edges = "fill"  # a parameter changed by fitting
    ...         return super().fit(motions, distances)
    >>> check_fit_keeps_params(Restless, take)
    Traceback (most recent call last):
    ...
    AssertionError: Restless: fit changed edges...
    """
    method = make()
    before = method.get_params()
    for takes in ([take], [take, take]):
        assert method.fit(takes) is method, f"{type(method).__name__}: fit does not return the method"
        after = method.get_params()
        differ = [n for n in before if not _same(before[n], after[n])]
        assert not differ, f"{type(method).__name__}: fit changed {', '.join(differ)}"


def check_transform_leaves_method_unchanged(make: Factory, take: Motion) -> None:
    """``transform`` keeps nothing of the take on the method: every attribute (but the declared
    caches of what the parameters name) is as ``fit`` left it, and a fill after a fill of another
    take is the first.

    Examples
    --------
    >>> import numpy as np
    >>> from mocapfill import read_motion, sample_path
    >>> from mocapfill.fills import LinearFill
    >>> take = read_motion(sample_path()).frames(0, 60)
    >>> check_transform_leaves_method_unchanged(LinearFill, take)
    """
    method = make().fit([take])
    before = _state(method)
    first = method.transform(take)
    changed = _changed(before, _state(method))
    assert not changed, f"{type(method).__name__}: transform changed {', '.join(changed)}"
    method.transform(take.frames(0, take.n_frames // 2 + 1))
    changed = _changed(before, _state(method))
    assert not changed, f"{type(method).__name__}: transform changed {', '.join(changed)}"
    again = method.transform(take)
    np.testing.assert_array_equal(first.motion.positions, again.motion.positions,
                                  err_msg=f"{type(method).__name__}: a second transform filled otherwise")
    assert first.left == again.left and first.notes == again.notes and first.shares == again.shares, \
        f"{type(method).__name__}: a second transform left other gaps, notes or shares"


def check_observed_samples_kept(make: Factory, take: Motion) -> None:
    """Observed samples come back bit for bit, only missing samples of fillable points are
    filled, the input is not modified, and a gap is filled whole or left with a reason.

    Examples
    --------
    >>> from mocapfill.fills import LinearFill
    >>> from mocapfill.io.sample import gappy_sample
    >>> take, gappy = gappy_sample()  # 60 frames; marker 5 missing over frames 20-34
    >>> check_observed_samples_kept(LinearFill, gappy)
    """
    before = take.positions.copy()
    result = _fill(make, take)
    name = type(make()).__name__
    np.testing.assert_array_equal(take.positions, before, err_msg=f"{name}: the input take was modified")
    observed = ~take.missing
    assert np.array_equal(result.motion.positions[observed], before[observed]), f"{name}: an observed sample changed"
    assert not (result.filled & observed).any(), f"{name}: an observed sample counts as filled"
    assert not result.filled[:, ~take.fillable].any(), f"{name}: a point that is not a marker was filled"
    assert np.isfinite(result.motion.positions[result.filled]).all(), f"{name}: a filled sample is not finite"
    left = np.zeros(result.filled.shape, bool)
    for lg in result.left:
        assert lg.reason, f"{name}: a gap left without a reason"
        assert not result.filled[lg.gap.start:lg.gap.stop, lg.gap.point].any(), f"{name}: a gap both left and filled"
        left[lg.gap.start:lg.gap.stop, lg.gap.point] = True
    unexplained = result.motion.missing & take.fillable[None, :] & ~left
    assert not unexplained.any(), f"{name}: {int(unexplained.sum())} missing samples neither filled nor left with a reason"


def check_units(make: Factory, take: Motion) -> None:
    """The same fill in mm and in m: the same samples filled, the same positions (to 1e-4 mm).

    Examples
    --------
    >>> from mocapfill.fills import PCAFill
    >>> from mocapfill.io.sample import gappy_sample
    >>> take, gappy = gappy_sample()  # 60 frames; marker 5 missing over frames 20-34
    >>> check_units(PCAFill, gappy)  # the fill in m is the fill in mm
    """
    mm = _fill(make, take.in_units("mm"))
    metres = _fill(make, take.in_units("m"))
    name = type(make()).__name__
    np.testing.assert_array_equal(mm.filled, metres.filled, err_msg=f"{name}: other samples filled in m than in mm")
    np.testing.assert_allclose(metres.motion.positions[mm.filled] * 1000, mm.motion.positions[mm.filled], rtol=1e-6,
                               atol=1e-4, err_msg=f"{name}: the fill in m is not the fill in mm")


def check_jobs(make: Factory, take: Motion) -> None:
    """The same output for any number of jobs (methods with a ``jobs`` parameter only).

    Examples
    --------
    >>> from mocapfill import read_motion, sample_path
    >>> from mocapfill.fills import LinearFill
    >>> take = read_motion(sample_path()).frames(0, 60)
    >>> "jobs" in LinearFill.param_names()  # no jobs parameter: nothing to check
    False
    >>> check_jobs(LinearFill, take)
    """
    if "jobs" not in type(make()).param_names():
        return
    one, two = _fill(make, take, jobs=1), _fill(make, take, jobs=2)
    name = type(make()).__name__
    np.testing.assert_array_equal(one.motion.positions, two.motion.positions, err_msg=f"{name}: jobs=2 filled otherwise")
    assert one.left == two.left and one.notes == two.notes, f"{name}: jobs=2 left other gaps or notes"


def check_no_future_frame(make: Factory, take: Motion, seed: int = 5) -> None:
    """For a causal method: the fill of frames up to t is the same when every frame after t is
    replaced by garbage (moved, samples cut), t in the middle of the take's first gaps (gaps at
    the take's edges filled and no ``max_gap``: those rules, gap by gap, read how a gap ends).

    Examples
    --------
    >>> from mocapfill.fills import CausalFill, LinearFill
    >>> from mocapfill.io.sample import gappy_sample
    >>> take, gappy = gappy_sample()  # 60 frames; marker 5 missing over frames 20-34
    >>> check_no_future_frame(CausalFill, gappy)  # the causal fill reads no later frame
    >>> check_no_future_frame(LinearFill, gappy)  # a line reads the gap's far end
    Traceback (most recent call last):
    ...
    AssertionError: ...LinearFill: frames up to ... depend on later frames...
    """
    points, starts, stops = gap_arrays(take.missing[:, take.fillable])
    inner = np.flatnonzero((starts > 0) & (stops < take.n_frames) & (stops - starts >= 2))
    assert inner.size, "check_no_future_frame needs a take with a gap inside it"
    rng = np.random.default_rng(seed)
    noise = 30.0 / take.scale_to_mm()
    base = make(edges="fill", max_gap=None).fit_transform(take).motion.positions
    for g in np.unique(np.sort(starts[inner] + (stops[inner] - starts[inner]) // 2)[:2]):
        t = int(g)
        other = take.positions.copy()
        later = other[t + 1:]
        later += rng.normal(0, noise, later.shape)
        later[rng.random(later.shape[:2]) < 0.3] = np.nan
        changed = make(edges="fill", max_gap=None).fit_transform(take.with_positions(other)).motion.positions
        np.testing.assert_array_equal(base[:t + 1], changed[:t + 1],
                                      err_msg=f"{type(make()).__name__}: frames up to {t} depend on later frames")


#: The checks every method passes, in the order :func:`check_fill_method` runs them.
CHECKS: dict[str, Callable[[Factory, Motion], None]] = {
    "params_declared": check_params_declared,
    "invalid_params_refused": check_invalid_params_refused,
    "fit_keeps_params": check_fit_keeps_params,
    "transform_leaves_method_unchanged": check_transform_leaves_method_unchanged,
    "observed_samples_kept": check_observed_samples_kept,
    "units": check_units,
    "jobs": check_jobs,
}
#: And the causal methods (``causal=True``) this one.
CAUSAL_CHECKS: dict[str, Callable[[Factory, Motion], None]] = {"no_future_frame": check_no_future_frame}


def check_fill_method(make: Factory, take: Motion, causal: bool = False, skip: Sequence[str] = ()) -> list[str]:
    """Run every check (:data:`CHECKS`, and :data:`CAUSAL_CHECKS` with ``causal``) but those
    named in ``skip`` over the method ``make(**params)`` builds, on ``take`` (a small take with
    gaps, one inside it); the names of the checks run. AssertionError from the first that fails,
    naming it.

    Examples
    --------
    >>> from mocapfill.fills import CausalFill
    >>> from mocapfill.io.sample import gappy_sample
    >>> take, gappy = gappy_sample()  # 60 frames; marker 5 missing over frames 20-34
    >>> check_fill_method(CausalFill, gappy, causal=True, skip=("units",))
    ['params_declared', 'invalid_params_refused', 'fit_keeps_params', 'transform_leaves_method_unchanged', 'observed_samples_kept', 'jobs', 'no_future_frame']
    """
    run = []
    for name, check in {**CHECKS, **(CAUSAL_CHECKS if causal else {})}.items():
        if name in skip:
            continue
        try:
            check(make, take)
        except AssertionError as exc:
            raise AssertionError(f"check {name}: {exc}") from exc
        run.append(name)
    return run
