"""Bad input through the API raises ProblemError naming the item."""

import math

import numpy as np
import pytest

from codesign_ocp import examples
from codesign_ocp.errors import CodesignError, ProblemError
from codesign_ocp.nlp import TranscribedNLP
from codesign_ocp.problem import Problem
from codesign_ocp.solver import Solver


def base() -> Problem:
    p = Problem("p")
    x = p.state("x")
    u = p.control("u")
    p.set_dynamics(x, u)
    p.lagrange("effort", u**2)
    return p


def test_error_type_is_the_packages():
    assert issubclass(ProblemError, CodesignError)


@pytest.mark.parametrize(
    "action,fragment",
    [
        (lambda p: p.state("y", lb=2, ub=1), "'y': lower bound 2 is above upper bound 1"),
        (lambda p: p.state("x"), "'x': the name is already declared"),
        (lambda p: p.state("1bad"), "not an identifier"),
        (lambda p: p.control("v", hold=0), "'v': hold must be a positive integer"),
        (lambda p: p.design("d", lb=0, ub=1, init=3), "'d': initial value 3 is outside"),
        (lambda p: p.design("d", lb=math.nan), "'d': lower bound is NaN"),
        (lambda p: p.state("s", scale=-1), "'s': scale must be a positive"),
        (lambda p: p.path_constraint("c", p.variables["x"].sym, lb=1, ub=0), "'c': lower bound"),
        (lambda p: p.path_constraint("c", p.variables["x"].sym, lb=[0, 1]), "'c': bound has 2"),
        (lambda p: p.lagrange("effort", 1), "'effort': the name is already used"),
        (lambda p: p.set_dynamics("nope", 1), "'nope' is not a declared state"),
        (lambda p: p.set_dynamics("x", np.ones(2)), "dynamics of 'x': expected a scalar"),
    ],
)
def test_declaration_errors(action, fragment):
    with pytest.raises(ProblemError, match=fragment.replace("(", r"\(")):
        action(base())


@pytest.mark.parametrize(
    "kwargs,fragment",
    [
        ({"N": 0}, "scenario 's': N must be a positive integer, got 0"),
        ({"N": -3}, "N must be a positive integer"),
        ({"N": 2.5}, "N must be a positive integer"),
        ({"tf": 0.0}, "tf must be finite and greater than t0"),
        ({"tf": math.inf}, "tf must be finite"),
        ({"initial": {"zz": 1}}, "scenario 's'.initial: 'zz' is not a declared state"),
        ({"guess": {"q": 1}}, "'q' is not a declared"),
        ({"bounds": {"x": (1, 0)}}, "bounds.x: lower bound 1 is above"),
        ({"mesh": [1, 2]}, "mesh must hold N positive"),
        ({"parameters": {"x": 1}}, "'x' is not a declared parameter"),
        ({"free_tf": True, "tf_bounds": (2, 3)}, "guess tf = 1.0 is outside tf_bounds"),
        ({"free_tf": True, "tf_bounds": (-1, 5)}, "the lower bound -1 is not after t0 = 0"),
        ({"free_tf": True, "tf_bounds": (0, 5)}, "the lower bound 0 is not after t0 = 0"),
    ],
)
def test_scenario_errors(kwargs, fragment):
    p = base()
    args = {"tf": 1.0, "N": 5, **kwargs}
    p.scenario("s", **args)
    with pytest.raises(ProblemError, match=fragment.replace("(", r"\(").replace(".", r"\.")):
        TranscribedNLP(p)


def test_missing_pieces_are_named():
    p = Problem("p")
    p.state("x")
    p.scenario("s", tf=1, N=3)
    with pytest.raises(ProblemError, match="state 'x' has no dynamics"):
        TranscribedNLP(p)
    p = base()
    with pytest.raises(ProblemError, match="no scenario"):
        TranscribedNLP(p)
    p = base()
    p.data("road")
    p.scenario("s", tf=1, N=3)
    with pytest.raises(ProblemError, match="no values given for data input 'road'"):
        TranscribedNLP(p)
    p = base()
    p.path_constraint("c", p.variables["x"].sym, ub=1, scenarios=["nowhere"])
    p.scenario("s", tf=1, N=3)
    with pytest.raises(ProblemError, match="'c': unknown scenario 'nowhere'"):
        TranscribedNLP(p)


