"""The Slurm backend against a real single-node Slurm started on this machine's loopback."""

from __future__ import annotations

import json
import re
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from granscalp import state

from . import slurm_cluster
from .conftest import WAIT_S, copy_packings

# One cluster per session's worker: every test of this module runs on the same pytest-xdist worker.
pytestmark = [pytest.mark.slow, pytest.mark.xdist_group("slurm")]
ROOT = Path(__file__).resolve().parent.parent
FAULTS = ROOT / "configs" / "faults.yaml"
# Three runs, the third made to fail (its compaction cannot converge in 200 steps).
ZIP = [
    "--set",
    "sweep.grid={}",
    "--set",
    "sweep.zip.s=[0.3, 0.6, 0.45]",
    "--set",
    "sweep.zip.compaction.max_steps=[2000000, 2000000, 200]",
]


@pytest.fixture(scope="module")
def cluster():
    missing = slurm_cluster.available()
    if missing:
        pytest.fail(f"Slurm is not installed ({missing} missing): `make test` installs slurm-wlm and munge")
    # Not under pytest's private tmp folder: munged runs as user munge and must reach its files.
    root = Path(tempfile.mkdtemp(prefix="granscalp-slurm-"))
    root.chmod(0o755)
    local = slurm_cluster.LocalSlurm(root / "cluster").start()
    yield local
    local.stop()
    shutil.rmtree(root, ignore_errors=True)


def granscalp(cluster, *args, cwd=None):
    return subprocess.run(
        [sys.executable, "-m", "granscalp", *args],
        capture_output=True,
        text=True,
        env=cluster.env,
        timeout=600,
        cwd=cwd,
    )


def test_dry_run_prints_the_script_and_the_submit_command(cluster, tmp_path):
    out = tmp_path / "c"
    result = granscalp(cluster, "sweep", str(FAULTS), "--out", str(out), "--backend", "slurm", "--dry-run", *ZIP)
    assert result.returncode == 0, result.stderr
    assert "#SBATCH --array=0-2%50" in result.stdout
    # slurm.mem auto: 1.5x the largest run's predicted peak (granscalp.memory), rounded up to 256 MB, in the script.
    said = re.search(r"--mem=(\d+)M, 1\.5 x the largest run's predicted peak, (\d+) MB", result.stdout)
    assert said, result.stdout
    request, peak = map(int, said.groups())
    assert request % 256 == 0  # MiB: 1.5 x the peak (MB, 1e6 bytes), rounded up; the peak is printed rounded
    assert 1.5 * (peak - 0.5) * 1e6 / 2**20 <= request < 1.5 * (peak + 0.5) * 1e6 / 2**20 + 256
    assert f"#SBATCH --mem={request}M" in result.stdout
    assert 250 < peak < 600  # 200-300 disks: the engine's interpreter and modules make most of it (232 MB measured)
    configured = granscalp(
        cluster, "sweep", str(FAULTS), "--out", str(out), "--backend", "slurm", "--dry-run", *ZIP,
        "--set", "slurm.mem=2G",
    )  # fmt: skip
    assert configured.returncode == 0, configured.stderr
    assert "#SBATCH --mem=2G" in configured.stdout
    assert "slurm.mem = 2G (as configured)" in configured.stdout
    small = granscalp(
        cluster, "sweep", str(FAULTS), "--out", str(out), "--backend", "slurm", "--dry-run", *ZIP,
        "--set", "slurm.mem=128M",
    )  # fmt: skip
    assert "#SBATCH --mem=128M" in small.stdout
    assert "slurm.mem = 128M (as configured; below the largest run's predicted peak" in small.stdout
    assert "sbatch --parsable --job-name=faults" in result.stdout
    assert "run-one" in result.stdout
    assert not out.exists()


