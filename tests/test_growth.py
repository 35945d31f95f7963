"""Compaction by growth (``compaction.method: growth``): the disks grown between fixed walls to p, scaled back to
their sampled sizes, finished by the servo; its guards, its tasks, its checkpoints (real engine)."""

from __future__ import annotations

import json
import signal

import numpy as np
import pandas as pd
import pytest

from granscalp import state, store

from .conftest import engine_info, frozen_when, shared
from .test_checkpoints import FIRST_ROW_GAP, STRESSES, compacting, sealed_in, series, start, stop, sweep

# One worker runs the module (its fixture is made there); the checkpoint helpers' scene: 200 disks, s = 0.5.
pytestmark = [pytest.mark.slow, pytest.mark.xdist_group("growth")]
BRIEF = ("--set", "loading.axial_strain=0.01", "--set", "loading.steady_state_start=0.005")
GROWTH = ("--set", "compaction.method=growth")


@pytest.fixture(scope="module")
def methods(tmp_path_factory, yade_available):
    """The same disks compacted by the servo and by growth, without periodic checkpoints: the campaign folder."""

    def make(folder):
        done = sweep(
            folder,
            "--set",
            "sweep.grid={s: [0.5], compaction.method: [servo, growth]}",
            "--set",
            "execution.checkpoint_minutes=null",
            *BRIEF,
        )
        assert done.returncode == 0, done.stderr

    return shared(tmp_path_factory, "growth_methods", make)


def run_of(folder, method):
    (run_dir,) = [p.parent for p in folder.glob(f"*method{method}*/result.h5")]
    return run_dir


def test_growth_compacts_the_sampled_disks_to_p_without_the_servos_overshoot(methods):
    table = pd.read_csv(methods / "summary.csv").set_index("compaction.method")
    assert (table["status"] == "completed").all(), table["status"]
    servo, growth = table.loc["servo"], table.loc["growth"]
    print(
        f"overshoot of the contacts' stress: servo {servo['compaction_overshoot']:+.3f}, "
        f"growth {growth['compaction_overshoot']:+.3f}; phi {servo['solid_fraction_compacted']:.4f} against "
        f"{growth['solid_fraction_compacted']:.4f}; steps {servo['compaction_steps']} against "
        f"{growth['compaction_steps']}"
    )
    # Measured at these 200 disks (2026-12-22): servo +3.08 (the walls arrive at speed), growth +0.09 (+0.12 at 0.1).
    assert growth["compaction_overshoot"] < 0.5
    assert servo["compaction_overshoot"] > 4 * growth["compaction_overshoot"]
    assert growth["solid_fraction_compacted"] == pytest.approx(servo["solid_fraction_compacted"], abs=0.01)
    run_dir = run_of(methods, "growth")
    info = engine_info(run_dir)
    grown = info["preparation"]["growth"]
    assert grown["factor"] > 1.05, grown  # the placement is loose (solid fraction 0.5): the disks grew
    assert grown["radius_rel_error"] < 1e-12, grown
    # The packing holds the sampled disks: the compacted snapshot's radii are the engine input's diameters / 2.
    params = json.loads((run_dir / "params.json").read_text())
    snapshot = store.read_snapshot_h5(run_dir / state.RESULT_FILE, "0000")
    radii = np.sort(snapshot["bodies"]["r"].to_numpy())
    np.testing.assert_allclose(radii, np.sort(0.5 * np.asarray(params["diameters"])), rtol=1e-12, atol=0)
    # The growth ran at every controller call while the disks grew, then the servo's check took over; the guards
    # and the series ran in the stage.
    runs = info["task_runs"]["compaction"]
    assert runs["growth"] == grown["calls"] + 1, runs  # the last call ends the growth
    for task in ("compaction", "guards", "history"):
        assert runs[task] >= 1, runs
    assert "growth" not in info["task_runs"]["shear"]
    # The walls stood still while the disks grew, then closed by the factor the disks are scaled back by.
    rows = series(run_dir, "compaction")
    box = store.read_table(run_dir / state.RESULT_FILE, "history").set_index("step")
    box = box[box["stage"] == "compaction"]
    during = box[box["stage_step"] < grown["steps"]]
    assert len(during) > 10
    for wall in ("x_left", "x_right", "y_bottom", "y_top"):
        assert (during[wall] == during[wall].iloc[0]).all(), wall
    first_after = box[box["stage_step"] >= grown["steps"]].iloc[0]
    width = during["x_right"].iloc[0] - during["x_left"].iloc[0]
    assert first_after["x_right"] - first_after["x_left"] == pytest.approx(width / grown["factor"], rel=1e-3)
    # ...and the servo ended it at p: the compaction's last row.
    assert rows["p"].iloc[-1] == pytest.approx(params["loading"]["confining_pressure"], rel=0.02)


