"""Loader details: missing files, model components, data tables, named expressions, spec fields."""

import math
from pathlib import Path

import numpy as np
import pytest

from codesign_ocp.errors import InputError
from codesign_ocp.io import load_config, load_problem
from codesign_ocp.models import registry
from codesign_ocp.nlp import TranscribedNLP
from codesign_ocp.problem import Problem
from codesign_ocp.solver import Solver

SMALL = """
name: small
states:
  x: {}
controls:
  u: {}
dynamics:
  x: u
cost:
  lagrange: [{name: effort, expr: u^2}]
scenarios:
  - {tf: 1, N: 10, initial: {x: 0}, final: {x: 1}}
"""


def write(tmp_path: Path, text: str, name: str = "p.yaml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def test_missing_file(tmp_path):
    with pytest.raises(InputError, match="file not found"):
        load_problem(tmp_path / "nope.yaml")


def test_defaults_are_filled_in(tmp_path):
    spec = load_problem(write(tmp_path, SMALL))
    c = spec.config
    assert c["scenarios"][0]["name"] == "nominal"
    assert spec.transcription == {
        "scheme": "radau",
        "degree": 3,
        "lift_designs": "auto",
        "lift_block": 1,
    }
    assert c["transcription"] == spec.transcription
    assert spec.solver_options == {"tol": 1e-8, "max_iter": 3000, "expand": True}
    assert spec.strategy == "simultaneous" and spec.strategy_options == {}
    assert c["states"]["x"] == {"lb": None, "ub": None, "init": None, "scale": None, "unit": ""}
    assert c["controls"]["u"]["hold"] is None  # the scheme's parameterization
    assert c["controls"]["u"]["parameterization"] is None and c["controls"]["u"]["rate"] is None
    assert load_config(spec.path) == c
    sol = Solver(TranscribedNLP(spec.problem, **spec.transcription), spec.solver_options).solve()
    assert sol.success and sol.objective == pytest.approx(1.0, rel=1e-6)


def test_constant_expressions_and_named_expressions(tmp_path):
    text = SMALL.replace("states:\n  x: {}", "parameters: {a: 2, b: a/4}\nstates:\n  x: {ub: pi}")
    text = text.replace("dynamics:\n  x: u", "expressions: {w: b*u, w2: w^2}\ndynamics:\n  x: w")
    text = text.replace("expr: u^2", "expr: w2")
    spec = load_problem(write(tmp_path, text))
    assert spec.config["parameters"] == {"a": 2.0, "b": 0.5}
    assert spec.problem.variables["x"].ub == pytest.approx(math.pi)
    sol = Solver(TranscribedNLP(spec.problem, **spec.transcription)).solve()
    assert sol.objective == pytest.approx(1.0, rel=1e-6)  # w = 1 on [0, 1]


def test_boundary_and_mayer_syntax(tmp_path):
    text = SMALL.replace("final: {x: 1}", "free_tf: true, tf_bounds: [0.5, 2]")
    text += (
        "constraints:\n  boundary:\n    - {name: reach, expr: final(x) - initial(x), "
        "lb: 1, ub: 1}\n"
    )
    text = text.replace(
        "lagrange: [{name: effort, expr: u^2}]",
        "lagrange: [{name: effort, expr: u^2}]\n  mayer: [{name: time, expr: tf}]",
    )
    spec = load_problem(write(tmp_path, text))
    sol = Solver(TranscribedNLP(spec.problem, **spec.transcription)).solve()
    assert sol.success  # J = 1/tf + tf, minimal at tf = 1
    assert sol.scenarios["nominal"].tf == pytest.approx(1.0, rel=1e-5)


def test_expression_using_a_state_refused_in_boundary(tmp_path):
    text = SMALL.replace("dynamics:", "expressions: {e: 2*x}\ndynamics:")
    text += "constraints:\n  boundary:\n    - {expr: e, ub: 1}\n"
    with pytest.raises(
        InputError,
        match=r"constraints.boundary\[0\].expr: .*'e' \(an "
        r"expression\) uses 'x'",
    ):
        load_problem(write(tmp_path, text))


def test_data_sources(tmp_path):
    (tmp_path / "road.csv").write_text("# a comment\ntime,speed\n0,1\n0.5,3\n1,1\n")
    text = SMALL.replace("dynamics:", "data:\n  r: {unit: m/s}\n  k: {}\n  s: {}\ndynamics:")
    text = text.replace("x: u", "x: u + r + k + s")
    text = text.replace(
        "final: {x: 1}}",
        "final: {x: 1}, data: {r: {table: road.csv, columns: [time, speed]}, k: 2,"
        " s: {t: [0, 1], values: [0, 1]}}}",
    )
    spec = load_problem(write(tmp_path, text))
    data = spec.problem.scenarios[0].data
    assert data["k"] == 2.0
    np.testing.assert_allclose(data["r"][0], [0, 0.5, 1])
    np.testing.assert_allclose(data["r"][1], [1, 3, 1])
    np.testing.assert_allclose(data["s"][1], [0, 1])
    bad = text.replace("columns: [time, speed]", "columns: [time, sped]")
    with pytest.raises(InputError, match="no column 'sped'; did you mean 'speed'"):
        load_problem(write(tmp_path, bad, "q.yaml"))


def test_a_data_table_shorter_than_the_horizon_needs_extrapolate_hold(tmp_path):
    """It was accepted and its last value held without a word."""
    (tmp_path / "road.csv").write_text("t,v\n0,1\n0.5,3\n")
    text = SMALL.replace("dynamics:", "data:\n  r: {}\ndynamics:").replace("x: u", "x: u + r")
    short = text.replace("final: {x: 1}}", "final: {x: 1}, data: {r: {table: road.csv}}}")
    with pytest.raises(InputError, match=r"covers \[0, 0.5\] s, the horizon is \[0, 1\] s"):
        load_problem(write(tmp_path, short))
    held = short.replace("{table: road.csv}", "{table: road.csv, extrapolate: hold}")
    spec = load_problem(write(tmp_path, held, "held.yaml"))
    nlp = TranscribedNLP(spec.problem, "trapezoidal")
    assert nlp.sample_data(spec.problem.scenarios[0], np.array([0.25, 1.0]))[0].tolist() == [
        2.0,
        3.0,
    ]
    with pytest.raises(InputError, match="a constant needs no extrapolation"):
        load_problem(
            write(
                tmp_path,
                text.replace(
                    "final: {x: 1}}", "final: {x: 1}, data: {r: {constant: 1, extrapolate: hold}}}"
                ),
                "c.yaml",
            )
        )


def test_a_whole_number_as_an_expression_loads_without_warnings(tmp_path):
    """`dynamics: {x: 0}` made pydantic warn while writing the resolved configuration."""
    import warnings

    text = SMALL.replace("x: u", "x: 0").replace("final: {x: 1}", "final: {}")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        config = load_config(write(tmp_path, text))
    assert config["dynamics"] == {"x": 0.0}


def test_model_component(tmp_path):
    """A registered component builds the Problem; the file adds a cost and the scenarios."""
    seen = {}

    def build(config: dict, spec_path: Path) -> Problem:
        seen["config"], seen["path"] = config, spec_path
        p = Problem(config["name"])
        x, u = p.state("x"), p.control("u")
        k = p.parameter("k", config["parameters"]["k"])
        p.set_dynamics(x, k * u)
        return p

    registry.register("dummy_integrator", build, "x' = k u (test component)")
    try:
        assert registry.get("dummy_integrator").description.startswith("x'")
        text = """
name: with_model
model: {name: dummy_integrator, options: {flavour: plain}}
parameters: {k: 2}
cost:
  lagrange: [{name: effort, expr: (k*u)^2}]
scenarios:
  - {name: go, tf: 1, N: 10, initial: {x: 0}, final: {x: 1}}
"""
        path = write(tmp_path, text)
        spec = load_problem(path)
        assert seen["path"] == path
        assert seen["config"]["model"] == {
            "name": "dummy_integrator",
            "options": {"flavour": "plain"},
        }
        assert seen["config"]["parameters"] == {"k": 2.0}
        assert [s.name for s in spec.problem.scenarios] == ["go"]
        sol = Solver(TranscribedNLP(spec.problem, **spec.transcription)).solve()
        assert sol.objective == pytest.approx(1.0, rel=1e-6)
        with pytest.raises(
            InputError,
            match=r"p.yaml:3: model: unknown model component "
            r"'dummy_integrater'; did you mean "
            r"'dummy_integrator'\?",
        ):
            load_problem(
                write(
                    tmp_path,
                    text.replace(
                        "{name: dummy_integrator, options: {flavour: plain}}", "dummy_integrater"
                    ),
                )
            )
    finally:
        registry.unregister("dummy_integrator")


def test_model_component_problem_error_is_an_input_error(tmp_path):
    def build(config, spec_path):
        p = Problem()
        p.state("x", lb=1, ub=0)
        return p

    registry.register("dummy_broken", build)
    try:
        path = write(tmp_path, "model: dummy_broken\n" + SMALL.split("\n", 2)[2])
        with pytest.raises(InputError, match=r"p.yaml:1: model: state 'x': lower bound"):
            load_problem(path)
    finally:
        registry.unregister("dummy_broken")


def test_yaml_floats_and_anchors(tmp_path):
    text = SMALL + "solver:\n  ipopt: {tol: 1e-9, mu_strategy: adaptive, sb: yes}\n"
    text = text.replace("controls:\n  u: {}", "controls:\n  u: &b {lb: -1e1, ub: 1e+1}")
    spec = load_problem(write(tmp_path, text))
    assert spec.solver_options["tol"] == 1e-9
    assert spec.solver_options["mu_strategy"] == "adaptive"
    assert spec.solver_options["sb"] == "yes"
    assert spec.problem.variables["u"].lb == -10.0


def test_errors_are_ordered_by_line(tmp_path):
    text = SMALL.replace("x: {}", "x: {lb: 1, ub: x}").replace("N: 10", "N: 0")
    with pytest.raises(InputError) as err:
        load_problem(write(tmp_path, text))
    assert err.value.line == 4 and err.value.location == "states.x.ub"


def test_warm_start_options_apply_to_warm_solves_only(tmp_path):
    """`solver.warm_start` replaces the warm-start defaults (mu_init 1e-6, ...) of warm solves;
    cold solves keep the file's IPOPT options."""
    path = write(tmp_path, SMALL + "solver: {warm_start: {mu_init: 1.0e-3}}\n")
    spec = load_problem(path)
    assert spec.solver_options["warm_start"] == {"mu_init": 1e-3}
    opts = dict(spec.solver_options)
    solver = Solver(TranscribedNLP(spec.problem), opts, expand=bool(opts.pop("expand")))
    assert solver.warm_options["ipopt.mu_init"] == 1e-3
    assert solver.warm_options["ipopt.warm_start_init_point"] == "yes"
    assert "ipopt.mu_init" not in solver.options and "ipopt.warm_start" not in solver.options
    cold = solver.solve()
    warm = solver.solve(warm_start=cold)
    assert warm.success and warm.objective == pytest.approx(cold.objective, rel=1e-8)
    assert "warm_start" not in load_problem(write(tmp_path, SMALL, "q.yaml")).solver_options
