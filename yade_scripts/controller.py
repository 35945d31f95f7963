"""The controller YADE calls every ``engine.control_period`` steps, and the loop that runs the engine (YADE).

Each call reads YADE's force on the walls, runs the stage's periodic tasks that are due (guards, dense
series, compaction check; while a compaction grows the disks, the growth at every call instead of the check),
exports the shear's snapshots and applies its stop rule, then sets the confining forces for the next steps
and asks for a checkpoint when one is due.  ``end_of_stage`` runs the guards on a stage's final state.
"""

import json
import os
import sys
import time

import yade
from checkpointer import CHECKPOINTED_STAGES
from contract import GUARD_FILE, PROGRESS_FILE, RESUMABLE, UNSTABLE
from files import write_json_atomic
from schedule import END_GUARDS, GROWTH, RUNAWAY

O = yade.Omega()
#: The longest the engine waits for YADE's worker to end the step the controller paused in (microseconds, or a
#: time slice on a loaded machine); a step that raised never ends (subStep stays 0).
STEP_END_WAIT_S = 10.0


class Controller:
    """The controller of a stage sequence.

    Parameters
    ----------
    seq : sequence.Biaxial
        The stage sequence: its input and parts (state, schedule, boundary, recorder, guards, stop rule,
        checkpointer, compaction).
    """

    def __init__(self, seq):
        self.seq = seq
        self.p = seq.p
        self.state, self.run, self.schedule = seq.state, seq.state.run, seq.schedule
        self.boundary, self.recorder, self.guards = seq.boundary, seq.recorder, seq.guards
        self.stop, self.checkpointer = seq.stop, seq.checkpointer
        self.failure = None
        self.checkpoint_due = None
        self.last_control = None  # (step, wall forces, guards checked) of the controller's last call
        self.t_start = time.time()
        self._last_progress = 0.0

    @property
    def stage(self):
        return self.schedule.stage

    def elapsed(self):
        """Engine seconds over every process of this run."""
        return self.checkpointer.elapsed_before + time.time() - self.t_start

    def axial_strain(self):
        """Axial strain of the shear (0 before it)."""
        return self.boundary.axial_strain() if self.stage == "shear" else 0.0

    # ----------------------------------------------------------------- control
    def begin_stage(self, name):
        """Start stage ``name``: its periodic tasks are scheduled on steps counted from here."""
        self.schedule.begin(name, O.iter)
        self.run.last_wall_forces = None
        self.last_control = None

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

    def _control(self):
        stage, due = self.stage, self.schedule.due
        stage_step = self.schedule.stage_step(O.iter)
        forces = self.boundary.wall_forces()  # the applied forces are still those of the step just done
        self.run.last_wall_forces = forces  # for an export after the run pauses (the applied forces change below)
        strain = self.axial_strain()
        checked = due("guards", stage_step)
        self.last_control = (O.iter, forces, checked)
        if not self.boundary.wall_ids:  # a periodic cell: no wall holds a blow-up in
            self.schedule.count(RUNAWAY)
            self.guard(self.guards.runaway())
        if checked:
            self.guard(self.guards.check(stage, forces))
        if due("history", stage_step):
            self.recorder.record(stage, stage_step, strain, forces)
        growth = self.seq.growth
        if stage == "compaction" and growth.active():
            growth.call()  # the walls fixed; once it ends, they are free and confined below
            self.schedule.count(GROWTH)
        elif stage == "compaction" and due("compaction", stage_step):
            self.seq.compaction.check(forces)
        elif stage == "shear":
            rec = self.state.recorder
            if strain >= rec.next_export - 1e-12:
                self.recorder.export_snapshot(stage, strain, forces)
                rec.next_export += float(self.p["loading"]["export_interval"])
            if self.stop.target_reached(stage_step, strain, self.recorder.history):
                O.pause()
            if self.stop.strain_reached(strain):
                O.pause()
        # In the shear with absorbing walls the drive's dashpots hold the walls; in a growth, nothing does.
        if not (stage == "shear" and self.seq.drive.holds_lateral_walls()) and not growth.active():
            self.boundary.confine(vertical_too=stage == "compaction")
        self.progress()
        if (stage == "shear" and self.state.stop.finished) or (stage == "compaction" and self.run.compacted):
            return
        reason = self.checkpointer.due(stage)
        if reason is not None:
            self.checkpoint_due = reason
            O.pause()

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
                break
            while O.running:
                time.sleep(0.02)
            # O.pause() from inside a step stops the loop at once, but the worker thread still ends that step
            # (iter and time are advanced last): wait until it is outside the loop (subStep -1), else O.iter and
            # O.time read here are one step short (seen: a run one step longer, a checkpoint one dt behind).  A
            # step that raised stays at subStep 0 for good: then go on after STEP_END_WAIT_S, as before.
            ending = time.time() + STEP_END_WAIT_S
            while O.subStep >= 0 and time.time() < ending:
                time.sleep(0.001)
            due, self.checkpoint_due = self.checkpoint_due, None
            if due is None:
                break
            kept = self.stage in CHECKPOINTED_STAGES
            if kept:
                self.checkpointer.write(due, self.axial_strain(), self.elapsed())
            if due == "signal":
                self.progress(force=True)
                sys.stderr.write(
                    "engine: signal %d in %s at axial strain %.5f: %s; stopping (resumable)\n"
                    % (
                        self.checkpointer.signalled,
                        self.stage,
                        self.axial_strain(),
                        "checkpoint %04d written" % self.checkpointer.seq if kept else "no checkpoint",
                    )
                )
                sys.stderr.flush()
                sys.exit(RESUMABLE)
        if self.failure:
            raise RuntimeError("%s stage, step %d: %s" % (self.stage, O.iter, self.failure))

    # ----------------------------------------------------------------- guards
    def guard(self, found, check="periodic"):
        """Stop the process if a guard tripped (``found``: (name, values) or None): ``guard.json`` holds the
        diagnostic (``check``: "periodic" or "stage_end"), the dense series what led to it; exit code UNSTABLE
        (the host marks the run unstable)."""
        if found is None:
            return
        name, values = found
        diagnostic = {
            "guard": name,
            "stage": self.stage,
            "step": O.iter,
            "strain": self.axial_strain(),
            "time": O.time,
            "values": values,
            "check": check,
        }
        if self.seq.growth.active():
            diagnostic["growing"] = True  # in a compaction by growth, before the servo
        write_json_atomic(GUARD_FILE, diagnostic)
        self.recorder.write_history()  # what led to it
        self.progress(force=True)
        sys.stderr.write("guard %s tripped: %s\n" % (name, json.dumps(diagnostic, default=float)))
        sys.stderr.flush()
        os._exit(UNSTABLE)

    def end_of_stage(self):
        """The guards on the stage's final state (read only), counted in ``task_runs[stage]["end_guards"]``.

        The wall forces are those of the controller's call at the last step if it ran there (the applied
        forces changed after it), else read now.  See ``guards`` for the lateral-stress rule at a stage's end.
        """
        step, forces, checked = self.last_control or (None, None, False)
        if step is None or O.iter - step > 1:  # no call at the last step: the applied forces are the step's
            forces, checked = self.boundary.wall_forces(), False
        checks = self.schedule.runs("guards")
        self.schedule.count(END_GUARDS)
        self.guard(self.guards.check(self.stage, forces, final=True, checks=checks, repeat=checked), "stage_end")

    # ----------------------------------------------------------------- progress
    def progress(self, force=False):
        """Rewrite ``progress.json`` (stage, step, strain), at most once a second unless ``force``."""
        now = time.time()
        if not force and now - self._last_progress < 1.0:
            return
        self._last_progress = now
        write_json_atomic(
            PROGRESS_FILE,
            {
                "stage": self.stage,
                "step": O.iter,
                "axial_strain": self.axial_strain(),
                "target_strain": float(self.p["loading"]["axial_strain"]),
                "elapsed_s": now - self.t_start,
                "dt": O.dt,
            },
        )
