"""One way to run a campaign: ``execute`` owns the lock, the rounds and the summary, and gives every backend the
same plan.  A recording backend stands in for an executing one; nothing here runs the engine."""

from __future__ import annotations

import json
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import ClassVar

import pytest
from click.testing import CliRunner

from granscalp import config, execute, launcher, plan, progress, slurm, state
from granscalp.cli import main
from granscalp.errors import CampaignError
from granscalp.state import RunState

TINY = Path(__file__).resolve().parent.parent / "configs" / "tiny.yaml"


@dataclass
class Recording:
    """A backend that executes nothing: it records each plan it gets and leaves its runs in ``mark``."""

    waited: bool = True
    mark: RunState | None = None
    plans: list[list[tuple[str, dict]]] = field(default_factory=list)
    name: ClassVar[str] = "recording"

    def launch(self, folder: Path, current: plan.Plan) -> execute.Launched:
        with pytest.raises(CampaignError):  # execute holds the campaign lock while a backend executes
            with state.campaign_lock(folder):
                pass
        self.plans.append(planned(current.to_start))
        finals = {}
        if self.mark is not None:
            for run in current.to_start:
                finals[run.run_id] = state.write_status(folder / run.run_id, status=self.mark, reason="recorded")
        return execute.Launched(finals, waited=self.waited, message="recorded")

    def preview(self, folder: Path, current: plan.Plan) -> list[str]:
        return ["# recording"]


def planned(specs) -> list[tuple[str, dict]]:
    """What a plan asks to run: each run's id and its parameters (the engine's input comes from these)."""
    return [(spec.run_id, spec.params) for spec in specs]


def tiny(*overrides: str) -> config.Config:
    return config.load(TINY, overrides)


def test_sweep_gives_the_same_plan_to_the_backend_it_names(tmp_path, monkeypatch):
    """`granscalp sweep --backend local` and `--backend slurm` go through one execute: swapped for recording
    backends, both receive the plan the sweep makes."""
    made: dict[str, Recording] = {}

    def registered(name):
        class Registered:
            @staticmethod
            def from_config(cfg, jobs=None):
                made[name] = Recording(waited=False)
                return made[name]

        return Registered

    monkeypatch.setattr(execute, "BACKENDS", {name: registered(name) for name in ("local", "slurm")})
    for name in ("local", "slurm"):
        result = CliRunner().invoke(main, ["sweep", str(TINY), "--out", str(tmp_path / name), "--backend", name])
        assert result.exit_code == 0, result.output
        assert "recorded" in result.output
    expected = plan.make(tiny(), tmp_path / "fresh", retry_failed=False)
    assert made["local"].plans == made["slurm"].plans == [planned(expected.to_start)]
    assert len(expected.to_start) == 2


def test_the_local_and_slurm_backends_execute_the_plan_a_fake_backend_sees(tmp_path, monkeypatch):
    """The local backend hands the launcher, and the Slurm backend writes into its tasks file, exactly the runs a
    recording backend receives for the same campaign."""
    cfg = tiny("execution.timeout_s=600")
    fake = Recording(mark=RunState.FAILED)
    execute.execute(cfg, tmp_path / "fake", fake)

    launched = []

    def run_local(specs, out, jobs, reporter, timeout_s=None):
        launched.append((planned(specs), jobs, timeout_s))
        return {s.run_id: state.write_status(out / s.run_id, status=RunState.FAILED, reason="not run") for s in specs}

    monkeypatch.setattr(launcher, "run_local", run_local)
    outcome = execute.execute(cfg, tmp_path / "local", execute.LocalBackend(2, 600.0, reporter=progress.Silent))
    assert launched == [(fake.plans[0], 2, 600.0)]
    assert sorted(outcome.finals) == sorted(run_id for run_id, _ in fake.plans[0])
    assert list(outcome.table["status"]) == [RunState.FAILED] * 2
    assert outcome.exit_code == 1
    assert (tmp_path / "local" / "summary.csv").is_file()
    assert outcome.summary_path == tmp_path / "local" / "summary.csv"

    monkeypatch.setattr(slurm, "submit", lambda out, command, run_ids, script_path: "42")
    out = tmp_path / "slurm"
    outcome = execute.execute(cfg, out, execute.make_backend("slurm", cfg))
    (tasks,) = (out / slurm.SLURM_DIR).glob("tasks-*.txt")
    assert tasks.read_text().split() == [run_id for run_id, _ in fake.plans[0]]
    assert outcome.message.startswith("slurm: submitted job array 42 (2 tasks")
    # slurm.mem auto is sized in the script itself, as the dry run says (granscalp.memory), never written as 'auto'.
    (script,) = (out / slurm.SLURM_DIR).glob("array-*.sh")
    mem = re.search(r"^#SBATCH --mem=(\d+)M$", script.read_text(), re.MULTILINE)
    assert mem, script.read_text()
    assert f"--mem={mem.group(1)}M, 1.5 x the largest run's predicted peak" in outcome.message
    dry = execute.preview(cfg, tmp_path / "fresh", execute.make_backend("slurm", cfg))
    assert f"#SBATCH --mem={mem.group(1)}M" in "".join(dry.backend_text)
    with pytest.raises(ValueError, match="mem 'auto' must be resolved"):
        slurm.script(out, out / "tasks.txt", 1, slurm.resources_of(cfg.slurm))
    assert outcome.table is None
    assert outcome.exit_code == 0
    assert not (out / "summary.csv").exists()


