"""Executing runs: ``jobs`` engine processes at a time on this machine, and a single run (a Slurm task).

The launcher only executes; expanding the sweep is ``sweep``'s job, choosing
what to run is ``plan``'s, running a campaign (lock, rounds, summary) is
``execute``'s, showing progress is the reporter's (given by the local
backend).  While an engine runs, its run lock is held, so no other process
(a second sweep, a Slurm task) can start the same run.

Runs that share a packing (``compaction.reuse``: they differ only in shear keys) are started one at a time
until it is made: the others would only wait on the packing's lock in their engines, holding a slot that
another run could compute in.  Runs holding a checkpoint start first, so a run whose compaction was
checkpointed goes on making its packing rather than a run sharing it making it again from nothing.
"""

from __future__ import annotations

import signal
import time
from collections import deque
from dataclasses import dataclass, field
from pathlib import Path

from . import campaign, engine, state
from .errors import GranscalpError
from .progress import Reporter
from .state import RunState
from .sweep import RunSpec
from .yade_scripts import checkpoint, contract

#: Why a run was not started: its run lock is held.
HELD = "another process holds this run"


@dataclass
class Job:
    """A started engine process and the lock on its run."""

    spec: RunSpec
    run_dir: Path
    process: object
    lock: object
    build: engine.Build
    t0: float = field(default_factory=time.time)


def start_run(spec: RunSpec, out: Path) -> Job | None:
    """Lock, prepare and start one run with its own ``engine.build`` and ``engine.threads`` (so a sweep over
    either reaches each engine); None if another process holds its lock."""
    threads = int(spec.params["engine"]["threads"])
    run_dir = Path(out) / spec.run_id
    lock = state.run_lock(run_dir)
    if lock is None:
        return None
    build = engine.find_build(spec.params["engine"]["build"])
    try:
        command = campaign.prepare_run(run_dir, spec, build)
        process = engine.start(run_dir, command, threads)
    except BaseException:
        lock.release()
        raise
    attempts = state.read_status(run_dir).get("attempts", 0) + 1
    state.write_status(
        run_dir, status=RunState.RUNNING, started=time.time(), command=command, pid=process.pid, attempts=attempts
    )
    return Job(spec, run_dir, process, lock, build)


def _failed(job: Job, status: RunState, reason: str, code: int | None, elapsed: float, **extra) -> dict:
    return state.write_status(
        job.run_dir,
        status=status,
        exit_code=code,
        reason=reason,
        wall_time_s=elapsed,
        log=str(job.run_dir / contract.LOG_FILE),
        log_tail=engine.log_tail(job.run_dir),
        **extra,
    )


def timed_out(job: Job, timeout_s: float | None) -> dict | None:
    """If ``job`` ran past ``timeout_s``: stop it, mark the run failed and return its state; else None."""
    elapsed = time.time() - job.t0
    if timeout_s is None or elapsed <= timeout_s:
        return None
    engine.stop(job.process)
    try:
        return _failed(job, RunState.FAILED, f"timeout after {timeout_s:g} s (execution.timeout_s)", None, elapsed)
    finally:
        job.lock.release()


def conclude(job: Job, code: int) -> dict:
    """Turn a finished engine process into the run's final state (and its HDF5 when it succeeded)."""
    elapsed = time.time() - job.t0
    try:
        if code == -signal.SIGUSR1:
            # The scheduler's (or the task deadline's) warning reached the engine before it could handle it
            # (while Python started or YADE was imported, before the checkpointer's handlers): nothing was
            # written, so the run is resumable; it starts again.
            reason = "stopped by a signal before the engine could checkpoint; starts again"
            return _failed(job, RunState.INTERRUPTED, reason, contract.RESUMABLE, elapsed)
        if code < 0:
            return _failed(job, RunState.INTERRUPTED, f"engine killed by signal {-code}", code, elapsed)
        if code == contract.RESUMABLE:
            prog = engine.read_progress(job.run_dir)
            at, stage = prog.get("axial_strain", float("nan")), prog.get("stage", "?")
            if checkpoint.sequence(str(job.run_dir)):
                reason = f"stopped by a signal in {stage} at axial strain {at:.4f}, checkpointed; resumes from there"
            else:
                reason = f"stopped by a signal in {stage}, before any checkpoint; starts again"
            return _failed(job, RunState.INTERRUPTED, reason, code, elapsed)
        if code == contract.UNSTABLE and (job.run_dir / contract.GUARD_FILE).is_file():
            diagnostic = campaign.finalize_unstable(job.run_dir, job.spec, elapsed)
            reason = (
                f"guard {diagnostic['guard']} tripped in {diagnostic['stage']} at step {diagnostic['step']} "
                f"(axial strain {diagnostic['strain']:.4f}): {diagnostic['values']}"
            )
            return _failed(job, RunState.UNSTABLE, reason, code, elapsed, guard=diagnostic)
        if code != 0:
            return _failed(job, RunState.FAILED, f"engine exited with code {code}", code, elapsed)
        t_finalize = time.perf_counter()
        try:
            summary = campaign.finalize_run(job.run_dir, job.spec, job.build, elapsed)
        except (GranscalpError, OSError, ValueError, KeyError) as exc:
            return _failed(job, RunState.FAILED, f"post-processing failed: {exc}", code, elapsed)
        return state.write_status(
            job.run_dir,
            status=RunState.COMPLETED,
            exit_code=0,
            wall_time_s=elapsed,
            # The host's share after the engine: parse the exports, reduce them, write result.h5 (s).
            finalize_s=time.perf_counter() - t_finalize,
            qp_star=summary["qp_star"],
        )
    finally:
        job.lock.release()


