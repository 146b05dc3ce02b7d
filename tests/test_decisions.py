"""Decisions per gap (``ensemble.decisions``, ``fill --decisions``): the file read, checked and
refused in one line, applied through the public functions and the command line, and the
members' estimates the report carries for them (tests/test_report_browser.py decides on the
page itself)."""

from __future__ import annotations

import base64
import json
import pickle

import numpy as np
import pytest

from mocapfill import __version__, read_motion
from mocapfill.cli.main import main
from mocapfill.corruption import apply_mask, random_gaps
from mocapfill.ensemble.decisions import (Decision, apply_decisions, decisions_dict, fill_identity, read_decisions,
                                          write_decisions)
from mocapfill.ensemble import decisions
from mocapfill.ensemble.config import CONFIG, MEMBER_PARAMS
from mocapfill.fills.parallel import one_thread
from mocapfill.methods import get_method
from mocapfill.shipped import BLEND, shipped
from mocapfill.io import MotionFileError, write_motion
from mocapfill.io.sample import gappy_sample
from mocapfill.report import report_input
from mocapfill.report.data import OFFSET, pack
from mocapfill.report.sigma_csv import read_sigma_csv
from mocapfill.tasks.fill_file import fill_motion, fill_take
from mocapfill.tasks.settings import FillSettings

#: members whose estimate inside the default fill is their own ``--method`` fill of an interior
#: gap, to the bit (docs/report.md; tits is not: the default fill runs it on the long gaps only,
#: test_a_members_estimate_inside_the_default_fill_is_its_own_fill)
SAME_ALONE = ("spline", "pca", "kalman", "rigid", "pattern", "similar", "pma", "lstm", "bidir", "woltring")


@pytest.fixture(scope="module")
def take(data, tmp_path_factory):
    """600 frames of a real take with short gaps, a long one (marker 5, frames 200-399) and one
    at the start (marker 7: left by the default fill), its default fill and its files."""
    d = tmp_path_factory.mktemp("decisions")
    truth = read_motion(data / "c3d/cmu41/135_02.c3d").frames(0, 600)
    mask = random_gaps(truth.n_frames, truth.n_points, 0.04, np.random.default_rng(3), mean_length=20, sd_length=10)
    mask[:, 5] = False
    mask[200:400, 5] = True
    mask[:, 7] = False
    mask[:30, 7] = True
    path = d / "take.c3d"
    write_motion(truth.with_positions(apply_mask(truth.positions, mask)), path)
    assert main(["fill", str(path), "-o", str(d / "default.c3d"), "-q"]) == 0
    motion, result = fill_take(path, FillSettings())
    return d, path, motion, result


def gap_of(motion, result, point, start):
    """(the gap's index in result.members, its Decision with a choice to fill in)."""
    members = result.members
    g = int(np.flatnonzero((members.points == point) & (members.starts == start))[0])
    first = motion.first_frame + start
    return g, Decision(motion.labels[point], first, first + int(members.stops[g] - members.starts[g]) - 1, "", point)


def short_gap(result):
    """A gap the blend filled, on a marker other than 5, and the first member that did not fill it whole."""
    members = result.members
    whole = members.whole()
    for g in np.flatnonzero(members.blended & (members.points != 5)):
        for m, name in enumerate(members.members):
            if not whole[m, g]:
                return int(g), name
    raise AssertionError("every member filled every gap whole")


def test_the_default_fill_hands_on_its_members_estimates(take):
    _, _, motion, result = take
    members = result.members
    assert members is not None and len(members) == len(result.members.points)
    g, _ = gap_of(motion, result, 5, 200)
    assert members.blended[g] and not members.blended[members.gap(7, 0, 30)]  # the edge gap is left
    assert set(SAME_ALONE) <= set(members.members)
    m = members.members.index("pca")
    assert members.estimate("pca", g).shape == (200, 3) and np.isfinite(members.estimate("pca", g)).all()
    assert members.expected_mm[m, g] > 0 and members.strays_mm[m, g] > 0 and members.blend_mm[g] > 0
    assert np.isclose(members.weights[:, g].sum(), 1.0)


