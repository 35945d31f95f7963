"""`make bench`: speed and accuracy, as ratios measured side by side in one run.

    python -m benchmarks.run [accuracy] [effects] [reuse] [reduction]   (default: all)

Each engine benchmark runs the real engine on one small scene, one run at a
time (so the runs share the machine equally), and reports wall times as
ratios to a reference measured in the same invocation.  Nothing here asserts
a time.  Tables are printed and written to runs/bench/<name>.csv.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd

from granscalp import campaign, config, engine, launcher, progress, store, sweep

OUT = Path("runs/bench")
BASE = {
    "campaign": {"name": "bench"},
    "sample": {"n_particles": 400, "size_span": 0.5, "seed": 3},
    "loading": {"axial_strain": 0.06, "export_interval": 0.005, "steady_state_start": 0.02},
    "compaction": {"max_steps": 400000},
}


def run_sequentially(raw: dict, folder: Path) -> list[dict]:
    """Run every run of ``raw`` one at a time; rows of timings and results."""
    cfg = config.from_dict(raw)
    build = engine.find_build(cfg.engine.build)
    specs = sweep.expand(cfg)
    campaign.write_resolved(folder, cfg, specs, build)
    rows = []
    for spec in specs:
        reporter = progress.PlainReporter(period_s=1e9)
        reporter.started(1, 0)
        t0 = time.perf_counter()
        final = launcher.run_local([spec], folder, 1, reporter)[spec.run_id]
        row = {**spec.swept, "status": final["status"], "wall_time_s": time.perf_counter() - t0}
        if final["status"] == "completed":
            path = folder / spec.run_id / "result.h5"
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
                    "lateral_stress_error": (shear["wall_sxx"] / spec.params["loading"]["confining_pressure"] - 1)
                    .abs()
                    .mean(),
                }
            )
        rows.append(row)
    return rows


def accuracy() -> dict[str, pd.DataFrame]:
    """What accuracy costs in time: the inertial number and the time-step safety factor."""
    tables = {}
    for name, key, values, reference in (
        ("inertial_number", "loading.inertial_number", [4e-3, 1e-3, 2.5e-4], 1e-3),
        ("timestep_safety", "engine.timestep_safety", [0.8, 0.5, 0.3], 0.5),
    ):
        table = pd.DataFrame(run_sequentially({**BASE, "sweep": {"grid": {key: values}}}, OUT / name))
        # The runs share one compacted packing (the knobs are shear parameters): compare shear-stage times.
        ref = table.loc[table[key] == reference, "shear_time_s"].iloc[0]
        table["shear_time_ratio"] = table["shear_time_s"] / ref
        tables[f"accuracy_{name}"] = table
    return tables


EVERYTHING_AT_ZERO = {
    "gravity": 0.0,
    "rolling_resistance": 0.0,
    "cohesion": 0.0,
    "contact_damping": None,
    "global_damping": 0.2,  # the CohFrict law has no contact damper; the cost per step does not depend on the value
    "energy_tracking": True,
    "exports": ["contacts", "bodies", "velocities", "history"],
}


def effects(repeats: int = 2) -> dict[str, pd.DataFrame]:
    """The cost of carrying unused effects: the paper's scene against every optional effect at zero strength."""
    rows = []
    for repeat in range(repeats):  # alternate the two scenes so drifts of the machine hit both
        for name, fx in (("paper", {}), ("every_effect_at_zero", EVERYTHING_AT_ZERO)):
            raw = {
                **BASE,
                "effects": fx,
                "compaction": {**BASE["compaction"], "reuse": False, "friction": 0.0},
                "sample": {**BASE["sample"], "seed": 3},
                "sweep": {"grid": {"s": [0.5]}},
            }
            for row in run_sequentially(raw, OUT / f"effects_{name}_{repeat}"):
                rows.append({"scene": name, "repeat": repeat, **row})
    table = pd.DataFrame(rows)
    paper = table.loc[table["scene"] == "paper", "shear_steps_per_s"].median()
    table["speed_ratio_to_paper"] = table["shear_steps_per_s"] / paper
    return {"effects": table}


