"""One way to run a campaign: plan it, hand each round to a backend, summarise it.

``granscalp sweep``, ``accuracy`` and ``calibrate`` (and the benchmarks, through :func:`run_planned`) all
run a campaign with :func:`execute`, which

* refuses a sweep of more than ``execution.confirm_above`` runs unless it is confirmed (``--yes``), and an
  output folder that is a file;
* holds the campaign lock (``state.campaign_lock``) from the first plan to the summary;
* makes the rounds (``plan.rounds``: one, or with ``sweep.target_ci`` more seeds for the points still above
  the target, ``replicates``) and gives each round's :class:`~granscalp.plan.Plan` to the backend;
* once the backend has seen every run of the last round to its end, writes ``summary.csv`` and
  ``points.csv`` and returns the :class:`Outcome`.

A backend (:class:`Backend`; the models are hydra's Launcher and signac-flow's Scheduler) executes a plan:
:class:`LocalBackend` runs its runs on this machine, ``execution.jobs`` at a time, and returns when they have
ended; :class:`SlurmBackend` submits them as one job array and returns at once, which ends the execution
here (the runs end in their Slurm tasks; ``granscalp collect`` summarises them).  :func:`preview` is the dry
run: the plan, its cost estimate and what the backend would do; it writes nothing.

The library prints nothing and never exits: the command line shows what it returns.
"""

from __future__ import annotations

import itertools
import signal
import threading
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import ClassVar, Protocol

import pandas as pd

from . import (
    campaign,
    compaction_model,
    config,
    engine,
    estimate,
    grading,
    launcher,
    memory,
    plan,
    points,
    progress,
    scatter,
    slurm,
    state,
    summary,
    sweep,
)
from .config import Config
from .errors import ConfigError
from .plan import Plan
from .progress import Reporter
from .state import RunState
from .sweep import RunSpec

#: Runs a dry run lists of a sweep larger than ``execution.confirm_above`` (their states are not read).
DRY_RUN_ROWS = 10


# ------------------------------------------------------------------ backends
@dataclass
class Launched:
    """What a backend did with one round's plan."""

    #: Run id -> final state (``status.json``'s record) of each run the backend ran to its end.
    finals: dict[str, dict] = field(default_factory=dict)
    #: True when every run of the plan has ended (the rounds go on, the summary is written); False when
    #: the runs were handed to a scheduler and end elsewhere, later.
    waited: bool = True
    #: One line for the user about what the backend did ('' for none).
    message: str = ""


class Backend(Protocol):
    """Executes the plan of a round (``launch``) and says what it would do with one (``preview``)."""

    #: The name ``execution.backend`` and ``--backend`` choose it by.
    name: ClassVar[str]

    def launch(self, folder: Path, current: Plan) -> Launched:
        """Execute ``current.to_start`` in the campaign folder ``folder`` (under the campaign lock)."""
        ...

    def preview(self, folder: Path, current: Plan) -> list[str]:
        """Text blocks a dry run shows about how the plan would be executed (nothing written)."""
        ...


class Interrupted(Exception):
    """The local backend was interrupted (Ctrl-C, SIGTERM); its running runs were stopped, and a re-run resumes."""


def raise_interrupt(signum, frame):
    """A signal handler that turns the signal (SIGTERM) into a KeyboardInterrupt."""
    raise KeyboardInterrupt(f"signal {signum}")