@pytest.mark.parametrize("member", CONFIG.members)
def test_a_members_estimate_inside_the_default_fill_is_its_own_fill(take, member):
    """Every member's estimate of every interior gap the blend filled and it filled whole (what
    a decision gives the gap) is ``fill --method MEMBER``'s fill of the gap, to the bit; tits's is
    its fill with ``long_gaps_only=True`` in the published code's one order (as the default fill
    builds it: ensemble.config MEMBER_PARAMS), which ``--method tits`` is not."""
    _, _, motion, result = take
    members = result.members
    assert member in members.members  # 135_02 holds the networks' markers: every member runs
    k = members.members.index(member)
    gaps = [g for g in np.flatnonzero(members.blended & members.whole()[k])
            if 0 < members.starts[g] and members.stops[g] < motion.n_frames]
    assert gaps

    def same(result):
        pos = result.motion.positions * motion.scale_to_mm()
        return [np.array_equal(pos[members.starts[g]:members.stops[g], members.points[g]], members.estimate(member, g))
                for g in gaps]

    alone = same(fill_motion(motion, FillSettings(method=member)))  # what fill --method MEMBER runs
    if member in SAME_ALONE:
        assert all(alone), f"{member}: {alone.count(False)} of {len(gaps)} gaps differ from --method {member}"
    else:
        assert member == "tits" and not any(alone)
        assert MEMBER_PARAMS[member] == {"long_gaps_only": True, "orders": 1}
        with one_thread():  # as the default fill runs its members (and fill_motion every fill)
            assert all(same(get_method(member, **MEMBER_PARAMS[member]).fit_transform(motion)))


def test_the_fill_identity_hashes_the_shipped_models_only_when_read(monkeypatch):
    """A default fill that writes no decisions file and no report never hashes the shipped
    model files (issue #42); its result's identity hashes them when read, as ``fill_identity``
    does, and keeps the digest through pickling (a batch's or a cluster's result)."""
    calls = []
    digest = decisions._shipped_digest
    monkeypatch.setattr(decisions, "_shipped_digest", lambda used: calls.append(used) or digest(used))
    _, gappy = gappy_sample()
    identity = fill_motion(gappy, FillSettings()).members.fill
    assert calls == []
    assert identity == fill_identity() and len(calls) == 2  # the result's, then fill_identity's
    copy = pickle.loads(pickle.dumps(identity))
    assert copy["models"] == identity["models"] and len(calls) == 2
    assert json.loads(json.dumps(dict(identity))) == identity


def test_apply_takes_a_members_estimate_and_leaves_a_gap_unfilled(take, tmp_path):
    _, _, motion, result = take
    g, long_gap = gap_of(motion, result, 5, 200)
    h, _ = short_gap(result)
    _, short = gap_of(motion, result, int(result.members.points[h]), int(result.members.starts[h]))
    path = write_decisions(tmp_path / "choices.json", motion, [Decision(**{**long_gap.__dict__, "choice": "rigid"}),
                                                               Decision(**{**short.__dict__, "choice": "unfilled"})])
    decided = apply_decisions(motion, result, read_decisions(path), "take.c3d")
    scale = motion.scale_to_mm()
    assert np.array_equal(decided.motion.positions[200:400, 5] * scale, result.members.estimate("rigid", g))
    p, a, b = (int(x[h]) for x in (result.members.points, result.members.starts, result.members.stops))
    assert np.isnan(decided.motion.positions[a:b, p]).all() and not decided.filled[a:b, p].any()
    assert decided.left[0].gap.point == p and decided.left[0].reason == "left by decision (choices.json)"
    rest = np.ones(motion.missing.shape, bool)
    rest[200:400, 5] = rest[a:b, p] = False
    assert np.array_equal(decided.motion.positions[rest], result.motion.positions[rest], equal_nan=True)
    assert np.array_equal(decided.sigma[rest], result.sigma[rest], equal_nan=True)
    # the member's σ and source where it was chosen; none where the gap was left
    assert np.isfinite(decided.sigma[200:400, 5]).all() and np.isnan(decided.sigma[a:b, p]).all()
    assert {decided.source_names[k] for k in np.unique(decided.source[200:400, 5])} == {"rigid"}
    assert (decided.source[a:b, p] == -1).all()
    assert decided.n_filled == result.n_filled - (b - a)
    assert decided.notes[-1] == "decisions: choices.json: 2 gaps decided, 2 changed from the blend (1 by rigid, " \
                                "1 left unfilled)"
    assert not decided.members.blended[[g, h]].any()  # decided: not to be decided again on this result
    # "blend" changes nothing
    same = write_decisions(tmp_path / "blend.json", motion, [Decision(**{**long_gap.__dict__, "choice": "blend"})])
    assert apply_decisions(motion, result, read_decisions(same)) is result


