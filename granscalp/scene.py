"""Scenes assembled from declared effects, and the key of a run's preparation.

:func:`assemble` turns a run's parameters into a scene description, plain
data that the engine (``yade_scripts/assembly.py``) instantiates class by class (from an
allow-list): the materials, the interaction functors and the engines that the
declared effects need, and none for the effects absent.

========================  ====================================================
effect (``effects.*``)    what it adds
========================  ====================================================
(always)                  ForceResetter, InsertionSortCollider, InteractionLoop,
                          GlobalStiffnessTimeStepper, 4 ForceEngine (walls),
                          NewtonIntegrator
contact_damping           FrictViscoMat + FrictVisco law (normal dashpot)
rolling_resistance,       CohFrictMat, ScGeom6D, CohFrict law with moments
cohesion                  (grain-wall contacts keep the plain ScGeom law)
global_damping            NewtonIntegrator damping (walls exempt)
gravity                   GravityEngine
energy_tracking           O.trackEnergy and energy columns in the history
loading.start: ramp,      in the shear, a PyRunner every step before the
loading.absorber          controller (the ramp, the walls' dashpots)
loading.boundary:         a periodic cell (YADE's Cell, velocity gradient set
periodic                  by the controller): no walls, so no ForceEngine, no
                          wall functors (Bo1_Wall_Aabb, Ig2_Wall_Sphere_ScGeom)
wall_friction             the walls' friction angle
========================  ====================================================

With the CohFrict law YADE derives stiffness from a Young's modulus and the
radii (kn = E r for equal disks); the modulus is chosen to give the configured
kn at the mean radius, so stiffness then grows with size.
"""

from __future__ import annotations

import json
import math

from .sweep import params_hash
from .yade_scripts.kinematics import normal_stiffness, uses_6d_law

#: Parameters that only the shear stage reads, or that do not change the physics (``engine.threads``: a
#: packing compacted with any number of threads serves every thread count): sweeping them reuses the packing.
SHEAR_ONLY = {
    "material": {"friction"},
    "loading": {
        "inertial_number",
        "inertial_diameter",
        "axial_strain",
        "export_interval",
        "steady_state_start",
        "target_ci",
        "min_independent_samples",
        "start",
        "ramp_periods",
        "ramp_inertial_stress",
        "absorber",
        "absorber_memory",
    },
    "effects": {"energy_tracking", "exports"},
    "engine": {"history_period", "redetect_contacts", "threads"},
}


def preparation_key(params: dict, script_sha256: str) -> str:
    """Content address of a run's compacted packing: a hash of every parameter the preparation reads and of the
    engine script that makes it (an edited script makes new packings)."""
    prep = {
        section: {k: v for k, v in values.items() if k not in SHEAR_ONLY.get(section, set())}
        for section, values in params.items()
        if section in ("sample", "material", "effects", "compaction", "loading", "engine")
    }
    prep["compaction"].pop("reuse", None)
    prep["engine_script_sha256"] = script_sha256
    return params_hash(prep)[:16]


def _cls(name: str, **args) -> dict:
    return {"class": name, "args": args}


def materials(params: dict, mean_radius: float) -> dict:
    """Grain and wall materials (friction given as the compaction friction; the shear sets its own)."""
    effects, sample = params["effects"], params["sample"]
    density = sample["density"]
    grain_friction = math.atan(params["compaction"]["friction"])
    wall_friction = math.atan(effects["wall_friction"])
    if uses_6d_law(effects):
        young = normal_stiffness(params) / mean_radius
        cohesion = effects["cohesion"]
        common = {
            "density": density,
            "young": young,
            "poisson": params["material"]["stiffness_ratio"],
            "momentRotationLaw": effects["rolling_resistance"] is not None,
            "etaRoll": effects["rolling_resistance"] if effects["rolling_resistance"] is not None else -1.0,
            "isCohesive": cohesion is not None,
            "normalCohesion": cohesion if cohesion is not None else -1.0,
            "shearCohesion": cohesion if cohesion is not None else -1.0,
        }
        return {
            "grains": _cls("CohFrictMat", frictionAngle=grain_friction, **common),
            "walls": _cls("CohFrictMat", frictionAngle=wall_friction, **{**common, "isCohesive": False}),
        }
    betan = effects["contact_damping"] or 0.0
    return {
        "grains": _cls("FrictViscoMat", density=density, frictionAngle=grain_friction, betan=betan),
        "walls": _cls("FrictViscoMat", density=density, frictionAngle=wall_friction, betan=betan),
    }


def scene_materials(params: dict, mean_radius: float) -> dict:
    """:func:`materials`, without the walls' in a periodic cell (it has none)."""
    found = materials(params, mean_radius)
    if params["loading"]["boundary"] == "periodic":
        del found["walls"]
    return found


