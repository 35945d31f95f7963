"""What a run will cost before it runs: shear steps from the integration, seconds from a measured rate.

The shear stage takes ``axial_strain / (strain_rate dt)`` steps, with ``strain_rate = I / (d_I sqrt(rho/p))``
and ``dt = c sqrt(m_min / kn)`` (the cap; measured to hold to 1e-4 over the accuracy study).  Its CPU time is
``N steps / R(N)``, where R, particle-steps per second per core, is read from a calibration measured on the
machine: ``granscalp calibrate`` (short shears at a few N) writes it to ``~/.cache/granscalp/calibration.json``
(or ``$GRANSCALP_CALIBRATION``).  Without one, the values measured when this version was made are used
(``granscalp/calibration.json``, package data).  R is interpolated log-log in N, constant beyond the ends.

A compaction's steps come from a fit to measured compactions (``compaction_model``: the inertial time of a mean
disk under p over the time step, times powers of N, the grading, kappa and the rest), its seconds from the
calibration's compaction rate where it has one (``granscalp calibrate`` records it), else from the shear's (a
compaction ran at 0.56-1.03x the shear's particle-step rate at 1,000-70,000 disks, README).  A packing is
priced once per campaign, and not at all when it is already made.
"""

from __future__ import annotations

import json
import math
import os
import platform
import statistics
import time
from pathlib import Path

import numpy as np

from . import compaction_model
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


#: A probe rate within this factor of the calibration's is the same kind of machine: on one machine the probe's
#: medians of three ranged 1.85-2.38e6 (quiet and with both cores busy), 0.78-1.0 of each other.
PROBE_TOLERANCE = 1.5
BOOT_ID = Path("/proc/sys/kernel/random/boot_id")
#: The machine probes (``yade_scripts/probe.py``, one thread), by the key a calibration records each one's rate
#: under: the lattice's side (side^2 disks) and its timed steps.  900 disks fit a core's cache; 16,384 do not, and
#: a machine's caches decide where the rate of a large scene falls (README, "What the probe does not see").  On the
#: VM of 2026-12-22 (1 MB of L2 a core) the lattice ran 0.67x its 900-disk rate at 16,384 disks and 0.66x at
#: 65,536: past the caches it is flat.
PROBES = {"probe_particle_steps_per_s": (30, 3000), "probe_large_particle_steps_per_s": (128, 150)}


def boot_id() -> str:
    """This boot's id (Linux; '' elsewhere): a calibration written in this boot was measured on this machine."""
    return BOOT_ID.read_text().strip() if BOOT_ID.is_file() else ""


def probe_disks(key: str) -> int:
    """The disks of the probe whose rate a calibration keeps under ``key`` (:data:`PROBES`)."""
    return PROBES[key][0] ** 2


def probe(repeats: int = 3, key: str = "probe_particle_steps_per_s") -> float:
    """This machine's rate on the fixed probe scene ``key`` of :data:`PROBES` (``yade_scripts/probe.py``, one
    thread), particle-steps per CPU second: the median of ``repeats`` runs in one engine process each."""
    from . import engine

    script = engine.SCRIPT_DIR / "probe.py"
    side, steps = PROBES[key]
    rates = [engine.run_json(script, [str(steps), str(side)])["particle_steps_per_s"] for _ in range(repeats)]
    return float(statistics.median(rates))


def probes(repeats: int = 3) -> dict[str, float]:
    """This machine's rate on every probe (:func:`probe`), by its key: ~8 s at 900 disks and ~12 s at 16,384 on
    the development VM."""
    return {key: probe(repeats, key) for key in PROBES}


def probe_path() -> Path:
    """Where this boot's probe rates are kept, so that a dry run probes once a boot."""
    return Path.home() / ".cache" / "granscalp" / "probe.json"


def probe_of_this_boot() -> dict[str, float]:
    """This machine's probe rates (particle-steps/s, by :data:`PROBES` key), measured once a boot and kept in
    :func:`probe_path` (a kept file that lacks a probe is measured afresh)."""
    from .state import write_atomic

    path, boot = probe_path(), boot_id()
    if path.is_file():
        kept = json.loads(path.read_text())
        if boot and kept.get("boot_id") == boot and all(key in kept for key in PROBES):
            return {key: float(kept[key]) for key in PROBES}
    rates = probes()
    path.parent.mkdir(parents=True, exist_ok=True)
    write_atomic(path, json.dumps({"boot_id": boot, **rates}))
    return rates


