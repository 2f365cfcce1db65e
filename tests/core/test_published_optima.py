"""Optima of classic problems against published or closed-form values, for each scheme."""

import math
from pathlib import Path

import pytest

from codesign_ocp import examples
from codesign_ocp.nlp import TranscribedNLP
from codesign_ocp.simulation import simulate
from codesign_ocp.solver import Solver

SCHEMES = [("trapezoidal", 0), ("hermite_simpson", 0), ("radau", 3), ("legendre", 3)]


def solve(problem, scheme, degree):
    sol = Solver(TranscribedNLP(problem, scheme, degree or 3)).solve()
    assert sol.success, sol.status
    return sol


@pytest.mark.parametrize("scheme,degree", SCHEMES)
def test_brachistochrone_final_time(scheme, degree):
    sol = solve(examples.brachistochrone(N=100), scheme, degree)
    tf = sol.scenarios["slide"].tf
    assert tf == pytest.approx(examples.BRACHISTOCHRONE_TF, rel=1e-4)
    # the cycloid's exact time is approached from above (a piecewise constant angle)
    exact = examples.cycloid_final_time()
    assert exact == pytest.approx(1.8016031, abs=1e-7)  # Betts (2010), ex. 4.10
    assert exact - 1e-9 <= tf <= exact * (1 + 1e-4)


@pytest.mark.parametrize("scheme,degree", SCHEMES)
def test_bryson_denham(scheme, degree):
    sol = solve(examples.bryson_denham(N=100), scheme, degree)
    assert sol.objective == pytest.approx(examples.BRYSON_DENHAM_J, rel=1e-3)
    tr = sol.scenarios["nominal"]
    x1_max = max(tr.states["x1"].max(), tr.Xc[0].max(initial=-1.0))
    assert x1_max == pytest.approx(1 / 9, abs=1e-8)  # the state bound is active


@pytest.mark.parametrize("scheme,degree", [("hermite_simpson", 0), ("radau", 3)])
def test_cart_pole_swing_up(scheme, degree):
    """Held force: the published (discretized) value; node controls (the default): the
    continuous optimum, as dymos's polynomial controls find it, re-simulated exactly."""
    held = examples.cart_pole(N=100)
    held.variables["F"].parameterization = "constant"
    assert solve(held, scheme, degree).objective == pytest.approx(examples.CART_POLE_J, rel=1e-3)
    sol = solve(examples.cart_pole(N=100), scheme, degree)
    assert sol.objective == pytest.approx(examples.CART_POLE_CONTINUOUS_J, abs=5e-6)
    # re-simulation of the optimal force reaches the upright state with the same cost
    sim = simulate(sol.nlp.problem, "swing_up", controls=sol.control_profiles("swing_up"))
    assert sim.objective == pytest.approx(sol.objective, rel=2e-6)  # HS-4 at N = 100: 1.1e-6
    assert sim.states["q2"][-1] == pytest.approx(math.pi, abs=1e-4)


def test_cart_pole_converges_below_published_value():
    """With finer grids the optimum keeps falling, at second order (the force is held on each
    interval): the published 58.8839 is itself a discretized value (N = 100)."""

    def held(n):
        p = examples.cart_pole(N=n)
        p.variables["F"].parameterization = "constant"
        return p

    j = [solve(held(n), "radau", 3).objective for n in (100, 200, 400)]
    assert j[0] > j[1] > j[2]
    ratio = (j[0] - j[1]) / (j[1] - j[2])
    assert ratio == pytest.approx(4.0, rel=0.15)  # halving h divides the error by 2^2


@pytest.mark.parametrize("scheme,degree", SCHEMES)
def test_actuator_sizing_closed_form(scheme, degree):
    """Closed form (see examples.actuator_sizing): b* = (12/c)^(1/4) = sqrt 2, J* = 12."""
    sol = solve(examples.actuator_sizing(N=100), scheme, degree)
    assert sol.design["b"] == pytest.approx(math.sqrt(2), rel=1e-3)
    assert sol.objective == pytest.approx(examples.ACTUATOR_SIZING_J, rel=1e-3)
    terms = sol.objective_terms["move"]
    # at the optimum both terms are equal: 12/b^2 = c b^2
    assert terms["energy"] == pytest.approx(terms["actuator"], rel=2e-3)


def linear_tangent_law_final_time(a: float = 100.0) -> float:
    """The minimum time of linear tangent steering from the optimality conditions, without any
    transcription: the optimal angle obeys tan u = tan u0 - c t (Bryson & Ho 1975, sec. 2.7);
    (tan u0, c, tf) solve the end conditions x2 = 45, x3 = 5, x4 = 0 (accurate integration)."""
    from scipy.integrate import solve_ivp
    from scipy.optimize import fsolve

    def ends(z):
        p, c, tf = z
        u = lambda t: math.atan(p - c * t)  # noqa: E731
        rhs = lambda t, x: [x[1], a * math.cos(u(t)), x[3], a * math.sin(u(t))]  # noqa: E731
        x = solve_ivp(rhs, (0.0, tf), [0.0] * 4, rtol=1e-12, atol=1e-12).y[:, -1]
        return [x[1] - 45.0, x[2] - 5.0, x[3]]

    return float(fsolve(ends, [1.0, 4.0, 0.5], xtol=1e-13)[2])


def test_linear_tangent_steering_radau_300_solves():
    """Radau-3 at N = 300 with a free final time hung inside MUMPS (a delayed-pivot cascade
    from MUMPS's permuting scaling; see solver.DEFAULT_IPOPT): it solves in a few iterations,
    to the linear tangent law's minimum time (O(h^2) away at this grid)."""
    from codesign_ocp.io import load_problem

    path = Path(__file__).resolve().parents[2] / "problems/benchmarks/linear_tangent_steering.yaml"
    spec = load_problem(path)
    sol = Solver(TranscribedNLP(spec.problem, **spec.transcription), spec.solver_options).solve()
    assert sol.success, sol.status
    assert sol.iterations <= 50  # 31 with node controls; the hang never got past iteration 1
    t_star = linear_tangent_law_final_time()
    assert t_star == pytest.approx(0.554570879, abs=1e-9)  # Betts (2010), GPOPS-II
    assert sol.scenarios["climb"].tf == pytest.approx(t_star, rel=1e-5)
