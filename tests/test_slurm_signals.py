"""The Slurm task's signal paths, outside Slurm: the job script granscalp writes, run by bash with the environment
Slurm gives a task (array index, job id, restart count), on the real engine.

Slurm itself is not needed to decide what the script does with a signal or a deadline, and a real job with a time
limit costs a minute or more: the requeue across real jobs is test_slurm's.  Here ``scontrol`` is a stand-in on
PATH that records its arguments, so the requeue decision is seen without a cluster.
"""

from __future__ import annotations

import io
import json
import os
import signal
import subprocess
import time
from pathlib import Path

import pandas as pd
import pytest
from granscalp.yade_scripts import checkpoint, contract

from granscalp import campaign, config, engine, slurm, state
from granscalp import sweep as sweeps

from .conftest import TINY, WAIT_S, copy_packings, frozen_when, invoke, shared
from .test_faults import alive
from .test_promises import BASE, base_campaign

# One worker runs the module: its shared fixture is made there, and no other worker waits idle for it.
pytestmark = [pytest.mark.slow, pytest.mark.xdist_group("promises")]
JOB_ID = "4242"


def job_script(out: Path, base_campaign: Path, *overrides: str) -> tuple[Path, str]:
    """A campaign folder holding the base scene's packing and its resolved campaign, and the job-array script a
    submission writes for its one run (``slurm.write_submission``): the script's path and the run id."""
    copy_packings(base_campaign, out)
    cfg = config.load(TINY, [a for a in BASE if a != "--set"] + list(overrides))
    runs = sweeps.expand(cfg)
    campaign.write_resolved(out, cfg, runs, engine.find_build(cfg.engine.build))
    resources = {**slurm.resources_of(cfg.slurm), "mem": "1G"}  # a size, as SlurmBackend.resources_for makes auto
    script, _ = slurm.write_submission(out, [runs[0].run_id], resources, cfg.campaign.name)
    return script, runs[0].run_id


def start_task(script: Path, tmp_path: Path, restart_count: int, group: bool = False) -> subprocess.Popen:
    """Start the script as Slurm starts an array task (index 0 of job JOB_ID), ``scontrol`` recorded; with
    ``group``, its processes in a process group of their own, as a job step's are."""
    bin_dir = tmp_path / "bin"
    bin_dir.mkdir(exist_ok=True)
    stand_in = bin_dir / "scontrol"
    stand_in.write_text('#!/bin/sh\necho "$@" >> "$SCONTROL_CALLS"\n')
    stand_in.chmod(0o755)
    env = {
        **os.environ,
        "PATH": f"{bin_dir}:{os.environ['PATH']}",
        "SCONTROL_CALLS": str(tmp_path / "scontrol_calls"),
        "SLURM_ARRAY_TASK_ID": "0",
        "SLURM_JOB_ID": JOB_ID,
        "SLURM_RESTART_COUNT": str(restart_count),
    }
    return subprocess.Popen(
        ["bash", str(script)],
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        start_new_session=group,
    )


def scontrol_calls(tmp_path: Path) -> list[str]:
    path = tmp_path / "scontrol_calls"
    return path.read_text().splitlines() if path.is_file() else []


@pytest.fixture(scope="session")
def base(tmp_path_factory, yade_available) -> Path:
    """test_promises' base scene, run once per session: its packing."""
    return base_campaign(tmp_path_factory)


def pending(pid: int) -> int:
    """The signals pending for process ``pid`` (thread and process masks)."""
    mask = 0
    try:
        text = Path(f"/proc/{pid}/status").read_text()
    except FileNotFoundError:
        raise AssertionError(f"engine {pid} ended before the warning reached it") from None
    for line in text.splitlines():
        if line.startswith(("SigPnd:", "ShdPnd:")):
            mask |= int(line.split()[1], 16)
    return mask


def wait_for(predicate, what: str):
    deadline = time.time() + WAIT_S
    while time.time() < deadline:
        if predicate():
            return
        time.sleep(0.02)
    raise AssertionError(f"timed out after {WAIT_S:.0f} s waiting for {what}")


def signalled_in_shear(proc: subprocess.Popen, out: Path, send, signum: int) -> tuple[int, str]:
    """Freeze the task's engine in shear, call ``send()`` (a signal to the task), and let the engine go on once
    ``signum`` is pending for it, so that the signal lands in the shear on a machine of any speed.  Returns the
    engine's pid and the task's output, once the task has ended."""
    in_shear = lambda d: engine.read_progress(d).get("stage") == "shear"  # noqa: E731
    _run_dir, pid, _ = frozen_when(proc, out, in_shear, "an engine in shear")
    try:
        send()
        wait_for(lambda: pending(pid) & (1 << (signum - 1)), f"signal {signum} pending for the frozen engine")
    finally:
        try:
            os.kill(pid, signal.SIGCONT)
        except ProcessLookupError:
            pass
    output, _ = proc.communicate(timeout=WAIT_S)
    return pid, output


