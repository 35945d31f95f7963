"""``drive``: the cost of the absorbing walls' every-step runner (``loading.start: ramp``, ``loading.absorber``)."""

from __future__ import annotations

import pandas as pd

from .common import OUT, brief_shear, run_sequentially

#: The paper's walls, then the ramped start with absorbing walls: one campaign, so one packing (shear-only keys).
WALLS = {"loading.start": ["impulsive", "ramp"], "loading.absorber": [None, 0.4]}


def drive(repeats: int = 2, sizes: tuple[int, ...] = (400, 2000)) -> dict[str, pd.DataFrame]:
    """Shear steps per second of the paper's walls and of the absorbing walls on one packing per size and repeat,
    run one after the other, and their ratio (the runner is Python, called every step: its cost per step is fixed,
    so its share falls as the scene grows)."""
    rows = []
    for n in sizes:
        for repeat in range(repeats):
            raw = brief_shear(n, {"grid": {"s": [0.5]}, "zip": WALLS})
            for row in run_sequentially(raw, OUT / f"drive_{n}_{repeat}"):
                rows.append({"n": n, "repeat": repeat, **row})
    table = pd.DataFrame(rows)
    paper = table[table["loading.start"] == "impulsive"].set_index(["n", "repeat"])["shear_steps_per_s"]
    table["speed_ratio_to_paper"] = [
        r["shear_steps_per_s"] / paper.loc[(r["n"], r["repeat"])] for _, r in table.iterrows()
    ]
    return {"drive": table}
