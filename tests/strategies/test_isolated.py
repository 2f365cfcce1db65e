"""run_isolated, the reusable child-process run of a strategy: results, errors, and use from
a daemonic worker process (a pool's, a study engine's)."""

from __future__ import annotations

import multiprocessing as mp

import pytest

from codesign_ocp import examples
from codesign_ocp.errors import InputError
from codesign_ocp.strategies import STRATEGIES, run_strategy
from codesign_ocp.strategies.isolated import run_isolated

TRANSCRIPTION = {"scheme": "trapezoidal"}


def test_the_result_is_the_in_process_result():
    p = examples.actuator_sizing(N=20)
    here = run_strategy("simultaneous", p, TRANSCRIPTION)
    run = run_isolated("simultaneous", p, TRANSCRIPTION)
    assert not run.killed and run.stopped is None
    assert run.result.success and run.result.objective == pytest.approx(here.objective, rel=1e-12)
    assert run.result.solution.design == pytest.approx(here.solution.design, rel=1e-12)


def test_the_caller_s_own_work_runs_here_while_the_child_solves():
    """`while_solving` (codesign solve: importing matplotlib for the plots) runs once, in this
    process, after the fork, so no thread or state of it is forked into the child."""
    import os

    calls: list[int] = []
    run = run_isolated(
        "simultaneous",
        examples.actuator_sizing(N=20),
        TRANSCRIPTION,
        while_solving=lambda: calls.append(os.getpid()),
    )
    assert run.result.success and calls == [os.getpid()]


def test_errors_of_the_child_are_raised_here(monkeypatch):
    def bad_input(*args, **kw):
        raise InputError("no such thing", file="p.yaml", location="strategy", line=3)

    monkeypatch.setitem(STRATEGIES, "bad_input", bad_input)
    with pytest.raises(InputError) as err:
        run_isolated("bad_input", examples.actuator_sizing(N=5), TRANSCRIPTION)
    assert str(err.value) == "p.yaml:3: strategy: no such thing"  # whole, through pickling


def _in_a_pool_worker(_):
    run = run_isolated(
        "simultaneous", examples.actuator_sizing(N=10), TRANSCRIPTION, {"linear_solver": "spral"}
    )
    return run.result.success


def test_it_runs_inside_a_daemonic_worker():
    """multiprocessing forbids daemonic processes children of its own: the child is a plain
    fork (and so is the probe of the linear solver)."""
    with mp.get_context("fork").Pool(1) as pool:
        assert pool.map(_in_a_pool_worker, [0]) == [True]
