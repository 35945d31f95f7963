"""The package works installed; engine files name their columns; huge sweeps are counted, not expanded."""

from __future__ import annotations

import hashlib
import json
import os
import re
import subprocess
import sys
import sysconfig
from pathlib import Path

import numpy as np
import pytest
from granscalp.yade_scripts import contract

from granscalp import campaign, config, engine, scene, store, sweep
from granscalp.errors import EngineError

from .conftest import BRIEF_SHEAR, ROOT, TINY, invoke


def test_the_preparation_key_follows_the_engine_script():
    """An edited engine script makes new packings: its hash is part of the key."""
    params = sweep.expand(config.load(TINY))[0].params
    assert scene.preparation_key(params, "a" * 64) != scene.preparation_key(params, "b" * 64)
    assert len(engine.script_hash()) == 64


def _write_snapshot(path: Path, drop: str | None = None) -> None:
    columns = list(store.ENGINE_CONTACT_COLUMNS)
    if drop:
        columns.remove(drop)
    meta = {"format": store.EXPORT_FORMAT, "index": 0, "step": 1, "time": 0.0, "strain": 0.0, "stage": "shear"}
    np.savez(
        path,
        contacts=np.ones((3, len(columns))),
        contacts_columns=np.array(columns),
        bodies=np.ones((2, len(store.BODY_COLUMNS))),
        bodies_columns=np.array(store.BODY_COLUMNS),
        walls=np.ones((4, 2)),
        walls_columns=np.array(store.ENGINE_WALL_COLUMNS),
        meta=np.array(json.dumps({**meta, "stress_yade": [0, 0, 0]})),
    )


def test_engine_files_are_read_by_column_name(tmp_path):
    good = tmp_path / "good.npz"
    _write_snapshot(good)
    snap = store.read_snapshot(good)
    assert len(snap["contacts"]) == 3
    bad = tmp_path / "bad.npz"
    _write_snapshot(bad, drop="fnx")
    with pytest.raises(EngineError, match=r"bad\.npz: expected columns fnx in table 'contacts'"):
        store.read_snapshot(bad)


def test_a_million_run_sweep_is_counted_and_refused_or_summarized(tmp_path):
    """1000 x 1000 values: refused without --yes, and a dry run lists its count and first rows (no hang:
    the grid is counted from its lists' lengths, never expanded)."""
    config = tmp_path / "huge.yaml"
    config.write_text(
        f"sweep:\n  grid:\n    sample.n_particles: {list(range(100, 1100))}\n    sample.seed: {list(range(1000))}\n"
    )
    refused = invoke("sweep", str(config), "--out", str(tmp_path / "out"))
    assert refused.exit_code == 2
    assert "got 1000000" in refused.output
    assert not (tmp_path / "out").exists()
    dry = invoke("sweep", str(config), "--dry-run", "--out", str(tmp_path / "out"))
    assert dry.exit_code == 0
    assert dry.output.startswith("1000000 runs")
    assert "n100_seed9-" in dry.output
    assert not (tmp_path / "out").exists()


@pytest.mark.slow
def test_pip_install_outside_the_source_tree_runs_a_sweep(tmp_path, yade_available):
    """`pip install .` (not editable) into a fresh venv; `granscalp sweep` from another folder completes.

    The venv borrows this environment's third-party packages through a path entry (not this source tree:
    .pth files in that folder are not executed, so the editable install here is not seen).  The engine's
    scripts are at the top of the tree (yade_scripts/), as the layout asks, and arrive as package data."""
    assert (ROOT / "yade_scripts" / "biaxial.py").is_file()
    assert not (ROOT / "granscalp" / "yade_scripts").exists()
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True)
    vpy = venv / "bin" / "python"
    site = subprocess.run(
        [str(vpy), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
        check=True,
        capture_output=True,
        text=True,
    ).stdout.strip()
    Path(site, "borrowed.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    subprocess.run(
        [str(vpy), "-m", "pip", "install", "-q", "--no-deps", str(ROOT)],
        check=True,
        cwd=tmp_path,
    )
    where = subprocess.run(
        [str(vpy), "-c", "import granscalp.engine as e; print(e.script_path())"],
        check=True,
        capture_output=True,
        text=True,
        cwd=tmp_path,
    ).stdout.strip()
    assert where.startswith(site), where
    shipped = {p.name for p in Path(where).parent.glob("*.py")}
    assert shipped == {p.name for p in (ROOT / "yade_scripts").glob("*.py")}, shipped
    config = tmp_path / "tiny.yaml"
    config.write_text(TINY.read_text())
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}

    def installed_granscalp(*args: str) -> subprocess.CompletedProcess:
        return subprocess.run(
            [str(venv / "bin" / "granscalp"), *args], cwd=tmp_path, env=env, capture_output=True, text=True, timeout=600
        )

    result = installed_granscalp(
        "sweep",
        "tiny.yaml",
        "--out",
        "out",
        "--set",
        "sweep.grid.s=[0.5]",
        "--set",
        "sample.n_particles=100",
        "--set",
        "guards.min_particles=50",
        *BRIEF_SHEAR,
    )
    assert result.returncode == 0, result.stdout + result.stderr
    assert list((tmp_path / "out").glob("*/result.h5"))
    # The dry run's prediction reads the seed-scatter fit, package data too.
    dry = installed_granscalp(
        "sweep",
        "tiny.yaml",
        "--out",
        "other",
        "--dry-run",
        "--set",
        "sweep.replicates=2",
        "--set",
        "sweep.target_ci=0.02",
    )
    assert dry.returncode == 0, dry.stdout + dry.stderr
    assert "prediction for sweep.target_ci 0.02" in dry.stdout


