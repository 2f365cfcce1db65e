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
    # only the designs the dynamics and path constraints read (through ks, cs and the limits)
    # are copied: not the stroke Ds, which only the plant constraints read
    rows = nlp.variables.block_indices("design_copies.ramp")
    copied = {nlp.variables.entry(int(i))["component"] for i in rows}
    assert copied == {"d", "D", "p", "Na", "D0", "Dp"}
    assert sol.max_violation_by_group()["design_links.ramp"] < 1e-12  # linear links
    # both roads call one interval Function (block derivatives form each distinct one once)
    assert len({id(s.function) for s in nlp.sites if s.function.name().startswith("interval")}) == 1


def test_lifting_removes_the_dense_design_rows():
    """The Hessian's densest row: every interval of both roads without lifting; with it, a
    held input's (5 intervals: their states and design copies), whatever the grid."""

    def densest_row(lift, rate_hz=200):
        nlp = TranscribedNLP(small_suspension(rate_hz), "trapezoidal", lift_designs=lift)
        sp = Solver(nlp).function().get_function("nlp_hess_l").sparsity_out(0)
        full = sp + sp.T
        return int(np.diff(np.asarray(full.colind())).max())

    assert densest_row(False) > 500  # most of the 2 x 101 x 4 grid states
    assert densest_row(True) == densest_row(True, 400) < 50


def test_auto_does_not_lift_and_true_does():
    """Block derivatives chain the unlifted NLP's derived quantities, so `auto` keeps the
    NLP unlifted at any size, expanded or not (unlifted was as fast or faster at every
    size measured); `true` lifts."""
    assert not TranscribedNLP(small_suspension(8000), "trapezoidal").lift  # 2 x 4000
    assert TranscribedNLP(small_suspension(100), "trapezoidal", lift_designs=True).lift
    for overrides in ([], ["solver.expand=false"], ["parameters.rate_hz=2000"]):
        assert not TranscribedNLP(**_spec_nlp_args(SHORT, overrides)).lift
    lifted = TranscribedNLP(**_spec_nlp_args(SHORT, ["transcription.lift_designs=true"]))
    assert lifted.lift
    # nothing to copy: no design in the point functions
    assert not TranscribedNLP(examples.cart_pole(N=20), "trapezoidal", lift_designs=True).lift


def _spec_nlp_args(path, overrides):
    spec = load_problem(path, overrides)
    return {"problem": spec.problem, **spec.transcription}


def test_lifted_codesign_of_the_closed_form():
    p = examples.actuator_sizing(N=20)
    ref = Solver(TranscribedNLP(p, "radau", 3, lift_designs=False)).solve()
    sol = Solver(TranscribedNLP(p, "radau", 3, lift_designs=True, lift_block=3)).solve()
    assert sol.objective == pytest.approx(ref.objective, rel=1e-9)
    assert sol.design["b"] == pytest.approx(ref.design["b"], rel=1e-7)


@pytest.mark.parametrize("block", [1, 4])
def test_lifted_short_yaml_converges_as_the_unlifted_nlp(block):
    """short.yaml (1 s at 200 Hz, u held over 2 intervals). The links to free copies of the
    design are linear, so IPOPT's steps keep every copy equal to the design: the same
    optimum in no more iterations than the unlifted NLP (measured: 36 and 41 against 49).
    Copies of the derived quantities, tied by nonlinear links, took 54, and free ones let
    the damper pressure limit 1/a4, which a path constraint divides by, cross zero
    (Infeasible_Problem_Detected)."""
    spec = load_problem(SHORT, ["solver.expand=false"])
    options = {**spec.solver_options, "max_iter": 300, "print_level": 0, "print_time": False}
    ref = Solver(TranscribedNLP(spec.problem, "trapezoidal", lift_designs=False), options).solve()
    problem = load_problem(SHORT).problem
    nlp = TranscribedNLP(problem, "trapezoidal", lift_designs=True, lift_block=block)
    sol = Solver(nlp, options).solve()
    assert_same_suspension_optimum(ref, sol)
    assert sol.iterations <= ref.iterations
    assert sol.max_violation < 1e-6
    assert sol.max_violation_by_group()["design_links.rough"] < 1e-12
    rows = nlp.variables.block_indices("design_copies.ramp")
    assert rows.size == 6 * -(-nlp.layouts[0].N // block)
    assert np.all(np.isinf(nlp.lbw[rows])) and np.all(np.isinf(nlp.ubw[rows]))
