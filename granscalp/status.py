"""What ``granscalp status`` shows: each run's state merged with the scheduler's view of its task.

A row per run of the campaign (then per stale run folder): its effective state (``state``), its stage and
axial strain, attempts, exit code and reason, its newest checkpoint, and, for a campaign submitted to
Slurm, its task, the task's state in the queue and its log.  A run submitted (or requeued after a
checkpoint) and waiting in the queue shows as ``queued``.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from . import campaign, engine, slurm, state, store
from .state import RunState
from .yade_scripts import checkpoint

#: States whose stored record (reason, exit code, log tail) ``granscalp status`` prints beneath the table.
EXPLAINED = (RunState.FAILED, RunState.UNSTABLE, RunState.INTERRUPTED, RunState.REFUSED)
#: Scheduler states of a task that has not started its run yet.
WAITING = ("PENDING", "CONFIGURING")


def completed_facts(run_dir: Path) -> tuple[float, str]:
    """A completed run's final axial strain, and its flags ('drifting' when q/p still trends over the window)."""
    summary_ = store.read_attrs(run_dir / state.RESULT_FILE).get("summary", {})
    strain = summary_.get("strain_reached")
    return (np.nan if strain is None else float(strain)), ("drifting" if summary_.get("qp_drifting") else "")


def checkpoint_facts(run_dir: Path, current: RunState) -> dict:
    """The stage, strain and age (s) of an unfinished run's newest usable checkpoint (NaN without one)."""
    found = checkpoint.latest(str(run_dir), verify=False)[1] if current != RunState.COMPLETED else None
    return {
        "checkpoint_stage": found.get("stage", "") if found else "",
        "checkpoint_strain": found["strain"] if found else np.nan,
        "checkpoint_age_s": time.time() - found["written"] if found else np.nan,
    }


def rows(folder: Path) -> tuple[list[dict], dict[str, dict]]:
    """The status table of the campaign in ``folder``, and the stored record of each run to explain.

    Returns
    -------
    rows
        One dict per run (the table's columns; ``slurm_*`` columns once the campaign was submitted).
    details
        Run id -> its ``status.json`` record, its Slurm log and ``logs`` (log name -> path: the engine's, and
        the Slurm task's once submitted), for runs failed, unstable, interrupted or refused.
    """
    doc = campaign.read_resolved(folder)
    ids = [run["run_id"] for run in doc["runs"]]
    stale = state.stale_runs(folder, set(ids))
    tasks = slurm.task_of(folder)
    queue = slurm.scheduler_states(folder) if tasks else {}
    found, details = [], {}
    for run_id in ids + stale:
        run_dir = folder / run_id
        st = state.read_status(run_dir)
        current = RunState.STALE if run_id in stale else state.effective_state(run_dir)
        prog = engine.read_progress(run_dir) if current == RunState.RUNNING else {}
        if current == RunState.COMPLETED:
            strain, flags = completed_facts(run_dir)
        else:
            strain, flags = prog.get("axial_strain", np.nan), ""
        task = tasks.get(run_id, {})
        row = {
            "run_id": run_id,
            "status": current,
            "stage": prog.get("stage", ""),
            "axial_strain": strain,
            "attempts": st.get("attempts", 0),
            "exit_code": st.get("exit_code"),
            "reason": st.get("reason", ""),
            "wall_time_s": st.get("wall_time_s", np.nan),
            "flags": flags,
            **checkpoint_facts(run_dir, current),
        }
        if tasks:
            row["slurm_task"] = task.get("task", "")
            row["slurm_state"] = queue.get(task.get("task", ""), "")
            row["slurm_log"] = task.get("log", "")
            waiting = WAITING + (("RUNNING",) if current == RunState.PENDING else ())
            if current in (RunState.PENDING, RunState.INTERRUPTED) and row["slurm_state"] in waiting:
                row["status"] = RunState.QUEUED  # submitted, or requeued after a checkpoint
        found.append(row)
        if current in EXPLAINED:
            logs = {"engine log": st.get("log"), **({"slurm log": task["log"]} if task.get("log") else {})}
            details[run_id] = {**st, "slurm_log": task.get("log"), "logs": logs}
    return found, details
