"""Physics of the quarter-car suspension model (SPEC §2)."""

import math

import casadi as ca
import numpy as np
import pytest

from codesign_ocp.models import suspension as sus

# Table 2.1 of the thesis (passive design) and a point inside the bounds
XP_THESIS = np.array([0.0128, 0.0667, 0.0393, 5.8, 0.0046, 0.03, 0.17])
XP_MID = (np.array(sus.PLANT_LOWER) + np.array(sus.PLANT_UPPER)) / 2


def test_bounds_and_names():
    assert sus.PLANT_NAMES == ("d", "D", "p", "Na", "D0", "Dp", "Ds")
    assert sus.PLANT_LOWER == (0.005, 0.05, 0.02, 3, 0.003, 0.03, 0.1)
    assert sus.PLANT_UPPER == (0.02, 0.4, 0.5, 16, 0.012, 0.08, 0.3)
    assert all(lo < up for lo, up in zip(sus.PLANT_LOWER, sus.PLANT_UPPER, strict=True))


@pytest.mark.parametrize("xp", [XP_THESIS, XP_MID])
def test_damping_constant(xp):
    """cs = Dp⁴ √(π kv ρ / 2) / (8 Cd C2 D0²) = 281.5194 Dp⁴ / D0³ (SPEC §2)."""
    D0, Dp = xp[4], xp[5]
    assert sus.derived(xp)["cs"] == pytest.approx(281.5194 * Dp**4 / D0**3, rel=1e-6)


def test_spring_rate_by_hand():
    # d = 0.01, D = 0.1, Na = 10: C = 10, 1 + 1/(2 C²) = 1.005
    ks_hand = 77.2e9 * 1e-8 / (8 * 1e-3 * 10 * 1.005)  # = 9601.99 N/m
    xp = [0.01, 0.1, 0.03, 10, 0.006, 0.05, 0.2]
    q = sus.derived(xp)
    assert q["C"] == pytest.approx(10.0)
    assert q["ks"] == pytest.approx(ks_hand, rel=1e-12)
    assert q["ks"] == pytest.approx(9601.99, rel=1e-6)
    assert q["L0"] == pytest.approx(0.03 * 10 + 0.02)
    assert q["Ls"] == pytest.approx(0.01 * (10 + 0.75))
    assert q["delta_g"] == pytest.approx(325 * 9.81 / ks_hand)


def test_dynamics_matrices():
    ks, cs = 3.86e4, 2.30e3
    A, B, Bu = sus.state_matrices(ks, cs)
    ms, mus, kt, ct = 325.0, 65.0, 232.5e3, 0.0
    A_spec = np.array(
        [
            [0, 1, 0, 0],
            [-kt / mus, -(cs + ct) / mus, ks / mus, cs / mus],
            [0, -1, 0, 1],
            [0, cs / ms, -ks / ms, -cs / ms],
        ]
    )
    np.testing.assert_allclose(A, A_spec, rtol=1e-15)
    np.testing.assert_allclose(B, [-1, ct / mus, 0, 0])
    np.testing.assert_allclose(Bu, [0, -1 / mus, 0, 1 / ms])
    # dynamics() is A ξ + B ż0 + Bu u column by column: probe it with unit vectors
    f0 = sus.dynamics(np.zeros(4), 0.0, 0.0, ks, cs)
    np.testing.assert_allclose(f0, 0.0)
    cols = np.column_stack([sus.dynamics(e, 0.0, 0.0, ks, cs) for e in np.eye(4)])
    np.testing.assert_allclose(cols, A_spec, rtol=1e-14)
    np.testing.assert_allclose(sus.dynamics(np.zeros(4), 0.0, 1.0, ks, cs), [-1, ct / mus, 0, 0])
    np.testing.assert_allclose(sus.dynamics(np.zeros(4), 1.0, 0.0, ks, cs), Bu)


def test_dynamics_with_tyre_damping_and_trajectories():
    c = sus.SuspensionConstants(ct=150.0)
    ks, cs = 2e4, 1e3
    A, B, Bu = sus.state_matrices(ks, cs, c)
    rng = np.random.default_rng(1)
    X, u, z = rng.normal(size=(4, 7)), rng.normal(size=7), rng.normal(size=7)
    expected = A @ X + np.outer(B, z) + np.outer(Bu, u)
    np.testing.assert_allclose(sus.dynamics(X, u, z, ks, cs, c), expected, rtol=1e-12)
    # the same on CasADi symbols, vectorized over the trajectory
    Xs, us, zs = ca.SX.sym("X", 4, 7), ca.SX.sym("u", 1, 7), ca.SX.sym("z", 1, 7)
    f = ca.Function("f", [Xs, us, zs], [sus.dynamics(Xs, us, zs, ks, cs, c)])
    np.testing.assert_allclose(np.asarray(f(X, u, z)), expected, rtol=1e-12)


