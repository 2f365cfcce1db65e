"""Lumped-mass tether against the static elastic catenary, and its dynamics (SPEC §3.2)."""

import casadi as ca
import numpy as np
import pytest

from codesign_ocp.models.drone import tether as tt
from codesign_ocp.models.drone.switching import Switching

TP = tt.TetherParams(ground_z=None)  # between two points in the air (no ground contact)
W = TP.rho * TP.g


def _sag(x, y, span, rise):
    return float(np.max(rise * np.asarray(x) / span - np.asarray(y)))


@pytest.mark.parametrize("slack", [-0.01, 0.05, 0.3, 2.0])  # stretched, taut, sagging, low point
def test_51_segments_at_rest_match_the_elastic_catenary(slack):
    span, rise = 10.0, 20.0
    length = np.hypot(span, rise) + slack
    cat = tt.elastic_catenary(span, rise, length, W, TP.effective_EA(51))
    xi, f_anchor, f_end = tt.static_nodes(span, rise, length, TP, 51)
    sag = _sag(xi[0::4], xi[2::4], span, rise)
    assert sag == pytest.approx(cat.sag, rel=0.01)
    for lumped, exact in ((f_anchor, cat.f_start), (f_end, cat.f_end)):
        assert np.linalg.norm(lumped - exact) <= 0.01 * np.linalg.norm(exact)
    # whole-tether balance: end forces carry the weight
    assert (f_anchor + f_end)[1] == pytest.approx(-W * length, abs=1e-6)


def test_catenary_by_hand_limits():
    # nearly inextensible, shallow: H ≈ w L² / (8 sag) for a level span
    cat = tt.elastic_catenary(50.0, 0.0, 50.5, W, 1e12)
    assert cat.H == pytest.approx(W * 50**2 / (8 * cat.sag), rel=0.02)
    assert cat.VA == pytest.approx(-W * 50.5 / 2, rel=1e-9)  # symmetric: half the weight each end
    # shorter than the chord and (nearly) weightless: straight, tension = EA strain
    ea = TP.effective_EA(51)
    cat = tt.elastic_catenary(30.0, 0.0, 29.97, W * 1e-6, ea)
    assert cat.H == pytest.approx(ea * (30 / 29.97 - 1), rel=1e-3)


def test_static_state_is_an_equilibrium_of_the_dynamics_in_3d():
    """The dynamic model at the static nodes, in a rotated plane off the origin, is at rest."""
    span, rise, length, ns = 12.0, 15.0, 19.5, 20
    xi, f_anchor, f_end = tt.static_nodes(span, rise, length, TP, ns)
    anchor = np.array([1.0, -2.0, 3.0])
    az = np.deg2rad(130.0)
    drone = anchor + np.array([span * np.cos(az), span * np.sin(az), rise])
    out = tt.tether_dynamics(xi, anchor, np.zeros(3), drone, np.zeros(3), length, TP, ns)
    assert np.abs(np.array(ca.evalf(out.xi_dot))).max() < 1e-5
    axis = np.array([np.cos(az), np.sin(az), 0.0])
    np.testing.assert_allclose(
        np.array(ca.evalf(out.f_end)).ravel(), f_end[0] * axis + [0, 0, f_end[1]], atol=1e-6
    )
    np.testing.assert_allclose(
        np.array(ca.evalf(out.f_anchor)).ravel(), f_anchor[0] * axis + [0, 0, f_anchor[1]],
        atol=1e-6,
    )  # fmt: skip
    nodes = np.array(ca.evalf(out.nodes))
    np.testing.assert_allclose(nodes[:, 0], anchor, atol=1e-12)
    np.testing.assert_allclose(nodes[:, -1], drone, atol=1e-12)


def test_tether_pulls_never_pushes_and_damping_is_signed():
    px, py = ca.DM([[0, 1, 2]]), ca.DM([[0, 0, 0]])
    zero = ca.DM.zeros(1, 3)
    ls = 2.0 / 2
    # compressed segments: no force
    t, *_ = tt.segment_forces(px * 0.9, py, zero, zero, 2.0, TP)
    assert np.all(np.array(t) == 0)
    # stretched and shortening: damping reduces tension ([fix]), the thesis |v| raises it
    px2 = px * (1 + 1e-4)
    vx = ca.DM([[0.0, -0.5, -1.0]])
    fix, *_ = tt.segment_forces(px2, py, vx, zero, 2.0, TP)
    thesis, *_ = tt.segment_forces(px2, py, vx, zero, 2.0, tt.TetherParams(damping_law="thesis"))
    elastic = TP.effective_EA(2) / ls * 1e-4 * ls
    np.testing.assert_allclose(np.array(fix).ravel(), elastic - TP.beta * 0.5, rtol=1e-6)
    np.testing.assert_allclose(np.array(thesis).ravel(), elastic + TP.beta * 0.5, rtol=1e-6)


def test_vertical_segments_are_regular():
    """Unit vectors instead of atan: vertical segments give finite, vertical forces."""
    px, py = ca.DM([[0, 0, 0]]), ca.DM([[0, 1.001, 2.002]])
    zero = ca.DM.zeros(1, 3)
    t, ex, ey, _ = tt.segment_forces(px, py, zero, zero, 2.0, TP)
    assert np.all(np.isfinite(np.array(t))) and np.all(np.array(t) > 0)
    np.testing.assert_allclose(np.array(ex), 0.0)
    np.testing.assert_allclose(np.array(ey), 1.0)


def test_stiffness_laws():
    assert TP.effective_EA(51) == pytest.approx(5000 / 0.03)
    assert tt.TetherParams(stiffness_law="thesis").effective_EA(51) == pytest.approx(
        5000 / 0.03 / 51
    )


def test_smooth_tension_approaches_exact():
    # one segment 1 µm short (exact tension 0), one 1 µm long (about 0.17 N): near the kink
    px, py = ca.DM([[0, 1 - 1e-6, 2.0]]), ca.DM.zeros(1, 3)
    zero = ca.DM.zeros(1, 3)
    exact, *_ = tt.segment_forces(px, py, zero, zero, 2.0, TP)
    errs = []
    for s in (10.0, 100.0, 1000.0, 1e4):
        sm, *_ = tt.segment_forces(px, py, zero, zero, 2.0, TP, Switching("smooth", s))
        errs.append(float(ca.mmax(ca.fabs(sm - exact))))
    assert all(a > b for a, b in zip(errs, errs[1:]))
    assert errs[-1] < 1e-2


@pytest.mark.parametrize("ns", [0, 1, -3, 2.5])
def test_bad_segment_count(ns):
    with pytest.raises(ValueError, match="n_segments"):
        tt.check_segments(ns)


def test_bad_parameters_name_the_key():
    with pytest.raises(ValueError, match="rho"):
        tt.TetherParams(rho=-0.03)
    with pytest.raises(ValueError, match="stiffness_law"):
        tt.TetherParams(stiffness_law="linear")
    with pytest.raises(ValueError, match="span"):
        tt.elastic_catenary(0.0, 10.0, 11.0, W, 1e5)
