"""Honest uncertainty of a steady state from a correlated series (issue 10, part 1).

* The start of the steady state is detected by MSER-m (White 1997; m = 5 rows a batch), the transient
  rule of OpenKIM's kim-convergence ``run_length_control``: the truncation point that minimizes the
  squared standard error of the remaining batch means, searched over the first half of the series.
* The standard error of the mean uses the integrated autocorrelation time tau (in rows), estimated with
  Sokal's automated window (the algorithm of ``emcee.autocorr.integrated_time``; the test suite checks
  they agree): sem = std sqrt(tau / n), and n_eff = n / tau independent samples.  Blocking
  (Flyvbjerg-Petersen) needs a plateau judged by eye or by heuristics on short series; the windowed tau
  is one number with a known bias and is what kim-convergence's ``uncorrelated_samples`` also builds on.
  These live in ``yade_scripts/steady.py`` (numpy only), so that the engine's stopping rule
  (``loading.target_ci``) uses the very lines the host reports with.
* Drift: the least-squares slope of the series' five batch means (equal consecutive batches) against their
  abscissae (axial strain), its standard error from their residuals, and ``drifting`` when the slope is more
  than t_{0.975, 3} = 3.18 standard errors from zero: a 5 % false-alarm rate wherever a batch is long against
  the series' correlation time (tests/test_uncertainty.py).  The earlier test (the slope of every row, its error
  inflated by tau of the residuals, 1.96 errors) fired on 4 of 24 steady windows of real series (1,000 disks,
  15-60 % strain, configs/drift.yaml), with slopes of both signs: their seed-to-seed scatter was 1.48x the
  errors it reported (tau is underestimated on series of 5-60 independent samples with slow fluctuations); five
  batch means gave 1.12x and no flag (eight: 1.27x, ten: 1.40x).  Given a known tau (``tau=``) the row-wise
  test is kept, for the comparison.
"""

from __future__ import annotations

import numpy as np

from .yade_scripts.steady import autocorrelation_time, mean_error, mser_start

__all__ = ["DRIFT_BATCHES", "DRIFT_Z", "autocorrelation_time", "drift", "drift_threshold", "mean_error", "mser_start"]

#: Two-sided 5 % threshold of the row-wise drift test with a known tau, in standard errors.
DRIFT_Z = 1.96
#: Batch means the drift test regresses (their t quantile has DRIFT_BATCHES - 2 degrees of freedom).
DRIFT_BATCHES = 5


def drift_threshold(batches: int = DRIFT_BATCHES) -> float:
    """The two-sided 5 % threshold of the batch-means drift test: t_{0.975, batches - 2}."""
    from scipy import special  # here, as in points.t95

    return float(special.stdtrit(batches - 2, 0.975))


def drift(x: np.ndarray, values: np.ndarray, tau: float | None = None) -> dict:
    """The drift of ``values`` against ``x``: slope (per unit of x), its standard error and the flag.

    Without ``tau``: the least-squares slope of the :data:`DRIFT_BATCHES` batch means against the batches' mean
    x, its error from their residuals, flagged beyond :func:`drift_threshold`.  With ``tau`` (rows, known): the
    slope of every row, its error inflated by sqrt(tau), flagged beyond :data:`DRIFT_Z`.
    """
    x, values = np.asarray(x, dtype=float), np.asarray(values, dtype=float)
    keep = np.isfinite(x) & np.isfinite(values)
    x, values = x[keep], values[keep]
    if x.size < 4 or np.ptp(x) == 0:
        return {"slope": np.nan, "slope_sem": np.nan, "drifting": False}
    if tau is None:
        return _batch_drift(x, values, DRIFT_BATCHES)
    xc = x - x.mean()
    slope = float(np.dot(xc, values - values.mean()) / np.dot(xc, xc))
    residual = values - values.mean() - slope * xc
    sem_ols = np.sqrt(np.dot(residual, residual) / (x.size - 2) / np.dot(xc, xc))
    sem = float(sem_ols * np.sqrt(tau))
    return {"slope": slope, "slope_sem": sem, "drifting": bool(abs(slope) > DRIFT_Z * sem)}


def _batch_drift(x: np.ndarray, values: np.ndarray, batches: int) -> dict:
    """The batch-means drift test (see :func:`drift`); rows beyond a whole number of batches, at the window's start,
    are left out."""
    size = x.size // batches
    if size < 2:
        return {"slope": np.nan, "slope_sem": np.nan, "drifting": False}
    cut = x.size - size * batches
    xb = x[cut:].reshape(batches, size).mean(axis=1)
    yb = values[cut:].reshape(batches, size).mean(axis=1)
    xc = xb - xb.mean()
    slope = float(np.dot(xc, yb - yb.mean()) / np.dot(xc, xc))
    residual = yb - yb.mean() - slope * xc
    sem = float(np.sqrt(np.dot(residual, residual) / (batches - 2) / np.dot(xc, xc)))
    return {"slope": slope, "slope_sem": sem, "drifting": bool(abs(slope) > drift_threshold(batches) * sem)}
