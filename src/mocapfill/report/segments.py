"""The lines a take's player draws between markers: the segments of a known marker set (CMU's
41 markers, Vicon Plug-in Gait), found by the markers' names, else the rigid donor graph (each
marker to the markers whose distance to it varies least, the ones a rigid fill carries it by).
"""

from __future__ import annotations

import numpy as np

from ..geometry import pair_distance_stats

SIDES = ("L", "R")


def _sided(*pairs: str) -> list[tuple[str, str]]:
    """Pairs "A-B", with "{s}" expanded to each side."""
    out = []
    for pair in pairs:
        a, b = pair.split("-")
        out += [(a.format(s=s), b.format(s=s)) for s in SIDES] if "{s}" in pair else [(a, b)]
    return out


ARM = ("{s}SHO-{s}UPA", "{s}UPA-{s}ELB", "{s}ELB-{s}FRM", "{s}FRM-{s}WRA", "{s}FRM-{s}WRB", "{s}WRA-{s}WRB",
       "{s}WRA-{s}FIN", "{s}WRB-{s}FIN", "C7-{s}SHO", "CLAV-{s}SHO")
HEAD = ("LFHD-RFHD", "RFHD-RBHD", "RBHD-LBHD", "LBHD-LFHD", "C7-{s}BHD", "CLAV-{s}FHD")
FOOT = ("{s}ANK-{s}HEE", "{s}HEE-{s}TOE", "{s}ANK-{s}TOE")

MARKER_SETS: dict[str, list[tuple[str, str]]] = {
    "CMU 41": _sided(*HEAD, *ARM, *FOOT, "C7-T10", "CLAV-STRN", "T10-RBAC", "T10-{s}BWT", "STRN-{s}FWT",
                     "LFWT-RFWT", "RFWT-RBWT", "RBWT-LBWT", "LBWT-LFWT", "{s}FWT-{s}THI", "{s}BWT-{s}THI",
                     "{s}THI-{s}KNE", "{s}KNE-{s}SHN", "{s}SHN-{s}ANK", "{s}TOE-{s}MT5", "{s}HEE-{s}MT5"),
    "Plug-in Gait": _sided(*HEAD, *ARM, *FOOT, "C7-T10", "CLAV-STRN", "T10-RBAK", "T10-{s}PSI", "STRN-{s}ASI",
                           "LASI-RASI", "RASI-RPSI", "RPSI-LPSI", "LPSI-LASI", "{s}ASI-{s}THI", "{s}PSI-{s}THI",
                           "{s}THI-{s}KNE", "{s}KNE-{s}TIB", "{s}TIB-{s}ANK"),
}


def plain(label: str) -> str:
    """A label without its subject prefix (``Male:LSHO``), upper case.

    Examples
    --------
    >>> plain("Male:lsho "), plain("RSHO")
    ('LSHO', 'RSHO')
    """
    return label.rsplit(":", 1)[-1].strip().upper()


def segments(labels: list[str], positions_mm: np.ndarray) -> tuple[str, list[tuple[int, int]]]:
    """(what the lines are, index pairs into ``labels``) for markers at ``positions_mm``
    (frames, markers, 3): the known marker set most of whose segments the names give (at least
    80 %), else the rigid donor graph.

    Examples
    --------
    >>> from mocapfill import read_motion, sample_path
    >>> take = read_motion(sample_path()).frames(0, 60)
    >>> name, pairs = segments(list(take.labels), take.positions)
    >>> name, len(pairs)
    ('CMU 41', 59)
    >>> segments(["A", "B", "C"], take.positions[:, :3])[0]  # names of no known set
    'rigid donor graph'
    """
    index = {plain(lab): i for i, lab in enumerate(labels)}
    best = ("", [], 0.0)
    for name, pairs in MARKER_SETS.items():
        found = [(index[a], index[b]) for a, b in pairs if a in index and b in index]
        share = len(found) / len(pairs)
        if share > best[2]:
            best = (name, found, share)
    if best[2] >= 0.8:
        return best[0], best[1]
    return "rigid donor graph", rigid_graph(positions_mm)


def rigid_graph(positions_mm: np.ndarray, neighbours: int = 2) -> list[tuple[int, int]]:
    """Each marker joined to the ``neighbours`` markers whose distance to it varies least
    (relative to that distance, among the markers nearer than the median pair), once per pair.

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> a = rng.normal(size=(50, 1, 3)) * 100  # two rigid pairs moving apart from each other
    >>> b = rng.normal(size=(50, 1, 3)) * 100
    >>> positions = np.concatenate([a, a + 10.0, b, b + 10.0], axis=1)
    >>> rigid_graph(positions, neighbours=1)
    [(0, 1), (2, 3)]
    """
    mean, sd, count = pair_distance_stats(positions_mm)
    n = mean.shape[0]
    with np.errstate(invalid="ignore"):
        cutoff = np.nanmedian(mean[~np.eye(n, dtype=bool)]) if n > 1 else np.nan
        cost = np.where((count > 10) & (mean <= cutoff) & ~np.eye(n, dtype=bool), sd / np.maximum(mean, 1.0), np.inf)
    pairs = set()
    for i in range(n):
        order = np.argsort(cost[i])[:neighbours]
        pairs |= {(min(i, int(j)), max(i, int(j))) for j in order if np.isfinite(cost[i, j])}
    return sorted(pairs)
