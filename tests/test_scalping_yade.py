"""The scalping example (configs/scalping.yaml) end to end on a tiny scene, with the real engine, and compare."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml
from scipy import stats

from granscalp import compare, grading, store

from .conftest import REST, ROOT, invoke, shared

# One worker runs the module: its shared fixture is made there, and no other worker waits idle for it.
pytestmark = [pytest.mark.slow, pytest.mark.xdist_group("scalping")]
EXAMPLE = ROOT / "configs" / "scalping.yaml"


@pytest.fixture(scope="module")
def scalping_campaign(tmp_path_factory, yade_available):
    """configs/scalping.yaml made tiny: boxes of 4 d_max and a 0.3 m device, 1 % of shear, 2 seeds."""
    raw = yaml.safe_load(EXAMPLE.read_text())
    raw["sample"]["grading"] = str(ROOT / "configs" / raw["sample"]["grading"])
    raw["sample"]["min_width_ratio"] = 3.0
    raw["loading"].update(axial_strain=0.01, export_interval=0.005, steady_state_start=0.005)
    raw["compaction"].update(max_steps=300000, unbalanced_force=REST)
    zipped = raw["sweep"]["zip"]
    zipped["sample.box_width_in_dmax"] = [4, None, None, None, None]
    zipped["sample.device_width"] = [None, 0.3, 0.3, 0.3, 0.3]
    raw["sweep"]["replicates"] = 2

    def make(folder: Path) -> None:
        folder.mkdir(parents=True)
        path = folder / "scalping.yaml"
        path.write_text(yaml.safe_dump(raw))
        result = invoke("sweep", str(path), "--out", str(folder / "campaign"), "--jobs", "2")
        assert result.exit_code == 0, result.output

    return shared(tmp_path_factory, "scalping", make) / "campaign"


def test_every_variant_completes_with_the_count_its_box_gives(scalping_campaign):
    table = pd.read_csv(scalping_campaign / "summary.csv")
    assert len(table) == 10
    assert (table["status"] == "completed").all()
    assert (table["curve"] == "rockfill").all()
    doc = yaml.safe_load((scalping_campaign / "campaign.yaml").read_text())
    curve_d_max = pd.read_csv(ROOT / "configs" / "curves" / "rockfill.csv", comment="#")["size_mm"].max() / 1e3
    for run in doc["runs"]:
        sample = run["params"]["sample"]
        row = table[table["run_id"] == run["run_id"]].iloc[0]
        result = json.loads((scalping_campaign / run["run_id"] / "params.json").read_text())
        assert result["sample"]["grading"]["name"] == "rockfill"
        # d_max of the modified curve from the config alone: the scalping size, else the curve's, over the scale.
        d_max = (sample["scalp_above"] or curve_d_max) / sample["scale_factor"]
        width = sample["device_width"] or sample["box_width_in_dmax"] * d_max
        snap = store.read_snapshot_h5(scalping_campaign / run["run_id"] / "result.h5", "0000")
        assert snap["stage"] == "compaction"
        # The exported disks follow the modified curve: none above its d_max (scalped), and the largest near it
        # (0.955-0.999 d_max measured over the 10 runs: at least 0.85 d_max).
        diameters = 2.0 * snap["bodies"]["r"].to_numpy()
        assert d_max * 0.85 <= diameters.max() <= d_max * (1 + 1e-9), (run["run_id"], diameters.max(), d_max)
        # The engine got the box's count: the compacted box is as wide as asked, to the scatter of the solid
        # fraction the count assumes (0.84): -2.9 % to +6.9 % measured over the 10 runs, 15 % asserted.
        walls = snap["walls"]
        compacted = walls["x_right"] - walls["x_left"]
        assert compacted == pytest.approx(width, rel=0.15), (run["run_id"], compacted, width)
        assert len(diameters) == row["n_particles"]
        assert row["psd_fit_error"] < 0.1


def test_compare_prints_one_sentence_per_variant_and_writes_its_tables(scalping_campaign):
    result = invoke("compare", str(scalping_campaign))
    assert result.exit_code == 0, result.output
    sentences = [line for line in result.output.splitlines() if "changes (q/p)* by" in line]
    assert len(sentences) == 4
    assert sentences[0].startswith("scalping at 56 mm, in a 0.3 m device changes (q/p)* by ")
    assert any(s.startswith("scalp-and-replace at 56 mm (replaced from 20 mm)") for s in sentences)
    assert any(s.startswith("parallel scaling by 1/1.5") for s in sentences)
    table = pd.read_csv(scalping_campaign / "compare" / "compare.csv")
    records = json.loads((scalping_campaign / "compare" / "compare.json").read_text())
    assert len(table) == len(records) == 4
    # The difference is the variant's mean minus the prototype's, with Welch's interval: recomputed here
    # from the runs' own (q/p)* by scipy.
    runs = pd.read_csv(scalping_campaign / "summary.csv")
    doc = yaml.safe_load((scalping_campaign / "campaign.yaml").read_text())
    labels = {r["run_id"]: grading.variant_label(r["params"]["sample"]) for r in doc["runs"]}
    runs["variant"] = runs["run_id"].map(labels)
    means = runs.groupby("variant")["qp_star"].mean()
    for _, row in table.iterrows():
        assert row["qp_star_difference"] == pytest.approx(means[row["variant"]] - means["prototype"], abs=1e-12)
        welch = stats.ttest_ind(
            runs.loc[runs["variant"] == row["variant"], "qp_star"],
            runs.loc[runs["variant"] == "prototype", "qp_star"],
            equal_var=False,
        )
        low, high = welch.confidence_interval(0.95)
        assert row["qp_star_difference_ci95"] == pytest.approx((high - low) / 2, rel=1e-9)
        assert row["significant"] == (not low <= 0.0 <= high)
        assert np.isfinite(row[["a_c_difference", "a_fn_difference", "a_ft_difference"]].astype(float)).all()
    for name in ("qp_star_by_variant.png", "gradings_rockfill.png"):
        assert (scalping_campaign / "compare" / name).stat().st_size > 10_000


def test_compare_without_a_prototype_is_one_line(tmp_path, scalping_campaign):
    import shutil

    copy = tmp_path / "noproto"
    shutil.copytree(scalping_campaign, copy)
    doc = yaml.safe_load((copy / "campaign.yaml").read_text())
    for run in doc["runs"]:
        if grading.is_prototype(run["params"]["sample"]):
            shutil.rmtree(copy / run["run_id"])
    result = invoke("compare", str(copy))
    assert result.exit_code == 2
    assert result.output.strip().count("\n") == 0
    assert "expected one prototype point" in result.output


def test_welch_interval_of_a_difference_against_scipy():
    rng = np.random.default_rng(0)
    a, b = rng.normal(0.30, 0.02, 4), rng.normal(0.32, 0.01, 6)
    ci = {x: stats.t.ppf(0.975, len(v) - 1) * v.std(ddof=1) / np.sqrt(len(v)) for x, v in (("a", a), ("b", b))}
    proto = pd.Series({"qp_star": a.mean(), "qp_star_ci95": ci["a"], "n_replicates": 4})
    variant = pd.Series({"qp_star": b.mean(), "qp_star_ci95": ci["b"], "n_replicates": 6})
    diff, half = compare.difference(proto, variant, "qp_star")
    welch = stats.ttest_ind(b, a, equal_var=False)
    low, high = welch.confidence_interval(0.95)
    assert diff == pytest.approx(b.mean() - a.mean())
    assert half == pytest.approx((high - low) / 2, rel=1e-9)
    assert "no significant change" in compare.sentence("x", 0.004, 0.010, True)
    assert "significant decrease" in compare.sentence("x", -0.02, 0.010, True)


def test_one_seed_points_use_their_own_errors_and_say_so():
    # One seed each: se = ci95 / z_{0.975} per point, normal quantile for the difference.
    proto = pd.Series({"qp_star": 0.30, "qp_star_ci95": stats.norm.ppf(0.975) * 0.003, "n_replicates": 1})
    variant = pd.Series({"qp_star": 0.31, "qp_star_ci95": stats.norm.ppf(0.975) * 0.004, "n_replicates": 1})
    diff, half = compare.difference(proto, variant, "qp_star")
    assert diff == pytest.approx(0.01)
    assert half == pytest.approx(stats.norm.ppf(0.975) * 0.005, rel=1e-6)
    text = compare.sentence("scalping at 50 mm", diff, half, seeds_measured=False)
    assert text.startswith("scalping at 50 mm changes (q/p)* by +0.010 +- 0.010 (95 %): ")
    assert text.endswith("(one seed: the interval holds no seed-to-seed scatter)")


def test_the_report_of_a_grading_campaign_answers_with_the_comparison_and_plot_draws_it(tmp_path, scalping_campaign):
    """``granscalp report`` on the scalping example: the comparison's sentences are its answer, and ``plot`` draws
    the comparison's figures (gradings, (q/p)* by variant), not (q/p)* against s, which means nothing here."""
    from .test_report import decoded_figures, parsed_report

    folder = tmp_path / "s"
    shutil.copytree(scalping_campaign, folder)
    shutil.rmtree(folder / "figures", ignore_errors=True)
    page, _ = parsed_report(folder)
    table, _ = compare.build(folder)
    assert list(table["sentence"]) == [item for item in page.items if item in set(table["sentence"])]
    assert len(table) == 4
    assert page.items[: len(table)] == list(table["sentence"]), "the answer comes first"
    decoded_figures(page)
    names = {p.stem for p in (folder / "figures").glob("*.png")}
    assert "qp_star_by_variant" in names
    assert any(n.startswith("gradings_") for n in names)
    assert "fig3_qp_star_vs_s" not in names


