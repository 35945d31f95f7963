"""``reuse``: a 4-variant shear sweep with and without sharing the compacted packing."""

from __future__ import annotations

import pandas as pd

from .common import BASE, OUT, run_config, shear_row


def reuse() -> dict[str, pd.DataFrame]:
    """A 4-variant shear sweep (grain friction) with and without sharing the compacted packing."""
    rows = []
    for shared in (True, False):
        raw = {
            **BASE,
            "compaction": {**BASE["compaction"], "reuse": shared},
            "sweep": {"grid": {"material.friction": [0.2, 0.3, 0.4, 0.5]}},
        }
        outcome = run_config(raw, OUT / f"reuse_{shared}")
        rows.append(
            {
                "reuse": shared,
                "runs": len(outcome.runs),
                "compactions": sum(shear_row(run).get("packing") == "made" for run in outcome.runs),
                "sweep_wall_time_s": outcome.wall_s,
            }
        )
    table = pd.DataFrame(rows)
    reference = table.loc[~table["reuse"], "sweep_wall_time_s"].iloc[0]
    table["time_ratio_to_no_reuse"] = table["sweep_wall_time_s"] / reference
    return {"reuse": table}
