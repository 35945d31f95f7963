"""PSD of eqs. 1-3: theory against scipy.stats.beta, sampling against theory."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats

from granscalp import psd

PAPER_S = [0.2, 0.4, 0.6, 0.8, 0.9]
PAPER_B = [1, 2, 3, 4, 5]


@pytest.mark.parametrize(("s", "a", "b"), [(0.2, 1, 1), (0.6, 1, 3), (0.9, 2, 5), (0.5, 0.5, 0.7)])
def test_grading_curve_is_the_beta_cdf_of_the_reduced_diameter(s, a, b):
    curve = psd.BetaCurve(s, a, b, d_max=0.15)
    d = np.linspace(curve.d_min, curve.d_max, 101)
    x = (d - curve.d_min) / (curve.d_max - curve.d_min)
    np.testing.assert_allclose(curve.h(d), stats.beta.cdf(x, a, b), atol=1e-12)
    assert curve.d_min == pytest.approx(0.15 * (1 - s) / (1 + s))
    assert (curve.d_max - curve.d_min) / (curve.d_max + curve.d_min) == pytest.approx(s)


def test_class_area_shares_follow_the_curve():
    curve = psd.BetaCurve(0.8, 1, 3)
    edges = curve.class_edges(20)
    shares = np.diff(curve.h(edges))
    expected = np.diff(stats.beta.cdf(np.linspace(0, 1, 21), 1, 3))
    np.testing.assert_allclose(shares, expected, atol=1e-12)
    fractions = curve.class_number_fractions(20)
    assert fractions.sum() == pytest.approx(1.0)
    # With b > 1 the fine classes hold most disks by number.
    assert fractions[0] > fractions[-1]


@pytest.mark.parametrize("s", PAPER_S)
@pytest.mark.parametrize("b", PAPER_B)
def test_sampled_psd_fits_within_0p02_at_3000_disks(s, b):
    curve = psd.BetaCurve(s, 1, b)
    d = psd.sample_diameters(curve, 3000, 20, seed=1)
    assert d.size == 3000
    assert d.min() >= curve.d_min * (1 - 1e-12)
    assert d.max() <= curve.d_max * (1 + 1e-12)
    assert psd.fit_error(curve, d) <= 0.02


def test_sampling_is_deterministic_per_seed():
    curve = psd.BetaCurve(0.6, 1, 3)
    a = psd.sample_diameters(curve, 500, 20, seed=7)
    b = psd.sample_diameters(curve, 500, 20, seed=7)
    c = psd.sample_diameters(curve, 500, 20, seed=8)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)


def test_fit_error_detects_a_wrong_distribution():
    """The metric is not blind: samples of b = 1 judged against b = 5 fail it."""
    right = psd.BetaCurve(0.8, 1, 1)
    wrong = psd.BetaCurve(0.8, 1, 5)
    d = psd.sample_diameters(right, 3000, 20, seed=1)
    assert psd.fit_error(wrong, d) > 0.2


def test_monodisperse_limit():
    curve = psd.BetaCurve(0.0, 1, 1)
    d = psd.sample_diameters(curve, 100, 20, seed=1)
    np.testing.assert_array_equal(d, np.full(100, 0.15))


def test_derived_count_grows_with_b():
    counts = [psd.BetaCurve(0.6, 1, b).derived_count(20, 10) for b in (1, 3, 5)]
    assert counts == sorted(counts)
    curve = psd.BetaCurve(0.6, 1, 3)
    n = curve.derived_count(20, 10)
    shares = np.diff(curve.h(curve.class_edges(20)))
    counts_per_class = curve.class_number_fractions(20) * n
    assert counts_per_class[shares >= 1e-3].min() >= 10 - 1e-9
