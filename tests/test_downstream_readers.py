"""Every output opens in the tools people use next (issue #43): mocapfill's C3D read by ezc3d,
Kinetics Toolkit (``ktk.read_c3d``) and pyomeca (``Markers.from_c3d``), its TRC by OpenSim's own
readers (``TimeSeriesTableVec3``, ``MarkerData``), each with the take's frames, labels, rate and
unit, every filled sample finite and equal to the fill's (to float32 for C3D, exactly for TRC)
and every sample left unfilled missing.

Three real takes, each filled once and written to both formats: numediart_03_rolling (real
gaps that its Qualisys writer stored as zeros with a positive residual; the C3D is written back
over its source), Gait.trc by the default fill (the C3D is built new, the TRC written back over
its header) and Gait.trc in metres. Each fill leaves gaps unfilled: too long for ``--max-gap``,
at the take's ends, or in unlabelled points. Without a reader the tests fail where
``MOCAPFILL_REQUIRE_READERS`` is set (``.ci/run`` sets it) and are skipped elsewhere, saying why.
(pyomeca's ``Markers.from_trc`` fails on every TRC in ../shared/data, mocapfill's or not: not
tested here.)"""

from __future__ import annotations

import importlib
import os
import warnings
from dataclasses import dataclass
from pathlib import Path

import ezc3d
import numpy as np
import pytest

from mocapfill import Motion, read_motion, write_motion
from mocapfill.fills import FillResult
from mocapfill.motion import MM_PER_UNIT
from mocapfill.tasks.fill_file import fill_take, write_filled
from mocapfill.tasks.settings import FillSettings


def reader(module: str):
    """The reader's module; where it is not installed, a failure under MOCAPFILL_REQUIRE_READERS, a skip elsewhere."""
    try:
        return importlib.import_module(module)
    except ImportError as exc:
        message = f"{module} not installed ({exc}); pip install -e '.[readers]'"
        if os.environ.get("MOCAPFILL_REQUIRE_READERS"):
            pytest.fail(message)
        pytest.skip(message)


@pytest.fixture(scope="module")
def ktk():
    return reader("kineticstoolkit")


@pytest.fixture(scope="module")
def pyomeca():
    return reader("pyomeca")


@pytest.fixture(scope="module")
def opensim():
    module = reader("opensim")
    module.Logger.removeFileSink()  # else its first message makes opensim.log in the working folder
    return module


@dataclass(frozen=True)
class Filled:
    """A take as read, its fill, and the fill written as C3D and as TRC."""

    take: Motion
    result: FillResult
    c3d: Path
    trc: Path

    @property
    def left(self) -> np.ndarray:
        return self.take.missing & ~self.result.filled

    def want(self, dtype=np.float64) -> np.ndarray:
        """The positions the files should hold, NaN where missing, in the take's unit."""
        return self.result.motion.positions.astype(dtype).astype(np.float64)


CASES = {
    # real gaps, stored as zeros with a positive residual; linear leaves those over 0.1 s and at the ends
    "numediart-linear": ("c3d/real-gaps/numediart_03_rolling.c3d", FillSettings(method="linear", max_gap=0.1)),
    # the default fill; unlabelled points' gaps are left
    "gait-default": ("trc/other/Gait.trc", FillSettings()),
    # the same take in metres: the unit each reader reports, and converts
    "gait-metres-spline": ("trc/other/Gait.trc", FillSettings(method="spline", max_gap=0.1)),
}


@pytest.fixture(scope="module", params=list(CASES))
def filled(request, data, tmp_path_factory) -> Filled:
    rel, settings = CASES[request.param]
    d = tmp_path_factory.mktemp(request.param)
    source = data / rel
    if request.param == "gait-metres-spline":
        write_motion(read_motion(source).in_units("m"), d / "gait_m.trc")
        source = d / "gait_m.trc"
    take, result = fill_take(source, settings)
    case = Filled(take, result, d / "filled.c3d", d / "filled.trc")
    for out in (case.c3d, case.trc):
        write_filled(take, result, source, out)
    # the fill both filled samples and left some, so both halves of every check below are tested
    assert result.filled.any() and case.left.any()
    assert (result.motion.missing == case.left).all()
    return case


