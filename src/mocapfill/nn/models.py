"""The two architectures of Section 4, in PyTorch.

LSTM (4.1): the corrupted pose of each frame goes through ``depth`` stacked LSTM layers of
``width`` units (dropout between layers, the paper's keep probability 0.9) and a linear
layer back to the pose; the paper's figure has the last LSTM layer produce the pose, the
linear read-out is the usual way to give an LSTM an unbounded output range.

Window (4.2): a window of ``window`` concatenated corrupted poses goes through ``depth``
fully connected layers of ``width`` units (ReLU, dropout) to the window of true poses.

This is the torch side of the model file (:mod:`mocapfill.nn.modelfile`): the modules that
train, a network built from its settings, an untrained model for examples, and writing the
file. Reading and running a model need no torch: each module's ``numpy()`` is its numpy form
(:mod:`mocapfill.nn.arrays`), what the fills run, and a model read from its file holds that.
"""

from __future__ import annotations

import os

import numpy as np
import torch
from torch import nn

from ..io.atomic import atomic_path
from .arrays import LSTMNetArrays, WindowNetArrays
from .config import NetworkConfig
from .modelfile import FORMAT, VERSION, TrainedModel
from .preprocessing import Normaliser


def numpy_state(net) -> dict[str, np.ndarray]:
    """A network's weights by their ``state_dict`` names as numpy arrays (on the CPU), whether
    it is a torch module or its numpy form.

    Examples
    --------
    >>> import torch
    >>> net = LSTMNet(pose_dim=6, width=8, depth=1)
    >>> state = numpy_state(net)
    >>> state["out.weight"].shape, type(state["out.bias"]).__name__
    ((6, 8), 'ndarray')
    >>> sorted(numpy_state(net.numpy())) == sorted(state)
    True
    """
    return {k: v.detach().cpu().numpy() if isinstance(v, torch.Tensor) else np.asarray(v)
            for k, v in net.state_dict().items()}


class LSTMNet(nn.Module):
    """The paper's LSTM (Section 4.1): ``depth`` stacked LSTM layers of ``width`` units and a linear read-out.

    Examples
    --------
    >>> net = LSTMNet(pose_dim=6, width=8, depth=1)
    >>> poses, state = net(torch.zeros(2, 5, 6))
    >>> tuple(poses.shape), tuple(state[0].shape)
    ((2, 5, 6), (1, 2, 8))
    """
    def __init__(self, pose_dim: int, width: int = 1024, depth: int = 2, dropout: float = 0.1) -> None:
        super().__init__()
        self.lstm = nn.LSTM(pose_dim, width, num_layers=depth, batch_first=True,
                            dropout=dropout if depth > 1 else 0.0)
        self.dropout = nn.Dropout(dropout)
        self.out = nn.Linear(width, pose_dim)

    def forward(self, x: torch.Tensor, state=None):
        """x: (batch, time, pose_dim) -> (poses, state)."""
        h, state = self.lstm(x, state)
        return self.out(self.dropout(h)), state

    def numpy(self) -> LSTMNetArrays:
        """The numpy form of the network's present weights (eval mode), what inference runs."""
        return LSTMNetArrays(numpy_state(self), self.out.out_features, self.lstm.hidden_size, self.lstm.num_layers)


class WindowNet(nn.Module):
    """The paper's window network (Section 4.2): a window of poses through ``depth`` fully connected layers.

    Examples
    --------
    >>> net = WindowNet(pose_dim=6, window=4, width=8, depth=1)
    >>> tuple(net(torch.zeros(2, 4, 6)).shape)
    (2, 4, 6)
    """
    def __init__(self, pose_dim: int, window: int = 20, width: int = 512, depth: int = 2, dropout: float = 0.1) -> None:
        super().__init__()
        layers: list[nn.Module] = []
        d = pose_dim * window
        for _ in range(depth):
            layers += [nn.Linear(d, width), nn.ReLU(), nn.Dropout(dropout)]
            d = width
        layers.append(nn.Linear(d, pose_dim * window))
        self.net = nn.Sequential(*layers)
        self.window = window
        self.pose_dim = pose_dim

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """x: (batch, window, pose_dim) -> (batch, window, pose_dim)."""
        b = x.shape[0]
        return self.net(x.reshape(b, -1)).reshape(b, self.window, self.pose_dim)

    def numpy(self) -> WindowNetArrays:
        """The numpy form of the network's present weights (eval mode), what inference runs."""
        linears = [m for m in self.net if isinstance(m, nn.Linear)]
        return WindowNetArrays(numpy_state(self), self.pose_dim, self.window, linears[0].out_features, len(linears) - 1)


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
    """Write ``model`` to ``path`` (atomically; ``overwrite=False`` refuses an existing file);
    :func:`~mocapfill.nn.modelfile.load_model` reads it. Its network may be the torch module or
    its numpy form (a model read from a file).

    Examples
    --------
    >>> import numpy as np
    >>> from mocapfill import read_motion, sample_path
    >>> from mocapfill.nn.modelfile import load_model
    >>> take = read_motion(sample_path()).frames(0, 60)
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
        "state_dict": {k: torch.from_numpy(v.copy()) for k, v in numpy_state(model.net).items()},
        "summary": model.summary,
    }
    with atomic_path(path, overwrite=overwrite) as tmp:
        torch.save(payload, tmp)
