"""Names, scaling, held inputs, fixed designs, guesses, warm starts and interpolation."""

from pathlib import Path

import numpy as np
import pytest

from codesign_ocp import examples
from codesign_ocp.nlp import TranscribedNLP
from codesign_ocp.simulation import simulate
from codesign_ocp.solver import Solver, continuation
from codesign_ocp.stepping import scheme_guess


def test_every_variable_and_constraint_has_a_name():
    nlp = TranscribedNLP(examples.actuator_sizing(N=10), "radau", 2)
    assert len(nlp.variables) == nlp.w.numel()
    assert len(nlp.constraints) == nlp.g.numel()
    assert nlp.variables.name(0) == "design variable b (plant)"
    names = [nlp.constraints.name(i) for i in range(len(nlp.constraints))]
    assert "defect of state v at t = 0.1 s in scenario move" in names
    assert nlp.variables.block_names() == [
        "design.plant",
        "states.move",
        "interior.move",
        "controls.move",
    ]
    e = nlp.constraints.entry(len(nlp.constraints) - 1)
    assert e == {"group": "defects", "component": "v", "scenario": "move", "time": 1.0}


def test_variables_are_scaled_from_bounds():
    p = examples.actuator_sizing(N=4)
    nlp = TranscribedNLP(p)
    assert nlp.d_scale[0] == pytest.approx(9.9)  # ub - lb
    assert nlp.lbw[0] == pytest.approx(0.1 / 9.9)
    w0 = nlp.initial_guess()
    assert nlp.design_vector(w0)[0] == pytest.approx(1.0)


def test_held_controls_have_one_value_per_block():
    p = examples.bryson_denham(N=12)
    p.variables["u"].hold = 5
    nlp = TranscribedNLP(p, "trapezoidal")
    assert nlp.layouts[0].n_blocks == [3]
    sol = Solver(nlp).solve()
    u = sol.scenarios["nominal"].controls["u"]  # at the grid points, the last one repeated
    assert len(u) == 13
    assert np.all(u[:5] == u[0]) and np.all(u[5:10] == u[5]) and u[10] == u[11] == u[12]


def test_fixed_design_and_dropped_constant_rows():
    p = examples.actuator_sizing(N=40)
    p.design_constraint("b_floor", p.variables["b"].sym, lb=2.0)  # active at the fixed value
    s = Solver(TranscribedNLP(p))
    sol = s.solve(fixed={"b": 2.0 - 1e-9})  # fixing within round-off below the bound
    assert sol.success
    assert sol.design["b"] == pytest.approx(2.0)
    assert [sol.nlp.constraints.name(i) for i in sol.dropped_rows] == ["design constraint b_floor"]
    # for fixed b the minimum energy is 12 / b^2
    assert sol.objective_terms["move"]["energy"] == pytest.approx(12 / 4, rel=2e-3)


def test_guesses_warm_start_and_interpolation():
    p = examples.cart_pole(N=40)
    nlp = TranscribedNLP(p, "hermite_simpson")
    s = Solver(nlp)
    cold = s.solve()
    assert cold.success
    warm = s.solve(warm_start=cold)
    assert warm.success and warm.iterations <= 2
    # a solution on another grid and scheme seeds a new NLP
    fine = Solver(TranscribedNLP(examples.cart_pole(N=80), "radau", 3)).solve(guess=cold)
    assert fine.success and fine.iterations < cold.iterations
    # interpolation inside intervals by the scheme's own polynomial matches a re-simulation
    tr = cold.scenarios["swing_up"]
    sim = simulate(
        p, "swing_up", controls=cold.control_profiles("swing_up"), t_eval=np.linspace(0, 2, 401)
    )
    Xi = cold.interpolate("swing_up", sim.t)
    err_all = np.abs(Xi - sim.X).max(axis=1)
    err_nodes = np.abs(Xi[:, ::10] - sim.X[:, ::10]).max(axis=1)  # every 10th point is a node
    assert np.all(err_all <= 1.2 * err_nodes + 1e-6)
    linear = np.vstack([np.interp(sim.t, tr.t, x) for x in tr.X])
    assert np.abs(linear - sim.X).max() > 3 * np.abs(Xi - sim.X).max()


def test_simulated_guess_and_scheme_guess():
    p = examples.cart_pole(N=40)
    nlp = TranscribedNLP(p, "radau", 3)
    sim = simulate(p, "swing_up", controls={"F": lambda t: 10 * np.sin(3 * t)})
    sol = Solver(nlp).solve(guess=sim)
    assert sol.success
    w0 = scheme_guess(nlp, controls={"F": lambda t: 2 * np.sin(3 * t)})  # |q1| stays < 2
    g = np.array(nlp.g_function()(w0, nlp.parameter_vector())).ravel()
    d = nlp.constraints.block_indices("defects.swing_up")
    t = np.array([nlp.constraints.entry(i)["time"] for i in d])
    # every defect but those of the last interval (final state fixed by bounds) is zero
    assert np.abs(g[d][t < 2.0 - 0.05 + 1e-9]).max() < 1e-9
    assert np.abs(g[d][t > 2.0 - 0.05 + 1e-9]).max() > 1e-3


def test_continuation_steps_a_parameter_with_warm_starts():
    p = examples.actuator_sizing(N=20)
    s = Solver(TranscribedNLP(p))
    sols = continuation(s, "c", [3.0, 1.0, 0.3])
    assert [x.success for x in sols] == [True] * 3
    for c, sol in zip([3.0, 1.0, 0.3], sols):
        assert sol.design["b"] == pytest.approx((12 / c) ** 0.25, rel=2e-3)


@pytest.mark.parametrize(
    "path,overrides",
    [
        ("problems/suspension/short.yaml", []),
        ("problems/suspension/short.yaml", ["transcription.lift_designs=true"]),
        ("problems/suspension/short.yaml", ["transcription.scheme=trapezoidal"]),
        ("problems/benchmarks/actuator_sizing.yaml", []),
        ("problems/tethered_drone/ground_short.yaml", []),
    ],
)
def test_nonzeros_from_the_ipopt_setup_are_the_patterns_counts(path, overrides):
    """summary.json's nnz_jacobian / nnz_hessian read from the IPOPT set-up's own derivative
    functions equal the counts of the patterns computed afresh."""
    from codesign_ocp.io.loader import load_problem
    from codesign_ocp.report.sparsity import nlp_counts

    spec = load_problem(str(Path(__file__).parents[2] / path), overrides)
    nlp = TranscribedNLP(spec.problem, **spec.transcription)
    fresh = nlp_counts(nlp)
    Solver(nlp, dict(spec.solver_options)).function()
    assert nlp.ipopt_nonzeros is not None
    assert nlp_counts(nlp) == fresh
