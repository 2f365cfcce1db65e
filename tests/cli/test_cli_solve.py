"""`codesign solve` on real problem files: the run-folder contract, exit codes 0 / 1 / 2 / 3,
bad input, interrupts, atomic output, progress and --quiet."""

from __future__ import annotations

import re

import numpy as np
import pytest
from cli_helpers import (
    ACTUATOR,
    PROBLEMS,
    grid,
    one_error_line,
    run_cli,
    summary,
    temp_leftovers,
    write,
)

from codesign_ocp import atomic
from codesign_ocp.cli import main
from codesign_ocp.report import run_folder as rf
from codesign_ocp.strategies import STRATEGIES

CONTRACT_KEYS = {
    "problem",
    "strategy",
    "status",
    "success",
    "objective",
    "objective_terms",
    "design",
    "iterations",
    "time_build_s",
    "time_solve_s",
    "nlp",
    "versions",
}
#: the actuator co-design with a weak actuator: |b u| <= 0.2 cannot move 1 m in 1 s
INFEASIBLE = """\
name: weak_actuator
description: cannot reach x = 1 in time
states: {x: {}, v: {}}
controls: {u: {lb: -1, ub: 1}}
design: {b: {lb: 0.1, ub: 0.2}}
dynamics: {x: v, v: b*u}
cost: {lagrange: [{name: energy, expr: u^2}]}
scenarios: [{name: move, tf: 1.0, N: 10, initial: {x: 0, v: 0}, final: {x: 1, v: 0}}]
"""


def test_solve_writes_the_run_folder(workdir, capsys):
    argv = ["solve", ACTUATOR, *grid(10)]
    assert main(argv) == 0
    run = workdir / "runs" / "actuator_sizing"
    s = summary(run)
    assert CONTRACT_KEYS <= set(s)
    assert s["success"] is True and s["status"] == "Solve_Succeeded"
    assert s["strategy"] == "simultaneous" and s["problem"] == "actuator_sizing"
    assert s["file"] == ACTUATOR and s["command"] == argv
    assert set(s["objective_terms"]["move"]) == {"energy", "actuator"}
    assert s["objective"] == pytest.approx(12.0, rel=0.05)  # the file's reference value
    assert s["design"]["b"] == pytest.approx(2**0.5, rel=0.05)
    assert set(s["nlp"]) == {"n_variables", "n_constraints", "nnz_jacobian", "nnz_hessian"}
    assert set(s["versions"]) == {"codesign_ocp", "casadi", "numpy", "python"}
    log = (run / "ipopt.log").read_text()
    assert "This is Ipopt version" in log and "EXIT: Optimal Solution Found" in log
    hess = int(re.search(r"nonzeros in Lagrangian Hessian\.*:\s*(\d+)", log).group(1))
    assert s["nlp"]["nnz_hessian"] == hess  # counted as IPOPT counts: the lower triangle
    with np.load(run / "trajectories.npz") as z:
        assert list(z["scenarios"]) == ["move"]
        assert z["move/t"].shape == z["move/x"].shape == z["move/u"].shape == (11,)
    assert (run / "move.csv").read_text().splitlines()[0] == "time,x,v,u"
    config = (run / "config.resolved.yaml").read_text()
    assert config.startswith("# resolved by: codesign solve ")
    assert "name: actuator_sizing" in config and "N: 10" in config
    pngs = {p.name for p in (run / "plots").glob("*.png")}
    assert pngs == {"trajectories_move.png", "design.png", "convergence.png"}
    assert (run / "convergence.csv").read_text().count("\n") == s["iterations"] + 2
    out = capsys.readouterr()
    assert "Solve_Succeeded" in out.out and "b = " in out.out and "objective" in out.out
    assert "This is Ipopt" not in out.out  # IPOPT's output goes to ipopt.log
    assert re.search(r"^iter +0 ", out.err, re.M)  # progress lines (stderr is not a TTY here)
    assert temp_leftovers(workdir) == []