def _resweep(scalping_campaign: Path, folder: Path, **sweep_keys) -> list[str]:
    """The example's prototype and its 56 mm scalping, resumed in a copy of the campaign with ``sweep_keys``; the
    copy's compare sentences."""
    shutil.copytree(scalping_campaign, folder)
    raw = yaml.safe_load((scalping_campaign.parent / "scalping.yaml").read_text())
    raw["sweep"]["zip"] = {k: v[:2] for k, v in raw["sweep"]["zip"].items()}
    raw["sweep"].update(sweep_keys)
    path = folder.parent / f"{folder.name}.yaml"
    path.write_text(yaml.safe_dump(raw))
    result = invoke("sweep", str(path), "--out", str(folder), "--jobs", "2")
    assert result.exit_code == 0, result.output
    compared = invoke("compare", str(folder))
    assert compared.exit_code == 0, compared.output
    return compared.stdout.strip().splitlines()


def test_a_difference_above_its_tolerance_gets_seeds_on_both_sides_until_the_cap(tmp_path, scalping_campaign):
    """sweep.target_difference_ci far below the scatter of 1 % of shear: the prototype and the variant grow from 2
    to 3 seeds together (the cap), the round stops there, and the sentence says the tolerance was not met and why."""
    (line,) = _resweep(scalping_campaign, tmp_path / "tight", target_difference_ci=1e-4, max_replicates=3)
    table = pd.read_csv(tmp_path / "tight" / "summary.csv").query("status != 'stale'")  # the copy's other points
    assert sorted(table["seed"]) == [1, 1, 2, 2, 3, 3]
    assert (table["status"] == "completed").all()
    assert line.startswith("scalping at 56 mm, in a 0.3 m device changes (q/p)* by ")
    assert line.endswith("the tolerance +-0.0001 was not met (3 and 3 seeds, the cap sweep.max_replicates = 3)")
    row = pd.read_csv(tmp_path / "tight" / "compare" / "compare.csv").iloc[0]
    assert not bool(row["tolerance_met"])
    assert row["qp_star_difference_ci95"] > 1e-4


def test_a_difference_within_its_tolerance_adds_no_seed_and_says_how_large_a_change_it_excludes(
    tmp_path, scalping_campaign
):
    (line,) = _resweep(scalping_campaign, tmp_path / "loose", target_difference_ci=5.0)
    table = pd.read_csv(tmp_path / "loose" / "summary.csv").query("status != 'stale'")
    assert sorted(table["seed"]) == [1, 1, 2, 2]
    row = pd.read_csv(tmp_path / "loose" / "compare" / "compare.csv").iloc[0]
    assert bool(row["tolerance_met"])
    bound = abs(row["qp_star_difference"]) + row["qp_star_difference_ci95"]
    assert line.endswith(f"within +-5, no change larger than {bound:.3f}")
