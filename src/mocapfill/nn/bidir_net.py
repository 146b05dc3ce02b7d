"""The offline gap network (:mod:`mocapfill.nn.bidir`) in torch: its module, a new model, a
trainable copy of a loaded one, and writing the file.

What trains and writes a gap network imports this; what reads and runs one does not
(:func:`mocapfill.nn.bidir.load_bidir` reads the file into the network's numpy form,
``BidirNet.numpy()`` gives that form of a module), so that a fill starts without torch.
"""

from __future__ import annotations

import copy
import os

import numpy as np
import torch

from ..io.atomic import atomic_path
from .arrays import BidirNetArrays
from .bidir import FORMAT, RATE, SCALE_MM, VERSION, WINDOW, BidirModel
from .models import numpy_state


class BidirNet(torch.nn.Module):
    """(batch, frames, markers, 3) coordinates about each frame's centre (0 where missing),
    (batch, frames, markers) seen flags and (batch, frames, 3) the centre's velocity ->
    (batch, frames, markers, 3) coordinates about the centre. ``lengths``: each sequence's frames
    where a batch pads them (the backward direction then starts at each one's own end).

    Examples
    --------
    >>> import torch
    >>> net = BidirNet(n_markers=3, width=8, depth=1)
    >>> out = net(torch.zeros(2, 10, 3, 3), torch.ones(2, 10, 3), torch.zeros(2, 10, 3))
    >>> tuple(out.shape), type(net.numpy()).__name__
    ((2, 10, 3, 3), 'BidirNetArrays')
    """

    def __init__(self, n_markers: int, width: int = 256, depth: int = 2, dropout: float = 0.1) -> None:
        super().__init__()
        self.n_markers = n_markers
        self.gru = torch.nn.GRU(4 * n_markers + 3, width, depth, batch_first=True, bidirectional=True,
                                dropout=dropout if depth > 1 else 0.0)
        self.out = torch.nn.Linear(2 * width, 3 * n_markers)

    def forward(self, coords: torch.Tensor, seen: torch.Tensor, velocity: torch.Tensor,
                lengths: torch.Tensor | None = None) -> torch.Tensor:
        b, t, k, _ = coords.shape
        x = torch.cat([coords.reshape(b, t, 3 * k), seen.reshape(b, t, k), velocity], dim=-1)
        if lengths is not None and int(lengths.min()) < t:
            packed = torch.nn.utils.rnn.pack_padded_sequence(x, lengths.cpu(), batch_first=True, enforce_sorted=False)
            h, _ = self.gru(packed)
            h, _ = torch.nn.utils.rnn.pad_packed_sequence(h, batch_first=True, total_length=t)
        else:
            h, _ = self.gru(x)
        return self.out(h).reshape(b, t, k, 3)

    def numpy(self) -> BidirNetArrays:
        """The numpy form of the network's present weights (eval mode), what the fill runs."""
        return BidirNetArrays(numpy_state(self), self.n_markers, self.gru.hidden_size, self.gru.num_layers)


def new_model(labels, top, bottom, offsets=None, width: int = 256, depth: int = 2, dropout: float = 0.1,
              rate: float = RATE, window: int = WINDOW, scale_mm: float = SCALE_MM) -> BidirModel:
    """A gap network of ``labels``, untrained (``offsets`` zero unless given), with the settings given.

    Examples
    --------
    >>> import numpy as np, torch
    >>> _ = torch.manual_seed(0)
    >>> model = new_model(["A", "B", "C"], top=[0], bottom=[2], width=8, depth=1, window=16)
    >>> model.top, model.bottom, model.width, sum(p.numel() for p in model.net.parameters()) > 0
    ((0,), (2,), 8, True)
    """
    offsets = np.zeros((len(labels), 3)) if offsets is None else np.asarray(offsets, np.float64)
    return BidirModel(tuple(labels), tuple(int(i) for i in top), tuple(int(i) for i in bottom), offsets, width,
                      depth, BidirNet(len(labels), width, depth, dropout), rate=float(rate), window=int(window),
                      scale_mm=float(scale_mm))


def trainable(model: BidirModel, dropout: float = 0.1) -> BidirModel:
    """A copy of ``model`` whose network is a torch module (eval mode) of its weights, to train
    further: a model read from its file holds the numpy form (made a module of ``dropout``, the
    training's; without touching torch's global generator), one that holds a module a copy of it.

    Examples
    --------
    >>> import os, tempfile, torch
    >>> from mocapfill.nn.bidir import load_bidir
    >>> _ = torch.manual_seed(0)
    >>> model = new_model(["A", "B", "C"], top=[0], bottom=[2], width=8, depth=1, window=16)
    >>> path = os.path.join(tempfile.mkdtemp(), "gapnet.pt")
    >>> save_bidir(model, path)
    >>> copy = trainable(load_bidir(path))
    >>> type(copy.net).__name__, all(torch.equal(a, b) for a, b in zip(copy.net.parameters(), model.net.parameters()))
    ('BidirNet', True)
    """
    if isinstance(model.net, torch.nn.Module):
        net = copy.deepcopy(model.net)
    else:
        with torch.random.fork_rng(devices=[]):
            net = BidirNet(len(model.labels), model.width, model.depth, dropout)
        net.load_state_dict({k: torch.from_numpy(v.copy()) for k, v in numpy_state(model.net).items()})
    out = copy.copy(model)
    out.offsets, out.card, out.net = model.offsets.copy(), copy.deepcopy(model.card), net.eval()
    return out


def save_bidir(model: BidirModel, path: str | os.PathLike[str], overwrite: bool = True) -> None:
    """Write ``model`` to ``path`` (atomically; ``overwrite=False`` refuses an existing file);
    :func:`~mocapfill.nn.bidir.load_bidir` reads it. Its network may be the torch module or its
    numpy form (a model read from a file).

    Examples
    --------
    >>> import numpy as np, torch
    >>> from mocapfill.nn.bidir import load_bidir
    >>> _ = torch.manual_seed(0)
    >>> model = new_model(["A", "B", "C"], top=[0], bottom=[2], width=8, depth=1, window=16)
    >>> import os, tempfile
    >>> path = os.path.join(tempfile.mkdtemp(), "gapnet.pt")
    >>> save_bidir(model, path)
    >>> load_bidir(path).labels
    ('A', 'B', 'C')
    """
    payload = {"format": FORMAT, "version": VERSION, "labels": list(model.labels), "top": list(model.top),
               "bottom": list(model.bottom),
               "offsets": model.offsets.tolist(), "width": model.width, "depth": model.depth,
               "rate": model.rate, "window": model.window, "scale_mm": model.scale_mm,
               "state_dict": {k: torch.from_numpy(v.copy()) for k, v in numpy_state(model.net).items()},
               "card": model.card}
    with atomic_path(path, overwrite=overwrite) as tmp:
        torch.save(payload, tmp)
