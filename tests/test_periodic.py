"""The biaxial test in a periodic cell (``loading.boundary: periodic``; yade_scripts/cell.py), on the real engine:
the exported contacts' stress (Love-Weber, branch vectors shifted to the image each grain touches) is the engine's
at the same step, their forces are YADE's on every grain, the lateral stress holds p, the cell has no walls and
runs only what it needs, and a run killed in the shear resumes from its checkpoint as the uninterrupted run.
"""

from __future__ import annotations

import signal

import numpy as np
import pandas as pd
import pytest
from granscalp.yade_scripts import checkpoint

from granscalp import reduce, state, store

from .conftest import REST, TINY, copy_packings, engine_info, frozen_when, invoke, shared
from .test_checkpoints import (
    STRESSES,
    assert_resumed_as_uninterrupted,
    killed_and_resumed_in_compaction,
    sealed_in,
    series,
    snapshot_files,
    start,
    stop,
    sweep,
)

# One worker runs the module: its shared fixture is made there.
pytestmark = [pytest.mark.slow, pytest.mark.xdist_group("periodic")]
PERIODIC = ("--set", "loading.boundary=periodic")
PRESSURE = 1.0e4  # tiny.yaml's loading.confining_pressure (the default)


@pytest.fixture(scope="module")
def reference(tmp_path_factory, yade_available):
    """test_checkpoints' scene (200 disks sheared to 2 %) in a periodic cell, uninterrupted: its folder."""

    def make(folder):
        done = sweep(folder, *PERIODIC, "--set", "execution.checkpoint_minutes=null")
        assert done.returncode == 0, done.stderr

    return shared(tmp_path_factory, "periodic_reference", make)


def run_of(campaign):
    (run_dir,) = [p.parent for p in campaign.glob("*/result.h5")]
    return run_dir


def test_the_exported_contacts_stress_is_the_engines_at_the_same_step(reference):
    """At every snapshot, the Love-Weber stress of the exported contacts, over the cell's area, is YADE's own
    (``getStress`` at that instant, in the snapshot's record) and, where a row of the dense series is at the same
    step, the series' stress, to 1e-12 of p.  The check can fail: contacts across the cell's edge (body 2 an image,
    outside the cell) are there in every snapshot, and their branch vectors are as long as the contact (r1 + r2 less
    the overlap) only with the image shift; without it they would span the cell."""
    run_dir = run_of(reference)
    history = store.read_table(run_dir / state.RESULT_FILE, "series").set_index(["stage", "step"])
    compared, crossing = 0, []
    for snap in store.read_snapshots(run_dir):
        c, walls = snap["contacts"], snap["walls"]
        assert snap["boundary"] == "periodic"
        assert (c["wall"] == 0).all(), "a periodic cell has no wall contacts"
        width, height = walls["x_right"] - walls["x_left"], walls["y_top"] - walls["y_bottom"]
        assert (walls["x_left"], walls["y_bottom"]) == (0.0, 0.0)
        sigma = reduce.stress_tensor(c[["fx", "fy"]].to_numpy(), c[["lx", "ly"]].to_numpy(), width * height, 1.0)
        ours = np.array([sigma[0, 0], sigma[1, 1], sigma[0, 1]])
        assert np.abs(ours - np.array(snap["stress_yade"])).max() <= 1e-12 * PRESSURE, snap["index"]
        if (snap["stage"], snap["step"]) in history.index:
            row = history.loc[(snap["stage"], snap["step"])]
            assert np.abs(ours - row[["sxx", "syy", "sxy"]].to_numpy(dtype=float)).max() <= 1e-12 * PRESSURE
            compared += 1
        length = np.hypot(c["lx"], c["ly"]).to_numpy()
        expected = (c["r1"] + c["r2"] - c["overlap"]).to_numpy()
        # To the motion of one step (the overlap is the step's geometry, the positions are after the step's
        # integration: measured 4e-7 of the length at most); without the shift the error would be the cell's size.
        assert np.abs(length - expected).max() <= 1e-4 * expected.max(), snap["index"]
        outside = (c["x2"] < 0.0) | (c["x2"] > width) | (c["y2"] < 0.0) | (c["y2"] > height)
        crossing.append(int(outside.sum()))
        bodies = snap["bodies"]
        assert bodies["x"].between(0.0, width).all()
        assert bodies["y"].between(0.0, height).all()
    print(f"contacts across the cell's edge per snapshot: {crossing}; {compared} snapshots at a series row")
    assert min(crossing) > 0
    assert compared >= 1