def machine_check(calibration: dict) -> dict:
    """Whether ``calibration`` was measured on this machine: ``same`` (True, False, or None when it cannot be told),
    ``ratio`` (1, unless the machine is another: then this machine's 900-disk probe rate over the calibration's),
    ``ratios`` (``[disks, ratio]`` of every probe the calibration has, when the machine is another: the estimate
    divides by them, :func:`speed`; else empty) and one sentence for the dry run.

    A calibration written in this boot is this machine's.  Otherwise the probes (~20 s, once a boot) are compared
    with the rates the calibration recorded; one beyond ``PROBE_TOLERANCE`` makes it another machine's.
    """
    if calibration.get("boot_id") and calibration["boot_id"] == boot_id():
        return {"same": True, "ratio": 1.0, "ratios": [], "text": "calibration measured on this machine (this boot)"}
    reference = {key: float(calibration[key]) for key in PROBES if calibration.get(key)}
    if next(iter(PROBES)) not in reference:
        return {
            "same": None,
            "ratio": 1.0,
            "ratios": [],
            "text": "calibration without a machine probe: cannot tell whether it is this machine's; "
            "`granscalp calibrate` measures this one",
        }
    try:
        here = probe_of_this_boot()
    except EngineError as exc:  # e.g. a login node without YADE: the estimate stands, unverified
        return {
            "same": None,
            "ratio": 1.0,
            "ratios": [],
            "text": f"cannot probe this machine ({exc}); the estimate is unverified",
        }
    ratios = [[probe_disks(key), here[key] / reference[key]] for key in reference]
    said = " and ".join(f"{r:.2f}x ({n:,} disks)" for n, r in ratios)
    rates = "rates are" if len(ratios) > 1 else "rate is"
    if all(1.0 / PROBE_TOLERANCE <= r <= PROBE_TOLERANCE for _, r in ratios):
        missing = [f"{probe_disks(key):,}-disk" for key in PROBES if key not in reference]
        unseen = (
            f" (the calibration has no {' or '.join(missing)} probe, so how the rate falls with N is unchecked: "
            "`granscalp calibrate --n <your sizes>` measures this machine)"
            if missing
            else ""
        )
        return {
            "same": True,
            "ratio": 1.0,
            "ratios": [],
            "text": f"this machine's probe {rates} {said} the calibration's{unseen}",
        }
    return {
        "same": False,
        "ratio": ratios[0][1],
        "ratios": ratios,
        "text": f"FOREIGN calibration: this machine's probe {rates} {said} the calibration's machine's, so the "
        "estimate's rates are multiplied by them (log-log in N between the probes' sizes); `granscalp calibrate` "
        "measures this machine",
    }


def speed(machine: dict, n_particles: int) -> float:
    """This machine's speed over the calibration's at ``n_particles`` (:func:`machine_check`'s ``ratios``,
    log-log in N, held beyond the probes' sizes); 1 when the calibration is this machine's or cannot be told.

    Between the probes it is an interpolation, not a measurement: a machine whose rate falls at once past 900
    disks (the README's case: 0.81x at 900, 0.50x at 4,000) and stays at 0.5x reads ~0.64x at 4,000 this way."""
    points = sorted(machine.get("ratios") or [])
    if not points:
        return 1.0
    n, r = np.log([p[0] for p in points]), np.log([p[1] for p in points])
    return float(np.exp(np.interp(math.log(n_particles), n, r)))


def timestep(params: dict, diameters: np.ndarray) -> float:
    """A run's time step (s): its fixed one, or its cap c sqrt(m_min / kn) (the engine's in every run measured)."""
    sample, engine = params["sample"], params["engine"]
    m_min = float(sample["density"]) * math.pi * (float(np.min(diameters)) / 2) ** 2 * float(sample["thickness"])
    return kinematics.timestep(engine["fixed_timestep"] or engine["timestep_cap"], m_min, normal_stiffness(params))


def shear_steps(params: dict, diameters: np.ndarray) -> float:
    """Steps of the shear stage of a run (its parameters, its sampled diameters in m)."""
    sample, loading = params["sample"], params["loading"]
    rho, p = float(sample["density"]), float(loading["confining_pressure"])
    d_inertial = kinematics.inertial_diameter(diameters, loading["inertial_diameter"])
    rate_ = kinematics.strain_rate(loading["inertial_number"], d_inertial, rho, p)
    return float(loading["axial_strain"]) / (rate_ * timestep(params, diameters))


def inertial_steps(params: dict, diameters: np.ndarray) -> float:
    """t_i / dt: the inertial time of a mean disk under p, d_mean sqrt(rho / p) (s), over the run's time step."""
    rho, p = float(params["sample"]["density"]), float(params["loading"]["confining_pressure"])
    return float(np.mean(diameters)) * math.sqrt(rho / p) / timestep(params, diameters)


