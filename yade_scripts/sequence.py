"""The stage sequence: placement, deposition, compaction (or a reused packing) and shear (YADE).

``Biaxial`` wires the parts of the engine together (one ``run_state.EngineState``, the schedule of
periodic tasks, the boundary, the recorder, the guards, the stop rule, the checkpointer, the controller
YADE calls) and runs the stages with them.  Every stage ends with the guards on its final state
(``Controller.end_of_stage``).
"""

import sys
import time

import assembly
import kinematics
import numpy as np
import report
import yade
from boundary import WallBox
from cell import CELL_DEPTH, SERVO_INERTIAL_NUMBER, PeriodicCell
from checkpointer import Checkpointer
from compaction import Compaction
from contract import ENGINE_FILE
from controller import Controller
from drive import WallDrive
from files import write_json_atomic
from growth import Growth
from guards import Guards
from packing import Packing
from placement import place_disks, spatial_order
from recorder import Recorder
from run_state import EngineState
from schedule import Schedule
from stop_rule import StopRule
from yade import utils

O = yade.Omega()


class Biaxial:
    """The scene's stages; ``control`` is what the scene's PyRunner calls every ``engine.control_period`` steps.

    Parameters
    ----------
    params : dict
        The engine's input (``params.json``), every value resolved by the host.
    """

    def __init__(self, params):
        self.p = params
        sample, loading = params["sample"], params["loading"]
        self.pressure = float(loading["confining_pressure"])
        self.thickness = float(sample["thickness"])
        self.kn = float(params["kn"])  # granscalp.config.normal_stiffness
        self.radii = 0.5 * np.asarray(params["diameters"], dtype=float)
        self.rng = np.random.default_rng(int(sample["seed"]))
        gravity = any(
            e["class"] == "GravityEngine" and any(e["args"]["gravity"]["vector3"]) for e in params["scene"]["engines"]
        )
        rho = float(sample["density"])
        masses = rho * np.pi * self.radii**2 * self.thickness
        self.dt_cap = kinematics.timestep(params["engine"]["timestep_cap"], masses.min(), self.kn)
        fixed = params["engine"]["fixed_timestep"]
        self.fixed_dt = kinematics.timestep(fixed, masses.min(), self.kn) if fixed else None
        fx = params["effects"]
        self.redetect = bool(params["engine"]["redetect_contacts"]) and (
            float(params["compaction"]["friction"]) == 0.0
            and fx["rolling_resistance"] is None
            and fx["cohesion"] is None
        )
        self.state = st = EngineState()
        self.run = st.run
        self.schedule = Schedule(st.schedule, params)
        self.d_inertial = kinematics.inertial_diameter(2.0 * self.radii, loading["inertial_diameter"])  # d of I (m)
        if loading["boundary"] == "periodic":
            servo_rate = kinematics.strain_rate(SERVO_INERTIAL_NUMBER, self.d_inertial, rho, self.pressure)
            period = int(params["engine"]["control_period"])
            depth = CELL_DEPTH * float(2.0 * self.radii.max())
            self.boundary = PeriodicCell(st.boundary, O, self.pressure, self.thickness, servo_rate, period, depth)
        else:
            self.boundary = WallBox(st.boundary, O, self.pressure, self.thickness, gravity)
        self.drive = WallDrive(
            st.drive, self.boundary, loading, self.pressure, self.thickness, params["scene"].get("shear_engines", [])
        )
        self.recorder = Recorder(st, O, self.boundary, self.thickness, params)
        d_min = float(2.0 * self.radii.min())
        self.guards = Guards(
            st.guards,
            params["guards"],
            self.pressure,
            self.thickness,
            self.dt_cap,
            d_min,
            self.kn,
            O,
            utils,
            self.boundary,
        )
        self.stop = StopRule(st.stop, loading, params["engine"]["history_period"])
        self.checkpointer = Checkpointer(st, O, self.recorder, params["checkpoint"]["minutes"])
        self.growth = Growth(self, st.growth)
        self.compaction = Compaction(self)
        self.packing = Packing(self)
        self.shear_steps = 0
        self.ctl = Controller(self)
        self.control = self.ctl.control  # what the scene's PyRunner calls (SCENE.control())

    @property
    def stage(self):
        return self.schedule.stage

    # ----------------------------------------------------------------- scene
    def build(self):
        """Place the disks and create materials, walls, grains and engines from the scene description."""
        sample, scene = self.p["sample"], self.p["scene"]
        t0 = time.time()
        centres, box = place_disks(
            self.radii, float(sample["initial_solid_fraction"]), float(sample["aspect_ratio"]), self.rng
        )
        self.run.timings["placement_s"] = time.time() - t0
        density = float(sample["density"])
        grain_mat = O.materials.append(assembly.instantiate(scene["materials"]["grains"], label="grains"))
        walls = scene["materials"].get("walls")  # none in a periodic cell
        wall_mat = O.materials.append(assembly.instantiate(walls, label="walls")) if walls else None
        self.boundary.build(box, wall_mat)
        order = spatial_order(centres)  # ids along x: neighbours near in memory (large samples run faster)
        O.bodies.append(assembly.grains(self.radii[order], centres[order], grain_mat, density, self.thickness))
        masses = density * np.pi * self.radii**2 * self.thickness
        x0, x1, y0, y1 = box
        d_mean = float(2.0 * self.radii.mean())
        # A wall weighs as much as one layer of grains along it.
        self.boundary.set_mass(float(masses.sum() * d_mean / min(x1 - x0, y1 - y0)))
        self.boundary.fix()
        self.install_engines()
        O.dt = self.fixed_dt or self.dt_cap

    def install_engines(self):
        """(Re)create the engine list from the scene description, with this run's time-step cap."""
        O.engines = assembly.engines(self.p["scene"], self.dt_cap, float(self.radii.min()))
        # The confining forces: one ForceEngine per wall (permanent forces are not applied by the
        # high-precision builds of YADE 2023.02a).
        self.boundary.attach(O.engines, reset=True)
        if self.fixed_dt:
            O.dt = self.fixed_dt  # no time stepper in the scene: a fixed step c sqrt(m_min / kn)
        self.scene_flags()

    def scene_flags(self):
        O.timingEnabled = False
        O.trackEnergy = bool(self.p["scene"]["track_energy"])

    # ----------------------------------------------------------------- stages
    def deposit(self):
        """Optional deposition: walls fixed, grains free (under gravity when the scene has it)."""
        steps = int(self.p["compaction"]["deposition_steps"])
        if steps == 0:
            return
        self.ctl.begin_stage("deposition")
        before = self.mean_grain_height()
        self.ctl.run_engine(steps)
        self.ctl.end_of_stage()
        after = self.mean_grain_height()
        self.run.prep_info["deposition"] = {"steps": steps, "mean_y_before": before, "mean_y_after": after}

    def mean_grain_height(self):
        return float(np.mean([O.bodies[i].state.pos[1] for i in range(self.boundary.first_grain, len(O.bodies))]))

    def start_shear(self):
        """Set the shear stage up: walls (or the cell) driven at the strain rate of I, the lateral stress held."""
        self.run.shear_t0_elapsed = self.ctl.elapsed()
        self.ctl.begin_stage("shear")
        loading = self.p["loading"]
        rho = float(self.p["sample"]["density"])
        self.run.strain_rate = kinematics.strain_rate(loading["inertial_number"], self.d_inertial, rho, self.pressure)
        velocity = self.boundary.drive(self.run.strain_rate)
        self.drive.start(velocity, self.run.strain_rate)
        self.state.recorder.next_export = float(loading["export_interval"])
        self.stop.start()

    def run_shear(self):
        """Shear to the target strain (or the target interval), checkpointing on the way."""
        self.ctl.run_engine()
        if not self.state.stop.finished:
            raise RuntimeError("shear stopped before reaching the target strain")
        self.ctl.end_of_stage()
        self.run.timings["shear_s"] = self.ctl.elapsed() - self.run.shear_t0_elapsed
        self.shear_steps = O.iter - self.schedule.state.stage_start

    def finish(self):
        """Write the dense series, ``engine.json`` (what the engine did) and the final progress."""
        self.recorder.write_history()
        self.run.timings["total_s"] = self.ctl.elapsed()
        write_json_atomic(ENGINE_FILE, report.engine_record(self))
        self.ctl.progress(force=True)

    # ----------------------------------------------------------------- checkpoints
    def resume(self):
        """Continue from the newest usable checkpoint: the stage it was written in ("compaction" or "shear"),
        or None (and a clean start) if there is none."""
        if not self.checkpointer.load():
            self.recorder.drop_snapshots()  # a fresh start exports every snapshot anew
            return None
        self.boundary.attach(O.engines, reset=False)
        self.scene_flags()
        if self.stage == "compaction" and self.redetect:
            O.interactions.clear()  # as for a loaded packing (see packing): no contact holds history yet
        # Snapshots exported after the checkpoint are exported again by the resumed run.
        self.recorder.drop_snapshots(first=self.state.recorder.snapshot_index)
        seq, strain = self.checkpointer.seq, self.ctl.axial_strain()
        self.run.restarts.append({"checkpoint": seq, "stage": self.stage, "step": O.iter, "strain": strain})
        sys.stderr.write(
            "engine: resuming from checkpoint %04d in %s at step %d, axial strain %.5f\n"
            % (seq, self.stage, O.iter, strain)
        )
        sys.stderr.flush()
        return self.stage
