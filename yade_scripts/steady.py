"""Steady-state statistics of a correlated series: numpy only, run by the engine and imported by the host.

The engine's stopping rule (``loading.target_ci``) and the host's reported errors use these same lines, so
the interval a run stopped on is the interval it reports.

* ``autocorrelation_time``: the integrated autocorrelation time (rows) with Sokal's automated window
  (c = 5): the algorithm of ``emcee.autocorr.integrated_time``, re-stated here because YADE's interpreter
  has no emcee; the test suite checks the two agree.
* ``mean_error``: mean, standard error std sqrt(tau / n), tau, n_eff = n / tau.
* ``mser_start``: MSER-m truncation (White 1997; m = 5), the transient rule of OpenKIM's kim-convergence.
* ``p_q``: p and q of 2D stress tensors, the one definition (``granscalp.reduce.invariants`` uses it).
"""

import numpy as np

#: Sokal's window constant: the window is the smallest M with M >= C tau(M).
SOKAL_C = 5.0
#: Half-width of a 95 % interval, in standard errors (normal): the stopping rule and every reported interval.
Z95 = 1.96
#: Rows a batch of MSER-m.
MSER_BATCH = 5


def p_q(sxx, syy, sxy):
    """Mean stress p = (s1 + s2) / 2 and deviator q = (s1 - s2) / 2 of 2D stress tensors (Pa)."""
    sxx, syy, sxy = (np.asarray(v, dtype=float) for v in (sxx, syy, sxy))
    return 0.5 * (sxx + syy), np.hypot(0.5 * (sxx - syy), sxy)


def _autocorrelation(x):
    """Normalized autocorrelation function of a 1D series, by FFT."""
    n = 1
    while n < len(x):
        n <<= 1
    f = np.fft.fft(x - np.mean(x), n=2 * n)
    acf = np.fft.ifft(f * np.conjugate(f))[: len(x)].real
    return acf / acf[0]


def autocorrelation_time(values):
    """Integrated autocorrelation time (rows, >= 1): tau(M) = 1 + 2 sum_{t=1}^{M} rho(t), M the first
    window with M >= c tau(M)."""
    values = np.asarray(values, dtype=float)
    if values.size < 4 or np.ptp(values) == 0:
        return 1.0
    taus = 2.0 * np.cumsum(_autocorrelation(values)) - 1.0
    windows = np.arange(len(taus)) < SOKAL_C * taus
    window = int(np.argmin(windows)) if not np.all(windows) else len(taus) - 1
    return max(1.0, float(taus[window]))


def mean_error(values):
    """Mean, its standard error (from tau), tau (rows) and the effective number of independent samples."""
    values = np.asarray(values, dtype=float)
    values = values[np.isfinite(values)]
    n = values.size
    if n < 2:
        return {
            "mean": float(values.mean()) if n else float("nan"),
            "sem": float("nan"),
            "tau": float("nan"),
            "n_eff": float(n),
        }
    tau = autocorrelation_time(values)
    return {
        "mean": float(values.mean()),
        "sem": float(values.std(ddof=1) * np.sqrt(tau / n)),
        "tau": tau,
        "n_eff": n / tau,
    }


def mser_start(values, batch=MSER_BATCH):
    """MSER-m truncation point: the row where the steady state starts (a multiple of ``batch``)."""
    values = np.asarray(values, dtype=float)
    n_batches = values.size // batch
    if n_batches < 4:
        return 0
    means = values[: n_batches * batch].reshape(n_batches, batch).mean(axis=1)
    stats = [means[d:].var() / (n_batches - d) for d in range(n_batches // 2 + 1)]
    return int(np.argmin(stats)) * batch
