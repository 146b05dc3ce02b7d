"""The trained networks' forward passes in numpy: what a fill runs, without torch.

Training is torch's (:mod:`mocapfill.nn.models`, :mod:`mocapfill.nn.bidir_net`); a network
that fills runs here, from its weights as ``state_dict`` names them, in float32, eval mode (no
dropout), with the arithmetic of ``torch.nn.LSTM``, ``torch.nn.GRU`` and ``torch.nn.Linear``
(tests compare the two on the shipped networks). Importing torch cost a short take's fill about
2 s (issue #42); the products here go through numpy's BLAS as torch's go through its own, on
whole batches: a recurrent layer's input products for every frame at once, then one matrix
product per time step for the batch (both directions of a bidirectional layer in one stacked
product). Arrays are time-major inside a layer, so that each step reads and writes contiguous
rows.

``LSTMNetArrays``, ``WindowNetArrays`` and ``BidirNetArrays`` are the numpy forms of
``LSTMNet``, ``WindowNet`` and ``BidirNet``: built from a state dict (checked as
``load_state_dict`` checks it: no weight missing, none extra, each of its shape), called as the
module is but on numpy arrays. Each, like the torch module, has ``numpy()`` (its numpy form:
itself) and ``state_dict()`` (its weights by torch's names), so that what runs or writes a
network takes either.
"""

from __future__ import annotations

from typing import Mapping

import numpy as np

FLOAT = np.float32


def sigmoid_(x: np.ndarray) -> np.ndarray:
    """σ(x) = (1 + tanh(x / 2)) / 2 in place (and returned): no overflow for any float32 x,
    four ufunc calls.

    Examples
    --------
    >>> import numpy as np
    >>> sigmoid_(np.array([-1000.0, 0.0, 1000.0], np.float32)).tolist()
    [0.0, 0.5, 1.0]
    """
    x *= 0.5
    np.tanh(x, out=x)
    x += 1.0
    x *= 0.5
    return x


def checked_state(state: Mapping, shapes: Mapping[str, tuple[int, ...]], what: str) -> dict[str, np.ndarray]:
    """The weights ``shapes`` names, from ``state`` (numpy arrays of numbers), as C-ordered float32
    arrays; ValueError naming the weights missing, extra, of another shape or not numbers, as
    ``load_state_dict`` refuses them (``what``: the network, for the message).

    Examples
    --------
    >>> import numpy as np
    >>> checked_state({"w": np.ones((2, 3))}, {"w": (2, 3)}, "net")["w"].dtype
    dtype('float32')
    >>> checked_state({"w": np.ones((3, 2)), "v": np.ones(1)}, {"w": (2, 3)}, "net")
    Traceback (most recent call last):
    ...
    ValueError: net: unexpected weights v
    >>> checked_state({"w": np.ones((3, 2))}, {"w": (2, 3)}, "net")
    Traceback (most recent call last):
    ...
    ValueError: net: weight w is 3 x 2, not 2 x 3
    """
    if not isinstance(state, Mapping):
        raise ValueError(f"{what}: the weights are not a dictionary")
    missing = [k for k in shapes if k not in state]
    extra = [str(k) for k in state if k not in shapes]
    if missing or extra:
        said = [f"missing weights {', '.join(missing[:4])}" if missing else "",
                f"unexpected weights {', '.join(extra[:4])}" if extra else ""]
        raise ValueError(f"{what}: {'; '.join(s for s in said if s)}")
    out = {}
    for k, shape in shapes.items():
        v = state[k]
        if not isinstance(v, np.ndarray) or v.dtype.kind not in "fiub":
            raise ValueError(f"{what}: weight {k} is not an array of numbers")
        if v.shape != tuple(shape):
            raise ValueError(f"{what}: weight {k} is {' x '.join(map(str, v.shape)) or 'a number'}, "
                             f"not {' x '.join(map(str, shape))}")
        out[k] = np.ascontiguousarray(v, FLOAT)
    return out