def reuse() -> dict[str, pd.DataFrame]:
    """A 4-variant shear sweep (grain friction) with and without sharing the compacted packing."""
    rows = []
    for shared in (True, False):
        raw = {
            **BASE,
            "compaction": {**BASE["compaction"], "reuse": shared},
            "sweep": {"grid": {"material.friction": [0.2, 0.3, 0.4, 0.5]}},
        }
        t0 = time.perf_counter()
        runs = run_sequentially(raw, OUT / f"reuse_{shared}")
        rows.append(
            {
                "reuse": shared,
                "runs": len(runs),
                "compactions": sum(r.get("packing") == "made" for r in runs),
                "sweep_wall_time_s": time.perf_counter() - t0,
            }
        )
    table = pd.DataFrame(rows)
    reference = table.loc[~table["reuse"], "sweep_wall_time_s"].iloc[0]
    table["time_ratio_to_no_reuse"] = table["sweep_wall_time_s"] / reference
    return {"reuse": table}


def _synthetic_contacts(n: int, seed: int = 0) -> pd.DataFrame:
    rng = np.random.default_rng(seed)
    theta = rng.uniform(0, 2 * np.pi, n)
    nx, ny = np.cos(theta), np.sin(theta)
    ln = 0.1 * (1 + 0.1 * np.cos(2 * theta)) * rng.uniform(0.8, 1.2, n)
    fn = 100 * (1 + 0.4 * np.cos(2 * theta)) * rng.exponential(1.0, n)
    ft = 20 * np.sin(2 * theta) * rng.uniform(0, 1, n)
    return pd.DataFrame(
        {
            "id1": np.arange(n) + 4,
            "id2": np.arange(n) + 5,
            "nx": nx,
            "ny": ny,
            "lx": ln * nx,
            "ly": ln * ny,
            "fx": fn * nx - ft * ny,
            "fy": fn * ny + ft * nx,
            "fn": fn,
            "ft": ft,
            "wall": 0,
        }
    )


def _rows_tolist(c: pd.DataFrame):
    """Contacts as tuples from plain Python lists (the fastest pure-Python iteration)."""
    return zip(*(c[k].tolist() for k in ("nx", "ny", "lx", "ly", "fx", "fy", "fn", "ft")))


def _rows_itertuples(c: pd.DataFrame):
    """Contacts as DataFrame rows (the straightforward way to loop over a table)."""
    for row in c.itertuples(index=False):
        yield row.nx, row.ny, row.lx, row.ly, row.fx, row.fy, row.fn, row.ft


def _loop_reduction(c: pd.DataFrame, rows=_rows_tolist, n_bins: int = 36) -> dict:
    """The same numbers as the vectorized reduction, one contact at a time in plain Python."""
    import math

    sxx = syy = sxy = 0.0
    counts = [0] * n_bins
    sums = {k: [0.0] * n_bins for k in ("ln", "fn", "ft")}
    for nx, ny, lx, ly, fx, fy, fn, ft in rows(c):
        sxx += fx * lx
        syy += fy * ly
        sxy += 0.5 * (fx * ly + fy * lx)
        if ny < 0 or (ny == 0 and nx < 0):
            nx, ny = -nx, -ny
        theta = math.atan2(ny, nx) % math.pi
        k = min(int(theta / math.pi * n_bins), n_bins - 1)
        counts[k] += 1
        sums["ln"][k] += abs(lx * nx + ly * ny)
        sums["fn"][k] += fn
        sums["ft"][k] += -ft
    centres = [(k + 0.5) * math.pi / n_bins for k in range(n_bins)]
    out = {"sigma": (sxx, syy, sxy)}

    def harmonic(values, weights):
        # 3x3 normal equations of values ~ c0 + c1 cos 2t + c2 sin 2t, solved by hand (Cramer).
        basis = [(1.0, math.cos(2 * t), math.sin(2 * t)) for t in centres]
        a = [[sum(w * b[i] * b[j] for b, w in zip(basis, weights)) for j in range(3)] for i in range(3)]
        r = [sum(w * b[i] * v for b, w, v in zip(basis, weights, values)) for i in range(3)]

        def det(m):
            return (
                m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
                - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
                + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
            )

        d = det(a)
        return [det([[r[i] if j == col else a[i][j] for j in range(3)] for i in range(3)]) / d for col in range(3)]

    total = sum(counts)
    c0, c1, c2 = harmonic([n / total / (math.pi / n_bins) for n in counts], [1.0] * n_bins)
    out["a_c"] = math.hypot(c1, c2) / c0
    for key in ("ln", "fn"):
        c0, c1, c2 = harmonic([s / n for s, n in zip(sums[key], counts)], counts)
        out["a_" + key] = math.hypot(c1, c2) / c0
        if key == "fn":
            mean_fn = c0
    _, d1, d2 = harmonic([s / n for s, n in zip(sums["ft"], counts)], counts)
    out["a_ft"] = math.hypot(d1, d2) / mean_fn
    return out


