"""Sweep expansion is pure and deterministic."""

from __future__ import annotations

import pytest

from granscalp import config, sweep


def expand(grid: dict, replicates: int = 1, **sections):
    return sweep.expand(config.from_dict({"sweep": {"grid": grid, "replicates": replicates}, **sections}))


def test_grid_is_the_cartesian_product_times_replicates():
    runs = expand({"s": [0.2, 0.5, 0.8], "b": [1, 3]}, replicates=2)
    assert len(runs) == 12
    combos = {(r.value("sample.size_span"), r.value("sample.shape_b"), r.value("sample.seed")) for r in runs}
    assert len(combos) == 12
    assert {r.value("sample.seed") for r in runs} == {1, 2}


def test_any_parameter_can_be_swept():
    runs = expand({"loading.inertial_number": [1e-3, 1e-2], "material.friction": [0.2, 0.4]})
    assert sorted((r.value("loading.inertial_number"), r.value("material.friction")) for r in runs) == [
        (1e-3, 0.2),
        (1e-3, 0.4),
        (1e-2, 0.2),
        (1e-2, 0.4),
    ]


def test_ids_are_deterministic_and_depend_on_every_parameter():
    a = [r.run_id for r in expand({"s": [0.2, 0.5]})]
    assert a == [r.run_id for r in expand({"s": [0.2, 0.5]})]
    assert len(set(a)) == 2
    # An int and a float of the same value resolve to the same run.
    assert expand({"b": [1]})[0].run_id == expand({"b": [1.0]})[0].run_id
    changed = expand({"s": [0.2, 0.5]}, material={"friction": 0.3})
    assert set(a).isdisjoint(r.run_id for r in changed)
    assert a[0].startswith("s0.2_seed1-")


@pytest.mark.parametrize("alias", ["s", "a", "b"])
def test_aliases_map_to_sample_keys(alias):
    run = expand({alias: [0.3]})[0]
    assert run.value(config.ALIASES[alias]) == 0.3


def test_base_values_are_untouched_by_expansion():
    cfg = config.from_dict({"sweep": {"grid": {"s": [0.2, 0.9]}}})
    sweep.expand(cfg)
    assert cfg.sample.size_span == 0.5


def test_zip_varies_parameters_together_times_the_grid():
    cfg = config.from_dict(
        {"sweep": {"grid": {"s": [0.2, 0.9]}, "zip": {"b": [1, 5], "sample.n_particles": [100, 700]}}}
    )
    runs = sweep.expand(cfg)
    assert len(runs) == 4
    pairs = {(r.value("sample.shape_b"), r.value("sample.n_particles")) for r in runs}
    assert pairs == {(1.0, 100), (5.0, 700)}


def test_zip_lists_must_have_equal_lengths():
    with pytest.raises(config.ConfigError, match="equal length"):
        config.from_dict({"sweep": {"grid": {"s": [0.2]}, "zip": {"b": [1, 5], "sample.n_particles": [100]}}})
