"""Cost estimates before a run: shear steps from the integration, core-hours from a measured rate."""

from __future__ import annotations

import itertools
import json

import numpy as np
import pandas as pd
import pytest

from granscalp import campaign, compaction_model, config, engine, estimate, execute, store

from .conftest import ROOT, TINY, invoke


def test_the_rate_is_interpolated_log_log_and_held_beyond_the_ends():
    calibration = {
        "points": [
            {"n_particles": 1000, "particle_steps_per_s": 4e6},
            {"n_particles": 10000, "particle_steps_per_s": 1e6},
        ]
    }
    assert estimate.rate(1000, calibration) == pytest.approx(4e6)
    assert estimate.rate(np.sqrt(1000 * 10000), calibration) == pytest.approx(2e6)
    assert estimate.rate(100, calibration) == pytest.approx(4e6)
    assert estimate.rate(70000, calibration) == pytest.approx(1e6)


def test_the_shipped_calibration_is_readable():
    data = json.loads(estimate.DEFAULT.read_text())
    assert len(data["points"]) >= 2
    assert all(p["particle_steps_per_s"] > 0 for p in data["points"])


@pytest.mark.slow
def test_estimated_shear_steps_are_the_engines(tiny_campaign):
    """The step count the dry run predicts is the one the engine took, run for run."""
    for run_dir in sorted(p.parent for p in tiny_campaign.glob("*/result.h5")):
        params = json.loads((run_dir / "params.json").read_text())
        info = json.loads((run_dir / "engine.json").read_text())
        d = np.asarray(params["diameters"])
        predicted = estimate.shear_steps(params, d)
        assert predicted == pytest.approx(info["shear_steps"], rel=2e-3)
        # The box-size estimate against the compacted box (the first shear row of the dense series).
        history = store.read_table(run_dir / "result.h5", "history")
        row = history[history["stage"].astype(str) == "shear"].iloc[0]
        width = (row["x_right"] - row["x_left"]) / d.max()
        assert estimate.box_width_in_dmax(d) == pytest.approx(width, rel=0.05)


@pytest.mark.slow
def test_calibrate_writes_the_rates_the_dry_run_then_uses(tmp_path, monkeypatch, yade_available):
    target = tmp_path / "cal.json"
    monkeypatch.setenv("GRANSCALP_CALIBRATION", str(target))
    result = invoke("calibrate", "--n", "120", "--n", "200", "--out", str(tmp_path / "runs"))
    assert result.exit_code == 0, result.output
    data = json.loads(target.read_text())
    assert [p["n_particles"] for p in data["points"]] == [120, 200]
    assert all(p["particle_steps_per_s"] > 1e4 for p in data["points"])
    # ... and each point's compaction rate, which the compaction's estimate then uses.
    assert all(p["compaction_particle_steps_per_s"] > 1e4 for p in data["points"])
    compaction = [p["compaction_particle_steps_per_s"] for p in data["points"]]
    assert [estimate.compaction_rate(n, data) for n in (120, 200)] == pytest.approx(compaction)
    dry = invoke("sweep", str(TINY), "--out", str(tmp_path / "c"), "--dry-run")
    assert dry.exit_code == 0, dry.output
    assert f"at the rates of {target}" in dry.output
    assert "shear_core_h" in dry.output
    # It records this boot and the machine probe: its own dry runs know it for this machine's.
    assert data["boot_id"] == estimate.boot_id()
    assert all(data[key] > 1e4 for key in estimate.PROBES)
    assert "probes (particle-steps per CPU second): " in result.output
    assert "machine: calibration measured on this machine (this boot)" in dry.output


# ------------------------------------------------------------------ estimates that know the machine
SMALL, LARGE = estimate.PROBES


def _check(monkeypatch, calibration, here=2.0e6, large=1.3e6, boot="boot-b"):
    monkeypatch.setattr(estimate, "boot_id", lambda: boot)
    monkeypatch.setattr(estimate, "probe_of_this_boot", lambda: {SMALL: here, LARGE: large})
    return estimate.machine_check(calibration)


def test_a_calibration_of_this_boot_is_this_machine_s_without_a_probe(monkeypatch):
    def no_probe():
        raise AssertionError("a calibration of this boot needs no probe")

    monkeypatch.setattr(estimate, "boot_id", lambda: "boot-a")
    monkeypatch.setattr(estimate, "probe_of_this_boot", no_probe)
    found = estimate.machine_check({"boot_id": "boot-a", "probe_particle_steps_per_s": 1.0})
    assert found["same"] is True
    assert found["ratio"] == 1.0


