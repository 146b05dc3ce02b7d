"""The default fill's first stage, per gap: the gaps a member may fill (:func:`gap_table`) and
what the blend reads of each for each member (:func:`gap_features`, the columns of
:data:`~mocapfill.ensemble.blend_model.FEATURES`): the gap's own length, crowd, share seen and
place; the member's score on the probes' copies of this kind of gap; the member's own measure of
the gap (:data:`MEASURES`); and how far its estimate is from the others' (:func:`_agreement`).

Its own module: the features are arithmetic on what the members' fills returned, apart from
running them (:mod:`mocapfill.ensemble.auto`).
"""

from __future__ import annotations

import warnings
from functools import partial

import numpy as np

from ..fills.kinds import GAP_KINDS
from ..fills.parallel import BATCH_BYTES, run_all
from ..gaps import gap_arrays
from ..motion import Motion
from .blend_model import FEATURES, LOG_FLOOR_CM
from .config import CONFIG
from .estimates import Estimates, GapTable
from .probes import Copy


def gap_table(motion: Motion) -> GapTable:
    """The take's gaps that a member may fill: of fillable points seen somewhere in the take.

    Examples
    --------
    >>> import numpy as np
    >>> from mocapfill import Motion
    >>> pos = np.zeros((10, 3, 3))
    >>> pos[2:5, 0] = np.nan                               # marker a: a gap of 3 frames
    >>> pos[:, 2] = np.nan                                 # marker c: never seen, not a gap to fill
    >>> gaps = gap_table(Motion(pos, ("a", "b", "c"), rate=100))
    >>> gaps.points.tolist(), gaps.starts.tolist(), gaps.stops.tolist(), gaps.crowd.tolist(), gaps.seen.round(2).tolist()
    ([0], [2], [5], [0.5], [0.7])
    """
    missing = motion.missing
    points, starts, stops = gap_arrays(missing)
    keep = motion.fillable[points] & ~missing.all(axis=0)[points]
    points, starts, stops = points[keep], starts[keep], stops[keep]
    # GapKinds.kind of each gap, vectorised; shares counted over the fillable points
    fill_missing = missing[:, motion.fillable]
    n, k = fill_missing.shape
    row = np.zeros(n + 1)
    np.cumsum(fill_missing.sum(axis=1), out=row[1:])
    length = stops - starts
    others = row[stops] - row[starts] - length  # the point itself is missing throughout its gap
    crowd = others / np.maximum(1, length * (k - 1)) if k > 1 else np.ones(length.shape)
    seen = 1.0 - missing.mean(axis=0)[points] if n else np.zeros(points.shape)
    kinds = GAP_KINDS.kinds(length, motion.rate, crowd, seen, (starts == 0) != (stops == n))
    return GapTable(points, starts, stops, kinds, crowd, seen)


def _log(cm: np.ndarray | float) -> np.ndarray:
    return np.log(np.maximum(cm, LOG_FLOOR_CM))


