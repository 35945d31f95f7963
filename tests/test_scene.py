"""Scenes assembled from declared effects: golden engine lists, and the preparation key."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from granscalp import config, scene, sweep

GOLDEN = Path(__file__).parent / "golden"
SCENES = {
    "paper": {},
    "gravity": {"gravity": 9.81},
    "rolling_resistance": {"rolling_resistance": 0.2, "contact_damping": None, "global_damping": 0.1},
    "wall_friction": {"wall_friction": 0.3},
    "cohesion": {"cohesion": 1.0e3, "contact_damping": None, "global_damping": 0.1},
    "every_effect_at_zero": {
        "gravity": 0.0,
        "rolling_resistance": 0.0,
        "cohesion": 0.0,
        "contact_damping": None,
        "global_damping": 0.0001,
        "energy_tracking": True,
    },
}


def params_for(effects: dict, **sections) -> dict:
    if effects.get("gravity"):
        sections.setdefault("compaction", {"friction": 0.3})
    raw = {"effects": effects, "sweep": {"grid": {"s": [0.5]}}, **sections}
    return sweep.expand(config.from_dict(raw))[0].params


@pytest.mark.parametrize("name", list(SCENES))
def test_engine_list_matches_its_golden_file(name):
    text = "\n".join(scene.describe(scene.assemble(params_for(SCENES[name]), mean_radius=0.05))) + "\n"
    path = GOLDEN / f"scene_{name}.txt"
    if os.environ.get("GRANSCALP_UPDATE_GOLDEN"):
        path.write_text(text)
    assert text == path.read_text(), f"engine list of {name} changed; GRANSCALP_UPDATE_GOLDEN=1 rewrites {path}"


def classes(name: str) -> list[str]:
    described = scene.assemble(params_for(SCENES[name]), mean_radius=0.05)
    found = [m["class"] for m in described["materials"].values()]
    for engine in described["engines"]:
        found.append(engine["class"])
        for group in ("functors", "geoms", "physics", "laws"):
            found += [f["class"] for f in engine.get(group, [])]
    return found


def test_the_papers_scene_carries_no_unused_effect():
    found = classes("paper")
    assert "GravityEngine" not in found
    assert not any("CohFrict" in c or "6D" in c for c in found), "the cheap frictional law without rolling/cohesion"
    described = scene.assemble(params_for({}), mean_radius=0.05)
    newton = next(e for e in described["engines"] if e["class"] == "NewtonIntegrator")
    assert newton["args"]["damping"] == 0.0
    assert described["track_energy"] is False
    assert described["effects"] == ["contact_damping"]


def test_a_compaction_by_growth_is_named_in_the_scene_and_adds_no_engine():
    grown = scene.assemble(params_for({}, compaction={"method": "growth"}), 0.05)
    served = scene.assemble(params_for({}), 0.05)
    assert "growth_compaction" in grown["effects"]
    assert "growth_compaction" not in served["effects"]
    assert grown["engines"] == served["engines"]  # the controller grows the disks: no engine of its own


def test_effects_add_exactly_their_engines():
    assert "GravityEngine" in classes("gravity")
    assert "Law2_ScGeom6D_CohFrictPhys_CohesionMoment" in classes("rolling_resistance")
    assert "GravityEngine" not in classes("rolling_resistance")
    walls = scene.assemble(params_for(SCENES["wall_friction"]), 0.05)["materials"]["walls"]["args"]
    assert walls["frictionAngle"] > 0


def test_preparation_key_ignores_shear_parameters_only():
    base = params_for({})
    key = scene.preparation_key(base, "0" * 64)
    for section, name, value in [
        ("material", "friction", 0.2),
        ("loading", "inertial_number", 1e-2),
        ("loading", "axial_strain", 0.2),
        ("loading", "steady_state_start", 0.1),
        ("engine", "threads", 2),  # not physics: the thread variants of a run share its packing
    ]:
        changed = {**base, section: {**base[section], name: value}}
        assert scene.preparation_key(changed, "0" * 64) == key, f"{section}.{name} is a shear parameter"
    for section, name, value in [
        ("sample", "seed", 2),
        ("sample", "size_span", 0.6),
        ("compaction", "stress_tolerance", 0.02),
        ("loading", "confining_pressure", 2e4),
        ("loading", "boundary", "periodic"),  # the cell compacts its own packing
        ("material", "stiffness_level", 1e5),
        ("effects", "contact_damping", 0.5),
        ("compaction", "method", "growth"),
        ("compaction", "growth_gain", 1.0),
    ]:
        changed = {**base, section: {**base[section], name: value}}
        assert scene.preparation_key(changed, "0" * 64) != key, f"{section}.{name} changes the preparation"


@pytest.mark.parametrize(
    ("loading", "runner"),
    [({}, False), ({"start": "affine"}, False), ({"start": "ramp"}, True), ({"absorber": 0.4}, True)],
)
def test_the_shear_drive_adds_its_runner_only_where_asked(loading, runner):
    """The paper's walls and the affine start need nothing every step; a ramp or absorbing walls add one PyRunner
    to the shear (before the controller), and the effects list names them."""
    described = scene.assemble(params_for({}, loading=loading), mean_radius=0.05)
    assert bool(described["shear_engines"]) == runner
    if runner:
        (spec,) = described["shear_engines"]
        assert (spec["class"], spec["args"]["iterPeriod"], spec["args"]["command"]) == (
            "PyRunner",
            1,
            "SCENE.drive.step()",
        )
        assert any(line.startswith("shear: PyRunner") for line in scene.describe(described))
    assert ("absorbing_walls" in described["effects"]) == ("absorber" in loading)
    assert [e["class"] for e in described["engines"]] == [
        e["class"] for e in scene.assemble(params_for({}), 0.05)["engines"]
    ]


def test_a_periodic_cell_has_no_walls_in_its_engine_list():
    """``loading.boundary: periodic``: no ForceEngine (nothing pushes a wall), no wall functor (no wall to collide
    with or to make a contact geometry for), the one controller, and the effects list names the cell; its listing
    is golden, as the effects' are."""
    described = scene.assemble(params_for({}, loading={"boundary": "periodic"}), mean_radius=0.05)
    assert "periodic_cell" in described["effects"]
    found = [e["class"] for e in described["engines"]]
    for engine in described["engines"]:
        for group in ("functors", "geoms", "physics", "laws"):
            found += [f["class"] for f in engine.get(group, [])]
    assert "ForceEngine" not in found
    assert not any("Wall" in c for c in found), found
    assert found.count("PyRunner") == 1
    walled = [e["class"] for e in scene.assemble(params_for({}), 0.05)["engines"]]
    assert [c for c in walled if c != "ForceEngine"] == [e["class"] for e in described["engines"]]
    text = "\n".join(scene.describe(described)) + "\n"
    path = GOLDEN / "scene_periodic.txt"
    if os.environ.get("GRANSCALP_UPDATE_GOLDEN"):
        path.write_text(text)
    assert text == path.read_text(), f"the cell's engine list changed; GRANSCALP_UPDATE_GOLDEN=1 rewrites {path}"
