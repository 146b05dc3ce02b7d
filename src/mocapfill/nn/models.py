"""The two architectures of Section 4, in PyTorch.

LSTM (4.1): the corrupted pose of each frame goes through ``depth`` stacked LSTM layers of
``width`` units (dropout between layers, the paper's keep probability 0.9) and a linear
layer back to the pose; the paper's figure has the last LSTM layer produce the pose, the
linear read-out is the usual way to give an LSTM an unbounded output range.

Window (4.2): a window of ``window`` concatenated corrupted poses goes through ``depth``
fully connected layers of ``width`` units (ReLU, dropout) to the window of true poses.
"""

from __future__ import annotations

import torch
from torch import nn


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
