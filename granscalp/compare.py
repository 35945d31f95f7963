"""Does a modified grading change the strength?  Each variant of a material against its prototype.

A campaign's points (``points.build``: seeds pooled, 95 % intervals holding the seed-to-seed scatter) are
grouped by material: every parameter but the grading's modifications, the box and the disk count.  In each
group the prototype is the point with no modification and no device (``grading.is_prototype``); every other
point is a variant.  The difference of the variant's mean from the prototype's has the Welch interval

    t_{0.975, nu} sqrt(se_p^2 + se_v^2),   se = ci95 / t_{0.975, n-1}  (``steady.Z95`` for one seed),

with nu from Welch-Satterthwaite (n - 1 per point; a point of one seed counts as known: nu = inf, and the
critical value is ``steady.Z95``, the one that made its interval).
"""

from __future__ import annotations

import copy
import json
import math
from pathlib import Path

import pandas as pd

from . import campaign, grading, points
from .errors import CampaignError
from .state import write_atomic
from .sweep import params_hash, point_key
from .yade_scripts import steady

#: Keys of ``sample`` a variant may change from its prototype (the rest defines the material).
VARIANT_KEYS = (
    "scalp_above",
    "scalp_below",
    "replace_from",
    "scale_factor",
    "device_width",
    "box_width_in_dmax",
    "n_particles",
    "seed",
)
#: Quantities set side by side: strength, then the anisotropies of eqs. 4-6.
QUANTITIES = ("qp_star", "qp_peak", "a_c", "a_ln", "a_fn", "a_ft", "solid_fraction", "z")


def material_key(params: dict) -> str:
    """Hash of a run's parameters without what a variant changes: the material and its test."""
    material = copy.deepcopy(params)
    for key in VARIANT_KEYS:
        material["sample"].pop(key, None)
    return params_hash(material)[:10]


def _standard_error(ci95: float, n: int) -> float:
    return ci95 / (points.t95(n - 1) if n >= 2 else steady.Z95)


def difference(proto: pd.Series, variant: pd.Series, quantity: str) -> tuple[float, float]:
    """Variant minus prototype of ``quantity`` and its 95 % Welch half-width."""
    se_p = _standard_error(float(proto[f"{quantity}_ci95"]), int(proto["n_replicates"]))
    se_v = _standard_error(float(variant[f"{quantity}_ci95"]), int(variant["n_replicates"]))
    half = points.welch_half_width(se_p, int(proto["n_replicates"]), se_v, int(variant["n_replicates"]))
    return float(variant[quantity] - proto[quantity]), float(half)


def sentence(
    label: str, diff: float, half: float, seeds_measured: bool, tolerance: float | None = None, why: str = ""
) -> str:
    """One line a report can quote, e.g. "scalping at 50 mm changes (q/p)* by -0.004 +- 0.010 (95 %): no
    significant change"; with the campaign's ``tolerance`` (``sweep.target_difference_ci``) it says whether the
    interval met it: "...: within +-0.01, no change larger than 0.014", or that it did not, and ``why``."""
    if not math.isfinite(diff) or not math.isfinite(half):
        verdict = "not measured (a point has no finished run)"
    elif abs(diff) <= half:
        verdict = "no significant change"
        if tolerance is not None and half <= tolerance:
            verdict = f"within +-{tolerance:g}, no change larger than {abs(diff) + half:.3f}"
    else:
        verdict = f"a significant {'increase' if diff > 0 else 'decrease'}"
        if tolerance is not None and half <= tolerance:
            verdict += f", known to +-{tolerance:g}"
    if tolerance is not None and math.isfinite(half) and half > tolerance:
        verdict += f"; the tolerance +-{tolerance:g} was not met{f' ({why})' if why else ''}"
    text = f"{label} changes (q/p)* by {diff:+.3f} +- {half:.3f} (95 %): {verdict}"
    return text if seeds_measured else text + " (one seed: the interval holds no seed-to-seed scatter)"