#: Row counts whose matrix product is done as one matrix-vector product per row: through
#: numpy's OpenBLAS, on one thread, a product of 2 or 3 rows with the shipped LSTM's recurrent
#: weights (512 x 2048) took 0.70 and 0.81 ms against 0.29 and 0.42 ms row by row, 4 rows
#: 0.62 against 0.59, 8 rows 0.65 against 1.04 (the GRU's 256 x 768 alike; 2026-12-24).
ROW_BY_ROW = (2, 3)


def matmul_into(a: np.ndarray, b: np.ndarray, out: np.ndarray) -> np.ndarray:
    """``np.matmul(a, b, out=out)`` for a of (rows, k) or a stack (..., rows, k), row by row
    where it has :data:`ROW_BY_ROW` rows (a time step of a recurrent layer over a batch of
    that many sequences).

    Examples
    --------
    >>> import numpy as np
    >>> a, b = np.arange(6.0).reshape(2, 3), np.ones((3, 4))
    >>> out = np.empty((2, 4))
    >>> matmul_into(a, b, out).tolist() == (a @ b).tolist()
    True
    """
    if a.shape[-2] not in ROW_BY_ROW:
        return np.matmul(a, b, out=out)
    for index in np.ndindex(*a.shape[:-1]):
        np.matmul(a[index], b[index[:-1]], out=out[index])
    return out


def linear(x: np.ndarray, weight: np.ndarray, bias: np.ndarray) -> np.ndarray:
    """``torch.nn.Linear``: x (..., in) @ weight (out, in)ᵀ + bias (out,), as one matrix product
    of all of x's rows (numpy's matmul of a stack is a product per matrix of the stack, each
    repacking the weights: several times slower for a batch of a few rows).

    Examples
    --------
    >>> import numpy as np
    >>> linear(np.ones((2, 3), np.float32), np.eye(2, 3, dtype=np.float32), np.array([0, 1], np.float32)).tolist()
    [[1.0, 2.0], [1.0, 2.0]]
    """
    out = x.reshape(-1, x.shape[-1]) @ weight.T
    out += bias
    return out.reshape(*x.shape[:-1], weight.shape[0])


class LSTMLayer:
    """One layer of ``torch.nn.LSTM`` (gates i, f, g, o; h' = o·tanh(c'), c' = f·c + i·g), from
    its weight_ih (4H, I), weight_hh (4H, H) and two biases. Kept with the gates' rows reordered
    i, f, o, g so that the three sigmoid gates are one block, and the biases summed.

    Examples
    --------
    >>> import numpy as np
    >>> layer = LSTMLayer(np.zeros((8, 3)), np.zeros((8, 2)), np.zeros(8), np.zeros(8))
    >>> out, (h, c) = layer(np.ones((5, 1, 3), np.float32))  # (time, batch, input)
    >>> out.shape, h.shape, float(out.max())  # all-zero weights: g = 0, so c and h stay 0
    ((5, 1, 2), (1, 2), 0.0)
    """

    def __init__(self, weight_ih: np.ndarray, weight_hh: np.ndarray, bias_ih: np.ndarray, bias_hh: np.ndarray) -> None:
        h = self.hidden = weight_hh.shape[1]
        order = np.concatenate([np.arange(0, 2 * h), np.arange(3 * h, 4 * h), np.arange(2 * h, 3 * h)])
        self.w_ih = np.ascontiguousarray(weight_ih[order], FLOAT)
        self.w_hh = np.ascontiguousarray(weight_hh[order], FLOAT)
        self.bias = np.ascontiguousarray((bias_ih + bias_hh)[order], FLOAT)

    def __call__(self, x: np.ndarray, state: tuple[np.ndarray, np.ndarray] | None = None):
        """x (time, batch, input) -> (h for every step (time, batch, H), (h, c) after the last)."""
        t_len, batch, _ = x.shape
        hid = self.hidden
        gates_x = linear(x, self.w_ih, self.bias)  # every step's input product at once
        out = np.empty((t_len, batch, hid), FLOAT)
        if state is None:
            h, c = np.zeros((batch, hid), FLOAT), np.zeros((batch, hid), FLOAT)
        else:
            h, c = (np.array(s, FLOAT) for s in state)
        z = np.empty((batch, 4 * hid), FLOAT)
        ig = np.empty((batch, hid), FLOAT)
        w_hh_t = self.w_hh.T
        for t in range(t_len):
            matmul_into(h, w_hh_t, z)
            z += gates_x[t]
            sigmoid_(z[:, :3 * hid])
            np.tanh(z[:, 3 * hid:], out=z[:, 3 * hid:])
            c *= z[:, hid:2 * hid]
            np.multiply(z[:, :hid], z[:, 3 * hid:], out=ig)
            c += ig
            h = out[t]
            np.tanh(c, out=h)
            h *= z[:, 2 * hid:3 * hid]
        return out, (h.copy(), c)