def test_fill_with_decisions_through_the_command_line(take, tmp_path, capsys):
    d, path, motion, result = take
    _, long_gap = gap_of(motion, result, 5, 200)
    h, _ = short_gap(result)
    _, short = gap_of(motion, result, int(result.members.points[h]), int(result.members.starts[h]))
    choices = tmp_path / "choices.json"
    choices.write_text(json.dumps(decisions_dict(motion, [Decision(**{**long_gap.__dict__, "choice": "pca"}),
                                                          Decision(**{**short.__dict__, "choice": "unfilled"})])))
    out, sigma, page = tmp_path / "decided.c3d", tmp_path / "sigma.csv", tmp_path / "report.html"
    capsys.readouterr()
    assert main(["fill", str(path), "-o", str(out), "--decisions", str(choices), "--uncertainty", str(sigma),
                 "--report", str(page)]) == 0
    said = capsys.readouterr().out
    assert main(["fill", str(path), "-o", str(tmp_path / "pca.c3d"), "--method", "pca", "-q"]) == 0
    default, decided, alone = (read_motion(p).positions for p in (d / "default.c3d", out, tmp_path / "pca.c3d"))
    assert np.array_equal(decided[200:400, 5], alone[200:400, 5])  # pca's own fill of the gap, to the bit
    assert not np.array_equal(decided[200:400, 5], default[200:400, 5])
    p, a, b = (int(x[h]) for x in (result.members.points, result.members.starts, result.members.stops))
    assert np.isnan(decided[a:b, p]).all()
    rest = np.ones(motion.missing.shape, bool)
    rest[200:400, 5] = rest[a:b, p] = False
    assert np.array_equal(decided[rest], default[rest], equal_nan=True)
    line = f"{short.marker}: frames {short.first}-{short.last} ({b - a} frames"
    assert line in said and f"{short.last} ({b - a} frames, {(b - a) / motion.rate:.2f} s): left by decision " \
                            "(choices.json)" in said
    assert "decisions: choices.json: 2 gaps decided, 2 changed from the blend (1 by pca, 1 left unfilled)" in said
    s = read_sigma_csv(sigma, motion)
    assert set(s.methods[k] for k in np.unique(s.source[200:400, 5])) == {"pca"} and (s.source[a:b, p] == -1).all()
    assert "left by decision (choices.json)" in page.read_text()


def test_the_page_records_its_fill_and_only_that_fill_honours_it(take, tmp_path, capsys):
    """A report of a fill with options (--edges fill, --max-gap, --no-network) records them in
    its page, so in its decisions: the same options honour them, other ones refuse them in one
    line, before the work, saying which option differs."""
    _, path, motion, _ = take
    settings = FillSettings(edges="fill", max_gap=2.0, network=False)
    _, result = fill_take(path, settings)
    fill = pack(report_input(motion, result, "take.c3d"))["decide"]["fill"]
    assert fill == settings.identity() == result.members.fill and fill["edges"] == "fill"
    assert fill["network"] == fill["gap_network"] == "none" and fill["max_gap"] == 2.0
    edge = result.members.gap(7, 0, 30)
    assert result.members.blended[edge]  # --edges fill: the edge gap is the blend's, and decidable
    member = next(m for k, m in enumerate(result.members.members) if result.members.whole()[k, edge])
    first = motion.first_frame
    choices = tmp_path / "choices.json"
    choices.write_text(json.dumps(decisions_dict(motion, [Decision(motion.labels[7], first, first + 29, member)],
                                                 fill=fill)))
    options = ["--edges", "fill", "--max-gap", "2s", "--no-network"]
    assert main(["fill", str(path), "-o", str(tmp_path / "decided.c3d"), "--decisions", str(choices), "-q",
                 *options]) == 0
    decided = read_motion(tmp_path / "decided.c3d").positions
    want = (result.members.estimate(member, edge) / motion.scale_to_mm()).astype(np.float32)  # as the C3D holds it
    assert np.array_equal(decided[:30, 7], want)
    capsys.readouterr()
    for other, said in ((options[2:], "made with --edges fill; this fill has --edges leave"),
                        (options[:2] + options[4:], "made with --max-gap 2 s; this fill has no --max-gap"),
                        (options[:4], "made with --no-network; this fill has the shipped network"),
                        (options[:2] + ["--max-gap", "1s", "--no-network"],
                         "made with --max-gap 2 s; this fill has --max-gap 1 s")):
        assert main(["fill", str(path), "-o", str(tmp_path / "o.c3d"), "--decisions", str(choices), *other]) == 2
        err = capsys.readouterr().err
        assert err.startswith(f"mocapfill: error: {choices}: {said}: ") and err.count("\n") == 1, err
    assert not (tmp_path / "o.c3d").exists()


