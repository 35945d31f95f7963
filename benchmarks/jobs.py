"""``jobs``: the wall time of one campaign with ``--jobs 1`` against ``--jobs 2``."""

from __future__ import annotations

import pandas as pd

from .common import OUT, run_config


def jobs() -> dict[str, pd.DataFrame]:
    """Wall time of one 4-run campaign (600 disks, 4 % shear, four packings) with --jobs 1 and --jobs 2, twice."""
    raw = {
        "campaign": {"name": "jobs"},
        "sample": {"n_particles": 600},
        "loading": {"axial_strain": 0.04, "export_interval": 0.01, "steady_state_start": 0.02},
        "sweep": {"grid": {"s": [0.2, 0.4, 0.6, 0.8]}},
    }
    rows = []
    for repeat in range(2):
        for n_jobs in (1, 2):
            outcome = run_config(raw, OUT / "jobs" / f"j{n_jobs}-{repeat}", jobs=n_jobs)
            rows.append(
                {"jobs": n_jobs, "repeat": repeat, "exit_code": outcome.exit_code, "wall_time_s": outcome.wall_s}
            )
    table = pd.DataFrame(rows)
    one = table.loc[table["jobs"] == 1, "wall_time_s"].mean()
    table["speedup_over_jobs_1"] = one / table["wall_time_s"]
    return {"jobs": table}
