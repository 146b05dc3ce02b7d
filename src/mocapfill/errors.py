"""Typed errors for takes that a method or a model cannot work on.

Callers branch on the type and read the fields (which markers are missing, which rates
differ) instead of parsing messages; ``str()`` is still the one line a user sees. Each is a
ValueError, as a bad argument value is. Errors about files are :class:`mocapfill.io.MotionFileError`.
"""

from __future__ import annotations

from typing import Sequence


class TakeError(ValueError):
    """The take does not suit the method or model (its markers, its rate, its content).

    Examples
    --------
    >>> isinstance(RateMismatch(100, 120), TakeError), issubclass(TakeError, ValueError)
    (True, True)
    """


class MarkerSetMismatch(TakeError):
    """The take's markers are not the model's: some are missing, extra, or appear twice.

    Examples
    --------
    >>> err = MarkerSetMismatch("model", missing=["LSHO", "RSHO"], extra=["HEAD"])
    >>> print(err)
    markers do not match the model: missing 2 of the model's markers: LSHO, RSHO; 1 markers the model does not know: HEAD
    >>> err.missing, err.extra
    (('LSHO', 'RSHO'), ('HEAD',))
    >>> print(MarkerSetMismatch("model", duplicated=["LSHO"]))
    marker label LSHO appears twice; the model cannot tell them apart
    """

    def __init__(self, what: str, missing: Sequence[str] = (), extra: Sequence[str] = (),
                 duplicated: Sequence[str] = ()) -> None:
        self.what, self.missing, self.extra, self.duplicated = what, tuple(missing), tuple(extra), tuple(duplicated)
        if duplicated:
            #: the mismatch alone, for callers that say what it stopped
            self.detail = f"marker label {duplicated[0]} appears twice; the {what} cannot tell them apart"
            super().__init__(self.detail)
            return
        parts = []
        if missing:
            parts.append(f"missing {len(missing)} of the {what}'s markers: {', '.join(missing)}")
        if extra:
            parts.append(f"{len(extra)} markers the {what} does not know: {', '.join(extra)}")
        self.detail = "; ".join(parts)
        super().__init__(f"markers do not match the {what}: {self.detail}")


class RateMismatch(TakeError):
    """The take's frame rate is not the one the model was trained at.

    Examples
    --------
    >>> err = RateMismatch(100, 120)
    >>> err.take_rate, err.model_rate
    (100.0, 120.0)
    >>> print(err)
    take is 100 Hz but the model was trained at 120 Hz; resample the take or train a model at its rate
    """

    def __init__(self, take_rate: float, model_rate: float) -> None:
        self.take_rate, self.model_rate = float(take_rate), float(model_rate)
        super().__init__(f"take is {take_rate:g} Hz but the model was trained at {model_rate:g} Hz; "
                         "resample the take or train a model at its rate")
