"""`--set` overrides: typed values, list indices, and errors named after the override."""

from pathlib import Path

import pytest

from codesign_ocp.errors import InputError
from codesign_ocp.io import apply_overrides, load_problem, parse_override

BRYSON = Path(__file__).resolve().parents[2] / "problems" / "benchmarks" / "bryson_denham.yaml"


def test_values_are_typed():
    assert parse_override("scenarios.0.N=100") == (["scenarios", "0", "N"], 100)
    assert parse_override("solver.ipopt.tol=1e-6")[1] == 1e-6
    assert isinstance(parse_override("solver.ipopt.tol=1e-6")[1], float)
    assert parse_override("a=2.5")[1] == 2.5
    assert parse_override("a=true")[1] is True
    assert parse_override("a=radau")[1] == "radau"
    assert parse_override("a=[0.1, 10]")[1] == [0.1, 10]
    assert parse_override("a=")[1] is None
    assert parse_override("a=x=1")[1] == "x=1"


def test_apply_to_tree():
    tree = {"scenarios": [{"N": 10}], "solver": {}}
    out, applied = apply_overrides(tree, ["scenarios.0.N=100", "solver.ipopt.tol=1e-6"])
    assert out == {"scenarios": [{"N": 100}], "solver": {"ipopt": {"tol": 1e-6}}}
    assert tree["scenarios"][0]["N"] == 10  # the input is not modified
    assert applied == [
        (("scenarios", 0, "N"), "scenarios.0.N"),
        (("solver", "ipopt", "tol"), "solver.ipopt.tol"),
    ]


def test_load_with_overrides():
    spec = load_problem(
        BRYSON,
        [
            "scenarios.0.N=20",
            "solver.ipopt.tol=1e-6",
            "transcription.scheme=trapezoidal",
            "parameters.l=0.2",
            "solver.ipopt.max_iter=50",
            "strategy=nested",
        ],
    )
    assert spec.problem.scenarios[0].N == 20
    assert spec.solver_options["tol"] == 1e-6 and spec.solver_options["max_iter"] == 50
    assert isinstance(spec.solver_options["max_iter"], int)
    assert spec.transcription["scheme"] == "trapezoidal"
    assert spec.problem.variables["l"].init == 0.2
    assert spec.strategy == "nested"
    assert spec.config["scenarios"][0]["N"] == 20


@pytest.mark.parametrize(
    "override,fragment",
    [
        ("scenarios.0.N=0", "--set scenarios.0.N: must be a positive integer, got 0"),
        ("scenarios.0.Nn=5", "--set scenarios.0.Nn: unknown key 'Nn'; did you mean 'N'?"),
        ("solver.ipopt.tol=.nan", "--set solver.ipopt.tol: must not be NaN"),
        (
            "transcription.scheme=rado",
            "--set transcription.scheme: unknown transcription "
            "scheme 'rado'; did you mean 'radau'?",
        ),
        ("scenarios.3.N=5", "--set scenarios.3.N: index 3 is out of range"),
        ("scenarios.x.N=5", "--set scenarios.x.N: scenarios is a list: give an index"),
        ("states.x1.lb.z=1", "--set states.x1.lb.z"),
        ("N", "--set N: expected KEY.PATH=VALUE"),
        ("a..b=1", "empty part"),
        ("a=[1,", "--set a: cannot read the value"),
        ("dynamics.x2=u +", "--set dynamics.x2: in 'u +': invalid syntax"),
    ],
)
def test_override_errors_name_the_override(override, fragment):
    with pytest.raises(InputError) as err:
        load_problem(BRYSON, [override])
    assert fragment in str(err.value)
    assert str(err.value).startswith(str(BRYSON))
