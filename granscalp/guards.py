"""Refusals: runs that must not start, each with the reason a researcher can act on.

The guards that watch a running engine live in ``yade_scripts/guards.py`` (run periodically and at
every stage's end by ``yade_scripts/controller.py``); their thresholds come from the ``guards`` config section.
"""

from __future__ import annotations

from . import engine, grading
from .errors import EngineError


def refusal(params: dict, guards: dict) -> str | None:
    """Why this run must not start, or None."""
    level = params["material"]["stiffness_level"]
    if 1.0 / level > guards["max_mean_overlap"]:
        return (
            f"material.stiffness_level: {level:g} gives a mean overlap ~{100.0 / level:.2g} % of d; the "
            f"rigid-grain assumption needs >= {1.0 / guards['max_mean_overlap']:g} "
            f"(guards.max_mean_overlap = {guards['max_mean_overlap']:g})"
        )
    inertial = params["loading"]["inertial_number"]
    if inertial > guards["max_inertial_number"]:
        return (
            f"loading.inertial_number: {inertial:g} is outside the quasi-static regime (the paper's test); "
            f"the walls cannot hold the confining stress and the contact stress is no longer the boundary "
            f"stress; at most {guards['max_inertial_number']:g} (guards.max_inertial_number)"
        )
    sample = params["sample"]
    curve = grading.curve_for(sample)
    if reason := grading.problem(sample, curve):
        return reason
    count = grading.disk_count(sample, curve)
    if count < guards["min_particles"]:
        key = "sample.n_particles" if grading.box_width(sample, curve) is None else "sample.device_width"
        return (
            f"{key}: {count} disks are no representative volume (q/p would be one force chain); "
            f"at least {guards['min_particles']} (guards.min_particles)"
        )
    try:
        engine.find_build(params["engine"]["build"])
    except EngineError as exc:
        return str(exc)
    return None
