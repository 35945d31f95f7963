"""``precision``: the cost per shear step of YADE's precision builds, and how far (q/p)* moves between them."""

from __future__ import annotations

import pandas as pd

from .common import BASE, OUT, run_sequentially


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
