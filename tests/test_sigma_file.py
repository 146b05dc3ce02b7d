"""The uncertainty (σ) file against files it was not written for: ``mocapfill report
--uncertainty`` refuses, in one line naming the σ file and with no report written, a σ file of
another take, one without the take's fingerprint, and every row the writer would not write."""

from __future__ import annotations

import numpy as np
import pytest

from mocapfill import read_motion
from mocapfill.cli.main import main
from mocapfill.corruption import apply_mask
from mocapfill.methods import METHOD_NAMES
from mocapfill.ensemble.config import CONFIG
from mocapfill.ensemble.online_model import MEMBERS
from mocapfill.io import write_motion
from mocapfill.report.sigma_csv import MAGIC, read_sigma_csv


def gappy_take(data, path, seed: int):
    """400 frames of a real take with a few gaps (where, by ``seed``), written to ``path``."""
    take = read_motion(data / "c3d/cmu41/02_01.c3d").frames(0, 400)
    rng = np.random.default_rng(seed)
    mask = np.zeros(take.missing.shape, bool)
    for point in rng.choice(take.n_points, 5, replace=False):
        start = int(rng.integers(20, 350))
        mask[start:start + 25, point] = True
    write_motion(take.with_positions(apply_mask(take.positions, mask)), path)
    return path


@pytest.fixture(scope="module")
def fills(data, tmp_path_factory):
    """Two takes of the same labels and length (gaps in other places), each filled with its σ
    file: (folder, take A, A filled, A's σ file, B's σ file)."""
    d = tmp_path_factory.mktemp("sigma")
    for name, seed in (("a", 1), ("b", 2)):
        take = gappy_take(data, d / f"{name}.c3d", seed)
        assert main(["fill", str(take), "-o", str(d / f"{name}-filled.c3d"), "--uncertainty",
                     str(d / f"{name}-sigma.csv"), "-q"]) == 0
    return d, d / "a.c3d", d / "a-filled.c3d", d / "a-sigma.csv", d / "b-sigma.csv"


def refused(fills, sigma, capsys) -> str:
    """Run report with ``sigma``: exit 2, one line naming the σ file, no report; the line."""
    d, take, filled, _, _ = fills
    out = d / "report.html"
    capsys.readouterr()
    assert main(["report", str(take), str(filled), "-o", str(out), "--uncertainty", str(sigma)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and str(sigma) in err and len(err) < 500, err
    assert "Traceback" not in err and not out.exists()
    return err


def test_the_sigma_file_names_its_take_and_reads_back(fills):
    d, take, filled, sigma, _ = fills
    first = sigma.read_text(encoding="utf-8").splitlines()[0]
    original = read_motion(take)
    assert first == f"{MAGIC}{original.fingerprint()}"
    s = read_sigma_csv(sigma, original)
    assert (s.source >= 0).sum() == (original.missing & ~read_motion(filled).missing).sum() > 0
    assert main(["report", str(take), str(filled), "-o", str(d / "ok.html"), "--uncertainty", str(sigma)]) == 0
    # the filled take is not the take the σ file describes: the fingerprint is the original's
    assert read_motion(filled).fingerprint() != original.fingerprint()


def test_every_name_a_fill_gives_is_one_the_file_may_hold():
    assert set(CONFIG.members) <= METHOD_NAMES and set(MEMBERS) <= METHOD_NAMES
    assert {"auto", "hold", "spline", "bidir"} <= METHOD_NAMES


def test_another_takes_sigma_file_is_refused(fills, capsys):
    _, take, _, _, other = fills
    err = refused(fills, other, capsys)
    assert "another take" in err and str(take) in err


def test_a_sigma_file_without_a_fingerprint_is_refused(fills, tmp_path, capsys):
    lines = fills[3].read_text(encoding="utf-8").splitlines(keepends=True)
    bad = tmp_path / "old.csv"
    bad.write_text("".join(lines[1:]), encoding="utf-8")  # as mocapfill wrote it before the fingerprint
    assert "no take fingerprint" in refused(fills, bad, capsys)
    bad.write_text(lines[0].replace("take=", "take=0") + "".join(lines[1:]), encoding="utf-8")
    assert "no take fingerprint" in refused(fills, bad, capsys)


def edit_row(text: str, field: int, value: str) -> str:
    """The σ file ``text`` with its first row's ``field`` (0: frame ... 3: method) set to ``value``."""
    lines = text.splitlines(keepends=True)
    row = lines[2].rstrip("\n").split(",")
    row[field] = value
    lines[2] = ",".join(row) + "\n"
    return "".join(lines)


BAD_ROWS = {
    # csv.Error: a field over the csv module's limit (131 072 characters), a stray quote
    "huge field": (lambda t: edit_row(t, 1, '"' + "M" * 200_000 + '"'), "not CSV"),
    "stray quote": (lambda t: edit_row(t, 1, '"LF"WT'), "not CSV"),
    "NUL": (lambda t: edit_row(t, 3, "spl\0ine"), "NUL"),
    "unknown method": (lambda t: edit_row(t, 3, "<script>alert(1)</script>"), "method"),
    "long method": (lambda t: edit_row(t, 3, "x" * 100_000), "method"),
    "nan sigma": (lambda t: edit_row(t, 2, "nan"), "sigma_mm"),
    "inf sigma": (lambda t: edit_row(t, 2, "inf"), "sigma_mm"),
    "huge sigma": (lambda t: edit_row(t, 2, "1e400"), "sigma_mm"),
    "negative sigma": (lambda t: edit_row(t, 2, "-1.5"), "sigma_mm"),
    "fractional frame": (lambda t: edit_row(t, 0, "150.5"), "whole number"),
    "spaced frame": (lambda t: edit_row(t, 0, " 150"), "whole number"),
    "underscored frame": (lambda t: edit_row(t, 0, "1_50"), "whole number"),
    "other digits": (lambda t: edit_row(t, 0, "\u0661\u0665\u0660"), "whole number"),
    "frame outside": (lambda t: edit_row(t, 0, "100000"), "outside"),
    "duplicated row": (lambda t: t + t.splitlines(keepends=True)[2], "given twice"),
    "marker not in take": (lambda t: edit_row(t, 1, "NOSUCH"), "not in"),
    "short row": (lambda t: t + "1,LFWT\n", "fields"),
}


@pytest.mark.parametrize("case", list(BAD_ROWS))
def test_a_hostile_row_is_refused_in_one_line(fills, tmp_path, case, capsys):
    change, words = BAD_ROWS[case]
    bad = tmp_path / "bad.csv"
    bad.write_text(change(fills[3].read_text(encoding="utf-8")), encoding="utf-8")
    assert words in refused(fills, bad, capsys)


def test_tens_of_thousands_of_method_names_are_refused(fills, tmp_path, capsys):
    """Once an int16 overflow: each row its own method name."""
    text = fills[3].read_text(encoding="utf-8").splitlines(keepends=True)
    rows = [f"{f},{label},1.000,m{k}\n" for k, (f, label) in
            enumerate((f, label) for f in range(1, 401) for label in read_motion(fills[1]).labels)]
    bad = tmp_path / "many.csv"
    bad.write_text("".join(text[:2] + rows), encoding="utf-8")
    assert "method 'm0'" in refused(fills, bad, capsys)


def test_a_binary_file_is_refused(fills, tmp_path, capsys):
    bad = tmp_path / "binary.csv"
    bad.write_bytes(b"\xff\xfe\x00garbage" * 100)
    assert "cannot read" in refused(fills, bad, capsys)