def test_campaign_through_slurm_with_a_failing_task_and_a_hostile_name(cluster, tmp_path, faults_packings):
    out = tmp_path / "we'ird $(touch PWNED) dir"
    copy_packings(faults_packings, out)  # the two runs that complete shear faults.yaml's packings
    hostile_name = '"; touch PWNED2; echo "'
    result = granscalp(
        cluster,
        "sweep",
        str(FAULTS),
        "--out",
        str(out),
        "--backend",
        "slurm",
        *ZIP,
        "--set",
        f"slurm.job_name={json.dumps(hostile_name)}",
        "--set",
        "slurm.max_concurrent=2",
        cwd=tmp_path,
    )
    assert result.returncode == 0, result.stderr
    assert "submitted job array" in result.stdout
    # sweep returned at once: the runs are still queued or running, not yet done.
    early = json.loads(granscalp(cluster, "status", str(out), "--format", "json").stdout)
    assert {r["status"] for r in early} <= {"queued", "running", "pending", "completed", "failed"}
    assert any(r["slurm_state"] in ("PENDING", "RUNNING", "CONFIGURING") for r in early), early
    assert cluster.wait_idle(timeout_s=WAIT_S), "the job array did not finish"

    status = granscalp(cluster, "status", str(out), "--format", "json")
    rows = json.loads(status.stdout)
    assert sorted(r["status"] for r in rows) == ["completed", "completed", "failed"]
    failed = next(r for r in rows if r["status"] == "failed")
    assert failed["exit_code"] == 1
    assert failed["slurm_state"] == "FAILED"
    assert "slurm log:" in granscalp(cluster, "status", str(out)).stdout
    log = Path(failed["slurm_log"])
    assert log.is_file()
    assert "failed" in log.read_text()

    collect = granscalp(cluster, "collect", str(out), "--format", "csv")
    assert collect.returncode == 1, "one run failed"
    assert "2 of 3 runs completed" in collect.stderr
    table = pd.read_csv(out / "summary.csv")
    assert len(table) == 3
    assert table.loc[table["status"] == "completed", "qp_star"].notna().all()
    # The hostile strings stayed data: no file was created by them anywhere.
    for folder in (tmp_path, ROOT, out):
        assert not list(folder.rglob("PWNED*"))
    jobs = json.loads((out / "slurm" / "jobs.json").read_text())
    assert len(jobs) == 1
    assert len(jobs[0]["tasks"]) == 3

    # Resubmitting submits only what is not complete: nothing without --retry-failed; the failed run with it.
    again = granscalp(cluster, "sweep", str(FAULTS), "--out", str(out), "--backend", "slurm", *ZIP)
    assert "nothing to submit" in again.stdout
    retry = granscalp(cluster, "sweep", str(FAULTS), "--out", str(out), "--backend", "slurm", *ZIP, "--retry-failed")
    assert retry.returncode == 0, retry.stderr
    assert "submitted job array" in retry.stdout
    jobs = json.loads((out / "slurm" / "jobs.json").read_text())
    assert [job["tasks"] for job in jobs[1:]] == [[failed["run_id"]]], jobs
    assert cluster.wait_idle(timeout_s=WAIT_S), "the resubmitted task did not finish"
    again_failed = state.read_status(out / failed["run_id"])
    assert again_failed["status"] == "failed"  # compaction.max_steps=200 fails it every time
    assert again_failed["attempts"] == 2
    for run in rows:
        if run["status"] == "completed":
            assert state.read_status(out / run["run_id"])["attempts"] == 1, "a completed run is not started again"


#: The requeue test's run needs this many jobs' time of shear at the rate this machine just measured, so that it
#: spans at least two jobs even if the machine runs it 1.5x faster than it measured (the work, not the
#: assertions, follows the machine's speed: on a slower one the run takes as many jobs as it needs).
JOBS_OF_WORK = 2.0


def requeue_scene(tiny_campaign: Path) -> tuple[int, list[str]]:
    """slurm.signal_seconds and the overrides of tiny.yaml for the requeue test, sized from tiny_campaign's s = 0.6
    run on this machine: its shear seconds per unit of strain and its engine's start-up (the run's wall time less
    the engine's own).

    Each 1-minute job gives the run ``budget`` = 60 - signal_seconds seconds: 20, or three times a job's start-up
    where that is longer, so that every job gets on with the shear; at most 50.  The shear takes JOBS_OF_WORK
    budgets at the measured rate: about 15 % of strain, slower
    (I down to 1e-4; the steps per unit of strain go as 1 / I, and the packing does not depend on I) where this
    machine is fast, less strain where it is slow."""
    (run_dir,) = [p.parent for p in tiny_campaign.glob("s0.6*/engine.json")]
    info = json.loads((run_dir / "engine.json").read_text())
    params = json.loads((run_dir / "params.json").read_text())
    st = json.loads((run_dir / "status.json").read_text())
    # A job's start-up, until its run shears again (Slurm's launch, the host's imports, the engine's start and the
    # checkpoint's load), is about 4x the engine's own start-up (measured on a loaded machine: the engine's 3.9 s,
    # a job's 15 s: budgets of 23 s gave 8 s of shear each).
    startup = 4.0 * max(0.0, st["wall_time_s"] - info["timings"]["total_s"] - st.get("finalize_s", 0.0))
    budget = int(min(50, max(20, 3 * startup)))
    seconds_per_strain = info["timings"]["shear_s"] / params["loading"]["axial_strain"]
    inertial = params["loading"]["inertial_number"]
    work_s = JOBS_OF_WORK * budget
    inertial_here = min(inertial, max(1e-4, inertial * seconds_per_strain * 0.15 / work_s))
    strain = work_s / (seconds_per_strain * inertial / inertial_here)
    interval = float(f"{strain / 10:.2g}")
    return 60 - budget, [
        "--set",
        "sweep.grid.s=[0.6]",
        "--set",
        f"loading.inertial_number={inertial_here:.3g}",
        "--set",
        f"loading.axial_strain={10 * interval:.6g}",
        "--set",
        f"loading.export_interval={interval:.6g}",
        "--set",
        f"loading.steady_state_start={3 * interval:.6g}",
    ]


