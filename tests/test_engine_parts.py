"""The engine's parts that need no YADE: checkpoint state, schedule, stop rule, guards, placement (no engine)."""

from __future__ import annotations

import dataclasses
import json
import math
import re
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
from granscalp.yade_scripts import contract, guards, run_state, schedule, steady, stop_rule
from granscalp.yade_scripts.placement import place_disks, spatial_order

from granscalp import config, engine

SCRIPTS = Path(engine.SCRIPT_DIR)
GUARDS = dataclasses.asdict(config.Guards())


# ------------------------------------------------------------------ the checkpoint's state
def _busy_state() -> run_state.EngineState:
    st = run_state.EngineState()
    st.schedule.stage = "shear"
    st.schedule.stage_start = 1234
    st.schedule.periods = {"guards": 1000, "history": 50}
    st.schedule.due = {"guards": 2000, "history": 1050}
    st.schedule.task_runs = {"compaction": {"guards": 3, "history": 40, schedule.END_GUARDS: 1}}
    st.boundary.applied = [(1.5, 0.0), (-1.5, 0.0), (0.0, 0.0), (0.0, -0.1)]
    st.boundary.height0 = 0.123456789012345678
    st.stop.target_ci = 0.04
    st.stop.target_checks = [{"strain": 0.1, "rows": 300, "half_width": 0.05, "n_eff": 12.5, "qp_star": 0.3}]
    st.recorder.snapshot_index = 7
    st.recorder.next_export = 0.035
    st.guards.lateral_off = 2
    st.run.timings = {"placement_s": 0.1}
    st.run.last_wall_forces = [1.0, -1.0, 2.0, -2.0]
    st.run.restarts = [{"checkpoint": 1, "stage": "shear", "step": 10, "strain": 0.01}]
    return st


def test_the_state_survives_a_json_round_trip_whole():
    st = _busy_state()
    text = json.dumps(dict(st.to_dict(), reason="periodic", step=5, strain=0.1, elapsed_s=3.0, seq=2), default=float)
    back = run_state.EngineState()
    back.load(json.loads(text))
    assert back == st
    assert back.boundary.applied[0] == (1.5, 0.0), "applied forces come back as tuples"


def test_loading_keeps_every_part_s_reference_to_its_section():
    st = run_state.EngineState()
    sections = [id(s) for s in st.sections()]
    st.load(_busy_state().to_dict())
    assert [id(s) for s in st.sections()] == sections


def test_the_state_is_flat_with_each_name_once_and_the_host_s_keys_on_top():
    names = run_state.EngineState.names()
    assert len(names) == len(set(names))
    flat = run_state.EngineState().to_dict()
    assert set(flat) == set(names)
    assert "stage" in flat, "granscalp status reads the checkpoint's stage"


def test_a_state_missing_a_field_is_another_engine_version():
    saved = _busy_state().to_dict()
    del saved["target_checks"]
    assert run_state.EngineState.missing(saved) == ["target_checks"]
    with pytest.raises(KeyError, match="target_checks"):
        run_state.EngineState().load(saved)
    assert run_state.EngineState.missing(_busy_state().to_dict()) == []


# ------------------------------------------------------------------ the schedule
def _params(exports=("history",)):
    return {
        "guards": {"check_period": 1000},
        "engine": {"history_period": 50},
        "compaction": {"check_period": 500},
        "scene": {"exports": list(exports)},
    }


def test_each_stage_has_its_periodic_tasks():
    assert schedule.stage_periods(_params(), "compaction") == {"guards": 1000, "history": 50, "compaction": 500}
    assert schedule.stage_periods(_params(), "shear") == {"guards": 1000, "history": 50}
    assert schedule.stage_periods(_params(exports=()), "deposition") == {"guards": 1000}


def test_a_task_runs_at_the_first_call_then_once_its_period_has_passed():
    st = run_state.ScheduleState()
    sched = schedule.Schedule(st, _params())
    sched.begin("shear", 200)
    assert sched.stage_step(230) == 30
    ran = [step for step in range(0, 3001, 10) if sched.due("guards", step)]
    assert ran == [0, 1000, 2000, 3000]
    assert sched.runs("guards") == 4
    assert not sched.due("compaction", 0), "not a task of the shear"
    sched.count(schedule.END_GUARDS)
    assert st.task_runs["shear"] == {"guards": 4, "history": 0, schedule.END_GUARDS: 1}


