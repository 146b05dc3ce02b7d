"""The wheel stands alone (issue #43).

``python -m build`` makes the sdist and, from it, the wheel. The wheel carries every file of
``src/mocapfill`` (the shipped models, the marker layouts, the sample take, the report's assets)
and complete metadata. Installed into a fresh virtual environment that has nothing else from the
repository (PyTorch pinned to the CPU build 2.13.0 first, as scripts/setup does; no
PYTHONPATH, no user site-packages, no editable install), and run from a folder outside the
repository, ``mocapfill fill`` fills a real take (CMU 02_01 with gaps cut in, so that both shipped
networks run) with the default fill, writes its report, and fills it online.

The whole module takes about two minutes, most of it pip installing PyTorch, SciPy and
Matplotlib into the new environment. Where PyTorch cannot be installed there (no package index),
the tests fail where ``MOCAPFILL_REQUIRE_WHEEL`` is set (``.ci/run`` sets it) and are skipped
elsewhere, saying why; any later failure fails everywhere."""

from __future__ import annotations

import importlib.util
import json
import os
import re
import subprocess
import sys
import tarfile
import zipfile
from email.parser import Parser
from pathlib import Path

import numpy as np
import pytest

from mocapfill import read_motion
from mocapfill.corruption import apply_mask, random_gaps
from mocapfill.io import write_motion

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "src" / "mocapfill"
ASSETS = PACKAGE / "report" / "assets"
#: the PyTorch that scripts/setup installs first (the CPU build on the README's and CI's path)
TORCH = "torch==2.13.0"


def package_files() -> set[str]:
    """Every file of the package in the source tree, as the wheel names it (no byte code)."""
    return {p.relative_to(PACKAGE.parent).as_posix() for p in PACKAGE.rglob("*")
            if p.is_file() and "__pycache__" not in p.parts and p.suffix != ".pyc"}


def clean_env(venv: Path | None = None) -> dict[str, str]:
    """The environment without anything that points Python at the repository: no PYTHON*
    variable (PYTHONPATH, PYTHONHOME, ...), no active virtual environment, no user site-packages.
    pip's own settings (PIP_*) stay: the new environment installs from where scripts/setup does."""
    env = {k: v for k, v in os.environ.items()
           if not k.startswith("PYTHON") and k not in ("VIRTUAL_ENV", "CONDA_PREFIX", "__PYVENV_LAUNCHER__")}
    env["PYTHONNOUSERSITE"] = "1"
    if venv is not None:
        env["VIRTUAL_ENV"] = str(venv)
        env["PATH"] = f"{venv / 'bin'}{os.pathsep}{env.get('PATH', '')}"
    return env


def run(args, cwd: Path, venv: Path | None = None, timeout: float = 600) -> subprocess.CompletedProcess:
    return subprocess.run([str(a) for a in args], cwd=cwd, env=clean_env(venv), capture_output=True,
                          text=True, timeout=timeout, stdin=subprocess.DEVNULL)


def check(proc: subprocess.CompletedProcess, what: str) -> str:
    """``proc``'s output, or the test fails showing its exit code and the end of its output."""
    if proc.returncode != 0:
        pytest.fail(f"{what} failed ({proc.returncode}):\n{proc.stdout[-4000:]}\n{proc.stderr[-4000:]}")
    return proc.stdout


def unavailable(message: str) -> None:
    if os.environ.get("MOCAPFILL_REQUIRE_WHEEL"):
        pytest.fail(message)
    pytest.skip(message)


@pytest.fixture(scope="module")
def venv(tmp_path_factory) -> Path:
    """A fresh virtual environment outside the repository with the pinned PyTorch alone."""
    home = tmp_path_factory.mktemp("wheel-venv")
    venv = home / "venv"
    check(run([sys.executable, "-m", "venv", venv], cwd=home), "python -m venv")
    proc = run([venv / "bin/python", "-m", "pip", "install", "-q", "--disable-pip-version-check", TORCH], cwd=home)
    if proc.returncode != 0:
        unavailable(f"pip install {TORCH} into a fresh environment failed (no package index?):\n"
                    f"{proc.stderr[-2000:]}")
    return venv


@pytest.fixture(scope="module")
def dist(venv, tmp_path_factory) -> Path:
    """``python -m build``: the sdist, and the wheel built from it (after ``venv``, which says
    whether packages can be had: the build installs setuptools into its own environment)."""
    if importlib.util.find_spec("build") is None:
        unavailable("the build package is not installed (pip install -e '.[test]')")
    out = tmp_path_factory.mktemp("dist")
    check(run([sys.executable, "-m", "build", "--outdir", out, ROOT], cwd=out), "python -m build")
    return out