def reduction(n_contacts: int = 100_000) -> dict[str, pd.DataFrame]:
    """Contacts/s of stress + the four anisotropies: vectorized against a per-contact Python loop; peak memory."""
    import tracemalloc

    from granscalp import fabric, reduce

    contacts = _synthetic_contacts(n_contacts)

    def vectorized():
        sigma = reduce.stress_tensor(contacts[["fx", "fy"]].to_numpy(), contacts[["lx", "ly"]].to_numpy(), 1.0)
        return sigma, fabric.anisotropies_fit(contacts), None

    def best_of(function, repeats):
        times = []
        for _ in range(repeats):
            t0 = time.perf_counter()
            result = function()
            times.append(time.perf_counter() - t0)
        return min(times), result

    tracemalloc.start()
    vectorized()
    peak_vectorized = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    tracemalloc.start()
    _loop_reduction(contacts)
    peak_loop = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    t_vec, (sigma, fit, _) = best_of(vectorized, 20)
    rows = []
    for name, iterate in (
        ("per-contact loop, DataFrame.itertuples (straightforward)", _rows_itertuples),
        ("per-contact loop, zipped Python lists (tuned)", _rows_tolist),
    ):
        t_loop, looped = best_of(lambda iterate=iterate: _loop_reduction(contacts, iterate), 3)
        difference = max(abs(fit[k] - looped[k]) for k in fabric.ANISOTROPIES)
        difference = max(difference, abs(sigma[0, 0] - looped["sigma"][0]) / abs(sigma[0, 0]))
        rows.append(
            {
                "method": name,
                "seconds": t_loop,
                "contacts_per_s": n_contacts / t_loop,
                "peak_memory_MB": peak_loop / 1e6,
                "vectorized_speedup": t_loop / t_vec,
                "max_difference": difference,
            }
        )
    rows.insert(
        0,
        {
            "method": "vectorized (numpy): stress + a_c, a_ln, a_fn, a_ft",
            "seconds": t_vec,
            "contacts_per_s": n_contacts / t_vec,
            "peak_memory_MB": peak_vectorized / 1e6,
            "vectorized_speedup": 1.0,
            "max_difference": 0.0,
        },
    )
    return {"reduction": pd.DataFrame(rows)}


def series() -> dict[str, pd.DataFrame]:
    """Cost of the dense stress series at N = 1000: history_period 100 (default) and 50 against a period so
    long that one row a stage is recorded; each run makes its packing (only shear times are compared), the
    baseline runs first and last."""
    raw = {
        **BASE,
        "sample": {**BASE["sample"], "n_particles": 1000},
        "loading": {"axial_strain": 0.05, "export_interval": 0.01, "steady_state_start": 0.02},
        "compaction": {"max_steps": 2_000_000},
    }
    rows = []
    for label, period in (("off", 10**9), ("100", 100), ("50", 50), ("off (again)", 10**9)):
        folder = OUT / "series" / label.split()[0] / str(len(rows))
        variant = {**raw, "engine": {"history_period": period}, "sweep": {"grid": {"s": [0.5]}}}
        (row,) = run_sequentially(variant, folder)
        rows.append({"history_period": label, **row})
    table = pd.DataFrame(rows)
    base = table.loc[table["history_period"].str.startswith("off"), "shear_time_s"].mean()
    table["shear_time_ratio"] = table["shear_time_s"] / base
    return {"series_cost": table}


def timestep() -> dict[str, pd.DataFrame]:
    """Blow-up scan of the fixed time-step factor c (dt = c sqrt(m_min / kn)) with the dashpot on: 300 disks,
    compaction must come to rest within 200,000 steps (an unstable integration never does), then 2 % shear."""
    rows = []
    for size_span, factors in ((0.02, (0.28, 0.32, 0.36)), (0.2, (0.3, 0.35, 0.4)), (0.5, (0.4, 0.45, 0.5))):
        for c in factors:
            raw = {
                **BASE,
                "sample": {**BASE["sample"], "n_particles": 300, "size_span": size_span, "seed": 1},
                "loading": {"axial_strain": 0.02, "export_interval": 0.005, "steady_state_start": 0.01},
                "compaction": {"max_steps": 200_000},
                "engine": {"fixed_timestep": c},
                "guards": {"check_period": 200},
                "sweep": {"grid": {"s": [size_span]}},
            }
            (row,) = run_sequentially(raw, OUT / "timestep" / f"s{size_span}_c{c}")
            rows.append({"c": c, **row})
    table = pd.DataFrame(rows)
    unstable = table[table["status"] != "completed"].groupby("sample.size_span")["c"].min()
    table["first_unstable_c_over_cap"] = table["sample.size_span"].map(unstable) / config.Engine().timestep_cap
    return {"timestep_scan": table}


