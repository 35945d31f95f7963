"""Bad input, table-driven: a one-line error naming the key, expected and found; exit 2; nothing written."""

from __future__ import annotations

import pytest
from click.testing import CliRunner

from granscalp import config
from granscalp.cli import main
from granscalp.config import ConfigError

OK = "sweep:\n  grid:\n    s: [0.2, 0.5]\n"
BIG = (
    "sweep:\n  grid:\n    s: ["
    + ", ".join(f"{0.01 * i:.2f}" for i in range(1, 31))
    + "]\n    b: [1, 2, 3, 4, 5, 6, 7, 8]\n"
)

# (config text or None, command-line arguments after the command, fragments the message must hold)
CASES = [
    pytest.param(OK + "sample: [1, 2\n", [], ["valid YAML", "line"], id="yaml_syntax"),
    pytest.param(OK + "sample:\n  seed: 1\nsample:\n  seed: 2\n", [], ["sample", "twice"], id="duplicated_section"),
    pytest.param(OK + "sample:\n  seed: 1\n  seed: 2\n", [], ["seed", "twice"], id="duplicated_key"),
    pytest.param("- a\n", [], ["mapping of sections", "list"], id="top_level_list"),
    pytest.param(OK + "sample:\n  size_span: 1.0\n", [], ["sample.size_span", "[0, 1)", "1.0"], id="s_is_one"),
    pytest.param(OK + "sample:\n  size_span: -0.1\n", [], ["sample.size_span", "-0.1"], id="s_negative"),
    pytest.param(OK + "sample:\n  shape_a: 0\n", [], ["sample.shape_a", "> 0", "0"], id="a_zero"),
    pytest.param(OK + "sample:\n  shape_b: -2\n", [], ["sample.shape_b", "> 0", "-2"], id="b_negative"),
    pytest.param(OK + "sample:\n  n_particles: 0\n", [], ["sample.n_particles", ">= 2", "0"], id="count_zero"),
    pytest.param(OK + "sample:\n  n_particles: '300'\n", [], ["sample.n_particles", "'300'"], id="count_string"),
    pytest.param(
        OK + "loading:\n  confining_pressure: -1e4\n", [], ["loading.confining_pressure", "> 0"], id="p_negative"
    ),
    pytest.param(OK + "loading:\n  inertial_number: 0\n", [], ["loading.inertial_number", "(0, 1]"], id="I_zero"),
    pytest.param(OK + "material:\n  friction: [0.4]\n", [], ["material.friction", "[0.4]"], id="friction_list"),
    pytest.param(OK + "effects:\n  contact_damping: 1.5\n", [], ["effects.contact_damping", "[0, 1]"], id="damping"),
    pytest.param(
        OK + "effects:\n  rolling_resistance: 0.1\n",
        [],
        ["effects.contact_damping", "null with rolling"],
        id="rolling_with_damper",
    ),
    pytest.param(
        OK + "effects:\n  contact_damping: null\n",
        [],
        ["effects.global_damping", "nothing dissipates"],
        id="no_dissipation",
    ),
    pytest.param(
        OK + "effects:\n  exports: [bodies]\n", [], ["effects.exports", "contacts"], id="exports_without_contacts"
    ),
    pytest.param(
        OK + "effects:\n  energy_tracking: 'yes'\n", [], ["effects.energy_tracking", "true or false"], id="flag_text"
    ),
    pytest.param(
        OK + "sample:\n  sise_span: 0.3\n", [], ["sample.sise_span", "did you mean 'size_span'"], id="misspelt_key"
    ),
    pytest.param(
        OK + "loadings:\n  axial_strain: 0.1\n", [], ["loadings", "did you mean 'loading'"], id="misspelt_section"
    ),
    pytest.param(OK + "sample: 3\n", [], ["sample", "mapping", "3"], id="section_not_mapping"),
    pytest.param("sweep:\n  grid: {}\n", [], ["sweep.grid", "non-empty"], id="empty_sweep"),
    pytest.param("sweep:\n  grid:\n    s: 0.2\n", [], ["sweep.grid.s", "list", "0.2"], id="sweep_scalar"),
    pytest.param("sweep:\n  grid:\n    s: [0.2, 3]\n", [], ["sweep.grid.s[1]", "3"], id="sweep_value_out_of_range"),
    pytest.param(
        "sweep:\n  grid:\n    friction: [0.2]\n", [], ["sweep.grid.friction", "unknown parameter"], id="sweep_unknown"
    ),
    pytest.param(
        OK + "loading:\n  steady_state_start: 0.5\n", [], ["steady_state_start", "below", "0.5"], id="window_after_end"
    ),
    pytest.param(
        OK + "loading:\n  export_interval: 0.2\n", [], ["export_interval", "at most half"], id="too_few_exports"
    ),
    pytest.param(OK + "loading:\n  start: gentle\n", [], ["loading.start", "ramp", "'gentle'"], id="unknown_start"),
    pytest.param(OK + "loading:\n  absorber: 0\n", [], ["loading.absorber", "(0, 2] or null", "0"], id="absorber_zero"),
    pytest.param(
        OK + "loading:\n  absorber: 1.0\neffects:\n  gravity: 9.81\ncompaction:\n  friction: 0.3\n",
        [],
        ["loading.absorber", "null with effects.gravity", "1.0"],
        id="absorber_with_gravity",
    ),
    pytest.param(
        OK + "loading:\n  boundary: periodic\n  absorber: 0.4\n",
        [],
        ["loading.absorber", "null with loading.boundary: periodic", "no walls", "0.4"],
        id="periodic_with_absorber",
    ),
    pytest.param(
        OK + "loading:\n  boundary: periodic\n  start: ramp\n",
        [],
        ["loading.start", "'impulsive' with loading.boundary: periodic", "affinely", "'ramp'"],
        id="periodic_with_ramp",
    ),
    pytest.param(
        OK + "loading:\n  boundary: periodic\ncompaction:\n  method: growth\n",
        [],
        ["compaction.method", "'servo' with loading.boundary: periodic", "'growth'"],
        id="periodic_with_growth",
    ),
    pytest.param(
        OK + "effects:\n  gravity: 9.81\ncompaction:\n  method: growth\n  friction: 0.1\n",
        [],
        ["compaction.method", "servo with effects.gravity", "'growth'"],
        id="growth_under_gravity",
    ),
    pytest.param(
        OK + "compaction:\n  method: grow\n", [], ["compaction.method", "servo", "growth", "'grow'"], id="method"
    ),
    pytest.param(
        OK + "loading:\n  boundary: box\n", [], ["loading.boundary", "periodic", "'box'"], id="boundary_unknown"
    ),
    pytest.param(OK + "engine:\n  build: quad\n", [], ["engine.build", "double", "'quad'"], id="unknown_build"),
    pytest.param(OK + "execution:\n  backend: pbs\n", [], ["execution.backend", "'pbs'"], id="unknown_backend_key"),
    pytest.param(OK + "slurm:\n  time: forever\n", [], ["slurm.time", "'forever'"], id="slurm_time"),
    pytest.param(
        OK + "slurm:\n  partition: 'a; rm -rf /'\n", [], ["slurm.partition", "rm -rf"], id="slurm_partition_hostile"
    ),
    pytest.param(OK + "slurm:\n  mem: lots\n", [], ["slurm.mem", "'lots'"], id="slurm_mem"),
    pytest.param(BIG, [], ["at most 200 runs without --yes", "240"], id="enormous_sweep"),
    pytest.param(
        "sweep:\n  zip:\n    s: [0.2, 0.5, 0.2]\n    b: [1, 2, 1.0]\n",
        [],
        ["sweep.zip", "distinct rows", "row 3 equal to row 1", "sample.size_span: 0.2"],
        id="zip_row_repeated",
    ),
    pytest.param(
        "sweep:\n  grid:\n    sample.seed: [1, 2]\n  replicates: 2\n",
        [],
        ["sample.seed", "at least 2 apart", "got 1 and 2"],
        id="seed_swept_into_replicates",
    ),
    pytest.param(
        "sweep:\n  grid:\n    sample.seed: [1, 5]\n    s: [0.5]\n  replicates: 2\n  target_ci: 0.01\n",
        [],
        ["sample.seed", "at least 8 apart", "got 1 and 5"],
        id="seed_swept_into_added_seeds",
    ),
    pytest.param(OK, ["--set", "sample.n_particles"], ["--set", "dotted.key=value"], id="set_no_equals"),
    pytest.param(OK, ["--set", "sample.n_particles=-5"], ["sample.n_particles", "-5"], id="set_bad_value"),
    pytest.param(OK, ["--set", "sample.nparticles=300"], ["did you mean 'n_particles'"], id="set_misspelt"),
    pytest.param(OK, ["--set", "sample.seed=[1, 2"], ["--set sample.seed", "YAML"], id="set_bad_yaml"),
    pytest.param(OK, ["--jobs", "0"], ["--jobs", "0"], id="jobs_zero"),
    pytest.param(OK, ["--jobs", "two"], ["--jobs", "two"], id="jobs_text"),
    pytest.param(OK, ["--backend", "pbs"], ["--backend", "pbs"], id="backend_option"),
    pytest.param(OK, ["--frobnicate"], ["--frobnicate"], id="unknown_option"),
    pytest.param(None, [], ["config", "no such file"], id="config_missing"),
]


