"""Checkpoints inside a run: a killed or signalled compaction or shear resumes where it stopped (real engine).

Where a test stops an engine at a checkpoint, it freezes the engine (SIGSTOP), reads the run's folder as the
engine left it, and kills or signals it only once the folder shows what the test needs (a sealed checkpoint in
the stage, a snapshot after it): the restart point is then exactly the checkpoint the test saw, on a machine of
any speed.  A restart is checked deterministically against an uninterrupted run of the same packing: the dense
series and the snapshots up to the restart are that run's bit for bit, and right after it the stresses differ by
no more than the order in which reloaded contacts are summed (README, Checkpoints).
"""

from __future__ import annotations

import io
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from granscalp.yade_scripts import checkpoint, contract

from granscalp import campaign, config, engine, launcher, state, store
from granscalp import sweep as expansion

from .conftest import BRIEF_SHEAR, TINY, WAIT_S, copy_packings, engine_info, frozen_when, shared, snapshot_bytes
from .test_faults import alive, wait_for

# One worker runs the module: its shared fixture is made there, and no other worker waits idle for it.
pytestmark = [pytest.mark.slow, pytest.mark.xdist_group("checkpoints")]
# One run of 200 disks sheared to 2 % (about 6,500 steps; ten snapshots), a checkpoint every 0.3 s (several in the
# shear; the tests freeze the engine at the checkpoint they need, so they need no more).
SCENE = [
    "--set",
    "sweep.grid.s=[0.5]",
    "--set",
    "sample.n_particles=200",
    "--set",
    "loading.axial_strain=0.02",
    "--set",
    "loading.steady_state_start=0.01",
    "--set",
    "loading.export_interval=0.002",
    "--set",
    "execution.checkpoint_minutes=0.005",
]
STRESSES = ["sxx", "syy", "sxy", "wall_sxx", "wall_syy"]


def sweep(out: Path, *extra: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "granscalp", "sweep", str(TINY), "--out", str(out), *SCENE, *extra],
        capture_output=True,
        text=True,
        timeout=3600,
    )


def start(out: Path, *extra: str) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-m", "granscalp", "sweep", str(TINY), "--out", str(out), *SCENE, *extra],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


def snapshot_files(run_dir: Path) -> list[Path]:
    return sorted((run_dir / "snapshots").glob("snap_[0-9][0-9][0-9][0-9].npz"))


def snapshot_strains(run_dir: Path) -> list[float]:
    strains = []
    for path in snapshot_files(run_dir):
        with np.load(path) as z:
            strains.append(json.loads(str(z["meta"]))["strain"])
    return strains


def sealed_in(stage: str, snapshots_after: bool = False):
    """A condition for :func:`frozen_when`: the newest sealed checkpoint is of ``stage`` and the engine is still in
    it; with ``snapshots_after``, the engine has also exported a snapshot since that checkpoint (it is exported
    again after the restart, not twice)."""

    def condition(run_dir: Path):
        found = checkpoint.latest(str(run_dir))[1]
        if not found or found["stage"] != stage or engine.read_progress(run_dir).get("stage") != stage:
            return None
        if snapshots_after and len(snapshot_files(run_dir)) <= found["snapshot_index"]:
            return None
        return found

    return condition


def compacting(run_dir: Path):
    """A condition for :func:`frozen_when`: the engine is compacting (its packing not saved yet)."""
    if engine.read_progress(run_dir).get("stage") != "compaction":
        return None
    return not any((run_dir.parent / "packings").glob("*.yade.gz"))


def stop(proc: subprocess.Popen, pid: int, signum: int) -> None:
    """Send ``signum`` to the frozen engine ``pid``, let it go on, and wait for its sweep to end."""
    os.kill(pid, signum)
    os.kill(pid, signal.SIGCONT)
    proc.communicate(timeout=WAIT_S)


def series(run_dir: Path, stage: str) -> pd.DataFrame:
    table = store.read_table(run_dir / state.RESULT_FILE, "series")
    return table[table["stage"] == stage].set_index("step")


@pytest.fixture(scope="module")
def reference(tmp_path_factory, yade_available) -> Path:
    """The scene run without interruption (and without periodic checkpoints): its folder.  Its packing, copied
    into a test's campaign, makes the test's run shear the same packing (a reused packing gives the same bits as
    a fresh one: test_effects_yade)."""

    def make(folder: Path) -> None:
        done = sweep(folder, "--set", "execution.checkpoint_minutes=null")
        assert done.returncode == 0, done.stderr

    return shared(tmp_path_factory, "checkpoint_reference", make)