def test_a_call_later_than_due_reschedules_from_where_it_ran():
    sched = schedule.Schedule(run_state.ScheduleState(), _params())
    sched.begin("compaction", 0)
    assert [s for s in (0, 400, 530, 1000, 1030) if sched.due("compaction", s)] == [0, 530, 1030]


def test_a_stage_begun_again_keeps_its_counts():
    st = run_state.ScheduleState()
    sched = schedule.Schedule(st, _params())
    sched.begin("shear", 0)
    sched.due("guards", 0)
    sched.begin("shear", 0)  # as after a resumption of the same stage
    assert st.task_runs["shear"]["guards"] == 1


# ------------------------------------------------------------------ the stop rule
LOADING = {
    "axial_strain": 0.3,
    "target_ci": 0.01,
    "min_independent_samples": 5,
    "steady_state_start": 0.1,
}


def _row(step, strain, qp, stage="shear"):
    row = [0.0] * len(contract.HISTORY_COLUMNS)
    col = contract.HISTORY_COLUMNS.index
    row[col("stage")] = contract.STAGES.index(stage)
    row[col("step")] = step
    row[col("strain")] = strain
    p = 1.0e4
    # sxx, syy with (syy - sxx) / (sxx + syy) = qp and no shear stress.
    row[col("sxx")], row[col("syy")] = p * (1 - qp), p * (1 + qp)
    return row


def test_the_strain_rule_finishes_at_the_target_strain():
    st = run_state.StopState()
    rule = stop_rule.StopRule(st, LOADING, 50)
    rule.start()
    assert not rule.strain_reached(0.2999)
    assert not st.finished
    assert rule.strain_reached(0.3)
    assert st.finished


def test_without_a_target_interval_the_rule_never_checks_the_window():
    st = run_state.StopState()
    rule = stop_rule.StopRule(st, dict(LOADING, target_ci=None), 50)
    rule.start()
    assert not rule.target_reached(10**6, 0.25, [_row(1, 0.2, 0.3)])
    assert st.target_checks == []
    assert st.window_step0 is None


def test_the_window_is_checked_ever_more_rarely_and_stops_on_its_interval():
    st = run_state.StopState()
    rule = stop_rule.StopRule(st, LOADING, 50)
    rule.start()
    rng = np.random.default_rng(3)
    history = [_row(s, 0.05, 0.9) for s in range(0, 1000, 50)]  # before the window: left out
    stopped_at = None
    for stage_step in range(1000, 200_000, 50):
        strain = stage_step * 1e-6
        history.append(_row(stage_step, strain, 0.3 + 0.02 * rng.standard_normal()))
        if rule.target_reached(stage_step, strain, history):
            stopped_at = stage_step
            break
    assert stopped_at is not None
    assert st.finished
    assert st.target_met
    first = st.window_step0
    assert 100_000 <= first <= 100_050, "the window starts at steady_state_start (strain 0.1)"
    rows = [c["rows"] for c in st.target_checks]
    assert rows[0] >= 10 * LOADING["min_independent_samples"]
    assert all(b >= 1.4 * a for a, b in zip(rows, rows[1:])), rows
    last = st.target_checks[-1]
    assert last["half_width"] <= LOADING["target_ci"]
    assert last["n_eff"] >= LOADING["min_independent_samples"]
    # The very estimator the host reports.
    window = np.array([r for r in history if r[4] >= 0.1])
    p, q = steady.p_q(window[:, 14], window[:, 15], window[:, 16])
    assert last["qp_star"] == steady.mean_error(q / p)["mean"]
    assert all(c["half_width"] > LOADING["target_ci"] for c in st.target_checks[:-1])


# ------------------------------------------------------------------ the guards
@pytest.mark.parametrize(
    ("streak", "checks", "final", "trips"),
    [
        (0, 1, True, False),  # within tolerance at the end
        (3, 50, False, False),  # off, within patience
        (11, 50, False, True),  # off beyond patience
        (10, 50, True, False),  # a normal run whose last instant is within patience
        (11, 50, True, True),
        (1, 2, True, True),  # a stage too short to serve the patience: off at its end
        (10, 10, True, True),  # still fewer than patience + 1 checks
        (10, 11, True, False),
        (2, 2, False, False),  # the periodic rule alone waits
    ],
)
def test_the_lateral_stress_rule(streak, checks, final, trips):
    assert guards.lateral_stress_trips(streak, 10, checks, final) is trips


