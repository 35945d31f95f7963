"""Runs that stop at the accuracy asked for (real engine, tiny scenes).

The 20-seed study of whether point and run intervals cover the pooled mean is a measurement, not a promise of the
code (the point interval's formula is tested in test_points.py): it is `python -m benchmarks.coverage`."""

from __future__ import annotations

import json

import numpy as np
import pytest
from emcee.autocorr import integrated_time

from granscalp import store

from .conftest import sweep_summary

pytestmark = pytest.mark.slow

SCENE = [
    "--set",
    "sweep.grid.s=[0.5]",
    "--set",
    "sample.n_particles=200",
    "--set",
    "loading.export_interval=0.02",
]


def _target(out):
    (info,) = [json.loads(p.read_text()) for p in out.glob("*/engine.json")]
    return info["target"]


def test_a_run_with_a_reachable_target_stops_early_and_reports_what_it_achieved(tmp_path):
    out = tmp_path / "c"
    table = sweep_summary(
        out,
        *SCENE,
        "--set",
        "loading.axial_strain=0.4",
        "--set",
        "loading.steady_state_start=0.1",
        "--set",
        "loading.target_ci=0.04",
        "--set",
        "loading.min_independent_samples=10",
    )
    row = table.iloc[0]
    assert row["status"] == "completed"
    assert bool(row["target_met"])
    assert row["strain_reached"] < 0.4 / 2, "stopped well before axial_strain"
    assert row["qp_star_ci95"] <= 0.04
    assert row["qp_star_n_eff"] >= 10
    target = _target(out)
    # The engine stopped on the very interval the host reports (same rows, same estimator).
    assert target["checks"][-1]["half_width"] == pytest.approx(row["qp_star_ci95"], rel=1e-9)
    lengths = [c["rows"] for c in target["checks"]]
    assert all(b >= 1.4 * a for a, b in zip(lengths, lengths[1:])), lengths  # checks ever more rarely
    # The reported interval, recomputed here from what the run wrote (result.h5's dense series): q/p of the
    # contact stress over the shear rows from steady_state_start, 1.96 std sqrt(tau / n) with emcee's tau
    # (226 rows, tau 22 rows, half-width 0.0171 measured: equal to rounding).
    (run_dir,) = [p.parent for p in out.glob("*/result.h5")]
    history = store.read_table(run_dir / "result.h5", "history")
    window = history[(history["stage"].astype(str) == "shear") & (history["strain"] >= 0.1 - 1e-9)]
    sxx, syy, sxy = (window[k].to_numpy() for k in ("sxx", "syy", "sxy"))
    qp = np.hypot((sxx - syy) / 2, sxy) / ((sxx + syy) / 2)
    tau = max(1.0, integrated_time(qp, c=5, tol=0, quiet=True)[0])
    assert row["qp_star"] == pytest.approx(qp.mean(), rel=1e-9)
    assert row["qp_star_ci95"] == pytest.approx(1.96 * qp.std(ddof=1) * np.sqrt(tau / qp.size), rel=1e-9)
    assert row["qp_star_n_eff"] == pytest.approx(qp.size / tau, rel=1e-9)
    assert row["strain_reached"] == pytest.approx(window["strain"].max(), rel=1e-9)  # the last row written


def test_an_unreachable_target_runs_to_the_end_and_says_so(tmp_path):
    out = tmp_path / "c"
    table = sweep_summary(
        out,
        *SCENE,
        "--set",
        "loading.axial_strain=0.06",
        "--set",
        "loading.steady_state_start=0.02",
        "--set",
        "loading.target_ci=0.0001",
        "--set",
        "loading.min_independent_samples=5",
    )
    row = table.iloc[0]
    assert row["status"] == "completed"
    assert not bool(row["target_met"])
    assert row["strain_reached"] >= 0.06
    assert row["qp_star_ci95"] > 0.0001
    assert len(_target(out)["checks"]) >= 2
