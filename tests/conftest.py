"""Shared fixtures: one tiny real-YADE campaign and the compacted packings several tests shear, each made once
per test session, whatever the number of pytest-xdist workers (`make test` runs three)."""

from __future__ import annotations

import fcntl
import json
import os
import shutil
import signal
import subprocess
import time
import traceback
from collections.abc import Callable
from pathlib import Path

import pytest
from click.testing import CliRunner

from granscalp.cli import main

ROOT = Path(__file__).resolve().parent.parent
TINY = ROOT / "configs" / "tiny.yaml"


#: The unbalanced force that the packings of tests about a campaign's records, a comparison or a study rest to
#: (configs/faults.yaml's and hard_cases.yaml's too), not the default 0.01: they need a packing at p, not at rest,
#: and the rest was ~40 % of a 300-disk compaction's steps (tiny.yaml's two: 19,011 and 26,011 steps to 0.01,
#: 12,011 and 18,011 to 0.05).  tiny.yaml keeps 0.01: a packing rested to 0.05 still rings, which tests of the
#: shear's start and first steps see (test_drive's ramped, absorbing start: a start gap of 0.044 against 0.0059).
REST = 0.05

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

#: A shear of 1 %, for tests whose point is elsewhere (a compaction, a lifecycle, a record).
BRIEF_SHEAR = (
    "--set",
    "loading.axial_strain=0.01",
    "--set",
    "loading.steady_state_start=0.005",
    "--set",
    "loading.export_interval=0.005",
)

#: The longest a test waits on a run's state (a file written, an engine in a stage): far above what any wait
#: takes here (seconds), so that a machine 5x slower than this one, running two tests at once, still passes.
WAIT_S = 600.0


#: Modules whose tests take longest, started first so that the workers end together (test_slurm.py's tests run
#: on one worker; its requeue test waits on Slurm's holds while the other worker computes).
LONGEST_FIRST = (
    "test_slurm.py",
    "test_hard_cases.py",
    "test_checkpoints.py",
    "test_scalping_yade.py",
    "test_faults.py",
    "test_promises.py",
    "test_slurm_signals.py",
)


def pytest_collection_modifyitems(config, items):
    rank = {name: i for i, name in enumerate(LONGEST_FIRST)}
    items.sort(key=lambda item: rank.get(item.path.name, len(rank)))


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


