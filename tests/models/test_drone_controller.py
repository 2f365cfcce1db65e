"""Pole-placed hierarchical drone controller (thesis §3.1.3, SPEC [R] poles)."""

import casadi as ca
import numpy as np
import pytest

from codesign_ocp.models.drone import controller as ctl
from codesign_ocp.models.drone import quadcopter as qc
from codesign_ocp.models.drone.switching import EXACT
from codesign_ocp.models.drone.system import drone_closed_loop

QP = qc.QuadParams()


def test_closed_loop_poles_equal_the_requested_ones():
    spec = ctl.ControllerSpec()
    gains = ctl.design_gains(QP, spec)
    got, want = ctl.closed_loop_poles(gains, QP), ctl.requested_poles(spec)
    assert set(got) == set(want)
    for name in want:
        np.testing.assert_allclose(np.sort(got[name].real), want[name], rtol=1e-9)
        np.testing.assert_allclose(got[name].imag, 0.0, atol=1e-9)
    assert want["roll"].tolist() == [-7.0, -6.0] and want["altitude"].tolist() == [-3.0, -2.0]
    assert want["velocity_x"].tolist() == [-2.0] and want["position_y"].tolist() == [-0.8]


def test_other_poles_give_other_gains():
    spec = ctl.ControllerSpec(altitude_poles=(-1.0, -4.0), position_pole=-0.5)
    gains = ctl.design_gains(QP, spec)
    poles = ctl.closed_loop_poles(gains, QP)
    np.testing.assert_allclose(np.sort(poles["altitude"].real), [-4.0, -1.0])
    assert gains.KdP[0, 0] == pytest.approx(0.5)
    assert gains.KdV[1, 1] == pytest.approx(2.0 / QP.g)


def _linearised_closed_loop(qp):
    gains = ctl.design_gains(qc.QuadParams(), ctl.ControllerSpec())
    x = ca.SX.sym("x", 12)
    xdot = drone_closed_loop(x, ca.DM.zeros(6), ca.DM.zeros(3), gains, qp, EXACT)
    A = ca.Function("A", [x], [ca.jacobian(xdot, x)])(np.zeros(12))
    return np.linalg.eigvals(np.array(A))


def test_full_linearisation_at_hover():
    """The whole nonlinear loop linearised at hover: stable, altitude and yaw poles exact."""
    eig = _linearised_closed_loop(QP)
    assert eig.real.max() < 0
    for pole in (-2.0, -3.0, -6.0, -7.0):
        assert np.min(np.abs(eig - pole)) < 1e-6


def test_thesis_thrust_convention_destabilises_the_loop():
    """Why the [fix]: with Rᵀ of (3.7), the pitch -> X sign of (3.10) is reversed."""
    assert _linearised_closed_loop(qc.QuadParams(thrust_convention="thesis")).real.max() > 0


def test_tilt_reference_limit_and_gravity_feed_forward():
    gains = ctl.design_gains(QP)
    x = ca.DM.zeros(12)
    u = np.array(ca.evalf(ctl.control_law(x, ca.DM([500.0, 0, 0]), ca.DM.zeros(3), gains, QP)))
    # at rest on the reference only gravity is fed forward; far away the tilt is limited to 20°
    u0 = ctl.control_law(x, ca.DM.zeros(3), ca.DM.zeros(3), gains, QP)
    np.testing.assert_allclose(np.array(ca.evalf(u0)).ravel(), [QP.md * QP.g, 0, 0, 0])
    k_theta = gains.KdA[2, 4]
    assert u[2, 0] == pytest.approx(k_theta * np.deg2rad(20.0))
