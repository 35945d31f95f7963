"""What a compaction will take before it runs: its steps, from a fit to measured compactions.

A compaction ends when the walls hold p and the grains are at rest, so its length is set by how fast disks move
under p, not by their contacts.  Its steps are counted in the inertial time of a mean disk, t_i = d_mean
sqrt(rho / p), over the time step dt = c sqrt(m_min / kn) (``estimate.inertial_steps``; the shear's steps are
counted the same way), and what is left is fitted, by least squares on the logarithms of measured compactions
(``docs/measurements/compaction_steps.csv``; ``python -m benchmarks.compaction_cost --write-model`` writes the fit
to the package's ``compaction_steps.json``):

    log(steps dt / t_i) = a + beta log(N / 1000) + h log(d_mean / d_min) + k log(kappa / 1e4)
                          + r log(rest / 0.01) + g [method is growth] + q [boundary is periodic]

A term is fitted only when the table varies in it (an indicator needs two rows of its kind); a run outside what
was measured is priced by the terms there are.  The fit's residual sd (of log steps) is the estimate's
uncertainty: the seed-to-seed scatter of a compaction's steps is most of it.
"""

from __future__ import annotations

import json
import math
from importlib import resources

import numpy as np

#: The regressors of the fit, by name, as functions of one compaction's facts (:func:`facts`).
TERMS = {
    "log_n": lambda f: math.log(f["n_particles"] / 1000.0),
    "log_grading": lambda f: math.log(f["grading"]),
    "log_kappa": lambda f: math.log(f["kappa"] / 1.0e4),
    "log_rest": lambda f: math.log(f["rest"] / 0.01),
    "growth": lambda f: float(f["method"] == "growth"),
    "periodic": lambda f: float(f["boundary"] == "periodic"),
}


#: A fact within this share of the span's ends is inside it (one grading's sampled d_mean / d_min differs by
#: ~1e-3 between sizes and seeds).
SPAN_TOLERANCE = 0.01
#: Where the fit lists the kinds it measured, by fact.
KINDS = {"method": "methods", "boundary": "boundaries"}
#: How the dry run names the facts.
NAMES = {"n_particles": "N", "grading": "d_mean/d_min", "kappa": "stiffness_level", "rest": "unbalanced_force"}


def facts(params: dict, diameters: np.ndarray, inertial_steps: float) -> dict:
    """What the model reads of a run: size, stiffness level, rest, method, boundary, d_mean / d_min and
    ``inertial_steps``, t_i / dt (``estimate.inertial_steps``)."""
    return {
        "n_particles": len(diameters),
        "kappa": float(params["material"]["stiffness_level"]),
        "rest": float(params["compaction"]["unbalanced_force"]),
        "method": params["compaction"].get("method", "servo"),
        "boundary": params["loading"].get("boundary", "walls"),
        "grading": float(np.mean(diameters) / np.min(diameters)),
        "inertial_steps": float(inertial_steps),
    }


def fitted_terms(rows: list[dict]) -> list[str]:
    """The terms the rows can fit: a logarithm that takes two values or more, an indicator set in two rows."""
    out = []
    for name, term in TERMS.items():
        values = [term(r) for r in rows]
        if (len(set(values)) >= 2) if name.startswith("log_") else sum(values) >= 2:
            out.append(name)
    return out


def fit(rows: list[dict]) -> dict:
    """Least squares of log(steps / inertial_steps) on the terms ``rows`` (facts with ``steps``) vary in.

    Returns the coefficients (``intercept`` and one per term), their standard errors, the residual sd of log
    steps, the number of rows and the range of each fact the rows span.
    """
    terms = fitted_terms(rows)
    x = np.array([[1.0] + [TERMS[t](r) for t in terms] for r in rows])
    y = np.array([math.log(r["steps"] / r["inertial_steps"]) for r in rows])
    if len(rows) <= x.shape[1]:
        raise ValueError(f"compaction fit: expected more rows than its {x.shape[1]} terms, got {len(rows)}")
    coef, _, rank, _ = np.linalg.lstsq(x, y, rcond=None)
    if rank < x.shape[1]:
        raise ValueError(f"compaction fit: expected the rows to vary independently in {terms}, got rank {rank}")
    residual = y - x @ coef
    dof = len(rows) - x.shape[1]
    sd = float(math.sqrt(residual @ residual / dof))
    errors = np.sqrt(np.diag(np.linalg.inv(x.T @ x)) * sd**2)
    names = ["intercept", *terms]
    return {
        "coefficients": dict(zip(names, map(float, coef))),
        "standard_errors": dict(zip(names, map(float, errors))),
        "residual_sd_log": sd,
        "rows": len(rows),
        "span": {
            key: [min(r[key] for r in rows), max(r[key] for r in rows)]
            for key in ("n_particles", "grading", "kappa", "rest")
        },
        "methods": sorted({r["method"] for r in rows}),
        "boundaries": sorted({r["boundary"] for r in rows}),
    }


def predict(model: dict, fact: dict) -> float:
    """The compaction's steps the model gives for one run's facts (:func:`facts`): the fit's median."""
    coef = model["coefficients"]
    log_ratio = coef["intercept"] + sum(c * TERMS[t](fact) for t, c in coef.items() if t != "intercept")
    return fact["inertial_steps"] * math.exp(log_ratio)


def outside(model: dict, fact: dict) -> list[tuple[str, object]]:
    """What of a run's facts the fit did not measure, as (fact, value): a size, d_mean / d_min, kappa or rest out
    of the span, a method or boundary absent.  The estimate is then an extrapolation."""
    out = [
        (key, fact[key])
        for key, (low, high) in model["span"].items()
        if not low * (1 - SPAN_TOLERANCE) <= fact[key] <= high * (1 + SPAN_TOLERANCE)
    ]
    return out + [(key, fact[key]) for key, kinds in KINDS.items() if fact[key] not in model[kinds]]


def packings(count: int) -> str:
    """``count`` packings, in words ("1 packing", "2 packings")."""
    return f"{count} packing" + ("" if count == 1 else "s")


def describe_outside(model: dict, found: list[tuple[str, object]]) -> list[str]:
    """One phrase per fact of :func:`outside`'s findings over several runs: how many, which values, what was
    measured."""
    by_fact: dict[str, list] = {}
    for key, value in found:
        by_fact.setdefault(key, []).append(value)
    phrases = []
    for key, values in by_fact.items():
        if key in model["span"]:
            low, high = model["span"][key]
            shown = f"{min(values):.3g}" + (f"-{max(values):.3g}" if max(values) > min(values) else "")
            shown += f" (measured {low:.3g}-{high:.3g})"
        else:
            shown = f"{', '.join(sorted(set(map(str, values))))} (measured {', '.join(model[KINDS[key]])})"
        phrases.append(f"{packings(len(values))} at {NAMES.get(key, key)} {shown}")
    return phrases


def load() -> dict:
    """The fit shipped with the package (``compaction_steps.json``)."""
    return json.loads(resources.files("granscalp").joinpath("compaction_steps.json").read_text())
