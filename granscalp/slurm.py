"""Slurm backend: one job array per submission, a task per run, and the scheduler's view of it.

Each task runs ``python -m granscalp run-one OUT RUN_ID`` (the same code as a
local run: lock, prepare, engine, HDF5).  Config values never reach a shell
unquoted: resources are validated against strict patterns before they are
written as ``#SBATCH`` lines, paths are quoted with ``shlex.quote`` and the
job name and log path go to ``sbatch`` as separate arguments (no shell).
"""

from __future__ import annotations

import dataclasses
import json
import shlex
import shutil
import subprocess
import sys
import time
from pathlib import Path

from . import config
from .errors import CampaignError
from .state import write_atomic
from .yade_scripts.contract import RESUMABLE

SLURM_DIR = "slurm"
JOBS_FILE = "jobs.json"


def time_limit_s(text: str) -> int:
    """Seconds in a Slurm time limit: minutes, minutes:seconds, hours:minutes:seconds, days-hours,
    days-hours:minutes or days-hours:minutes:seconds (sbatch --time)."""
    days, _, rest = text.rpartition("-") if "-" in text else ("0", "", text)
    parts = [int(p) for p in rest.split(":")]
    if days != "0" or "-" in text:
        parts += [0] * (3 - len(parts))  # days-hours[:minutes[:seconds]]
        hours, minutes, seconds = parts
    elif len(parts) == 1:
        hours, minutes, seconds = 0, parts[0], 0
    elif len(parts) == 2:
        hours, (minutes, seconds) = 0, parts
    else:
        hours, minutes, seconds = parts
    return ((int(days) * 24 + hours) * 60 + minutes) * 60 + seconds


def resources_of(section: config.Slurm) -> dict:
    """The job array's resources from the config's ``slurm`` section (every key but the job name)."""
    found = dataclasses.asdict(section)
    del found["job_name"]
    return found


def script(out: Path, tasks_file: Path, n_tasks: int, resources: dict, python: str | None = None) -> str:
    """The job-array script for ``n_tasks`` runs listed one per line in ``tasks_file``.

    ``resources`` holds keys of the ``slurm`` section (:func:`resources_of`); a key it lacks takes the section's
    default.
    """
    python = python or sys.executable
    resources = {**config.defaults(config.Slurm), **resources}
    if resources["mem"] == "auto":  # sized from the runs by execute.SlurmBackend.resources_for, never written as is
        raise ValueError("slurm.script: mem 'auto' must be resolved to a size first (SlurmBackend.resources_for)")
    lines = ["#!/bin/bash", f"#SBATCH --array=0-{n_tasks - 1}%{resources['max_concurrent']}"]
    for key in ("partition", "time", "mem", "cpus_per_task"):
        value = resources.get(key)
        if value is not None:
            lines.append(f"#SBATCH --{key.replace('_', '-')}={value}")
    stop = time_limit_s(resources["time"]) - int(resources["signal_seconds"])
    lines += [
        "#SBATCH --requeue",
        "#SBATCH --open-mode=append",
        "set -uo pipefail",
        # Stop (checkpoint) signal_seconds before the limit, counted from now: a timer of our own, since
        # Slurm's --signal warning comes at once to a requeued job (22.05 counts from the old end time).
        f"export GRANSCALP_STOP_AT=$(( $(date +%s) + {max(stop, 1)} ))",
        "CHILD=; STOPPED_BY=",
        # TERM: a cancel or preemption. The run checkpoints and stays resumable; it is not requeued here.
        "trap 'STOPPED_BY=term; [ -n \"$CHILD\" ] && kill -USR1 $CHILD 2>/dev/null' TERM",
        f"TASKS={shlex.quote(str(Path(tasks_file).resolve()))}",
        'RUN_ID=$(sed -n "$((SLURM_ARRAY_TASK_ID + 1))p" "$TASKS")',
        f'{shlex.quote(python)} -m granscalp run-one {shlex.quote(str(Path(out).resolve()))} "$RUN_ID" &',
        "CHILD=$!",
        # wait returns early when a trapped signal arrives: wait again until the run itself has ended.
        "while true; do wait $CHILD; CODE=$?; kill -0 $CHILD 2>/dev/null || break; done",
        f'if [ $CODE -eq {RESUMABLE} ] && [ -z "$STOPPED_BY" ]; then',
        f'  if [ "${{SLURM_RESTART_COUNT:-0}}" -lt {int(resources["max_requeues"])} ]; then',
        '    echo "granscalp: $RUN_ID checkpointed near its time limit; requeued (${SLURM_RESTART_COUNT:-0})"',
        '    scontrol requeue "$SLURM_JOB_ID"',
        "  else",
        '    echo "granscalp: $RUN_ID checkpointed, but slurm.max_requeues is reached; not requeued"',
        "  fi",
        "fi",
        "exit $CODE",
        "",
    ]
    return "\n".join(lines)