def gap_features(motion: Motion, gaps: GapTable, values: dict[str, np.ndarray], measures: dict,
              probes: list[list[Copy]], probe_scores: list[dict[str, np.ndarray]], offset: int = 0,
              jobs: int | None = 1) -> dict[str, np.ndarray]:
    """Per member, the (gaps, FEATURES) the blend uses (see ensemble.blend_model.FEATURES); the probes'
    copies are of the window of the take that starts at frame ``offset``. ``jobs``: processes for
    a long take's agreement features (None: every core; the features are the same for any).

    Examples
    --------
    >>> import numpy as np
    >>> from mocapfill import Motion
    >>> pos = np.zeros((10, 2, 3))
    >>> pos[2:5, 0] = np.nan
    >>> take = Motion(pos, ("a", "b"), rate=100)
    >>> gaps = gap_table(take)
    >>> f = gap_features(take, gaps, {"spline": np.zeros((3, 3))}, {"spline": {}}, [], [])
    >>> f["spline"].shape, round(float(np.exp(f["spline"][0, 0])), 6)   # log_seconds: 3 frames at 100 Hz
    ((1, 10), 0.03)
    """
    n = len(gaps)
    names = list(values)
    col = {k: i for i, k in enumerate(FEATURES)}
    f0 = np.full((n, len(FEATURES)), np.nan)
    length = gaps.stops - gaps.starts
    f0[:, col["log_seconds"]] = np.log(length / motion.rate)
    f0[:, col["crowd"]] = gaps.crowd
    f0[:, col["seen"]] = gaps.seen
    f0[:, col["edge"]] = gaps.kinds[:, 3]
    half = CONFIG.evidence_half

    # the probes' evidence, per member: squared errors by the kind of gap each copy copies
    row = {(int(p), int(a)): i for i, (p, a) in enumerate(zip(gaps.points, gaps.starts))}
    kind_ids, kind_of = np.unique(gaps.kinds, axis=0, return_inverse=True) if n else (np.zeros((0, 4)), np.zeros(0, int))
    kind_of = np.asarray(kind_of).reshape(-1)
    source = np.array([row.get((c.source[0], c.source[1] + offset), -1) for copies in probes for c in copies], int)
    own_marker = np.array([c.on_own_marker for copies in probes for c in copies], bool)
    known = source >= 0
    weight = np.where(own_marker, 1.0, CONFIG.other_marker_weight)
    features = {}
    for m in names:
        scores = np.concatenate([ps[m] for ps in probe_scores]) if probes else np.zeros((0, 2))
        ok = known & np.isfinite(scores[:, 0])
        sse, cnt, src = scores[ok, 0] * weight[ok], scores[ok, 1] * weight[ok], source[ok]
        kind_sse = np.bincount(kind_of[src], sse, len(kind_ids))
        kind_cnt = np.bincount(kind_of[src], cnt, len(kind_ids))
        f = f0.copy()
        k_sse, k_cnt = kind_sse[kind_of], kind_cnt[kind_of]
        with np.errstate(divide="ignore", invalid="ignore"):
            overall = np.sqrt(sse.sum() / cnt.sum()) if cnt.sum() > 0 else np.nan
            f[:, col["log_kind_probe_cm"]] = _log(np.where(k_cnt > 0, np.sqrt(k_sse / k_cnt), overall))
            f[:, col["kind_probe_weight"]] = k_cnt / (k_cnt + half)
        key = MEASURES.get(m)
        if key is not None:
            for (p, a), v in measures[m].items():
                g = row.get((p, a))
                if g is not None and np.isfinite(v.get(f"{key}_mm", np.nan)):
                    f[g, col["log_measure_cm"]] = _log(v[f"{key}_mm"] / 10.0)
                    f[g, col["log_length_over_seen"]] = np.log(length[g] / max(1.0, v[f"{key}_frames"]))
        features[m] = f
    if n:
        _agreement(features, values, gaps, names, col, jobs)
    return features


def without_members(estimates: Estimates, members: tuple[str, ...]) -> Estimates:
    """The first stage's estimates as if ``members`` had not run: their estimates dropped and the
    others' disagreement features (which compare each estimate with the others') computed again
    over the members left. The probes' and measures' features are a member's own and stand. This
    is what a default fill without those members would have blended, and how the cross-
    validation measures what a member is worth to the blend (``benchmarks.blend_cv``).

    Examples
    --------
    >>> import numpy as np
    >>> from mocapfill import Motion
    >>> pos = np.zeros((10, 2, 3))
    >>> pos[2:5, 0] = np.nan
    >>> take = Motion(pos, ("a", "b"), rate=100, units="mm")
    >>> gaps = gap_table(take)
    >>> values = {"a": np.zeros((3, 3)), "b": np.ones((3, 3)), "c": np.full((3, 3), 4.0)}
    >>> f = gap_features(take, gaps, values, {m: {} for m in values}, [], [])
    >>> est = Estimates(take, values, gaps, f)
    >>> col = FEATURES.index("log_disagreement_cm")
    >>> round(float(np.exp(est.features["a"][0, col])), 3)      # 0.25 cm from b and c's median
    0.25
    >>> fewer = without_members(est, ("c",))
    >>> fewer.members, bool(np.isnan(fewer.features["a"][0, col]))   # one other: no disagreement
    (('a', 'b'), True)
    """
    names = [m for m in estimates.members if m not in members]
    values = {m: estimates.values[m] for m in names}
    features = {m: estimates.features[m].copy() for m in names}
    col = {k: i for i, k in enumerate(FEATURES)}
    if len(estimates.gaps) and names:
        _agreement(features, values, estimates.gaps, names, col)
    return Estimates(estimates.motion, values, estimates.gaps, features, estimates.notes, estimates.distances)


#: The member's own measure of a gap that the blend reads (``<name>_mm`` and ``<name>_frames`` in
#: its result's measures): how rigid the marker and its donors are, how well the donors predict it,
#: how near the take comes elsewhere to the gap's visible pose, how well the references' shape
#: predicts the marker's place among them.
MEASURES = {"rigid": "rigidity", "pca": "predictability", "similar": "match", "pma": "fit"}


#: Bytes a gap sample of the agreement features holds in a block (the members' stacked estimates,
#: sorted, ranked and masked: about 512 for a dozen members); a long take's gaps go in blocks of
#: ``fills.parallel.BATCH_BYTES`` of them, shared among the processes (ten on the 5-minute bench take).
AGREEMENT_SAMPLE_BYTES = 512


