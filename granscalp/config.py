"""Typed, validated campaign configuration read from YAML.

Every section is a frozen dataclass; each field carries a check (its metadata)
so that a bad value is reported with its key path, what was expected and what
was found, e.g. ``sample.size_span: expected a number in [0, 1), got 1.2
(configs/demo.yaml)``.  Unknown keys get a "did you mean" suggestion.  Values
are data: YAML is read with a safe loader and nothing is evaluated.
"""

from __future__ import annotations

import contextvars
import dataclasses
import difflib
import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from .errors import ConfigError
from .yade_scripts.kinematics import uses_6d_law

BUILDS = ("double", "longdouble", "float128", "mpfr150")

#: Short names accepted in ``sweep.grid`` for the PSD parameters of the paper.
ALIASES = {"s": "sample.size_span", "a": "sample.shape_a", "b": "sample.shape_b"}


# --------------------------------------------------------------------- checks
@dataclass(frozen=True)
class Number:
    """A real or integer value within bounds."""

    lo: float = -math.inf
    hi: float = math.inf
    lo_open: bool = False
    hi_open: bool = False
    integer: bool = False
    optional: bool = False

    def describe(self) -> str:
        kind = "an integer" if self.integer else "a number"
        if self.lo == -math.inf and self.hi == math.inf:
            text = kind
        elif self.hi == math.inf:
            text = f"{kind} {'>' if self.lo_open else '>='} {self.lo:g}"
        elif self.lo == -math.inf:
            text = f"{kind} {'<' if self.hi_open else '<='} {self.hi:g}"
        else:
            left = "(" if self.lo_open else "["
            right = ")" if self.hi_open else "]"
            text = f"{kind} in {left}{self.lo:g}, {self.hi:g}{right}"
        return text + (" or null" if self.optional else "")

    def __call__(self, value: Any, key: str) -> Any:
        if value is None and self.optional:
            return None
        bad = isinstance(value, bool) or not isinstance(value, (int, float))
        if not bad and self.integer and not float(value).is_integer():
            bad = True
        if not bad:
            v = float(value)
            bad = not math.isfinite(v) or (
                v < self.lo or v > self.hi or (self.lo_open and v == self.lo) or (self.hi_open and v == self.hi)
            )
        if bad:
            raise ConfigError(f"{key}: expected {self.describe()}, got {value!r}")
        return int(value) if self.integer else float(value)


@dataclass(frozen=True)
class Choice:
    """One of a fixed set of strings."""

    options: tuple[str, ...]

    def __call__(self, value: Any, key: str) -> Any:
        if value not in self.options:
            raise ConfigError(f"{key}: expected one of {', '.join(self.options)}, got {value!r}")
        return value


@dataclass(frozen=True)
class Text:
    """A non-empty string (optional: null allowed)."""

    optional: bool = False

    def __call__(self, value: Any, key: str) -> Any:
        if value is None and self.optional:
            return None
        if not isinstance(value, str) or not value.strip():
            raise ConfigError(f"{key}: expected a non-empty string, got {value!r}")
        return value


@dataclass(frozen=True)
class Pattern:
    """A string matching a regular expression (values later written into job scripts)."""

    regex: str
    optional: bool = False

    def __call__(self, value: Any, key: str) -> Any:
        if value is None and self.optional:
            return None
        if isinstance(value, bool) or not isinstance(value, (str, int)) or not re.fullmatch(self.regex, str(value)):
            raise ConfigError(f"{key}: expected a value matching {self.regex}, got {value!r}")
        return str(value)


@dataclass(frozen=True)
class Flag:
    """true or false."""

    def __call__(self, value: Any, key: str) -> Any:
        if not isinstance(value, bool):
            raise ConfigError(f"{key}: expected true or false, got {value!r}")
        return value


@dataclass(frozen=True)
class Numbers:
    """A non-empty list of numbers, each checked by ``each``."""

    each: Number

    def __call__(self, value: Any, key: str) -> Any:
        if isinstance(value, tuple):
            value = list(value)
        if not isinstance(value, list) or not value:
            raise ConfigError(f"{key}: expected a non-empty list, each {self.each.describe()}, got {value!r}")
        return [self.each(v, f"{key}[{i}]") for i, v in enumerate(value)]


@dataclass(frozen=True)
class Subset:
    """A list of distinct names from a fixed set, with some of them required."""

    options: tuple[str, ...]
    required: tuple[str, ...] = ()

    def __call__(self, value: Any, key: str) -> Any:
        if isinstance(value, tuple):
            value = list(value)
        if not isinstance(value, list) or any(v not in self.options for v in value) or len(set(value)) != len(value):
            raise ConfigError(f"{key}: expected a list of distinct names from {', '.join(self.options)}, got {value!r}")
        missing = [r for r in self.required if r not in value]
        if missing:
            raise ConfigError(
                f"{key}: expected {', '.join(missing)} in the list (the reduction needs it), got {value!r}"
            )
        return [v for v in self.options if v in value]