def submit_command(script_path: Path, job_name: str, logs: Path) -> list[str]:
    """The sbatch command line (an argv list: nothing in it is parsed by a shell)."""
    return [
        "sbatch",
        "--parsable",
        f"--job-name={job_name}",
        f"--output={Path(logs).resolve()}/%A_%a.out",
        str(Path(script_path).resolve()),
    ]


def write_submission(out: Path, run_ids: list[str], resources: dict, job_name: str) -> tuple[Path, list[str]]:
    """Write the tasks file and the script; return the script path and the submit command."""
    folder = Path(out) / SLURM_DIR
    (folder / "logs").mkdir(parents=True, exist_ok=True)
    stamp = time.strftime("%Y%m%d-%H%M%S")
    tasks = folder / f"tasks-{stamp}.txt"
    write_atomic(tasks, "\n".join(run_ids) + "\n")
    path = folder / f"array-{stamp}.sh"
    write_atomic(path, script(out, tasks, len(run_ids), resources))
    path.chmod(0o755)
    return path, submit_command(path, job_name, folder / "logs")


def submit(out: Path, command: list[str], run_ids: list[str], script_path: Path) -> str:
    """Run sbatch; record the job id and its tasks in ``<out>/slurm/jobs.json``; return the id."""
    if shutil.which("sbatch") is None:
        raise CampaignError("backend slurm: expected 'sbatch' on PATH, got none (is Slurm installed here?)")
    done = subprocess.run(command, capture_output=True, text=True, check=False)
    if done.returncode != 0:
        raise CampaignError(
            f"backend slurm: sbatch exited with code {done.returncode}: "
            f"{(done.stderr or done.stdout).strip().splitlines()[-1:]}; command: {shlex.join(command)}"
        )
    job_id = done.stdout.strip().split(";")[0]
    jobs = read_jobs(out)
    jobs.append({"job_id": job_id, "tasks": run_ids, "script": str(script_path), "submitted": time.time()})
    write_atomic(Path(out) / SLURM_DIR / JOBS_FILE, json.dumps(jobs, indent=1))
    return job_id


def read_jobs(out: Path) -> list[dict]:
    try:
        return json.loads((Path(out) / SLURM_DIR / JOBS_FILE).read_text())
    except (OSError, ValueError):
        return []


def task_of(out: Path) -> dict[str, dict]:
    """Run id -> its latest Slurm task: job id, array index and the task's log path."""
    found: dict[str, dict] = {}
    for job in read_jobs(out):
        for index, run_id in enumerate(job["tasks"]):
            found[run_id] = {
                "task": f"{job['job_id']}_{index}",
                "log": str(Path(out).resolve() / SLURM_DIR / "logs" / f"{job['job_id']}_{index}.out"),
            }
    return found


def scheduler_states(out: Path) -> dict[str, str]:
    """Task id ('JOB_INDEX') -> Slurm state, for this campaign's jobs that Slurm still knows."""
    jobs = read_jobs(out)
    if not jobs or shutil.which("squeue") is None:
        return {}
    ids = ",".join(j["job_id"] for j in jobs)
    done = subprocess.run(
        ["squeue", "-h", "-r", "-t", "all", "-j", ids, "-o", "%i %T"], capture_output=True, text=True, check=False
    )
    states = {}
    for line in done.stdout.splitlines():
        parts = line.split()
        if len(parts) == 2:
            states[parts[0]] = parts[1]
    return states
