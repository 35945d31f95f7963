"""``quasistatic``: the standing wave and the steady state against the shear's start and the walls (issue 22).

Reads campaigns of ``configs/quasistatic.yaml``'s kind (runs that differ in size, ``loading.boundary``,
``loading.start`` and ``loading.absorber``; ``configs/rest_criterion.yaml``'s differ in the compaction's rest) and
tabulates, per run, from its stored series and snapshots
(``granscalp.reduce``, so runs made before a column existed get it too): the wave (``wave_amplitude``,
``start_gap_rms``, ``stress_gap_rms`` / ``stress_gap_max``), the time-averaged gaps between contacts and walls,
the lateral stress against p, the estimated and measured wave periods, and the steady state ((q/p)* with its
95 % interval, peak, phi, z, a_c, a_ln), and the steps of the compaction that made the run's packing (whichever
run made it).  ``period_measured_steps`` is the highest peak of the window's periodogram
(``reduce.standing_wave``): the wave's period where the walls ring (the paper's walls: 2.8-3.0x the affine
estimate), but once the absorbing walls have taken the wave out, the slow fluctuations of the flow, whose red
spectrum peaks at the search's edge (an eighth of the window): at 4,000 disks a strain of 0.0063-0.0084 at
every kappa (1e3-1e5) and I (5e-4-2e-3) against the edge's 0.0088, so there it is no period of the sample's.
The ``start_*`` columns are ``reduce.shear_start``'s.  Usage::

    python -m benchmarks.quasistatic runs/quasistatic [more campaigns or --csv tables ...] [--csv out.csv]
        [--reference ramp/0.4]
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np
import pandas as pd
from granscalp.yade_scripts import steady

from granscalp import campaign, config, points, reduce, state, store

COLUMNS = [
    "n",
    "seed",
    "boundary",
    "start",
    "absorber",
    "memory",
    "ramp_periods",
    "ramp_inertial_stress",
    "kappa",
    "inertial_number",
    "rest",
    "compaction",
    "wave_amplitude",
    "wave_band_amplitude",
    "start_gap_rms",
    "start_sxx_max",
    "start_sxx_min",
    "start_syy_max",
    "start_syy_max_strain",
    "stress_gap_rms",
    "stress_gap_max",
    "sxx_gap_steady",
    "syy_gap_steady",
    "lateral_gap",
    "period_measured_steps",
    "period_estimated_steps",
    "period_estimated_engine",
    "qp_star",
    "qp_star_ci95",
    "qp_peak",
    "solid_fraction",
    "z",
    "a_c",
    "a_ln",
    "shear_s",
    "compaction_steps",
    "compaction_overshoot",
]


def run_row(run_dir: Path) -> dict:
    """One run's row (see the module's docstring)."""
    params = json.loads((run_dir / "params.json").read_text())
    info = json.loads((run_dir / "engine.json").read_text())
    result = run_dir / "result.h5"
    reduced = store.read_table(result, "reduced")
    dense = store.read_table(result, "series")
    period = campaign.wave_period_estimate(store.read_snapshots(run_dir), params)
    out = reduce.steady_state(reduced, dense, params["loading"]["steady_state_start"], period)
    drive = info.get("drive") or {}
    pressure = params["loading"]["confining_pressure"]
    return {
        "n": len(params["diameters"]),
        "seed": params["sample"]["seed"],
        "boundary": params["loading"].get("boundary", "walls"),
        "start": params["loading"]["start"],
        "absorber": params["loading"]["absorber"],
        "memory": params["loading"]["absorber_memory"],
        "ramp_periods": params["loading"]["ramp_periods"],
        "ramp_inertial_stress": params["loading"].get("ramp_inertial_stress"),  # runs of before the key: none
        "kappa": params["material"]["stiffness_level"],
        "inertial_number": params["loading"]["inertial_number"],
        "rest": params["compaction"]["unbalanced_force"],
        "compaction": params["compaction"].get("method", "servo"),  # runs of before the key: the servo
        **{k: out.get(k) for k in COLUMNS if k in out},
        "lateral_gap": out["lateral_stress"] / pressure - 1.0,
        "period_measured_steps": out["wave_period_steps"],
        "period_estimated_steps": out.get("wave_period_estimate_steps"),
        "period_estimated_engine": drive.get("wave_period_estimate_steps"),
        "qp_star_ci95": steady.Z95 * out["qp_star_sem"],
        "shear_s": info["timings"].get("shear_s"),
        "compaction_steps": info["preparation"].get("compaction_steps"),  # the packing's, made here or reused
        # The packing's series is the run's from its start (made here or reused): the compaction's rows are in it.
        "compaction_overshoot": reduce.compaction_overshoot(dense, pressure)["compaction_overshoot"],
        **reduce.shear_start(dense, params["loading"]["steady_state_start"], pressure),
    }


#: What makes a run a run of its own: its size, its setting and its seed.
RUN_KEYS = [c for c in COLUMNS[: COLUMNS.index("compaction") + 1] if c != "seed"] + ["seed"]
#: The keys of ``RUN_KEYS`` a table lists from the largest down (walls before the cell, I = 1e-3 before 5e-4).
DESCENDING = {"boundary", "inertial_number"}


def completed(run_dir: Path) -> bool:
    """Whether the run completed (an unstable one keeps a diagnostic result.h5, not a steady state)."""
    return state.read_status(run_dir).get("status") == state.RunState.COMPLETED


def not_completed(*sources: Path) -> pd.DataFrame:
    """The runs of the campaign folders in ``sources`` that did not complete: seed, setting, status, reason."""
    rows = []
    for source in map(Path, sources):
        for path in [] if source.is_file() else sorted(source.glob("*/params.json")):
            status = state.read_status(path.parent)
            if status.get("status") == state.RunState.COMPLETED:
                continue
            params = json.loads(path.read_text())
            rows.append(
                {
                    "run": path.parent.name,
                    "n": len(params["diameters"]),
                    "seed": params["sample"]["seed"],
                    "status": status.get("status"),
                    "reason": status.get("reason", ""),
                }
            )
    return pd.DataFrame(rows, columns=["run", "n", "seed", "status", "reason"])


def table(*sources: Path) -> pd.DataFrame:
    """Every completed run of the campaign folders, or rows of a table this module wrote (``--csv``: a measurement
    kept where its run folders are not, e.g. under docs/measurements), in ``sources``; by size, boundary, start and
    absorber.  A run found twice keeps the row of the source given last."""
    frames = []
    for source in map(Path, sources):
        if source.is_file():
            frames.append(pd.read_csv(source).reindex(columns=COLUMNS))
        else:
            rows = [run_row(p.parent) for p in sorted(source.glob("*/result.h5")) if completed(p.parent)]
            frames.append(pd.DataFrame(rows, columns=COLUMNS))
    frame = pd.concat(frames, ignore_index=True) if frames else pd.DataFrame(columns=COLUMNS)
    frame["rest"] = frame["rest"].fillna(NUMERICS["rest"])  # tables written before the column: the default rest
    frame["ramp_periods"] = frame["ramp_periods"].fillna(RAMP_PERIODS)  # ... and the default ramp
    frame["ramp_inertial_stress"] = pd.to_numeric(frame["ramp_inertial_stress"])  # null (None, NaN): no floor
    # ... and the servo, the only method then.
    frame["compaction"] = frame["compaction"].astype(object).where(frame["compaction"].notna(), "servo")
    frame = frame.drop_duplicates(RUN_KEYS, keep="last")
    ascending = [key not in DESCENDING for key in RUN_KEYS]
    return frame.sort_values(RUN_KEYS, ascending=ascending, na_position="first").reset_index(drop=True)


#: The quantities whose seed-by-seed differences ``main`` prints (the README's bias tables).
DIFFERENCES = (
    "compaction_overshoot",
    "qp_star",
    "qp_peak",
    "solid_fraction",
    "z",
    "a_c",
    "a_ln",
    "wave_band_amplitude",
    "stress_gap_rms",
    "start_gap_rms",
    "start_sxx_max",
    "start_sxx_min",
    "compaction_steps",
)


#: The demo's numerical settings (``material.stiffness_level``, ``loading.inertial_number``,
#: ``compaction.unbalanced_force``): a run at others says so in its setting's name.
NUMERICS = {
    "kappa": config.Material().stiffness_level,
    "inertial_number": config.Loading().inertial_number,
    "rest": config.Compaction().unbalanced_force,
}


#: The default ramp's length (``loading.ramp_periods``): a ramped run at another says so in its setting's name.
RAMP_PERIODS = config.Loading().ramp_periods


def setting(frame: pd.DataFrame) -> pd.Series:
    """Each run's setting, named as in the README's tables: ``start/absorber`` for walls (``impulsive/none`` the
    paper's; ``/memory m`` where the absorber's memory is not 2; ``/ramp r`` where a ramp is not
    ``RAMP_PERIODS`` long; ``/floor f`` where ``loading.ramp_inertial_stress`` floors it), ``periodic`` for the
    cell, then ``kappa k``,
    ``I i``, ``rest r`` (the compaction's unbalanced force) and ``growth`` (``compaction.method``) where they are not
    the demo's."""
    key = frame["start"] + "/" + frame["absorber"].map(lambda a: "none" if pd.isna(a) else f"{a:g}")
    key = key + frame["memory"].map(lambda m: "" if m == 2.0 else f"/memory {m:g}")
    ramped = (frame["start"] == "ramp") & (frame["ramp_periods"] != RAMP_PERIODS)
    key = key + frame["ramp_periods"].map(lambda r: f"/ramp {r:g}").where(ramped, "")
    floored = (frame["start"] == "ramp") & frame["ramp_inertial_stress"].notna()
    key = key + frame["ramp_inertial_stress"].map(lambda f: f"/floor {f:g}").where(floored, "")
    key = key.where(frame["boundary"] == "walls", frame["boundary"])
    key = key + frame["kappa"].map(lambda k: "" if k == NUMERICS["kappa"] else f"/kappa {k:g}")
    key = key + frame["inertial_number"].map(lambda i: "" if i == NUMERICS["inertial_number"] else f"/I {i:g}")
    key = key + frame["rest"].map(lambda r: "" if r == NUMERICS["rest"] else f"/rest {r:g}")
    return key + frame["compaction"].map(lambda m: "" if m == "servo" else f"/{m}")


def differences(frame: pd.DataFrame, column: str = "qp_star", reference: str = "impulsive/none") -> pd.DataFrame:
    """Each setting's ``column`` against the ``reference`` setting (:func:`setting`; by default the paper's walls,
    impulsive start, no absorber), seed by seed: per size and setting, the mean difference, its seed-to-seed sd and
    the 95 % interval t_{0.975, n-1} sd / sqrt(n) (``points.t95``).  Walls of a seed share its packing (the start,
    the absorber and I are shear-only); a periodic cell's seed, or one at another kappa, has the same disks,
    compacted anew; one at another rest is the same compaction stopped at another unbalanced force."""
    rows = []
    frame = frame.assign(boundary=setting(frame))
    for n, group in frame.groupby("n"):
        base = group[group["boundary"] == reference].set_index("seed")[column]
        for boundary, other in group.groupby("boundary"):
            if boundary == reference:
                continue
            diff = (other.set_index("seed")[column] - base).dropna()
            k = len(diff)
            half = points.t95(k - 1) * diff.std(ddof=1) / np.sqrt(k) if k > 1 else float("nan")
            rows.append(
                {
                    "n": n,
                    "boundary": boundary,
                    "seeds": k,
                    f"d_{column}": diff.mean(),
                    "sd": diff.std(ddof=1),
                    "ci95": half,
                }
            )
    return pd.DataFrame(rows)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "folders", type=Path, nargs="+", help="campaign folders or --csv tables (runs paired by size and seed)"
    )
    parser.add_argument("--csv", type=Path, default=None)
    parser.add_argument(
        "--reference",
        default="impulsive/none",
        help="the setting the others are compared with (default: the paper's walls)",
    )
    args = parser.parse_args(argv)
    frame = table(*args.folders)
    if args.csv:
        frame.to_csv(args.csv, index=False)
    with pd.option_context("display.width", 250, "display.max_columns", None):
        print(frame.to_string(index=False, float_format=lambda v: f"{v:.4g}"))
        print()
        for column in DIFFERENCES:
            print()
            print(differences(frame, column, args.reference).to_string(index=False, float_format=lambda v: f"{v:.4g}"))
        missing = not_completed(*args.folders)
        if len(missing):
            print(f"\n{len(missing)} run(s) did not complete:")
            print(missing.to_string(index=False))
    return 0


if __name__ == "__main__":
    sys.exit(main())
