"""Checkpoints inside a run: a killed or signalled compaction or shear resumes where it stopped (real engine)."""

from __future__ import annotations

import io
import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from granscalp.yade_scripts import checkpoint, contract

from granscalp import engine, state, store

from .conftest import TINY
from .test_faults import alive, running_engine, wait_for

pytestmark = pytest.mark.slow
# One run of 300 disks sheared to 12 % (about 8 s of shear), a checkpoint every 1.8 s.
SCENE = [
    "--set",
    "sweep.grid.s=[0.5]",
    "--set",
    "loading.axial_strain=0.12",
    "--set",
    "loading.steady_state_start=0.05",
    "--set",
    "loading.export_interval=0.01",
    "--set",
    "execution.checkpoint_minutes=0.03",
]


def sweep(out: Path, *extra: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "granscalp", "sweep", str(TINY), "--out", str(out), *SCENE, *extra],
        capture_output=True,
        text=True,
        timeout=600,
    )


def start(out: Path, *extra: str) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-m", "granscalp", "sweep", str(TINY), "--out", str(out), *SCENE, *extra],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


def newest_checkpoint(out: Path, min_strain: float = 0.0, stage: str | None = None):
    """(run folder, engine pid, checkpoint state) once a sealed checkpoint at >= min_strain exists while the
    engine runs; with `stage`, only a checkpoint of that stage while the engine is still in it."""
    for run_dir in out.glob("*/"):
        found = checkpoint.latest(str(run_dir))[1]
        st = state.read_status(run_dir)
        if not found or found["strain"] < min_strain or st.get("status") != "running":
            continue
        if stage is None or (found["stage"] == stage and engine.read_progress(run_dir).get("stage") == stage):
            return run_dir, st["pid"], found
    return None


def compaction_series(out: Path) -> pd.DataFrame:
    """The dense series of the campaign's one run, compaction rows only."""
    (path,) = out.glob("*/result.h5")
    series = store.read_table(path, "series")
    return series[series["stage"] == "compaction"]


def snapshot_strains(run_dir: Path) -> list[float]:
    strains = []
    for path in sorted((run_dir / "snapshots").glob("snap_*.npz")):
        with np.load(path) as z:
            strains.append(json.loads(str(z["meta"]))["strain"])
    return strains


@pytest.fixture(scope="module")
def uninterrupted(tmp_path_factory):
    out = tmp_path_factory.mktemp("reference") / "c"
    done = sweep(out, "--set", "execution.checkpoint_minutes=null")
    assert done.returncode == 0, done.stderr
    (run_dir,) = [p.parent for p in out.glob("*/result.h5")]
    return pd.read_csv(out / "summary.csv").iloc[0], snapshot_strains(run_dir), compaction_series(out)


def test_kill_9_mid_shear_resumes_from_the_checkpoint_and_agrees(tmp_path, uninterrupted):
    reference, reference_strains, _ = uninterrupted
    out = tmp_path / "c"
    proc = start(out)
    run_dir, pid, found = wait_for(lambda: newest_checkpoint(out, min_strain=0.07), what="a checkpoint past 7 %")
    os.kill(pid, signal.SIGKILL)
    proc.communicate(timeout=60)
    assert proc.returncode == 1, "the sweep reports the run as not completed"
    assert state.read_status(run_dir)["status"] == "interrupted"
    resumed = sweep(out)
    assert resumed.returncode == 0, resumed.stderr
    log = (run_dir / "engine.log").read_text()
    assert "resuming from checkpoint" in log
    info = json.loads((run_dir / "engine.json").read_text())
    (restart,) = info["restarts"]
    assert restart["strain"] >= 0.07
    assert restart["checkpoint"] >= found["seq"]
    row = pd.read_csv(out / "summary.csv").iloc[0]
    assert row["restarts"] == 1
    # One result, every snapshot once: the same strains as the uninterrupted run, none twice.
    strains = snapshot_strains(run_dir)
    assert len(strains) == len(reference_strains)
    assert np.all(np.diff(strains) > 0)
    assert np.allclose(strains, reference_strains, atol=2e-4)
    # The restarted run's (q/p)* lies within the uninterrupted run's 95 % interval.
    assert abs(row["qp_star"] - reference["qp_star"]) <= reference["qp_star_ci95"], (row["qp_star"], reference)
    assert not (run_dir / checkpoint.FOLDER).exists(), "a completed run keeps no checkpoint"