@dataclass
class LocalBackend:
    """Runs a plan on this machine, ``jobs`` engine processes at a time, and returns when every run has ended.

    Parameters
    ----------
    jobs
        Runs at a time.
    timeout_s
        Wall-time limit of a run (s); None: none.
    reporter
        Makes the progress display of a round (called once per round).
    """

    jobs: int = 1
    timeout_s: float | None = None
    reporter: Callable[[], Reporter] = progress.make_reporter
    name: ClassVar[str] = "local"

    @classmethod
    def from_config(cls, cfg: Config, jobs: int | None = None) -> LocalBackend:
        """``jobs`` (default ``execution.jobs``) at a time, each bounded by ``execution.timeout_s``."""
        return cls(jobs or cfg.execution.jobs, cfg.execution.timeout_s)

    def launch(self, folder: Path, current: Plan) -> Launched:
        """Run the plan's runs to their end; SIGTERM is an interrupt meanwhile (:class:`Interrupted`)."""
        specs = current.to_start
        reporter = self.reporter()
        reporter.started(len(specs), len(current.runs) - len(specs) - len(current.refused))
        main = threading.current_thread() is threading.main_thread()  # signal handlers: the main thread's only
        previous = signal.signal(signal.SIGTERM, raise_interrupt) if main else None
        try:
            finals = launcher.run_local(specs, folder, self.jobs, reporter, timeout_s=self.timeout_s)
        except KeyboardInterrupt:
            raise Interrupted("interrupted; running runs were stopped; re-run the same command to resume") from None
        finally:
            if main:
                signal.signal(signal.SIGTERM, previous)
            reporter.close()
        return Launched(finals)

    def preview(self, folder: Path, current: Plan) -> list[str]:
        """Nothing beyond the plan itself."""
        return []


@dataclass
class SlurmBackend:
    """Submits a plan as one Slurm job array (a task per run, ``granscalp run-one``) and returns at once.

    Parameters
    ----------
    resources
        The array's resources (``slurm.resources_of``: partition, time, mem, cpus_per_task, ...); ``mem`` may be
        ``"auto"``, resolved per submission by :meth:`resources_for`.
    job_name
        The array's job name.
    """

    resources: dict
    job_name: str
    name: ClassVar[str] = "slurm"

    @classmethod
    def from_config(cls, cfg: Config, jobs: int | None = None) -> SlurmBackend:
        """The ``slurm`` section's resources; the job name ``slurm.job_name`` or the campaign's name."""
        return cls(slurm.resources_of(cfg.slurm), cfg.slurm.job_name or cfg.campaign.name)

    def resources_for(self, folder: Path, current: Plan) -> tuple[dict, str]:
        """The array's resources for the plan's runs to start (at least one), and a line saying how its memory was
        set: ``slurm.mem: auto`` becomes :func:`memory.slurm_request` of the largest run's predicted peak
        (:func:`task_memory`); a configured value is kept, and the line says when it is below that peak."""
        worst = task_memory(folder, current.to_start)
        if worst is None:
            raise ValueError("slurm: no runs to start, so no resources to size")
        configured = self.resources["mem"]
        if configured != "auto":
            below = memory.request_MB(configured) < worst["task_MB"]
            warning = f"; below {memory_phrase(worst)}: the tasks may be killed" if below else ""
            return self.resources, f"slurm.mem = {configured} (as configured{warning})"
        request = memory.slurm_request(worst["task_MB"])
        return {**self.resources, "mem": request}, (
            f"slurm.mem = auto: --mem={request}, {memory.MARGIN:g} x {memory_phrase(worst)}"
        )

    def launch(self, folder: Path, current: Plan) -> Launched:
        """Write the tasks and the job script, run sbatch and record the job (``slurm.submit``)."""
        todo = [r.run_id for r in current.to_start]
        if not todo:
            return Launched(
                waited=False, message=f"slurm: nothing to submit, every run of {folder} is complete or running"
            )
        resources, how = self.resources_for(folder, current)
        script_path, command = slurm.write_submission(folder, todo, resources, self.job_name)
        job_id = slurm.submit(folder, command, todo, script_path)
        return Launched(
            waited=False,
            message=(
                f"slurm: submitted job array {job_id} ({len(todo)} tasks, at most "
                f"{self.resources['max_concurrent']} at once; {how}); follow with 'granscalp status {folder}', "
                f"then 'granscalp collect {folder}'"
            ),
        )

    def preview(self, folder: Path, current: Plan) -> list[str]:
        """The job script and the sbatch command (with placeholders for the submission's time stamp)."""
        if not current.to_start:
            return []
        where = folder / slurm.SLURM_DIR
        command = slurm.submit_command(where / "array-<stamp>.sh", self.job_name, where / "logs")
        resources, how = self.resources_for(folder, current)
        text = slurm.script(folder, where / "tasks-<stamp>.txt", len(current.to_start), resources)
        return [f"\n# memory: {how}\n# job script\n" + text, "# submit command\n" + " ".join(command)]


