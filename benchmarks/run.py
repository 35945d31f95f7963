"""`make bench`: speed and accuracy, as ratios measured side by side in one run.

    python -m benchmarks.run [scaling] [overhead] [overhead_10k] [accuracy] ...   (default: all but OPTIONAL)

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

from granscalp import campaign, config, engine, launcher, state, store, sweep

OUT = Path("runs/bench")
BASE = {
    "campaign": {"name": "bench"},
    "sample": {"n_particles": 400, "size_span": 0.5, "seed": 3},
    "loading": {"axial_strain": 0.06, "export_interval": 0.005, "steady_state_start": 0.02},
    "compaction": {"max_steps": 400000},
}


def _cpu_clock() -> tuple[float, float, float]:
    """(wall clock, busy CPU seconds of the whole machine, CPU seconds of this process and its reaped children)."""
    import os
    import resource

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


def _run_alone(spec, folder: Path) -> tuple[dict, float, float]:
    """Run one planned run by itself: its final state, wall seconds and the foreign cores meanwhile."""
    t0 = time.perf_counter()
    clock = _cpu_clock()
    final = launcher.run_alone(spec, folder)
    return final, time.perf_counter() - t0, foreign_cores(clock)


def run_sequentially(raw: dict, folder: Path) -> list[dict]:
    """Run every run of ``raw`` one at a time; rows of timings and results."""
    rows = []
    for spec in campaign.write_planned(raw, folder):
        final, wall, foreign = _run_alone(spec, folder)
        row = {**spec.swept, "status": final["status"], "wall_time_s": wall, "foreign_cores": foreign}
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
        rows += _reload_rows(raw, OUT / "reload" / f"n{n}")
    return {"reload_contacts": _reload_table(rows)}


def _reload_rows(raw: dict, folder: Path) -> list[dict]:
    """``raw`` run in ``folder`` with the loaded contacts kept, then detected afresh, twice (one thread)."""
    rows = []
    for repeat in range(2):
        for redetect in (False, True):
            variant = {**raw, "engine": {**raw.get("engine", {}), "redetect_contacts": redetect}}
            (row,) = run_sequentially(variant, folder)
            n = raw["sample"]["n_particles"]
            rows.append({"n_particles": n, "redetect_contacts": redetect, "repeat": repeat, **row})
            print(f"reload: N={n} redetect={redetect}: {row.get('shear_steps_per_s', row['status'])}", flush=True)
    return rows


def _reload_table(rows: list[dict]) -> pd.DataFrame:
    """The reload rows with each run's speed over the mean of its size's runs on loaded contacts."""
    table = pd.DataFrame(rows)
    base = table[~table["redetect_contacts"]].groupby("n_particles")["shear_steps_per_s"].mean()
    table["speedup"] = table["shear_steps_per_s"] / table["n_particles"].map(base)
    return table


def _bare_run(run_dir: Path, steps: int, threads: int = 1, timing: bool = False) -> dict:
    """A bare YADE shear (benchmarks/bare_shear.py) on the packing of ``run_dir``: its JSON (steps, seconds,
    threads; with ``timing``, each engine's nanoseconds and share)."""
    import json
    import os
    import subprocess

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


def _bare(run_dir: Path, steps: int) -> tuple[float, float]:
    """Steps/s of a bare YADE shear (one thread, timer off) on the packing of ``run_dir``, and the foreign
    cores meanwhile."""
    result = _bare_run(run_dir, steps)
    return result["steps"] / result["seconds"], result["foreign_cores"]


def overhead(
    sizes=(2000,), strain: float = 0.01, title: str = "overhead", span: float = 0.5, on_scaling_packing: bool = False
) -> dict[str, pd.DataFrame]:
    """Steps/s of granscalp's shear against a bare YADE loop of the same engines on the same packing, and what
    each of granscalp's periodic tasks costs (each variant leaves one out), one run at a time, bare first and
    last.  Every variant runs in one folder, so all share the packing the first one makes (with
    ``on_scaling_packing``, the folder and packing of ``scaling`` at that N and s)."""
    rows = []
    for n in sizes:
        loading = {"axial_strain": strain, "export_interval": strain / 5, "steady_state_start": strain / 2}
        if on_scaling_packing:
            raw = {**scaling_config(n, span), "loading": loading}
            folder = OUT / "scaling" / f"n{n}_s{span}"
        else:
            raw = {
                **BASE,
                "sample": {**BASE["sample"], "n_particles": n, "seed": 1},
                "loading": loading,
                "compaction": {"max_steps": 5_000_000},
                "sweep": {"grid": {"s": [span]}},
            }
            folder = OUT / "overhead" / f"n{n}"
        (default,) = run_sequentially(raw, folder)
        run_dir = next(p.parent for p in folder.glob("*/result.h5"))
        steps = int(default["shear_steps"])
        speed, foreign = _bare(run_dir, steps)
        rows.append({"n_particles": n, "variant": "bare YADE", "shear_steps_per_s": speed, "foreign_cores": foreign})
        variants = (
            ("granscalp", {}),
            ("no dense series", {"engine": {"history_period": 10**9}}),
            ("no guards", {"guards": {"check_period": 10**9}}),
            ("2 exports, not 5", {"loading": {**raw["loading"], "export_interval": strain / 2}}),
            ("granscalp (again)", {}),
        )
        for label, change in variants:
            (row,) = run_sequentially({**raw, **change}, folder)
            rows.append(
                {
                    "n_particles": n,
                    "variant": label,
                    "shear_steps_per_s": row["shear_steps_per_s"],
                    "foreign_cores": row["foreign_cores"],
                }
            )
        speed, foreign = _bare(run_dir, steps)
        rows.append(
            {"n_particles": n, "variant": "bare YADE (again)", "shear_steps_per_s": speed, "foreign_cores": foreign}
        )
    table = pd.DataFrame(rows)
    bare = table[table["variant"].str.startswith("bare")].groupby("n_particles")["shear_steps_per_s"].mean()
    table["ratio_to_bare"] = table["shear_steps_per_s"] / table["n_particles"].map(bare)
    return {title: table}


def overhead_10k() -> dict[str, pd.DataFrame]:
    """The overhead benchmark at 10,000 disks, s = 0.2, 0.5 % of shear (~2,700 steps), on the packing of
    ``scaling`` (one compaction at 10,000 disks less); then granscalp against bare YADE alone, alternated four
    times each (bare, granscalp, granscalp, bare, ...), with two exports in the 0.5 % (4x the paper's density)."""
    tables = overhead(sizes=(10000,), strain=0.005, title="overhead_10k", span=0.2, on_scaling_packing=True)
    return {**tables, "overhead_10k_alternated": overhead_alternated(10000, 0.2, 0.005)}


def overhead_alternated(n: int, span: float, strain: float) -> pd.DataFrame:
    """Shear steps/s of granscalp (two exports in the shear: the fewest a config allows) and of the bare loop on
    the packing of ``scaling`` at (n, span), alternated bare, granscalp, granscalp, bare, twice; each against the
    mean of the bare runs."""
    raw = {
        **scaling_config(n, span),
        "loading": {"axial_strain": strain, "export_interval": strain / 2, "steady_state_start": strain / 2},
    }
    folder = OUT / "scaling" / f"n{n}_s{span}"
    (first,) = run_sequentially(raw, folder)  # not counted: it makes sure of the packing and gives the steps
    run_dir = folder / sweep.expand(config.from_dict(raw))[0].run_id
    rows = []
    for k, variant in enumerate(["bare YADE", "granscalp", "granscalp", "bare YADE"] * 2):
        if variant == "bare YADE":
            speed, foreign = _bare(run_dir, int(first["shear_steps"]))
        else:
            (row,) = run_sequentially(raw, folder)
            speed, foreign = row["shear_steps_per_s"], row["foreign_cores"]
        rows.append(
            {"n_particles": n, "order": k, "variant": variant, "shear_steps_per_s": speed, "foreign_cores": foreign}
        )
    table = pd.DataFrame(rows)
    bare = table.loc[table["variant"] == "bare YADE", "shear_steps_per_s"].mean()
    table["ratio_to_bare_mean"] = table["shear_steps_per_s"] / bare
    return table


#: Shear strain of each size in ``scaling``: >= 10 s of one-thread shear at N <= 10,000, >= 30 s above.
SCALING_STRAIN = {1000: 0.045, 10000: 0.004, 30000: 0.003, 70000: 0.002}
#: Size spans of each size in ``scaling``.  30,000 disks at s = 0.8 and 70,000 at s = 0.2 are benchmarks of their
#: own (``scaling_30k_s08``, measured 50 minutes, 34 of them its compaction; ``scaling_70k``, measured 100 minutes,
#: 80 of them its compaction); so is 70,000 at s = 0.8 (``scaling_70k_s08``, measured 2 h 45 min, 2 h 36 min of them
#: its compaction, which checkpoints, so the benchmark can be stopped and run again to go on).
SCALING_SPANS = {1000: (0.2, 0.8), 10000: (0.2, 0.8), 30000: (0.2,)}
#: The paper's shear (configs/paper.yaml): 30 % axial strain, a snapshot every 1 % (and the compacted one).
PAPER_STRAIN, PAPER_SNAPSHOTS = 0.3, 31

_HOST_PROBE = """
import json, resource, sys, tempfile, time
from pathlib import Path
from granscalp import reduce, store
run_dir, copies = Path(sys.argv[1]), int(sys.argv[2])
files = sorted((run_dir / "snapshots").glob("snap_*.npz"))
t0 = time.perf_counter()
snaps = []
for k in range(copies):
    snap = store.read_snapshot(files[k % len(files)])
    snap["index"] = k
    snaps.append(snap)
tables, _ = store.read_history(run_dir)
t1 = time.perf_counter()
reduced = reduce.reduce_snapshots(snaps, json.load(open(run_dir / "params.json"))["sample"]["thickness"])
t2 = time.perf_counter()
with tempfile.TemporaryDirectory() as tmp:
    path = Path(tmp) / "result.h5"
    store.write_run(path, {"run_id": "probe"}, snaps, {**tables, "reduced": reduced})
    t3 = time.perf_counter()
    size = path.stat().st_size
print(json.dumps({"read_s": t1 - t0, "reduce_s": t2 - t1, "write_s": t3 - t2, "h5_bytes": size,
                  "contacts": sum(len(s["contacts"]) for s in snaps),
                  "peak_rss_bytes": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024}))
"""


def _host_probe(run_dir: Path, copies: int) -> dict:
    """What the host's finalization of a run with ``copies`` snapshots (the run's own, repeated) costs, in a fresh
    process: seconds to parse the exports, reduce them and write result.h5, its size, the process's peak RSS."""
    import json
    import subprocess

    done = subprocess.run(
        [sys.executable, "-c", _HOST_PROBE, str(run_dir), str(copies)],
        capture_output=True,
        text=True,
        check=True,
        cwd=Path(__file__).resolve().parent.parent,
    )
    return json.loads(done.stdout.strip().splitlines()[-1])


#: Compaction settings of ``scaling`` beyond the defaults, by N: what makes the largest packings affordable on
#: 2 cores.  The walls still reach the confining stress to 1 %; the grains are let rest at an unbalanced-force
#: ratio of 0.05, not 0.01 (at 10,000 disks, s = 0.8, the stresses were within 1 % after half the steps of a
#: compaction to 0.01; the second half lets the kinetic energy decay, and the contacts grow from 88 % to all).
SCALING_COMPACTION: dict[int, dict] = {30000: {"unbalanced_force": 0.05}, 70000: {"unbalanced_force": 0.05}}


def scaling_config(n: int, s: float) -> dict:
    """The raw config of ``scaling`` at N = ``n``, size span ``s`` (seed 1; the packing is shared by its runs)."""
    strain = SCALING_STRAIN[n]
    return {
        **BASE,
        "sample": {**BASE["sample"], "n_particles": n, "size_span": s, "seed": 1},
        "loading": {"axial_strain": strain, "export_interval": min(0.01, strain / 2), "steady_state_start": strain / 2},
        "compaction": {"max_steps": 50_000_000, **SCALING_COMPACTION.get(n, {})},
        "sweep": {"grid": {"s": [s]}},
    }


def _scaling_run(raw: dict, folder: Path, threads: int) -> dict:
    """One shear run of ``scaling`` with ``engine.threads`` = ``threads``: speed, memory, sizes, export costs."""
    import json

    (spec,) = campaign.write_planned({**raw, "engine": {"threads": threads}}, folder)
    final, wall, foreign = _run_alone(spec, folder)
    run_dir = folder / spec.run_id
    n = spec.params["sample"]["n_particles"]
    row = {
        "n_particles": n,
        "s": spec.params["sample"]["size_span"],
        "threads": threads,
        "status": final["status"],
        "foreign_cores": foreign,
    }
    if final["status"] != "completed":
        return {**row, "reason": final.get("reason", "")}
    info = json.loads((run_dir / "engine.json").read_text())
    shear_exports = info["exports"].get("shear", {"count": 0, "seconds": 0.0, "contacts": 0})
    snapshots = sorted((run_dir / "snapshots").glob("snap_*.npz"))
    t_read = time.perf_counter()
    parsed = store.read_snapshots(run_dir)
    parse_s = time.perf_counter() - t_read
    status = state.read_status(run_dir)
    prep = info["preparation"]
    steps, shear_s = info["shear_steps"], info["timings"]["shear_s"]
    return {
        **row,
        "threads_yade": info["threads"],
        "packing": info["packing"],
        "run_dir": str(run_dir),
        "compaction_steps": prep["compaction_steps"],
        "compaction_s": prep.get("compaction_s"),  # absent from packings made before it was recorded
        "compaction_threads": prep.get("threads"),
        "placement_s": prep.get("placement_s"),
        "axial_strain": spec.params["loading"]["axial_strain"],
        "shear_steps": steps,
        "shear_s": shear_s,
        "steps_per_s": steps / shear_s,
        "particle_steps_per_s": n * steps / shear_s,
        "peak_rss_MB": info["peak_rss_bytes"] / 1e6,
        "snapshot_MB": snapshots[-1].stat().st_size / 1e6,
        "snapshot_contacts": shear_exports["contacts"] / max(shear_exports["count"], 1),
        "n_snapshots": len(snapshots),
        "result_h5_MB": (run_dir / "result.h5").stat().st_size / 1e6,
        "export_s": info["timings"]["export_s"],
        "shear_exports": shear_exports["count"],
        "export_s_per_snapshot": shear_exports["seconds"] / max(shear_exports["count"], 1),
        "export_contacts_per_s": shear_exports["contacts"] / shear_exports["seconds"],
        "parse_s": parse_s,
        "parse_contacts_per_s": sum(len(snap["contacts"]) for snap in parsed) / parse_s,
        "finalize_s": status["finalize_s"],
        "engine_total_s": info["timings"]["total_s"],
        "wall_time_s": wall,
        # Engine exports + the host's whole finalization (parse, reduce, write result.h5) over the run's wall time.
        "export_parse_share": (info["timings"]["export_s"] + status["finalize_s"]) / wall,
    }


def scaling(
    spans_by_n: dict | None = None, threads=(1, 2), repeats: int = 2, title: str = "scaling"
) -> dict[str, pd.DataFrame]:
    """Shear-stage speed at N = 1,000 ... 70,000 disks, s = 0.2 and 0.8, engine.threads 1 and 2, alternated
    (2, 1, 1, 2: the packing is made by the first, with 2 threads, and shared by the rest: engine.threads is
    not part of the preparation key); per run peak RSS, snapshot and result.h5 sizes, export and parse costs;
    per (N, s) the collider's and InteractionLoop's share of a step (a separate, timed bare YADE run, each
    thread count), and the host's finalization of a paper-length run (31 snapshots) measured on the run's own.
    ``spans_by_n``: N -> size spans (default SCALING_SPANS)."""
    spans_by_n = spans_by_n or SCALING_SPANS
    rows, shares, hosts = [], [], []
    # ABBA: the larger thread count first (it makes the packing faster), then 1, 1, then the larger again.
    order = [threads[-1], threads[0], threads[0], threads[-1]][: 2 * repeats]
    for n, spans in spans_by_n.items():
        for s in spans:
            raw = scaling_config(n, s)
            folder = OUT / "scaling" / f"n{n}_s{s}"
            runs = []
            for k, t in enumerate(order):
                row = _scaling_run(raw, folder, t)
                row["repeat"] = k
                runs.append(row)
                print(f"scaling: N={n} s={s} threads={t}: {row.get('steps_per_s', row['status'])}", flush=True)
            rows += runs
            done = [r for r in runs if r["status"] == "completed"]
            if not done:
                continue
            one = [r for r in done if r["threads"] == threads[0]] or done
            run_dir = Path(one[-1]["run_dir"])
            # A timed bare run of ~6 s (at one thread's measured speed), each thread count.
            steps = max(150, int(6 * np.mean([r["steps_per_s"] for r in one])))
            for t in threads:
                result = _bare_run(run_dir, steps, threads=t, timing=True)
                share = result["share"]
                shares.append(
                    {
                        "n_particles": n,
                        "s": s,
                        "threads": t,
                        "threads_yade": result["threads"],
                        "steps": steps,
                        "steps_per_s_timed": steps / result["seconds"],
                        "foreign_cores": result["foreign_cores"],
                        "collider_share": share.get("InsertionSortCollider", 0.0),
                        "interaction_loop_share": share.get("InteractionLoop", 0.0),
                        "newton_share": share.get("NewtonIntegrator", 0.0),
                        "timestepper_share": share.get("GlobalStiffnessTimeStepper", 0.0),
                        "other_share": 1.0
                        - sum(
                            share.get(k, 0.0)
                            for k in (
                                "InsertionSortCollider",
                                "InteractionLoop",
                                "NewtonIntegrator",
                                "GlobalStiffnessTimeStepper",
                            )
                        ),
                    }
                )
            if n in (10000, max(spans_by_n)):
                probe = _host_probe(run_dir, PAPER_SNAPSHOTS)
                host_rss, h5_bytes = probe.pop("peak_rss_bytes"), probe.pop("h5_bytes")
                ref = one[-1]
                steps_paper = ref["shear_steps"] / ref["axial_strain"] * PAPER_STRAIN
                shear_paper_s = steps_paper / ref["steps_per_s"]
                host_s = probe["read_s"] + probe["reduce_s"] + probe["write_s"]
                export_paper_s = PAPER_SNAPSHOTS * ref["export_s_per_snapshot"]
                hosts.append(
                    {
                        "n_particles": n,
                        "s": s,
                        "snapshots": PAPER_SNAPSHOTS,
                        **probe,
                        "host_peak_rss_MB": host_rss / 1e6,
                        "h5_MB": h5_bytes / 1e6,
                        "paper_shear_steps": steps_paper,
                        "paper_shear_h_1thread": shear_paper_s / 3600,
                        "paper_export_s": export_paper_s,
                        "paper_host_s": host_s,
                        "paper_export_parse_share": (export_paper_s + probe["read_s"] + probe["write_s"])
                        / (shear_paper_s + export_paper_s + host_s),
                        "paper_export_parse_reduce_share": (export_paper_s + host_s)
                        / (shear_paper_s + export_paper_s + host_s),
                    }
                )
    table = pd.DataFrame(rows)
    if "steps_per_s" in table:
        base = table[table["threads"] == threads[0]].groupby(["n_particles", "s"])["steps_per_s"].mean()
        key = list(zip(table["n_particles"], table["s"]))
        table["speedup_over_1_thread"] = table["steps_per_s"] / pd.Series(key).map(base).to_numpy()
    tables = {title: table.drop(columns=["run_dir"], errors="ignore"), f"{title}_timing": pd.DataFrame(shares)}
    if hosts:
        tables[f"{title}_host"] = pd.DataFrame(hosts)
    return tables


def scaling_70k() -> dict[str, pd.DataFrame]:
    """``scaling`` at 70,000 disks, s = 0.2, then ``reload`` on its packing (100 minutes on 2 cores, 80 of them
    the compaction)."""
    tables = scaling({70000: (0.2,)}, title="scaling_70k")
    n, s = 70000, 0.2
    tables["reload_70k"] = _reload_table(_reload_rows(scaling_config(n, s), OUT / "scaling" / f"n{n}_s{s}"))
    return tables


def scaling_30k_s08() -> dict[str, pd.DataFrame]:
    """``scaling`` at 30,000 disks, s = 0.8 (measured 50 min on 2 cores: its compaction took 2.5x the steps of
    s = 0.2)."""
    return scaling({30000: (0.8,)}, title="scaling_30k_s08")


def scaling_70k_s08() -> dict[str, pd.DataFrame]:
    """``scaling`` at 70,000 disks, s = 0.8, each thread count once (2, then 1).

    Its compaction (135,511 steps, 2.36x those of s = 0.2: 2 h 36 min on 2 cores) checkpoints every
    ``execution.checkpoint_minutes``: stopped with Ctrl-C (the engine checkpoints on the SIGTERM that follows),
    the same command goes on from the checkpoint, and the packing records the compaction's steps and engine
    seconds over every process.
    """
    return scaling({70000: (0.8,)}, repeats=1, title="scaling_70k_s08")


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
    "scaling": scaling,
    "scaling_70k": scaling_70k,
    "scaling_30k_s08": scaling_30k_s08,
    "scaling_70k_s08": scaling_70k_s08,
    "jobs": jobs,
    "overhead": overhead,
    "overhead_10k": overhead_10k,
    "reload": reload,
    "precision": precision,
    "timestep": timestep,
    "accuracy": accuracy,
    "effects": effects,
    "reuse": reuse,
    "reduction": reduction,
    "series": series,
}


#: Run only when named (too long for ``make bench``).
OPTIONAL = {"scaling_70k", "scaling_30k_s08", "scaling_70k_s08"}


def main(argv: list[str]) -> int:
    names = argv or [name for name in BENCHMARKS if name not in OPTIONAL]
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
                "overhead_10k": "10,000 disks, s = 0.2, 0.5 % axial strain",
                "scaling": "1,000-30,000 disks, s = 0.2 and 0.8, 4.5 % (1,000) to 0.3 % (30,000) axial strain",
                "scaling_70k": "70,000 disks, s = 0.2, 0.2 % axial strain; reload on its packing",
                "scaling_30k_s08": "30,000 disks, s = 0.8, 0.3 % axial strain",
                "scaling_70k_s08": "70,000 disks, s = 0.8, 0.2 % axial strain",
                "jobs": "4 runs of 600 disks, 4 % axial strain",
            }.get(name, f"{BASE['sample']['n_particles']} disks, s = 0.5, to 6 % axial strain")
            print(f"\n== {title} ({scene})")
            with pd.option_context("display.width", 220, "display.max_columns", None):
                print(table.to_string(index=False, float_format=lambda v: f"{v:.4g}"))
            table.to_csv(OUT / f"{title}.csv", index=False)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
