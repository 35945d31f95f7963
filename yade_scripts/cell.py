"""The periodic boundary: a biaxial test in YADE's periodic cell, no walls (YADE).

``PeriodicCell`` offers the interface of ``boundary.WallBox`` (see there), so the stage sequence, the guards,
the recorder and the checkpoints work unchanged:

- the disks tile an orthogonal cell W x H (in the plane; out of it the cell is ``CELL_DEPTH`` largest
  diameters deep, so that a disk never meets its own image along z);
- the cell deforms by its velocity gradient (YADE's ``homoDeform``): a change of gradient gives every grain the
  change of the affine velocity, so the shear starts without a wave;
- the stress is the contacts' (YADE's ``getStress`` over W H t, branch vectors across the cell's edge shifted by
  the image's cell: the Love-Weber sum); the "wall forces" are what that stress transmits across the cell's
  four edges, -sxx H t, sxx H t, -syy W t, syy W t (N), so the boundary stress of ``wall_stress`` is the
  contacts' stress;
- the confining pressure is held by a servo on the velocity gradient (:meth:`confine`, called by the controller
  every ``engine.control_period`` steps): a proportional-integral law on the relative stress error e = (s - p) / p,
  its gain scaled by the sample's affine stiffness (:meth:`affine_modulus`, so that one call corrects the fraction
  ``SERVO_GAIN`` of the error whatever the grains' stiffness and sizes), its rate bounded by that of inertial number
  ``SERVO_INERTIAL_NUMBER``; the axial strain rate is imposed (:meth:`drive`).

Grains are bodies 0 on (``first_grain``); there are no wall contacts.
"""

import kinematics
from boundary import WallBox, boundary_stress, grain_stress
from yade.minieigenHP import Matrix3, Vector3

#: The cell's depth out of the plane, in largest diameters.
CELL_DEPTH = 10.0
#: The servo's largest strain rate, as an inertial number (that of ``guards.max_inertial_number``'s default).
SERVO_INERTIAL_NUMBER = 0.01
#: The servo's gain: the fraction of the stress error one call corrects at the affine modulus (an affine strain of
#: the cell loads every contact at once, so the stress answers at that modulus; at 1.0 the servo chattered between
#: its bounds, measured at 200 disks).
SERVO_GAIN = 0.25
#: The servo's integral time, in time steps: its integral takes out the proportional law's lag, so that the
#: lateral stress's mean is p (measured at 200 disks, 4 % shear: 2,000 steps left it 1.4 % below p over a window
#: of 2 % strain, 250 steps 0.06 %).
SERVO_INTEGRAL_STEPS = 250.0
#: Calls of the servo between two measures of the contacts' mean modulus (a loop over the contacts in Python).
SERVO_MODULUS_CALLS = 100


def contact_modulus(omega):
    """The contacts' mean affine modulus (N m): the larger of ``kinematics.network_moduli``'s S_x, S_y over the real
    contacts, per contact (each contact's own kn and kt; its branch vector (r1 + r2) n from the geometry's radii,
    refR1 + refR2, so no image shift is needed)."""
    rows = []
    for i in omega.interactions:
        if not i.isReal:
            continue
        g, n = i.geom, i.geom.normal
        length = float(g.refR1 + g.refR2)
        nx, ny = float(n[0]), float(n[1])
        rows.append((float(i.phys.kn), float(i.phys.ks), length * nx, length * ny, nx, ny))
    if not rows:
        return 0.0
    return max(kinematics.network_moduli(*zip(*rows))) / len(rows)