def _agreement(features: dict[str, np.ndarray], values: dict[str, np.ndarray], gaps: GapTable,
               names: list[str], col: dict[str, int], jobs: int | None = 1) -> None:
    """Into each member's features: how far its estimate of each gap is from the median of the
    others' (RMS, cm; with two others or more), and how far all are from their median. Gap by
    gap, so computed on blocks of whole gaps, in ``jobs`` processes where there are several."""
    length = gaps.stops - gaps.starts
    first = np.concatenate(([0], np.cumsum(length)))  # each gap's first sample, and the end
    bounds = []
    g0 = 0
    while g0 < len(length):
        g1 = max(g0 + 1, int(np.searchsorted(first, first[g0] + BATCH_BYTES // AGREEMENT_SAMPLE_BYTES, side="right")) - 1)
        g1 = min(g1, len(length))
        bounds.append((g0, g1))
        g0 = g1
    blocks = [partial(_agreement_block, {m: values[m][int(first[g0]):int(first[g1])] for m in names}, length[g0:g1], names)
              for g0, g1 in bounds]
    for (g0, g1), (dis, spread) in zip(bounds, run_all(blocks, jobs)):
        for i, m in enumerate(names):
            features[m][g0:g1, col["log_disagreement_cm"]] = dis[i]
            features[m][g0:g1, col["log_spread_cm"]] = spread


def _agreement_block(values: dict[str, np.ndarray], length: np.ndarray, names: list[str]
                     ) -> tuple[np.ndarray, np.ndarray]:
    """(members, gaps) log disagreement and (gaps,) log spread of consecutive gaps of ``length``."""
    offsets = np.concatenate(([0], np.cumsum(length)[:-1]))
    stack = np.stack([values[m] for m in names]) / 10.0  # (members, samples, 3) cm
    finite = np.isfinite(stack).all(axis=2)
    whole = np.stack([np.minimum.reduceat(finite[i].astype(np.int8), offsets) > 0 for i in range(len(names))])
    masked = np.where(np.repeat(whole, length, axis=1)[..., None], stack, np.nan)  # a member counts on gaps it filled whole
    n_ok = whole.sum(axis=0)
    out = np.full((len(names), len(length)), np.nan)
    with warnings.catch_warnings(), np.errstate(all="ignore"):
        warnings.simplefilter("ignore", RuntimeWarning)  # all-NaN slices: gaps no member filled
        median, others_median = _nanmedians(masked)  # (samples, 3), (members, samples, 3)
        d2 = np.nanmean(((masked - median[None]) ** 2).sum(axis=2), axis=0)
        spread = np.where(n_ok >= 2, _log(np.sqrt(np.add.reduceat(np.nan_to_num(d2), offsets) / (3 * length))), np.nan)
        for i in range(len(names)):
            d2 = np.nan_to_num(((stack[i] - others_median[i]) ** 2).sum(axis=1))
            dis = np.sqrt(np.add.reduceat(d2, offsets) / (3 * length))
            out[i] = np.where((n_ok - whole[i] >= 2) & whole[i], _log(dis), np.nan)
    return out, spread


def _nanmedians(values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``np.nanmedian(values, axis=0)`` (NaN where all are) and, for each member i, the same of
    the others (``np.delete(values, i, axis=0)``), stacked: one sort of the stack along a
    contiguous last axis serves both, each member's median of the others read from it by its
    rank (nanmedian's masked sort, then one sort per member, took most of the features' time).

    Examples
    --------
    >>> v = np.array([[1.0, 5.0], [2.0, np.nan], [9.0, 7.0], [4.0, np.nan]])[..., None]  # 4 members, 2 samples
    >>> median, others = _nanmedians(v)
    >>> median[:, 0].tolist(), others[0, :, 0].tolist(), others[1, :, 0].tolist()
    ([3.0, 6.0], [4.0, 7.0], [4.0, 6.0])
    """
    members = values.shape[0]
    last = np.moveaxis(values, 0, -1)  # (..., members)
    order = np.argsort(last, axis=-1, kind="stable")  # NaN last
    rows = np.arange(order.size // members).reshape(order.shape[:-1]) * members  # each row's first, flat
    ordered = last.reshape(-1)[(rows[..., None] + order).reshape(-1)]  # the sorted rows, flat
    rank = np.empty_like(order)
    np.put_along_axis(rank, order, np.arange(members), axis=-1)
    finite = np.isfinite(last)
    n = finite.sum(axis=-1)

    def median_of(count: np.ndarray, skip: np.ndarray | None) -> np.ndarray:
        """The median of the first ``count`` sorted values of each row, the one at rank ``skip``
        taken out."""
        first = rows if skip is None else rows[..., None]
        picked = []
        for q in (np.maximum((count - 1) // 2, 0), np.maximum(count // 2, 0)):
            if skip is not None:
                q = q + (q >= skip)
            picked.append(ordered[first + q])
        return np.where(count > 0, (picked[0] + picked[1]) / 2, np.nan)

    if members == 1:
        return median_of(n, None), np.full(values.shape, np.nan)
    others = np.moveaxis(median_of(n[..., None] - finite, rank), -1, 0)
    return median_of(n, None), others
