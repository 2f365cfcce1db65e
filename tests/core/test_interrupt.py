"""Ctrl-C during IPOPT: the solve stops, what it reached is kept and marked interrupted."""

import os
import signal
import threading

import pytest

from codesign_ocp import examples
from codesign_ocp.nlp import TranscribedNLP
from codesign_ocp.solver import SolveInterrupted, Solver
from codesign_ocp.strategies import run_strategy
from codesign_ocp.strategies.base import STRATEGIES


def interrupted_solution():
    nlp = TranscribedNLP(examples.cart_pole(N=400), "radau", 3)
    solver = Solver(nlp, {"max_iter": 100000, "tol": 1e-30, "acceptable_iter": 0})
    solver.function()  # built before the timer starts
    timer = threading.Timer(0.5, lambda: os.kill(os.getpid(), signal.SIGINT))
    timer.start()
    try:
        with pytest.raises(SolveInterrupted) as stop:
            solver.solve()
    finally:
        timer.cancel()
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