def check_samples(read: np.ndarray, want: np.ndarray, case: Filled, rtol: float = 0.0) -> None:
    """``read`` (frames, points, 3): filled samples finite and equal to ``want``, left ones NaN, the rest as observed."""
    assert read.shape == want.shape
    filled, left, observed = case.result.filled, case.left, ~case.take.missing
    assert np.isfinite(read[filled]).all(), "a filled sample reads as missing"
    np.testing.assert_allclose(read[filled], want[filled], rtol=rtol, atol=0)
    assert np.isnan(read[left]).all(), f"{int((~np.isnan(read[left])).any(axis=1).sum())} unfilled samples read as points"
    np.testing.assert_allclose(read[observed], want[observed], rtol=rtol, atol=0)


# --- C3D ---------------------------------------------------------------------------------------


def test_ezc3d_reads_the_c3d(filled):
    """ezc3d: POINT:LABELS, RATE, UNITS and frames as the take's, filled samples residual 0, left ones residual -1 (NaN)."""
    c = ezc3d.c3d(str(filled.c3d))
    take, point = filled.take, c["parameters"]["POINT"]
    assert [s.strip() for s in point["LABELS"]["value"]] == list(take.labels)
    assert point["RATE"]["value"][0] == take.rate and c["header"]["points"]["frame_rate"] == take.rate
    assert point["UNITS"]["value"][0].strip() == take.units
    assert c["header"]["points"]["first_frame"] == take.first_frame - 1  # ezc3d counts from 0
    xyz = c["data"]["points"][:3].transpose(2, 1, 0)
    assert xyz.shape == (take.n_frames, take.n_points, 3)
    check_samples(xyz, filled.want(np.float32), filled)
    residual = c["data"]["meta_points"]["residuals"][0].T
    assert (residual[filled.result.filled] == 0).all() and (residual[filled.left] < 0).all()


def test_kinetics_toolkit_reads_the_c3d(filled, ktk):
    """ktk.read_c3d: one point series per label, the take's times and unit, converted to metres as it says."""
    take = filled.take
    want = filled.want(np.float32)
    for convert, unit in ((False, take.units), (True, "m")):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # its advice on calculated points stored as points
            points = ktk.read_c3d(str(filled.c3d), convert_point_unit=convert)["Points"]
        assert list(points.data) == list(take.labels)
        assert {points.data_info[label]["Unit"] for label in points.data} == {unit}
        np.testing.assert_allclose(points.time, (take.first_frame - 1 + np.arange(take.n_frames)) / take.rate,
                                   rtol=1e-12, atol=1e-12)
        xyz = np.stack([points.data[label][:, :3] for label in take.labels], axis=1)
        scale = MM_PER_UNIT[take.units] / MM_PER_UNIT[unit]
        check_samples(xyz, want * scale, filled, rtol=1e-12 if scale != 1 else 0.0)


def test_pyomeca_reads_the_c3d(filled, pyomeca):
    """pyomeca Markers.from_c3d: channels, rate, unit and frames as the take's, samples as filled."""
    take = filled.take
    markers = pyomeca.Markers.from_c3d(str(filled.c3d))
    assert list(markers.channel.values) == list(take.labels)
    assert markers.attrs["rate"] == take.rate and markers.attrs["units"] == take.units
    assert markers.attrs["first_frame"] == take.first_frame - 1
    assert markers.attrs["last_frame"] == take.first_frame - 1 + take.n_frames - 1
    np.testing.assert_allclose(markers.time.values, np.arange(take.n_frames) / take.rate, rtol=1e-12, atol=1e-12)
    check_samples(markers.values[:3].transpose(2, 1, 0), filled.want(np.float32), filled)