def test_the_summary_counts_come_from_the_solving_child(workdir, monkeypatch):
    """The solve runs in a child; its IPOPT set-up's nonzeros come back with the result, so
    the command does not form the Hessian's pattern again (2.3 s on thesis.yaml)."""

    def formed(*a, **k):
        raise AssertionError("the Hessian pattern was formed again")

    monkeypatch.setattr("codesign_ocp.report.sparsity.hessian_pattern", formed)
    assert main(["solve", ACTUATOR, *grid(10)]) == 0
    run = workdir / "runs" / "actuator_sizing"
    log = (run / "ipopt.log").read_text()
    hess = int(re.search(r"nonzeros in Lagrangian Hessian\.*:\s*(\d+)", log).group(1))
    assert summary(run)["nlp"]["nnz_hessian"] == hess


def test_sequential_strategy_on_the_suspension_problem(workdir):
    """`codesign solve problems/suspension/short.yaml --strategy sequential`, as typed."""
    (workdir / "problems").symlink_to(PROBLEMS, target_is_directory=True)
    r = run_cli("solve", "problems/suspension/short.yaml", "--strategy", "sequential", cwd=workdir)
    assert r.returncode == 0, r.stderr
    s = summary(workdir / "runs" / "suspension_short")  # the file's output.dir
    assert s["success"] is True and s["strategy"] == "sequential"
    assert s["file"] == "problems/suspension/short.yaml"
    assert len(s["stages"]) == 2 and all(g["success"] for g in s["stages"])
    assert set(s["objective_terms"]) == {"ramp", "rough"}
    assert "stages" in r.stdout and "solve 2 iter" in r.stderr  # two IPOPT runs


def test_not_converged_exits_1_with_results(workdir, capsys):
    rc = main(
        ["solve", ACTUATOR, *grid(10), "--set", "solver.ipopt.max_iter=2", "--out", "r", "--quiet"]
    )
    assert rc == 1
    s = summary(workdir / "r")
    assert s["success"] is False and s["status"] == "Maximum_Iterations_Exceeded"
    worst = s["worst_violations"]
    assert worst and {"group", "component", "scenario", "time", "name"} <= set(worst[0])
    assert worst[0]["group"] == "defects" and worst[0]["scenario"] == "move"
    assert "designs_at_bounds" in s
    assert (workdir / "r" / "trajectories.npz").is_file()
    out = capsys.readouterr()
    assert out.out == ""  # --quiet: no summary
    assert "iter" not in out.err  # and no progress lines


def test_quiet_off_names_violations_in_the_terminal(capsys):
    assert main(["solve", ACTUATOR, *grid(10), "--set", "solver.ipopt.max_iter=2"]) == 1
    out = capsys.readouterr().out
    assert "not successful" in out and "defect of state" in out


def test_infeasible_file_exits_1_with_results(workdir, capsys):
    f = write(workdir, "weak.yaml", INFEASIBLE)
    assert main(["solve", str(f)]) == 1
    s = summary(workdir / "runs" / "weak_actuator")
    assert s["success"] is False and s["status"] == "Infeasible_Problem_Detected"
    assert s["worst_violations"][0]["group"] == "defects"
    assert s["worst_violations"][0]["violation"] > 1e-2
    assert [(d["name"], d["bound"]) for d in s["designs_at_bounds"]] == [("b", "upper")]
    out = capsys.readouterr().out
    assert "largest constraint violations" in out and "b = 0.2 at its upper bound" in out


def test_designs_at_bounds_are_reported(workdir, capsys):
    # b* = 1.41 is above the new upper bound
    assert main(["solve", ACTUATOR, *grid(10), "--set", "design.b.ub=1.0"]) == 0
    s = summary(workdir / "runs" / "actuator_sizing")
    assert s["design_bounds"] == {"b": [0.1, 1.0]}
    assert [(d["name"], d["bound"]) for d in s["designs_at_bounds"]] == [("b", "upper")]
    assert "b = 1 at its upper bound" in capsys.readouterr().out