def test_a_run_longer_than_its_time_limit_finishes_across_requeued_jobs(cluster, tmp_path, tiny_campaign):
    """Each 1-minute job stops its run signal_seconds before its limit (the job script's own deadline); the run
    checkpoints, the script requeues the task, and the next job resumes from the checkpoint, in whatever stage it
    was: one completed result, every snapshot once.  (The test cluster sets cred_expire=10: Slurm holds a requeued
    job that long, 120 s by default.)"""
    out = tmp_path / "long"
    (made,) = tiny_campaign.glob("s0.6*/engine.json")
    key = json.loads(made.read_text())["packing_key"]
    copy_packings(tiny_campaign, out, keys=[key])  # the shear is the point: its packing is tiny_campaign's
    signal_seconds, scene = requeue_scene(tiny_campaign)
    max_requeues = 30
    result = granscalp(
        cluster,
        "sweep",
        str(ROOT / "configs" / "tiny.yaml"),
        "--out",
        str(out),
        "--backend",
        "slurm",
        *scene,
        "--set",
        "slurm.time=1",
        "--set",
        f"slurm.signal_seconds={signal_seconds}",
        "--set",
        f"slurm.max_requeues={max_requeues}",
    )
    assert result.returncode == 0, result.stderr
    ((run_id,),) = [job["tasks"] for job in json.loads((out / "slurm" / "jobs.json").read_text())]
    run_dir = out / run_id  # prepared by the job's task
    # The node is idle while a requeued job waits, so wait on the run, not on the queue: until it ends, or no job is
    # left to move it on; at most every job it may take, each a minute and its hold.
    deadline, idle = time.time() + (max_requeues + 1) * 90, 0
    while time.time() < deadline and idle < 2:
        if state.read_status(run_dir)["status"] in ("completed", "failed", "unstable", "refused"):
            break
        idle = idle + 1 if cluster.idle() else 0
        time.sleep(2)
    (row,) = json.loads(granscalp(cluster, "status", str(out), "--format", "json").stdout)
    assert row["status"] == "completed", row
    assert row["run_id"] == run_id
    info = json.loads((run_dir / "engine.json").read_text())
    assert info["packing_key"] == key
    restarts = info["restarts"]
    # At least two jobs.  One requeue shows the promise: a requeued job that stopped at once (a deadline counted from
    # the first job's start, as Slurm 22.05's own --signal warning is) would requeue without progress until
    # max_requeues failed the run.
    assert len(restarts) >= 1, restarts
    # Each restart from a checkpoint, each a newer one, in whatever stage it was written.
    assert all(r["checkpoint"] >= 1 and r["stage"] in ("compaction", "shear") for r in restarts), restarts
    assert all(b["checkpoint"] > a["checkpoint"] and b["step"] >= a["step"] for a, b in zip(restarts, restarts[1:]))
    log = Path(row["slurm_log"]).read_text()
    assert log.count("checkpointed near its time limit; requeued") == len(restarts), log
    last = restarts[-1]  # engine.log is the last job's
    resumed = f"resuming from checkpoint {last['checkpoint']:04d} in {last['stage']} at step {last['step']}"
    assert resumed in (run_dir / "engine.log").read_text()
    from granscalp import store

    interval = float(next(a for a in scene if a.startswith("loading.export_interval=")).split("=")[1])
    strains = [s for _, s, stage in store.snapshot_strains(run_dir / "result.h5") if stage == "shear"]
    # Every snapshot once: 1 ... 10 export intervals, each reached within a few controller periods.
    assert len(strains) == 10, strains
    assert np.allclose(strains, interval * np.arange(1, 11), rtol=0, atol=0.01 * interval), strains
    collect = granscalp(cluster, "collect", str(out))
    assert collect.returncode == 0, collect.stderr
    assert pd.read_csv(out / "summary.csv").iloc[0]["restarts"] == len(restarts)
