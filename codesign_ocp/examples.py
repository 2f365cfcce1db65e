"""Reference problems written with the Python API, with their published or closed-form optima.

Used by the tests and the benchmarks; the same problems are shipped in YAML under problems/.
"""

from __future__ import annotations

import math

import casadi as ca
import numpy as np

from .problem import Problem

#: published or closed-form optima
BRACHISTOCHRONE_TF = 1.8016  # x_f = 10, y_f = 5, g = 9.80665 (cycloid: 1.80160312)
BRYSON_DENHAM_J = 4.0  # 4 / (9 l) with l = 1/9
CART_POLE_J = 58.8839  # Kelly (2017) swing-up, as published
ACTUATOR_SIZING_J = 12.0  # 2 sqrt(12 c) with c = 3


def cycloid_final_time(x: float = 10.0, y: float = 5.0, g: float = 9.80665) -> float:
    """The brachistochrone's exact time from (0, 0) to (x, y) (y down): the cycloid
    x = R (θ - sin θ), y = R (1 - cos θ) through the end point, t_f = θ_f sqrt(R / g)."""
    from scipy.optimize import brentq

    theta = brentq(lambda th: th - math.sin(th) - x / y * (1 - math.cos(th)), 1e-3, 2 * math.pi)
    radius = y / (1 - math.cos(theta))
    return theta * math.sqrt(radius / g)


def brachistochrone(N: int = 100) -> Problem:
    """Minimum time slide from (0, 0) to (10, 5) under gravity (y points down)."""
    p = Problem("brachistochrone")
    x, y = p.state("x", lb=0, ub=20), p.state("y", lb=0, ub=20)
    v = p.state("v", lb=0, ub=30)
    th = p.control("theta", lb=0, ub=math.pi, init=1.0)
    g = p.parameter("g", 9.80665)
    p.set_dynamics({x: v * ca.sin(th), y: v * ca.cos(th), v: g * ca.cos(th)})
    p.mayer("time", p.final_time)
    p.scenario(
        "slide",
        tf=2.0,
        N=N,
        free_tf=True,
        tf_bounds=(0.1, 10.0),
        initial={"x": 0, "y": 0, "v": 0},
        final={"x": 10, "y": 5},
    )
    return p


def bryson_denham(N: int = 100, ell: float = 1 / 9) -> Problem:
    """Double integrator with a state bound x1 <= l; J = 1/2 int u^2; J* = 4 / (9 l)."""
    p = Problem("bryson_denham")
    x1, x2 = p.state("x1", ub=ell), p.state("x2")
    u = p.control("u")
    p.set_dynamics({x1: x2, x2: u})
    p.lagrange("effort", 0.5 * u**2)
    p.scenario("nominal", tf=1.0, N=N, initial={"x1": 0, "x2": 1}, final={"x1": 0, "x2": -1})
    return p


def cart_pole(N: int = 100) -> Problem:
    """Kelly (2017) cart-pole swing-up: T = 2 s, d = 1 m, |F| <= 20 N, J = int F^2."""
    p = Problem("cart_pole")
    q1, q2 = p.state("q1", lb=-2, ub=2), p.state("q2")
    w1, w2 = p.state("dq1"), p.state("dq2")
    F = p.control("F", lb=-20, ub=20)
    m1, m2 = p.parameter("m_c", 1.0), p.parameter("m_p", 0.3)
    ell, g = p.parameter("l", 0.5), p.parameter("g", 9.81)
    c, s = ca.cos(q2), ca.sin(q2)
    a1 = (ell * m2 * s * w2**2 + F + m2 * g * c * s) / (m1 + m2 * (1 - c**2))
    a2 = -(ell * m2 * c * s * w2**2 + F * c + (m1 + m2) * g * s) / (
        ell * m1 + ell * m2 * (1 - c**2)
    )
    p.set_dynamics({q1: w1, q2: w2, w1: a1, w2: a2})
    p.lagrange("effort", F**2)
    p.scenario(
        "swing_up",
        tf=2.0,
        N=N,
        initial={"q1": 0, "q2": 0, "dq1": 0, "dq2": 0},
        final={"q1": 1.0, "q2": math.pi, "dq1": 0, "dq2": 0},
        guess={
            "q1": (np.array([0, 2.0]), np.array([0, 1.0])),
            "q2": (np.array([0, 2.0]), np.array([0, math.pi])),
        },
    )
    return p


def actuator_sizing(N: int = 100, c: float = 3.0) -> Problem:
    """Co-design: actuator gain b (plant) and input u; x'' = b u, rest to rest over 1 m in 1 s.

    J = int u^2 dt + c b^2. For fixed b the minimum energy is 12 / b^2 (a = 6 - 12 t), so
    J(b) = 12 / b^2 + c b^2, minimal at b* = (12 / c)^(1/4) with J* = 2 sqrt(12 c)
    (b* = sqrt(2), J* = 12 for c = 3).
    """
    p = Problem("actuator_sizing")
    x, v = p.state("x"), p.state("v")
    u = p.control("u")
    b = p.design("b", group="plant", lb=0.1, ub=10.0, init=1.0)
    cost = p.parameter("c", c)
    p.set_dynamics({x: v, v: b * u})
    p.lagrange("energy", u**2)
    p.mayer("actuator", cost * b**2)
    p.scenario("move", tf=1.0, N=N, initial={"x": 0, "v": 0}, final={"x": 1, "v": 0})
    return p


def smooth_quadrature(N: int = 10, T: float = 10.0) -> Problem:
    """x' = x cos t, x(0) = 1 (x = exp(sin t)); J = int_0^T x^2 dt. For convergence orders."""
    p = Problem("smooth_quadrature")
    x = p.state("x", init=1.0)
    p.set_dynamics(x, x * ca.cos(p.t))
    p.lagrange("square", x**2)
    p.scenario("s", tf=T, N=N, initial={"x": 1.0}, guess={"x": lambda t: np.exp(np.sin(t))})
    return p
