"""Block derivatives (codesign_ocp/derivatives.py): the constraint Jacobian and Lagrangian
Hessian formed block by block equal CasADi's own AD of the NLP to round-off, on every kind
of problem the transcription makes (free final time, algebraic states, path and boundary
constraints, Mayer terms, lifted designs, node and held controls, several scenarios), and a
solve with them takes the same IPOPT iterations to the same optimum."""

from __future__ import annotations

import shutil
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from codesign_ocp import api, compiled, examples
from codesign_ocp.cli import main
from codesign_ocp.derivatives import BlockDerivatives, Unsupported
from codesign_ocp.models.drone.config import DroneProblemConfig
from codesign_ocp.models.drone.flights import flight
from codesign_ocp.models.drone.problem import build_problem as drone_problem
from codesign_ocp.models.suspension_problem import SuspensionConfig
from codesign_ocp.models.suspension_problem import build_problem as suspension_problem
from codesign_ocp.nlp import TranscribedNLP
from codesign_ocp.solver import Solver

ROOT = Path(__file__).resolve().parents[2]


def _drone():
    leg = flight("codesign", (0, 10), [(10, 0, 20), (20, 5, 30)])
    return drone_problem(DroneProblemConfig(flight=leg, N=8))


CASES = {
    "brachistochrone (free tf, Mayer)": lambda: (examples.brachistochrone(12), "radau", 3),
    "cart-pole hermite-simpson": lambda: (examples.cart_pole(10), "hermite_simpson", 3),
    "DAE legendre": lambda: (examples.dae_closed_form(6), "legendre", 2),
    "algebraic ends trapezoidal": lambda: (examples.algebraic_ends(6), "trapezoidal", 3),
    "rate-limited controls": lambda: (examples.rate_limited_reach(6), "radau", 3),
    "suspension, two roads, held input": lambda: (
        suspension_problem(SuspensionConfig(tf=0.1, rate_hz=100, hold=5)),
        "trapezoidal",
        3,
    ),
    "tethered drone": lambda: (_drone(), "radau", 3),
}


def _both(nlp: TranscribedNLP) -> tuple[ca.Function, ca.Function]:
    quiet = {"ipopt.print_level": 0, "print_time": False}
    ref = ca.nlpsol("ref", "ipopt", nlp.nlp_dict(), quiet)
    bd = BlockDerivatives(nlp.w, nlp.P, nlp.f_obj, nlp.g, nlp.sites)
    return ref, ca.nlpsol("blocks", "ipopt", nlp.nlp_dict(), {**quiet, **bd.options()})


def _equal_derivatives(nlp: TranscribedNLP, what: str) -> None:
    ref, blocks = _both(nlp)
    rng = np.random.default_rng(3)
    x0 = np.asarray(nlp.initial_guess(), float).ravel()  # the drone's chain: finite near it
    x = x0 * (1 + 0.05 * rng.standard_normal(x0.size)) + 0.01 * rng.standard_normal(x0.size)
    p = np.asarray(nlp.parameter_vector(), float).ravel()
    _equal_at(ref, blocks, x, p, rng.standard_normal(nlp.g.numel()), what)


def _equal_at(ref, blocks, x, p, lam_g, case: str) -> None:
    for name, args in (("nlp_jac_g", [x, p]), ("nlp_hess_l", [x, p, 0.8, lam_g])):
        a = ref.get_function(name)(*args)
        b = blocks.get_function(name)(*args)
        A, B = (a[-1], b[-1]) if isinstance(a, (list, tuple)) else (a, b)
        Ad, Bd = np.array(ca.densify(A)), np.array(ca.densify(B))
        assert np.isfinite(Ad).all()
        scale = max(np.abs(Ad).max(), 1e-12)
        assert np.abs(Ad - Bd).max() <= 1e-10 * scale, f"{name} of {case}"
        assert B.nnz() <= A.nnz()  # no structural entries beyond CasADi's


@pytest.mark.parametrize("lift", [True, False], ids=["lifted", "unlifted"])
@pytest.mark.parametrize("case", list(CASES))
def test_block_derivatives_equal_casadis(case, lift):
    """Lifted, the point Functions read design copies; unlifted, the suspension's read the
    design's derived quantities (nonlinear in it), which the block derivatives cut."""
    problem, scheme, degree = CASES[case]()
    nlp = TranscribedNLP(problem, scheme, degree, lift_designs=lift)
    assert nlp.sites, "the NLP records its mapped model Functions"
    _equal_derivatives(nlp, case)


