"""Quadcopter rigid body (thesis §3.1, eqs. (3.3)-(3.7)) with rotor mixing and saturation.

State ``[X, Y, Z, vX, vY, vZ, phi, theta, psi, p, q, r]``: inertial position and velocity, Euler
angles (roll, pitch, yaw) and body rates. An external inertial force (the tether) enters the
translational dynamics. Every function works on CasADi symbols and numbers alike.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import Literal

import casadi as ca
import numpy as np

from .switching import EXACT, Num, Switching

STATE_NAMES: tuple[str, ...] = (
    "X", "Y", "Z", "vX", "vY", "vZ", "phi", "theta", "psi", "p", "q", "r",
)  # fmt: skip
NX = len(STATE_NAMES)


@dataclass(frozen=True)
class QuadParams:
    """Table 3.1 (SI units) plus gravity, rotor-speed limits and the thrust convention.

    ``thrust_convention``: ``fix`` puts the thrust along R·[0, 0, u1] (third column of (3.3),
    body -> inertial); ``thesis`` uses Rᵀ as printed in (3.7), which with the controller of
    §3.1.3 flips the sign of the pitch/roll -> X/Y coupling (see SPEC §3.1).
    """

    Ix: float = 0.1032
    Iy: float = 0.1032
    Iz: float = 0.2472
    md: float = 10.92
    ar: float = 0.9
    b: float = 0.0017
    d: float = 2.4e-4
    JP: float = 3.4e-5
    g: float = 9.81
    omega_min: float = 0.0
    omega_max: float = 250.0
    thrust_convention: Literal["fix", "thesis"] = "fix"

    def __post_init__(self) -> None:
        for f in fields(self):
            v = getattr(self, f.name)
            if f.name == "omega_min":
                if v < 0:
                    raise ValueError(f"omega_min: must be >= 0, got {v}")
            elif isinstance(v, float) and v <= 0:
                raise ValueError(f"{f.name}: must be positive, got {v}")
        if self.omega_max <= self.omega_min:
            raise ValueError("omega_max: must exceed omega_min")
        if self.thrust_convention not in ("fix", "thesis"):
            raise ValueError(f"thrust_convention: 'fix' or 'thesis', got {self.thrust_convention}")


def rotation_matrix(phi: Num, theta: Num, psi: Num) -> Num:
    """R of (3.3): body -> inertial axes (ZYX Euler angles)."""
    cf, sf, ct, st = ca.cos(phi), ca.sin(phi), ca.cos(theta), ca.sin(theta)
    cp, sp = ca.cos(psi), ca.sin(psi)
    return ca.vertcat(
        ca.horzcat(cp * ct, cp * st * sf - sp * cf, cp * st * cf + sp * sf),
        ca.horzcat(sp * ct, sp * st * sf + cp * cf, sp * st * cf - cp * sf),
        ca.horzcat(-st, ct * sf, ct * cf),
    )


def euler_rates(phi: Num, theta: Num, pqr: Num) -> Num:
    """(3.4): Euler-angle rates from the body rates [p, q, r]."""
    cf, sf, ct, tt = ca.cos(phi), ca.sin(phi), ca.cos(theta), ca.tan(theta)
    W = ca.vertcat(
        ca.horzcat(1, sf * tt, cf * tt),
        ca.horzcat(0, cf, -sf),
        ca.horzcat(0, sf / ct, cf / ct),
    )
    return ca.mtimes(W, pqr)


def mixing_matrix(qp: QuadParams) -> np.ndarray:
    """M with u = M·Ω² of (3.5)-(3.6): u1 = ΣLi, u2 = ar(L4-L2), u3 = ar(L3-L1), u4 = ΣTi±."""
    b, d, a = qp.b, qp.d, qp.ar
    return np.array(
        [
            [b, b, b, b],
            [0.0, -a * b, 0.0, a * b],
            [-a * b, 0.0, a * b, 0.0],
            [-d, d, -d, d],
        ]
    )


def rotor_inputs(omega: Num, qp: QuadParams) -> Num:
    """(3.5)-(3.6): inputs u from rotor speeds Ω."""
    return ca.mtimes(ca.DM(mixing_matrix(qp)), omega**2)


def rotor_speeds(u: Num, qp: QuadParams, switching: Switching = EXACT) -> tuple[Num, Num]:
    """Inverse mixer with saturation: rotor speeds Ω and the inputs u actually applied.

    The squared speeds are clamped to [Ωmin², Ωmax²] (smoothly at width Ωmax²/sharpness in the
    ``smooth`` law), so the applied inputs are M·Ω²_sat.
    """
    w2 = ca.mtimes(ca.DM(np.linalg.inv(mixing_matrix(qp))), u)
    w2 = switching.clamp(w2, qp.omega_min**2, qp.omega_max**2, qp.omega_max**2)
    # a stopped rotor (Ω² = 0) would make the derivative of √ infinite, and 0·inf a NaN in
    # the Jacobian of the loop (integrators fail on it); 1e-6 rad²/s² changes nothing else
    return ca.sqrt(w2 + 1e-6), ca.mtimes(ca.DM(mixing_matrix(qp)), w2)


def rotor_imbalance(omega: Num) -> Num:
    """Ωr = Ω2 + Ω4 - Ω1 - Ω3 of the gyroscopic term [R]."""
    return omega[1] + omega[3] - omega[0] - omega[2]


def rigid_body_rhs(x: Num, u: Num, omega_r: Num, f_ext: Num, qp: QuadParams) -> Num:
    """(3.4), (3.7): derivative of the 12-state drone under inputs u and inertial force f_ext."""
    phi, theta, psi = x[6], x[7], x[8]
    p, q, r = x[9], x[10], x[11]
    R = rotation_matrix(phi, theta, psi)
    if qp.thrust_convention == "thesis":
        R = R.T
    thrust = R[:, 2] * u[0]
    acc = (thrust + f_ext) / qp.md - ca.vertcat(0, 0, qp.g)
    pdot = (qp.Iy - qp.Iz) / qp.Ix * q * r + u[1] / qp.Ix - qp.JP / qp.Ix * q * omega_r
    qdot = (qp.Iz - qp.Ix) / qp.Iy * p * r + u[2] / qp.Iy - qp.JP / qp.Iy * p * omega_r
    rdot = (qp.Ix - qp.Iy) / qp.Iz * p * q + u[3] / qp.Iz
    return ca.vertcat(x[3:6], acc, euler_rates(phi, theta, x[9:12]), pdot, qdot, rdot)


def hover_trim(qp: QuadParams, f_ext: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Inputs u and equal-torque rotor speeds Ω that hold the drone still, level, yaw zero.

    With an external force only its vertical part can be balanced level; the horizontal part
    needs a tilt, which the closed loop finds (see system.initial_state).
    """
    fz = 0.0 if f_ext is None else float(np.asarray(f_ext).ravel()[2])
    u = np.array([qp.md * qp.g - fz, 0.0, 0.0, 0.0])
    w2 = np.linalg.solve(mixing_matrix(qp), u)
    if np.any(w2 < qp.omega_min**2) or np.any(w2 > qp.omega_max**2):
        raise ValueError("omega_max: hover needs rotor speeds outside the allowed range")
    return u, np.sqrt(w2)
