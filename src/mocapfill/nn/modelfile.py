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

from ..io.atomic import atomic_path
from ..io.errors import MotionFileError
from ..io.inputs import check_input_file
from .config import NetworkConfig
from .models import LSTMNet, WindowNet
from .preprocessing import Normaliser

FORMAT = "mocapfill-model"
VERSION = 1


@dataclass
class TrainedModel:
    """A trained network and what it needs to run: its settings, markers, frame rate and normaliser.

    Examples
    --------
    >>> import numpy as np
    >>> from mocapfill import read_motion, sample_path
    >>> take = read_motion(sample_path()).frames(0, 60)
    >>> import torch
    >>> from mocapfill.nn.config import NetworkConfig
    >>> from mocapfill.nn.modelfile import TrainedModel, build_net
    >>> from mocapfill.nn.preprocessing import Normaliser
    >>> config = NetworkConfig(width=8, depth=1)  # a tiny, untrained LSTM of the take's markers
    >>> _ = torch.manual_seed(0)
    >>> model = TrainedModel(config, take.names, take.rate, Normaliser(np.zeros(3 * take.n_points), 1000.0, 0.1),
    ...                      build_net(config, take.n_points).eval())
    >>> model.pose_dim, model.config.model, len(model.labels)
    (123, 'lstm', 41)
    """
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
    """The untrained network ``config`` describes, for ``n_markers`` markers.

    Examples
    --------
    >>> from mocapfill.nn.config import NetworkConfig
    >>> type(build_net(NetworkConfig(width=8, depth=1), 41)).__name__
    'LSTMNet'
    >>> build_net(NetworkConfig(model="window", width=8, depth=1, sequence_length=4), 41).window
    4
    """
    if config.model == "lstm":
        return LSTMNet(3 * n_markers, config.width, config.depth, config.dropout)
    return WindowNet(3 * n_markers, config.sequence_length, config.width, config.depth, config.dropout)


def untrained_model(labels, rate: float, seed: int = 0, **settings) -> TrainedModel:
    """A tiny network of ``labels`` at ``rate`` with random weights (seeded, without touching
    torch's global generator) and a plain normaliser (about the origin, 1 m to one): what the
    examples, tests and timings run where a trained network's accuracy does not matter; never
    for filling a take. ``settings``: the ``NetworkConfig`` fields, 8 units x 1 layer unless
    given.

    Examples
    --------
    >>> model = untrained_model(("LSHO", "RSHO", "C7"), 120.0)
    >>> model.config.width, model.config.depth, model.labels, model.pose_dim
    (8, 1, ('LSHO', 'RSHO', 'C7'), 9)
    >>> untrained_model(("A",), 120.0, model="window", sequence_length=4).net.window
    4
    """
    config = NetworkConfig(**{"width": 8, "depth": 1, **settings})
    with torch.random.fork_rng(devices=[]):
        torch.manual_seed(seed)
        net = build_net(config, len(labels)).eval()
    return TrainedModel(config, tuple(labels), rate, Normaliser(np.zeros(3 * len(labels)), 1000.0, 0.1), net)


def save_model(model: TrainedModel, path: str | os.PathLike[str], overwrite: bool = True) -> None:
    """Write ``model`` to ``path`` (atomically; ``overwrite=False`` refuses an existing file); :func:`load_model` reads it.

    Examples
    --------
    >>> import numpy as np
    >>> from mocapfill import read_motion, sample_path
    >>> take = read_motion(sample_path()).frames(0, 60)
    >>> import torch
    >>> model = untrained_model(take.names, take.rate)  # tiny, random weights
    >>> import os, tempfile
    >>> path = os.path.join(tempfile.mkdtemp(), "lstm.pt")
    >>> save_model(model, path)
    >>> load_model(path).labels == model.labels
    True
    """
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