def test_execute_makes_the_rounds_of_target_ci(tmp_path):
    """With sweep.target_ci the rounds are execute's: a point whose runs all failed gets more seeds, and the
    second round starts only those, up to sweep.max_replicates."""
    cfg = tiny("sweep.replicates=2", "sweep.target_ci=0.01", "sweep.max_replicates=4")
    fake = Recording(mark=RunState.FAILED)
    rounds = []
    outcome = execute.execute(cfg, tmp_path / "c", fake, on_round=rounds.append)
    assert [len(p) for p in fake.plans] == [4, 4]
    assert not {i for i, _ in fake.plans[0]} & {i for i, _ in fake.plans[1]}
    assert [r.added_seeds for r in rounds] == [0, 4]
    assert len(outcome.plan.runs) == 8
    assert len(outcome.table) == 8
    assert outcome.exit_code == 1


def test_retry_failed_and_rerun_choose_what_starts_again(tmp_path):
    """Failed runs are left alone, started again with retry_failed, and every run is started with rerun (a
    measurement); a second sweep of the same folder meanwhile is refused by the lock."""
    cfg, out = tiny(), tmp_path / "c"
    fake = Recording(mark=RunState.FAILED)
    execute.execute(cfg, out, fake)
    execute.execute(cfg, out, fake)
    execute.execute(cfg, out, fake, retry_failed=True)
    assert [len(p) for p in fake.plans] == [2, 0, 2]
    for run_id, _ in fake.plans[0]:
        state.write_status(out / run_id, status=RunState.UNSTABLE)
    execute.execute(cfg, out, fake, rerun=True)
    assert len(fake.plans[-1]) == 2
    with state.campaign_lock(out), pytest.raises(CampaignError, match="no other sweep"):
        execute.execute(cfg, out, fake)


def test_run_planned_starts_every_run_each_time(tmp_path, monkeypatch):
    """run_planned (calibration, benchmarks): a raw config run to its end on the local backend, each run
    started afresh every time, its final states in the outcome."""
    started = []

    def run_local(specs, out, jobs, reporter, timeout_s=None):
        started.append([s.run_id for s in specs])
        return {s.run_id: state.write_status(out / s.run_id, status=RunState.FAILED, reason="not run") for s in specs}

    monkeypatch.setattr(launcher, "run_local", run_local)
    raw = {"sample": {"n_particles": 300}, "sweep": {"grid": {"s": [0.3, 0.5]}}}
    for _ in range(2):
        outcome = execute.run_planned(raw, tmp_path / "m")
        assert [outcome.state_of(r.run_id)["status"] for r in outcome.plan.runs] == ["failed", "failed"]
    assert started[0] == started[1]
    assert len(started[0]) == 2


def test_a_large_sweep_needs_confirming_and_a_dry_run_lists_its_first_runs(tmp_path):
    cfg = tiny("execution.confirm_above=1")
    with pytest.raises(config.ConfigError, match="add --yes"):
        execute.execute(cfg, tmp_path / "c", Recording())
    shown = execute.preview(cfg, tmp_path / "c", Recording())
    assert shown.plan is None
    assert shown.n_runs == 2
    assert len(shown.first) == 2
    assert not (tmp_path / "c").exists()
    shown = execute.preview(tiny(), tmp_path / "c", Recording())
    assert [row["action"] for row in shown.rows] == ["run", "run"]
    assert shown.backend_text == ["# recording"]


def test_run_states_are_the_strings_of_status_json(tmp_path):
    """RunState members are written as status.json's plain strings and read back as members."""
    state.write_status(tmp_path, status=RunState.UNSTABLE, reason="x")
    assert json.loads((tmp_path / state.STATUS_FILE).read_text())["status"] == "unstable"
    assert state.effective_state(tmp_path) is RunState.UNSTABLE
    assert f"{RunState.COMPLETED}" == str(RunState.COMPLETED) == "completed"
    for member in RunState:
        assert f"\n{member.value} " in state.__doc__, f"{member.value} is missing from state's table"