def test_another_machine_is_told_by_its_probe_and_its_estimate_scaled(monkeypatch):
    calibration = {"boot_id": "boot-a", "probe_particle_steps_per_s": 2.0e6}
    near = _check(monkeypatch, calibration, here=1.5e6)  # within PROBE_TOLERANCE: the same kind of machine
    assert near["same"] is True
    assert near["ratio"] == 1.0
    assert "granscalp calibrate --n" in near["text"]  # the probe is one size: the rest of the curve is unchecked
    slow = _check(monkeypatch, calibration, here=0.4e6)  # a machine 5x slower, as a user found one
    assert slow["same"] is False
    assert slow["ratio"] == pytest.approx(0.2)
    assert "FOREIGN" in slow["text"]
    assert "granscalp calibrate" in slow["text"]
    unknown = _check(monkeypatch, {"points": []})
    assert unknown["same"] is None
    assert "granscalp calibrate" in unknown["text"]
    calibration["points"] = [{"n_particles": 1000, "particle_steps_per_s": 1e6}]
    monkeypatch.setattr(estimate, "shear_steps", lambda params, diameters: 3.6e6)
    d = np.full(1000, 1e-3)
    assert estimate.shear_core_hours({}, d, calibration) == pytest.approx(1.0)  # 1000 x 3.6e6 / 1e6 s
    assert estimate.shear_core_hours({}, d, calibration, slow["ratio"]) == pytest.approx(5.0)


def test_a_machine_whose_rate_falls_sooner_with_n_is_told_by_the_large_probe(monkeypatch):
    """The case the 900-disk probe missed (README: 0.81x at 900 disks, 0.50x at 4,000): the 16,384-disk probe
    calls the calibration foreign, and the estimate is scaled by each probe's ratio at its size, log-log between."""
    calibration = {SMALL: 2.0e6, LARGE: 1.3e6, "points": [{"n_particles": 1000, "particle_steps_per_s": 1e6}]}
    same = _check(monkeypatch, calibration, here=1.9e6, large=1.2e6)
    assert same["same"] is True
    assert estimate.speed(same, 16384) == 1.0
    assert "0.95x (900 disks)" in same["text"]
    assert "0.92x (16,384 disks)" in same["text"]
    falls = _check(monkeypatch, calibration, here=1.9e6, large=0.65e6)
    assert falls["same"] is False
    assert "FOREIGN" in falls["text"]
    assert "0.50x (16,384 disks)" in falls["text"]
    assert falls["ratios"] == [[900, pytest.approx(0.95)], [16384, pytest.approx(0.5)]]
    assert estimate.speed(falls, 900) == pytest.approx(0.95)
    assert estimate.speed(falls, 100) == pytest.approx(0.95)  # held beyond the probes' sizes
    assert estimate.speed(falls, 70000) == pytest.approx(0.5)
    assert estimate.speed(falls, int(np.sqrt(900 * 16384))) == pytest.approx(np.sqrt(0.95 * 0.5), rel=1e-3)
    monkeypatch.setattr(estimate, "shear_steps", lambda params, diameters: 3.6e6)
    d = np.full(16384, 1e-3)
    unscaled = estimate.shear_core_hours({}, d, calibration)
    assert estimate.shear_core_hours({}, d, calibration, estimate.speed(falls, d.size)) == pytest.approx(2 * unscaled)
    # A machine slower at 900 disks only is foreign too: one probe beyond the tolerance is enough.
    assert _check(monkeypatch, calibration, here=0.5e6, large=1.3e6)["same"] is False


def test_a_probe_kept_without_the_large_one_is_measured_afresh(tmp_path, monkeypatch):
    monkeypatch.setenv("HOME", str(tmp_path))
    monkeypatch.setattr(estimate, "boot_id", lambda: "boot-a")
    calls = []
    monkeypatch.setattr(estimate, "probes", lambda: calls.append(1) or {SMALL: 2e6, LARGE: 1e6})
    estimate.probe_path().parent.mkdir(parents=True)
    estimate.probe_path().write_text(json.dumps({"boot_id": "boot-a", SMALL: 3e6}))  # an older version's file
    assert estimate.probe_of_this_boot() == {SMALL: 2e6, LARGE: 1e6}
    assert estimate.probe_of_this_boot() == {SMALL: 2e6, LARGE: 1e6}
    assert len(calls) == 1  # kept for the rest of the boot


@pytest.mark.slow
def test_the_probe_refuses_a_lattice_that_cannot_be_periodic(yade_available):
    with pytest.raises(estimate.EngineError, match="even SIDE"):
        engine.run_json(engine.SCRIPT_DIR / "probe.py", ["10", "3"])


