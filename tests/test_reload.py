"""A reloaded packing's contacts detected afresh (engine.redetect_contacts): the same contacts and stresses,
only where a contact holds no history (real engine)."""

from __future__ import annotations

import json

import numpy as np
import pytest
from granscalp.yade_scripts.contract import HISTORY_COLUMNS

from granscalp import reduce, store

from .conftest import SHORT, sweep_summary

pytestmark = pytest.mark.slow


def _shear_rows(run_dir):
    history = store.read_table(run_dir / "result.h5", "history")
    return history[history["stage"].astype(str) == "shear"].reset_index(drop=True)


def test_redetected_contacts_are_the_loaded_ones(tmp_path):
    out = tmp_path / "c"
    table = sweep_summary(out, *SHORT, "--set", "sweep.grid={s: [0.5], engine.redetect_contacts: [false, true]}")
    assert (table["status"] == "completed").all()
    rows, flags = {}, {}
    for run_dir in sorted(p.parent for p in out.glob("*/result.h5")):
        info = json.loads((run_dir / "engine.json").read_text())
        params = json.loads((run_dir / "params.json").read_text())
        key = params["engine"]["redetect_contacts"]
        flags[key] = info["contacts_redetected"]
        rows[key] = _shear_rows(run_dir)
        assert info["packing"] in ("made", "reused")
    assert flags == {False: False, True: True}
    loaded, fresh = rows[False], rows[True]
    assert (loaded["step"] == fresh["step"]).all()
    first = loaded.index[0]
    assert (loaded["n_contacts"].iloc[:5] == fresh["n_contacts"].iloc[:5]).all(), "the collider found every contact"
    # The first step of shear: the lateral stress to rounding; the driven walls' stress differs by 0.2 %
    # (a new wall contact's first step, as the walls start at once), then both follow one path to ~1e-4.
    assert fresh.loc[first, "sxx"] == pytest.approx(loaded.loc[first, "sxx"], rel=1e-12)
    assert fresh.loc[first, "syy"] == pytest.approx(loaded.loc[first, "syy"], rel=5e-3)
    for column in ("sxx", "syy"):
        assert np.allclose(fresh[column].iloc[1:5], loaded[column].iloc[1:5], rtol=1e-3)
    assert set(HISTORY_COLUMNS) <= set(loaded.columns)


def test_contacts_with_history_are_kept_as_loaded(tmp_path):
    """Compaction friction leaves tangential forces in the packing: they must not be dropped."""
    out = tmp_path / "c"
    table = sweep_summary(out, *SHORT, "--set", "sweep.grid.s=[0.5]", "--set", "compaction.friction=0.1")
    assert (table["status"] == "completed").all()
    (run_dir,) = [p.parent for p in out.glob("*/result.h5")]
    assert json.loads((run_dir / "engine.json").read_text())["contacts_redetected"] is False
    assert np.isfinite(table["qp_star"]).all()
    # The compacted snapshot is the packing as saved (and loaded for the shear): it holds tangential forces,
    # sum |f_t| / sum |f_n| = 0.051 measured (the 0.1 friction's limit reached on its contacts).
    snap = store.read_snapshots(run_dir)[0]
    assert snap["stage"] == "compaction"
    grains = snap["contacts"][snap["contacts"]["wall"] == 0]
    assert np.abs(grains["ft"]).sum() / np.abs(grains["fn"]).sum() > 0.02
    # The first row of shear, one step after the load, is the stress of those contacts with their tangential
    # forces, not of their normal forces alone.  syy is left out: the driven walls start at that step.  The one
    # step moves sxx and sxy by up to 4.7e-4 p (six seeds: 1.6e-6 to 4.7e-4 p), the tangential forces account
    # for 6e-4 to 5.9e-3 p, so the test is the distance over (sxx, sxy): the first row's to the stress with
    # them over its distance to the stress without them, measured 0.003-0.19 over the six seeds (the old
    # bound, 1e-4 p on each, was one seed's draw: 2e-5 p; with ids along x that seed gives 1.1e-4 p).
    with_ft = reduce.snapshot_row(snap)
    normal = snap["contacts"].assign(
        fx=snap["contacts"]["fn"] * snap["contacts"]["nx"], fy=snap["contacts"]["fn"] * snap["contacts"]["ny"], ft=0.0
    )
    without_ft = reduce.snapshot_row({**snap, "contacts": normal})
    first = _shear_rows(run_dir).iloc[0]
    near = np.hypot(*(first[c] - with_ft[c] for c in ("sxx", "sxy")))
    far = np.hypot(*(first[c] - without_ft[c] for c in ("sxx", "sxy")))
    assert near < 0.5 * far, (near / with_ft["p"], far / with_ft["p"])
