"""mocapfill in a notebook (issue #43, item 5): ``mocapfill.read`` and ``mocapfill.fill``, a take
as xarray (pyomeca's ``Markers`` layout) and pandas, a fill's result shown inline with its gap
timeline, and docs/guide/notebook.ipynb run from start to end."""

from __future__ import annotations

import dataclasses
import html
import inspect
import os
import xml.etree.ElementTree as ET
from pathlib import Path

import ezc3d
import nbformat
import numpy as np
import pytest
from ipykernel.kernelspec import write_kernel_spec
from jupyter_client.kernelspec import KernelSpecManager
from jupyter_client.manager import KernelManager
from nbclient import NotebookClient

import mocapfill
from mocapfill.cli.main import main
from mocapfill.corruption import apply_mask, long_gap, random_gaps
from mocapfill.io import write_motion
from mocapfill.motion import Motion
from mocapfill.tasks.settings import FillSettings, SettingsError

ROOT = Path(__file__).resolve().parents[1]
NOTEBOOK = ROOT / "docs" / "guide" / "notebook.ipynb"


def gappy_take(data, tmp_path, frames=240):
    """A real CMU take with random gaps, a 0.5 s gap in mid-take and one at its start (which the
    fills leave by default), written to C3D: (the take with its gaps, its file)."""
    truth = mocapfill.read(data / "c3d/cmu41/02_01.c3d").frames(0, frames)
    mask = random_gaps(truth.n_frames, truth.n_points, 0.05, np.random.default_rng(7), mean_length=12, sd_length=4)
    mask |= long_gap(truth.n_frames, truth.n_points, truth.index_of(["LELB"]), start=100, length=60)
    mask |= long_gap(truth.n_frames, truth.n_points, truth.index_of(["RFHD"]), start=0, length=15)
    path = tmp_path / "gappy.c3d"
    write_motion(truth.with_positions(apply_mask(truth.positions, mask)), path)
    return mocapfill.read(path), path


def assert_same_take(a: Motion, b: Motion) -> None:
    np.testing.assert_array_equal(a.positions, b.positions)  # NaN where the other has NaN
    assert (a.labels, a.kinds, a.rate, a.units, a.first_frame) == (b.labels, b.kinds, b.rate, b.units, b.first_frame)
    assert a.fingerprint() == b.fingerprint()


# --- xarray and pandas ------------------------------------------------------------------------

def test_xarray_round_trip_is_exact_with_missing_samples_and_every_kind(data):
    # a Plug-in-Gait trial: real gaps, and points that are angles, forces, moments and powers
    take = mocapfill.read(data / "c3d/real-gaps/PiG_Motion3_FF.c3d")
    assert take.missing.any() and len(set(take.kinds)) > 2
    markers = take.to_xarray()
    assert np.isnan(markers.sel(axis=["x", "y", "z"]).values).any(axis=0).T.tolist() == take.missing.tolist()
    assert (markers.sel(axis="ones").values == 1).all()
    back = Motion.from_xarray(markers)
    assert_same_take(back, take)
    assert back.source is None  # the C3D's parameters stay with the take read from the file


def test_xarray_layout_is_pyomeca_markers_read_from_the_file(data):
    """What pyomeca's ``Markers.from_c3d`` makes of a file (pyomeca/io/read.py: ezc3d's points, its
    labels as channels, time from 0 at the rate, attrs first_frame, last_frame, rate, units)."""
    path = data / "c3d/cmu41/02_01.c3d"
    c3d = ezc3d.c3d(str(path))
    header = c3d["header"]["points"]
    markers = mocapfill.read(path).to_xarray()
    assert markers.name == "markers" and markers.dims == ("axis", "channel", "time")
    assert markers.axis.values.tolist() == ["x", "y", "z", "ones"]
    assert markers.channel.values.tolist() == c3d["parameters"]["POINT"]["LABELS"]["value"]
    np.testing.assert_array_equal(markers.values, c3d["data"]["points"])
    rate = header["frame_rate"]
    np.testing.assert_allclose(markers.time.values, np.arange(markers.sizes["time"]) / rate, rtol=0, atol=1e-12)
    assert markers.attrs == {"first_frame": header["first_frame"], "last_frame": header["last_frame"],
                             "rate": rate, "units": c3d["parameters"]["POINT"]["UNITS"]["value"][0]}