class _Vec(tuple):
    def norm(self):
        return math.hypot(*self)


def _scene(dt=1e-6, extent=((0.0, 0.0), (1.0, 1.0)), kinetic=0.0, overlap=0.0, sxx=1.0e4, interactions=()):
    omega = SimpleNamespace(dt=dt, interactions=list(interactions), bodies=[])
    utils = SimpleNamespace(
        aabbExtrema=lambda: extent, kineticEnergy=lambda: kinetic, maxOverlapRatio=lambda: 2.0 * overlap
    )
    boundary = SimpleNamespace(
        box=lambda: (0.0, 1.0, 0.0, 1.0), wall_stress=lambda f: (sxx, 1.0e4), wall_ids=(0, 1, 2, 3), first_grain=4
    )
    return omega, utils, boundary


def _guards(cell=False, **scene):
    omega, utils, boundary = _scene(**scene)
    if cell:  # a periodic cell: no wall, grains from body 0
        boundary.wall_ids, boundary.first_grain = (), 0
    state = run_state.GuardState()
    return state, guards.Guards(state, GUARDS, 1.0e4, 1.0, 1e-6, 0.01, 1e6, omega, utils, boundary)


FORCES = [1.0, -1.0, 1.0, -1.0]


def test_a_sound_state_passes_every_guard_in_every_stage():
    for stage in ("deposition", "compaction", "shear"):
        assert _guards()[1].check(stage, FORCES) is None
        assert _guards()[1].check(stage, FORCES, final=True, checks=0) is None


@pytest.mark.parametrize(
    ("scene", "name"),
    [
        ({"dt": 1e-10}, "timestep_collapsed"),
        ({"kinetic": float("nan")}, "non_finite"),
        ({"extent": ((-0.01, 0.0), (1.0, 1.0))}, "particle_outside"),
        ({"kinetic": 1.0e5}, "kinetic_energy"),
        ({"overlap": 0.06}, "overlap"),
    ],
)
def test_each_guard_trips_past_its_threshold(scene, name):
    found = _guards(**scene)[1].check("compaction", FORCES)
    assert found is not None
    assert found[0] == name, found


def test_a_cell_s_runaway_is_caught_by_every_check_and_only_in_a_cell():
    """Grains spread over more than RUNAWAY_CELLS cells: the call-by-call check, the periodic check and the
    stage's final check each catch it in a cell; with walls the same spread is a particle outside the box."""
    far = ((0.0, 0.0), (1.5 * guards.RUNAWAY_CELLS, 1.0))
    near = ((-0.5, 0.0), (0.9 * guards.RUNAWAY_CELLS, 1.0))  # outside the cell, within the spread allowed
    for stage in ("compaction", "shear"):
        g = _guards(cell=True, extent=far)[1]
        assert g.runaway()[0] == "non_finite"
        assert g.check(stage, FORCES)[0] == "non_finite"
        assert g.check(stage, FORCES, final=True, checks=3)[0] == "non_finite"
        assert _guards(cell=True, extent=near)[1].check(stage, FORCES, final=True, checks=3) is None
        assert _guards(extent=far)[1].check(stage, FORCES)[0] == "particle_outside"


def test_the_kinetic_guard_counts_the_stored_elastic_energy():
    contact = SimpleNamespace(isReal=True, phys=SimpleNamespace(normalForce=_Vec((0.0, 1.0e5))))
    # p A t = 1e4 J; fn^2 / (2 kn) = 5e3 J: 1.2e4 J of kinetic energy is within their sum.
    assert _guards(kinetic=1.2e4, interactions=[contact])[1].check("shear", FORCES) is None
    assert _guards(kinetic=1.6e4, interactions=[contact])[1].check("shear", FORCES)[0] == "kinetic_energy"


def test_the_lateral_stress_trips_after_its_patience_in_periodic_checks():
    state, g = _guards(sxx=3.8e5)
    patience = GUARDS["lateral_stress_patience"]
    assert [g.check("shear", FORCES) for _ in range(patience)] == [None] * patience
    assert state.lateral_off == patience
    name, values = g.check("shear", FORCES)
    assert name == "lateral_stress"
    assert values["checks_off"] == patience + 1
    assert g.check("compaction", FORCES) is None, "the lateral stress is a shear guard"


