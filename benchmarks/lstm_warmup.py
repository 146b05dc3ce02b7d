"""How long a warm-up the batched offline LSTM pass needs (``nn.inference.WARMUP``).

    .venv/bin/python -m benchmarks.lstm_warmup

On validation takes (02_01, HDM_dg, and 135_02, which the shipped network trained on but
whose 5202 frames make many segments), cases r20, l3, l30 (evaluation.cases, seed 0): the
largest and mean difference (mm) over the removed samples between the single causal pass
and the batched pass with each warm-up.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from mocapfill import read_motion
from mocapfill.evaluation.cases import case_mask
from mocapfill.corruption import apply_mask
from mocapfill.shipped import LSTM, shipped
from mocapfill.nn.inference import reconstruct, segment_plan
from mocapfill.nn.modelfile import load_model
from mocapfill.nn.preprocessing import hip_centre
from mocapfill.nn.markers import match_markers

from .harness import DATA, recorded

TAKES = ["c3d/cmu41/02_01.c3d", "c3d/hdm05/HDM_dg_06-03_03_120.c3d", "c3d/cmu41/135_02.c3d"]


def main() -> int:
    model = load_model(shipped(LSTM))
    print(f"{'take':<24}{'case':<6}{'warm-up':>8}{'segments':>10}{'max mm':>10}{'mean mm':>10}")
    for rel in TAKES:
        take = read_motion(DATA / rel)
        take = take.select(match_markers(take, model.labels))
        for case in ("r20", "l3", "l30"):
            mask = case_mask(take, case, 0)
            gappy = take.with_positions(apply_mask(take.positions, mask))
            centred = gappy.positions * gappy.scale_to_mm() - hip_centre(gappy)[:, None]
            one = reconstruct(model, centred, sequential=True)
            for warmup in (30, 60, 120, 240):
                diff = np.linalg.norm(one - reconstruct(model, centred, warmup=warmup, batch=16), axis=2)[mask]
                print(f"{Path(rel).stem:<24}{case:<6}{warmup:>8}{segment_plan(take.n_frames, warmup, 16)[0]:>10}"
                      f"{diff.max():>10.4f}{diff.mean():>10.5f}")
    return 0


if __name__ == "__main__":
    with recorded("lstm_warmup"):
        status = main()
    raise SystemExit(status)
