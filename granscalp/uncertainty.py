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
* Drift: the least-squares slope of the series against its abscissa (axial strain), with its standard
  error inflated by tau of the residuals; ``drifting`` when the slope is more than 1.96 standard errors
  from zero: a 5 % nominal false-alarm rate, measured 6.8 +- 0.2 % on stationary AR(1) series (tau = 19
  rows, n = 3000, 12,000 draws) because tau is estimated from the residuals (4.3-5 % with the true tau;
  tests/test_uncertainty.py).
"""

from __future__ import annotations

import numpy as np

from .yade_scripts.steady import autocorrelation_time, mean_error, mser_start

__all__ = ["DRIFT_Z", "autocorrelation_time", "drift", "mean_error", "mser_start"]

#: Two-sided 5 % threshold of the drift test, in standard errors.
DRIFT_Z = 1.96


def drift(x: np.ndarray, values: np.ndarray, tau: float | None = None) -> dict:
    """Least-squares slope of ``values`` against ``x``, its standard error inflated by tau (of the residuals,
    unless given), and the flag."""
    x, values = np.asarray(x, dtype=float), np.asarray(values, dtype=float)
    keep = np.isfinite(x) & np.isfinite(values)
    x, values = x[keep], values[keep]
    if x.size < 4 or np.ptp(x) == 0:
        return {"slope": np.nan, "slope_sem": np.nan, "drifting": False}
    xc = x - x.mean()
    slope = float(np.dot(xc, values - values.mean()) / np.dot(xc, xc))
    residual = values - values.mean() - slope * xc
    tau = autocorrelation_time(residual) if tau is None else tau  # of the residuals: a trend is no correlation
    sem_ols = np.sqrt(np.dot(residual, residual) / (x.size - 2) / np.dot(xc, xc))
    sem = float(sem_ols * np.sqrt(tau))
    return {"slope": slope, "slope_sem": sem, "drifting": bool(abs(slope) > DRIFT_Z * sem)}
