"""Mesh refinement: the error estimate, split meshes, rounds with scenarios and design."""

import math

import numpy as np
import pytest

from codesign_ocp import examples
from codesign_ocp.nlp import TranscribedNLP
from codesign_ocp.problem import Problem
from codesign_ocp.refine import interval_errors, refine, split_mesh
from codesign_ocp.solver import Solver

RADAU = {"scheme": "radau", "degree": 3}


def hypersensitive_limit() -> float:
    """J of the hypersensitive problem as tf -> oo: the two boundary layers' costs, from the
    value functions of x' = -x^3 + u with x^2 + u^2 (HJB: V' = 2x(sqrt(x^4+1) -+ x^2)),
    V(1) + W(1.5) = int_0^1 (sqrt(w^2+1) - w) dw + int_0^2.25 (sqrt(w^2+1) + w) dw; for
    tf = 10000 exact to far below round-off."""

    def s(a):  # int_0^a sqrt(w^2 + 1) dw
        return (a * math.sqrt(a * a + 1) + math.asinh(a)) / 2

    return s(1.0) - 0.5 + s(2.25) + 2.25**2 / 2


def test_limit_matches_a_long_uniform_solve():
    sol = Solver(TranscribedNLP(examples.hypersensitive(N=400, tf=30.0), "radau", 5)).solve()
    assert sol.objective == pytest.approx(hypersensitive_limit(), rel=1e-8)


@pytest.mark.parametrize(
    "scheme,degree", [("trapezoidal", 0), ("hermite_simpson", 0), ("radau", 3), ("legendre", 2)]
)
def test_error_estimate_falls_with_the_local_order(scheme, degree):
    """The estimate is the local error of an interval: ~ h^(order + 1)."""
    e = []
    for n in (20, 40):
        nlp = TranscribedNLP(examples.smooth_quadrature(N=n), scheme, degree or 3)
        e.append(interval_errors(Solver(nlp, {"tol": 1e-12}).solve(), "s").max())
    order = nlp.transcription.order
    assert np.log2(e[0] / e[1]) == pytest.approx(order + 1, abs=0.5)


def test_split_mesh_keeps_the_widths():
    w = np.full(4, 0.25)
    out = split_mesh(w, np.array([1e-9, 1e-3, 1.0, np.inf]), tol=1e-6, order=5, max_split=4)
    assert out.sum() == pytest.approx(1.0)
    # 1e-3 / 1e-6 = 1e3 -> 1e3^(1/6) = 3.2 -> 4 parts; 1 and inf: at most max_split
    assert len(out) == 1 + 4 + 4 + 4


def test_refinement_reaches_tol_on_the_boundary_layers():
    """tf = 10000: x leaves 1 and reaches 1.5 in layers about 1 s wide; the refined mesh
    reaches tol with a few dozen intervals where a uniform mesh of that size is useless."""
    ref = refine(examples.hypersensitive(N=20, tf=10000.0), RADAU, {}, tol=1e-5, max_rounds=12)
    assert ref.converged and ref.rounds[-1].max_error <= 1e-5
    n = ref.rounds[-1].intervals["s"]
    assert n < 120
    assert ref.solution.objective == pytest.approx(hypersensitive_limit(), rel=1e-4)
    # the rounds report mesh size, error and objective, errors falling overall
    assert [r.intervals["s"] for r in ref.rounds] == sorted(r.intervals["s"] for r in ref.rounds)
    assert ref.rounds[-1].max_error < ref.rounds[0].max_error
    uniform = Solver(TranscribedNLP(examples.hypersensitive(N=n, tf=10000.0), "radau", 3))
    usol = uniform.solve()
    assert abs(usol.objective / hypersensitive_limit() - 1) > 100 * abs(
        ref.solution.objective / hypersensitive_limit() - 1
    )
    # the final mesh is dense at both ends, coarse in the middle
    t = ref.meshes["s"]
    h = np.diff(t)
    assert h[0] < 5 and h[-1] < 5 and h.max() > 200


