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

from . import fabric, uncertainty
from .yade_scripts import kinematics, steady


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
    s1, s2, theta = invariants(sigma[0, 0], sigma[1, 1], sigma[0, 1])[:3]
    return float(s1), float(s2), float(theta)


def invariants(sxx, syy, sxy) -> tuple:
    """sigma_1, sigma_2 (Pa), theta_sigma (rad, [0, pi)), p, q (Pa) and q/p of 2D stress tensors (arrays or floats).

    p = (sigma_1 + sigma_2) / 2 and q = (sigma_1 - sigma_2) / 2: the one definition tables and figures use.
    """
    sxx, syy, sxy = (np.asarray(v, dtype=float) for v in (sxx, syy, sxy))
    p, q = steady.p_q(sxx, syy, sxy)
    theta = 0.5 * np.arctan2(2.0 * sxy, sxx - syy) % np.pi
    with np.errstate(divide="ignore", invalid="ignore"):
        qp = np.where(p > 0, q / p, np.nan)
    return p + q, p - q, theta, p, q, qp


def wall_stresses(walls, thickness: float = 1.0) -> tuple:
    """Boundary stresses sxx, syy (Pa, compression positive) from wall positions (m) and forces on walls (N).

    ``walls`` maps x_left, x_right, y_bottom, y_top, f_left, f_right, f_bottom, f_top to floats or arrays.
    """
    width = np.asarray(walls["x_right"]) - np.asarray(walls["x_left"])
    height = np.asarray(walls["y_top"]) - np.asarray(walls["y_bottom"])
    sxx = 0.5 * (np.asarray(walls["f_right"]) - np.asarray(walls["f_left"])) / (height * thickness)
    syy = 0.5 * (np.asarray(walls["f_top"]) - np.asarray(walls["f_bottom"])) / (width * thickness)
    return sxx, syy


def _stress_columns(sxx, syy, sxy, wall_sxx, wall_syy) -> dict:
    s1, s2, theta, p, q, qp = invariants(sxx, syy, sxy)
    _, _, _, wall_p, wall_q, wall_qp = invariants(wall_sxx, wall_syy, 0.0)  # frictionless walls: no shear
    return {
        "sxx": sxx,
        "syy": syy,
        "sxy": sxy,
        "s1": s1,
        "s2": s2,
        "theta_sigma": theta,
        "p": p,
        "q": q,
        "qp": qp,
        "wall_sxx": wall_sxx,
        "wall_syy": wall_syy,
        "wall_p": wall_p,
        "wall_q": wall_q,
        "wall_qp": wall_qp,
    }


def snapshot_row(snap: dict, thickness: float = 1.0) -> dict:
    """Stresses, q/p, solid fraction and coordination of one snapshot."""
    c, bodies, walls = snap["contacts"], snap["bodies"], snap["walls"]
    width = walls["x_right"] - walls["x_left"]
    height = walls["y_top"] - walls["y_bottom"]
    area = width * height
    sigma = stress_tensor(c[["fx", "fy"]].to_numpy(), c[["lx", "ly"]].to_numpy(), area, thickness)
    wall_sxx, wall_syy = wall_stresses(walls, thickness)
    columns = _stress_columns(sigma[0, 0], sigma[1, 1], sigma[0, 1], wall_sxx, wall_syy)
    grains = fabric.active_contacts(c)
    n_particles = len(bodies)
    return {
        "strain": snap["strain"],
        "stage": snap["stage"],
        "step": snap["step"],
        **{k: float(v) for k, v in columns.items()},
        "solid_fraction": float(np.pi * np.sum(bodies["r"].to_numpy() ** 2) / area),
        "coordination": 2.0 * len(grains) / n_particles if n_particles else np.nan,
        "n_contacts": len(grains),
        "n_particles": n_particles,
        "max_overlap_ratio": float((c["overlap"] / (2.0 * np.maximum(c["r1"], c["r2"]))).max()) if len(c) else 0.0,
        "width": width,
        "height": height,
    }


