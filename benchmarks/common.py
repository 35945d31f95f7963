"""What every benchmark shares: the base scene, the one way a benchmark runs a config (:func:`run_config`), the
foreign-cores measure, the bare YADE loop, and the table each benchmark prints and writes as CSV."""

from __future__ import annotations

import argparse
import os
import resource
import time
from dataclasses import dataclass
from pathlib import Path

import pandas as pd

from granscalp import config, engine, execute, progress, state, store
from granscalp.sweep import RunSpec

OUT = Path("runs/bench")
BASE = {
    "campaign": {"name": "bench"},
    "sample": {"n_particles": 400, "size_span": 0.5, "seed": 3},
    "loading": {"axial_strain": 0.06, "export_interval": 0.005, "steady_state_start": 0.02},
    "compaction": {"max_steps": 400000},
}


def brief_shear(n: int, sweep: dict) -> dict:
    """BASE at ``n`` disks, sheared to 2 % (window from 1 %), with the sweep section ``sweep``."""
    return {
        **BASE,
        "sample": {**BASE["sample"], "n_particles": n},
        "loading": {**BASE["loading"], "axial_strain": 0.02, "steady_state_start": 0.01},
        "sweep": sweep,
    }


def _cpu_clock() -> tuple[float, float, float]:
    """(wall clock, busy CPU seconds of the whole machine, CPU seconds of this process and its reaped children)."""
    with open("/proc/stat") as fh:
        user, nice, system, _idle, _iowait, irq, softirq, steal = (int(v) for v in fh.readline().split()[1:9])
    busy = (user + nice + system + irq + softirq + steal) / os.sysconf("SC_CLK_TCK")
    own = sum(
        getattr(resource.getrusage(who), k)
        for who in (resource.RUSAGE_SELF, resource.RUSAGE_CHILDREN)
        for k in ("ru_utime", "ru_stime")
    )
    return time.perf_counter(), busy, own


def foreign_cores(since: tuple[float, float, float]) -> float:
    """Cores' worth of CPU that processes not started here used since ``since`` (a :func:`_cpu_clock`): how much
    of the machine someone else took while a figure was measured (0 on a quiet machine)."""
    now = _cpu_clock()
    return ((now[1] - since[1]) - (now[2] - since[2])) / (now[0] - since[0])


@dataclass
class Run:
    """One run of a config that :func:`run_config` ran: its plan, folder, final state, wall seconds and the
    foreign cores meanwhile (with ``jobs``, the campaign's)."""

    spec: RunSpec
    dir: Path
    final: dict
    wall_s: float
    foreign_cores: float


@dataclass
class Outcome:
    """What :func:`run_config` returns: every run, the wall seconds of them all, the foreign cores meanwhile,
    and the exit code ``granscalp sweep`` gives such a campaign (0: every run completed)."""

    runs: list[Run]
    wall_s: float
    foreign_cores: float
    exit_code: int


class _RunClock(progress.Silent):
    """A silent reporter that times each run of a one-at-a-time campaign: from the previous run's end (or the
    start) to its own end, with the foreign cores meanwhile."""

    def __init__(self) -> None:
        self.clock = _cpu_clock()
        self.runs: dict[str, tuple[float, float]] = {}

    def started(self, total: int, skipped: int) -> None:
        self.clock = _cpu_clock()

    def run_done(self, run_id: str, status: dict) -> None:
        self.runs[run_id] = (time.perf_counter() - self.clock[0], foreign_cores(self.clock))
        self.clock = _cpu_clock()


def run_config(raw: dict, folder: Path, jobs: int | None = None) -> Outcome:
    """Run the campaign of the raw config ``raw`` (a dict as read from YAML) in ``folder``: the one way a
    benchmark runs a config, through the library's one way to run a campaign (:func:`granscalp.execute.execute`).

    Without ``jobs``: every run started anew (a run already complete runs again), one at a time, each timed
    alone (so the runs share the machine equally; :func:`granscalp.execute.run_planned`).  With ``jobs``: the
    campaign as ``granscalp sweep --jobs JOBS`` runs it (complete runs are kept), timed whole.
    """
    folder = Path(folder)
    clock = _cpu_clock()
    if jobs is None:
        timer = _RunClock()
        done = execute.run_planned(raw, folder, reporter=timer, jobs=1)
    else:
        cfg = config.from_dict(raw)
        backend = execute.LocalBackend(jobs, cfg.execution.timeout_s, reporter=progress.Silent)
        done = execute.execute(cfg, folder, backend, confirmed=True)
    wall, foreign = time.perf_counter() - clock[0], foreign_cores(clock)
    runs = []
    for spec in done.plan.runs:
        final = done.state_of(spec.run_id)
        if jobs is None:  # a refused run never ran: no time
            run_wall, run_foreign = timer.runs.get(spec.run_id, (0.0, 0.0))
        else:
            run_wall, run_foreign = final.get("wall_time_s", float("nan")), foreign
        runs.append(Run(spec, folder / spec.run_id, final, run_wall, run_foreign))
    return Outcome(runs, wall, foreign, done.exit_code)


