"""Replicates planned per point by ``sweep.target_ci`` (add seeds until a point's interval is small enough) and by
``sweep.target_difference_ci`` (add seeds to a prototype and its variants until every difference is known well
enough).

A point (one setting of every non-seed parameter) starts with ``sweep.replicates`` seeds.  Once every run
planned for it has finished, its 95 % interval of the mean (q/p)* is t_{0.975, n-1} sd / sqrt(n) over its
n completed seeds (``points``).  If that half-width exceeds ``sweep.target_ci``, the point gets more seeds:

* fewer than 2 completed seeds: 2 (no interval holds the seed scatter before that);
* else the smallest n' with t_{0.975, n'-1} sd / sqrt(n') <= target, with the scatter sd measured so far,
  at least one more seed and at most twice as many as planned (an sd from few seeds is itself uncertain:
  growing by at most x2 per round re-measures it before a large commitment);

never more than ``sweep.max_replicates``.  Counts never decrease, so a resumed campaign keeps every seed
it planned.  Planning only reads finished runs: a point with runs still to run is left as it is.

``sweep.target_difference_ci`` asks the same of each variant's (q/p)* difference from its prototype (a grading
campaign, ``compare``): its Welch 95 % half-width t sqrt(sd_p^2 / n_p + sd_v^2 / n_v).  A pair above it, both
points finished, gets the same number of added seeds on each side, the smallest that would fit with the scatter
measured so far, at least one and at most doubling a count, under the cap; a prototype shared by several variants
takes the most any of them asks.  With fewer than 2 completed seeds a point gets 2.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping

from .points import half_width
from .state import RunState

#: States after which a run adds nothing more to its point.
FINISHED = (RunState.COMPLETED, RunState.FAILED, RunState.UNSTABLE, RunState.REFUSED)


def seeds_needed(sd: float, target: float, cap: int) -> int:
    """Smallest n in [2, cap] with t_{0.975, n-1} sd / sqrt(n) <= target (``cap`` when none is).

    Parameters
    ----------
    sd
        Between-seed standard deviation of (q/p)* (dimensionless).
    target
        95 % half-width asked for (dimensionless).
    cap
        Most seeds allowed.
    """
    for n in range(2, cap + 1):
        if half_width(sd, n) <= target:
            return n
    return cap


def next_count(planned: int, finished: int, values: list[float], target: float, cap: int) -> int:
    """Seeds a point should have after its ``finished`` runs (of ``planned``) gave ``values`` of (q/p)*.

    Parameters
    ----------
    planned
        Seeds planned so far.
    finished
        How many of them have finished (completed or not).
    values
        (q/p)* of the completed ones.
    target
        ``sweep.target_ci``.
    cap
        ``sweep.max_replicates``.
    """
    if finished < planned or planned >= cap:
        return planned
    n = len(values)
    if n < 2:
        return min(cap, max(planned + 1, planned + 2 - n))
    sd = _sd(values)
    if half_width(sd, n) <= target:
        return planned
    return min(cap, 2 * planned, max(planned + 1, planned - n + seeds_needed(sd, target, cap)))


def plan(points: Mapping[str, dict], target: float, cap: int) -> dict[str, int]:
    """New seed counts for every point: ``points`` maps point id -> {planned, finished, values}."""
    return {key: next_count(p["planned"], p["finished"], p["values"], target, cap) for key, p in points.items()}


def survey(out) -> dict[str, dict]:
    """Per point of the campaign in ``out``: seeds planned, finished, and the completed runs' (q/p)*."""
    from . import campaign, summary, sweep

    doc = campaign.read_resolved(out)
    table = summary.build(out).set_index("run_id")
    found: dict[str, dict] = {}
    for run in doc["runs"]:
        entry = found.setdefault(sweep.point_key(run["params"]), {"planned": 0, "finished": 0, "values": []})
        entry["planned"] += 1
        row = table.loc[run["run_id"]]
        entry["finished"] += row["status"] in FINISHED
        if row["status"] == RunState.COMPLETED and math.isfinite(row["qp_star"]):
            entry["values"].append(float(row["qp_star"]))
    return found


