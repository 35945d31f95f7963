"""The isotropic compaction: the four walls force-controlled at the confining pressure until the wall
stresses match it and the packing is at rest (YADE).  With ``compaction.method: growth`` the disks are first
grown between fixed walls to p (``growth.Growth``), and the servo finishes from there."""

import yade
from yade import utils

O = yade.Omega()


class Compaction:
    """The compaction stage of a stage sequence.

    Parameters
    ----------
    seq : sequence.Biaxial
        The stage sequence (its boundary, schedule, run record and engine loop).
    """

    def __init__(self, seq):
        self.seq = seq
        self.p = seq.p["compaction"]
        self.pressure = seq.pressure

    def run(self, resumed=False):
        """Compact to the confining stress, or (``resumed``) go on with a compaction a checkpoint held."""
        seq, run = self.seq, self.seq.run
        max_steps = int(self.p["max_steps"])
        if not resumed:
            seq.ctl.begin_stage("compaction")
            run.compacted = False
            run.compaction_t0_elapsed = seq.ctl.elapsed()
            if seq.growth.enabled:
                seq.growth.start()
            else:
                seq.boundary.free()
                seq.boundary.confine(vertical_too=True)
        seq.ctl.run_engine(max_steps + 1 - seq.schedule.stage_step(O.iter))
        if not run.compacted and seq.growth.active():
            sxx, syy, _ = seq.boundary.contact_stress()
            raise RuntimeError(
                "compaction did not converge in %d steps: still growing (contact stress %.4g Pa for %.4g Pa; "
                "unbalanced force %.3g); raise compaction.max_steps"
                % (seq.schedule.stage_step(O.iter), 0.5 * (sxx + syy), self.pressure, utils.unbalancedForce())
            )
        if not run.compacted:
            # Raises with the wall stresses once max_steps is reached: the forces of the controller's last call
            # (after it the applied forces changed, so reading them now would mix two steps), or, if it never
            # ran in this stage, the forces now (the applied ones are still those set before the run).
            self.check(run.last_wall_forces or seq.boundary.wall_forces())
            raise RuntimeError("compaction stopped before converging")
        seq.ctl.end_of_stage()
        prep = run.prep_info
        prep["compaction_steps"] = seq.schedule.stage_step(O.iter)
        run.timings["compaction_s"] = seq.ctl.elapsed() - run.compaction_t0_elapsed  # over every process
        # The packing's own record (a run reusing it reads it): what making it cost, with how many threads.
        prep["compaction_s"] = run.timings["compaction_s"]
        prep["placement_s"] = run.timings.get("placement_s", 0.0)
        prep["threads"] = O.numThreads

    def check(self, forces):
        """Converged when both wall stresses are within ``stress_tolerance`` of p and the packing is at rest
        (YADE's unbalanced force); the run then pauses.  Raises once ``max_steps`` passed without it."""
        comp = self.p
        sxx, syy = self.seq.boundary.wall_stress(forces)
        tol = float(comp["stress_tolerance"])
        unbalanced = utils.unbalancedForce()
        ok = (
            abs(sxx - self.pressure) < tol * self.pressure
            and abs(syy - self.pressure) < tol * self.pressure
            and unbalanced < float(comp["unbalanced_force"])
        )
        if ok:
            self.seq.run.compacted = True
            O.pause()
        elif self.seq.schedule.stage_step(O.iter) >= int(comp["max_steps"]):
            raise RuntimeError(
                "compaction did not converge in %d steps (wall stresses %.4g, %.4g Pa for %.4g Pa; "
                "unbalanced force %.3g); raise compaction.max_steps"
                % (self.seq.schedule.stage_step(O.iter), sxx, syy, self.pressure, unbalanced)
            )
