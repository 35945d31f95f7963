"""The shear's drive: how the walls start, and dashpots that absorb the sample's wave at the walls (YADE).

The paper's walls start at full speed at once (``loading.start: impulsive``): the driven walls hit the sample
with a velocity jump, and the wave it starts rings between them, weakly damped (its amplitude grows with the
sample's size).  This part offers, for the shear only:

- ``start: ramp``: the driven walls' speed ramps as (1 - cos(pi t / T_r)) / 2 over ``ramp_periods`` fundamental
  periods T = 2 H / c, so that the drive has little content at the sample's frequencies, or longer, so that the
  stress of accelerating the grains to the affine field, M v pi / (16 W t T_r), stays below
  ``ramp_inertial_stress`` p (a stiff, large sample: its period is short against the time its accelerating mass
  needs; README);
- ``start: affine``: full speed at once, with every grain given the affine velocity of the axial drive
  (v_y = -rate (y - y_mid)), so that no velocity jump meets the grains;
- ``absorber``: a Lysmer-Kuhlemeyer dashpot C = factor x Z x wall length x thickness (Z = rho c, the sample's
  impedance) at each wall, on its *fluctuation* only (``absorber``: the force law).  A driven wall is freed along
  its axis and tied to the drive by a dashpot C toward the drive's velocity and a spring C / tau toward its
  position (tau = ``absorber_memory`` periods): the wave meets the impedance C, the mean rate is the drive's.  A
  lateral wall's force p H t is corrected by -C (v - v_mean), its outward velocity's deviation from its running
  mean, less that correction's own running mean (so that a drifting velocity does not bias the confining
  pressure).  The mean load on the walls is the paper's, and no force acts on the grains but through the walls.
  The walls' mass (one layer of grains) makes the dashpots explicit forces, stable for C dt / m_wall < 2 (~0.1
  here; checked at the first step), and is small against C at the wave's frequencies (m_wall w / C ~ pi d / H).

The wave speed is the affine estimate from the contacts at the start of the shear (``kinematics.network_moduli``):
c_y^2 = sum l_y^2 (kn n_y^2 + kt n_x^2) / sum m (over grain contacts: kn, kt the contact stiffnesses, l the branch
vector, n the normal; m the grains' masses), the P-wave modulus of the contact network over its density; c_x
likewise.  Z_y = rho c_y, so the top and bottom walls' dashpot is C_y = sqrt(S_y M) / H (S_y the numerator above,
M the grains' mass, H the box height) and the lateral walls' C_x = sqrt(S_x M) / W.  The estimate and the
measured period (``granscalp.reduce``) stand side by side in the results.

The ramp and the dashpots act every step, from a PyRunner of their own (``SCENE.drive.step()``) placed before
the controller; the default scene has none (nothing added to what the paper's walls need).
"""

import math

import absorber
import assembly
import kinematics
import yade
from boundary import WALL_BOTTOM, WALL_LEFT, WALL_RIGHT, WALL_TOP
from yade.minieigenHP import Vector3

O = yade.Omega()


