"""What a run records of its own cost (real engine, tiny scene): the OpenMP threads YADE ran with, the peak
memory of the engine process, what each stage exported (count, seconds, contacts) and the host's finalization.

One sweep over ``engine.threads`` (1 and 2): the thread count reaches each engine, and both runs share one
packing (the threads are not part of the preparation key).  No time is asserted, only that it was recorded.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from granscalp import memory, store

from .conftest import REST, SHORT, shared, sweep_summary

# One worker runs the module: its shared fixture is made there, and no other worker waits idle for it.
pytestmark = [pytest.mark.slow, pytest.mark.xdist_group("record")]


@pytest.fixture(scope="module")
def thread_sweep(tmp_path_factory, yade_available):
    def make(folder: Path) -> None:
        table = sweep_summary(
            folder / "c",
            *SHORT,
            "--set",
            "sample.n_particles=100",
            "--set",  # a packing at p, not at rest: what is recorded needs no rest either
            f"compaction.unbalanced_force={REST}",
            "--set",  # a short shear: what is recorded needs no length, and a 2-thread engine beside another
            "loading.axial_strain=0.006",  # test's crawls (OpenMP threads wait on each other every step)
            "--set",
            "loading.steady_state_start=0.003",
            "--set",
            "loading.export_interval=0.002",
            "--set",
            "sweep.grid={s: [0.5], engine.threads: [1, 2]}",
            "--jobs",
            "1",
        )
        assert (table["status"] == "completed").all(), table

    out = shared(tmp_path_factory, "record", make) / "c"
    runs = {}
    for run_dir in sorted(p.parent for p in out.glob("*/result.h5")):
        params = json.loads((run_dir / "params.json").read_text())
        runs[params["engine"]["threads"]] = run_dir
    assert sorted(runs) == [1, 2]
    return runs


def _info(run_dir):
    return json.loads((run_dir / "engine.json").read_text())


def test_the_configured_threads_reach_the_engine_and_share_one_packing(thread_sweep):
    infos = {threads: _info(run_dir) for threads, run_dir in thread_sweep.items()}
    assert {threads: info["threads"] for threads, info in infos.items()} == {1: 1, 2: 2}
    assert len({info["packing_key"] for info in infos.values()}) == 1
    assert sorted(info["packing"] for info in infos.values()) == ["made", "reused"]
    # The packing's record says how it was made (threads, seconds), for the run that made it and the one reusing it.
    made = next(info for info in infos.values() if info["packing"] == "made")
    for info in infos.values():
        assert info["preparation"]["threads"] == made["threads"]
        assert info["preparation"]["compaction_s"] > 0
    for threads, run_dir in thread_sweep.items():
        assert f"OMP_NUM_THREADS={threads} " in (run_dir / "run.sh").read_text()


def test_peak_memory_of_the_engine_is_recorded_and_plausible(thread_sweep):
    """YADE's interpreter with its modules loaded: 232 and 233 MB measured (1 and 2 threads, 100 disks; 257 and
    258 at 200; the scene's tables hold 0.07 MB), so 100-800 MB: a record in bytes (not kB or pages) of a process
    that loaded YADE."""
    for run_dir in thread_sweep.values():
        info = _info(run_dir)
        snap = store.read_snapshot(run_dir / "snapshots" / "snap_0000.npz")
        arrays = snap["contacts"].memory_usage(index=False).sum() + snap["bodies"].memory_usage(index=False).sum()
        assert arrays < 1e6  # 0.07 MB measured: the scene does not make the peak
        assert 100e6 < info["peak_rss_bytes"] < 800e6, info["peak_rss_bytes"]


def test_the_memory_model_predicts_the_engines_peak(thread_sweep):
    """Each engine's recorded peak (1 and 2 threads, one making the packing, one reusing it) within 15 % of
    ``granscalp.memory``'s prediction, fitted to 1,000-70,000-disk runs.  At 100 disks the per-disk terms add
    under 1 MB, so this checks the fit's intercept (YADE's interpreter and modules, 233 MB measured against 250)
    against a real engine; the per-disk, thread and packing terms are checked by the fit's own points
    (``tests/test_memory.py``)."""
    model = memory.load()
    for threads, run_dir in thread_sweep.items():
        info = _info(run_dir)
        predicted = memory.engine_MB(model, 100, threads, info["packing"] == "made")
        measured = info["peak_rss_bytes"] / 1e6
        print(f"{threads} thread(s), packing {info['packing']}: measured {measured:.0f} MB, predicted {predicted:.0f}")
        assert measured == pytest.approx(predicted, rel=0.15)


def test_each_stage_records_what_it_exported(thread_sweep):
    """Per stage: as many exports as snapshots of that stage, their contacts, their seconds (the compacted
    snapshot is exported by the run that made the packing; a run reusing it copies it)."""
    for run_dir in thread_sweep.values():
        info = _info(run_dir)
        path = run_dir / "result.h5"
        stages = {}
        for key, _strain, stage in store.snapshot_strains(path):
            counted = stages.setdefault(stage, {"count": 0, "contacts": 0})
            counted["count"] += 1
            counted["contacts"] += len(store.read_snapshot_h5(path, key)["contacts"])
        if info["packing"] == "reused":
            assert stages.pop("compaction")["count"] == 1
        exports = info["exports"]
        assert set(exports) == set(stages)
        assert sum(e["count"] for e in exports.values()) == info["n_snapshots"] - (info["packing"] == "reused")
        for stage, counted in stages.items():
            assert exports[stage]["count"] == counted["count"], stage
            assert exports[stage]["contacts"] == counted["contacts"], stage
            assert exports[stage]["seconds"] > 0
        assert info["timings"]["export_s"] == pytest.approx(sum(e["seconds"] for e in exports.values()))
        assert json.loads((run_dir / "status.json").read_text())["finalize_s"] > 0


def test_the_engine_starts_yade_without_importing_ipython_and_yade_sees_its_version(yade_available):
    """biaxial.without_console: YADE's runtime reads IPython's version only; the engine gives it the version from
    the package metadata instead of importing IPython (half of YADE's start-up).  Checked in YADE's own
    interpreter: IPython's real modules never load, YADE starts, and it records the version the real IPython
    would give."""
    import subprocess

    from granscalp import engine

    build = engine.find_build("double")
    probe = (
        f"import sys; sys.path.insert(0, {str(engine.SCRIPT_DIR)!r}); sys.path.insert(1, {build.module_path!r})\n"
        "import biaxial; biaxial.without_console()\n"
        "import yade, yade.runtime\n"
        "from importlib import metadata\n"
        "real = metadata.version('ipython').split('.')\n"
        "assert yade.runtime.ipython_version == int(real[0]) * 100 + int(real[1]), yade.runtime.ipython_version\n"
        "print(sorted(m for m in sys.modules if m.split('.')[0] == 'IPython'))\n"
    )
    done = subprocess.run([build.interpreter, "-c", probe], capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip().splitlines()[-1] == "['IPython']", done.stdout  # the stub alone, no IPython.core
