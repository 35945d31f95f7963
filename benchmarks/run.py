"""`make bench`: what accuracy costs in time, measured side by side in one run.

Each benchmark runs the real engine on one small scene while a single knob
changes, one run at a time (so the runs share the machine equally), and
reports wall time as a ratio to the reference setting beside the accuracy it
buys.  Nothing here asserts a time.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import pandas as pd

from granscalp import config, engine, launcher, progress, store, sweep

OUT = Path("runs/bench")
BASE = {
    "campaign": {"name": "bench"},
    "sample": {"n_particles": 400, "size_span": 0.5, "seed": 3},
    "loading": {"axial_strain": 0.06, "export_interval": 0.005, "steady_state_start": 0.02},
    "compaction": {"max_steps": 400000},
}


def run_knob(name: str, key: str, values: list, reference) -> pd.DataFrame:
    raw = {**BASE, "sweep": {"grid": {key: values}}}
    cfg = config.from_dict(raw)
    runs = sweep.expand(cfg)
    build = engine.find_build("double")
    folder = OUT / name
    rows = []
    for spec in runs:  # one at a time: each run has the machine to itself
        t0 = time.perf_counter()
        reporter = progress.PlainReporter(period_s=1e9)
        reporter.started(1, 0)
        final = launcher.run_local([spec], folder, build, 1, reporter)
        wall = time.perf_counter() - t0
        status = final[spec.run_id]
        if status["status"] != "completed":
            rows.append({key: spec.swept[key], "status": status["status"], "wall_time_s": wall})
            continue
        path = folder / spec.run_id / "result.h5"
        attrs = store.read_attrs(path)
        reduced = store.read_table(path, "reduced")
        shear = reduced[reduced["stage"] == "shear"]
        gap = ((shear["p"] - shear["wall_p"]).abs() / shear["wall_p"]).mean()
        lateral = ((shear["wall_sxx"] / spec.params["loading"]["confining_pressure"]) - 1).abs().mean()
        rows.append(
            {
                key: spec.swept[key],
                "status": "completed",
                "wall_time_s": wall,
                "steps": attrs["engine"]["compaction_steps"] + attrs["engine"]["shear_steps"],
                "qp_star": attrs["summary"]["qp_star"],
                "contact_vs_wall_gap": gap,
                "lateral_stress_error": lateral,
            }
        )
    table = pd.DataFrame(rows)
    ref = table.loc[table[key] == reference, "wall_time_s"].iloc[0]
    table["time_ratio"] = table["wall_time_s"] / ref
    return table


def main() -> int:
    OUT.mkdir(parents=True, exist_ok=True)
    tables = {
        "inertial_number": run_knob("inertial_number", "loading.inertial_number", [4e-3, 1e-3, 2.5e-4], 1e-3),
        "timestep_safety": run_knob("timestep_safety", "engine.timestep_safety", [0.8, 0.5, 0.3], 0.5),
    }
    with pd.option_context("display.width", 200, "display.max_columns", None):
        for name, table in tables.items():
            print(f"\n== accuracy vs time: {name} (400 disks, s = 0.5, to 6 % axial strain; ratio to the default)")
            print(table.to_string(index=False, float_format=lambda v: f"{v:.4g}"))
            table.to_csv(OUT / f"{name}.csv", index=False)
    return 0


if __name__ == "__main__":
    sys.exit(main())
