"""sweep.target_ci: seeds added per point until its interval (with seed scatter) reaches the target."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from granscalp import config, replicates, sweep

from .conftest import SHORT, TINY, copy_packings, invoke, sweep_summary


def test_seeds_needed_is_the_smallest_count_whose_t_interval_fits():
    sd, target = 0.01, 0.008
    n = replicates.seeds_needed(sd, target, cap=50)
    assert stats.t.ppf(0.975, n - 1) * sd / np.sqrt(n) <= target
    assert stats.t.ppf(0.975, n - 2) * sd / np.sqrt(n - 1) > target
    assert replicates.seeds_needed(1.0, 1e-6, cap=7) == 7


def test_a_point_grows_only_when_finished_and_above_target_and_never_past_the_cap():
    wide = [0.26, 0.30]  # sd 0.028: the 95 % half-width is 0.25
    assert replicates.next_count(2, 1, wide, 0.01, 8) == 2, "runs still to finish: wait"
    assert replicates.next_count(2, 2, [0.270, 0.2701], 0.01, 8) == 2, "target met: no more seeds"
    assert replicates.next_count(2, 2, wide, 0.01, 8) == 4, "at most twice as many per round"
    assert replicates.next_count(4, 4, wide * 2, 0.01, 6) == 6, "capped at max_replicates"
    assert replicates.next_count(6, 6, wide * 3, 0.01, 6) == 6
    assert replicates.next_count(2, 2, [0.27], 0.01, 8) == 3, "a failed seed is replaced: two must complete"
    sd = np.std(wide * 2, ddof=1)
    near = replicates.seeds_needed(sd, 0.03, 50)
    assert replicates.next_count(4, 4, wide * 2, 0.03, 50) == min(8, near)


def test_expansion_gives_planned_points_their_extra_seeds_only():
    cfg = config.load(TINY, ["sweep.replicates=2", "sweep.target_ci=0.01"])
    base = sweep.expand(cfg)
    assert len(base) == 4
    first = sweep.point_key(base[0].params)
    grown = sweep.expand(cfg, {first: 5})
    seeds = pd.Series([r.params["sample"]["seed"] for r in grown], index=[sweep.point_key(r.params) for r in grown])
    assert sorted(seeds[first]) == [1, 2, 3, 4, 5]
    assert len(grown) == 7
    assert {r.run_id for r in base} <= {r.run_id for r in grown}, "the seeds already planned keep their ids"


@pytest.mark.parametrize(
    ("overrides", "message"),
    [
        (["sweep.target_ci=0.01"], "sweep.replicates: expected at least 2 with sweep.target_ci"),
        (["sweep.target_ci=0.01", "sweep.replicates=3", "sweep.max_replicates=2"], "sweep.max_replicates: expected"),
        (["sweep.target_ci=-1", "sweep.replicates=2"], "sweep.target_ci: expected a number > 0"),
    ],
)
def test_bad_replicate_settings_are_refused_in_one_line(overrides, message):
    with pytest.raises(config.ConfigError, match=message.replace("(", r"\(")):
        config.load(TINY, overrides)


@pytest.mark.slow
def test_a_point_above_its_target_gets_seeds_until_the_cap_and_a_rerun_adds_none(tmp_path, yade_available):
    out = tmp_path / "c"
    args = [*SHORT, "--set", "sweep.grid.s=[0.5]", "--set", "sample.n_particles=100", "--jobs", "2"]
    # The seed scatter of (q/p)* over so short a shear is far above 1e-4: the point grows 2 -> 4 -> 5 (cap).
    target = ["--set", "sweep.replicates=2", "--set", "sweep.target_ci=1e-4", "--set", "sweep.max_replicates=5"]
    table = sweep_summary(out, *args, *target)
    assert (table["status"] == "completed").all()
    assert sorted(table["seed"]) == [1, 2, 3, 4, 5]
    result = invoke("summary", str(out), "--by", "point", "--format", "csv")
    assert result.exit_code == 0, result.output
    row = pd.read_csv(out / "points.csv").iloc[0]
    assert row["n_replicates"] == 5
    assert row["qp_star_ci95"] > 1e-4
    assert not bool(row["target_met"])
    sd = table["qp_star"].std(ddof=1)
    assert row["qp_star_ci95"] == pytest.approx(stats.t.ppf(0.975, 4) * sd / np.sqrt(5))
    mtimes = {p: p.stat().st_mtime_ns for p in out.glob("*/result.h5")}
    again = invoke("sweep", str(TINY), "--out", str(out), *args, *target)
    assert again.exit_code == 0, again.output
    assert "more seeds" not in again.output
    assert {p: p.stat().st_mtime_ns for p in out.glob("*/result.h5")} == mtimes, "nothing re-ran"
    # A target the two first seeds already meet adds nothing.
    loose = tmp_path / "loose"
    copy_packings(out, loose)  # the same seeds' packings: the loose campaign only shears
    table = sweep_summary(loose, *args, "--set", "sweep.replicates=2", "--set", "sweep.target_ci=1.0")
    assert sorted(table["seed"]) == [1, 2]
    assert bool(pd.read_csv(loose / "points.csv").iloc[0]["target_met"])


def test_the_welch_half_width_is_scipy_s():
    a, b = [0.30, 0.32, 0.31, 0.35], [0.28, 0.27, 0.33]
    test = stats.ttest_ind(b, a, equal_var=False)
    se = (np.mean(b) - np.mean(a)) / test.statistic
    assert replicates.welch_half_width(a, b) == pytest.approx(stats.t.ppf(0.975, test.df) * se, rel=1e-9)


def test_a_pair_grows_together_to_the_smallest_counts_that_would_meet_its_tolerance():
    proto = {"planned": 3, "finished": 3, "values": [0.30, 0.32, 0.31]}
    variant = {"planned": 3, "finished": 3, "values": [0.28, 0.27, 0.29]}
    half = replicates.welch_half_width(proto["values"], variant["values"])
    assert replicates.pair_counts(proto, variant, half * 1.01, 20) == (3, 3), "met: no seed"
    n_p, n_v = replicates.pair_counts(proto, variant, half * 0.8, 20)
    assert n_p == n_v > 3, "both sides grow by the same count"
    assert n_p <= 6, "at most doubling"
    # The smallest such counts: one fewer would not fit, with the scatter measured so far.
    assert replicates.welch_half_width(proto["values"], variant["values"], n_p, n_v) <= half * 0.8
    assert replicates.welch_half_width(proto["values"], variant["values"], n_p - 1, n_v - 1) > half * 0.8
    assert replicates.pair_counts(proto, variant, 1e-9, 20) == (6, 6), "far off: doubled, no more in one round"
    assert replicates.pair_counts(proto, variant, 1e-9, 4) == (4, 4), "never above the cap"
    assert replicates.pair_counts(proto, variant, 1e-9, 3) == (3, 3), "at the cap: nothing more"
    running = {**variant, "finished": 2}
    assert replicates.pair_counts(proto, running, 1e-9, 20) == (3, 3), "a point with runs to finish waits"
    lone = {"planned": 2, "finished": 2, "values": [0.3]}  # one seed failed: a second completed one first
    assert replicates.pair_counts(proto, lone, 1e-9, 20) == (3, 3)
