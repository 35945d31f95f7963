"""``drift``: does the drift test fire on steady windows of real series (issue 22, item 4)?

Reads a campaign of long runs (``configs/drift.yaml``: 1,000 disks to 60 % strain) and cuts each run's dense q/p
series into windows (15-30 %, 30-45 %, 45-60 % by default).  Per window: the slope of q/p against strain, its
standard error and the drift flag (``granscalp.uncertainty.drift``, the test ``summary.csv`` reports), tau and
the window mean.  Per window position: how often the flag fires (with a 95 % binomial interval), the slopes'
mean and their seed-to-seed sd against the mean of the reported standard errors.  If the later windows (surely
steady: the mean does not move between them) flag far more than 5 % of the time, or the slopes scatter more
than their standard errors say, the test fires too often on real series; if only the first window flags, with
slopes of one sign, that window is not steady.  Usage::

    python -m benchmarks.drift runs/drift [--windows 0.15 0.30 0.45 0.60]
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np
import pandas as pd
from scipy import stats

from granscalp import store, uncertainty


def windows_of(run_dir: Path, edges: list[float]) -> list[dict]:
    """One row per window of one run."""
    params = json.loads((run_dir / "params.json").read_text())
    dense = store.read_table(run_dir / "result.h5", "series")
    shear = dense[dense["stage"] == "shear"]
    rows = []
    for lo, hi in zip(edges[:-1], edges[1:]):
        w = shear[(shear["strain"] >= lo) & (shear["strain"] < hi)]
        if len(w) < 16:
            continue
        trend = uncertainty.drift(w["strain"].to_numpy(), w["qp"].to_numpy())
        mean = uncertainty.mean_error(w["qp"].to_numpy())
        rows.append(
            {
                "run": run_dir.name,
                "s": params["sample"]["size_span"],
                "seed": params["sample"]["seed"],
                "window": f"{lo:.2f}-{hi:.2f}",
                "rows": len(w),
                "qp_mean": mean["mean"],
                "qp_sem": mean["sem"],
                "tau_rows": mean["tau"],
                "slope": trend["slope"],
                "slope_sem": trend["slope_sem"],
                "drifting": trend["drifting"],
            }
        )
    return rows


def rates(frame: pd.DataFrame) -> pd.DataFrame:
    """Per window position (and grading): flags / windows with a 95 % Clopper-Pearson interval, the slopes' mean,
    their sd between seeds and the mean reported standard error."""
    out = []
    for (window, s), g in frame.groupby(["window", "s"]):
        k, n = int(g["drifting"].sum()), len(g)
        lo = stats.beta.ppf(0.025, k, n - k + 1) if k > 0 else 0.0
        hi = stats.beta.ppf(0.975, k + 1, n - k) if k < n else 1.0
        out.append(
            {
                "window": window,
                "s": s,
                "flagged": f"{k}/{n}",
                "rate_ci95": f"{lo:.2f}-{hi:.2f}",
                "qp_mean": g["qp_mean"].mean(),
                "slope_mean": g["slope"].mean(),
                "slope_sd_seeds": g["slope"].std(ddof=1),
                "slope_sem_reported": g["slope_sem"].mean(),
                "scatter_over_sem": g["slope"].std(ddof=1) / g["slope_sem"].mean(),
            }
        )
    return pd.DataFrame(out)


def mean_checks(frame: pd.DataFrame) -> pd.DataFrame:
    """Consecutive windows of one run against each other: the difference of their mean q/p over its error
    sqrt(sem_1^2 + sem_2^2).  Steady windows with honest errors give scores of rms 1."""
    out = []
    for run, g in frame.groupby("run"):
        g = g.sort_values("window")
        for (_, a), (_, b) in zip(g.iloc[:-1].iterrows(), g.iloc[1:].iterrows()):
            z = (b["qp_mean"] - a["qp_mean"]) / np.hypot(a["qp_sem"], b["qp_sem"])
            out.append({"run": run, "windows": f"{a['window']} / {b['window']}", "z": z})
    table = pd.DataFrame(out)
    rms = table.groupby("windows")["z"].apply(lambda z: float(np.sqrt(np.mean(z**2))))
    return rms.reset_index().rename(columns={"z": "rms_z"})


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("folder", type=Path)
    parser.add_argument("--windows", type=float, nargs="+", default=[0.15, 0.30, 0.45, 0.60])
    args = parser.parse_args(argv)
    rows = [r for p in sorted(args.folder.glob("*/result.h5")) for r in windows_of(p.parent, args.windows)]
    frame = pd.DataFrame(rows)
    with pd.option_context("display.width", 250, "display.max_columns", None):
        print(frame.to_string(index=False, float_format=lambda v: f"{v:.4g}"))
        print()
        print(rates(frame).to_string(index=False, float_format=lambda v: f"{v:.4g}"))
        print()
        print(mean_checks(frame).to_string(index=False, float_format=lambda v: f"{v:.4g}"))
    return 0


if __name__ == "__main__":
    sys.exit(main())
