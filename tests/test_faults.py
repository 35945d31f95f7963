"""Campaigns that survive: kills, interrupts, locks, edits, failures and timeouts (real engine).

Each test drives ``python -m granscalp`` as a separate process, as a user
would, and checks the files it leaves: statuses, HDF5 products (they must
open) and checksums of completed runs (they must not change on resume).
"""

from __future__ import annotations

import hashlib
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import h5py
import pandas as pd
import pytest

from granscalp import campaign, state

from .conftest import WAIT_S, copy_packings

pytestmark = pytest.mark.slow
ROOT = Path(__file__).resolve().parent.parent
FAULTS = ROOT / "configs" / "faults.yaml"


def granscalp(*args: str, **kwargs) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "granscalp", *args], capture_output=True, text=True, timeout=3600, **kwargs
    )


def _default_sigint() -> None:
    # As at a terminal: a shell's background job (nohup ... &) inherits SIGINT ignored, and Python keeps it so.
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def start(*args: str) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-m", "granscalp", *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        preexec_fn=_default_sigint,
    )


def checksums(out: Path) -> dict[str, str]:
    return {p.parent.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in out.glob("*/result.h5")}


def wait_for(predicate, timeout_s: float = WAIT_S, what: str = "condition"):
    deadline = time.time() + timeout_s
    while time.time() < deadline:
        value = predicate()
        if value:
            return value
        time.sleep(0.2)
    raise AssertionError(f"timed out waiting for {what}")


def running_engine(out: Path, stage: str = "shear") -> tuple[Path, int]:
    """The first run whose engine is running and has reached ``stage``: its folder and engine pid."""
    for status_file in out.glob("*/status.json"):
        st = json.loads(status_file.read_text())
        progress = status_file.parent / "progress.json"
        if st.get("status") == "running" and progress.is_file():
            try:
                if json.loads(progress.read_text()).get("stage") == stage:
                    return status_file.parent, st["pid"]
            except ValueError:
                continue
    return None


def alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    return Path(f"/proc/{pid}").is_dir() and "zombie" not in Path(f"/proc/{pid}/status").read_text().lower()


def assert_products_open(out: Path) -> None:
    for path in out.glob("*/result.h5"):
        with h5py.File(path, "r") as h5:
            assert "summary" in h5.attrs
            assert len(h5["snapshots"]) > 2


def test_kill_9_of_an_engine_then_resume(tmp_path, faults_packings):
    out = tmp_path / "c"
    copy_packings(faults_packings, out)
    proc = start("sweep", str(FAULTS), "--out", str(out), "--jobs", "1")
    run_dir, pid = wait_for(lambda: running_engine(out), what="an engine in shear")
    os.kill(pid, signal.SIGKILL)
    stdout, stderr = proc.communicate(timeout=WAIT_S)
    assert proc.returncode == 1, stderr
    assert state.read_status(run_dir)["status"] == "interrupted"
    assert state.read_status(run_dir)["exit_code"] == -9
    done_before = checksums(out)
    assert len(done_before) == 1, "the other run completed"
    resumed = granscalp("sweep", str(FAULTS), "--out", str(out))
    assert resumed.returncode == 0, resumed.stderr
    assert "1 runs to do, 1 already complete" in resumed.stderr
    after = checksums(out)
    assert len(after) == 2
    for run_id, digest in done_before.items():
        assert after[run_id] == digest, "a completed run's HDF5 changed on resume"
    assert_products_open(out)


def test_kill_9_of_granscalp_leaves_no_orphan_and_resumes(tmp_path, faults_packings):
    out = tmp_path / "c"
    copy_packings(faults_packings, out)
    proc = start("sweep", str(FAULTS), "--out", str(out), "--jobs", "2")
    run_dir, pid = wait_for(lambda: running_engine(out), what="an engine in shear")
    proc.kill()
    proc.communicate(timeout=WAIT_S)
    wait_for(lambda: not alive(pid), timeout_s=60, what="the orphaned engine to die with its parent")
    assert state.read_status(run_dir)["status"] == "running"  # what the killed sweep left
    assert state.effective_state(run_dir) == "interrupted"  # ... and what it means: nobody holds the run
    resumed = granscalp("sweep", str(FAULTS), "--out", str(out))
    assert resumed.returncode == 0, resumed.stderr
    assert len(checksums(out)) == 2
    assert_products_open(out)


def test_ctrl_c_stops_runs_cleanly_and_resumes(tmp_path, faults_packings):
    out = tmp_path / "c"
    copy_packings(faults_packings, out)
    proc = start("sweep", str(FAULTS), "--out", str(out), "--jobs", "2")
    run_dir, pid = wait_for(lambda: running_engine(out), what="an engine in shear")
    proc.send_signal(signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=WAIT_S)
    assert proc.returncode == 130
    assert "re-run the same command to resume" in stderr
    assert not alive(pid)
    assert state.read_status(run_dir)["status"] == "interrupted"
    assert not list(out.glob("*/result.h5.tmp")), "no half-written product"
    resumed = granscalp("sweep", str(FAULTS), "--out", str(out))
    assert resumed.returncode == 0, resumed.stderr
    assert len(checksums(out)) == 2


