"""Run states, locks and the resume plan.

A run's state lives in ``<run>/status.json``, always written whole (temporary
file + rename).  The states:

=============  ===============================================================
pending        never started (no status file)
running        an engine process is working on it (it holds ``<run>/.lock``)
completed      finished, and its ``result.h5`` opens with a summary
failed         the engine exited non-zero, timed out or its output was bad;
               retried only with ``--retry-failed``, at most ``max_attempts``
interrupted    stopped from outside (signal, Ctrl-C, granscalp killed):
               started again by the next ``sweep``
unstable       a numerical guard stopped it (see the diagnostic)
refused        not started: a hard case outside what the model supports (the reason says why)
incomplete     flagged completed, but its product is missing or unreadable
stale          a run folder no longer in the campaign's sweep: kept, never deleted
queued         (shown by ``granscalp status`` only) submitted to Slurm and waiting, or requeued
=============  ===============================================================

:class:`RunState` names them; ``status.json`` holds their values (plain strings).

A "running" status whose run lock nobody holds is an interrupted run (its
process died without saying so).  Locks are ``flock`` locks: the kernel drops
them when their holder dies, so a stale lock file never blocks anyone.
"""

from __future__ import annotations

import fcntl
import json
import os
import socket
import time
from contextlib import contextmanager
from enum import Enum
from pathlib import Path

from . import store
from .errors import CampaignError
from .yade_scripts import contract

STATUS_FILE = "status.json"
RESULT_FILE = "result.h5"
LOCK_FILE = ".lock"


class RunState(str, Enum):
    """A run's state (the module table); a ``str``, so it is written to and compared with ``status.json``'s
    strings as they are."""

    PENDING = "pending"
    RUNNING = "running"
    COMPLETED = "completed"
    FAILED = "failed"
    INTERRUPTED = "interrupted"
    UNSTABLE = "unstable"
    REFUSED = "refused"
    INCOMPLETE = "incomplete"
    STALE = "stale"
    QUEUED = "queued"

    __str__ = str.__str__
    __format__ = str.__format__


#: States a sweep starts (again); refusals are checked again at every sweep.
RESTARTABLE = (RunState.PENDING, RunState.INTERRUPTED, RunState.INCOMPLETE, RunState.REFUSED)
#: States a sweep starts again only with ``--retry-failed`` (at most ``execution.max_attempts`` starts).
RETRIED = (RunState.FAILED, RunState.UNSTABLE)
#: Why a plan leaves a failed run alone with ``--retry-failed``: it has had its ``max_attempts`` starts.
EXHAUSTED = "exhausted"


def write_atomic(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` through a temporary file, fsync and rename."""
    tmp = path.with_name(path.name + f".tmp{os.getpid()}")
    with open(tmp, "w") as fh:
        fh.write(text)
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, path)


def read_status(run_dir: Path) -> dict:
    try:
        return json.loads((Path(run_dir) / STATUS_FILE).read_text())
    except (OSError, ValueError):
        return {"status": RunState.PENDING.value}


def write_status(run_dir: Path, **fields) -> dict:
    """Replace the run's status record (``attempts`` carries over unless given)."""
    run_dir = Path(run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    fields.setdefault("attempts", read_status(run_dir).get("attempts", 0))
    status = {**fields, "updated": time.time()}
    write_atomic(run_dir / STATUS_FILE, json.dumps(status, indent=1))
    return status


def product_ok(run_dir: Path) -> bool:
    """True when ``result.h5`` exists and opens with its summary attribute."""
    path = Path(run_dir) / RESULT_FILE
    if not path.is_file():
        return False
    try:
        return "summary" in store.read_attrs(path)
    except OSError:
        return False


class _Flock:
    """An exclusive, non-blocking flock on a file, with the holder's pid and host written in it."""

    def __init__(self, path: Path) -> None:
        self.path = Path(path)
        self.fd: int | None = None

    def acquire(self) -> bool:
        self.path.parent.mkdir(parents=True, exist_ok=True)
        fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(fd)
            return False
        os.ftruncate(fd, 0)
        os.write(fd, json.dumps({"pid": os.getpid(), "host": socket.gethostname(), "since": time.time()}).encode())
        self.fd = fd
        return True

    def holder(self) -> dict:
        try:
            return json.loads(self.path.read_text() or "{}")
        except (OSError, ValueError):
            return {}

    def release(self) -> None:
        if self.fd is not None:
            fcntl.flock(self.fd, fcntl.LOCK_UN)
            os.close(self.fd)
            self.fd = None


@contextmanager
def campaign_lock(out: Path):
    """Hold ``<out>/.lock`` for the duration of a sweep; refuse if another sweep holds it."""
    lock = _Flock(Path(out) / LOCK_FILE)
    if not lock.acquire():
        who = lock.holder()
        raise CampaignError(
            f"campaign: expected no other sweep running on {out}, got one (pid {who.get('pid', '?')} on "
            f"{who.get('host', '?')}); wait for it or stop it"
        )
    try:
        yield
    finally:
        lock.release()


def run_lock(run_dir: Path) -> _Flock | None:
    """Take the run's lock (held while its engine runs); None if somebody holds it."""
    lock = _Flock(Path(run_dir) / LOCK_FILE)
    return lock if lock.acquire() else None


def run_is_active(run_dir: Path) -> bool:
    lock = run_lock(run_dir)
    if lock is None:
        return True
    lock.release()
    return False


def effective_state(run_dir: Path) -> RunState:
    """The state as the files show it now (see the module table)."""
    run_dir = Path(run_dir)
    stored = RunState(read_status(run_dir).get("status", RunState.PENDING))
    if stored == RunState.COMPLETED:
        return RunState.COMPLETED if product_ok(run_dir) else RunState.INCOMPLETE
    if stored == RunState.RUNNING and not run_is_active(run_dir):
        return RunState.INTERRUPTED
    return stored


def plan(
    run_ids: list[str], out: Path, retry_failed: bool, max_attempts: int, rerun: bool = False
) -> tuple[list[str], dict[str, str]]:
    """Which runs a sweep starts, and why each other one is left alone.

    Parameters
    ----------
    rerun
        Start every run, whatever its state (a measurement: calibration, benchmarks).

    Returns
    -------
    todo
        Run ids to start, in the given order.
    skipped
        Run id -> its state (completed, running, failed, unstable) or ``EXHAUSTED``.
    """
    todo, skipped = [], {}
    for run_id in run_ids:
        run_dir = Path(out) / run_id
        state = effective_state(run_dir)
        attempts = read_status(run_dir).get("attempts", 0)
        if rerun or state in RESTARTABLE:
            todo.append(run_id)
        elif state in RETRIED and retry_failed:
            if attempts < max_attempts:
                todo.append(run_id)
            else:
                skipped[run_id] = EXHAUSTED
        else:
            skipped[run_id] = state
    return todo, skipped


def stale_runs(out: Path, current: set[str]) -> list[str]:
    """Run folders in ``out`` that the current sweep no longer has (kept, shown as stale)."""
    out = Path(out)
    if not out.is_dir():
        return []
    return sorted(
        p.name for p in out.iterdir() if p.is_dir() and p.name not in current and (p / contract.PARAMS_FILE).is_file()
    )