class GRULayer:
    """One layer of ``torch.nn.GRU`` (gates r, z, n; n = tanh(W_in x + b_in + r·(W_hn h + b_hn)),
    h' = (1 - z)·n + z·h), in one direction or both (``bidirectional``: the second direction's
    weights, torch's ``_reverse`` ones, read the sequence from its end; the outputs are
    concatenated, forward first). Each weight argument is a list, one per direction. Every
    sequence of a batch is read whole: the backward direction starts at the batch's last frame
    (torch's packed sequences, which start it at each one's own end, are for training).

    Examples
    --------
    >>> import numpy as np
    >>> z = lambda *shape: [np.zeros(shape)] * 2
    >>> layer = GRULayer(z(6, 3), z(6, 2), z(6), z(6))  # both directions, 2 units each
    >>> out = layer(np.ones((5, 1, 3), np.float32))
    >>> out.shape, float(out.max())  # all-zero weights: n = 0, z = 1/2, h stays 0
    ((5, 1, 4), 0.0)
    """

    def __init__(self, weight_ih, weight_hh, bias_ih, bias_hh) -> None:
        h = self.hidden = weight_hh[0].shape[1]
        self.directions = len(weight_ih)
        self.w_ih = [np.ascontiguousarray(w, FLOAT) for w in weight_ih]
        # r and z take both biases at once with the input's product; n keeps b_hn inside r·(...)
        self.b_ih = [np.concatenate([bi[:2 * h] + bh[:2 * h], bi[2 * h:]]).astype(FLOAT) for bi, bh in zip(bias_ih, bias_hh)]
        self.w_hh_t = np.ascontiguousarray(np.stack([w.T for w in weight_hh]), FLOAT)  # (directions, H, 3H)
        self.b_hn = np.stack([bh[2 * h:] for bh in bias_hh]).astype(FLOAT)[:, None, :]  # (directions, 1, H)

    def __call__(self, x: np.ndarray) -> np.ndarray:
        """x (time, batch, input) -> (time, batch, directions x H)."""
        t_len, batch, _ = x.shape
        hid, nd = self.hidden, self.directions
        gates_x = np.empty((nd, t_len, batch, 3 * hid), FLOAT)
        for d in range(nd):  # the backward direction's frames reversed: step t reads frame T - 1 - t
            gates_x[d] = linear(x if d == 0 else x[::-1], self.w_ih[d], self.b_ih[d])
        hs = np.empty((nd, t_len, batch, hid), FLOAT)
        h = np.zeros((nd, batch, hid), FLOAT)
        gh = np.empty((nd, batch, 3 * hid), FLOAT)
        n = np.empty((nd, batch, hid), FLOAT)
        for t in range(t_len):
            matmul_into(h, self.w_hh_t, gh)
            gx = gates_x[:, t]
            rz = gh[..., :2 * hid]
            rz += gx[..., :2 * hid]
            sigmoid_(rz)
            np.add(gh[..., 2 * hid:], self.b_hn, out=n)
            n *= rz[..., :hid]
            n += gx[..., 2 * hid:]
            np.tanh(n, out=n)
            new = hs[:, t]
            np.subtract(h, n, out=new)  # h' = n + z·(h - n)
            new *= rz[..., hid:]
            new += n
            h = new
        if nd == 1:
            return hs[0]
        return np.concatenate([hs[0], hs[1][::-1]], axis=-1)


