"""Particle size distributions and their sampling; the paper's curve (eqs. 1-3) is a normalized beta
function of the reduced diameter.

The paper's grading curve is the cumulative *area* fraction (2D) of disks finer than d::

    h(d) = I_x(a, b),   x = (d - d_min) / (d_max - d_min),
    d_min = d_max (1 - s) / (1 + s),

with I the regularized incomplete beta function.  Samples are drawn in N_c
classes of equal width in d; within each class the area is uniform in d, so
the number density goes as 1/d^2.  Counts per class follow the class's area
share (largest remainders) and the diameters within a class are stratified
quantiles (one draw per equal-probability slice), which keeps the sampled
curve close to h(d) with few disks.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


class GradingCurve:
    """A grading curve: the cumulative area (in 2D with one density, mass) fraction finer than d.

    Implementations give ``d_min``, ``d_max`` (m) and ``h(d)``; the sampling machinery below (classes of
    equal width in d, area uniform in d within a class) is shared by all of them: the beta curve of the
    paper (:class:`BetaCurve`), a measured sieve curve and its modifications (``granscalp.grading``).
    """

    name = "curve"

    @property
    def d_min(self) -> float:  # pragma: no cover - abstract
        """Smallest diameter (m)."""
        raise NotImplementedError

    @property
    def d_max(self) -> float:  # pragma: no cover - abstract
        """Largest diameter (m)."""
        raise NotImplementedError

    def h(self, d: np.ndarray) -> np.ndarray:  # pragma: no cover - abstract
        """Cumulative area fraction finer than d (d in m), dimensionless, 0 at d_min and 1 at d_max."""
        raise NotImplementedError

    def class_edges(self, n_classes: int) -> np.ndarray:
        """Diameters bounding the N_c classes (m), ascending."""
        return np.linspace(self.d_min, self.d_max, n_classes + 1)

    def class_area_shares(self, n_classes: int) -> np.ndarray:
        """Fraction of the area in each class (h is 0 at d_min and 1 at d_max: they sum to 1)."""
        return np.clip(np.diff(self.h(self.class_edges(n_classes))), 0.0, None)

    def class_number_fractions(self, n_classes: int) -> np.ndarray:
        """Expected fraction of the disks *by number* in each class."""
        edges = self.class_edges(n_classes)
        # Area uniform in d within a class: disks per unit area of solid = 4 / (pi d_lo d_hi).
        per_area = 4.0 / (math.pi * edges[:-1] * edges[1:])
        counts = self.class_area_shares(n_classes) * per_area
        return counts / counts.sum()

    def mean_disk_area(self, n_classes: int) -> float:
        """Expected area of one disk (m^2 per unit thickness): within a class of number density ~ 1/d^2,
        the mean of d^2 is d_lo d_hi."""
        edges = self.class_edges(n_classes)
        return float(math.pi / 4.0 * np.sum(self.class_number_fractions(n_classes) * edges[:-1] * edges[1:]))

    def derived_count(self, n_classes: int, min_class_count: int) -> int:
        """Disk count giving at least ``min_class_count`` disks in every class holding >= 0.1 % of the area."""
        fractions = self.class_number_fractions(n_classes)
        resolved = fractions[self.class_area_shares(n_classes) >= 1e-3]
        return int(math.ceil(min_class_count / resolved.min()))


@dataclass(frozen=True)
class BetaCurve(GradingCurve):
    """The PSD of the paper (eqs. 1-3).

    Parameters
    ----------
    size_span
        s in [0, 1), dimensionless.
    shape_a, shape_b
        Beta shape parameters a, b > 0.
    d_max
        Largest diameter (m).
    """

    size_span: float
    shape_a: float
    shape_b: float
    d_max: float = 0.15
    name = "beta"

    @property
    def d_min(self) -> float:
        """Smallest diameter (m)."""
        return self.d_max * (1.0 - self.size_span) / (1.0 + self.size_span)

    def reduced(self, d: np.ndarray) -> np.ndarray:
        """Reduced diameter d_r in [0, 1] (eq. 3)."""
        span = self.d_max - self.d_min
        if span == 0.0:
            return np.where(np.asarray(d) >= self.d_max, 1.0, 0.0)
        return np.clip((np.asarray(d, dtype=float) - self.d_min) / span, 0.0, 1.0)

    def h(self, d: np.ndarray) -> np.ndarray:
        """Cumulative area fraction finer than d (eq. 3), dimensionless."""
        from scipy import special  # here, as in points.t95: scipy at import is half a second of every command

        return special.betainc(self.shape_a, self.shape_b, self.reduced(d))


def _allocate(fractions: np.ndarray, total: int) -> np.ndarray:
    """Integer counts summing to ``total`` by the largest-remainder rule."""
    exact = fractions * total
    counts = np.floor(exact).astype(int)
    short = total - counts.sum()
    order = np.argsort(-(exact - counts), kind="stable")
    counts[order[:short]] += 1
    return counts


def sample_diameters(curve: GradingCurve, n_particles: int, n_classes: int, seed: int) -> np.ndarray:
    """Draw disk diameters (m) following ``curve``.

    Parameters
    ----------
    curve
        The grading curve (any :class:`GradingCurve`).
    n_particles
        Number of disks.
    n_classes
        Number of classes N_c.
    seed
        Seed of the random generator (numpy PCG64).

    Returns
    -------
    numpy.ndarray
        ``n_particles`` diameters (m), in random order.
    """
    rng = np.random.default_rng(seed)
    if curve.d_max == curve.d_min:
        return np.full(n_particles, curve.d_max)
    edges = curve.class_edges(n_classes)
    counts = _allocate(curve.class_number_fractions(n_classes), n_particles)
    parts = []
    for lo, hi, count in zip(edges[:-1], edges[1:], counts):
        if count == 0:
            continue
        u = (np.arange(count) + rng.random(count)) / count
        # Number CDF within the class, for density ~ 1/d^2: (1/lo - 1/d) / (1/lo - 1/hi).
        parts.append(1.0 / (1.0 / lo - u * (1.0 / lo - 1.0 / hi)))
    diameters = np.concatenate(parts)
    rng.shuffle(diameters)
    return diameters


def sampled_curve(diameters: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Sampled grading curve: sorted diameters (m) and area fraction finer or equal."""
    d = np.sort(np.asarray(diameters, dtype=float))
    area = d**2
    return d, np.cumsum(area) / area.sum()


def fit_error(curve: GradingCurve, diameters: np.ndarray) -> float:
    """max |h_sampled(d) - h(d)| over d, both sides of every step of the sampled curve."""
    d, upper = sampled_curve(diameters)
    lower = np.concatenate([[0.0], upper[:-1]])
    theory = curve.h(d)
    return float(max(np.abs(upper - theory).max(), np.abs(lower - theory).max()))