@pytest.mark.parametrize(("text", "extra", "fragments"), CASES)
def test_bad_sweep_input(tmp_path, text, extra, fragments):
    config_path = tmp_path / "config.yaml"
    if text is not None:
        config_path.write_text(text)
    before = sorted(p.name for p in tmp_path.rglob("*"))
    result = CliRunner().invoke(main, ["sweep", str(config_path), "--out", str(tmp_path / "out"), *extra])
    assert result.exit_code == 2, result.output
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, result.stderr
    assert lines[0].startswith("error: ")
    for fragment in fragments:
        assert fragment in lines[0]
    assert sorted(p.name for p in tmp_path.rglob("*")) == before, "bad input wrote something"


OTHER = [
    pytest.param(["psd", "--s", "1.5"], ["sample.size_span", "1.5"], id="psd_s"),
    pytest.param(["psd", "--s", "0.5", "--b", "0"], ["sample.shape_b", "0"], id="psd_b"),
    pytest.param(["psd", "--s", "0.5", "--n", "1"], ["sample.n_particles", "1"], id="psd_n"),
    pytest.param(["status", "{tmp}"], ["campaign.yaml", "no such file"], id="status_not_a_campaign"),
    pytest.param(["status", "{tmp}/nowhere"], ["nowhere", "does not exist"], id="status_missing_folder"),
    pytest.param(["contacts", "{tmp}"], ["result.h5", "completed"], id="contacts_no_result"),
    pytest.param(["summary", "{tmp}"], ["campaign.yaml"], id="summary_not_a_campaign"),
]


@pytest.mark.parametrize(("args", "fragments"), OTHER)
def test_bad_command_lines(tmp_path, args, fragments):
    args = [a.replace("{tmp}", str(tmp_path)) for a in args]
    result = CliRunner().invoke(main, args)
    assert result.exit_code == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, result.stderr
    for fragment in fragments:
        assert fragment in lines[0]
    assert list(tmp_path.iterdir()) == []


def test_every_field_of_every_section_refuses_a_mapping_naming_its_key():
    """Beyond the table: each field of each section (read from the config's own dataclasses, not listed here),
    given a mapping where it expects a value, is refused in one line that names the dotted key."""
    fields = [(name, key) for name, cls in config.SECTIONS.items() for key in config.defaults(cls)]
    assert len(fields) >= 80  # 89 fields today: the loop below is not over an empty schema
    for name, key in fields:
        dotted = f"{name}.{key}"
        raw = {"sweep": {"grid": {"s": [0.2, 0.5]}}}
        raw.setdefault(name, {})[key] = {"nested": 1}
        with pytest.raises(ConfigError) as exc:
            config.from_dict(raw)
        message = str(exc.value)
        assert dotted in message, (dotted, message)
        assert "\n" not in message, (dotted, message)
