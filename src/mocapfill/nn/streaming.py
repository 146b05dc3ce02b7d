"""The LSTM's per-frame arithmetic for streaming, as one fused matrix-vector product per layer.

``nn.LSTM`` at batch size 1 and one time step pays for its generality on every call
(argument checks, workspace set-up, a separate product for the input and the recurrent
weights); for online filling that is most of the time per frame. Here each layer's input
and recurrent weights are concatenated once, [W_ih | W_hh] (4H x (I + H)), the biases
summed, and a step is one ``addmv`` into a preallocated buffer plus the gate arithmetic in
place. The numbers are those of ``nn.LSTM`` in float32 (tests compare them).
"""

from __future__ import annotations

import torch

from .models import LSTMNet


class FusedLSTMStep:
    def __init__(self, net: LSTMNet) -> None:
        lstm = net.lstm
        self.hidden = lstm.hidden_size
        self.layers = []
        with torch.no_grad():
            for k in range(lstm.num_layers):
                w = torch.cat([getattr(lstm, f"weight_ih_l{k}"), getattr(lstm, f"weight_hh_l{k}")], dim=1)
                b = getattr(lstm, f"bias_ih_l{k}") + getattr(lstm, f"bias_hh_l{k}")
                n_in = w.shape[1] - self.hidden
                self.layers.append((w.contiguous().float(), b.contiguous().float(), n_in))
            self.w_out = net.out.weight.detach().contiguous().float()
            self.b_out = net.out.bias.detach().contiguous().float()
        self.reset()

    def reset(self) -> None:
        h = self.hidden
        self.buffers = [torch.zeros(n_in + h) for _, _, n_in in self.layers]  # [input; h] per layer
        self.c = [torch.zeros(h) for _ in self.layers]
        self.z = torch.zeros(4 * h)
        self.y = torch.zeros(self.w_out.shape[0])

    @torch.no_grad()
    def step(self, x: torch.Tensor) -> torch.Tensor:
        """x: (pose_dim,) float32, encoded -> (pose_dim,) encoded reconstruction."""
        h = self.hidden
        inp = x
        for k, (w, b, n_in) in enumerate(self.layers):
            buf = self.buffers[k]
            buf[:n_in].copy_(inp)
            torch.addmv(b, w, buf, out=self.z)
            gates = self.z
            i, f, g, o = gates[:h], gates[h:2 * h], gates[2 * h:3 * h], gates[3 * h:]
            i.sigmoid_()
            f.sigmoid_()
            g.tanh_()
            o.sigmoid_()
            c = self.c[k]
            c.mul_(f).addcmul_(i, g)
            out = buf[n_in:]  # the new h goes where the next step reads it
            torch.tanh(c, out=out)
            out.mul_(o)
            inp = out
        torch.addmv(self.b_out, self.w_out, inp, out=self.y)
        return self.y