def test_boundary_expression_may_not_use_path_symbols():
    p = base()
    p.boundary_constraint("b", p.variables["u"].sym, lb=0)
    p.scenario("s", tf=1, N=3)
    with pytest.raises(
        ProblemError, match="boundary constraint 'b': symbol 'u' is not allowed here"
    ):
        TranscribedNLP(p)


def test_unknown_scheme_and_degree():
    p = examples.bryson_denham(N=5)
    with pytest.raises(ProblemError, match="unknown transcription scheme 'euler'"):
        TranscribedNLP(p, "euler")
    with pytest.raises(ProblemError, match="degree must be an integer from 1 to 9"):
        TranscribedNLP(p, "radau", 10)


def test_solver_rejects_unknown_design_names():
    s = Solver(TranscribedNLP(examples.actuator_sizing(N=5)))
    with pytest.raises(ProblemError, match="fixed: unknown design variable 'zz'"):
        s.solve(fixed={"zz": 1})


def test_bad_guess_table():
    p = examples.bryson_denham(N=5)
    p.scenarios[0].guess = {"x1": ([0, 1, 0.5], [0, 1, 2])}
    with pytest.raises(ProblemError, match="guess 'x1': table times must increase"):
        TranscribedNLP(p).initial_guess()


def test_a_free_final_time_without_bounds_stays_after_t0():
    """Minimum time with nothing to reach: the optimum runs to the smallest horizon allowed,
    t0 + 1e-6 (tf - t0) by default, never to zero or below (it reached tf = -1 with a lower
    bound of -1, and exit 0)."""
    from codesign_ocp.nlp import TranscribedNLP
    from codesign_ocp.solver import Solver

    p = Problem("shrink")
    x = p.state("x")
    p.set_dynamics(x, 1.0)
    p.mayer("time", p.final_time)
    p.scenario("s", tf=2.0, N=5, t0=1.0, free_tf=True, initial={"x": 0.0})
    sol = Solver(TranscribedNLP(p, "trapezoidal")).solve()
    assert sol.success
    tf = sol.scenarios["s"].tf
    assert tf > 1.0 and tf == pytest.approx(1.0 + 1e-6, abs=1e-7)  # (IPOPT relaxes bounds)


def test_a_scenario_guess_of_a_design_variable_is_where_the_design_starts():
    """It was accepted and ignored: the design started at its `init` all the same."""
    p = examples.actuator_sizing(N=100)
    p.scenarios[0].guess["b"] = 2.0
    assert p.initial_design() == {"b": 2.0}
    nlp = TranscribedNLP(p, "trapezoidal")
    w0 = nlp.initial_guess()
    assert nlp.design_vector(w0)[0] == pytest.approx(2.0)
    from codesign_ocp.strategies import run_strategy

    res = run_strategy("continuation", p, {"scheme": "trapezoidal"}, {}, start="problem")
    start = next(s for s in res.stages if s["stage"] == "initial design fixed")
    assert start["objective"] == pytest.approx(12 / 2.0**2 + 3 * 2.0**2, rel=2e-2)  # J(b) at 2
    assert res.solution.design["b"] == pytest.approx(math.sqrt(2), rel=1e-3)


@pytest.mark.parametrize(
    ("guesses", "fragment"),
    [
        ([20.0], r"20 is outside \[0.1, 10\]"),
        ([2.0, 3.0], "3, but scenario 's0' guesses 2"),
    ],
)
def test_design_guesses_are_checked(guesses, fragment):
    p = examples.actuator_sizing(N=5)
    p.scenarios.clear()
    for i, g in enumerate(guesses):
        p.scenario(f"s{i}", tf=1.0, N=5, initial={"x": 0, "v": 0}, guess={"b": g})
    with pytest.raises(ProblemError, match=fragment):
        p.validate()
