"""The shear's start and the absorbing walls (``loading.start``, ``loading.absorber``; yade_scripts/drive.py), on the
real engine: the paper's impulsive start rings, a ramped start with absorbing walls does not, the mean load on the
walls is the paper's, the drive acts in every step of the shear, and a run with absorbing walls resumes from a
shear checkpoint as the uninterrupted run.
"""

from __future__ import annotations

import json
import shutil
import signal
import subprocess
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from granscalp.yade_scripts import checkpoint

from granscalp import state

from .conftest import copy_packings, engine_info, frozen_when, shared, sweep_summary
from .test_checkpoints import FIRST_ROW_GAP, STRESSES, sealed_in, series, start, stop, sweep

# One worker runs the module: its shared fixtures are made there.
pytestmark = [pytest.mark.slow, pytest.mark.xdist_group("drive")]

STARTS = "{loading.start: [impulsive, ramp, affine], loading.absorber: [null, 1.0, null]}"
ABSORBING = ("--set", "loading.start=ramp", "--set", "loading.absorber=1.0")


@pytest.fixture(scope="module")
def starts(tmp_path_factory, yade_available) -> pd.DataFrame:
    """One packing of 300 disks sheared to 4 % three ways (tiny.yaml's shear: the window from 2 %): the paper's
    impulsive start, a ramped start with absorbing walls, and an impulsive start with the grains' affine velocity
    field."""

    def make(folder: Path) -> None:
        table = sweep_summary(folder / "c", "--set", "sweep.grid={s: [0.5]}", "--set", f"sweep.zip={STARTS}")
        assert (table["status"] == "completed").all(), table

    out = shared(tmp_path_factory, "drive_starts", make) / "c"
    table = pd.read_csv(out / "summary.csv")
    table["run_dir"] = [out / run_id for run_id in table["run_id"]]
    return table.set_index("loading.start")


def test_an_impulsive_start_rings_and_a_ramped_start_with_absorbing_walls_does_not(starts):
    """The wave the start makes: the rms of the instantaneous gap between the contacts' syy and the driven walls'
    over the first 0.5 % of strain (a quasi-static sample has none; the stress swinging with the wave makes it).  The
    paper's start makes a measurable one; the ramped, absorbing start cuts it below a quarter (measured here: 0.049
    against 0.0059), and the affine start below a half (0.0095)."""
    impulsive = starts.loc["impulsive", "start_gap_rms"]
    absorbing = starts.loc["ramp", "start_gap_rms"]
    affine = starts.loc["affine", "start_gap_rms"]
    print(f"start_gap_rms: impulsive {impulsive:.4f}, ramp + absorber {absorbing:.4f}, affine {affine:.4f}")
    assert impulsive >= 0.01, "the paper's impulsive start makes a measurable wave"
    assert absorbing <= 0.25 * impulsive
    assert affine <= 0.5 * impulsive
    # The same packing each time: the starts differ, not the samples.
    compacted = starts["solid_fraction_compacted"].to_numpy()
    assert (compacted == compacted[0]).all()


def test_the_starts_load_the_sample_as_the_exported_contacts_say(starts):
    """``reduce.shear_start`` (the contacts' stress over p before the steady window, in ``summary.csv``) against the
    snapshots of the same stretch, whose stress is summed from the exported contacts (not the series' getStress):
    every snapshot lies within the extremes the summary reports (the test prints them).  At 300 disks and
    kappa = 1e4 the syy maximum is the flow's peak whatever the start (2.77 p impulsive, 2.80 p ramped, measured
    here); the start's spike is a large, stiff sample's (4,000 disks, kappa = 1e5: README)."""
    from granscalp import store

    for kind, row in starts.iterrows():
        reduced = store.read_table(Path(row["run_dir"]) / "result.h5", "reduced")
        pressure = json.loads((Path(row["run_dir"]) / "params.json").read_text())["loading"]["confining_pressure"]
        before = reduced[(reduced["stage"] == "shear") & (reduced["strain"] < 0.02 - 1e-9)]
        assert len(before) >= 3, kind
        for name, column in (("sxx", "start_sxx"), ("syy", "start_syy")):
            values = before[name].to_numpy() / pressure
            assert values.max() <= row[f"{column}_max"] * (1 + 1e-9), (kind, name)
        sxx = before["sxx"].to_numpy() / pressure
        assert sxx.min() >= row["start_sxx_min"] * (1 - 1e-9), kind
        assert row["start_sxx_min"] <= row["start_sxx_max"]
        assert 0.0 <= row["start_syy_max_strain"] < 0.02
    for kind, row in starts.iterrows():
        print(
            f"{kind}: sxx {row['start_sxx_min']:.3f}-{row['start_sxx_max']:.3f} p, syy up to "
            f"{row['start_syy_max']:.3f} p at strain {row['start_syy_max_strain']:.4f}"
        )