def test_a_slice_of_the_array_in_time_is_the_same_slice_of_the_take(data):
    take = mocapfill.read(data / "c3d/real-gaps/PiG_Motion3_FF.c3d")
    assert_same_take(Motion.from_xarray(take.to_xarray().isel(time=slice(40, 90))), take.frames(40, 90))
    # dims in another order, and the ones row dropped: still the take
    array = take.to_xarray().sel(axis=["z", "x", "y"]).transpose("time", "axis", "channel")
    assert_same_take(Motion.from_xarray(array), take)


def test_from_xarray_refuses_what_is_no_take(data):
    markers = mocapfill.read(data / "c3d/cmu41/02_01.c3d").frames(0, 10).to_xarray()
    with pytest.raises(ValueError, match="dims axis, channel and time"):
        Motion.from_xarray(markers.sel(axis="x"))
    with pytest.raises(ValueError, match="must name x, y and z"):
        Motion.from_xarray(markers.sel(axis=["x", "y"]))
    with pytest.raises(ValueError, match="no frame rate"):
        Motion.from_xarray(markers.assign_attrs(rate=None))
    with pytest.raises(ValueError, match="not one frame apart"):
        Motion.from_xarray(markers.isel(time=[0, 1, 5]))
    with pytest.raises(ValueError, match="no length unit"):
        Motion.from_xarray(markers.assign_attrs(units="furlongs"))
    metres = Motion.from_xarray(markers.assign_attrs(units="Meters"))  # the way files spell their units
    assert metres.units == "m"


