"""The boundary: four walls around the disks and their control (YADE).

``WallBox`` builds the walls, fixes or frees them, reads YADE's contact force on each, turns forces into the
boundary stress, holds a wall force (the servo: one ForceEngine per wall, set by the controller) and drives
the top and bottom walls at a velocity.  It is the one place that knows what the boundary is: another
boundary (absorbing walls, a periodic cell) offers the same interface:

- ``box()``: the extent x0, x1, y0, y1 (m);
- ``wall_forces()``: YADE's contact force on each wall (N), read before the controller changes them;
- ``wall_stress(forces)``: sxx, syy (Pa, compression positive);
- ``confine(vertical_too)``: hold the confining pressure on the lateral (and the vertical) walls;
- ``drive(strain_rate)``: compress along y at a constant axial strain rate (1/s), the lateral stress held;
- ``axial_strain()``: the axial strain since ``drive`` started;
- ``fix()``, ``free()``: blocked or servo-controlled walls;
- ``contact_stress()``: the contacts' stress sxx, syy, sxy (Pa, compression positive);
- ``first_grain``, ``wall_ids``: the bodies that are grains (ids from it on) and those that are walls;
- ``branch_shift(interaction)``, ``wrap(pos)``: a contact's shift to the image body 2 touches, and a position
  brought into the boundary (zero and the identity for walls; see ``cell.PeriodicCell``).
"""

from yade import utils
from yade.minieigenHP import Vector3

WALL_LEFT, WALL_RIGHT, WALL_BOTTOM, WALL_TOP = 0, 1, 2, 3
WALLS = (WALL_LEFT, WALL_RIGHT, WALL_BOTTOM, WALL_TOP)
#: Each wall and the axis it moves along.
WALL_AXES = ((WALL_LEFT, 0), (WALL_RIGHT, 0), (WALL_BOTTOM, 1), (WALL_TOP, 1))


def contact_force(phys):
    """The force a contact law applied on body 2 (N): YADE's ``normalForce`` already holds the viscous part
    (the FrictVisco law stores kn un n - normalViscous), so it is normal + shear, nothing added."""
    return phys.normalForce + phys.shearForce


def grain_stress(volume):
    """YADE's ``getStress`` over ``volume`` (m^3: W H t) as sxx, syy, sxy (Pa, compression positive): the sum of
    (normalForce + shearForce) (x) (x1 - x2) over every interaction in C++ (a periodic cell's branch vectors
    shifted to the image body 2 touches; a wall's position as its centre)."""
    g = utils.getStress(volume)
    return -float(g[0, 0]), -float(g[1, 1]), -0.5 * float(g[0, 1] + g[1, 0])


def boundary_stress(f, width, height, thickness):
    """Boundary stresses sxx, syy (Pa, compression positive) from the forces ``f`` (N) on the left, right, bottom
    and top of a ``width`` x ``height`` box (m) of ``thickness`` (m)."""
    sxx = 0.5 * (f[WALL_LEFT] * -1.0 + f[WALL_RIGHT]) / (height * thickness)
    syy = 0.5 * (f[WALL_BOTTOM] * -1.0 + f[WALL_TOP]) / (width * thickness)
    return sxx, syy


