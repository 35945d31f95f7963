"""``threads``: what holds the second thread back (issue 23).  The locality probe's tiled periodic packing
(ids along x) at 1,000, 16,000 and 64,000 disks, sheared on one and two OpenMP threads with YADE's timer on,
so that each engine's time on two threads is set beside its time on one."""

from __future__ import annotations

import pandas as pd

from .locality import tiled_packing, tiled_shear

#: The engines a step spends its time in (the rest, together, is ``other``).
ENGINES = ("InsertionSortCollider", "InteractionLoop", "NewtonIntegrator")


def threads(tiles=(1, 4, 8), repeats: int = 2) -> dict[str, pd.DataFrame]:
    """Each size on 1 and 2 threads, alternated ``repeats`` times, timer on (``O.timingEnabled``: it costs
    time itself, so these rates are only for the parts).  Per row: the rate, each engine's nanoseconds per
    particle-step (``ns_<engine>``, ``ns_other``), and, for two threads, each part's speed-up over one thread
    at its size (``speedup_<engine>``, mean over the one-thread rows)."""
    packing, rate = tiled_packing()
    rows = []
    for repeat in range(repeats):
        for t in tiles:
            for n_threads in (1, 2):
                row = tiled_shear(packing, rate, t, "x", threads=n_threads, timing=True)
                per = float(row["n"] * row["steps"])
                nsec = row.pop("nsec")
                out = {k: row[k] for k in ("n", "steps", "seconds", "threads", "particle_steps_per_s")}
                out.update({f"ns_{e}": nsec.get(e, 0) / per for e in ENGINES}, repeat=repeat)
                out["ns_other"] = sum(v for k, v in nsec.items() if k not in ENGINES) / per
                out["foreign_cores"] = row["foreign_cores"]
                print(f"threads: N={out['n']} threads={n_threads}: {out['particle_steps_per_s']:.3g}", flush=True)
                rows.append(out)
    table = pd.DataFrame(rows)
    one = table[table.threads == 1].groupby("n").mean(numeric_only=True)
    table["speedup"] = table.particle_steps_per_s / table.n.map(one["particle_steps_per_s"])
    for part in tuple(f"ns_{e}" for e in ENGINES) + ("ns_other",):
        table[f"speedup_{part.removeprefix('ns_')}"] = table.n.map(one[part]) / table[part]
    return {"threads": table}
