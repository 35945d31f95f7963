"""What every benchmark shares: the base scene, the one way a benchmark runs a config (:func:`run_config`), the
foreign-cores measure, the bare YADE loop, and the table each benchmark prints and writes as CSV."""

from __future__ import annotations

import json
import os
import resource
import subprocess
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import pandas as pd
import yaml

from granscalp import campaign, config, engine, launcher, state, store, sweep
from granscalp.sweep import RunSpec

OUT = Path("runs/bench")
BASE = {
    "campaign": {"name": "bench"},
    "sample": {"n_particles": 400, "size_span": 0.5, "seed": 3},
    "loading": {"axial_strain": 0.06, "export_interval": 0.005, "steady_state_start": 0.02},
    "compaction": {"max_steps": 400000},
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


def run_config(raw: dict, folder: Path, jobs: int | None = None) -> Outcome:
    """Run the campaign of the raw config ``raw`` (a dict as read from YAML) in ``folder``: the one way a
    benchmark runs a config.

    Without ``jobs``: every run planned anew and run by itself, one at a time, each timed alone (so the runs
    share the machine equally; a run already complete runs again).  With ``jobs``: the campaign as
    ``granscalp sweep --jobs JOBS`` runs it (lock, rounds, summary; complete runs are kept), timed whole.
    Today the two library paths (``campaign.write_planned`` + ``launcher.run_alone``, and the CLI's sweep);
    when the library has one function to run a campaign, it replaces both here, and nowhere else.
    """
    folder = Path(folder)
    clock = _cpu_clock()
    if jobs is None:
        runs = []
        for spec in campaign.write_planned(raw, folder):
            t0, run_clock = time.perf_counter(), _cpu_clock()
            final = launcher.run_alone(spec, folder)
            runs.append(Run(spec, folder / spec.run_id, final, time.perf_counter() - t0, foreign_cores(run_clock)))
        code = int(any(run.final["status"] != "completed" for run in runs))
        return Outcome(runs, time.perf_counter() - clock[0], foreign_cores(clock), code)
    from click.testing import CliRunner

    from granscalp.cli import main as cli

    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "config.yaml"
        path.write_text(yaml.safe_dump(raw, sort_keys=False))
        t0 = time.perf_counter()
        result = CliRunner().invoke(cli, ["sweep", str(path), "--out", str(folder), "--jobs", str(jobs)])
        wall, foreign = time.perf_counter() - t0, foreign_cores(clock)
    runs = []
    for spec in sweep.expand(config.from_dict(raw)):
        final = state.read_status(folder / spec.run_id)
        runs.append(Run(spec, folder / spec.run_id, final, final.get("wall_time_s", float("nan")), foreign))
    return Outcome(runs, wall, foreign, result.exit_code)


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


def bare_run(run_dir: Path, steps: int, threads: int = 1, timing: bool = False) -> dict:
    """A bare YADE shear (benchmarks/bare_shear.py) on the packing of ``run_dir``: its JSON (steps, seconds,
    threads; with ``timing``, each engine's nanoseconds and share) and the foreign cores meanwhile."""
    build = engine.find_build("double")
    script = Path(__file__).with_name("bare_shear.py")
    clock = _cpu_clock()
    done = subprocess.run(
        [build.interpreter, str(script), build.module_path, str(run_dir.resolve()), str(steps)]
        + (["timing"] if timing else []),
        capture_output=True,
        text=True,
        check=True,
        env={k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME", "VIRTUAL_ENV")}
        | {"OMP_NUM_THREADS": str(threads)},
    )
    return {**json.loads(done.stdout.strip().splitlines()[-1]), "foreign_cores": foreign_cores(clock)}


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
