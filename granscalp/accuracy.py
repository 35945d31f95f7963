"""The accuracy-cost study: what each numerical knob buys in (q/p)* and what it costs in CPU time.

Around a reference setting (the base config), ``accuracy.knobs`` varies one knob at a time; the runs are an
ordinary campaign (``sweep``), their rows made here (:func:`expand_knobs`, called by ``config``).  This
module reduces the finished campaign:

* per setting (grid point x knob x value): CPU seconds per run (shear stage, and total with the compaction
  of the packing it used, shared or not), the point's (q/p)* with its 95 % interval over seeds (``points``),
  peak, solid fraction, z and anisotropies;
* the deviation of (q/p)* from the same knob's most accurate value (last in its list) at the same grid
  point, with the 95 % interval of that difference (the two half-widths in quadrature); ``bias_resolved``
  when the deviation exceeds its interval;
* ``error95 = |deviation| + half-width``: a bound on the distance of the setting's mean from the most
  accurate value's, at 95 % for the noise;
* a cost model, least squares on log CPU seconds of the shear stage per run:
  ``log t = c + a_N log N + a_I log I_mean + a_k log kappa + a_s log(d_mean / d_min) + a_c log c_dt
  + (one factor per precision build)``, where ``I_mean`` is I referred to the number-mean diameter (so a
  run whose I is defined on another diameter is priced by its actual strain rate) and ``d_mean / d_min``
  is how s enters (the time step follows the smallest disk, the strain rate the mean one).  Expected from
  the integration: a_N = 1, a_I = -1, a_k = 1/2, a_s = 1, a_c = -1 (runs stopped by ``loading.target_ci``
  are left out: their strain differs);
* the price of a tolerance: for every setting whose resolved bias is below it, the seeds that bring
  bias + t_{0.975, n-1} sd / sqrt(n) within it (``replicates.seeds_needed``, with the seed scatter sd
  measured at that setting) times its CPU seconds per run; the cheapest setting per tolerance and grid point.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pandas as pd

from . import campaign, points, replicates, state, store
from .config import Accuracy, Config, Sweep, check_sweep
from .errors import ConfigError
from .sweep import point_key
from .yade_scripts import kinematics

#: Columns pooled per setting from the point table (means over seeds; ``_ci95`` beside (q/p)*).
POOLED = ("qp_star", "qp_star_ci95", "qp_star_sd_seeds", "qp_peak", *points.STATE_QUANTITIES)
#: Columns the command line shows of the accuracy table (after the grid point's).
SHOWN = (
    "knob",
    "value",
    "reference",
    "n_replicates",
    "cpu_total_s",
    "qp_star",
    "qp_star_ci95",
    "deviation",
    "deviation_ci95",
    "error95",
)
#: Seeds at most in a priced setting (beyond it a setting is called out of reach).
MAX_PRICED_SEEDS = 1000


def expand_knobs(sections: dict, sweep: Sweep) -> tuple[Accuracy, Sweep]:
    """The study's runs: ``accuracy.knobs`` checked, and the ``sweep.zip`` they make (``config.from_dict``).

    Parameters
    ----------
    sections
        The config's validated sections by name (``accuracy`` and the run sections: the base values).
    sweep
        ``sweep`` as read (no zip of its own).

    Returns
    -------
    accuracy, sweep
        The section with its knobs keyed by dotted path, and the sweep with the zip of the knobs' rows.
    """
    knobs = knob_rows(sections["accuracy"], sections)
    accuracy = dataclasses.replace(sections["accuracy"], knobs=knobs)
    return accuracy, dataclasses.replace(sweep, zip=zip_of(knobs, sections))


def knob_rows(accuracy: Accuracy, sections: dict) -> dict[str, list]:
    """``accuracy.knobs`` checked: dotted key -> values, each holding the base value (the reference)."""
    knobs = accuracy.knobs
    if not isinstance(knobs, dict) or not knobs:
        raise ConfigError(f"accuracy.knobs: expected a mapping of parameter -> list of values, got {knobs!r}")
    for key, values in knobs.items():
        if not isinstance(values, list) or len(values) < 2:
            raise ConfigError(f"accuracy.knobs.{key}: expected a list of at least 2 values, got {values!r}")
    try:
        checked = check_sweep(knobs, "knobs")
    except ConfigError as exc:
        raise ConfigError(str(exc).replace("sweep.knobs", "accuracy.knobs")) from None
    for (key, values), dotted in zip(knobs.items(), checked):
        section, name = dotted.split(".")
        base = getattr(sections[section], name)
        if base not in checked[dotted]:
            raise ConfigError(
                f"accuracy.knobs.{key}: expected the base value {base!r} ({dotted}) among the values "
                f"(the reference setting), got {values!r}"
            )
    return checked


def zip_of(knobs: dict[str, list], sections: dict) -> dict[str, list]:
    """``sweep.zip`` of the accuracy study: the reference row, then one row per other value of each knob."""
    base = {dotted: getattr(sections[dotted.split(".")[0]], dotted.split(".")[1]) for dotted in knobs}
    rows = [dict(base)] + [{**base, key: v} for key, values in knobs.items() for v in values if v != base[key]]
    return {key: [row[key] for row in rows] for key in knobs}


def setting_of(params: dict, knobs: dict[str, list], base: dict[str, object]) -> tuple[str, object]:
    """(knob, value) of a run: the one knob whose value differs from the base, or ('reference', None)."""
    for dotted in knobs:
        section, name = dotted.split(".")
        if params[section][name] != base[dotted]:
            return dotted, params[section][name]
    return "reference", None


def run_costs(out: Path, doc: dict) -> pd.DataFrame:
    """Per completed run: CPU seconds (shear, compaction of its packing, total), steps and cost regressors."""
    rows, compaction_of = [], {}
    for run in doc["runs"]:
        run_dir = Path(out) / run["run_id"]
        if not state.product_ok(run_dir):
            continue
        info = store.read_attrs(run_dir / state.RESULT_FILE)["engine"]
        if info["packing"] == "made":
            compaction_of[info["packing_key"]] = info["timings"]["compaction_s"] + info["timings"]["placement_s"]
        params = run["params"]
        d = campaign.diameters_for(params)
        rho, p = params["sample"]["density"], params["loading"]["confining_pressure"]
        rows.append(
            {
                "run_id": run["run_id"],
                "point": point_key(params),
                "packing_key": info["packing_key"],
                "cpu_shear_s": info["timings"]["shear_s"],
                "shear_steps": info["shear_steps"],
                "n_particles": len(d),
                "inertial_mean": kinematics.inertial_number(info["strain_rate"], d.mean(), rho, p),
                "stiffness_level": params["material"]["stiffness_level"],
                "size_span": params["sample"]["size_span"],
                "d_mean_over_d_min": d.mean() / d.min(),
                "timestep_cap": params["engine"]["timestep_cap"],
                "build": params["engine"]["build"],
                "stopped_by_target": params["loading"]["target_ci"] is not None,
            }
        )
    frame = pd.DataFrame(rows)
    if len(frame):
        frame["cpu_compaction_s"] = frame["packing_key"].map(compaction_of).astype(float)
        frame["cpu_total_s"] = frame["cpu_shear_s"] + frame["cpu_compaction_s"]
        frame["particle_steps_per_s"] = frame["n_particles"] * frame["shear_steps"] / frame["cpu_shear_s"]
    return frame


def study(out: Path, cfg: Config, doc: dict, run_table: pd.DataFrame) -> pd.DataFrame:
    """The accuracy table (one row per grid point x setting) of the finished study in ``out``.

    ``doc`` is its resolved campaign, ``run_table`` its :func:`run_costs`.
    """
    knobs = cfg.accuracy.knobs
    base = {k: getattr(getattr(cfg, k.split(".")[0]), k.split(".")[1]) for k in knobs}
    table = points.build(out)
    costs = run_table.groupby("point")[["cpu_shear_s", "cpu_total_s"]].mean()
    setting = {point_key(r["params"]): setting_of(r["params"], knobs, base) for r in doc["runs"]}
    table["knob"] = table["point"].map(lambda k: setting[k][0])
    table["value"] = table["point"].map(lambda k: setting[k][1])
    table = table.join(costs, on="point")
    table["cpu_point_s"] = table["cpu_time_s"]
    grid = grid_columns(cfg)
    rows = []
    for _, group in table.groupby(grid, sort=False):
        reference = group[group["knob"] == "reference"]
        for knob, values in knobs.items():
            best = _row_with(group, reference, base, values[-1], knob)
            for value in values:
                row = _row_with(group, reference, base, value, knob)
                if row is None:
                    continue
                same = best is None or best["point"] == row["point"]
                dev = 0.0 if same else row["qp_star"] - best["qp_star"]
                dev_ci = row["qp_star_ci95"] if same else math.hypot(row["qp_star_ci95"], best["qp_star_ci95"])
                rows.append(
                    {
                        **{g: row[g] for g in grid},
                        "knob": knob,
                        "value": value,
                        "reference": value == base[knob],
                        "point": row["point"],
                        "n_particles": row.get("sample.n_particles", cfg.sample.n_particles),
                        "n_replicates": row["n_replicates"],
                        "cpu_shear_s": row["cpu_shear_s"],
                        "cpu_total_s": row["cpu_total_s"],
                        "cpu_point_s": row["cpu_point_s"],
                        **{c: row.get(c, np.nan) for c in POOLED},
                        "most_accurate": values[-1],
                        "deviation": dev,
                        "deviation_ci95": dev_ci,
                        "bias_resolved": bool(abs(dev) > dev_ci),
                        "error95": abs(dev) + row["qp_star_ci95"],
                    }
                )
    return pd.DataFrame(rows)


def grid_columns(cfg: Config) -> list[str]:
    """The columns naming a grid point of the study (its PSD, and any other swept key)."""
    return ["s", "a", "b"] + [
        k for k in cfg.sweep.grid if k not in ("sample.size_span", "sample.shape_a", "sample.shape_b")
    ]


def _row_with(group, reference, base, value, knob):
    """The row of ``group`` where ``knob`` takes ``value`` (the reference row when that is the base value)."""
    if value == base[knob]:
        return reference.iloc[0] if len(reference) else None
    match = group[(group["knob"] == knob) & (group["value"].map(lambda v: v == value))]
    return match.iloc[0] if len(match) else None


def cost_model(costs: pd.DataFrame) -> pd.DataFrame:
    """Fitted exponents of the shear stage's CPU time per run, with standard errors and the expected values."""
    data = costs[~costs["stopped_by_target"]]
    columns = {
        "n_particles": ("N", 1.0),
        "inertial_mean": ("I (on the mean diameter)", -1.0),
        "stiffness_level": ("kappa", 0.5),
        "d_mean_over_d_min": ("s, through d_mean / d_min", 1.0),
        "timestep_cap": ("time-step factor c", -1.0),
    }
    names, design = ["constant"], [np.ones(len(data))]
    varied = {c: len(np.unique(data[c].to_numpy())) > 1 for c in columns}
    # d_mean / d_min differs a little between samples of one PSD: it is a term only when s is varied.
    varied["d_mean_over_d_min"] = len(np.unique(data["size_span"].to_numpy())) > 1
    for column in columns:
        if varied[column]:
            names.append(column)
            design.append(np.log(data[column].to_numpy(dtype=float)))
    for build in sorted(set(data["build"]) - {"double"}):
        names.append(f"build={build}")
        design.append((data["build"] == build).to_numpy(dtype=float))
    x = np.column_stack(design)
    y = np.log(data["cpu_shear_s"].to_numpy(dtype=float))
    coef, *_ = np.linalg.lstsq(x, y, rcond=None)
    dof = max(len(y) - x.shape[1], 1)
    sigma2 = float(((y - x @ coef) ** 2).sum() / dof)
    cov = sigma2 * np.linalg.pinv(x.T @ x)
    rows = []
    for i, name in enumerate(names):
        label, expected = columns.get(name, (name, np.nan))
        if name.startswith("build="):
            label, expected = f"precision {name[6:]} (factor, log)", np.nan
        rows.append(
            {
                "term": label,
                "exponent": coef[i],
                "stderr": math.sqrt(cov[i, i]),
                "expected": expected,
                "factor": math.exp(coef[i]) if name.startswith("build=") else np.nan,
            }
        )
    model = pd.DataFrame(rows)
    model.attrs["residual_rms_log"] = math.sqrt(sigma2)
    model.attrs["runs"] = len(y)
    return model