BAD_FILES = {
    "empty.yaml": ("", "the file is empty"),
    "syntax.yaml": ("name: [a\n", "YAML syntax error"),
    "twice.yaml": ("name: a\nname: b\n", ":2: name: duplicate key 'name'"),
    "typo.yaml": (
        INFEASIBLE.replace("states:", "statez:"),
        ":3: statez: unknown key 'statez'; did you mean 'states'?",
    ),
    "function.yaml": (
        INFEASIBLE.replace("v: b*u}", "v: sinh(u)}"),
        "dynamics.v: in 'sinh(u)': function 'sinh' is not allowed",
    ),
    "model.yaml": ("model: suspensoin\n", "did you mean 'suspension'?"),
    # loads, but the guess of x is not finite between its two table points: found in the build
    "guess.yaml": (
        INFEASIBLE.replace(
            "final: {x: 1, v: 0}",
            "final: {x: 1, v: 0}, guess: {x: {t: [0, 1], values: [-1e308, 1e308]}}",
        ),
        "gives non-finite values",
    ),
}


BAD_INPUT = {
    "missing_file": (["solve", "missing.yaml"], "missing.yaml: file not found"),
    "unknown_key": (
        ["solve", ACTUATOR, "--set", "solver.nonsense=3"],
        "--set solver.nonsense: unknown key",
    ),
    "no_equals_sign": (["solve", ACTUATOR, "--set", "no_equals_sign"], "expected KEY.PATH=VALUE"),
    "index": (["solve", ACTUATOR, "--set", "scenarios.3.N=10"], "index 3 is out of range"),
    "strategy_option": (
        ["solve", ACTUATOR, "--strategy", "no_such_strategy"],
        "--strategy: unknown strategy",
    ),
    "strategy_key": (
        ["solve", ACTUATOR, "--set", "strategy=no_such_strategy"],
        "--set strategy: unknown strategy",
    ),
    "scheme": (
        ["solve", ACTUATOR, "--set", "transcription.scheme=no_such_scheme"],
        "unknown transcription scheme 'no_such_scheme'",
    ),
    "bounds": (
        ["solve", ACTUATOR, "--set", "design.b.lb=20"],
        "lower bound 20 is above upper bound 10",
    ),
    **{
        name.removesuffix(".yaml") + "_file": (["solve", name], message)
        for name, (_, message) in BAD_FILES.items()
    },
}


@pytest.mark.parametrize(("args", "message"), BAD_INPUT.values(), ids=BAD_INPUT.keys())
def test_bad_input_exits_2_with_one_line(args, message, workdir, capsys):
    for name, (text, _) in BAD_FILES.items():
        write(workdir, name, text)
    assert main(args) == 2
    line = one_error_line(capsys.readouterr().err)
    assert line.startswith(args[1]) and message in line
    assert not (workdir / "runs").exists()
    assert temp_leftovers(workdir) == []


@pytest.mark.parametrize("command", ["solve", "check", "sparsity", "simulate"])
def test_a_wrongly_typed_set_exits_2_naming_it(command, workdir, capsys):
    assert main([command, ACTUATOR, "--set", "scenarios.0.N=abc"]) == 2
    line = one_error_line(capsys.readouterr().err)
    assert line == f"{ACTUATOR}: --set scenarios.0.N: must be a positive integer, got 'abc'"
    assert not (workdir / "runs").exists()


@pytest.mark.parametrize("option", ["solver.ipopt.max_iter=abc", "solver.ipopt.no_such_opt=1"])
def test_a_bad_ipopt_option_exits_2(option, workdir, capsys):
    rc = main(["solve", ACTUATOR, *grid(10), "--set", option, "--quiet"])
    err = capsys.readouterr().err
    assert not (workdir / "runs").exists()
    assert rc == 2
    assert option.split("=")[0] in one_error_line(err)


