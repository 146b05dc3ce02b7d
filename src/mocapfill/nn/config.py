"""Network and training settings; defaults from Table 1 and Sections 3 and 6.1 of the paper."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields
from typing import Callable

TABLE1 = {
    "lstm": {"width": 1024, "depth": 2, "dropout": 0.1, "learning_rate": 0.0002, "sequence_length": 64},
    "window": {"width": 512, "depth": 2, "dropout": 0.1, "learning_rate": 0.0001, "sequence_length": 20},
}


class ConfigError(ValueError):
    """A setting outside its range; ``name`` is the field, so that a caller (the command line)
    can name its own option for it.

    Examples
    --------
    >>> err = ConfigError("width", 0, "an integer >= 1")
    >>> print(err)
    width must be an integer >= 1 (got 0)
    >>> err.name, isinstance(err, ValueError)
    ('width', True)
    """

    def __init__(self, name: str, value: object, rule: str) -> None:
        self.name, self.value, self.rule = name, value, rule
        super().__init__(f"{name} must be {rule} (got {value!r})")


def _int_at_least(low: int) -> tuple[Callable[[object], bool], str]:
    return (lambda v: isinstance(v, int) and not isinstance(v, bool) and v >= low), \
        f"an integer >= {low}"


def _number(test: Callable[[float], bool], rule: str) -> tuple[Callable[[object], bool], str]:
    return (lambda v: isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) and test(v)), rule


#: Every numeric setting's rule, in the one place they are checked (``NetworkConfig.__post_init__``,
#: so a config from the command line, from code, or stored in a model file or checkpoint is held
#: to the same rules). Why each bound: a count or size below 1 trains nothing or divides by zero
#: (0 epochs or patience 0 wrote a model that never trained); the missing rate is
#: ``corruption.random_gaps``'s [0, 1) (all missing leaves nothing to learn from); a gap's s.d.
#: may be 0 (every gap the mean length) but numpy refuses a negative one; seeds are numpy's
#: (non-negative); max_batches_per_epoch 0 means every window.
RULES: dict[str, tuple[Callable[[object], bool], str]] = {
    "width": _int_at_least(1),
    "depth": _int_at_least(1),
    "dropout": _number(lambda v: 0 <= v < 1, "a number in [0, 1)"),
    "learning_rate": _number(lambda v: v > 0, "a number > 0"),
    "sequence_length": _int_at_least(1),
    "batch_size": _int_at_least(1),
    "noise": _number(lambda v: v >= 0, "a number >= 0"),
    "missing_rate": _number(lambda v: 0 <= v < 1, "a number in [0, 1)"),
    "gap_mean": _number(lambda v: v > 0, "a number > 0"),
    "gap_sd": _number(lambda v: v >= 0, "a number >= 0"),
    "long_gap_probability": _number(lambda v: 0 <= v <= 1, "a number in [0, 1]"),
    "long_gap_markers": _int_at_least(1),
    "epochs": _int_at_least(1),
    "patience": _int_at_least(1),
    "stride": _int_at_least(1),
    "max_batches_per_epoch": _int_at_least(0),
    "seed": _int_at_least(0),
}


@dataclass
class NetworkConfig:
    """``sequence_length`` is the LSTM's training sequence (Δt = 64) or the window (20).
    Dropout 0.1 is the paper's keep probability 0.9. A field left None takes the model's
    Table 1 value (``stride``: half a sequence), so that any value given, 0 included, is the
    value used; every field is then checked against :data:`RULES` (:class:`ConfigError`).

    Examples
    --------
    >>> config = NetworkConfig()
    >>> config.width, config.depth, config.sequence_length, config.stride
    (1024, 2, 64, 32)
    >>> NetworkConfig(model="window", width=8).sequence_length
    20
    >>> NetworkConfig.from_dict(NetworkConfig(width=8, depth=1).to_dict()).width
    8
    >>> NetworkConfig(dropout=1.0)
    Traceback (most recent call last):
    ...
    mocapfill.nn.config.ConfigError: dropout must be a number in [0, 1) (got 1.0)
    """

    model: str = "lstm"
    width: int | None = None
    depth: int | None = None
    dropout: float | None = None
    learning_rate: float | None = None
    sequence_length: int | None = None
    batch_size: int = 32
    noise: float = 0.3  # α: input noise N(0, σ(X)·α), added before masking
    missing_rate: float = 0.2
    gap_mean: float = 10.0  # frames, Section 6.1
    gap_sd: float = 5.0
    long_gap_probability: float = 0.0  # share of sequences that also lose chosen markers throughout (6.3)
    long_gap_markers: int = 3  # up to this many markers in such a gap
    epochs: int = 100
    patience: int = 10  # early stopping: epochs without validation improvement
    stride: int | None = None  # between training sequences; None: half a sequence
    max_batches_per_epoch: int = 0  # 0: all
    seed: int = 0

    def __post_init__(self) -> None:
        if self.model not in TABLE1:
            raise ConfigError("model", self.model, f"one of {', '.join(TABLE1)}")
        for key, value in TABLE1[self.model].items():
            if getattr(self, key) is None:
                setattr(self, key, value)
        if self.stride is None and isinstance(self.sequence_length, int):
            self.stride = max(1, self.sequence_length // 2)
        for name, (ok, rule) in RULES.items():
            if not ok(getattr(self, name)):
                raise ConfigError(name, getattr(self, name), rule)

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict) -> "NetworkConfig":
        names = {f.name for f in fields(cls)}
        return cls(**{k: v for k, v in d.items() if k in names})
