"""The shear stage is not blind: every periodic task runs in every stage, exports are the forces the law
applied (checked against YADE's own force container), and the dense series is the reduction's stress.

One small campaign (real engine) serves most tests: a friction sweep of two runs sharing one packing
(one run makes it, the other reuses it), with a deposition stage, so all three stepping stages and
both packing paths are present.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from granscalp import reduce, state, store

from .conftest import SHORT, shared, sweep_summary

# One worker runs the module: its shared fixture is made there, and no other worker waits idle for it.
pytestmark = [pytest.mark.slow, pytest.mark.xdist_group("shear")]

HISTORY_PERIOD = 100
GUARD_PERIOD = 500
COMPACTION_CHECK = 500


@pytest.fixture(scope="module")
def friction_sweep(tmp_path_factory, yade_available):
    def make(folder: Path) -> None:
        table = sweep_summary(
            folder / "c",
            *SHORT,
            "--set",
            "sweep.grid={s: [0.5], material.friction: [0.4, 0.3]}",
            "--set",
            "compaction.deposition_steps=1500",
            "--set",
            "effects.energy_tracking=true",
            "--set",
            f"engine.history_period={HISTORY_PERIOD}",
            "--set",
            f"guards.check_period={GUARD_PERIOD}",
            "--set",
            f"compaction.check_period={COMPACTION_CHECK}",
            "--jobs",
            "1",
        )
        assert (table["status"] == "completed").all(), table

    out = shared(tmp_path_factory, "shear", make) / "c"
    return out, pd.read_csv(out / "summary.csv")


def _runs(out):
    return sorted(p.parent for p in out.glob("*/result.h5"))


def _expected_count(steps: int, period: int) -> int:
    """Task runs in a stage of ``steps`` steps: at its first controller call, then every ``period`` steps."""
    return steps // period + 1


def test_both_packing_paths_are_exercised(friction_sweep):
    out, _ = friction_sweep
    sources = sorted(json.loads((r / "engine.json").read_text())["packing"] for r in _runs(out))
    assert sources == ["made", "reused"]


def test_each_periodic_task_runs_in_every_stage(friction_sweep):
    """Guards, history (and the energy record with it) and the compaction check ran in the stage they belong
    to, as often as its steps imply."""
    out, _ = friction_sweep
    for run_dir in _runs(out):
        info = json.loads((run_dir / "engine.json").read_text())
        runs = info["task_runs"]
        history = store.read_table(run_dir / "result.h5", "history")
        steps = {
            "deposition": info["preparation"]["deposition"]["steps"],
            "compaction": info["preparation"]["compaction_steps"],
            "shear": info["shear_steps"],
        }
        assert set(runs) == set(steps), runs
        for stage, n_steps in steps.items():
            rows = int((history["stage"] == stage).sum())
            assert rows == runs[stage]["history"], (run_dir.name, stage)
            assert abs(rows - _expected_count(n_steps, HISTORY_PERIOD)) <= 1, (run_dir.name, stage, rows, n_steps)
            guards = runs[stage]["guards"]
            assert abs(guards - _expected_count(n_steps, GUARD_PERIOD)) <= 1, (run_dir.name, stage, guards, n_steps)
            # Steps counted from the stage's start: the stage_step column starts near 0 and ends near n_steps.
            stage_steps = history.loc[history["stage"] == stage, "stage_step"]
            assert stage_steps.min() <= 10
            assert n_steps - HISTORY_PERIOD <= stage_steps.max() <= n_steps
        energy = store.read_table(run_dir / "result.h5", "energy")
        assert energy.groupby("stage").size().to_dict() == history.groupby("stage").size().to_dict()
        assert (energy.loc[energy["stage"] == "shear", "elastPotential"] > 0).all()
        checks = runs["compaction"]["compaction"]
        assert abs(checks - _expected_count(steps["compaction"], COMPACTION_CHECK)) <= 1


def test_exported_forces_balance_yade_on_every_wall_and_grain(friction_sweep):
    """At every snapshot: the exported contact forces summed on each wall equal YADE's force on that wall,
    and summed on each grain equal YADE's total force on the grain (no gravity), to 1e-9."""
    out, _ = friction_sweep
    checked = 0
    for run_dir in _runs(out):
        for snap in store.read_snapshots(run_dir):
            c, walls, bodies = snap["contacts"], snap["walls"], snap["bodies"]
            scale = float(np.abs(c["fn"]).mean())
            for wid, name, axis in ((0, "left", "fx"), (1, "right", "fx"), (2, "bottom", "fy"), (3, "top", "fy")):
                summed = c.loc[c["id2"] == wid, axis].sum() - c.loc[c["id1"] == wid, axis].sum()
                assert summed == pytest.approx(walls[f"f_{name}"], rel=1e-9, abs=1e-9 * scale), (snap["index"], name)
            ids = bodies["id"].to_numpy()
            for axis in ("fx", "fy"):
                on_body = pd.Series(0.0, index=ids)
                on_body = on_body.add(c.groupby("id2")[axis].sum(), fill_value=0.0)
                on_body = on_body.sub(c.groupby("id1")[axis].sum(), fill_value=0.0)
                residual = on_body.reindex(ids).to_numpy() - bodies[axis].to_numpy()
                assert np.abs(residual).max() < 1e-9 * scale, (snap["index"], axis, np.abs(residual).max() / scale)
            checked += 1
    assert checked >= 10


