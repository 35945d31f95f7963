"""What a checkpoint saves of the engine's controller: one object, serialised whole (standard library only).

``EngineState`` gathers one small dataclass per part of the engine (the schedule of periodic tasks, the
boundary, the stop rule, the recorder, the guards, a compaction's growth and the stage sequence's own record).
A checkpoint's ``state.json`` holds its fields flat, each name once (the host reads ``stage`` and ``strain``
there), beside what the checkpointer adds (reason, step, strain, elapsed time, sequence number, files).  A
checkpoint that lacks a field was written by another engine version: :func:`EngineState.missing` names what it
lacks and the engine passes it over.  The scene itself (bodies, contacts, engines) and the dense series are saved beside
it, by YADE and by the recorder.

The engine imports this file by plain name in the run folder; the host and the tests import it as
``granscalp.yade_scripts.run_state``.
"""

import dataclasses
from dataclasses import dataclass, field


@dataclass
class ScheduleState:
    """The stage and its periodic tasks (``schedule.Schedule``).

    Attributes
    ----------
    stage : str
        The current stage (a name of ``contract.STAGES``).
    stage_start : int
        The step the stage started at.
    periods, due : dict
        Task -> period (steps) and task -> the stage step it is next due at.
    task_runs : dict
        Stage -> task -> how many times the task ran in that stage (periodic tasks and the end-of-stage
        guard check).
    """

    stage: str = "placement"
    stage_start: int = 0
    periods: dict = field(default_factory=dict)
    due: dict = field(default_factory=dict)
    task_runs: dict = field(default_factory=dict)


@dataclass
class BoundaryState:
    """The boundary's control (``boundary.WallBox``, ``cell.PeriodicCell``).

    Attributes
    ----------
    applied : list of (float, float)
        The force (N, x and y) applied on each wall (left, right, bottom, top) by its ForceEngine.
    height0 : float or None
        The box height (m) at the start of the shear, the reference of the axial strain.
    servo_integral : list of float
        A periodic cell's servo (``cell.PeriodicCell``): the integral terms along x and y (1).
    servo_step : int
        The step of that servo's last call.
    servo_calls : int
        The servo's calls so far.
    servo_modulus : float
        The contacts' mean affine modulus (N m) it last measured.
    """

    applied: list = field(default_factory=lambda: [(0.0, 0.0)] * 4)
    height0: float | None = None
    servo_integral: list = field(default_factory=lambda: [0.0, 0.0])
    servo_step: int = 0
    servo_calls: int = 0
    servo_modulus: float = 0.0

    def restored(self):
        """After a JSON round trip: the applied forces as tuples again."""
        self.applied = [tuple(f) for f in self.applied]


@dataclass
class DriveState:
    """The shear's start and absorbing walls (``drive.WallDrive``).

    Attributes
    ----------
    drive_started : bool
        The shear's drive was set up.
    drive_t0 : float
        Simulated time (s) at the start of the shear.
    drive_velocity : float
        The driven walls' closing speed at full drive (m/s).
    wave_speed : list of float
        The affine wave speeds c_x, c_y (m/s) estimated from the contacts at the start of the shear.
    wave_period_estimate : float
        The fundamental period 2 H / c_y (s).
    ramp_time : float
        The ramp's length (s; 0: no ramp).
    ramp_inertial_stress : float
        The ramp's largest stress of accelerating the grains to their affine velocity field, over p: M v pi /
        (16 W t T_r) (0: no ramp).
    memory_time : float
        The time constant (s) of the running means the dashpots act against.
    dashpots : list of float
        The dashpot coefficients C_x (lateral walls) and C_y (driven walls), N s/m; empty without absorber.
    start_load : float
        The driven walls' load at the start of the shear (N, p W t), the springs' initial stretch.
    mean_lateral_velocity : list of float
        The running means of the left and right walls' outward velocities (m/s).
    mean_lateral_dashpot : list of float
        The running means of the left and right walls' dashpot forces (N), taken off the force applied.
    wall_targets : list of float
        The drive's positions of the bottom and top walls (m) that the absorbing walls' springs pull toward.
    drive_travel : float
        How far the drive has moved each driven wall (m).
    drive_steps : int
        Steps the drive acted in (every step of the shear where it acts at all).
    """

    drive_started: bool = False
    drive_t0: float = 0.0
    drive_velocity: float = 0.0
    wave_speed: list = field(default_factory=list)
    wave_period_estimate: float = 0.0
    ramp_time: float = 0.0
    ramp_inertial_stress: float = 0.0
    memory_time: float = 0.0
    dashpots: list = field(default_factory=list)
    start_load: float = 0.0
    mean_lateral_velocity: list = field(default_factory=list)
    mean_lateral_dashpot: list = field(default_factory=list)
    wall_targets: list = field(default_factory=list)
    drive_travel: float = 0.0
    drive_steps: int = 0


