"""Config errors name the key path, what was expected and what was found."""

from __future__ import annotations

import textwrap

import pytest

from granscalp import config, sweep
from granscalp.errors import ConfigError

from .conftest import ROOT

BASE = "sweep:\n  grid:\n    s: [0.2, 0.5]\n"


def write(tmp_path, text: str):
    path = tmp_path / "c.yaml"
    path.write_text(textwrap.dedent(text))
    return path


def test_defaults_are_the_papers():
    cfg = config.from_dict({"sweep": {"grid": {"s": [0.2]}}})
    assert cfg.material.friction == 0.4
    assert cfg.effects.wall_friction == 0.0
    assert cfg.effects.contact_damping == 0.7
    assert cfg.effects.gravity is None
    assert cfg.effects.global_damping is None
    assert cfg.sample.d_max == 0.15
    assert cfg.loading.axial_strain == 0.3
    assert cfg.loading.steady_state_start == 0.15
    assert cfg.compaction.friction == 0.0


def test_scientific_notation_without_exponent_sign_is_a_number(tmp_path):
    cfg = config.load(write(tmp_path, BASE + "material:\n  stiffness_level: 1.0e4\n"))
    assert cfg.material.stiffness_level == 1.0e4


@pytest.mark.parametrize(
    ("text", "overrides", "fragments"),
    [
        pytest.param(
            BASE + "sample:\n  size_span: 1.2\n", (), ["sample.size_span", "[0, 1)", "1.2"], id="s_out_of_range"
        ),
        pytest.param(BASE + "sample:\n  shape_a: 0\n", (), ["sample.shape_a", "> 0", "got 0"], id="a_zero"),
        pytest.param(BASE + "sample:\n  shape_b: -1\n", (), ["sample.shape_b", "> 0", "-1"], id="b_negative"),
        pytest.param(
            BASE + "sample:\n  n_particles: 10.5\n", (), ["sample.n_particles", "integer"], id="count_fraction"
        ),
        pytest.param(BASE + "sample:\n  n_particles: many\n", (), ["sample.n_particles", "'many'"], id="count_text"),
        pytest.param(
            BASE + "loading:\n  confining_pressure: 0\n", (), ["loading.confining_pressure", "> 0"], id="p_zero"
        ),
        pytest.param(
            BASE + "sample:\n  sise_span: 0.3\n", (), ["sample.sise_span", "did you mean 'size_span'"], id="typo_key"
        ),
        pytest.param(BASE + "smaple:\n  seed: 1\n", (), ["smaple", "did you mean 'sample'"], id="typo_section"),
        pytest.param("sweep:\n  grid: {}\n", (), ["sweep.grid", "non-empty"], id="empty_sweep"),
        pytest.param("sample:\n  seed: 1\n", (), ["sweep.grid", "required"], id="no_sweep"),
        pytest.param("sweep:\n  grid:\n    s: []\n", (), ["sweep.grid.s", "non-empty list"], id="empty_values"),
        pytest.param("sweep:\n  grid:\n    s: [0.2, 1.5]\n", (), ["sweep.grid.s[1]", "[0, 1)", "1.5"], id="grid_value"),
        pytest.param("sweep:\n  grid:\n    q: [1]\n", (), ["sweep.grid.q", "unknown parameter"], id="grid_unknown"),
        pytest.param(
            "sweep:\n  grid:\n    sample.sise_span: [0.1]\n", (), ["did you mean 'size_span'"], id="grid_typo"
        ),
        pytest.param(
            "sweep:\n  grid:\n    s: [0.2]\n    sample.size_span: [0.3]\n", (), ["also as 's'"], id="grid_twice"
        ),
        pytest.param("sweep:\n  grid:\n    s: [0.2, 0.2]\n", (), ["distinct"], id="grid_repeated_value"),
        pytest.param(
            BASE + "sample:\n  seed: 1\nsample:\n  seed: 2\n", (), ["sample", "twice", "line"], id="duplicated_key"
        ),
        pytest.param(BASE + "sample: [1, 2\n", (), ["valid YAML", "line"], id="yaml_syntax"),
        pytest.param("- 1\n- 2\n", (), ["mapping of sections"], id="not_a_mapping"),
        pytest.param(
            BASE + "loading:\n  steady_state_start: 0.4\n", (), ["steady_state_start", "below"], id="window_after_end"
        ),
        pytest.param(BASE + "engine:\n  build: quad\n", (), ["engine.build", "double"], id="bad_build"),
        pytest.param(BASE + "material:\n  friction: true\n", (), ["material.friction", "True"], id="bool_for_number"),
        pytest.param(BASE, ("sample.n_particles",), ["--set", "dotted.key=value"], id="set_without_value"),
        pytest.param(BASE, ("sample.n_particles=-3",), ["sample.n_particles", "-3"], id="set_bad_value"),
        pytest.param(BASE, ("sample.nparticles=300",), ["did you mean 'n_particles'"], id="set_typo"),
        pytest.param(BASE, ("=3",), ["--set"], id="set_no_key"),
        pytest.param(
            BASE,
            ("engine.history_period=5",),
            ["engine.history_period", "control_period", "got 5"],
            id="dense_too_dense",
        ),
        pytest.param(
            BASE, ("effects.exports=[contacts, bodies]",), ["effects.exports", "history"], id="series_not_exported"
        ),
    ],
)
def test_bad_config_gives_one_line_naming_key_expected_found(tmp_path, text, overrides, fragments):
    path = write(tmp_path, text)
    with pytest.raises(ConfigError) as info:
        config.load(path, overrides)
    message = str(info.value)
    assert "\n" not in message
    assert str(path) in message
    for fragment in fragments:
        assert fragment in message


def test_missing_file():
    with pytest.raises(ConfigError, match="no such file"):
        config.load("does/not/exist.yaml")


def test_overrides_apply_before_validation(tmp_path):
    cfg = config.load(
        write(tmp_path, BASE),
        ["sample.n_particles=300", "loading.axial_strain=0.05", "loading.steady_state_start=0.02"],
    )
    assert cfg.sample.n_particles == 300
    assert cfg.loading.axial_strain == 0.05


def test_config_strings_are_data_not_code(tmp_path):
    """A hostile string stays a string: it is never evaluated."""
    marker = tmp_path / "pwned"
    text = BASE + f"campaign:\n  name: \"__import__('os').system('touch {marker}')\"\n"
    cfg = config.load(write(tmp_path, text))
    assert cfg.campaign.name.startswith("__import__")
    assert not marker.exists()
    with pytest.raises(ConfigError):
        config.load(write(tmp_path, BASE + "sample:\n  seed: !!python/object/apply:os.system ['true']\n"))


@pytest.mark.parametrize(
    "path",
    sorted((ROOT / "configs").glob("*.yaml")),
    ids=lambda p: p.name,
)
def test_every_shipped_config_validates_and_expands(path):
    """A config the README or a measurement names must load as it is shipped (a renamed key or a value out of
    range fails here, not in a user's first sweep) and expand to as many runs as the sweep counts."""
    cfg = config.load(path)
    runs = sweep.expand(cfg)
    assert runs
    assert len(runs) == sweep.count(cfg)
    assert len({r.run_id for r in runs}) == len(runs)
