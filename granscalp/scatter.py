"""The seed-to-seed scatter of (q/p)* against the sample's size: its fit, and the seeds an interval will need.

Two seeds of one setting differ by their disks' sizes and places, so a point's (q/p)* has a between-seed standard
deviation sd(N) that falls with the number of disks N.  Measured (``configs/seed_scatter.yaml`` and the campaigns
of ``configs/quasistatic_bias.yaml``; the table ``docs/measurements/seed_scatter.csv``) and fitted per drive of
the shear as

    sd(N) = sd_1000 (N / 1000)^-alpha

by maximum likelihood on the sample variances (each s^2 (n - 1) / sd^2 a chi-square of n - 1 degrees of freedom,
so a size of few seeds weighs little), alpha's 95 % interval by the profile likelihood.  The fit ships as
``seed_scatter.json`` (``python -m benchmarks.scatter`` writes it), and the dry run uses it to predict the seeds
``sweep.target_ci`` and ``sweep.target_difference_ci`` will need (``replicates.seeds_needed``,
:func:`seeds_for_difference`).

Independent sub-volumes would give alpha = 1/2.  A run's shear costs ~N core-seconds per unit strain (the steps
to a strain do not depend on N at a fixed inertial number), and the seeds for an interval go as sd(N)^2, so an
interval costs ~N^(1 - 2 alpha): with alpha below 1/2 a small sample with many seeds is the cheaper way to an
interval (what it costs in representativeness is the bias of a small box, not its scatter).
"""

from __future__ import annotations

import json
import math
from importlib import resources

import numpy as np

from .points import welch_half_width

#: The size the fit's amplitude is quoted at (disks).
N_REF = 1000
#: The drives of the shear the scatter is measured for (:func:`drive_of`).
DRIVES = ("walls", "absorbing", "cell")


def drive_of(params: dict) -> str:
    """The drive a run shears with: ``cell`` (``loading.boundary: periodic``), ``absorbing`` (walls with
    ``loading.absorber`` set) or ``walls`` (the paper's walls)."""
    loading = params["loading"]
    if loading.get("boundary", "walls") == "periodic":
        return "cell"
    return "absorbing" if loading.get("absorber") is not None else "walls"


def _log_likelihood(log_sd_ref: float, alpha: float, n_particles, n_seeds, sd) -> float:
    """The log-likelihood (up to a constant) of the sample sds ``sd`` over ``n_seeds`` seeds at ``n_particles``."""
    dof = np.asarray(n_seeds, float) - 1.0
    model = 2.0 * (log_sd_ref - alpha * np.log(np.asarray(n_particles, float) / N_REF))  # log sd(N)^2
    return float(np.sum(-0.5 * dof * model - 0.5 * dof * np.asarray(sd, float) ** 2 * np.exp(-model)))


def _profile(alpha: float, n_particles, n_seeds, sd) -> tuple[float, float]:
    """The amplitude's best log sd_1000 at ``alpha`` (closed form: the pooled variance at N_REF) and its
    log-likelihood."""
    dof = np.asarray(n_seeds, float) - 1.0
    scaled = np.asarray(sd, float) ** 2 * (np.asarray(n_particles, float) / N_REF) ** (2.0 * alpha)
    log_sd_ref = 0.5 * math.log(float(np.sum(dof * scaled) / np.sum(dof)))
    return log_sd_ref, _log_likelihood(log_sd_ref, alpha, n_particles, n_seeds, sd)


def fit(n_particles, n_seeds, sd) -> dict:
    """sd(N) = sd_1000 (N / 1000)^-alpha fitted to between-seed sds.

    Parameters
    ----------
    n_particles
        Disks of each size (at least two distinct sizes).
    n_seeds
        Seeds each sd is measured over (at least 2).
    sd
        Between-seed standard deviation of (q/p)* (n - 1; dimensionless).

    Returns
    -------
    dict
        ``sd_1000`` (dimensionless), ``alpha`` and ``alpha_ci95`` (its 95 % profile-likelihood interval; an end
        beyond [-2, 3] is None), ``deviance`` (sum of (n - 1)(r - 1 - ln r), r = s^2 / sd(N)^2) and ``p_fit`` (its
        chi-square probability of rows - 2 degrees of freedom: a small one says one power law does not describe
        the rows; None with two rows), ``sizes``, ``seeds`` (the rows' totals).
    """
    from scipy import optimize, stats  # here: scipy.stats is about a second of every command's start

    n_particles, n_seeds, sd = (np.asarray(v, float) for v in (n_particles, n_seeds, sd))
    if len(set(n_particles.tolist())) < 2 or (n_seeds < 2).any():
        raise ValueError("the scatter's fit needs two sizes or more, each of two seeds or more")
    best = optimize.minimize_scalar(
        lambda a: -_profile(a, n_particles, n_seeds, sd)[1], bounds=(-2.0, 3.0), method="bounded"
    )
    alpha = float(best.x)
    log_sd_ref, top = _profile(alpha, n_particles, n_seeds, sd)
    drop = 0.5 * float(stats.chi2.ppf(0.95, 1))

    def excess(a: float) -> float:
        return top - _profile(a, n_particles, n_seeds, sd)[1] - drop

    ends = []
    for edge in (-2.0, 3.0):
        ends.append(float(optimize.brentq(excess, min(alpha, edge), max(alpha, edge))) if excess(edge) > 0 else None)
    ratio = sd**2 / (math.exp(log_sd_ref) * (n_particles / N_REF) ** -alpha) ** 2
    deviance = float(np.sum((n_seeds - 1.0) * (ratio - 1.0 - np.log(ratio))))
    free = len(n_particles) - 2
    return {
        "sd_1000": math.exp(log_sd_ref),
        "alpha": alpha,
        "alpha_ci95": ends,
        "deviance": deviance,
        "p_fit": float(stats.chi2.sf(deviance, free)) if free > 0 else None,
        "sizes": sorted({int(n) for n in n_particles}),
        "seeds": int(n_seeds.sum()),
    }