#: Folder that relative file names in a config are read from (the config file's own folder).
_BASE_DIR: contextvars.ContextVar[Path] = contextvars.ContextVar("config_base_dir", default=Path("."))


@dataclass(frozen=True)
class CurveFile:
    """A measured grading curve: a sieve CSV (relative to the config's folder), read and checked into plain
    data; null: the paper's beta curve."""

    def __call__(self, value: Any, key: str) -> Any:
        from . import grading

        if value is None:
            return None
        if isinstance(value, dict) and {"name", "size_m", "passing_percent"} <= set(value):
            curve = grading.MeasuredCurve(value["size_m"], value["passing_percent"], str(value["name"]))
            return curve.as_params()
        top_size = None
        if isinstance(value, dict):  # {file: sheet.csv, top_size: m}: the size 100 % passes, beyond the last sieve
            unknown = sorted(set(value) - {"file", "top_size"})
            if unknown or "file" not in value:
                raise ConfigError(f"{key}: expected a mapping of file and top_size (m), got {value!r}")
            top_size = Number(lo=0.0, lo_open=True, optional=True)(value.get("top_size"), f"{key}.top_size")
            value = value["file"]
        if not isinstance(value, str) or not value.strip():
            raise ConfigError(f"{key}: expected the path of a sieve CSV or null (the beta curve), got {value!r}")
        path = Path(value)
        if not path.is_absolute():
            path = _BASE_DIR.get() / path
        try:
            return grading.curve_params(path, top_size)
        except ConfigError as exc:
            raise ConfigError(f"{key}: {exc}") from None


def _f(default: Any, check: Any, doc: str) -> Any:
    return field(default=default, metadata={"check": check, "doc": doc})


def defaults(cls: type) -> dict[str, Any]:
    """A section's default values by field name: the one place they are stated (``defaults(Sample)["seed"]``)."""
    return {f.name: f.default for f in dataclasses.fields(cls)}


POSITIVE = Number(lo=0.0, lo_open=True)
POSITIVE_INT = Number(lo=1, integer=True)


# ------------------------------------------------------------------- sections
@dataclass(frozen=True)
class Sample:
    """The grains: grading (the PSD of eqs. 1-3 or a measured curve, and its modifications), count, density
    and initial placement."""

    n_particles: int | None = _f(
        1000, Number(lo=2, integer=True, optional=True), "number of disks (unless a box sets it); null: derived"
    )
    grading: dict | None = _f(None, CurveFile(), "sieve CSV (size, % passing by mass); null: the beta curve")
    scalp_above: float | None = _f(None, Number(lo=0.0, lo_open=True, optional=True), "scalp above this size (m)")
    scalp_below: float | None = _f(None, Number(lo=0.0, lo_open=True, optional=True), "remove fines below (m)")
    replace_from: float | None = _f(
        None,
        Number(lo=0.0, lo_open=True, optional=True),
        "scalp-and-replace: oversize mass put into [replace_from, scalp_above] (m)",
    )
    scale_factor: float = _f(1.0, Number(lo=1.0), "parallel scaling: every size divided by this")
    device_width: float | None = _f(
        None, Number(lo=0.0, lo_open=True, optional=True), "box width of a test device (m); sets the disk count"
    )
    box_width_in_dmax: float | None = _f(
        None, Number(lo=0.0, lo_open=True, optional=True), "box width in d_max (e.g. a prototype); sets the count"
    )
    min_width_ratio: float = _f(6.0, POSITIVE, "refuse a box narrower than this many d_max")
    d_max: float = _f(0.15, POSITIVE, "largest diameter of the beta curve (m)")
    size_span: float = _f(0.5, Number(lo=0.0, hi=1.0, hi_open=True), "s = (dmax-dmin)/(dmax+dmin)")
    shape_a: float = _f(1.0, POSITIVE, "beta shape parameter a")
    shape_b: float = _f(1.0, POSITIVE, "beta shape parameter b")
    n_classes: int = _f(20, POSITIVE_INT, "number of size classes N_c")
    min_class_count: int = _f(10, POSITIVE_INT, "fewest disks in a class when n_particles is derived")
    seed: int = _f(1, Number(lo=0, integer=True), "random seed of sizes and placement")
    density: float = _f(2700.0, POSITIVE, "grain density (kg/m^3)")
    thickness: float = _f(1.0, POSITIVE, "disk thickness t (m)")
    initial_solid_fraction: float = _f(0.5, Number(lo=0.0, hi=0.7, lo_open=True), "solid fraction of the placement")
    aspect_ratio: float = _f(1.0, Number(lo=0.1, hi=10.0), "initial box height / width")


@dataclass(frozen=True)
class Material:
    """Contact law: linear elastic, Coulomb friction, normal viscous damper."""

    friction: float = _f(0.4, Number(lo=0.0), "grain-grain friction coefficient during shear")
    stiffness_level: float = _f(1.0e4, POSITIVE, "kn / (p t), dimensionless")
    stiffness_ratio: float = _f(0.5, POSITIVE, "kt / kn")


