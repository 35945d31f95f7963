"""The shipped calibration (``granscalp/calibration.json``) from scaling tables and this machine's probes.

Each size's rate is the mean particle-steps/s of the tables' one-thread shear rows at that size (over its size
spans and repeats).  The probes are the median, probe by probe, of the measurements in ``--probes FILE`` (a JSON
list of ``granscalp.estimate.probes()`` results, each a median of three, taken on the machine of the tables over
the hours they ran: a VM's speed drifts within the hour), or else measured now.  No boot id is written: a shipped
calibration is probed on every machine, its own included.  Usage::

    python -m benchmarks.calibration_points runs/bench/scaling.csv runs/bench/scaling_70k.csv
        [--probes runs/probes.json] [--out PATH]
"""

from __future__ import annotations

import argparse
import json
import platform
import statistics
import time
from pathlib import Path

import pandas as pd

from granscalp import estimate
from granscalp.state import write_atomic


def points(tables: list[pd.DataFrame]) -> list[dict]:
    """One point per size: the mean one-thread shear rate (particle-steps/s) of the completed rows, what it
    averages (size spans, rows) and the most CPU other processes used meanwhile (``foreign_cores``, cores)."""
    rows = pd.concat(tables, ignore_index=True)
    rows = rows[(rows["threads"] == 1) & (rows["status"] == "completed")]
    out = []
    for n, group in rows.groupby("n_particles"):
        out.append(
            {
                "n_particles": int(n),
                "particle_steps_per_s": float(group["particle_steps_per_s"].mean()),
                "size_spans": sorted(float(s) for s in group["s"].unique()),
                "rows": int(len(group)),
                "foreign_cores_max": float(group["foreign_cores"].max()) if "foreign_cores" in group else None,
            }
        )
    return out


def probe_rates(measured: list[dict]) -> tuple[dict, str]:
    """The median of each probe's rates over ``measured`` (``estimate.probes()`` results), and their ranges."""
    rates = {key: float(statistics.median(m[key] for m in measured)) for key in estimate.PROBES}
    ranges = ", ".join(
        f"{estimate.probe_disks(key):,} disks {min(m[key] for m in measured):.3g}-{max(m[key] for m in measured):.3g}"
        for key in estimate.PROBES
    )
    return rates, f"the median of {len(measured)} medians of three ({ranges})"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("tables", type=Path, nargs="+", help="scaling tables (runs/bench/scaling*.csv)")
    parser.add_argument("--probes", type=Path, help="a JSON list of estimate.probes() results; else measured now")
    parser.add_argument("--out", type=Path, default=estimate.DEFAULT)
    args = parser.parse_args(argv)
    measured = points([pd.read_csv(path) for path in args.tables])
    probe_runs = json.loads(args.probes.read_text()) if args.probes else [estimate.probes()]
    rates, spread = probe_rates(probe_runs)
    data = {
        "machine": platform.node(),
        "measured": time.strftime("%Y-%m-%d %H:%M"),
        "points": measured,
        "note": f"python -m benchmarks.calibration_points {' '.join(map(str, args.tables))}: the shear stage, "
        "double, one thread, "
        "the mean of each size's one-thread rows (the tables of python -m benchmarks.run scaling and its long "
        "variants; the engine giving the grains ids along x); beyond the ends the rate is held",
        **rates,
        "probe_note": "yade_scripts/probe.py at 900 and 16,384 disks (estimate.PROBES), one thread, per CPU second: "
        f"{spread}, measured on the machine of the points' tables",
    }
    write_atomic(args.out, json.dumps(data, indent=1) + "\n")
    print(json.dumps(data, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