def task_memory(folder: Path, runs: list[RunSpec]) -> dict | None:
    """The largest predicted peak of a run's task among ``runs`` (:func:`memory.task_MB`: engine, host's
    finalization, task, in MB), with the run, its disks and threads and whether it makes its packing (its packing
    file is not there yet); None for no runs."""
    model = memory.load()
    worst = None
    for r in runs:
        n = grading.disk_count(r.params["sample"])
        makes = not campaign.packing_path(folder, r).is_file()
        peak = memory.task_MB(model, r.params, n, makes)
        if worst is None or peak["task_MB"] > worst["task_MB"]:
            threads = int(r.params["engine"]["threads"])
            worst = {**peak, "run_id": r.run_id, "n_particles": n, "threads": threads, "makes_packing": makes}
    return worst


def memory_phrase(peak: dict) -> str:
    """How the dry run and a submission name a run's predicted peak (:func:`task_memory`)."""
    making = "making its packing" if peak["makes_packing"] else "its packing made"
    return (
        f"the largest run's predicted peak, {peak['task_MB']:.0f} MB ({peak['run_id']}: {peak['n_particles']} disks, "
        f"{peak['threads']} thread{'s' if peak['threads'] > 1 else ''}, {making}; engine {peak['engine_MB']:.0f} MB, "
        f"host finalizing {peak['host_MB']:.0f} MB)"
    )


#: The backends by name (``execution.backend``, ``--backend``).
BACKENDS: dict[str, type] = {LocalBackend.name: LocalBackend, SlurmBackend.name: SlurmBackend}


def make_backend(name: str, cfg: Config, jobs: int | None = None) -> Backend:
    """The backend ``name`` set up from ``cfg`` (``jobs``: runs at a time of the local backend)."""
    return BACKENDS[name].from_config(cfg, jobs)


# ------------------------------------------------------------------ a campaign
@dataclass
class Outcome:
    """What :func:`execute` did."""

    folder: Path
    #: The last round's plan (every run of the sweep as it stands).
    plan: Plan
    #: Run id -> final state of each run the backend ran to its end, over every round ({} when submitted).
    finals: dict[str, dict] = field(default_factory=dict)
    #: The backend's line for the user ('' for none).
    message: str = ""
    #: summary.csv's rows of the sweep's runs; None when the runs were submitted (no summary yet).
    table: pd.DataFrame | None = None
    summary_path: Path | None = None

    @property
    def incomplete(self) -> pd.DataFrame:
        """The rows of runs that did not complete (empty when submitted)."""
        if self.table is None:
            return pd.DataFrame()
        return self.table[self.table["status"] != RunState.COMPLETED]

    @property
    def exit_code(self) -> int:
        """0, or 1 when some run of the sweep did not complete."""
        return 1 if len(self.incomplete) else 0

    def state_of(self, run_id: str) -> dict:
        """A run's final state: as the backend returned it, else its ``status.json`` (refused, skipped)."""
        return self.finals.get(run_id) or state.read_status(self.folder / run_id)


def refuse_unconfirmed(cfg: Config) -> None:
    """Raise ConfigError for a sweep of more than ``execution.confirm_above`` runs (counted, not expanded)."""
    n_runs = sweep.count(cfg)
    if n_runs > cfg.execution.confirm_above:
        raise ConfigError(
            f"sweep: expected at most {cfg.execution.confirm_above} runs without --yes "
            f"(execution.confirm_above), got {n_runs}; add --yes to run them all"
        )


def _refuse_file(folder: Path) -> None:
    if folder.exists() and not folder.is_dir():
        raise ConfigError(f"--out: expected a folder, got a file {folder}")