def test_the_plan_notes_the_papers_walls_where_their_wave_is_not_quasi_static(tmp_path):
    """guards.advice: the paper's walls from guards.WAVE_ADVICE_DISKS disks on get a note (once for all the runs it
    concerns, in the dry run and the sweep), the absorbing walls, the cell and smaller samples none."""
    from granscalp import guards

    at = f"sample.n_particles={guards.WAVE_ADVICE_DISKS}"
    noted = plan.make(tiny(at), tmp_path / "a", retry_failed=False)
    assert set(noted.notes) == set(noted.todo)
    assert len(noted.todo) == 2
    (line,) = noted.note_lines()
    assert "loading.absorber: 0.4" in line
    assert "(2 runs, e.g." in line
    for overrides in (
        (f"sample.n_particles={guards.WAVE_ADVICE_DISKS - 100}",),
        (at, "loading.start=ramp", "loading.absorber=0.4"),
        (at, "loading.boundary=periodic"),
    ):
        assert plan.make(tiny(*overrides), tmp_path / "b", retry_failed=False).notes == {}, overrides
    result = CliRunner().invoke(main, ["sweep", str(TINY), "--set", at, "--dry-run", "--out", str(tmp_path / "c")])
    assert result.exit_code == 0, result.output
    assert result.output.count("note: loading.start: impulsive") == 1


def test_the_plan_notes_a_ramp_too_short_for_a_stiff_sample(tmp_path):
    """guards.advice: walls started by a ramp of fewer than guards.RAMP_ADVICE_PERIODS estimated periods at
    stiffness_level guards.RAMP_ADVICE_STIFFNESS or more get a note naming the keys; a longer ramp, a softer
    contact or another start none (the cell has no ramp: config refuses it)."""
    from granscalp import guards

    stiff = f"material.stiffness_level={guards.RAMP_ADVICE_STIFFNESS:g}"
    ramp = ("loading.start=ramp", "loading.absorber=0.4")
    noted = plan.make(tiny(stiff, *ramp), tmp_path / "a", retry_failed=False)
    assert noted.todo
    assert set(noted.notes) == set(noted.todo)
    (line,) = noted.note_lines()
    assert line.startswith("note: loading.ramp_periods: 3 at material.stiffness_level 100000:"), line
    assert f"set loading.ramp_periods: 60 (at least {guards.RAMP_ADVICE_PERIODS:g}) and" in line
    assert f"loading.ramp_inertial_stress: {guards.RAMP_ADVICE_STRESS:g}" in line
    # The inertial-stress floor alone does not make a short ramp quasi-static (I = 5e-4: README): still noted.
    floored = plan.make(
        tiny(stiff, *ramp, f"loading.ramp_inertial_stress={guards.RAMP_ADVICE_STRESS:g}"), tmp_path / "w", False
    )
    assert floored.notes
    for overrides in (
        (stiff, *ramp, f"loading.ramp_periods={guards.RAMP_ADVICE_PERIODS:g}"),
        (f"material.stiffness_level={guards.RAMP_ADVICE_STIFFNESS / 2:g}", *ramp),
        (stiff, "loading.start=affine", "loading.absorber=0.4"),
    ):
        assert plan.make(tiny(*overrides), tmp_path / "b", retry_failed=False).notes == {}, overrides


def test_runs_sharing_a_packing_wait_for_the_one_making_it_and_checkpointed_runs_start_first(tmp_path):
    """The local launcher's choice of the next run (the engine-side of it: test_checkpoints)."""
    from collections import deque
    from types import SimpleNamespace

    from granscalp.yade_scripts import checkpoint

    specs = [SimpleNamespace(run_id=name) for name in ("a1", "a2", "b1", "own")]
    shared, other = tmp_path / "packings" / "A.yade.gz", tmp_path / "packings" / "B.yade.gz"
    packings = {"a1": shared, "a2": shared, "b1": other, "own": tmp_path / "own" / "packing.yade.gz"}
    (tmp_path / "b1" / checkpoint.FOLDER / "0001").mkdir(parents=True)
    assert [s.run_id for s in launcher.resumed_first(specs, tmp_path)] == ["b1", "a1", "a2", "own"]
    queue = deque(specs[1:])
    active = {"a1": object()}  # started first: making A
    assert launcher.next_startable(queue, active, packings).run_id == "b1"  # a2 waits for A
    active["b1"] = object()
    assert launcher.next_startable(queue, active, packings).run_id == "own"
    assert launcher.next_startable(queue, active, packings) is None
    assert [s.run_id for s in queue] == ["a2"]
    shared.parent.mkdir()
    shared.write_bytes(b"")  # A is made: a2 reuses it
    assert launcher.next_startable(queue, active, packings).run_id == "a2"
    assert not queue
    queue = deque([specs[1]])
    assert launcher.next_startable(queue, {}, packings).run_id == "a2"  # nobody makes A: a2 makes it
