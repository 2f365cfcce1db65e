"""Control parameterizations (constant, linear, node), scheme defaults, rate bounds."""

import numpy as np
import pytest

from codesign_ocp import examples
from codesign_ocp.errors import ProblemError
from codesign_ocp.nlp import TranscribedNLP
from codesign_ocp.problem import Problem
from codesign_ocp.refine import refine
from codesign_ocp.simulation import simulate
from codesign_ocp.solver import Solver

SCHEMES = [("trapezoidal", 0), ("hermite_simpson", 0), ("radau", 3), ("legendre", 3)]


def solve(problem, scheme, degree, options=None):
    sol = Solver(TranscribedNLP(problem, scheme, degree or 3), options).solve()
    assert sol.success, sol.status
    return sol


@pytest.mark.parametrize(
    "scheme,degree,kind,size",
    [
        ("trapezoidal", 0, "linear", 11),
        ("hermite_simpson", 0, "node", 21),  # ends shared, midpoints
        ("radau", 3, "node", 30),
        ("legendre", 2, "node", 20),
    ],
)
def test_scheme_defaults(scheme, degree, kind, size):
    nlp = TranscribedNLP(examples.lq_regulator(N=10), scheme, degree or 3)
    cg = nlp.layouts[0].control_grids[0]
    assert (cg.kind, cg.size) == (kind, size)
    assert len(nlp.variables.block_indices("controls.s")) == size
    p = examples.lq_regulator(N=10)
    p.variables["u"].hold = 2  # held: constant whatever the scheme
    cg = TranscribedNLP(p, scheme, degree or 3).layouts[0].control_grids[0]
    assert (cg.kind, cg.size) == ("constant", 5)


def test_hypersensitive_node_controls_fix_the_held_control_error():
    """Issue 14: with the input held per interval Radau-3 at N = 50 is 5.9 % high; with node
    controls the uniform mesh is 7e-4 high, and that is the scheme's truncation error, not the
    parameterization: the error falls at Radau-3's order 5 (observed 4.6 from N = 100 to 200)."""
    J = examples.HYPERSENSITIVE_10_J
    held = examples.hypersensitive(N=50)
    held.variables["u"].parameterization = "constant"
    assert solve(held, "radau", 3).objective / J - 1 == pytest.approx(0.059, abs=2e-3)
    err = {
        N: solve(examples.hypersensitive(N=N), "radau", 3).objective / J - 1 for N in (50, 100, 200)
    }
    assert 5e-4 < err[50] < 1e-3
    assert np.log2(err[100] / err[200]) > 4.5
    assert abs(solve(examples.hypersensitive(N=50), "legendre", 3).objective / J - 1) < 1e-4


def test_hypersensitive_radau_within_1e4_on_50_intervals_placed_in_the_boundary_layers():
    """Issue 14's target, Radau-3 with 50 intervals within 1e-4 of the published optimum, needs
    the intervals where the solution changes (boundary layers about 1 time unit wide at both
    ends): 50 intervals clustered there by a cosine map give 2e-6, and mesh refinement from
    20 uniform intervals (tol 1e-5) gets within 1e-4 with at most 50 intervals."""
    J = examples.HYPERSENSITIVE_10_J
    s = np.linspace(0.0, 1.0, 51)
    clustered = np.diff((1.0 - np.cos(np.pi * s)) / 2.0)
    sol = solve(examples.hypersensitive(N=50, mesh=clustered), "radau", 3)
    assert abs(sol.objective / J - 1) < 1e-4
    ref = refine(
        examples.hypersensitive(N=20),
        {"scheme": "radau", "degree": 3},
        {"print_level": 0},
        tol=1e-5,
        max_rounds=6,
    )
    last = ref.rounds[-1]
    assert last.intervals["s"] <= 50
    assert abs(last.objective / J - 1) < 1e-4


@pytest.mark.parametrize("scheme,degree", SCHEMES)
def test_profile_is_the_nlp_parameterization(scheme, degree):
    """The solution's control at each node of each interval is its NLP value, at the grid
    points what path constraints saw, and re-simulating it gives the cost up to the scheme's
    own error."""
    sol = solve(examples.lq_regulator(N=8), scheme, degree)
    lay = sol.nlp.layouts[0]
    prof = sol.scenarios["s"].profiles["u"]
    cg = prof.control
    u_nlp = sol.w[lay.U[0]] * sol.nlp.w_scale[lay.U[0]]
    for k in range(8):
        for m, tau in enumerate(cg.nodes):
            assert prof.on_interval(k, [tau])[0] == pytest.approx(
                u_nlp[cg.value_index(k, m)], abs=1e-12
            )
    np.testing.assert_allclose(prof(sol.scenarios["s"].t), sol.scenarios["s"].controls["u"])
    sim = simulate(sol.nlp.problem, "s", controls=sol.control_profiles("s"))
    scheme_error = abs(sol.objective - np.tanh(2.0))
    assert abs(sim.objective - sol.objective) < 3 * scheme_error + 1e-8  # rtol 1e-9


