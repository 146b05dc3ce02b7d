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
tested here.)

Three more, C3D only, written back in their source's own encoding (``STORED``): an Intel C3D
stored as integers, a DEC one stored as integers (its first frame 25) and a MIPS one. Integer
storage holds a sample to a POINT:SCALE step, so a filled sample reads within half a step of
the fill's. No reader here reads MIPS C3D (ezc3d, under Kinetics Toolkit and pyomeca too, says
"MIPS processor type not supported yet"): a reader that fails on the output is skipped only
where it fails on the untouched source the same way, and fails the test otherwise."""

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
    """A take as read from ``source``, its fill, and the fill written as C3D and as TRC (None:
    C3D only). ``step``: what the C3D's storage holds a sample to, in the take's unit (integer
    storage: half its POINT:SCALE; float: 0, compared as float32)."""

    take: Motion
    result: FillResult
    source: Path
    c3d: Path
    trc: Path | None
    step: float = 0.0

    @property
    def left(self) -> np.ndarray:
        return self.take.missing & ~self.result.filled

    def want(self, dtype=np.float64) -> np.ndarray:
        """The positions the files should hold, NaN where missing, in the take's unit."""
        return self.result.motion.positions.astype(dtype).astype(np.float64)

    def tolerance(self, scale: float = 1.0) -> dict[str, float]:
        """How far a filled sample read from the C3D may be from the fill's, in the take's unit
        times ``scale``: none for float storage (compared as float32); integer storage: half a
        POINT:SCALE step (and float32's rounding of the product)."""
        return {"rtol": 1e-6, "atol": self.step * scale} if self.step else {"rtol": 0.0, "atol": 0.0}


CASES = {
    # real gaps, stored as zeros with a positive residual; linear leaves those over 0.1 s and at the ends
    "numediart-linear": ("c3d/real-gaps/numediart_03_rolling.c3d", FillSettings(method="linear", max_gap=0.1)),
    # the default fill; unlabelled points' gaps are left
    "gait-default": ("trc/other/Gait.trc", FillSettings()),
    # the same take in metres: the unit each reader reports, and converts
    "gait-metres-spline": ("trc/other/Gait.trc", FillSettings(method="spline", max_gap=0.1)),
}

#: C3D written back in the source's own encoding, C3D only: (source, fill, its processor, integer storage)
STORED = {
    # 512 frames at 200 Hz: linear leaves the gaps of 13 frames and more, and the one at the start
    "intel-integer": ("c3d/samples/btk_others/ADemo1_rewrite_c3d_pc_integer.c3d",
                      FillSettings(method="linear", max_gap=0.05), "Intel", True),
    # 186 frames at 50 Hz from frame 25, a marker never observed; gaps of 11 frames and more left
    "dec-integer": ("c3d/samples/c3d.org/sample14/sample14.c3d", FillSettings(method="linear", max_gap=0.2),
                    "DEC", True),
    # 450 frames at 50 Hz; its one gap inside the take filled, those at its ends left
    "mips-integer": ("c3d/samples/c3d.org/sample01/Eb015si.c3d", FillSettings(method="linear"), "MIPS", True),
}


@pytest.fixture(scope="module")
def build(data, tmp_path_factory):
    """Each case filled and written once for the module, whichever fixture asks for it."""
    made: dict[str, Filled] = {}

    def case(name: str) -> Filled:
        if name not in made:
            made[name] = fill_case(name, data, tmp_path_factory.mktemp(name))
        return made[name]
    return case


def fill_case(name: str, data: Path, d: Path) -> Filled:
    rel, settings, *stored = CASES[name] if name in CASES else STORED[name]
    source = data / rel
    if name == "gait-metres-spline":
        write_motion(read_motion(source).in_units("m"), d / "gait_m.trc")
        source = d / "gait_m.trc"
    take, result = fill_take(source, settings)
    step = 0.0
    if stored:  # the source's encoding, and the output's: the same
        processor, integer = stored
        layout = take.source.layout
        assert (take.info["processor"], layout.integer) == (processor, integer)
        step = abs(layout.scale) / 2 if layout.integer else 0.0
    case = Filled(take, result, source, d / "filled.c3d", None if stored else d / "filled.trc", step)
    for out in (case.c3d, case.trc):
        if out is not None:
            write_filled(take, result, source, out)
    if stored:
        back = read_motion(case.c3d)
        assert (back.info["processor"], back.source.layout.integer, back.source.layout.scale) == \
            (take.info["processor"], layout.integer, layout.scale)
    # the fill both filled samples and left some, so both halves of every check below are tested
    assert result.filled.any() and case.left.any()
    assert (result.motion.missing == case.left).all()
    return case


@pytest.fixture(scope="module", params=list(CASES))
def filled(request, build) -> Filled:
    return build(request.param)