def test_the_bias_analysis_reads_runs_and_its_own_tables_alike(starts, tmp_path):
    """``benchmarks.quasistatic`` on real runs: its (q/p)* (recomputed from each run's series) is the summary's, and
    a table it wrote (the measurement kept once the run folders are gone) read beside the folder counts each run
    once, the paper's walls (no absorber: None in a run, NaN in a table) one setting."""
    from benchmarks import quasistatic

    folder = starts["run_dir"].iloc[0].parent
    runs = quasistatic.table(folder)
    assert len(runs) == 3
    by_start = runs.set_index("start")
    for kind in ("impulsive", "ramp", "affine"):
        assert by_start.loc[kind, "qp_star"] == pytest.approx(starts.loc[kind, "qp_star"], rel=1e-12)
    runs.to_csv(tmp_path / "kept.csv", index=False)
    both = quasistatic.table(tmp_path / "kept.csv", folder)
    assert len(both) == 3
    assert sorted(quasistatic.setting(both)) == ["affine/none", "impulsive/none", "ramp/1"]
    d = quasistatic.differences(both).set_index("boundary")
    expected = starts.loc["ramp", "qp_star"] - starts.loc["impulsive", "qp_star"]
    assert d.loc["ramp/1", "d_qp_star"] == pytest.approx(expected, rel=1e-9)


def test_the_absorbing_walls_hold_the_papers_mean_load(starts):
    """The dashpots act on fluctuations only: over the steady window the lateral walls' stress is p to 1 %, and the
    contacts' stress is the walls' to 1 % (both normal components), as for the paper's walls.  (Over a window of
    1 % of strain at this size it was 1.3 % off: the lateral dashpots also meet the slow fluctuations of the
    sample's dilation, and their force averages out as 1 / window; README.)"""
    run = starts.loc["ramp"]
    pressure = 1.0e4  # tiny.yaml's loading.confining_pressure (the default)
    print(f"lateral stress / p - 1: absorbing {run['lateral_stress'] / pressure - 1.0:+.4f}")
    assert abs(run["lateral_stress"] / pressure - 1.0) <= 0.01, run["lateral_stress"]
    assert abs(run["sxx_gap_steady"]) <= 0.01
    assert abs(run["syy_gap_steady"]) <= 0.01
    paper = starts.loc["impulsive"]
    assert abs(paper["lateral_stress"] / pressure - 1.0) <= 0.01


def test_the_drive_acts_in_every_step_of_the_shear_and_only_where_asked(starts):
    """The drive's runner is in the scene only where the start is ramped or the walls absorb, and there it ran in
    every step of the shear (its own count against the engine's shear steps); its estimates are recorded."""
    for kind, run in starts.iterrows():
        info = engine_info(Path(run["run_dir"]))
        runners = info["engines"].count("PyRunner")
        drive = info["drive"]
        assert drive["start"] == kind
        if kind == "ramp":
            assert runners == 2, info["engines"]
            assert drive["steps"] == info["shear_steps"] > 0
            assert drive["absorber"] == 1.0
            assert len(drive["dashpots"]) == 2
            assert min(drive["dashpots"]) > 0
            assert drive["ramp_time_s"] == pytest.approx(3.0 * drive["wave_period_estimate_s"], rel=1e-12)
            # The engine's estimate (YADE's contacts at the shear's first step, each contact's kn and ks) against the
            # reduction's (the compacted snapshot's contacts, the configured stiffnesses): one packing, two readings.
            print(
                f"period estimate: engine {drive['wave_period_estimate_steps']:.2f} steps, "
                f"host {run['wave_period_estimate_steps']:.2f}"
            )
            assert run["wave_period_estimate_steps"] == pytest.approx(drive["wave_period_estimate_steps"], rel=0.01)
            # The springs toward the drive's position keep the walls' mean rate the drive's: over the steady window
            # the axial strain grows at the configured rate to 1 % (the walls sit behind the drive by the springs'
            # stretch L / K, which moves only as the load does: here 5 % of the drive's travel at the end).
            shear = series(Path(run["run_dir"]), "shear")
            window = shear[shear["strain"] >= 0.02]
            rate = np.polyfit(window["time"], window["strain"], 1)[0]
            lags = np.abs(drive["wall_lag_m"]) / drive["drive_travel_m"]
            print(
                f"strain rate / the drive's: {rate / info['strain_rate']:.4f}; walls behind it by {lags} of its travel"
            )
            assert rate == pytest.approx(info["strain_rate"], rel=0.01)
        else:
            assert runners == 1, info["engines"]
            assert drive["steps"] == 0
            assert np.isfinite(run["wave_period_estimate_steps"])


