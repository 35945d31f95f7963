"""Replicates planned per point by ``sweep.target_ci``: add seeds until a point's interval is small enough.

A point (one setting of every non-seed parameter) starts with ``sweep.replicates`` seeds.  Once every run
planned for it has finished, its 95 % interval of the mean (q/p)* is t_{0.975, n-1} sd / sqrt(n) over its
n completed seeds (``points``).  If that half-width exceeds ``sweep.target_ci``, the point gets more seeds:

* fewer than 2 completed seeds: 2 (no interval holds the seed scatter before that);
* else the smallest n' with t_{0.975, n'-1} sd / sqrt(n') <= target, with the scatter sd measured so far,
  at least one more seed and at most twice as many as planned (an sd from few seeds is itself uncertain:
  growing by at most x2 per round re-measures it before a large commitment);

never more than ``sweep.max_replicates``.  Counts never decrease, so a resumed campaign keeps every seed
it planned.  Planning only reads finished runs: a point with runs still to run is left as it is.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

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
    mean = sum(values) / n
    sd = math.sqrt(sum((v - mean) ** 2 for v in values) / (n - 1))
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
