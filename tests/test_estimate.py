"""Cost estimates before a run: shear steps from the integration, core-hours from a measured rate."""

from __future__ import annotations

import json

import numpy as np
import pytest

from granscalp import estimate, store

from .conftest import TINY, invoke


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
    dry = invoke("sweep", str(TINY), "--out", str(tmp_path / "c"), "--dry-run")
    assert dry.exit_code == 0, dry.output
    assert f"at the rates of {target}" in dry.output
    assert "shear_core_h" in dry.output