def load_torch_file(path: Path, what: str, map_location: str | torch.device = "cpu") -> object:
    """What ``torch.save`` wrote to ``path``, read with ``weights_only=True`` (plain types and
    tensors: a crafted pickle cannot run code), or MotionFileError naming the file: missing,
    unreadable, or not one torch can read (truncated, another kind of file, a pickle of other
    objects). PyTorch's own message is not passed on: for a pickle it refuses, it advises
    ``weights_only=False``, which is the one thing not to do with a file of unknown origin.

    Examples
    --------
    >>> import tempfile
    >>> from pathlib import Path
    >>> path = Path(tempfile.mkdtemp()) / "weights.pt"
    >>> torch.save({"format": "x", "w": torch.ones(2)}, path)
    >>> load_torch_file(path, "model")["w"].tolist()
    [1.0, 1.0]
    >>> _ = path.write_bytes(b"not a torch file")
    >>> load_torch_file(path, "model")
    Traceback (most recent call last):
    ...
    mocapfill.io.errors.MotionFileError: ...weights.pt: damaged or not a mocapfill model file
    """
    if not path.exists():
        raise MotionFileError(path, f"no such {what} file")
    check_input_file(path, f"{what} file")  # a FIFO or a device would block or never end
    try:
        fh = open(path, "rb")
    except OSError as exc:
        raise MotionFileError(path, f"cannot read the {what} file ({exc.strerror or type(exc).__name__})") from None
    with fh:
        try:
            return torch.load(fh, map_location=map_location, weights_only=True)
        except Exception:  # noqa: BLE001 - truncated (torch says OSError then), not torch's, a refused pickle
            raise MotionFileError(path, f"damaged or not a mocapfill {what} file") from None


def read_payload(path: Path, form: str, version: int, what: str) -> dict:
    """The ``torch.save`` dictionary of a model file of format ``form`` (weights only, onto the
    CPU: :func:`load_torch_file`), or MotionFileError naming the file: missing, unreadable,
    another format (``what`` names the kind of file in the message; another mocapfill file is
    named by its own format), or a version newer than ``version``.

    Examples
    --------
    >>> import tempfile
    >>> from pathlib import Path
    >>> path = Path(tempfile.mkdtemp()) / "model.pt"
    >>> torch.save({"format": FORMAT, "version": VERSION + 1}, path)
    >>> read_payload(path, FORMAT, VERSION, "model")
    Traceback (most recent call last):
    ...
    mocapfill.io.errors.MotionFileError: ...model.pt: model file version 2 is newer than this mocapfill reads
    >>> torch.save({"format": "mocapfill-bidir", "version": 2}, path)
    >>> read_payload(path, FORMAT, VERSION, "model")
    Traceback (most recent call last):
    ...
    mocapfill.io.errors.MotionFileError: ...model.pt: a mocapfill-bidir file, not a mocapfill model file
    """
    payload = load_torch_file(path, what)
    found = payload.get("format") if isinstance(payload, dict) else None
    if found != form:
        if isinstance(found, str) and found.startswith("mocapfill-"):
            raise MotionFileError(path, f"a {found} file, not a mocapfill {what} file")
        raise MotionFileError(path, f"not a mocapfill {what} file")
    version_found = payload.get("version", 0)
    if isinstance(version_found, bool) or not isinstance(version_found, int):
        raise MotionFileError(path, f"damaged mocapfill {what} file (version {version_found!r})")
    if version_found > version:
        raise MotionFileError(path, f"{what} file version {version_found} is newer than this mocapfill reads")
    return payload


def load_model(path: str | os.PathLike[str]) -> TrainedModel:
    """The trained network in the file ``path`` (onto the CPU, in eval mode), or MotionFileError naming the file.

    Examples
    --------
    >>> from mocapfill.shipped import LSTM, shipped
    >>> model = load_model(shipped(LSTM))
    >>> model.config.model, len(model.labels), model.rate, model.net.training
    ('lstm', 41, 120.0, False)
    """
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
