"""What a run holds in memory at its peak, from measured runs, and the Slurm memory request that covers it.

A Slurm task is one run (``granscalp run-one``): the host process starts the engine, waits for it, then reads the
run's snapshots, reduces them and writes ``result.h5``.  Its peak is the larger of

- the host waiting (its own base: the host fit's intercept) plus the engine's peak, and
- the host finalizing, linear in the contacts of the run's snapshots.

The engine's peak resident memory is linear in the disks N, with a slope per extra OpenMP thread and one for the
run that makes its packing (placement and compaction)::

    engine_MB = a + N (b + c [threads - 1] + m [makes its packing])

Both are least-squares fits to measured runs (``memory.json``: ``peak_rss_bytes`` of the runs' ``engine.json`` and
the host's finalization probe of ``benchmarks.scaling``, BENCHMARKS.md "Memory and files").  A term is fitted only
when the points vary in its factor (threads, making the packing).  The request is the task's predicted peak times
``MARGIN``, rounded up to ``ROUND_MIB``.

Units: MB are 10^6 bytes (as ``peak_rss_bytes / 1e6``); the coefficients are MB, MB a disk and MB a contact.  Slurm's
``--mem=...M`` counts MiB (2^20 bytes), so the request is converted.
"""

from __future__ import annotations

import json
import math
from importlib import resources

import numpy as np

#: What multiplies N in the engine fit's terms beyond ``per_disk``, as functions of (threads, makes its packing): a
#: term is fitted only when the points vary in its factor (``per_disk`` when they vary in N).
FACTORS = {
    "per_disk_thread": lambda threads, makes: float(threads - 1),
    "per_disk_making": lambda threads, makes: float(makes),
}
#: Contacts a disk in a snapshot, at most: a frictionless jammed 2D packing has z = 4 (two contacts a disk); a
#: frictional one fewer.  Measured 1.0-1.8 in the scaling benchmark's snapshots (walls' contacts included).
CONTACTS_PER_DISK = 2.0
#: The request over the predicted peak: the fits' largest residual is a few %; the rest is room for what was not
#: measured (other gradings, builds, allocators).
MARGIN = 1.5
#: The request is rounded up to a multiple of this (MiB, Slurm's M).
ROUND_MIB = 256
MIB = 2**20


def load() -> dict:
    """The measured points shipped with the package (``memory.json``), with the two fits."""
    data = json.loads(resources.files("granscalp").joinpath("memory.json").read_text())
    return {**data, "engine_fit": fit_engine(data["engine"]), "host_fit": fit_host(data["host"])}


def _lstsq(x: np.ndarray, y: np.ndarray, names: list[str], what: str) -> dict:
    """Least squares of ``y`` (MB) on the columns of ``x``, named ``names``: the coefficients and the largest
    relative residual; ValueError if the points cannot fit them (too few, or not independent)."""
    if len(y) <= x.shape[1]:
        raise ValueError(f"memory fit of the {what}: expected more points than its {x.shape[1]} terms, got {len(y)}")
    coef, _, rank, _ = np.linalg.lstsq(x, y, rcond=None)
    if rank < x.shape[1]:
        raise ValueError(f"memory fit of the {what}: expected points varying independently in {names}, rank {rank}")
    relative = (y - x @ coef) / y
    return {"coefficients": dict(zip(names, map(float, coef))), "max_relative_residual": float(abs(relative).max())}


def _engine_row(terms: list[str], n_particles: int, threads: int, makes_packing: bool) -> list[float]:
    """The engine fit's regressors of one run: 1, then N times each term's factor (1 for ``per_disk``)."""
    factors = [1.0 if t == "per_disk" else FACTORS[t](threads, makes_packing) for t in terms]
    return [1.0] + [float(n_particles) * f for f in factors]


def fit_engine(points: list[dict]) -> dict:
    """Least squares of the engine's peak (MB) on the terms whose factor the points vary in (:data:`FACTORS`).

    ``points``: dicts with ``n_particles``, ``threads``, ``makes_packing`` and ``peak_MB``.  Returns the
    coefficients (``base`` MB, then MB a disk per term) and the largest relative residual.
    """
    args = [(p["n_particles"], p["threads"], p["makes_packing"]) for p in points]
    terms = ["per_disk"] if len({a[0] for a in args}) >= 2 else []
    terms += [t for t, f in FACTORS.items() if len({f(*a[1:]) for a in args}) >= 2]
    x = np.array([_engine_row(terms, *a) for a in args]).reshape(len(args), len(terms) + 1)
    return _lstsq(x, np.array([p["peak_MB"] for p in points], dtype=float), ["base", *terms], "engine")


def fit_host(points: list[dict]) -> dict:
    """Least squares of the host's finalization peak (MB) on the contacts of the snapshots it reads.

    ``points``: dicts with ``contacts`` and ``peak_MB``.  Returns the coefficients (``base`` MB, ``per_contact``
    MB a contact) and the largest relative residual.
    """
    x = np.array([[1.0, float(p["contacts"])] for p in points]).reshape(len(points), 2)
    return _lstsq(x, np.array([p["peak_MB"] for p in points], dtype=float), ["base", "per_contact"], "host")


def engine_MB(model: dict, n_particles: int, threads: int, makes_packing: bool) -> float:
    """The engine's predicted peak resident memory (MB)."""
    coef = model["engine_fit"]["coefficients"]
    terms = [t for t in coef if t != "base"]
    return sum(c * v for c, v in zip(coef.values(), _engine_row(terms, n_particles, threads, makes_packing)))


def snapshots(params: dict) -> int:
    """The snapshots a run exports, at most: one every ``loading.export_interval`` of strain, the compacted one
    and the last."""
    loading = params["loading"]
    return int(math.floor(loading["axial_strain"] / loading["export_interval"] + 1e-9)) + 2


def host_MB(model: dict, contacts: float) -> float:
    """The host's predicted peak (MB) finalizing a run whose snapshots hold ``contacts`` in all."""
    coef = model["host_fit"]["coefficients"]
    return coef["base"] + coef["per_contact"] * contacts


def task_MB(model: dict, params: dict, n_particles: int, makes_packing: bool) -> dict:
    """A run's predicted peaks (MB): its engine's, its host's finalization and the task's (the larger of the host's
    base plus the engine and the finalization)."""
    engine = engine_MB(model, n_particles, int(params["engine"]["threads"]), makes_packing)
    final = host_MB(model, CONTACTS_PER_DISK * n_particles * snapshots(params))
    base = model["host_fit"]["coefficients"]["base"]
    return {"engine_MB": engine, "host_MB": final, "task_MB": max(base + engine, final)}


def slurm_request(peak_MB: float) -> str:
    """The ``--mem`` of a task whose predicted peak is ``peak_MB`` (MB, 10^6 bytes): times :data:`MARGIN`, in MiB
    rounded up to :data:`ROUND_MIB` (e.g. '1536M')."""
    mib = MARGIN * peak_MB * 1e6 / MIB
    return f"{ROUND_MIB * math.ceil(mib / ROUND_MIB)}M"


def request_MB(request: str) -> float:
    """A ``--mem`` value (a number with an optional K, M, G or T suffix, Slurm's binary units; M without one) in
    MB (10^6 bytes)."""
    units = {"K": 2**10, "M": 2**20, "G": 2**30, "T": 2**40}
    suffix = request[-1].upper()
    number = float(request[:-1]) if suffix in units else float(request)
    return number * units.get(suffix, 2**20) / 1e6
