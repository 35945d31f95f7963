"""Do the intervals cover?  20 seeds of one setting (200 disks, s = 0.5, 8 % of shear), real engine.

    python -m benchmarks.coverage [--out runs/bench/coverage] [--jobs 2]

Groups of 4 seeds (as `granscalp summary --by point` pools them) give t intervals; the benchmark counts how many
of the 5 groups cover the mean of the other 16 seeds (a reference independent of the group), and how many of the
20 runs' own intervals (time-averaging only) cover the mean of the other 19.  Measured with a reference that
included each group's own seeds (README, loading.target_ci): 5 of 5 groups, 11 of 20 runs (the seed sd of (q/p)*
is 2.4 times the runs' own errors at 200 disks).  A statistical property of the intervals, not a promise of the
code (the point interval's formula is tested in tests/test_points.py): moved here from the test suite, where it
cost 20 runs.
Nothing is asserted; the table is printed and written to OUT/coverage.csv.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
from scipy import stats

ROOT = Path(__file__).resolve().parent.parent
SCENE = [
    "sweep.grid.s=[0.5]",
    "sample.n_particles=200",
    "loading.axial_strain=0.08",
    "loading.steady_state_start=0.03",
    "loading.export_interval=0.01",
    "sweep.replicates=20",
]


def main(argv: list[str] | None = None) -> pd.DataFrame:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("runs/bench/coverage"))
    parser.add_argument("--jobs", type=int, default=2)
    args = parser.parse_args(argv)
    command = [sys.executable, "-m", "granscalp", "sweep", str(ROOT / "configs" / "tiny.yaml"), "--out", str(args.out)]
    for item in SCENE:
        command += ["--set", item]
    subprocess.run([*command, "--jobs", str(args.jobs)], check=True)
    subprocess.run([sys.executable, "-m", "granscalp", "summary", str(args.out), "--by", "point"], check=True)
    runs = pd.read_csv(args.out / "summary.csv")
    assert (runs["status"] == "completed").all(), runs["status"].value_counts()
    point = pd.read_csv(args.out / "points.csv").iloc[0]
    values = runs.sort_values("seed")["qp_star"].to_numpy()
    pooled = float(point["qp_star"])  # the mean of all 20, as points.csv pools it
    groups = values.reshape(5, 4)
    half = stats.t.ppf(0.975, 3) * groups.std(axis=1, ddof=1) / 2.0
    others = (values.sum() - groups.sum(axis=1)) / (len(values) - 4)  # each group's reference: the other 16 seeds
    group_covers = int((np.abs(groups.mean(axis=1) - others) <= half).sum())
    own = runs["qp_star"].to_numpy()
    run_covers = int((np.abs(own - (values.sum() - own) / (len(values) - 1)) <= runs["qp_star_ci95"]).sum())
    table = pd.DataFrame(
        {
            "pooled_qp_star": [pooled],
            "pooled_ci95": [float(point["qp_star_ci95"])],
            "seed_sd": [float(np.std(values, ddof=1))],
            "mean_run_sem": [float(runs["qp_star_sem"].mean())],
            "groups_of_4_covering": [f"{group_covers} of 5"],
            "runs_covering": [f"{run_covers} of 20"],
        }
    )
    print(table.to_string(index=False))
    table.to_csv(args.out / "coverage.csv", index=False)
    return table


if __name__ == "__main__":
    main()
