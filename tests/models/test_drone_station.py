"""Winch-spring base station [R]: zones of the dead-zone law, smoothing, design checks."""

import casadi as ca
import numpy as np
import pytest

from codesign_ocp.models.drone import station as st
from codesign_ocp.models.drone.switching import EXACT, Switching

SP = st.StationParams()
D0 = st.StationDesign()
LT = 30.0


def _rhs(xs, eint=0.0, omega=0.0, f_w=None, law=EXACT, design=D0):
    """Station outputs as numbers; by default the tether balances the spring."""
    ks = float(st.spring_stiffness(design.xsmax, SP))
    f_w = ks * xs if f_w is None else f_w
    out = st.station_rhs(ca.DM([xs, 0.0, LT, omega, eint]), f_w, ca.DM(design.vector), SP, law)
    return {k: np.array(ca.evalf(getattr(out, k))).ravel() for k in ("s_dot", "torque", "error")}


def test_initial_design_and_bounds():
    assert D0.xp.tolist() == [0.5, 0.1] and D0.xc.tolist() == [2.0, 10.0, 0.15, 0.35]
    assert st.BOUNDS["xsmax"] == (0.1, 1.0) and st.BOUNDS["r"] == (0.03, 0.3)
    assert st.BOUNDS["KPROP"] == (0.0, 50.0) and st.BOUNDS["KINT"] == (0.0, 50.0)
    assert st.StationDesign.from_vector(D0.vector) == D0
    assert np.all(np.array(ca.evalf(st.design_constraints(ca.DM(D0.vector)))) <= 0)


def test_zone_I_reels_in():
    out = _rhs(0.05)
    assert out["error"][0] == pytest.approx(0.05 - 0.15)
    assert out["s_dot"][4] == pytest.approx(-0.1)  # integral winds down
    assert out["s_dot"][3] < 0  # winch accelerates in the reel-in direction


def test_zone_II_holds_and_keeps_the_integral():
    out = _rhs(0.25)
    assert out["error"][0] == 0.0 and out["s_dot"][4] == 0.0
    np.testing.assert_allclose(out["s_dot"][2:4], 0.0, atol=1e-12)  # at rest, stays at rest
    # a held integral keeps a constant reel speed ω_ref = KINT ∫e / R, which the speed loop
    # settles at (ω' is affine in ω: find its root), up to the friction droop b_w / Kω
    eint = 0.3
    R = float(st.drum_radius(SP.L_tot - LT, D0.r, SP))
    omega_ref = D0.KINT * eint / R
    a0, a1 = (_rhs(0.25, eint=eint, omega=w)["s_dot"] for w in (0.0, omega_ref))
    assert a0[4] == a1[4] == 0.0
    omega_star = omega_ref * a0[3] / (a0[3] - a1[3])
    assert omega_star == pytest.approx(omega_ref, rel=2 * SP.b_w / SP.K_omega)
    assert a1[2] == pytest.approx(D0.KINT * eint)  # lt' = R ω = KINT ∫e


def test_zone_III_reels_out():
    out = _rhs(0.45)
    assert out["error"][0] == pytest.approx(0.45 - 0.35)
    assert out["s_dot"][4] == pytest.approx(0.1)
    assert out["s_dot"][3] > 0


def test_torque_saturates_and_sign_conventions_agree_unsaturated():
    out = _rhs(0.45, eint=50.0)
    assert out["torque"][0] == pytest.approx(SP.T_max)
    spec = st.StationParams(torque_sign="spec")
    s = ca.DM([0.3, 0.0, LT, 2.0, 0.1])
    a = st.station_rhs(s, 30.0, ca.DM(D0.vector), SP)
    b = st.station_rhs(s, 30.0, ca.DM(D0.vector), spec)
    np.testing.assert_allclose(np.array(ca.evalf(a.s_dot)), np.array(ca.evalf(b.s_dot)))


def test_end_stops_and_pulley():
    ks = float(st.spring_stiffness(D0.xsmax, SP))
    assert ks == pytest.approx(1.5 * 0.03 * 9.81 * 100 / 0.5)
    out = _rhs(0.51, f_w=0.0)  # 1 cm into the far stop, no tether load
    assert out["s_dot"][1] == pytest.approx((-ks * 0.51 - SP.k_stop * 0.01) / SP.m_p)
    out = _rhs(-0.01, f_w=0.0)
    assert out["s_dot"][1] == pytest.approx((ks * 0.01 + SP.k_stop * 0.01) / SP.m_p)


def test_drum_grows_with_wrapped_tether():
    r = 0.1
    assert float(st.drum_radius(0.0, r, SP)) == pytest.approx(r)
    assert float(st.drum_radius(100.0, r, SP)) > float(st.drum_radius(50.0, r, SP)) > r
    assert float(st.drum_inertia(0.0, r, SP)) == pytest.approx(SP.J0)
    assert float(st.winch_mass(100.0, SP)) == pytest.approx(8.0)