class WallBox:
    """Four walls, force-controlled at the confining pressure or driven.

    Parameters
    ----------
    state : run_state.BoundaryState
        Applied forces and the reference height (saved by checkpoints).
    omega : yade.wrapper.Omega
        The scene.
    pressure : float
        Confining pressure p (Pa).
    thickness : float
        Disk thickness (m): stresses are forces over wall length x thickness.
    gravity : bool
        The scene has gravity: the bottom wall is the floor (fixed) and the top wall alone measures syy.
    """

    #: Id of the first grain (the walls are 0 to 3).
    first_grain = len(WALLS)
    #: Bodies that are walls.
    wall_ids = WALLS

    def __init__(self, state, omega, pressure, thickness, gravity):
        self.state = state
        self.O = omega
        self.pressure = pressure
        self.thickness = thickness
        self.gravity = gravity
        self.wall_force = {}
        self.step_forces = None  # (step, forces): the contact forces of a step whose applied forces changed after

    # ----------------------------------------------------------------- walls
    def build(self, box, material):
        """Append the four walls (ids 0 to 3) at the box ``(x0, x1, y0, y1)`` (m), of material id ``material``."""
        x0, x1, y0, y1 = box
        walls = [
            utils.wall(x0, axis=0, sense=1, material=material),
            utils.wall(x1, axis=0, sense=-1, material=material),
            utils.wall(y0, axis=1, sense=1, material=material),
            utils.wall(y1, axis=1, sense=-1, material=material),
        ]
        wall_ids = self.O.bodies.append(walls)
        assert wall_ids == list(WALLS)

    def set_mass(self, wall_mass):
        """Make the walls dynamic bodies of mass ``wall_mass`` (kg), undamped and weightless."""
        for wid in WALLS:
            w = self.O.bodies[wid]
            w.dynamic = True
            w.state.mass = wall_mass
            w.state.inertia = Vector3(1.0, 1.0, 1.0)
            w.state.isDamped = False  # global damping, if any, acts on the grains only
            w.mask = 1 | 2  # interacts with the grains, has no weight

    def attach(self, engines, reset=True):
        """Take the walls' ForceEngines from ``engines`` (one per wall); ``reset``: no force applied yet."""
        self.wall_force = dict((e.ids[0], e) for e in engines if type(e).__name__ == "ForceEngine")
        if reset:
            self.state.applied = [(0.0, 0.0)] * 4

    def fix(self):
        """Block every wall, at rest."""
        for wid in WALLS:
            self.O.bodies[wid].state.blockedDOFs = "xyzXYZ"
            self.O.bodies[wid].state.vel = Vector3(0, 0, 0)

    def free(self):
        """Free the walls to move along their normal; under gravity the bottom wall stays fixed (it is the floor)."""
        for wid, dofs in ((WALL_LEFT, "yzXYZ"), (WALL_RIGHT, "yzXYZ"), (WALL_BOTTOM, "xzXYZ"), (WALL_TOP, "xzXYZ")):
            self.O.bodies[wid].state.blockedDOFs = "xyzXYZ" if (wid == WALL_BOTTOM and self.gravity) else dofs

    # ----------------------------------------------------------------- measures
    def box(self):
        """The walls' positions x0, x1, y0, y1 (m)."""
        bodies = self.O.bodies
        x0 = bodies[WALL_LEFT].state.pos[0]
        x1 = bodies[WALL_RIGHT].state.pos[0]
        y0 = bodies[WALL_BOTTOM].state.pos[1]
        y1 = bodies[WALL_TOP].state.pos[1]
        return x0, x1, y0, y1

    def wall_forces(self):
        """YADE's contact force (N) on each wall along its axis: its force container less the applied force.

        Read before the controller changes the applied forces, so both belong to the step just done.  Where the
        drive read them at this step (or, the run paused, at the last one) and then changed the applied forces,
        its reading stands (:meth:`step_wall_forces`).
        """
        kept = self.step_forces
        if kept is not None and self.O.iter - kept[0] <= 1:
            return list(kept[1])
        return self.read_wall_forces()

    def step_wall_forces(self):
        """The contact forces (N) of the step just done, read now and kept for every reader of this step (the
        drive changes the applied forces after reading them, every step)."""
        forces = self.read_wall_forces()
        self.step_forces = (self.O.iter, forces)
        return list(forces)

    def read_wall_forces(self):
        """YADE's force container on each wall along its axis, less the applied force (N)."""
        forces = [0.0, 0.0, 0.0, 0.0]
        applied = self.state.applied
        for wid, axis in WALL_AXES:
            forces[wid] = float(self.O.forces.f(wid, sync=True)[axis] - applied[wid][axis])
        return forces

    def wall_stress(self, f):
        """Boundary stresses sxx, syy (Pa, compression positive) from the wall forces ``f`` (N)."""
        x0, x1, y0, y1 = self.box()
        width, height = x1 - x0, y1 - y0
        sxx, syy = boundary_stress(f, width, height, self.thickness)
        if self.gravity:
            # Under gravity the bottom wall carries the weight too: the top wall alone measures p.
            syy = f[WALL_TOP] / (width * self.thickness)
        return sxx, syy

    def contact_stress(self):
        """Contact stress over all contacts (Pa, compression positive), as ``granscalp.reduce`` defines it.

        :func:`grain_stress` takes a wall's position as its centre; for grain-wall contacts the lever is then
        moved from the wall's position to the contact point, over the few wall contacts only.
        """
        O = self.O
        x0, x1, y0, y1 = self.box()
        volume = (x1 - x0) * (y1 - y0) * self.thickness
        sxx, syy, sxy = grain_stress(volume)
        cxx = cyy = cxy = 0.0
        for wid in WALLS:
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

    def branch_shift(self, interaction):
        """No images between walls: body 2 is where it is (m)."""
        return Vector3(0.0, 0.0, 0.0)

    def wrap(self, pos):
        """Positions are in the box already (m)."""
        return pos

    def axial_strain(self):
        """Axial strain (compression positive) since :meth:`drive` set the reference height."""
        x0, x1, y0, y1 = self.box()
        return (self.state.height0 - (y1 - y0)) / self.state.height0

    # ----------------------------------------------------------------- control
    def set_wall_force(self, wid, force):
        """Apply ``force`` (N, x and y) on wall ``wid`` from the next step on."""
        self.state.applied[wid] = force
        self.wall_force[wid].force = Vector3(force[0], force[1], 0.0)

    def confine(self, vertical_too):
        """Hold p on the lateral walls (and, ``vertical_too``, on the top and bottom ones) for the box now."""
        x0, x1, y0, y1 = self.box()
        fx = self.pressure * self.thickness * (y1 - y0)
        self.set_wall_force(WALL_LEFT, (fx, 0.0))
        self.set_wall_force(WALL_RIGHT, (-fx, 0.0))
        if vertical_too:
            fy = self.pressure * self.thickness * (x1 - x0)
            self.set_wall_force(WALL_BOTTOM, (0.0, fy))
            self.set_wall_force(WALL_TOP, (0.0, -fy))

    def drive(self, strain_rate):
        """Start the axial drive at ``strain_rate`` (1/s): the reference height is the box's now; the walls are
        freed, the top and bottom ones unloaded, blocked and moved toward each other at +-v/2 (v = rate x
        height, m/s), the lateral ones confined.  Returns v (m/s)."""
        x0, x1, y0, y1 = self.box()
        self.state.height0 = y1 - y0
        velocity = strain_rate * self.state.height0
        self.free()
        for wid, sign in ((WALL_BOTTOM, 1.0), (WALL_TOP, -1.0)):
            w = self.O.bodies[wid]
            self.set_wall_force(wid, (0.0, 0.0))
            w.state.blockedDOFs = "xyzXYZ"
            w.state.vel = Vector3(0, sign * 0.5 * velocity, 0)
        self.confine(vertical_too=False)
        return velocity