def test_integrand_uses_sprung_mass_acceleration():
    ks, cs = 3e4, 1.5e3
    xi, u, z = np.array([0.01, 0.3, -0.02, 0.1]), 120.0, 0.5
    acc = (cs * xi[1] - ks * xi[2] - cs * xi[3] + u) / 325.0
    expected = 1e5 * xi[0] ** 2 + 0.5 * acc**2 + 1e-5 * u**2
    assert sus.integrand(xi, u, z, ks, cs) == pytest.approx(expected, rel=1e-14)
    x = ca.SX.sym("x", 4)
    f = ca.Function("L", [x], [sus.integrand(x, u, z, ks, cs)])
    assert float(f(xi)) == pytest.approx(expected, rel=1e-14)


@pytest.mark.parametrize("xp", [XP_THESIS, XP_MID])
def test_constraints_numpy_equals_casadi(xp):
    x = ca.SX.sym("xp", 7)
    g_sym = sus.plant_constraints(x)
    b_sym = sus.state_constraint_bounds(x)
    assert list(g_sym) == list(sus.PLANT_CONSTRAINT_NAMES)
    f = ca.Function("g", [x], [ca.vertcat(*g_sym.values(), *b_sym.values())])
    g_num = sus.plant_constraints(xp)
    b_num = sus.state_constraint_bounds(xp)
    np.testing.assert_allclose(
        np.asarray(f(xp)).ravel(), [*g_num.values(), *b_num.values()], rtol=1e-12, atol=1e-15
    )
    assert set(b_num) == set(sus.XI3_BOUND_NAMES) | set(sus.DAMPER_VELOCITY_NAMES)
    # also a plain list and MX
    xm = ca.MX.sym("xp", 7)
    fm = ca.Function("gm", [xm], [ca.vertcat(*sus.plant_constraints(xm).values())])
    np.testing.assert_allclose(
        np.asarray(fm(xp)).ravel(), list(sus.plant_constraints(list(xp)).values()), rtol=1e-12
    )


def test_constraint_values_by_hand():
    g = sus.plant_constraints(XP_THESIS)
    d, D, p, Na, D0, Dp, Ds = XP_THESIS
    L0, Ls = p * Na + 2 * d, d * (Na + 0.75)
    assert g["g1_spring_index_min"] == pytest.approx(4 - D / d)
    assert g["g3_buckling"] == pytest.approx(L0 - 5.26 * D)
    assert g["g6_spring_damper_interference"] == pytest.approx(d - D + Dp + 0.022)
    assert g["g8_damper_stroke"] == pytest.approx(L0 - Ls - Ds)
    assert g["g9_damper_length"] == pytest.approx(2 * Ds + 0.06 - 0.4, abs=1e-15)
    b = sus.state_constraint_bounds(XP_THESIS)
    q = sus.derived(XP_THESIS)
    assert b["rattle_space"] == pytest.approx(L0 - Ls - 0.02 - q["delta_g"])
    assert b["damper_velocity"] == 5.0
    a4 = math.sqrt(850 / (2 * 4.75e6**3)) * 7500 * Dp**2 / (math.pi * 0.9 * 0.1 * 0.7 * D0**3)
    assert b["damper_pressure"] == pytest.approx(1 / a4)
    # the pressure limit is the damper pressure 4 cs |v| / (π Dp²) = Pallow
    assert 4 * q["cs"] * b["damper_pressure"] / (math.pi * Dp**2) == pytest.approx(4.75e6)


def test_ramp_velocity():
    t = np.linspace(0, 1, 11)
    np.testing.assert_array_equal(sus.ramp_road_velocity(t), np.full(11, 2.5))
    assert sus.ramp_road_velocity(0.3, speed=20.0, grade=0.1) == pytest.approx(2.0)


def test_rough_road_data_and_velocity():
    x, z = sus.rough_road_profile()
    assert x.shape == z.shape == (10000,)
    np.testing.assert_allclose(np.diff(x), 0.01, atol=1e-9)
    assert x[0] == 0.0 and abs(z).max() < 0.1
    # ż0 = v dz/dx of the spline ≈ v × central differences of the data
    v = 20.0
    t = x[1:-1] / v
    fd = v * (z[2:] - z[:-2]) / (x[2:] - x[:-2])
    zdot = sus.rough_road_velocity(t, speed=v)
    assert np.max(np.abs(zdot - fd)) < 0.01 * np.max(np.abs(fd))
    # and scales with the speed at the same road point
    np.testing.assert_allclose(sus.rough_road_velocity(t * 2, speed=v / 2), zdot / 2, rtol=1e-12)
    with pytest.raises(ValueError):
        sus.rough_road_velocity(6.0, speed=20.0)  # 120 m > 100 m of data