def test_two_markers_of_one_label_are_told_apart_by_their_point(take, tmp_path):
    """A label two markers share: the page offers both markers' gaps and names each gap's point,
    so the file it exports decides the marker it was made on."""
    import dataclasses

    from mocapfill.tasks.fill_file import fill_motion

    _, _, motion, _ = take
    labels = list(motion.labels)
    labels[6] = labels[5]
    twin = dataclasses.replace(motion, labels=tuple(labels))
    result = fill_motion(twin, FillSettings(network=False))
    data = pack(report_input(twin, result, "twin.c3d"))
    points = np.frombuffer(base64.b64decode(data["gaps"]["point"]), np.uint16)
    decidable = np.frombuffer(base64.b64decode(data["decide"]["decidable"]), np.uint8)
    page_points = np.asarray(data["decide"]["points"])[points]
    assert (decidable[page_points == 5] > 0).any() and (decidable[page_points == 6] > 0).any()
    members = result.members
    g = int(np.flatnonzero(members.blended & (members.points == 6))[0])
    a, b = int(members.starts[g]), int(members.stops[g])
    first = twin.first_frame
    mine = Decision(labels[5], first + a, first + b - 1, "unfilled", point=6)
    with pytest.raises(ValueError, match="2 markers labelled"):
        decisions_dict(twin, [dataclasses.replace(mine, point=None)])
    path = write_decisions(tmp_path / "choices.json", twin, [mine], fill=members.fill)
    decided = apply_decisions(twin, result, read_decisions(path), "twin.c3d")
    assert np.isnan(decided.motion.positions[a:b, 6]).all() and decided.left[0].gap.point == 6
    assert np.array_equal(decided.motion.positions[:, 5], result.motion.positions[:, 5], equal_nan=True)


def decisions_text(motion, **change):
    data = decisions_dict(motion, [Decision(motion.labels[5], motion.first_frame + 200, motion.first_frame + 399,
                                            "pca")])
    data.update(change)
    return json.dumps(data)