@dataclass
class StopState:
    """When the shear stops (``stop_rule.StopRule``).

    Attributes
    ----------
    finished : bool
        The shear reached its end (target strain or target interval).
    target_ci : float or None
        ``loading.target_ci``: the 95 % half-width of the window's mean q/p to stop at (None: strain only).
    min_n_eff : int
        ``loading.min_independent_samples``: independent samples the window needs before it may stop.
    window_start : float
        Axial strain where the steady window starts.
    window_step0 : int or None
        Stage step of the first check in the window.
    target_due : int
        Stage step of the next check.
    target_checks : list of dict
        Every check: strain, rows, half-width, n_eff and (q/p)*.
    target_met : bool
        The target interval was reached.
    """

    finished: bool = False
    target_ci: float | None = None
    min_n_eff: int = 0
    window_start: float | None = None
    window_step0: int | None = None
    target_due: int = 0
    target_checks: list = field(default_factory=list)
    target_met: bool = False


@dataclass
class RecorderState:
    """The recorder's place in its exports (``recorder.Recorder``).

    Attributes
    ----------
    snapshot_index : int
        Index of the next snapshot.
    next_export : float or None
        Axial strain of the next shear snapshot.
    exports : dict
        Stage -> count, seconds and contacts of the snapshots this run exported.
    """

    snapshot_index: int = 0
    next_export: float | None = None
    exports: dict = field(default_factory=dict)


@dataclass
class GuardState:
    """The guards' memory (``guards.Guards``).

    Attributes
    ----------
    lateral_off : int
        Consecutive shear checks with the lateral stress off tolerance.
    """

    lateral_off: int = 0


@dataclass
class GrowthState:
    """A compaction by growth (``growth.Growth``).

    Attributes
    ----------
    growth_active : bool
        The disks are growing (the walls fixed); false before the growth and once it ended.
    growth_factor : float
        How much every radius has grown so far (1).
    growth_modulus : float
        The affine modulus d s / d ln(factor) it last measured (Pa).
    growth_calls : int
        Calls of the growth so far.
    growth_start : int
        The step the growth started at.
    growth_first_at_p : int or None
        Growth steps until the contacts' stress first reached p (less the tolerance).
    """

    growth_active: bool = False
    growth_factor: float = 1.0
    growth_modulus: float = 0.0
    growth_calls: int = 0
    growth_start: int = 0
    growth_first_at_p: int | None = None


@dataclass
class RunRecord:
    """The stage sequence's own record (``sequence.Biaxial``).

    Attributes
    ----------
    strain_rate : float or None
        Axial strain rate of the shear (1/s).
    timings : dict
        Seconds spent per part (placement, compaction, shear, exports, checkpoints, total).
    prep_info : dict
        The packing's record: deposition, compaction steps and seconds, threads.
    packing_source : str or None
        "made" or "reused".
    last_wall_forces : list of float or None
        YADE's contact force (N) on each wall at the controller's last call in this stage.
    shear_t0_elapsed, compaction_t0_elapsed : float or None
        Engine seconds (over every process) at the start of the shear and of the compaction.
    restarts : list of dict
        Each resumption: checkpoint, stage, step, strain.
    compacted : bool
        The compaction converged.
    """

    strain_rate: float | None = None
    timings: dict = field(default_factory=dict)
    prep_info: dict = field(default_factory=dict)
    packing_source: str | None = None
    last_wall_forces: list | None = None
    shear_t0_elapsed: float | None = None
    restarts: list = field(default_factory=list)
    compacted: bool = False
    compaction_t0_elapsed: float | None = None


@dataclass
class EngineState:
    """Everything a checkpoint saves of the controller, one section per part."""

    schedule: ScheduleState = field(default_factory=ScheduleState)
    boundary: BoundaryState = field(default_factory=BoundaryState)
    drive: DriveState = field(default_factory=DriveState)
    stop: StopState = field(default_factory=StopState)
    recorder: RecorderState = field(default_factory=RecorderState)
    guards: GuardState = field(default_factory=GuardState)
    growth: GrowthState = field(default_factory=GrowthState)
    run: RunRecord = field(default_factory=RunRecord)

    def sections(self):
        """The parts' dataclasses, in declaration order."""
        return [getattr(self, f.name) for f in dataclasses.fields(self)]

    @classmethod
    def names(cls):
        """Every saved field's name, flat (each name belongs to one section)."""
        return [f.name for section in cls().sections() for f in dataclasses.fields(section)]

    def to_dict(self):
        """The state as flat JSON-able data: field name -> value (a copy, as ``dataclasses.asdict``)."""
        flat = {}
        for section in self.sections():
            flat.update(dataclasses.asdict(section))
        return flat

    @classmethod
    def missing(cls, data):
        """Names of saved fields ``data`` (a checkpoint's state) lacks: non-empty for another engine version."""
        return [name for name in cls.names() if name not in data]

    def load(self, data):
        """Take every field from ``data`` (flat, as :meth:`to_dict` wrote it), in place: the parts keep
        their reference to this object and to its sections.  Extra keys (the checkpointer's) are ignored.

        Raises
        ------
        KeyError
            If ``data`` lacks a field (see :meth:`missing`).
        """
        lacking = self.missing(data)
        if lacking:
            raise KeyError("state: expected fields %s, got none" % ", ".join(lacking))
        for section in self.sections():
            for f in dataclasses.fields(section):
                setattr(section, f.name, data[f.name])
        self.boundary.restored()


def _check_unique():
    names = EngineState.names()
    duplicated = sorted(set(n for n in names if names.count(n) > 1))
    if duplicated:
        raise TypeError("run_state: a field name in two sections: %s" % ", ".join(duplicated))


_check_unique()
