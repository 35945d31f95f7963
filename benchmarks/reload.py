"""``reload``: shear speed on a packing read back by O.load, its contacts as loaded or detected afresh."""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from .common import BASE, OUT, run_sequentially


def reload(sizes=(4000, 10000)) -> dict[str, pd.DataFrame]:
    """Shear steps/s on a packing read back by O.load, with its contacts as loaded or detected afresh by the
    collider (``engine.redetect_contacts``), alternated twice; all runs share one compacted packing."""
    rows = []
    for n in sizes:
        raw = {
            **BASE,
            "sample": {**BASE["sample"], "n_particles": n, "seed": 1},
            "loading": {"axial_strain": 0.006, "export_interval": 0.003, "steady_state_start": 0.003},
            "compaction": {"max_steps": 5_000_000},
            "sweep": {"grid": {"s": [0.5]}},
        }
        rows += reload_rows(raw, OUT / "reload" / f"n{n}")
    return {"reload_contacts": reload_table(rows)}


def reload_rows(raw: dict, folder: Path) -> list[dict]:
    """``raw`` run in ``folder`` with the loaded contacts kept, then detected afresh, twice (one thread)."""
    rows = []
    for repeat in range(2):
        for redetect in (False, True):
            variant = {**raw, "engine": {**raw.get("engine", {}), "redetect_contacts": redetect}}
            (row,) = run_sequentially(variant, folder)
            n = raw["sample"]["n_particles"]
            rows.append({"n_particles": n, "redetect_contacts": redetect, "repeat": repeat, **row})
            print(f"reload: N={n} redetect={redetect}: {row.get('shear_steps_per_s', row['status'])}", flush=True)
    return rows


def reload_table(rows: list[dict]) -> pd.DataFrame:
    """The reload rows with each run's speed over the mean of its size's runs on loaded contacts."""
    table = pd.DataFrame(rows)
    base = table[~table["redetect_contacts"]].groupby("n_particles")["shear_steps_per_s"].mean()
    table["speedup"] = table["shear_steps_per_s"] / table["n_particles"].map(base)
    return table