def series(history: pd.DataFrame, thickness: float = 1.0) -> pd.DataFrame:
    """The dense stress series: the engine's contact stress and the wall stresses, every history row.

    Parameters
    ----------
    history
        The engine's history table (``store.read_history``): stage, step, strain, walls (m, N), sxx, syy, sxy (Pa).
    thickness
        Disk thickness t (m).
    """
    wall_sxx, wall_syy = wall_stresses(history, thickness)
    columns = _stress_columns(
        history["sxx"].to_numpy(), history["syy"].to_numpy(), history["sxy"].to_numpy(), wall_sxx, wall_syy
    )
    frame = pd.DataFrame({k: history[k] for k in ("stage", "step", "stage_step", "time", "strain")})
    for key, values in columns.items():
        frame[key] = values
    return frame


def compaction_overshoot(dense: pd.DataFrame, pressure: float) -> dict:
    """How far the compaction's stress overshot the confining pressure ``pressure`` (Pa): the largest mean
    stress of the contacts (``p``) and of the walls (``wall_p``) over the compaction's rows of the dense series
    :func:`series`, over p, less 1 (NaN without such rows: a run whose series holds no compaction)."""
    rows = dense[dense["stage"] == "compaction"]
    if not len(rows):
        return {"compaction_overshoot": float("nan"), "compaction_overshoot_walls": float("nan")}
    return {
        "compaction_overshoot": float(rows["p"].max() / pressure - 1.0),
        "compaction_overshoot_walls": float(rows["wall_p"].max() / pressure - 1.0),
    }


