"""Shared fixtures: one tiny real-YADE campaign, run once per test session."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest
from click.testing import CliRunner

from granscalp.cli import main

ROOT = Path(__file__).resolve().parent.parent
TINY = ROOT / "configs" / "tiny.yaml"


#: Overrides that make tiny.yaml shorter still (2 % axial strain), for tests of effects and guards.
SHORT = [
    "--set",
    "loading.axial_strain=0.02",
    "--set",
    "loading.steady_state_start=0.01",
    "--set",
    "loading.export_interval=0.005",
    "--set",
    "compaction.max_steps=300000",
]


def invoke(*args: str):
    """Run the CLI in-process; return click's Result."""
    return CliRunner().invoke(main, list(args), catch_exceptions=False)


def sweep_summary(out: Path, *args: str, expect: int = 0):
    """`granscalp sweep configs/tiny.yaml --out OUT ARGS...`; check the exit code; return summary.csv."""
    import pandas as pd

    result = invoke("sweep", str(TINY), "--out", str(out), *args)
    assert result.exit_code == expect, result.output
    return pd.read_csv(out / "summary.csv")


def snapshot_bytes(run_dir: Path) -> dict:
    """Every array of every exported snapshot of a run, as bytes (for bitwise comparisons)."""
    import numpy as np

    out = {}
    for path in sorted((run_dir / "snapshots").glob("*.npz")):
        with np.load(path) as z:
            out[path.name] = {k: z[k].tobytes() for k in z.files}
    return out


@pytest.fixture(scope="session")
def yade_available() -> None:
    if shutil.which("yade") is None:
        pytest.fail("YADE is not installed: `make test` installs it (apt-get install -y yade)")


@pytest.fixture(scope="session")
def tiny_campaign(tmp_path_factory, yade_available) -> Path:
    """configs/tiny.yaml run through `granscalp sweep` (real YADE, 2 runs of 200 disks)."""
    out = tmp_path_factory.mktemp("tiny") / "campaign"
    result = invoke("sweep", str(TINY), "--out", str(out), "--jobs", "2")
    assert result.exit_code == 0, result.output
    return out