def test_to_pandas_has_a_row_per_frame_and_a_column_per_marker_and_axis(data):
    take = mocapfill.read(data / "c3d/real-gaps/PiG_Motion3_FF.c3d")
    table = take.to_pandas()
    assert table.shape == (take.n_frames, 3 * take.n_points)
    assert list(table.columns.names) == ["marker", "axis"]
    assert table.columns.tolist() == [(label, axis) for label in take.labels for axis in "xyz"]
    assert table.index.name == "time"
    np.testing.assert_allclose(table.index.values, np.arange(take.n_frames) / take.rate, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(table.to_numpy().reshape(take.positions.shape), take.positions)
    assert table.attrs == {"rate": take.rate, "units": take.units, "first_frame": take.first_frame - 1}
    table.iloc[0, 0] = -1.0  # a copy: the take itself is never changed through the table
    assert take.positions[0, 0, 0] != -1.0
    # the xarray's time is the table's index
    np.testing.assert_array_equal(take.to_xarray().time.values, table.index.values)


# --- read and fill -----------------------------------------------------------------------------

def test_read_is_read_motion():
    assert mocapfill.read is mocapfill.read_motion
    assert {"read", "fill"} <= set(mocapfill.__all__) <= set(dir(mocapfill))


@pytest.mark.parametrize("options", [["--method", "linear"], ["--method", "spline", "--max-gap", "0.2", "--edges", "hold"],
                                     [], ["--online"]], ids=["linear", "spline", "auto", "online"])
def test_fill_gaps_of_a_path_and_of_a_take_is_the_command_lines_fill(data, tmp_path, options):
    take, path = gappy_take(data, tmp_path)
    out = tmp_path / "filled.trc"  # TRC keeps every number as it is
    assert main(["fill", str(path), "-o", str(out), "--jobs", "1", "-q", *options]) == 0
    filled_by_cli = mocapfill.read(out)
    kwargs = {"method": options[options.index("--method") + 1]} if "--method" in options else {}
    kwargs |= {"online": True} if "--online" in options else {}
    kwargs |= {"max_gap": 0.2, "edges": "hold"} if "--max-gap" in options else {}
    from_path = mocapfill.fill(path, jobs=1, **kwargs)
    from_take = mocapfill.fill(take, jobs=1, **kwargs)
    for result in (from_path, from_take):
        np.testing.assert_array_equal(result.motion.positions, filled_by_cli.positions)
        assert result.n_filled == int((take.missing & ~filled_by_cli.missing).sum()) > 0
    assert from_path.method == from_take.method == ("online" if "--online" in options else kwargs.get("method", "auto"))


def test_a_fill_by_the_shipped_model_says_so_as_the_command_line_does(data, tmp_path):
    """``mocapfill.fill(take, "lstm")`` without ``model`` uses the shipped LSTM: the result's notes
    say which (the command line prints them, once), and shows them in the notebook; naming a model
    says nothing of the shipped one."""
    from mocapfill.shipped import LSTM, shipped

    take, _ = gappy_take(data, tmp_path, frames=120)
    result = mocapfill.fill(take, "lstm")
    said = [note for note in result.notes if "shipped lstm-cmu41.pt" in note]
    assert said == ["model: the shipped lstm-cmu41.pt (no --model given; its card: lstm-cmu41.md beside it)"]
    assert ("note", said[0]) in result.summary_rows()
    assert result.method == "lstm" and result.n_filled > 0
    named = mocapfill.fill(take, "lstm", model=str(shipped(LSTM)))
    assert not any("shipped" in note for note in named.notes)
    np.testing.assert_array_equal(named.motion.positions, result.motion.positions)
    assert not any("shipped" in note for note in mocapfill.fill(take, "linear").notes)


def test_fill_gaps_takes_the_fill_settings_options():
    """Every option of ``FillSettings`` (what ``mocapfill fill`` builds the fill from) is an option
    of fill_gaps, with the same default: a new one must be added there too."""
    params = inspect.signature(mocapfill.fill).parameters
    fields = {f.name: f.default for f in dataclasses.fields(FillSettings)}
    assert set(params) - {"take"} == set(fields)
    assert {name: params[name].default for name in fields} == fields


def test_fill_gaps_refuses_options_that_do_not_go_together(data, tmp_path):
    take, path = gappy_take(data, tmp_path, frames=60)
    with pytest.raises(SettingsError, match="apply to --method auto"):
        mocapfill.fill(take, "linear", online=True)
    with pytest.raises(SettingsError, match="read already"):
        mocapfill.fill(take, "linear", units="cm")
    with pytest.raises(ValueError, match="unknown method"):
        mocapfill.fill(path, "nope")
    with pytest.raises(mocapfill.MotionFileError, match="no such file"):
        mocapfill.fill(tmp_path / "lost.c3d", "linear")


# --- a result in a notebook ---------------------------------------------------------------------

def timeline_bars(svg: str) -> list[int]:
    """The bars of each layer of the timeline SVG (matplotlib writes a collection as a group
    ``PolyCollection_N``, a path per polygon), in the order drawn: filled, then left."""
    root = ET.fromstring(svg)
    groups = [g for g in root.iter("{http://www.w3.org/2000/svg}g") if g.get("id", "").startswith("PolyCollection")]
    return [len(list(g.iter("{http://www.w3.org/2000/svg}path"))) for g in groups]


def test_a_result_shows_a_summary_and_the_gap_timeline_of_filled_and_left_gaps(data, tmp_path):
    take, path = gappy_take(data, tmp_path)
    result = mocapfill.fill(path, "linear", max_gap=0.3)
    assert result.left and result.n_filled  # the long gap and the start's are left
    page = result._repr_html_()
    assert page.startswith('<div class="mocapfill-fill-result"><table>')
    rows = dict(result.summary_rows())
    assert rows["take"] == "gappy.c3d" and rows["method"] == "linear"
    assert rows["frames"] == f"240 (2.00 s at 120 Hz, from frame {take.first_frame})"
    assert rows["filled"] == f"{result.n_filled} samples in {result.n_gaps_filled} gaps"
    assert rows["left"].startswith(f"{len(result.left)} gaps ({sum(lg.gap.length for lg in result.left)} samples): ")
    assert "longer than --max-gap" in rows["left"] and "at the take's start or end" in rows["left"]
    assert page.count("<tr>") == len(rows) and all(f">{html.escape(value)}</td>" in page for value in rows.values())
    svg = page[page.index("<svg"):page.index("</svg>") + len("</svg>")]
    left_mask = result.motion.missing & result.motion.fillable
    gapped = np.flatnonzero((result.filled | left_mask).any(axis=0))
    assert timeline_bars(svg) == [result.n_gaps_filled, int((np.diff(left_mask.astype(int), axis=0, prepend=0) == 1).sum())]
    assert all(f">{take.names[i]}<" in svg for i in gapped)  # a row per marker with a gap
    ungapped = [n for i, n in enumerate(take.names) if i not in set(gapped)]
    assert ungapped and not any(f">{n}<" in svg for n in ungapped)
    assert ">filled<" in svg and ">left<" in svg
    assert repr(result).startswith("<FillResult: linear on gappy.c3d, 240 frames at 120 Hz;") and "\n" not in repr(result)


def test_a_result_with_sigma_shows_it(data, tmp_path):
    take, path = gappy_take(data, tmp_path, frames=120)
    result = mocapfill.fill(take, jobs=1)
    sigma = result.sigma[result.filled]
    assert sigma.size and np.isfinite(sigma).all()
    assert dict(result.summary_rows())["σ (mm)"] == (f"median {np.median(sigma):.1f}, 95th percentile "
                                                     f"{np.percentile(sigma, 95):.1f}, largest {sigma.max():.1f}")


def test_a_result_escapes_what_the_file_says_and_shows_no_timeline_without_gaps(data):
    truth = mocapfill.read(data / "c3d/cmu41/02_01.c3d").frames(0, 60)
    hostile = Motion(truth.positions, ("<b>bold</b>",) + truth.labels[1:], truth.rate,
                     info={"path": "/takes/<img src=x onerror=alert(1)>.c3d"})
    result = mocapfill.fill(hostile, "linear")
    page = result._repr_html_()
    assert "<img" not in page and "&lt;img src=x onerror=alert(1)&gt;.c3d" in page
    assert "No marker had a gap." in page and "<svg" not in page and result.timeline_svg() is None
    pos = truth.positions.copy()
    pos[10:20, 0] = np.nan
    page = mocapfill.fill(hostile.with_positions(pos), "linear")._repr_html_()
    assert "<b>bold</b>" not in page and "&lt;b&gt;bold&lt;/b&gt;" in page  # the label in the SVG, as text


# --- the example notebook -----------------------------------------------------------------------

def test_the_example_notebook_runs_and_shows_the_fill(tmp_path):
    notebook = nbformat.read(NOTEBOOK, as_version=4)
    assert all(not cell.get("outputs") for cell in notebook.cells if cell.cell_type == "code")  # stored clean
    # a kernel of this interpreter (not whatever "python3" a user's Jupyter has)
    write_kernel_spec(tmp_path / "kernels" / "python3")
    manager = KernelManager(kernel_name="python3",
                            kernel_spec_manager=KernelSpecManager(kernel_dirs=[str(tmp_path / "kernels")]))
    # which imports the mocapfill under test (a relative PYTHONPATH=src means nothing in tmp_path)
    package_root = str(Path(mocapfill.__file__).resolve().parents[1])
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(filter(None, [package_root, os.environ.get("PYTHONPATH")]))}
    NotebookClient(notebook, km=manager, timeout=300, resources={"metadata": {"path": str(tmp_path)}}).execute(env=env)
    outputs = [out for cell in notebook.cells if cell.cell_type == "code" for out in cell.outputs]
    assert not [out for out in outputs if out.output_type == "error"]
    assert not [out for out in outputs if out.output_type == "stream" and out.name == "stderr"]
    html = [out.data["text/html"] for out in outputs if "text/html" in out.get("data", {})]
    fill = next(h for h in html if 'class="mocapfill-fill-result"' in h)
    assert "<th" in fill and ">method<" in fill and ">auto<" in fill and ">sample_jumpturn.c3d<" in fill
    assert "<svg" in fill and ">LELB<" in fill and ">RKNE<" in fill and ">LFHD<" in fill
    assert "σ (mm)" in fill
    plain = [out.data["text/plain"] for out in outputs if "text/plain" in out.get("data", {})]
    assert "(480, 41, 120.0)" in plain and "140" in plain  # the take read, the samples cut (60 * 2 + 20)
    assert any("xarray.DataArray 'markers'" in p and "axis: 4" in p and "channel: 41" in p for p in plain)
    # the table's rows about the start of the elbow's gap (frames 198-203), its columns the axes
    assert any(p.split()[:5] == ["axis", "x", "y", "z", "time"] and p.split()[5] == "1.650000" for p in plain)
    assert any("image/png" in out.get("data", {}) for out in outputs)  # the elbow's plot
