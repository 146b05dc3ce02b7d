"""The uncertainty of every filled sample: σ, the scale of its 3D error (mm).

The default fill's blend already models each member's error on each gap from the gap's
features (:meth:`BlendModel.expected_log_rms`: the RMS error to expect, per coordinate). A gap's
σ is built from it in two steps, both fitted on gaps simulated in complete takes:

- **the gap:** a member's expected 3D RMS error is √3 times its expected RMS per coordinate;
  the blend's is the weighted mean of its members' (the RMS of a weighted mean of errors is at
  most that, whatever their correlation);
- **the sample:** error grows away from the observed samples a fill is joined to, so the gap's
  σ is shared out along it by ``(4u(1 - u))^γ`` for a gap seen on both sides (u the sample's
  place in the gap, 0 to 1) or ``u^γ`` from the one side seen, normalised to keep the gap's
  RMS; γ is fitted.

Then one calibration factor per method (``UncertaintyModel.scale``), fitted so that 2σ bounds
95 % of the validation samples' 3D errors (σ then bounds about two thirds, as for a normal
error). ``benchmarks.uncertainty_cv`` fits γ and the factors and measures the coverage by
leave-one-subject-out cross-validation (``docs/uncertainty.md``); ``--write`` refits the shipped
``data/models/uncertainty.json``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Mapping

import numpy as np

from ..gaps import run_positions
from ..io.jsonfile import model_body, model_envelope, read_model_json, write_model_json
from ..shipped import UNCERTAINTY, shipped_file

FORMAT = "mocapfill-uncertainty"
VERSION = 1
#: What an uncertainty file is called in the messages that refuse one.
WHAT = "uncertainty model file"
#: the share of samples that 2σ is calibrated to bound
COVERAGE = 0.95


@dataclass(frozen=True, eq=False)
class UncertaintyModel:
    """Per method (``"auto"`` and the members), the factor on its error model's σ; the
    within-gap exponent γ; a card saying what it was fitted on and how it scored.

    Examples
    --------
    >>> model = UncertaintyModel({"auto": 1.1}, profile=0.5)
    >>> UncertaintyModel.from_dict(model.to_dict()).scale
    {'auto': 1.1}
    """

    scale: Mapping[str, float]
    profile: float
    card: Mapping = field(default_factory=dict)

    def body(self) -> dict:
        """What an uncertainty file holds inside its envelope (``io.jsonfile.model_envelope``)."""
        return {"scale": dict(self.scale), "profile": self.profile, "card": dict(self.card)}

    def to_dict(self) -> dict:
        return model_envelope(FORMAT, VERSION, self.body())

    @classmethod
    def from_dict(cls, d: Mapping, source: str = "uncertainty file") -> "UncertaintyModel":
        """The model a file's JSON holds; ValueError naming ``source`` unless it is one: of this
        format and version (``io.jsonfile.model_body``), and a body :meth:`from_body` takes."""
        return cls.from_body(model_body(d, FORMAT, VERSION, WHAT, source), source)

    @classmethod
    def from_body(cls, d: Mapping, source: str = "uncertainty file") -> "UncertaintyModel":
        """The model of a file's body (its envelope checked and taken off); ValueError naming
        ``source`` unless it is one: its factors finite and positive (a σ of 0, negative or NaN
        would be a claim, not a lack of one), its exponent finite and non-negative, its card an
        object.

        Examples
        --------
        >>> UncertaintyModel.from_body({"scale": {"auto": 1.2}, "profile": 0.5}).scale
        {'auto': 1.2}
        >>> UncertaintyModel.from_body({"scale": {"auto": -1.0}, "profile": 0.5}, "u.json")
        Traceback (most recent call last):
        ...
        ValueError: u.json: damaged uncertainty model (scale, profile or card)
        """
        scale = {str(k): float(v) for k, v in d["scale"].items()}
        profile, card = float(d["profile"]), d.get("card", {})
        if not all(np.isfinite(v) and v > 0 for v in scale.values()) or not (np.isfinite(profile) and profile >= 0) \
                or not isinstance(card, Mapping):
            raise ValueError(f"{source}: damaged uncertainty model (scale, profile or card)")
        return cls(scale, profile, card)

    def save(self, path: str | Path) -> None:
        write_model_json(path, FORMAT, VERSION, self.body())

    @classmethod
    def load(cls, path: str | Path) -> "UncertaintyModel":
        body = read_model_json(path, FORMAT, VERSION, WHAT)
        try:
            return cls.from_body(body, str(path))
        except (KeyError, TypeError, AttributeError, OverflowError) as exc:  # from_dict's ValueError names the file
            raise ValueError(f"{path}: cannot read the uncertainty model ({type(exc).__name__}: {exc})") from None


def shipped_uncertainty() -> UncertaintyModel:
    """The σ calibration the default fill uses (``data/models/uncertainty.json``).

    Examples
    --------
    >>> model = shipped_uncertainty()
    >>> model.scale["auto"] > 0, model.profile >= 0
    (True, True)
    """
    return UncertaintyModel.load(shipped_file(UNCERTAINTY))


def gap_rms_mm(log_rms_cm: Mapping[str, np.ndarray], weights: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
    """Per member and for the blend (``"auto"``), the 3D RMS error (mm) its error model
    expects on each gap, from the members' expected log RMS per coordinate (cm; inf where a
    member has no estimate) and their blend weights (NaN where nothing filled).

    Examples
    --------
    Two gaps; the pca fill has no estimate of the second, so the blend is the spline's there:

    >>> import numpy as np
    >>> logs = {"pca": np.log([1.0, np.inf]), "spline": np.log([2.0, 3.0])}
    >>> rms = gap_rms_mm(logs, {"pca": np.array([0.5, 0.0]), "spline": np.array([0.5, 1.0])})
    >>> np.round(rms["auto"], 2)
    array([25.98, 51.96])
    """
    out = {m: np.where(np.isfinite(v), 10.0 * np.sqrt(3.0) * np.exp(np.minimum(v, 50.0)), np.nan)
           for m, v in log_rms_cm.items()}
    total = np.zeros(len(next(iter(weights.values())))) if weights else np.zeros(0)
    blended = np.zeros_like(total)
    for m, w in weights.items():
        use = w > 0
        blended[use] += w[use] * out[m][use]
        total += w
    out["auto"] = np.where(total > 0, blended / np.where(total > 0, total, 1.0), np.nan)
    return out


def place_in_gap(starts: np.ndarray, stops: np.ndarray, n_frames: int) -> tuple[np.ndarray, np.ndarray]:
    """Per sample of the gaps (gap after gap): its place u in (0, 1) and whether the gap is
    seen on both sides (else u runs from the side seen; a gap seen on neither has u = 0.5).

    Examples
    --------
    >>> import numpy as np
    >>> u, both = place_in_gap(np.array([2, 0]), np.array([5, 2]), n_frames=10)  # the second at the take's start
    >>> u.round(2), both
    (array([0.25, 0.5 , 0.75, 1.  , 0.5 ]), array([ True,  True,  True, False, False]))
    """
    lengths = stops - starts
    k = run_positions(lengths)
    length = np.repeat(lengths, lengths).astype(float)
    before = np.repeat(starts > 0, lengths)
    after = np.repeat(stops < n_frames, lengths)
    both = before & after
    u = np.where(both, (k + 1) / (length + 1), np.where(before, (k + 1) / length, (length - k) / length))
    return np.where(before | after, u, 0.5), both


def profile(u: np.ndarray, both: np.ndarray, gamma: float, lengths: np.ndarray) -> np.ndarray:
    """The within-gap shape at each sample, normalised so that its mean square over each gap
    (``lengths``: the gaps' samples, in order) is 1.

    Examples
    --------
    >>> import numpy as np
    >>> shape = profile(np.array([0.25, 0.5, 0.75]), np.array([True, True, True]), 1.0, np.array([3]))
    >>> shape.round(3), float(np.mean(shape**2)).__round__(6)  # largest mid-gap, mean square 1
    (array([0.891, 1.188, 0.891]), 1.0)
    """
    shape = np.where(both, 4.0 * u * (1.0 - u), u) ** gamma
    offsets = np.concatenate(([0], np.cumsum(lengths)[:-1])).astype(np.int64) if lengths.size else np.zeros(0, int)
    mean_sq = np.add.reduceat(shape**2, offsets) / np.maximum(lengths, 1) if lengths.size else np.zeros(0)
    return shape / np.sqrt(np.repeat(np.maximum(mean_sq, 1e-12), lengths))


def sample_sigma(gap_sigma_mm: np.ndarray, starts: np.ndarray, stops: np.ndarray, n_frames: int,
                 gamma: float, scale: float) -> np.ndarray:
    """σ (mm) of each sample of the gaps (gap after gap) from each gap's expected 3D RMS error.

    Examples
    --------
    >>> import numpy as np
    >>> sigma = sample_sigma(np.array([10.0]), np.array([2]), np.array([5]), 10, gamma=1.0, scale=1.0)
    >>> sigma.round(2), float(np.sqrt(np.mean(sigma**2))).__round__(6)  # the gap's RMS kept
    (array([ 8.91, 11.88,  8.91]), 10.0)
    """
    lengths = stops - starts
    u, both = place_in_gap(starts, stops, n_frames)
    return scale * np.repeat(gap_sigma_mm, lengths) * profile(u, both, gamma, lengths)
