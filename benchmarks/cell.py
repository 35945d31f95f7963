"""``cell``: the periodic cell's cost against the paper's walls (``loading.boundary``), step for step and per
strain, with the compaction each needs."""

from __future__ import annotations

import pandas as pd

from granscalp import state, store

from .common import OUT, brief_shear, run_config, shear_row


def cell(repeats: int = 2, sizes: tuple[int, ...] = (400, 2000)) -> dict[str, pd.DataFrame]:
    """Shear steps per second and shear steps of the walls and of the cell on the same disks, per size and repeat,
    one run after the other (each boundary compacts its own packing, so its compaction steps are reported too),
    and the cell's ratios to the walls of the same repeat.  The cell's servo is a Python call every control period,
    as the walls' confinement is, and a loop over the contacts every 100 of them."""
    rows = []
    for n in sizes:
        for repeat in range(repeats):
            raw = brief_shear(n, {"grid": {"s": [0.5], "loading.boundary": ["walls", "periodic"]}})
            for run in run_config(raw, OUT / f"cell_{n}_{repeat}").runs:
                row = {"n": n, "repeat": repeat, **shear_row(run)}
                if row["status"] == "completed":
                    info = store.read_attrs(run.dir / state.RESULT_FILE)["engine"]
                    row["compaction_steps"] = info["compaction_steps"]
                rows.append(row)
    table = pd.DataFrame(rows)
    walls = table[table["loading.boundary"] == "walls"].set_index(["n", "repeat"])
    for column in ("shear_steps_per_s", "shear_steps", "compaction_steps"):
        table[f"{column}_ratio_to_walls"] = [
            r[column] / walls.loc[(r["n"], r["repeat"]), column] for _, r in table.iterrows()
        ]
    return {"cell": table}
