"""The default fill's fixed settings: its members, the order they run in, how each is built,
and the few numbers the first stage uses (:class:`AutoConfig`).

Its own module so that the first stage's features (:mod:`mocapfill.ensemble.gap_features`), the
fill (:mod:`mocapfill.ensemble.auto`) and the tests read one set of settings.

Examples
--------
>>> from mocapfill.ensemble.config import CLASSICAL, CONFIG
>>> CONFIG.members == CLASSICAL + ("lstm", "bidir")
True
"""

from __future__ import annotations

from dataclasses import dataclass, field

from .probes import ProbeSettings

#: The classical members, in the order they run.
CLASSICAL = ("spline", "pca", "kalman", "rigid", "pattern", "similar", "pma", "tits", "woltring")
#: Classical fills the default fill can run but does not by default (``AutoFill(candidates=...)``):
#: each joins ``AutoConfig.members`` only when the blend's cross-validation says it pays
#: (``benchmarks.blend_cv``, ``docs/default-fill-cv.md``). None now: ``woltring`` was one, and
#: joined when leaving each subject out it made the whole takes' random gaps 12 % better (r20
#: 0.568 -> 0.499 cm, r30 0.989 -> 0.869; 2026-12-24).
OPTIONAL: tuple[str, ...] = ()
#: How the default fill builds a classical member, where not as ``--method`` does: the model
#: averagings on the long gaps only (``fills.averaging``: on every gap it was the slowest member;
#: ``fills.tits``, Tits et al. as published: 50 times slower than that on a 12 s take of short
#: gaps, 0.14 s against 6.9 s with its short gaps left to the others); ``tits`` in the one order
#: of the published code (``orders=1``): the blend was fitted and cross-validated on that member, and
#: the median over orders costs an order's fill each (``fills.tits.ORDERS``) where markers tie.
MEMBER_PARAMS: dict[str, dict] = {"pma": {"long_gaps_only": True}, "tits": {"long_gaps_only": True, "orders": 1}}
#: The members whose fill of a gap reads the take and no other gap (each gap filled the same to the
#: bit alone or among all: pca's and rigid's in tests/test_fill_methods.py, all four's estimates cut
#: into parts against whole in tests/test_auto.py), so that their fill of a
#: take is cut by time into one task for each process (``ensemble.auto._gap_parts``): one slow
#: member's fill of a long take is then shared among the processes rather than left to one.
SPLIT = ("pca", "rigid", "similar", "pattern")
#: The members by how long their fill of a take takes (docs/bench.md), the order their fills of
#: the take start in: the order of the results, and so the fill, does not depend on it.
SLOWEST_FIRST = ("tits", "pca", "kalman", "pma", "rigid", "similar", "bidir", "lstm", "woltring", "pattern", "spline")


@dataclass(frozen=True)
class AutoConfig:
    """The default fill's fixed settings, in one place. None of them is tuned: they came with
    the hand-set blend this fitted one replaced, and what they feed is weighed by the fitted
    model (which learns, for example, how much a probe's evidence is worth).

    Examples
    --------
    >>> AutoConfig().evidence_half, AutoConfig().other_marker_weight
    (300.0, 0.5)
    """

    probes: ProbeSettings = field(default_factory=ProbeSettings)
    #: a copy on another marker than its gap's counts this much per coordinate of evidence
    other_marker_weight: float = 0.5
    #: coordinates of probe evidence at which its weight feature is one half: n / (n + this)
    evidence_half: float = 300.0
    #: the members, where they can fill the take (the network also needs its markers and rate)
    members: tuple[str, ...] = CLASSICAL + ("lstm", "bidir")


CONFIG = AutoConfig()
