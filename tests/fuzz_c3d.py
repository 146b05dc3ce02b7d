"""Mutation fuzzer for the C3D reader and write-back.

Each case takes a real C3D file, damages it (bit flips, random bytes, extreme header words,
truncation, inserted or deleted bytes) in the header, the parameter section or the data,
and checks that mocapfill either reads it, fills it and writes it back, or refuses it with a
MotionFileError; any other exception, or a case running past its time limit, is a failure.

In the suite it runs a few hundred cases (tests/test_fuzz.py); standalone, as many as asked:

    .venv/bin/python tests/fuzz_c3d.py --cases 20000 --seed 1
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

import numpy as np
from fuzzing import Report, record, time_limit
from fuzzing import main as run_main

SEED_FILES = (
    "c3d/cmu41/02_01.c3d",  # Intel float, 41 markers
    "c3d/samples/c3d.org/sample01/Eb015si.c3d",  # MIPS integer, analog
    "c3d/samples/c3d.org/sample01/Eb015vr.c3d",  # DEC float, analog
    "c3d/samples/btk_others/Analysis.c3d",  # DEC, model outputs
    "c3d/samples/c3d.org/sample18/bad_parameter_section.c3d",  # already damaged
)


def _region(blob: bytes, rng: np.random.Generator) -> tuple[int, int]:
    """Pick the header, the parameter section or the data section, weighted to the first two
    (where the parsing decisions are)."""
    params = (max(blob[0], 2) - 1) * 512
    data = min(len(blob), params + (blob[params + 2] if params + 2 < len(blob) else 1) * 512)
    which = rng.choice(3, p=[0.35, 0.45, 0.2])
    lo, hi = [(0, 512), (params, data), (data, len(blob))][which]
    lo = min(lo, len(blob) - 1)
    hi = min(max(hi, lo + 1), len(blob))
    return lo, hi


def mutate(blob: bytes, rng: np.random.Generator) -> bytes:
    b = bytearray(blob)
    kind = rng.integers(7)
    lo, hi = _region(blob, rng)
    if kind == 0:  # flip a few bits
        for _ in range(rng.integers(1, 9)):
            i = int(rng.integers(lo, hi))
            b[i] ^= 1 << int(rng.integers(8))
    elif kind == 1:  # random bytes over a short run
        i = int(rng.integers(lo, hi))
        n = int(rng.integers(1, 17))
        b[i:i + n] = rng.integers(0, 256, size=len(b[i:i + n]), dtype=np.uint8).tobytes()
    elif kind == 2:  # an extreme value in a header word or a parameter's length/type bytes
        i = int(rng.integers(lo, hi))
        b[i:i + 2] = bytes(rng.choice([b"\x00\x00", b"\xff\xff", b"\x00\x80", b"\xff\x7f", b"\x01\x00"]))
    elif kind == 3:  # truncate
        b = b[:int(rng.integers(0, len(b)))]
    elif kind == 4:  # insert bytes
        i = int(rng.integers(lo, hi))
        b[i:i] = rng.integers(0, 256, size=int(rng.integers(1, 600)), dtype=np.uint8).tobytes()
    elif kind == 5:  # delete bytes
        i = int(rng.integers(lo, hi))
        del b[i:i + int(rng.integers(1, 600))]
    else:  # another processor byte
        p = (max(b[0], 2) - 1) * 512 + 3
        if p < len(b):
            b[p] = int(rng.choice([83, 84, 85, 86, 0, 255]))
    return bytes(b)


def check_case(blob: bytes, workdir: Path, time_limit_s: float) -> str:
    """'read', 'refused', or raises with the failure."""
    from mocapfill import MotionFileError, read_motion, write_motion
    from mocapfill.methods import get_method

    src = workdir / "case.c3d"
    out = workdir / "out.c3d"
    src.write_bytes(blob)
    if out.exists():
        out.unlink()
    with time_limit(time_limit_s):
        try:
            motion = read_motion(src)
        except MotionFileError:
            return "refused"
        result = get_method("linear").fit_transform(motion)
        try:
            write_motion(result.motion, out, inputs=(src,))
        except MotionFileError:
            assert not out.exists(), "a refused write left an output"
            return "refused"
        assert src.read_bytes() == blob, "the input was modified"
        back = read_motion(out)
        observed = ~motion.missing
        assert np.array_equal(back.positions[observed], motion.positions[observed]), "observed samples changed"
        return "read"


def fuzz(data_dir: Path, cases: int, seed: int, time_limit_s: float = 20.0, progress: bool = False) -> Report:
    rng = np.random.default_rng(seed)
    seeds = [(data_dir / rel).read_bytes() for rel in SEED_FILES]
    report = Report()
    with tempfile.TemporaryDirectory(prefix="mocapfill-fuzz-") as tmp:
        workdir = Path(tmp)
        for case in range(cases):
            base = seeds[case % len(seeds)]
            blob = base
            for _ in range(int(rng.integers(1, 4))):
                blob = mutate(blob, rng) if len(blob) > 4 else blob
            record(report, f"case {case} (seed {seed})", lambda: check_case(blob, workdir, time_limit_s),
                   lambda kind: (workdir.parent / f"mocapfill-fuzz-{kind}-{seed}-{case}.c3d").write_bytes(blob),
                   time_limit_s, progress)
    return report


def main(argv: list[str] | None = None) -> int:
    return run_main(argv, __doc__, fuzz, 10000, "read and written back")


if __name__ == "__main__":
    sys.exit(main())
