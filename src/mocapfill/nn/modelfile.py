"""The model file: weights, configuration, normalisation, labels and a training summary.

One ``torch.save`` dictionary of plain types and tensors, read here without torch
(:mod:`mocapfill.nn.ptfile`: plain types and tensors only, every tensor onto the CPU whatever
device trained it, so a file from a GPU runs anywhere); the network it holds is read into its
numpy form (:mod:`mocapfill.nn.arrays`), which is what a fill runs. Writing the file, and the
torch modules that train, are :mod:`mocapfill.nn.models`.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import BinaryIO, Callable

import numpy as np

from ..io.errors import MotionFileError
from ..io.inputs import check_input_file
from .arrays import LSTMNetArrays, WindowNetArrays
from .config import NetworkConfig
from .preprocessing import Normaliser
from .ptfile import read_torch_file

FORMAT = "mocapfill-model"
VERSION = 1


@dataclass
class TrainedModel:
    """A trained network and what it needs to run: its settings, markers, frame rate and
    normaliser. ``net``: the torch module (:mod:`mocapfill.nn.models`: one built to train, or
    trained) or its numpy form (:mod:`mocapfill.nn.arrays`: one read from a file); both have
    ``numpy()``, the numpy form that inference runs, and ``state_dict()``.

    Examples
    --------
    >>> import numpy as np
    >>> from mocapfill import read_motion, sample_path
    >>> take = read_motion(sample_path()).frames(0, 60)
    >>> import torch
    >>> from mocapfill.nn.config import NetworkConfig
    >>> from mocapfill.nn.modelfile import TrainedModel
    >>> from mocapfill.nn.models import build_net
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
    net: object  # LSTMNet | WindowNet (torch) or LSTMNetArrays | WindowNetArrays (numpy)
    summary: dict = field(default_factory=dict)

    @property
    def pose_dim(self) -> int:
        return 3 * len(self.labels)


def numpy_net(config: NetworkConfig, n_markers: int, state) -> LSTMNetArrays | WindowNetArrays:
    """The numpy form of the network ``config`` describes, for ``n_markers`` markers, of the
    weights ``state`` (numpy arrays by ``state_dict`` names); ValueError for weights missing,
    extra or of another shape.

    Examples
    --------
    >>> from mocapfill.nn.config import NetworkConfig
    >>> numpy_net(NetworkConfig(width=8, depth=1), 41, {})
    Traceback (most recent call last):
    ...
    ValueError: LSTMNet: missing weights lstm.weight_ih_l0, lstm.weight_hh_l0, lstm.bias_ih_l0, lstm.bias_hh_l0
    """
    if config.model == "lstm":
        return LSTMNetArrays(state, 3 * n_markers, config.width, config.depth)
    return WindowNetArrays(state, 3 * n_markers, config.sequence_length, config.width, config.depth)


def load_torch_file(path: Path, what: str, read: Callable[[BinaryIO], object] = read_torch_file) -> object:
    """What ``torch.save`` wrote to ``path``, read by ``read`` (by default without torch, plain
    types and tensors as numpy arrays, :func:`~mocapfill.nn.ptfile.read_torch_file`: a crafted
    pickle cannot run code; training reads its checkpoints with ``torch.load(weights_only=True)``
    onto its device), or MotionFileError naming the file: missing, unreadable, or not one
    ``read`` takes (truncated, another kind of file, a pickle of other objects). The reader's own
    message is not passed on: torch's, for a pickle it refuses, advises ``weights_only=False``,
    which is the one thing not to do with a file of unknown origin.

    Examples
    --------
    >>> import tempfile, torch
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
            return read(fh)
        except Exception:  # noqa: BLE001 - truncated, not torch's, a refused pickle
            raise MotionFileError(path, f"damaged or not a mocapfill {what} file") from None


def read_payload(path: Path, form: str, version: int, what: str) -> dict:
    """The ``torch.save`` dictionary of a model file of format ``form`` (weights only, onto the
    CPU: :func:`load_torch_file`), or MotionFileError naming the file: missing, unreadable,
    another format (``what`` names the kind of file in the message; another mocapfill file is
    named by its own format), or a version newer than ``version``.

    Examples
    --------
    >>> import tempfile, torch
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
    """The trained network in the file ``path``, in its numpy form (:mod:`mocapfill.nn.arrays`;
    read without torch), or MotionFileError naming the file.

    Examples
    --------
    >>> from mocapfill.shipped import LSTM, shipped
    >>> model = load_model(shipped(LSTM))
    >>> model.config.model, len(model.labels), model.rate, type(model.net).__name__
    ('lstm', 41, 120.0, 'LSTMNetArrays')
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
        net = numpy_net(config, len(labels), payload["state_dict"])  # refuses missing, extra or wrong-shaped weights
        summary = payload.get("summary", {})
    except Exception as exc:  # noqa: BLE001 - whatever field is damaged, the user's problem is the same
        problem = str(exc).splitlines()[0][:160] if str(exc) else type(exc).__name__
        raise MotionFileError(path, f"damaged mocapfill model file ({type(exc).__name__}: {problem})") from None
    return TrainedModel(config, tuple(labels), rate, normaliser, net, summary if isinstance(summary, dict) else {})
