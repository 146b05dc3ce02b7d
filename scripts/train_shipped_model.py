"""Train the model that ships in the package (src/mocapfill/data/models/lstm-cmu41.pt).

    .venv/bin/python scripts/train_shipped_model.py [--epochs 80] [--device cpu] [--resume]

Data (docs/synth.md shows why rendered takes are in and augmentation is not): the real
41-marker takes 85_12, 135_02 and HDM_bd, plus every AMC and Daz BVH motion of
../shared/data rendered with the shipped layouts, except the validation takes' own motions
(02_01, HDM_dg) and the held-out rendered motions in HELD_OUT (used to measure the default
fill's weights). Validation: 02_01 and HDM_dg (real). Never seen: 85_02 (the paper's test
take). Then writes the model card (lstm-cmu41.md) next to the model.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))
sys.path.insert(0, str(ROOT / "scripts"))

from mocapfill import read_motion  # noqa: E402
from mocapfill.nn.config import NetworkConfig  # noqa: E402
from mocapfill.nn.models import save_model  # noqa: E402
from mocapfill.nn.training import Trainer  # noqa: E402
from mocapfill.synth.corpus import render_corpus  # noqa: E402

DATA = ROOT.parent / "shared" / "data"
REAL_TRAIN = ["c3d/cmu41/85_12.c3d", "c3d/cmu41/135_02.c3d", "c3d/hdm05/HDM_bd_01-02_01_120.c3d"]
VAL = ["c3d/cmu41/02_01.c3d", "c3d/hdm05/HDM_dg_06-03_03_120.c3d"]
HELD_OUT = {"02_01", "HDM_dg_06-03_03_120", "13_11", "13_13", "14_04", "14_21", "14_37"}
OUT = ROOT / "src/mocapfill/data/models/lstm-cmu41.pt"
SETTINGS = dict(model="lstm", width=512, depth=2, long_gap_probability=0.5, long_gap_markers=30, patience=12)


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--epochs", type=int, default=80)
    ap.add_argument("--device", default=None)
    ap.add_argument("--resume", action="store_true")
    ap.add_argument("--output", default=str(OUT))
    args = ap.parse_args()
    real = [read_motion(DATA / p) for p in REAL_TRAIN]
    rendered = [m for _, m in render_corpus(DATA, exclude=HELD_OUT)]
    val = [read_motion(DATA / p) for p in VAL]
    cfg = NetworkConfig(epochs=args.epochs, **SETTINGS)
    trainer = Trainer(cfg, real + rendered, val, device=args.device, log=lambda s: print(s, flush=True))
    ckpt = ROOT / "runs" / (Path(args.output).stem + ".ckpt")
    ckpt.parent.mkdir(exist_ok=True)
    if args.resume and ckpt.exists():
        trainer.load_checkpoint(ckpt)
    model = trainer.fit(checkpoint=ckpt)
    model.summary["train"] = REAL_TRAIN + [f"{len(rendered)} rendered motions (all but {sorted(HELD_OUT)})"]
    model.summary["val"] = VAL
    save_model(model, args.output)
    print(f"wrote {args.output}")
    from model_card import main as write_card

    return write_card(args.output)


if __name__ == "__main__":
    sys.exit(main())
