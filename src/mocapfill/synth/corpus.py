"""The rendered training corpus: every skeletal motion in the data folder, as 41-marker takes.

AMC motions use the shipped ``cmu41-asf`` layout (fitted on CMU 02_01), Daz BVH motions the
``cmu41-daz`` layout (fitted on the Daz release of the same take); the Daz release's first
frames blend in from its rest pose and are dropped (``DAZ_SKIP``).
"""

from __future__ import annotations

from pathlib import Path

from ..motion import Motion
from ..shipped import layout, shipped_file
from .layout import load_layout
from .pose import pose_from_amc, pose_from_bvh
from .render import render

DAZ_SKIP = 30  # frames


def render_corpus(data_dir: str | Path, exclude: set[str] = frozenset()) -> list[tuple[str, Motion]]:
    """(motion name, rendered take) for each AMC under amc/cmu and BVH under bvh/cmu/daz whose
    stem is not in ``exclude``.

    Examples
    --------
    >>> import tempfile
    >>> render_corpus(tempfile.mkdtemp())  # a folder with neither amc/cmu nor bvh/cmu/daz motions
    []
    """
    data_dir = Path(data_dir)
    asf_layout = load_layout(shipped_file(layout("cmu41-asf")))
    daz_layout = load_layout(shipped_file(layout("cmu41-daz")))
    out = []
    for amc in sorted((data_dir / "amc/cmu").glob("*.amc")):
        if amc.stem in exclude:
            continue
        asf = amc.parent / f"{amc.stem.split('_')[0]}.asf"
        out.append((f"amc:{amc.stem}", render(asf_layout, pose_from_amc(asf, amc))))
    for bvh in sorted((data_dir / "bvh/cmu/daz").glob("*.bvh")):
        if bvh.stem in exclude:
            continue
        out.append((f"daz:{bvh.stem}", render(daz_layout, pose_from_bvh(bvh, "cm")).frames(DAZ_SKIP, None)))
    return out
