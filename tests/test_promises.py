"""README promises that had no test failing without them (issue 21), each on the smallest scene that shows it
(real engine: 60 disks sheared to 1 %, one compacted packing shared by the tests that only shear).

A damaged ``result.h5`` makes a run ``incomplete``; an unstable run starts again from nothing; a resumed compaction
adopts a packing made meanwhile; the ``non_finite`` and ``particle_outside`` guards each on its own; ``run.sh``
reproduces its run bit for bit; ``--yes``; ``compaction.reuse: false``; a missing YADE build is refused in one
line.
"""

from __future__ import annotations

import json
import math
import os
import shutil
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from granscalp.yade_scripts import checkpoint, contract

from granscalp import engine, state, store

from .conftest import BRIEF_SHEAR, TINY, WAIT_S, copy_packings, engine_info, frozen_when, invoke, shared, snapshot_bytes

# One worker runs the module: its shared fixture is made there, and no other worker waits idle for it.
pytestmark = [pytest.mark.slow, pytest.mark.xdist_group("promises")]

#: tiny.yaml cut to one run of 60 disks sheared to 1 % (two shear snapshots): about 10,000 compaction and 7,400
#: shear steps, under a second of engine time each here.
BASE = [
    "--set",
    "sweep.grid.s=[0.5]",
    "--set",
    "sample.n_particles=60",
    *BRIEF_SHEAR,
]


def sweep(out: Path, *args: str, expect: int = 0):
    """`granscalp sweep configs/tiny.yaml` of the base scene into ``out`` (in this process); the CLI's result."""
    result = invoke("sweep", str(TINY), "--out", str(out), *BASE, *args)
    assert result.exit_code == expect, result.output
    return result


def granscalp(*args: str, **kwargs) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "granscalp", *args], capture_output=True, text=True, timeout=WAIT_S, **kwargs
    )


def only_run(out: Path) -> Path:
    (run_dir,) = [p.parent for p in out.glob("*/params.json")]
    return run_dir


def npz_arrays(path: Path) -> dict[str, bytes]:
    with np.load(path) as z:
        return {k: z[k].tobytes() for k in z.files}


def status_rows(out: Path) -> list[dict]:
    result = invoke("status", str(out), "--format", "json")
    assert result.exit_code == 0, result.output
    return json.loads(result.stdout)


def base_campaign(tmp_path_factory) -> Path:
    """The base scene run once per test session to its end (its packing made): a campaign folder to copy or read."""
    return shared(tmp_path_factory, "promises_base", lambda folder: sweep(folder / "campaign")) / "campaign"


@pytest.fixture(scope="session")
def base(tmp_path_factory, yade_available) -> Path:
    return base_campaign(tmp_path_factory)


def copy_campaign(base: Path, out: Path) -> Path:
    shutil.copytree(base, out, ignore=shutil.ignore_patterns("*.lock", ".lock"))
    return only_run(out)