def abandon(job: Job, reason: str) -> dict:
    """Stop a job's engine and mark the run interrupted (it restarts on the next sweep)."""
    engine.stop(job.process)
    try:
        return _failed(job, RunState.INTERRUPTED, reason, job.process.poll(), time.time() - job.t0)
    finally:
        job.lock.release()


def resumed_first(specs: list[RunSpec], out: Path) -> list[RunSpec]:
    """``specs`` with the runs that hold a checkpoint first, the plan's order kept otherwise."""
    return sorted(specs, key=lambda spec: not checkpoint.sequence(str(Path(out) / spec.run_id)))


#: The stage a queued run shows while an active job makes the packing it shares.
WAITING = "waiting for its packing"


def waits_for_packing(spec: RunSpec, active: dict[str, Job], packings: dict[str, Path]) -> bool:
    """True while an active job is making the packing ``spec`` shares (``packings``: each run's packing file,
    :func:`campaign.packing_path`)."""
    path = packings[spec.run_id]
    return not path.exists() and any(packings[run_id] == path for run_id in active)


def next_startable(queue: deque, active: dict[str, Job], packings: dict[str, Path]) -> RunSpec | None:
    """Take from ``queue`` the first run not waiting for its packing (:func:`waits_for_packing`); None if every
    queued run waits."""
    for i, spec in enumerate(queue):
        if not waits_for_packing(spec, active, packings):
            del queue[i]
            return spec
    return None


def run_local(
    specs: list[RunSpec],
    out: Path,
    jobs: int,
    reporter: Reporter,
    timeout_s: float | None = None,
    poll_s: float = 0.5,
) -> dict[str, dict]:
    """Run ``specs`` (already planned), ``jobs`` at a time, those sharing a packing one at a time until it is
    made, those holding a checkpoint first; return their final states."""
    queue = deque(resumed_first(specs, out))
    packings = {spec.run_id: campaign.packing_path(out, spec) for spec in specs}
    active: dict[str, Job] = {}
    final: dict[str, dict] = {}
    waiting: set[str] = set()
    try:
        while queue or active:
            while queue and len(active) < jobs:
                spec = next_startable(queue, active, packings)
                if spec is None:
                    break
                job = start_run(spec, out)
                if job is None:
                    final[spec.run_id] = {"status": RunState.RUNNING, "reason": HELD}
                    reporter.run_done(spec.run_id, final[spec.run_id])
                    continue
                active[spec.run_id] = job
            # A free slot and runs left: each of them waits for its packing.  Said once; its engine's progress
            # replaces it when it starts.
            held = [spec for spec in queue if spec.run_id not in waiting] if len(active) < jobs else []
            for spec in held:
                waiting.add(spec.run_id)
                target = spec.params["loading"]["axial_strain"]
                reporter.run_update(
                    spec.run_id, {"stage": WAITING, "step": 0, "axial_strain": 0.0, "target_strain": target}
                )
            time.sleep(poll_s)
            for run_id, job in list(active.items()):
                code = job.process.poll()
                if code is None:
                    stopped = timed_out(job, timeout_s)
                    if stopped is None:
                        reporter.run_update(run_id, engine.read_progress(job.run_dir))
                        continue
                    final[run_id] = stopped
                else:
                    final[run_id] = conclude(job, code)
                del active[run_id]
                reporter.run_done(run_id, final[run_id])
    finally:
        for job in active.values():
            abandon(job, "granscalp stopped (interrupt or signal)")
    return final


def run_one(spec: RunSpec, out: Path, timeout_s: float | None, stop_at: float | None = None) -> dict:
    """Run a single run to its end in this process (a Slurm task); return its final state.

    SIGUSR1, or the clock reaching ``stop_at`` (s since the epoch: the task's own deadline), makes the
    engine checkpoint and stop, resumable (exit code ``contract.RESUMABLE``).
    """
    if state.effective_state(Path(out) / spec.run_id) == RunState.COMPLETED:
        return state.read_status(Path(out) / spec.run_id)
    job = start_run(spec, out)
    if job is None:
        return {"status": RunState.RUNNING, "reason": HELD}
    # A scheduler's warning before the time limit: the engine checkpoints and stops (resumable).
    signal.signal(signal.SIGUSR1, lambda signum, frame: engine.signal_group(job.process, signal.SIGUSR1))
    try:
        while job.process.poll() is None:
            if stop_at is not None and time.time() >= stop_at:
                engine.signal_group(job.process, signal.SIGUSR1)
                stop_at = None
            stopped = timed_out(job, timeout_s)
            if stopped is not None:
                return stopped
            time.sleep(0.5)
    except BaseException:
        abandon(job, "task stopped (signal)")
        raise
    return conclude(job, job.process.returncode)