OPTIONAL_NUMBER = Number(lo=0.0, optional=True)
EXPORTS = ("contacts", "bodies", "velocities", "history")


@dataclass(frozen=True)
class Effects:
    """What the scene simulates; each effect costs only when present (null: absent, a number: present).

    The defaults are the paper's scene: frictionless walls, a normal contact
    damper, and nothing else.
    """

    wall_friction: float = _f(0.0, Number(lo=0.0), "grain-wall friction coefficient (0: frictionless walls)")
    contact_damping: float | None = _f(
        0.7, Number(lo=0.0, hi=1.0, optional=True), "normal viscous damper, fraction of critical; null: none"
    )
    global_damping: float | None = _f(
        None,
        Number(lo=0.0, hi=1.0, hi_open=True, optional=True),
        "Cundall non-viscous damping of the grains (walls exempt); null: none",
    )
    gravity: float | None = _f(None, OPTIONAL_NUMBER, "gravity along -y (m/s^2); null: no gravity engine")
    rolling_resistance: float | None = _f(None, OPTIONAL_NUMBER, "rolling friction etaRoll (CohFrict law); null: none")
    cohesion: float | None = _f(None, OPTIONAL_NUMBER, "normal and shear cohesion (Pa, CohFrict law); null: none")
    energy_tracking: bool = _f(False, Flag(), "track energies in YADE (O.trackEnergy)")
    exports: list = _f(
        ("contacts", "bodies", "history"),
        Subset(EXPORTS, ("contacts", "bodies", "history")),
        "tables written: contacts, bodies, velocities (body velocities), history (the dense stress series)",
    )


@dataclass(frozen=True)
class Compaction:
    """Isotropic compaction to the confining pressure."""

    friction: float = _f(0.0, Number(lo=0.0), "grain-grain friction during compaction")
    stress_tolerance: float = _f(0.01, Number(lo=0.0, hi=1.0, lo_open=True, hi_open=True), "|sigma_wall - p| / p")
    unbalanced_force: float = _f(0.01, POSITIVE, "YADE unbalanced force ratio at rest")
    max_steps: int = _f(2_000_000, POSITIVE_INT, "give up after this many steps")
    check_period: int = _f(500, POSITIVE_INT, "steps between convergence checks")
    deposition_steps: int = _f(0, Number(lo=0, integer=True), "steps with fixed walls before compaction (0: none)")
    reuse: bool = _f(True, Flag(), "share one compacted packing between runs of equal preparation")
    method: str = _f(
        "servo",
        Choice(("servo", "growth")),
        "servo: the four walls pushed at p from the placement (the paper's); growth: the walls fixed and every disk "
        "grown by one factor until the contacts' stress is p, then scaled back to its sampled size and finished by "
        "the servo (the disks approach at the growth's rate, not the walls' speed: at 4,000 disks the overshoot falls "
        "from ~5 p to 0.11-0.16 p at kappa 1e3 and 1e4, README)",
    )
    growth_inertial_number: float = _f(
        0.03,
        Number(lo=0.0, hi=1.0, lo_open=True),
        "with method: growth, the largest growth rate, as an inertial number (0.1 overshot p by +1.1-1.5 at kappa 1e3)",
    )
    growth_gain: float = _f(
        2.0, POSITIVE, "with method: growth, the share of the stress error one call corrects in an affine packing"
    )
    growth_rest: float = _f(
        5.0, POSITIVE, "with method: growth, it ends below this multiple of unbalanced_force; the servo rests it"
    )


