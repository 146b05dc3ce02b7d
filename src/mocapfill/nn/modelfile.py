"""The model file: weights, configuration, normalisation, labels and a training summary.

One ``torch.save`` dictionary of plain types and tensors, loaded with ``weights_only=True``
onto the CPU whatever device trained it, so a file from a GPU runs anywhere.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import torch

from ..io.errors import MotionFileError
from .config import NetworkConfig
from .models import LSTMNet, WindowNet
from .preprocessing import Normaliser

FORMAT = "mocapfill-model"
VERSION = 1


@dataclass
class TrainedModel:
    config: NetworkConfig
    labels: tuple[str, ...]  # marker names the network expects, in order
    rate: float
    normaliser: Normaliser
    net: torch.nn.Module
    summary: dict = field(default_factory=dict)

    @property
    def pose_dim(self) -> int:
        return 3 * len(self.labels)


def build_net(config: NetworkConfig, n_markers: int) -> torch.nn.Module:
    if config.model == "lstm":
        return LSTMNet(3 * n_markers, config.width, config.depth, config.dropout)
    return WindowNet(3 * n_markers, config.sequence_length, config.width, config.depth, config.dropout)


def save_model(model: TrainedModel, path: str | os.PathLike[str], overwrite: bool = True) -> None:
    from ..io.atomic import atomic_path

    payload = {
        "format": FORMAT,
        "version": VERSION,
        "config": model.config.to_dict(),
        "labels": list(model.labels),
        "rate": float(model.rate),
        "normaliser": model.normaliser.to_dict(),
        "state_dict": {k: v.detach().cpu() for k, v in model.net.state_dict().items()},
        "summary": model.summary,
    }
    with atomic_path(path, overwrite=overwrite) as tmp:
        torch.save(payload, tmp)


def read_payload(path: Path, form: str, version: int, what: str) -> dict:
    """The ``torch.save`` dictionary of a model file of format ``form`` (weights only, onto the
    CPU), or MotionFileError naming the file: missing, unreadable, another format (``what``
    names the kind of file in the message), or a version newer than ``version``."""
    if not path.exists():
        raise MotionFileError(path, "no such model file")
    try:
        payload = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:  # noqa: BLE001 - any unreadable file is the same problem to the user
        raise MotionFileError(path, f"not a mocapfill {what} file ({type(exc).__name__})") from None
    if not isinstance(payload, dict) or payload.get("format") != form:
        raise MotionFileError(path, f"not a mocapfill {what} file")
    if payload.get("version", 0) > version:
        raise MotionFileError(path, f"{what} file version {payload['version']} is newer than this mocapfill reads")
    return payload


def load_model(path: str | os.PathLike[str]) -> TrainedModel:
    path = Path(path)
    payload = read_payload(path, FORMAT, VERSION, "model")
    try:
        config = NetworkConfig.from_dict(payload["config"])
        labels = payload["labels"]
        if not isinstance(labels, (list, tuple)) or not labels or not all(isinstance(x, str) for x in labels):
            raise ValueError("labels must be a list of marker names")
        rate = float(payload["rate"])
        if not (math.isfinite(rate) and rate > 0):
            raise ValueError(f"rate {rate} is not a positive frame rate")
        normaliser = Normaliser.from_dict(payload["normaliser"])
        if normaliser.mean_pose.shape != (3 * len(labels),) or not np.isfinite(normaliser.mean_pose).all() \
                or not (math.isfinite(normaliser.scale) and normaliser.scale > 0):
            raise ValueError(f"normaliser does not fit {len(labels)} markers")
        net = build_net(config, len(labels))
        net.load_state_dict(payload["state_dict"])  # refuses missing, extra or wrong-shaped weights
        summary = payload.get("summary", {})
    except Exception as exc:  # noqa: BLE001 - whatever field is damaged, the user's problem is the same
        problem = str(exc).splitlines()[0][:160] if str(exc) else type(exc).__name__
        raise MotionFileError(path, f"damaged mocapfill model file ({type(exc).__name__}: {problem})") from None
    net.eval()
    return TrainedModel(config, tuple(labels), rate, normaliser, net, summary if isinstance(summary, dict) else {})
