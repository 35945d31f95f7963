"""The scene from its description: YADE objects from the allow-list, the grains, the engine list (YADE).

``params.json`` describes materials and engines as data (see ``granscalp.scene``): a class name from
``ALLOWED`` and its attributes; nothing is evaluated.
"""

import math

import yade.wrapper as W
from yade import utils
from yade.minieigenHP import Vector3

#: The only YADE classes a scene description may name (see granscalp.scene).
ALLOWED = {
    "ForceResetter",
    "InsertionSortCollider",
    "InteractionLoop",
    "GlobalStiffnessTimeStepper",
    "NewtonIntegrator",
    "GravityEngine",
    "PyRunner",
    "Bo1_Sphere_Aabb",
    "Bo1_Wall_Aabb",
    "Ig2_Sphere_Sphere_ScGeom",
    "Ig2_Sphere_Sphere_ScGeom6D",
    "Ig2_Wall_Sphere_ScGeom",
    "Ip2_FrictViscoMat_FrictViscoMat_FrictViscoPhys",
    "Ip2_CohFrictMat_CohFrictMat_CohFrictPhys",
    "Law2_ScGeom_FrictViscoPhys_CundallStrackVisco",
    "Law2_ScGeom6D_CohFrictPhys_CohesionMoment",
    "Law2_ScGeom_FrictPhys_CundallStrack",
    "FrictViscoMat",
    "CohFrictMat",
    "ForceEngine",
}
#: The only commands a PyRunner may run: the controller's and the shear drive's (nothing else is evaluated).
RUNNER_COMMANDS = {"SCENE.control()", "SCENE.drive.step()"}


def value_of(v):
    """Scene-description values: numbers, strings, booleans, or {"matchmaker": x} / {"vector3": [x, y, z]}."""
    if isinstance(v, dict) and "matchmaker" in v:
        return W.MatchMaker(algo="val", val=float(v["matchmaker"]))
    if isinstance(v, dict) and "vector3" in v:
        return Vector3(*[float(c) for c in v["vector3"]])
    return v


def instantiate(spec, **extra):
    """One YADE object from its description (class from the allow-list, attributes as data)."""
    name = spec["class"]
    if name not in ALLOWED:
        raise ValueError("scene: class %r is not in the allow-list" % name)
    args = dict((k, value_of(v)) for k, v in spec.get("args", {}).items())
    if name == "PyRunner" and args.get("command") not in RUNNER_COMMANDS:
        raise ValueError("scene: PyRunner command %r is not one of %s" % (args.get("command"), sorted(RUNNER_COMMANDS)))
    args.update(extra)
    cls = getattr(W, name)
    if name == "InsertionSortCollider":
        return cls([instantiate(f) for f in spec["functors"]], **args)
    if name == "InteractionLoop":
        return cls(
            [instantiate(f) for f in spec["geoms"]],
            [instantiate(f) for f in spec["physics"]],
            [instantiate(f) for f in spec["laws"]],
            **args,
        )
    return cls(**args)


def grains(radii, centres, material, density, thickness):
    """The disks (YADE spheres in the plane z = 0) of radii ``radii`` (m) at ``centres`` (m), of material id
    ``material``, density (kg/m^3) and thickness (m): their mass and inertia are a disk's."""
    bodies = []
    for (x, y), r in zip(centres, radii):
        b = utils.sphere(Vector3(float(x), float(y), 0.0), float(r), material=material)
        mass = density * math.pi * r * r * thickness
        b.state.mass = mass
        inertia = 0.5 * mass * r * r
        b.state.inertia = Vector3(inertia, inertia, inertia)
        b.state.blockedDOFs = "zXY"
        b.mask = 1 | 4  # bit 1: interacts with everything; bit 4: subject to gravity
        bodies.append(b)
    return bodies


def engines(scene, dt_cap, r_min):
    """The engine list of the scene description ``scene``, with this run's time-step cap (s) and the
    collider's Verlet distance from the smallest radius (m)."""
    listing = []
    for spec in scene["engines"]:
        extra = {}
        if spec["class"] == "GlobalStiffnessTimeStepper":
            extra = {"maxDt": dt_cap, "defaultDt": dt_cap}
        elif spec["class"] == "InsertionSortCollider":
            extra = {"verletDist": 0.1 * r_min}
        listing.append(instantiate(spec, **extra))
    return listing
