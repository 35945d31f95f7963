"""Progress display of a campaign: a live rich display on a terminal, plain lines otherwise, or nothing."""

from __future__ import annotations

import sys
import time
from typing import Protocol

from .state import RunState


class Reporter(Protocol):
    """What the local backend tells about the runs it executes."""

    def started(self, total: int, skipped: int) -> None: ...
    def run_update(self, run_id: str, progress: dict) -> None: ...
    def run_done(self, run_id: str, status: dict) -> None: ...
    def close(self) -> None: ...


class Silent:
    """A reporter that shows nothing (a measurement: calibration, benchmarks)."""

    def started(self, total: int, skipped: int) -> None:
        pass

    def run_update(self, run_id: str, progress: dict) -> None:
        pass

    def run_done(self, run_id: str, status: dict) -> None:
        pass

    def close(self) -> None:
        pass


def _eta(t0: float, done: int, remaining: int) -> str:
    if done == 0 or remaining == 0:
        return "--"
    seconds = (time.time() - t0) / done * remaining
    return f"{seconds / 60:.1f} min"


class _Counts:
    def __init__(self) -> None:
        self.total = self.done = self.failed = self.skipped = 0
        self.t0 = time.time()
        self.running: dict[str, dict] = {}

    def started(self, total: int, skipped: int) -> None:
        self.total, self.skipped = total, skipped
        self.t0 = time.time()

    @property
    def remaining(self) -> int:
        return self.total - self.done - self.failed

    def line(self) -> str:
        return (
            f"{self.done} done, {self.failed} failed, {self.remaining} remaining "
            f"({self.skipped} already complete), ETA {_eta(self.t0, self.done + self.failed, self.remaining)}"
        )


class PlainReporter(_Counts):
    """Plain lines, one per event and at most one progress line every ``period_s`` per run."""

    def __init__(self, stream=None, period_s: float = 30.0) -> None:
        super().__init__()
        self.stream = stream or sys.stderr
        self.period_s = period_s
        self._last: dict[str, float] = {}

    def _print(self, text: str) -> None:
        print(text, file=self.stream, flush=True)

    def started(self, total: int, skipped: int) -> None:
        super().started(total, skipped)
        self._print(f"campaign: {total} runs to do, {skipped} already complete")

    def run_update(self, run_id: str, progress: dict) -> None:
        now = time.time()
        if now - self._last.get(run_id, 0.0) >= self.period_s and progress:
            self._last[run_id] = now
            self._print(
                f"  {run_id}: {progress.get('stage', '?')}, step {progress.get('step', 0)}, "
                f"axial strain {progress.get('axial_strain', 0.0):.4f}"
            )

    def run_done(self, run_id: str, status: dict) -> None:
        if status["status"] == RunState.COMPLETED:
            self.done += 1
            self._print(f"  {run_id}: completed in {status['wall_time_s']:.0f} s, (q/p)* = {status['qp_star']:.3f}")
        else:
            self.failed += 1
            self._print(f"  {run_id}: {status['status']}: {status.get('reason', '')}")
        self._print(f"campaign: {self.line()}")

    def close(self) -> None:
        pass


class LiveReporter(_Counts):
    """A live table: campaign counts and ETA, and each running run's stage and strain."""

    def __init__(self) -> None:
        from rich.console import Console
        from rich.live import Live

        super().__init__()
        self.console = Console(stderr=True)
        self.live = Live(console=self.console, refresh_per_second=2, transient=False)
        self.live.start()

    def _render(self):
        from rich.console import Group
        from rich.table import Table

        table = Table(show_header=True, header_style="bold")
        for col in ("run", "stage", "step", "axial strain"):
            table.add_column(col)
        for run_id, prog in self.running.items():
            target = prog.get("target_strain") or 1.0
            strain = prog.get("axial_strain", 0.0)
            table.add_row(
                run_id,
                str(prog.get("stage", "starting")),
                str(prog.get("step", 0)),
                f"{strain:.4f} / {target:g} ({100 * strain / target:.0f} %)",
            )
        return Group(self.line(), table)

    def run_update(self, run_id: str, progress: dict) -> None:
        self.running[run_id] = progress
        self.live.update(self._render())

    def run_done(self, run_id: str, status: dict) -> None:
        self.running.pop(run_id, None)
        if status["status"] == RunState.COMPLETED:
            self.done += 1
            self.console.print(f"{run_id}: completed, (q/p)* = {status['qp_star']:.3f}")
        else:
            self.failed += 1
            self.console.print(f"{run_id}: {status['status']}: {status.get('reason', '')}")
        self.live.update(self._render())

    def close(self) -> None:
        self.live.stop()


def make_reporter() -> PlainReporter | LiveReporter:
    """A live display when stderr is a terminal, else plain lines."""
    return LiveReporter() if sys.stderr.isatty() else PlainReporter()
