"""Anisotropies of eqs. 4-6 on synthetic contact sets whose answer is known."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from granscalp import fabric, reduce, store

N = 40000
#: Sampling tolerance: the standard error of a second-harmonic amplitude is ~ sqrt(2 / N); five of them.
TOL = 5 * np.sqrt(2 / N)
#: Moments against fits on the same contacts (no sampling between them): at most 0.0015 measured (a_fn, first case).
MOMENT_FIT_TOL = 0.005
#: Eq. 6 against the stress of the same contacts: 0.018-0.027 measured over CASES (the neglected products).
EQ6_TOL = 0.06


def synthetic(a_c, a_ln, a_fn, a_ft, theta_s, n=N, noise=0.2, seed=0) -> pd.DataFrame:
    """Contacts drawn from eqs. 4-5 (theta_sigma = theta_s), each with multiplicative or additive noise."""
    rng = np.random.default_rng(seed)
    theta = np.empty(0)
    while theta.size < n:  # rejection sampling of P(theta)
        t = rng.uniform(0, np.pi, 2 * n)
        keep = rng.uniform(0, 1 + abs(a_c), 2 * n) < 1 + a_c * np.cos(2 * (t - theta_s))
        theta = np.concatenate([theta, t[keep]])
    theta = theta[:n]
    phi = 2 * (theta - theta_s)
    ln = 0.1 * (1 + a_ln * np.cos(phi)) * (1 + noise * rng.uniform(-1, 1, n))
    fn = 100.0 * (1 + a_fn * np.cos(phi)) * (1 + noise * rng.uniform(-1, 1, n))
    ft_eq5 = 100.0 * a_ft * np.sin(phi) + 100.0 * noise * rng.uniform(-1, 1, n)
    # Random labelling of the two bodies: the normal flips, f_t (a relative quantity) does not.
    flip = rng.choice([-1.0, 1.0], n)
    nx, ny = flip * np.cos(theta), flip * np.sin(theta)
    ft = -ft_eq5  # the table measures f_t along t = (-ny, nx); eq. 5 along (ny, -nx)
    fx, fy = fn * nx - ft * ny, fn * ny + ft * nx
    return pd.DataFrame(
        {
            "id1": np.arange(n) + 4,
            "id2": np.arange(n) + 4 + n,
            "nx": nx,
            "ny": ny,
            "lx": ln * nx,
            "ly": ln * ny,
            "fx": fx,
            "fy": fy,
            "fn": fn,
            "ft": ft,
            "wall": 0,
        }
    )


CASES = [(0.2, 0.1, 0.4, 0.15, np.pi / 2), (0.3, -0.05, 0.5, 0.2, 0.3), (0.1, 0.2, 0.3, 0.1, 2.0)]


@pytest.mark.parametrize(("a_c", "a_ln", "a_fn", "a_ft", "theta_s"), CASES)
def test_fit_recovers_known_anisotropies(a_c, a_ln, a_fn, a_ft, theta_s):
    fit = fabric.anisotropies_fit(synthetic(a_c, a_ln, a_fn, a_ft, theta_s))
    got = {k: fit[k] * np.cos(2 * (fit["theta" + k[1:]] - theta_s)) for k in fabric.ANISOTROPIES}
    for name, expected in zip(fabric.ANISOTROPIES, (a_c, a_ln, a_fn, a_ft)):
        assert got[name] == pytest.approx(expected, abs=TOL), name
    assert np.cos(2 * (fit["theta_c"] - theta_s)) == pytest.approx(1.0, abs=0.01)


@pytest.mark.parametrize(("a_c", "a_ln", "a_fn", "a_ft", "theta_s"), CASES)
def test_both_methods_agree(a_c, a_ln, a_fn, a_ft, theta_s):
    contacts = synthetic(a_c, a_ln, a_fn, a_ft, theta_s)
    sigma = reduce.stress_tensor(contacts[["fx", "fy"]], contacts[["lx", "ly"]], area=1.0)
    theta_sigma = reduce.principal(sigma)[2]
    snap = {"contacts": contacts, "bodies": pd.DataFrame({"id": np.arange(2 * N) + 4})}
    row = fabric.snapshot_fabric(snap, theta_sigma)
    for name in fabric.ANISOTROPIES:
        assert row[name + "_moment"] == pytest.approx(row[name], abs=MOMENT_FIT_TOL), name
    # Eq. 6 against the stress of the same contacts: it neglects products of anisotropies.
    s1, s2, _ = reduce.principal(sigma)
    assert row["qp_fabric"] == pytest.approx((s1 - s2) / (s1 + s2), abs=EQ6_TOL)


def test_rotating_the_set_rotates_the_directions_and_keeps_the_magnitudes():
    base = synthetic(0.25, 0.1, 0.4, 0.15, 0.4)
    angle = 0.7
    c, s = np.cos(angle), np.sin(angle)
    rotated = base.copy()
    for x, y in (("nx", "ny"), ("lx", "ly"), ("fx", "fy")):
        rotated[x], rotated[y] = c * base[x] - s * base[y], s * base[x] + c * base[y]
    a, b = fabric.anisotropies_moment(base), fabric.anisotropies_moment(rotated)
    for key in ("c", "cl", "cn", "cnt"):
        (amp_a, dir_a), (amp_b, dir_b) = a["_combined"][key], b["_combined"][key]
        assert amp_b == pytest.approx(amp_a, rel=1e-9)
        assert np.cos(2 * (dir_b - dir_a - angle)) == pytest.approx(1.0, abs=1e-9)
    fa, fb = fabric.anisotropies_fit(base), fabric.anisotropies_fit(rotated)
    for name in fabric.ANISOTROPIES:
        assert fb[name] == pytest.approx(fa[name], abs=TOL)


def test_an_isotropic_set_gives_no_anisotropy():
    fit = fabric.anisotropies_fit(synthetic(0.0, 0.0, 0.0, 0.0, 0.0))
    for name in fabric.ANISOTROPIES:
        assert abs(fit[name]) < TOL, name


def test_floating_particles_and_coordination():
    # Bodies 4-7 in a chain 4-5-6-7 plus body 8 touching only 7 and body 9 touching nothing.
    raw = []
    for a, b in ((4, 5), (5, 6), (6, 7), (7, 8), (5, 7)):
        raw.append([a, b, 0, 0, 1, 0, 0.5, 0.5, 1, 0, 0.5, 0, 10.0, 0, 0, 0, 1e-6])
    raw.append([0, 4, 0, 0, 1, 0, 0, 0.5, 1, 0, 0, 0, 10.0, 0, 0, 0, 1e-6])  # wall contact of body 4
    contacts = store.contacts_frame(dict(zip(store.ENGINE_CONTACT_COLUMNS, np.array(raw, dtype=float).T)))
    z = fabric.coordination(contacts, np.arange(4, 10))
    assert z["z"] == pytest.approx(2 * 5 / 6)
    assert z["floating"].tolist() == [False, False, False, False, True, True]
    assert z["floating_fraction"] == pytest.approx(2 / 6)
    # Without 8 and 9: contacts 4-5, 5-6, 6-7, 5-7 among 4 particles.
    assert z["z_nonfloating"] == pytest.approx(2 * 4 / 4)
