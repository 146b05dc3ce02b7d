"""How the online (causal) network fill joins a gap to where its marker was last seen
(``nn.inference.JOIN_TAU_S``).

    .venv/bin/python -m benchmarks.online_join

On the shipped network's validation takes (02_01, HDM_dg) and the rendered motions held out
of its training (never 85_02), cases r20, l3, l30 (evaluation.cases), 2 seeds: the online
fill's RMSE (cm) over the removed samples, raw (no join) and with the offset at the gap's
start fading with each time constant.
"""

from __future__ import annotations


import numpy as np

from mocapfill import read_motion
from mocapfill.evaluation.cases import case_mask
from mocapfill.evaluation.runner import score_fill
from mocapfill.shipped import LSTM, shipped
from mocapfill.nn.network_fill import NetworkFill
from mocapfill.nn.modelfile import load_model
from mocapfill.synth.corpus import render_corpus

from .harness import DATA, recorded

VALIDATION = ["c3d/cmu41/02_01.c3d", "c3d/hdm05/HDM_dg_06-03_03_120.c3d"]
RENDERED = ("13_11", "13_13", "14_04", "14_21", "14_37")
TAUS = (None, 0.25, 1.0, 4.0, float("inf"))


def main() -> int:
    model = load_model(shipped(LSTM))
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
    with recorded("online_join"):
        status = main()
    raise SystemExit(status)
