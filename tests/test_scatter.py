"""The seed scatter against size (granscalp.scatter): its fit against analytic and simulated cases, the shipped fit
against the committed table, and the dry run's prediction of the seeds a target needs (no engine)."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from benchmarks import scatter as bench
from granscalp import config, replicates, scatter, sweep

from .conftest import ROOT, invoke


def test_the_fit_of_an_exact_power_law_is_exact():
    sizes = np.array([400, 1000, 2000, 4000, 10000])
    sd = 0.012 * (sizes / 1000.0) ** -0.5
    f = scatter.fit(sizes, np.full(5, 10), sd)
    assert f["alpha"] == pytest.approx(0.5, abs=1e-5)
    assert f["sd_1000"] == pytest.approx(0.012, rel=1e-5)
    low, high = f["alpha_ci95"]
    assert low < 0.5 < high
    assert f["sizes"] == sizes.tolist()
    assert f["seeds"] == 50


def test_the_fit_s_interval_covers_the_true_exponent_95_percent_of_the_time():
    """Sample variances drawn as a campaign measures them (10 seeds at each of four sizes, s^2 ~ sd^2 chi2_9 / 9):
    alpha's profile interval holds the true alpha in 95 % of 400 draws (binomial 95 % range 92.6-97.1 %), and
    the estimate is unbiased to its scatter."""
    rng = np.random.default_rng(7)
    sizes, seeds, alpha, sd0 = np.array([400, 1000, 2000, 4000]), np.full(4, 10), 0.4, 0.011
    true_sd = sd0 * (sizes / 1000.0) ** -alpha
    hits, estimates = 0, []
    for _ in range(400):
        sd = true_sd * np.sqrt(rng.chisquare(seeds - 1) / (seeds - 1))
        f = scatter.fit(sizes, seeds, sd)
        low, high = f["alpha_ci95"]
        hits += (low is None or low < alpha) and (high is None or alpha < high)
        estimates.append(f["alpha"])
    assert 0.92 <= hits / 400 <= 0.975, hits
    assert abs(np.mean(estimates) - alpha) < 3 * np.std(estimates) / math.sqrt(400) + 0.01


def test_one_size_cannot_be_fitted():
    with pytest.raises(ValueError, match="two sizes"):
        scatter.fit([1000, 1000], [10, 10], [0.01, 0.012])


@pytest.mark.parametrize(("sd_a", "sd_b", "target"), [(0.015, 0.015, 0.02), (0.01, 0.02, 0.01), (0.01, 0.01, 0.005)])
def test_seeds_for_a_difference_are_the_fewest_whose_welch_interval_fits(sd_a, sd_b, target):
    """Against Welch's interval written out with scipy's t: the count found fits the target, one fewer does not."""

    def welch(n):
        var = (sd_a**2 + sd_b**2) / n
        nu = var**2 / ((sd_a**2 / n) ** 2 / (n - 1) + (sd_b**2 / n) ** 2 / (n - 1))
        return stats.t.ppf(0.975, nu) * math.sqrt(var)

    n = scatter.seeds_for_difference(sd_a, sd_b, target, cap=1000)
    assert welch(n) <= target < welch(n - 1)
    assert scatter.seeds_for_difference(sd_a, sd_b, target, cap=3) == 3  # the cap when it cannot be met


def test_the_shipped_fit_is_the_fit_of_the_committed_table():
    table = pd.read_csv(ROOT / "docs" / "measurements" / "seed_scatter.csv")
    shipped = scatter.load()
    fitted = bench.fits(table)
    assert set(fitted) == {d for d in shipped if d in scatter.DRIVES}
    for drive, f in fitted.items():
        assert shipped[drive]["alpha"] == pytest.approx(f["alpha"], rel=1e-9), drive
        assert shipped[drive]["sd_1000"] == pytest.approx(f["sd_1000"], rel=1e-9), drive
        assert shipped[drive]["sizes"] == f["sizes"]
    assert "walls" in shipped
    assert len(shipped["walls"]["sizes"]) >= 3


def test_the_benchmark_replaces_measured_rows_and_keeps_recorded_ones():
    table = pd.DataFrame(
        [[1000, "walls", 10, 0.30, 0.010, "old"], [4000, "walls", 10, 0.30, 0.007, "old"]], columns=bench.COLUMNS
    )
    new = pd.DataFrame([[4000, "walls", 12, 0.31, 0.006, "new"]], columns=bench.COLUMNS)
    out = bench.merged(table, new)
    assert out["source"].tolist() == ["old", "new"]
    assert out["n_seeds"].tolist() == [10, 12]


def test_each_drive_is_named():
    walls = {"loading": {"boundary": "walls", "absorber": None}}
    assert scatter.drive_of(walls) == "walls"
    assert scatter.drive_of({"loading": {"boundary": "walls", "absorber": 0.4}}) == "absorbing"
    assert scatter.drive_of({"loading": {"boundary": "periodic", "absorber": None}}) == "cell"


MODEL = {"walls": {"sd_1000": 0.012, "alpha": 0.5}, "absorbing": {"sd_1000": 0.015, "alpha": 0.3}}


def _runs(raw: dict):
    runs = sweep.expand(config.from_dict(raw))
    return runs, {r.run_id: 1000 if r.params["sample"]["size_span"] == 0.5 else 4000 for r in runs}


def test_a_point_s_target_is_predicted_from_the_sd_at_its_size():
    runs, disks = _runs({"sweep": {"grid": {"s": [0.5, 0.8]}, "replicates": 2}})
    rows = scatter.predict(runs, disks, dict.fromkeys(disks, 0.01), 0.01, None, cap=50, model=MODEL)
    by_n = {row["n_particles"]: row for row in rows}
    assert by_n[1000]["sd_predicted"] == pytest.approx(0.012)
    assert by_n[4000]["sd_predicted"] == pytest.approx(0.006)
    for row in rows:
        assert row["seeds_predicted"] == replicates.seeds_needed(row["sd_predicted"], 0.01, 50)
        assert row["shear_core_h_predicted"] == pytest.approx(0.01 * row["seeds_predicted"])
    assert by_n[4000]["seeds_predicted"] < by_n[1000]["seeds_predicted"]
    loose = scatter.predict(runs, disks, dict.fromkeys(disks, 0.01), 1.0, None, cap=50, model=MODEL)
    assert [row["seeds_predicted"] for row in loose] == [2, 2], "never fewer than planned"


def test_a_prototype_takes_the_most_seeds_any_of_its_variants_needs():
    cfg = config.load(ROOT / "configs" / "scalping.yaml")
    runs = sweep.expand(cfg)
    rng = np.random.default_rng(1)
    disks = {r.run_id: 0 for r in runs}
    for key in {sweep.point_key(r.params) for r in runs}:
        n = int(rng.integers(200, 3000))
        for r in runs:
            if sweep.point_key(r.params) == key:
                disks[r.run_id] = n
    rows = scatter.predict(runs, disks, dict.fromkeys(disks, 0.01), None, 0.02, cap=40, model=MODEL)
    pairs = replicates.pairs(r.params for r in runs)
    assert pairs, "the example has a prototype and variants"
    label = {sweep.point_key(r.params): scatter._label(r.swept) for r in runs}
    row_of = {row["point"]: row for row in rows}
    (proto,) = {a for a, _ in pairs}
    needed = []
    for _, variant in pairs:
        a, b = row_of[label[proto]], row_of[label[variant]]
        n = scatter.seeds_for_difference(a["sd_predicted"], b["sd_predicted"], 0.02, 40)
        assert b["seeds_predicted"] == max(n, cfg.sweep.replicates)
        needed.append(n)
    assert row_of[label[proto]]["seeds_predicted"] == max(max(needed), cfg.sweep.replicates)


def test_the_dry_run_prints_the_prediction_with_its_total(tmp_path):
    config_path = ROOT / "configs" / "scalping.yaml"
    result = invoke(
        "sweep", str(config_path), "--out", str(tmp_path / "c"), "--dry-run", "--set", "sweep.target_difference_ci=0.02"
    )
    assert result.exit_code == 0, result.output
    lines = result.output.splitlines()
    (head,) = [x for x in lines if x.startswith("prediction for sweep.target_difference_ci 0.02")]
    assert "walls" in head
    assert "(N / 1000)^-" in head
    (total,) = [x for x in lines if x.startswith("predicted: ")]
    runs = int(total.split()[1])
    assert runs >= 5 * config.load(config_path).sweep.replicates
    assert not (tmp_path / "c").exists(), "a dry run writes nothing"
    plain = invoke("sweep", str(config_path), "--out", str(tmp_path / "c"), "--dry-run")
    assert "prediction for" not in plain.output, "no target, no prediction"


def test_the_goodness_of_fit_tells_a_power_law_from_a_kink():
    """Rows on one power law fit (p_fit not small); rows with a kink (sd flat from 1,000 disks on, 40 seeds a size)
    do not."""
    sizes, seeds = np.array([400, 1000, 2000, 4000, 10000]), np.full(5, 40)
    on_law = scatter.fit(sizes, seeds, 0.01 * (sizes / 1000.0) ** -0.5)
    assert on_law["deviance"] == pytest.approx(0.0, abs=1e-8)
    assert on_law["p_fit"] > 0.99
    kinked = scatter.fit(sizes, seeds, np.array([0.03, 0.01, 0.01, 0.01, 0.01]))
    assert kinked["p_fit"] < 0.01