def shared(tmp_path_factory, name: str, make: Callable[[Path], None]) -> Path:
    """The folder ``name``, made by ``make(folder)`` once per test session.

    Under pytest-xdist every worker runs its own session fixtures: the first worker to ask makes the folder under
    an flock in the session's common temporary folder, the others wait for it and read it.  A failure is recorded,
    so every test that needs the folder fails with it and none makes it again."""
    base = tmp_path_factory.getbasetemp()
    root = (base.parent if os.environ.get("PYTEST_XDIST_WORKER") else base) / "shared"
    root.mkdir(exist_ok=True)
    folder, done, failed = root / name, root / f"{name}.done", root / f"{name}.failed"
    with open(root / f"{name}.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if failed.exists():
            pytest.fail(f"the shared fixture {name} failed in another worker:\n{failed.read_text()}")
        if not done.exists():
            try:
                make(folder)
            except BaseException:
                failed.write_text(traceback.format_exc())
                raise
            done.touch()
    return folder


def copy_packings(source: Path, out: Path, keys: list[str] | None = None) -> list[str]:
    """Give campaign folder ``out`` the compacted packings made in campaign ``source`` (all, or those of ``keys``),
    as a second sweep into ``source`` would find them (content-addressed by their preparation key): a run of equal
    preparation then loads one instead of compacting, and gives the same bits as if it had made it (tested in
    test_effects_yade).  Returns the keys copied."""
    (out / "packings").mkdir(parents=True, exist_ok=True)
    copied = []
    for path in sorted((source / "packings").glob("*.yade.gz")):
        key = path.name[: -len(".yade.gz")]
        if keys is not None and key not in keys:
            continue
        for part in (source / "packings").glob(key + ".*"):
            if not part.name.endswith(".lock"):
                shutil.copy2(part, out / "packings" / part.name)
        copied.append(key)
    assert copied, f"no packing in {source} to copy"
    return copied


def engine_info(run_dir: Path) -> dict:
    return json.loads((run_dir / "engine.json").read_text())


@pytest.fixture(scope="session")
def yade_available() -> None:
    if shutil.which("yade") is None:
        pytest.fail("YADE is not installed: `make test` installs it (apt-get install -y yade)")


@pytest.fixture(scope="session")
def tiny_campaign(tmp_path_factory, yade_available) -> Path:
    """configs/tiny.yaml run through `granscalp sweep` (real YADE, 2 runs of 300 disks)."""

    def make(folder: Path) -> None:
        result = invoke("sweep", str(TINY), "--out", str(folder / "campaign"), "--jobs", "2")
        assert result.exit_code == 0, result.output

    return shared(tmp_path_factory, "tiny", make) / "campaign"


@pytest.fixture(scope="session")
def faults_packings(tmp_path_factory, yade_available) -> Path:
    """A campaign holding the compacted packings of configs/faults.yaml's points (s = 0.3, 0.45, 0.6), made once:
    the tests of a run's lifecycle (test_faults.py, test_slurm.py) copy them in (copy_packings), so that their runs
    only shear.  Those about a compaction make their own."""
    import subprocess
    import sys

    def make(folder: Path) -> None:
        command = [sys.executable, "-m", "granscalp", "sweep", str(ROOT / "configs" / "faults.yaml"), "--out"]
        overrides = [
            "sweep.grid.s=[0.3, 0.45, 0.6]",
            "loading.axial_strain=0.002",
            "loading.steady_state_start=0.001",
            "loading.export_interval=0.001",
        ]
        done = subprocess.run(
            [*command, str(folder), "--jobs", "2", *[a for o in overrides for a in ("--set", o)]],
            capture_output=True,
            text=True,
        )
        assert done.returncode == 0, done.stderr

    return shared(tmp_path_factory, "faults_packings", make)


def stopped(pid: int) -> bool:
    """Every thread of process ``pid`` has stopped, or it is gone.  SIGSTOP takes effect on each thread when it
    is next scheduled: a signal sent before that may be taken by a still running thread, unseen."""
    try:
        return all(
            (task / "stat").read_text().rsplit(")", 1)[1].split()[0] in "Tt"
            for task in Path(f"/proc/{pid}/task").iterdir()
        )
    except (FileNotFoundError, ProcessLookupError):
        return True


def frozen_when(proc: subprocess.Popen, out: Path, condition, what: str):
    """Poll until an engine of ``out`` runs; freeze it (SIGSTOP, every thread stopped) and evaluate
    ``condition(run_dir)`` on the folder as it left it.  Return (run folder, engine pid, value) with the engine still
    frozen once the value is true; else let it go on (SIGCONT) and poll again.  The caller kills or signals it,
    then lets it go on."""
    from granscalp import state

    deadline = time.time() + WAIT_S
    while time.time() < deadline:
        if proc.poll() is not None:
            raise AssertionError(f"the process ended (exit code {proc.returncode}) before {what}: {proc.communicate()}")
        for status_file in out.glob("*/status.json"):
            st = state.read_status(status_file.parent)
            if st.get("status") != "running" or not st.get("pid"):
                continue
            pid = st["pid"]
            try:
                os.kill(pid, signal.SIGSTOP)
            except ProcessLookupError:
                continue
            while not stopped(pid):
                time.sleep(0.001)
            value = condition(status_file.parent)
            if value:
                return status_file.parent, pid, value
            os.kill(pid, signal.SIGCONT)
        time.sleep(0.05)
    raise AssertionError(f"timed out after {WAIT_S:.0f} s waiting for {what}")
