"""The absorbing walls' force law, one step at a time (standard library only; ``drive`` applies it in YADE).

Each wall is described along its inward normal: ``inward`` velocities and displacements point into the sample,
its ``load`` (N, compression positive) pushes it outward, and the force returned is what its ForceEngine applies
inward from the next step on.

- A driven wall is tied to the drive by a Kelvin-Voigt element: a dashpot C (w_drive - w) toward the drive's
  velocity and a spring K (u_target - u) toward its position, K = C / tau.  The spring carries the load (the wall
  sits behind the drive by L / K, ~1e-3 of the box), so the wall's mean rate is the drive's; at the wave's
  frequencies w the spring is small against the dashpot (K / (w C) = 1 / (w tau)), so the wave meets the
  impedance C.  (Two designs that failed, measured: moving the wall at w_drive + (L - L_mean) / C outright is
  unstable within steps, the contacts' dashpots answering the wall's velocity; pushing it by the load's running
  mean L_mean plus the dashpot makes it run slow while the load rises (by tau dL/dt / C, up to 4x before the
  peak), and adding the spring to that makes the delayed L_mean a positive feedback: the whole sample breathed,
  unloading fully every ~8 tau.)
- A lateral wall is pushed by the confining force p H t plus a dashpot C (v - v_mean) on its outward velocity's
  deviation from its running mean, less that dashpot force's own running mean, so that a drifting velocity does
  not bias the confining pressure.
"""


def running_mean(mean, value, alpha):
    """One step of an exponential running mean: ``mean + alpha (value - mean)`` (alpha = dt / tau, at most 1)."""
    return mean + alpha * (value - mean)


def driven_force(dashpot, spring, drive_velocity, velocity, lag):
    """Inward force (N) on a driven wall: ``dashpot`` (N s/m) x (``drive_velocity`` - ``velocity``, m/s, inward) +
    ``spring`` (N/m) x ``lag`` (the drive's position less the wall's, m, inward)."""
    return dashpot * (drive_velocity - velocity) + spring * lag


def lateral_force(confining, dashpot_force, mean_dashpot_force):
    """Inward force (N) on a lateral wall: the ``confining`` force p H t (N) plus the dashpot's force C (v - v_mean)
    (N, ``dashpot_force``) less its running mean (N)."""
    return confining + dashpot_force - mean_dashpot_force


def stability(dashpot, dt, wall_mass):
    """C dt / m of an explicit dashpot ``dashpot`` (N s/m) on a wall of mass ``wall_mass`` (kg) at time step ``dt``
    (s): the velocity's deviation is multiplied by 1 - C dt / m each step, stable below 2, without overshoot
    below 1."""
    return dashpot * dt / wall_mass
