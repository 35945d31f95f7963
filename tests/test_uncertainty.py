"""The steady-state uncertainty estimators on series with known answers (no engine)."""

from __future__ import annotations

import numpy as np
import pytest

from granscalp import uncertainty


def ar1(rng, n: int, phi: float) -> np.ndarray:
    """x_t = phi x_{t-1} + e_t, unit innovations, started in its stationary distribution."""
    e = rng.normal(size=n)
    x = np.empty(n)
    x[0] = e[0] / np.sqrt(1 - phi**2)
    for i in range(1, n):
        x[i] = phi * x[i - 1] + e[i]
    return x


@pytest.mark.parametrize("phi", [0.0, 0.9, 0.98])
def test_the_error_of_the_mean_of_ar1_series_is_right_within_20_percent(phi):
    """Over 200 draws, the rms of the estimated errors is within 20 % of the true standard deviation of the
    mean, sqrt(1 / (1 - phi)^2 / n) for unit innovations (large n), and of the draws' own scatter."""
    rng = np.random.default_rng(11)
    n = 4000
    truth = np.sqrt(1.0 / (1.0 - phi) ** 2 / n)
    estimates, means, taus = [], [], []
    for _ in range(200):
        out = uncertainty.mean_error(ar1(rng, n, phi))
        estimates.append(out["sem"])
        means.append(out["mean"])
        taus.append(out["tau"])
    rms = np.sqrt(np.mean(np.square(estimates)))
    assert rms == pytest.approx(truth, rel=0.2)
    assert np.std(means) == pytest.approx(truth, rel=0.2)  # the truth itself, checked by the draws
    if phi <= 0.9:
        # tau = (1 + phi) / (1 - phi); at phi = 0.98 (n = 40 tau) Sokal's window is ~15 % low, and the
        # error of the mean with it ~9 % low (measured), inside the 20 % asserted above.
        assert np.mean(taus) == pytest.approx((1 + phi) / (1 - phi), rel=0.2)


def test_the_drift_flag_fires_on_a_trend_and_at_its_nominal_rate_on_a_stationary_series():
    rng = np.random.default_rng(5)
    x = np.linspace(0.15, 0.30, 3000)
    alarms = [uncertainty.drift(x, ar1(rng, x.size, 0.9))["drifting"] for _ in range(300)]
    rate = float(np.mean(alarms))
    assert 0.01 <= rate <= 0.12, rate  # nominal 0.05; 300 draws give +-0.025 (2 sigma)
    trend = ar1(rng, x.size, 0.9) * 0.01 - 0.3 * (x - x[0])  # q/p falling by 0.045 over the window
    out = uncertainty.drift(x, 0.28 + trend)
    assert out["drifting"]
    assert out["slope"] == pytest.approx(-0.3, abs=3 * out["slope_sem"])


def test_mser_finds_the_end_of_a_transient():
    rng = np.random.default_rng(2)
    n = 2000
    transient = np.where(np.arange(n) < 400, 1.0 - np.arange(n) / 400.0, 0.0)
    series = 0.28 + 0.5 * transient + 0.01 * ar1(rng, n, 0.5)
    start = uncertainty.mser_start(series)
    assert 300 <= start <= 500, start
    assert uncertainty.mser_start(0.28 + 0.01 * ar1(rng, n, 0.5)) < 200  # nothing to cut: little cut


def test_the_autocorrelation_time_is_emcees():
    """yade_scripts/steady.py re-states emcee's Sokal window (YADE's interpreter has no emcee): same numbers."""
    from emcee.autocorr import integrated_time

    rng = np.random.default_rng(8)
    for phi in (0.5, 0.9, 0.98):
        x = ar1(rng, 3000, phi)
        assert uncertainty.autocorrelation_time(x) == pytest.approx(integrated_time(x, c=5, tol=0, quiet=True)[0])


def test_granscalp_status_flags_a_drifting_run(tmp_path):
    """The drift flag reaches `granscalp status` (its flags column), and only for a drifting run."""
    from granscalp import state, status, store

    for name, drifting in (("steady", False), ("drifting", True)):
        run_dir = tmp_path / name
        run_dir.mkdir()
        summary = {"qp_drifting": drifting, "strain_reached": 0.25}
        store.write_run(run_dir / state.RESULT_FILE, {"summary": summary}, [], {})
        assert status.completed_facts(run_dir) == (0.25, "drifting" if drifting else "")
