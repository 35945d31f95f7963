"""Stress reduction on a hand-built contact set whose stress is known analytically."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from emcee.autocorr import integrated_time

from granscalp import reduce, store


def square_lattice(n: int, d: float, fx: float, fy: float) -> dict:
    """n x n touching disks of diameter d in a box, horizontal contacts at fx, vertical at fy (N).

    Exact answer: sigma_xx = fx / d, sigma_yy = fy / d, sigma_xy = 0 (t = 1 m), with
    the walls (ids 0-3) carrying n fx and n fy.
    """
    r = d / 2
    centres = {(i, j): (4 + i * n + j, (i + 0.5) * d, (j + 0.5) * d) for i in range(n) for j in range(n)}
    rows = []

    def add(id1, p1, r1, id2, p2, r2, normal, point, force):
        f = np.asarray(normal) * force
        rows.append([id1, id2, *p1, *p2, r1, r2, *normal, *point, *f, 0.0, 0.0, 1e-6])

    for (i, j), (bid, x, y) in centres.items():
        if i + 1 < n:
            other, x2, y2 = centres[(i + 1, j)]
            add(bid, (x, y), r, other, (x2, y2), r, (1.0, 0.0), (x + r, y), fx)
        if j + 1 < n:
            other, x2, y2 = centres[(i, j + 1)]
            add(bid, (x, y), r, other, (x2, y2), r, (0.0, 1.0), (x, y + r), fy)
        # Walls are body 1 of their contacts; the normal points from the wall into the grain.
        if i == 0:
            add(0, (0.0, y), 0.0, bid, (x, y), r, (1.0, 0.0), (0.0, y), fx)
        if i == n - 1:
            add(1, (n * d, y), 0.0, bid, (x, y), r, (-1.0, 0.0), (n * d, y), fx)
        if j == 0:
            add(2, (x, 0.0), 0.0, bid, (x, y), r, (0.0, 1.0), (x, 0.0), fy)
        if j == n - 1:
            add(3, (x, n * d), 0.0, bid, (x, y), r, (0.0, -1.0), (x, n * d), fy)
    bodies = pd.DataFrame([[bid, x, y, r, 0, 0, 0, 0, 0] for bid, x, y in centres.values()], columns=store.BODY_COLUMNS)
    walls = {
        "x_left": 0.0,
        "x_right": n * d,
        "y_bottom": 0.0,
        "y_top": n * d,
        "f_left": -n * fx,
        "f_right": n * fx,
        "f_bottom": -n * fy,
        "f_top": n * fy,
    }
    return {
        "contacts": store.contacts_frame(dict(zip(store.ENGINE_CONTACT_COLUMNS, np.array(rows, dtype=float).T))),
        "bodies": bodies,
        "walls": walls,
        "strain": 0.1,
        "stage": "shear",
        "step": 0,
    }


def test_square_lattice_stress_is_exact():
    snap = square_lattice(n=6, d=0.1, fx=500.0, fy=1500.0)
    row = reduce.snapshot_row(snap)
    assert row["sxx"] == pytest.approx(500.0 / 0.1)
    assert row["syy"] == pytest.approx(1500.0 / 0.1)
    assert row["sxy"] == pytest.approx(0.0, abs=1e-9)
    assert row["p"] == pytest.approx(10000.0)
    assert row["q"] == pytest.approx(5000.0)
    assert row["qp"] == pytest.approx(0.5)
    assert row["theta_sigma"] == pytest.approx(np.pi / 2)
    # The independent boundary measure agrees exactly in this static state.
    assert row["wall_p"] == pytest.approx(row["p"])
    assert row["wall_qp"] == pytest.approx(row["qp"])
    assert row["solid_fraction"] == pytest.approx(np.pi / 4)
    # 2 n (n - 1) grain contacts over n^2 grains.
    assert row["coordination"] == pytest.approx(2 * 2 * 6 * 5 / 36)


def test_contact_table_signs():
    c = square_lattice(n=3, d=0.1, fx=200.0, fy=300.0)["contacts"]
    assert (c["fn"] > 0).all(), "compressive contacts have positive normal force"
    np.testing.assert_allclose(c["ft"], 0.0)
    grains = c[c["wall"] == 0]
    np.testing.assert_allclose(np.hypot(grains["lx"], grains["ly"]), 0.1)
    walls = c[c["wall"] == 1]
    np.testing.assert_allclose(np.hypot(walls["lx"], walls["ly"]), 0.05)


@pytest.mark.parametrize("angle", [0.0, 0.3, 1.0, 2.5])
def test_rotating_forces_and_branches_rotates_the_principal_direction(angle):
    rng = np.random.default_rng(3)
    branch = rng.normal(size=(400, 2))
    force = branch * np.where(np.abs(branch[:, 1:2]) > np.abs(branch[:, 0:1]), 3.0, 1.0)
    s0 = reduce.stress_tensor(force, branch, area=2.0)
    rot = np.array([[np.cos(angle), -np.sin(angle)], [np.sin(angle), np.cos(angle)]])
    s1 = reduce.stress_tensor(force @ rot.T, branch @ rot.T, area=2.0)
    np.testing.assert_allclose(s1, rot @ s0 @ rot.T, atol=1e-9)
    a1, a2, t0 = reduce.principal(s0)
    b1, b2, t1 = reduce.principal(s1)
    assert (a1, a2) == pytest.approx((b1, b2))
    assert np.cos(2 * (t1 - t0 - angle)) == pytest.approx(1.0)


def _table(strain, qp):
    return pd.DataFrame(
        {
            "strain": strain,
            "stage": "shear",
            "step": np.arange(len(strain)) * 100,
            "qp": qp,
            "wall_qp": qp,
            "solid_fraction": 0.8,
            "coordination": 3.5,
            "p": 1e4,
            "wall_p": 1e4,
            "q": 2.8e3,
            "wall_q": 2.8e3,
            "wall_sxx": 1e4,
            "sxx": 1e4,
            "syy": 1.28e4,
            "wall_syy": 1.28e4 * (1 + 0.1 * np.sin(2 * np.pi * np.arange(len(strain)) / 25.0)),
        }
    )


def test_steady_state_from_the_dense_series_and_fabric_from_the_snapshots():
    strain = np.linspace(0, 0.3, 31)
    qp = np.where(strain < 0.15, 0.5, 0.28) + np.where(np.arange(31) % 2 == 0, 0.01, -0.01)
    dense_strain = np.linspace(0, 0.3, 3001)
    # A wave of 40 rows in the dense series: correlated rows (tau 3.15 rows by emcee), so the error of the mean
    # is not the plain std / sqrt(n) (the former sin(row) was anti-correlated: tau floored at 1).
    dense_qp = np.where(dense_strain < 0.15, 0.5, 0.3) + 0.01 * np.sin(2 * np.pi * np.arange(3001) / 40)
    out = reduce.steady_state(_table(strain, qp), _table(dense_strain, dense_qp), 0.15)
    window = dense_qp[dense_strain >= 0.15 - 1e-9]
    assert out["n_steady"] == 16
    assert out["n_series_steady"] == len(window)
    assert out["qp_star"] == pytest.approx(window.mean())
    assert out["qp_star_snapshots"] == pytest.approx(qp[strain >= 0.15 - 1e-9].mean())
    # The error of the mean with emcee's integrated autocorrelation time (Sokal's window, c = 5), not ours.
    tau = integrated_time(window, c=5, tol=0, quiet=True)[0]
    assert tau > 2  # 3.15 measured: the correlation matters
    assert out["qp_star_tau_rows"] == pytest.approx(tau, rel=1e-9)
    assert out["qp_star_sem"] == pytest.approx(window.std(ddof=1) * np.sqrt(tau / len(window)), rel=1e-9)
    assert out["qp_star_n_eff"] == pytest.approx(len(window) / tau, rel=1e-9)
    assert not out["qp_drifting"]
    assert out["steady_start_detected"] == pytest.approx(0.15, abs=0.01)
    assert out["qp_peak"] == pytest.approx(0.51, abs=1e-3)
    # The wall stress oscillates with a period of 25 rows (2500 steps) and 10 % amplitude.
    assert out["wave_period_steps"] == pytest.approx(2500, rel=0.03)
    assert out["wave_amplitude"] == pytest.approx(0.1, rel=0.03)
    assert out["series_points_per_period"] == pytest.approx(25, rel=0.03)


def test_the_affine_wave_of_a_square_lattice_is_the_chains():
    """kinematics.affine_wave on a square lattice of n x n equal disks (diameter d, mass m, contacts of stiffness k
    along x and y; axis-aligned contacts bend no tangential spring under an axial strain): S_x = n (n - 1) k d^2,
    so c_x = d sqrt(k (n - 1) / (n m)), the chain's sound speed d sqrt(k / m)
    for large n, and the period 2 H / c_y with H = n d."""
    from granscalp.yade_scripts import kinematics

    n, d, k, m = 12, 0.1, 3.0e6, 2.5
    horizontal = n * (n - 1)
    lx = np.r_[np.full(horizontal, d), np.zeros(horizontal)]
    ly = np.r_[np.zeros(horizontal), np.full(horizontal, d)]
    nx, ny = lx / d, ly / d
    sx, sy = kinematics.network_moduli(k, 0.5 * k, lx, ly, nx, ny)
    assert sx == pytest.approx(horizontal * k * d**2, rel=1e-12)
    assert sy == pytest.approx(sx, rel=1e-12)
    wave = kinematics.affine_wave(sx, sy, n * n * m, n * d, n * d)
    c = d * np.sqrt(k * (n - 1) / (n * m))
    assert wave["wave_speed"] == pytest.approx([c, c], rel=1e-12)
    assert wave["period"] == pytest.approx(2.0 * n * d / c, rel=1e-12)


def test_the_wave_band_holds_the_wave_and_not_the_slow_flow():
    """standing_wave on a wall stress that is a wave (period P, amplitude 0.05) plus a slow swing (period 20 P,
    amplitude 0.2): ``wave_amplitude`` (all of the rms) sees both, ``wave_band_amplitude`` (periods 1-5 of the
    estimate P / 2.5) the wave alone (a window of whole periods: no leakage)."""
    period, spacing, rows = 1000.0, 25.0, 8000
    steps = np.arange(rows) * spacing
    wave, slow = 0.05 * np.sin(2 * np.pi * steps / period), 0.2 * np.sin(2 * np.pi * steps / (20 * period))
    window = pd.DataFrame({"step": steps, "wall_syy": 1.0e4 * (1.0 + wave + slow), "syy": 1.0e4 * (1.0 + slow)})
    out = reduce.standing_wave(window, period_estimate_steps=period / 2.5)
    assert out["wave_band_amplitude"] == pytest.approx(0.05, rel=0.02)
    assert out["wave_amplitude"] > 0.15
    # The periodogram's highest peak is the slow swing's: the measured period alone is fooled by it, the band not.
    assert out["wave_period_steps"] == pytest.approx(20 * period, rel=1e-9)
    assert np.isnan(reduce.standing_wave(window)["wave_band_amplitude"])


def test_the_affine_moduli_are_the_stress_of_an_affine_strain():
    """kinematics.network_moduli against the stress an affine axial strain e gives, contact by contact: the ends of
    a contact of branch l move apart by e l_y e_y (for S_y), the force is kn (d.n) n + kt (d - (d.n) n), and
    S_y = sum f_y l_y / e; likewise along x.  Random disks' contacts (branch along the normal), kt = kn / 2."""
    from granscalp.yade_scripts import kinematics

    rng = np.random.default_rng(5)
    angle = rng.uniform(0, 2 * np.pi, 500)
    length = rng.uniform(0.05, 0.15, 500)
    kn = rng.uniform(1e7, 2e8, 500)
    kt = 0.5 * kn
    n = np.c_[np.cos(angle), np.sin(angle)]
    branch = length[:, None] * n
    sx, sy = kinematics.network_moduli(kn, kt, branch[:, 0], branch[:, 1], n[:, 0], n[:, 1])
    e = 1e-6
    for axis, s in ((0, sx), (1, sy)):
        d = np.zeros_like(branch)
        d[:, axis] = e * branch[:, axis]
        normal = np.sum(d * n, axis=1)
        force = kn[:, None] * normal[:, None] * n + kt[:, None] * (d - normal[:, None] * n)
        assert s == pytest.approx(np.sum(force[:, axis] * branch[:, axis]) / e, rel=1e-12)
    # The tangential springs count: without them the moduli are lower (by a sixth for an isotropic fabric).
    assert sy > kinematics.network_moduli(kn, 0.0, branch[:, 0], branch[:, 1], n[:, 0], n[:, 1])[1] * 1.1