def precision() -> dict[str, pd.DataFrame]:
    """Cost per shear step of YADE's precision builds at N = 100 (each makes its own packing), double first and
    last; and how far (q/p)* of one seed moves between builds (a chaotic system: trajectories part, so the
    difference is a seed-like scatter, not a rounding error)."""
    rows = []
    for build, strain in (
        ("double", 0.04),
        ("longdouble", 0.04),
        ("float128", 0.04),
        ("mpfr150", 0.004),
        ("double", 0.04),
    ):
        raw = {
            **BASE,
            "sample": {**BASE["sample"], "n_particles": 100, "seed": 1},
            "loading": {"axial_strain": strain, "export_interval": strain / 4, "steady_state_start": strain / 2},
            "engine": {"build": build},
            "sweep": {"grid": {"s": [0.5]}},
        }
        (row,) = run_sequentially(raw, OUT / "precision" / f"{build}_{len(rows)}")
        rows.append({"build": build, **row})
    table = pd.DataFrame(rows)
    table["time_per_step_ratio"] = (1 / table["shear_steps_per_s"]) / (
        1 / table.loc[table["build"] == "double", "shear_steps_per_s"]
    ).mean()
    return {"precision_cost": table}


def reload(sizes=(4000, 10000)) -> dict[str, pd.DataFrame]:
    """Shear steps/s on a packing read back by O.load, with its contacts as loaded or detected afresh by the
    collider (``engine.redetect_contacts``), alternated twice; all runs share one compacted packing."""
    rows = []
    for n in sizes:
        raw = {
            **BASE,
            "sample": {**BASE["sample"], "n_particles": n, "seed": 1},
            "loading": {"axial_strain": 0.006, "export_interval": 0.003, "steady_state_start": 0.003},
            "compaction": {"max_steps": 5_000_000},
            "sweep": {"grid": {"s": [0.5]}},
        }
        for repeat in range(2):
            for redetect in (False, True):
                variant = {**raw, "engine": {"redetect_contacts": redetect}}
                (row,) = run_sequentially(variant, OUT / "reload" / f"n{n}")
                rows.append({"n_particles": n, "redetect_contacts": redetect, "repeat": repeat, **row})
    table = pd.DataFrame(rows)
    base = table[~table["redetect_contacts"]].groupby("n_particles")["shear_steps_per_s"].mean()
    table["speedup"] = table["shear_steps_per_s"] / table["n_particles"].map(base)
    return {"reload_contacts": table}


