"""The campaign table: one row per run, steady-state values beside its parameters and state."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from . import campaign, store

COLUMNS = [
    "run_id",
    "s",
    "a",
    "b",
    "n_particles",
    "seed",
    "status",
    "qp_peak",
    "qp_star",
    "qp_star_sem",
    "wall_qp_star",
    "p_gap_steady",
    "q_gap_steady",
    "stress_gap_max",
    "lateral_stress",
    "solid_fraction",
    "coordination",
    "solid_fraction_compacted",
    "psd_fit_error",
    "wall_time_s",
]


def _row(out: Path, run: dict) -> dict:
    params = run["params"]
    sample = params["sample"]
    run_dir = out / run["run_id"]
    status = campaign.read_status(run_dir)
    row = {
        "run_id": run["run_id"],
        "s": sample["size_span"],
        "a": sample["shape_a"],
        "b": sample["shape_b"],
        "n_particles": sample["n_particles"],
        "seed": sample["seed"],
        "status": status.get("status", "pending"),
    }
    for key, value in run["swept"].items():
        if not key.startswith("sample.") or key.split(".")[1] not in ("size_span", "shape_a", "shape_b"):
            row[key] = value
    if campaign.is_complete(run_dir):
        summary = store.read_attrs(run_dir / campaign.RESULT_FILE)["summary"]
        row.update({k: summary.get(k, np.nan) for k in COLUMNS if k in summary})
    else:
        row["wall_time_s"] = status.get("wall_time_s", np.nan)
    return row


def build(out: Path) -> pd.DataFrame:
    """Summary table of the campaign in ``out`` (all runs of its resolved campaign)."""
    doc = campaign.read_resolved(out)
    rows = [_row(Path(out), run) for run in doc["runs"]]
    frame = pd.DataFrame(rows)
    extra = [c for c in frame.columns if c not in COLUMNS]
    return frame.reindex(columns=COLUMNS + extra)


def write(out: Path, frame: pd.DataFrame) -> Path:
    """Write ``summary.csv`` atomically and return its path."""
    path = Path(out) / "summary.csv"
    campaign.write_atomic(path, frame.to_csv(index=False))
    return path
