"""Integration: the real YADE on a tiny scene, through sweep -> HDF5 -> summary.

The tolerances are physical: at I = 1e-3 the sample is quasi-static, so the
contact stress must equal the wall stress up to inertial fluctuations (a few
per cent with 300 disks), and the force-controlled walls must hold the
confining pressure to within the same order.
"""

from __future__ import annotations

import io
import json

import numpy as np
import pandas as pd
import pytest

from granscalp import campaign, store, summary

from .conftest import TINY, invoke

pytestmark = pytest.mark.slow
PRESSURE = 1.0e4


def run_dirs(out):
    return sorted(p.parent for p in out.glob("*/result.h5"))


def test_every_run_completes_with_a_summary(tiny_campaign):
    table = pd.read_csv(tiny_campaign / "summary.csv")
    assert list(table.columns[: len(summary.COLUMNS)]) == summary.COLUMNS
    assert len(table) == 2
    assert (table["status"] == "completed").all()
    numeric = table[["qp_peak", "qp_star", "qp_star_sem", "solid_fraction", "coordination", "wall_time_s"]]
    assert np.isfinite(numeric.to_numpy()).all()
    # A dense packing peaks above its steady state: measured peaks 0.413 and 0.442 against (q/p)* 0.352 and 0.350.
    assert (table["qp_peak"] > table["qp_star"] + 0.02).all(), table[["qp_peak", "qp_star"]]
    # Frictional disks (mu = 0.4) in a steady shear: measured (q/p)* 0.352 (s = 0.2) and 0.350 (s = 0.6), with
    # standard errors 0.003 and 0.008.
    assert ((table["qp_star"] > 0.28) & (table["qp_star"] < 0.42)).all(), table["qp_star"]
    assert ((table["solid_fraction"] > 0.7) & (table["solid_fraction"] < 0.91)).all()


def test_contact_stress_equals_wall_stress(tiny_campaign):
    for run_dir in run_dirs(tiny_campaign):
        reduced = store.read_table(run_dir / "result.h5", "reduced")
        gap = (reduced["p"] - reduced["wall_p"]).abs() / reduced["wall_p"]
        assert gap.max() < 0.05, reduced[["strain", "p", "wall_p"]]
        shear = reduced[reduced["stage"] == "shear"]
        gap_q = (shear["q"] - shear["wall_q"]).abs() / shear["wall_p"]
        assert gap_q.max() < 0.05


def test_lateral_stress_holds_the_confining_pressure(tiny_campaign):
    for run_dir in run_dirs(tiny_campaign):
        reduced = store.read_table(run_dir / "result.h5", "reduced")
        assert (reduced["wall_sxx"] / PRESSURE - 1).abs().max() < 0.05
        assert abs(reduced["wall_sxx"].mean() / PRESSURE - 1) < 0.02
        # The compacted state is isotropic at p.
        compacted = reduced[reduced["stage"] == "compaction"].iloc[-1]
        assert compacted["wall_syy"] == pytest.approx(PRESSURE, rel=0.02)


def test_no_grain_leaves_the_box_and_values_are_finite(tiny_campaign):
    for run_dir in run_dirs(tiny_campaign):
        path = run_dir / "result.h5"
        for key, _strain, _stage in store.snapshot_strains(path):
            snap = store.read_snapshot_h5(path, key)
            b, w = snap["bodies"], snap["walls"]
            slack = 0.01 * b["r"].min()
            assert (b["x"] - b["r"] >= w["x_left"] - slack).all()
            assert (b["x"] + b["r"] <= w["x_right"] + slack).all()
            assert (b["y"] - b["r"] >= w["y_bottom"] - slack).all()
            assert (b["y"] + b["r"] <= w["y_top"] + slack).all()
            assert np.isfinite(snap["contacts"].to_numpy(dtype=float)).all()
            assert np.isfinite(b[["x", "y", "r"]].to_numpy()).all()
            assert b["vx"].isna().all(), "velocities are exported only when effects.exports asks"
            # Rigid-grain regime: overlaps are tiny at kn / (p t) = 1e4.
            assert (snap["contacts"]["overlap"] < 0.01 * 2 * b["r"].min()).all()


def test_disks_have_2d_mass_and_sizes_follow_the_psd(tiny_campaign):
    for run_dir in run_dirs(tiny_campaign):
        params = json.loads((run_dir / "params.json").read_text())
        attrs = store.read_attrs(run_dir / "result.h5")
        d = np.sort(np.array(params["diameters"]))
        snap = store.read_snapshot_h5(run_dir / "result.h5", "0000")
        np.testing.assert_allclose(np.sort(2 * snap["bodies"]["r"].to_numpy()), d)
        # The grains were given ids along x (placement.spatial_order); the compaction moves them only so far.
        rank = snap["bodies"].sort_values("id")["x"].rank().to_numpy()
        spearman = np.corrcoef(rank, np.arange(rank.size))[0, 1]
        assert spearman > 0.9, spearman
        assert attrs["summary"]["psd_fit_error"] < 0.05
        assert attrs["yade_version"] == "2023.02a"
        assert attrs["yade_precision"] == "PrecisionDouble"
        assert attrs["params"]["sample"]["seed"] == attrs["seed"]
        assert attrs["granscalp_version"]


def test_rerunning_the_same_sweep_runs_nothing(tiny_campaign):
    products = {p: p.stat().st_mtime_ns for p in tiny_campaign.glob("*/result.h5")}
    result = invoke("sweep", str(TINY), "--out", str(tiny_campaign))
    assert result.exit_code == 0, result.output
    assert "0 runs to do, 2 already complete" in result.output
    assert {p: p.stat().st_mtime_ns for p in tiny_campaign.glob("*/result.h5")} == products