def reference_run(reference: Path) -> Path:
    (run_dir,) = [p.parent for p in reference.glob("*/result.h5")]
    return run_dir


FIRST_ROW_GAP = 1e-12
"""The resumed run's stresses against the uninterrupted run's in the first dense row after a restart, of p."""


def assert_resumed_as_uninterrupted(run_dir: Path, reference_dir: Path, stage: str, restart: dict, n_snapshots: int):
    """The restarted run against the uninterrupted one: up to the restart, the series of ``stage`` and the snapshots
    taken before it are the same bits; in the five rows after it, the time is the same.  The stresses part from
    the order in which reloaded contacts are summed, and chaos makes that grow from the restart on (measured: 1.3e-12
    of p on the top wall 240 steps after a restart in shear, 4e-12 after 1,000 steps, 1e-3 after 7,000, and the run a
    realization of its own).  The first row comes 1 to 50 steps after the restart, where the gap has been measured at
    <= 6e-15 of p in compaction, <= 2.4e-16 in the walls' shear and 1.3e-14 in the cell's (49 steps after; CI,
    2026-12-18, against the 1e-14 this bound had been, one draw of the walls'): it is held to 1e-12, the growth
    measured at 240 steps; the next four rows to 1e-9.  A state the resume got wrong (a tangential force or a
    velocity not restored) changes the stress in the first row by the forces it lost: one contact of the few
    hundred of these scenes, up to 0.4 of a normal force, is ~1e-3 of p, nine orders above the first bound."""
    ours, theirs = series(run_dir, stage), series(reference_dir, stage)
    steps = ours.index.to_numpy()
    assert steps[0] == theirs.index[0]
    assert steps[0] < restart["step"] < steps[-1]
    assert set(np.diff(steps)) == set(np.diff(theirs.index.to_numpy())), (
        "rows at the same intervals, none lost or twice"
    )
    before = steps[steps <= restart["step"]]
    pd.testing.assert_frame_equal(
        ours.loc[before, ["time", *STRESSES]], theirs.loc[before, ["time", *STRESSES]], rtol=0, atol=0
    )
    after = steps[steps > restart["step"]][:5]
    assert len(after) == 5
    assert (ours.loc[after, "time"] == theirs.loc[after, "time"]).all()
    gap = (ours.loc[after, STRESSES] - theirs.loc[after, STRESSES]).abs().div(theirs.loc[after, "p"], axis=0)
    assert gap.iloc[0].max() <= FIRST_ROW_GAP, gap
    assert gap.to_numpy().max() <= 1e-9, gap
    # Every snapshot once: the uninterrupted run's, those exported before the checkpoint bit for bit.
    a, b = snapshot_bytes(run_dir), snapshot_bytes(reference_dir)
    assert sorted(a) == sorted(b)
    assert len(a) == n_snapshots
    for name in sorted(a)[: restart["snapshot_index"]]:
        assert a[name] == b[name], name
    # The driven walls move at a set velocity, step for step: each export is taken at the same strain, to the bit
    # (measured: identical), though the grains' state after the restart is a realization of its own.
    strains = snapshot_strains(run_dir)
    assert np.all(np.diff(strains) > 0)
    assert strains == snapshot_strains(reference_dir)


def test_kill_9_mid_shear_resumes_from_the_checkpoint_as_the_uninterrupted_run(tmp_path, reference):
    reference_dir = reference_run(reference)
    out = tmp_path / "c"
    copy_packings(reference, out)
    proc = start(out)
    run_dir, pid, found = frozen_when(
        proc, out, sealed_in("shear", snapshots_after=True), what="a shear checkpoint and a snapshot after it"
    )
    assert len(snapshot_files(run_dir)) > found["snapshot_index"], "a snapshot the kill makes the run take again"
    stop(proc, pid, signal.SIGKILL)
    assert proc.returncode == 1, "the sweep reports the run as not completed"
    assert state.read_status(run_dir)["status"] == "interrupted"
    resumed = sweep(out)
    assert resumed.returncode == 0, resumed.stderr
    log = (run_dir / "engine.log").read_text()
    assert f"resuming from checkpoint {found['seq']:04d} in shear at step {found['step']}" in log
    info = engine_info(run_dir)
    assert info["packing"] == "reused"
    (restart,) = info["restarts"]
    assert (restart["checkpoint"], restart["stage"], restart["step"]) == (found["seq"], "shear", found["step"])
    assert restart["strain"] == pytest.approx(found["strain"], rel=1e-12)
    assert pd.read_csv(out / "summary.csv").iloc[0]["restarts"] == 1
    reference_info = engine_info(reference_dir)
    assert_resumed_as_uninterrupted(
        run_dir,
        reference_dir,
        "shear",
        dict(restart, snapshot_index=found["snapshot_index"]),
        reference_info["n_snapshots"],
    )
    assert not (run_dir / checkpoint.FOLDER).exists(), "a completed run keeps no checkpoint"


