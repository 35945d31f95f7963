"""``effects``: the cost of carrying unused effects, the paper's scene against every optional effect at zero."""

from __future__ import annotations

import pandas as pd

from .common import BASE, OUT, run_sequentially

EVERYTHING_AT_ZERO = {
    "gravity": 0.0,
    "rolling_resistance": 0.0,
    "cohesion": 0.0,
    "contact_damping": None,
    "global_damping": 0.2,  # the CohFrict law has no contact damper; the cost per step does not depend on the value
    "energy_tracking": True,
    "exports": ["contacts", "bodies", "velocities", "history"],
}


def effects(repeats: int = 2) -> dict[str, pd.DataFrame]:
    """The cost of carrying unused effects: the paper's scene against every optional effect at zero strength."""
    rows = []
    for repeat in range(repeats):  # alternate the two scenes so drifts of the machine hit both
        for name, fx in (("paper", {}), ("every_effect_at_zero", EVERYTHING_AT_ZERO)):
            raw = {
                **BASE,
                "effects": fx,
                "compaction": {**BASE["compaction"], "reuse": False, "friction": 0.0},
                "sample": {**BASE["sample"], "seed": 3},
                "sweep": {"grid": {"s": [0.5]}},
            }
            for row in run_sequentially(raw, OUT / f"effects_{name}_{repeat}"):
                rows.append({"scene": name, "repeat": repeat, **row})
    table = pd.DataFrame(rows)
    paper = table.loc[table["scene"] == "paper", "shear_steps_per_s"].median()
    table["speed_ratio_to_paper"] = table["shear_steps_per_s"] / paper
    return {"effects": table}
