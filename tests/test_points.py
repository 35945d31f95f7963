"""Points: runs that differ only in their seed, pooled with seed-to-seed scatter."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from granscalp import points

from .conftest import SHORT, invoke, sweep_summary


def test_intervals_use_the_between_seed_scatter_or_say_they_could_not():
    runs = pd.DataFrame(
        {
            "run_id": ["a1", "a2", "a3", "b1"],
            "qp_star": [0.27, 0.29, 0.28, 0.30],
            "qp_star_sem": [0.001, 0.001, 0.001, 0.004],
            "wall_time_s": [10.0, 11.0, 12.0, 5.0],
        }
    )
    keys = pd.Series(["A", "A", "A", "B"])
    table = points.aggregate(runs, keys, {"A": {"s": 0.2}, "B": {"s": 0.5}}).set_index("point")
    a, b = table.loc["A"], table.loc["B"]
    assert a["n_replicates"] == 3
    assert a["qp_star"] == pytest.approx(0.28)
    assert a["qp_star_sd_seeds"] == pytest.approx(0.01)
    # The seed scatter (0.01) dominates the runs' own errors (0.001): the interval is the t interval of it.
    assert a["qp_star_ci95"] == pytest.approx(stats.t.ppf(0.975, 2) * 0.01 / np.sqrt(3))
    assert a["cpu_time_s"] == pytest.approx(33.0)
    assert bool(a["seed_scatter"])
    assert b["qp_star_ci95"] == pytest.approx(1.96 * 0.004)
    assert not bool(b["seed_scatter"])


@pytest.mark.slow
def test_summary_by_point_pools_replicates(tmp_path, yade_available):
    out = tmp_path / "c"
    runs = sweep_summary(
        out,
        *SHORT,
        "--set",
        "sweep.grid.s=[0.5]",
        "--set",
        "sweep.replicates=3",
        "--set",
        "sample.n_particles=100",
        "--jobs",
        "2",
    )  # pooling needs no size
    assert (runs["status"] == "completed").all()
    assert sorted(runs["seed"]) == [1, 2, 3]
    result = invoke("summary", str(out), "--by", "point", "--format", "csv")
    assert result.exit_code == 0, result.output
    table = pd.read_csv(out / "points.csv")
    assert len(table) == 1
    row = table.iloc[0]
    assert row["n_replicates"] == 3
    assert row["qp_star"] == pytest.approx(runs["qp_star"].mean())
    sd = runs["qp_star"].std(ddof=1)
    assert row["qp_star_ci95"] == pytest.approx(stats.t.ppf(0.975, 2) * sd / np.sqrt(3))
    assert row["cpu_time_s"] == pytest.approx(runs["wall_time_s"].sum())
