"""What kinds of gap the fills tell apart, in one place.

A gap's kind is of its duration, not its frame count: 10 frames at 30 Hz are the 1/3 s that 40
frames are at 120 Hz, so lengths are counted in frames at ``reference_rate``, the rate of the
CMU and HDM05 takes the fills were developed on. "Long" (``long_from`` frames at that rate,
0.34 s) is where the fills change strategy: the rigid fill places the marker by its donors'
shape and measures how rigid they are, PCA learns in the donors' moving frame. Below it a gap's
ends say enough about its middle.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class GapKinds:
    """How the fills bin a gap: by its length (in frames at ``reference_rate``), the share of the other markers missing with it, the share of the take its marker is seen in, and whether it is at an end.

    Examples
    --------
    >>> kinds = GapKinds()
    >>> kinds.long_frames(120.0), kinds.long_frames(30.0)  # 0.34 s, whatever the rate
    (41, 10)
    >>> kinds.is_long(10, 30.0), kinds.reference_frames(10, 30.0)
    (True, 40)
    >>> missing = np.zeros((100, 3), bool)
    >>> missing[10:60, 0] = True
    >>> kinds.kind(missing, 0, 10, 60, 120.0)  # length bin 3 (41-100 frames), no crowd, seen half the take, inside
    (3, 0, 0, 0)
    """
    reference_rate: float = 120.0
    #: frames at reference_rate: [1, 6), [6, 16), ... (to 50 ms, 125 ms, 0.34 s, 0.84 s, 2.5 s, more)
    length_bins: tuple[int, ...] = (1, 6, 16, 41, 101, 301, 10**9)
    #: share of the other markers missing during the gap
    crowd_bins: tuple[float, ...] = (0.0, 0.1, 0.3, 1.01)
    #: share of the take's frames in which the gap's marker is observed
    seen_bins: tuple[float, ...] = (0.0, 0.6, 0.9, 1.01)
    long_from: int = 41

    def reference_frames(self, frames: int, rate: float) -> int:
        """A gap of ``frames`` at ``rate`` Hz, in frames at the reference rate (at least 1)."""
        return max(1, int(round(frames * self.reference_rate / rate)))

    def long_frames(self, rate: float) -> int:
        """The frames, at ``rate`` Hz, from which a gap is long."""
        return max(1, int(round(self.long_from * rate / self.reference_rate)))

    def is_long(self, frames: int, rate: float) -> bool:
        return frames >= self.long_frames(rate)

    def length_bin(self, frames: int, rate: float) -> int:
        return int(np.searchsorted(self.length_bins, self.reference_frames(frames, rate), side="right") - 1)

    def kinds(self, lengths: np.ndarray, rate: float, crowd: np.ndarray, seen: np.ndarray, at_edge: np.ndarray
              ) -> np.ndarray:
        """(gaps, 4) int: length bin, crowd bin, seen bin, at an end (0 or 1), of gaps of
        ``lengths`` frames at ``rate`` Hz with those shares."""
        ref = np.maximum(1, np.round(np.asarray(lengths) * self.reference_rate / rate)).astype(int)
        return np.column_stack([
            np.searchsorted(self.length_bins, ref, side="right") - 1,
            np.searchsorted(self.crowd_bins, crowd, side="right") - 1,
            np.searchsorted(self.seen_bins, seen, side="right") - 1,
            np.asarray(at_edge, bool),
        ]).astype(int).reshape(-1, 4)

    def kind(self, missing: np.ndarray, p: int, a: int, b: int, rate: float) -> tuple[int, int, int, int]:
        """(length bin, crowd bin, seen bin, at an end) of the gap [a, b) of column p in a
        (frames, markers) mask of a take's fillable markers at ``rate`` Hz. The crowd is the share
        of the other markers missing during the gap; the seen bin says how much of the take a
        per-take model (PCA, Kalman, pattern) has to learn the marker from: a 5 s gap in a 7 s
        take is another problem than in a 40 s one. A gap at one end of the take (not both) is
        extrapolated, not bridged."""
        others = np.delete(missing[a:b], p, axis=1)
        crowd = float(others.mean()) if others.size else 1.0
        seen = 1.0 - float(missing[:, p].mean())
        n = missing.shape[0]
        return tuple(int(v) for v in self.kinds(np.array([b - a]), rate, np.array([crowd]), np.array([seen]),
                                                  np.array([(a == 0) != (b == n)]))[0])


#: The kinds every fill uses.
GAP_KINDS = GapKinds()