class LSTMNetArrays:
    """The numpy form of :class:`~mocapfill.nn.models.LSTMNet` (``depth`` LSTM layers of
    ``width`` units, a linear read-out) from its state dict; called as the module is:
    (x (batch, time, pose_dim), state) -> (poses, state), state (h, c) each (depth, batch, width).

    Examples
    --------
    >>> import numpy as np, torch
    >>> from mocapfill.nn.models import LSTMNet
    >>> _ = torch.manual_seed(0)
    >>> net = LSTMNet(pose_dim=6, width=8, depth=2).eval()
    >>> arrays = net.numpy()
    >>> x = np.random.default_rng(0).normal(size=(3, 5, 6)).astype(np.float32)
    >>> y, (h, c) = arrays(x)
    >>> with torch.no_grad():
    ...     reference, (h_ref, c_ref) = net(torch.from_numpy(x))
    >>> bool(np.allclose(y, reference.numpy(), atol=1e-6)), bool(np.allclose(c, c_ref.numpy(), atol=1e-6))
    (True, True)
    """

    def __init__(self, state: Mapping, pose_dim: int, width: int, depth: int) -> None:
        shapes: dict[str, tuple[int, ...]] = {}
        for k in range(depth):
            shapes.update({f"lstm.weight_ih_l{k}": (4 * width, pose_dim if k == 0 else width),
                           f"lstm.weight_hh_l{k}": (4 * width, width),
                           f"lstm.bias_ih_l{k}": (4 * width,), f"lstm.bias_hh_l{k}": (4 * width,)})
        shapes.update({"out.weight": (pose_dim, width), "out.bias": (pose_dim,)})
        self.state = checked_state(state, shapes, "LSTMNet")
        self.pose_dim, self.width, self.depth = pose_dim, width, depth
        s = self.state
        self.layers = [LSTMLayer(s[f"lstm.weight_ih_l{k}"], s[f"lstm.weight_hh_l{k}"], s[f"lstm.bias_ih_l{k}"],
                                 s[f"lstm.bias_hh_l{k}"]) for k in range(depth)]

    def __call__(self, x: np.ndarray, state: tuple[np.ndarray, np.ndarray] | None = None):
        inp = np.ascontiguousarray(np.swapaxes(np.asarray(x, FLOAT), 0, 1))  # time-major
        hs, cs = [], []
        for k, layer in enumerate(self.layers):
            inp, (h, c) = layer(inp, None if state is None else (state[0][k], state[1][k]))
            hs.append(h)
            cs.append(c)
        y = linear(inp, self.state["out.weight"], self.state["out.bias"])
        return np.ascontiguousarray(np.swapaxes(y, 0, 1)), (np.stack(hs), np.stack(cs))

    def numpy(self) -> "LSTMNetArrays":
        return self

    def state_dict(self) -> dict[str, np.ndarray]:
        return dict(self.state)


class WindowNetArrays:
    """The numpy form of :class:`~mocapfill.nn.models.WindowNet` (a window of ``window`` poses
    through ``depth`` fully connected ReLU layers of ``width`` units): (batch, window, pose_dim) ->
    (batch, window, pose_dim).

    Examples
    --------
    >>> import numpy as np, torch
    >>> from mocapfill.nn.models import WindowNet
    >>> _ = torch.manual_seed(0)
    >>> net = WindowNet(pose_dim=6, window=4, width=8, depth=2).eval()
    >>> x = np.random.default_rng(0).normal(size=(3, 4, 6)).astype(np.float32)
    >>> with torch.no_grad():
    ...     reference = net(torch.from_numpy(x)).numpy()
    >>> bool(np.allclose(net.numpy()(x), reference, atol=1e-6)), net.numpy().window
    (True, 4)
    """

    def __init__(self, state: Mapping, pose_dim: int, window: int, width: int, depth: int) -> None:
        shapes: dict[str, tuple[int, ...]] = {}
        d = pose_dim * window
        for k in range(depth):  # torch's Sequential: Linear, ReLU, Dropout per layer
            shapes.update({f"net.{3 * k}.weight": (width, d), f"net.{3 * k}.bias": (width,)})
            d = width
        shapes.update({f"net.{3 * depth}.weight": (pose_dim * window, d), f"net.{3 * depth}.bias": (pose_dim * window,)})
        self.state = checked_state(state, shapes, "WindowNet")
        self.pose_dim, self.window, self.width, self.depth = pose_dim, window, width, depth

    def __call__(self, x: np.ndarray) -> np.ndarray:
        b = x.shape[0]
        y = np.asarray(x, FLOAT).reshape(b, -1)
        for k in range(self.depth):
            y = linear(y, self.state[f"net.{3 * k}.weight"], self.state[f"net.{3 * k}.bias"])
            np.maximum(y, 0.0, out=y)
        y = linear(y, self.state[f"net.{3 * self.depth}.weight"], self.state[f"net.{3 * self.depth}.bias"])
        return y.reshape(b, self.window, self.pose_dim)

    def numpy(self) -> "WindowNetArrays":
        return self

    def state_dict(self) -> dict[str, np.ndarray]:
        return dict(self.state)