def build(out: Path) -> tuple[pd.DataFrame, dict[str, list[tuple[str, dict]]]]:
    """The comparison of the finished campaign in ``out``: its table (one row per variant) and, for the
    figures, figure name -> (label, sample parameters) of each material's prototype and variants (named by
    the curve, with the material's key where two materials share a curve)."""
    out = Path(out)
    doc = campaign.read_resolved(out)
    tolerance = (doc.get("sweep") or {}).get("target_difference_ci")
    cap = (doc.get("sweep") or {}).get("max_replicates")
    table = points.build(out)
    samples, materials = {}, {}
    for run in doc["runs"]:
        key = point_key(run["params"])
        samples[key] = run["params"]["sample"]
        materials[key] = material_key(run["params"])
    if table.empty:
        raise CampaignError(f"compare: expected completed runs in {out}, got none")
    rows, entries = [], {}
    for material, group in table.groupby(table["point"].map(materials), sort=False):
        protos = [i for i in group.index if grading.is_prototype(samples[str(group.loc[i, "point"])])]
        if len(protos) != 1:
            raise CampaignError(
                f"compare: expected one prototype point (no scalping, replacement, scaling or device) for "
                f"material {material}, got {len(protos)} among {len(group)} completed points"
            )
        proto = group.loc[protos[0]]
        proto_sample = samples[proto["point"]]
        entries[material] = [("prototype", proto_sample)]
        for i in group.index:
            if i == protos[0]:
                continue
            variant = group.loc[i]
            sample = samples[variant["point"]]
            label = grading.variant_label(sample)
            entries[material].append((label, sample))
            row = {
                "material": material,
                "curve": proto["curve"],
                "variant": label,
                "prototype_point": proto["point"],
                "variant_point": variant["point"],
                "d_max_prototype_mm": grading.curve_for(proto_sample).d_max * 1e3,
                "d_max_variant_mm": grading.curve_for(sample).d_max * 1e3,
                "n_seeds_prototype": int(proto["n_replicates"]),
                "n_seeds_variant": int(variant["n_replicates"]),
            }
            for q in QUANTITIES:
                if q not in group:
                    continue
                row[f"{q}_prototype"] = float(proto[q])
                row[f"{q}_prototype_ci95"] = float(proto[f"{q}_ci95"])
                row[f"{q}_variant"] = float(variant[q])
                row[f"{q}_variant_ci95"] = float(variant[f"{q}_ci95"])
                row[f"{q}_difference"], row[f"{q}_difference_ci95"] = difference(proto, variant, q)
            seeds = bool(proto["seed_scatter"]) and bool(variant["seed_scatter"])
            row["significant"] = bool(abs(row["qp_star_difference"]) > row["qp_star_difference_ci95"])
            counts = (row["n_seeds_prototype"], row["n_seeds_variant"])
            why = f"{counts[0]} and {counts[1]} seeds" + (
                f", the cap sweep.max_replicates = {cap}" if cap is not None and max(counts) >= cap else ""
            )
            row["tolerance"] = tolerance
            row["tolerance_met"] = None if tolerance is None else bool(row["qp_star_difference_ci95"] <= tolerance)
            row["sentence"] = sentence(
                label, row["qp_star_difference"], row["qp_star_difference_ci95"], seeds, tolerance, why
            )
            rows.append(row)
    if not rows:
        raise CampaignError(
            f"compare: expected completed variants (scalped, replaced, scaled or in a device) beside a prototype "
            f"in {out}, got {len(table)} points and no variant"
        )
    compared = {material: group for material, group in entries.items() if len(group) > 1}
    names = [grading.curve_name(group[0][1]) for group in compared.values()]
    gradings = {
        (name if names.count(name) == 1 else f"{name}_{material}"): group
        for name, (material, group) in zip(names, compared.items())
    }
    return pd.DataFrame(rows), gradings


def write(out: Path, table: pd.DataFrame) -> list[Path]:
    """``compare/compare.csv`` and ``compare/compare.json`` (records), written atomically."""
    folder = Path(out) / "compare"
    folder.mkdir(parents=True, exist_ok=True)
    csv_path, json_path = folder / "compare.csv", folder / "compare.json"
    write_atomic(csv_path, table.to_csv(index=False))
    records = json.loads(table.to_json(orient="records"))
    write_atomic(json_path, json.dumps(records, indent=1) + "\n")
    return [csv_path, json_path]
