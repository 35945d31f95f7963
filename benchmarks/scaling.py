"""``scaling`` and its long variants: shear-stage speed at 1,000 ... 70,000 disks on 1 and 2 threads, with
memory, sizes, export and parse costs, each engine's share of a step, and the host's cost at paper length."""

from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
from granscalp.yade_scripts import contract

from granscalp import state, store

from .common import BASE, OUT, bare_run, run_config
from .reload import reload_rows, reload_table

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
    (run,) = run_config({**raw, "engine": {"threads": threads}}, folder).runs
    spec, final, wall, foreign, run_dir = run.spec, run.final, run.wall_s, run.foreign_cores, run.dir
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
    info = json.loads((run_dir / contract.ENGINE_FILE).read_text())
    shear_exports = info["exports"].get("shear", {"count": 0, "seconds": 0.0, "contacts": 0})
    snapshots = sorted((run_dir / contract.SNAPSHOT_FOLDER).glob(contract.SNAPSHOT_GLOB))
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
        "result_h5_MB": (run_dir / state.RESULT_FILE).stat().st_size / 1e6,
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
                result = bare_run(run_dir, steps, threads=t, timing=True)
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
    tables["reload_70k"] = reload_table(reload_rows(scaling_config(n, s), OUT / "scaling" / f"n{n}_s{s}"))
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