def grow(out, target: float, cap: int) -> dict[str, int]:
    """Seed counts for the campaign in ``out`` after its finished runs (``{}`` before its first sweep)."""
    from pathlib import Path

    if not (Path(out) / "campaign.yaml").is_file():
        return {}
    return plan(survey(out), target, cap)


def welch_half_width(a: list[float], b: list[float], n_a: int | None = None, n_b: int | None = None) -> float:
    """The 95 % Welch half-width of mean(b) - mean(a) (``points.welch_half_width``, the interval ``compare``
    reports), with the samples' sds and ``n_a``, ``n_b`` seeds (default: theirs)."""
    from . import points

    n_a, n_b = n_a or len(a), n_b or len(b)
    return points.welch_half_width(_sd(a) / math.sqrt(n_a), n_a, _sd(b) / math.sqrt(n_b), n_b)


def _sd(values: list[float]) -> float:
    """The between-seed standard deviation (n - 1) of ``values``."""
    mean = sum(values) / len(values)
    return math.sqrt(sum((v - mean) ** 2 for v in values) / (len(values) - 1))


def pair_counts(proto: dict, variant: dict, target: float, cap: int) -> tuple[int, int]:
    """Seeds the prototype and a variant should have (each {planned, finished, values}) for their difference's
    95 % half-width to reach ``target`` (see the module's docstring)."""
    counts = [proto["planned"], variant["planned"]]
    if any(p["finished"] < p["planned"] for p in (proto, variant)):
        return counts[0], counts[1]
    short = [len(p["values"]) < 2 for p in (proto, variant)]
    if any(short):
        return tuple(
            min(cap, max(c, c + 2 - len(p["values"]))) if s else c for c, p, s in zip(counts, (proto, variant), short)
        )
    a, b = proto["values"], variant["values"]
    if welch_half_width(a, b) <= target or min(counts) >= cap:
        return counts[0], counts[1]
    for added in range(1, cap + 1):
        n_a, n_b = (min(cap, 2 * c, c + added) for c in counts)
        done = len(a) + n_a - counts[0], len(b) + n_b - counts[1]  # the completed ones, grown as planned
        if welch_half_width(a, b, *done) <= target or (n_a, n_b) == tuple(min(cap, 2 * c) for c in counts):
            return n_a, n_b
    return tuple(min(cap, 2 * c) for c in counts)


def grow_differences(out, target: float, cap: int) -> dict[str, int]:
    """Seed counts per point for ``sweep.target_difference_ci`` in the campaign in ``out`` ({} before its first
    sweep, and for points that are no prototype or variant)."""
    from pathlib import Path

    from . import campaign

    if not (Path(out) / "campaign.yaml").is_file():
        return {}
    found = survey(out)
    counts: dict[str, int] = {}
    for proto, variant in pairs(run["params"] for run in campaign.read_resolved(out)["runs"]):
        n_p, n_v = pair_counts(found[proto], found[variant], target, cap)
        counts[proto] = max(counts.get(proto, 0), n_p)
        counts[variant] = max(counts.get(variant, 0), n_v)
    return counts


def pairs(params: Iterable[dict]) -> list[tuple[str, str]]:
    """The (prototype, variant) point ids of the runs' parameters ``params``: per material
    (``compare.material_key``), its unmodified point outside a device against each other point, as ``compare``
    pairs them; a material without a prototype gives none."""
    from . import compare, grading, sweep

    roles: dict[str, list] = {}  # material -> [prototype point or None, variant points]
    for p in params:
        key, material = sweep.point_key(p), compare.material_key(p)
        entry = roles.setdefault(material, [None, set()])
        if grading.is_prototype(p["sample"]):
            entry[0] = key
        else:
            entry[1].add(key)
    return [(proto, variant) for proto, variants in roles.values() if proto is not None for variant in sorted(variants)]
