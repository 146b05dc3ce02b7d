"""Marker layouts fitted on the paired takes, rendering, augmentation, and the synth CLI."""

from __future__ import annotations

import numpy as np
import pytest

from mocapfill import read_motion
from mocapfill.cli.main import main
from mocapfill.synth import (
    Augmentation,
    augment,
    fit_layout,
    load_layout,
    mirror,
    pose_from_amc,
    pose_from_bvh,
    render,
    save_layout,
)
from mocapfill.synth.augment import mirrored_label
from mocapfill.synth.layout import umeyama


@pytest.fixture(scope="module")
def walk(data):
    m = read_motion(data / "c3d/cmu41/02_01.c3d")
    return m


@pytest.fixture(scope="module")
def walk_pose(data):
    return pose_from_amc(data / "amc/cmu/02.asf", data / "amc/cmu/02_01.amc")


def rms(a, b):
    return float(np.sqrt(np.nanmean(np.sum((a - b) ** 2, axis=-1))))


def test_layout_predicts_held_out_frames(walk, walk_pose):
    """Fitted on the first 60 % of the walk, the layout predicts the last 40 % to 2 cm."""
    cut = int(0.6 * walk.n_frames)
    layout = fit_layout(walk, walk_pose, frames=slice(0, cut))
    assert layout.scale == pytest.approx(1.0, abs=0.01)  # ASF units converted right (1/0.45 inch)
    assert layout.frame_offset == 0 and len(layout.labels) == 41
    seg = dict(zip(layout.labels, layout.segments))
    assert seg["LTHI"] == "lfemur" and seg["RSHN"] == "rtibia" and seg["LUPA"] == "lhumerus"
    assert seg["LBWT"] == "root" and seg["RFHD"] in ("head", "upperneck", "lowerneck")
    rendered = render(layout, walk_pose)
    truth = walk.positions[:, [walk.names.index(lab) for lab in layout.labels]]
    assert rms(rendered.positions[cut:], truth[cut:]) < 25.0  # mm
    assert max(layout.residual_mm.values()) < 40.0


def test_rendering_follows_bone_lengths(walk, walk_pose, data):
    layout = fit_layout(walk, walk_pose)
    other = pose_from_amc(data / "amc/cmu/01.asf", data / "amc/cmu/01_01.amc")
    take = render(layout, other)
    assert take.labels == layout.labels and take.rate == 120 and take.n_frames == other.n_frames
    assert not np.isnan(take.positions).any()
    # a thigh marker stays at the fitted offset scaled by the new femur's length
    i = layout.labels.index("LTHI")
    s = other.names.index("lfemur")
    ratio = other.lengths[s] / layout.segment_lengths["lfemur"]
    local = np.einsum("fji,fj->fi", other.rotations[:, s],
                      (take.positions[:, i] - layout.translation) @ layout.rotation / layout.scale - other.origins[:, s])
    np.testing.assert_allclose(local, np.broadcast_to(layout.offsets[i] * ratio, local.shape), atol=1e-6)


def test_bvh_layout_on_its_own_family(walk, data):
    pose = pose_from_bvh(data / "bvh/cmu/daz/02_01.bvh", "cm")
    layout = fit_layout(walk, pose, frames=slice(20, None))
    assert 0.95 < layout.scale < 1.1  # the Daz release is in cm
    assert np.sqrt(np.mean(np.square(list(layout.residual_mm.values())))) < 35.0
    other = pose_from_bvh(data / "bvh/cmu/daz/05_01.bvh", "cm")
    take = render(layout, other)
    assert take.n_frames == other.n_frames and not np.isnan(take.positions).any()


def test_shipped_layouts_load(walk):
    from mocapfill.shipped import layout as layout_file, shipped_file

    for name in ("cmu41-asf", "cmu41-daz"):
        layout = load_layout(shipped_file(layout_file(name)))
        assert set(layout.labels) == set(walk.names)