class WallDrive:
    """The shear's start and the absorbing walls.

    Parameters
    ----------
    state : run_state.DriveState
        Its estimates and running means (saved by checkpoints).
    boundary : boundary.WallBox
        The walls.
    loading : dict
        The resolved ``loading`` section: ``start``, ``ramp_periods``, ``ramp_inertial_stress``, ``absorber``,
        ``absorber_memory``.
    pressure, thickness : float
        Confining pressure (Pa) and disk thickness (m).
    engines : list of dict
        The scene's ``shear_engines`` (``granscalp.scene.shear_engines``): the runner of :meth:`step`, or none.
    """

    def __init__(self, state, boundary, loading, pressure, thickness, engines):
        self.state = state
        self.engines = engines
        self.boundary = boundary
        self.kind = str(loading["start"])
        self.ramp_periods = float(loading["ramp_periods"])
        self.ramp_stress = loading["ramp_inertial_stress"]
        self.factor = loading["absorber"]
        self.memory = float(loading["absorber_memory"])
        self.pressure = pressure
        self.thickness = thickness

    @property
    def per_step(self):
        """Whether the drive acts every step (a ramp or dashpots)."""
        return self.kind == "ramp" or self.factor is not None

    def holds_lateral_walls(self):
        """The dashpots set the lateral walls' force every step (the controller's confinement stands aside)."""
        return self.factor is not None and self.state.drive_started

    # ----------------------------------------------------------------- start
    def start(self, velocity, strain_rate):
        """Set the drive up at the start of the shear, after ``boundary.drive`` set the driven walls at +-v/2
        (``velocity`` v, m/s, of axial ``strain_rate``, 1/s): estimates, the start's kind, the per-step runner."""
        st = self.state
        st.drive_started = True
        st.drive_t0 = float(O.time)
        st.drive_velocity = float(velocity)
        x0, x1, y0, y1 = self.boundary.box()
        if self.factor is not None:
            load = self.pressure * self.thickness * (x1 - x0)  # the compacted packing's, at rest
            st.mean_lateral_velocity = [0.0, 0.0]
            st.mean_lateral_dashpot = [0.0, 0.0]
            # Freed, the driven walls must carry their load from the first step, inward; the springs toward the
            # drive's positions start stretched by it (their stiffness is set with the dashpots, at the first step).
            st.start_load = load
            self.boundary.set_wall_force(WALL_BOTTOM, (0.0, load))
            self.boundary.set_wall_force(WALL_TOP, (0.0, -load))
        if self.kind == "affine":
            y_mid = 0.5 * (y0 + y1)
            for b in O.bodies:
                if b.id >= self.boundary.first_grain:
                    b.state.vel = Vector3(0.0, -strain_rate * (b.state.pos[1] - y_mid), 0.0)
        if self.kind == "ramp":
            self.set_driven(0.0)
        if self.factor is not None:
            for wid in (WALL_BOTTOM, WALL_TOP):
                O.bodies[wid].state.blockedDOFs = "xzXYZ"  # free along y: the dashpot's force moves it
        if self.per_step != bool(self.engines):
            raise RuntimeError(
                "drive: start %s, absorber %s, but the scene's shear engines are %s"
                % (self.kind, self.factor, self.engines)
            )
        if self.engines:
            engines = O.engines
            assert type(engines[-1]).__name__ == "PyRunner", "the controller is the last engine"
            O.engines = engines[:-1] + [assembly.instantiate(spec) for spec in self.engines] + [engines[-1]]

    def estimate(self):
        """The wave speeds, the fundamental period, the ramp's length and the dashpots, from the contacts of the
        shear's first step (a reused packing's contacts are detected in it)."""
        st = self.state
        x0, x1, y0, y1 = self.boundary.box()
        sx, sy, mass = network_moduli(self.boundary.first_grain)
        if sy <= 0.0 or sx <= 0.0:
            raise RuntimeError("drive: no grain contacts to estimate the wave speed from")
        wave = kinematics.affine_wave(sx, sy, mass, x1 - x0, y1 - y0)
        st.wave_speed, st.wave_period_estimate = wave["wave_speed"], wave["period"]
        if self.kind == "ramp":
            # Accelerating the grains to the affine field v_y = -rate (y - y_mid) takes, at each driven wall,
            # rho H u' / 4 = M u' / (4 W t) for a wall speed u(t) = (v / 2) (1 - cos(pi t / T_r)) / 2, at most
            # M v pi / (16 W t T_r).
            width = x1 - x0
            inertial = mass * st.drive_velocity * math.pi / (16.0 * width * self.thickness * self.pressure)
            st.ramp_time = self.ramp_periods * st.wave_period_estimate
            if self.ramp_stress is not None:
                st.ramp_time = max(st.ramp_time, inertial / float(self.ramp_stress))
            st.ramp_inertial_stress = inertial / st.ramp_time
        else:
            st.ramp_time = 0.0
        st.memory_time = self.memory * st.wave_period_estimate
        if self.factor is not None:
            f = float(self.factor)
            st.dashpots = [f * math.sqrt(sx * mass) / (x1 - x0), f * math.sqrt(sy * mass) / (y1 - y0)]
            spring = st.dashpots[1] / st.memory_time
            lag = st.start_load / spring  # the drive's positions ahead of the walls by the start load's stretch
            st.wall_targets = [float(y0) + lag, float(y1) - lag]
            wall_mass = min(float(O.bodies[w].state.mass) for w in (WALL_LEFT, WALL_RIGHT, WALL_BOTTOM, WALL_TOP))
            worst = absorber.stability(max(st.dashpots), float(O.dt), wall_mass)
            if worst > 1.0:
                raise RuntimeError(
                    "drive: loading.absorber %g makes the walls' explicit dashpots C dt / m = %.2f, above 1 "
                    "(unstable at 2); lower loading.absorber" % (f, worst)
                )

    # ----------------------------------------------------------------- every step
    def ramp(self):
        """The drive's fraction of full speed now: (1 - cos(pi t / T_r)) / 2 over the ramp, then 1."""
        st = self.state
        t = O.time - st.drive_t0
        if t >= st.ramp_time:
            return 1.0
        return 0.5 * (1.0 - math.cos(math.pi * t / st.ramp_time))

    def set_driven(self, speed):
        """The driven walls' velocities (the paper's kinematic walls): each at ``speed`` (m/s) inward."""
        bodies = O.bodies
        bodies[WALL_BOTTOM].state.vel = Vector3(0.0, speed, 0.0)
        bodies[WALL_TOP].state.vel = Vector3(0.0, -speed, 0.0)

    def step(self):
        """One step's drive: the ramp, and the dashpots on the walls' fluctuations (read from the step just done):
        forces applied from the next step on."""
        st = self.state
        st.drive_steps += 1
        if not st.wave_period_estimate:
            self.estimate()
        speed = 0.5 * st.drive_velocity * self.ramp()
        dt = float(O.dt)
        st.drive_travel += speed * dt
        if self.factor is None:
            self.set_driven(speed)
            return
        # YADE's contact forces of this step, read before the applied forces change and kept for the controller.
        self.boundary.step_wall_forces()
        alpha = min(1.0, dt / st.memory_time)
        cx, cy = st.dashpots
        spring = cy / st.memory_time
        bodies = O.bodies
        x0, x1, y0, y1 = self.boundary.box()
        targets = st.wall_targets
        targets[0] += speed * dt  # the drive's positions after this step (the walls' positions are after it too)
        targets[1] -= speed * dt
        # Inward along each driven wall's normal: the bottom's is +y, the top's -y.
        inward = (float(bodies[WALL_BOTTOM].state.vel[1]), -float(bodies[WALL_TOP].state.vel[1]))
        lags = (targets[0] - y0, y1 - targets[1])
        push = [absorber.driven_force(cy, spring, speed, inward[k], lags[k]) for k in (0, 1)]
        self.boundary.set_wall_force(WALL_BOTTOM, (0.0, push[0]))
        self.boundary.set_wall_force(WALL_TOP, (0.0, -push[1]))
        out = (-float(bodies[WALL_LEFT].state.vel[0]), float(bodies[WALL_RIGHT].state.vel[0]))
        vmean, fmean = st.mean_lateral_velocity, st.mean_lateral_dashpot
        fx = self.pressure * self.thickness * (y1 - y0)
        applied = []
        for k in (0, 1):
            vmean[k] = absorber.running_mean(vmean[k], out[k], alpha)
            dashpot = cx * (out[k] - vmean[k])
            fmean[k] = absorber.running_mean(fmean[k], dashpot, alpha)
            applied.append(absorber.lateral_force(fx, dashpot, fmean[k]))
        self.boundary.set_wall_force(WALL_LEFT, (applied[0], 0.0))
        self.boundary.set_wall_force(WALL_RIGHT, (-applied[1], 0.0))

    # ----------------------------------------------------------------- record
    def record(self, dt):
        """What the drive did, for ``engine.json`` (``dt``: the time step, s, to express times in steps)."""
        st = self.state
        if not st.drive_started:
            return None
        if not st.wave_period_estimate:
            return {"start": self.kind, "absorber": self.factor, "steps": st.drive_steps}
        return {
            "steps": st.drive_steps,
            "start": self.kind,
            "absorber": self.factor,
            "wave_speed_estimate": st.wave_speed,
            "wave_period_estimate_s": st.wave_period_estimate,
            "wave_period_estimate_steps": st.wave_period_estimate / dt,
            "ramp_time_s": st.ramp_time,
            "ramp_inertial_stress": st.ramp_inertial_stress,
            "memory_time_s": st.memory_time,
            "dashpots": st.dashpots,
            # The driven walls' positions against the drive's at the end (m, inward positive: behind the drive).
            "wall_lag_m": self.lags(),
            "drive_travel_m": st.drive_travel,
        }

    def lags(self):
        """The drive's positions less the driven walls' (m, inward: bottom, top), or None without absorber."""
        st = self.state
        if self.factor is None or not st.wall_targets:
            return None
        x0, x1, y0, y1 = self.boundary.box()
        return [st.wall_targets[0] - y0, y1 - st.wall_targets[1]]


def network_moduli(first_grain):
    """``kinematics.network_moduli`` of the grain contacts now (each contact's own kn and kt; grains are bodies
    ``first_grain`` on, between walls), and the grains' mass M (kg)."""
    rows = []
    bodies = O.bodies
    for i in O.interactions:
        if not i.isReal or i.id1 < first_grain or i.id2 < first_grain:
            continue
        n = i.geom.normal
        branch = bodies[i.id2].state.pos - bodies[i.id1].state.pos
        rows.append((float(i.phys.kn), float(i.phys.ks), float(branch[0]), float(branch[1]), float(n[0]), float(n[1])))
    mass = sum(float(b.state.mass) for b in bodies if b.id >= first_grain)
    if not rows:
        return 0.0, 0.0, mass
    kn, kt, lx, ly, nx, ny = zip(*rows)
    sx, sy = kinematics.network_moduli(kn, kt, lx, ly, nx, ny)
    return sx, sy, mass