@pytest.fixture(scope="session")
def cancelled(tmp_path_factory, base) -> Path:
    """A task whose batch shell got SIGTERM (a cancel, a preemption) while its engine sheared: the script's trap
    warns ``run-one`` (SIGUSR1), which forwards the warning to the engine.  The engine is frozen (SIGSTOP) from
    before the SIGTERM until the warning is pending for it, so the signal lands in the shear on a machine of any
    speed.  The folder holds the campaign ``c`` and ``task.json`` (the task's exit code and output)."""

    def make(folder: Path) -> None:
        out = folder / "c"
        script, run_id = job_script(out, base, "loading.axial_strain=0.04")
        proc = start_task(script, folder, restart_count=0)
        # the batch shell only: the trap's path, which forwards SIGUSR1 to the engine
        _pid, output = signalled_in_shear(proc, out, lambda: os.kill(proc.pid, signal.SIGTERM), signal.SIGUSR1)
        record = {"exit_code": proc.returncode, "output": output, "run_id": run_id}
        (folder / "task.json").write_text(json.dumps(record))

    return shared(tmp_path_factory, "slurm_cancelled", make)


def test_a_cancelled_task_checkpoints_its_run_and_is_not_requeued(cancelled):
    task = json.loads((cancelled / "task.json").read_text())
    run_dir = cancelled / "c" / task["run_id"]
    assert task["exit_code"] == contract.RESUMABLE, task["output"]
    assert "checkpointed; resumes from there" in task["output"], task["output"]
    assert "requeued" not in task["output"], task["output"]
    assert scontrol_calls(cancelled) == [], "a cancelled task is not requeued by its script"
    st = state.read_status(run_dir)
    assert (st["status"], st["exit_code"]) == ("interrupted", contract.RESUMABLE), st
    found = checkpoint.latest(str(run_dir))[1]
    assert (found["stage"], found["reason"]) == ("shear", "signal"), found
    assert found["strain"] > 0
    assert "signal 10 in shear" in (run_dir / contract.LOG_FILE).read_text(), "the engine got SIGUSR1"


def test_status_shows_an_unfinished_runs_checkpoint(cancelled):
    task = json.loads((cancelled / "task.json").read_text())
    found = checkpoint.latest(str(cancelled / "c" / task["run_id"]))[1]
    before = time.time()
    result = invoke("status", str(cancelled / "c"), "--format", "csv")  # csv: every digit of the floats
    after = time.time()
    assert result.exit_code == 0, result.output
    (row,) = pd.read_csv(io.StringIO(result.stdout)).to_dict("records")
    assert row["status"] == "interrupted"
    assert row["checkpoint_stage"] == "shear"
    assert row["checkpoint_strain"] == found["strain"]
    assert before - found["written"] <= row["checkpoint_age_s"] <= after - found["written"]


def test_a_task_at_its_deadline_is_requeued_until_max_requeues(tmp_path, base):
    """A 1-minute task that must stop 60 s before its limit stops its run at once (the script's deadline, 1 s
    after it starts): the run ends resumable, and the script requeues the task while SLURM_RESTART_COUNT is
    below slurm.max_requeues (2), not once it is reached."""
    script, run_id = job_script(tmp_path / "c", base, "slurm.time=1", "slurm.signal_seconds=60", "slurm.max_requeues=2")
    for count, requeued in ((1, True), (2, False)):
        proc = start_task(script, tmp_path, restart_count=count)
        output, _ = proc.communicate(timeout=WAIT_S)
        assert proc.returncode == contract.RESUMABLE, output
        st = state.read_status(tmp_path / "c" / run_id)
        assert (st["status"], st["exit_code"]) == ("interrupted", contract.RESUMABLE), st
        if requeued:
            assert f"requeued ({count})" in output, output
            assert scontrol_calls(tmp_path) == [f"requeue {JOB_ID}"]
        else:
            assert "slurm.max_requeues is reached; not requeued" in output, output
            assert scontrol_calls(tmp_path) == [f"requeue {JOB_ID}"], "no second requeue"


def test_a_cancel_that_signals_every_process_of_the_task_leaves_its_run_resumable(tmp_path, base):
    """scancel sends SIGTERM to every process of the job, not only to the batch shell: the shell's trap, ``run-one``
    and the engine all get it at once (the engine frozen in shear from before the signal until it is pending for
    it, so it lands in the shear on a machine of any speed).  The run is left interrupted with a shear checkpoint,
    and the script does not requeue it; the next sweep resumes it from that checkpoint to completion."""
    out = tmp_path / "c"
    script, run_id = job_script(out, base, "loading.axial_strain=0.04")
    proc = start_task(script, tmp_path, restart_count=0, group=True)
    pid, output = signalled_in_shear(proc, out, lambda: os.killpg(proc.pid, signal.SIGTERM), signal.SIGTERM)
    run_dir = out / run_id
    assert scontrol_calls(tmp_path) == [], output
    assert "requeued" not in output, output
    wait_for(lambda: not alive(pid), "the engine to end")
    found = checkpoint.latest(str(run_dir))[1]
    assert found, output
    assert (found["stage"], found["reason"]) == ("shear", "signal"), (found, output)
    assert state.effective_state(run_dir) == "interrupted", (state.read_status(run_dir), output)
    resumed = invoke("sweep", str(TINY), "--out", str(out), *BASE, "--set", "loading.axial_strain=0.04")
    assert resumed.exit_code == 0, resumed.output
    assert state.read_status(run_dir)["status"] == "completed"
    (restart,) = json.loads((run_dir / contract.ENGINE_FILE).read_text())["restarts"]
    assert (restart["checkpoint"], restart["stage"]) == (found["seq"], "shear")