def test_a_short_stage_off_tolerance_at_its_end_trips():
    state, g = _guards(sxx=3.8e5)
    assert g.check("shear", FORCES) is None  # the one periodic check of a 41-step shear
    name, values = g.check("shear", FORCES, final=True, checks=1, repeat=False)
    assert name == "lateral_stress"
    assert values["checks_in_stage"] == 2
    assert values["checks_off"] == 2


def test_the_final_check_of_an_instant_already_checked_counts_it_once():
    state, g = _guards(sxx=3.8e5)
    state.lateral_off = 10
    # A long shear whose last periodic check, at the final instant, saw the 10th off check: within patience.
    assert g.check("shear", FORCES, final=True, checks=20, repeat=True) is None
    assert state.lateral_off == 10


def test_a_long_stage_within_tolerance_at_its_end_completes():
    state, g = _guards(sxx=1.01e4)
    state.lateral_off = 7
    assert g.check("shear", FORCES, final=True, checks=30) is None
    assert state.lateral_off == 0


# ------------------------------------------------------------------ placement and the script's files
def test_placement_is_seeded_and_leaves_no_overlap():
    radii = np.random.default_rng(0).uniform(0.5e-3, 1.0e-3, 200)
    a, box = place_disks(radii, 0.5, 1.0, np.random.default_rng(1))
    b, _ = place_disks(radii, 0.5, 1.0, np.random.default_rng(1))
    assert np.array_equal(a, b)
    x0, x1, y0, y1 = box
    assert (a[:, 0] - radii >= x0).all()
    assert (a[:, 0] + radii <= x1).all()
    assert (a[:, 1] - radii >= y0).all()
    assert (a[:, 1] + radii <= y1).all()
    gap = np.hypot(*(a[:, None, :] - a[None, :, :]).transpose(2, 0, 1)) - (radii[:, None] + radii[None, :])
    np.fill_diagonal(gap, 1.0)
    assert (gap >= 0).all()


def test_the_ids_follow_x_and_keep_every_disk():
    radii = np.random.default_rng(0).uniform(0.5e-3, 1.0e-3, 300)
    centres, _ = place_disks(radii, 0.5, 1.0, np.random.default_rng(1))
    order = spatial_order(centres)
    assert sorted(order) == list(range(radii.size))
    assert (np.diff(centres[order, 0]) >= 0).all()


def test_every_engine_file_is_a_run_s_copied_and_hashed_or_a_named_tool_s():
    """Every script in yade_scripts/ is a run's (copied and hashed) or a named tool's (the probe), not both."""
    on_disk = {p.name for p in SCRIPTS.glob("*.py")} - {"__init__.py"}
    assert set(engine.SCRIPT_FILES) | set(engine.TOOL_FILES) == on_disk
    assert not set(engine.SCRIPT_FILES) & set(engine.TOOL_FILES)
    assert len(engine.SCRIPT_FILES) == len(set(engine.SCRIPT_FILES))


def test_the_engine_imports_only_what_yade_s_python_has():
    """Standard library, numpy, yade and its own files, imported by plain name (no relative import)."""
    own = {p.stem for p in SCRIPTS.glob("*.py")}
    for path in SCRIPTS.glob("*.py"):
        text = path.read_text()
        assert not re.search(r"^\s*from \.", text, re.M), path.name
        for name in re.findall(r"^\s*(?:import|from) ([A-Za-z_][\w]*)", text, re.M):
            assert name in own | {"numpy", "yade", "granscalp"} or name in _stdlib(), (path.name, name)


def _stdlib() -> set[str]:
    import sys

    return set(sys.stdlib_module_names)


def test_the_script_does_nothing_at_import():
    from granscalp.yade_scripts import biaxial

    assert biaxial.SCENE is None
    assert callable(biaxial.main)


def test_the_engine_restates_no_default():
    """Keys of the engine's input are read with [] (resolved by the host), never with a default."""
    for path in SCRIPTS.glob("*.py"):
        text = path.read_text()
        assert not re.search(r"\.get\(\"(min_independent_samples|target_ci|fixed_timestep|checkpoint)\"", text)
        assert "or {}" not in text, path.name