def test_status_summary_and_contacts_commands(tiny_campaign):
    status = invoke("status", str(tiny_campaign), "--format", "json")
    assert status.exit_code == 0
    assert {r["status"] for r in json.loads(status.output)} == {"completed"}
    # A completed run shows the strain it reached (tiny.yaml shears to 4 %), not NaN.
    assert [r["axial_strain"] for r in json.loads(status.output)] == pytest.approx([0.04, 0.04], abs=1e-4)
    table = invoke("summary", str(tiny_campaign), "--format", "csv")
    assert table.exit_code == 0
    assert len(pd.read_csv(io.StringIO(table.output))) == 2
    run_dir = run_dirs(tiny_campaign)[0]
    contacts = invoke("contacts", str(run_dir), "--strain", "0.02", "--format", "csv")
    assert contacts.exit_code == 0
    frame = pd.read_csv(
        io.StringIO(contacts.output.split("\n", 1)[1] if contacts.output.startswith("#") else contacts.output)
    )
    assert list(frame.columns) == store.CONTACT_FRAME_COLUMNS
    assert len(frame) > 100
    # Compression positive; the viscous part may make a separating contact slightly negative.
    assert (frame["fn"] > -0.05 * frame["fn"].abs().max()).all()


def test_resolved_campaign_is_written_beside_the_results(tiny_campaign):
    doc = campaign.read_resolved(tiny_campaign)
    assert len(doc["runs"]) == 2
    assert doc["yade"]["version"] == "2023.02a"
    for run in doc["runs"]:
        assert (tiny_campaign / run["run_id"] / "biaxial.py").is_file()
        assert run["params"]["material"]["friction"] == 0.4


def test_steady_means_of_contact_and_wall_stress_agree(tiny_campaign):
    table = pd.read_csv(tiny_campaign / "summary.csv")
    # Measured: p gaps -6e-5 and 3e-4, q gaps 4e-4 and 2.8e-3.
    assert (table["p_gap_steady"].abs() < 1e-3).all(), table["p_gap_steady"]
    assert (table["q_gap_steady"].abs() < 1e-2).all(), table["q_gap_steady"]


def steady_window(run_dir):
    reduced = store.read_table(run_dir / "result.h5", "reduced")
    return reduced[(reduced["stage"] == "shear") & (reduced["strain"] >= 0.02 - 1e-9)]


def test_microstructure_columns_are_in_the_summary(tiny_campaign):
    table = pd.read_csv(tiny_campaign / "summary.csv")
    columns = ["a_c", "a_ln", "a_fn", "a_ft", "qp_fabric", "z", "z_nonfloating", "floating_fraction"]
    for column in columns + [c + "_sem" for c in columns]:
        assert np.isfinite(table[column]).all(), column
    assert ((table["floating_fraction"] > 0) & (table["floating_fraction"] < 0.5)).all()
    assert (table["z_nonfloating"] > table["z"]).all(), "removing rattlers raises the coordination"
    # Under axial compression the contact network and the normal forces align with the major stress.
    assert (table["a_c"] > 0.05).all()
    assert (table["a_fn"] > 0.05).all()


def test_eq6_holds_in_the_steady_state(tiny_campaign):
    """Eq. 6 drops products of anisotropies (a_c a_fn / 2 ~ 0.08 here): 12 % is its own accuracy."""
    table = pd.read_csv(tiny_campaign / "summary.csv")
    assert (table["eq6_gap_steady"].abs() < 0.12).all(), table[["qp_star", "qp_fabric", "eq6_gap_steady"]]


def test_fit_and_moment_methods_agree_on_real_runs(tiny_campaign):
    for run_dir in run_dirs(tiny_campaign):
        window = steady_window(run_dir)
        for name in ("a_c", "a_ln", "a_fn", "a_ft"):
            gap = abs(window[name].mean() - window[name + "_moment"].mean())
            assert gap < 0.03, (run_dir.name, name, gap)


def test_every_figure_is_written_and_not_blank(tiny_campaign):
    import matplotlib.image

    result = invoke("plot", str(tiny_campaign))
    assert result.exit_code == 0, result.output
    figures = tiny_campaign / "figures"
    expected = [
        "fig1_grading_curves",
        "fig3_qp_star_vs_s",
        "fig5_anisotropies_vs_s",
        "qp_vs_strain",
        "eq6_qp_from_fabric",
    ]
    expected += [f"fig2_packing_{p.name}" for p in run_dirs(tiny_campaign)]
    expected += [f"fig4_forces_{p.name}" for p in run_dirs(tiny_campaign)]
    for stem in expected:
        png = figures / f"{stem}.png"
        assert png.is_file(), stem
        assert (figures / f"{stem}.pdf").stat().st_size > 1000
        pixels = matplotlib.image.imread(png)
        assert pixels[..., :3].std() > 0.05, f"{stem} looks blank"


def test_every_command_has_a_complete_one_line_help():
    """`granscalp --help` lists each command with a whole sentence, never one cut at an abbreviation."""
    from granscalp.cli import main

    for name, command in main.commands.items():
        if command.hidden:
            continue
        line = command.get_short_help_str(limit=60)
        assert line == command.short_help, name
        assert line.endswith("."), (name, line)
        assert not line.endswith("..."), (name, line)