# ------------------------------------------------------------------ a damaged product
def test_a_damaged_result_makes_the_run_incomplete_and_the_next_sweep_runs_it_again(tmp_path, base):
    out = tmp_path / "c"
    run_dir = copy_campaign(base, out)
    original = store.read_attrs(run_dir / state.RESULT_FILE)["summary"]["qp_star"]
    assert [r["status"] for r in status_rows(out)] == ["completed"]
    result = run_dir / state.RESULT_FILE
    result.write_bytes(result.read_bytes()[: result.stat().st_size // 2])  # a torn copy: the flag still says done
    assert state.read_status(run_dir)["status"] == "completed"
    assert [r["status"] for r in status_rows(out)] == ["incomplete"]
    again = sweep(out)
    assert "1 runs to do, 0 already complete" in again.stderr
    assert [r["status"] for r in status_rows(out)] == ["completed"]
    # Run again from the campaign's packing: the same run, to the bit.
    assert store.read_attrs(result)["summary"]["qp_star"] == original
    assert snapshot_bytes(run_dir) == snapshot_bytes(only_run(base))


# ------------------------------------------------------------------ an unstable run starts from nothing
def test_an_unstable_run_started_again_starts_from_nothing(tmp_path, base):
    """A lateral-stress tolerance no run meets trips the guard in the shear, after periodic checkpoints and a
    snapshot: the run ends unstable with both in its folder.  Retried with the default guards (not part of a
    run's identity), it must not resume from that checkpoint nor keep those files: it is the base run bit for
    bit, and its log says nothing of a checkpoint."""
    out = tmp_path / "c"
    copy_packings(base, out)
    trip = [
        "--set",
        "guards.lateral_stress_tolerance=1e-9",
        "--set",
        "guards.check_period=100",
        "--set",
        "guards.lateral_stress_patience=49",  # trips at the 50th check: shear step 5,000 of ~7,400
        "--set",
        "execution.checkpoint_minutes=0.0002",  # every 12 ms
    ]
    sweep(out, *trip, expect=1)
    run_dir = only_run(out)
    st = state.read_status(run_dir)
    assert st["status"] == "unstable"
    assert (st["guard"]["guard"], st["guard"]["stage"]) == ("lateral_stress", "shear")
    found = checkpoint.latest(str(run_dir))[1]
    assert found is not None, "the unstable run left a checkpoint"
    assert found["stage"] == "shear"
    assert len(list((run_dir / "snapshots").glob("snap_*.npz"))) >= 2, "and a shear snapshot"
    again = sweep(out, "--retry-failed")
    assert "1 runs to do" in again.stderr
    log = (run_dir / contract.LOG_FILE).read_text()
    assert "checkpoint" not in log, log
    info = engine_info(run_dir)
    assert info["restarts"] == []
    assert info["packing"] == "reused"
    assert snapshot_bytes(run_dir) == snapshot_bytes(only_run(base))
    assert state.read_status(run_dir)["attempts"] == 2


# ------------------------------------------------------------------ a resumed compaction adopts a packing
def test_a_resumed_compaction_adopts_the_packing_another_run_made_meanwhile(tmp_path, base):
    """A compaction stopped by a signal (checkpointed) while no packing exists; then another run of equal
    preparation makes it (copied in, as a second sweep would leave it); the resumed run loads that packing
    instead of compacting on: its shear is the base run's bit for bit."""
    out = tmp_path / "c"
    proc = subprocess.Popen(
        [sys.executable, "-m", "granscalp", "sweep", str(TINY), "--out", str(out), *BASE],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )

    def compacting(run_dir: Path) -> bool:
        return engine.read_progress(run_dir).get("stage") == "compaction" and not any(
            (out / "packings").glob("*.yade.gz")
        )

    run_dir, pid, _ = frozen_when(proc, out, compacting, "an engine compacting")
    os.kill(pid, signal.SIGTERM)
    os.kill(pid, signal.SIGCONT)
    proc.communicate(timeout=WAIT_S)
    st = state.read_status(run_dir)
    assert (st["status"], st["exit_code"]) == ("interrupted", contract.RESUMABLE), st
    found = checkpoint.latest(str(run_dir))[1]
    assert found["stage"] == "compaction"
    assert found["step"] > 0
    assert not list((out / "packings").glob("*.yade.gz"))
    (key,) = copy_packings(base, out)  # made meanwhile by another run of the same preparation
    sweep(out)
    log = (run_dir / contract.LOG_FILE).read_text()
    assert f"resuming from checkpoint {found['seq']:04d} in compaction at step {found['step']}" in log
    info = engine_info(run_dir)
    assert [(r["checkpoint"], r["stage"]) for r in info["restarts"]] == [(found["seq"], "compaction")]
    assert (info["packing"], info["packing_key"], info["compaction_steps"]) == ("reused", key, 0)
    assert snapshot_bytes(run_dir) == snapshot_bytes(only_run(base))


# ------------------------------------------------------------------ each guard on its own
@pytest.mark.parametrize(
    ("overrides", "guard"),
    [
        # dt = 1e150 sqrt(m_min / kn): the first step flings grains ~1e296 m out of the box, still finite.
        pytest.param(["engine.fixed_timestep=1e150"], "particle_outside", id="particle_outside"),
        # g = 1e200 m/s^2: the grains' kinetic energy overflows to inf in the first step (their extent stays finite).
        pytest.param(["effects.gravity=1e200", "compaction.friction=0.1"], "non_finite", id="non_finite"),
    ],
)
def test_a_guard_trips_on_its_own_in_a_scene_made_to_trip_it(tmp_path, overrides, guard):
    """Each scene breaks the one invariant its guard watches, at the first check (every 10 steps), before any
    threshold of the others is reached: exactly that guard trips, in compaction."""
    out = tmp_path / "c"
    sets = [a for o in ["guards.check_period=10", *overrides] for a in ("--set", o)]
    sweep(out, *sets, expect=1)
    run_dir = only_run(out)
    st = state.read_status(run_dir)
    assert (st["status"], st["exit_code"]) == ("unstable", contract.UNSTABLE)
    diagnostic = st["guard"]
    assert (diagnostic["guard"], diagnostic["stage"], diagnostic["step"]) == (guard, "compaction", 10), diagnostic
    values = diagnostic["values"]
    if guard == "particle_outside":
        assert values["body"] >= 4, "a grain, not a wall"
        assert math.isfinite(values["distance_m"]), values
        assert values["distance_m"] > values["limit_m"], values
    else:
        assert not math.isfinite(values["kinetic_energy"]), values
        assert all(math.isfinite(v) for v in values["box"]), values
    assert store.read_attrs(run_dir / state.RESULT_FILE)["guard"]["guard"] == guard
    assert f"guard {guard} tripped in compaction" in invoke("status", str(out)).output


# ------------------------------------------------------------------ run.sh
def test_run_sh_reproduces_the_run_bit_for_bit(tmp_path, base):
    """The run folder, copied with its outputs removed, run by its own run.sh as a user would (no granscalp):
    every exported array is the sweep's, to the bit."""
    source = only_run(base)
    copy = tmp_path / source.name
    shutil.copytree(source, copy, ignore=shutil.ignore_patterns(".lock"))
    for name in (contract.HISTORY_FILE, contract.ENGINE_FILE, contract.PROGRESS_FILE, state.RESULT_FILE):
        (copy / name).unlink()
    shutil.rmtree(copy / contract.SNAPSHOT_FOLDER)
    (copy / contract.SNAPSHOT_FOLDER).mkdir()
    env = {k: v for k, v in os.environ.items() if not k.startswith(("GRANSCALP", "PYTHON", "VIRTUAL_ENV"))}
    done = subprocess.run(["sh", str(copy / "run.sh")], cwd=tmp_path, env=env, capture_output=True, text=True)
    assert done.returncode == 0, done.stdout + done.stderr
    ours, theirs = snapshot_bytes(copy), snapshot_bytes(source)
    assert sorted(ours) == sorted(theirs), sorted(ours)
    assert len(ours) == 3
    for name in theirs:
        assert ours[name] == theirs[name], name
    assert npz_arrays(copy / contract.HISTORY_FILE) == npz_arrays(source / contract.HISTORY_FILE)


# ------------------------------------------------------------------ --yes
def test_yes_runs_a_sweep_larger_than_confirm_above(tmp_path):
    """Two runs above execution.confirm_above = 1: refused without --yes (nothing written); with it the sweep
    plans and records them (both refused before they start, 30 disks being below guards.min_particles: no
    engine is needed to see that the sweep went on)."""
    out = tmp_path / "c"
    args = ("sweep", str(TINY), "--out", str(out), "--set", "execution.confirm_above=1")
    args += ("--set", "sample.n_particles=30")
    refused = invoke(*args)
    assert refused.exit_code == 2
    assert "add --yes" in refused.stderr
    assert not out.exists()
    confirmed = invoke(*args, "--yes")
    assert confirmed.exit_code == 1, confirmed.output
    table = pd.read_csv(out / "summary.csv")
    assert table["status"].tolist() == ["refused", "refused"]
    assert all("guards.min_particles" in state.read_status(out / i)["reason"] for i in table["run_id"])


# ------------------------------------------------------------------ compaction.reuse: false
def test_reuse_false_compacts_afresh_though_the_packing_exists(tmp_path, base):
    out = tmp_path / "c"
    copy_campaign(base, out)
    packings = {p.name: p.read_bytes() for p in (out / "packings").iterdir() if not p.name.endswith(".lock")}
    sweep(out, "--set", "compaction.reuse=false")
    (run_dir,) = [p.parent for p in out.glob("*/params.json") if p.parent.name != only_run(base).name]
    info = engine_info(run_dir)
    (key,) = [name[: -len(".yade.gz")] for name in packings if name.endswith(".yade.gz")]
    assert info["packing_key"] == key, "the same preparation, whose packing the campaign holds"
    assert info["packing"] == "made"
    assert info["compaction_steps"] > 10000  # compacted here (measured 10,510-10,511; a reused packing shows 0)
    assert (run_dir / contract.OWN_PACKING_FILE).is_file()
    after = {p.name: p.read_bytes() for p in (out / "packings").iterdir() if not p.name.endswith(".lock")}
    assert after == packings, "the shared packings untouched"
    # Compacted afresh from the same seed, the same packing: the same grains, contacts and walls in every snapshot.
    # Not the compacted snapshot's meta: its step and time are read while YADE may still be ending the step in which
    # the controller paused it, and come out one step short at times (measured: 10,510 against 10,511).
    ours, theirs = snapshot_bytes(run_dir), snapshot_bytes(only_run(base))
    assert sorted(ours) == sorted(theirs)
    for name in theirs:
        for array in theirs[name]:
            if (name, array) != ("snap_0000.npz", "meta"):
                assert ours[name][array] == theirs[name][array], (name, array)


# ------------------------------------------------------------------ a missing YADE build
def test_a_missing_yade_build_is_refused_in_one_line(tmp_path, monkeypatch):
    """With only `yade` (double) on PATH: the campaign's own build missing stops the sweep in one line, writing
    nothing; a swept build missing refuses that run, with the same line as its reason."""
    bin_dir = tmp_path / "bin"
    bin_dir.mkdir()
    (bin_dir / "yade").symlink_to(shutil.which("yade"))
    monkeypatch.setenv("PATH", str(bin_dir))
    engine.find_build.cache_clear()  # builds found earlier in this process are looked for again
    out = tmp_path / "c"
    expected = (
        "engine.build: expected YADE's 'yade-longdouble' on PATH, got none; install it with: apt-get install -y yade"
    )
    try:
        whole = invoke("sweep", str(TINY), "--out", str(out), *BASE, "--set", "engine.build=longdouble")
        assert whole.exit_code == 2, whole.output
        assert whole.stderr.strip().splitlines() == [f"error: {expected}"]
        assert not out.exists()
        swept = invoke(
            "sweep", str(TINY), "--out", str(out), *BASE, "--set", "sweep.grid={s: [0.5], engine.build: [longdouble]}"
        )
        assert swept.exit_code == 1, swept.output
    finally:
        engine.find_build.cache_clear()
    (run_dir,) = [p.parent for p in out.glob("*/status.json")]
    st = state.read_status(run_dir)
    assert (st["status"], st["reason"]) == ("refused", expected)
    assert not (run_dir / contract.LOG_FILE).exists(), "never started"
