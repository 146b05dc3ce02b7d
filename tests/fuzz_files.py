"""Mutation fuzzer for the files mocapfill reads besides takes: the σ file (``fill
--uncertainty``, read by ``report --uncertainty``), the fitted models' JSON (the blend, the
online blend, the uncertainty model) and a batch's summary (read back when a batch resumes).

Each case takes a real file of its kind, written by mocapfill itself, and damages it: as text
(the text fuzzer's mutations: a token replaced by an extreme or garbled one, a line deleted,
doubled or cut, characters inserted or deleted) or, for JSON, as a document (a value replaced
by one of another kind, a huge or non-finite number, a deep nest, a long string; a key
deleted or an unknown one added). A case passes when the reader either accepts the file, and
what it accepted works (a blend accepted fills the take's gaps with finite values and keeps
every observed sample; a σ file accepted holds finite σ ≥ 0 only where the take was filled),
or refuses it in one line (MotionFileError; the models' own loaders, ValueError). Any other
exception, a refusal of more than one line, or a case past its time limit is a failure.

In the suite it runs a few hundred cases (tests/test_fuzz.py); standalone, as many as asked:

    .venv/bin/python tests/fuzz_files.py --cases 5000 --seed 1
"""

from __future__ import annotations

import copy
import json
import sys
import tempfile
from pathlib import Path

import numpy as np
from fuzz_text import mutate as mutate_text
from fuzzing import Report, record, time_limit
from fuzzing import main as run_main

from mocapfill import MotionFileError, read_motion, write_motion
from mocapfill.corruption import apply_mask, random_gaps
from mocapfill.ensemble.auto import AutoFill
from mocapfill.ensemble.blend import blend
from mocapfill.ensemble.blend_model import BlendModel
from mocapfill.shipped import BLEND, ONLINE_BLEND, UNCERTAINTY, shipped
from mocapfill.ensemble.online_model import OnlineBlendModel
from mocapfill.ensemble.uncertainty import UncertaintyModel
from mocapfill.report.sigma_csv import read_sigma_csv, sigma_csv_text
from mocapfill.tasks.fill_file import fill_file
from mocapfill.tasks.settings import FillSettings
from mocapfill.tasks.summary import earlier_records, write_summary

#: what a JSON value becomes
JSON_EXTREMES = (None, True, False, 0, -1, 1e308, -1e308, 10 ** 400, "", "x" * 10_000, "<script>", [], {}, [[[]]],
                 {"a": 1}, "nan", 3.5, -0.0, [1, 2, 3], "\u0000", "\udcff")


class Seeds:
    """One real file of each kind, and what checking a reading of it needs."""

    def __init__(self, data: Path, workdir: Path) -> None:
        truth = read_motion(data / "c3d/cmu41/02_01.c3d").frames(0, 240)
        mask = random_gaps(truth.n_frames, truth.n_points, 0.1, np.random.default_rng(0), mean_length=10,
                           sd_length=4)
        self.take = truth.with_positions(apply_mask(truth.positions, mask))
        auto = AutoFill(network=None, gap_network=None, jobs=1)
        self.estimates = auto.estimate(self.take)
        result = blend(self.estimates, auto.blend_model())
        self.filled = result.filled
        self.sigma_text = sigma_csv_text(self.take, result)[0]
        self.blend = shipped(BLEND).read_text()
        self.online = shipped(ONLINE_BLEND).read_text()
        self.uncertainty = shipped(UNCERTAINTY).read_text()
        src = workdir / "seed.c3d"
        write_motion(self.take, src)
        record_ = fill_file(src, workdir / "out" / "seed.c3d", FillSettings(method="linear"))
        write_summary([record_], workdir / "out", {"settings": {"method": "linear"}})
        self.summary = (workdir / "out" / "mocapfill-summary.json").read_text()

    def kinds(self) -> list[tuple[str, str]]:
        return [("sigma", self.sigma_text), ("blend", self.blend), ("online", self.online),
                ("uncertainty", self.uncertainty), ("summary", self.summary)]


def _nodes(doc, path=()):
    """Every (path, value) in a JSON document."""
    yield path, doc
    if isinstance(doc, dict):
        for k, v in doc.items():
            yield from _nodes(v, path + (k,))
    elif isinstance(doc, list):
        for i, v in enumerate(doc):
            yield from _nodes(v, path + (i,))


def _set(doc, path, value):
    if not path:
        return value
    parent = doc
    for key in path[:-1]:
        parent = parent[key]
    parent[path[-1]] = value
    return doc


