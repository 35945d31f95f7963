"""``compaction_cost``: the measured compactions' steps, and the fit the dry run prices compactions by (issue 23).

Collects one row per measured packing (its size, grading, seed, kappa, rest, method, boundary and steps) from
the tables under docs/measurements whose run folders are gone (``KEPT``: their sizes spans are the configs'), and
from campaign folders given on the command line (each run's ``params.json`` and ``engine.json``); a packing
shared by several runs counts once.  The rows go to ``--table`` (default docs/measurements/compaction_steps.csv;
rows of the same packing are replaced, the others kept), the fit (``granscalp.compaction_model.fit``) is printed
with each group's residuals, and with ``--write-model`` written to the package's ``compaction_steps.json``, which
the dry run reads.  Usage::

    python -m benchmarks.compaction_cost [runs/quasistatic_periodic_10k ...] [--table T] [--write-model]
"""

from __future__ import annotations

import json
import math
import sys
from datetime import date
from pathlib import Path

import numpy as np
import pandas as pd

from benchmarks import common
from granscalp import campaign, compaction_model, config, estimate, sweep
from granscalp.state import write_atomic

TABLE = Path("docs/measurements/compaction_steps.csv")
MODEL = Path(compaction_model.__file__).with_name("compaction_steps.json")
MEASUREMENTS = Path("docs/measurements")
#: Per-run tables of ``benchmarks.quasistatic`` kept without their folders, and the size span of their configs.
KEPT = {
    "quasistatic_numerics_4000.csv": 0.5,
    "rest_criterion.csv": 0.5,
    "quasistatic_bias_10k.csv": 0.5,
}
#: The servo rows of the growth probe (``benchmarks.run growth``): the engine's protocol, without damping.
PROBE = "compaction_growth.csv"
#: The scaling study's packings (seed 1, kappa 1e4, the servo), as BENCHMARKS.md's "Scaling with N" prints them
#: (their folders are gone): N, s, rest, steps.
SCALING = [(30000, 0.2, 0.05, 39011), (30000, 0.8, 0.05, 97011), (70000, 0.2, 0.05, 57511), (70000, 0.8, 0.05, 135511)]
KEY = ["n_particles", "size_span", "seed", "kappa", "rest", "method", "boundary", "steps"]
COLUMNS = [*KEY, "grading", "inertial_steps", "source"]


def params_of(n: int, seed: int, size_span: float, kappa: float, rest: float, method: str, boundary: str) -> dict:
    """A run's resolved parameters at the configs' other settings (the defaults)."""
    raw = {
        "campaign": {"name": "compaction_cost"},
        "sample": {"n_particles": int(n), "seed": int(seed), "size_span": float(size_span)},
        "material": {"stiffness_level": float(kappa)},
        "compaction": {"unbalanced_force": float(rest), "method": method},
        "loading": {"boundary": boundary},
        "sweep": {"grid": {"sample.seed": [int(seed)]}},
    }
    return sweep.expand(config.from_dict(raw))[0].params


def row(params: dict, diameters: np.ndarray, steps: int, source: str) -> dict:
    """One measured compaction as a table row."""
    fact = estimate.compaction_facts(params, diameters)
    return {
        "size_span": params["sample"]["size_span"],
        "seed": params["sample"]["seed"],
        "steps": int(steps),
        "source": source,
        **{k: fact[k] for k in ("n_particles", "kappa", "rest", "method", "boundary", "grading", "inertial_steps")},
    }


