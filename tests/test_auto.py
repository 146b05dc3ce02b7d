"""The default fill: gap kinds, the measured blend, the take's own probes, the shipped weights."""

from __future__ import annotations

import numpy as np
import pytest

from mocapfill import read_motion
from mocapfill.cli.main import main
from mocapfill.evaluation.cases import case_mask
from mocapfill.evaluation.corruption import apply_mask
from mocapfill.fill import get_method
from mocapfill.fill.auto import (
    ALL_GAPS,
    AutoFill,
    Weights,
    gap_kind,
    length_bin,
    shipped_weights,
)


@pytest.fixture(scope="module")
def walk(data):
    return read_motion(data / "c3d/cmu41/02_01.c3d")


def test_gap_kinds():
    assert [length_bin(n) for n in (1, 5, 6, 15, 16, 40, 41, 100, 101, 300, 301, 5000)] == \
        [0, 0, 1, 1, 2, 2, 3, 3, 4, 4, 5, 5]
    missing = np.zeros((100, 10), bool)
    missing[10:20, 0] = True
    assert gap_kind(missing, 0, 10, 20) == (1, 0, 2)  # 10 frames, nobody else missing, seen 90 %
    missing[10:20, 1:5] = True  # 4 of the 9 others
    missing[30:80, 0] = True
    assert gap_kind(missing, 0, 10, 20) == (1, 2, 0)  # crowded; the marker is seen in 40 % of the take


def test_blend_weights_by_inverse_variance(walk):
    gappy = walk.with_positions(apply_mask(walk.positions, case_mask(walk, "r20", 0)))
    sigma = {"spline": {ALL_GAPS: 1.0}, "pca": {ALL_GAPS: 2.0}}
    auto = AutoFill(weights=Weights(sigma), use_network=False, probes=0, blend_within=float("inf"))
    result = auto.fit_transform(gappy)
    spline = get_method("spline").fit_transform(gappy).motion.positions
    pca = get_method("pca").fit_transform(gappy).motion.positions
    both = result.filled & np.isfinite(spline).all(axis=2) & np.isfinite(pca).all(axis=2)
    expected = (spline * 1.0 + pca * 0.25) / 1.25
    np.testing.assert_allclose(result.motion.positions[both], expected[both], rtol=1e-9, atol=1e-9)
    only_pca = result.filled & ~np.isfinite(spline).all(axis=2)  # edge gaps: spline cannot fill them
    np.testing.assert_allclose(result.motion.positions[only_pca], pca[only_pca])
    assert set(auto.used) == {"spline", "pca"} and auto.used["spline"] > auto.used["pca"]
    assert not result.left
    # a candidate beyond blend_within x the best σ is dropped, not blended
    near = AutoFill(weights=Weights(sigma), use_network=False, probes=0, blend_within=1.5).fit_transform(gappy)
    np.testing.assert_allclose(near.motion.positions[both], spline[both])


def test_probes_cut_the_takes_own_pattern_into_observed_samples(walk):
    gappy = walk.with_positions(apply_mask(walk.positions, case_mask(walk, "l3", 0)))
    auto = AutoFill(weights=Weights({"spline": {ALL_GAPS: 1.0}}), use_network=False, probes=3, seed=4)
    probes = auto.probe_masks(gappy)
    assert len(probes) == 3
    for probe in probes:
        assert not (probe & gappy.missing).any()  # only observed samples are cut
        # the same number of markers missing, for as long (up to the overlap with real gaps)
        assert (probe.any(axis=0)).sum() <= 3 and probe.sum() <= gappy.missing.sum()
        assert probe.sum() > 0


def test_take_probes_move_the_weights_toward_what_works_on_the_take(walk):
    """A method much worse on this take than its prior says loses weight."""
    gappy = walk.with_positions(apply_mask(walk.positions, case_mask(walk, "r20", 1)))
    prior = {"linear": {ALL_GAPS: 0.5}, "spline": {ALL_GAPS: 0.5}}
    auto = AutoFill(weights=Weights(prior), use_network=False, probes=2)
    auto.transform(gappy)
    assert "linear" not in auto._sigma  # only the methods the default fill runs are candidates
    assert auto._sigma["spline"][ALL_GAPS] != 0.5


def test_shipped_default_fill_fills_everything_and_says_how(walk, tmp_path, capsys):
    weights = shipped_weights()
    assert weights is not None and {"spline", "pca", "rigid"} <= set(weights.sigma)
    gappy = walk.with_positions(apply_mask(walk.positions, case_mask(walk, "r10", 0)))
    src = tmp_path / "gappy.c3d"
    from mocapfill import write_motion

    write_motion(gappy, src)
    assert main(["fill", str(src), "-o", str(tmp_path / "out.c3d")]) == 0
    out = capsys.readouterr().out
    assert "auto filled" in out and "network: used" in out and "blend:" in out
    filled = read_motion(tmp_path / "out.c3d")
    assert not filled.missing.any()
    mask = gappy.missing
    err = np.sqrt(np.mean((filled.positions[mask] - walk.positions[mask]) ** 2)) / 10
    assert err < 1.5  # cm; r10 on the walk (the linear fill gives about 2)
    assert main(["fill", str(src), "-o", str(tmp_path / "out2.c3d"), "--no-network"]) == 0
    assert "network: not used" in capsys.readouterr().out