def shear_start(dense: pd.DataFrame, start_strain: float, pressure: float) -> dict:
    """How the shear's start loaded the sample: the contacts' stress over the confining pressure ``pressure`` (Pa)
    in the shear's rows of the dense series :func:`series` before the steady window (axial strain below
    ``start_strain``): ``start_sxx_max`` and ``start_sxx_min`` (the lateral stress, which the lateral walls hold
    at p in a quasi-static start), ``start_syy_max`` and the axial strain of that maximum,
    ``start_syy_max_strain`` (a spike at a strain far below the flow's peak is the elastic loading outrunning the
    sample's response: README, "The boundary for the paper's sizes").  NaN without such rows."""
    rows = dense[(dense["stage"] == "shear") & (dense["strain"] < start_strain - 1e-9)]
    if not len(rows):
        return dict.fromkeys(("start_sxx_max", "start_sxx_min", "start_syy_max", "start_syy_max_strain"), np.nan)
    sxx, syy = rows["sxx"].to_numpy() / pressure, rows["syy"].to_numpy() / pressure
    return {
        "start_sxx_max": float(sxx.max()),
        "start_sxx_min": float(sxx.min()),
        "start_syy_max": float(syy.max()),
        "start_syy_max_strain": float(rows["strain"].to_numpy()[np.argmax(syy)]),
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


#: The axial strain over which the shear's start is judged (``start_gap_rms``): 2-3 periods of the sample's wave at
#: 1,000 disks, 1-2 at 4,000 (I = 1e-3).
START_STRAIN = 0.005
#: The band the sample's standing wave is looked for in, in estimated (affine) fundamental periods: the measured
#: period is 2.6 of them at 1,000 disks (configs/quasistatic.yaml), the network being softer than affine.
WAVE_BAND = (1.0, 5.0)


def wave_period_estimate(snapshot: dict, kn: float, kt: float, density: float, thickness: float) -> float:
    """The affine fundamental period 2 H / c_y (s) of a snapshot's packing (``kinematics.affine_wave``: grain
    contacts of normal and tangential stiffness ``kn``, ``kt``, N/m, the configured ones: the CohFrict law's vary
    with the radii, the engine's estimate reads each contact's; disks of ``density``, kg/m^3, and ``thickness``,
    m; H between the driven walls), nan without grain contacts."""
    contacts, bodies, walls = snapshot["contacts"], snapshot["bodies"], snapshot["walls"]
    grains = contacts[~contacts["wall"].astype(bool)]
    if not len(grains):
        return float("nan")
    sx, sy = kinematics.network_moduli(kn, kt, grains["lx"], grains["ly"], grains["nx"], grains["ny"])
    mass = float(np.sum(density * np.pi * bodies["r"].to_numpy() ** 2 * thickness))
    width, height = walls["x_right"] - walls["x_left"], walls["y_top"] - walls["y_bottom"]
    return kinematics.affine_wave(sx, sy, mass, width, height)["period"]


def standing_wave(window: pd.DataFrame, period_estimate_steps: float | None = None) -> dict:
    """Period (steps) and relative amplitude of the oscillation of the driven walls' stress in a window.

    The vertical wall stress over its window mean, less a linear trend; the period is that of the highest
    peak of its periodogram among periods shorter than an eighth of the window (longer ones are the slow
    drift of the shear, not the wave), the amplitude is
    sqrt(2) times its rms (a sine's amplitude).  ``contact_syy_rms`` is the same rms for the contact syy.
    ``wave_band_amplitude`` is sqrt(2) times the rms of the part of the wall stress at periods within
    :data:`WAVE_BAND` of the affine estimate ``period_estimate_steps`` (:func:`wave_period_estimate`): the wave,
    without the slower fluctuations of the plastic flow that the whole sample shares (at 1,000 disks they are
    most of the rms).
    """
    keys = ("wave_period_steps", "wave_amplitude", "contact_syy_rms", "series_points_per_period")
    if len(window) < 16:
        return dict.fromkeys(keys + ("wave_band_amplitude",), np.nan)
    steps = window["step"].to_numpy(dtype=float)

    def relative(values):
        values = np.asarray(values, dtype=float)
        x = values / values.mean() - 1.0
        return x - np.polyval(np.polyfit(steps - steps[0], x, 1), steps - steps[0])

    wall = relative(window["wall_syy"])
    spacing = float(np.median(np.diff(steps)))
    power = np.abs(np.fft.rfft(wall)) ** 2
    k = 8 + int(np.argmax(power[8:]))
    period = len(wall) * spacing / k
    band = np.nan
    if period_estimate_steps is not None and np.isfinite(period_estimate_steps):
        n, k = len(wall), np.arange(len(power))
        periods = n * spacing / np.maximum(k, 1)
        inside = (
            (k > 0)
            & (periods >= WAVE_BAND[0] * period_estimate_steps)
            & (periods <= WAVE_BAND[1] * period_estimate_steps)
        )
        # Parseval on the one-sided spectrum: every term twice but the Nyquist one (n even).
        weight = np.where((n % 2 == 0) & (k == n // 2), 1.0, 2.0)
        band = float(np.sqrt(2.0 * np.sum((weight * power)[inside]) / n**2))
    return {
        "wave_band_amplitude": band,
        "wave_period_steps": period,
        "wave_amplitude": float(np.sqrt(2.0) * wall.std()),
        "contact_syy_rms": float(relative(window["syy"]).std()),
        "series_points_per_period": period / spacing,
    }


def steady_state(
    reduced: pd.DataFrame, dense: pd.DataFrame, start_strain: float, period_estimate_s: float | None = None
) -> dict:
    """Peak and steady-state q/p from the dense series; steady-state fabric from the snapshots.

    Parameters
    ----------
    reduced
        Snapshot table from :func:`reduce_snapshots`.
    dense
        Dense series from :func:`series`.
    start_strain
        Axial strain where the steady window begins (the window runs to the end).
    period_estimate_s
        The affine fundamental period (s, :func:`wave_period_estimate`) for the wave band; None: no band.

    Errors of the window means come from the series' integrated autocorrelation time
    (``uncertainty.mean_error``, with ``qp_star_n_eff`` independent samples); ``qp_drift`` is the slope of
    q/p against strain over the window (per unit strain) and ``qp_drifting`` flags a significant one;
    ``steady_start_detected`` is the strain where MSER-5 puts the start of the steady state (reported
    beside the configured window, not used to cut it).

    The contact-vs-wall comparison averages both over the same rows of the dense series (whole breathing
    periods, many of them): ``p_gap_steady``, ``q_gap_steady``; ``stress_gap_max`` and ``stress_gap_rms``
    are the instantaneous gaps on p in the window, which the sample's standing wave dominates.
    ``start_gap_rms`` is the rms of the instantaneous gap on syy (contacts against the driven walls) over the
    first :data:`START_STRAIN` of axial strain (or to the window, if it starts sooner): the wave the shear's start
    makes (``loading.start``, ``loading.absorber``).
    """
    shear = dense[dense["stage"] == "shear"]
    window = shear[shear["strain"] >= start_strain - 1e-9]
    snaps = reduced[(reduced["stage"] == "shear") & (reduced["strain"] >= start_strain - 1e-9)]
    out: dict = {
        "qp_peak": float(shear["qp"].max()) if len(shear) else float("nan"),
        "strain_at_peak": float(shear.loc[shear["qp"].idxmax(), "strain"]) if len(shear) else float("nan"),
        "n_steady": len(snaps),
        "n_series_steady": len(window),
    }
    for col, name in (("qp", "qp_star"), ("wall_qp", "wall_qp_star"), ("p", "p_star"), ("wall_sxx", "lateral_stress")):
        estimate = uncertainty.mean_error(window[col].to_numpy())
        out[name], out[name + "_sem"] = estimate["mean"], estimate["sem"]
        if col == "qp":
            out["qp_star_tau_rows"], out["qp_star_n_eff"] = estimate["tau"], estimate["n_eff"]
    trend = uncertainty.drift(window["strain"].to_numpy(), window["qp"].to_numpy())
    out["qp_drift"], out["qp_drift_sem"], out["qp_drifting"] = trend["slope"], trend["slope_sem"], trend["drifting"]
    start = uncertainty.mser_start(shear["qp"].to_numpy())
    out["steady_start_detected"] = float(shear["strain"].iloc[start]) if len(shear) else float("nan")
    out["qp_star_snapshots"], out["qp_star_snapshots_sem"] = mean_sem(snaps["qp"].to_numpy())
    for col in ("solid_fraction", "coordination", *FABRIC_COLUMNS):
        if col in snaps:
            out[col], out[col + "_sem"] = mean_sem(snaps[col].to_numpy())
    if "qp_fabric" in snaps and len(snaps):
        # Eq. 6 in the steady state: relative gap of the window means (both from the snapshots).
        out["eq6_gap_steady"] = float(snaps["qp_fabric"].mean() / snaps["qp"].mean() - 1.0)
    compacted = reduced[reduced["stage"] == "compaction"]
    if len(compacted):
        out["solid_fraction_compacted"] = float(compacted["solid_fraction"].iloc[-1])
        out["coordination_compacted"] = float(compacted["coordination"].iloc[-1])
    if len(window):
        gap = (window["p"] - window["wall_p"]) / window["wall_p"]
        out["stress_gap_max"] = float(np.abs(gap).max())
        out["stress_gap_rms"] = float(np.sqrt(np.mean(gap**2)))
        out["p_gap_steady"] = float(window["p"].mean() / window["wall_p"].mean() - 1.0)
        out["q_gap_steady"] = float(window["q"].mean() / window["wall_q"].mean() - 1.0)
        # Component by component: the walls' q leaves out the boundary's shear stress (a frictionless wall
        # carries none on average, but its contact forces can sit off centre), the normal components do not.
        out["sxx_gap_steady"] = float(window["sxx"].mean() / window["wall_sxx"].mean() - 1.0)
        out["syy_gap_steady"] = float(window["syy"].mean() / window["wall_syy"].mean() - 1.0)
    before = shear[(shear["strain"] < min(start_strain, START_STRAIN) - 1e-9) & (shear["wall_syy"] > 0)]
    if len(before):
        gap = (before["syy"] - before["wall_syy"]) / before["wall_syy"]
        out["start_gap_rms"] = float(np.sqrt(np.mean(gap**2)))
    estimate = None
    if period_estimate_s is not None and np.isfinite(period_estimate_s) and len(window) > 1:
        span = float(window["time"].iloc[-1] - window["time"].iloc[0])
        if span > 0:
            estimate = float(period_estimate_s * (window["step"].iloc[-1] - window["step"].iloc[0]) / span)
            out["wave_period_estimate_steps"] = estimate
    out.update(standing_wave(window, estimate))
    return out
