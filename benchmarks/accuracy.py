"""``accuracy``: what accuracy costs in time, for the inertial number and the time-step safety factor."""

from __future__ import annotations

import pandas as pd

from .common import BASE, OUT, run_sequentially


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
