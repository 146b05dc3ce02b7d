"""Score a fill on every complete take (by subject) and evaluation case, to a JSON table.

    .venv/bin/python -m benchmarks.score_default [--method auto] --out FILE

Rows: subject, take, case, seed, Σ squared error (cm²), coordinates scored, samples left
unfilled, seconds. ``benchmarks.blend_cv`` compares its cross-validated blends with such a
table; run with ``PYTHONPATH=<an older checkout>/src`` it scores that version's fill on the
same gaps.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

from mocapfill.methods import get_method

from .harness import EVAL_CASES, EVAL_SEEDS, corrupt, eval_mask, squared_error, takes


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--method", default="auto")
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--cases", nargs="*", default=list(EVAL_CASES))
    args = ap.parse_args()
    method = get_method(args.method, edges="fill")
    rows = []
    for take in takes():
        for case in args.cases:
            for seed in EVAL_SEEDS:
                mask = eval_mask(take.motion, case, seed)
                t0 = time.perf_counter()
                filled = method.transform(corrupt(take.motion, mask)).motion
                sse, n, left = squared_error(take.motion, filled, mask)
                rows.append({"subject": take.subject, "take": take.name, "case": case, "seed": seed, "sse_cm2": sse,
                             "n": n, "unfilled": left, "seconds": round(time.perf_counter() - t0, 2)})
                print(take.name, case, seed, f"{(sse / max(n, 1)) ** 0.5:.3f} cm", rows[-1]["seconds"], "s", flush=True)
    args.out.write_text(json.dumps({"method": args.method, "rows": rows}, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