#: files refused before the fill: (name, the file's text from the take, what the refusal says)
BEFORE = {
    "not JSON": (lambda m: decisions_text(m)[:-3], "cannot read decisions file (not JSON"),
    "a list": (lambda m: "[1, 2]", "not a mocapfill decisions file"),
    "a blend file": (lambda m: decisions_text(m, format="mocapfill-blend"), "not a mocapfill decisions file"),
    "version 1": (lambda m: decisions_text(m, version=1), "decisions file version 1; this mocapfill reads version 2"),
    "another mocapfill": (lambda m: decisions_text(m, mocapfill="0.0.1"),
                          f"made by mocapfill 0.0.1, not this version ({__version__})"),
    "another take": (lambda m: decisions_text(m, take="0" * 64), "made for another take, not "),
    # the fill it was decided on: its options and the shipped models (fill_identity)
    "no record of its fill": (lambda m: decisions_text(m, fill=None), "no record of the fill it was made on"),
    "--edges fill": (lambda m: decisions_text(m, fill=fill_identity(edges="fill")),
                     "made with --edges fill; this fill has --edges leave: fill with the options it was made with"),
    "--max-gap": (lambda m: decisions_text(m, fill=fill_identity(max_gap=0.5)),
                  "made with --max-gap 0.5 s; this fill has no --max-gap"),
    "--no-network": (lambda m: decisions_text(m, fill=fill_identity(network=None, gap_network=None)),
                     "made with --no-network; this fill has the shipped network"),
    "--blend": (lambda m: decisions_text(m, fill=fill_identity(blend=shipped(BLEND))),
                "made with --blend (sha256 "),
    "--corpus": (lambda m: decisions_text(m, fill=fill_identity(corpus=[m])),
                 "made with --corpus of 1 takes; this fill has no --corpus"),
    "other shipped models": (lambda m: decisions_text(m, fill={**fill_identity(), "models": "0" * 64}),
                             "made by another mocapfill (its shipped models differ)"),
    "no fingerprint": (lambda m: decisions_text(m, take="abc"), "no take fingerprint"),
    "unknown key": (lambda m: decisions_text(m, comment="x"), "unknown key 'comment'"),
    "gaps not a list": (lambda m: decisions_text(m, gaps={}), "'gaps' is not a list"),
    "a gap without its choice": (lambda m: decisions_text(m, gaps=[{"marker": "A", "point": 0, "first": 1, "last": 2}]),
                                 "gap 1: no 'choice'"),
    "frames as floats": (lambda m: decisions_text(m, gaps=[{"marker": "A", "point": 0, "first": 1.5, "last": 2, "choice": "pca"}]),
                         "gap 1: frames 1.5 to 2 are not whole numbers"),
    "frames as booleans": (lambda m: decisions_text(m, gaps=[{"marker": "A", "point": 0, "first": True, "last": 2,
                                                              "choice": "pca"}]), "are not whole numbers"),
    "last before first": (lambda m: decisions_text(m, gaps=[{"marker": "A", "point": 0, "first": 9, "last": 2, "choice": "pca"}]),
                          "first to last"),
    "a point not a number": (lambda m: decisions_text(m, gaps=[{"marker": "A", "point": "5", "first": 1, "last": 2,
                                                                 "choice": "pca"}]), "gap 1: point '5' is not a point's index"),
    "a choice not text": (lambda m: decisions_text(m, gaps=[{"marker": "A", "point": 0, "first": 1, "last": 2, "choice": 3}]),
                          "gap 1: choice 3 is not"),
}


@pytest.mark.parametrize("case", list(BEFORE))
def test_a_bad_decisions_file_is_refused_in_one_line_before_the_fill(take, tmp_path, capsys, case):
    _, path, motion, _ = take
    text, said = BEFORE[case]
    choices = tmp_path / "choices.json"
    choices.write_text(text(motion))
    out = tmp_path / "out.c3d"
    capsys.readouterr()
    assert main(["fill", str(path), "-o", str(out), "--decisions", str(choices), "--report",
                 str(tmp_path / "r.html")]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"mocapfill: error: {choices}: ") and said in err, err
    assert err.count("\n") == 1 and "Traceback" not in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["choices.json"]  # nothing written


def after(motion, result, case):
    """A decision the file cannot take on this fill, and what its refusal says."""
    label = motion.labels[5]
    first = motion.first_frame
    long_gap = {"marker": label, "point": 5, "first": first + 200, "last": first + 399}
    h, not_whole = short_gap(result)
    _, short = gap_of(motion, result, int(result.members.points[h]), int(result.members.starts[h]))
    return {
        "unknown marker": ([{"marker": "NOPE", "point": 5, "first": 1, "last": 2, "choice": "pca"}],
                           f"no marker 'NOPE' at point 5 of take.c3d (it is {label!r})"),
        "another marker's point": ([{**long_gap, "point": 6, "choice": "pca"}],
                                   f"no marker {label!r} at point 6 of take.c3d (it is {motion.labels[6]!r})"),
        "no such point": ([{**long_gap, "point": motion.n_points, "choice": "pca"}],
                          f"no marker {label!r} at point {motion.n_points} of take.c3d (no such point)"),
        "no such gap": ([{**long_gap, "last": first + 398, "choice": "pca"}], "take.c3d has no such gap"),
        "a gap the fill left": ([{"marker": motion.labels[7], "point": 7, "first": first, "last": first + 29, "choice": "pca"}],
                                "the default fill does not fill it (at the take's start or end"),
        "unknown member": ([{**long_gap, "choice": "magic"}], "choice 'magic' is not 'blend', 'unfilled' or a member"),
        "a member that did not fill it whole": ([{**short.__dict__, "choice": not_whole}],
                                                f"{not_whole} did not fill this gap whole"),
        "a gap twice": ([{**long_gap, "choice": "pca"}, {**long_gap, "choice": "unfilled"}],
                        "gap 2 (" + label + f" frames {first + 200}-{first + 399}): decided twice (gap 1 too)"),
    }[case]