def test_the_absorbing_walls_force_law():
    """yade_scripts/absorber.py on the cases that fix its signs: a driven wall at the drive's velocity and position
    is not pushed; slower than the drive, or behind it, it is pushed inward, faster or ahead, outward; a lateral wall's
    dashpot force less its running mean is what is added to the confinement; the running mean steps by alpha."""
    from granscalp.yade_scripts import absorber

    assert absorber.driven_force(50.0, 10.0, 0.2, 0.2, 0.0) == 0.0
    assert absorber.driven_force(50.0, 10.0, 0.2, 0.1, 0.0) == pytest.approx(5.0)
    assert absorber.driven_force(50.0, 10.0, 0.2, 0.1, 0.5) == pytest.approx(10.0)
    assert absorber.driven_force(50.0, 10.0, 0.2, 0.3, -0.5) == pytest.approx(-10.0)
    assert absorber.lateral_force(2000.0, 30.0, 10.0) == 2020.0
    assert absorber.running_mean(10.0, 20.0, 0.25) == 12.5
    assert absorber.stability(1.0e5, 1.0e-5, 2.0) == pytest.approx(0.5)


def test_the_shears_start_is_read_from_the_shear_before_the_window_only():
    """``reduce.shear_start``: the compaction's rows and the window's are left out, stresses are over p, and a
    series without a shear before the window gives NaN."""
    dense = pd.DataFrame(
        {
            "stage": ["compaction", "shear", "shear", "shear", "shear"],
            "strain": [0.0, 0.0, 0.004, 0.01, 0.03],
            "sxx": [9.0, 1.0, 1.5, 0.5, 0.1],
            "syy": [9.0, 1.0, 3.0, 2.0, 5.0],
        }
    )
    out = reduce.shear_start(dense, start_strain=0.02, pressure=0.5)
    assert out == {"start_sxx_max": 3.0, "start_sxx_min": 1.0, "start_syy_max": 6.0, "start_syy_max_strain": 0.004}
    assert all(np.isnan(v) for v in reduce.shear_start(dense, start_strain=0.0, pressure=0.5).values())
