"""The NLP's derivatives (constraint Jacobian, Lagrangian Hessian) against finite differences."""

import casadi as ca
import numpy as np
import pytest

from codesign_ocp import examples
from codesign_ocp.nlp import TranscribedNLP
from codesign_ocp.problem import Problem


def two_scenario_codesign() -> Problem:
    """Design, held input, data input, path constraint, two weighted scenarios."""
    p = Problem("two_scenarios")
    x, v = p.state("x"), p.state("v", lb=-5, ub=5)
    u = p.control("u", lb=-3, ub=3, hold=3)
    k = p.design("k", group="plant", lb=0.5, ub=4.0)
    c = p.design("c", group="control", lb=0.0, ub=2.0)
    road = p.data("road")
    p.set_dynamics({x: v, v: -k * x - c * v + u + road * ca.sin(x)})
    p.path_constraint("spring_force", k * x, lb=-2, ub=2)
    p.lagrange("track", x**2 + 0.1 * u**2 + v * road)
    p.mayer("size", 0.1 * k**2 * c)
    p.design_constraint("ratio", k - 3 * c, ub=1.0)
    p.scenario("a", tf=1.0, N=9, data={"road": lambda t: np.cos(3 * t)}, initial={"x": 0.3})
    p.scenario("b", tf=2.0, N=7, weight=0.5, data={"road": ([0, 2], [1, -1])}, initial={"v": 1})
    return p


@pytest.mark.parametrize(
    "problem,scheme",
    [(two_scenario_codesign(), s) for s in ("trapezoidal", "hermite_simpson", "radau", "legendre")]
    + [(examples.brachistochrone(N=6), "radau")],
)
def test_jacobian_and_hessian_match_finite_differences(problem, scheme):
    nlp = TranscribedNLP(problem, scheme, 2)
    w, P = nlp.w, nlp.P
    lam = ca.MX.sym("lam", nlp.g.numel())
    lagr = nlp.f_obj + ca.dot(lam, nlp.g)
    g_fn = ca.Function("g", [w, P], [nlp.g])
    grad_fn = ca.Function("grad", [w, P, lam], [ca.gradient(lagr, w)])
    jac_fn = ca.Function("jac_g", [w, P], [ca.jacobian(nlp.g, w)])
    hess_fn = ca.Function("hess_lag", [w, P, lam], [ca.hessian(lagr, w)[0]])
    rng = np.random.default_rng(0)
    p = nlp.parameter_vector()
    n = w.numel()
    for _ in range(3):
        w0 = nlp.initial_guess() + 0.1 * rng.standard_normal(n)
        l0 = rng.standard_normal(nlp.g.numel())
        J = np.array(jac_fn(w0, p))
        H = np.array(hess_fn(w0, p, l0))
        eps = 1e-6
        for j in rng.choice(n, size=min(n, 12), replace=False):
            e = np.zeros(n)
            e[j] = eps
            dg = (np.array(g_fn(w0 + e, p)) - np.array(g_fn(w0 - e, p))).ravel() / (2 * eps)
            np.testing.assert_allclose(J[:, j], dg, rtol=1e-5, atol=1e-6)
            dgrad = (np.array(grad_fn(w0 + e, p, l0)) - np.array(grad_fn(w0 - e, p, l0))).ravel()
            np.testing.assert_allclose(H[:, j], dgrad / (2 * eps), rtol=1e-4, atol=1e-5)
        np.testing.assert_allclose(H, H.T, atol=1e-10)
