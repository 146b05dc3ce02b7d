"""Woltring's generalised cross-validated quintic smoothing spline, as Vicon Nexus fills gaps with it.

Woltring's GCVSPL (H. J. Woltring 1986, "A Fortran package for generalized, cross-validatory
spline smoothing and differentiation", Adv. Eng. Software 8(2):104-113) fits the natural
spline of degree 2m - 1 that minimises ``Σ (y_i - s(t_i))² + λ ∫ s⁽ᵐ⁾(t)² dt``, with λ chosen
by generalised cross-validation (Craven & Wahba 1979). Nexus's "Woltring" gap fill is its
quintic (m = 3) form: per gap, the spline through the frames either side, evaluated in the gap.

Written here in numpy/scipy: the PyPI wrapper of Woltring's Fortran (``gcvspline``) ships only
as a source distribution that needs gfortran, which this project's CI lacks. The spline is
represented in the degree-5 B-spline basis with knots at the data (``scipy.interpolate.BSpline``):
over that space, which holds the natural quintic splines of the data, the minimiser of the
criterion is the natural quintic smoothing spline itself. The penalty's Gram matrix
``P_ij = ∫ B_i''' B_j'''`` is exact by 3-point Gauss-Legendre quadrature per knot interval
(products of quadratics). λ is chosen in the Demmler-Reinsch basis (one generalised symmetric
eigenproblem per seed layout: every λ then costs O(n)), which also solves for the spline
without ever factoring the ill-conditioned ``BᵀB + λP`` of a small λ.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.polynomial.legendre import leggauss
from scipy.interpolate import BSpline
from scipy.linalg import eigh

from ..gaps import gap_arrays
from .base import FillMethod
from .params import Interval
from .results import Filled

#: Half order of the spline (degree 2m - 1 = 5, penalty on the third derivative): Nexus's Woltring fill.
M = 3
DEGREE = 2 * M - 1
#: log10 steps of the coarse λ grid, and how far (decades) it reaches past the basis's extreme frequencies.
GRID_STEP = 0.25
GRID_MARGIN = 2.0
#: The coarse grid's best bracket (its two neighbours) is searched again in REFINE_ROUNDS rounds of
#: REFINE_POINTS evenly spaced log10 λ, each round within one step either side of the last's best:
#: 0.5 decade, then steps of 0.016, then of 0.001 decade, the tolerance a scalar minimiser was given
#: here before (``minimize_scalar``'s ``xatol=1e-3``). A grid so that the gaps of a seed layout have
#: their λ chosen at once, as arrays: on the 5-minute bench take (21 700 gaps) the fill took 11.8 s
#: of CPU with the scalar search gap by gap, 3.6 s so, and moved by at most 0.009 mm (2026-12-25).
REFINE_POINTS = 33
REFINE_ROUNDS = 2


def penalty_gram(knots: np.ndarray, degree: int = DEGREE, order: int = M) -> np.ndarray:
    """``P_ij = ∫ B_i⁽ᵒʳᵈᵉʳ⁾ B_j⁽ᵒʳᵈᵉʳ⁾ dt`` over the B-splines of ``degree`` on the knot vector
    ``knots``: exact, by Gauss-Legendre quadrature of degree - order + 1 points per knot interval
    (the integrand is a polynomial of degree 2 (degree - order) on each). Why: the roughness
    penalty of the smoothing spline, in the basis the spline is solved in.

    Examples
    --------
    >>> x = np.arange(6.0)
    >>> t = np.r_[[0.0] * 5, x, [5.0] * 5]  # the quintic basis with knots at the data
    >>> p = penalty_gram(t)
    >>> p.shape, bool(np.allclose(p, p.T))
    ((10, 10), True)
    >>> fine = np.linspace(0, 5, 50)  # enough points to pin all ten coefficients
    >>> quadratic = np.linalg.lstsq(BSpline.design_matrix(fine, t, 5).toarray(), fine**2, rcond=None)[0]
    >>> bool(abs(quadratic @ p @ quadratic) < 1e-9)  # a quadratic has no third derivative
    True
    """
    n_basis = len(knots) - degree - 1
    nodes, weights = leggauss(max(1, degree - order + 1))
    edges = np.unique(knots)
    lo, half = edges[:-1], np.diff(edges) / 2
    t = (lo[:, None] + half[:, None] * (nodes[None] + 1)).ravel()
    w = (half[:, None] * weights[None]).ravel()
    d = BSpline(knots, np.eye(n_basis), degree).derivative(order)(t)
    return d.T @ (w[:, None] * d)


class QuinticSmoother:
    """The natural quintic smoothing spline on the increasing abscissae ``x`` (n ≥ 2m = 6, as
    GCVSPL requires) in Demmler-Reinsch form: every λ's fit, hat-matrix trace and GCV score in
    O(n) per column once the basis is decomposed. Why: choosing λ by GCV asks for the trace of
    the hat matrix at many λ, which a direct solve gives only at O(n³) each.

    With ``B`` the design matrix (n, n + 4) and ``P`` the penalty (:func:`penalty_gram`), the
    generalised eigenproblem ``P v = d (BᵀB + cP) v`` gives a basis in which ``BᵀB`` and ``P``
    are both diagonal (``w_k = ‖B v_k‖²`` and ``d_k``); the n directions ``B`` sees (the four
    it does not are dropped) are an orthogonal basis of the data, penalised by ``μ_k = d_k / w_k``,
    and the hat matrix ``H(λ)`` shrinks each by ``1 / (1 + λ μ_k)``. Several columns of ``y``
    share λ: GCV is pooled over them, as GCVSPL pools its K datasets.

    Examples
    --------
    >>> x = np.arange(20.0)
    >>> smooth = QuinticSmoother(x)
    >>> smooth.n, float(smooth.trace(1e-12).round(6)), float(smooth.trace(1e12).round(6))  # interpolation; a quadratic fit
    (20, 20.0, 3.0)
    >>> y = np.c_[0.5 * x**2 - x + 3]  # a quadratic: no penalty, fitted exactly at any λ
    >>> mid = x[:-1] + 0.5
    >>> bool(np.allclose(smooth.spline(y, 1e3)(mid)[:, 0], 0.5 * mid**2 - mid + 3))
    True
    """

    def __init__(self, x: np.ndarray) -> None:
        x = np.asarray(x, np.float64)
        if x.ndim != 1 or x.size < 2 * M or not (np.diff(x) > 0).all():
            raise ValueError(f"QuinticSmoother needs {2 * M} or more increasing abscissae, got {x.size}")
        self.x = x
        self.n = x.size
        self.knots = np.r_[[x[0]] * DEGREE, x, [x[-1]] * DEGREE]
        b = BSpline.design_matrix(x, self.knots, DEGREE).toarray()
        p = penalty_gram(self.knots)
        g = b.T @ b
        c = np.trace(g) / np.trace(p)  # balances the two: BᵀB + cP is well conditioned and positive definite
        d, v = eigh(p, g + c * p)
        u = b @ v
        w = (u**2).sum(axis=0)  # ‖B v_k‖², computed directly, not as 1 - c d_k (which cancels)
        keep = np.sort(np.argsort(w, kind="stable")[-self.n:])  # rank(BᵀB) = n: drop what B does not see
        self.vectors, self.w, self.d = v[:, keep], w[keep], np.maximum(d[keep], 0.0)
        self.d[np.argsort(self.d, kind="stable")[:M]] = 0.0  # exactly: P's null space is the quadratics, M of them
        self.basis = u[:, keep] / np.sqrt(self.w)  # orthonormal (n, n)
        self.mu = self.d / self.w  # the penalty of each direction of the data

    def trace(self, lam: float | np.ndarray) -> np.ndarray:
        """tr H(λ): the fit's effective number of parameters (n at λ → 0, m at λ → ∞)."""
        return (1.0 / (1.0 + np.multiply.outer(lam, self.mu))).sum(axis=-1)

    def energy(self, y: np.ndarray) -> np.ndarray:
        """The data's energy in each direction of the basis, averaged over the columns: (n,) for
        ``y`` of (n,) or (n, columns); (seeds, n) for a stack (seeds, n, columns) of seeds of this
        layout. What GCV reads of the data at every λ."""
        y = np.asarray(y, np.float64)
        projected, _ = self._projected(y if y.ndim == 3 else y.reshape(1, self.n, -1))
        energy = (projected**2).mean(axis=2)
        return energy if y.ndim == 3 else energy[0]

    def _projected(self, stack: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """A stack (seeds, n, columns) less each seed's mean (the spline reproduces constants
        exactly) in the orthonormal basis, and the means (seeds, 1, columns)."""
        mean = stack.mean(axis=1, keepdims=True)
        return np.matmul(self.basis.T, stack - mean), mean

    def gcv(self, y: np.ndarray, lam: float | np.ndarray) -> np.ndarray:
        """GCV(λ) = n ‖(I − H(λ)) y‖² / (n − tr H(λ))², averaged over the columns of ``y``."""
        return self._gcv(self.energy(y), np.asarray(lam, np.float64))

    def _gcv(self, energy: np.ndarray, lam: np.ndarray) -> np.ndarray:
        """GCV at λ for energies (n,) or (seeds, n) and λ of any shape broadcast against the
        energies' leading axes (a grid (k,) for every seed, or (seeds, k), one grid per seed)."""
        shrink = np.asarray(lam)[..., None] * self.mu
        keep = 1.0 / (1.0 + shrink)
        lead = energy if energy.ndim == 1 else energy[:, None, :]
        residual = ((shrink * keep) ** 2 * lead).sum(axis=-1)
        return self.n * residual / (self.n - keep.sum(axis=-1)) ** 2

    def grid(self) -> np.ndarray:
        """The coarse log10 λ grid GCV is searched over: from interpolation (λ μ ≤ 10⁻² for every
        direction) to the quadratic fit (λ μ ≥ 10² for every penalised one), in quarter decades."""
        mu = np.sort(self.mu)
        top = mu[-1]
        low = max(mu[M] if mu.size > M else top, top * 1e-12)  # past M: the first penalised direction
        a, b = -math.log10(top) - GRID_MARGIN, -math.log10(low) + GRID_MARGIN
        return np.linspace(a, b, max(3, int(math.ceil((b - a) / GRID_STEP)) + 1))

    def choose(self, y: np.ndarray) -> float:
        """λ minimising the pooled GCV of ``y`` (:meth:`choose_many` of one seed). Deterministic."""
        return float(self.choose_many(self.energy(y)[None])[0])

    def choose_many(self, energy: np.ndarray) -> np.ndarray:
        """Each seed's λ (seeds,) from its :meth:`energy` (seeds, n): the best of the coarse
        :meth:`grid`, searched again between its two neighbours (:data:`REFINE_POINTS`,
        :data:`REFINE_ROUNDS`); the lowest GCV of every λ tried. Deterministic.

        Examples
        --------
        >>> x = np.r_[np.arange(10.0), np.arange(30.0, 40.0)]
        >>> smooth = QuinticSmoother(x)
        >>> rng = np.random.default_rng(0)
        >>> y = np.stack([np.sin(x / 5) + rng.normal(0, s, x.size) for s in (0.001, 0.3)])[..., None]
        >>> quiet, noisy = smooth.choose_many(smooth.energy(y))
        >>> bool(quiet < noisy)  # noisier seeds are smoothed more
        True
        """
        grid = self.grid()
        scores = self._gcv(energy, 10.0**grid)  # (seeds, k)
        best_i = np.argmin(scores, axis=1)
        best, best_score = grid[best_i], scores[np.arange(len(best_i)), best_i]
        half = np.full(best.shape, GRID_STEP)
        for _ in range(REFINE_ROUNDS):
            tries = best[:, None] + half[:, None] * np.linspace(-1.0, 1.0, REFINE_POINTS)
            tries = np.clip(tries, grid[0], grid[-1])
            found = self._gcv(energy, 10.0**tries)
            i = np.argmin(found, axis=1)
            value = found[np.arange(len(i)), i]
            better = value < best_score
            best = np.where(better, tries[np.arange(len(i)), i], best)
            best_score = np.where(better, value, best_score)
            half = half * 2.0 / (REFINE_POINTS - 1)
        return 10.0**best

    def weights(self, y: np.ndarray, lam: float | np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(the fit's coordinates in ``vectors``, (n, columns); the mean added back, (columns,)) for
        ``y`` of (n,) or (n, columns); for a stack (seeds, n, columns) of seeds of this layout and
        each one's λ (seeds,): (seeds, n, columns) and (seeds, 1, columns).

        Examples
        --------
        >>> x = np.r_[np.arange(10.0), np.arange(30.0, 40.0)]
        >>> smooth = QuinticSmoother(x)
        >>> y = np.stack([np.sin(x / 5), np.cos(x / 5)])[..., None]  # two seeds of one column
        >>> alpha, mean = smooth.weights(y, np.array([1e-3, 1e2]))
        >>> one, _ = smooth.weights(y[1], 1e2)
        >>> alpha.shape, mean.shape, bool(np.allclose(alpha[1], one))
        ((2, 20, 1), (2, 1, 1), True)
        """
        y = np.asarray(y, np.float64)
        projected, mean = self._projected(y if y.ndim == 3 else y.reshape(1, self.n, -1))
        z = np.sqrt(self.w)[:, None] * projected  # v_kᵀ Bᵀ y
        # (BᵀB + λP)⁻¹ Bᵀ y in the eigenbasis
        alpha = z / (self.w + np.asarray(lam, np.float64).reshape(-1)[:, None] * self.d)[:, :, None]
        return (alpha, mean) if y.ndim == 3 else (alpha[0], mean[0, 0])

    def spline(self, y: np.ndarray, lam: float | None = None) -> BSpline:
        """The smoothing spline of ``y`` ((n,) or (n, columns)) at λ (None: chosen by :meth:`choose`),
        as a ``scipy.interpolate.BSpline`` (B-splines sum to one: the mean adds to every coefficient)."""
        lam = self.choose(y) if lam is None else lam
        alpha, mean = self.weights(y, lam)
        return BSpline(self.knots, self.vectors @ alpha + mean, DEGREE, extrapolate=False)

    def design(self, query: np.ndarray) -> np.ndarray:
        """(queries, n): the spline at ``query`` (within [x₀, x₋₁]) from :meth:`weights`' first part."""
        return BSpline.design_matrix(np.asarray(query, np.float64), self.knots, DEGREE).toarray() @ self.vectors


def seed_sides(observed: np.ndarray, start: int, stop: int, min_seed: int = 5, seed_ratio: float = 0.5
               ) -> tuple[int, int] | None:
    """How many frames before and after the gap [start, stop) of one marker (``observed``: its
    (frames,) bool) seed the fill, by Nexus's rule for its Woltring fill (Vicon FAQ "What Gap
    Filling Algorithms are used Nexus 2?"): the ``int(seed_ratio * gap frames) + min_seed``
    consecutive valid frames next to the gap on each side, or as many as there are if at least
    ``min_seed``; None where a side has fewer (or none: the take's start or end).

    Examples
    --------
    >>> observed = np.ones(100, bool)
    >>> observed[40:60] = False  # a 20-frame gap: 20 / 2 + 5 = 15 frames each side
    >>> seed_sides(observed, 40, 60)
    (15, 15)
    >>> observed[30:33] = False  # another gap 7 frames before it: 7 is enough, if fewer than 15
    >>> seed_sides(observed, 40, 60)
    (7, 15)
    >>> observed[35:37] = False  # now 3: fewer than 5, so Nexus rejects the fill
    >>> seed_sides(observed, 40, 60) is None
    True
    """
    n_frames = observed.shape[0]
    if start == 0 or stop >= n_frames:
        return None
    want = int(math.floor(seed_ratio * (stop - start) + 1e-9)) + min_seed
    before = observed[max(0, start - want):start][::-1]
    after = observed[stop:stop + want]
    sides = tuple(side.size if side.all() else int(np.argmin(side)) for side in (before, after))
    return None if min(sides) < min_seed else (sides[0], sides[1])


class WoltringFill(FillMethod):
    """Woltring's quintic GCV smoothing spline through the marker's own frames around each gap,
    with Nexus's rule for which frames seed it and when a fill is refused. Why: it is the fill
    Vicon Nexus users know ("Woltring"), a quintic that follows curvature a cubic cuts while GCV
    smooths away reconstruction noise in the seed.

    Per gap, the seed is :func:`seed_sides`: ``int(seed_ratio * gap frames) + min_seed``
    consecutive valid frames on each side (Nexus: gap / 2 + 5), or at least ``min_seed`` (Nexus:
    5). A gap with fewer on a side is left, and its reason says so (:meth:`refusal`). A gap at the take's start or end has no seed on one side: left, also with
    ``edges="fill"``, because Nexus rejects it (``edges="hold"`` holds it, as for every method).
    One λ for the three coordinates: GCV pooled over them, as GCVSPL pools the K datasets of
    one call; that keeps the fill independent of the lab's axes (a rotated take gets the rotated
    fill) and gives GCV three times the residuals of a short seed. Time in frames (λ in frames⁵;
    in seconds it is λ / rate⁵). Uses no other marker.

    Examples
    --------
    >>> from mocapfill.io.sample import gappy_sample
    >>> take, gappy = gappy_sample()  # 60 frames; marker 5 missing over frames 20-34
    >>> result = WoltringFill().fit_transform(gappy)
    >>> err = np.linalg.norm(result.motion.positions[20:35, 5] - take.positions[20:35, 5], axis=1)
    >>> result.n_filled, bool(err.max() < 3.0)  # mm
    (15, True)
    >>> pos = gappy.positions.copy()
    >>> pos[38:40, 5] = np.nan  # 3 valid frames between two gaps: Nexus rejects both
    >>> short = WoltringFill().fit_transform(gappy.with_positions(pos))
    >>> short.n_filled, len(short.left), short.left[0].reason
    (0, 2, "fewer than 5 valid frames on a side (Nexus's rule: gap/2 + 5, at least 5)")
    >>> WoltringFill(min_seed=2)
    Traceback (most recent call last):
    ...
    ValueError: WoltringFill: min_seed must be an integer in [3, inf), got 2
    """

    name = "woltring"
    summary = "Woltring's quintic GCV smoothing spline (Vicon Nexus): the marker's own frames, gap/2 + 5 each side (5+)"
    # min_seed >= 3: GCVSPL needs n >= 2m = 6 samples; seed_ratio: Nexus's 1/2 of the gap's frames
    parameter_constraints = {**FillMethod.parameter_constraints, "min_seed": Interval(int, 3, None),
                             "seed_ratio": Interval(float, 0, None)}

    def __init__(self, max_gap: float | None = None, edges: str = "leave", min_seed: int = 5,
                 seed_ratio: float = 0.5) -> None:
        super().__init__(max_gap, edges)
        self.min_seed = min_seed
        self.seed_ratio = seed_ratio

    def refusal(self) -> str:
        """The reason a gap with too few valid frames on a side is left: the rule with this
        fill's numbers (one reason for every such gap, so that summaries count them together).

        Examples
        --------
        >>> WoltringFill().refusal()
        "fewer than 5 valid frames on a side (Nexus's rule: gap/2 + 5, at least 5)"
        >>> WoltringFill(min_seed=3, seed_ratio=1.0).refusal()
        'fewer than 3 valid frames on a side (the seed rule: gap × 1 + 3, at least 3; Nexus: gap/2 + 5, at least 5)'
        """
        m = self.min_seed
        share = "gap/2" if self.seed_ratio == 0.5 else f"gap × {self.seed_ratio:g}"
        rule = f"{share} + {m}, at least {m}"
        if (m, self.seed_ratio) == (5, 0.5):
            return f"fewer than {m} valid frames on a side (Nexus's rule: {rule})"
        return f"fewer than {m} valid frames on a side (the seed rule: {rule}; Nexus: gap/2 + 5, at least 5)"

    def _fill(self, positions: np.ndarray, fill_mask: np.ndarray, rate: float) -> Filled:
        """Gaps with the same seed layout (frames before, gap, frames after) share one decomposed
        basis and are solved together, as arrays (their λ chosen at once, :meth:`QuinticSmoother.choose_many`)."""
        observed = np.isfinite(positions).all(axis=2)
        n_frames = positions.shape[0]
        out = np.full_like(positions, np.nan)
        layouts: dict[tuple[int, int, int], list[tuple[int, int, int]]] = {}
        refused: dict[tuple[int, int], str] = {}
        reason = self.refusal()
        for p, a, b in zip(*(v.tolist() for v in gap_arrays(fill_mask))):
            sides = seed_sides(observed[:, p], a, b, self.min_seed, self.seed_ratio)
            if sides is None:
                if a > 0 and b < n_frames:  # at the take's edge the fill contract gives the reason
                    refused[(p, a)] = reason
                continue
            layouts.setdefault((sides[0], b - a, sides[1]), []).append((p, a, b))
        for (before, length, after), gaps in layouts.items():
            x = np.r_[np.arange(before), np.arange(before + length, before + length + after)]
            smoother = QuinticSmoother(x)
            design = smoother.design(np.arange(before, before + length))
            p, a, b = (np.array(v) for v in zip(*gaps))
            rows = np.r_[np.arange(-before, 0), np.arange(length, length + after)]
            seeds = positions[a[:, None] + rows, p[:, None]]  # (gaps, n, 3)
            alpha, mean = smoother.weights(seeds, smoother.choose_many(smoother.energy(seeds)))
            out[a[:, None] + np.arange(length), p[:, None]] = np.matmul(design, alpha) + mean
        return Filled(out, reasons=refused)