def mutate_json(text: str, rng: np.random.Generator) -> str:
    """A document-level damage (or, one time in four, a text one)."""
    try:
        doc = json.loads(text)
    except (ValueError, RecursionError):
        return mutate_text(text, rng)
    if rng.random() < 0.25:
        return mutate_text(text, rng)
    nodes = list(_nodes(doc))
    path, value = nodes[int(rng.integers(len(nodes)))]  # values are the document's own: changed in place
    kind = int(rng.integers(5))
    if kind == 0:  # a value of another kind
        doc = _set(doc, path, copy.deepcopy(JSON_EXTREMES[int(rng.integers(len(JSON_EXTREMES)))]))
    elif kind == 1 and isinstance(value, dict) and value:  # a key deleted
        del value[list(value)[int(rng.integers(len(value)))]]
    elif kind == 2 and isinstance(value, dict):  # an unknown key
        value[f"unknown_{int(rng.integers(100))}"] = 1
    elif kind == 3:  # a deep nest
        depth = int(rng.choice([50, 5000, 200_000]))
        return json.dumps(_set(doc, path, None)).replace("null", "[" * depth + "]" * depth, 1)
    elif isinstance(value, (int, float)) and not isinstance(value, bool):  # a number at the edge of its range
        doc = _set(doc, path, float(rng.choice([np.nan, np.inf, -np.inf, 1e300, -1e300, 0.0, -value])))
    try:
        return json.dumps(doc, indent=1)
    except (ValueError, TypeError):
        return text


def check_case(kind: str, text: str, seeds: Seeds, workdir: Path, time_limit_s: float) -> str:
    """'read', 'refused', or raises with the failure."""
    for old in workdir.rglob("*"):
        if old.is_file():
            old.unlink()
    path = workdir / ("sigma.csv" if kind == "sigma" else "mocapfill-summary.json" if kind == "summary"
                      else f"{kind}.json")
    path.write_text(text, encoding="utf-8", errors="surrogateescape")
    with time_limit(time_limit_s):
        try:
            if kind == "sigma":
                s = read_sigma_csv(path, seeds.take)
                given = s.source >= 0
                assert not (given & ~seeds.filled).any(), "σ accepted for a sample the fill did not fill"
                assert (np.isnan(s.sigma[given]) | (s.sigma[given] >= 0)).all(), "a negative σ accepted"
            elif kind == "blend":
                model = BlendModel.load(path)
                result = blend(seeds.estimates, model)
                seen = ~seeds.take.missing
                assert np.array_equal(result.motion.positions[seen], seeds.take.positions[seen]), \
                    "an accepted blend changed an observed sample"
                assert np.isfinite(result.motion.positions[result.filled]).all(), "an accepted blend filled NaN"
                assert result.n_filled > 0, "an accepted blend filled nothing"
            elif kind == "online":
                OnlineBlendModel.load(path)
            elif kind == "uncertainty":
                UncertaintyModel.load(path)
            else:
                earlier_records(workdir)
        except (MotionFileError, ValueError) as exc:
            if kind in ("sigma", "summary"):
                assert isinstance(exc, MotionFileError), f"refused with {type(exc).__name__}, not MotionFileError"
            assert "\n" not in str(exc), "a refusal of more than one line"
            return "refused"
        return "read"


def fuzz(data_dir: Path, cases: int, seed: int, time_limit_s: float = 20.0, progress: bool = False) -> Report:
    rng = np.random.default_rng(seed)
    report = Report()
    with tempfile.TemporaryDirectory(prefix="mocapfill-fuzz-files-") as tmp:
        seeds = Seeds(data_dir, Path(tmp))
        kinds = seeds.kinds()
        workdir = Path(tmp) / "case"
        workdir.mkdir()
        for case in range(cases):
            kind, text = kinds[case % len(kinds)]
            damage = mutate_text if kind == "sigma" else mutate_json
            for _ in range(int(rng.integers(1, 4))):
                text = damage(text, rng)
            record(report, f"case {case} (seed {seed}, {kind})",
                   lambda: check_case(kind, text, seeds, workdir, time_limit_s),
                   lambda outcome: (Path(tmp).parent / f"mocapfill-fuzz-files-{outcome}-{seed}-{case}-{kind}")
                   .write_text(text, encoding="utf-8", errors="surrogateescape"), time_limit_s, progress)
    return report


def main(argv: list[str] | None = None) -> int:
    return run_main(argv, __doc__, fuzz, 5000, "read, and what was read works")


if __name__ == "__main__":
    sys.exit(main())