def test_a_guard_trips_while_the_disks_grow(tmp_path, yade_available):
    out = tmp_path / "c"
    done = sweep(out, *GROWTH, *BRIEF, "--set", "guards.max_overlap=1e-9")
    assert done.returncode == 1, done.stderr
    (run_dir,) = [p.parent for p in out.glob("*/status.json")]
    guard = state.read_status(run_dir)["guard"]
    assert (guard["guard"], guard["stage"], guard.get("growing")) == ("overlap", "compaction", True), guard


def test_kill_9_while_the_disks_grow_resumes_the_growth_with_its_factor(tmp_path, methods):
    """A checkpoint taken while the disks grow holds the grown factor: the resumed run scales back to the sampled
    sizes (a factor lost at the restart would leave every radius off by the growth before it), and its series is
    the uninterrupted run's up to the restart, bit for bit."""
    out = tmp_path / "c"

    def growing(run_dir):
        found = compacting(run_dir) and sealed_in("compaction")(run_dir)
        return found if found and found["growth_active"] and found["growth_factor"] > 1.01 else None

    proc = start(out, *GROWTH, *BRIEF)
    run_dir, pid, found = frozen_when(proc, out, growing, what="a compaction checkpoint while the disks grow")
    stop(proc, pid, signal.SIGKILL)
    assert state.read_status(run_dir)["status"] == "interrupted"
    resumed = sweep(out, *GROWTH, *BRIEF)
    assert resumed.returncode == 0, resumed.stderr
    info = engine_info(run_dir)
    (restart,) = info["restarts"]
    assert (restart["stage"], restart["step"]) == ("compaction", found["step"])
    grown = info["preparation"]["growth"]
    assert grown["steps"] > found["step"] - found["growth_start"]
    assert grown["factor"] > found["growth_factor"]
    assert grown["radius_rel_error"] < 1e-12, grown
    ours, theirs = series(run_dir, "compaction"), series(run_of(methods, "growth"), "compaction")
    steps = ours.index.to_numpy()
    before = steps[steps <= restart["step"]]
    assert len(before) > 10
    pd.testing.assert_frame_equal(
        ours.loc[before, ["time", *STRESSES]], theirs.loc[before, ["time", *STRESSES]], rtol=0, atol=0
    )
    after = steps[steps > restart["step"]][:1]
    gap = (ours.loc[after, STRESSES] - theirs.loc[after, STRESSES]).abs().div(theirs.loc[after, "p"], axis=0)
    assert gap.to_numpy().max() <= FIRST_ROW_GAP, gap


def test_a_growth_that_does_not_reach_p_in_max_steps_fails_saying_so(tmp_path, yade_available):
    out = tmp_path / "c"
    done = sweep(out, *GROWTH, *BRIEF, "--set", "compaction.max_steps=2000")
    assert done.returncode == 1, done.stderr
    (run_dir,) = [p.parent for p in out.glob("*/status.json")]
    assert state.read_status(run_dir)["status"] == "failed"
    log = (run_dir / "engine.log").read_text()
    assert "compaction did not converge in 2001 steps: still growing" in log, log[-2000:]
