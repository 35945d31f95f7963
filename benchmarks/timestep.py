"""``timestep``: where the fixed time-step factor c blows the integration up, with the dashpot on."""

from __future__ import annotations

import pandas as pd

from granscalp import config

from .common import BASE, OUT, run_sequentially

#: The factors scanned at each size span (b = 1): each span's from below its edge to past it.
SCANS = {
    0.02: (0.28, 0.32, 0.36),
    0.2: (0.3, 0.35, 0.4),
    0.5: (0.4, 0.45, 0.5),
    0.8: (0.45, 0.5, 0.55, 0.6),
}


def timestep(scans: dict[float, tuple[float, ...]] | None = None) -> dict[str, pd.DataFrame]:
    """Blow-up scan of the fixed time-step factor c (dt = c sqrt(m_min / kn)) with the dashpot on: 300 disks,
    compaction must come to rest within 200,000 steps (an unstable integration never does), then 2 % shear;
    at the size spans and factors of ``scans`` (default :data:`SCANS`)."""
    rows = []
    for size_span, factors in (scans or SCANS).items():
        for c in factors:
            raw = {
                **BASE,
                "sample": {**BASE["sample"], "n_particles": 300, "size_span": size_span, "seed": 1},
                "loading": {"axial_strain": 0.02, "export_interval": 0.005, "steady_state_start": 0.01},
                "compaction": {"max_steps": 200_000},
                "engine": {"fixed_timestep": c},
                "guards": {"check_period": 200},
                "sweep": {"grid": {"s": [size_span]}},
            }
            (row,) = run_sequentially(raw, OUT / "timestep" / f"s{size_span}_c{c}")
            rows.append({"c": c, **row})
    table = pd.DataFrame(rows)
    unstable = table[table["status"] != "completed"].groupby("sample.size_span")["c"].min()
    table["first_unstable_c_over_cap"] = table["sample.size_span"].map(unstable) / config.Engine().timestep_cap
    return {"timestep_scan": table}
