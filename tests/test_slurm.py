"""The Slurm backend against a real single-node Slurm started on this machine's loopback."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pandas as pd
import pytest

from . import slurm_cluster

pytestmark = pytest.mark.slow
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
    assert "#SBATCH --mem=2G" in result.stdout
    assert "sbatch --parsable --job-name=faults" in result.stdout
    assert "run-one" in result.stdout
    assert not out.exists()


def test_campaign_through_slurm_with_a_failing_task_and_a_hostile_name(cluster, tmp_path):
    out = tmp_path / "we'ird $(touch PWNED) dir"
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
    assert cluster.wait_idle(timeout_s=300), "the job array did not finish"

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

    # Resubmitting submits only what is not complete: the failed run, with --retry-failed.
    again = granscalp(cluster, "sweep", str(FAULTS), "--out", str(out), "--backend", "slurm", *ZIP)
    assert "nothing to submit" in again.stdout


def test_a_run_three_times_longer_than_its_time_limit_finishes_across_requeued_jobs(cluster, tmp_path):
    """Each 1-minute job stops its run 30 s before its limit (the job script's own deadline); the run
    checkpoints, the script requeues the task, and the next job resumes: one result, every snapshot once.
    (The test cluster sets cred_expire=10: Slurm holds a requeued job that long, 120 s by default.)"""
    out = tmp_path / "long"
    result = granscalp(
        cluster,
        "sweep",
        str(ROOT / "configs" / "tiny.yaml"),
        "--out",
        str(out),
        "--backend",
        "slurm",
        "--set",
        "sweep.grid.s=[0.5]",
        "--set",
        "sample.n_particles=1000",
        "--set",
        "loading.axial_strain=0.3",
        "--set",
        "loading.steady_state_start=0.1",
        "--set",
        "loading.export_interval=0.03",
        "--set",
        "slurm.time=1",
        "--set",
        "slurm.signal_seconds=30",
        "--set",
        "slurm.max_requeues=20",
        "--set",
        "execution.checkpoint_minutes=0.25",
    )
    assert result.returncode == 0, result.stderr
    # The node is idle while a requeued job waits, so wait on the run, not on the queue.
    deadline = time.time() + 900
    while time.time() < deadline:
        (row,) = json.loads(granscalp(cluster, "status", str(out), "--format", "json").stdout)
        if row["status"] in ("completed", "failed", "unstable"):
            break
        time.sleep(3)
    assert row["status"] == "completed", row
    run_dir = out / row["run_id"]
    info = json.loads((run_dir / "engine.json").read_text())
    assert len(info["restarts"]) >= 2, info["restarts"]  # at least three jobs
    assert all(r["strain"] > 0 for r in info["restarts"])
    log = Path(row["slurm_log"]).read_text()
    assert log.count("checkpointed near its time limit; requeued") == len(info["restarts"]), log
    from granscalp import store

    strains = [s for _, s, stage in store.snapshot_strains(run_dir / "result.h5") if stage == "shear"]
    assert len(strains) == 10, strains  # 0.03 ... 0.3, each once
    assert all(b > a for a, b in zip(strains, strains[1:]))
    collect = granscalp(cluster, "collect", str(out))
    assert collect.returncode == 0, collect.stderr
    assert pd.read_csv(out / "summary.csv").iloc[0]["restarts"] == len(info["restarts"])
