"""BVH and ASF/AMC become joint positions; checked against the paired real marker takes."""

import numpy as np
import pytest

from mocapfill import MotionFileError, read_motion


def kabsch_residual(P, Q):
    """Mean distance left after the best rotation and translation of P onto Q."""
    pc, qc = P.mean(0), Q.mean(0)
    U, S, Vt = np.linalg.svd((P - pc).T @ (Q - qc))
    d = np.sign(np.linalg.det(Vt.T @ U.T))
    R = Vt.T @ np.diag([1, 1, d]) @ U.T
    return np.linalg.norm((P - pc) @ R.T + qc - Q, axis=1).mean()


@pytest.mark.parametrize("c3d,amc", [
    ("c3d/cmu41/02_01.c3d", "amc/cmu/02_01.amc"),
    ("c3d/hdm05/HDM_dg_06-03_03_120.c3d", "amc/other/HDM_dg_06-03_03_120.amc"),
])
def test_amc_root_follows_the_pelvis_markers_of_the_same_take(data, c3d, amc):
    """Same take as markers and as skeleton: the FK root, in mm, moves with the pelvis markers
    up to a fixed rotation of axes; a wrong unit or FK would leave centimetres, not millimetres."""
    markers = read_motion(data / c3d)
    joints = read_motion(data / amc)
    assert joints.n_frames == markers.n_frames and joints.units == "mm"
    pelvis = markers.positions[:, markers.index_of(["LFWT", "RFWT", "LBWT", "RBWT"])].mean(axis=1)
    assert kabsch_residual(joints.positions[:, 0], pelvis) < 15.0


def test_amc_bones_keep_their_length(data):
    m = read_motion(data / "amc/cmu/02_01.amc")
    knee, ankle = m.index_of(["lfemur", "ltibia"])
    d = np.linalg.norm(m.positions[:, knee] - m.positions[:, ankle], axis=1)
    # ltibia: length 7.28717 ASF units in 02.asf, at ':units length 0.45' (ASF units per inch)
    np.testing.assert_allclose(d, 7.28717 / 0.45 * 25.4, rtol=1e-6)


@pytest.mark.parametrize("rel", ["bvh/cmu/daz/02_01.bvh", "bvh/cmu/motionbuilder/01_01.bvh", "bvh/cmu/3dsmax/131_01.bvh",
                                 "bvh/cmu/other/102_01cc.bvh"])
def test_bvh_forward_kinematics_is_rigid(data, manifest, rel):
    m = read_motion(data / rel)
    row = manifest[rel]
    assert m.n_frames == int(row["frames"]) and m.n_points == int(row["markers_or_joints"])
    assert m.rate == pytest.approx(float(row["fps"]), rel=1e-3)
    from mocapfill.io.bvh import _tokens, parse_hierarchy
    from mocapfill.io.text import read_text_lines

    lines = read_text_lines(data / rel)
    end = lines.index("MOTION") if "MOTION" in lines else [l.strip() for l in lines].index("MOTION")
    joints = parse_hierarchy(data / rel, _tokens(data / rel, lines, 1, end))
    for j, joint in enumerate(joints):
        if joint.parent < 0 or any(c.lower().endswith("position") for c in joint.channels):
            continue
        d = np.linalg.norm(m.positions[:, j] - m.positions[:, joint.parent], axis=1)
        np.testing.assert_allclose(d, np.linalg.norm(joint.offset), rtol=1e-6, atol=1e-6)


def test_bvh_daz_walk_matches_the_marker_take(data):
    """02_01 as BVH (cm) and as markers (mm): the hip joint moves with the pelvis markers."""
    bvh = read_motion(data / "bvh/cmu/daz/02_01.bvh").in_units("mm")
    markers = read_motion(data / "c3d/cmu41/02_01.c3d")
    n = min(bvh.n_frames, markers.n_frames)
    pelvis = markers.positions[:n, markers.index_of(["LFWT", "RFWT", "LBWT", "RBWT"])].mean(axis=1)
    hip = bvh.positions[:n, bvh.index_of(["hip"])[0]]
    best = min(kabsch_residual(hip[s:], pelvis[: n - s]) for s in range(0, 3))
    assert best < 40.0


def test_amc_without_skeleton_is_a_clear_error(data, tmp_path):
    p = tmp_path / "x_01.amc"
    p.write_bytes((data / "amc/cmu/02_01.amc").read_bytes())
    with pytest.raises(MotionFileError, match="ASF"):
        read_motion(p)