def test_the_exported_forces_are_yades_on_every_grain(reference):
    """The exported contact forces summed on each grain equal YADE's total force on it (its force container, an
    independent read), to 1e-9 of the mean normal force, across the cell's edges too."""
    run_dir = run_of(reference)
    checked = 0
    for snap in store.read_snapshots(run_dir):
        c, bodies = snap["contacts"], snap["bodies"]
        scale = float(np.abs(c["fn"]).mean())
        ids = bodies["id"].to_numpy()
        assert ids.min() == 0, "grains are bodies 0 on: there are no walls"
        for axis in ("fx", "fy"):
            on_body = pd.Series(0.0, index=ids)
            on_body = on_body.add(c.groupby("id2")[axis].sum(), fill_value=0.0)
            on_body = on_body.sub(c.groupby("id1")[axis].sum(), fill_value=0.0)
            residual = on_body.reindex(ids).to_numpy() - bodies[axis].to_numpy()
            assert np.abs(residual).max() < 1e-9 * scale, (snap["index"], axis)
        checked += 1
    assert checked >= 10


def test_the_cell_holds_the_confining_pressure_and_imposes_the_strain_rate(reference):
    """The servo on the cell's width holds the contacts' lateral stress at p to 1 % over the steady window (measured
    at 200 disks: -0.3 %), and the compaction ends at p along both axes within its tolerance; the cell's height
    closes at the imposed strain rate (to 1e-5: the cell integrates H' = -rate H step by step, measured 1e-6 off the
    continuous rate between rows 50 steps apart)."""
    run_dir = run_of(reference)
    summary = pd.read_csv(reference / "summary.csv").iloc[0]
    print(f"lateral stress / p - 1: {summary['lateral_stress'] / PRESSURE - 1.0:+.4f}")
    assert abs(summary["lateral_stress"] / PRESSURE - 1.0) <= 0.01
    history = store.read_table(run_dir / state.RESULT_FILE, "series")
    compacted = history[history["stage"] == "compaction"].iloc[-1]
    tolerance = store.read_attrs(run_dir / "result.h5")["params"]["compaction"]["stress_tolerance"]
    for axis in ("sxx", "syy"):
        assert abs(compacted[axis] / PRESSURE - 1.0) <= tolerance, (axis, compacted[axis])
    shear = history[history["stage"] == "shear"]
    height = 1.0 - shear["strain"].to_numpy()  # over the height at the shear's start
    rate = -np.diff(np.log(height)) / np.diff(shear["time"].to_numpy()) / engine_info(run_dir)["strain_rate"]
    print(f"cell's closing rate / the imposed one - 1: {rate.min() - 1:+.2e} to {rate.max() - 1:+.2e}")
    assert rate == pytest.approx(1.0, rel=1e-5)


def test_the_cell_runs_what_it_needs_and_its_guards_ran_in_every_stage(reference):
    """No walls: no ForceEngine and no wall functor in the engine list; the run says it used the cell; the guards
    and the dense series ran in the compaction and in the shear, the guards once more at each stage's end, and the
    runaway check at every controller call."""
    run_dir = run_of(reference)
    info = engine_info(run_dir)
    assert info["boundary"] == "periodic"
    assert "ForceEngine" not in info["engines"]
    assert info["engines"].count("PyRunner") == 1
    scene = invoke("scene", str(TINY), *PERIODIC)
    assert scene.exit_code == 0, scene.output
    assert "periodic_cell" in scene.output
    assert "Bo1_Wall_Aabb" not in scene.output
    assert "Ig2_Wall_Sphere_ScGeom" not in scene.output
    runs = info["task_runs"]
    for stage in ("compaction", "shear"):
        for task in ("guards", "history"):
            assert runs[stage][task] >= 1, (stage, task)
        assert runs[stage]["end_guards"] == 1, stage
        # The runaway check at every controller call: a call every 10 steps, a row of the series every 50.
        assert runs[stage]["runaway"] >= 4 * runs[stage]["history"], (stage, runs[stage])
    summary = pd.read_csv(reference / "summary.csv").iloc[0]
    assert summary["boundary"] == "periodic"


