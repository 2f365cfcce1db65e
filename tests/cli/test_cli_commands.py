"""check, simulate, plot, list and --version on real problem files; the CLI as a subprocess."""

from __future__ import annotations

import re

import pytest
from cli_helpers import (
    ACTUATOR,
    BENCH,
    SHIPPED,
    check_sizes,
    grid,
    one_error_line,
    run_cli,
    summary,
    temp_leftovers,
    write,
)

from codesign_ocp.cli import main


def test_version(capsys):
    assert main(["--version"]) == 0
    assert capsys.readouterr().out.startswith("codesign 0.1")


def test_check_prints_sizes(workdir, capsys):
    assert main(["check", ACTUATOR, *grid(10)]) == 0
    out = capsys.readouterr().out
    assert out.startswith(f"{ACTUATOR}: actuator_sizing is valid")
    for word in (
        "variables",
        "constraints",
        "nnz",
        "Jacobian",
        "Hessian",
        "Radau(degree=3)",
        "move (N = 10)",
        "1 design variables",
    ):
        assert word in out
    assert list(workdir.iterdir()) == []  # check writes nothing


#: shipped files checked on a coarser grid: the NLPs over both flights (55 k and 106 k
#: variables) take a minute to build; N = 30 and long_N = 100 keep both flights
COARSE_FLIGHTS = ["--set", "model.options.nlp.N=30", "--set", "model.options.nlp.long_N=100"]
CHECK_SETS = {"above_ground.yaml": COARSE_FLIGHTS, "two_drones.yaml": COARSE_FLIGHTS}


@pytest.mark.parametrize("path", SHIPPED, ids=[f"{p.parent.name}/{p.stem}" for p in SHIPPED])
def test_shipped_problems_check(path, capsys):
    assert main(["check", str(path), *CHECK_SETS.get(path.name, [])]) == 0
    out = capsys.readouterr().out
    assert "is valid" in out and check_sizes(out)["n_variables"] > 0


def test_the_resolved_configuration_is_a_problem_file(workdir, capsys):
    assert main(["solve", ACTUATOR, *grid(10), "--quiet"]) == 0
    run = workdir / "runs" / "actuator_sizing"
    assert main(["check", str(run / "config.resolved.yaml")]) == 0
    assert check_sizes(capsys.readouterr().out) == summary(run)["nlp"]
    assert main(["solve", str(run / "config.resolved.yaml"), "--out", "again", "--quiet"]) == 0
    assert summary(workdir / "again")["objective"] == pytest.approx(
        summary(run)["objective"], rel=1e-9
    )


def test_simulate_writes_trajectories(workdir, capsys):
    assert main(["simulate", ACTUATOR, *grid(10)]) == 0
    out = workdir / "runs" / "actuator_sizing-simulation"
    s = summary(out)
    assert s["design"] == {"b": 1.0} and "move" in s["objective_terms"]
    assert s["objective_terms"]["move"]["actuator"] == pytest.approx(3.0)  # c b^2, u = 0
    assert (out / "move.csv").read_text().startswith("time,x,v,u")
    assert (out / "plots" / "trajectories_move.png").is_file()
    text = capsys.readouterr().out
    assert "scenario move: cost 3" in text
    # u = 0 leaves the cart at rest: its cost is reported beside what the trajectory violates
    assert s["feasible"] is False
    worst = s["violations"]["move"][0]
    assert worst["name"] == "final value of state x (0, not 1)" and worst["violation"] == 1.0
    assert "1.000e+00  final value of state x (0, not 1) at t = 1 s" in text
    assert temp_leftovers(workdir) == []


def test_simulate_starts_from_a_scenario_guess_of_the_design(workdir):
    assert main(["simulate", ACTUATOR, *grid(10), "--set", "scenarios.0.guess.b=2"]) == 0
    s = summary(workdir / "runs" / "actuator_sizing-simulation")
    assert s["design"] == {"b": 2.0}
    assert s["objective_terms"]["move"]["actuator"] == pytest.approx(12.0)  # c b^2 at b = 2


def test_simulate_reports_bound_and_path_violations(workdir, capsys):
    """A cart-pole push held at 20 N runs past the track's end (|q1| <= 2) and breaks a path
    constraint; both are named with where they happen."""
    path = write(
        workdir,
        "push.yaml",
        (BENCH / "cart_pole.yaml").read_text()
        + "\nconstraints:\n  path: [{name: speed, expr: dq1, ub: 5}]\n",
    )
    assert main(["simulate", str(path), "--set", "controls.F.init=20"]) == 0
    faults = summary(workdir / "runs" / "cart_pole-simulation")["violations"]["swing_up"]
    names = [f["name"] for f in faults]
    assert "state q1 above its upper bound 2" in names
    assert "path constraint speed above 5" in names
    q1 = next(f for f in faults if f["name"] == "state q1 above its upper bound 2")
    assert q1["time"] == pytest.approx(2.0) and q1["violation"] > 0
    assert "the trajectory violates" in capsys.readouterr().out


def test_plot_redraws_a_run_folder(workdir, capsys):
    assert main(["solve", ACTUATOR, *grid(8), "--quiet"]) == 0
    run = workdir / "runs" / "actuator_sizing"
    for p in (run / "plots").glob("*.png"):
        p.unlink()
    assert main(["plot", str(run)]) == 0
    assert {p.name for p in (run / "plots").glob("*.png")} == {
        "trajectories_move.png",
        "design.png",
        "convergence.png",
    }
    assert len(capsys.readouterr().out.splitlines()) == 3  # one line per plot
    assert main(["plot", str(workdir)]) == 2
    assert "not a run folder" in one_error_line(capsys.readouterr().err)
    assert main(["sparsity", ACTUATOR, *grid(4)]) == 0
    capsys.readouterr()
    assert main(["plot", str(workdir / "runs" / "actuator_sizing-sparsity")]) == 2
    assert "not a run folder" in one_error_line(capsys.readouterr().err)
    assert temp_leftovers(workdir) == []


def test_list_shows_problem_files(workdir, capsys):
    d = workdir / "problems" / "benchmarks"
    d.mkdir(parents=True)
    text = (BENCH / "actuator_sizing.yaml").read_text()
    write(
        d, "alpha.yaml", re.sub(r"(?m)^description: .*$", "description: First test problem", text)
    )
    write(d, "beta.yaml", re.sub(r"(?m)^description: .*\n", "", text))
    write(d, "gamma.yaml", "name: [unclosed\n")
    assert main(["list"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert any(
        ln.startswith("problems/benchmarks/alpha.yaml") and ln.endswith("First test problem")
        for ln in lines
    )
    assert any("problems/benchmarks/beta.yaml" in ln and "(no description)" in ln for ln in lines)
    assert any("problems/benchmarks/gamma.yaml" in ln and "(unreadable)" in ln for ln in lines)


def test_list_shows_the_shipped_problems(capsys):
    assert main(["list"]) == 0
    out = capsys.readouterr().out
    for f in SHIPPED:
        assert f.name in out
    assert "minimum-time slide from (0, 0) to (10, 5)" in out  # brachistochrone's description


# ---- as a separate process ----------------------------------------------------------------
def test_subprocess_version_and_bad_input(workdir):
    r = run_cli("--version", cwd=workdir)
    assert r.returncode == 0 and r.stdout.startswith("codesign ")
    r = run_cli("solve", "nope.yaml", cwd=workdir)
    assert r.returncode == 2
    assert one_error_line(r.stderr) == "nope.yaml: file not found" and r.stdout == ""
    assert list(workdir.iterdir()) == []
