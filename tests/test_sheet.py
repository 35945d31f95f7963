"""Laboratory sieve sheets as they are written (granscalp.sheet): header spellings and units, either row order, mass
retained with a pan, a stated top size; D-values read semi-log; the grading in words (no engine)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from granscalp import config, grading
from granscalp.errors import ConfigError

from .conftest import invoke

ROOT = Path(__file__).resolve().parent.parent
ROCKFILL = ROOT / "configs" / "curves" / "rockfill.csv"
CANONICAL = grading.read_curve(ROCKFILL)
SIZES_MM, PASSING = CANONICAL.sizes * 1e3, CANONICAL.passing


def write(tmp_path: Path, text: str, name: str = "sheet.csv") -> Path:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def same_as_canonical(curve: grading.MeasuredCurve) -> None:
    """The curve, its beta fit and its D-values are the canonical CSV's."""
    np.testing.assert_allclose(curve.sizes, CANONICAL.sizes, rtol=1e-12)
    np.testing.assert_allclose(curve.passing, CANONICAL.passing, rtol=1e-12, atol=1e-12)
    fit, expected = grading.fit_beta(curve), grading.fit_beta(CANONICAL)
    for key in ("s", "a", "b", "d_max"):  # sizes equal to rounding (1e-16) move the least-squares optimum by ~1e-8
        assert fit[key] == pytest.approx(expected[key], rel=1e-6)
    sizes, expected = grading.characteristic_sizes(curve), grading.characteristic_sizes(CANONICAL)
    for key in ("D10", "D30", "D50", "D60", "Cu", "Cc"):
        assert sizes[key] == pytest.approx(expected[key], rel=1e-9)


SPELLINGS = [
    ("Sieve size (mm),% passing", 1.0),
    ("size (in),Percent passing", 25.4),
    ("Particle size [µm],Passing (%)", 1e-3),
    ("SIEVE OPENING [mm], percent finer", 1.0),
    ("Grain size (cm),Passing [%]", 10.0),
    ("size_m,passing_percent", 1e3),
]


@pytest.mark.parametrize(("header", "mm_per_unit"), SPELLINGS, ids=[h for h, _ in SPELLINGS])
@pytest.mark.parametrize("largest_first", [False, True], ids=["fine_first", "coarse_first"])
def test_each_header_spelling_and_order_reads_the_same_curve(tmp_path, header, mm_per_unit, largest_first):
    rows = [f"{float(d / mm_per_unit)!r},{float(p)!r}" for d, p in zip(SIZES_MM, PASSING)]
    if largest_first:
        rows = rows[::-1]
    same_as_canonical(grading.read_curve(write(tmp_path, header + "\n" + "\n".join(rows) + "\n")))


def retained_sheet(total_kg: float, pan: bool = True) -> str:
    """The canonical curve as a sieve analysis records it: mass retained on each sieve (coarser than its
    opening), largest sieve first, the pan last."""
    fractions = np.diff(PASSING) / 100.0  # on sieve i: between sieve i and the next larger one
    lines = ["Sieve size (mm),Mass retained (kg)", f"{float(SIZES_MM[-1])!r},0.0"]
    lines += [f"{float(d)!r},{float(f * total_kg)!r}" for d, f in zip(SIZES_MM[-2::-1], fractions[::-1])]
    if pan:
        lines.append(f"Pan,{float(PASSING[0] / 100.0 * total_kg)!r}")
    return "\n".join(lines) + "\n"


