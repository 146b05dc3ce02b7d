"""Probes: copies of a take's own gaps cut into observed samples of it, so that every member of
the default fill can be scored on this take's kind of motion and gaps, where the truth is known.

One shift in time per probe for every gap keeps the pattern's structure: an occlusion of 30
markers stays one of the same 30 markers, and each copy asks a method to fill the same marker,
with the same donors, that the real gap does. A copy is kept only whole and with an observed
frame on either side: one that ran into a real gap would have the method fill a longer gap than
it is scored for. A gap at one end of the take is copied to the other end: filling it is
extrapolation, which a copy inside the take, bridged from both sides, would rate too kindly.

A long gap in a short take often has no room on its own marker; it is then copied onto another
marker (a random pairing per probe), which asks a less similar question but keeps a method that
fails on this take from looking as good as elsewhere. In a short take such copies take at most a
share of the markers seen at any frame, the rest going to extra probes: placed together, the
copies of a long occlusion land at its own frames and leave next to nothing seen there
(``ProbeSettings.extra_probe_frames`` says how short).

A long take is probed in one window of it (:func:`probe_window`, ``ProbeSettings.window_s``):
the probes then cost what they cost on a short take. Probing long takes whole instead (up to a
minute), so that the members learning from the take fill the copies having seen all of it and
the evidence grows with the take, changed nothing the blend could use (below).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..gaps import runs
from ..motion import Motion
from ..fills.kinds import GAP_KINDS


@dataclass(frozen=True)
class ProbeSettings:
    """How probes are drawn. Frozen: these came from the hand-tuned fill this one replaced
    (benchmarks of 2026-11, on validation takes), and the fitted blend learns how much to trust
    what they measure rather than these being tuned further; but one probe, not that fill's two:
    with the blend refitted on one, leave-one-subject-out RMSE moved by 0.4 % at most on every
    case (r20 0.592 -> 0.595 cm, r30 1.536 -> 1.539, l3 0.797 -> 0.796, l30 5.906 -> 5.928, rec
    7.134 -> 7.121; benchmarks.blend_cv, 2026-12-17) for half the probes' fills, about a seventh
    of the default fill's CPU time on the bench's 5000-frame take.

    Examples
    --------
    >>> settings = ProbeSettings()
    >>> settings.probes, settings.window_s
    (1, 12.0)
    """

    probes: int = 1
    seed: int = 0
    #: a copy on another marker takes at most this share of the markers seen at any frame
    other_marker_share: float = 0.1
    #: frames that the extra probes of such copies may fill in all: each is a whole fill of the
    #: probed take (or window) by every member, for a few copies (20 000 in the hand-set fill;
    #: 5 000 keeps extra probes for probed spans under 5 000 frames, a 12 s window at 120 Hz
    #: among them, where a long occlusion leaves no room; a longer span's other-marker copies
    #: all go into the probe itself, without the share's cap)
    extra_probe_frames: int = 5_000
    #: the probes copy the gaps of at most this much of the take (s), a bound on their cost (a
    #: probe is a fill of its span by every member). Against spans of up to 60 s (the three long
    #: takes, 24-43 s, probed whole), the blend fitted on 12 s cuts and whole takes alike and
    #: each subject left out (benchmarks.blend_cv, 2026-12-24, the members before fills.tits
    #: joined), the whole takes scored r20 0.606 / 0.603 cm (12 s / 60 s), r30 1.156 / 1.146,
    #: l3 0.814 / 0.817, l30 4.659 / 4.683, rec 4.263 / 4.277 (the 12 s cuts, the same spans in
    #: both, within 0.9 %): no case by 1 %, for a probe of the whole take rather than 12 s of it
    window_s: float = 12.0


@dataclass(frozen=True)
class Copy:
    """A probe's copy of a gap: frames [start, stop) of ``point`` cut, copying ``source``'s gap
    (point, start, stop) of the take.

    Examples
    --------
    >>> copy = Copy(3, 10, 20, source=(3, 100, 110))  # gap 100-110 of point 3, copied to 10-20
    >>> copy.on_own_marker
    True
    """

    point: int
    start: int
    stop: int
    source: tuple[int, int, int]

    @property
    def on_own_marker(self) -> bool:
        return self.point == self.source[0]


def probe_window(starts: np.ndarray, stops: np.ndarray, kinds: np.ndarray, n_frames: int, rate: float,
                 settings: ProbeSettings = ProbeSettings()) -> tuple[int, int]:
    """Frames [lo, hi) of the take to probe, given its gaps (start, stop, ``GapKinds`` kind): the
    whole take if it is no longer than ``settings.window_s``; else the window, starting on a
    whole second, that holds whole gaps of the most kinds (then the most gap samples, then the
    earliest), so that the kinds of gap the take has are probed.

    Examples
    --------
    A 25 s take at 120 Hz probed in the 12 s that hold both kinds of its gaps:

    >>> import numpy as np
    >>> probe_window(np.array([10, 2000]), np.array([20, 2100]), np.array([[0, 1], [1, 1]]), 3000, 120.0)
    (720, 2160)
    >>> probe_window(np.array([10]), np.array([20]), np.array([[0, 1]]), 600, 120.0)  # short: all of it
    (0, 600)
    """
    width = max(1, int(round(settings.window_s * rate)))
    if n_frames <= width:
        return 0, n_frames
    step = max(1, int(round(rate)))
    candidates = np.unique(np.append(np.arange(0, n_frames - width, step), n_frames - width))
    _, kind_ids = np.unique(kinds, axis=0, return_inverse=True) if len(starts) else (None, np.zeros(0, int))
    kind_ids = np.asarray(kind_ids).reshape(-1)
    best, best_score = 0, (-1, -1)
    for lo in candidates:
        inside = (starts >= lo) & (stops <= lo + width)
        score = (int(np.unique(kind_ids[inside]).size), int((stops - starts)[inside].sum()))
        if score > best_score:
            best, best_score = int(lo), score
    return best, best + width


def probe_copies(motion: Motion, settings: ProbeSettings = ProbeSettings(),
                 take_ends: tuple[bool, bool] = (True, True)) -> list[list[Copy]]:
    """Per probe, the copies it cuts (empty probes left out). ``motion`` may be a window of a
    take (:func:`probe_window`): ``take_ends`` says whether its first and last frames are the
    take's; a gap running into a window's end that is not the take's is cut short by it and is
    not copied.

    Examples
    --------
    >>> import numpy as np
    >>> from mocapfill import read_motion, sample_path
    >>> take = read_motion(sample_path()).frames(0, 240)
    >>> pos = take.positions.copy()
    >>> pos[100:115, 4] = np.nan
    >>> probes = probe_copies(take.with_positions(pos))
    >>> copy = probes[0][0]
    >>> copy.source, copy.stop - copy.start  # the gap, copied as long where point 4 is seen
    ((4, 100, 115), 15)
    """
    rng = np.random.default_rng(settings.seed)
    missing = motion.missing
    n_frames = motion.n_frames
    cols = np.flatnonzero(motion.fillable)
    observed = ~missing & motion.fillable[None, :]
    # a marker never seen has nothing to copy: its one gap is the take (and it is not filled)
    gaps = [(int(p), a, b) for p in cols if not missing[:, p].all() for a, b in runs(missing[:, p])
            if (a > 0 or take_ends[0]) and (b < n_frames or take_ends[1])]
    cap = np.maximum(1, np.floor(settings.other_marker_share * observed.sum(axis=1))).astype(int)
    limit = 1 + settings.extra_probe_frames // max(1, settings.probes * n_frames)
    long_from = GAP_KINDS.long_frames(motion.rate)
    out: list[list[Copy]] = []
    for _ in range(settings.probes):
        shift = int(rng.integers(0, max(1, n_frames)))
        other = dict(zip(cols.tolist(), rng.permutation(cols).tolist()))
        taken = np.zeros_like(missing)
        copies: list[Copy] = []

        def fits(q: int, a: int, b: int, taken: np.ndarray = taken) -> bool:
            lo, hi = max(0, a - 1), min(n_frames, b + 1)
            return b <= n_frames and bool(observed[lo:hi, q].all()) and not taken[lo:hi, q].any()

        unplaced = []
        for p, a, b in gaps:
            a2, b2 = (a + shift, b + shift) if a + shift < n_frames else (a + shift - n_frames, b + shift - n_frames)
            if (a == 0) != (b == n_frames):  # at the other end: extrapolated too
                a2, b2 = (n_frames - (b - a), n_frames) if a == 0 else (0, b - a)
            if fits(p, a2, b2):
                taken[a2:b2, p] = True
                copies.append(Copy(p, a2, b2, (p, a, b)))
            elif b - a >= long_from:
                unplaced.append((p, a, b, a2, b2))
        # no room on its own marker: another marker, in this probe while the share allows,
        # else in extra probes; the last one allowed takes what is left
        rounds = [(copies, taken, np.zeros(n_frames, dtype=int))]  # (copies, cut, other-marker copies per frame)

        def place_elsewhere(q: int, spans, source: tuple[int, int, int]) -> None:
            for r in range(limit):
                if r == len(rounds):  # a fresh probe, of other-marker copies only
                    rounds.append(([], np.zeros_like(missing), np.zeros(n_frames, dtype=int)))
                copies_r, taken_r, crowd = rounds[r]
                for c, d in spans:
                    room = r == limit - 1 or bool((crowd[c:d] < cap[c:d]).all())
                    if room and fits(q, c, d, taken_r):
                        taken_r[c:d, q] = True
                        crowd[c:d] += 1
                        copies_r.append(Copy(q, c, d, source))
                        return
                if r > 0 and not copies_r:  # a fresh probe had no room either: q is not seen there
                    rounds.pop()
                    return

        for p, a, b, a2, b2 in unplaced:
            q = other[p]
            if q != p:
                place_elsewhere(int(q), ((a2, b2), (a, b)), (p, a, b))
        out.extend(r[0] for r in rounds if r[0])
    return out


def probe_mask(shape: tuple[int, int], copies: list[Copy]) -> np.ndarray:
    """The (frames, points) samples a probe cuts.

    Examples
    --------
    >>> probe_mask((5, 2), [Copy(1, 1, 3, (1, 0, 2))]).astype(int).T
    array([[0, 0, 0, 0, 0],
           [0, 1, 1, 0, 0]])
    """
    mask = np.zeros(shape, dtype=bool)
    for c in copies:
        mask[c.start:c.stop, c.point] = True
    return mask
