"""`codesign solve`: the run-folder contract, exit codes 0 / 1 / 2, interrupts, atomic output."""

from __future__ import annotations

import json
import re
import signal

import numpy as np
import pytest
from conftest import temp_leftovers

from codesign_ocp.cli import main
from codesign_ocp.strategies import STRATEGIES

CONTRACT_KEYS = {"problem", "strategy", "status", "success", "objective", "objective_terms",
                 "design", "iterations", "time_build_s", "time_solve_s", "nlp", "versions"}


def summary(folder) -> dict:
    return json.loads((folder / "summary.json").read_text())


def test_solve_writes_the_run_folder(problem_file, workdir, capsys):
    f = problem_file("actuator_sizing", N=10)
    assert main(["solve", str(f)]) == 0
    run = workdir / "runs" / "actuator_sizing"
    s = summary(run)
    assert CONTRACT_KEYS <= set(s)
    assert s["success"] is True and s["status"] == "Solve_Succeeded"
    assert s["strategy"] == "simultaneous"
    assert set(s["objective_terms"]["move"]) == {"energy", "actuator"}
    assert s["design"]["b"] == pytest.approx(2 ** 0.5, rel=0.05)
    assert set(s["nlp"]) == {"n_variables", "n_constraints", "nnz_jacobian", "nnz_hessian"}
    assert set(s["versions"]) == {"codesign_ocp", "casadi", "numpy", "python"}
    log = (run / "ipopt.log").read_text()
    assert "This is Ipopt version" in log and "EXIT: Optimal Solution Found" in log
    hess = int(re.search(r"nonzeros in Lagrangian Hessian\.*:\s*(\d+)", log).group(1))
    assert s["nlp"]["nnz_hessian"] == hess  # counted as IPOPT counts: the lower triangle
    with np.load(run / "trajectories.npz") as z:
        assert list(z["scenarios"]) == ["move"]
        assert z["move/t"].shape == z["move/x"].shape == z["move/u"].shape == (11,)
    header = (run / "move.csv").read_text().splitlines()[0]
    assert header == "time,x,v,u"
    assert "name: actuator_sizing" in (run / "config.resolved.yaml").read_text()
    pngs = {p.name for p in (run / "plots").glob("*.png")}
    assert pngs == {"trajectories_move.png", "design.png", "convergence.png"}
    assert (run / "convergence.csv").read_text().count("\n") == s["iterations"] + 2
    out = capsys.readouterr()
    assert "Solve_Succeeded" in out.out and "b = " in out.out
    assert "iter" in out.err  # progress lines in a log (stderr is not a TTY here)
    assert temp_leftovers(workdir) == []


def test_not_converged_exits_1_with_results(problem_file, workdir, capsys):
    f = problem_file("actuator_sizing", N=10)
    rc = main(["solve", str(f), "--set", "solver.ipopt.max_iter=2", "--out", "r", "--quiet"])
    assert rc == 1
    s = summary(workdir / "r")
    assert s["success"] is False and s["status"] == "Maximum_Iterations_Exceeded"
    worst = s["worst_violations"]
    assert worst and {"group", "component", "scenario", "time", "name"} <= set(worst[0])
    assert worst[0]["group"] == "defects" and worst[0]["scenario"] == "move"
    assert "designs_at_bounds" in s
    assert (workdir / "r" / "trajectories.npz").is_file()
    assert capsys.readouterr().out == ""  # --quiet


def test_quiet_off_names_violations_in_the_terminal(problem_file, capsys):
    f = problem_file("actuator_sizing", N=10)
    assert main(["solve", str(f), "--set", "solver.ipopt.max_iter=2"]) == 1
    out = capsys.readouterr().out
    assert "not successful" in out and "defect of state" in out


def test_designs_at_bounds_are_reported(problem_file, workdir, capsys):
    f = problem_file("actuator_sizing", design_bounds={"b": [0.1, 1.0]})  # b* = 1.41 is outside
    assert main(["solve", str(f)]) == 0
    s = summary(workdir / "runs" / "actuator_sizing")
    assert s["design_bounds"] == {"b": [0.1, 1.0]}
    assert [(d["name"], d["bound"]) for d in s["designs_at_bounds"]] == [("b", "upper")]
    assert "b = 1 at its upper bound" in capsys.readouterr().out