@pytest.fixture(scope="module")
def absorbing_reference(tmp_path_factory, yade_available) -> Path:
    """test_checkpoints' scene (200 disks to 2 %) with a ramped start and absorbing walls, uninterrupted."""

    def make(folder: Path) -> None:
        done = sweep(folder, *ABSORBING, "--set", "execution.checkpoint_minutes=null")
        assert done.returncode == 0, done.stderr

    return shared(tmp_path_factory, "drive_reference", make)


def ramp_inertial_stress_from_the_host(run_dir: Path) -> float:
    """M v pi / (16 W t T_r p) of a ramped run from what the host has: the grains' mass from the sampled
    diameters, the box from the compacted packing's snapshot (the shear starts from it), v = the strain rate times
    its height, T_r the engine's."""
    from granscalp import store

    params, info = json.loads((run_dir / "params.json").read_text()), engine_info(run_dir)
    result = run_dir / state.RESULT_FILE
    key = next(k for k, _, stage in store.snapshot_strains(result) if stage == "compaction")
    walls = store.read_snapshot_h5(result, key)["walls"]
    width, height = walls["x_right"] - walls["x_left"], walls["y_top"] - walls["y_bottom"]
    sample, loading = params["sample"], params["loading"]
    mass = sum(sample["density"] * np.pi * (d / 2.0) ** 2 * sample["thickness"] for d in params["diameters"])
    velocity = info["strain_rate"] * height
    ramp = info["drive"]["ramp_time_s"]
    return mass * velocity * np.pi / (16.0 * width * sample["thickness"] * ramp * loading["confining_pressure"])


def test_a_ramp_floored_by_its_inertial_stress_lasts_as_long_as_that_stress_asks(tmp_path, absorbing_reference):
    """``loading.ramp_inertial_stress``: the engine's estimate of its ramp's inertial stress is the host's (the
    mass, box and rate it reports); asked for a quarter of the default ramp's, the same packing ramps 4x as long,
    at the stress asked, and the ramp still ends (the drive at full speed in the window)."""
    (reference_dir,) = [p.parent for p in absorbing_reference.glob("*/result.h5")]
    default = engine_info(reference_dir)["drive"]
    assert default["ramp_time_s"] == pytest.approx(3.0 * default["wave_period_estimate_s"], rel=1e-12)
    host = ramp_inertial_stress_from_the_host(reference_dir)
    print(f"the default ramp's inertial stress: engine {default['ramp_inertial_stress']:.6f} p, host {host:.6f} p")
    # The snapshot is the compaction's last step, the engine's estimate the shear's first: where the reference made
    # its packing (not reused), one step of the walls' motion separates the two boxes (the estimate 1.4e-7 apart at 300
    # disks); a slip in the formula's constants would be of order 1.
    assert default["ramp_inertial_stress"] == pytest.approx(host, rel=1e-6)
    asked = default["ramp_inertial_stress"] / 4.0
    out = tmp_path / "c"
    copy_packings(absorbing_reference, out)
    done = sweep(out, *ABSORBING, "--set", f"loading.ramp_inertial_stress={asked!r}")
    assert done.returncode == 0, done.stderr
    (run_dir,) = [p.parent for p in out.glob("*/result.h5")]
    floored = engine_info(run_dir)["drive"]
    assert floored["wave_period_estimate_s"] == pytest.approx(default["wave_period_estimate_s"], rel=1e-12)
    assert floored["ramp_time_s"] == pytest.approx(4.0 * default["ramp_time_s"], rel=1e-9)
    assert floored["ramp_inertial_stress"] == pytest.approx(asked, rel=1e-9)
    shear = series(run_dir, "shear")
    assert shear["time"].iloc[-1] - shear["time"].iloc[0] > floored["ramp_time_s"]