def test_a_second_sweep_is_refused_while_one_runs_and_a_stale_lock_is_recovered(tmp_path, faults_packings):
    out = tmp_path / "c"
    copy_packings(faults_packings, out)
    proc = start("sweep", str(FAULTS), "--out", str(out), "--jobs", "1")
    wait_for(lambda: running_engine(out), what="an engine in shear")
    second = granscalp("sweep", str(FAULTS), "--out", str(out))
    assert second.returncode == 2
    assert "expected no other sweep running" in second.stderr
    assert len(second.stderr.strip().splitlines()) == 1
    proc.send_signal(signal.SIGINT)
    proc.communicate(timeout=WAIT_S)
    # A lock file left by a dead process (pid 999999) blocks nobody: flock died with its holder.
    (out / ".lock").write_text(json.dumps({"pid": 999999, "host": "gone"}))
    resumed = granscalp("sweep", str(FAULTS), "--out", str(out))
    assert resumed.returncode == 0, resumed.stderr


def test_editing_the_sweep_runs_only_changed_points_and_keeps_stale_ones(tmp_path, faults_packings):
    out = tmp_path / "c"
    copy_packings(faults_packings, out)
    first = granscalp("sweep", str(FAULTS), "--out", str(out), "--jobs", "2")
    assert first.returncode == 0, first.stderr
    before = checksums(out)
    edited = granscalp("sweep", str(FAULTS), "--out", str(out), "--set", "sweep.grid.s=[0.3, 0.45]")
    assert edited.returncode == 0, edited.stderr
    assert "1 runs to do, 1 already complete" in edited.stderr
    after = checksums(out)
    assert len(after) == 3, "the dropped point's results are kept"
    for run_id, digest in before.items():
        assert after[run_id] == digest
    table = pd.read_csv(out / "summary.csv")
    assert sorted(table["status"]) == ["completed", "completed", "stale"]
    assert set(table.loc[table["status"] == "stale", "s"]) == {0.6}
    status = granscalp("status", str(out), "--format", "json")
    assert sorted(r["status"] for r in json.loads(status.stdout)) == ["completed", "completed", "stale"]


def test_failed_run_shows_exit_code_and_log_and_retries_are_bounded(tmp_path):
    out = tmp_path / "c"
    args = (
        "sweep",
        str(FAULTS),
        "--out",
        str(out),
        "--set",
        "sweep.grid.s=[0.3]",
        "--set",
        "compaction.max_steps=200",
        "--set",
        "execution.max_attempts=2",
    )
    first = granscalp(*args)
    assert first.returncode == 1
    status = granscalp("status", str(out))
    assert "failed" in status.stdout
    assert "exit code 1" in status.stdout
    assert "compaction did not converge" in status.stdout, "the log's last lines are shown"
    run_id = next(p.name for p in out.iterdir() if (p / "status.json").is_file())
    assert state.read_status(out / run_id)["attempts"] == 1
    again = granscalp(*args)
    assert again.returncode == 1
    assert "0 runs to do" in again.stderr, "failed runs are not retried without --retry-failed"
    retried = granscalp(*args, "--retry-failed")
    assert "1 runs to do" in retried.stderr
    assert state.read_status(out / run_id)["attempts"] == 2
    exhausted = granscalp(*args, "--retry-failed")
    assert "0 runs to do" in exhausted.stderr
    assert state.read_status(out / run_id)["attempts"] == 2


def test_timeout_fails_the_run(tmp_path):
    out = tmp_path / "c"
    result = granscalp(
        "sweep", str(FAULTS), "--out", str(out), "--set", "sweep.grid.s=[0.3]", "--set", "execution.timeout_s=1.5"
    )
    assert result.returncode == 1
    st = state.read_status(next(out.glob("*/status.json")).parent)
    assert st["status"] == "failed"
    assert "timeout" in st["reason"]


def _inet_socket_inodes() -> set[str]:
    inodes = set()
    for table in ("tcp", "tcp6", "udp", "udp6"):
        path = Path("/proc/net") / table
        if path.is_file():
            for line in path.read_text().splitlines()[1:]:
                fields = line.split()
                inodes.add(fields[9])
    return inodes


def inet_sockets_of(pid: int) -> list[str]:
    """The inet (TCP/UDP, IPv4/IPv6) sockets process ``pid`` holds."""
    inet = _inet_socket_inodes()
    found = []
    for fd in Path(f"/proc/{pid}/fd").iterdir():
        try:
            target = os.readlink(fd)
        except OSError:
            continue
        if target.startswith("socket:[") and target[8:-1] in inet:
            found.append(target)
    return found


def test_the_socket_check_sees_a_listener():
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        assert inet_sockets_of(os.getpid())


def test_a_running_engine_opens_no_network_socket(tmp_path, faults_packings):
    out = tmp_path / "c"
    copy_packings(faults_packings, out)
    proc = start("sweep", str(FAULTS), "--out", str(out), "--set", "sweep.grid.s=[0.3]")
    try:
        _run_dir, pid = wait_for(lambda: running_engine(out, stage="shear"), what="an engine in shear")
        assert inet_sockets_of(pid) == []
    finally:
        proc.send_signal(signal.SIGINT)
        proc.communicate(timeout=WAIT_S)


def test_resolved_campaign_records_the_runs_of_the_last_sweep(tmp_path, faults_packings):
    out = tmp_path / "c"
    dry = granscalp("sweep", str(FAULTS), "--out", str(out), "--dry-run")
    assert dry.returncode == 0, dry.stderr
    assert not out.exists(), "a dry run writes nothing"
    copy_packings(faults_packings, out)
    done = granscalp("sweep", str(FAULTS), "--out", str(out), "--set", "sweep.grid.s=[0.3]")
    assert done.returncode == 0, done.stderr
    assert len(campaign.read_resolved(out)["runs"]) == 1
