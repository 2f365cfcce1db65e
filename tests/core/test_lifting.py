"""Design lifting: copies of the used design and derived entries per block of intervals give a
Hessian without dense design rows, and the same optimum."""

from pathlib import Path

import numpy as np
import pytest

from codesign_ocp import examples
from codesign_ocp.io.loader import load_problem
from codesign_ocp.models.suspension_problem import SuspensionConfig, build_problem
from codesign_ocp.nlp import TranscribedNLP
from codesign_ocp.solver import Solver

SHORT = Path(__file__).resolve().parents[2] / "problems" / "suspension" / "short.yaml"


def small_suspension(rate_hz: int = 100):
    return build_problem(SuspensionConfig(tf=0.5, rate_hz=rate_hz, hold=5))


def assert_same_suspension_optimum(ref, sol):
    """Same J and the same spring and damper rates ks, cs (what the dynamics and the cost
    read). The plant itself is not unique at the optimum: cs ~ Dp^4 / D0^3, and while the
    damper limits 1/a4 ~ D0^3 / Dp^2 and 1/a8 ~ D0 / Dp^2 are inactive, (D0, Dp) slide along
    cs = const with J unchanged (lifted and unlifted runs differ there by up to 30 %)."""
    assert ref.success and sol.success
    assert sol.objective == pytest.approx(ref.objective, rel=1e-7)
    nlp = sol.nlp
    rates = [i for i, v in enumerate(nlp.problem.of_kind("derived")) if v.name in ("ks", "cs")]
    for lay in nlp.layouts:
        want = nlp.static_values(ref.design_array(), lay)[nlp.nd :][rates]
        got = nlp.static_values(sol.design_array(), lay)[nlp.nd :][rates]
        np.testing.assert_allclose(got, want, rtol=1e-6)


@pytest.mark.parametrize("block", [1, 4])
def test_lifted_suspension_has_the_same_optimum(block):
    ref = Solver(TranscribedNLP(small_suspension(), "trapezoidal", lift_designs=False)).solve()
    nlp = TranscribedNLP(small_suspension(), "trapezoidal", lift_designs=True, lift_block=block)
    sol = Solver(nlp).solve()
    assert_same_suspension_optimum(ref, sol)
    # only the derived quantities the dynamics and path constraints use are copied
    derived = [v.name for v in nlp.problem.of_kind("derived")]
    rows = nlp.variables.block_indices("design_copies.ramp")
    copied = {nlp.variables.entry(int(i))["component"] for i in rows}
    assert copied <= set(derived) and copied
    assert sol.max_violation_by_group()["design_links.ramp"] < 1e-6  # cs ~ 6000 N s/m


def test_lifting_removes_the_dense_design_rows():
    """The Hessian's densest row: every interval of both roads without lifting, one block's
    variables with it."""

    def densest_row(lift):
        nlp = TranscribedNLP(small_suspension(200), "trapezoidal", lift_designs=lift)
        sp = Solver(nlp).function().get_function("nlp_hess_l").sparsity_out(0)
        full = sp + sp.T
        return int(np.diff(np.asarray(full.colind())).max())

    assert densest_row(False) > 500  # most of the 2 x 101 x 4 grid states
    assert densest_row(True) < 30


def test_auto_lifts_from_eight_thousand_intervals():
    assert not TranscribedNLP(small_suspension(4000), "trapezoidal").lift  # 2 x 2000
    assert TranscribedNLP(small_suspension(8000), "trapezoidal").lift  # 2 x 4000
    # nothing to copy: no design in the point functions
    assert not TranscribedNLP(examples.cart_pole(N=8000), "trapezoidal").lift


def test_lifted_codesign_of_the_closed_form():
    p = examples.actuator_sizing(N=20)
    ref = Solver(TranscribedNLP(p, "radau", 3, lift_designs=False)).solve()
    sol = Solver(TranscribedNLP(p, "radau", 3, lift_designs=True, lift_block=3)).solve()
    assert sol.objective == pytest.approx(ref.objective, rel=1e-9)
    assert sol.design["b"] == pytest.approx(ref.design["b"], rel=1e-7)


@pytest.mark.parametrize("block", [1, 4])
def test_lifted_short_yaml_has_the_unlifted_optimum(block):
    """short.yaml (1 s at 200 Hz, u held over 2 intervals): free copies of the damper
    pressure limit 1/a4 > 0, which the path constraint divides by, crossed zero and IPOPT
    ended Infeasible_Problem_Detected (J 112.4, 1235 iterations); bounded by the limit's
    enclosure over the design box [0.056, 25.4] they converge as the unlifted NLP does."""
    spec = load_problem(SHORT, ["solver.expand=false"])
    options = {**spec.solver_options, "max_iter": 300, "print_level": 0, "print_time": False}
    ref = Solver(TranscribedNLP(spec.problem, "trapezoidal", lift_designs=False), options).solve()
    problem = load_problem(SHORT).problem
    nlp = TranscribedNLP(problem, "trapezoidal", lift_designs=True, lift_block=block)
    sol = Solver(nlp, options).solve()
    assert_same_suspension_optimum(ref, sol)
    assert sol.max_violation < 1e-6
    # the copies of a derived quantity are bounded by its enclosure, those of designs free
    rows = nlp.variables.block_indices("design_copies.ramp")
    comp = np.array([nlp.variables.entry(int(i))["component"] for i in rows])
    lb = nlp.lbw[rows] * nlp.w_scale[rows]
    assert np.all(lb[comp == "damper_pressure"] > 0.05)
    assert np.all(np.isfinite(lb))