@pytest.mark.parametrize("case", ["unknown marker", "another marker's point", "no such point", "no such gap", "a gap the fill left", "unknown member",
                                  "a member that did not fill it whole", "a gap twice"])
def test_a_decision_the_fill_cannot_take_is_refused(take, tmp_path, case):
    _, _, motion, result = take
    gaps, said = after(motion, result, case)
    choices = tmp_path / "choices.json"
    choices.write_text(json.dumps({**decisions_dict(motion, []), "gaps": gaps}))
    with pytest.raises(MotionFileError) as refused:
        apply_decisions(motion, result, read_decisions(choices), "take.c3d")
    assert str(refused.value).startswith(f"{choices}: ") and said in str(refused.value), str(refused.value)


def test_a_refusal_after_the_fill_writes_nothing(take, tmp_path, capsys):
    _, path, motion, result = take
    gaps, _ = after(motion, result, "unknown member")
    choices = tmp_path / "choices.json"
    choices.write_text(json.dumps({**decisions_dict(motion, []), "gaps": gaps}))
    capsys.readouterr()
    assert main(["fill", str(path), "-o", str(tmp_path / "out.c3d"), "--decisions", str(choices), "--report",
                 str(tmp_path / "r.html"), "--uncertainty", str(tmp_path / "s.csv")]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"mocapfill: error: {choices}: gap 1 (") and err.count("\n") == 1
    assert sorted(p.name for p in tmp_path.iterdir()) == ["choices.json"]


def test_decisions_go_with_the_default_fill_of_one_take(take, tmp_path, capsys):
    d, path, motion, _ = take
    choices = tmp_path / "choices.json"
    choices.write_text(decisions_text(motion))
    capsys.readouterr()
    assert main(["fill", str(path), "-o", str(tmp_path / "o.c3d"), "--decisions", str(choices), "--method",
                 "spline"]) == 2
    assert "--decisions chooses among the default fill's members" in capsys.readouterr().err
    assert main(["fill", str(path), "-o", str(tmp_path / "o.c3d"), "--decisions", str(choices), "--online"]) == 2
    assert "--decisions" in capsys.readouterr().err
    assert main(["fill", str(path), "-o", str(tmp_path / "batch") + "/", "--decisions", str(choices)]) == 2
    assert "--decisions applies to one take" in capsys.readouterr().err
    # the output may not be the decisions file, --force or not
    named = tmp_path / "choices.c3d"
    named.write_text(decisions_text(motion))
    assert main(["fill", str(path), "-o", str(named), "--decisions", str(named), "--force"]) == 2
    assert "input file of this command" in capsys.readouterr().err
    assert named.read_text() == decisions_text(motion)


