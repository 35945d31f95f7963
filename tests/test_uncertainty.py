"""The steady-state uncertainty estimators on series with known answers (no engine)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats
from scipy.signal import lfilter

from granscalp import uncertainty


def ar1(rng, n: int, phi: float) -> np.ndarray:
    """x_t = phi x_{t-1} + e_t, unit innovations, started in its stationary distribution."""
    e = rng.normal(size=n)
    e[0] /= np.sqrt(1 - phi**2)
    return lfilter([1.0], [1.0, -phi], e)  # the recursion above, bit for bit, without a Python loop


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


#: Draws of the false-alarm check: a binomial rate from 1000 draws has a standard deviation of 0.007 at 5 %.
DRIFT_DRAWS = 1000


def test_the_drift_flag_fires_on_a_trend_and_at_its_nominal_rate_on_a_stationary_series():
    """On stationary AR(1) series (tau = 19 rows): given the true tau, the row-wise slope's z-score is a unit normal
    and the flag fires at 5 %; the batch-means test (the reported one: five batches of 600 rows, far longer than
    tau) fires at 5 % too, its score Student's t with 3 degrees of freedom (median |t| 0.765).  A threshold at
    the 10 % level (z = 1.645, t = 2.353) fails the rate checks."""
    rng = np.random.default_rng(5)
    x = np.linspace(0.15, 0.30, 3000)
    phi = 0.9
    z_true, z_estimated = [], []
    for _ in range(DRIFT_DRAWS):
        y = ar1(rng, x.size, phi)
        known = uncertainty.drift(x, y, tau=(1 + phi) / (1 - phi))
        estimated = uncertainty.drift(x, y)
        assert known["drifting"] == (abs(known["slope"]) > 1.96 * known["slope_sem"])
        assert estimated["drifting"] == (abs(estimated["slope"]) > stats.t.ppf(0.975, 3) * estimated["slope_sem"])
        z_true.append(known["slope"] / known["slope_sem"])
        z_estimated.append(estimated["slope"] / estimated["slope_sem"])
    z_true, z_estimated = np.array(z_true), np.array(z_estimated)
    # True tau: rate 0.035 and z spread 0.994 measured; binomial 99.9 % band around 0.05 for 1000 draws
    # ([0.029, 0.074]), and the spread of 1000 unit normals to 3.3 of its 0.022 standard deviations.
    low, high = stats.binom.ppf([0.0005, 0.9995], DRIFT_DRAWS, 0.05) / DRIFT_DRAWS
    assert low <= np.mean(np.abs(z_true) > 1.96) <= high, np.mean(np.abs(z_true) > 1.96)
    assert np.std(z_true) == pytest.approx(1.0, abs=0.075)
    # Batch means: the same binomial band around 0.05; the median |t| of 1000 draws to +-0.06 (its sd ~0.03).
    assert uncertainty.drift_threshold() == pytest.approx(stats.t.ppf(0.975, 3), rel=1e-12)
    rate = float(np.mean(np.abs(z_estimated) > uncertainty.drift_threshold()))
    print(f"batch-means drift test: false-alarm rate {rate:.3f}, median |t| {np.median(np.abs(z_estimated)):.3f}")
    assert low <= rate <= high, rate
    assert np.median(np.abs(z_estimated)) == pytest.approx(stats.t.ppf(0.75, 3), abs=0.06)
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
    """The drift flag reaches `granscalp status` (its flags column), and only for a drifting run: a campaign of
    two completed runs whose results differ only in qp_drifting, read by the command."""
    import json

    import yaml

    from granscalp import state, store

    from .conftest import invoke

    names = {"steady": False, "drifting": True}
    (tmp_path / "campaign.yaml").write_text(yaml.safe_dump({"runs": [{"run_id": name} for name in names]}))
    for name, drifting in names.items():
        run_dir = tmp_path / name
        run_dir.mkdir()
        summary = {"qp_drifting": drifting, "strain_reached": 0.25}
        store.write_run(run_dir / state.RESULT_FILE, {"summary": summary}, [], {})
        state.write_status(run_dir, status=state.RunState.COMPLETED.value)
    result = invoke("status", str(tmp_path), "--format", "json")
    assert result.exit_code == 0, result.output
    rows = {row["run_id"]: row for row in json.loads(result.output)}
    assert {name: rows[name]["status"] for name in names} == {"steady": "completed", "drifting": "completed"}
    assert {name: rows[name]["flags"] for name in names} == {"steady": "", "drifting": "drifting"}
    assert {name: rows[name]["axial_strain"] for name in names} == {"steady": 0.25, "drifting": 0.25}


def test_the_sweep_says_what_a_drifting_run_means():
    """summary.drift_note: one line naming the completed runs whose q/p drifts and what to do; nothing when none
    does (a failed run's missing flag is no drift)."""
    import pandas as pd

    from granscalp import summary

    frame = pd.DataFrame(
        {
            "run_id": ["a", "b", "c"],
            "status": ["completed", "completed", "failed"],
            "qp_drifting": [True, False, None],
        }
    )
    note = summary.drift_note(frame)
    assert note.startswith("note: 1 of 2 runs drift over the steady window")
    assert note.endswith("(a)")
    assert "steady_state_start" in note
    assert summary.drift_note(frame.assign(qp_drifting=False)) is None
