"""Effects and preparation reuse on tiny real-YADE scenes."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from granscalp import store

from .conftest import REST, SHORT, snapshot_bytes, sweep_summary

pytestmark = pytest.mark.slow


sweep = sweep_summary


def engine_info(out) -> dict:
    return {p.parent.name: json.loads(p.read_text()) for p in out.glob("*/engine.json")}


@pytest.mark.parametrize("gravity", [1.0, None])
def test_gravity_deposits_grains_and_its_absence_leaves_them_in_place(tmp_path, gravity):
    """Gravity 1 m/s^2: the weight stays small beside p = 10 kPa, so the packing can come to rest."""
    out = tmp_path / "c"
    sweep(
        out,
        *SHORT,
        "--set",
        "sweep.grid.s=[0.4]",
        "--set",
        "compaction.deposition_steps=3000",
        "--set",
        "compaction.friction=0.3",
        "--set",
        f"effects.gravity={'null' if gravity is None else gravity}",
    )
    (info,) = engine_info(out).values()
    deposition = info["preparation"]["deposition"]
    drop = deposition["mean_y_before"] - deposition["mean_y_after"]
    if gravity is None:
        assert drop == 0.0, "without gravity nothing moves the grains during deposition"
        assert "GravityEngine" not in info["engines"]
    else:
        assert drop > 0.01, f"grains fell only {drop} m"
        assert "GravityEngine" in info["engines"]


def test_rolling_resistance_raises_the_steady_shear_strength(tmp_path):
    """Rolling resistance 0.3 against none, 200 disks to 3 % (the window from 1.5 %).  Measured on tiny.yaml's
    300 disks to 4 %: (q/p)* 0.315 +- 0.005 against 0.613 +- 0.004, a difference 16x the three combined standard
    errors asserted, so the smaller scene (a third of the cost) keeps the test's power."""
    out = tmp_path / "c"
    table = sweep(
        out,
        "--set",
        "sample.n_particles=200",
        "--set",
        "loading.axial_strain=0.03",
        "--set",
        "loading.steady_state_start=0.015",
        "--set",
        f"compaction.unbalanced_force={REST}",
        "--set",
        "effects.contact_damping=null",
        "--set",
        "effects.global_damping=0.1",
        "--set",
        "sweep.grid={effects.rolling_resistance: [0.0, 0.3]}",
        "--jobs",
        "2",
    )
    free = table[table["effects.rolling_resistance"] == 0.0].iloc[0]
    rolling = table[table["effects.rolling_resistance"] == 0.3].iloc[0]
    noise = np.hypot(free["qp_star_sem"], rolling["qp_star_sem"])
    print(f"(q/p)*: free {free['qp_star']:.3f} +- {free['qp_star_sem']:.3f}, rolling {rolling['qp_star']:.3f}")
    assert rolling["qp_star"] - free["qp_star"] > 3 * noise, (free["qp_star"], rolling["qp_star"], noise)


def test_shear_sweep_compacts_once_and_reuse_is_bitwise_identical_to_fresh(tmp_path):
    shared = tmp_path / "shared"
    small = ["--set", "sample.n_particles=150"]  # reuse needs no size
    sweep(shared, *SHORT, *small, "--set", "sweep.grid={material.friction: [0.3, 0.4]}", "--jobs", "1")
    info = engine_info(shared)
    assert sorted(i["packing"] for i in info.values()) == ["made", "reused"]
    assert len({i["packing_key"] for i in info.values()}) == 1
    assert len(list((shared / "packings").glob("*.yade.gz"))) == 1
    reused_id = next(k for k, i in info.items() if i["packing"] == "reused")

    fresh = tmp_path / "fresh"
    sweep(fresh, *SHORT, *small, "--set", "sweep.grid={material.friction: [0.4]}")
    (fresh_id,) = engine_info(fresh)
    assert engine_info(fresh)[fresh_id]["packing"] == "made"
    assert fresh_id == reused_id, "same parameters, same run id"
    a, b = snapshot_bytes(shared / reused_id), snapshot_bytes(fresh / fresh_id)
    assert a.keys() == b.keys()
    for name in a:
        for key in a[name]:
            assert a[name][key] == b[name][key], f"{name}:{key} differs"
    ra = store.read_table(shared / reused_id / "result.h5", "reduced")
    rb = store.read_table(fresh / fresh_id / "result.h5", "reduced")
    pd.testing.assert_frame_equal(ra, rb, check_exact=True)


def test_changing_a_preparation_parameter_recompacts(tmp_path):
    out = tmp_path / "c"
    small = ["--set", "sample.n_particles=150"]  # a key needs no size
    sweep(out, *SHORT, *small, "--set", "sweep.grid.s=[0.4]")
    sweep(out, *SHORT, *small, "--set", "sweep.grid.s=[0.4]", "--set", "compaction.stress_tolerance=0.02")
    infos = engine_info(out)
    assert len(infos) == 2
    assert [i["packing"] for i in infos.values()] == ["made", "made"]
    assert len({i["packing_key"] for i in infos.values()}) == 2
    assert len(list((out / "packings").glob("*.yade.gz"))) == 2


def test_run_folder_holds_a_script_that_reproduces_the_run(tmp_path):
    out = tmp_path / "c"
    sweep(out, *SHORT, "--set", "sweep.grid.s=[0.4]")
    (run_dir,) = [p.parent for p in out.glob("*/run.sh")]
    text = (run_dir / "run.sh").read_text()
    assert "biaxial.py params.json" in text
    params = json.loads((run_dir / "params.json").read_text())
    assert params["scene"]["engines"][0]["class"] == "ForceResetter"
    assert len(params["diameters"]) == 300