def two_scenario_sizing() -> Problem:
    """A design b shared by two scenarios with boundary layers of their own (tf = 30, 60)."""
    p = Problem("layers")
    x = p.state("x", init=1.0)
    u = p.control("u")
    b = p.design("b", lb=0.5, ub=2.0, init=1.0)
    p.set_dynamics(x, -(x**3) + b * u)
    p.lagrange("energy", x**2 + u**2)
    p.mayer("size", 0.5 * b**2)
    p.scenario("short", tf=30.0, N=6, initial={"x": 1.0}, final={"x": 1.5})
    p.scenario("long", tf=60.0, N=6, initial={"x": 1.0}, final={"x": 1.2})
    return p


def test_refinement_with_scenarios_and_design_variables():
    ref = refine(two_scenario_sizing(), RADAU, {}, tol=1e-6, max_rounds=10)
    assert ref.converged
    final = ref.rounds[-1].intervals
    assert set(final) == {"short", "long"} and final["short"] > 6 and final["long"] > 6
    fine = Solver(TranscribedNLP(_uniform(two_scenario_sizing(), 600), "radau", 3)).solve()
    assert ref.solution.design["b"] == pytest.approx(fine.design["b"], rel=1e-5)
    assert ref.solution.objective == pytest.approx(fine.objective, rel=1e-6)


def _uniform(p: Problem, n: int) -> Problem:
    for sc in p.scenarios:
        sc.N = n
    return p


def test_refinement_with_an_algebraic():
    """The estimate integrates the DAE (IDAS) with the NLP's algebraics as start."""
    sol = Solver(TranscribedNLP(examples.implicit_rate(N=6), "radau", 3)).solve()
    e = interval_errors(sol, "s")
    assert np.isfinite(e).all() and e.max() > 0
    ref = refine(examples.implicit_rate(N=6), RADAU, {}, tol=1e-8, max_rounds=6)
    assert ref.converged


def test_tight_tol_stops_at_max_rounds_and_says_so():
    ref = refine(examples.hypersensitive(N=10, tf=1000.0), RADAU, {}, tol=1e-9, max_rounds=1)
    assert len(ref.rounds) == 2 and not ref.converged
    assert ref.to_dict()["rounds"][1]["max_error"] > 1e-9


def test_bad_settings_are_named():
    from codesign_ocp.errors import ProblemError

    for kw, msg in [({"tol": 0.0}, "tol"), ({"max_rounds": 0}, "max_rounds")]:
        with pytest.raises(ProblemError, match=msg):
            refine(examples.lq_regulator(N=4), RADAU, {}, **kw)


def stiffness_problem(tf: float = 100.0, N: int = 8) -> Problem:
    """x' = -a x^3 + u with the NLP parameter a (default 1): boundary layers whose width
    depends on a."""
    p = Problem("layers_a")
    x = p.state("x", init=1.0)
    u = p.control("u")
    a = p.parameter("a", 1.0)
    p.set_dynamics(x, -a * x**3 + u)
    p.lagrange("energy", x**2 + u**2)
    p.scenario("s", tf=tf, N=N, initial={"x": 1.0}, final={"x": 1.5})
    return p


def test_refinement_from_a_solution_at_other_parameters():
    """`first` is round 0 as given (no second solve of it); `parameters` hold in every round:
    the same rounds as a refinement that solves round 0 itself at those parameters."""
    params = {"a": 3.0}
    first = Solver(TranscribedNLP(stiffness_problem(), "radau", 3)).solve(parameters=params)
    ref = refine(stiffness_problem(), RADAU, {}, tol=1e-6, max_rounds=8, first=first,
                 parameters=params)  # fmt: skip
    assert ref.rounds[0].objective == first.objective
    assert ref.rounds[0].iterations == first.iterations
    assert ref.converged and len(ref.rounds) > 1
    again = refine(stiffness_problem(), RADAU, {}, tol=1e-6, max_rounds=8, parameters=params)
    assert [r.intervals for r in again.rounds] == [r.intervals for r in ref.rounds]
    assert ref.solution.objective == pytest.approx(again.solution.objective, rel=1e-8)
    assert ref.solution.parameters("s")["a"] == 3.0
    default = refine(stiffness_problem(), RADAU, {}, tol=1e-6, max_rounds=8)
    assert abs(default.solution.objective / ref.solution.objective - 1) > 1e-3