def compaction_facts(params: dict, diameters: np.ndarray) -> dict:
    """What the compaction's fit reads of a run (``compaction_model.facts``)."""
    return compaction_model.facts(params, diameters, inertial_steps(params, diameters))


def box_width_in_dmax(diameters: np.ndarray, aspect_ratio: float = 1.0) -> float:
    """Width of the compacted sample in largest diameters (estimate: its area at 0.84 solid fraction)."""
    area = float(np.sum(np.pi * diameters**2 / 4)) / COMPACTED_SOLID_FRACTION
    return math.sqrt(area / aspect_ratio) / float(diameters.max())


def rate(n_particles: int, calibration: dict, key: str = "particle_steps_per_s") -> float:
    """Particle-steps per second per core at ``n_particles`` (log-log interpolation of the calibration's ``key``:
    the shear's rate, or a compaction's)."""
    points = sorted((c["n_particles"], c[key]) for c in calibration["points"])
    n, r = np.log([p[0] for p in points]), np.log([p[1] for p in points])
    return float(np.exp(np.interp(math.log(n_particles), n, r)))


def shear_core_hours(params: dict, diameters: np.ndarray, calibration: dict, speed: float = 1.0) -> float:
    """Estimated core-hours of a run's shear stage, on a machine ``speed`` times the calibration's."""
    n = len(diameters)
    return n * shear_steps(params, diameters) / (speed * rate(n, calibration)) / 3600.0


def compaction_rate(n_particles: int, calibration: dict) -> float:
    """Particle-steps per second per core of a compaction at ``n_particles``: the calibration's compaction rates
    where every point has one, else its shear rates (:func:`rate`)."""
    key = "compaction_particle_steps_per_s"
    if all(key in p for p in calibration["points"]):
        return rate(n_particles, calibration, key)
    return rate(n_particles, calibration)


def compaction_steps(params: dict, diameters: np.ndarray, model: dict | None = None) -> float:
    """Estimated steps of a run's compaction (``compaction_model``; the shipped fit unless ``model``)."""
    model = model or compaction_model.load()
    return compaction_model.predict(model, compaction_facts(params, diameters))


def compaction_core_hours(n_particles: int, steps: float, calibration: dict, speed: float = 1.0) -> float:
    """Estimated core-hours of a compaction of ``steps`` steps (:func:`compaction_steps`) at ``n_particles``, on a
    machine ``speed`` times the calibration's."""
    return n_particles * steps / (speed * compaction_rate(n_particles, calibration)) / 3600.0


def measured_point(engine_info: dict, n_particles: int) -> dict:
    """A calibration point from a finished run's ``engine.json`` (shear, and compaction when the run made it)."""
    point = {
        "n_particles": n_particles,
        "particle_steps_per_s": n_particles * engine_info["shear_steps"] / engine_info["timings"]["shear_s"],
    }
    prep = engine_info.get("preparation", {})
    if prep.get("compaction_steps") and prep.get("compaction_s"):
        point["compaction_particle_steps_per_s"] = n_particles * prep["compaction_steps"] / prep["compaction_s"]
    return point


def write_calibration(points: list[dict]) -> Path:
    """Write a calibration (the measured points, the machine, the date, this boot's id and the machine probes'
    rates, measured now) atomically; return its path."""
    from .state import write_atomic

    path = calibration_path()
    path.parent.mkdir(parents=True, exist_ok=True)
    data = {"machine": platform.node(), "measured": time.strftime("%Y-%m-%d %H:%M"), "points": points}
    data.update(boot_id=boot_id(), **probes())
    write_atomic(path, json.dumps(data, indent=1))
    return path


#: The calibration's compaction: the walls at p to 1 % as always, the grains let rest at an unbalanced-force ratio of
#: 0.05, not 0.01 (as ``benchmarks.scaling`` does from 30,000 disks): a timing needs a packing at p, not one at rest.
#: Measured with the defaults (1,000 and 4,000 disks): the compaction was 94 % of ``granscalp calibrate``'s time; to
#: 0.05 it takes 19,011 and 27,011 steps instead of 34,511 and 54,511, and the rates differ by -1.0 % and -2.6 %.
CALIBRATION_COMPACTION = {"max_steps": 20_000_000, "unbalanced_force": 0.05}


def calibrate(sizes: list[int], size_span: float, folder: Path) -> list[dict]:
    """Measure particle-steps/s of a short shear (0.5 % strain) at each N, one run at a time, in ``folder``."""
    from . import execute

    raw = {
        "campaign": {"name": "calibration"},
        "sample": {"n_particles": sizes[0], "size_span": size_span},
        "loading": {"axial_strain": 0.005, "export_interval": 0.0025, "steady_state_start": 0.002},
        "compaction": dict(CALIBRATION_COMPACTION),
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
