"""Ctrl-C during IPOPT: the solve stops, what it reached is kept and marked interrupted."""

import os
import signal

import casadi as ca
import pytest

from codesign_ocp import examples
from codesign_ocp.nlp import TranscribedNLP
from codesign_ocp.solver import SolveInterrupted, Solver
from codesign_ocp.strategies import run_strategy
from codesign_ocp.strategies.base import STRATEGIES


class CtrlCAtIteration(ca.Callback):
    """An IPOPT iteration callback that sends the process SIGINT at a given iteration, as a
    user pressing Ctrl-C would (deterministic, unlike a timer under load)."""

    def __init__(self, nlp, at: int) -> None:
        ca.Callback.__init__(self)
        self.nx, self.ng, self.at, self.calls = nlp.w.numel(), nlp.g.numel(), at, 0
        self.construct("ctrl_c", {})

    def get_n_in(self):
        return ca.nlpsol_n_out()

    def get_n_out(self):
        return 1

    def get_name_in(self, i):
        return ca.nlpsol_out(i)

    def get_name_out(self, i):
        return "ret"

    def get_sparsity_in(self, i):
        n = ca.nlpsol_out(i)
        if n in ("f",):
            return ca.Sparsity.scalar()
        if n in ("x", "lam_x"):
            return ca.Sparsity.dense(self.nx)
        if n in ("g", "lam_g"):
            return ca.Sparsity.dense(self.ng)
        return ca.Sparsity(0, 0)

    def eval(self, arg):
        self.calls += 1
        if self.calls == self.at:
            os.kill(os.getpid(), signal.SIGINT)
        return [0]


def interrupted_solution():
    nlp = TranscribedNLP(examples.cart_pole(N=100), "radau", 3)
    ctrl_c = CtrlCAtIteration(nlp, at=4)
    solver = Solver(nlp, {"iteration_callback": ctrl_c})
    with pytest.raises(SolveInterrupted) as stop:
        solver.solve()
    return nlp, stop.value.solution


def test_sigint_during_a_solve_keeps_the_point_reached():
    nlp, sol = interrupted_solution()
    assert sol.interrupted and not sol.success
    assert sol.iterations > 0
    assert sol.w.shape == (nlp.w.numel(),)
    assert "swing_up" in sol.scenarios


def test_a_strategy_stopped_by_ctrl_c_returns_what_it_has(monkeypatch):
    _, sol = interrupted_solution()

    def stopped(*args, **kwargs):
        raise SolveInterrupted(sol)

    monkeypatch.setitem(STRATEGIES, "stopped", stopped)
    res = run_strategy("stopped", examples.cart_pole(N=10))
    assert not res.success
    assert res.status.startswith("interrupted")
    assert res.solution is sol
