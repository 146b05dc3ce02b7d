"""Write the model card of a trained model: data and split, settings, schedule, time and
hardware, validation and test figures (85_02, the paper's test take, is in no training set; it is a
development take all the same: its subject's 85_12 is).

    .venv/bin/python scripts/model_card.py src/mocapfill/data/models/lstm-cmu41.pt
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
from mocapfill.nn.network_fill import NetworkFill  # noqa: E402
from mocapfill.nn.modelfile import load_model  # noqa: E402

DATA = ROOT.parent / "shared" / "data"
TEST = "c3d/cmu41/85_02.c3d"
# What the summary cannot say: how the shipped model's training ended and on what.
NOTES = {"lstm-cmu41.pt": "Trained on this project's 2-core CPU machine with one thread (`OMP_NUM_THREADS=1`; "
                          "no GPU was lent), in two runs: epochs 1-53 in one session and 54-65 resumed from the "
                          "epoch-53 checkpoint (`--resume`) in the next; early stopping ended it at epoch 65, "
                          "twelve epochs after the best, and the weights are those of epoch 53."}
CASES = ("r10", "r20", "r30", "l3", "l30")


def main(path: str) -> int:
    model = load_model(path)
    s, c = model.summary, model.config
    test = read_motion(DATA / TEST)
    rows = []
    for case in CASES:
        off = [score_fill(NetworkFill(model), test, case_mask(test, case, k)).rmse_cm for k in range(3)]
        on = [score_fill(NetworkFill(model, online=True), test, case_mask(test, case, k)).rmse_cm for k in range(3)]
        rows.append(f"| {case} | {np.mean(off):.2f} ± {np.std(off):.2f} | {np.mean(on):.2f} ± {np.std(on):.2f} |")
        print(rows[-1], flush=True)
    size = Path(path).stat().st_size / 1e6
    history = s.get("history", [])
    card = f"""# Model card: {Path(path).name}

The paper's LSTM (Section 4.1) for the 41-marker CMU set, trained as a denoising autoencoder
(`mocapfill.nn.training`). It is one of the candidates of the default fill (`mocapfill fill`
without `--method`), which blends it with the classical fills gap by gap; alone it is
`--method lstm --model {Path(path).name}`.

- Markers ({len(model.labels)}): {", ".join(model.labels)}; {model.rate:g} Hz; hips-centred, normalised as
  Section 5.1.
- Architecture: {c.model} {c.width} x {c.depth}, dropout {c.dropout}, linear read-out; {size:.1f} MB (float32).
- Training data: {"; ".join(map(str, s.get("train", [])))} ({s.get("train_frames", "?")} frames).
- Validation (early stopping, patience {c.patience}): {", ".join(map(str, s.get("val", [])))}
  ({s.get("val_frames", "?")} frames).
- Never trained on: 85_02 (jump turn), the paper's test take, and the rendered motions held out in
  `scripts/train_shipped_model.py` for the default fill's weights. 85_02 is a development take,
  not an unseen one: 85_12, the same subject doing the same motion, is in the training data, and
  the default fill was tuned with 85_02's results in view.
- Settings: sequence {c.sequence_length}, batch {c.batch_size}, Adam lr {c.learning_rate}, input noise α {c.noise},
  masks: {100 * c.missing_rate:.0f} % of samples in N({c.gap_mean:g}, {c.gap_sd:g})-frame gaps, and in
  {100 * c.long_gap_probability:.0f} % of sequences 1-{c.long_gap_markers} markers missing throughout; seed {c.seed}.
- Schedule: {s.get("epochs", "?")} epochs, best validation RMSE {s.get("best_val_rmse_cm", float("nan")):.2f} cm
  (per coordinate, over masked samples, the training masks), {s.get("training_seconds", "?")} s of
  training, torch {s.get("torch", "?")}. {NOTES.get(Path(path).name, "")}
- Reproduce: `OMP_NUM_THREADS=1 .venv/bin/python scripts/train_shipped_model.py --epochs {s.get("epochs", "?")}`
  (seeded; it writes the model and this card).

## Test: 85_02 (jump turn), simulated gaps

RMSE per coordinate (cm) over the removed samples, mean ± s.d. of 3 gap draws
(`evaluation.cases`: r = random gaps of N(10, 5) frames over 10/20/30 % of the samples,
l3/l30 = one gap of 5 s or the take's length less 1 s on 3 or 30 markers):

Offline fills are joined to the observed samples at each gap's ends (`fills.continuity`, as
the pca and pattern fills are; the raw reconstruction misses them by a little); online the
frame after a gap is not known yet, so each gap is joined to where its marker was last seen,
the offset fading with a 1 s time constant (`nn.inference.OnlineFiller`; on validation takes
it takes the online r20 from 3.84 to 2.66 cm, `benchmarks/online_join.py`).

| case | offline | online (causal, frame by frame) |
|---|---|---|
""" + "\n".join(rows) + f"""

The paper's LSTM on the same take (Table 2, trained on hours of CMU data): 2.52 (10 %),
2.67 (20 %), 3.1 (30 %). The validation curve: {", ".join(f"{h['val_rmse_cm']:.2f}" for h in history[-5:])}
(last five epochs).
"""
    Path(path).with_suffix(".md").write_text(card)
    print(f"wrote {Path(path).with_suffix('.md')}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1]))
