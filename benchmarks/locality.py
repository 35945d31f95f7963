"""``locality``: the shear's cost per particle-step against N, with the grains' ids in random order or along x
(the engine's ``placement.spatial_order``), on one periodic packing tiled into seamless cells (issue 23)."""

from __future__ import annotations

import json

import pandas as pd

from granscalp import engine, state, store

from .common import OUT, brief_shear, run_config, yade_script


def locality(tiles=(1, 2, 4, 8), repeats: int = 2) -> dict[str, pd.DataFrame]:
    """A 1,000-disk packing compacted in a periodic cell (s = 0.5), tiled 1x1 to 8x8 (1,000 to 64,000 disks)
    and sheared at its run's strain rate, each size in both orders, alternated ``repeats`` times, one thread
    (``benchmarks/tiled_cell.py``).  Each row's rate over the random order's mean at its size
    (``ratio_to_random``) and over the mean at 1,000 disks in the same order (``ratio_to_1000``)."""
    raw = brief_shear(1000, {"grid": {"s": [0.5], "loading.boundary": ["periodic"]}})
    (run,) = run_config(raw, OUT / "locality").runs
    if run.final.get("status") != "completed":
        raise RuntimeError(f"locality: the periodic packing's run did not complete: {run.final}")
    packing = json.loads((run.dir / "params.json").read_text())["packing"]["path"]
    rate = store.read_attrs(run.dir / state.RESULT_FILE)["engine"]["strain_rate"]
    rows = []
    for repeat in range(repeats):
        for order in ("random", "x"):
            for t in tiles:
                steps = max(300, int(1.2e7 / (1000 * t * t)))
                args = [str(engine.SCRIPT_DIR), packing, str(t), order, str(steps), repr(rate)]
                row = {**yade_script("tiled_cell.py", args), "repeat": repeat}
                row["particle_steps_per_s"] = row["n"] * row["steps"] / row["seconds"]
                print(f"locality: N={row['n']} {order}: {row['particle_steps_per_s']:.3g} particle-steps/s", flush=True)
                rows.append(row)
    table = pd.DataFrame(rows)
    mean = table.groupby(["n", "order"])["particle_steps_per_s"].mean()
    table["ratio_to_random"] = [r.particle_steps_per_s / mean[(r.n, "random")] for r in table.itertuples()]
    table["ratio_to_1000"] = [r.particle_steps_per_s / mean[(1000, r.order)] for r in table.itertuples()]
    return {"locality": table}