@pytest.mark.parametrize("args", [
    ["solve", "missing.yaml"],
    ["solve", "{f}", "--set", "solver.nonsense=3"],
    ["solve", "{f}", "--set", "no_equals_sign"],
    ["solve", "{f}", "--strategy", "no_such_strategy"],
    ["solve", "{f}", "--set", "transcription.scheme=no_such_scheme"],  # fails in the build
])
def test_bad_input_exits_2_with_one_line(args, problem_file, workdir, capsys):
    f = problem_file("actuator_sizing")
    rc = main([a.format(f=f) for a in args])
    assert rc == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err
    assert not (workdir / "runs").exists()
    assert temp_leftovers(workdir) == []


def test_argument_errors_exit_2(capsys):
    assert main(["solve"]) == 2
    assert main(["frobnicate"]) == 2
    assert main(["solve", "x.yaml", "--bogus"]) == 2
    assert "usage" in capsys.readouterr().err


def test_refuses_to_replace_a_foreign_folder(problem_file, workdir, capsys):
    f = problem_file("actuator_sizing")
    (workdir / "mine").mkdir()
    (workdir / "mine" / "notes.txt").write_text("keep me")
    assert main(["solve", str(f), "--out", "mine", "--quiet"]) == 2
    assert (workdir / "mine" / "notes.txt").read_text() == "keep me"
    assert sorted(p.name for p in (workdir / "mine").iterdir()) == ["notes.txt"]
    assert "not a codesign output folder" in capsys.readouterr().err


def test_rerun_replaces_the_folder_whole(problem_file, workdir):
    f = problem_file("actuator_sizing")
    assert main(["solve", str(f), "--quiet"]) == 0
    run = workdir / "runs" / "actuator_sizing"
    (run / "stale.txt").write_text("from before")
    assert main(["solve", str(f), "--quiet", "--set", "N=12"]) == 0
    assert not (run / "stale.txt").exists()
    with np.load(run / "trajectories.npz") as z:
        assert z["move/t"].shape == (13,)
    assert [p.name for p in (workdir / "runs").iterdir()] == ["actuator_sizing"]
    assert temp_leftovers(workdir) == []


def test_default_out_is_the_files_output_dir(problem_file, workdir):
    f = problem_file("actuator_sizing", output={"dir": "elsewhere/act"})
    assert main(["solve", str(f), "--quiet"]) == 0
    assert (workdir / "elsewhere" / "act" / "summary.json").is_file()


def _interrupting(after_result: bool):
    """A strategy that gets Ctrl-C; like CasADi inside IPOPT it may swallow it and go on."""

    def strategy(problem, transcription, solver_options, **kw):
        try:
            signal.raise_signal(signal.SIGINT)
        except KeyboardInterrupt:
            if not after_result:
                raise
        return STRATEGIES["simultaneous"](problem, transcription, solver_options, **kw)

    return strategy


def test_ctrl_c_in_ipopt_still_writes_marked_results(problem_file, workdir, monkeypatch):
    monkeypatch.setitem(STRATEGIES, "interrupted", _interrupting(after_result=True))
    f = problem_file("actuator_sizing")
    assert main(["solve", str(f), "--strategy", "interrupted", "--quiet"]) == 1
    s = summary(workdir / "runs" / "actuator_sizing")
    assert s["interrupted"] is True and s["success"] is False
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler


def test_ctrl_c_before_a_result_writes_nothing(problem_file, workdir, monkeypatch, capsys):
    monkeypatch.setitem(STRATEGIES, "interrupted", _interrupting(after_result=False))
    f = problem_file("actuator_sizing")
    assert main(["solve", str(f), "--strategy", "interrupted", "--quiet"]) == 1
    assert not (workdir / "runs").exists() and temp_leftovers(workdir) == []
    assert "interrupted" in capsys.readouterr().err


def test_a_bug_shows_its_traceback_and_exits_3(problem_file, workdir, monkeypatch, capsys):
    def broken(*args, **kw):
        raise ZeroDivisionError("oops")

    monkeypatch.setitem(STRATEGIES, "broken", broken)
    f = problem_file("actuator_sizing")
    assert main(["solve", str(f), "--strategy", "broken", "--quiet"]) == 3
    err = capsys.readouterr().err
    assert "Traceback" in err and "ZeroDivisionError: oops" in err
    assert not (workdir / "runs").exists()