def execute(
    cfg: Config,
    folder: Path,
    backend: Backend,
    *,
    retry_failed: bool = False,
    confirmed: bool = False,
    rerun: bool = False,
    on_round: Callable[[Plan], None] | None = None,
) -> Outcome:
    """Run (or resume) the campaign ``cfg`` in ``folder`` on ``backend``: lock, rounds, summary.

    Parameters
    ----------
    cfg
        The campaign.
    folder
        Its output folder (made if missing).
    backend
        Executes each round's plan (:class:`LocalBackend`, :class:`SlurmBackend`, or any :class:`Backend`).
    retry_failed
        Start failed and unstable runs again (up to ``execution.max_attempts`` starts).
    confirmed
        Run a sweep larger than ``execution.confirm_above`` (``--yes``).
    rerun
        Start every run of the first round again, completed or not (a measurement: calibration, benchmarks).
    on_round
        Called with each round's plan before the backend gets it (to show its added seeds and refusals).

    Raises
    ------
    ConfigError
        A sweep too large unconfirmed, or ``folder`` is a file.
    CampaignError
        Another sweep holds the folder's lock.
    Interrupted
        The local backend was interrupted (the runs resume on the next call).
    """
    folder = Path(folder)
    if not confirmed:
        refuse_unconfirmed(cfg)
    _refuse_file(folder)
    build = engine.find_build(cfg.engine.build)
    folder.mkdir(parents=True, exist_ok=True)
    finals: dict[str, dict] = {}
    with state.campaign_lock(folder):
        # Planned under the lock: the folder's state is now ours alone.
        for current in plan.rounds(cfg, folder, build, retry_failed, rerun):
            if on_round is not None:
                on_round(current)
            launched = backend.launch(folder, current)
            finals.update(launched.finals)
            if not launched.waited:
                return Outcome(folder, current, finals, launched.message)
        table = summary.build(folder)
        path = summary.write(folder, table)
        points.write(folder, points.build(folder))
    return Outcome(folder, current, finals, table=table[table["run_id"].isin(current.by_id)], summary_path=path)


def run_planned(raw: dict, folder: Path, reporter: Reporter | None = None, jobs: int = 1) -> Outcome:
    """Run the raw config ``raw`` (a dict as read from YAML) as a campaign in ``folder`` to its end on this
    machine, every run started afresh: a measurement (calibration, benchmarks).

    The same :func:`execute` as a sweep (plan, refusals, campaign lock, summary), on a :class:`LocalBackend`
    of ``jobs`` runs at a time that shows nothing unless given a ``reporter``.  Each run's final state is
    ``outcome.state_of(spec.run_id)`` for ``spec`` in ``outcome.plan.runs``.
    """
    cfg = config.from_dict(raw)
    shown = reporter or progress.Silent()
    backend = LocalBackend(jobs, cfg.execution.timeout_s, reporter=lambda: shown)
    return execute(cfg, folder, backend, confirmed=True, rerun=True)


# ------------------------------------------------------------------ the dry run
@dataclass
class Preview:
    """What a sweep would do (the dry run); nothing is written."""

    folder: Path
    n_runs: int
    #: The plan; None for a sweep larger than ``execution.confirm_above`` (its states are not read).
    plan: Plan | None = None
    #: Such a sweep's first ``DRY_RUN_ROWS`` runs.
    first: list[RunSpec] = field(default_factory=list)
    #: Per run of the plan: its swept values, seed, action and the estimates of its shear's and its compaction's
    #: cost (the compaction's only on the first run to make a packing not yet made).
    rows: list[dict] = field(default_factory=list)
    #: The rates the estimate used (``estimate.load_calibration``).
    calibration: dict = field(default_factory=dict)
    #: Whether it is this machine's (``estimate.machine_check``).
    machine: dict = field(default_factory=dict)
    #: Per point, the seeds and core-hours its targets are predicted to need (``scatter.predict``; [] without one).
    prediction: list[dict] = field(default_factory=list)
    #: The compaction's fit (``compaction_model.load``) and, per fact, the packings it prices beyond what was
    #: measured (``compaction_model.outside``).
    compaction_model: dict = field(default_factory=dict)
    compaction_beyond: list[str] = field(default_factory=list)
    #: The largest predicted memory peak of a run to start (:func:`task_memory`; None for none).
    memory: dict | None = None
    #: The backend's text blocks (:meth:`Backend.preview`).
    backend_text: list[str] = field(default_factory=list)

    @property
    def core_hours(self) -> float:
        """Estimated core-hours of the runs to run: their shear and the packings they make."""
        return self.shear_core_hours + self.compaction_core_hours

    @property
    def shear_core_hours(self) -> float:
        """Estimated core-hours of shear of the runs to run."""
        return sum(row["shear_core_h"] for row in self.rows if row["action"] == "run")

    @property
    def compaction_core_hours(self) -> float:
        """Estimated core-hours of the compactions of the packings the runs to run make."""
        return sum(row["compaction_core_h"] for row in self.rows if row["action"] == "run")

    @property
    def packings_to_make(self) -> int:
        """How many packings the runs to run make."""
        return sum(1 for row in self.rows if row["action"] == "run" and row["compaction_steps"])