# --- TRC ---------------------------------------------------------------------------------------


def trc_times(path: Path) -> np.ndarray:
    """The Time column as the file holds it."""
    return np.array([float(row.split("\t")[1]) for row in path.read_text().splitlines()[6:] if row.strip()])


def test_opensim_time_series_table_reads_the_trc(filled, opensim):
    """OpenSim's TRCFileAdapter (TimeSeriesTableVec3): every row, the labels, the header's rate and unit, NaN where left."""
    take = filled.take
    table = opensim.TimeSeriesTableVec3(str(filled.trc))
    assert (table.getNumRows(), table.getNumColumns()) == (take.n_frames, take.n_points)
    assert list(table.getColumnLabels()) == list(take.labels)
    meta = {key: table.getTableMetaDataAsString(key) for key in table.getTableMetaDataKeys()}
    assert float(meta["DataRate"]) == take.rate and float(meta["CameraRate"]) == take.rate
    assert meta["Units"] == take.units
    assert int(meta["NumFrames"]) == take.n_frames and int(meta["NumMarkers"]) == take.n_points
    times = np.array(list(table.getIndependentColumn()))
    np.testing.assert_array_equal(times, trc_times(filled.trc))
    np.testing.assert_allclose(times - times[0], np.arange(take.n_frames) / take.rate, atol=1e-9)
    flat = table.flatten()  # kept: getMatrix() is a view into it
    xyz = flat.getMatrix().to_numpy().reshape(take.n_frames, take.n_points, 3)
    check_samples(xyz, filled.want(), filled)


def test_opensim_marker_data_reads_the_trc(filled, opensim):
    """OpenSim's MarkerData (what its scaling and IK tools load): frames, names, rates, unit, frame numbers, samples."""
    take = filled.take
    markers = opensim.MarkerData(str(filled.trc))
    assert (markers.getNumFrames(), markers.getNumMarkers()) == (take.n_frames, take.n_points)
    names = markers.getMarkerNames()
    assert [names.get(i) for i in range(names.getSize())] == list(take.labels)
    assert markers.getDataRate() == take.rate and markers.getCameraRate() == take.rate
    assert markers.getUnits().getAbbreviation() == take.units
    xyz = np.empty((take.n_frames, take.n_points, 3))
    numbers = []
    for f in range(take.n_frames):
        frame = markers.getFrame(f)
        numbers.append(frame.getFrameNumber())
        for p in range(take.n_points):
            v = frame.getMarker(p)
            xyz[f, p] = v.get(0), v.get(1), v.get(2)
    start = take.first_frame
    assert numbers == list(range(start, start + take.n_frames))
    check_samples(xyz, filled.want(), filled)


def test_a_trc_whose_header_lacks_fields_is_written_back_whole_for_opensim(data, tmp_path, opensim):
    """A source TRC giving five of the eight header fields: its write-back gives all eight, as OpenSim's reader needs."""
    lines = (data / "trc/other/MOTEK_ballet_reduced.trc").read_text().splitlines()
    lines[1] = "\t".join(lines[1].split("\t")[:5])
    lines[2] = "\t".join(lines[2].split("\t")[:5])
    source = tmp_path / "five.trc"
    source.write_text("\n".join(lines) + "\n")
    take = read_motion(source)
    assert set(take.source.header) == {"DataRate", "CameraRate", "NumFrames", "NumMarkers", "Units"}
    out = tmp_path / "out.trc"
    write_motion(take, out)
    table = opensim.TimeSeriesTableVec3(str(out))
    meta = {key: table.getTableMetaDataAsString(key) for key in table.getTableMetaDataKeys()}
    assert float(meta["OrigDataRate"]) == take.rate == 30
    assert (int(meta["OrigDataStartFrame"]), int(meta["OrigNumFrames"])) == (take.first_frame, take.n_frames)
    assert table.getNumRows() == take.n_frames and list(table.getColumnLabels()) == list(take.labels)