def engines(params: dict) -> list[dict]:
    """The engine list, functors included, as data."""
    effects, material = params["effects"], params["material"]
    kn = normal_stiffness(params)
    walls = params["loading"]["boundary"] == "walls"

    def of_walls(*specs: dict) -> list[dict]:
        """The walls' functors and engines: none in a periodic cell."""
        return list(specs) if walls else []

    if uses_6d_law(effects):
        geoms = [_cls("Ig2_Sphere_Sphere_ScGeom6D"), *of_walls(_cls("Ig2_Wall_Sphere_ScGeom"))]
        physics = [
            _cls("Ip2_CohFrictMat_CohFrictMat_CohFrictPhys", setCohesionOnNewContacts=effects["cohesion"] is not None)
        ]
        laws = [
            _cls(
                "Law2_ScGeom6D_CohFrictPhys_CohesionMoment",
                useIncrementalForm=True,
                always_use_moment_law=effects["rolling_resistance"] is not None,
            ),
            *of_walls(_cls("Law2_ScGeom_FrictPhys_CundallStrack")),
        ]
    else:
        geoms = [_cls("Ig2_Sphere_Sphere_ScGeom"), *of_walls(_cls("Ig2_Wall_Sphere_ScGeom"))]
        physics = [
            _cls(
                "Ip2_FrictViscoMat_FrictViscoMat_FrictViscoPhys",
                kn={"matchmaker": kn},
                kRatio={"matchmaker": material["stiffness_ratio"]},
            )
        ]
        laws = [_cls("Law2_ScGeom_FrictViscoPhys_CundallStrackVisco")]
    if effects["energy_tracking"]:
        for law in laws:
            law["args"]["traceEnergy"] = True
    engine = params["engine"]
    listing = [
        _cls("ForceResetter"),
        {
            "class": "InsertionSortCollider",
            "args": {},
            "functors": [_cls("Bo1_Sphere_Aabb"), *of_walls(_cls("Bo1_Wall_Aabb"))],
        },
        {"class": "InteractionLoop", "args": {}, "geoms": geoms, "physics": physics, "laws": laws},
    ]
    if engine.get("fixed_timestep") is None:  # else a fixed step, set by the engine script, and no stepper
        listing.append(
            _cls(
                "GlobalStiffnessTimeStepper",
                timestepSafetyCoefficient=engine["timestep_safety"],
                timeStepUpdateInterval=50,
                label="timestepper",
            )
        )
    # Confining forces on the four walls (left, right, bottom, top), updated by the controller.
    listing += of_walls(*(_cls("ForceEngine", ids=[wall], force={"vector3": [0.0, 0.0, 0.0]}) for wall in range(4)))
    if effects["gravity"] is not None:
        # mask 4: the grains only (they carry bit 4, the walls do not: walls have no weight).
        listing.append(
            _cls("GravityEngine", gravity={"vector3": [0.0, -effects["gravity"], 0.0]}, mask=4, label="gravity")
        )
    listing.append(
        _cls(
            "NewtonIntegrator",
            damping=effects["global_damping"] or 0.0,
            gravity={"vector3": [0.0, 0.0, 0.0]},
            label="newton",
        )
    )
    listing.append(_cls("PyRunner", iterPeriod=engine["control_period"], command="SCENE.control()", label="controller"))
    return listing


def shear_engines(loading: dict) -> list[dict]:
    """Engines the shear adds before the controller: the drive's every-step runner where the start is ramped or
    the walls absorb (``yade_scripts/drive.py``); none for the paper's walls."""
    if loading["start"] != "ramp" and loading["absorber"] is None:
        return []
    return [_cls("PyRunner", iterPeriod=1, command="SCENE.drive.step()", label="drive")]


def assemble(params: dict, mean_radius: float) -> dict:
    """The whole scene description for ``biaxial.py``."""
    effects = params["effects"]
    present = [
        name
        for name in ("contact_damping", "global_damping", "gravity", "rolling_resistance", "cohesion")
        if effects[name] is not None
    ]
    if effects["wall_friction"] > 0:
        present.append("wall_friction")
    if effects["energy_tracking"]:
        present.append("energy_tracking")
    loading = params["loading"]
    if loading["start"] != "impulsive":
        present.append(f"{loading['start']}_start")
    if loading["absorber"] is not None:
        present.append("absorbing_walls")
    if loading["boundary"] == "periodic":
        present.append("periodic_cell")
    compaction = params["compaction"]
    if compaction["method"] == "growth":
        present.append("growth_compaction")
    return {
        "effects": present,
        "materials": scene_materials(params, mean_radius),
        "engines": engines(params),
        "shear_engines": shear_engines(loading),
        "track_energy": effects["energy_tracking"],
        "exports": effects["exports"],
    }


def _text(spec: dict) -> str:
    args = {k: v for k, v in spec.get("args", {}).items() if k not in ("label", "command")}
    return spec["class"] + (" " + json.dumps(args, sort_keys=True) if args else "")


def describe(scene: dict) -> list[str]:
    """Materials, then one line per engine with its functors in brackets: what ``granscalp scene`` prints."""
    lines = [f"material {name}: {_text(spec)}" for name, spec in scene["materials"].items()]
    for engine in scene["engines"]:
        text = _text(engine)
        for group in ("functors", "geoms", "physics", "laws"):
            if group in engine:
                text += " [" + ", ".join(_text(f) for f in engine[group]) + "]"
        lines.append(text)
    lines += [f"shear: {_text(engine)} (the shear's drive, every step)" for engine in scene.get("shear_engines", [])]
    return lines
