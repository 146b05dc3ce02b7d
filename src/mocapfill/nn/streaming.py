"""The LSTM's per-frame arithmetic for streaming, as one fused matrix-vector product per layer.

``nn.LSTM`` at batch size 1 and one time step pays for its generality on every call
(argument checks, workspace set-up, a separate product for the input and the recurrent
weights); for online filling that is most of the time per frame. Here each layer's input
and recurrent weights are concatenated once, [W_ih | W_hh] (4H x (I + H)), the biases
summed, the gates' rows reordered so that the three sigmoid gates are one block (as
:mod:`mocapfill.nn.arrays` keeps them), and a step is
one matrix-vector product into a preallocated buffer plus the gate arithmetic in place.

In numpy, not torch: on this project's CPU machine (one thread, 2026-12-20) the three products
of the shipped 512 x 2 network took p50 0.24-0.28 ms through numpy's BLAS (``np.dot`` with
``out``) against 1.09 ms through ``torch.addmv(..., out=...)`` and 0.33 ms without ``out``;
the products are most of a step, and a stream's latency is its budget. The numbers are those
of ``nn.LSTM`` in float32 (tests compare them).
"""

from __future__ import annotations

import numpy as np

from .arrays import LSTMNetArrays, sigmoid_


class FusedLSTMStep:
    """One frame of an LSTM network at a time (its numpy form, :class:`~mocapfill.nn.arrays.LSTMNetArrays`),
    as numpy matrix-vector products.

    Examples
    --------
    >>> import numpy as np, torch
    >>> from mocapfill.nn.models import LSTMNet
    >>> _ = torch.manual_seed(0)
    >>> net = LSTMNet(pose_dim=6, width=8, depth=2).eval()
    >>> x = np.random.default_rng(0).normal(size=(3, 6)).astype(np.float32)
    >>> step = FusedLSTMStep(net.numpy())
    >>> fused = np.stack([step.step(frame).copy() for frame in x])
    >>> with torch.no_grad():
    ...     reference = net(torch.from_numpy(x[None]))[0][0].numpy()
    >>> bool(np.allclose(fused, reference, atol=1e-5))
    True
    """
    def __init__(self, net: LSTMNetArrays) -> None:
        self.hidden = net.width
        # each layer's gate rows are kept i, f, o, g (the sigmoid gates side by side), biases summed
        self.layers = [(np.ascontiguousarray(np.concatenate([layer.w_ih, layer.w_hh], axis=1), np.float32),
                        layer.bias, layer.w_ih.shape[1]) for layer in net.layers]
        self.w_out = net.state["out.weight"]
        self.b_out = net.state["out.bias"]
        self.reset()

    def reset(self) -> None:
        h = self.hidden
        self.buffers = [np.zeros(n_in + h, np.float32) for _, _, n_in in self.layers]  # [input; h] per layer
        self.c = [np.zeros(h, np.float32) for _ in self.layers]
        self.z = np.zeros(4 * h, np.float32)
        self.ig = np.zeros(h, np.float32)
        self.y = np.zeros(self.w_out.shape[0], np.float32)

    def step(self, x: np.ndarray) -> np.ndarray:
        """x: (pose_dim,) encoded -> (pose_dim,) float32 encoded reconstruction (a buffer the
        next step overwrites)."""
        h = self.hidden
        z, ig = self.z, self.ig
        inp = x
        for k, (w, b, n_in) in enumerate(self.layers):
            buf = self.buffers[k]
            buf[:n_in] = inp
            np.dot(w, buf, out=z)
            z += b
            sigmoid_(z[:3 * h])
            np.tanh(z[3 * h:], out=z[3 * h:])
            i, f, o, g = z[:h], z[h:2 * h], z[2 * h:3 * h], z[3 * h:]
            c = self.c[k]
            c *= f
            np.multiply(i, g, out=ig)
            c += ig
            out = buf[n_in:]  # the new h goes where the next step reads it
            np.tanh(c, out=out)
            out *= o
            inp = out
        np.dot(self.w_out, inp, out=self.y)
        self.y += self.b_out
        return self.y
