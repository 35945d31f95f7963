"""Honest uncertainty of a steady state from a correlated series (issue 10, part 1).

* The start of the steady state is detected by MSER-m (White 1997; m = 5 rows a batch), the transient
  rule of OpenKIM's kim-convergence ``run_length_control``: the truncation point that minimizes the
  squared standard error of the remaining batch means, searched over the first half of the series.
* The standard error of the mean uses the integrated autocorrelation time tau (in rows), estimated with
  Sokal's automated window (``emcee.autocorr.integrated_time``, small, maintained, numpy only):
  sem = std * sqrt(tau / n), and n_eff = n / tau independent samples.  Blocking (Flyvbjerg-Petersen)
  needs a plateau judged by eye or by heuristics on short series; the windowed tau is one number with
  a known bias and is what kim-convergence's ``uncorrelated_samples`` also builds on.
* Drift: the least-squares slope of the series against its abscissa (axial strain), with its standard
  error inflated by tau (the residuals are as correlated as the series); ``drifting`` when the slope is
  more than 1.96 standard errors from zero (5 % nominal false-alarm rate, tested).
"""

from __future__ import annotations

import numpy as np
from emcee.autocorr import integrated_time

#: Rows a batch of MSER-m.
MSER_BATCH = 5
#: Two-sided 5 % threshold of the drift test, in standard errors.
DRIFT_Z = 1.96


def autocorrelation_time(values: np.ndarray) -> float:
    """Integrated autocorrelation time of ``values`` (rows; >= 1), Sokal's window with c = 5."""
    values = np.asarray(values, dtype=float)
    if values.size < 4 or np.ptp(values) == 0:
        return 1.0
    return max(1.0, float(integrated_time(values, c=5, tol=0, quiet=True)[0]))


def mean_error(values: np.ndarray) -> dict:
    """Mean, its standard error (from tau), tau (rows) and the effective number of independent samples."""
    values = np.asarray(values, dtype=float)
    values = values[np.isfinite(values)]
    n = values.size
    if n < 2:
        return {"mean": float(values.mean()) if n else np.nan, "sem": np.nan, "tau": np.nan, "n_eff": float(n)}
    tau = autocorrelation_time(values)
    return {
        "mean": float(values.mean()),
        "sem": float(values.std(ddof=1) * np.sqrt(tau / n)),
        "tau": tau,
        "n_eff": n / tau,
    }


def mser_start(values: np.ndarray, batch: int = MSER_BATCH) -> int:
    """MSER-m truncation point: the row index where the steady state starts (a multiple of ``batch``)."""
    values = np.asarray(values, dtype=float)
    n_batches = values.size // batch
    if n_batches < 4:
        return 0
    means = values[: n_batches * batch].reshape(n_batches, batch).mean(axis=1)
    best, best_d = np.inf, 0
    for d in range(n_batches // 2 + 1):
        rest = means[d:]
        stat = rest.var() / rest.size
        if stat < best:
            best, best_d = stat, d
    return best_d * batch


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