def load() -> dict:
    """The fits shipped with the package (``seed_scatter.json``): drive -> :func:`fit`'s dict, and ``source``."""
    return json.loads(resources.files("granscalp").joinpath("seed_scatter.json").read_text())


def describe(model: dict | None = None) -> str:
    """The fits in words: each drive's sd(N), and where they were measured."""
    model = load() if model is None else model
    fitted = "; ".join(f"{d} {m['sd_1000']:.4f} (N / 1000)^-{m['alpha']:.2f}" for d, m in model.items() if d in DRIVES)
    return f"sd(N) = {fitted} (measured at s = 0.5, b = 1; README, 'Seeds or disks')"


def predicted_sd(model: dict, n_particles: float) -> float:
    """sd(N) of a fit (:func:`fit`'s dict) at ``n_particles`` disks."""
    return model["sd_1000"] * (n_particles / N_REF) ** -model["alpha"]


def seeds_for_difference(sd_a: float, sd_b: float, target: float, cap: int) -> int:
    """Seeds on each side (2 to ``cap``) for the 95 % Welch interval of a difference of two points' means, of
    between-seed sds ``sd_a`` and ``sd_b``, to reach ``target``: ``cap`` if none."""
    for n in range(2, cap + 1):
        if welch_half_width(sd_a / math.sqrt(n), n, sd_b / math.sqrt(n), n) <= target:
            return n
    return cap


def predict(runs, n_particles: dict, shear_core_h: dict, target_ci, target_difference_ci, cap: int, model=None):
    """Per point of ``runs``, the seeds and shear core-hours ``sweep.target_ci`` and ``sweep.target_difference_ci``
    are predicted to need, from the fitted scatter at the point's size.

    Parameters
    ----------
    runs
        The sweep's runs (``sweep.RunSpec``), every seed of every point.
    n_particles, shear_core_h
        Run id -> its disks, its estimated shear core-hours (``estimate.shear_core_hours``).
    target_ci, target_difference_ci
        The targets (None: not asked).
    cap
        ``sweep.max_replicates``.
    model
        :func:`load`'s fits (default: the package's).

    Returns
    -------
    list of dict
        Per point: ``point`` (its swept values), ``drive``, ``n_particles``, ``sd_predicted`` (None where the
        drive's scatter is not fitted), ``seeds_predicted`` (at least the point's planned seeds), and
        ``shear_core_h_predicted`` (that many seeds at its runs' mean estimate).
    """
    from . import replicates, sweep

    model = load() if model is None else model
    points: dict[str, dict] = {}
    for r in runs:
        key = sweep.point_key(r.params)
        entry = points.setdefault(key, {"runs": [], "params": r.params, "swept": r.swept})
        entry["runs"].append(r.run_id)
    for entry in points.values():
        entry["n"] = sum(n_particles[i] for i in entry["runs"]) / len(entry["runs"])
        fitted = model.get(drive_of(entry["params"]))
        entry["sd"] = predicted_sd(fitted, entry["n"]) if fitted else None
        entry["seeds"] = len(entry["runs"])
        if entry["sd"] is not None and target_ci is not None:
            entry["seeds"] = max(entry["seeds"], replicates.seeds_needed(entry["sd"], target_ci, cap))
    if target_difference_ci is not None:
        for proto, variant in replicates.pairs(r.params for r in runs):
            a, b = points[proto], points[variant]
            if a["sd"] is None or b["sd"] is None:
                continue
            n = seeds_for_difference(a["sd"], b["sd"], target_difference_ci, cap)
            a["seeds"], b["seeds"] = max(a["seeds"], n), max(b["seeds"], n)
    rows = []
    for entry in points.values():
        per_run = sum(shear_core_h[i] for i in entry["runs"]) / len(entry["runs"])
        rows.append(
            {
                "point": _label(entry["swept"]),
                "drive": drive_of(entry["params"]),
                "n_particles": round(entry["n"]),
                "sd_predicted": entry["sd"],
                "seeds_predicted": entry["seeds"] if entry["sd"] is not None else None,
                "shear_core_h_predicted": entry["seeds"] * per_run if entry["sd"] is not None else None,
            }
        )
    return rows


def _label(swept: dict) -> str:
    """A point's swept values, short: each key's last part, values that are set (seed left out)."""
    shown = [(k.split(".")[-1], v) for k, v in swept.items() if k != "sample.seed" and v is not None]
    return ", ".join(f"{k}={v:g}" if isinstance(v, float) else f"{k}={v}" for k, v in shown) or "-"