@dataclass(frozen=True)
class Loading:
    """Biaxial shear at constant confining stress."""

    confining_pressure: float = _f(1.0e4, POSITIVE, "p on the walls (Pa)")
    inertial_number: float = _f(1.0e-3, Number(lo=0.0, hi=1.0, lo_open=True), "I = strain_rate d sqrt(rho/p)")
    inertial_diameter: str = _f(
        "mean", Choice(("mean", "area_mean", "max")), "d of I: number-mean, area-weighted mean or largest diameter"
    )
    axial_strain: float = _f(0.3, Number(lo=0.0, hi=0.9, lo_open=True), "final axial strain")
    export_interval: float = _f(0.01, POSITIVE, "axial strain between contact exports")
    steady_state_start: float = _f(0.15, Number(lo=0.0), "axial strain where the steady window starts")
    target_ci: float | None = _f(
        None,
        Number(lo=0.0, lo_open=True, optional=True),
        "stop the shear once the 95 % half-width of (q/p)* reaches this (absolute); null: run to axial_strain",
    )
    min_independent_samples: int = _f(
        30, POSITIVE_INT, "independent samples (n / tau) the window needs before target_ci may stop a run"
    )
    start: str = _f(
        "impulsive",
        Choice(("impulsive", "ramp", "affine")),
        "how the shear starts: walls at full speed at once (the paper's), their speed ramped (1 - cos) over "
        "ramp_periods fundamental periods, or at full speed with the grains given the affine velocity field",
    )
    ramp_periods: float = _f(
        3.0, POSITIVE, "with start: ramp, the ramp's length in fundamental periods 2 H / c of the sample's wave"
    )
    ramp_inertial_stress: float | None = _f(
        None,
        Number(lo=0.0, lo_open=True, optional=True),
        "with start: ramp, a floor on the ramp's length: long enough that the stress of accelerating the sample to "
        "its affine velocity field, M v pi / (16 W t T_r), stays below this fraction of p (0.03 with ramp_periods "
        ">= 30 kept every measured start at kappa = 1e5 gentle: README); null: ramp_periods alone",
    )
    absorber: float | None = _f(
        None,
        Number(lo=0.0, hi=2.0, lo_open=True, optional=True),
        "dashpots on the walls' fluctuations, as a factor of the sample's affine impedance rho c (wall length x "
        "thickness); null: none (the paper's walls); above 2 the explicit dashpots near their stability limit",
    )
    absorber_memory: float = _f(
        2.0,
        POSITIVE,
        "tau, in estimated fundamental periods: the lateral walls' running means and the driven walls' springs "
        "(stiffness C / tau)",
    )
    boundary: str = _f(
        "walls",
        Choice(("walls", "periodic")),
        "the paper's four frictionless walls, or a periodic cell (no walls: the cell's velocity gradient imposes "
        "the axial strain rate and holds the lateral stress at p; the start is affine)",
    )


@dataclass(frozen=True)
class Engine:
    """How YADE integrates."""

    build: str = _f("double", Choice(BUILDS), "YADE precision build")
    timestep_safety: float = _f(0.5, Number(lo=0.0, hi=1.0, lo_open=True), "GlobalStiffnessTimeStepper safety")
    timestep_cap: float = _f(
        0.25, POSITIVE, "dt cap c in c sqrt(m_min / kn); 0.25: >= 28 % below the measured instability with the dashpot"
    )
    control_period: int = _f(10, POSITIVE_INT, "steps between wall-force updates")
    history_period: int = _f(
        50, POSITIVE_INT, "steps between rows of the dense series (contact and wall stresses), every stage"
    )
    threads: int = _f(1, POSITIVE_INT, "OpenMP threads per run")
    redetect_contacts: bool = _f(
        True,
        Flag(),
        "let the collider find a reloaded packing's contacts afresh (faster steps; history-free contacts only)",
    )
    fixed_timestep: float | None = _f(
        None,
        Number(lo=0.0, lo_open=True, optional=True),
        "fixed dt = c sqrt(m_min / kn) with no time stepper; null: adaptive",
    )


@dataclass(frozen=True)
class Execution:
    """Where and how many runs at a time."""

    backend: str = _f("local", Choice(("local", "slurm")), "local processes or a Slurm job array")
    jobs: int = _f(1, POSITIVE_INT, "runs at a time on the local backend")
    timeout_s: float | None = _f(None, Number(lo=0.0, lo_open=True, optional=True), "per-run wall-time limit (s)")
    max_attempts: int = _f(3, POSITIVE_INT, "starts of a run at most, counting --retry-failed retries")
    confirm_above: int = _f(200, POSITIVE_INT, "a sweep of more runs needs --yes")
    checkpoint_minutes: float | None = _f(
        30.0,
        Number(lo=0.0, lo_open=True, optional=True),
        "minutes between checkpoints of a compaction or shear (null: none)",
    )


@dataclass(frozen=True)
class Slurm:
    """Resources of the Slurm job array (one task per run)."""

    partition: str | None = _f(None, Pattern(r"[A-Za-z0-9_.,-]+", optional=True), "partition (null: default)")
    time: str = _f("24:00:00", Pattern(r"(\d+-)?\d+(:\d{1,2}){0,2}"), "wall-time limit per task")
    mem: str = _f(
        "auto",
        Pattern(r"auto|\d+[KMGT]?"),
        "memory per task (auto: the largest run's predicted peak x 1.5, granscalp.memory)",
    )
    cpus_per_task: int = _f(1, POSITIVE_INT, "CPUs per task")
    max_concurrent: int = _f(50, POSITIVE_INT, "array throttle: tasks running at once")
    job_name: str | None = _f(None, Text(optional=True), "job name (default: the campaign name)")
    signal_seconds: int = _f(
        120, POSITIVE_INT, "seconds before its time limit a task stops its run (it checkpoints and is requeued)"
    )
    max_requeues: int = _f(10, Number(lo=0, integer=True), "times a task that reached its time limit is requeued")