def preview(cfg: Config, folder: Path, backend: Backend, retry_failed: bool = False) -> Preview:
    """The dry run of :func:`execute`: its first round's plan with cost estimates, and the backend's text.

    A sweep larger than ``execution.confirm_above`` is not expanded: its first runs are listed only.
    """
    folder = Path(folder)
    n_runs = sweep.count(cfg)  # from the lists' lengths: a huge sweep is not expanded
    if n_runs > cfg.execution.confirm_above:
        return Preview(folder, n_runs, first=list(itertools.islice(sweep.iter_runs(cfg), DRY_RUN_ROWS)))
    _refuse_file(folder)
    current = plan.make(cfg, folder, retry_failed, plan.seed_counts(cfg, folder))
    calibration = estimate.load_calibration()
    machine = estimate.machine_check(calibration)
    model = compaction_model.load()
    rows, disks, packings, beyond = [], {}, set(), []
    for r in current.runs:
        row = {"run_id": r.run_id, **r.swept, "seed": r.params["sample"]["seed"], "action": current.action(r.run_id)}
        if r.run_id in current.refused:  # its grading or box cannot be made: nothing to sample or price
            none = {"box_width_dmax": None, "shear_steps": None, "shear_core_h": 0.0}
            rows.append(row | none | {"compaction_steps": None, "compaction_core_h": 0.0})
            continue
        diameters = campaign.diameters_for(r.params)
        disks[r.run_id] = len(diameters)
        speed = estimate.speed(machine, len(diameters))  # this machine over the calibration's, at this N
        row |= {
            "box_width_dmax": estimate.box_width_in_dmax(diameters, r.params["sample"]["aspect_ratio"]),
            "shear_steps": estimate.shear_steps(r.params, diameters),
            "shear_core_h": estimate.shear_core_hours(r.params, diameters, calibration, speed),
            "compaction_steps": None,
            "compaction_core_h": 0.0,
        }
        packing = campaign.packing_path(folder, r)
        if row["action"] == "run" and packing not in packings and not packing.is_file():
            packings.add(packing)
            fact = estimate.compaction_facts(r.params, diameters)
            row["compaction_steps"] = compaction_model.predict(model, fact)
            row["compaction_core_h"] = estimate.compaction_core_hours(
                len(diameters), row["compaction_steps"], calibration, speed
            )
            beyond += compaction_model.outside(model, fact)
        rows.append(row)
    prediction = []
    if cfg.sweep.target_ci is not None or cfg.sweep.target_difference_ci is not None:
        priced = [r for r in current.runs if r.run_id in disks]
        core_h = {row["run_id"]: row["shear_core_h"] for row in rows}
        prediction = scatter.predict(
            priced, disks, core_h, cfg.sweep.target_ci, cfg.sweep.target_difference_ci, cfg.sweep.max_replicates
        )
    return Preview(
        folder,
        n_runs,
        current,
        rows=rows,
        prediction=prediction,
        calibration=calibration,
        machine=machine,
        compaction_model=model,
        compaction_beyond=compaction_model.describe_outside(model, beyond),
        memory=task_memory(folder, current.to_start),
        backend_text=backend.preview(folder, current),
    )