def kept_rows(folder: Path = MEASUREMENTS) -> list[dict]:
    """The rows of the kept per-run tables and of the growth probe's servo rows."""
    rows = []
    for name, size_span in KEPT.items():
        frame = pd.read_csv(folder / name)
        method = frame["compaction"] if "compaction" in frame else pd.Series("servo", index=frame.index)
        frame = frame.assign(method=method.fillna("servo")).dropna(subset=["compaction_steps"])
        frame = frame.drop_duplicates(["n", "seed", "kappa", "rest", "method", "boundary", "compaction_steps"])
        for r in frame.itertuples():
            params = params_of(r.n, r.seed, size_span, r.kappa, r.rest, r.method, r.boundary)
            rows.append(row(params, campaign.diameters_for(params), r.compaction_steps, f"{folder / name}"))
    probe = pd.read_csv(folder / PROBE)
    for r in probe[(probe["method"] == "servo") & (probe["damping"] == 0.0)].itertuples():
        params = params_of(r.n, 1, r.size_span, 1.0e4, 0.01, "servo", "walls")
        rows.append(row(params, campaign.diameters_for(params), r.steps, f"{folder / PROBE} (servo, no damping)"))
    for n, size_span, rest, steps in SCALING:
        params = params_of(n, 1, size_span, 1.0e4, rest, "servo", "walls")
        rows.append(row(params, campaign.diameters_for(params), steps, "BENCHMARKS.md, Scaling with N: Compaction"))
    return rows


def folder_rows(folder: Path) -> list[dict]:
    """The compactions of a campaign folder's runs (those whose engine record names the packing's steps)."""
    rows = []
    for info_path in sorted(Path(folder).glob("*/engine.json")):
        steps = json.loads(info_path.read_text()).get("preparation", {}).get("compaction_steps")
        if not steps:
            continue
        params = json.loads((info_path.parent / "params.json").read_text())
        rows.append(row(params, np.asarray(params["diameters"]), steps, f"{folder} ({date.today().isoformat()})"))
    return rows


def merged(table: pd.DataFrame, new: pd.DataFrame) -> pd.DataFrame:
    """``table`` with ``new``'s rows in place of its rows of the same packing; one row per packing."""
    frame = pd.concat([table, new], ignore_index=True).drop_duplicates(KEY, keep="last")
    return frame.sort_values(KEY).reset_index(drop=True)[COLUMNS]


def residuals(table: pd.DataFrame, model: dict) -> pd.DataFrame:
    """Measured over predicted steps, by size, span, kappa, rest, method and boundary (geometric mean, range)."""
    facts = table.to_dict("records")
    ratio = [f["steps"] / compaction_model.predict(model, f) for f in facts]
    frame = table.assign(ratio=ratio)
    groups = frame.groupby(["n_particles", "size_span", "kappa", "rest", "method", "boundary"])["ratio"]
    out = groups.agg(rows="size", ratio_geomean=lambda r: math.exp(np.log(r).mean()), low="min", high="max")
    return out.reset_index()


def main(argv: list[str] | None = None) -> int:
    args = common.table_model_arguments(argv, __doc__, TABLE, MODEL, "campaign folders")
    if args.table.is_file():
        table = pd.read_csv(args.table)
    else:
        table = pd.DataFrame(kept_rows(), columns=COLUMNS)
    new = [r for source in args.sources for r in folder_rows(source)]
    table = merged(table, pd.DataFrame(new, columns=COLUMNS))
    write_atomic(args.table, table.to_csv(index=False, float_format="%.10g"))
    table = pd.read_csv(args.table)  # the fit is the table's, as written
    model = compaction_model.fit(table.to_dict("records"))
    with pd.option_context("display.width", 200):
        print(residuals(table, model).to_string(index=False, float_format=lambda v: f"{v:.3g}"))
    print()
    errors = model["standard_errors"]
    print(
        "log(steps dt / t_i) = "
        + " + ".join(f"{c:.3f} (+- {errors[t]:.3f}) {t}" for t, c in model["coefficients"].items())
        + f"; residual sd of log steps {model['residual_sd_log']:.3f}, {model['rows']} compactions"
    )
    if args.write_model:
        write_atomic(
            MODEL,
            json.dumps(
                {"source": f"{args.table} (python -m benchmarks.compaction_cost, {date.today().isoformat()})", **model},
                indent=1,
            )
            + "\n",
        )
        print(f"wrote {MODEL}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
