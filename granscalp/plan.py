"""What a sweep does in a campaign folder: one :class:`Plan` per round, executed by every backend.

A plan says, for each run of the sweep, whether it starts now (``todo``), is refused before it starts
(``refused``, with the reason a user can act on) or is left alone (``skipped``: completed, running,
failed, unstable, exhausted).  The dry run prints a plan; ``execute`` gives it to a backend: the local
one runs its ``todo``, the Slurm one submits it.  With ``sweep.target_ci`` a sweep has rounds:
:func:`rounds` yields a plan, waits for its caller to execute it, and re-plans with the seeds the
finished points still need (``replicates``).  Planning reads the folder only; :func:`rounds` writes
``campaign.yaml`` and the refusals, and must run under the campaign lock.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

from . import campaign, guards, replicates, state, sweep
from .config import Config
from .engine import Build
from .sweep import RunSpec


@dataclass
class Plan:
    """One round of a sweep in one folder."""

    runs: list[RunSpec]
    todo: list[str]
    skipped: dict[str, str]
    refused: dict[str, str]
    #: Seeds this round adds to points above ``sweep.target_ci`` (0 in the first round).
    added_seeds: int = 0
    #: What runs to start should know (``guards.advice``), by run id.
    notes: dict[str, str] = field(default_factory=dict)
    by_id: dict[str, RunSpec] = field(init=False)

    def __post_init__(self) -> None:
        self.by_id = {r.run_id: r for r in self.runs}

    @property
    def to_start(self) -> list[RunSpec]:
        """The runs to start, refusals left out."""
        return [self.by_id[i] for i in self.todo if i not in self.refused]

    def action(self, run_id: str) -> str:
        """What the plan does with a run: run, refuse or skip (why)."""
        if run_id in self.refused:
            return "refuse"
        return "run" if run_id in self.todo else f"skip ({self.skipped[run_id]})"

    def note_lines(self) -> list[str]:
        """The notes, each once, with how many runs (and the first) it concerns."""
        by_note: dict[str, list[str]] = {}
        for run_id, note in self.notes.items():
            by_note.setdefault(note, []).append(run_id)
        return [f"note: {note} ({len(ids)} runs, e.g. {ids[0]})" for note, ids in by_note.items()]


def seed_counts(cfg: Config, folder: Path) -> dict[str, int]:
    """Seeds per point that ``sweep.target_ci`` and ``sweep.target_difference_ci`` have planned from the finished
    runs in ``folder`` (the larger where both ask; {} without either)."""
    counts: dict[str, int] = {}
    if cfg.sweep.target_ci is not None:
        counts = replicates.grow(folder, cfg.sweep.target_ci, cfg.sweep.max_replicates)
    if cfg.sweep.target_difference_ci is not None:
        more = replicates.grow_differences(folder, cfg.sweep.target_difference_ci, cfg.sweep.max_replicates)
        counts = {k: max(counts.get(k, 0), more.get(k, 0)) for k in counts.keys() | more.keys()}
    return counts


def make(
    cfg: Config, folder: Path, retry_failed: bool, counts: dict[str, int] | None = None, rerun: bool = False
) -> Plan:
    """The plan of the sweep in ``folder`` now (reads the run states; writes nothing).

    ``counts`` are the seeds per point (:func:`seed_counts`); ``rerun`` starts every run, whatever its state.
    """
    runs = sweep.expand(cfg, counts)
    todo, skipped = state.plan([r.run_id for r in runs], folder, retry_failed, cfg.execution.max_attempts, rerun)
    limits = dataclasses.asdict(cfg.guards)
    by_id = {r.run_id: r for r in runs}
    refused = {i: reason for i in todo if (reason := guards.refusal(by_id[i].params, limits))}
    notes = {i: note for i in todo if i not in refused and (note := guards.advice(by_id[i].params))}
    return Plan(runs, todo, skipped, refused, notes=notes)


def rounds(cfg: Config, folder: Path, build: Build, retry_failed: bool, rerun: bool = False) -> Iterator[Plan]:
    """Plans of successive rounds (under the campaign lock): each written, its refusals recorded, then yielded.

    The caller executes a plan before asking for the next.  Without ``sweep.target_ci`` there is one round;
    with it, rounds go on while finished points above the target get more seeds.  ``rerun`` starts every
    run of the first round whatever its state (later rounds start only the seeds they add).
    """
    counts = seed_counts(cfg, folder)
    added = 0
    while True:
        plan = make(cfg, folder, retry_failed, counts, rerun)
        rerun = False
        plan.added_seeds = added
        campaign.write_resolved(folder, cfg, plan.runs, build)
        for run_id, reason in plan.refused.items():
            state.write_status(folder / run_id, status=state.RunState.REFUSED, reason=reason)
        yield plan
        if cfg.sweep.target_ci is None and cfg.sweep.target_difference_ci is None:
            return
        grown = seed_counts(cfg, folder)
        added = sum(grown.values()) - len(plan.runs)
        if added <= 0:
            return
        counts = grown
