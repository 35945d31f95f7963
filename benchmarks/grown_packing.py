"""Compaction by growth against the walls' servo, on one run's own scene: issue 23's lead, measured before it is
built into the engine.

Run by YADE's interpreter:
    python3 grown_packing.py MODULE_PATH RUN_DIR METHOD GROWTH_I [DAMPING [GAIN [GROWTH_UNBALANCED]]]
in a run folder prepared by granscalp (``params.json`` and the engine's scripts in it) -> prints JSON
{method, n, steps_growth, steps_servo, steps, overshoot_wall, overshoot_contact, phi, z, growth_factor, seconds}.

- ``servo``: the engine's compaction (``compaction.Compaction``: the four walls force-controlled at p until
  the wall stresses are p to ``compaction.stress_tolerance`` and the unbalanced force is below
  ``compaction.unbalanced_force``).
- ``growth``: walls fixed at the placement's box; every call (10 steps) every disk grows by one factor,
  d ln(factor) = clip(GAIN (p - s) / K, +- rate n dt), s the mean contact stress, K its affine modulus and rate
  the strain rate of the inertial number GROWTH_I (so neighbours approach at ~ rate x d whatever the size of
  the box, and the growth slows as s nears p, at a gain that does not depend on the stiffness), with the
  scene's own contact law; until s
  is p to ``stress_tolerance`` and the unbalanced force is below ``GROWTH_UNBALANCED`` x ``unbalanced_force``
  (at the engine's own 0.01 a growth that keeps correcting the stress never came to rest: 1,000,000 steps at
  300 disks).  Then the configuration (positions, radii, walls) is scaled back by the grown factor to the
  sampled sizes (with constant kn a homothety leaves every stress unchanged; ``radius_rel_error`` is the
  largest relative difference of a final radius from its sampled one; the masses are the sampled disks'
  throughout, as ``growParticles(updateMass=False)`` leaves them), and the engine's compaction finishes the
  packing as in ``servo``.

Either method may run with YADE's global damping DAMPING (NewtonIntegrator.damping, default 0, the scene's
own) over the whole compaction, growth and servo: a compaction is not measured, and no mean flow crosses the
box for it to resist (the walls move only as far as the packing settles).  Both methods place the same disks
(the run's seed), and both end with the engine's own convergence test, so their
step counts, overshoots, phi and z compare the protocols only.
"""

import json
import math
import os
import sys
import time

os.chdir(sys.argv[2])
sys.path[0] = os.getcwd()  # the engine's scripts of this run folder, not the benchmarks beside this file
sys.path.insert(1, sys.argv[1])
import biaxial  # noqa: E402  (the engine's scripts, beside params.json)

biaxial.without_console()
import sequence  # noqa: E402
import yade  # noqa: E402
from yade import utils  # noqa: E402
from yade.minieigenHP import Vector3  # noqa: E402

O = yade.Omega()  # noqa: E741  (YADE's own name)
method, growth_inertial = sys.argv[3], float(sys.argv[4])
damping = float(sys.argv[5]) if len(sys.argv) > 5 else 0.0
GAIN = float(sys.argv[6]) if len(sys.argv) > 6 else 0.25
#: The growth stops at this multiple of the compaction's unbalanced force; the servo then brings it to rest.
GROWTH_UNBALANCED = float(sys.argv[7]) if len(sys.argv) > 7 else 5.0
with open("params.json") as fh:
    params = json.load(fh)
SCENE = sequence.Biaxial(params)  # the scene's PyRunner runs SCENE.control() in this namespace
biaxial.SCENE = SCENE
seq, p = SCENE, SCENE.pressure
comp = params["compaction"]
grains = range(seq.boundary.first_grain, seq.boundary.first_grain + len(seq.radii))
peak = {"wall": 0.0, "contact": 0.0}


def stresses():
    """The mean wall stress and the mean contact stress (Pa)."""
    sxx, syy = seq.boundary.wall_stress(seq.boundary.read_wall_forces())
    cxx, cyy, _ = seq.boundary.contact_stress()
    return 0.5 * (sxx + syy), 0.5 * (cxx + cyy)


def track():
    """Every 50 steps: the largest mean wall and contact stresses seen (Pa)."""
    wall, contact = stresses()
    peak["wall"], peak["contact"] = max(peak["wall"], wall), max(peak["contact"], contact)


#: A growth that has not converged by then is reported as such (``converged`` false), with no servo after it.
GROWTH_MAX_STEPS = 300_000


