import numpy as np
import pytest

from mocapfill.motion import Motion, marker_name, normalise_units


def make(n_frames=5, labels=("Male:LSHO", "Male:RSHO", "*0")):
    pos = np.arange(n_frames * len(labels) * 3, dtype=float).reshape(n_frames, len(labels), 3)
    return Motion(pos, labels, rate=100.0, units="mm")


def test_marker_name_drops_subject_prefix():
    assert marker_name("Male:LSHO") == "LSHO"
    assert marker_name("a:b:RKNE") == "RKNE"
    assert marker_name("LSHO") == "LSHO"


def test_index_matches_names_with_or_without_prefix():
    m = make()
    assert m.index_of(["RSHO", "Other:LSHO"]) == [1, 0]
    with pytest.raises(KeyError, match="LKNE"):
        m.index_of(["LKNE"])


def test_unlabelled_points_are_not_fillable():
    m = make()
    assert m.kinds == ("marker", "marker", "unlabelled")
    assert m.fillable.tolist() == [True, True, False]


@pytest.mark.parametrize("text,unit", [("mm", "mm"), ("Meters", "m"), ("mete", "m"), ("cm", "cm"), ("deg", None)])
def test_units_normalise(text, unit):
    assert normalise_units(text) == unit


def test_unit_conversion_is_a_copy():
    m = make()
    cm = m.in_units("cm")
    assert cm.units == "cm"
    np.testing.assert_allclose(cm.positions * 10, m.positions)
    cm.positions[0, 0, 0] = -1
    assert m.positions[0, 0, 0] == 0


def test_with_positions_copies_and_keeps_metadata():
    m = make()
    new = m.positions.copy()
    new[1, 0] = np.nan
    m2 = m.with_positions(new)
    assert m2.missing[1, 0] and not m.missing[1, 0]
    assert m2.labels == m.labels and m2.rate == m.rate
    new[2, 0] = np.nan
    assert not m2.missing[2, 0]


def test_rejects_inconsistent_shapes():
    with pytest.raises(ValueError):
        Motion(np.zeros((3, 2, 3)), ("A",), rate=100)
    with pytest.raises(ValueError):
        Motion(np.zeros((3, 2, 2)), ("A", "B"), rate=100)
    with pytest.raises(ValueError):
        Motion(np.zeros((3, 1, 3)), ("A",), rate=0)


def test_every_nth_frame_is_the_take_at_a_lower_rate_and_a_copy():
    m = make(n_frames=7)
    slow = m.every(3)
    assert slow.rate == pytest.approx(100.0 / 3) and slow.n_frames == 3
    np.testing.assert_array_equal(slow.positions, m.positions[[0, 3, 6]])
    slow.positions[0] = -1.0
    assert (m.positions[0] >= 0).all()
    assert m.every(1).rate == m.rate
    with pytest.raises(ValueError):
        m.every(0)