def predicted_costs(costs: pd.DataFrame, model: pd.DataFrame) -> np.ndarray:
    """The cost model's CPU seconds of the shear stage for each run of ``costs`` (NaN where a term is absent)."""
    log_t = np.full(len(costs), model.loc[model["term"] == "constant", "exponent"].iloc[0])
    labels = {
        "N": "n_particles",
        "I (on the mean diameter)": "inertial_mean",
        "kappa": "stiffness_level",
        "s, through d_mean / d_min": "d_mean_over_d_min",
        "time-step factor c": "timestep_cap",
    }
    for _, term in model.iterrows():
        if term["term"] in labels:
            log_t += term["exponent"] * np.log(costs[labels[term["term"]]].to_numpy(dtype=float))
        elif term["term"].startswith("precision "):
            build = term["term"].split()[1]
            log_t += term["exponent"] * (costs["build"] == build).to_numpy(dtype=float)
    return np.exp(log_t)


def pooled_sd(group: pd.DataFrame) -> pd.Series:
    """Seed scatter of (q/p)* per row, pooled over the rows of equal N that ran the full strain.

    Three seeds give an sd uncertain by ~50 %; choosing the cheapest setting on its own sd would favour
    the luckiest.  Settings of one grid point and one N differ in knobs whose effect on the scatter the
    study does not resolve, so their variances are pooled (their mean); target-stopped rows (shorter
    windows) and rows of another N keep their own.
    """
    full = group[group["knob"] != "loading.target_ci"].drop_duplicates("point")
    pooled = full.groupby("n_particles")["qp_star_sd_seeds"].apply(lambda sd: math.sqrt(float((sd**2).mean())))
    sd = group["n_particles"].map(pooled)
    own = group["knob"] == "loading.target_ci"
    return sd.where(~own, group["qp_star_sd_seeds"])


