"""How the online (causal) network fill joins a gap to where its marker was last seen
(``nn.inference.JOIN_TAU_S``).

    .venv/bin/python benchmarks/online_join.py

On the shipped network's validation takes (02_01, HDM_dg) and the rendered motions held out
of its training (never 85_02), cases r20, l3, l30 (evaluation.cases), 2 seeds: the online
fill's RMSE (cm) over the removed samples, raw (no join) and with the offset at the gap's
start fading with each time constant.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

from mocapfill import read_motion  # noqa: E402
from mocapfill.evaluation.cases import case_mask  # noqa: E402
from mocapfill.evaluation.runner import score_fill  # noqa: E402
from mocapfill.fill.auto import shipped_model_path  # noqa: E402
from mocapfill.fill.network import NetworkFill  # noqa: E402
from mocapfill.nn.modelfile import load_model  # noqa: E402
from mocapfill.synth.corpus import render_corpus  # noqa: E402

DATA = ROOT.parent / "shared" / "data"
VALIDATION = ["c3d/cmu41/02_01.c3d", "c3d/hdm05/HDM_dg_06-03_03_120.c3d"]
RENDERED = ("13_11", "13_13", "14_04", "14_21", "14_37")
TAUS = (None, 0.25, 1.0, 4.0, float("inf"))


def main() -> int:
    model = load_model(shipped_model_path())
    takes = [read_motion(DATA / rel) for rel in VALIDATION]
    takes += [m for name, m in render_corpus(DATA) if name.startswith("daz") and name.split(":")[1] in RENDERED]
    print(f"{'join':<14}" + "".join(f"{c:>8}" for c in ("r20", "l3", "l30")))
    for tau in TAUS:
        row = []
        for case in ("r20", "l3", "l30"):
            vals = [score_fill(NetworkFill(model, online=True, join_ends=tau is not None, join_tau_s=tau), take,
                               case_mask(take, case, seed)).rmse_cm for take in takes for seed in (0, 1)]
            row.append(np.mean(vals))
        label = "none (raw)" if tau is None else f"tau {tau:g} s"
        print(f"{label:<14}" + "".join(f"{v:>8.3f}" for v in row), flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