@pytest.mark.parametrize("scheme,degree", SCHEMES)
def test_rate_bound_closed_form(scheme, degree):
    """max x(1), x' = u, |u| <= 1, u(0) = 0, |du/dt| <= 2: u = min(2t, 1), x(1) = 0.75."""
    sol = solve(examples.rate_limited_reach(N=10, r=2.0), scheme, degree)
    assert -sol.objective == pytest.approx(0.75, abs=1e-6)
    prof = sol.scenarios["s"].profiles["u"]
    lay = sol.nlp.layouts[0]
    grid = lay.grid(1.0)
    for k in range(10):  # the derivative at each node, from the profile by differences
        for tau in prof.control.nodes:
            s = np.clip([tau - 1e-6, tau + 1e-6], 0, 1)
            du = np.diff(prof.on_interval(k, s))[0] / (np.diff(s)[0] * (grid[k + 1] - grid[k]))
            assert abs(du) <= 2.0 * (1 + 1e-5)
    rows = sol.nlp.constraints.block_indices("control_rate.s")
    assert sol.nlp.constraints.name(int(rows[0])).startswith("rate of control u at t = ")
    # off the kink the discrete optimum stays below the continuous one
    assert -solve(examples.rate_limited_reach(N=11), scheme, degree).objective < 0.75 + 1e-7


def test_rate_bound_keeps_node_controls_continuous():
    sol = solve(examples.rate_limited_reach(N=10), "radau", 3)
    rows = sol.nlp.constraints.block_indices("control_continuity.s")
    assert rows.size == 9
    prof = sol.scenarios["s"].profiles["u"]
    for k in range(9):
        assert prof.on_interval(k, [1.0])[0] == pytest.approx(prof.on_interval(k + 1, [0.0])[0])


def test_a_loose_rate_bound_changes_nothing():
    free = solve(examples.lq_regulator(N=10), "hermite_simpson", 0).objective
    p = examples.lq_regulator(N=10)
    p.variables["u"].rate = 100.0
    assert solve(p, "hermite_simpson", 0).objective == pytest.approx(free, rel=1e-9)


def test_parameterization_faults_are_named():
    p = Problem("c")
    with pytest.raises(ProblemError, match="hold holds the input constant; it cannot be node"):
        p.control("a", hold=2, parameterization="node")
    with pytest.raises(ProblemError, match="no rate"):
        p.control("b", hold=2, rate=1.0)
    with pytest.raises(ProblemError, match="rate bound must be a positive number"):
        p.control("c", rate=-1.0)
    with pytest.raises(ProblemError, match="parameterization 'cubic' is not one of"):
        p.control("d", parameterization="cubic")
    q = examples.lq_regulator(N=4)
    q.variables["u"].parameterization = "node"
    with pytest.raises(ProblemError, match="trapezoidal has no collocation nodes"):
        TranscribedNLP(q, "trapezoidal")
    q.variables["u"].parameterization = None
    q.variables["u"].rate = 1.0
    with pytest.raises(ProblemError, match="constant in each interval: no rate"):
        TranscribedNLP(q, "radau", 1)


def test_dataframe_or_a_clear_message():
    sol = solve(examples.lq_regulator(N=4), "radau", 3)
    try:
        import pandas  # noqa: F401
    except ImportError:
        with pytest.raises(ProblemError, match=r"pip install 'codesign_ocp\[dataframe\]'"):
            sol.to_dataframe()
        return
    df = sol.to_dataframe()
    assert list(df.columns) == ["time", "x", "u"] and len(df) == 5
    np.testing.assert_allclose(df["u"], sol.scenarios["s"].controls["u"])


def test_trajectory_by_name():
    sol = solve(examples.dae_closed_form(N=20), "radau", 3)
    t = np.linspace(0, 10, 7)
    x, z = examples.dae_closed_form_solution(t)
    assert np.abs(sol.trajectory("x", t) - x).max() < 1e-3
    assert np.abs(sol.trajectory("z", t) - z).max() < 2e-2  # linear between its points
    with pytest.raises(ProblemError, match="not a state, algebraic or control"):
        sol.trajectory("nope", t)