def test_layout_save_load_round_trip(walk, walk_pose, tmp_path):
    layout = fit_layout(walk, walk_pose)
    save_layout(layout, tmp_path / "l.json")
    back = load_layout(tmp_path / "l.json")
    np.testing.assert_allclose(render(back, walk_pose).positions, render(layout, walk_pose).positions, atol=1e-3)


def test_umeyama_recovers_a_similarity():
    rng = np.random.default_rng(0)
    pts = rng.normal(size=(50, 3))
    q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    q *= np.sign(np.linalg.det(q))
    rot, s, t = umeyama(pts, 1.7 * pts @ q.T + [1, 2, 3])
    np.testing.assert_allclose(rot, q, atol=1e-9)
    assert s == pytest.approx(1.7) and np.allclose(t, [1, 2, 3])


def test_mirror_swaps_sides(walk):
    assert mirrored_label("Male:LFHD") == "Male:RFHD" and mirrored_label("C7") == "C7" and mirrored_label("STRN") == "STRN"
    m = mirror(walk, lateral=0)
    i, j = walk.labels.index(next(lab for lab in walk.labels if lab.endswith("LFHD"))), \
        walk.labels.index(next(lab for lab in walk.labels if lab.endswith("RFHD")))
    np.testing.assert_allclose(m.positions[:, i, 0], -walk.positions[:, j, 0])
    np.testing.assert_allclose(m.positions[:, i, 1:], walk.positions[:, j, 1:])
    np.testing.assert_array_equal(mirror(m, lateral=0).positions, walk.positions)


def test_augment_keeps_the_body_rigid_enough(walk):
    rng = np.random.default_rng(1)
    out = augment(walk, rng, Augmentation(mirror=0.0, scale=0.0, jitter_mm=0.0))
    # a rotation about the vertical: heights kept, distances kept
    np.testing.assert_allclose(out.positions[..., 2], walk.positions[..., 2], atol=1e-6)
    d0 = np.linalg.norm(walk.positions[:, 0] - walk.positions[:, 5], axis=1)
    d1 = np.linalg.norm(out.positions[:, 0] - out.positions[:, 5], axis=1)
    np.testing.assert_allclose(d1, d0, atol=1e-6)
    scaled = augment(walk, np.random.default_rng(2), Augmentation(rotate=False, mirror=0.0, scale=0.1, jitter_mm=0))
    ratio = np.linalg.norm(scaled.positions[:, 0] - scaled.positions[:, 5], axis=1) / d0
    assert np.allclose(ratio, ratio[0]) and 0.9 <= ratio[0] <= 1.1 and ratio[0] != 1.0
    a = augment(walk, np.random.default_rng(3))
    b = augment(walk, np.random.default_rng(3))
    np.testing.assert_array_equal(a.positions, b.positions)  # seeded


def test_synth_cli_fit_and_render(data, tmp_path, capsys):
    d = data
    layout = tmp_path / "layout.json"
    assert main(["synth", "fit", "--c3d", str(d / "c3d/cmu41/02_01.c3d"), "--asf", str(d / "amc/cmu/02.asf"),
                 "--amc", str(d / "amc/cmu/02_01.amc"), "--first", "0.6", "-o", str(layout)]) == 0
    out = capsys.readouterr().out
    assert "held-out frames" in out and "LTHI" in out and "fit residual RMS" in out
    take = tmp_path / "rendered.c3d"
    assert main(["synth", "render", str(layout), "--asf", str(d / "amc/cmu/03.asf"), "--amc",
                 str(d / "amc/cmu/03_01.amc"), "-o", str(take)]) == 0
    m = read_motion(take)
    assert m.n_points == 41 and m.rate == 120 and not m.missing.any()
    assert main(["synth", "render", "cmu41-daz", "--bvh", str(d / "bvh/cmu/daz/05_01.bvh"), "-o",
                 str(tmp_path / "daz.c3d"), "--augment"]) == 0
    assert main(["synth", "render", str(layout), "-o", str(tmp_path / "x.c3d")]) == 2
    assert "--asf" in capsys.readouterr().err
