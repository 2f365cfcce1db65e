"""solve --refine and solver.refine: rounds in summary.json, the final mesh, faults named."""

from __future__ import annotations

import json

from cli_helpers import ACTUATOR, one_error_line, summary, write

from codesign_ocp.cli import main

LAYERS = """
name: layers
states:
  x: {init: 1}
controls:
  u: {}
dynamics:
  x: -x^3 + u
cost:
  lagrange: [{name: energy, expr: x^2 + u^2}]
scenarios:
  - {name: s, tf: 1000, N: 10, initial: {x: 1}, final: {x: 1.5}}
solver:
  refine: {tol: 1.0e-5, max_rounds: 12}
"""


def test_solve_refines_and_keeps_the_final_mesh(workdir, capsys):
    path = write(workdir, "layers.yaml", LAYERS)
    assert main(["solve", str(path)]) == 0
    out = capsys.readouterr().out
    assert "round 0    10 intervals" in out
    run = workdir / "runs" / "layers"
    s = summary(run)
    ref = s["refinement"]
    assert ref["converged"] and ref["tol"] == 1e-5
    assert ref["rounds"][-1]["max_error"] <= 1e-5
    n = ref["final_intervals"]["s"]
    mesh = json.loads((run / "mesh.json").read_text())
    assert mesh["s"]["N"] == n == len(mesh["s"]["t"]) - 1 > 10
    assert abs(s["objective"] - 6.7241138) < 1e-3  # the boundary layers' closed form
    # --refine TOL overrides the file's tol
    assert main(["solve", str(path), "--refine", "1e-3", "--out", "loose", "--quiet"]) == 0
    assert summary(workdir / "loose")["refinement"]["final_intervals"]["s"] < n


def test_refine_faults_exit_2_naming_the_key(workdir, capsys):
    path = write(workdir, "layers.yaml", LAYERS.replace("tol: 1.0e-5", "tol: 0"))
    assert main(["solve", str(path)]) == 2
    line = one_error_line(capsys.readouterr().err)
    assert "solver.refine.tol: must be a positive number, got 0" in line
    assert main(["solve", ACTUATOR, "--refine", "-1"]) == 2
    assert "--refine: TOL must be a positive number, got '-1'" in one_error_line(
        capsys.readouterr().err
    )
    assert main(["solve", ACTUATOR, "--refine", "--strategy", "nested"]) == 2
    assert (
        "mesh refinement runs with strategy simultaneous or continuation, not nested"
        in one_error_line(capsys.readouterr().err)
    )


SIZED_LAYERS = """
name: sized_layers
states:
  x: {init: 1}
controls:
  u: {}
design:
  b: {group: plant, lb: 0.1, ub: 10, init: 1}
dynamics:
  x: -x^3 + u
cost:
  lagrange: [{name: energy, expr: x^2 + u^2}]
  mayer: [{name: size, expr: (b - 2)^2}]
scenarios:
  - {name: s, tf: 1000, N: 10, initial: {x: 1}, final: {x: 1.5}}
strategy:
  name: continuation
  options: {design_step: 0.2}
solver:
  refine: {tol: 1.0e-3, max_rounds: 12}
"""


def test_continuation_refines_its_final_solution(workdir):
    """--refine with the continuation strategy: its stages, then the refinement's rounds from
    its final solution; the boundary layers' closed form (b* = 2 adds nothing) on the final
    mesh, kept in mesh.json."""
    path = write(workdir, "sized.yaml", SIZED_LAYERS)
    assert main(["solve", str(path), "--refine", "1e-5", "--quiet"]) == 0
    run = workdir / "runs" / "sized_layers"
    s = summary(run)
    ref = s["refinement"]
    assert ref["converged"] and ref["rounds"][0]["intervals"]["s"] == 10
    assert ref["rounds"][-1]["max_error"] <= 1e-5
    stages = [st["stage"] for st in s["stages"]]
    assert stages[-len(ref["rounds"]) + 1 :] == [
        f"round {r['round']}: {r['intervals']['s']} intervals" for r in ref["rounds"][1:]
    ]
    assert abs(s["objective"] - 6.7241138) < 1e-3 and abs(s["design"]["b"] - 2) < 1e-6
    mesh = json.loads((run / "mesh.json").read_text())
    assert mesh["s"]["N"] == ref["final_intervals"]["s"] > 10