def test_a_machine_that_cannot_probe_keeps_its_estimate_and_says_why(monkeypatch):
    def missing():
        raise estimate.EngineError("engine.build: expected YADE's 'yade' on PATH, got none")

    monkeypatch.setattr(estimate, "boot_id", lambda: "boot-b")
    monkeypatch.setattr(estimate, "probe_of_this_boot", missing)
    found = estimate.machine_check({"boot_id": "boot-a", "probe_particle_steps_per_s": 2.0e6})
    assert found["same"] is None
    assert found["ratio"] == 1.0
    assert "cannot probe this machine" in found["text"]
    assert "yade" in found["text"]


def test_the_shipped_calibration_has_its_machine_s_probe():
    data = json.loads(estimate.DEFAULT.read_text())
    assert all(data[key] > 0 for key in estimate.PROBES)
    assert "boot_id" not in data, "a shipped calibration must be probed on every machine, its own included"


@pytest.mark.slow
def test_the_dry_run_says_when_its_calibration_is_another_machine_s(tmp_path, monkeypatch, yade_available):
    """The real probe: a calibration whose probe ran 5x faster than this machine's is called foreign and its
    estimate is 5x that of the same calibration recorded at this machine's probe rate."""
    monkeypatch.setenv("HOME", str(tmp_path / "home"))  # this boot's probe measured afresh, kept there
    here = estimate.probe_of_this_boot()
    assert set(here) == set(estimate.PROBES)
    assert all(rate > 1e4 for rate in here.values())
    assert estimate.probe_path().is_file()
    assert estimate.probe_of_this_boot() == here
    hours = {}
    for name, factor in (("same", 1.0), ("fast", 5.0)):
        target = tmp_path / f"{name}.json"
        points = [{"n_particles": 1000, "particle_steps_per_s": 2e6}]
        target.write_text(json.dumps({"points": points, **{key: factor * rate for key, rate in here.items()}}))
        monkeypatch.setenv("GRANSCALP_CALIBRATION", str(target))
        dry = invoke("sweep", str(TINY), "--out", str(tmp_path / "c"), "--dry-run")
        assert dry.exit_code == 0, dry.output
        line = next(x for x in dry.output.splitlines() if x.startswith("estimate:"))
        hours[name] = float(line.split()[1])
        machine = next(x for x in dry.output.splitlines() if x.startswith("machine:"))
        assert ("FOREIGN" in machine) == (name == "fast"), machine
    assert hours["fast"] / hours["same"] == pytest.approx(5.0, rel=0.02)  # this machine is 5x slower


# ------------------------------------------------------------------ the compaction's estimate
def test_the_compaction_fit_recovers_a_known_law_and_fits_only_what_its_rows_vary_in():
    """Rows made from a known law (with a known scatter) give back its coefficients within their errors; a term
    the rows do not vary in (here the boundary) is not fitted, and its fact is then reported as outside."""
    rng = np.random.default_rng(7)
    law = {"intercept": 4.0, "log_n": 0.25, "log_grading": 0.2, "log_kappa": 0.1, "log_rest": -0.35, "growth": 0.1}
    rows = []
    for n in (1000, 4000, 10000, 70000):
        for grading in (1.2, 1.6, 2.5):
            for kappa, rest, method in itertools.product((1e3, 1e4, 1e5), (0.01, 0.2), ("servo", "growth")):
                fact = {
                    "n_particles": n,
                    "grading": grading,
                    "kappa": kappa,
                    "rest": rest,
                    "method": method,
                    "boundary": "walls",
                    "inertial_steps": 500.0 * grading,
                }
                log_ratio = law["intercept"] + sum(
                    c * compaction_model.TERMS[t](fact) for t, c in law.items() if t != "intercept"
                )
                rows.append(fact | {"steps": fact["inertial_steps"] * np.exp(log_ratio + rng.normal(0.0, 0.1))})
    model = compaction_model.fit(rows)
    assert set(model["coefficients"]) == set(law)  # no "periodic": every row is walled
    for term, value in law.items():
        assert abs(model["coefficients"][term] - value) < 3 * model["standard_errors"][term], term
    assert model["residual_sd_log"] == pytest.approx(0.1, rel=0.25)
    cell = rows[0] | {"boundary": "periodic", "n_particles": 200}
    assert compaction_model.outside(model, cell) == [("n_particles", 200), ("boundary", "periodic")]
    assert compaction_model.outside(model, rows[0]) == []
    found = compaction_model.outside(model, cell) + compaction_model.outside(model, cell | {"n_particles": 400})
    assert compaction_model.describe_outside(model, found) == [
        "2 packings at N 200-400 (measured 1e+03-7e+04)",
        "2 packings at boundary periodic (measured walls)",
    ]


