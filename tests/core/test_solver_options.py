"""The solver's own nlpsol defaults: CasADi's nlp_grad (an SX graph of its own when expanded)
is not built unless an option needs it, and the solve is unchanged without it."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from codesign_ocp import api, examples
from codesign_ocp.cli import main
from codesign_ocp.nlp import TranscribedNLP
from codesign_ocp.solver import Solver, ipopt_options

ROOT = Path(__file__).resolve().parents[2]
CART = ROOT / "problems" / "benchmarks" / "cart_pole.yaml"


def _solve(options: dict) -> tuple[Solver, object]:
    nlp = TranscribedNLP(examples.cart_pole(20), "radau", 3)
    solver = Solver(nlp, {"print_level": 0, **options}, expand=True)
    return solver, solver.solve()


def test_nlp_grad_is_not_built_and_the_solve_is_the_same():
    lean, a = _solve({})
    full, b = _solve({"no_nlp_grad": False, "calc_lam_p": True})
    assert "nlp_grad" not in lean.function().get_function()
    assert "nlp_grad" in full.function().get_function()
    assert a.success and b.success and a.iterations == b.iterations
    assert a.objective == pytest.approx(b.objective, rel=1e-12)
    np.testing.assert_allclose(a.w, b.w, rtol=0, atol=1e-12)
    np.testing.assert_allclose(a.lam_g, b.lam_g, rtol=0, atol=1e-10)
    np.testing.assert_allclose(a.lam_x, b.lam_x, rtol=0, atol=1e-10)


@pytest.mark.parametrize("key", ["calc_lam_p", "calc_lam_x", "calc_f", "calc_g"])
def test_an_option_that_needs_nlp_grad_brings_it_back(key):
    assert ipopt_options({})["no_nlp_grad"] is True
    assert ipopt_options({key: True})["no_nlp_grad"] is False
    solver, sol = _solve({key: True})  # nlpsol refuses no_nlp_grad with any of them
    assert sol.success and "nlp_grad" in solver.function().get_function()


def test_a_file_s_true_reaches_casadi_as_a_boolean():
    """A file's `true` becomes IPOPT's `yes`; CasADi's own switches given under solver.ipopt
    take it as the boolean it is."""
    spec = api.load(CART, set={"solver.ipopt.calc_lam_p": True})
    nlp = TranscribedNLP(spec.problem, **spec.transcription)
    solver = Solver(nlp, {k: v for k, v in spec.solver_options.items() if k != "expand"})
    assert "nlp_grad" in solver.function().get_function()


def test_a_bad_casadi_switch_is_exit_2_naming_its_key(tmp_path, capsys):
    code = main(["solve", str(CART), "--set", "solver.ipopt.calc_lam_p=maybe",
                 "--out", str(tmp_path / "out")])  # fmt: skip
    err = capsys.readouterr().err.strip()
    assert code == 2 and len(err.splitlines()) == 1
    assert "solver.ipopt.calc_lam_p: expected true or false ('maybe')" in err
    assert not (tmp_path / "out").exists()
