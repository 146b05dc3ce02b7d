"""Option types and checks shared by the commands: each rule once, each refusal one line
naming the option (argparse prints a bad ``type=`` value as ``argument --x: invalid ...`` and
exits 2, before any command runs)."""

from __future__ import annotations

import argparse
import math

from ..nn.config import ConfigError, NetworkConfig
from .errors import UsageError


def _integer(text: str, low: int, what: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
    if value < low:
        raise argparse.ArgumentTypeError(f"{text!r} is not {what}")
    return value


def positive_int(text: str) -> int:
    """A count or size: an integer >= 1.

    Examples
    --------
    >>> positive_int("3")
    3
    >>> positive_int("0")
    Traceback (most recent call last):
    ...
    argparse.ArgumentTypeError: '0' is not a positive integer (1 or more)
    """
    return _integer(text, 1, "a positive integer (1 or more)")


def non_negative_int(text: str) -> int:
    """A count where 0 means none (or "all", as the option says), or a seed (numpy's seeds are
    non-negative): an integer >= 0.

    Examples
    --------
    >>> non_negative_int("0"), non_negative_int("42")
    (0, 42)
    >>> non_negative_int("-1")
    Traceback (most recent call last):
    ...
    argparse.ArgumentTypeError: '-1' is not a non-negative integer (0 or more)
    """
    return _integer(text, 0, "a non-negative integer (0 or more)")


def _real(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"{text!r} is not a finite number")
    return value


def positive_float(text: str) -> float:
    """A length or duration: a finite number > 0.

    Examples
    --------
    >>> positive_float("2.5")
    2.5
    >>> positive_float("nan")
    Traceback (most recent call last):
    ...
    argparse.ArgumentTypeError: 'nan' is not a finite number
    """
    value = _real(text)
    if value <= 0:
        raise argparse.ArgumentTypeError(f"{text!r} is not a positive number")
    return value


def non_negative_float(text: str) -> float:
    """A length or duration where 0 means none: a finite number >= 0.

    Examples
    --------
    >>> non_negative_float("0"), non_negative_float("10")
    (0.0, 10.0)
    >>> non_negative_float("-0.5")
    Traceback (most recent call last):
    ...
    argparse.ArgumentTypeError: '-0.5' is not a non-negative number
    """
    value = _real(text)
    if value < 0:
        raise argparse.ArgumentTypeError(f"{text!r} is not a non-negative number")
    return value


def share(text: str) -> float:
    """A share of a whole: a number in (0, 1].

    Examples
    --------
    >>> share("0.8"), share("1")
    (0.8, 1.0)
    >>> share("1.5")
    Traceback (most recent call last):
    ...
    argparse.ArgumentTypeError: '1.5' is not a share in (0, 1]
    """
    value = _real(text)
    if not 0 < value <= 1:
        raise argparse.ArgumentTypeError(f"{text!r} is not a share in (0, 1]")
    return value


#: The option of ``mocapfill train`` (and evaluate's generalization) for each NetworkConfig field.
CONFIG_OPTIONS = {
    "model": "--model", "width": "--width", "depth": "--depth", "dropout": "--dropout", "learning_rate": "--lr",
    "sequence_length": "--sequence-length", "batch_size": "--batch-size", "noise": "--noise",
    "missing_rate": "--missing-rate", "gap_mean": "--gap-mean", "gap_sd": "--gap-sd",
    "long_gap_probability": "--long-gap-probability", "long_gap_markers": "--long-gap-markers",
    "epochs": "--epochs", "patience": "--patience", "max_batches_per_epoch": "--max-batches", "seed": "--seed",
}


def network_config(**settings) -> NetworkConfig:
    """The NetworkConfig of the options given (None: the Table 1 default), its rules
    (``nn.config.RULES``) reported as UsageError naming the option.

    Examples
    --------
    >>> config = network_config(model="lstm", width=None)  # None: Table 1's value
    >>> config.width, config.depth, config.sequence_length
    (1024, 2, 64)
    >>> network_config(model="lstm", learning_rate=-1)
    Traceback (most recent call last):
    ...
    mocapfill.cli.errors.UsageError: --lr must be a number > 0 (got -1)
    """
    try:
        return NetworkConfig(**settings)
    except ConfigError as exc:
        raise option_error(exc) from None


def option_error(exc: ConfigError) -> UsageError:
    """A setting's refusal as the command line's, naming its option.

    Examples
    --------
    >>> print(option_error(ConfigError("max_batches_per_epoch", -1, "an integer >= 0")))
    --max-batches must be an integer >= 0 (got -1)
    """
    return UsageError(f"{CONFIG_OPTIONS.get(exc.name, exc.name)} must be {exc.rule} (got {exc.value!r})")


def check_device(option: str, text: str) -> None:
    """UsageError unless ``text`` names a device torch has here (cpu, cuda, cuda:N), before
    anything is read: torch's own refusal came as a traceback once training had begun.

    Examples
    --------
    >>> check_device("--device", "cpu")  # fine: nothing to say
    >>> check_device("--device", "tpu")
    Traceback (most recent call last):
    ...
    mocapfill.cli.errors.UsageError: --device: 'tpu' is not a device (cpu, cuda or cuda:N)
    """
    import torch  # here, not at the top: only the commands that train load torch

    try:
        device = torch.device(text)
    except (RuntimeError, ValueError):
        raise UsageError(f"{option}: {text!r} is not a device (cpu, cuda or cuda:N)") from None
    if device.type == "cuda" and not (torch.cuda.is_available()
                                      and (device.index is None or device.index < torch.cuda.device_count())):
        raise UsageError(f"{option} {text}: no such CUDA device here")
    if device.type not in ("cpu", "cuda"):
        raise UsageError(f"{option}: {text!r} is not a device (cpu, cuda or cuda:N)")