def test_a_retained_mass_sheet_of_a_known_curve_gives_its_percent_passing_fit_and_sizes(tmp_path):
    curve = grading.read_curve(write(tmp_path, retained_sheet(12.5)))
    np.testing.assert_allclose(curve.passing, CANONICAL.passing, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(curve.sizes, CANONICAL.sizes, rtol=1e-12)
    fit, expected = grading.fit_beta(curve), grading.fit_beta(CANONICAL)
    assert (fit["s"], fit["a"], fit["b"]) == pytest.approx((expected["s"], expected["a"], expected["b"]), rel=1e-6)
    sizes = grading.characteristic_sizes(curve)
    assert sizes["D60"] == pytest.approx(grading.characteristic_sizes(CANONICAL)["D60"], rel=1e-9)


def test_the_pan_holds_the_fines_and_a_retained_top_sieve_needs_a_top_size(tmp_path):
    text = "sieve (mm),retained (g)\n50,100\n20,300\n10,400\n5,150\npan,50\n"
    path = write(tmp_path, text)
    with pytest.raises(ConfigError, match=r"row 2: expected 100 % passing at the largest size .*top_size"):
        grading.read_curve(path)
    curve = grading.read_curve(path, top_size=0.08)
    # 1000 g in all: passing 5 mm = 50, 10 mm = 200, 20 mm = 600, 50 mm = 900 g; 80 mm: all of it.
    np.testing.assert_allclose(curve.passing, [5.0, 20.0, 60.0, 90.0, 100.0])
    np.testing.assert_allclose(curve.sizes, [0.005, 0.01, 0.02, 0.05, 0.08])
    assert curve.fines_fraction == pytest.approx(0.05)


def test_a_stated_top_size_in_the_config_closes_a_curve_below_100_percent(tmp_path):
    write(tmp_path, "Sieve size (mm),% passing\n10,0\n20,40\n50,85\n", "lab.csv")
    raw = {"sample": {"grading": {"file": "lab.csv", "top_size": 0.063}}, "sweep": {"grid": {"sample.seed": [1]}}}
    config_path = tmp_path / "c.yaml"
    import yaml

    config_path.write_text(yaml.safe_dump(raw))
    sample = config.load(config_path).base_run()["sample"]
    assert sample["grading"]["size_m"][-1] == pytest.approx(0.063)
    assert sample["grading"]["passing_percent"] == [0.0, 40.0, 85.0, 100.0]
    raw["sample"]["grading"] = {"file": "lab.csv", "top": 0.063}
    config_path.write_text(yaml.safe_dump(raw))
    with pytest.raises(ConfigError, match=r"sample.grading: expected a mapping of file and top_size"):
        config.load(config_path)


def test_d_values_are_read_linear_in_percent_against_log_size_between_sieves(tmp_path):
    """1, 10, 100 mm passing 0, 20, 100 %: D10 is halfway up the first decade (10^0.5 mm), D30 an eighth and D60
    half of the second (10^1.125, 10^1.5 mm); the PCHIP curve through the same points reads otherwise."""
    curve = grading.read_curve(write(tmp_path, "size (mm),% passing\n1,0\n10,20\n100,100\n"))
    sizes = grading.characteristic_sizes(curve)
    assert sizes["D10"] == pytest.approx(1e-3 * 10**0.5, rel=1e-12)
    assert sizes["D30"] == pytest.approx(1e-3 * 10**1.125, rel=1e-12)
    assert sizes["D50"] == pytest.approx(1e-3 * 10**1.375, rel=1e-12)
    assert sizes["D60"] == pytest.approx(1e-3 * 10**1.5, rel=1e-12)
    assert sizes["Cu"] == pytest.approx(10.0, rel=1e-12)
    assert sizes["Cc"] == pytest.approx(10**2.25 / 10**2.0, rel=1e-12)
    assert float(curve.passing_as_given(sizes["D30"])) != pytest.approx(0.30, abs=1e-3)  # PCHIP is not the chart
    at_a_sieve = grading.read_curve(write(tmp_path, "size (mm),% passing\n1,10\n10,20\n100,100\n", "s2.csv"))
    assert grading.characteristic_sizes(at_a_sieve)["D10"] == pytest.approx(1e-3)
    below = grading.read_curve(write(tmp_path, "size (mm),% passing\n1,15\n10,20\n100,100\n", "s3.csv"))
    assert math.isnan(grading.characteristic_sizes(below)["D10"])
    assert grading.grading_words(below).startswith("not classified")


@pytest.mark.parametrize(
    ("text", "words"),
    [
        ("size (mm),% passing\n1,0\n10,20\n100,100\n", "well graded gravel: Cu = 10, Cc = 1.78"),
        ("size (mm),% passing\n10,0\n20,40\n40,100\n", "poorly graded gravel"),
        ("size (mm),% passing\n0.075,0\n0.5,30\n4,100\n", "well graded sand"),
        ("size (mm),% passing\n0.1,0\n0.2,50\n0.4,100\n", "poorly graded sand"),
    ],
)
def test_the_grading_in_words_quotes_the_rule(tmp_path, text, words):
    curve = grading.read_curve(write(tmp_path, text))
    said = grading.grading_words(curve)
    assert said.startswith(words), said
    assert "ASTM D2487" in said
    assert ("Cu >= 4" in said) == ("gravel" in words)


def test_grading_fit_reads_a_laboratory_sheet_with_its_top_size(tmp_path):
    path = write(tmp_path, "sieve (mm),retained (g)\n50,100\n20,300\n10,400\n5,150\npan,50\n")
    result = invoke("grading", "fit", str(path), "--top-size-mm", "80", "--format", "json")
    assert result.exit_code == 0, result.output
    assert '"d_max_mm":80.0' in result.output.replace(" ", "")
    assert '"grading":"' in result.output.replace(" ", "")


@pytest.mark.parametrize(
    ("text", "top", "fragment"),
    [
        ("Sieve size [ft],% passing\n1,0\n2,50\n4,100\n", None, "expected a size unit of m, cm, mm"),
        ("Sieve size (mm),Passing (g)\n1,0\n2,50\n4,100\n", None, "expected percent passing in %, got 'g'"),
        ("Sieve size (mm),% passing\npan,0\n2,50\n4,100\n", None, "pan row only with mass retained"),
        ("Sieve size (mm),Retained (g)\n4,0\n2,5\npan,1\n1,3\n", None, "row 4: expected the pan row at the fine end"),
        ("Sieve size (mm),Retained (g)\n4,0\n2,-5\n1,3\npan,1\n", None, "row 3: expected a mass retained >= 0"),
        ("Sieve size (mm),Retained (lb)\n4,0\n2,5\n1,3\n", None, "expected the mass retained in g, kg, mg"),
        ("Sieve size (mm),Retained (g)\n4,0\n2,5\n1,3\npan,1\npan,1\n", None, "row 6: expected one pan row"),
        ("Sieve size (mm),% passing\n1,0\n2,50\n4,90\n", 0.003, "expected a top size above the largest sieve (4 mm)"),
        ("Sieve size (mm),% passing\n1,0\n2,50\n4,100\n", 0.008, "expected no top size"),
        ("Sieve size (mm),% passing\n4,100\n2,50\n3,0\n", None, "row 4: expected sizes decreasing down the file"),
        ("Sieve size (mm),% passing\n1,0\n3,50\n2,100\n", None, "row 4: expected sizes increasing down the file"),
        ("Sieve size (mm),% passing\n4,100\n2,60\n1,70\n", None, "row 3: expected percent passing non-decreasing"),
        ("Sieve size,% passing\n1,0\n2,50\n4,100\n", None, "expected the size's unit in its header"),
        ("Sieve,Percent\n1,0\n2,50\n4,100\n", None, "expected a header with a size column"),
    ],
)
def test_bad_sheets_are_refused_in_one_line_naming_file_and_row(tmp_path, text, top, fragment):
    path = write(tmp_path, text)
    with pytest.raises(ConfigError) as info:
        grading.read_curve(path, top)
    message = str(info.value)
    assert fragment in message, message
    assert str(path) in message
    assert "\n" not in message