def test_exported_forces_obey_coulomb_and_include_tension(friction_sweep):
    """|f_t| <= mu |f_n| on every contact (the law caps the shear force with |normalForce|, tensile ones too);
    frictionless walls carry no tangential force; some contacts are tensile (the dashpot pulls), so the
    fabric's compressive-contact filter is not vacuous."""
    out, _ = friction_sweep
    tensile = 0
    for run_dir in _runs(out):
        attrs = store.read_attrs(run_dir / "result.h5")
        mu = attrs["params"]["material"]["friction"]
        for snap in store.read_snapshots(run_dir):
            c = snap["contacts"]
            grains, walls = c[c["wall"] == 0], c[c["wall"] == 1]
            limit = (mu if snap["stage"] == "shear" else 0.0) * np.abs(grains["fn"])
            assert (np.abs(grains["ft"]) <= limit * (1 + 1e-9) + 1e-12 * np.abs(grains["fn"]).mean()).all()
            assert (np.abs(walls["ft"]) <= 1e-12 * np.abs(walls["fn"]).max()).all()
            tensile += int((c["fn"] < 0).sum())
    assert tensile > 0


def test_the_dense_series_is_the_reduction_of_the_exported_contacts(friction_sweep):
    """The engine's C++ stress (getStress with wall levers moved to the contact points) equals the host's
    reduction of the exported contacts at every snapshot, to 1e-9 of p."""
    out, _ = friction_sweep
    for run_dir in _runs(out):
        for snap in store.read_snapshots(run_dir):
            row = reduce.snapshot_row(snap)
            engine = snap["stress_yade"]
            for k, name in enumerate(("sxx", "syy", "sxy")):
                assert engine[k] == pytest.approx(row[name], abs=1e-9 * row["p"]), (snap["index"], name)


def _first_autocorrelation_peak(history: pd.DataFrame, start_strain: float) -> float:
    """The breathing period (steps) estimated apart from the reduction: the lag of the first peak of the
    autocorrelation of the driven walls' force (detrended) over the steady window of the dense series."""
    from scipy.signal import find_peaks

    rows = history[(history["stage"].astype(str) == "shear") & (history["strain"] >= start_strain)]
    steps = rows["step"].to_numpy(dtype=float)
    force = (rows["f_top"] - rows["f_bottom"]).to_numpy()
    x = force / force.mean() - 1.0
    x = x - np.polyval(np.polyfit(steps - steps[0], x, 1), steps - steps[0])
    acf = np.correlate(x, x, "full")[x.size - 1 :]
    peaks, _ = find_peaks(acf)
    return float(peaks[0] * np.median(np.diff(steps)))


def test_time_averaged_wall_and_contact_stresses_agree(friction_sweep):
    """Averaged over the same rows of the dense series (many breathing periods), boundary and contact
    stresses agree on the normal components; the instantaneous gap is larger and reported apart."""
    out, table = friction_sweep
    assert (table["p_gap_steady"].abs() < 0.02).all(), table["p_gap_steady"]
    assert (table["sxx_gap_steady"].abs() < 0.03).all(), table["sxx_gap_steady"]
    assert (table["syy_gap_steady"].abs() < 0.03).all(), table["syy_gap_steady"]
    assert (table["stress_gap_rms"] >= table["p_gap_steady"].abs()).all()
    # The wave's period: 740 and 673 steps measured (mu = 0.4, 0.3); the autocorrelation of the driven walls'
    # force peaks first at 800 and 700 steps (8 % and 4 % apart): 25 % asserted.  The dense series samples it
    # every HISTORY_PERIOD steps (7.4 and 6.7 rows a period).
    start = float(dict(item.split("=", 1) for item in SHORT[1::2])["loading.steady_state_start"])
    for _, row in table.iterrows():
        history = store.read_table(out / row["run_id"] / "result.h5", "history")
        assert row["wave_period_steps"] == pytest.approx(_first_autocorrelation_peak(history, start), rel=0.25)
        assert row["series_points_per_period"] == pytest.approx(row["wave_period_steps"] / HISTORY_PERIOD, rel=1e-9)


def test_a_failure_that_arises_only_in_shear_is_caught_in_shear(tmp_path):
    """Shear at I = 0.3 (refusal lifted) outruns the lateral walls: the lateral stress reaches ~15 p within
    a few hundred steps; the guard (checked every 10 steps here, 3 checks of patience) must stop it in the
    shear stage, with the history up to the trip kept."""
    out = tmp_path / "c"
    table = sweep_summary(
        out,
        *SHORT,
        "--set",
        "sweep.grid.s=[0.5]",
        "--set",
        "sample.n_particles=200",
        "--set",
        "loading.inertial_number=0.3",
        "--set",
        "guards.max_inertial_number=1",
        "--set",
        "guards.check_period=10",
        "--set",
        "guards.lateral_stress_patience=3",
        "--set",
        "loading.axial_strain=0.05",
        expect=1,
    )
    assert table["status"].tolist() == ["unstable"]
    run_dir = out / table["run_id"][0]
    guard = state.read_status(run_dir)["guard"]
    assert guard["stage"] == "shear", guard
    assert guard["guard"] == "lateral_stress", guard
    assert guard["strain"] > 0
    history = store.read_table(run_dir / "result.h5", "history")
    assert (history["stage"] == "shear").sum() >= 1
    assert math.isfinite(guard["step"])