def only(folder: Path, pattern: str) -> Path:
    found = sorted(folder.glob(pattern))
    assert len(found) == 1, f"{pattern} in {folder}: {[p.name for p in found]}"
    return found[0]


@pytest.fixture(scope="module")
def installed(venv, dist) -> Path:
    """The fresh environment with the wheel installed, and nothing else from the repository."""
    wheel = only(dist, "mocapfill-*.whl")
    check(run([venv / "bin/python", "-m", "pip", "install", "-q", "--disable-pip-version-check", wheel],
              cwd=dist), "pip install the wheel")
    return venv


@pytest.fixture(scope="module")
def take(data, tmp_path_factory):
    """A folder outside the repository holding a real take with gaps (CMU 02_01, 41 markers, the
    networks' marker set; 10 % of its samples cut in gaps of about 20 frames), and its truth."""
    work = tmp_path_factory.mktemp("wheel-run")
    truth = read_motion(data / "c3d/cmu41/02_01.c3d")
    mask = random_gaps(truth.n_frames, truth.n_points, 0.1, np.random.default_rng(1), mean_length=20, sd_length=8)
    write_motion(truth.with_positions(apply_mask(truth.positions, mask)), work / "take.c3d")
    return work, truth, mask


def test_the_wheel_carries_every_file_of_the_package(dist):
    wheel = only(dist, "mocapfill-*-py3-none-any.whl")
    names = set(zipfile.ZipFile(wheel).namelist())
    missing = package_files() - names
    assert not missing, f"the wheel lacks {sorted(missing)} (pyproject.toml's package-data)"
    for shipped in ("data/models/blend.json", "data/models/online-blend.json", "data/models/uncertainty.json",
                    "data/models/lstm-cmu41.pt", "data/models/bidir-cmu41.pt", "data/sample_jumpturn.c3d",
                    "data/layouts/cmu41-asf.json", "report/assets/player.js", "report/assets/report.css",
                    "report/assets/report.html"):
        assert f"mocapfill/{shipped}" in names
    assert not [n for n in names if n.endswith(".pyc") or "__pycache__" in n]


def test_the_sdist_carries_every_file_of_the_package_and_the_licence(dist):
    sdist = only(dist, "mocapfill-*.tar.gz")
    with tarfile.open(sdist) as tar:
        names = {n.split("/", 1)[1] for n in tar.getnames() if "/" in n}
    missing = {f"src/{n}" for n in package_files()} - names
    assert not missing, f"the sdist lacks {sorted(missing)}"
    assert {"LICENSE", "README.md", "pyproject.toml"} <= names


def test_the_metadata_is_complete(dist):
    wheel = zipfile.ZipFile(only(dist, "mocapfill-*.whl"))
    info = next(n.split("/")[0] for n in wheel.namelist() if n.endswith(".dist-info/METADATA"))
    meta = Parser().parsestr(wheel.read(f"{info}/METADATA").decode())
    assert meta["License-Expression"] == "Apache-2.0"
    assert meta.get_all("License-File") == ["LICENSE"]
    licence = wheel.read(f"{info}/licenses/LICENSE").decode()
    assert "Apache License" in licence and "Version 2.0, January 2004" in licence
    assert meta["Author"] == "mocapfill developers"
    assert meta["Requires-Python"] == ">=3.10" and meta["Keywords"]
    classifiers = set(meta.get_all("Classifier"))
    assert {"Intended Audience :: Science/Research", "Topic :: Scientific/Engineering",
            "Programming Language :: Python :: 3.11"} <= classifiers
    assert any(c.startswith("Development Status :: ") for c in classifiers)
    assert not any(c.startswith("License :: ") for c in classifiers)  # the expression says it
    assert meta["Description-Content-Type"] == "text/markdown" and "# mocapfill" in meta.get_payload()
    # every dependency of the install itself bounded on both sides; PyTorch any 2.x from 2.1
    requires = [r for r in meta.get_all("Requires-Dist") if "extra ==" not in r]
    assert {re.match(r"[\w-]+", r).group() for r in requires} == {
        "numpy", "scipy", "ezc3d", "matplotlib", "tqdm", "threadpoolctl", "torch"}
    for r in requires:
        assert ">=" in r and "<" in r.replace("<=", ""), r
    assert "torch<3,>=2.1" in requires
    entry = wheel.read(f"{info}/entry_points.txt").decode()
    assert "mocapfill = mocapfill.cli.entry:run" in entry


