"""check, simulate, plot, list, --version, atomic writes, and the CLI run as a subprocess."""

from __future__ import annotations

import importlib
import json
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import temp_leftovers

from codesign_ocp import atomic
from codesign_ocp.cli import main

HERE = Path(__file__).parent
REPO = HERE.parent.parent


def test_version(capsys):
    assert main(["--version"]) == 0
    assert capsys.readouterr().out.startswith("codesign 0.1")


def test_check_prints_sizes(problem_file, capsys):
    f = problem_file("actuator_sizing", N=10)
    assert main(["check", str(f)]) == 0
    out = capsys.readouterr().out
    for word in ("valid", "variables", "constraints", "nnz", "Jacobian", "Hessian"):
        assert word in out
    assert not Path("runs").exists()  # check writes nothing


def test_simulate_writes_trajectories(problem_file, workdir):
    f = problem_file("actuator_sizing", N=10)
    assert main(["simulate", str(f)]) == 0
    out = workdir / "runs" / "actuator_sizing-simulation"
    s = json.loads((out / "summary.json").read_text())
    assert s["design"] == {"b": 1.0} and "move" in s["objective_terms"]
    assert (out / "move.csv").read_text().startswith("time,x,v,u")
    assert (out / "plots" / "trajectories_move.png").is_file()


def test_plot_redraws_a_run_folder(problem_file, workdir, capsys):
    f = problem_file("actuator_sizing", N=8)
    assert main(["solve", str(f), "--quiet"]) == 0
    run = workdir / "runs" / "actuator_sizing"
    for p in (run / "plots").glob("*.png"):
        p.unlink()
    assert main(["plot", str(run)]) == 0
    assert {p.name for p in (run / "plots").glob("*.png")} == {
        "trajectories_move.png", "design.png", "convergence.png"}
    assert main(["plot", str(workdir)]) == 2
    assert "not a run folder" in capsys.readouterr().err
    assert temp_leftovers(workdir) == []


def test_list_shows_problem_files(workdir, capsys):
    d = workdir / "problems" / "benchmarks"
    d.mkdir(parents=True)
    (d / "alpha.yaml").write_text("name: alpha\ndescription: First test problem\n")
    (d / "beta.yaml").write_text("name: beta\n")
    assert main(["list"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert any(ln.startswith("problems/benchmarks/alpha.yaml") and ln.endswith(
        "First test problem") for ln in lines)
    assert any("problems/benchmarks/beta.yaml" in ln and "(no description)" in ln
               for ln in lines)


SHIPPED = sorted((REPO / "problems" / "benchmarks").glob("*.yaml"))


@pytest.mark.skipif(not SHIPPED, reason="no shipped problems yet")
def test_list_shows_the_shipped_problems(capsys):
    assert main(["list"]) == 0
    out = capsys.readouterr().out
    for f in SHIPPED:
        assert f.name in out


def _real_loader(monkeypatch):
    monkeypatch.delitem(sys.modules, "codesign_ocp.io.loader")
    try:
        return importlib.import_module("codesign_ocp.io.loader")
    except ImportError as e:
        pytest.skip(f"codesign_ocp.io.loader is not there yet: {e}")


@pytest.mark.parametrize("path", SHIPPED, ids=[p.stem for p in SHIPPED])
def test_shipped_problems_check(path, monkeypatch, capsys):
    _real_loader(monkeypatch)
    assert main(["check", str(path)]) == 0
    assert "variables" in capsys.readouterr().out


def test_atomic_file_is_all_or_nothing(workdir):
    target = workdir / "a.txt"
    atomic.write_text(target, "old")
    with pytest.raises(RuntimeError):
        with atomic.open_atomic(target) as fh:
            fh.write("half")
            raise RuntimeError("disk full")
    assert target.read_text() == "old"
    assert temp_leftovers(workdir) == []


def test_staged_folder_leaves_nothing_on_failure(workdir):
    with pytest.raises(RuntimeError):
        with atomic.staged_folder(workdir / "deep" / "out", "test") as tmp:
            (tmp / "x").write_text("partial")
            raise RuntimeError("boom")
    assert not (workdir / "deep").exists()
    assert temp_leftovers(workdir) == []


def _run(*code_or_args: str, cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, *code_or_args], cwd=cwd, capture_output=True,
                          text=True, timeout=120)


def test_subprocess_module_entry_point(problem_file, workdir):
    r = _run("-m", "codesign_ocp.cli", "--version", cwd=workdir)
    assert r.returncode == 0 and r.stdout.startswith("codesign ")
    f = problem_file("actuator_sizing", N=8)
    code = ("import sys, runpy; sys.path.insert(0, sys.argv[1]); import cli_standin; "
            "cli_standin.install(); sys.argv = ['codesign', *sys.argv[2:]]; "
            "runpy.run_module('codesign_ocp.cli', run_name='__main__')")
    r = _run("-c", code, str(HERE), "solve", str(f), "--set", "solver.ipopt.max_iter=2",
             cwd=workdir)
    assert r.returncode == 1, r.stderr
    s = json.loads((workdir / "runs" / "actuator_sizing" / "summary.json").read_text())
    assert s["success"] is False


def test_subprocess_missing_file_with_the_real_loader(workdir, monkeypatch):
    _real_loader(monkeypatch)
    r = _run("-m", "codesign_ocp.cli", "solve", "nope.yaml", cwd=workdir)
    assert r.returncode == 2
    assert len(r.stderr.strip().splitlines()) == 1 and "nope.yaml" in r.stderr
    assert not (workdir / "runs").exists()
