"""The shear's kinematics, one definition for the engine and the host (numpy only).

* the diameter the inertial number is defined on (number mean, area-weighted mean sum d^3 / sum d^2, or d_max);
* the strain rate of an inertial number, I = strain_rate d sqrt(rho / p), and its inverse;
* the time step c sqrt(m_min / kn) of a time-step factor c.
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
