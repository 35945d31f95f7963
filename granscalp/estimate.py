"""What a run will cost before it runs: shear steps from the integration, seconds from a measured rate.

The shear stage takes ``axial_strain / (strain_rate dt)`` steps, with ``strain_rate = I / (d_I sqrt(rho/p))``
and ``dt = c sqrt(m_min / kn)`` (the cap; measured to hold to 1e-4 over the accuracy study).  Its CPU time is
``N steps / R(N)``, where R, particle-steps per second per core, is read from a calibration measured on the
machine: ``granscalp calibrate`` (short shears at a few N) writes it to ``~/.cache/granscalp/calibration.json``
(or ``$GRANSCALP_CALIBRATION``).  Without one, the values measured when this version was made are used
(``granscalp/calibration.json``, package data).  R is interpolated log-log in N, constant beyond the ends.
Compaction is not estimated (10-20 % of a run at N = 1000 here).
"""

from __future__ import annotations

import json
import math
import os
import platform
import time
from pathlib import Path

import numpy as np

from .errors import EngineError
from .grading import COMPACTED_SOLID_FRACTION
from .state import RunState
from .yade_scripts import contract, kinematics
from .yade_scripts.kinematics import normal_stiffness

DEFAULT = Path(__file__).with_name("calibration.json")


def calibration_path() -> Path:
    """Where ``granscalp calibrate`` writes and the estimate reads: $GRANSCALP_CALIBRATION or the user cache."""
    env = os.environ.get("GRANSCALP_CALIBRATION")
    return Path(env) if env else Path.home() / ".cache" / "granscalp" / "calibration.json"


def load_calibration() -> dict:
    """The machine's calibration if one was measured, else the one shipped with the package."""
    path = calibration_path()
    source = path if path.is_file() else DEFAULT
    data = json.loads(source.read_text())
    data["source"] = str(source)
    return data


def shear_steps(params: dict, diameters: np.ndarray) -> float:
    """Steps of the shear stage of a run (its parameters, its sampled diameters in m)."""
    sample, loading, engine = params["sample"], params["loading"], params["engine"]
    rho, p = float(sample["density"]), float(loading["confining_pressure"])
    d_inertial = kinematics.inertial_diameter(diameters, loading["inertial_diameter"])
    rate_ = kinematics.strain_rate(loading["inertial_number"], d_inertial, rho, p)
    m_min = rho * math.pi * (float(diameters.min()) / 2) ** 2 * float(sample["thickness"])
    dt = kinematics.timestep(engine["fixed_timestep"] or engine["timestep_cap"], m_min, normal_stiffness(params))
    return float(loading["axial_strain"]) / (rate_ * dt)


def box_width_in_dmax(diameters: np.ndarray, aspect_ratio: float = 1.0) -> float:
    """Width of the compacted sample in largest diameters (estimate: its area at 0.84 solid fraction)."""
    area = float(np.sum(np.pi * diameters**2 / 4)) / COMPACTED_SOLID_FRACTION
    return math.sqrt(area / aspect_ratio) / float(diameters.max())


def rate(n_particles: int, calibration: dict) -> float:
    """Particle-steps per second per core at ``n_particles`` (log-log interpolation of the calibration)."""
    points = sorted((c["n_particles"], c["particle_steps_per_s"]) for c in calibration["points"])
    n, r = np.log([p[0] for p in points]), np.log([p[1] for p in points])
    return float(np.exp(np.interp(math.log(n_particles), n, r)))


def shear_core_hours(params: dict, diameters: np.ndarray, calibration: dict) -> float:
    """Estimated core-hours of a run's shear stage."""
    n = len(diameters)
    return n * shear_steps(params, diameters) / rate(n, calibration) / 3600.0


def measured_point(engine_info: dict, n_particles: int) -> dict:
    """A calibration point from a finished run's ``engine.json``."""
    return {
        "n_particles": n_particles,
        "particle_steps_per_s": n_particles * engine_info["shear_steps"] / engine_info["timings"]["shear_s"],
    }


def write_calibration(points: list[dict]) -> Path:
    """Write a calibration (the measured points, the machine, the date) atomically; return its path."""
    from .state import write_atomic

    path = calibration_path()
    path.parent.mkdir(parents=True, exist_ok=True)
    data = {"machine": platform.node(), "measured": time.strftime("%Y-%m-%d %H:%M"), "points": points}
    write_atomic(path, json.dumps(data, indent=1))
    return path


def calibrate(sizes: list[int], size_span: float, folder: Path) -> list[dict]:
    """Measure particle-steps/s of a short shear (0.5 % strain) at each N, one run at a time, in ``folder``."""
    from . import execute

    raw = {
        "campaign": {"name": "calibration"},
        "sample": {"n_particles": sizes[0], "size_span": size_span},
        "loading": {"axial_strain": 0.005, "export_interval": 0.0025, "steady_state_start": 0.002},
        "compaction": {"max_steps": 20_000_000},
        "sweep": {"grid": {"sample.n_particles": list(sizes)}},
    }
    points = []
    outcome = execute.run_planned(raw, folder)
    for spec in outcome.plan.runs:
        final = outcome.state_of(spec.run_id)
        if final["status"] != RunState.COMPLETED:
            raise EngineError(f"calibration run {spec.run_id}: {final['status']} {final.get('reason', '')}")
        info = json.loads((folder / spec.run_id / contract.ENGINE_FILE).read_text())
        points.append(measured_point(info, spec.params["sample"]["n_particles"]))
    return points
