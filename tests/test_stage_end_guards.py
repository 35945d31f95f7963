"""The guards run on the final state of every stage, so nothing ends completed in a state they would refuse
(real engine, 200 disks)."""

from __future__ import annotations

import json

import numpy as np
import pytest
from granscalp.yade_scripts import contract, schedule

from granscalp import state

from .conftest import SHORT, sweep_summary

pytestmark = pytest.mark.slow

SCENE = ["--set", "sweep.grid.s=[0.5]", "--set", "sample.n_particles=200"]


def _task_runs(run_dir) -> dict:
    """Each stage's task counts as the engine last wrote them (history.npz is written on a trip too)."""
    with np.load(run_dir / contract.HISTORY_FILE) as z:
        return json.loads(str(z["meta"]))["task_runs"]


#: A 200-disk shear at I = 0.8, the quasi-static refusal lifted: a few tens of steps, one periodic guard
#: check (at its first call), and a final state with a lateral stress of tens of p.
VIOLENT = [*SCENE, "--set", "guards.max_inertial_number=1", "--set", "loading.inertial_number=0.8"]


def _violent(out, *extra):
    table = sweep_summary(out, *VIOLENT, *extra, expect=1)
    assert table["status"].tolist() == ["unstable"]
    run_dir = out / table["run_id"][0]
    guard = state.read_status(run_dir)["guard"]
    assert guard == json.loads((run_dir / contract.GUARD_FILE).read_text())
    assert guard["stage"] == "shear", guard
    assert guard["check"] == "stage_end", guard
    runs = _task_runs(run_dir)
    assert runs["shear"][schedule.END_GUARDS] == 1
    assert runs["shear"]["guards"] < 10, runs
    return guard


def test_a_shear_too_short_for_any_periodic_guard_ends_unstable(tmp_path):
    """No periodic check sees the state the shear ends in: the check of its final state trips."""
    _violent(tmp_path / "c")


def test_a_short_stage_cannot_escape_the_lateral_stress_patience(tmp_path):
    """With the overlap guard lifted, the lateral stress trips at the shear's end although it was off for
    fewer checks than its patience: the stage had fewer than patience + 1 checks."""
    guard = _violent(tmp_path / "c", "--set", "guards.max_overlap=1")
    assert guard["guard"] == "lateral_stress", guard
    values = guard["values"]
    assert abs(values["lateral_stress_Pa"] / values["confining_pressure_Pa"] - 1) > values["tolerance"]
    assert values["checks_off"] <= 10, "within the patience (10 checks) ..."
    assert values["checks_in_stage"] < 10 + 1, "... in a stage too short to serve it"


def test_a_normal_run_completes_with_the_end_check_run_in_every_stage(tmp_path):
    out = tmp_path / "c"
    table = sweep_summary(out, *SHORT, *SCENE, "--set", "compaction.deposition_steps=300")
    assert table["status"].tolist() == ["completed"]
    run_dir = out / table["run_id"][0]
    info = json.loads((run_dir / contract.ENGINE_FILE).read_text())
    runs = info["task_runs"]
    assert set(runs) == {"deposition", "compaction", "shear"}, runs
    for stage, counts in runs.items():
        assert counts[schedule.END_GUARDS] == 1, (stage, counts)
        assert counts["guards"] >= 1, (stage, counts)
    assert _task_runs(run_dir) == runs
    assert not (run_dir / contract.GUARD_FILE).exists()