@dataclass(frozen=True)
class Sweep:
    """Grid (cartesian product) over dotted parameter keys, and replicates."""

    grid: dict = _f(None, None, "key -> list of values (cartesian product)")
    zip: dict = _f(None, None, "key -> list of values, varied together (equal lengths), times the grid")
    replicates: int = _f(1, POSITIVE_INT, "seeds per grid point: seed, seed+1, ...")
    target_ci: float | None = _f(
        None,
        Number(lo=0.0, lo_open=True, optional=True),
        "add seeds to a point until the 95 % half-width of its mean (q/p)* reaches this (absolute); null: none",
    )
    target_difference_ci: float | None = _f(
        None,
        Number(lo=0.0, lo_open=True, optional=True),
        "add seeds to a prototype and its variants until the 95 % half-width of each variant's (q/p)* difference "
        "reaches this (absolute; a grading campaign); null: none",
    )
    max_replicates: int = _f(
        8, Number(lo=2, integer=True), "most seeds per point that target_ci or target_difference_ci may reach"
    )


@dataclass(frozen=True)
class Accuracy:
    """The accuracy-cost study (``granscalp accuracy``): numerical knobs varied one at a time around the base.

    Each knob's list runs from the cheapest to the most accurate value and holds the base config's value
    (the reference setting).  The study's runs are the reference plus every other value of every knob, each
    with the others at the base: they become the rows of ``sweep.zip``, times ``sweep.grid``, times the seeds.
    """

    knobs: dict | None = _f(None, None, "run parameter -> values, cheapest first, most accurate last")
    tolerances: list = _f((0.02, 0.01), Numbers(POSITIVE), "95 % errors on (q/p)* the study prices (absolute)")


@dataclass(frozen=True)
class Analysis:
    """How snapshots are reduced (not part of a run's identity: changing it re-runs nothing)."""

    exclude_floating: bool = _f(False, Flag(), "leave floating particles' contacts out of the fabric")
    n_bins: int = _f(36, Number(lo=4, hi=720, integer=True), "angular bins on [0, pi) for the fits")


@dataclass(frozen=True)
class Guards:
    """Numerical guards (checked inside the engine) and refusals (checked before a run starts).

    Not part of a run's identity: tightening a guard re-runs nothing that completed.
    """

    check_period: int = _f(1000, POSITIVE_INT, "steps between guard checks")
    max_kinetic_ratio: float = _f(1.0, POSITIVE, "kinetic / (elastic + p A t) energy: p A t bounds the walls' work")
    max_overlap: float = _f(0.05, POSITIVE, "largest overlap / diameter (rigid grains)")
    outside_tolerance: float = _f(0.5, POSITIVE, "how far a disk may poke through a wall, in d_min")
    lateral_stress_tolerance: float = _f(0.25, POSITIVE, "|lateral stress / p - 1| allowed during shear")
    lateral_stress_patience: int = _f(10, POSITIVE_INT, "consecutive checks the lateral stress may be off")
    min_timestep_ratio: float = _f(1e-3, POSITIVE, "dt / dt_cap below which the time step has collapsed")
    max_mean_overlap: float = _f(0.005, POSITIVE, "refuse runs whose mean overlap ~ 1 / stiffness_level exceeds it")
    max_inertial_number: float = _f(0.01, POSITIVE, "refuse faster shear: not quasi-static, walls cannot follow")
    min_particles: int = _f(50, POSITIVE_INT, "refuse smaller samples: no representative volume")


@dataclass(frozen=True)
class Campaign:
    """Name and output folder of the campaign."""

    name: str = _f("campaign", Text(), "campaign name")
    out: str | None = _f(None, Text(optional=True), "output folder (default runs/<name>)")


#: The sections a single run is made of (resolved per run by the sweep).
RUN_SECTIONS = {
    "sample": Sample,
    "material": Material,
    "effects": Effects,
    "compaction": Compaction,
    "loading": Loading,
    "engine": Engine,
}


@dataclass(frozen=True)
class Config:
    """A whole campaign: the base run, the sweep and the execution settings."""

    campaign: Campaign
    sample: Sample
    material: Material
    effects: Effects
    compaction: Compaction
    loading: Loading
    engine: Engine
    execution: Execution
    analysis: Analysis
    guards: Guards
    slurm: Slurm
    sweep: Sweep
    accuracy: Accuracy = Accuracy()
    source: str = ""

    def base_run(self) -> dict[str, dict[str, Any]]:
        """The run parameters before the sweep, as nested plain data."""
        return {name: dataclasses.asdict(getattr(self, name)) for name in RUN_SECTIONS}


SECTIONS = {
    **RUN_SECTIONS,
    "campaign": Campaign,
    "execution": Execution,
    "analysis": Analysis,
    "guards": Guards,
    "slurm": Slurm,
    "sweep": Sweep,
    "accuracy": Accuracy,
}


# -------------------------------------------------------------------- loading
class _UniqueKeyLoader(yaml.SafeLoader):
    """Safe YAML loader that refuses duplicated mapping keys."""


