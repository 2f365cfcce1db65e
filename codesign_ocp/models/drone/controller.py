"""Hierarchical drone controller of thesis §3.1.3: position -> velocity -> attitude/altitude.

Three static linear loops, each designed by pole placement (python-control) on the linearised
channel models (3.8), (3.10), (3.12); the poles are the SPEC's reconstructed ones [R]. The
attitude/altitude loop (3.9) adds the gravity feed-forward md·g to the thrust.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import control
import numpy as np

from .quadcopter import QuadParams, euler_rates
from .switching import EXACT, Num, Switching


@dataclass(frozen=True)
class ControllerSpec:
    """Requested closed-loop poles [rad/s] and the roll/pitch reference limit [R]."""

    attitude_poles: tuple[float, float] = (-6.0, -7.0)  # roll, pitch and yaw channels
    altitude_poles: tuple[float, float] = (-2.0, -3.0)
    velocity_pole: float = -2.0
    position_pole: float = -0.8
    tilt_limit: float = np.deg2rad(20.0)
    # add the reference velocity to the outer loops (not in the thesis, which has none)
    velocity_feedforward: bool = False


@dataclass(frozen=True)
class ControllerGains:
    """KdA (4x8) of (3.9), KdV (2x2) of (3.11), KdP (2x2) of (3.13)."""

    KdA: np.ndarray
    KdV: np.ndarray
    KdP: np.ndarray
    spec: ControllerSpec


def _double_integrator(inv_inertia: float) -> tuple[np.ndarray, np.ndarray]:
    return np.array([[0.0, 1.0], [0.0, 0.0]]), np.array([[0.0], [inv_inertia]])


def _channels(qp: QuadParams) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """The linearised channel models (A, B) on which each loop is placed."""
    return {
        "altitude": _double_integrator(1.0 / qp.md),  # (3.8) Z'' = u1/md - g (+ feed-forward)
        "roll": _double_integrator(1.0 / qp.Ix),
        "pitch": _double_integrator(1.0 / qp.Iy),
        "yaw": _double_integrator(1.0 / qp.Iz),
        "velocity_x": (np.zeros((1, 1)), np.array([[qp.g]])),  # (3.10) x'' = g θref
        "velocity_y": (np.zeros((1, 1)), np.array([[qp.g]])),  # y'' = -g φref, input -φref
        "position_x": (np.zeros((1, 1)), np.ones((1, 1))),  # (3.12) X' = X'ref
        "position_y": (np.zeros((1, 1)), np.ones((1, 1))),
    }


def _requested(spec: ControllerSpec) -> dict[str, tuple[float, ...]]:
    att = tuple(spec.attitude_poles)
    return {
        "altitude": tuple(spec.altitude_poles),
        "roll": att,
        "pitch": att,
        "yaw": att,
        "velocity_x": (spec.velocity_pole,),
        "velocity_y": (spec.velocity_pole,),
        "position_x": (spec.position_pole,),
        "position_y": (spec.position_pole,),
    }


def design_gains(qp: QuadParams, spec: ControllerSpec | None = None) -> ControllerGains:
    """Pole placement (Ackermann, python-control) of every channel; returns the gain matrices."""
    spec = spec or ControllerSpec()
    k = {
        name: np.atleast_2d(control.acker(A, B, _requested(spec)[name]))
        for name, (A, B) in _channels(qp).items()
    }
    KdA = np.zeros((4, 8))
    for row, name in enumerate(("altitude", "roll", "pitch", "yaw")):
        KdA[row, 2 * row : 2 * row + 2] = k[name]
    KdV = np.diag([k["velocity_x"][0, 0], k["velocity_y"][0, 0]])
    KdP = np.diag([k["position_x"][0, 0], k["position_y"][0, 0]])
    return ControllerGains(KdA=KdA, KdV=KdV, KdP=KdP, spec=spec)


def requested_poles(spec: ControllerSpec) -> dict[str, np.ndarray]:
    """The poles asked of each channel, sorted."""
    return {n: np.sort(np.asarray(p, dtype=float)) for n, p in _requested(spec).items()}


def closed_loop_poles(gains: ControllerGains, qp: QuadParams) -> dict[str, np.ndarray]:
    """Eigenvalues of A - B·K of each linearised channel, K read back from the gain matrices."""
    ch = _channels(qp)
    out = {}
    for row, name in enumerate(("altitude", "roll", "pitch", "yaw")):
        A, B = ch[name]
        out[name] = np.linalg.eigvals(A - B @ gains.KdA[row : row + 1, 2 * row : 2 * row + 2])
    for i, ax in enumerate("xy"):
        for loop, K in (("velocity", gains.KdV), ("position", gains.KdP)):
            A, B = ch[f"{loop}_{ax}"]
            out[f"{loop}_{ax}"] = np.linalg.eigvals(A - B * K[i, i])
    return {n: np.sort_complex(p) for n, p in out.items()}


def control_law(
    x: Num,
    p_ref: Num,
    v_ref: Num,
    gains: ControllerGains,
    qp: QuadParams,
    switching: Switching = EXACT,
) -> Num:
    """Inputs u = [u1..u4] of the nested loops (3.13) -> (3.14) -> (3.11) -> (3.9); ψref = 0.

    ``v_ref`` (reference velocity) is used only with ``spec.velocity_feedforward``.
    """
    spec = gains.spec
    ff = 1.0 if spec.velocity_feedforward else 0.0
    psi = x[8]
    # (3.13) inertial position -> inertial reference velocity
    vXY_ref = ca.mtimes(ca.DM(gains.KdP), p_ref[0:2] - x[0:2]) + ff * v_ref[0:2]
    # (3.14) to the yaw-rotated local frame (reference and measured velocity alike)
    Rpsi = ca.vertcat(ca.horzcat(ca.cos(psi), ca.sin(psi)), ca.horzcat(-ca.sin(psi), ca.cos(psi)))
    vxy_ref = ca.mtimes(Rpsi, vXY_ref)
    vxy = ca.mtimes(Rpsi, x[3:5])
    # (3.11) local velocity -> [θref, φref], limited to ±tilt_limit
    e_v = ca.vertcat(vxy_ref[0] - vxy[0], -(vxy_ref[1] - vxy[1]))
    th_ph = ca.mtimes(ca.DM(gains.KdV), e_v)
    lim = spec.tilt_limit
    theta_ref = switching.clamp(th_ph[0], -lim, lim, lim)
    phi_ref = switching.clamp(th_ph[1], -lim, lim, lim)
    # (3.9) attitude and altitude, gravity feed-forward
    rates = euler_rates(x[6], x[7], x[9:12])
    err = ca.vertcat(
        p_ref[2] - x[2], ff * v_ref[2] - x[5],
        phi_ref - x[6], -rates[0],
        theta_ref - x[7], -rates[1],
        0.0 - x[8], -rates[2],
    )  # fmt: skip
    return ca.mtimes(ca.DM(gains.KdA), err) + ca.vertcat(qp.md * qp.g, 0, 0, 0)
