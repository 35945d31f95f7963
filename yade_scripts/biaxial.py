"""Biaxial test of 2D frictional disks, run inside YADE's own Python.

Usage (by the host, from the run folder)::

    /usr/bin/python3 biaxial.py params.json

``params.json`` holds every parameter as data (see ``granscalp.scene``); this
script never evaluates strings from it.  It imports only what YADE's Python
has: the standard library, numpy and yade.  YADE is imported as a module, so
no Python console and no XML-RPC server are opened.

Stages
------
1. Random non-overlapping placement of the sampled disks in a loose box.
2. Isotropic compaction: the four walls are force-controlled at the confining
   pressure until the wall stresses match it and the packing is at rest.
3. Biaxial shear: top and bottom walls move at +-v/2 (constant axial strain
   rate from the inertial number); lateral walls stay force-controlled.

Outputs (in the current folder), every file written under a temporary name
and renamed:

- ``progress.json``: stage, step, axial strain (read by the host's display);
- ``snapshots/snap_NNNN.npz``: contacts, bodies and walls at one instant;
- ``history.npz``: the dense series of every stage (``HISTORY_COLUMNS``), with the
  count of each periodic task's runs per stage in its meta;
- ``engine.json``: YADE version and precision, OpenMP threads, step counts, timings, what each stage
  exported (count, seconds, contacts), this process's peak resident memory.
"""

import ctypes
import json
import math
import os
import resource
import shutil
import signal
import sys
import time

import numpy as np


def die_with_parent():
    """Ask Linux to kill this process when the process that started it dies (no orphan engines)."""
    try:
        libc = ctypes.CDLL("libc.so.6", use_errno=True)
        libc.prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG
    except OSError:
        pass
    parent = os.environ.get("GRANSCALP_PARENT_PID")
    if parent and int(parent) != os.getppid():
        sys.exit("engine: the process that started this run is gone; not running")


die_with_parent()
PARAMS = json.load(open(sys.argv[1]))
sys.path.insert(1, PARAMS["engine"]["module_path"])

import fcntl  # noqa: E402

import checkpoint  # noqa: E402  (copied beside this script; standard library only)
import kinematics  # noqa: E402  (copied beside this script; numpy only: I, strain rate, time step)
import steady  # noqa: E402  (copied beside this script; numpy only)
import yade  # noqa: E402
import yade.config  # noqa: E402
import yade.wrapper as W  # noqa: E402
from contract import (  # noqa: E402  (copied beside this script: the names the host reads)
    BODY_COLUMNS,
    EXPORT_FORMAT,
    HISTORY_COLUMNS,
    RESUMABLE,
    SNAPSHOT_CONTACT_COLUMNS,
    STAGES,
    UNSTABLE,
    WALL_COLUMNS,
)
from yade import utils  # noqa: E402
from yade.minieigenHP import Vector3  # noqa: E402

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


O = yade.Omega()
WALL_LEFT, WALL_RIGHT, WALL_BOTTOM, WALL_TOP = 0, 1, 2, 3
WALL_AXES = ((WALL_LEFT, 0), (WALL_RIGHT, 0), (WALL_BOTTOM, 1), (WALL_TOP, 1))
#: Stages a run checkpoints in (periodically and on a signal) and resumes from; deposition, fixed and short, is
#: run again.
CHECKPOINTED_STAGES = ("compaction", "shear")


def contact_force(phys):
    """The force a contact law applied on body 2 (N): YADE's ``normalForce`` already holds the viscous part
    (the FrictVisco law stores kn un n - normalViscous), so it is normal + shear, nothing added."""
    return phys.normalForce + phys.shearForce


def write_json_atomic(path, data):
    tmp = path + ".tmp"
    with open(tmp, "w") as fh:
        json.dump(data, fh, default=float)  # high-precision builds hand out mpmath numbers
    os.replace(tmp, path)


def save_table_npz(path, **tables):
    """Write named tables (name -> (columns, rows)) and a JSON ``meta`` to ``path`` under a temporary name."""
    arrays = {}
    for name, (columns, rows) in tables.items():
        if name == "meta":
            arrays["meta"] = np.array(json.dumps(dict(rows, format=EXPORT_FORMAT, stages=STAGES), default=float))
            continue
        arrays[name] = np.array(rows, dtype=float).reshape(len(rows), len(columns))
        arrays[name + "_columns"] = np.array(columns, dtype=str)
    tmp = path + ".tmp.npz"
    np.savez(tmp, **arrays)
    os.replace(tmp, path)


def place_disks(radii, solid_fraction, aspect, rng):
    """Random sequential placement, largest disks first, without overlap.

    Returns the centres (m) and the box (x0, x1, y0, y1) (m).
    """
    area = float(np.sum(np.pi * radii**2))
    box_area = area / solid_fraction
    width = math.sqrt(box_area / aspect)
    height = width * aspect
    order = np.argsort(-radii)
    r_max = float(radii.max())
    cell = 2.0 * r_max
    nx, ny = int(width / cell) + 1, int(height / cell) + 1
    grid = {}
    centres = np.zeros((radii.size, 2))
    for count, i in enumerate(order):
        r = radii[i]
        for _attempt in range(20000):
            x = rng.uniform(r, width - r)
            y = rng.uniform(r, height - r)
            cx, cy = int(x / cell), int(y / cell)
            ok = True
            for gx in range(max(cx - 1, 0), min(cx + 2, nx)):
                for gy in range(max(cy - 1, 0), min(cy + 2, ny)):
                    for j in grid.get((gx, gy), ()):
                        dx = centres[j, 0] - x
                        dy = centres[j, 1] - y
                        if dx * dx + dy * dy < (radii[j] + r) ** 2:
                            ok = False
                            break
                    if not ok:
                        break
                if not ok:
                    break
            if ok:
                centres[i] = (x, y)
                grid.setdefault((cx, cy), []).append(i)
                break
        else:
            raise RuntimeError(
                "placement: could not place disk %d of %d at solid fraction %.2f; "
                "lower sample.initial_solid_fraction" % (count, radii.size, solid_fraction)
            )
    return centres, (0.0, width, 0.0, height)


