"""Simulation with feedback laws and both integrators; user meshes."""

import numpy as np
import pytest

from codesign_ocp import examples
from codesign_ocp.nlp import TranscribedNLP
from codesign_ocp.problem import Problem
from codesign_ocp.simulation import simulate
from codesign_ocp.solver import Solver


def damped_oscillator() -> Problem:
    p = Problem("oscillator")
    x, v = p.state("x", init=1.0), p.state("v")
    u = p.control("u")
    k = p.design("k", lb=0.1, ub=10.0, init=2.0)
    p.set_dynamics({x: v, v: -k * x + u})
    p.lagrange("energy", x**2)
    p.scenario("s", tf=3.0, N=30, initial={"x": 1.0, "v": 0.0})
    return p


@pytest.mark.parametrize("plugin", ["cvodes", "idas"])
def test_feedback_law_matches_the_closed_form(plugin):
    """u = -2 v turns x'' + 2 x' + k x = 0 with k = 2: x = e^-t (cos t + sin t)."""
    p = damped_oscillator()
    v = p.variables["v"].sym
    t = np.linspace(0, 3, 31)
    sim = simulate(p, "s", design={"k": 2.0}, feedback={"u": -2 * v}, t_eval=t, plugin=plugin)
    exact = np.exp(-t) * (np.cos(t) + np.sin(t))
    np.testing.assert_allclose(sim.states["x"], exact, atol=1e-7)
    np.testing.assert_allclose(sim.controls["u"], -2 * sim.states["v"], atol=1e-12)
    # the cost term is integrated along: int_0^3 x^2 dt by quadrature of the closed form
    tt = np.linspace(0, 3, 30001)
    assert sim.objective == pytest.approx(
        np.trapezoid((np.exp(-tt) * (np.cos(tt) + np.sin(tt))) ** 2, tt), rel=1e-6
    )


def test_user_mesh_is_used_and_solves_to_the_same_optimum():
    p = examples.brachistochrone(N=60)
    p.scenarios[0].mesh = np.linspace(1.0, 3.0, 60)  # intervals growing threefold
    nlp = TranscribedNLP(p, "radau", 3)
    sol = Solver(nlp).solve()
    t = sol.scenarios["slide"].t
    h = np.diff(t)
    assert h[-1] / h[0] == pytest.approx(3.0, rel=1e-9)
    assert sol.scenarios["slide"].tf == pytest.approx(1.8016, rel=2e-4)
