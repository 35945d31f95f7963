"""Points of a campaign: runs that differ only in their seed, pooled with seed-to-seed scatter.

A point is one setting of every non-seed parameter.  For each steady-state quantity the point table gives
the mean over its completed replicates, the between-seed standard deviation, and a 95 % confidence
interval of the mean that includes that scatter:

* n >= 2 replicates: t_{0.975, n-1} sd / sqrt(n) (the between-seed sd already holds each run's own
  time-averaging noise, so nothing is added to it);
* n = 1: 1.96 times the run's own standard error (``<q>_sem``: the autocorrelation-time error of its
  window), flagged ``seed_scatter: false`` because no seed scatter was measured.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd

from . import campaign, grading, summary
from .state import RunState, write_atomic
from .sweep import label_value, point_key
from .yade_scripts import steady

#: Steady-state quantities pooled per point (each with its ``_sem`` in the run summary).
QUANTITIES = ("qp_star", "qp_peak", "solid_fraction", "z", "a_c", "a_ln", "a_fn", "a_ft", "qp_fabric")


#: The sample's state and microstructure a point's table carries beside its strength (means over seeds).
STATE_QUANTITIES = ("solid_fraction", "z", "a_c", "a_ln", "a_fn", "a_ft")


def t95(df: float) -> float:
    """Student's t quantile t_{0.975, df} (``scipy.special.stdtrit``, equal to ``scipy.stats.t.ppf`` to the bit;
    scipy.stats would add about a second to every command's start, scipy.special at import half a second)."""
    from scipy import special

    return float(special.stdtrit(df, 0.975))


def half_width(sd: float, n: int) -> float:
    """95 % half-width of the mean of ``n`` seeds with between-seed sd ``sd``: t_{0.975, n-1} sd / sqrt(n)."""
    return float(t95(n - 1) * sd / np.sqrt(n))


def welch_half_width(se_a: float, n_a: int, se_b: float, n_b: int) -> float:
    """The 95 % Welch half-width of a difference of two means with standard errors ``se_a``, ``se_b`` over ``n_a``,
    ``n_b`` seeds: t_{0.975, nu} sqrt(se_a^2 + se_b^2), nu by Welch-Satterthwaite over the sides with at least two
    seeds (the normal quantile where no side has, or the errors are 0)."""
    var = se_a**2 + se_b**2
    parts = [se**4 / (n - 1) for se, n in ((se_a, n_a), (se_b, n_b)) if n >= 2]
    nu = var**2 / sum(parts) if parts and var > 0 else math.inf
    return (t95(nu) if math.isfinite(nu) else steady.Z95) * math.sqrt(var)


def aggregate(runs: pd.DataFrame, keys: pd.Series, labels: dict[str, dict]) -> pd.DataFrame:
    """Pool completed runs by point.

    Parameters
    ----------
    runs
        Summary rows (``summary.build``) of completed runs: ``run_id``, each quantity and its ``_sem``,
        ``wall_time_s`` (s).
    keys
        Point id of each run, indexed like ``runs``.
    labels
        Point id -> the point's swept values (seed left out), the columns that name it.
    """
    rows = []
    for key, group in runs.groupby(keys, sort=False):
        n = len(group)
        row = {"point": key, **labels[key], "n_replicates": n, "seed_scatter": n >= 2}
        row["cpu_time_s"] = float(group["wall_time_s"].sum())  # one single-threaded engine per run
        for q in QUANTITIES:
            if q not in group:
                continue
            values = group[q].to_numpy(dtype=float)
            values = values[np.isfinite(values)]
            row[q] = float(values.mean()) if values.size else np.nan
            if values.size >= 2:
                sd = float(values.std(ddof=1))
                row[f"{q}_sd_seeds"] = sd
                row[f"{q}_ci95"] = half_width(sd, values.size)
            else:
                row[f"{q}_sd_seeds"] = np.nan
                sem = group[f"{q}_sem"].iloc[0] if f"{q}_sem" in group else np.nan
                row[f"{q}_ci95"] = float(steady.Z95 * sem)
        rows.append(row)
    return pd.DataFrame(rows)


def build(out: Path) -> pd.DataFrame:
    """The point table of the campaign in ``out`` (completed runs of the current sweep only)."""
    doc = campaign.read_resolved(out)
    runs = summary.build(out)
    keys, labels = {}, {}
    for run in doc["runs"]:
        key = point_key(run["params"])
        keys[run["run_id"]] = key
        sample = run["params"]["sample"]
        named = ("sample.seed", "sample.size_span", "sample.shape_a", "sample.shape_b")
        swept = {k: label_value(v) for k, v in run["swept"].items() if k not in named}
        labels[key] = {
            "s": sample["size_span"],
            "a": sample["shape_a"],
            "b": sample["shape_b"],
            "curve": grading.curve_name(sample),
            "boundary": run["params"]["loading"].get("boundary", "walls"),
            **swept,
        }
    done = runs[(runs["status"] == RunState.COMPLETED) & runs["run_id"].isin(keys)]
    table = aggregate(done, done["run_id"].map(keys), labels)
    target = (doc.get("sweep") or {}).get("target_ci")
    if target is not None and len(table):
        table["target_ci"] = target
        table["target_met"] = table["seed_scatter"] & (table["qp_star_ci95"] <= target)
    return table


def write(out: Path, table: pd.DataFrame) -> Path:
    """Write ``points.csv`` atomically and return its path."""
    path = Path(out) / "points.csv"
    write_atomic(path, table.to_csv(index=False))
    return path
