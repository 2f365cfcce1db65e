"""A design search that finished is kept when the solving process dies before the NLP's first
iterate (issue 10/11: a failed or interrupted solve still writes what it has and says so).

The strategy here is the real continuation strategy with `design_search: hook` on the actuator
problem; its search is instant (b = 1.25, "7 iterations"), and what follows it in the child is
provoked: a SIGSEGV in the NLP's first solve (as in IPOPT's linear solver), Ctrl-C twice (the
child killed at once), a time limit, SIGTERM twice. The child hands each finished stage to the
parent as it ends, so the run folder holds the search's stage, its design (marked as the
search's, not a converged co-design) and a last stage saying that the NLP did not finish and
why; `codesign simulate --design RUN_DIR` and `--set design.b.init=...` restart from it."""

from __future__ import annotations

import os
import signal
import time

import pytest
from cli_helpers import ACTUATOR, grid, one_error_line, summary, temp_leftovers
from test_cli_crash import segfault
from test_cli_interrupts import ctrl_c, stuck

from codesign_ocp.cli import main
from codesign_ocp.report import run_folder as rf
from codesign_ocp.solver import Solver
from codesign_ocp.stopping import STOP
from codesign_ocp.strategies import STRATEGIES, run_strategy

SEARCHED = {"b": 1.25}
REAL_SOLVE = Solver.solve
SEARCH_STAGE = "design search: test"


def searched_then(monkeypatch, nlp_solve, search_waits_for_stop: bool = False) -> None:
    """Register the strategy `searched`: continuation with an instant design search, whose
    NLP solves run `nlp_solve` (in the child, which is forked from this process).
    `search_waits_for_stop`: the search ends when it sees the parent's stop request (a time
    limit passing during the search, as the drone's search ends between two simulations; the
    parent's request, not the child's own deadline, so that the parent has its reason before
    the child goes on)."""

    def search(parameters):
        while search_waits_for_stop and not STOP.shared.value:
            time.sleep(0.01)
        stage = {"stage": SEARCH_STAGE, "status": "done", "success": True, "objective": 4.08}
        return {"design": dict(SEARCHED), "stage": {**stage, "iterations": 7, "simulations": 9}}

    def searched(problem, transcription, solver_options, **_):
        problem.extend(design_search=search)
        return run_strategy(
            "continuation", problem, transcription, solver_options, design_search="hook"
        )

    monkeypatch.setitem(STRATEGIES, "searched", searched)
    monkeypatch.setattr(Solver, "solve", nlp_solve)


def solve(*args: str) -> int:
    return main(["solve", ACTUATOR, *grid(20), "--strategy", "searched", "--quiet", *args])


def assert_search_kept(s: dict, status: str) -> None:
    """The search's stage and design in the summary, then the NLP's, unfinished, `status`."""
    assert s["success"] is False and s["objective"] is None
    assert s["design"] == SEARCHED
    assert s["design_source"].startswith(f"stage {SEARCH_STAGE!r}: the design it found, not a")
    names = [g["stage"] for g in s["stages"]]
    assert names[0] == SEARCH_STAGE and names[-1] == rf.NLP_NOT_FINISHED
    search = s["stages"][0]
    assert search["iterations"] == 7 and search["simulations"] == 9
    assert search["design"] == SEARCHED and search["time_solve_s"] >= 0
    assert s["stages"][-1]["status"].startswith(status) and s["status"].startswith(status)
    assert s["design_bounds"] == {"b": [0.1, 10.0]}


def test_a_crash_after_the_search_keeps_its_stage_and_design(workdir, monkeypatch, capsys):
    searched_then(monkeypatch, segfault)
    assert solve() == 1
    line = one_error_line(capsys.readouterr().err)
    assert "crashed (SIGSEGV: segmentation fault) after" in line
    assert "the stages that finished, IPOPT's log" in line
    run = workdir / "runs" / "actuator_sizing"
    s = summary(run)
    assert s["crashed"] is True and s["interrupted"] is False
    assert_search_kept(s, "the solve's process crashed (SIGSEGV: segmentation fault) after")
    assert (run / rf.IPOPT_LOG).is_file() and (run / "config.resolved.yaml").is_file()
    assert (run / "plots" / "design.png").is_file() and temp_leftovers(workdir) == []


