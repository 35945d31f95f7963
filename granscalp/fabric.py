"""Microstructure of a snapshot: coordination, floating particles and the anisotropies of eqs. 4-6.

Contacts used: grain-grain contacts carrying a compressive normal force
(``fn > 0``).  With theta the contact normal's orientation in [0, pi)::

    P(theta)       = {1 + a_c  cos 2(theta - theta_c)} / pi                     (eq. 4, on [0, pi))
    <l_n>(theta)   = <l>   {1 + a_ln cos 2(theta - theta_ln)}                   (eq. 5)
    <f_n>(theta)   = <f_n> {1 + a_fn cos 2(theta - theta_fn)}
    <f_t>(theta)   = <f_n> a_ft sin 2(theta - theta_ft)

Two independent estimators:

* ``fit``: least-squares fits of the second harmonics to angular histograms
  (``n_bins`` bins; each bin's mean weighted by its count).
* ``moment``: fabric tensors, F = <n n>, L = <l_n n n>/<l_n>,
  Xn = <f_n n n>/<f_n>, Xt = <f_t sym(n t)>/<f_n>; with a(T) = 2 (T1 - T2) / tr T
  their deviators give a_c, then a_ln, a_fn, a_ft by inverting the relations
  that eqs. 4-5 imply (e.g. a(Xn) = (a_c + a_fn) / (1 + a_c a_fn / 2)); to
  first order these are the familiar sums a_c + a_fn, etc.

Each anisotropy is reported as its projection on the measured major principal
stress direction theta_sigma, a_x cos 2(theta_x - theta_sigma), as eq. 6
(q/p ~ (a_c + a_ln + a_fn + a_ft) / 2) assumes.  The summary reports ``fit``
(the definitions of eqs. 4-5 themselves); ``moment`` is the check.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

ANISOTROPIES = ("a_c", "a_ln", "a_fn", "a_ft")


def active_contacts(contacts: pd.DataFrame) -> pd.DataFrame:
    """Grain-grain contacts with a compressive normal force."""
    return contacts[(contacts["wall"] == 0) & (contacts["fn"] > 0.0)]


def coordination(contacts: pd.DataFrame, body_ids: np.ndarray) -> dict:
    """z = 2 N_c / N_p over grain-grain contacts, with and without floating particles, and their fraction.

    A floating particle has at most one active contact (grain or wall).
    """
    grains = active_contacts(contacts)
    ids = np.asarray(body_ids)
    active = contacts[contacts["fn"] > 0.0]
    ends = np.concatenate([active["id1"].to_numpy(), active["id2"].to_numpy()])
    counts = _counts(ends[np.isin(ends, ids)], ids)
    floating = counts <= 1
    kept = ~floating
    # Contacts between two non-floating particles.
    lookup = pd.Series(kept, index=ids)
    both = lookup.reindex(grains["id1"]).to_numpy() & lookup.reindex(grains["id2"]).to_numpy()
    n_kept = int(kept.sum())
    return {
        "z": 2.0 * len(grains) / ids.size if ids.size else np.nan,
        "z_nonfloating": 2.0 * int(both.sum()) / n_kept if n_kept else np.nan,
        "floating_fraction": float(floating.mean()) if ids.size else np.nan,
        "floating": floating,
    }


def _counts(ends: np.ndarray, ids: np.ndarray) -> np.ndarray:
    """Number of contact ends per body id (in the order of ``ids``)."""
    if ends.size == 0:
        return np.zeros(ids.size, dtype=np.int64)
    order = np.argsort(ids)
    position = np.searchsorted(ids[order], ends)
    return np.bincount(order[position], minlength=ids.size)


def _frame(contacts: pd.DataFrame) -> dict:
    """Per-contact arrays: double-angle components of the normal, theta in [0, pi), l_n, f_n, f_t.

    cos 2theta = nx^2 - ny^2 and sin 2theta = 2 nx ny do not depend on the sign of n
    (a pi-periodic description with no flipping).  Flipping n is relabelling the
    two bodies, which flips the force too, so f_n and f_t do not change either.
    """
    nx, ny, lx, ly, fn, ft = (contacts[k].to_numpy(dtype=float) for k in ("nx", "ny", "lx", "ly", "fn", "ft"))
    c2 = nx * nx - ny * ny
    s2 = 2.0 * nx * ny
    theta = 0.5 * np.arctan2(s2, c2)  # in (-pi/2, pi/2]
    theta[theta < 0.0] += np.pi
    return {
        "c2": c2,
        "s2": s2,
        "theta": theta,
        "ln": np.abs(lx * nx + ly * ny),
        "fn": fn,
        # Eq. 5's convention (a positive a_ft adds to q/p) measures f_t along (ny, -nx), opposite to the table's t.
        "ft": -ft,
    }


def _harmonic(theta: np.ndarray, values: np.ndarray, weights: np.ndarray) -> tuple[float, float, float]:
    """Weighted least squares of values ~ c0 + c1 cos 2 theta + c2 sin 2 theta."""
    basis = np.column_stack([np.ones_like(theta), np.cos(2 * theta), np.sin(2 * theta)])
    w = np.sqrt(weights)
    coef, *_ = np.linalg.lstsq(basis * w[:, None], values * w, rcond=None)
    return float(coef[0]), float(coef[1]), float(coef[2])


def _amplitude(c1: float, c2: float, scale: float) -> tuple[float, float]:
    """Amplitude (relative to ``scale``) and direction (rad, [0, pi)) of c1 cos 2t + c2 sin 2t."""
    return float(np.hypot(c1, c2) / scale), float(0.5 * np.arctan2(c2, c1) % np.pi)


def anisotropies_fit(contacts: pd.DataFrame | dict, n_bins: int = 36) -> dict:
    """a_c, a_ln, a_fn, a_ft and their directions from fits of the angular histograms."""
    q = contacts if isinstance(contacts, dict) else _frame(contacts)
    centres = (np.arange(n_bins) + 0.5) * np.pi / n_bins
    which = np.minimum((q["theta"] * (n_bins / np.pi)).astype(np.int64), n_bins - 1)
    counts = np.bincount(which, minlength=n_bins).astype(float)
    density = counts / counts.sum() / (np.pi / n_bins)  # P(theta), integrates to 1 on [0, pi)
    c0, c1, c2 = _harmonic(centres, density, np.ones(n_bins))
    out = {}
    out["a_c"], out["theta_c"] = _amplitude(c1, c2, c0)
    used = counts > 0
    means = {k: np.bincount(which, weights=q[k], minlength=n_bins)[used] / counts[used] for k in ("ln", "fn", "ft")}
    c0, c1, c2 = _harmonic(centres[used], means["ln"], counts[used])
    out["a_ln"], out["theta_ln"] = _amplitude(c1, c2, c0)
    c0, c1, c2 = _harmonic(centres[used], means["fn"], counts[used])
    out["a_fn"], out["theta_fn"] = _amplitude(c1, c2, c0)
    mean_fn = c0
    # <f_t>(theta) = <f_n> a_ft sin 2(theta - theta_ft) = <f_n> a_ft (sin 2t cos 2tf - cos 2t sin 2tf).
    _, d1, d2 = _harmonic(centres[used], means["ft"], counts[used])
    out["a_ft"] = float(np.hypot(d1, d2) / mean_fn)
    out["theta_ft"] = float(0.5 * np.arctan2(-d1, d2) % np.pi)
    return out


def _deviator(dxx_minus_yy: float, two_xy: float, trace: float) -> tuple[float, float]:
    """a(T) = 2 (T1 - T2) / (T1 + T2) and the major direction, from T_xx - T_yy, 2 T_xy and tr T."""
    return float(2.0 * np.hypot(dxx_minus_yy, two_xy) / trace), float(0.5 * np.arctan2(two_xy, dxx_minus_yy) % np.pi)


def anisotropies_moment(contacts: pd.DataFrame | dict) -> dict:
    """Deviators of the fabric tensors F, L, Xn and Xn + Xt (see the module doc), with their directions.

    For T = <w n n> / <w>: T_xx - T_yy = <w cos 2theta> / <w>, 2 T_xy = <w sin 2theta> / <w>,
    tr T = 1.  For Xt = <f_t sym(n t)> / <f_n>, t = (ny, -nx): the same with (sin, -cos) and tr = 0.
    """
    q = contacts if isinstance(contacts, dict) else _frame(contacts)
    weights = np.column_stack([np.ones_like(q["ln"]), q["ln"], q["fn"], q["ft"]])
    sums = weights.T @ np.column_stack([q["c2"], q["s2"], np.ones_like(q["c2"])])  # rows: 1, ln, fn, ft
    (c_1, s_1, n), (c_l, s_l, l_tot), (c_n, s_n, f_tot), (c_t, s_t, _) = sums
    combined = {
        "c": _deviator(c_1 / n, s_1 / n, 1.0),
        "cl": _deviator(c_l / l_tot, s_l / l_tot, 1.0),
        "cn": _deviator(c_n / f_tot, s_n / f_tot, 1.0),
        "cnt": _deviator((c_n + s_t) / f_tot, (s_n - c_t) / f_tot, 1.0),
    }
    return {"a_c": combined["c"][0], "theta_c": combined["c"][1], "_combined": combined}


def _project(amplitude: float, theta: float, theta_sigma: float) -> float:
    return float(amplitude * np.cos(2.0 * (theta - theta_sigma)))


def snapshot_fabric(snap: dict, theta_sigma: float, exclude_floating: bool = False, n_bins: int = 36) -> dict:
    """Coordination and both estimators' anisotropies of one snapshot, projected on ``theta_sigma``."""
    bodies = snap["bodies"]
    z = coordination(snap["contacts"], bodies["id"].to_numpy())
    grains = active_contacts(snap["contacts"])
    if exclude_floating:
        keep = set(bodies["id"].to_numpy()[~z["floating"]].tolist())
        grains = grains[grains["id1"].isin(keep) & grains["id2"].isin(keep)]
    row = {k: z[k] for k in ("z", "z_nonfloating", "floating_fraction")}
    if len(grains) < 8:
        return {**row, **{k: np.nan for k in ANISOTROPIES}, "qp_fabric": np.nan}
    arrays = _frame(grains)
    fit = anisotropies_fit(arrays, n_bins)
    for name in ANISOTROPIES:
        row[name] = _project(fit[name], fit["theta" + name[1:]], theta_sigma)
    row["theta_c"] = fit["theta_c"]
    moment = anisotropies_moment(arrays)
    comb = {k: _project(a, t, theta_sigma) for k, (a, t) in moment["_combined"].items()}
    # Inverting the tensors' deviators under the model of eqs. 4-5 (exact for second harmonics):
    #   a(L) = (a_c + a_ln) / (1 + a_c a_ln / 2),  a(Xn) = (a_c + a_fn) / (1 + a_c a_fn / 2),
    #   a(Xn + Xt) = (a_c + a_fn + a_ft) / (1 + a_c a_fn / 2).
    a_c = comb["c"]
    row["a_c_moment"] = a_c
    row["a_ln_moment"] = (comb["cl"] - a_c) / (1.0 - comb["cl"] * a_c / 2.0)
    a_fn = (comb["cn"] - a_c) / (1.0 - comb["cn"] * a_c / 2.0)
    row["a_fn_moment"] = a_fn
    row["a_ft_moment"] = (comb["cnt"] - comb["cn"]) * (1.0 + a_c * a_fn / 2.0)
    row["qp_fabric"] = 0.5 * sum(row[k] for k in ANISOTROPIES)
    row["qp_fabric_moment"] = 0.5 * sum(row[k + "_moment"] for k in ANISOTROPIES)
    return row