def _bare(run_dir: Path, steps: int) -> float:
    """Steps/s of a bare YADE shear (benchmarks/bare_shear.py) on the packing of ``run_dir``."""
    import json
    import os
    import subprocess

    build = engine.find_build("double")
    script = Path(__file__).with_name("bare_shear.py")
    done = subprocess.run(
        [build.interpreter, str(script), build.module_path, str(run_dir.resolve()), str(steps)],
        capture_output=True,
        text=True,
        check=True,
        env={k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME", "VIRTUAL_ENV")}
        | {"OMP_NUM_THREADS": "1"},
    )
    result = json.loads(done.stdout.strip().splitlines()[-1])
    return result["steps"] / result["seconds"]


def overhead(sizes=(2000,)) -> dict[str, pd.DataFrame]:
    """Steps/s of granscalp's shear against a bare YADE loop of the same engines on the same packing, and what
    each of granscalp's periodic tasks costs (each variant leaves one out), one run at a time, bare first and
    last."""
    rows = []
    for n in sizes:
        raw = {
            **BASE,
            "sample": {**BASE["sample"], "n_particles": n, "seed": 1},
            "loading": {"axial_strain": 0.01, "export_interval": 0.002, "steady_state_start": 0.005},
            "compaction": {"max_steps": 5_000_000},
            "sweep": {"grid": {"s": [0.5]}},
        }
        folder = OUT / "overhead" / f"n{n}"
        (default,) = run_sequentially(raw, folder)
        run_dir = next(p.parent for p in folder.glob("*/result.h5"))
        steps = int(default["shear_steps"])
        rows.append({"n_particles": n, "variant": "bare YADE", "shear_steps_per_s": _bare(run_dir, steps)})
        variants = (
            ("granscalp", {}),
            ("no dense series", {"engine": {"history_period": 10**9}}),
            ("no guards", {"guards": {"check_period": 10**9}}),
            ("2 exports, not 5", {"loading": {**raw["loading"], "export_interval": 0.005}}),
            ("granscalp (again)", {}),
        )
        for label, change in variants:
            (row,) = run_sequentially({**raw, **change}, OUT / "overhead" / f"n{n}-{len(rows)}")
            rows.append({"n_particles": n, "variant": label, "shear_steps_per_s": row["shear_steps_per_s"]})
        rows.append({"n_particles": n, "variant": "bare YADE (again)", "shear_steps_per_s": _bare(run_dir, steps)})
    table = pd.DataFrame(rows)
    bare = table[table["variant"].str.startswith("bare")].groupby("n_particles")["shear_steps_per_s"].mean()
    table["ratio_to_bare"] = table["shear_steps_per_s"] / table["n_particles"].map(bare)
    return {"overhead": table}


def jobs() -> dict[str, pd.DataFrame]:
    """Wall time of one 4-run campaign (600 disks, 4 % shear, four packings) with --jobs 1 and --jobs 2, twice."""
    from click.testing import CliRunner

    from granscalp.cli import main as cli

    config_path = OUT / "jobs.yaml"
    OUT.mkdir(parents=True, exist_ok=True)
    config_path.write_text(
        "sample: {n_particles: 600}\n"
        "loading: {axial_strain: 0.04, export_interval: 0.01, steady_state_start: 0.02}\n"
        "sweep: {grid: {s: [0.2, 0.4, 0.6, 0.8]}}\n"
    )
    rows = []
    for repeat in range(2):
        for n_jobs in (1, 2):
            folder = OUT / "jobs" / f"j{n_jobs}-{repeat}"
            t0 = time.perf_counter()
            result = CliRunner().invoke(cli, ["sweep", str(config_path), "--out", str(folder), "--jobs", str(n_jobs)])
            rows.append(
                {
                    "jobs": n_jobs,
                    "repeat": repeat,
                    "exit_code": result.exit_code,
                    "wall_time_s": time.perf_counter() - t0,
                }
            )
    table = pd.DataFrame(rows)
    one = table.loc[table["jobs"] == 1, "wall_time_s"].mean()
    table["speedup_over_jobs_1"] = one / table["wall_time_s"]
    return {"jobs": table}


BENCHMARKS = {
    "jobs": jobs,
    "overhead": overhead,
    "reload": reload,
    "precision": precision,
    "timestep": timestep,
    "accuracy": accuracy,
    "effects": effects,
    "reuse": reuse,
    "reduction": reduction,
    "series": series,
}


def main(argv: list[str]) -> int:
    names = argv or list(BENCHMARKS)
    unknown = [n for n in names if n not in BENCHMARKS]
    if unknown:
        print(f"error: unknown benchmark {unknown[0]!r}; expected one of {', '.join(BENCHMARKS)}", file=sys.stderr)
        return 2
    OUT.mkdir(parents=True, exist_ok=True)
    for name in names:
        for title, table in BENCHMARKS[name]().items():
            scene = {
                "reduction": "100,000 synthetic contacts",
                "series": "1000 disks, s = 0.5, to 5 % axial strain",
                "timestep": "300 disks, fixed dt, compaction to rest then 2 % shear",
                "precision": "100 disks, s = 0.5, to 4 % axial strain (mpfr150: 0.4 %)",
                "reload": "4000 and 10,000 disks, s = 0.5, 0.6 % axial strain on one shared packing",
                "overhead": "2000 disks, s = 0.5, 1 % axial strain",
                "jobs": "4 runs of 600 disks, 4 % axial strain",
            }.get(name, f"{BASE['sample']['n_particles']} disks, s = 0.5, to 6 % axial strain")
            print(f"\n== {title} ({scene})")
            with pd.option_context("display.width", 220, "display.max_columns", None):
                print(table.to_string(index=False, float_format=lambda v: f"{v:.4g}"))
            table.to_csv(OUT / f"{title}.csv", index=False)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
