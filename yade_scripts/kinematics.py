"""The shear's kinematics, one definition for the engine and the host (numpy only).

* the diameter the inertial number is defined on (number mean, area-weighted mean sum d^3 / sum d^2, or d_max);
* the strain rate of an inertial number, I = strain_rate d sqrt(rho / p), and its inverse;
* the time step c sqrt(m_min / kn) of a time-step factor c;
* the affine wave speeds of a contact network and the fundamental period 2 H / c_y of the sample between the
  driven walls (the shear's drive and the reduction's wave band).
"""

import math

import numpy as np


def inertial_diameter(diameters, kind):
    """The diameter (m) I is defined on: ``mean``, ``area_mean`` or ``max`` of the disks' diameters (m)."""
    d = np.asarray(diameters, dtype=float)
    if kind == "mean":
        return float(d.mean())
    if kind == "area_mean":
        return float((d**3).sum() / (d**2).sum())
    if kind == "max":
        return float(d.max())
    raise ValueError("inertial_diameter: expected mean, area_mean or max, got %r" % (kind,))


def strain_rate(inertial_number, diameter, density, pressure):
    """Axial strain rate (1/s) of inertial number I on ``diameter`` (m), density (kg/m^3), pressure (Pa)."""
    return float(inertial_number) / (float(diameter) * math.sqrt(float(density) / float(pressure)))


def inertial_number(rate, diameter, density, pressure):
    """Inertial number of strain rate ``rate`` (1/s) on ``diameter`` (m): the inverse of :func:`strain_rate`."""
    return float(rate) * float(diameter) * math.sqrt(float(density) / float(pressure))


def timestep(factor, smallest_mass, kn):
    """Time step (s) c sqrt(m_min / kn) of factor c, the smallest disk's mass (kg) and kn (N/m)."""
    return float(factor) * math.sqrt(float(smallest_mass) / float(kn))


def normal_stiffness(params):
    """kn = stiffness_level p t (N/m) of a run's parameters (nested dicts): the one definition (the host writes
    it into the engine's input)."""
    return (
        params["material"]["stiffness_level"] * params["loading"]["confining_pressure"] * params["sample"]["thickness"]
    )


def uses_6d_law(effects):
    """Whether a run's effects (a dict) need YADE's CohFrict law: rolling resistance or cohesion present."""
    return effects["rolling_resistance"] is not None or effects["cohesion"] is not None


def network_moduli(kn, kt, branch_x, branch_y, nx, ny):
    """S_x = sum l_x^2 (kn n_x^2 + kt n_y^2) and S_y = sum l_y^2 (kn n_y^2 + kt n_x^2) (N m) over grain contacts of
    normal and tangential stiffness ``kn``, ``kt`` (N/m, numbers or one per contact), branch vectors l (m) and unit
    normals n: the affine P-wave moduli along x and y times the sample's volume.  An affine strain e along y moves
    a contact's ends apart by e l_y e_y: e l_y n_y along the normal, e l_y n_x across it, so its force's y
    component times l_y is e l_y^2 (kn n_y^2 + kt n_x^2)."""
    kn, kt = np.asarray(kn, dtype=float), np.asarray(kt, dtype=float)
    lx, ly = np.asarray(branch_x, dtype=float), np.asarray(branch_y, dtype=float)
    nx, ny = np.asarray(nx, dtype=float), np.asarray(ny, dtype=float)
    sx = float(np.sum(lx**2 * (kn * nx**2 + kt * ny**2)))
    sy = float(np.sum(ly**2 * (kn * ny**2 + kt * nx**2)))
    return sx, sy


def affine_wave(sx, sy, mass, width, height):
    """The affine wave speeds c_x = sqrt(S_x / M), c_y = sqrt(S_y / M) (m/s) of moduli ``sx``, ``sy`` (N m, from
    :func:`network_moduli`) and grain mass ``mass`` (kg), and the fundamental period 2 H / c_y (s) of a sample of
    ``height`` H (m) between the driven walls.  The contact network is softer than affine (non-affine
    relaxation, free lateral walls): the measured period is longer (README, issue 22)."""
    cx, cy = math.sqrt(sx / mass), math.sqrt(sy / mass)
    return {"wave_speed": [cx, cy], "period": 2.0 * float(height) / cy}


def drive_stress_per_call(stiffness_level, inertial_number, control_period, timestep_factor):
    """An upper bound on the stress change (over p) that the axial drive makes between two calls of a periodic
    cell's servo, where an affine strain loads every contact at once: kappa x strain rate x control_period x dt, with
    the sample's affine modulus at most kappa p (measured 0.6-1.0), dt = ``timestep_factor`` sqrt(m_min / kn) at most
    and d_min <= d of I, i.e. sqrt(kappa pi) I n c / 2 (kappa = kn / (p t) = ``stiffness_level``)."""
    return math.sqrt(stiffness_level * math.pi) * inertial_number * control_period * timestep_factor / 2.0
