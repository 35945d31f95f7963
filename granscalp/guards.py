"""Refusals: runs that must not start, each with the reason a researcher can act on.

The guards that watch a running engine live in ``yade_scripts/guards.py`` (run periodically and at
every stage's end by ``yade_scripts/controller.py``); their thresholds come from the ``guards`` config section.
"""

from __future__ import annotations

from . import engine, grading
from .errors import EngineError
from .yade_scripts.kinematics import drive_stress_per_call

#: The largest ``kinematics.drive_stress_per_call`` a periodic cell's servo is run at: measured at 150-300 disks,
#: I = 1e-3, control every 10 steps, its bound 0.22 (kappa = 1e4) and 0.70 (1e5) held p (time-averaged within 0.1 %),
#: 2.2 (1e6) did not (the lateral stress fell to 0.07 p within the shear's first 1,000 steps).
PERIODIC_DRIVE_LIMIT = 1.0

#: The size from which the paper's walls (impulsive start, no absorber) are advised against: at 4,000 disks their
#: standing wave swung the driven walls' stress by 0.66 of its mean and lowered (q/p)* by 0.008 +- 0.008 against the
#: absorbing walls, seed by seed over 10 seeds (README, "The standing wave"); at 1,000 disks 0.17 and +0.005 +- 0.008;
#: at 10,000 disks 0.80, and (q/p)* walls minus absorbing +0.0004 +- 0.0095 over 5 seeds, z -0.16.
WAVE_ADVICE_DISKS = 4000


#: The stiffness level from which a ramp shorter than ``RAMP_ADVICE_PERIODS`` estimated (affine) periods is advised
#: against: at kappa = 1e5 the default ramp of 3 started the shear violently (4,000 disks, seeds 1-2: the contacts'
#: sxx rose to 2.27 p, then fell to 0.03 p, and (q/p)* came out ~0.01 lower than after a ramp of 60); 60 took sxx
#: to 1.18 p and no lower than 0.91 p; at 1,000 disks ramps of 3, 10, 30, 60 took it to 1.55, 1.54, 1.23, 1.12 p
#: (README, "The boundary for the paper's sizes").  At kappa = 1e4 the default ramp peaks at 1.29-1.30 p.
RAMP_ADVICE_STIFFNESS = 1.0e5
RAMP_ADVICE_PERIODS = 30.0
#: The ``loading.ramp_inertial_stress`` (over p) the note asks for beside a long ramp: at 1,000 disks, kappa = 1e5,
#: every start of at least 28.7 periods and at most 0.03 p of inertial stress was gentle (the contacts' sxx within
#: 1.08-1.23 p, above 0.81 p; at 4,000 disks 1.18 p, above 0.91 p), while 30 periods at 0.057 p (I = 2e-3) took sxx
#: to 1.38 p, and the floor alone at I = 5e-4 (a ramp of 14 periods) left 1.22 p and 0.76 p (README).  A ramp's
#: inertial stress grows with the sample's height at fixed periods, so the floor matters from 10,000 disks on.
RAMP_ADVICE_STRESS = 0.03


def advice(params: dict) -> str | None:
    """What a run that may start should know, or None: the paper's walls at a size where their wave is not
    quasi-static, or a ramp too short for a stiff sample."""
    loading = params["loading"]
    level = params["material"]["stiffness_level"]
    if loading["start"] == "ramp" and level >= RAMP_ADVICE_STIFFNESS and loading["ramp_periods"] < RAMP_ADVICE_PERIODS:
        return (
            f"loading.ramp_periods: {loading['ramp_periods']:g} at material.stiffness_level {level:g}: at 1e5 a "
            "ramp of 3 started the shear violently (4,000 disks: the lateral contact stress up to 2.3 p, then down "
            "to 0.03 p, and (q/p)* ~0.01 lower than after a ramp of 60; README); for a quasi-static start set "
            f"loading.ramp_periods: 60 (at least {RAMP_ADVICE_PERIODS:g}) and loading.ramp_inertial_stress: "
            f"{RAMP_ADVICE_STRESS:g}"
        )
    if loading["boundary"] != "walls" or loading["start"] != "impulsive" or loading["absorber"] is not None:
        return None
    if params["effects"]["gravity"]:
        return None  # no absorber under gravity (config refuses it)
    sample = params["sample"]
    count = grading.disk_count(sample, grading.curve_for(sample))
    if count < WAVE_ADVICE_DISKS:
        return None
    return (
        f"loading.start: impulsive with loading.absorber: null (the paper's walls) at {WAVE_ADVICE_DISKS} disks or "
        "more: their standing wave is not quasi-static (against absorbing walls it lowered (q/p)* by 0.008 +- 0.008 "
        "at 4,000 disks, not detectably at 10,000 (walls minus absorbing +0.000 +- 0.010), and took 0.16 contacts "
        "a disk from the network there; README); for a quasi-static test set loading.start: ramp and "
        "loading.absorber: 0.4"
    )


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
    if params["loading"]["boundary"] == "periodic":
        eng = params["engine"]
        factor = eng["fixed_timestep"] or eng["timestep_cap"]
        load = drive_stress_per_call(level, inertial, eng["control_period"], factor)
        if load > PERIODIC_DRIVE_LIMIT:
            return (
                f"loading.boundary: periodic at stiffness_level {level:g}, inertial_number {inertial:g} and "
                f"control_period {eng['control_period']}: the axial drive moves the cell's stress by up to "
                f"{load:.2g} p between two calls of its servo, which cannot then hold p (at most "
                f"{PERIODIC_DRIVE_LIMIT:g}); lower one of them, or use walls"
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