def _packing_key_by_hand(params: dict) -> str:
    """The packing key as its definition states it, computed here with hashlib: the first 16 hex digits of the
    SHA-256 of the sorted, spaceless JSON of the preparation's sections without their shear-only keys (and without
    compaction.reuse), with the SHA-256 of the engine's files (read from the source tree) beside them."""
    sections = ("sample", "material", "effects", "compaction", "loading", "engine")
    prep = {
        name: {k: v for k, v in params[name].items() if k not in scene.SHEAR_ONLY.get(name, set()) and k != "reuse"}
        for name in sections
    }
    digest = hashlib.sha256()
    for name in engine.SCRIPT_FILES:
        digest.update((ROOT / "yade_scripts" / name).read_bytes())
    prep["engine_script_sha256"] = digest.hexdigest()
    text = json.dumps(prep, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def test_a_dry_run_names_the_packing_key_the_run_will_use(tmp_path):
    result = invoke("sweep", str(TINY), "--dry-run", "--out", str(tmp_path / "out"))
    assert result.exit_code == 0, result.output
    specs = sweep.expand(config.load(TINY))
    # One scene line per distinct scene: both runs of tiny.yaml have one scene (s changes only the diameters).
    printed = dict(re.findall(r"^scene of (\S+): .*; packing ([0-9a-f]{16})$", result.output, re.MULTILINE))
    assert list(printed) == [specs[0].run_id], result.output
    assert printed[specs[0].run_id] == _packing_key_by_hand(specs[0].params)
    for spec in specs:  # the key each run will use is the one defined
        assert campaign.engine_input(tmp_path / "out", spec)["packing"]["key"] == _packing_key_by_hand(spec.params)
    assert len({_packing_key_by_hand(spec.params) for spec in specs}) == 2  # s differs: so do the packings
    assert not (tmp_path / "out").exists()


def test_the_engine_input_has_exactly_the_contract_s_keys_and_the_engine_refuses_others(tmp_path, yade_available):
    """params.json carries the keys of contract.ENGINE_INPUT_KEYS; an engine given one more or one fewer says
    which it expected, in one line, and stops before any stage."""
    spec = sweep.expand(config.load(TINY))[0]
    data = campaign.engine_input(tmp_path, spec)
    assert sorted(data) == sorted(contract.ENGINE_INPUT_KEYS)
    run_dir = tmp_path / "run"
    command = engine.prepare(run_dir, data, engine.find_build("double"))
    params = json.loads((run_dir / contract.PARAMS_FILE).read_text())
    del params["guards"]
    (run_dir / contract.PARAMS_FILE).write_text(json.dumps(params))
    done = subprocess.run(command, cwd=run_dir, capture_output=True, text=True, timeout=120)
    assert done.returncode == 1
    assert "expected keys" in done.stderr, done.stderr
    assert "'guards'" in done.stderr, done.stderr
    assert not (run_dir / contract.PROGRESS_FILE).exists()


def test_the_command_line_starts_without_the_slow_scientific_imports():
    """Every `granscalp` command, every Slurm task and every test that drives the CLI as a process pays its start.
    scipy.stats (and scipy.special, .optimize, .interpolate, matplotlib) are imported where used: measured on the
    VM of 2026-12-20, `granscalp --help` took 1.8 CPU-s with scipy.stats at import, 0.85 without."""
    code = (
        "import sys\n"
        "from granscalp import cli\n"
        "print(sorted(m for m in ('scipy.stats', 'scipy.special', 'scipy.optimize', 'scipy.interpolate', "
        "'matplotlib') if m in sys.modules))\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, check=True)
    assert done.stdout.strip() == "[]", done.stdout
