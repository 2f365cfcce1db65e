"""The shipped YAML benchmarks load and solve to their published or closed-form optima."""

import math
from pathlib import Path

import pytest
import yaml

from codesign_ocp.io import load_problem
from codesign_ocp.nlp import TranscribedNLP
from codesign_ocp.solver import Solver

BENCHMARKS = Path(__file__).resolve().parents[2] / "problems" / "benchmarks"


def solve(spec):
    sol = Solver(TranscribedNLP(spec.problem, **spec.transcription), spec.solver_options).solve()
    assert sol.success, sol.status
    return sol


@pytest.mark.parametrize(
    "name,expected",
    [
        ("brachistochrone", 1.8016),
        ("bryson_denham", 4.0),
        ("cart_pole", 58.80767),
        ("actuator_sizing", 12.0),
        ("linear_tangent_steering", 0.55457088),
    ],
)
def test_solves_to_reference(name, expected):
    spec = load_problem(BENCHMARKS / f"{name}.yaml")
    ref = spec.reference
    assert ref["value"] == expected and ref["source"]
    assert spec.description
    sol = solve(spec)
    assert sol.objective == pytest.approx(expected, rel=ref["rtol"])
    for k, v in ref["design"].items():
        assert sol.design[k] == pytest.approx(v, rel=ref["rtol"])


def test_brachistochrone_final_time_approaches_the_cycloid_from_above():
    from codesign_ocp.examples import cycloid_final_time

    spec = load_problem(BENCHMARKS / "brachistochrone.yaml")
    tf = solve(spec).scenarios["slide"].tf
    exact = cycloid_final_time(10.0, 5.0, spec.problem.variables["g"].init)
    assert exact - 1e-9 <= tf <= exact * (1 + 1e-4)


def test_actuator_sizing_design():
    spec = load_problem(BENCHMARKS / "actuator_sizing.yaml")
    assert [v.group for v in spec.problem.designs] == ["plant"]
    sol = solve(spec)
    assert sol.design["b"] == pytest.approx(math.sqrt(2), rel=1e-3)
    terms = sol.objective_terms["move"]
    assert terms["energy"] == pytest.approx(terms["actuator"], rel=2e-3)


@pytest.mark.parametrize("path", sorted(BENCHMARKS.glob("*.yaml")), ids=lambda p: p.stem)
def test_resolved_config_round_trips(path, tmp_path):
    """config.resolved.yaml is plain YAML and loads back to the same configuration."""
    spec = load_problem(path)
    text = yaml.safe_dump(spec.config, sort_keys=False)
    again = tmp_path / path.name
    again.write_text(text)
    assert load_problem(again).config == spec.config
    assert spec.config["output"]["dir"] == spec.output_dir == f"runs/{spec.name}"
