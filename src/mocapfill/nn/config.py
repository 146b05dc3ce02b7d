"""Network and training settings; defaults from Table 1 and Sections 3 and 6.1 of the paper."""

from __future__ import annotations

from dataclasses import asdict, dataclass, fields

TABLE1 = {
    "lstm": {"width": 1024, "depth": 2, "dropout": 0.1, "learning_rate": 0.0002, "sequence_length": 64},
    "window": {"width": 512, "depth": 2, "dropout": 0.1, "learning_rate": 0.0001, "sequence_length": 20},
}


@dataclass
class NetworkConfig:
    """``sequence_length`` is the LSTM's training sequence (Δt = 64) or the window (20).
    Dropout 0.1 is the paper's keep probability 0.9."""

    model: str = "lstm"
    width: int = 0
    depth: int = 0
    dropout: float = -1.0
    learning_rate: float = 0.0
    sequence_length: int = 0
    batch_size: int = 32
    noise: float = 0.3  # α: input noise N(0, σ(X)·α), added before masking
    missing_rate: float = 0.2
    gap_mean: float = 10.0  # frames, Section 6.1
    gap_sd: float = 5.0
    long_gap_probability: float = 0.0  # share of sequences that also lose chosen markers throughout (6.3)
    long_gap_markers: int = 3  # up to this many markers in such a gap
    epochs: int = 100
    patience: int = 10  # early stopping: epochs without validation improvement
    stride: int = 0  # between training sequences; 0: half a sequence
    max_batches_per_epoch: int = 0  # 0: all
    seed: int = 0

    def __post_init__(self) -> None:
        if self.model not in TABLE1:
            raise ValueError(f"model must be one of {', '.join(TABLE1)}")
        for key, value in TABLE1[self.model].items():
            current = getattr(self, key)
            if current in (0, 0.0, -1.0):
                setattr(self, key, value)
        if self.stride <= 0:
            self.stride = max(1, self.sequence_length // 2)

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict) -> "NetworkConfig":
        names = {f.name for f in fields(cls)}
        return cls(**{k: v for k, v in d.items() if k in names})
