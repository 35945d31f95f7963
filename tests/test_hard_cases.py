"""Hard cases stay numerically stable: guards, refusals, determinism and precision builds (real engine)."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pandas as pd
import pytest
import yaml

from granscalp import campaign, config, guards, state, store, sweep

from .conftest import SHORT, engine_info, invoke, snapshot_bytes, sweep_summary

pytestmark = pytest.mark.slow


def sweep_cmd(out, *args, expect=0):
    return sweep_summary(out, *SHORT, *args, expect=expect)


def test_a_forced_blow_up_is_caught_and_kept_out_of_the_summary(tmp_path):
    """dt = 3 sqrt(m_min / kn), far above critical: a guard must stop it as unstable."""
    out = tmp_path / "c"
    table = sweep_cmd(out, "--set", "sweep.grid.s=[0.4]", "--set", "engine.fixed_timestep=3.0", expect=1)
    assert table["status"].tolist() == ["unstable"]
    assert table["qp_star"].isna().all(), "an unstable run's numbers never enter the summary"
    run_dir = next(out.glob("*/status.json")).parent
    st = state.read_status(run_dir)
    assert st["exit_code"] == 3
    assert st["guard"]["guard"] in ("particle_outside", "kinetic_energy", "non_finite", "overlap")
    assert st["guard"]["stage"] == "compaction"
    attrs = store.read_attrs(run_dir / "result.h5")
    assert attrs["guard"]["guard"] == st["guard"]["guard"]
    assert "summary" not in attrs
    status = invoke("status", str(out))
    assert "unstable" in status.output
    assert f"guard {st['guard']['guard']} tripped" in status.output


def test_a_blow_up_during_deposition_is_caught_in_deposition(tmp_path):
    """The same blow-up with a deposition stage under gravity first (the grains fall into contact): the
    guards run there too, and say so."""
    out = tmp_path / "c"
    table = sweep_cmd(
        out,
        "--set",
        "sweep.grid.s=[0.4]",
        "--set",
        "engine.fixed_timestep=3.0",
        "--set",
        "compaction.deposition_steps=5000",
        "--set",
        "effects.gravity=9.81",
        "--set",
        "compaction.friction=0.1",
        expect=1,
    )
    assert table["status"].tolist() == ["unstable"]
    guard = state.read_status(out / table["run_id"][0])["guard"]
    assert guard["stage"] == "deposition", guard
    assert guard["step"] <= 5000


@pytest.mark.parametrize(
    ("override", "guard"),
    [
        ("guards.max_overlap=1e-9", "overlap"),
        ("guards.max_kinetic_ratio=1e-30", "kinetic_energy"),
        ("guards.min_timestep_ratio=2", "timestep_collapsed"),
    ],
)
def test_each_guard_trips_when_its_own_threshold_is_crossed(tmp_path, override, guard):
    """Each guard's own test runs (on YADE's C++ reductions): a threshold no run can meet trips it at the
    first check of the first stage."""
    out = tmp_path / "c"
    table = sweep_cmd(out, "--set", "sweep.grid.s=[0.4]", "--set", override, expect=1)
    assert table["status"].tolist() == ["unstable"]
    diagnostic = state.read_status(out / table["run_id"][0])["guard"]
    assert diagnostic["guard"] == guard, diagnostic
    assert diagnostic["stage"] == "compaction"


def test_a_stable_fixed_step_passes_every_guard(tmp_path):
    """The guards are not trigger-happy: dt = 0.25 sqrt(m_min / kn) (the default cap) runs to the end."""
    table = sweep_cmd(tmp_path / "c", "--set", "sweep.grid.s=[0.4]", "--set", "engine.fixed_timestep=0.25")
    assert table["status"].tolist() == ["completed"]


@pytest.mark.parametrize(
    ("overrides", "fragment"),
    [
        pytest.param({"material": {"stiffness_level": 100.0}}, "mean overlap ~1 % of d", id="soft"),
        pytest.param({"loading": {"inertial_number": 0.1}}, "quasi-static", id="fast"),
        pytest.param({"sample": {"n_particles": 30}}, "representative volume", id="tiny"),
        pytest.param(
            {"loading": {"boundary": "periodic"}, "material": {"stiffness_level": 1.0e6}},
            "between two calls of its servo",
            id="periodic_too_stiff",
        ),
    ],
)
def test_refusals_say_why(overrides, fragment):
    raw = {"sweep": {"grid": {"s": [0.5]}}, **overrides}
    cfg = config.from_dict(raw)
    (spec,) = sweep.expand(cfg)
    reason = guards.refusal(spec.params, dataclasses.asdict(cfg.guards))
    assert reason is not None
    assert fragment in reason


def test_a_refused_run_never_starts(tmp_path):
    out = tmp_path / "c"
    table = sweep_cmd(out, "--set", "sweep.grid.s=[0.4]", "--set", "material.stiffness_level=100", expect=1)
    assert table["status"].tolist() == ["refused"]
    run_dir = out / table["run_id"][0]
    assert not (run_dir / "engine.log").exists()
    assert "rigid-grain assumption" in state.read_status(run_dir)["reason"]


def test_same_seed_and_settings_give_bitwise_identical_exports(tmp_path):
    a, b = tmp_path / "a", tmp_path / "b"
    small = ["--set", "sample.n_particles=100"]  # determinism needs no size
    sweep_cmd(a, "--set", "sweep.grid.s=[0.6]", *small)
    sweep_cmd(b, "--set", "sweep.grid.s=[0.6]", *small)
    (run_a,) = [p.parent for p in a.glob("*/result.h5")]
    (run_b,) = [p.parent for p in b.glob("*/result.h5")]
    assert snapshot_bytes(run_a) == snapshot_bytes(run_b)  # every array, with each snapshot's step and time
    # ... and the steps each stage took: once read one short, now and then, as the engine paused inside a step.
    steps = [{k: v for k, v in engine_info(r).items() if k.endswith("_steps")} for r in (run_a, run_b)]
    assert set(steps[0]) == {"compaction_steps", "shear_steps"}
    assert steps[0] == steps[1], steps
    other = tmp_path / "other_seed"
    sweep_cmd(other, "--set", "sweep.grid.s=[0.6]", *small, "--set", "sample.seed=2")
    (run_c,) = [p.parent for p in other.glob("*/result.h5")]
    assert snapshot_bytes(run_c) != snapshot_bytes(run_a), "the check can fail"


def test_longdouble_agrees_with_double(tmp_path):
    """Same tiny scene on yade-longdouble and double: trajectories part (the dynamics is chaotic),
    the physics must not: (q/p)* within three combined standard errors, and the compacted state close."""
    out = tmp_path / "c"
    table = sweep_cmd(
        out,
        "--set",
        "sweep.grid={engine.build: [double, longdouble]}",
        "--set",
        "sample.n_particles=150",
        "--set",
        "loading.axial_strain=0.03",
        "--set",
        "loading.steady_state_start=0.01",
        "--jobs",
        "2",
    )
    assert (table["status"] == "completed").all(), table
    double, longdouble = (table[table["engine.build"] == b].iloc[0] for b in ("double", "longdouble"))
    noise = np.hypot(double["qp_star_sem"], longdouble["qp_star_sem"])
    assert abs(double["qp_star"] - longdouble["qp_star"]) < 3 * noise + 0.01, (double["qp_star"], longdouble["qp_star"])
    assert longdouble["solid_fraction_compacted"] == pytest.approx(double["solid_fraction_compacted"], abs=0.01)
    infos = {json.loads(p.read_text())["precision"] for p in out.glob("*/engine.json")}
    assert infos == {"PrecisionDouble", "PrecisionLongDouble"}
    # Provenance names each run's own build, not the campaign's default.
    builds = {store.read_attrs(p)["yade_build"]: store.read_attrs(p)["yade_precision"] for p in out.glob("*/result.h5")}
    assert builds == {"double": "PrecisionDouble", "longdouble": "PrecisionLongDouble"}


@pytest.mark.parametrize("boundary", ["walls", "periodic"])
def test_the_hard_case_suite_ends_completed_refused_or_caught(tmp_path, boundary):
    """configs/hard_cases.yaml: every case completes with its invariants held, is refused with its
    reason, or (the forced blow-up) is stopped by a guard; none ends with silent garbage.  In the periodic cell
    too, where the very stiff case is refused (its servo could not hold p: ``guards.PERIODIC_DRIVE_LIMIT``)."""
    from .conftest import ROOT

    out = tmp_path / "hard"
    boundary_set = ["--set", f"loading.boundary={boundary}"]
    suite = ROOT / "configs" / "hard_cases.yaml"
    if boundary == "periodic":
        # The cell's copy runs the extended-precision case on longdouble: float128 is software arithmetic, and its
        # 100 disks took 150 s of the cell's 260 core-s here (49,011 compaction steps, the cell's servo, against the
        # walls' 15,011), the suite's longest job; the walls' copy keeps float128, and longdouble takes the cell
        # through the same non-double code (minieigenHP's types in the servo and the stress).
        raw = yaml.safe_load(suite.read_text())
        builds = raw["sweep"]["zip"]["engine.build"]
        assert builds.count("float128") == 1
        raw["sweep"]["zip"]["engine.build"] = ["longdouble" if b == "float128" else b for b in builds]
        suite = tmp_path / "hard_cases_periodic.yaml"
        suite.write_text(yaml.safe_dump(raw))
    result = invoke("sweep", str(suite), "--out", str(out), *boundary_set)
    assert result.exit_code == 1, result.output  # refusals and the blow-up are not completions
    table = pd.read_csv(out / "summary.csv")
    assert len(table) == 11
    by_status = table.groupby("status")["run_id"].count().to_dict()
    if boundary == "walls":
        assert by_status == {"completed": 7, "refused": 3, "unstable": 1}, by_status
    else:
        # The very stiff case and the forced blow-up (dt 12x the cap: 12x the strain per servo call) are refused by
        # the cell's servo bound; the blow-up is caught in the cell by test_periodic (at a control period that
        # lets it start).
        assert by_status == {"completed": 6, "refused": 5}, by_status
        stiff = table[table["material.stiffness_level"] == 1.0e6]["run_id"].iloc[0]
        blow_up = table[table["engine.fixed_timestep"] == 3.0]["run_id"].iloc[0]
        for run_id in (stiff, blow_up):
            assert "between two calls of its servo" in state.read_status(out / run_id)["reason"]
        assert (table["boundary"] == "periodic").all()
    blown = table[table["status"] == "unstable"]
    assert len(blown) == (1 if boundary == "walls" else 0)
    for run_id in blown["run_id"]:
        guard = state.read_status(out / run_id)["guard"]
        assert guard["guard"] in ("particle_outside", "kinetic_energy", "non_finite", "overlap")
        assert guard["stage"] == "compaction", guard  # dt = 3 sqrt(m/kn) blows up at once, before any shear
    done = table[table["status"] == "completed"]
    assert np.isfinite(done[["qp_star", "solid_fraction", "coordination", "a_c", "a_fn"]].to_numpy()).all()
    # Contact against wall stress, time-averaged over the same rows of the dense series (in the cell the "walls"
    # are its edges and their stress the contacts': the gaps are 0 there; test_periodic checks the exports).
    # Component by component: q from the walls leaves out the boundary's shear stress (off-centre wall forces),
    # which at 100 disks is 20 % of q (reported as q_gap_steady, not asserted).
    # Measured over the seven cases: |p gap| <= 1.1e-3, |sxx gap| <= 2.8e-3, |syy gap| <= 3.9e-4 (1 % of strain,
    # window from 0.5 %; with 2 % and the window from 1 %, twice: 8e-4, 2.1e-3, 3.9e-4).
    assert (done["p_gap_steady"].abs() < 0.005).all(), done["p_gap_steady"]
    assert (done["sxx_gap_steady"].abs() < 0.01).all(), done["sxx_gap_steady"]
    assert (done["syy_gap_steady"].abs() < 0.005).all(), done["syy_gap_steady"]
    # Every periodic task ran in every stage of every completed case (made packings: compaction and shear).
    for run_id in done["run_id"]:
        runs = store.read_attrs(out / run_id / "result.h5")["task_runs"]
        for stage in ("compaction", "shear"):
            for task in ("guards", "history"):
                assert runs[stage][task] >= 1, (run_id, stage, task)
    params = {r["run_id"]: r["params"] for r in campaign.read_resolved(out)["runs"]}
    pressure = np.array([params[i]["loading"]["confining_pressure"] for i in done["run_id"]])
    assert (np.abs(done["lateral_stress"] / pressure - 1) < 0.05).all()
    for run_id in done["run_id"]:
        reduced = store.read_table(out / run_id / "result.h5", "reduced")
        assert reduced["max_overlap_ratio"].max() < 0.01, run_id
    for run_id in table.loc[table["status"] == "refused", "run_id"]:
        assert state.read_status(out / run_id)["reason"], "a refusal says why"