def test_the_installed_package_is_the_wheel_alone(installed, take):
    """The environment's mocapfill is the wheel's, its shipped files its own, its PyTorch the
    pinned CPU build, its dependencies consistent; the repository is nowhere on its path."""
    work, _, _ = take
    script = ("import json, sys, torch, mocapfill, mocapfill.shipped as s\n"
              "names = [s.BLEND, s.ONLINE_BLEND, s.UNCERTAINTY, s.LSTM, s.BIDIR, s.SAMPLE, s.layout('cmu41-asf')]\n"
              "print(json.dumps({'module': mocapfill.__file__, 'path': sys.path, 'torch': torch.__version__,\n"
              "                  'shipped': [str(s.shipped_file(n)) for n in names]}))\n")
    out = json.loads(check(run([installed / "bin/python", "-c", script], cwd=work, venv=installed), "python -c"))
    site = str(installed)
    assert out["module"].startswith(site), out["module"]
    assert all(p.startswith(site) for p in out["shipped"]), out["shipped"]
    assert not [p for p in out["path"] if p and Path(p).resolve().is_relative_to(ROOT)], out["path"]
    assert out["torch"] == "2.13.0+cpu"
    check(run([installed / "bin/python", "-m", "pip", "check", "--disable-pip-version-check"], cwd=work, venv=installed),
          "pip check")
    version = check(run([installed / "bin/mocapfill", "--version"], cwd=work, venv=installed), "mocapfill --version")
    assert "0.1.0" in version


def filled_take(path: Path, truth, mask, bound_mm: float) -> None:
    """``path`` reads back (with ezc3d itself and with mocapfill), keeps every observed sample,
    and has every gap filled but those at the take's ends, within ``bound_mm`` of the truth (3D
    RMSE; on this take the default fill lands at 4.8 mm, the online default at 12.6)."""
    import ezc3d

    c3d = ezc3d.c3d(str(path))
    assert c3d["data"]["points"].shape[1:] == (truth.n_points, truth.n_frames)
    filled = read_motion(path)
    np.testing.assert_array_equal(filled.positions[~mask], truth.positions[~mask].astype(np.float32))
    assert not (filled.missing & ~mask).any()
    inner = mask & ~filled.missing
    assert inner.sum() > 0.9 * mask.sum()
    err = np.sqrt(np.mean(np.sum((filled.positions[inner] - truth.positions[inner]) ** 2, axis=-1)))
    assert err < bound_mm, err


def test_default_fill(installed, take):
    work, truth, mask = take
    out = check(run([installed / "bin/mocapfill", "fill", "take.c3d", "-o", "filled.c3d"], cwd=work, venv=installed),
                "mocapfill fill")
    assert "auto filled" in out
    # both shipped networks loaded from the wheel and ran, with the shipped blend
    assert "  network: used" in out and "  gap network: used" in out and "blend: " in out
    filled_take(work / "filled.c3d", truth, mask, bound_mm=10.0)


def test_report(installed, take):
    work, truth, mask = take
    check(run([installed / "bin/mocapfill", "fill", "take.c3d", "-o", "reported.c3d", "--report", "report.html",
               "--uncertainty", "sigma.csv"], cwd=work, venv=installed), "mocapfill fill --report")
    filled_take(work / "reported.c3d", truth, mask, bound_mm=10.0)
    page = (work / "report.html").read_text(encoding="utf-8")
    assert page.startswith("<!DOCTYPE html>")
    # the page's style and script inline, as the package holds them; nothing left to fetch
    for asset in ("report.css", "player.js"):
        assert (ASSETS / asset).read_text(encoding="utf-8") in page, f"{asset} is not inline in the report"
    assert not re.search(r"\$(title|subtitle|version|style|data|script)\b", page)
    assert not re.search(r"<script[^>]*\bsrc=|<link\b", page)
    data = re.search(r'<script id="mocapfill-data" type="application/json">(.*?)</script>', page, re.S)
    assert data is not None
    packed = json.loads(data.group(1))
    assert packed["frames"] == truth.n_frames
    sigma = [line for line in (work / "sigma.csv").read_text().splitlines() if not line.startswith("#")]
    assert sigma[0].startswith("frame,") and len(sigma) > 1  # σ from the shipped uncertainty model


def test_online(installed, take):
    work, truth, mask = take
    out = check(run([installed / "bin/mocapfill", "fill", "take.c3d", "-o", "online.c3d", "--online"],
                    cwd=work, venv=installed), "mocapfill fill --online")
    assert "online filled" in out and "  network: used" in out
    filled_take(work / "online.c3d", truth, mask, bound_mm=25.0)