class PeriodicCell:
    """A periodic cell, its stress held at the confining pressure along the servo-controlled axes.

    Parameters
    ----------
    state : run_state.BoundaryState
        The servo's integrals, its last call and the reference height (saved by checkpoints).
    omega : yade.wrapper.Omega
        The scene.
    pressure : float
        Confining pressure p (Pa).
    thickness : float
        Disk thickness (m): stresses are forces over edge length x thickness.
    max_rate : float
        The servo's largest strain rate (1/s; ``SERVO_INERTIAL_NUMBER``'s).
    control_period : int
        Steps between the servo's calls (``engine.control_period``).
    depth : float
        The cell's size out of the plane (m; ``CELL_DEPTH`` largest diameters).
    """

    #: Id of the first grain (there are no walls).
    first_grain = 0
    #: Bodies that are walls.
    wall_ids = ()

    def __init__(self, state, omega, pressure, thickness, max_rate, control_period, depth):
        self.state = state
        self.O = omega
        self.pressure = pressure
        self.thickness = thickness
        self.max_rate = max_rate
        self.control_period = control_period
        self.depth = depth
        self.stress_of_step = None  # (step, stress): the contacts' stress, read once a step

    # ----------------------------------------------------------------- the cell
    def build(self, box, material):
        """Make the scene periodic, a cell of the box ``(x0, x1, y0, y1)`` (m; x0 = y0 = 0) and ``depth`` out of
        the plane; ``material`` is None (no walls)."""
        x0, x1, y0, y1 = box
        if x0 != 0.0 or y0 != 0.0:
            raise ValueError("cell: the box must start at the origin, got (%g, %g)" % (x0, y0))
        self.O.periodic = True
        self.O.cell.setBox(x1, y1, self.depth)

    def set_mass(self, wall_mass):
        """No walls: nothing to weigh."""

    def attach(self, engines, reset=True):
        """No ForceEngines; ``reset``: the servo starts afresh.  Called on every scene (re)built or loaded: the
        stress read before it is another scene's."""
        self.stress_of_step = None
        if reset:
            self.reset_servo()

    def reset_servo(self):
        """The servo from rest: no integral, its modulus to be measured at its next call."""
        st = self.state
        st.servo_integral = [0.0, 0.0]
        st.servo_step = int(self.O.iter)
        st.servo_calls = 0
        st.servo_modulus = 0.0

    def set_gradient(self, exx, eyy):
        """The cell's velocity gradient: stretching rates ``exx``, ``eyy`` (1/s; negative: closing)."""
        self.O.cell.velGrad = Matrix3(exx, 0, 0, 0, eyy, 0, 0, 0, 0)

    def fix(self):
        """The cell at rest."""
        self.set_gradient(0.0, 0.0)

    def free(self):
        """Nothing to free: the servo moves the cell."""

    # ----------------------------------------------------------------- measures
    def box(self):
        """The cell's extent 0, W, 0, H (m)."""
        h = self.O.cell.hSize
        return 0.0, float(h[0, 0]), 0.0, float(h[1, 1])

    def branch_shift(self, interaction):
        """The shift (m) from body 2's position to the image it touches: hSize x cellDist."""
        return self.O.cell.hSize * Vector3(*[float(c) for c in interaction.cellDist])

    def wrap(self, pos):
        """A position (m) brought into the cell."""
        return self.O.cell.wrap(pos)

    def contact_stress(self):
        """The contacts' stress sxx, syy, sxy (Pa, compression positive): ``boundary.grain_stress`` over W H t, read
        once a step (the controller's wall forces, the servo, the dense series and a snapshot of the same step all
        ask for it, and the contact forces do not change between them)."""
        kept = self.stress_of_step
        if kept is None or kept[0] != self.O.iter:
            x0, x1, y0, y1 = self.box()
            kept = self.stress_of_step = (self.O.iter, grain_stress((x1 - x0) * (y1 - y0) * self.thickness))
        return kept[1]

    def wall_forces(self):
        """The forces (N) the contacts' stress transmits across the cell's edges (left, right, bottom, top)."""
        x0, x1, y0, y1 = self.box()
        sxx, syy, _ = self.contact_stress()
        t = self.thickness
        return [-sxx * (y1 - y0) * t, sxx * (y1 - y0) * t, -syy * (x1 - x0) * t, syy * (x1 - x0) * t]

    step_wall_forces = read_wall_forces = wall_forces

    def wall_stress(self, f):
        """Boundary stresses sxx, syy (Pa, compression positive) from the edge forces ``f`` (N)."""
        x0, x1, y0, y1 = self.box()
        return boundary_stress(f, x1 - x0, y1 - y0, self.thickness)

    axial_strain = WallBox.axial_strain  # the height's, as between walls

    # ----------------------------------------------------------------- control
    def affine_modulus(self):
        """The sample's affine stiffness, stress over strain (Pa): real contacts x the mean contact modulus over
        W H t.  The mean is :func:`contact_modulus`'s, measured anew every ``SERVO_MODULUS_CALLS`` calls (and at
        every call while there are no contacts yet); an affine strain of the cell loads every contact at once, so
        this is the stress's immediate answer to the servo."""
        st = self.state
        contacts = self.O.interactions.countReal()
        if st.servo_calls % SERVO_MODULUS_CALLS == 0 or st.servo_modulus == 0.0:
            st.servo_modulus = contact_modulus(self.O) if contacts else 0.0
        st.servo_calls += 1
        x0, x1, y0, y1 = self.box()
        return contacts * st.servo_modulus / ((x1 - x0) * (y1 - y0) * self.thickness)

    def servo_rate(self, axis, stress, elapsed, gain):
        """The servo's stretching rate (1/s) along ``axis`` for the contacts' ``stress`` there (Pa), of ``gain``
        (1/s per unit relative error; None: unbounded, no contacts yet), its integral advanced by ``elapsed`` (s)
        unless the rate is at its bound and the error would push it further."""
        st = self.state
        error = (stress - self.pressure) / self.pressure
        trial = st.servo_integral[axis] + error * elapsed / (SERVO_INTEGRAL_STEPS * float(self.O.dt))
        rate = self.max_rate if gain is None else gain * abs(error + trial)
        if rate < self.max_rate or error * trial < 0.0:
            st.servo_integral[axis] = trial
        if gain is None:
            return self.max_rate if error > 0.0 else -self.max_rate
        return max(-self.max_rate, min(self.max_rate, gain * (error + st.servo_integral[axis])))

    def confine(self, vertical_too):
        """Hold p along x (and, ``vertical_too``, along y) by the cell's velocity gradient."""
        st = self.state
        elapsed = (int(self.O.iter) - st.servo_step) * float(self.O.dt)
        st.servo_step = int(self.O.iter)
        sxx, syy, _ = self.contact_stress()
        modulus = self.affine_modulus()
        gain = SERVO_GAIN * self.pressure / (modulus * self.control_period * float(self.O.dt)) if modulus else None
        g = self.O.cell.velGrad
        exx = self.servo_rate(0, sxx, elapsed, gain)
        eyy = self.servo_rate(1, syy, elapsed, gain) if vertical_too else float(g[1, 1])
        self.set_gradient(exx, eyy)

    def drive(self, strain_rate):
        """Start the axial drive at ``strain_rate`` (1/s): the reference height is the cell's now; the cell closes
        along y at that rate from the next step (every grain given the affine velocity), its width servo-
        controlled from rest.  Returns the closing speed v = rate x height (m/s)."""
        x0, x1, y0, y1 = self.box()
        self.state.height0 = y1 - y0
        self.reset_servo()
        self.set_gradient(0.0, -strain_rate)
        return strain_rate * self.state.height0