class Growth:
    """Walls fixed, every disk grown by one factor per call (a PyRunner every ``PERIOD`` steps) until the contact
    stress is p and the packing at rest; then the configuration is scaled back to the sampled sizes."""

    PERIOD = 10

    def __init__(self):
        rho = float(params["sample"]["density"])
        self.rate = sequence.kinematics.strain_rate(growth_inertial, seq.d_inertial, rho, p)
        self.tol = float(comp["stress_tolerance"])
        self.factor, self.done, self.start = 1.0, False, 0
        self.k, self.calls, self.first_at_p = 0.0, 0, None

    def modulus(self):
        """d s / d ln(factor) of an affine growth (Pa): kn times the sum of the squared branch lengths of the
        grain contacts, over the box's volume (every overlap grows by its branch length times d ln(factor))."""
        x0, x1, y0, y1 = seq.boundary.box()
        first = seq.boundary.first_grain
        total = sum(
            (i.geom.refR1 + i.geom.refR2) ** 2 for i in O.interactions if i.isReal and min(i.id1, i.id2) >= first
        )
        return seq.kn * float(total) / ((x1 - x0) * (y1 - y0) * seq.thickness)

    def step(self):
        """One call: stop when the contact stress is p and the packing at rest, else grow (or shrink) every disk
        by d ln(factor) = clip(GAIN (p - s) / K, +- rate n dt): GAIN times the growth that would correct the
        stress error in an affine sample (K from :meth:`modulus`, every 100 calls; 2 in the measured settings,
        the default 0.25 reached p in 54,000 steps at 300 disks), at most the inertial number's rate.  A growth
        at the rate alone, proportional to the error, oscillated without end at I = 0.03 (300 and 1,000 disks):
        its gain, ~ n I sqrt(kappa) / 4, was 7.5.  The contact stress, not the walls', is the feedback: growth
        loads every contact at once, and the walls hear of it a wave's transit later."""
        sxx, syy, _ = seq.boundary.contact_stress()
        stress = 0.5 * (sxx + syy)
        if self.first_at_p is None and stress > (1.0 - self.tol) * p:
            self.first_at_p = O.iter - self.start
        if abs(stress - p) < self.tol * p and utils.unbalancedForce() < GROWTH_UNBALANCED * float(
            comp["unbalanced_force"]
        ):
            self.done = True
            O.pause()
            return
        if O.iter - self.start >= GROWTH_MAX_STEPS:
            O.pause()
            return
        if self.calls % 100 == 0 or self.k <= 0.0:
            self.k = self.modulus()
        self.calls += 1
        cap = self.rate * self.PERIOD * O.dt
        step = cap if self.k <= 0.0 else max(-cap, min(cap, GAIN * (p - stress) / self.k))
        m = math.exp(step)
        utils.growParticles(m, updateMass=False, dynamicOnly=True)
        self.factor *= m

    def run(self):
        """Grow to p, then scale back; returns the steps and the grown factor."""
        runners = [e for e in O.engines if type(e).__name__ == "PyRunner" and e.command == "SCENE.control()"]
        for e in runners:
            e.dead = True
        grower = yade.wrapper.PyRunner(command="GROWTH.step()", iterPeriod=self.PERIOD)
        O.engines = O.engines + [grower]
        self.start = start = O.iter
        O.run(GROWTH_MAX_STEPS + self.PERIOD, True)
        steps = O.iter - start
        if not self.done:
            return steps, self.factor
        grower.dead = True
        factor = self.factor
        x0, _, y0, _ = seq.boundary.box()
        for i in list(grains) + list(seq.boundary.wall_ids):
            s = O.bodies[i].state
            s.pos = Vector3(x0 + (s.pos[0] - x0) / factor, y0 + (s.pos[1] - y0) / factor, 0.0)
            s.vel = s.vel / factor
        utils.growParticles(1.0 / factor, updateMass=False, dynamicOnly=True)  # masses never changed
        for e in runners:
            e.dead = False
        return steps, factor


t0 = time.time()
seq.build()
seq.deposit()
O.engines = O.engines + [yade.wrapper.PyRunner(command="track()", iterPeriod=50)]
newton = [e for e in O.engines if type(e).__name__ == "NewtonIntegrator"][0]
scene_damping, newton.damping = newton.damping, damping  # the whole compaction (not measured): no mean flow
GROWTH = Growth()
steps_growth, factor = GROWTH.run() if method == "growth" else (0, 1.0)
converged = method == "servo" or GROWTH.done
if converged:
    seq.compaction.run()
newton.damping = scene_damping
steps_servo = seq.schedule.stage_step(O.iter) if converged else 0
x0, x1, y0, y1 = seq.boundary.box()
radii = sorted(O.bodies[i].shape.radius for i in grains)
# The scale-back's own check: the packing holds the sampled disks (growth and its inverse in floating point).
radius_error = max(abs(r - r0) / r0 for r, r0 in zip(radii, sorted(float(r) for r in seq.radii)))
area = sum(math.pi * r**2 for r in radii)
first = seq.boundary.first_grain
contacts = sum(
    1 for i in O.interactions if i.isReal and i.id1 >= first and i.id2 >= first and i.phys.normalForce.norm() > 0
)
wall, contact = stresses()
print(
    json.dumps(
        {
            "method": method,
            "growth_inertial_number": growth_inertial if method == "growth" else None,
            "damping": damping,
            "n": len(seq.radii),
            "size_span": params["sample"]["size_span"],
            "steps_growth": steps_growth,
            "steps_servo": steps_servo,
            "converged": converged,
            "steps": steps_growth + steps_servo,
            "overshoot_wall": peak["wall"] / p - 1.0,
            "overshoot_contact": peak["contact"] / p - 1.0,
            "final_wall": wall / p - 1.0,
            "phi": area / ((x1 - x0) * (y1 - y0)),
            "z": 2.0 * contacts / len(seq.radii),
            "growth_factor": factor,
            "radius_rel_error": radius_error,
            "growth_steps_to_p": GROWTH.first_at_p,
            "gain": GAIN,
            "growth_unbalanced": GROWTH_UNBALANCED,
            "seconds": time.time() - t0,
        }
    )
)