def test_inputs_nonlinear_in_the_variables_are_cut_and_chained():
    """A mapped Function reading nonlinear functions of the variables, broadcast (a design's
    derived quantity) and per block (sin of a state row), and the glue reading them too:
    the Jacobian and Hessian through the cut equal CasADi's, curvature of the cut included."""
    from codesign_ocp.derivatives import Site, mapped_call

    n = 5
    x_ = ca.SX.sym("x", 2)
    s_ = ca.SX.sym("s", 2)
    r_ = ca.SX.sym("r")
    q_ = ca.SX.sym("q")
    F = ca.Function(
        "F",
        [x_, s_, r_, q_],
        [ca.vertcat(x_[0] * s_[0] + ca.sin(x_[1]) * s_[1] * r_, q_ * x_[0] ** 2 * r_), s_[0] * r_],
    )
    w = ca.MX.sym("w", 2 * n + 2)
    p = ca.MX.sym("p", n)
    X = ca.reshape(w[: 2 * n], 2, n)
    D = w[2 * n :]
    derived = ca.vertcat(ca.exp(D[0]) * D[1], D[1] ** 3 + p[0])  # broadcast to every block
    rows = ca.sin(X[0, :]) * D[0]  # one nonlinear number per block
    sites: list[Site] = []
    y, z = mapped_call(sites, F, n, X, derived, rows, p.T)
    # the glue: linear in the block outputs, nonlinear in the variables (and reads `derived`)
    g = ca.vertcat(ca.vec(y[:, 1:] - y[:, :-1]), ca.sum2(z) + derived[0] ** 2, D[0] ** 2)
    f = ca.sum2(y[0, :]) + D[1] * D[0]
    bd = BlockDerivatives(w, p, f, g, sites)
    assert bd.z.numel() == 2 + n  # the two cut inputs, each once
    quiet = {"ipopt.print_level": 0, "print_time": False}
    nlp = {"x": w, "p": p, "f": f, "g": g}
    ref = ca.nlpsol("ref", "ipopt", nlp, quiet)
    blocks = ca.nlpsol("blocks", "ipopt", nlp, {**quiet, **bd.options()})
    rng = np.random.default_rng(0)
    x = rng.standard_normal(w.numel())
    _equal_at(ref, blocks, x, rng.standard_normal(n), rng.standard_normal(g.numel()), "cut")


def test_a_solve_with_block_derivatives_is_the_same_solve():
    problem = examples.cart_pole(30)
    ref = Solver(TranscribedNLP(problem, "radau", 3), {"derivatives": "casadi"}).solve()
    nlp = TranscribedNLP(examples.cart_pole(30), "radau", 3)
    solver = Solver(nlp, {"derivatives": "blocks"})
    sol = solver.solve()
    assert ref.success and sol.success
    assert solver.derivatives_how.startswith("blocks")
    assert sol.to_dict()["derivatives"] == solver.derivatives_how  # summary.json says it
    assert ref.to_dict()["derivatives"] == "casadi"
    assert sol.iterations == ref.iterations
    assert sol.objective == pytest.approx(ref.objective, rel=1e-9)


@pytest.mark.parametrize("expand", [False, True], ids=["mx", "expanded"])
def test_derived_quantities_take_block_derivatives_and_the_same_path(expand):
    """Unlifted, the suspension's intervals read derived quantities of the design: the
    default (auto) takes block derivatives through the cut, expanded too, and IPOPT takes
    CasADi's own iterations to its optimum."""
    nlp = TranscribedNLP(
        suspension_problem(SuspensionConfig(tf=0.1, rate_hz=100, hold=5)),
        "trapezoidal",
        lift_designs=False,
    )
    quiet = {"print_level": 0, "print_time": False}
    ref = Solver(nlp, {**quiet, "derivatives": "casadi"}, expand=expand).solve()
    sol = Solver(nlp, quiet, expand=expand).solve()
    how = "blocks (virtual machine, expanded)" if expand else "blocks (virtual machine)"
    assert ref.stats["derivatives"] == "casadi" and sol.stats["derivatives"] == how
    assert ref.success and sol.success
    assert sol.iterations == ref.iterations
    assert sol.objective == pytest.approx(ref.objective, rel=1e-9)


def test_a_wrong_derivatives_option_is_exit_2_naming_the_key(capsys):
    bad = ROOT / "problems" / "benchmarks" / "cart_pole.yaml"
    code = main(["check", str(bad), "--set", "solver.derivatives=symbolic"])
    err = capsys.readouterr().err
    assert code == 2
    assert "solver.derivatives" in err and "symbolic" in err
    assert len(err.strip().splitlines()) == 1