def test_a_signal_checkpoints_and_an_altered_checkpoint_is_passed_over(tmp_path, reference):
    out = tmp_path / "c"
    copy_packings(reference, out)
    proc = start(out)
    run_dir, pid, _ = frozen_when(
        proc,
        out,
        lambda d: len(checkpoint.sequence(str(d))) >= 2 and sealed_in("shear")(d),
        what="two shear checkpoints",
    )
    stop(proc, pid, signal.SIGTERM)  # what a scheduler sends: checkpoint now, stop, resumable
    wait_for(lambda: not alive(pid), timeout_s=WAIT_S, what="the engine to stop")
    st = state.read_status(run_dir)
    assert st["status"] == "interrupted"
    assert st["exit_code"] == contract.RESUMABLE
    assert "checkpointed" in st["reason"]
    # The newest two are kept, of the many written.
    newest, previous = checkpoint.sequence(str(run_dir))
    assert int(newest) == int(previous) + 1 >= 3
    assert json.loads((run_dir / checkpoint.FOLDER / newest / checkpoint.STATE).read_text())["reason"] == "signal"
    scene = run_dir / checkpoint.FOLDER / newest / "scene.yade.gz"
    data = bytearray(scene.read_bytes())
    data[len(data) // 2] ^= 0xFF  # one byte altered, the size kept: only the SHA-256 tells
    scene.write_bytes(bytes(data))
    resumed = sweep(out)
    assert resumed.returncode == 0, resumed.stderr
    log = (run_dir / "engine.log").read_text()
    assert f"checkpoint {newest}: scene.yade.gz does not match its SHA-256" in log
    assert f"resuming from checkpoint {previous}" in log
    (restart,) = engine_info(run_dir)["restarts"]
    assert restart["checkpoint"] == int(previous)


def killed_mid_shear(out: Path, reference: Path) -> tuple[Path, list[str]]:
    """A run of the scene killed (kill -9) after a shear checkpoint: its folder and its checkpoints, newest first."""
    copy_packings(reference, out)
    proc = start(out)
    run_dir, pid, _ = frozen_when(proc, out, sealed_in("shear"), what="a shear checkpoint")
    stop(proc, pid, signal.SIGKILL)
    names = checkpoint.sequence(str(run_dir))
    assert names
    return run_dir, names


def assert_started_again_as_uninterrupted(out: Path, run_dir: Path, reference: Path) -> str:
    """Resume ``out``; the run started again from its packing, so it is the uninterrupted run bit for bit (periodic
    checkpoints do not perturb a run).  Returns the engine's log."""
    resumed = sweep(out)
    assert resumed.returncode == 0, resumed.stderr
    log = (run_dir / "engine.log").read_text()
    assert "no usable checkpoint; starting the run again" in log
    assert engine_info(run_dir)["restarts"] == []
    assert snapshot_bytes(run_dir) == snapshot_bytes(reference_run(reference))
    pd.testing.assert_frame_equal(series(run_dir, "shear"), series(reference_run(reference), "shear"), check_exact=True)
    return log


def test_with_no_usable_checkpoint_the_run_starts_again_and_says_so(tmp_path, reference):
    out = tmp_path / "c"
    run_dir, names = killed_mid_shear(out, reference)
    newest, *older = names
    scene = run_dir / checkpoint.FOLDER / newest / "scene.yade.gz"
    scene.write_bytes(scene.read_bytes()[:1000])  # a torn write
    for name in older:
        (run_dir / checkpoint.FOLDER / name / checkpoint.STATE).write_text("{")
    log = assert_started_again_as_uninterrupted(out, run_dir, reference)
    assert f"checkpoint {newest}: scene.yade.gz has 1000 bytes" in log


def test_a_checkpoint_of_another_engine_version_is_passed_over(tmp_path, reference):
    out = tmp_path / "c"
    run_dir, names = killed_mid_shear(out, reference)
    for name in names:
        path = run_dir / checkpoint.FOLDER / name / checkpoint.STATE
        found = json.loads(path.read_text())
        del found["target_checks"]  # a controller attribute this engine version expects
        path.write_text(json.dumps(found))
    log = assert_started_again_as_uninterrupted(out, run_dir, reference)
    assert "written by another engine version" in log


def killed_and_resumed_in_compaction(out: Path, *extra: str, after_step: int = 0) -> tuple[Path, dict]:
    """Start the sweep, kill -9 its engine at a compaction checkpoint (the packing not made yet) of a step beyond
    ``after_step``, check that the run is interrupted, run the sweep again to its end: the run's folder and the
    checkpoint it resumed from."""

    def condition(run_dir: Path):
        found = compacting(run_dir) and sealed_in("compaction")(run_dir)
        return found if found and found["step"] > after_step else None

    proc = start(out, *extra)
    run_dir, pid, found = frozen_when(proc, out, condition, what=f"a compaction checkpoint after step {after_step}")
    stop(proc, pid, signal.SIGKILL)
    assert state.read_status(run_dir)["status"] == "interrupted"
    resumed = sweep(out, *extra)
    assert resumed.returncode == 0, resumed.stderr
    return run_dir, found


def test_kill_9_mid_compaction_resumes_the_compaction_where_it_stopped(tmp_path, reference):
    """A restart in compaction carries the scene and series over; its (q/p)* is not compared with the
    uninterrupted run's: the rest of the compaction makes another packing (README, Checkpoints)."""
    out = tmp_path / "c"
    run_dir, found = killed_and_resumed_in_compaction(out, *BRIEF_SHEAR)
    log = (run_dir / "engine.log").read_text()
    info = engine_info(run_dir)
    (restart,) = info["restarts"]
    assert (restart["checkpoint"], restart["stage"], restart["step"]) == (found["seq"], "compaction", found["step"])
    assert found["step"] > 0
    assert f"resuming from checkpoint {restart['checkpoint']:04d} in compaction at step {restart['step']}" in log
    assert info["packing"] == "made"
    # The compaction went on, counted from its start: not made again from the restart.
    assert info["preparation"]["compaction_steps"] > restart["step"]
    assert info["timings"]["compaction_s"] > found["elapsed_s"]
    # Its dense series is whole across the restart, and the uninterrupted run's up to it (its packing's record).
    ours, theirs = series(run_dir, "compaction"), series(reference_run(reference), "compaction")
    steps = ours.index.to_numpy()
    assert steps[0] == theirs.index[0]
    assert steps[0] < restart["step"] < steps[-1]
    assert set(np.diff(steps)) == set(np.diff(theirs.index.to_numpy()))
    before = steps[steps <= restart["step"]]
    pd.testing.assert_frame_equal(
        ours.loc[before, ["time", *STRESSES]], theirs.loc[before, ["time", *STRESSES]], rtol=0, atol=0
    )
    after = steps[steps > restart["step"]][:5]
    assert (ours.loc[after, "time"] == theirs.loc[after, "time"]).all()
    gap = (ours.loc[after, STRESSES] - theirs.loc[after, STRESSES]).abs().div(theirs.loc[after, "p"], axis=0)
    # As in the shear (assert_resumed_as_uninterrupted): the first row to FIRST_ROW_GAP, the next four to 1e-9 for
    # chaos (measured <= 6e-15 in several runs, then 1.2e-12 in the fifth row of one on 2026-12-17: the bound had
    # been one machine's draw).
    assert gap.iloc[0].max() <= FIRST_ROW_GAP, gap
    assert gap.to_numpy().max() <= 1e-9, gap
    assert pd.read_csv(out / "summary.csv").iloc[0]["restarts"] == 1
    assert not (run_dir / checkpoint.FOLDER).exists(), "a completed run keeps no checkpoint"


def test_a_resumed_compaction_makes_the_packing_a_run_sharing_it_waits_for(tmp_path, yade_available):
    """Two runs share a packing (they differ in I only).  The second in the plan is killed at a compaction
    checkpoint; the sweep of both, two at a time, starts it first and it goes on making the packing, while the
    other starts only once the packing is made, and reuses it.  (Before, both started: the first in the plan took
    the packing's lock and compacted from nothing while the resumed one waited, its compaction lost.)"""
    out = tmp_path / "c"
    rates = [0.001, 0.002]
    grid = "sweep.grid={s: [0.5], loading.inertial_number: %s}"
    both = ("--set", grid % rates, "--set", "execution.jobs=2", *BRIEF_SHEAR)
    overrides = [v for v in (*SCENE, *both) if v != "--set"]
    first, second = expansion.expand(config.load(TINY, overrides))
    shared_packing = campaign.packing_path(out, first)
    assert campaign.packing_path(out, second) == shared_packing
    assert second.params["loading"]["inertial_number"] == rates[1]

    def condition(run_dir: Path):
        found = compacting(run_dir) and sealed_in("compaction")(run_dir)
        return found if found and found["step"] > 0 else None

    alone = ("--set", grid % rates[1:], *BRIEF_SHEAR)
    proc = start(out, *alone)
    run_dir, pid, found = frozen_when(proc, out, condition, what="a compaction checkpoint")
    stop(proc, pid, signal.SIGKILL)
    assert run_dir.name == second.run_id
    assert not (out / first.run_id).exists()
    assert not shared_packing.exists()
    resumed = sweep(out, *both)
    assert resumed.returncode == 0, resumed.stderr
    assert f"{first.run_id}: {launcher.WAITING}" in resumed.stderr  # the user is told why it has not started
    made, reused = engine_info(out / second.run_id), engine_info(out / first.run_id)
    assert made["packing"] == "made", made["packing"]
    (restart,) = made["restarts"]
    assert (restart["checkpoint"], restart["stage"], restart["step"]) == (found["seq"], "compaction", found["step"])
    assert reused["packing"] == "reused", reused["packing"]
    assert reused["restarts"] == []
    # The other run was started (its engine input written) after the packing was (renamed into place once whole).
    assert (out / first.run_id / contract.PARAMS_FILE).stat().st_mtime >= shared_packing.stat().st_mtime
    assert sorted(pd.read_csv(out / "summary.csv")["restarts"]) == [0, 1]


def signalled_in(out: Path, stage: str, *extra: str) -> tuple[Path, dict]:
    """Start the sweep and SIGTERM its engine once it runs ``stage``: the run's folder and status, once stopped
    resumably."""
    proc = start(out, *extra)
    condition = compacting if stage == "compaction" else lambda d: engine.read_progress(d).get("stage") == stage
    run_dir, pid, _ = frozen_when(proc, out, condition, what=f"an engine in {stage}")
    stop(proc, pid, signal.SIGTERM)
    st = state.read_status(run_dir)
    assert st["exit_code"] == contract.RESUMABLE
    return run_dir, st


def test_a_signal_in_compaction_checkpoints_and_the_compaction_goes_on(tmp_path):
    out = tmp_path / "c"
    run_dir, st = signalled_in(out, "compaction", *BRIEF_SHEAR, "--set", "execution.checkpoint_minutes=null")
    assert "in compaction" in st["reason"]
    assert "checkpointed" in st["reason"]
    log = (run_dir / "engine.log").read_text()
    assert "in compaction at axial strain 0.00000: checkpoint 0001 written" in log
    (name,) = checkpoint.sequence(str(run_dir))
    status = subprocess.run(
        [sys.executable, "-m", "granscalp", "status", str(out), "--format", "csv"], capture_output=True, text=True
    )
    assert status.returncode == 0, status.stderr
    (shown,) = pd.read_csv(io.StringIO(status.stdout)).to_dict("records")
    assert shown["checkpoint_stage"] == "compaction"
    resumed = sweep(out, *BRIEF_SHEAR)
    assert resumed.returncode == 0, resumed.stderr
    assert f"resuming from checkpoint {name} in compaction" in (run_dir / "engine.log").read_text()
    (restart,) = engine_info(run_dir)["restarts"]
    assert restart["stage"] == "compaction"


def test_a_signal_in_deposition_stops_resumably_without_a_checkpoint(tmp_path):
    """Deposition (fixed steps, short) holds no checkpoint: a signal there stops the run, which starts again."""
    out = tmp_path / "c"
    run_dir, st = signalled_in(out, "deposition", "--set", "compaction.deposition_steps=200000")
    assert "before any checkpoint; starts again" in st["reason"]
    assert "in deposition at axial strain 0.00000: no checkpoint" in (run_dir / "engine.log").read_text()
    assert not checkpoint.sequence(str(run_dir))


@pytest.mark.parametrize("delay_s", [0.0, 0.4, 1.5])
def test_a_warning_at_the_engines_start_leaves_the_run_resumable(tmp_path, yade_available, delay_s):
    """A Slurm task's deadline warning (SIGUSR1) that reaches the engine ``delay_s`` after it starts: while
    Python starts (0 s), while YADE is imported, before the checkpointer's handlers (~0.4 s), or in the first
    stages (1.5 s).  Whichever instant it lands in, the run must end resumable (the task requeues it), never
    killed by the signal."""
    from granscalp import config, launcher, sweep
    from granscalp.state import RunState

    spec = sweep.expand(config.load(TINY))[0]
    final = launcher.run_one(spec, tmp_path, timeout_s=None, stop_at=time.time() + delay_s)
    assert final["status"] == RunState.INTERRUPTED, final
    assert final["exit_code"] == contract.RESUMABLE, final
