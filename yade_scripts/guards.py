"""Numerical soundness of a running scene: the checks, their thresholds, and the end-of-stage rule.

Checked every ``guards.check_period`` steps of every stage, and once more on the final state of every stage
(so nothing ends completed in a state they would refuse).  Imports nothing of YADE: the scene is reached
through the ``omega`` and ``utils`` handed in (YADE's ``Omega()`` and ``yade.utils`` in the engine), so the
host and the tests import this file as ``granscalp.yade_scripts.guards``.

Each check returns the first guard that trips, as ``(name, values)``, or None; the stage sequence writes
``guard.json`` and stops the process with ``contract.UNSTABLE``.

The lateral stress (shear only) has a patience: it trips once it has been off tolerance for more than
``lateral_stress_patience`` consecutive checks.  At a stage's end (:func:`lateral_stress_trips` with
``final``) it also trips when it is off tolerance and the stage had fewer than patience + 1 checks (the
final one included): a stage too short to serve the patience cannot escape it, while a normal run whose
last instant happens to be within its patience still completes.
"""

import math

#: A periodic cell's grains may spread over this many cells (their positions are not wrapped) before
#: :meth:`Guards.runaway` calls it a blow-up.
RUNAWAY_CELLS = 100.0


def lateral_stress_trips(off_streak, patience, checks, final):
    """Whether the lateral-stress guard trips.

    Parameters
    ----------
    off_streak : int
        Consecutive checks, this one included, with the lateral stress off tolerance (0: within it now).
    patience : int
        ``guards.lateral_stress_patience``: off checks allowed in a row.
    checks : int
        Lateral-stress checks in the stage so far, this one included.
    final : bool
        This is the check of the stage's final state.
    """
    if off_streak == 0:
        return False
    if off_streak > patience:
        return True
    return bool(final) and checks < patience + 1