def shear_row(run: Run) -> dict:
    """A row of a run's swept values, status and timings; if it completed, its shear-stage speed and results."""
    row = {
        **run.spec.swept,
        "status": run.final["status"],
        "wall_time_s": run.wall_s,
        "foreign_cores": run.foreign_cores,
    }
    if run.final["status"] == "completed":
        path = run.dir / state.RESULT_FILE
        attrs = store.read_attrs(path)
        info = attrs["engine"]
        shear = store.read_table(path, "series")
        shear = shear[shear["stage"] == "shear"]
        row.update(
            {
                "packing": info["packing"],
                "shear_steps": info["shear_steps"],
                "shear_steps_per_s": info["shear_steps"] / info["timings"]["shear_s"],
                "shear_time_s": info["timings"]["shear_s"],
                "qp_star": attrs["summary"]["qp_star"],
                "series_rows": len(shear),
                "contact_vs_wall_gap": ((shear["p"] - shear["wall_p"]).abs() / shear["wall_p"]).mean(),
                "lateral_stress_error": (shear["wall_sxx"] / run.spec.params["loading"]["confining_pressure"] - 1)
                .abs()
                .mean(),
            }
        )
    return row


def run_sequentially(raw: dict, folder: Path) -> list[dict]:
    """Run every run of ``raw`` one at a time (:func:`run_config`); a :func:`shear_row` each."""
    return [shear_row(run) for run in run_config(raw, folder).runs]


def yade_script(name: str, args: list[str], threads: int = 1) -> dict:
    """Run ``benchmarks/<name>`` by YADE's interpreter (``engine.run_json``: the module path first, then ``args``)
    with ``threads`` OpenMP threads: the JSON it prints last and the foreign cores meanwhile."""
    clock = _cpu_clock()
    result = engine.run_json(Path(__file__).with_name(name), args, threads)
    return {**result, "foreign_cores": foreign_cores(clock)}


def bare_run(run_dir: Path, steps: int, threads: int = 1, timing: bool = False) -> dict:
    """A bare YADE shear (benchmarks/bare_shear.py) on the packing of ``run_dir``: its JSON (steps, seconds,
    threads; with ``timing``, each engine's nanoseconds and share) and the foreign cores meanwhile."""
    return yade_script("bare_shear.py", [str(run_dir.resolve()), str(steps)] + (["timing"] if timing else []), threads)


def bare(run_dir: Path, steps: int) -> tuple[float, float]:
    """Steps/s of a bare YADE shear (one thread, timer off) on the packing of ``run_dir``, and the foreign
    cores meanwhile."""
    result = bare_run(run_dir, steps)
    return result["steps"] / result["seconds"], result["foreign_cores"]


def write_table(title: str, table: pd.DataFrame, scene: str) -> None:
    """Print ``table`` under its title and scene, and write it to OUT/<title>.csv."""
    print(f"\n== {title} ({scene})")
    with pd.option_context("display.width", 220, "display.max_columns", None):
        print(table.to_string(index=False, float_format=lambda v: f"{v:.4g}"))
    table.to_csv(OUT / f"{title}.csv", index=False)


def table_model_arguments(argv: list[str] | None, doc: str, table: Path, model: Path, sources: str):
    """The command line of a benchmark that adds ``sources`` to a kept ``--table`` and fits it (``--write-model``
    writes the fit to ``model``): its parsed arguments."""
    parser = argparse.ArgumentParser(description=doc.splitlines()[0])
    parser.add_argument("sources", type=Path, nargs="*", help=sources)
    parser.add_argument("--table", type=Path, default=table)
    parser.add_argument("--write-model", action="store_true", help=f"write the fit to {model}")
    return parser.parse_args(argv)