def _construct_mapping(loader: yaml.SafeLoader, node: yaml.MappingNode, deep: bool = False) -> dict:
    seen: dict = {}
    for key_node, value_node in node.value:
        key = loader.construct_object(key_node, deep=deep)
        if key in seen:
            raise ConfigError(f"{key}: expected each key once, got it twice (line {key_node.start_mark.line + 1})")
        seen[key] = loader.construct_object(value_node, deep=deep)
    return seen


_UniqueKeyLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _construct_mapping)
# YAML 1.1 reads 1.0e4 (no exponent sign) as a string; accept it as a float, as YAML 1.2 does.
_UniqueKeyLoader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(
        r"""^(?:[-+]?(?:[0-9][0-9_]*)\.[0-9_]*(?:[eE][-+]?[0-9]+)?
        |[-+]?(?:[0-9][0-9_]*)(?:[eE][-+]?[0-9]+)
        |[-+]?\.[0-9_]+(?:[eE][-+]?[0-9]+)?
        |[-+]?\.(?:inf|Inf|INF)
        |\.(?:nan|NaN|NAN))$""",
        re.VERBOSE,
    ),
    list("-+0123456789."),
)


def _suggest(key: str, options: list[str]) -> str:
    match = difflib.get_close_matches(key, options, n=1)
    return f"; did you mean '{match[0]}'?" if match else f"; known keys: {', '.join(sorted(options))}"


def _build_section(cls: type, data: Any, path: str) -> Any:
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: expected a mapping of keys, got {data!r}")
    fields = {f.name: f for f in dataclasses.fields(cls)}
    for key in data:
        if key not in fields:
            raise ConfigError(f"{path}.{key}: unknown key{_suggest(str(key), list(fields))}")
    values = {}
    for name, f in fields.items():
        if name in data:
            check = f.metadata.get("check")
            values[name] = check(data[name], f"{path}.{name}") if check else data[name]
        elif f.default is dataclasses.MISSING:
            raise ConfigError(f"{path}.{name}: expected a value, got nothing (the key is required)")
    return cls(**values)


def parse_override(text: str) -> tuple[list[str], Any]:
    """Parse ``dotted.key=value`` (the value read as YAML data) from ``--set``."""
    key, sep, raw = text.partition("=")
    if not sep or not key.strip() or any(not part for part in key.strip().split(".")):
        raise ConfigError(f"--set: expected dotted.key=value, got {text!r}")
    try:
        value = yaml.load(raw, Loader=_UniqueKeyLoader) if raw.strip() else None
    except yaml.YAMLError as exc:
        raise ConfigError(f"--set {key}: expected a YAML value, got {raw!r} ({exc.__class__.__name__})") from None
    parts = key.strip().split(".")
    if parts[0] == "sweep" and len(parts) > 3 and parts[1] in ("grid", "zip"):
        parts = parts[:2] + [".".join(parts[2:])]
    return parts, value


def apply_override(raw: dict, parts: list[str], value: Any) -> None:
    """Set ``raw[parts[0]][parts[1]]... = value`` in the raw YAML mapping."""
    node = raw
    for i, part in enumerate(parts[:-1]):
        nxt = node.get(part)
        if nxt is None:
            nxt = node[part] = {}
        if not isinstance(nxt, dict):
            raise ConfigError(f"--set {'.'.join(parts)}: {'.'.join(parts[: i + 1])} is not a mapping")
        node = nxt
    node[parts[-1]] = value


def load(path: str | Path, overrides: tuple[str, ...] | list[str] = ()) -> Config:
    """Read, override and validate a campaign config.

    Parameters
    ----------
    path
        YAML file.
    overrides
        ``dotted.key=value`` strings applied before validation.

    Raises
    ------
    ConfigError
        On any invalid key or value, with the key path and the file name.
    """
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"config: expected an existing YAML file, got {str(path)!r} (no such file)")
    try:
        raw = yaml.load(path.read_text(), Loader=_UniqueKeyLoader)
    except ConfigError as exc:
        raise ConfigError(f"{exc} ({path})") from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        problem = getattr(exc, "problem", None) or exc.__class__.__name__
        raise ConfigError(f"config: expected valid YAML, got a syntax error{where}: {problem} ({path})") from None
    if raw is None:
        raw = {}
    if not isinstance(raw, dict):
        raise ConfigError(f"config: expected a mapping of sections, got {type(raw).__name__} ({path})")
    try:
        for text in overrides:
            apply_override(raw, *parse_override(text))
        return from_dict(raw, source=str(path), default_name=path.stem)
    except ConfigError as exc:
        raise ConfigError(f"{exc} ({path})") from None


def from_dict(raw: dict, source: str = "", default_name: str = "campaign") -> Config:
    """Validate a raw mapping into a :class:`Config` (see :func:`load`)."""
    for key in raw:
        if key not in SECTIONS:
            raise ConfigError(f"{key}: unknown section{_suggest(str(key), list(SECTIONS))}")
    token = _BASE_DIR.set(Path(source).parent if source else Path("."))
    try:
        return _from_dict(raw, source, default_name)
    finally:
        _BASE_DIR.reset(token)