def test_a_guard_trips_in_the_cell(tmp_path, yade_available):
    """The guards watch a periodic run too: an overlap limit no run meets trips at the first check."""
    out = tmp_path / "c"
    result = invoke("sweep", str(TINY), "--out", str(out), *PERIODIC, "--set", "guards.max_overlap=1e-9")
    assert result.exit_code == 1, result.output
    table = pd.read_csv(out / "summary.csv")
    diagnostic = state.read_status(out / table["run_id"][0])["guard"]
    assert (diagnostic["guard"], diagnostic["stage"]) == ("overlap", "compaction")


def test_a_forced_blow_up_is_caught_in_the_cell(tmp_path, yade_available):
    """dt = 3 sqrt(m_min / kn), far above critical, in the cell (its servo called every step, so that the run is not
    refused): a guard stops it as unstable in the compaction, as between walls (test_hard_cases)."""
    out = tmp_path / "c"
    periodic = (*PERIODIC, "--set", "engine.control_period=1", "--set", "engine.fixed_timestep=3.0")
    result = invoke("sweep", str(TINY), "--out", str(out), "--set", "sweep.grid.s=[0.4]", *periodic)
    assert result.exit_code == 1, result.output
    table = pd.read_csv(out / "summary.csv")
    assert table["status"].tolist() == ["unstable"]
    guard = state.read_status(out / table["run_id"][0])["guard"]
    assert guard["guard"] in ("kinetic_energy", "non_finite", "overlap"), guard  # nothing is outside a cell
    assert guard["stage"] == "compaction"


def test_kill_9_mid_shear_in_the_cell_resumes_as_the_uninterrupted_run(tmp_path, reference):
    """The servo's state (its integrals, its last call) is in the checkpoint and the cell in YADE's saved scene:
    after kill -9 in the shear, the resumed run's series and snapshots are the uninterrupted run's as
    test_checkpoints holds them for walls (bitwise before the restart, 1e-12 of p in the first row after it)."""
    reference_dir = run_of(reference)
    out = tmp_path / "c"
    copy_packings(reference, out)
    proc = start(out, *PERIODIC)
    run_dir, pid, found = frozen_when(
        proc, out, sealed_in("shear", snapshots_after=True), what="a shear checkpoint and a snapshot after it"
    )
    assert len(snapshot_files(run_dir)) > found["snapshot_index"]
    stop(proc, pid, signal.SIGKILL)
    assert state.read_status(run_dir)["status"] == "interrupted"
    resumed = sweep(out, *PERIODIC)
    assert resumed.returncode == 0, resumed.stderr
    info = engine_info(run_dir)
    (restart,) = info["restarts"]
    assert (restart["stage"], restart["step"]) == ("shear", found["step"])
    assert_resumed_as_uninterrupted(
        run_dir,
        reference_dir,
        "shear",
        dict(restart, snapshot_index=found["snapshot_index"]),
        engine_info(reference_dir)["n_snapshots"],
    )
    assert not (run_dir / checkpoint.FOLDER).exists()


def test_every_figure_is_drawn_from_a_periodic_run(reference):
    """`granscalp plot` on the cell's campaign: every figure written and not blank (the packing and force figures
    draw the cell's grains, wrapped into it, and its contacts across the edges)."""
    import matplotlib.image

    result = invoke("plot", str(reference))
    assert result.exit_code == 0, result.output
    run_dir = run_of(reference)
    stems = ["fig1_grading_curves", "qp_vs_strain", f"fig2_packing_{run_dir.name}", f"fig4_forces_{run_dir.name}"]
    for stem in stems:
        pixels = matplotlib.image.imread(reference / "figures" / f"{stem}.png")
        assert pixels[..., :3].std() > 0.05, f"{stem} looks blank"


