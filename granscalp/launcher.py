"""Local backend: run engine processes, ``jobs`` at a time, and finalize each one.

The launcher only executes; expanding the sweep is ``sweep``'s job, showing
progress is the reporter's (given by the CLI).
"""

from __future__ import annotations

import time
from collections import deque
from dataclasses import dataclass, field
from pathlib import Path
from typing import Protocol

from . import campaign, engine
from .errors import GranscalpError
from .sweep import RunSpec


class Reporter(Protocol):
    def started(self, total: int, skipped: int) -> None: ...
    def run_update(self, run_id: str, progress: dict) -> None: ...
    def run_done(self, run_id: str, status: dict) -> None: ...
    def close(self) -> None: ...


@dataclass
class _Active:
    spec: RunSpec
    run_dir: Path
    process: object
    t0: float = field(default_factory=time.time)


def _fail(run_dir: Path, reason: str, exit_code: int | None, wall_time_s: float) -> dict:
    return campaign.write_status(
        run_dir,
        status="failed",
        exit_code=exit_code,
        reason=reason,
        wall_time_s=wall_time_s,
        log=str(run_dir / "engine.log"),
        log_tail=engine.log_tail(run_dir),
    )


def run_local(
    specs: list[RunSpec],
    out: Path,
    build: engine.Build,
    jobs: int,
    reporter: Reporter,
    timeout_s: float | None = None,
    threads: int = 1,
    poll_s: float = 0.5,
) -> dict[str, dict]:
    """Run ``specs`` (already filtered to those needing a run) and return their final states."""
    queue = deque(specs)
    active: dict[str, _Active] = {}
    final: dict[str, dict] = {}
    try:
        while queue or active:
            while queue and len(active) < jobs:
                spec = queue.popleft()
                run_dir = out / spec.run_id
                command = campaign.prepare_run(run_dir, spec, build)
                campaign.write_status(run_dir, status="running", started=time.time(), command=command)
                active[spec.run_id] = _Active(spec, run_dir, engine.start(run_dir, command, threads))
            time.sleep(poll_s)
            for run_id, job in list(active.items()):
                code = job.process.poll()
                elapsed = time.time() - job.t0
                if code is None:
                    if timeout_s is not None and elapsed > timeout_s:
                        engine.stop(job.process)
                        final[run_id] = _fail(job.run_dir, f"timeout after {timeout_s:g} s", None, elapsed)
                        del active[run_id]
                        reporter.run_done(run_id, final[run_id])
                    else:
                        reporter.run_update(run_id, engine.read_progress(job.run_dir))
                    continue
                del active[run_id]
                if code != 0:
                    final[run_id] = _fail(job.run_dir, f"engine exited with code {code}", code, elapsed)
                else:
                    try:
                        summary = campaign.finalize_run(job.run_dir, job.spec, build, elapsed)
                        final[run_id] = campaign.write_status(
                            job.run_dir,
                            status="completed",
                            exit_code=0,
                            wall_time_s=elapsed,
                            qp_star=summary["qp_star"],
                        )
                    except (GranscalpError, OSError, ValueError, KeyError) as exc:
                        final[run_id] = _fail(job.run_dir, f"post-processing failed: {exc}", code, elapsed)
                reporter.run_done(run_id, final[run_id])
    finally:
        for job in active.values():
            engine.stop(job.process)
            campaign.write_status(job.run_dir, status="interrupted", reason="granscalp stopped")
    return final