def test_the_shipped_compaction_fit_is_the_fit_of_its_table_and_the_table_that_of_its_sources():
    """``compaction_steps.json`` is what ``benchmarks.compaction_cost`` fits to docs/measurements/compaction_steps.csv,
    and that table's rows from the kept measurements are what the collector reads from them again."""
    from benchmarks import compaction_cost

    table = pd.read_csv(ROOT / compaction_cost.TABLE)
    shipped = compaction_model.load()
    refit = compaction_model.fit(table.to_dict("records"))
    assert shipped["rows"] == refit["rows"] == len(table)
    for term, value in refit["coefficients"].items():
        assert shipped["coefficients"][term] == pytest.approx(value, rel=1e-9), term
    assert shipped["residual_sd_log"] == pytest.approx(refit["residual_sd_log"], rel=1e-9)
    again = pd.DataFrame(compaction_cost.kept_rows(ROOT / compaction_cost.MEASUREMENTS))
    kept = table[~table["source"].str.contains(r"\(20\d\d-", regex=True)]  # rows of folders name their date
    key = compaction_cost.KEY
    merged = kept.merge(again, on=key, how="outer", indicator=True, suffixes=("", "_again"))
    assert (merged["_merge"] == "both").all(), merged[merged["_merge"] != "both"][key]
    assert np.allclose(merged["inertial_steps"], merged["inertial_steps_again"], rtol=1e-6)


@pytest.mark.slow
def test_the_compaction_estimate_is_the_engines_within_the_fit_s_scatter(tiny_campaign):
    """The steps the dry run prices a packing at against the steps the engine took to make it: within three of
    the fit's residual sds (of log steps) for each of tiny.yaml's packings (300 disks: below the fit's sizes)."""
    model = compaction_model.load()
    runs = sorted(p.parent for p in tiny_campaign.glob("*/result.h5"))
    assert len(runs) == 2
    for run_dir in runs:
        params = json.loads((run_dir / "params.json").read_text())
        made = json.loads((run_dir / "engine.json").read_text())["preparation"]["compaction_steps"]
        predicted = estimate.compaction_steps(params, np.asarray(params["diameters"]), model)
        print(run_dir.name, "engine", made, "estimate", round(predicted))
        assert abs(np.log(made / predicted)) < 3 * model["residual_sd_log"], (run_dir.name, made, predicted)


def test_the_dry_run_prices_each_packing_once_and_a_made_one_not_at_all(tmp_path, monkeypatch):
    """Two runs that differ in a shear-only key share a packing: only the first is priced; once the packing file
    exists, neither is; the total is the shear's plus the compaction's."""
    monkeypatch.setenv("GRANSCALP_CALIBRATION", str(tmp_path / "none.json"))  # the shipped calibration
    grid = "sweep.grid={s: [0.2], loading.inertial_number: [1.0e-3, 5.0e-4]}"
    folder = tmp_path / "c"
    cfg = config.load(TINY, [grid])
    monkeypatch.setattr(estimate, "machine_check", lambda calibration: {"same": True, "ratio": 1.0, "text": "-"})
    first = execute.preview(cfg, folder, execute.LocalBackend(1))
    priced = [row for row in first.rows if row["compaction_steps"]]
    assert len(first.rows) == 2
    assert len(priced) == 1
    assert first.packings_to_make == 1
    assert first.compaction_core_hours == pytest.approx(priced[0]["compaction_core_h"])
    assert first.compaction_core_hours > 0
    assert first.core_hours == pytest.approx(first.shear_core_hours + first.compaction_core_hours)
    packing = campaign.packing_path(folder, first.plan.runs[0])
    packing.parent.mkdir(parents=True)
    packing.write_bytes(b"")
    again = execute.preview(cfg, folder, execute.LocalBackend(1))
    assert again.packings_to_make == 0
    assert again.compaction_core_hours == 0.0
    assert again.core_hours == pytest.approx(first.shear_core_hours)


def test_the_shipped_calibration_s_points_are_the_one_thread_means_of_the_scaling_rows():
    from benchmarks.calibration_points import points

    table = pd.DataFrame(
        {
            "n_particles": [1000, 1000, 1000, 1000, 30000, 30000],
            "s": [0.2, 0.8, 0.2, 0.2, 0.2, 0.2],
            "threads": [1, 1, 2, 1, 1, 1],
            "status": ["completed"] * 4 + ["completed", "failed"],
            "particle_steps_per_s": [2e6, 3e6, 9e6, 4e6, 1e6, 5e6],
            "foreign_cores": [0.0, 0.3, 0.0, 0.1, 0.05, 0.0],
        }
    )
    found = points([table.iloc[:3], table.iloc[3:]])
    assert found == [
        {
            "n_particles": 1000,
            "particle_steps_per_s": pytest.approx(3e6),
            "size_spans": [0.2, 0.8],
            "rows": 3,
            "foreign_cores_max": 0.3,
        },
        {
            "n_particles": 30000,
            "particle_steps_per_s": pytest.approx(1e6),
            "size_spans": [0.2],
            "rows": 1,
            "foreign_cores_max": 0.05,
        },
    ]
