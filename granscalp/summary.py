"""The campaign table: one row per run, steady-state values beside its parameters and state.

Rows are the current sweep's runs, then any stale run folders (points no
longer in the sweep: kept, never deleted, shown with status ``stale``).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd

from . import campaign, grading, state, store, sweep, uncertainty
from .yade_scripts import contract

COLUMNS = [
    "run_id",
    "s",
    "a",
    "b",
    "curve",
    "boundary",
    "n_particles",
    "seed",
    "status",
    "qp_peak",
    "qp_star",
    "qp_star_sem",
    "qp_star_n_eff",
    "qp_star_ci95",
    "target_ci",
    "target_met",
    "strain_reached",
    "qp_drift",
    "qp_drift_sem",
    "qp_drifting",
    "steady_start_detected",
    "qp_star_snapshots",
    "wall_qp_star",
    "wall_qp_star_sem",
    "p_gap_steady",
    "q_gap_steady",
    "sxx_gap_steady",
    "syy_gap_steady",
    "stress_gap_max",
    "stress_gap_rms",
    "start_gap_rms",
    "start_sxx_max",
    "start_sxx_min",
    "start_syy_max",
    "start_syy_max_strain",
    "wave_period_steps",
    "wave_amplitude",
    "wave_band_amplitude",
    "wave_period_estimate_steps",
    "series_points_per_period",
    "lateral_stress",
    "solid_fraction",
    "coordination",
    "solid_fraction_compacted",
    "compaction_steps",
    "compaction_overshoot",
    "compaction_overshoot_walls",
    "psd_fit_error",
    "wall_time_s",
    "engine_time_s",
    "restarts",
    # Microstructure (issue 5): steady-state means and standard errors.
    "z",
    "z_sem",
    "z_nonfloating",
    "z_nonfloating_sem",
    "floating_fraction",
    "floating_fraction_sem",
    "a_c",
    "a_c_sem",
    "a_ln",
    "a_ln_sem",
    "a_fn",
    "a_fn_sem",
    "a_ft",
    "a_ft_sem",
    "qp_fabric",
    "qp_fabric_sem",
    "eq6_gap_steady",
    "qp_fabric_moment",
]


def _row(run_dir: Path, params: dict, swept: dict, stale: bool) -> dict:
    sample = params["sample"]
    status = state.read_status(run_dir)
    row = {
        "run_id": run_dir.name,
        "s": sample["size_span"],
        "a": sample["shape_a"],
        "b": sample["shape_b"],
        "curve": grading.curve_name(sample),
        "boundary": params["loading"].get("boundary", "walls"),  # runs of before loading.boundary had walls
        "n_particles": sample["n_particles"],
        "seed": sample["seed"],
        "status": state.RunState.STALE if stale else state.effective_state(run_dir),
    }
    for key, value in swept.items():
        if not key.startswith("sample.") or key.split(".")[1] not in ("size_span", "shape_a", "shape_b"):
            row[key] = sweep.label_value(value)
    if state.product_ok(run_dir):
        summary = store.read_attrs(run_dir / state.RESULT_FILE)["summary"]
        row.update({k: summary.get(k, np.nan) for k in COLUMNS if k in summary})
    else:
        row["wall_time_s"] = status.get("wall_time_s", np.nan)
    return row


def build(out: Path) -> pd.DataFrame:
    """Summary table of the campaign in ``out``: its runs, then its stale run folders."""
    out = Path(out)
    doc = campaign.read_resolved(out)
    rows = [_row(out / run["run_id"], run["params"], run["swept"], stale=False) for run in doc["runs"]]
    for run_id in state.stale_runs(out, {run["run_id"] for run in doc["runs"]}):
        params = json.loads((out / run_id / contract.PARAMS_FILE).read_text())
        rows.append(_row(out / run_id, params, {}, stale=True))
    frame = pd.DataFrame(rows)
    extra = [c for c in frame.columns if c not in COLUMNS]
    return frame.reindex(columns=COLUMNS + extra)


def write(out: Path, frame: pd.DataFrame) -> Path:
    """Write ``summary.csv`` atomically and return its path."""
    path = Path(out) / "summary.csv"
    state.write_atomic(path, frame.to_csv(index=False))
    return path


def drift_note(frame: pd.DataFrame) -> str | None:
    """One line on the completed runs whose q/p drifts over the steady window (``qp_drifting``), saying what it
    means, or None when none does."""
    if "qp_drifting" not in frame:
        return None
    done = frame[frame["status"] == state.RunState.COMPLETED]
    drifting = done[done["qp_drifting"].fillna(False).astype(bool)]
    if not len(drifting):
        return None
    return (
        f"note: {len(drifting)} of {len(done)} runs drift over the steady window (q/p moves by more than "
        f"{uncertainty.drift_threshold():.2f} errors of its slope): their (q/p)* is the mean of a moving window; "
        f"shear further or start loading.steady_state_start later ({', '.join(drifting['run_id'])})"
    )