@pytest.fixture(scope="module", params=list(CASES) + list(STORED))
def c3d_case(request, build) -> Filled:
    """Every case's C3D: those written in float, and those written back as integers, DEC or MIPS."""
    return build(request.param)


def read_c3d(case: Filled, reader_name: str, read):
    """``read(path)`` of the case's C3D. Where it raises, and the reader raises the same on the
    untouched source (a C3D mocapfill only read), a skip naming the reader's limitation; where the
    source reads, the failure is mocapfill's: raised."""
    try:
        return read(case.c3d)
    except Exception as exc:
        failure = exc
    try:
        read(case.source)
    except Exception as original:
        if type(original) is type(failure):
            pytest.skip(f"{reader_name} cannot read {case.take.info.get('processor')} C3D at all, its source "
                        f"{case.source.name} neither: {original}")
    raise failure


def check_samples(read: np.ndarray, want: np.ndarray, case: Filled, rtol: float = 0.0, atol: float = 0.0) -> None:
    """``read`` (frames, points, 3): filled samples finite and equal to ``want`` (within ``atol``:
    integer storage's half step), left ones NaN, the rest as observed."""
    assert read.shape == want.shape
    filled, left, observed = case.result.filled, case.left, ~case.take.missing
    assert np.isfinite(read[filled]).all(), "a filled sample reads as missing"
    np.testing.assert_allclose(read[filled], want[filled], rtol=rtol, atol=atol)
    assert np.isnan(read[left]).all(), f"{int((~np.isnan(read[left])).any(axis=1).sum())} unfilled samples read as points"
    np.testing.assert_allclose(read[observed], want[observed], rtol=rtol, atol=0)


# --- C3D ---------------------------------------------------------------------------------------


def test_ezc3d_reads_the_c3d(c3d_case):
    """ezc3d: POINT:LABELS, RATE, UNITS and frames as the take's, filled samples residual 0, left ones residual -1 (NaN)."""
    filled = c3d_case
    c = read_c3d(filled, "ezc3d", lambda path: ezc3d.c3d(str(path)))
    take, point = filled.take, c["parameters"]["POINT"]
    assert [s.strip() for s in point["LABELS"]["value"]] == list(take.labels)
    assert point["RATE"]["value"][0] == take.rate and c["header"]["points"]["frame_rate"] == take.rate
    assert point["UNITS"]["value"][0].strip() == take.units
    assert c["header"]["points"]["first_frame"] == take.first_frame - 1  # ezc3d counts from 0
    xyz = c["data"]["points"][:3].transpose(2, 1, 0)
    assert xyz.shape == (take.n_frames, take.n_points, 3)
    check_samples(xyz, filled.want(np.float32), filled, **filled.tolerance())
    residual = c["data"]["meta_points"]["residuals"][0].T
    assert (residual[filled.result.filled] == 0).all() and (residual[filled.left] < 0).all()


def test_kinetics_toolkit_reads_the_c3d(c3d_case, ktk):
    """ktk.read_c3d: one point series per label, the take's times and unit, converted to metres as it says."""
    filled = c3d_case
    take = filled.take
    want = filled.want(np.float32)
    for convert, unit in ((False, take.units), (True, "m")):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # its advice on calculated points stored as points
            points = read_c3d(filled, "Kinetics Toolkit", lambda path: ktk.read_c3d(str(path), convert_point_unit=convert))
            points = points["Points"]
        assert list(points.data) == list(take.labels)
        assert {points.data_info[label]["Unit"] for label in points.data} == {unit}
        np.testing.assert_allclose(points.time, (take.first_frame - 1 + np.arange(take.n_frames)) / take.rate,
                                   rtol=1e-12, atol=1e-12)
        xyz = np.stack([points.data[label][:, :3] for label in take.labels], axis=1)
        scale = MM_PER_UNIT[take.units] / MM_PER_UNIT[unit]
        tol = filled.tolerance(scale)
        check_samples(xyz, want * scale, filled, rtol=max(tol["rtol"], 1e-12 if scale != 1 else 0.0), atol=tol["atol"])


def test_pyomeca_reads_the_c3d(c3d_case, pyomeca):
    """pyomeca Markers.from_c3d: channels, rate, unit and frames as the take's, samples as filled."""
    filled = c3d_case
    take = filled.take
    markers = read_c3d(filled, "pyomeca", lambda path: pyomeca.Markers.from_c3d(str(path)))
    assert list(markers.channel.values) == list(take.labels)
    assert markers.attrs["rate"] == take.rate and markers.attrs["units"] == take.units
    assert markers.attrs["first_frame"] == take.first_frame - 1
    assert markers.attrs["last_frame"] == take.first_frame - 1 + take.n_frames - 1
    np.testing.assert_allclose(markers.time.values, np.arange(take.n_frames) / take.rate, rtol=1e-12, atol=1e-12)
    check_samples(markers.values[:3].transpose(2, 1, 0), filled.want(np.float32), filled, **filled.tolerance())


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