def test_adaptive_thresholds_shift_with_the_hanging_tether():
    """SPEC §4: XI(lt) = XI + δ, XII(lt) = XII + δ with δ = ρt g lt / (2 ks), clipped so that
    XII(lt) <= 0.95 xsmax; with ks = 1.5 ρt g L_tot / xsmax, δ = lt xsmax / (3 L_tot)."""
    sp = st.StationParams(adaptive_thresholds=True)
    for lt in (0.0, 20.0, 40.0, 70.0):
        lo, hi = st.thresholds(D0.vector, lt, sp)
        delta = 0.03 * 9.81 * lt / (2 * float(st.spring_stiffness(D0.xsmax, sp)))
        assert delta == pytest.approx(lt * D0.xsmax / (3 * sp.L_tot))
        assert float(lo) == pytest.approx(0.15 + delta) and float(hi) == pytest.approx(0.35 + delta)
    # past the clip (delta > 0.95 xsmax - XII = 0.125 from lt = 75 m on) both stop rising
    for lt in (80.0, 100.0):
        lo, hi = st.thresholds(D0.vector, lt, sp)
        assert float(hi) == pytest.approx(0.95 * D0.xsmax) and float(lo) == pytest.approx(0.275)
    # the smooth law approaches the clip as the sharpness grows
    gaps = [abs(float(st.thresholds(D0.vector, 75.0, sp, Switching("smooth", s))[1]) - 0.475)
            for s in (100.0, 1000.0, 10000.0)]  # fmt: skip
    assert gaps[0] > gaps[1] > gaps[2] and gaps[2] < 1e-4
    # fixed thresholds do not move
    lo, hi = st.thresholds(D0.vector, 70.0, SP)
    assert (float(lo), float(hi)) == (0.15, 0.35)


def test_the_reel_law_uses_the_adaptive_thresholds():
    """With 40 m unwound, a spring compressed to XII + δ/2 is in zone III for fixed thresholds
    (reels out) and in zone II for adaptive ones (holds)."""
    ks = float(st.spring_stiffness(D0.xsmax, SP))
    delta = 40.0 * D0.xsmax / (3 * SP.L_tot)
    xs = 0.35 + 0.5 * delta
    s = ca.vertcat(xs, 0.0, 40.0, 0.0, 0.0)
    fixed = st.station_rhs(s, ks * xs, ca.DM(D0.vector), SP)
    adaptive = st.station_rhs(
        s, ks * xs, ca.DM(D0.vector), st.StationParams(adaptive_thresholds=True)
    )
    assert float(fixed.error) == pytest.approx(0.5 * delta)
    assert float(adaptive.error) == 0.0


def test_smooth_law_approaches_exact_as_sharpness_grows():
    xs_grid = np.linspace(-0.02, 0.52, 109)
    ks = float(st.spring_stiffness(D0.xsmax, SP))

    def rhs_on_grid(law):
        x = ca.SX.sym("xs")
        out = st.station_rhs(ca.vertcat(x, 0.1, LT, 0.5, 0.2), ks * x, ca.DM(D0.vector), SP, law)
        f = ca.Function("f", [x], [ca.vertcat(out.s_dot, out.torque, out.error)])
        return np.array(f.map(xs_grid.size)(xs_grid.reshape(1, -1)))

    exact = rhs_on_grid(EXACT)
    errs = []
    for s in (10.0, 100.0, 1000.0, 10000.0):
        diff = np.abs(rhs_on_grid(Switching("smooth", s)) - exact)
        errs.append(diff.max(axis=1) / (np.abs(exact).max(axis=1) + 1e-12))
    errs = np.array(errs)  # (sharpness, signal)
    assert np.all(np.diff(errs.max(axis=1)) < 0)
    assert errs[-1].max() < 0.01


@pytest.mark.parametrize(
    "kwargs, key",
    [
        ({"XI": 0.34}, "XI"),  # XI > XII - 0.05 xsmax
        ({"XI": 0.005}, "XI"),  # below 0.02 xsmax
        ({"XI": 0.3, "XII": 0.2}, "XI"),  # out of order
        ({"XII": 0.49}, "XII"),  # above 0.95 xsmax
        ({"xsmax": 2.0}, "xsmax"),
        ({"r": -0.1}, "r"),
        ({"KPROP": -1.0}, "KPROP"),
    ],
)
def test_bad_designs_name_the_key(kwargs, key):
    with pytest.raises(ValueError, match=rf"^{key}:"):
        st.StationDesign(**kwargs)


def test_bad_station_parameters_name_the_key():
    with pytest.raises(ValueError, match="m_p"):
        st.StationParams(m_p=-0.5)
    with pytest.raises(ValueError, match="design"):
        st.StationDesign.from_vector([0.5, 0.1])


def test_threshold_order_allows_round_off_on_a_constraint_only():
    """A search left XI on 0.02 xsmax, 1e-18 below it: accepted; 1e-6 below: refused."""
    xsmax, XII = 0.888567276505015, 0.06219970935535105
    st.check_thresholds(xsmax, 0.017771345530100298, XII)  # 0.02 xsmax = 0.0177713455301003
    with pytest.raises(ValueError, match="XI: .* is below 0.02 xsmax"):
        st.check_thresholds(xsmax, 0.02 * xsmax - 1e-6, XII)
    with pytest.raises(ValueError, match="XII: .* exceeds 0.95 xsmax"):
        st.check_thresholds(xsmax, 0.02 * xsmax, 0.95 * xsmax + 1e-6)
