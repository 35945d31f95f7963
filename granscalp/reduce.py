"""Reduction of contact snapshots to stresses, q/p and steady-state values.

Sign convention: compression positive.  The contact (granular) stress of a
sample of area A and thickness t is::

    sigma_ij = 1 / (A t) * sum_c f_i^c l_j^c

over every contact, grain-grain (l: branch vector between centres) and
grain-wall (l: from the contact point to the grain centre, or back, see
``store``); in static equilibrium it equals the wall (boundary) stress
exactly, which is reported beside it as an independent check.
In 2D, p = (sigma_1 + sigma_2) / 2 and q = (sigma_1 - sigma_2) / 2.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from . import fabric


def stress_tensor(force: np.ndarray, branch: np.ndarray, area: float, thickness: float = 1.0) -> np.ndarray:
    """Symmetrized contact stress tensor (Pa).

    Parameters
    ----------
    force
        (n, 2) contact forces on body 2 (N).
    branch
        (n, 2) branch vectors x2 - x1 (m).
    area
        Sample area A (m^2).
    thickness
        Disk thickness t (m).
    """
    sigma = np.einsum("ci,cj->ij", np.asarray(force, float), np.asarray(branch, float)) / (area * thickness)
    return 0.5 * (sigma + sigma.T)


def principal(sigma: np.ndarray) -> tuple[float, float, float]:
    """Principal stresses sigma_1 >= sigma_2 (Pa) and the major direction theta_sigma (rad, in [0, pi))."""
    sxx, syy, sxy = sigma[0, 0], sigma[1, 1], sigma[0, 1]
    centre = 0.5 * (sxx + syy)
    radius = float(np.hypot(0.5 * (sxx - syy), sxy))
    theta = 0.5 * np.arctan2(2.0 * sxy, sxx - syy) % np.pi
    return centre + radius, centre - radius, float(theta)


def snapshot_row(snap: dict, thickness: float = 1.0) -> dict:
    """Stresses, q/p, solid fraction and coordination of one snapshot."""
    c, bodies, walls = snap["contacts"], snap["bodies"], snap["walls"]
    width = walls["x_right"] - walls["x_left"]
    height = walls["y_top"] - walls["y_bottom"]
    area = width * height
    sigma = stress_tensor(c[["fx", "fy"]].to_numpy(), c[["lx", "ly"]].to_numpy(), area, thickness)
    s1, s2, theta = principal(sigma)
    wall_sxx = 0.5 * (walls["f_right"] - walls["f_left"]) / (height * thickness)
    wall_syy = 0.5 * (walls["f_top"] - walls["f_bottom"]) / (width * thickness)
    wall_p = 0.5 * (wall_sxx + wall_syy)
    wall_q = 0.5 * abs(wall_syy - wall_sxx)
    grains = fabric.active_contacts(c)
    n_particles = len(bodies)
    p, q = 0.5 * (s1 + s2), 0.5 * (s1 - s2)
    return {
        "strain": snap["strain"],
        "stage": snap["stage"],
        "step": snap["step"],
        "sxx": sigma[0, 0],
        "syy": sigma[1, 1],
        "sxy": sigma[0, 1],
        "s1": s1,
        "s2": s2,
        "theta_sigma": theta,
        "p": p,
        "q": q,
        "qp": q / p if p > 0 else np.nan,
        "wall_sxx": wall_sxx,
        "wall_syy": wall_syy,
        "wall_p": wall_p,
        "wall_q": wall_q,
        "wall_qp": wall_q / wall_p if wall_p > 0 else np.nan,
        "solid_fraction": float(np.pi * np.sum(bodies["r"].to_numpy() ** 2) / area),
        "coordination": 2.0 * len(grains) / n_particles if n_particles else np.nan,
        "n_contacts": len(grains),
        "n_particles": n_particles,
        "max_overlap_ratio": float((c["overlap"] / (2.0 * np.maximum(c["r1"], c["r2"]))).max()) if len(c) else 0.0,
        "width": width,
        "height": height,
    }


def reduce_snapshots(
    snapshots: list[dict], thickness: float = 1.0, exclude_floating: bool = False, n_bins: int = 36
) -> pd.DataFrame:
    """Per snapshot: :func:`snapshot_row` and the microstructure of ``fabric.snapshot_fabric``, in strain order."""
    rows = []
    for snap in snapshots:
        row = snapshot_row(snap, thickness)
        row.update(fabric.snapshot_fabric(snap, row["theta_sigma"], exclude_floating, n_bins))
        row["eq6_gap"] = row["qp_fabric"] / row["qp"] - 1.0 if row["qp"] > 0 else np.nan
        rows.append(row)
    return pd.DataFrame(rows)


FABRIC_COLUMNS = (
    "a_c",
    "a_ln",
    "a_fn",
    "a_ft",
    "qp_fabric",
    "a_c_moment",
    "a_ln_moment",
    "a_fn_moment",
    "a_ft_moment",
    "qp_fabric_moment",
    "z",
    "z_nonfloating",
    "floating_fraction",
)


def mean_sem(values: np.ndarray) -> tuple[float, float]:
    """Mean and standard error of the mean (std / sqrt(n), ddof 1); nan where undefined."""
    values = np.asarray(values, dtype=float)
    values = values[np.isfinite(values)]
    if values.size == 0:
        return float("nan"), float("nan")
    if values.size == 1:
        return float(values[0]), float("nan")
    return float(values.mean()), float(values.std(ddof=1) / np.sqrt(values.size))


def steady_state(reduced: pd.DataFrame, start_strain: float) -> dict:
    """Peak q/p over the shear, and steady-state means with standard errors.

    Parameters
    ----------
    reduced
        Table from :func:`reduce_snapshots`.
    start_strain
        Axial strain where the steady window begins (the window runs to the end).
    """
    shear = reduced[reduced["stage"] == "shear"]
    window = shear[shear["strain"] >= start_strain - 1e-9]
    out: dict = {
        "qp_peak": float(shear["qp"].max()) if len(shear) else float("nan"),
        "strain_at_peak": float(shear.loc[shear["qp"].idxmax(), "strain"]) if len(shear) else float("nan"),
        "n_steady": len(window),
    }
    columns = [
        ("qp", "qp_star"),
        ("wall_qp", "wall_qp_star"),
        ("solid_fraction", "solid_fraction"),
        ("coordination", "coordination"),
        ("p", "p_star"),
        ("wall_sxx", "lateral_stress"),
    ]
    columns += [(c, c) for c in FABRIC_COLUMNS if c in window]
    for col, name in columns:
        out[name], out[name + "_sem"] = mean_sem(window[col].to_numpy())
    if "qp_fabric" in window and len(window):
        # Eq. 6 in the steady state: relative gap of the window means.
        out["eq6_gap_steady"] = float(window["qp_fabric"].mean() / window["qp"].mean() - 1.0)
    compacted = reduced[reduced["stage"] == "compaction"]
    if len(compacted):
        out["solid_fraction_compacted"] = float(compacted["solid_fraction"].iloc[-1])
        out["coordination_compacted"] = float(compacted["coordination"].iloc[-1])
    # Contact vs wall stress.  Instantaneous: worst relative gap on p over the shear (inertia of
    # the sample's weakly damped elastic modes shows here).  Steady: gaps of the window means.
    gap = np.abs(shear["p"] - shear["wall_p"]) / shear["wall_p"]
    out["stress_gap_max"] = float(gap.max()) if len(gap) else float("nan")
    out["stress_gap_mean"] = float(gap.mean()) if len(gap) else float("nan")
    if len(window):
        out["p_gap_steady"] = float(window["p"].mean() / window["wall_p"].mean() - 1.0)
        out["q_gap_steady"] = float(window["q"].mean() / window["wall_q"].mean() - 1.0)
    return out