def price(table: pd.DataFrame, tolerances, grid: list[str]) -> pd.DataFrame:
    """For each grid point and tolerance: the reference's price, the cheapest priced and the measured setting.

    A setting's bias is the largest single-knob deviation known for it: its own from its knob's most
    accurate value, and the reference's along every other knob (whose values it shares); point estimates,
    resolved or not (an unresolved bias is not shown to be absent).  A setting whose bias is below the
    tolerance is priced: the seeds n that bring bias + t_{0.975, n-1} sd / sqrt(n) within it, with the
    pooled seed scatter sd, times its CPU seconds per run (compaction included).
    """
    rows = []
    for keys, group in table.groupby(grid, sort=False):
        keys = keys if isinstance(keys, tuple) else (keys,)
        group = group.assign(sd_priced=pooled_sd(group))
        ref_dev = {r["knob"]: abs(r["deviation"]) for _, r in group[group["reference"]].iterrows()}
        group = group.assign(
            bias=[
                max([abs(r["deviation"])] + [d for k, d in ref_dev.items() if k != r["knob"] or r["reference"]])
                for _, r in group.iterrows()
            ]
        )
        # The reference once (its rows in every knob's list are one setting).
        group = group[~group["reference"] | ~group.duplicated("reference")]
        for tol in tolerances:
            measured = group[group["error95"] <= tol].sort_values("cpu_point_s")
            best = reference = None
            for _, row in group.iterrows():
                bias, sd = row["bias"], row["sd_priced"]
                if not (bias < tol and np.isfinite(sd)):
                    continue
                seeds = replicates.seeds_needed(sd, tol - bias, MAX_PRICED_SEEDS)
                if points.half_width(sd, seeds) > tol - bias:
                    continue
                offer = {**row.to_dict(), "seeds": seeds, "cpu_s": seeds * row["cpu_total_s"]}
                if row["reference"] and reference is None:
                    reference = offer
                if best is None or offer["cpu_s"] < best["cpu_s"]:
                    best = offer
            first = measured.iloc[0] if len(measured) else None
            rows.append(
                {
                    **dict(zip(grid, keys)),
                    "tolerance": tol,
                    "reference_seeds": reference["seeds"] if reference else np.nan,
                    "reference_cpu_s": reference["cpu_s"] if reference else np.nan,
                    "priced_setting": f"{_name(best)}, {best['seeds']} seeds" if best else "none within reach",
                    "priced_cpu_s": best["cpu_s"] if best else np.nan,
                    "priced_knob": best["knob"] if best else "",
                    "measured_setting": _name(first) if first is not None else "none",
                    "measured_cpu_s": first["cpu_point_s"] if first is not None else np.nan,
                    "measured_error95": first["error95"] if first is not None else np.nan,
                }
            )
    return pd.DataFrame(rows)


def _name(row) -> str:
    return "reference" if row["reference"] else f"{row['knob']} = {row['value']}"


def write(out: Path, cfg: Config) -> dict[str, Path]:
    """Reduce the study in ``out``; write ``accuracy/{accuracy,costs,cost_model,price}.csv`` and the figure."""
    folder = Path(out) / "accuracy"
    folder.mkdir(parents=True, exist_ok=True)
    doc = campaign.read_resolved(out)
    costs = run_costs(out, doc)  # every run's result.h5 and diameters, read once
    table = study(out, cfg, doc, costs)
    model = cost_model(costs)
    costs["cpu_shear_model_s"] = predicted_costs(costs, model)
    priced = price(table, cfg.accuracy.tolerances, grid_columns(cfg))
    paths = {}
    for name, frame in (("accuracy", table), ("costs", costs), ("cost_model", model), ("price", priced)):
        paths[name] = folder / f"{name}.csv"
        state.write_atomic(paths[name], frame.to_csv(index=False))
    from . import plots

    paths["figure"] = plots.pareto(folder, table, cfg.accuracy.tolerances, grid_columns(cfg))[0]
    return paths
