"""The bias analysis of issue 22 (``benchmarks.quasistatic``): seeds paired by setting, from campaign folders or
from the tables it wrote (a measurement kept after its run folders are gone)."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from benchmarks import quasistatic
from granscalp import points


def rows(setting: dict, values: list[float], first_seed: int = 1) -> list[dict]:
    base = {"n": 4000, "boundary": "walls", "memory": 2.0, "kappa": 1.0e4, "inertial_number": 1.0e-3}
    return [{**base, **setting, "seed": first_seed + i, "qp_star": v} for i, v in enumerate(values)]


PAPER = {"start": "impulsive", "absorber": None}
ABSORBING = {"start": "ramp", "absorber": 0.4}


def test_tables_written_in_two_sessions_pair_by_seed_and_a_run_found_twice_counts_once(tmp_path):
    paper = [0.30, 0.31, 0.29, 0.305]
    absorbing = [0.31, 0.315, 0.30, 0.30]
    first = pd.DataFrame(rows(PAPER, paper[:2]) + rows(ABSORBING, absorbing[:2]), columns=quasistatic.COLUMNS)
    first.to_csv(tmp_path / "first.csv", index=False)  # as --csv writes it: NaN for no absorber
    # The second session's table repeats seed 2 (a resumed campaign) with another value: the later one counts.
    second = pd.DataFrame(
        rows(PAPER, paper[1:], first_seed=2) + rows(ABSORBING, [0.5] + absorbing[2:], first_seed=2),
        columns=quasistatic.COLUMNS,
    )
    second.to_csv(tmp_path / "second.csv", index=False)
    frame = quasistatic.table(tmp_path / "first.csv", tmp_path / "second.csv")
    assert len(frame) == 8
    assert list(quasistatic.setting(frame).unique()) == ["impulsive/none", "ramp/0.4"]
    d = quasistatic.differences(frame).set_index("boundary").loc["ramp/0.4"]
    expected = np.array([0.31, 0.5, 0.30, 0.30]) - np.array(paper)
    assert d["seeds"] == 4
    assert d["d_qp_star"] == pytest.approx(expected.mean())
    assert d["ci95"] == pytest.approx(points.t95(3) * expected.std(ddof=1) / 2.0)


def test_a_run_at_another_rest_is_a_setting_of_its_own_and_an_older_table_has_the_default_rest(tmp_path):
    """configs/rest_criterion.yaml's runs differ only in the compaction's unbalanced force: each rest is a setting
    (``/rest r`` where it is not the default), paired by seed with the default's; a table written before the
    column existed reads as the default rest, so its rows stay the default's setting."""
    old = pd.DataFrame(rows(PAPER, [0.30, 0.31]), columns=[c for c in quasistatic.COLUMNS if c != "rest"])
    old.to_csv(tmp_path / "old.csv", index=False)
    loose = pd.DataFrame(rows({**PAPER, "rest": 0.05}, [0.32, 0.34]), columns=quasistatic.COLUMNS)
    loose.to_csv(tmp_path / "loose.csv", index=False)
    frame = quasistatic.table(tmp_path / "old.csv", tmp_path / "loose.csv")
    assert sorted(quasistatic.setting(frame).unique()) == ["impulsive/none", "impulsive/none/rest 0.05"]
    d = quasistatic.differences(frame).set_index("boundary").loc["impulsive/none/rest 0.05"]
    assert d["seeds"] == 2
    assert d["d_qp_star"] == pytest.approx(0.025)


def test_a_growth_compacted_run_is_a_setting_of_its_own_and_an_older_table_was_the_servo(tmp_path):
    """Runs compacted by growth (``compaction.method``) at the servo's settings otherwise: their own setting
    (``/growth``), paired by seed with the servo's; a table written before the column existed reads as the servo."""
    old = pd.DataFrame(rows(ABSORBING, [0.30, 0.31]), columns=[c for c in quasistatic.COLUMNS if c != "compaction"])
    old.to_csv(tmp_path / "old.csv", index=False)
    grown = pd.DataFrame(rows({**ABSORBING, "compaction": "growth"}, [0.33, 0.32]), columns=quasistatic.COLUMNS)
    grown.to_csv(tmp_path / "grown.csv", index=False)
    frame = quasistatic.table(tmp_path / "old.csv", tmp_path / "grown.csv")
    assert sorted(quasistatic.setting(frame).unique()) == ["ramp/0.4", "ramp/0.4/growth"]
    d = quasistatic.differences(frame, reference="ramp/0.4").set_index("boundary").loc["ramp/0.4/growth"]
    assert d["seeds"] == 2
    assert d["d_qp_star"] == pytest.approx(0.02)


def test_a_longer_ramp_is_a_setting_of_its_own_and_an_older_table_had_the_default_ramp(tmp_path):
    """A ramped start of another length (``loading.ramp_periods``) is its own setting (``/ramp r``), paired by seed
    with the default ramp's; a table written before the column existed reads as the default ramp."""
    old = pd.DataFrame(rows(ABSORBING, [0.30, 0.31]), columns=[c for c in quasistatic.COLUMNS if c != "ramp_periods"])
    old.to_csv(tmp_path / "old.csv", index=False)
    longer = pd.DataFrame(rows({**ABSORBING, "ramp_periods": 60.0}, [0.29, 0.33]), columns=quasistatic.COLUMNS)
    longer.to_csv(tmp_path / "longer.csv", index=False)
    frame = quasistatic.table(tmp_path / "old.csv", tmp_path / "longer.csv")
    assert sorted(quasistatic.setting(frame).unique()) == ["ramp/0.4", "ramp/0.4/ramp 60"]
    d = quasistatic.differences(frame, reference="ramp/0.4").set_index("boundary").loc["ramp/0.4/ramp 60"]
    assert d["seeds"] == 2
    assert d["d_qp_star"] == pytest.approx(0.005)


def test_a_run_a_guard_stopped_is_left_out_of_the_table_and_listed_with_its_reason(tmp_path):
    """An unstable run keeps a diagnostic result.h5 but no steady state (and no engine.json): the table reads only
    completed runs, and ``not_completed`` names the others with their status and reason."""
    from granscalp import state

    run = tmp_path / "campaign" / "kappa1000_seed2"
    run.mkdir(parents=True)
    (run / "result.h5").write_bytes(b"")  # the diagnostic's file; reading it as a result would fail
    (run / "params.json").write_text('{"diameters": [0.1, 0.1, 0.1], "sample": {"seed": 2}}')
    reason = "guard overlap tripped in compaction at step 4010"
    state.write_status(run, status=state.RunState.UNSTABLE, reason=reason)
    assert quasistatic.table(tmp_path / "campaign").empty
    missing = quasistatic.not_completed(tmp_path / "campaign")
    assert missing[["run", "n", "seed", "status", "reason"]].values.tolist() == [
        ["kappa1000_seed2", 3, 2, "unstable", reason]
    ]