def test_the_file_option_reaches_the_solver():
    spec = api.load(ROOT / "problems" / "benchmarks" / "cart_pole.yaml",
                    set={"solver.derivatives": "blocks", "solver.expand": False})  # fmt: skip
    assert spec.solver_options["derivatives"] == "blocks"
    default = api.load(ROOT / "problems" / "benchmarks" / "cart_pole.yaml")
    assert "derivatives" not in default.solver_options  # the Solver's own default: auto
    assert Solver(TranscribedNLP(examples.cart_pole(10), "radau", 3)).derivatives == "auto"


def test_an_objective_nonlinear_in_the_block_outputs_is_refused():
    """The NLP's assembly is linear in the mapped Functions' outputs; an objective that is
    not (here the square of the cart-pole's quadrature) would need terms not formed."""
    nlp = TranscribedNLP(examples.cart_pole(6), "radau", 3)
    bd = BlockDerivatives(nlp.w, nlp.P, nlp.f_obj**2, nlp.g, nlp.sites)
    bd.jac_g()  # the Jacobian's chain rule holds for any glue
    with pytest.raises(Unsupported, match="nonlinear in the block outputs"):
        bd.hess_lag()


@pytest.mark.skipif(shutil.which("gcc") is None, reason="no gcc")
def test_compiled_block_derivatives_equal_casadis(monkeypatch, tmp_path):
    monkeypatch.setenv(compiled.ENV, "1")
    monkeypatch.setenv(compiled.CACHE_ENV, str(tmp_path))
    nlp = TranscribedNLP(examples.cart_pole(8), "radau", 3)
    bd = BlockDerivatives(nlp.w, nlp.P, nlp.f_obj, nlp.g, nlp.sites, compile=True)
    assert bd.how.startswith("compiled")
    quiet = {"ipopt.print_level": 0, "print_time": False}
    ref = ca.nlpsol("ref", "ipopt", nlp.nlp_dict(), quiet)
    fast = ca.nlpsol("fast", "ipopt", nlp.nlp_dict(), {**quiet, **bd.options()})
    x = np.asarray(nlp.initial_guess(), float).ravel() + 0.1
    p = np.asarray(nlp.parameter_vector(), float).ravel()
    lam = np.linspace(-1, 1, nlp.g.numel())
    for name, args in (("nlp_jac_g", [x, p]), ("nlp_hess_l", [x, p, 1.3, lam])):
        a, b = ref.get_function(name)(*args), fast.get_function(name)(*args)
        A, B = (a[-1], b[-1]) if isinstance(a, (list, tuple)) else (a, b)
        assert np.allclose(np.array(ca.densify(A)), np.array(ca.densify(B)), rtol=1e-12, atol=1e-12)


def test_factors_that_are_not_constant_take_the_sparse_products(monkeypatch):
    """`_assemble`'s general path (left and right factors formed at each evaluation, as when
    they depend on parameters) gives the scatter-add's numbers."""
    monkeypatch.setattr(BlockDerivatives, "_constant", lambda self, e: None)
    nlp = TranscribedNLP(_drone(), "radau", 3, lift_designs=True)
    ref, blocks = _both(nlp)
    x = np.asarray(nlp.initial_guess(), float).ravel() * 1.01
    p = np.asarray(nlp.parameter_vector(), float).ravel()
    lam = np.linspace(-1, 1, nlp.g.numel())
    for name, args in (("nlp_jac_g", [x, p]), ("nlp_hess_l", [x, p, 0.8, lam])):
        A = ca.DM(ref.get_function(name)(*args)[-1 if name == "nlp_jac_g" else 0])
        B = ca.DM(blocks.get_function(name)(*args)[-1 if name == "nlp_jac_g" else 0])
        assert float(ca.norm_inf(A - B)) <= 1e-10 * float(ca.norm_inf(A))


def test_the_warm_started_nlpsol_reuses_the_block_derivatives(monkeypatch):
    from codesign_ocp import solver as solver_module

    made = []
    real = solver_module.BlockDerivatives

    def counting(*a, **k):
        made.append(1)
        return real(*a, **k)

    monkeypatch.setattr(solver_module, "BlockDerivatives", counting)
    solver = Solver(TranscribedNLP(examples.cart_pole(6), "radau", 3), {"derivatives": "blocks"})
    solver.function()
    solver.function(warm=True)
    assert len(made) == 1 and solver.derivatives_how == "blocks (virtual machine)"