def test_a_signal_checkpoints_and_a_corrupt_checkpoint_is_passed_over(tmp_path):
    out = tmp_path / "c"
    proc = start(out)
    run_dir, pid, _ = wait_for(
        lambda: (found := newest_checkpoint(out)) and len(checkpoint.sequence(str(found[0]))) >= 2 and found,
        what="two checkpoints",
    )
    os.kill(pid, signal.SIGTERM)  # what a scheduler sends: checkpoint now, stop, resumable
    proc.communicate(timeout=60)
    wait_for(lambda: not alive(pid), timeout_s=30, what="the engine to stop")
    st = state.read_status(run_dir)
    assert st["status"] == "interrupted"
    assert st["exit_code"] == contract.RESUMABLE
    assert "checkpointed" in st["reason"]
    newest, previous = checkpoint.sequence(str(run_dir))[:2]
    scene = run_dir / checkpoint.FOLDER / newest / "scene.yade.gz"
    scene.write_bytes(scene.read_bytes()[:1000])  # a torn write
    resumed = sweep(out)
    assert resumed.returncode == 0, resumed.stderr
    log = (run_dir / "engine.log").read_text()
    assert f"checkpoint {newest}: scene.yade.gz has 1000 bytes" in log
    assert f"resuming from checkpoint {previous}" in log


def test_with_no_usable_checkpoint_the_run_starts_again_and_says_so(tmp_path):
    out = tmp_path / "c"
    proc = start(out)
    run_dir, pid, _ = wait_for(lambda: newest_checkpoint(out), what="a checkpoint")
    os.kill(pid, signal.SIGKILL)
    proc.communicate(timeout=60)
    for name in checkpoint.sequence(str(run_dir)):
        (run_dir / checkpoint.FOLDER / name / checkpoint.STATE).write_text("{")
    resumed = sweep(out)
    assert resumed.returncode == 0, resumed.stderr
    log = (run_dir / "engine.log").read_text()
    assert "no usable checkpoint; starting the run again" in log
    assert json.loads((run_dir / "engine.json").read_text())["restarts"] == []
    assert np.all(np.diff(snapshot_strains(run_dir)) > 0)


#: A checkpoint every 0.3 s: several in the compaction of 300 disks.
OFTEN = ("--set", "execution.checkpoint_minutes=0.005")


def test_kill_9_mid_compaction_resumes_the_compaction_where_it_stopped(tmp_path, uninterrupted):
    """A restart in compaction carries the scene and series over; its (q/p)* is not compared with the
    uninterrupted run's interval: the rest of the compaction makes another packing (README, Checkpoints)."""
    reference, _, reference_compaction = uninterrupted
    out = tmp_path / "c"
    proc = start(out, *OFTEN)
    run_dir, pid, found = wait_for(lambda: newest_checkpoint(out, stage="compaction"), what="a compaction checkpoint")
    os.kill(pid, signal.SIGKILL)
    proc.communicate(timeout=60)
    assert state.read_status(run_dir)["status"] == "interrupted"
    resumed = sweep(out, *OFTEN)
    assert resumed.returncode == 0, resumed.stderr
    log = (run_dir / "engine.log").read_text()
    info = json.loads((run_dir / "engine.json").read_text())
    (restart,) = info["restarts"]
    assert restart["stage"] == "compaction"
    assert restart["step"] >= found["step"] > 0
    assert f"resuming from checkpoint {restart['checkpoint']:04d} in compaction at step {restart['step']}" in log
    assert info["packing"] == "made"
    # The compaction went on, counted from its start: not made again from the restart.
    assert info["preparation"]["compaction_steps"] > restart["step"]
    assert info["timings"]["compaction_s"] > found["elapsed_s"]
    # Its dense series is whole across the restart: rows at the same step intervals as the uninterrupted run's,
    # none lost, none twice.
    series = compaction_series(out).set_index("step")
    reference_series = reference_compaction.set_index("step")
    steps = series.index.to_numpy()
    assert steps[0] == reference_series.index[0]
    assert steps[0] < restart["step"] < steps[-1]
    assert set(np.diff(steps)) == set(np.diff(reference_series.index.to_numpy()))
    # The checkpoint held the compaction as it was: up to the restart the rows are the uninterrupted run's, bit
    # for bit (periodic checkpoints do not perturb a run); in the five rows after it, the stresses differ by no
    # more than the order in which reloaded contacts are summed (measured <= 6e-15 of the mean stress p; chaos
    # then makes the difference grow ~10x per 500 steps, and the run a realization of its own, as another seed is).
    stresses = ["sxx", "syy", "sxy", "wall_sxx", "wall_syy"]
    before = steps[steps <= restart["step"]]
    pd.testing.assert_frame_equal(
        series.loc[before, ["time", *stresses]], reference_series.loc[before, ["time", *stresses]], rtol=0, atol=0
    )
    after = steps[steps > restart["step"]][:5]
    assert (series.loc[after, "time"] == reference_series.loc[after, "time"]).all()
    gap = (
        (series.loc[after, stresses] - reference_series.loc[after, stresses])
        .abs()
        .div(reference_series.loc[after, "p"], axis=0)
    )
    assert gap.to_numpy().max() <= 1e-12, gap
    assert pd.read_csv(out / "summary.csv").iloc[0]["restarts"] == 1
    assert not (run_dir / checkpoint.FOLDER).exists(), "a completed run keeps no checkpoint"


