"""Mutation fuzzer for the text readers: TRC, CSV, BVH and ASF/AMC.

Each case takes a small crop of a real file, damages it (a number or a declared count
replaced by an extreme or garbled one, a line deleted, doubled or cut, bytes inserted or
deleted, separators swapped) and checks that mocapfill either reads it, keeping every value
it holds (TRC and CSV: every number cell of a coordinate column is a finite coordinate, and
the take writes back and reads again unchanged), or refuses it with a MotionFileError; any
other exception, or a case running past its time limit, is a failure.

In the suite it runs a few hundred cases (tests/test_fuzz.py); standalone, as many as asked:

    .venv/bin/python tests/fuzz_text.py --cases 5000 --seed 1
"""

from __future__ import annotations

import csv
import io
import sys
import tempfile
from pathlib import Path

import numpy as np
from fuzzing import Report, record, time_limit
from fuzzing import main as run_main

#: What a damaged cell or count becomes.
EXTREMES = ("", "nan", "NaN", "inf", "-inf", "1e999", "-1e308", "1e308", "0", "-1", "99999999999", "1e12",
            "abc", "1,5", "--", "0x10", "1e-320", " ", "\t", "12.5.3", "+", "e5")


def _crop_trc(text: str, frames: int) -> str:
    lines = text.splitlines()
    names, values = lines[1].split("\t"), lines[2].split("\t")
    values[names.index("NumFrames")] = str(frames)
    return "\n".join(lines[:2] + ["\t".join(values)] + lines[3:5] + lines[5:][:frames + 1]) + "\n"


def _crop_bvh(text: str, frames: int) -> str:
    lines = text.splitlines()
    at = next(i for i, line in enumerate(lines) if line.strip() == "MOTION")
    return "\n".join(lines[:at + 1] + [f"Frames: {frames}", lines[at + 2]] + lines[at + 3:at + 3 + frames]) + "\n"


def _crop_amc(text: str, frames: int) -> str:
    out, seen = [], 0
    for line in text.splitlines():
        if line.strip().isdigit():
            seen += 1
            if seen > frames:
                break
        out.append(line)
    return "\n".join(out) + "\n"


def seed_cases(data: Path) -> list[tuple[str, dict[str, str]]]:
    """(suffix, {file name: text}): small crops of real files; the first name is the one read."""
    ballet = (data / "trc/other/MOTEK_ballet_reduced.trc").read_text()
    written = io.StringIO()
    rows = list(csv.reader(io.StringIO((data / "csv/cmu/kucherenko_Test_seq.csv").read_text())))[:25]
    csv.writer(written, lineterminator="\n").writerows(rows)
    gait_csv = "\n".join((data / "csv/other/mogapfill_gait-raw.csv").read_text().splitlines()[:25]) + "\n"
    asf = (data / "amc/cmu/02.asf").read_text()
    amc = _crop_amc((data / "amc/cmu/02_01.amc").read_text(), 12)
    return [
        (".trc", {"a.trc": _crop_trc(ballet, 20)}),
        (".trc", {"a.trc": _crop_trc((data / "trc/other/Gait.trc").read_text(), 20)}),
        (".csv", {"a.csv": written.getvalue()}),
        (".csv", {"a.csv": gait_csv}),
        (".csv", {"a.csv": "# units=mm rate=30\n" + "\n".join(
            ";".join(c.replace(".", ",") for c in row.split(",")) for row in written.getvalue().splitlines()) + "\n"}),
        (".bvh", {"a.bvh": _crop_bvh((data / "bvh/cmu/daz/01_01.bvh").read_text(), 12)}),
        (".amc", {"a.amc": amc, "a.asf": asf}),
        (".amc", {"a.asf": asf, "a.amc": amc}),  # the skeleton is the one damaged
    ]


