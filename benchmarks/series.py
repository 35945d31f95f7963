"""``series``: the cost of the dense stress series (``engine.history_period``)."""

from __future__ import annotations

import pandas as pd

from .common import BASE, OUT, run_sequentially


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