def signalled_in(out: Path, stage: str, *extra: str) -> tuple[Path, dict]:
    """Start the sweep and SIGTERM its engine once it runs ``stage``: the run's folder and status, once stopped
    resumably."""
    proc = start(out, *extra)
    run_dir, pid = wait_for(lambda: running_engine(out, stage=stage), what=f"an engine in {stage}")
    os.kill(pid, signal.SIGTERM)
    proc.communicate(timeout=60)
    st = state.read_status(run_dir)
    assert st["exit_code"] == contract.RESUMABLE
    return run_dir, st


def test_a_signal_in_compaction_checkpoints_and_the_compaction_goes_on(tmp_path):
    out = tmp_path / "c"
    run_dir, st = signalled_in(out, "compaction", "--set", "execution.checkpoint_minutes=null")  # its own only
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
    resumed = sweep(out)
    assert resumed.returncode == 0, resumed.stderr
    assert f"resuming from checkpoint {name} in compaction" in (run_dir / "engine.log").read_text()
    (restart,) = json.loads((run_dir / "engine.json").read_text())["restarts"]
    assert restart["stage"] == "compaction"


def test_a_signal_in_deposition_stops_resumably_without_a_checkpoint(tmp_path):
    """Deposition (fixed steps, short) holds no checkpoint: a signal there stops the run, which starts again."""
    out = tmp_path / "c"
    run_dir, st = signalled_in(out, "deposition", "--set", "compaction.deposition_steps=200000")
    assert "before any checkpoint; starts again" in st["reason"]
    assert "in deposition at axial strain 0.00000: no checkpoint" in (run_dir / "engine.log").read_text()
    assert not checkpoint.sequence(str(run_dir))


def test_a_checkpoint_of_another_engine_version_is_passed_over(tmp_path):
    out = tmp_path / "c"
    proc = start(out)
    run_dir, pid, _ = wait_for(lambda: newest_checkpoint(out), what="a checkpoint")
    os.kill(pid, signal.SIGKILL)
    proc.communicate(timeout=60)
    for name in checkpoint.sequence(str(run_dir)):
        path = run_dir / checkpoint.FOLDER / name / checkpoint.STATE
        found = json.loads(path.read_text())
        del found["target_checks"]  # a controller attribute this engine version expects
        path.write_text(json.dumps(found))
    resumed = sweep(out)
    assert resumed.returncode == 0, resumed.stderr
    log = (run_dir / "engine.log").read_text()
    assert "written by another engine version" in log
    assert "no usable checkpoint; starting the run again" in log
    assert json.loads((run_dir / "engine.json").read_text())["restarts"] == []