def test_argument_errors_exit_2(capsys):
    assert main(["solve"]) == 2
    assert main(["frobnicate"]) == 2
    assert main(["solve", ACTUATOR, "--bogus"]) == 2
    assert "usage" in capsys.readouterr().err


def test_refuses_to_replace_a_foreign_folder(workdir, capsys):
    (workdir / "mine").mkdir()
    (workdir / "mine" / "notes.txt").write_text("keep me")
    assert main(["solve", ACTUATOR, *grid(10), "--out", "mine", "--quiet"]) == 2
    assert (workdir / "mine" / "notes.txt").read_text() == "keep me"
    assert sorted(p.name for p in (workdir / "mine").iterdir()) == ["notes.txt"]
    assert "not a codesign output folder" in one_error_line(capsys.readouterr().err)


def test_rerun_replaces_the_folder_whole(workdir):
    assert main(["solve", ACTUATOR, *grid(10), "--quiet"]) == 0
    run = workdir / "runs" / "actuator_sizing"
    (run / "stale.txt").write_text("from before")
    assert main(["solve", ACTUATOR, *grid(12), "--quiet"]) == 0
    assert not (run / "stale.txt").exists()
    with np.load(run / "trajectories.npz") as z:
        assert z["move/t"].shape == (13,)
    assert [p.name for p in (workdir / "runs").iterdir()] == ["actuator_sizing"]
    assert temp_leftovers(workdir) == []


def test_a_failed_write_leaves_the_previous_run_whole(workdir, monkeypatch):
    assert main(["solve", ACTUATOR, *grid(10), "--quiet"]) == 0
    run = workdir / "runs" / "actuator_sizing"
    before = {p.relative_to(run): p.read_bytes() for p in run.rglob("*") if p.is_file()}

    def disk_full(folder, iterates):  # half a file written, then the disk is full
        with atomic.open_atomic(folder / rf.CONVERGENCE) as fh:
            fh.write("solve,iter\n")
            raise OSError(28, "No space left on device")

    monkeypatch.setattr(rf, "write_convergence", disk_full)
    assert main(["solve", ACTUATOR, *grid(12), "--quiet"]) == 3  # neither bad input nor a status
    after = {p.relative_to(run): p.read_bytes() for p in run.rglob("*") if p.is_file()}
    assert after == before
    assert [p.name for p in (workdir / "runs").iterdir()] == ["actuator_sizing"]
    assert temp_leftovers(workdir) == []


def test_output_folder_from_the_file_name_and_out(workdir):
    assert main(["solve", ACTUATOR, *grid(8), "--quiet", "--set", "output.dir=elsewhere/act"]) == 0
    assert summary(workdir / "elsewhere" / "act")["success"] is True
    assert main(["solve", ACTUATOR, *grid(8), "--quiet", "--set", "name=renamed"]) == 0
    assert summary(workdir / "runs" / "renamed")["problem"] == "renamed"
    assert (
        main(
            [
                "solve",
                ACTUATOR,
                *grid(8),
                "--quiet",
                "--set",
                "output.dir=elsewhere/act",
                "--out",
                "given",
            ]
        )
        == 0
    )
    assert (workdir / "given" / "summary.json").is_file()
    assert sorted(p.name for p in (workdir / "elsewhere").iterdir()) == ["act"]


# ---- bugs (Ctrl-C, SIGTERM and time limits: test_cli_interrupts.py) ----------------------
def test_a_bug_shows_its_traceback_and_exits_3(workdir, monkeypatch, capsys):
    def broken(*args, **kw):
        raise ZeroDivisionError("oops")

    monkeypatch.setitem(STRATEGIES, "broken", broken)
    assert main(["solve", ACTUATOR, *grid(10), "--strategy", "broken", "--quiet"]) == 3
    err = capsys.readouterr().err
    assert "Traceback" in err and "ZeroDivisionError: oops" in err and "internal error" in err
    assert not (workdir / "runs").exists() and temp_leftovers(workdir) == []
