"""Measured grading curves, their modifications, the beta fit and the device (no engine)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from granscalp import config, grading, psd
from granscalp.errors import ConfigError

from .conftest import invoke

ROOT = Path(__file__).resolve().parent.parent
ROCKFILL = ROOT / "configs" / "curves" / "rockfill.csv"


def write_csv(tmp_path: Path, text: str, name: str = "curve.csv") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def sample_of(**changes) -> dict:
    raw = {"sample": {"grading": str(ROCKFILL), **changes}, "sweep": {"grid": {"sample.seed": [1]}}}
    return config.from_dict(raw).base_run()["sample"]


# --------------------------------------------------------------- reading curves
def test_rockfill_curve_reads_in_metres_and_interpolates_monotonically():
    curve = grading.read_curve(ROCKFILL)
    assert curve.d_min == pytest.approx(0.010)
    assert curve.d_max == pytest.approx(0.100)
    d = np.geomspace(curve.d_min, curve.d_max, 2000)
    h = curve.h(d)
    assert h[0] == 0.0
    assert h[-1] == pytest.approx(1.0)
    assert np.all(np.diff(h) >= 0.0)  # PCHIP keeps the curve monotone between sieves
    # Through every sieve point exactly.
    np.testing.assert_allclose(curve.h(curve.sizes), curve.passing / 100.0, atol=1e-12)


def test_unit_column_and_pan_fraction(tmp_path):
    path = write_csv(tmp_path, "size,unit,passing\n1,m,5\n2,m,40\n4,m,100\n")
    curve = grading.read_curve(path)
    assert curve.d_max == 4.0
    assert curve.fines_fraction == pytest.approx(0.05)
    # The pan (5 % finer than the finest sieve) is not simulated: the curve is renormalized over 1-4 m.
    assert float(curve.h(1.0)) == 0.0
    assert float(curve.h(2.0)) == pytest.approx((0.40 - 0.05) / 0.95)


@pytest.mark.parametrize(
    ("text", "row", "expected"),
    [
        ("size_mm,passing_percent\n1,0\n0,50\n4,100\n", "row 3", "sieve size > 0"),
        ("size_mm,passing_percent\n1,0\n3,50\n2,100\n", "row 4", "sizes increasing"),
        ("size_mm,passing_percent\n1,0\n2,120\n4,100\n", "row 3", "within 0-100"),
        ("size_mm,passing_percent\n1,0\n2,60\n3,40\n4,100\n", "row 4", "non-decreasing"),
        ("size_mm,passing_percent\n1,0\n4,100\n", "", "at least 3 rows"),
        ("size_mm,passing_percent\n1,0\n2,50\n4,97\n", "row 4", "100 % passing at the largest size"),
        ("size,passing\n1,0\n2,50\n4,100\n", "row 1", "'unit' column"),
        ("size,unit,passing\n1,mm,0\n2,m,50\n4,mm,100\n", "row 3", "one unit"),
        ("size,unit,passing\n1,ft,0\n2,ft,50\n4,ft,100\n", "row 2", "expected unit m, cm, mm"),
        ("sieve,percent\n1,0\n2,50\n4,100\n", "row 1", "expected a header"),
        ("size_mm,passing_percent\n1,0\n2,abc\n4,100\n", "row 3", "expected a number"),
        ("size_mm,passing_percent\n1,0\n2\n4,100\n", "row 3", "expected 2 values"),
    ],
)
def test_invalid_curves_are_refused_in_one_line_naming_file_and_row(tmp_path, text, row, expected):
    path = write_csv(tmp_path, text)
    with pytest.raises(ConfigError) as info:
        grading.read_curve(path)
    message = str(info.value)
    assert "\n" not in message
    assert str(path) in message
    assert row in message
    assert expected in message


def test_a_bad_curve_in_a_config_names_the_key_and_the_file(tmp_path):
    write_csv(tmp_path, "size_mm,passing_percent\n1,0\n2,50\n4,97\n", "bad.csv")
    config_path = tmp_path / "c.yaml"
    config_path.write_text("sample: {grading: bad.csv}\nsweep: {grid: {sample.seed: [1]}}\n")
    with pytest.raises(ConfigError, match=r"^sample\.grading: .*bad\.csv row 4: expected 100 % passing"):
        config.load(config_path)


def test_grading_path_is_read_relative_to_the_config_and_embedded_in_the_run(tmp_path):
    (tmp_path / "curves").mkdir()
    write_csv(tmp_path / "curves", ROCKFILL.read_text(), "mine.csv")
    config_path = tmp_path / "c.yaml"
    config_path.write_text("sample: {grading: curves/mine.csv}\nsweep: {grid: {sample.seed: [1]}}\n")
    sample = config.load(config_path).base_run()["sample"]
    assert sample["grading"]["name"] == "mine"
    assert sample["grading"]["size_m"][-1] == pytest.approx(0.1)  # the run holds the curve, not a path


# ------------------------------------------------------------------ modifications
BASE = psd.BetaCurve(0.6, 1.0, 3.0, 0.15)


@pytest.mark.parametrize("base", [BASE, grading.read_curve(ROCKFILL)], ids=["beta", "rockfill"])
def test_scalping_leaves_nothing_above_the_cut_and_renormalizes_exactly(base):
    cut = 0.6 * base.d_max
    scalped = grading.ModifiedCurve(base, scalp_above=cut)
    assert scalped.d_max == cut
    d = np.linspace(base.d_min, cut, 500)
    np.testing.assert_allclose(scalped.h(d), base.h(d) / base.h(cut), rtol=1e-12, atol=1e-15)
    assert float(scalped.h(cut)) == 1.0
    assert float(scalped.h(base.d_max)) == 1.0
    diameters = psd.sample_diameters(scalped, 3000, 20, seed=4)
    assert diameters.max() <= cut  # zero area fraction above the cut
    assert psd.fit_error(scalped, diameters) < 0.02


def test_scalping_fines_renormalizes_from_the_lower_cut():
    low = 0.5 * (BASE.d_min + BASE.d_max)
    scalped = grading.ModifiedCurve(BASE, scalp_below=low)
    d = np.linspace(low, BASE.d_max, 300)
    expected = (BASE.h(d) - BASE.h(low)) / (1.0 - BASE.h(low))
    np.testing.assert_allclose(scalped.h(d), expected, atol=1e-14)
    assert scalped.d_min == low


@pytest.mark.parametrize("base", [BASE, grading.read_curve(ROCKFILL)], ids=["beta", "rockfill"])
def test_scalp_and_replace_conserves_mass_and_changes_only_the_replacement_range(base):
    cut, low = 0.6 * base.d_max, base.d_min + 0.3 * (0.6 * base.d_max - base.d_min)
    replaced = grading.ModifiedCurve(base, scalp_above=cut, replace_from=low)
    below = np.linspace(base.d_min, low, 200)
    np.testing.assert_allclose(replaced.h(below), base.h(below), atol=1e-14)  # unchanged below d_low
    assert float(replaced.h(cut)) == pytest.approx(1.0, abs=1e-14)  # total mass conserved
    oversize = 1.0 - float(base.h(cut))
    gained = float(replaced.h(cut) - replaced.h(low)) - float(base.h(cut) - base.h(low))
    assert gained == pytest.approx(oversize, abs=1e-14)  # the oversize mass, all of it in [d_low, d_cut]
    # Distributed as the curve is there: the ratio of the densities is one constant over (d_low, d_cut).
    inside = np.linspace(low, cut, 50)
    ratio = np.diff(replaced.h(inside)) / np.diff(base.h(inside))
    np.testing.assert_allclose(ratio, ratio[0], rtol=1e-9)
    assert ratio[0] == pytest.approx(1.0 + oversize / float(base.h(cut) - base.h(low)))


@pytest.mark.parametrize("k", [2.0, 7.5])
def test_parallel_scaling_keeps_the_fitted_shape_and_divides_d_max(k):
    for base in (BASE, grading.read_curve(ROCKFILL)):
        scaled = grading.ModifiedCurve(base, scale_factor=k)
        assert scaled.d_max == pytest.approx(base.d_max / k)
        assert scaled.d_min == pytest.approx(base.d_min / k)
        before, after = grading.fit_beta(base), grading.fit_beta(scaled)
        for key in ("s", "a", "b"):
            assert after[key] == pytest.approx(before[key], abs=1e-6)
        assert after["d_max"] == pytest.approx(before["d_max"] / k, rel=1e-6)


@pytest.mark.parametrize(("s", "a", "b"), [(0.2, 1.0, 1.0), (0.5, 2.0, 5.0), (0.8, 1.0, 3.0), (0.9, 0.6, 1.7)])
def test_the_fit_recovers_the_beta_parameters_of_a_beta_curve(s, a, b):
    truth = psd.BetaCurve(s, a, b, 0.15)
    # The curve as a sieve analysis would give it: 12 sieves, read back through the CSV machinery's PCHIP
    # would bias it, so fit the analytic curve itself.
    fit = grading.fit_beta(truth)
    assert fit["s"] == pytest.approx(s, abs=1e-3)
    assert fit["a"] == pytest.approx(a, abs=1e-3)
    assert fit["b"] == pytest.approx(b, abs=1e-3)
    assert fit["d_max"] == pytest.approx(0.15, rel=1e-3)
    assert fit["residual_max"] < 1e-6


def test_the_fit_starts_from_nothing_it_is_told(tmp_path):
    """A beta curve tabulated at 40 sieves (PCHIP between them) is fitted to its (s, a, b) within 1e-2."""
    truth = psd.BetaCurve(0.7, 1.5, 2.5, 0.1)
    sizes = np.geomspace(truth.d_min, truth.d_max, 40)
    rows = "\n".join(f"{d * 1e3:.9f},{100 * float(truth.h(d)):.9f}" for d in sizes)
    curve = grading.read_curve(write_csv(tmp_path, "size_mm,passing_percent\n" + rows + "\n"))
    fit = grading.fit_beta(curve)
    assert (fit["s"], fit["a"], fit["b"]) == pytest.approx((0.7, 1.5, 2.5), abs=1e-2)


def test_characteristic_sizes_of_a_curve_linear_in_log_size(tmp_path):
    # Passing linear in log d (1 mm -> 0 %, 100 mm -> 100 %): PCHIP is exact, D_x = 10^(2x) mm.
    curve = grading.read_curve(write_csv(tmp_path, "size_mm,passing_percent\n1,0\n10,50\n100,100\n"))
    sizes = grading.characteristic_sizes(curve)
    assert sizes["D10"] == pytest.approx(1e-3 * 10**0.2, rel=1e-9)
    assert sizes["D30"] == pytest.approx(1e-3 * 10**0.6, rel=1e-9)
    assert sizes["D60"] == pytest.approx(1e-3 * 10**1.2, rel=1e-9)
    assert sizes["Cu"] == pytest.approx(10.0, rel=1e-9)
    assert sizes["Cc"] == pytest.approx(10**-0.2, rel=1e-9)


def test_a_measured_curve_is_sampled_as_closely_as_the_beta_curve():
    curve = grading.read_curve(ROCKFILL)
    fit = grading.fit_beta(curve)
    beta = psd.BetaCurve(fit["s"], fit["a"], fit["b"], fit["d_max"])
    errors = [psd.fit_error(c, psd.sample_diameters(c, 2000, 20, seed=2)) for c in (curve, beta)]
    assert max(errors) < 0.02, errors


# ---------------------------------------------------------------------- the box
def test_a_device_sets_the_count_from_the_curve_and_the_box():
    prototype = sample_of(device_width=0.6)
    n = grading.disk_count(prototype)
    curve = grading.curve_for(prototype)
    area = n * curve.mean_disk_area(20)
    assert area / 0.6**2 == pytest.approx(grading.COMPACTED_SOLID_FRACTION, rel=2e-3)
    # The sampled disks fill that area (their mean area is what the count assumed), within sampling error.
    d = psd.sample_diameters(curve, n, 20, seed=1)
    assert float(np.sum(np.pi * d**2 / 4)) == pytest.approx(area, rel=0.05)
    # Parallel scaling in the same device: sizes / k, k^2 times the disks.
    scaled = grading.disk_count(sample_of(device_width=0.6, scale_factor=2.0))
    assert scaled == pytest.approx(4 * n, rel=2e-3)
    assert grading.problem(prototype) is None  # 0.6 m / 100 mm = 6, the least allowed


def test_a_device_too_narrow_for_the_grading_is_refused_with_the_ratio():
    from granscalp import guards

    params = config.from_dict(
        {"sample": {"grading": str(ROCKFILL), "device_width": 0.45}, "sweep": {"grid": {"sample.seed": [1]}}}
    ).base_run()
    reason = guards.refusal(params, config.Guards().__dict__)
    assert reason.startswith("sample.device_width: box width / d_max = 0.45 m / 100 mm = 4.5")
    assert "least 6" in reason
    params["sample"]["scalp_above"] = 0.05  # scalped, it fits (ratio 9)
    assert guards.refusal(params, config.Guards().__dict__) is None


@pytest.mark.parametrize(
    ("changes", "key"),
    [
        ({"scalp_above": 0.005}, "sample.scalp_above"),
        ({"replace_from": 0.02}, "sample.replace_from"),
        ({"scalp_above": 0.05, "replace_from": 0.06}, "sample.replace_from"),
        ({"scalp_below": 0.2}, "sample.scalp_below"),
    ],
)
def test_impossible_modifications_are_refused_naming_the_key(changes, key):
    reason = grading.problem(sample_of(**changes))
    assert reason is not None
    assert reason.startswith(key)
    assert "\n" not in reason


def test_the_dry_run_and_scene_of_impossible_modifications_say_why_in_one_line(tmp_path):
    """A scalping cut below the curve, a replacement without a cut and a fines cut above the top (each refused by
    ``grading.problem``): the dry run lists them as refused with the reason and prices nothing for them, and
    ``granscalp scene`` says why it has no scene for them; neither ends in a traceback (it once did: a NaN count)."""
    cases = [("scalp_above", "0.005"), ("replace_from", "0.02"), ("scalp_below", "0.2")]
    for key, value in cases:
        text = (
            f"sample:\n  grading: {ROCKFILL}\n  n_classes: 20\n"
            f"sweep:\n  zip:\n    sample.{key}: [null, {value}]\n    sample.box_width_in_dmax: [8, 8]\n"
        )
        path = write_csv(tmp_path, text, f"{key}.yaml")
        dry = invoke("sweep", str(path), "--out", str(tmp_path / key), "--dry-run")
        assert dry.exit_code == 0, dry.output
        assert "Traceback" not in dry.output
        (refused,) = [line for line in dry.output.splitlines() if line.startswith("refused ")]
        assert f": sample.{key}: expected" in refused
        table = [line.split() for line in dry.output.splitlines() if f"{value} " in line and " refuse " in line]
        assert table, dry.output
        assert table[0][-1] == "0", "a refused run is priced at nothing"
        scene = invoke("scene", str(path))
        assert scene.exit_code == 0, scene.output
        (no_scene,) = [line for line in scene.output.splitlines() if line.startswith("no scene for ")]
        assert f": sample.{key}: expected" in no_scene
        assert not (tmp_path / key).exists(), "a dry run writes nothing"


def test_variant_labels_read_as_a_report_would():
    assert grading.variant_label(sample_of()) == "prototype"
    assert grading.variant_label(sample_of(scalp_above=0.05)) == "scalping at 50 mm"
    label = grading.variant_label(sample_of(scalp_above=0.056, replace_from=0.02, device_width=0.4))
    assert label == "scalp-and-replace at 56 mm (replaced from 20 mm), in a 0.4 m device"
    assert grading.variant_label(sample_of(scale_factor=1.5)) == "parallel scaling by 1/1.5"


# ---------------------------------------------------------------------- the CLI
def test_grading_fit_prints_the_beta_parameters_and_engineers_sizes():
    result = invoke("grading", "fit", str(ROCKFILL), "--format", "json")
    assert result.exit_code == 0, result.output
    import json

    (row,) = json.loads(result.output)
    assert 0.0 < row["s"] < 1.0
    assert row["residual_rms"] < 0.02
    assert row["D10_mm"] < row["D30_mm"] < row["D60_mm"]
    assert row["Cu"] == pytest.approx(row["D60_mm"] / row["D10_mm"])
    assert row["Cc"] == pytest.approx(row["D30_mm"] ** 2 / (row["D10_mm"] * row["D60_mm"]))


def test_grading_fit_of_a_bad_curve_is_one_line_and_exit_2(tmp_path):
    path = write_csv(tmp_path, "size_mm,passing_percent\n1,0\n2,50\n")
    result = invoke("grading", "fit", str(path))
    assert result.exit_code == 2
    lines = [line for line in result.output.splitlines() if line.strip()]
    assert len(lines) == 1
    assert "at least 3 rows" in lines[0]


def test_psd_command_samples_a_sieve_csv():
    result = invoke("psd", "--grading", str(ROCKFILL), "--n", "500", "--format", "csv")
    assert result.exit_code == 0, result.output
    lines = [v for v in result.output.splitlines() if v and not v.startswith("#")]
    assert lines[0] == "d"
    values = [float(v) for v in lines[1:]]
    assert len(values) == 500
    assert 0.01 <= min(values)
    assert max(values) <= 0.1
    assert math.isfinite(sum(values))


def test_a_sweep_refuses_the_variant_whose_device_is_too_narrow(tmp_path):
    config_path = tmp_path / "c.yaml"
    config_path.write_text(
        f"sample: {{grading: {ROCKFILL}}}\n"
        "sweep: {zip: {sample.device_width: [0.45, 0.45], sample.scalp_above: [null, 0.05]}}\n"
    )
    result = invoke("sweep", str(config_path), "--out", str(tmp_path / "out"), "--dry-run")
    assert result.exit_code == 0, result.output
    refused = [line for line in result.output.splitlines() if line.startswith("refused ")]
    assert len(refused) == 1  # the unmodified curve; scalped at 50 mm it fits (9 d_max)
    assert "sample.device_width: box width / d_max = 0.45 m / 100 mm = 4.5, expected at least 6" in refused[0]