def test_ctrl_c_twice_after_the_search_keeps_it(workdir, monkeypatch):
    """The child does not answer (inside the NLP's first factorization, say) and Ctrl-C comes
    twice: it is killed at once, and the search it had finished is written."""

    def pressed_twice_then_stuck(*_, **__):
        ctrl_c()
        time.sleep(0.5)
        ctrl_c()
        stuck()

    searched_then(monkeypatch, pressed_twice_then_stuck)
    assert solve() == 1
    s = summary(workdir / "runs" / "actuator_sizing")
    assert s["crashed"] is False and s["interrupted"] is True
    assert_search_kept(s, "interrupted")
    assert temp_leftovers(workdir) == []


def test_a_time_limit_keeps_the_search(workdir, monkeypatch):
    """The limit passes during the search, which then ends with its design; the child dies in
    the NLP's first solve (the crash of a child asked to stop counts as its kill)."""
    searched_then(monkeypatch, segfault, search_waits_for_stop=True)
    assert solve("--set", "solver.time_limit_s=1") == 1
    s = summary(workdir / "runs" / "actuator_sizing")
    assert s["interrupted"] is True
    assert_search_kept(s, "time limit (1 s) reached")


def test_sigterm_twice_after_the_search_keeps_it(workdir, monkeypatch):
    def sent_twice_then_stuck(*_, **__):
        os.kill(os.getppid(), signal.SIGTERM)
        time.sleep(0.5)
        os.kill(os.getppid(), signal.SIGTERM)
        stuck()

    searched_then(monkeypatch, sent_twice_then_stuck)
    assert solve() == 143
    assert_search_kept(summary(workdir / "runs" / "actuator_sizing"), "terminated (SIGTERM)")


def test_the_searched_design_restarts_a_simulation_and_a_solve(workdir, monkeypatch, capsys):
    """What docs/cli.md says to do with such a folder: `codesign simulate --design RUN_DIR`
    runs the searched design, and `--set design.b.init=...` starts a solve from it."""
    searched_then(monkeypatch, segfault)
    assert solve() == 1
    run = workdir / "runs" / "actuator_sizing"
    capsys.readouterr()
    assert main(["simulate", ACTUATOR, *grid(20), "--design", str(run), "--out", "sim"]) == 0
    assert summary(workdir / "sim")["design"] == SEARCHED
    monkeypatch.setattr(Solver, "solve", REAL_SOLVE)
    b = summary(run)["design"]["b"]
    assert main(["check", ACTUATOR, "--set", f"design.b.init={b}"]) == 0
    assert main(["solve", ACTUATOR, *grid(20), "--set", f"design.b.init={b}", "--quiet",
                 "--out", "again"]) == 0  # fmt: skip
    assert summary(workdir / "again")["design"]["b"] == pytest.approx(2**0.5, rel=1e-2)


def test_a_stage_without_a_design_is_kept_and_said(workdir, monkeypatch, capsys):
    """Any strategy's finished stages are kept the same way (here one that found no design):
    the folder has them and no design, and the terminal says what happened."""
    from codesign_ocp.strategies.base import running_stages

    def staged_then_pressed_twice(problem, transcription, solver_options, **_):
        running_stages().append({"stage": "warm-up", "status": "done", "success": True,
                                 "objective": None, "iterations": 0})  # fmt: skip
        ctrl_c()
        time.sleep(0.5)
        ctrl_c()
        stuck()

    monkeypatch.setitem(STRATEGIES, "staged", staged_then_pressed_twice)
    assert main(["solve", ACTUATOR, *grid(20), "--strategy", "staged"]) == 1
    out = capsys.readouterr().out
    assert "actuator_sizing: interrupted with staged, before the NLP's first iterate" in out
    s = summary(workdir / "runs" / "actuator_sizing")
    assert s["design"] is None and "design_source" not in s and s["status"] == "interrupted"
    assert [g["stage"] for g in s["stages"]] == ["warm-up", rf.NLP_NOT_FINISHED]
