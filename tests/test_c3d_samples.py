"""Every C3D sample file (C3D.ORG, BTK, ezc3d test files) is read or refused in one line, and a
fill of each readable one changes nothing but the samples it filled."""

from __future__ import annotations

import numpy as np
import pytest

from mocapfill import read_motion, write_motion
from mocapfill.cli.main import main
from mocapfill.methods import get_method

# The two refusals, and why: both files hold fewer frames than their header announces.
REFUSED = {
    "c3d.org/sample27/kyowadengyo.c3d": "holds 145 of the 152 frames",
    "ezc3d-testFiles/Optotrak.c3d": "holds 29 of the 1149 frames",
}
# Read, with a note on what was odd about them.
NOTED = {
    "c3d.org/sample18/bad_parameter_section.c3d": "links backwards",
    "c3d.org/sample13/Dance.c3d": "parameters announce 500 frames",
    "c3d.org/sample13/golfswing.c3d": "parameters announce 515 frames",
}
# Files ezc3d 1.7 cannot open, or reads with the wrong frame layout (its analog sample count
# per frame disagrees with the header, so every frame after the first is shifted; mocapfill's
# layout fills these files' data sections to the byte and gives smooth trajectories).
EZC3D_CANNOT = {
    "btk_others/badParameterOffset.c3d", "btk_others/mocap36.c3d", "c3d.org/sample29/Facial-Sing.c3d",
    "c3d.org/sample18/bad_parameter_section.c3d", "c3d.org/sample22/BKINtechnologies.c3d",
    "c3d.org/sample13/Dance.c3d", "c3d.org/sample13/golfswing.c3d",
    "c3d.org/sample01/Eb015si.c3d", "c3d.org/sample01/Eb015sr.c3d", "c3d.org/sample02/sgi_int.c3d",
    "c3d.org/sample02/sgi_real.c3d", "c3d.org/sample06/MACsample.c3d",
}
EZC3D_MISREADS = {
    "btk_others/561xxa01_anonym.C3D", "c3d.org/sample11/evart.c3d", "c3d.org/sample28/dynamic.C3D",
    "c3d.org/sample28/standing.C3D", "c3d.org/sample28/type1.C3D", "c3d.org/sample20/phasespace_sample.c3d",
}


def sample_files(data):
    root = data / "c3d/samples"
    files = sorted(p for p in root.rglob("*") if p.suffix.lower() == ".c3d")
    assert len(files) >= 100
    return root, files


def test_every_sample_is_read_or_refused_in_one_line(data, capsys):
    root, files = sample_files(data)
    outcome = {}
    for path in files:
        rel = path.relative_to(root).as_posix()
        code = main(["info", str(path)])
        out, err = capsys.readouterr()
        assert code in (0, 2) and "Traceback" not in err, rel
        if code == 2:
            assert len(err.strip().splitlines()) == 1 and path.name in err, rel
            outcome[rel] = err.strip()
        else:
            outcome[rel] = out
    refused = {rel for rel, text in outcome.items() if text.startswith("mocapfill: error")}
    assert refused == set(REFUSED)
    for rel, why in REFUSED.items():
        assert why in outcome[rel]
    for rel, why in NOTED.items():
        assert why in outcome[rel], rel
    for rel in ("c3d.org/sample01/Eb015si.c3d", "c3d.org/sample02/sgi_real.c3d", "c3d.org/sample02/dec_int.c3d"):
        assert "frames" in outcome[rel]


def test_reader_agrees_with_ezc3d_where_ezc3d_reads_right(data):
    import ezc3d

    root, files = sample_files(data)
    compared = 0
    for path in files:
        rel = path.relative_to(root).as_posix()
        if rel in REFUSED or rel in EZC3D_CANNOT or rel in EZC3D_MISREADS:
            continue
        m = read_motion(path)
        c = ezc3d.c3d(str(path))
        pts = np.transpose(np.asarray(c["data"]["points"][:3], dtype=float), (2, 1, 0))
        if m.n_points == 0:
            assert pts.shape[1] == 0, rel
            continue
        res = np.asarray(c["data"]["meta_points"]["residuals"])[0].T
        missing = (res < 0) | ~np.isfinite(pts).all(axis=2) | (pts == 0).all(axis=2)
        np.testing.assert_array_equal(m.missing, missing, err_msg=rel)
        np.testing.assert_allclose(m.positions[~m.missing], pts[~missing], rtol=1e-6, atol=1e-6, err_msg=rel)
        assert m.rate == pytest.approx(float(c["parameters"]["POINT"]["RATE"]["value"][0])), rel
        compared += 1
    assert compared >= 80


def test_ezc3d_misreads_are_layouts_that_fit_the_file(data):
    """Where ezc3d and mocapfill disagree, mocapfill's frames fill the data section exactly
    (up to the 512-byte block padding) and its trajectories move like bodies do."""
    root, _ = sample_files(data)
    for rel in EZC3D_MISREADS:
        m = read_motion(root / rel)
        layout = m.source.layout
        size = (root / rel).stat().st_size
        assert 0 <= size - layout.end < 512, rel
        step = np.nanmedian(np.linalg.norm(np.diff(m.in_units("mm").positions, axis=0), axis=2))
        assert step < 50, rel  # mm per frame


def test_fill_of_every_readable_sample_keeps_everything_else(data, tmp_path):
    from test_io_c3d import assert_bytes_differ_only_at, cut_gaps

    root, files = sample_files(data)
    filled_files = 0
    for i, path in enumerate(files):
        rel = path.relative_to(root).as_posix()
        if rel in REFUSED:
            continue
        truth = read_motion(path)
        src_bytes = path.read_bytes()
        if truth.fillable.any() and truth.n_frames > 2:
            corrupted, mask = cut_gaps(truth, seed=i, rate=0.05)
        else:
            corrupted, mask = truth, np.zeros(truth.missing.shape, dtype=bool)
        result = get_method("linear").fit_transform(corrupted)
        out = tmp_path / f"{i}.c3d"
        notes = write_motion(result.motion, out, inputs=(path,))
        assert path.read_bytes() == src_bytes, rel  # the input is never modified
        assert_bytes_differ_only_at(src_bytes, out.read_bytes(), truth.source.layout, mask | truth.missing)
        back = read_motion(out)
        assert back.labels == truth.labels and back.kinds == truth.kinds, rel
        observed = ~corrupted.missing
        np.testing.assert_array_equal(back.positions[observed], corrupted.positions[observed], err_msg=rel)
        kept = result.filled & ~back.missing
        if not any("outside the range" in n for n in notes):
            assert kept.sum() == result.filled.sum(), rel
        filled_files += bool(result.n_filled)
        out.unlink()
    assert filled_files >= 80


def test_integer_overflow_of_a_fill_is_left_missing_and_said(data, tmp_path):
    src = data / "c3d/samples/c3d.org/sample01/Eb015pi.c3d"
    m = read_motion(src)
    p = int(np.flatnonzero(m.fillable)[0])
    pos = m.positions.copy()
    pos[10:12, p] = 1e7  # beyond 32767 x scale
    notes = write_motion(m.with_positions(pos), tmp_path / "o.c3d")
    assert any("outside the range" in n for n in notes)
    assert read_motion(tmp_path / "o.c3d").missing[10:12, p].all()