def test_the_report_carries_the_members_estimates_within_its_budget(take):
    _, _, motion, result = take
    data = pack(report_input(motion, result, "take.c3d"))
    decide = data["decide"]
    members = result.members
    assert decide["fingerprint"] == motion.fingerprint() and decide["mocapfill"] == __version__
    assert decide["members"] == list(members.members) and decide["file"] == "take.c3d"
    decidable = np.frombuffer(base64.b64decode(decide["decidable"]), np.uint8)
    assert decide["decidable_count"] == int(members.blended.sum()) == int((decidable == 2).sum())
    assert decide["min_length"] is None and data["step"] == 1
    # the long gap's tracks: every member's estimate, to the page's quantum
    cols = np.flatnonzero(motion.fillable)
    starts = np.frombuffer(base64.b64decode(data["gaps"]["start"]), np.int32)
    stops = np.frombuffer(base64.b64decode(data["gaps"]["stop"]), np.int32)
    points = np.frombuffer(base64.b64decode(data["gaps"]["point"]), np.uint16)
    tracks = np.frombuffer(base64.b64decode(decide["tracks"]), np.int16)
    m = len(members.members)
    at = 0
    for k in range(points.size):
        if decidable[k] != 2:
            continue
        n = int(stops[k] - starts[k])
        if cols[points[k]] == 5 and starts[k] == 200:
            q = tracks[at:at + m * n * 3].reshape(m, n, 3)
            g = members.gap(5, 200, 400)
            for i, name in enumerate(members.members):
                want = members.estimate(name, g)
                shown = np.asarray(data["origin"]) + (q[i].astype(float) + OFFSET) * data["quantum"]
                ok = np.isfinite(want).all(axis=1)
                assert ((q[i] == -32768).all(axis=1) == ~ok).all()
                assert np.abs(shown[ok] - want[ok]).max() <= data["quantum"] / 2 + 1e-9, name
            break
        at += m * n * 3
    else:
        raise AssertionError("the long gap is not in the page")
    # a small budget: frames decimated and the members' tracks kept for the longest gaps only;
    # the numbers per gap (expected error, strays, weight, filled whole) for every decidable gap
    small = pack(report_input(motion, result, "take.c3d"), max_bytes=30_000)
    kept = np.frombuffer(base64.b64decode(small["decide"]["decidable"]), np.uint8)
    assert small["step"] > 1 and 0 < (kept == 2).sum() == small["decide"]["drawn"] < (kept > 0).sum() \
        == decide["decidable_count"] == small["decide"]["rows"]
    lengths = stops - starts
    assert lengths[kept == 2].min() >= lengths[kept == 1].max()
    assert small["decide"]["min_length"] == lengths[kept == 2].min()
    rows = decide["decidable_count"]
    for key, dtype in (("expected", np.uint16), ("strays", np.uint16), ("weights", np.uint8), ("whole", np.uint8)):
        values = np.frombuffer(base64.b64decode(small["decide"][key]), dtype)
        assert values.size == rows * m and np.array_equal(values, np.frombuffer(base64.b64decode(decide[key]), dtype))
    whole = np.frombuffer(base64.b64decode(small["decide"]["whole"]), np.uint8).reshape(rows, m)
    assert np.array_equal(whole.astype(bool), members.whole()[:, members.blended].T)
    packed = sum(len(v) for v in small["decide"].values() if isinstance(v, str)) * 3 / 4
    assert packed <= 30_000 / 3 + 500


def test_a_long_take_of_many_gaps_keeps_its_page_within_budget():
    """Ten minutes at 120 Hz with 50 000 short gaps and ten members' estimates of each (made
    up: the page's budget does not care what they are): the page stays within its budget, the
    frames decimated little more than without the members, the longest gaps' estimates kept."""
    import dataclasses
    import re

    from mocapfill import sample_path
    from mocapfill.ensemble.estimates import gap_samples
    from mocapfill.evaluation.speed import bench_take
    from mocapfill.fills.results import MemberEstimates
    from mocapfill.gaps import gap_arrays
    from mocapfill.methods import get_method
    from mocapfill.report import render

    _, take = bench_take(read_motion(sample_path()), 72_000, seed=5)
    result = get_method("linear").fit_transform(take)
    points, starts, stops = gap_arrays(take.missing)
    pt, fr, offsets = gap_samples(take.missing.shape, points, starts, stops)
    base = result.motion.positions[fr, pt] * take.scale_to_mm()
    rng = np.random.default_rng(0)
    names = tuple(f"m{k}" for k in range(10))
    n = points.size
    blended = np.add.reduceat((~np.isfinite(base).all(axis=1)).astype(int), offsets) == 0
    members = MemberEstimates(points, starts, stops, names, {m: base + rng.normal(size=base.shape) for m in names},
                              rng.uniform(1, 20, (10, n)), rng.uniform(1, 20, (10, n)), np.full((10, n), 0.1),
                              np.full(n, 5.0), blended)
    plain = render(report_input(take, result, "ten minutes"))
    page = render(dataclasses.replace(report_input(take, result, "ten minutes"), members=members))
    assert n > 40_000 and len(page.encode()) < 17_000_000
    data = json.loads(re.search(r'id="mocapfill-data" type="application/json">(.*?)</script>', page, re.S).group(1))
    before = json.loads(re.search(r'id="mocapfill-data" type="application/json">(.*?)</script>', plain,
                                  re.S).group(1))
    decide = data["decide"]
    assert data["step"] <= before["step"] + 2
    assert 0 < decide["drawn"] < decide["rows"] == decide["decidable_count"] == int(blended.sum())
    assert decide["min_length"] > 1