def test_kill_9_mid_shear_with_absorbing_walls_resumes_as_the_uninterrupted_run(tmp_path, absorbing_reference):
    """The drive's state (running means, estimates, ramp) is in the checkpoint: after kill -9 in the shear the
    resumed run's series is the uninterrupted run's, the first row after the restart to the order in which
    reloaded contacts are summed and the chaos of 1-50 steps (FIRST_ROW_GAP of p), the next four to 1e-9
    (test_checkpoints' reasoning).  A drive restarted from scratch (means reset to p W t, the ramp started again)
    moves the walls by its dashpots' forces at once, orders of magnitude above either bound."""
    (reference_dir,) = [p.parent for p in absorbing_reference.glob("*/result.h5")]
    out = tmp_path / "c"
    copy_packings(absorbing_reference, out)
    proc = start(out, *ABSORBING)
    run_dir, pid, found = frozen_when(proc, out, sealed_in("shear"), what="a shear checkpoint")
    stop(proc, pid, signal.SIGKILL)
    assert state.read_status(run_dir)["status"] == "interrupted"
    resumed = sweep(out, *ABSORBING)
    assert resumed.returncode == 0, resumed.stderr
    (restart,) = engine_info(run_dir)["restarts"]
    assert restart["stage"] == "shear"
    assert restart["step"] == found["step"]
    assert found["strain"] > 0.0
    ours, theirs = series(run_dir, "shear"), series(reference_dir, "shear")
    # The walls move by their springs and dashpots (they sit behind the drive by the load over the springs'
    # stiffness), so the step the target strain is reached at is chaos's after the restart (measured: 400 steps
    # of 30,000 apart); both reach it, and up to the shorter run's end the rows are at the same steps.
    n = min(len(ours), len(theirs))
    for folder in (run_dir, reference_dir):
        assert engine_info(folder)["target"]["stop_strain"] >= 0.02 - 1e-9
    steps = ours.index.to_numpy()[:n]
    assert list(steps) == list(theirs.index[:n]), "rows at the same steps, none lost or twice"
    before = steps[steps <= restart["step"]]
    pd.testing.assert_frame_equal(ours.loc[before, STRESSES], theirs.loc[before, STRESSES], rtol=0, atol=0)
    after = steps[steps > restart["step"]][:5]
    assert len(after) == 5
    gap = (ours.loc[after, STRESSES] - theirs.loc[after, STRESSES]).abs().div(theirs.loc[after, "p"], axis=0)
    print(f"after the restart: {gap.max(axis=1).to_numpy()}")
    assert gap.iloc[0].max() <= FIRST_ROW_GAP, gap
    assert gap.to_numpy().max() <= 1e-9, gap
    info = engine_info(run_dir)
    assert info["drive"]["steps"] == info["shear_steps"]
    assert info["drive"]["wave_period_estimate_s"] == engine_info(reference_dir)["drive"]["wave_period_estimate_s"]
    assert not (run_dir / checkpoint.FOLDER).exists()
    assert np.isfinite(ours["p"]).all()


def test_the_engine_runs_no_pyrunner_command_but_its_own(starts, tmp_path):
    """The scene description is data: a params.json whose runner carries any other command is refused by the engine
    before any step (exit 1, the command named), and the command never runs."""
    run_dir = tmp_path / "tampered"
    shutil.copytree(Path(starts.loc["ramp", "run_dir"]), run_dir)
    marker = tmp_path / "ran"
    params = json.loads((run_dir / "params.json").read_text())
    (runner,) = params["scene"]["shear_engines"]
    runner["args"]["command"] = f"open({str(marker)!r}, 'w').close()"
    for spec in params["scene"]["engines"]:
        if spec["class"] == "PyRunner":
            spec["args"]["command"] = runner["args"]["command"]
    (run_dir / "params.json").write_text(json.dumps(params))
    done = subprocess.run(["sh", str(run_dir / "run.sh")], capture_output=True, text=True, timeout=600)
    assert done.returncode == 1, done.stderr
    assert "is not one of" in done.stderr
    assert runner["args"]["command"] in done.stderr
    assert not marker.exists()