def mutate(text: str, rng: np.random.Generator) -> str:
    lines = text.split("\n")
    kind = int(rng.integers(8))
    i = int(rng.integers(len(lines)))
    if kind in (0, 1, 2):  # a token (a number, a count, a name) replaced
        tokens = lines[i].replace(",", "\t").replace(";", "\t").split("\t") if "\t" in lines[i] or "," in lines[i] \
            or ";" in lines[i] else lines[i].split(" ")
        if tokens:
            j = int(rng.integers(len(tokens)))
            tokens[j] = str(rng.choice(EXTREMES))
            sep = "\t" if "\t" in lines[i] else "," if "," in lines[i] else ";" if ";" in lines[i] else " "
            lines[i] = sep.join(tokens)
    elif kind == 3:  # a line deleted or doubled
        if rng.random() < 0.5:
            del lines[i]
        else:
            lines.insert(i, lines[i])
    elif kind == 4:  # cut short
        flat = "\n".join(lines)
        return flat[:int(rng.integers(0, len(flat) + 1))]
    elif kind == 5:  # random characters inserted
        k = int(rng.integers(len(lines[i]) + 1))
        junk = "".join(rng.choice(list("0123456789.-+eE,;\t {}:#*xX\n")) for _ in range(int(rng.integers(1, 8))))
        lines[i] = lines[i][:k] + junk + lines[i][k:]
    elif kind == 6:  # characters deleted
        k = int(rng.integers(len(lines[i]) + 1))
        lines[i] = lines[i][:k] + lines[i][k + int(rng.integers(1, 6)):]
    else:  # separators swapped
        a, b = rng.choice(["\t", ",", ";", " "], size=2, replace=False)
        lines[i] = lines[i].replace(str(a), str(b))
    return "\n".join(lines)


def _coordinate_cells(path: Path, suffix: str) -> int:
    """Number cells in the coordinate columns of a TRC or CSV file, as its layout says."""
    def finite(c: str, comma: bool = False) -> bool:
        try:
            return bool(np.isfinite(float(c.strip().replace(",", ".") if comma else c.strip())))
        except ValueError:
            return False

    text = path.read_text(encoding="utf-8", errors="replace")
    if suffix == ".trc":
        return sum(finite(c) for line in text.splitlines()[5:] if line.strip() for c in line.split("\t")[2:])
    body = [line for line in text.splitlines() if line.strip() and not line.lstrip().startswith("#")]
    delimiter = ";" if body[0].count(";") > body[0].count(",") else ","
    rows = list(csv.reader(io.StringIO("\n".join(body)), delimiter=delimiter))
    comma = delimiter == ";"
    head = [c.strip().lower() for c in rows[0]]
    if all(c == "" or finite(c, comma) or c in ("nan",) for c in head):
        return sum(finite(c, comma) for row in rows for c in row)
    skip = {j for j, c in enumerate(head) if c in ("frame", "frame#", "frames", "index", "", "time", "t",
                                                   "time (s)", "time_s", "seconds")}
    return sum(finite(c, comma) for row in rows[1:] for j, c in enumerate(row) if j not in skip)


def check_case(files: dict[str, str], suffix: str, workdir: Path, time_limit_s: float) -> str:
    """'read', 'refused', or raises with the failure."""
    from mocapfill import MotionFileError, read_motion, write_motion

    for old in workdir.iterdir():
        old.unlink()
    for name, text in files.items():
        (workdir / name).write_text(text, encoding="utf-8")
    src = workdir / f"a{suffix}"
    with time_limit(time_limit_s):
        try:
            motion = read_motion(src)
        except MotionFileError as exc:
            assert "\n" not in str(exc), "a refusal of more than one line"
            return "refused"
        assert np.isfinite(motion.positions[~motion.missing]).all(), "a sample read as infinite"
        if suffix in (".trc", ".csv"):
            held = _coordinate_cells(src, suffix)
            kept = int(np.isfinite(motion.positions).sum())
            assert kept == held, f"{held} number cells in coordinate columns, {kept} coordinates read"
            out = workdir / f"out{suffix}"
            write_motion(motion, out)
            back = read_motion(out)
            assert np.array_equal(back.positions, motion.positions, equal_nan=True), "the write-back differs"
        return "read"


def fuzz(data_dir: Path, cases: int, seed: int, time_limit_s: float = 20.0, progress: bool = False) -> Report:
    rng = np.random.default_rng(seed)
    seeds = seed_cases(data_dir)
    report = Report()
    with tempfile.TemporaryDirectory(prefix="mocapfill-fuzz-text-") as tmp:
        workdir = Path(tmp) / "case"
        workdir.mkdir()
        for case in range(cases):
            suffix, files = seeds[case % len(seeds)]
            files = dict(files)
            target = next(iter(files))
            for _ in range(int(rng.integers(1, 4))):
                files[target] = mutate(files[target], rng)
            record(report, f"case {case} (seed {seed}, {target})",
                   lambda: check_case(files, suffix, workdir, time_limit_s),
                   lambda kind: (Path(tmp).parent / f"mocapfill-fuzz-text-{kind}-{seed}-{case}-{target}")
                   .write_text(files[target]), time_limit_s, progress)
    return report


def main(argv: list[str] | None = None) -> int:
    return run_main(argv, __doc__, fuzz, 5000, "read, keeping every value")


if __name__ == "__main__":
    sys.exit(main())