def test_compare_reads_a_scalping_campaign_run_in_the_cell(tmp_path, yade_available):
    """configs/scalping.yaml's prototype and first variant (scalped at 56 mm, in a 0.3 m device), tiny and in the
    cell: the sweep completes and `compare` gives the variant's difference with its interval."""
    import yaml

    from .conftest import ROOT

    raw = yaml.safe_load((ROOT / "configs" / "scalping.yaml").read_text())
    raw["sample"]["grading"] = str(ROOT / "configs" / raw["sample"]["grading"])
    raw["sample"]["min_width_ratio"] = 3.0
    raw["loading"].update(axial_strain=0.01, export_interval=0.005, steady_state_start=0.005, boundary="periodic")
    zipped = {key: values[:2] for key, values in raw["sweep"]["zip"].items()}
    zipped["sample.box_width_in_dmax"] = [4, None]
    zipped["sample.device_width"] = [None, 0.3]
    raw["sweep"].update(zip=zipped, replicates=1)
    raw["compaction"]["unbalanced_force"] = REST
    path = tmp_path / "scalping.yaml"
    path.write_text(yaml.safe_dump(raw))
    out = tmp_path / "c"
    result = invoke("sweep", str(path), "--out", str(out), "--jobs", "2")
    assert result.exit_code == 0, result.output
    table = pd.read_csv(out / "summary.csv")
    assert (table["boundary"] == "periodic").all()
    compared = invoke("compare", str(out))
    assert compared.exit_code == 0, compared.output
    assert "scalping at 56 mm" in compared.output
    assert "changes (q/p)* by" in compared.output


def test_kill_9_mid_compaction_in_the_cell_resumes_the_compaction_where_it_stopped(tmp_path, reference):
    """The servo of both axes in the compaction (its integrals, its last call, its contact modulus and when it was
    measured) is in the checkpoint: after kill -9 in the loaded compaction the series is the uninterrupted run's,
    bitwise up to the restart and to 1e-9 of p in the five rows after it.  After it the reloaded contacts are summed
    in another order, the servo feeds that difference back at every call, and chaos grows it (measured in the first
    row, up to 49 steps after the restart: 5e-17, 9e-16 and 3.3e-14 in three runs; then up to 8e-13 by the fifth).
    A servo restarted from rest changes the cell's rates at once, and with them the stress, by 1e-3 p or more."""
    theirs = series(run_of(reference), "compaction")
    # A restart once the grains carry a tenth of p (before that the cell closes at its largest rate, no servo
    # law at work, and every stress is 0).
    loaded = int(theirs.index[(theirs["p"] > 0.1 * PRESSURE).to_numpy()][0])
    run_dir, found = killed_and_resumed_in_compaction(tmp_path / "c", *PERIODIC, after_step=loaded)
    (restart,) = engine_info(run_dir)["restarts"]
    assert (restart["stage"], restart["step"]) == ("compaction", found["step"])
    ours = series(run_dir, "compaction")
    steps = ours.index.to_numpy()
    assert steps[0] < restart["step"] < steps[-1]
    before = steps[steps <= restart["step"]]
    pd.testing.assert_frame_equal(
        ours.loc[before, ["time", *STRESSES]], theirs.loc[before, ["time", *STRESSES]], rtol=0, atol=0
    )
    after = steps[steps > restart["step"]][:5]
    assert len(after) == 5
    gap = (ours.loc[after, STRESSES] - theirs.loc[after, STRESSES]).abs() / PRESSURE
    print(f"restart at step {restart['step']} (p > 0.1 p from {loaded}); after it: {gap.max(axis=1).to_numpy()}")
    assert (theirs.loc[after, "p"] > 0.0).all(), "the grains carry load in the rows compared (not 0 against 0)"
    assert gap.to_numpy().max() <= 1e-9, gap
