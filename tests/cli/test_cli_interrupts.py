"""Ctrl-C, SIGTERM and time limits during `codesign solve`: the solve stops within a couple of
seconds wherever it is (between IPOPT iterations, or inside a call that does not return), the
point reached is written and marked, a converged result is kept, and nothing is left behind.

The solves run in a child process (strategies.isolated). A strategy registered here runs in
that child (it is forked from the test process); `os.kill(os.getppid(), SIGINT)` there is the
user pressing Ctrl-C at a known moment, so the tests do not depend on timing."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import casadi as ca
import pytest
from cli_helpers import CART_POLE, grid, one_error_line, summary, temp_leftovers

from codesign_ocp.cli import main
from codesign_ocp.nlp import TranscribedNLP
from codesign_ocp.report import run_folder as rf
from codesign_ocp.solver import Solver
from codesign_ocp.strategies import STRATEGIES, run_strategy
from codesign_ocp.strategies.base import StrategyResult

#: IPOPT options that never converge: without a stop the solve runs on (max_iter is a guard)
ENDLESS = [
    a
    for o in ("tol=1e-30", "acceptable_tol=1e-30", "acceptable_iter=1000000", "max_iter=200000")
    for a in ("--set", f"solver.ipopt.{o}")
]


class AtIteration(ca.Callback):
    """An IPOPT iteration callback that runs `action(objective)` at iteration `at` (0 is the
    start)."""

    def __init__(self, nlp: TranscribedNLP, at: int, action) -> None:
        ca.Callback.__init__(self)
        self.nx, self.ng, self.n_p = nlp.w.numel(), nlp.g.numel(), nlp.P.numel()
        self.at, self.action, self.iteration = at, action, -1
        self.construct("at_iteration", {})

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
        sizes = {"f": 1, "x": self.nx, "lam_x": self.nx, "g": self.ng, "lam_g": self.ng}
        sizes["lam_p"] = self.n_p
        return ca.Sparsity.dense(sizes[n]) if n in sizes else ca.Sparsity(0, 0)

    def eval(self, arg):
        self.iteration += 1
        if self.iteration == self.at:
            self.action(float(arg[1]))
        return [0]


def ctrl_c(*_) -> None:
    """Ctrl-C as the parent (the codesign command) receives it."""
    os.kill(os.getppid(), signal.SIGINT)


def stuck(*_) -> None:
    """A call that does not return (a factorization that takes hours, say)."""
    time.sleep(600)


def strategy_with(action, at: int):
    """A strategy: the problem solved in one NLP, `action` run at IPOPT iteration `at`."""

    def run(problem, transcription, solver_options, **_):
        nlp = TranscribedNLP(problem, **transcription)
        opts = {**solver_options, "iteration_callback": AtIteration(nlp, at, action)}
        opts.pop("expand", None)
        sol = Solver(nlp, opts).solve()
        return StrategyResult("test", sol, sol.success, sol.status, sol.iterations, 0.0, [])

    return run


def solve(*args: str) -> int:
    return main(["solve", CART_POLE, *grid(60), "--quiet", *args])


def test_ctrl_c_between_iterations_writes_the_point_reached_marked(workdir, monkeypatch):
    monkeypatch.setitem(STRATEGIES, "ctrl_c", strategy_with(ctrl_c, at=3))
    assert solve(*ENDLESS, "--strategy", "ctrl_c") == 1
    run = workdir / "runs" / "cart_pole"
    s = summary(run)
    assert s["interrupted"] is True and s["success"] is False
    assert s["status"] == "interrupted"
    conv = rf.read_convergence(run)
    assert conv and conv[-1].iter == s["iterations"] >= 3
    assert (run / "trajectories.npz").is_file() and temp_leftovers(workdir) == []


def test_ctrl_c_inside_a_call_that_does_not_return_stops_it(workdir, monkeypatch):
    """The child does not answer (it is inside one long call): it is killed, and the result is
    its last IPOPT iterate, which it had copied into shared memory."""

    seen = workdir / "objective_at_iteration_4"

    def pressed_then_stuck(objective):
        seen.write_text(repr(objective))
        ctrl_c()
        stuck()

    monkeypatch.setitem(STRATEGIES, "stuck", strategy_with(pressed_then_stuck, at=4))
    assert solve(*ENDLESS, "--strategy", "stuck") == 1
    run = workdir / "runs" / "cart_pole"
    s = summary(run)
    assert s["interrupted"] is True and s["status"] == "interrupted"
    assert s["iterations"] == 4
    assert s["objective"] == pytest.approx(float(seen.read_text()), rel=1e-9)  # the point reached
    conv = rf.read_convergence(run)  # from the log the child wrote (IPOPT prints iteration 4
    assert [it.iter for it in conv] == [0, 1, 2, 3]  # after its callback returns)
    assert temp_leftovers(workdir) == []


def test_ctrl_c_before_a_result_writes_nothing(workdir, monkeypatch, capsys):
    """Before any IPOPT iterate the child is given time to wind up; pressed twice, it goes."""

    def pressed_then_stuck(*args, **kw):
        ctrl_c()
        time.sleep(0.5)
        ctrl_c()
        stuck()

    monkeypatch.setitem(STRATEGIES, "stuck", pressed_then_stuck)
    assert solve("--strategy", "stuck") == 1
    assert not (workdir / "runs").exists() and temp_leftovers(workdir) == []
    assert "interrupted before there was a result" in one_error_line(capsys.readouterr().err)
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler


def test_a_child_without_an_iterate_is_given_time_to_send_its_result(workdir, monkeypatch):
    """A time limit inside a step that sees no stop request and has no IPOPT iterate yet (a
    design search's last simulation, say): the child is not killed after the 1.5 s grace, and
    what it sends is written."""

    def slow_then_solved(problem, transcription, solver_options, **options):
        ctrl_c()
        time.sleep(3.0)  # longer than GRACE_S, shorter than WIND_UP_S
        return run_strategy("simultaneous", problem, transcription, solver_options)

    monkeypatch.setitem(STRATEGIES, "slow", slow_then_solved)
    assert solve("--strategy", "slow") == 1
    s = summary(workdir / "runs" / "cart_pole")
    assert s["interrupted"] is True and s["status"] == "interrupted"


def test_ctrl_c_after_the_last_iteration_keeps_the_converged_result(workdir, monkeypatch):
    def converged_then_pressed(problem, transcription, solver_options, **options):
        res = run_strategy("simultaneous", problem, transcription, solver_options)
        ctrl_c()
        return res

    monkeypatch.setitem(STRATEGIES, "late", converged_then_pressed)
    assert solve("--strategy", "late") == 0
    s = summary(workdir / "runs" / "cart_pole")
    assert s["success"] is True and s["interrupted"] is False
    assert s["status"] == "Solve_Succeeded"


#: long enough for the set-up and a first iterate on a loaded 2-core machine (1 s was not,
#: at load 5): the limit counts from before the NLP is built
LIMIT_S = 5


def test_time_limit_ends_a_solve_that_does_not_converge(workdir):
    assert solve(*ENDLESS, "--set", f"solver.time_limit_s={LIMIT_S}") == 1
    run = workdir / "runs" / "cart_pole"
    s = summary(run)
    assert s["status"] == f"time limit ({LIMIT_S} s) reached"
    assert s["interrupted"] is True and s["success"] is False
    assert s["iterations"] > 0 and (run / "trajectories.npz").is_file()


def test_time_limit_ends_a_solve_stuck_inside_a_call(workdir, monkeypatch):
    monkeypatch.setitem(STRATEGIES, "stuck", strategy_with(stuck, at=2))
    limit = ["--set", f"solver.time_limit_s={LIMIT_S}"]
    assert solve(*ENDLESS, *limit, "--strategy", "stuck") == 1
    s = summary(workdir / "runs" / "cart_pole")
    assert s["status"] == f"time limit ({LIMIT_S} s) reached" and s["iterations"] == 2
    assert temp_leftovers(workdir) == []


def test_ipopt_max_wall_time_ends_a_solve_with_its_point(workdir):
    assert solve(*ENDLESS, "--set", "solver.ipopt.max_wall_time=2") == 1
    s = summary(workdir / "runs" / "cart_pole")
    assert s["status"] == "Maximum_WallTime_Exceeded" and s["iterations"] > 0


def _run_and_signal(workdir, sig: int) -> subprocess.CompletedProcess:
    """`codesign solve` in its own process, sent `sig` once IPOPT shows its first iterate."""
    cmd = [sys.executable, "-m", "codesign_ocp.cli", "solve", CART_POLE, *grid(100), *ENDLESS]
    with subprocess.Popen(
        cmd, cwd=workdir, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    ) as proc:
        try:
            for line in proc.stderr:  # the progress line shows IPOPT's first iterate
                if line.startswith("iter"):
                    proc.send_signal(sig)
                    break
            out, err = proc.communicate(timeout=600)  # a guard against a hang only
        finally:
            proc.kill()
    return subprocess.CompletedProcess(cmd, proc.returncode, out, err)


def test_ctrl_c_in_a_codesign_process_writes_the_point_reached_marked(workdir):
    done = _run_and_signal(workdir, signal.SIGINT)
    assert done.returncode == 1, done.stderr
    run = workdir / "runs" / "cart_pole"
    s = summary(run)
    assert s["interrupted"] is True and s["success"] is False and s["status"] == "interrupted"
    assert (run / "convergence.csv").read_text().count("\n") >= 2  # a header and iterate 0
    assert (run / "trajectories.npz").is_file() and (run / "ipopt.log").is_file()
    assert "cart_pole: interrupted with simultaneous" in done.stdout
    assert temp_leftovers(workdir) == []


def test_sigterm_writes_the_point_reached_marked(workdir):
    """A job scheduler's wall time (SIGTERM, then SIGKILL after a grace period) ends the solve
    like Ctrl-C: the point reached is written, marked, and the exit code says SIGTERM."""
    done = _run_and_signal(workdir, signal.SIGTERM)
    assert done.returncode == 143, done.stderr
    run = workdir / "runs" / "cart_pole"
    s = summary(run)
    assert s["interrupted"] is True and s["success"] is False
    assert s["status"] == "terminated (SIGTERM)"
    assert (run / "trajectories.npz").is_file() and temp_leftovers(workdir) == []


def test_sigterm_to_the_solving_process_alone_stops_it_with_its_point(workdir, monkeypatch):
    def terminated(*_):
        os.kill(os.getpid(), signal.SIGTERM)  # the child: the process that runs IPOPT

    monkeypatch.setitem(STRATEGIES, "term", strategy_with(terminated, at=3))
    assert solve(*ENDLESS, "--strategy", "term") == 143
    s = summary(workdir / "runs" / "cart_pole")
    assert s["status"] == "terminated (SIGTERM)" and s["iterations"] >= 3
    assert signal.getsignal(signal.SIGTERM) is signal.SIG_DFL


def test_sigterm_before_a_result_writes_nothing(workdir, monkeypatch, capsys):
    def sent_then_stuck(*args, **kw):
        os.kill(os.getppid(), signal.SIGTERM)
        time.sleep(0.5)
        os.kill(os.getppid(), signal.SIGTERM)
        stuck()

    monkeypatch.setitem(STRATEGIES, "stuck", sent_then_stuck)
    assert solve("--strategy", "stuck") == 143
    assert not (workdir / "runs").exists() and temp_leftovers(workdir) == []
    assert "terminated" in one_error_line(capsys.readouterr().err)