class Biaxial:
    """The scene, its controller and its exports."""

    def __init__(self, params):
        self.p = params
        sample, loading = params["sample"], params["loading"]
        self.pressure = float(loading["confining_pressure"])
        self.thickness = float(sample["thickness"])
        self.kn = float(params["kn"])  # granscalp.config.normal_stiffness
        self.radii = 0.5 * np.asarray(params["diameters"], dtype=float)
        self.d_mean = float(2.0 * self.radii.mean())
        self.rng = np.random.default_rng(int(sample["seed"]))
        self.stage = "placement"
        self.periods, self.due = {}, {}
        self.failure = None
        self.prep_info = {}
        self.gravity = any(
            e["class"] == "GravityEngine" and any(e["args"]["gravity"]["vector3"]) for e in params["scene"]["engines"]
        )
        self.energy = []
        masses = float(sample["density"]) * np.pi * self.radii**2 * self.thickness
        self.dt_cap = kinematics.timestep(params["engine"]["timestep_cap"], masses.min(), self.kn)
        self.guards = params["guards"]
        self.lateral_off = 0
        self.d_min = float(2.0 * self.radii.min())
        fixed = params["engine"].get("fixed_timestep")
        self.fixed_dt = kinematics.timestep(fixed, masses.min(), self.kn) if fixed else None
        self.snapshot_index = 0
        self.applied = [(0.0, 0.0)] * 4
        self.compacted = False
        self.compaction_t0_elapsed = None
        # What the shear sets up (start_shear), as a checkpoint of the compaction holds it before then.
        self.packing_source = None
        self.last_wall_forces = None
        self.next_export = self.height0 = self.strain_rate = self.shear_t0_elapsed = None
        self.finished = False
        self.target_ci = self.window_start = self.window_step0 = None
        self.min_n_eff, self.target_due, self.target_checks, self.target_met = 0, 0, [], False
        fx = params["effects"]
        self.redetect = bool(params["engine"]["redetect_contacts"]) and (
            float(params["compaction"]["friction"]) == 0.0
            and fx["rolling_resistance"] is None
            and fx["cohesion"] is None
        )
        self.task_runs = {}
        self.stage_start = 0
        self.history = []
        self.timings = {}
        self.exports = {}  # stage -> {"count", "seconds", "contacts"} of the snapshots this run exported
        self.t_start = time.time()
        self.elapsed_before = 0.0  # engine seconds spent before the checkpoint this process resumed from
        os.makedirs("snapshots", exist_ok=True)
        minutes = (params.get("checkpoint") or {}).get("minutes")
        self.checkpoint_s = 60.0 * float(minutes) if minutes else None
        self.last_checkpoint = time.time()
        self.checkpoint_seq = 0
        self.checkpoint_due = None
        self.restarts = []
        self.signalled = None
        for signum in (signal.SIGTERM, signal.SIGUSR1):
            signal.signal(signum, self.on_signal)

    def on_signal(self, signum, frame):
        """SIGTERM or SIGUSR1 (a scheduler's warning): checkpoint at the controller's next call, then stop."""
        self.signalled = signum

    # ----------------------------------------------------------------- scene
    def build(self):
        """Place the disks and create materials, walls and engines from the scene description."""
        sample, scene = self.p["sample"], self.p["scene"]
        t0 = time.time()
        centres, box = place_disks(
            self.radii, float(sample["initial_solid_fraction"]), float(sample["aspect_ratio"]), self.rng
        )
        self.timings["placement_s"] = time.time() - t0
        density = float(sample["density"])
        self.grain_mat = O.materials.append(instantiate(scene["materials"]["grains"], label="grains"))
        wall_mat = O.materials.append(instantiate(scene["materials"]["walls"], label="walls"))
        x0, x1, y0, y1 = box
        walls = [
            utils.wall(x0, axis=0, sense=1, material=wall_mat),
            utils.wall(x1, axis=0, sense=-1, material=wall_mat),
            utils.wall(y0, axis=1, sense=1, material=wall_mat),
            utils.wall(y1, axis=1, sense=-1, material=wall_mat),
        ]
        wall_ids = O.bodies.append(walls)
        assert wall_ids == [WALL_LEFT, WALL_RIGHT, WALL_BOTTOM, WALL_TOP]
        bodies = []
        for (x, y), r in zip(centres, self.radii):
            b = utils.sphere(Vector3(float(x), float(y), 0.0), float(r), material=self.grain_mat)
            mass = density * math.pi * r * r * self.thickness
            b.state.mass = mass
            inertia = 0.5 * mass * r * r
            b.state.inertia = Vector3(inertia, inertia, inertia)
            b.state.blockedDOFs = "zXY"
            b.mask = 1 | 4  # bit 1: interacts with everything; bit 4: subject to gravity
            bodies.append(b)
        O.bodies.append(bodies)
        masses = density * np.pi * self.radii**2 * self.thickness
        # A wall weighs as much as one layer of grains along it.
        wall_mass = float(masses.sum() * self.d_mean / min(x1 - x0, y1 - y0))
        for wid in (WALL_LEFT, WALL_RIGHT, WALL_BOTTOM, WALL_TOP):
            w = O.bodies[wid]
            w.dynamic = True
            w.state.mass = wall_mass
            w.state.inertia = Vector3(1.0, 1.0, 1.0)
            w.state.isDamped = False  # global damping, if any, acts on the grains only
            w.mask = 1 | 2  # interacts with the grains, has no weight
        self.fix_walls()
        self.install_engines()
        O.dt = self.fixed_dt or self.dt_cap

    def install_engines(self):
        """(Re)create the engine list from the scene description, with this run's time-step cap."""
        engines = []
        for spec in self.p["scene"]["engines"]:
            extra = {}
            if spec["class"] == "GlobalStiffnessTimeStepper":
                extra = {"maxDt": self.dt_cap, "defaultDt": self.dt_cap}
            elif spec["class"] == "InsertionSortCollider":
                extra = {"verletDist": 0.1 * float(self.radii.min())}
            engines.append(instantiate(spec, **extra))
        O.engines = engines
        # The confining forces: one ForceEngine per wall (permanent forces are not applied by the
        # high-precision builds of YADE 2023.02a).
        self.wall_force = dict((e.ids[0], e) for e in engines if type(e).__name__ == "ForceEngine")
        self.applied = [(0.0, 0.0)] * 4
        if self.fixed_dt:
            O.dt = self.fixed_dt  # no time stepper in the scene: a fixed step c sqrt(m_min / kn)
        O.timingEnabled = False
        O.trackEnergy = bool(self.p["scene"]["track_energy"])

    def fix_walls(self):
        for wid in (WALL_LEFT, WALL_RIGHT, WALL_BOTTOM, WALL_TOP):
            O.bodies[wid].state.blockedDOFs = "xyzXYZ"
            O.bodies[wid].state.vel = Vector3(0, 0, 0)

    def free_walls(self):
        """Free the walls to move along their normal; under gravity the bottom wall stays fixed (it is the floor)."""
        for wid, dofs in ((WALL_LEFT, "yzXYZ"), (WALL_RIGHT, "yzXYZ"), (WALL_BOTTOM, "xzXYZ"), (WALL_TOP, "xzXYZ")):
            O.bodies[wid].state.blockedDOFs = "xyzXYZ" if (wid == WALL_BOTTOM and self.gravity) else dofs

    # ------------------------------------------------------------ measures
    def box(self):
        x0 = O.bodies[WALL_LEFT].state.pos[0]
        x1 = O.bodies[WALL_RIGHT].state.pos[0]
        y0 = O.bodies[WALL_BOTTOM].state.pos[1]
        y1 = O.bodies[WALL_TOP].state.pos[1]
        return x0, x1, y0, y1

    def wall_forces(self):
        """YADE's contact force (N) on each wall along its axis: its force container less the applied force.

        Read before the controller changes the applied forces, so both belong to the step just done.
        """
        forces = [0.0, 0.0, 0.0, 0.0]
        for wid, axis in WALL_AXES:
            forces[wid] = float(O.forces.f(wid, sync=True)[axis] - self.applied[wid][axis])
        return forces

    def wall_stress(self, f):
        """Boundary stresses sxx, syy (Pa, compression positive) from the wall forces ``f`` (N)."""
        x0, x1, y0, y1 = self.box()
        width, height = x1 - x0, y1 - y0
        sxx = 0.5 * (f[WALL_LEFT] * -1.0 + f[WALL_RIGHT]) / (height * self.thickness)
        if self.gravity:
            # Under gravity the bottom wall carries the weight too: the top wall alone measures p.
            syy = f[WALL_TOP] / (width * self.thickness)
        else:
            syy = 0.5 * (f[WALL_BOTTOM] * -1.0 + f[WALL_TOP]) / (width * self.thickness)
        return sxx, syy

    def contact_stress(self):
        """Contact stress over all contacts (Pa, compression positive), as ``granscalp.reduce`` defines it.

        YADE's ``getStress`` sums (normalForce + shearForce) (x) (x1 - x2) over every interaction in C++, with
        a wall's position as its centre; for grain-wall contacts the lever is then moved from the wall's
        position to the contact point, over the few wall contacts only.
        """
        x0, x1, y0, y1 = self.box()
        volume = (x1 - x0) * (y1 - y0) * self.thickness
        g = utils.getStress(volume)
        sxx, syy, sxy = -float(g[0, 0]), -float(g[1, 1]), -0.5 * float(g[0, 1] + g[1, 0])
        cxx = cyy = cxy = 0.0
        for wid in (WALL_LEFT, WALL_RIGHT, WALL_BOTTOM, WALL_TOP):
            wall_pos = O.bodies[wid].state.pos
            for i in O.interactions.withBody(wid):
                if not i.isReal:
                    continue
                f = contact_force(i.phys)
                d = wall_pos - i.geom.contactPoint if i.id1 == wid else i.geom.contactPoint - wall_pos
                cxx += f[0] * d[0]
                cyy += f[1] * d[1]
                cxy += 0.5 * (f[0] * d[1] + f[1] * d[0])
        return sxx + float(cxx) / volume, syy + float(cyy) / volume, sxy + float(cxy) / volume

    def axial_strain(self):
        if self.stage != "shear":
            return 0.0
        x0, x1, y0, y1 = self.box()
        return (self.height0 - (y1 - y0)) / self.height0

    # ------------------------------------------------------------ control
    def set_wall_force(self, wid, force):
        self.applied[wid] = force
        self.wall_force[wid].force = Vector3(force[0], force[1], 0.0)

    def set_lateral_forces(self, vertical_too):
        x0, x1, y0, y1 = self.box()
        fx = self.pressure * self.thickness * (y1 - y0)
        self.set_wall_force(WALL_LEFT, (fx, 0.0))
        self.set_wall_force(WALL_RIGHT, (-fx, 0.0))
        if vertical_too:
            fy = self.pressure * self.thickness * (x1 - x0)
            self.set_wall_force(WALL_BOTTOM, (0.0, fy))
            self.set_wall_force(WALL_TOP, (0.0, -fy))

    def begin_stage(self, name):
        """Start a stage: its periodic tasks are scheduled on steps counted from here.

        Each task (guards, history, compaction check) runs at the first controller call at least its
        period after its previous run, the first time at the stage's first call; ``task_runs`` counts them.
        """
        self.stage = name
        self.stage_start = O.iter
        self.last_wall_forces = None
        periods = {"guards": int(self.guards["check_period"])}
        if "history" in self.p["scene"]["exports"]:
            periods["history"] = int(self.p["engine"]["history_period"])
        if name == "compaction":
            periods["compaction"] = int(self.p["compaction"]["check_period"])
        self.periods = periods
        self.due = dict((task, 0) for task in periods)
        self.task_runs.setdefault(name, dict((task, 0) for task in periods))

    def control(self):
        """Called by a PyRunner every ``control_period`` steps.

        YADE swallows exceptions raised in a PyRunner, so a failure is recorded
        and the run paused; the stage then raises it (exit code 1, message in the log).
        """
        try:
            self._control()
        except Exception as exc:  # noqa: BLE001 - any failure must stop the run with its message
            self.failure = "%s: %s" % (type(exc).__name__, exc)
            O.pause()

    def _due(self, task, stage_step):
        if task not in self.due or stage_step < self.due[task]:
            return False
        self.due[task] = stage_step + self.periods[task]
        self.task_runs[self.stage][task] += 1
        return True

    def _control(self):
        stage_step = O.iter - self.stage_start
        forces = self.wall_forces()  # the applied forces are still those of the step just done
        self.last_wall_forces = forces  # for an export after the run pauses (the applied forces change below)
        strain = self.axial_strain()
        if self._due("guards", stage_step):
            self.check_guards(forces)
        if self._due("history", stage_step):
            self.record_history(stage_step, strain, forces)
        if self.stage == "compaction" and self._due("compaction", stage_step):
            self.check_compaction(forces)
        elif self.stage == "shear":
            if strain >= self.next_export - 1e-12:
                self.export_snapshot(strain, forces)
                self.next_export += float(self.p["loading"]["export_interval"])
            if self.target_ci is not None and strain >= self.window_start:
                self.check_target(stage_step, strain)
            if strain >= float(self.p["loading"]["axial_strain"]):
                self.finished = True
                O.pause()
        self.set_lateral_forces(vertical_too=self.stage == "compaction")
        self.maybe_progress()
        if (self.stage == "shear" and self.finished) or (self.stage == "compaction" and self.compacted):
            return
        if self.signalled is not None:
            self.checkpoint_due = "signal"
            O.pause()
        elif (
            self.stage in CHECKPOINTED_STAGES
            and self.checkpoint_s
            and time.time() - self.last_checkpoint >= self.checkpoint_s
        ):
            self.checkpoint_due = "periodic"
            O.pause()

    #: Each stopping check waits until the window is this many times longer than at the previous one.
    TARGET_GROWTH = 1.5

    def check_target(self, stage_step, strain):
        """Stop the shear once the 95 % half-width of the window's mean q/p reaches ``loading.target_ci``.

        Checked at window lengths growing by TARGET_GROWTH (a sequential rule checked ever more rarely,
        to limit the optimism of stopping at a lucky moment), from the first check with at least
        10 x ``min_independent_samples`` rows; it may stop only with n / tau >= min_independent_samples.
        """
        if self.window_step0 is None:
            self.window_step0 = stage_step
            self.target_due = stage_step + 10 * self.min_n_eff * int(self.p["engine"]["history_period"])
        if stage_step < self.target_due:
            return
        stage, strain_col = HISTORY_COLUMNS.index("stage"), HISTORY_COLUMNS.index("strain")
        shear = STAGES.index("shear")
        rows = [r for r in self.history if r[stage] == shear and r[strain_col] >= self.window_start]
        a = np.asarray(rows, dtype=float)
        p, q = steady.p_q(*(a[:, HISTORY_COLUMNS.index(c)] for c in ("sxx", "syy", "sxy")))
        estimate = steady.mean_error(q / p)
        half = steady.Z95 * estimate["sem"]
        self.target_checks.append(
            {
                "strain": strain,
                "rows": len(rows),
                "half_width": half,
                "n_eff": estimate["n_eff"],
                "qp_star": estimate["mean"],
            }
        )
        if estimate["n_eff"] >= self.min_n_eff and half <= self.target_ci:
            self.target_met = True
            self.finished = True
            O.pause()
        length = stage_step - self.window_step0
        self.target_due = self.window_step0 + int(math.ceil(self.TARGET_GROWTH * max(length, 1)))

    # ------------------------------------------------------------ guards
    def check_guards(self, forces):
        """Numerical soundness, checked every ``guards.check_period`` steps of every stage (C++ reductions).

        Non-finite velocities or forces show in the kinetic energy (the guard runs after the integrator,
        so a non-finite force has already made a velocity non-finite); positions in the spheres' extent.
        A tripped guard writes ``guard.json`` (stage, step, strain, guard, values) and stops the process
        with exit code 3: the host marks the run ``unstable``.
        """
        g = self.guards
        if O.dt < float(g["min_timestep_ratio"]) * self.dt_cap:
            self.trip(
                "timestep_collapsed",
                dt=float(O.dt),
                dt_cap=self.dt_cap,
                floor=float(g["min_timestep_ratio"]) * self.dt_cap,
            )
        x0, x1, y0, y1 = self.box()
        lo, hi = utils.aabbExtrema()
        extent = [float(lo[0]), float(lo[1]), float(hi[0]), float(hi[1])]
        kinetic = float(utils.kineticEnergy())
        if not all(math.isfinite(v) for v in extent + [x0, x1, y0, y1, kinetic] + forces):
            self.trip(
                "non_finite", grain_extent=extent, box=[x0, x1, y0, y1], kinetic_energy=kinetic, wall_forces=forces
            )
        outside = max(x0 - extent[0], extent[2] - x1, y0 - extent[1], extent[3] - y1)
        if outside > float(g["outside_tolerance"]) * self.d_min:
            self.trip(
                "particle_outside",
                body=self.farthest_outside(),
                distance_m=outside,
                limit_m=float(g["outside_tolerance"]) * self.d_min,
            )
        # Energy the boundary can have supplied: the confining pressure closing the whole box, p A t (J).
        # Kinetic energy beyond it (plus the stored elastic energy) was created by the integration.
        work_bound = self.pressure * (x1 - x0) * (y1 - y0) * self.thickness
        limit = float(g["max_kinetic_ratio"])
        if kinetic > limit * work_bound:  # the elastic energy (a loop) only when it can matter
            elastic = self.elastic_energy()
            if kinetic > limit * (work_bound + elastic):
                self.trip(
                    "kinetic_energy", kinetic_J=kinetic, elastic_J=elastic, work_bound_J=work_bound, limit_ratio=limit
                )
        # YADE's ratio is u_n / (2 r1 r2 / (r1 + r2)); half of it is the overlap over the pair's harmonic-mean
        # diameter, which is u_n / d for equal disks.
        max_overlap = max(0.0, float(utils.maxOverlapRatio())) / 2.0
        if max_overlap > float(g["max_overlap"]):
            self.trip("overlap", max_overlap_over_d=max_overlap, limit=float(g["max_overlap"]))
        if self.stage == "shear":
            sxx = self.wall_stress(forces)[0]
            if abs(sxx / self.pressure - 1.0) > float(g["lateral_stress_tolerance"]):
                self.lateral_off += 1
                if self.lateral_off > int(g["lateral_stress_patience"]):
                    self.trip(
                        "lateral_stress",
                        lateral_stress_Pa=sxx,
                        confining_pressure_Pa=self.pressure,
                        checks_off=self.lateral_off,
                        tolerance=float(g["lateral_stress_tolerance"]),
                    )
            else:
                self.lateral_off = 0

    def elastic_energy(self):
        total = 0.0
        for i in O.interactions:
            if i.isReal:
                fn = i.phys.normalForce.norm()
                total += 0.5 * fn * fn / self.kn
        return float(total)

    def farthest_outside(self):
        x0, x1, y0, y1 = self.box()
        worst, body = -1.0, -1
        for bid in range(4, len(O.bodies)):
            pos, r = O.bodies[bid].state.pos, O.bodies[bid].shape.radius
            out = max(x0 - (pos[0] - r), (pos[0] + r) - x1, y0 - (pos[1] - r), (pos[1] + r) - y1)
            if not math.isfinite(out) or out > worst:
                worst, body = out, bid
                if not math.isfinite(out):
                    break
        return body

    def trip(self, guard, **values):
        diagnostic = {
            "guard": guard,
            "stage": self.stage,
            "step": O.iter,
            "strain": self.axial_strain(),
            "time": O.time,
            "values": values,
        }
        write_json_atomic("guard.json", diagnostic)
        self.write_history()  # what led to it
        self.maybe_progress(force=True)
        sys.stderr.write("guard %s tripped: %s\n" % (guard, json.dumps(diagnostic, default=float)))
        sys.stderr.flush()
        os._exit(UNSTABLE)

    def check_compaction(self, forces):
        comp = self.p["compaction"]
        sxx, syy = self.wall_stress(forces)
        tol = float(comp["stress_tolerance"])
        unbalanced = utils.unbalancedForce()
        ok = (
            abs(sxx - self.pressure) < tol * self.pressure
            and abs(syy - self.pressure) < tol * self.pressure
            and unbalanced < float(comp["unbalanced_force"])
        )
        self.compaction_state = {"sxx": sxx, "syy": syy, "unbalanced": unbalanced}
        if ok:
            self.compacted = True
            O.pause()
        elif O.iter - self.stage_start >= int(comp["max_steps"]):
            raise RuntimeError(
                "compaction did not converge in %d steps (wall stresses %.4g, %.4g Pa for %.4g Pa; "
                "unbalanced force %.3g); raise compaction.max_steps"
                % (O.iter - self.stage_start, sxx, syy, self.pressure, unbalanced)
            )

    def maybe_progress(self, force=False):
        now = time.time()
        if not force and now - getattr(self, "_last_progress", 0.0) < 1.0:
            return
        self._last_progress = now
        write_json_atomic(
            "progress.json",
            {
                "stage": self.stage,
                "step": O.iter,
                "axial_strain": self.axial_strain(),
                "target_strain": float(self.p["loading"]["axial_strain"]),
                "elapsed_s": now - self.t_start,
                "dt": O.dt,
            },
        )

    def record_history(self, stage_step, strain, forces):
        x0, x1, y0, y1 = self.box()
        sxx, syy, sxy = self.contact_stress()
        self.history.append(
            [STAGES.index(self.stage), O.iter, stage_step, O.time, strain, O.dt, x0, x1, y0, y1]
            + forces
            + [sxx, syy, sxy, O.interactions.countReal(), utils.kineticEnergy()]
        )
        if O.trackEnergy:
            self.energy.append(dict(O.energy.items(), step=O.iter, stage=STAGES.index(self.stage)))

    def write_history(self, path="history.npz"):
        names = sorted(set(k for row in self.energy for k in row))
        save_table_npz(
            path,
            history=(HISTORY_COLUMNS, self.history),
            energy=(names, [[row.get(k, 0.0) for k in names] for row in self.energy]),
            meta=(
                "meta",
                {
                    "task_runs": self.task_runs,
                    "periods": {
                        "history": int(self.p["engine"]["history_period"]),
                        "guards": int(self.guards["check_period"]),
                    },
                },
            ),
        )

    def read_history(self, path):
        with np.load(path) as z:
            columns = [str(c) for c in z["history_columns"]]
            if tuple(columns) != HISTORY_COLUMNS:
                raise RuntimeError("%s: expected history columns %s, got %s" % (path, HISTORY_COLUMNS, columns))
            self.history = z["history"].tolist()
            names = [str(c) for c in z["energy_columns"]]
            self.energy = [dict(zip(names, row)) for row in z["energy"].tolist()]
            self.task_runs = json.loads(str(z["meta"]))["task_runs"]

    # ------------------------------------------------------------ exports
    def export_snapshot(self, strain, forces):
        """Write snapshot ``snapshot_index`` (contacts, bodies, walls); its cost is counted in ``exports``."""
        t0 = time.time()
        rows = []
        for i in O.interactions:
            if not i.isReal:
                continue
            b1, b2 = O.bodies[i.id1], O.bodies[i.id2]
            fn = i.phys.normalForce
            ft = i.phys.shearForce
            n = i.geom.normal
            cp = i.geom.contactPoint
            x1, x2 = b1.state.pos, b2.state.pos
            r1 = b1.shape.radius if i.id1 >= 4 else 0.0
            r2 = b2.shape.radius if i.id2 >= 4 else 0.0
            rows.append(
                (
                    i.id1,
                    i.id2,
                    x1[0],
                    x1[1],
                    x2[0],
                    x2[1],
                    r1,
                    r2,
                    n[0],
                    n[1],
                    cp[0],
                    cp[1],
                    fn[0],
                    fn[1],
                    ft[0],
                    ft[1],
                    i.geom.penetrationDepth,
                )
            )
        velocities = "velocities" in self.p["scene"]["exports"]
        bodies = []
        for bid in range(4, len(O.bodies)):
            st = O.bodies[bid].state
            v = (st.vel[0], st.vel[1], st.angVel[2]) if velocities else (float("nan"),) * 3
            f = O.forces.f(bid, sync=True)
            bodies.append((bid, st.pos[0], st.pos[1], O.bodies[bid].shape.radius) + v + (f[0], f[1]))
        x0, x1, y0, y1 = self.box()
        name = "snapshots/snap_%04d.npz" % self.snapshot_index
        save_table_npz(
            name,
            contacts=(SNAPSHOT_CONTACT_COLUMNS, rows),
            bodies=(BODY_COLUMNS, bodies),
            walls=(WALL_COLUMNS, [[x0, forces[0]], [x1, forces[1]], [y0, forces[2]], [y1, forces[3]]]),
            meta=(
                "meta",
                {
                    "index": self.snapshot_index,
                    "step": O.iter,
                    "time": O.time,
                    "strain": strain,
                    "stage": self.stage,
                    "stress_yade": list(self.contact_stress()),
                },
            ),
        )
        self.snapshot_index += 1
        seconds = time.time() - t0
        done = self.exports.setdefault(self.stage, {"count": 0, "seconds": 0.0, "contacts": 0})
        done["count"] += 1
        done["seconds"] += seconds
        done["contacts"] += len(rows)
        self.timings["export_s"] = self.timings.get("export_s", 0.0) + seconds
        return name

    def raise_failure(self):
        if self.failure:
            raise RuntimeError("%s stage, step %d: %s" % (self.stage, O.iter, self.failure))

    # ------------------------------------------------------- checkpoints
    def run_engine(self, steps=None):
        """Run ``steps`` steps (None: until the controller pauses); checkpoint when the controller asks.

        The main thread waits here in Python, so a signal reaches its handler while the engine runs.
        A periodic checkpoint (compaction and shear) continues the run, to the same last step; one asked for
        by a signal stops the process with exit code RESUMABLE (in deposition it stops without one: the run
        starts again).
        """
        end = None if steps is None else O.iter + steps
        while True:
            if end is None:
                O.run()
            elif O.iter < end:
                O.run(end - O.iter)
            else:
                return
            while O.running:
                time.sleep(0.02)
            due, self.checkpoint_due = self.checkpoint_due, None
            if due is None:
                return
            if self.stage in CHECKPOINTED_STAGES:
                self.write_checkpoint(due)
            if due == "signal":
                self.maybe_progress(force=True)
                sys.stderr.write(
                    "engine: signal %d in %s at axial strain %.5f: %s; stopping (resumable)\n"
                    % (
                        self.signalled,
                        self.stage,
                        self.axial_strain(),
                        (
                            "checkpoint %04d written" % self.checkpoint_seq
                            if self.stage in CHECKPOINTED_STAGES
                            else "no checkpoint"
                        ),
                    )
                )
                sys.stderr.flush()
                sys.exit(RESUMABLE)

    #: Controller attributes a checkpoint holds (beside the scene and the series).
    STATE = (
        "stage",
        "stage_start",
        "periods",
        "due",
        "task_runs",
        "next_export",
        "snapshot_index",
        "lateral_off",
        "applied",
        "height0",
        "strain_rate",
        "finished",
        "target_ci",
        "min_n_eff",
        "window_start",
        "window_step0",
        "target_due",
        "target_checks",
        "target_met",
        "timings",
        "exports",
        "prep_info",
        "packing_source",
        "last_wall_forces",
        "shear_t0_elapsed",
        "restarts",
        "compacted",
        "compaction_t0_elapsed",
    )

    def elapsed(self):
        return self.elapsed_before + time.time() - self.t_start

    def write_checkpoint(self, reason):
        """Save the scene and the controller's state as the next checkpoint (atomic; the newest two kept)."""
        t0 = time.time()
        seq = self.checkpoint_seq + 1
        tmp = checkpoint.begin(".", seq)
        O.save(os.path.join(tmp, "scene.yade.gz"))
        self.write_history(os.path.join(tmp, "history.npz"))
        state = dict((name, getattr(self, name)) for name in self.STATE)
        state.update(reason=reason, step=O.iter, strain=self.axial_strain(), elapsed_s=self.elapsed())
        checkpoint.commit(".", tmp, seq, state)
        self.checkpoint_seq = seq
        self.last_checkpoint = time.time()
        self.timings["checkpoint_s"] = self.timings.get("checkpoint_s", 0.0) + time.time() - t0

    def resume(self):
        """Continue from the newest usable checkpoint: the stage it was written in ("compaction" or "shear"),
        or None (and a clean start) if there is none."""
        path, state, problems = checkpoint.latest(".")
        if path is not None and any(name not in state for name in self.STATE):
            # Written by another version of this script: its controller state is not this one's.
            problems.append("checkpoint %04d: written by another engine version" % state["seq"])
            path = None
        for text in problems:
            sys.stderr.write("engine: %s; passed over\n" % text)
        if path is None:
            if problems:
                sys.stderr.write("engine: no usable checkpoint; starting the run again\n")
            shutil.rmtree(checkpoint.FOLDER, ignore_errors=True)
            for name in os.listdir("snapshots"):  # a fresh start exports every snapshot anew
                os.remove(os.path.join("snapshots", name))
            return None
        O.load(os.path.join(path, "scene.yade.gz"))
        self.read_history(os.path.join(path, "history.npz"))
        for name in self.STATE:
            setattr(self, name, state[name])
        self.applied = [tuple(f) for f in self.applied]
        self.grain_mat = 0
        self.wall_force = dict((e.ids[0], e) for e in O.engines if type(e).__name__ == "ForceEngine")
        O.timingEnabled = False
        O.trackEnergy = bool(self.p["scene"]["track_energy"])
        self.checkpoint_seq = int(state["seq"])
        self.elapsed_before = float(state["elapsed_s"])
        if self.stage == "compaction" and self.redetect:
            O.interactions.clear()  # as for a loaded packing (see prepare): no contact holds history yet
        # Snapshots exported after the checkpoint are exported again by the resumed run.
        for name in os.listdir("snapshots"):
            if name.startswith("snap_") and int(name[5:9]) >= self.snapshot_index:
                os.remove(os.path.join("snapshots", name))
        self.restarts.append(
            {"checkpoint": self.checkpoint_seq, "stage": self.stage, "step": O.iter, "strain": self.axial_strain()}
        )
        sys.stderr.write(
            "engine: resuming from checkpoint %04d in %s at step %d, axial strain %.5f\n"
            % (self.checkpoint_seq, self.stage, O.iter, self.axial_strain())
        )
        sys.stderr.flush()
        return self.stage

    # ------------------------------------------------------------ stages
    def deposit(self):
        """Optional deposition: walls fixed, grains free (under gravity when the scene has it)."""
        steps = int(self.p["compaction"]["deposition_steps"])
        if steps == 0:
            return
        self.begin_stage("deposition")
        before = self.mean_grain_height()
        self.run_engine(steps)
        self.raise_failure()
        after = self.mean_grain_height()
        self.prep_info["deposition"] = {"steps": steps, "mean_y_before": before, "mean_y_after": after}

    def mean_grain_height(self):
        return float(np.mean([O.bodies[i].state.pos[1] for i in range(4, len(O.bodies))]))

    def compact(self, resumed=False):
        """Compact to the confining stress, or (``resumed``) go on with a compaction a checkpoint held."""
        max_steps = int(self.p["compaction"]["max_steps"])
        if not resumed:
            self.begin_stage("compaction")
            self.compacted = False
            self.compaction_t0_elapsed = self.elapsed()
            self.free_walls()
            self.set_lateral_forces(vertical_too=True)
        self.run_engine(max_steps + 1 - (O.iter - self.stage_start))
        self.raise_failure()
        if not self.compacted:
            # Raises with the wall stresses once max_steps is reached: the forces of the controller's last call
            # (after it the applied forces changed, so reading them now would mix two steps), or, if it never
            # ran in this stage, the forces now (the applied ones are still those set before the run).
            self.check_compaction(self.last_wall_forces or self.wall_forces())
            raise RuntimeError("compaction stopped before converging")
        self.prep_info["compaction_steps"] = O.iter - self.stage_start
        self.timings["compaction_s"] = self.elapsed() - self.compaction_t0_elapsed  # over every process
        # The packing's own record (a run reusing it reads it): what making it cost, with how many threads.
        self.prep_info["compaction_s"] = self.timings["compaction_s"]
        self.prep_info["placement_s"] = self.timings.get("placement_s", 0.0)
        self.prep_info["threads"] = O.numThreads

    def prepare(self, resumed=False):
        """The compacted packing: loaded when a run of equal preparation made it, else made and saved.

        Both paths continue from the saved files (scene, compacted snapshot, preparation history), so a
        reused packing gives the same bits as a fresh one.  An flock serializes runs sharing a packing.
        ``resumed``: a checkpoint's compaction is loaded; it goes on, unless the packing was made meanwhile.
        """
        packing = self.p["packing"]
        path = packing["path"]
        stem = path[: -len(".yade.gz")]
        if packing["reuse"]:
            os.makedirs(os.path.dirname(path), exist_ok=True)
            lock = open(path + ".lock", "w")
            fcntl.flock(lock, fcntl.LOCK_EX)
        try:
            if packing["reuse"] and os.path.exists(path):
                self.packing_source = "reused"
            else:
                self.packing_source = "made"
                if not resumed:
                    self.build()
                    self.deposit()
                self.compact(resumed)
                # The compacted state's snapshot and the preparation's history belong to the packing.
                self.export_snapshot(0.0, self.last_wall_forces)
                os.replace("snapshots/snap_0000.npz", stem + ".snap.npz")
                self.write_history(stem + ".history.npz")
                tmp = stem + ".tmp%d.yade.gz" % os.getpid()
                O.save(tmp)
                write_json_atomic(stem + ".json", self.prep_info)
                os.replace(tmp, path)
        finally:
            if packing["reuse"]:
                fcntl.flock(lock, fcntl.LOCK_UN)
                lock.close()
        shutil.copyfile(stem + ".snap.npz", "snapshots/snap_0000.npz")
        self.snapshot_index = 1
        self.read_history(stem + ".history.npz")
        O.load(path)
        self.prep_info = json.load(open(stem + ".json"))
        self.grain_mat = 0
        self.install_engines()
        if self.redetect:
            # Contacts read back by O.load make every later step slower; detected afresh by the collider in
            # the first step, shear steps run 1.2x faster at 4,000 and 10,000 disks (benchmarks.run reload).  Only
            # where a contact holds no history: frictionless compaction, no 6D law (no tangential force,
            # no bond; the normal force follows from the overlap each step).
            O.interactions.clear()
        # Switch to the shearing friction for every contact, old and new.
        mu = float(self.p["material"]["friction"])
        mu_wall = float(self.p["effects"]["wall_friction"])
        O.materials[self.grain_mat].frictionAngle = math.atan(mu)
        for i in O.interactions:
            if i.isReal:
                i.phys.tangensOfFrictionAngle = mu if (i.id1 >= 4 and i.id2 >= 4) else min(mu, mu_wall)

    def start_shear(self):
        """Set the shear stage up: walls driven at the strain rate of I, the lateral stress held."""
        self.shear_t0_elapsed = self.elapsed()
        x0, x1, y0, y1 = self.box()
        self.height0 = y1 - y0
        self.begin_stage("shear")
        self.finished = False
        loading = self.p["loading"]
        rho = float(self.p["sample"]["density"])
        d_inertial = kinematics.inertial_diameter(2.0 * self.radii, loading["inertial_diameter"])
        strain_rate = kinematics.strain_rate(loading["inertial_number"], d_inertial, rho, self.pressure)
        velocity = strain_rate * self.height0
        self.strain_rate = strain_rate
        self.free_walls()
        for wid, sign in ((WALL_BOTTOM, 1.0), (WALL_TOP, -1.0)):
            w = O.bodies[wid]
            self.set_wall_force(wid, (0.0, 0.0))
            w.state.blockedDOFs = "xyzXYZ"
            w.state.vel = Vector3(0, sign * 0.5 * velocity, 0)
        self.set_lateral_forces(vertical_too=False)
        self.next_export = float(loading["export_interval"])
        self.target_ci = loading.get("target_ci")
        self.min_n_eff = int(loading.get("min_independent_samples", 30))
        self.window_start = float(loading["steady_state_start"])
        self.window_step0, self.target_due, self.target_checks, self.target_met = None, 0, [], False

    def run_shear(self):
        """Shear to the target strain (or the target interval), checkpointing on the way."""
        self.run_engine()
        self.raise_failure()
        if not self.finished:
            raise RuntimeError("shear stopped before reaching the target strain")
        self.timings["shear_s"] = self.elapsed() - self.shear_t0_elapsed
        self.shear_steps = O.iter - self.stage_start

    def finish(self):
        self.write_history()
        self.timings["total_s"] = self.elapsed()
        write_json_atomic(
            "engine.json",
            {
                "yade_version": yade.config.version,
                "precision": yade.config.highPrecisionName,
                "precision_bits": yade.config.highPrecisionBits,
                "packing": self.packing_source,
                "packing_key": self.p["packing"]["key"],
                "preparation": self.prep_info,
                "compaction_steps": self.prep_info.get("compaction_steps", 0) if self.packing_source == "made" else 0,
                "shear_steps": self.shear_steps,
                "strain_rate": self.strain_rate,
                "kn": self.kn,
                "dt_cap": self.dt_cap,
                "dt_final": O.dt,
                "timings": self.timings,
                "threads": O.numThreads,  # as OpenMP gave them to YADE (OMP_NUM_THREADS = engine.threads)
                "n_snapshots": self.snapshot_index,
                "exports": self.exports,
                # Peak resident set size of this process (Linux: ru_maxrss in KiB), over every stage it ran.
                "peak_rss_bytes": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024,
                "task_runs": self.task_runs,
                "target": {
                    "target_ci": self.target_ci,
                    "met": self.target_met,
                    "checks": self.target_checks,
                    "stop_strain": self.axial_strain(),
                },
                "engines": [type(e).__name__ for e in O.engines],
                "checkpoints": self.checkpoint_seq,
                "contacts_redetected": self.redetect,
                "restarts": self.restarts,
            },
        )
        self.maybe_progress(force=True)


SCENE = Biaxial(PARAMS)
RESUMED = SCENE.resume()
if RESUMED != "shear":
    SCENE.prepare(resumed=RESUMED == "compaction")
    SCENE.start_shear()
SCENE.run_shear()
SCENE.finish()
