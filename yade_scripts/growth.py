"""Compaction by growth (``compaction.method: growth``): the walls fixed at the placement's box, every disk grown
by one factor per controller call until the contacts' stress is p and the packing is near rest, then the whole
configuration scaled back to the sampled sizes; the servo compaction (``compaction.Compaction``) then finishes it
against walls at p (YADE).

Under the servo the walls cross the loose box pushed by p and meet the grains at the speed they gained, so the
contacts' stress overshoots p several times over (4-8 p at 1,000-10,000 disks, BENCHMARKS.md).  Grown, the
disks approach each other at most at the growth's strain rate times their size, whatever the box's size, and
the growth slows as the stress nears p (issue 23's probe, ``benchmarks/grown_packing.py``, whose law this is).
At 4,000 disks and the default ``growth_inertial_number`` (0.03) the overshoot was +0.11-0.15 p at kappa = 1e4
and +0.12-0.16 p at kappa = 1e3 (6 seeds each; the servo's +4.4-6.1 at 1e4); at 0.1, +0.12-0.13 and +1.1-1.5
(README, "The boundary for the paper's sizes").

The scale-back is a homothety about the box's lower-left corner: positions, wall positions and velocities
divided by the grown factor, radii too (``growParticles``, masses unchanged: they are the sampled disks'
throughout), tangential forces too.  With a constant kn every overlap and every force scales by 1 / factor, so
the stress (forces times lengths over an area) does not change.
"""

import math

import kinematics
import yade
from yade import utils
from yade.minieigenHP import Vector3

O = yade.Omega()


class Growth:
    """The growth of a compaction stage.

    Parameters
    ----------
    seq : sequence.Biaxial
        The stage sequence (its input, boundary, stiffness and the diameter of I).
    state : run_state.GrowthState
        The growth's record (saved by checkpoints).
    """

    def __init__(self, seq, state):
        self.seq, self.st = seq, state
        comp = seq.p["compaction"]
        self.enabled = comp["method"] == "growth"
        self.pressure = seq.pressure
        self.tol = float(comp["stress_tolerance"])
        self.rest = float(comp["growth_rest"]) * float(comp["unbalanced_force"])
        self.gain = float(comp["growth_gain"])
        rho = float(seq.p["sample"]["density"])
        self.rate = kinematics.strain_rate(comp["growth_inertial_number"], seq.d_inertial, rho, seq.pressure)
        self.period = int(seq.p["engine"]["control_period"])

    def active(self):
        """Whether the disks are growing now."""
        return self.st.growth_active

    def start(self):
        """Fix the walls where the placement put them and start growing (from factor 1)."""
        st = self.st
        self.seq.boundary.fix()
        # Not dynamic while the disks grow: growParticles(dynamicOnly=True) then leaves the walls' contacts alone
        # (it would read a wall's shape as a sphere's radius for them).
        for wid in self.seq.boundary.wall_ids:
            O.bodies[wid].dynamic = False
        st.growth_active, st.growth_factor, st.growth_modulus = True, 1.0, 0.0
        st.growth_calls, st.growth_start, st.growth_first_at_p = 0, O.iter, None

    def modulus(self):
        """d s / d ln(factor) of an affine growth (Pa): kn times the sum of the squared branch lengths of the
        grain contacts over the box's volume (each overlap grows by its branch length times d ln(factor))."""
        x0, x1, y0, y1 = self.seq.boundary.box()
        first = self.seq.boundary.first_grain
        total = sum(
            (i.geom.refR1 + i.geom.refR2) ** 2 for i in O.interactions if i.isReal and min(i.id1, i.id2) >= first
        )
        return self.seq.kn * float(total) / ((x1 - x0) * (y1 - y0) * self.seq.thickness)

    def call(self):
        """One controller call: end the growth once the contacts' mean stress is p to ``stress_tolerance`` and
        the unbalanced force below ``growth_rest`` x ``unbalanced_force``; else grow (or shrink) every disk by
        d ln(factor) = clip(gain (p - s) / K, +- rate n dt), K the affine modulus (:meth:`modulus`, every 100
        calls), n the control period, rate the strain rate of ``growth_inertial_number``.  The contacts' stress,
        not the walls', is the feedback: a growth loads every contact at once, the walls hear of it a wave's
        transit later."""
        st, p = self.st, self.pressure
        sxx, syy, _ = self.seq.boundary.contact_stress()
        stress = 0.5 * (sxx + syy)
        if st.growth_first_at_p is None and stress > (1.0 - self.tol) * p:
            st.growth_first_at_p = O.iter - st.growth_start
        if abs(stress - p) < self.tol * p and utils.unbalancedForce() < self.rest:
            self.finish()
            return
        if st.growth_calls % 100 == 0 or st.growth_modulus <= 0.0:
            st.growth_modulus = self.modulus()
        st.growth_calls += 1
        cap = self.rate * self.period * O.dt
        step = cap if st.growth_modulus <= 0.0 else max(-cap, min(cap, self.gain * (p - stress) / st.growth_modulus))
        multiplier = math.exp(step)
        utils.growParticles(multiplier, updateMass=False, dynamicOnly=True)
        st.growth_factor *= multiplier

    def finish(self):
        """Scale the configuration back by 1 / factor to the sampled sizes and free the walls for the servo;
        the growth's record goes to the packing's (``prep_info["growth"]``)."""
        st, boundary = self.st, self.seq.boundary
        factor = st.growth_factor
        x0, _, y0, _ = boundary.box()
        first = boundary.first_grain
        for b in O.bodies:
            s = b.state
            s.pos = Vector3(x0 + (s.pos[0] - x0) / factor, y0 + (s.pos[1] - y0) / factor, s.pos[2])
            s.vel = s.vel / factor
        for i in O.interactions:
            if i.isReal:
                i.phys.shearForce = i.phys.shearForce / factor
        utils.growParticles(1.0 / factor, updateMass=False, dynamicOnly=True)
        st.growth_active = False
        for wid in boundary.wall_ids:
            O.bodies[wid].dynamic = True
        grains = range(first, len(O.bodies))
        sampled = sorted(float(r) for r in self.seq.radii)
        radii = sorted(O.bodies[i].shape.radius for i in grains)
        self.seq.run.prep_info["growth"] = {
            "steps": O.iter - st.growth_start,
            "calls": st.growth_calls,
            "factor": factor,
            "steps_to_p": st.growth_first_at_p,
            # The scale-back's own check: the packing holds the sampled disks (growth and its inverse in floating
            # point).
            "radius_rel_error": max(abs(r - r0) / r0 for r, r0 in zip(radii, sampled)),
        }
        boundary.free()