def _from_dict(raw: dict, source: str, default_name: str) -> Config:
    raw = dict(raw)
    campaign = dict(raw.get("campaign") or {})
    campaign.setdefault("name", default_name)
    raw["campaign"] = campaign
    sections = {name: _build_section(cls, raw.get(name), name) for name, cls in SECTIONS.items()}
    sweep = sections["sweep"]
    if sweep.grid is None and sweep.zip is None:
        raise ConfigError(
            "sweep.grid: expected a mapping of parameter -> list of values, got nothing (the key is "
            "required, or sweep.zip)"
        )
    if sections["accuracy"].knobs is not None:
        if sweep.zip is not None:
            raise ConfigError("sweep.zip: expected nothing with accuracy.knobs (the knobs make the zip), got a zip")
        from .accuracy import expand_knobs  # the study's runs: the accuracy module's

        sections["accuracy"], sweep = expand_knobs(sections, sweep)
    zipped = check_sweep(sweep.zip, "zip") if sweep.zip is not None else {}
    grid = check_sweep(sweep.grid, "grid") if sweep.grid or not zipped else {}
    lengths = {len(v) for v in zipped.values()}
    if len(lengths) > 1:
        raise ConfigError(f"sweep.zip: expected lists of equal length, got lengths {sorted(lengths)}")
    rows = [tuple(map(repr, row)) for row in zip(*zipped.values())]
    for i, row in enumerate(rows):
        if row in rows[:i]:
            raise ConfigError(
                f"sweep.zip: expected distinct rows, got row {i + 1} equal to row {rows.index(row) + 1} "
                f"({', '.join(f'{k}: {v}' for k, v in zip(zipped, row))})"
            )
    for dotted in set(grid) & set(zipped):
        raise ConfigError(f"sweep.zip.{dotted}: expected a parameter not in sweep.grid, got it in both")
    sections["sweep"] = dataclasses.replace(sweep, grid=grid, zip=zipped)
    cfg = Config(**sections, source=source)
    _check_consistency(cfg)
    return cfg


def resolve_key(key: str, where: str = "grid") -> str:
    """Map a sweep key (alias or dotted path) to its dotted path, or raise."""
    dotted = ALIASES.get(key, key)
    section, _, name = dotted.partition(".")
    if section not in RUN_SECTIONS:
        options = list(ALIASES) + [f"{s}.{f.name}" for s, c in RUN_SECTIONS.items() for f in dataclasses.fields(c)]
        raise ConfigError(f"sweep.{where}.{key}: unknown parameter{_suggest(key, options)}")
    names = [f.name for f in dataclasses.fields(RUN_SECTIONS[section])]
    if name not in names:
        raise ConfigError(f"sweep.{where}.{key}: unknown parameter{_suggest(name, names)}")
    return dotted


def check_sweep(grid: Any, where: str) -> dict[str, list]:
    """Validate ``sweep.<where>``; return it keyed by dotted paths with checked values."""
    if not isinstance(grid, dict) or not grid:
        raise ConfigError(f"sweep.{where}: expected a non-empty mapping of parameter -> list of values, got {grid!r}")
    seen: dict[str, str] = {}
    normalized: dict[str, list] = {}
    for key, values in grid.items():
        dotted = resolve_key(str(key), where)
        if dotted in seen:
            raise ConfigError(f"sweep.{where}.{key}: expected each parameter once, got it also as '{seen[dotted]}'")
        seen[dotted] = str(key)
        if not isinstance(values, list) or not values:
            raise ConfigError(f"sweep.{where}.{key}: expected a non-empty list of values, got {values!r}")
        section, name = dotted.split(".")
        f = next(f for f in dataclasses.fields(RUN_SECTIONS[section]) if f.name == name)
        checked = [f.metadata["check"](value, f"sweep.{where}.{key}[{i}]") for i, value in enumerate(values)]
        if where != "zip" and len(set(map(repr, checked))) != len(checked):
            raise ConfigError(f"sweep.{where}.{key}: expected distinct values, got {values!r}")
        normalized[dotted] = checked
    return normalized


def _effect_rows(cfg: Config) -> list[dict]:
    """Every combination of effect values the sweep can produce (for cross-key checks)."""
    import itertools

    base = dataclasses.asdict(cfg.effects)
    swept = {k.split(".")[1]: v for k, v in {**cfg.sweep.grid, **cfg.sweep.zip}.items() if k.startswith("effects.")}
    rows = []
    for combo in itertools.product(*swept.values()):
        rows.append({**base, **dict(zip(swept, combo))})
    return rows or [base]