class Guards:
    """The guards of one run.

    Parameters
    ----------
    state : run_state.GuardState
        The guards' memory (saved by checkpoints).
    thresholds : dict
        The resolved ``guards`` section of the engine's input.
    pressure : float
        Confining pressure p (Pa).
    thickness : float
        Disk thickness (m).
    dt_cap, d_min, kn : float
        The time-step cap (s), the smallest diameter (m), the normal stiffness (N/m).
    omega, utils : object
        YADE's ``Omega()`` and ``yade.utils`` (or stand-ins with the same reads).
    boundary : boundary.WallBox or cell.PeriodicCell
        The boundary: ``box()`` (m), ``wall_ids`` (none: a periodic cell), ``first_grain`` and
        ``wall_stress(forces)`` (Pa).
    """

    def __init__(self, state, thresholds, pressure, thickness, dt_cap, d_min, kn, omega, utils, boundary):
        self.state = state
        self.g = thresholds
        self.pressure = pressure
        self.thickness = thickness
        self.dt_cap, self.d_min, self.kn = dt_cap, d_min, kn
        self.O, self.utils, self.boundary = omega, utils, boundary

    def check(self, stage, forces, final=False, checks=0, repeat=False):
        """The first guard that trips now, as ``(name, values)``, or None.

        Reductions are YADE's (C++): non-finite velocities or forces show in the kinetic energy (the guard
        runs after the integrator, so a non-finite force has already made a velocity non-finite), positions
        in the spheres' extent.

        Parameters
        ----------
        stage : str
            The current stage.
        forces : list of float
            YADE's contact force (N) on each wall at this instant.
        final : bool
            The check of the stage's final state.
        checks : int
            With ``final``: guard checks the stage ran before this one.
        repeat : bool
            With ``final``: the last periodic check saw this same instant (its lateral stress is counted).
        """
        O, utils, g = self.O, self.utils, self.g
        if O.dt < float(g["min_timestep_ratio"]) * self.dt_cap:
            floor = float(g["min_timestep_ratio"]) * self.dt_cap
            return "timestep_collapsed", dict(dt=float(O.dt), dt_cap=self.dt_cap, floor=floor)
        x0, x1, y0, y1 = self.boundary.box()
        lo, hi = utils.aabbExtrema()
        extent = [float(lo[0]), float(lo[1]), float(hi[0]), float(hi[1])]
        kinetic = float(utils.kineticEnergy())
        if not all(math.isfinite(v) for v in extent + [x0, x1, y0, y1, kinetic] + forces):
            return "non_finite", dict(
                grain_extent=extent, box=[x0, x1, y0, y1], kinetic_energy=kinetic, wall_forces=forces
            )
        if not self.boundary.wall_ids:  # a cell: the runaway check here too, so a stage's end runs it
            found = self.runaway(extent, kinetic)
            if found:
                return found
        # A periodic cell (no walls) holds every grain: nothing is outside it.
        outside = max(x0 - extent[0], extent[2] - x1, y0 - extent[1], extent[3] - y1) if self.boundary.wall_ids else 0.0
        if outside > float(g["outside_tolerance"]) * self.d_min:
            limit = float(g["outside_tolerance"]) * self.d_min
            return "particle_outside", dict(body=self.farthest_outside(), distance_m=outside, limit_m=limit)
        # Energy the boundary can have supplied: the confining pressure closing the whole box, p A t (J).
        # Kinetic energy beyond it (plus the stored elastic energy) was created by the integration.
        work_bound = self.pressure * (x1 - x0) * (y1 - y0) * self.thickness
        limit = float(g["max_kinetic_ratio"])
        if kinetic > limit * work_bound:  # the elastic energy (a loop) only when it can matter
            elastic = self.elastic_energy()
            if kinetic > limit * (work_bound + elastic):
                values = dict(kinetic_J=kinetic, elastic_J=elastic, work_bound_J=work_bound, limit_ratio=limit)
                return "kinetic_energy", values
        # YADE's ratio is u_n / (2 r1 r2 / (r1 + r2)); half of it is the overlap over the pair's harmonic-mean
        # diameter, which is u_n / d for equal disks.
        max_overlap = max(0.0, float(utils.maxOverlapRatio())) / 2.0
        if max_overlap > float(g["max_overlap"]):
            return "overlap", dict(max_overlap_over_d=max_overlap, limit=float(g["max_overlap"]))
        if stage == "shear":
            return self.check_lateral_stress(forces, final, checks + (0 if repeat else 1), repeat)
        return None

    def runaway(self, extent=None, kinetic=None):
        """A periodic cell's blow-up, between the periodic checks: ``non_finite`` once the grains' extent or kinetic
        energy is not finite or the extent spans more than ``RUNAWAY_CELLS`` cells, or None.  No wall holds a grain
        in a cell, and YADE's collider can hang on grains flung across many periods before the next periodic check
        (seen: a forced blow-up stuck in step 61 for minutes), so the controller runs this at every call there
        (YADE's reductions, C++); :meth:`check` runs it too (given the extent, m, and kinetic energy, J, it read),
        so the check of a stage's final state does."""
        x0, x1, y0, y1 = self.boundary.box()
        if extent is None:
            lo, hi = self.utils.aabbExtrema()
            extent = [float(lo[0]), float(lo[1]), float(hi[0]), float(hi[1])]
            kinetic = float(self.utils.kineticEnergy())
        finite = all(math.isfinite(v) for v in extent + [kinetic])
        if finite and max((extent[2] - extent[0]) / (x1 - x0), (extent[3] - extent[1]) / (y1 - y0)) <= RUNAWAY_CELLS:
            return None
        return "non_finite", dict(grain_extent=extent, box=[x0, x1, y0, y1], kinetic_energy=kinetic)

    def check_lateral_stress(self, forces, final, checks, repeat):
        """The lateral-stress guard (shear): |sxx / p - 1| within ``lateral_stress_tolerance``, with patience."""
        g, st = self.g, self.state
        sxx = self.boundary.wall_stress(forces)[0]
        off = abs(sxx / self.pressure - 1.0) > float(g["lateral_stress_tolerance"])
        if not repeat:
            st.lateral_off = st.lateral_off + 1 if off else 0
        streak = st.lateral_off if off else 0
        if lateral_stress_trips(streak, int(g["lateral_stress_patience"]), checks, final):
            return "lateral_stress", dict(
                lateral_stress_Pa=sxx,
                confining_pressure_Pa=self.pressure,
                checks_off=streak,
                checks_in_stage=checks,
                tolerance=float(g["lateral_stress_tolerance"]),
            )
        return None

    def elastic_energy(self):
        """Elastic energy stored in the contacts' normal springs, sum fn^2 / (2 kn) (J)."""
        total = 0.0
        for i in self.O.interactions:
            if i.isReal:
                fn = i.phys.normalForce.norm()
                total += 0.5 * fn * fn / self.kn
        return float(total)

    def farthest_outside(self):
        """Id of the grain farthest outside the box (the first non-finite one if any)."""
        x0, x1, y0, y1 = self.boundary.box()
        worst, body = -1.0, -1
        bodies = self.O.bodies
        for bid in range(self.boundary.first_grain, len(bodies)):
            pos, r = bodies[bid].state.pos, bodies[bid].shape.radius
            out = max(x0 - (pos[0] - r), (pos[0] + r) - x1, y0 - (pos[1] - r), (pos[1] + r) - y1)
            if not math.isfinite(out) or out > worst:
                worst, body = out, bid
                if not math.isfinite(out):
                    break
        return body
