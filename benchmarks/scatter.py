"""``scatter``: the seed-to-seed sd of (q/p)* against the number of disks, and its fit (issue 24).

Reads campaigns of ``configs/seed_scatter.yaml``'s and ``configs/quasistatic_bias.yaml``'s kind (or the per-run
tables ``benchmarks.quasistatic --csv`` writes), keeps the runs at the demo's numerics (``quasistatic.NUMERICS``),
and per size and drive (``granscalp.scatter.drive_of``: the paper's walls, the absorbing walls, the cell) gives the
seeds, the mean and the between-seed sd of (q/p)*.  Those rows replace the same size and drive in the table
(``--table``, default docs/measurements/seed_scatter.csv), whose other rows (measurements whose run folders are
gone: their source says where the numbers were printed) stay.  Then sd(N) = sd_1000 (N / 1000)^-alpha is fitted per
drive with two sizes or more (``granscalp.scatter.fit``), printed, and with ``--write-model`` written to the
package's ``seed_scatter.json``, which the dry run reads.  Usage::

    python -m benchmarks.scatter [runs/seed_scatter runs/quasistatic_bias_10k ...] [--table T] [--write-model]
"""

from __future__ import annotations

import json
import sys
from datetime import date
from pathlib import Path

import pandas as pd

from benchmarks import common, quasistatic
from granscalp import scatter
from granscalp.state import write_atomic

TABLE = Path("docs/measurements/seed_scatter.csv")
MODEL = Path(scatter.__file__).with_name("seed_scatter.json")
COLUMNS = ["n_particles", "drive", "n_seeds", "qp_star_mean", "qp_star_sd", "source"]


def drive(frame: pd.DataFrame) -> pd.Series:
    """Each per-run row's drive, as :func:`granscalp.scatter.drive_of` names it."""
    absorbing = frame["absorber"].notna().map({True: "absorbing", False: "walls"})
    return absorbing.where(frame["boundary"] == "walls", "cell")


def measured(sources: list[Path]) -> pd.DataFrame:
    """The table's rows of the runs in ``sources``: per size and drive at the demo's numerics."""
    runs = quasistatic.table(*sources)
    runs = runs[
        (runs["kappa"] == quasistatic.NUMERICS["kappa"])
        & (runs["inertial_number"] == quasistatic.NUMERICS["inertial_number"])
        & (runs["memory"].fillna(2.0) == 2.0)
        & runs["qp_star"].notna()
    ]
    runs = runs.assign(drive=drive(runs))
    names = ", ".join(str(s) for s in sources)
    rows = [
        {
            "n_particles": int(n),
            "drive": d,
            "n_seeds": len(group),
            "qp_star_mean": group["qp_star"].mean(),
            "qp_star_sd": group["qp_star"].std(ddof=1),
            "source": f"python -m benchmarks.scatter {names} ({date.today().isoformat()})",
        }
        for (n, d), group in runs.groupby(["n", "drive"])
    ]
    return pd.DataFrame(rows, columns=COLUMNS)


def merged(table: pd.DataFrame, new: pd.DataFrame) -> pd.DataFrame:
    """``table`` with the rows of ``new`` in place of its rows of the same size and drive."""
    keys = ["n_particles", "drive"]
    kept = table.merge(new[keys], on=keys, how="left", indicator=True)
    kept = kept[kept["_merge"] == "left_only"].drop(columns="_merge")
    return pd.concat([kept, new], ignore_index=True).sort_values(keys).reset_index(drop=True)[COLUMNS]


def fits(table: pd.DataFrame) -> dict:
    """The fit of each drive with two sizes or more, each of two seeds or more."""
    out = {}
    for d, group in table[table["n_seeds"] >= 2].groupby("drive"):
        if group["n_particles"].nunique() >= 2:
            out[d] = scatter.fit(group["n_particles"], group["n_seeds"], group["qp_star_sd"])
    return out


def main(argv: list[str] | None = None) -> int:
    args = common.table_model_arguments(
        argv, __doc__, TABLE, MODEL, "campaign folders or benchmarks.quasistatic tables"
    )
    table = pd.read_csv(args.table) if args.table.is_file() else pd.DataFrame(columns=COLUMNS)
    if args.sources:
        table = merged(table, measured(args.sources))
        write_atomic(args.table, table.to_csv(index=False, float_format="%.6g"))
        table = pd.read_csv(args.table)  # the fit is the table's, as written
    found = fits(table)
    with pd.option_context("display.width", 250, "display.max_colwidth", 80):
        print(table.to_string(index=False, float_format=lambda v: f"{v:.4g}"))
    print()
    for d, f in found.items():
        low, high = (f"{a:.2f}" if a is not None else "?" for a in f["alpha_ci95"])
        print(
            f"{d}: sd(N) = {f['sd_1000']:.4f} (N / 1000)^-{f['alpha']:.2f}, alpha 95 % [{low}, {high}], "
            f"sizes {f['sizes']}, {f['seeds']} seeds, goodness of fit p = "
            + (f"{f['p_fit']:.2g}" if f["p_fit"] is not None else "-")
        )
    if args.write_model:
        model = {"source": f"{args.table} (python -m benchmarks.scatter, {date.today().isoformat()})", **found}
        write_atomic(MODEL, json.dumps(model, indent=1) + "\n")
        print(f"wrote {MODEL}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