def _check_periodic(cfg: Config, grid: dict) -> None:
    """What a periodic cell cannot have: walls' starts, dashpots and friction, gravity, a deposition."""
    refused = (
        ("loading.start", "impulsive", "the cell's velocity gradient moves every grain affinely from the first step"),
        ("loading.absorber", None, "there are no walls to absorb"),
        ("compaction.deposition_steps", 0, "a deposition settles grains between fixed walls"),
        ("effects.gravity", None, "a periodic cell has no floor"),
        ("effects.wall_friction", 0.0, "there are no walls"),
        ("compaction.method", "servo", "growth holds walls fixed; the cell's compaction is its own servo"),
    )
    for key, allowed, why in refused:
        section, name = key.split(".")
        values = grid.get(key, [getattr(getattr(cfg, section), name)])
        wrong = [v for v in values if v != allowed]
        if wrong:
            expected = "null" if allowed is None else repr(allowed)
            raise ConfigError(f"{key}: expected {expected} with loading.boundary: periodic ({why}), got {wrong[0]!r}")


def _check_consistency(cfg: Config) -> None:
    loading = cfg.loading
    strains = [loading.axial_strain]
    grid = {**cfg.sweep.grid, **cfg.sweep.zip}
    strains = grid.get("loading.axial_strain", strains)
    starts = grid.get("loading.steady_state_start", [loading.steady_state_start])
    intervals = grid.get("loading.export_interval", [loading.export_interval])
    if min(strains) <= max(starts):
        raise ConfigError(
            f"loading.steady_state_start: expected a value below loading.axial_strain ({min(strains):g}), "
            f"got {max(starts):g}"
        )
    if "periodic" in grid.get("loading.boundary", [loading.boundary]):
        _check_periodic(cfg, grid)
    frictions = {**cfg.sweep.grid, **cfg.sweep.zip}.get("compaction.friction", [cfg.compaction.friction])
    absorbers = grid.get("loading.absorber", [loading.absorber])
    methods = grid.get("compaction.method", [cfg.compaction.method])
    for run in _effect_rows(cfg):
        if run["gravity"] and any(a is not None for a in absorbers):
            raise ConfigError(
                "loading.absorber: expected null with effects.gravity (under gravity the bottom wall is the fixed "
                f"floor: only the walls' drive absorbs, and it has none), got {[a for a in absorbers if a][0]!r}"
            )
        if run["gravity"] and "growth" in methods:
            raise ConfigError(
                "compaction.method: expected servo with effects.gravity (growth presses the disks isotropically "
                "between fixed walls; under gravity the floor carries the weight), got 'growth'"
            )
        if run["gravity"] and min(frictions) == 0.0:
            raise ConfigError(
                "compaction.friction: expected > 0 with effects.gravity (frictionless grains under gravity flow "
                "against force-controlled walls and never come to rest), got 0"
            )
        if uses_6d_law(run) and run["contact_damping"] is not None:
            raise ConfigError(
                "effects.contact_damping: expected null with rolling_resistance or cohesion (YADE's CohFrict law has "
                f"no viscous damper; use effects.global_damping), got {run['contact_damping']!r}"
            )
        if run["contact_damping"] in (None, 0.0) and not run["global_damping"]:
            raise ConfigError(
                "effects.global_damping: expected a damping > 0 when effects.contact_damping is null or 0 "
                f"(else nothing dissipates and no packing comes to rest), got {run['global_damping']!r}"
            )
    targeted = cfg.sweep.target_ci is not None or cfg.sweep.target_difference_ci is not None
    target_key = "sweep.target_ci" if cfg.sweep.target_ci is not None else "sweep.target_difference_ci"
    if targeted and cfg.sweep.replicates < 2:
        raise ConfigError(
            f"sweep.replicates: expected at least 2 with {target_key} (an interval needs the "
            f"seed-to-seed scatter), got {cfg.sweep.replicates}"
        )
    if targeted and cfg.sweep.max_replicates < cfg.sweep.replicates:
        raise ConfigError(
            f"sweep.max_replicates: expected at least sweep.replicates ({cfg.sweep.replicates}), "
            f"got {cfg.sweep.max_replicates}"
        )
    seeds = sorted(grid.get("sample.seed", []))
    per_point = cfg.sweep.max_replicates if targeted else cfg.sweep.replicates
    for a, b in zip(seeds, seeds[1:]):
        if b - a < per_point:
            raise ConfigError(
                f"sample.seed: expected swept seeds at least {per_point} apart (a point's replicates take seeds "
                f"seed, seed + 1, ... up to {per_point}), got {a} and {b}"
            )
    periods = grid.get("engine.history_period", [cfg.engine.history_period])
    controls = grid.get("engine.control_period", [cfg.engine.control_period])
    if min(periods) < max(controls):
        raise ConfigError(
            f"engine.history_period: expected at least engine.control_period ({max(controls)} steps: the "
            f"controller records it), got {min(periods)}"
        )
    if max(intervals) > min(strains) / 2:
        raise ConfigError(
            f"loading.export_interval: expected at most half of loading.axial_strain ({min(strains) / 2:g}), "
            f"got {max(intervals):g}"
        )
