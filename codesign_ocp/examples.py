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
CART_POLE_J = 58.8839  # Kelly (2017) swing-up, as published (a discretized value)
#: the continuous optimum: dymos (polynomial controls) 58.80767 at N = 100 (issue 14, measured
#: side by side); node controls here: Legendre-3 58.8076674582 at N = 200 and 400
CART_POLE_CONTINUOUS_J = 58.80767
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


def dae_closed_form(N: int = 10, T: float = 10.0) -> Problem:
    """An index-1 DAE without control: x' = z cos t, 0 = z^2 - x (z >= 0), x(0) = 1.

    Closed form: z = 1 + sin(t)/2, x = z^2; J = int_0^T z^3 dt (`dae_closed_form_J`).
    """
    p = Problem("dae_closed_form")
    x = p.state("x", init=1.0)
    z = p.algebraic("z", lb=0.0, init=1.0)
    p.set_dynamics(x, z * ca.cos(p.t))
    p.set_algebraic(z, z**2 - x)
    p.lagrange("cube", z**3)
    p.scenario("s", tf=T, N=N, initial={"x": 1.0})
    return p


def dae_closed_form_solution(t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(x, z) of `dae_closed_form` at times t."""
    z = 1 + np.sin(t) / 2
    return z**2, z


def dae_closed_form_J(T: float) -> float:
    """int_0^T (1 + sin(t)/2)^3 dt in closed form."""
    s1 = 1 - math.cos(T)
    s2 = T / 2 - math.sin(2 * T) / 4
    s3 = 2 / 3 - math.cos(T) + math.cos(T) ** 3 / 3
    return T + 1.5 * s1 + 0.75 * s2 + s3 / 8


def implicit_rate(N: int = 20, algebraic: bool = True, T: float = 2.0) -> Problem:
    """min int (x^2 + u^2) dt + x(T)^2, x(0) = 1, with the rate x' = z given implicitly by
    0 = (1 + x^2) z - (u - x) (`algebraic`), or explicitly x' = (u - x)/(1 + x^2) (the
    equivalent ODE). The optimal control is smooth."""
    p = Problem("implicit_rate")
    x = p.state("x", init=1.0)
    u = p.control("u")
    if algebraic:
        z = p.algebraic("z", init=-0.5)
        p.set_algebraic(z, (1 + x**2) * z - (u - x))
        p.set_dynamics(x, z)
    else:
        p.set_dynamics(x, (u - x) / (1 + x**2))
    p.lagrange("effort", x**2 + u**2)
    p.mayer("end", p.final(x) ** 2)
    p.scenario("s", tf=T, N=N, initial={"x": 1.0})
    return p


def algebraic_ends(N: int = 10) -> Problem:
    """Boundary constraints and a Mayer term on an algebraic z = x + x^3 (0 = z - x - x^3):
    x' = u, initial(z) = -2, final(z) = 2 (so x goes from -1 to 1 in 1 s), J = int u^2 +
    final(z). Optimum: u = 2, J = 4 + 2 = 6."""
    p = Problem("algebraic_ends")
    x = p.state("x", init=0.0)
    u = p.control("u")
    z = p.algebraic("z")
    p.set_dynamics(x, u)
    p.set_algebraic(z, z - x - x**3)
    p.boundary_constraint("z_start", p.initial(z), lb=-2.0, ub=-2.0)
    p.boundary_constraint("z_end", p.final(z), lb=2.0, ub=2.0)
    p.lagrange("effort", u**2)
    p.mayer("end", p.final(z))
    p.scenario("move", tf=1.0, N=N)
    return p


def lq_regulator(N: int = 20, T: float = 2.0) -> Problem:
    """x' = u, x(0) = 1, min int_0^T (x^2 + u^2) dt: the optimal control u = -tanh(T - t) x is
    smooth and J* = tanh(T) (Riccati: p' = p^2 - 1, p(T) = 0). For convergence orders."""
    p = Problem("lq_regulator")
    x = p.state("x", init=1.0)
    u = p.control("u")
    p.set_dynamics(x, u)
    p.lagrange("quadratic", x**2 + u**2)
    p.scenario("s", tf=T, N=N, initial={"x": 1.0})
    return p


#: PROPT manual, example "Hypersensitive problem" (tf = 10): J* = 6.723925391
HYPERSENSITIVE_10_J = 6.723925391


def hypersensitive(N: int = 50, tf: float = 10.0, mesh: np.ndarray | None = None) -> Problem:
    """x' = -x^3 + u, x(0) = 1, x(tf) = 1.5, min int_0^tf (x^2 + u^2) dt (Rao & Mease; PROPT
    example 51). For large tf the solution has boundary layers at both ends."""
    p = Problem("hypersensitive")
    x = p.state("x", init=1.0)
    u = p.control("u")
    p.set_dynamics(x, -(x**3) + u)
    p.lagrange("energy", x**2 + u**2)
    p.scenario("s", tf=tf, N=N, mesh=mesh, initial={"x": 1.0}, final={"x": 1.5})
    return p


def rate_limited_reach(N: int = 10, r: float = 2.0) -> Problem:
    """max x(1) with x' = u, |u| <= 1, u(0) = 0 (through the algebraic w = u: initial(w) = 0)
    and the rate bound |du/dt| <= r: u = min(r t, 1), x(1) = 1 - 1/(2r) for r >= 1."""
    p = Problem("rate_limited_reach")
    x = p.state("x")
    u = p.control("u", lb=-1.0, ub=1.0, rate=r)
    w = p.algebraic("w")
    p.set_dynamics(x, u)
    p.set_algebraic(w, w - u)
    p.boundary_constraint("start_at_rest", p.initial(w), lb=0.0, ub=0.0)
    p.mayer("reach", -p.final(x))
    p.scenario("s", tf=1.0, N=N, initial={"x": 0.0})
    return p