class BidirNetArrays:
    """The numpy form of :class:`~mocapfill.nn.bidir_net.BidirNet` (a bidirectional GRU of
    ``depth`` layers of ``width`` units, a linear read-out): (coords (batch, frames, markers, 3),
    seen (batch, frames, markers), velocity (batch, frames, 3)) -> (batch, frames, markers, 3),
    every sequence read whole (the gap fill's windows are of one length).

    Examples
    --------
    >>> import numpy as np, torch
    >>> from mocapfill.nn.bidir_net import BidirNet
    >>> _ = torch.manual_seed(0)
    >>> net = BidirNet(n_markers=3, width=8, depth=2).eval()
    >>> rng = np.random.default_rng(0)
    >>> coords, seen, velocity = (rng.normal(size=s).astype(np.float32) for s in [(2, 7, 3, 3), (2, 7, 3), (2, 7, 3)])
    >>> with torch.no_grad():
    ...     reference = net(*map(torch.from_numpy, (coords, seen, velocity))).numpy()
    >>> bool(np.allclose(net.numpy()(coords, seen, velocity), reference, atol=1e-6))
    True
    """

    def __init__(self, state: Mapping, n_markers: int, width: int, depth: int) -> None:
        shapes: dict[str, tuple[int, ...]] = {}
        for k in range(depth):
            for sfx in ("", "_reverse"):
                shapes.update({f"gru.weight_ih_l{k}{sfx}": (3 * width, 4 * n_markers + 3 if k == 0 else 2 * width),
                               f"gru.weight_hh_l{k}{sfx}": (3 * width, width),
                               f"gru.bias_ih_l{k}{sfx}": (3 * width,), f"gru.bias_hh_l{k}{sfx}": (3 * width,)})
        shapes.update({"out.weight": (3 * n_markers, 2 * width), "out.bias": (3 * n_markers,)})
        self.state = checked_state(state, shapes, "BidirNet")
        self.n_markers, self.width, self.depth = n_markers, width, depth
        s = self.state
        self.layers = [GRULayer(*([s[f"gru.{name}_l{k}"], s[f"gru.{name}_l{k}_reverse"]]
                                  for name in ("weight_ih", "weight_hh", "bias_ih", "bias_hh"))) for k in range(depth)]

    def __call__(self, coords: np.ndarray, seen: np.ndarray, velocity: np.ndarray) -> np.ndarray:
        b, t, k, _ = coords.shape
        x = np.empty((t, b, 4 * k + 3), FLOAT)  # time-major
        x[..., :3 * k] = np.swapaxes(coords.reshape(b, t, 3 * k), 0, 1)
        x[..., 3 * k:4 * k] = np.swapaxes(seen, 0, 1)
        x[..., 4 * k:] = np.swapaxes(velocity, 0, 1)
        for layer in self.layers:
            x = layer(x)
        y = linear(x, self.state["out.weight"], self.state["out.bias"])
        return np.ascontiguousarray(np.swapaxes(y, 0, 1)).reshape(b, t, k, 3)

    def numpy(self) -> "BidirNetArrays":
        return self

    def state_dict(self) -> dict[str, np.ndarray]:
        return dict(self.state)
