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


@pytest.mark.parametrize(
    ("column", "base", "value", "values", "reference", "named", "d_qp_star"),
    [
        # configs/rest_criterion.yaml's runs differ only in the compaction's unbalanced force.
        pytest.param("rest", PAPER, 0.05, [0.32, 0.34], "impulsive/none", "impulsive/none/rest 0.05", 0.025, id="rest"),
        pytest.param("compaction", ABSORBING, "growth", [0.33, 0.32], "ramp/0.4", "ramp/0.4/growth", 0.02, id="growth"),
        pytest.param("ramp_periods", ABSORBING, 60.0, [0.29, 0.33], "ramp/0.4", "ramp/0.4/ramp 60", 0.005, id="ramp"),
        pytest.param(
            "ramp_inertial_stress", ABSORBING, 0.03, [0.29, 0.33], "ramp/0.4", "ramp/0.4/floor 0.03", 0.005, id="floor"
        ),
    ],
)
def test_a_setting_off_the_default_is_its_own_and_an_older_table_had_the_default(
    tmp_path, column, base, value, values, reference, named, d_qp_star
):
    """A run off the default in one column (the compaction's unbalanced force, ``/rest r``; ``compaction.method``,
    ``/growth``; ``loading.ramp_periods`` of a ramped start, ``/ramp r``; ``loading.ramp_inertial_stress``,
    ``/floor f``) is its own setting, paired by seed with the default's; a table written before the column existed
    reads as the default (the rest 0.01, the servo, the ramp of 3 periods, no floor), so its rows stay the
    default's setting."""
    old = pd.DataFrame(rows(base, [0.30, 0.31]), columns=[c for c in quasistatic.COLUMNS if c != column])
    old.to_csv(tmp_path / "old.csv", index=False)
    off = pd.DataFrame(rows({**base, column: value}, values), columns=quasistatic.COLUMNS)
    off.to_csv(tmp_path / "off.csv", index=False)
    frame = quasistatic.table(tmp_path / "old.csv", tmp_path / "off.csv")
    assert sorted(quasistatic.setting(frame).unique()) == [reference, named]
    d = quasistatic.differences(frame, reference=reference).set_index("boundary").loc[named]
    assert d["seeds"] == 2
    assert d["d_qp_star"] == pytest.approx(d_qp_star)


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
