"""Quadcopter rigid body, mixer and saturation (SPEC §3.1)."""

import casadi as ca
import numpy as np
import pytest

from codesign_ocp.models.drone import quadcopter as qc
from codesign_ocp.models.drone.switching import Switching

QP = qc.QuadParams()


def _num(expr):
    return np.array(ca.evalf(expr)).ravel()


def test_hover_trim_holds_the_drone_still():
    u, omega = qc.hover_trim(QP)
    assert omega == pytest.approx(np.full(4, np.sqrt(QP.md * QP.g / (4 * QP.b))))
    assert omega[0] == pytest.approx(125.5, abs=0.5)  # ≈ 125 rad/s of SPEC §3.1
    np.testing.assert_allclose(_num(qc.rotor_inputs(ca.DM(omega), QP)), u, atol=1e-9)
    x = np.zeros(12)
    x[:3] = [3.0, -2.0, 15.0]
    xdot = _num(
        qc.rigid_body_rhs(ca.DM(x), ca.DM(u), qc.rotor_imbalance(omega), ca.DM.zeros(3), QP)
    )
    np.testing.assert_allclose(xdot, 0.0, atol=1e-12)


def test_hover_trim_with_a_vertical_external_force():
    f = np.array([0.0, 0.0, -30.0])
    u, omega = qc.hover_trim(QP, f)
    xdot = _num(qc.rigid_body_rhs(ca.DM.zeros(12), ca.DM(u), 0.0, ca.DM(f), QP))
    np.testing.assert_allclose(xdot, 0.0, atol=1e-12)
    assert omega[0] > 125.5


def test_rotation_and_thrust_convention():
    R = _num(qc.rotation_matrix(0.3, -0.2, 1.1)).reshape(3, 3, order="F")
    np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-14)
    assert np.linalg.det(R) == pytest.approx(1.0)
    # [fix]: positive pitch tilts the thrust towards +X (3.10: x'' = g θ)
    x = np.zeros(12)
    x[7] = 0.1
    u = [QP.md * QP.g, 0, 0, 0]
    fix = _num(qc.rigid_body_rhs(ca.DM(x), ca.DM(u), 0.0, ca.DM.zeros(3), QP))
    thesis_qp = qc.QuadParams(thrust_convention="thesis")
    thesis = _num(qc.rigid_body_rhs(ca.DM(x), ca.DM(u), 0.0, ca.DM.zeros(3), thesis_qp))
    assert fix[3] == pytest.approx(QP.g * np.sin(0.1))
    assert thesis[3] == pytest.approx(-QP.g * np.sin(0.1))


def test_euler_rates_at_level_attitude_are_the_body_rates():
    np.testing.assert_allclose(
        _num(qc.euler_rates(0.0, 0.0, ca.DM([0.1, 0.2, 0.3]))), [0.1, 0.2, 0.3]
    )


def test_mixer_inverse_and_saturation():
    omega = np.array([100.0, 130.0, 110.0, 120.0])
    u = qc.rotor_inputs(ca.DM(omega), QP)
    w, u_applied = qc.rotor_speeds(u, QP)
    np.testing.assert_allclose(_num(w), omega, rtol=1e-9)  # √(Ω² + 1e-6)
    np.testing.assert_allclose(_num(u_applied), _num(u), rtol=1e-12)
    # a huge roll command saturates one rotor at 250 rad/s and another at 0
    w, u_applied = qc.rotor_speeds(ca.DM([107.0, 500.0, 0, 0]), QP)
    w = _num(w)
    assert w.max() == pytest.approx(250.0) and w.min() == pytest.approx(0.0, abs=1e-3)
    assert _num(u_applied)[1] < 500.0


def test_smooth_saturation_approaches_exact():
    u = ca.DM([107.0, 300.0, -50.0, 1.0])
    exact = _num(qc.rotor_speeds(u, QP)[1])
    errs = [
        np.abs(_num(qc.rotor_speeds(u, QP, Switching("smooth", s))[1]) - exact).max()
        for s in (10.0, 100.0, 1000.0)
    ]
    assert errs[0] > errs[1] > errs[2]
    assert errs[2] < 0.01 * np.abs(exact).max()


@pytest.mark.parametrize("key", ["md", "Ix", "b", "ar"])
def test_negative_constants_name_the_key(key):
    with pytest.raises(ValueError, match=key):
        qc.QuadParams(**{key: -1.0})
