"""Strategy options are declared once: checked when a file is loaded, when compare parses a
run and when Python calls a strategy; the docs' tables are generated from the declarations."""

from __future__ import annotations

import inspect
from pathlib import Path

import pytest

from codesign_ocp import examples
from codesign_ocp.cli import main
from codesign_ocp.errors import InputError
from codesign_ocp.report.compare import parse_run
from codesign_ocp.strategies import STRATEGIES, run_strategy
from codesign_ocp.strategies.options import DECLARED, OptionError, markdown, resolve

ROOT = Path(__file__).resolve().parents[2]
ACTUATOR = ROOT / "problems" / "benchmarks" / "actuator_sizing.yaml"
SHIPPED = sorted((ROOT / "problems").rglob("*.yaml"))


def test_every_strategy_declares_its_options_and_takes_exactly_them():
    for name, fn in STRATEGIES.items():
        taken = {
            n
            for n, p in inspect.signature(fn).parameters.items()
            if p.kind is inspect.Parameter.KEYWORD_ONLY
        }
        assert taken == {"guess"} | {o.name for o in DECLARED[name]}, name
        assert all(
            p.default is inspect.Parameter.empty
            for n, p in inspect.signature(fn).parameters.items()
            if n != "guess"
        ), name


def test_the_yaml_reference_shows_the_declarations():
    page = (ROOT / "docs" / "yaml.md").read_text()
    start, end = "<!-- strategy options: generated -->\n\n", "\n<!-- strategy options: end -->"
    assert page[page.index(start) + len(start) : page.index(end)] == markdown()


def test_defaults_fill_in_and_values_are_checked():
    got = resolve("iterative", {"max_cycles": 3})
    assert got == {"passive_input": 0.0, "plant_group": "plant", "max_cycles": 3, "rel_tol": 1e-4}
    assert resolve("continuation", {"design_step": 0})["design_step"] == 0.0  # YAML's 0
    for options, fragment in [
        ({"max_cycle": 3}, "has no such option; did you mean 'max_cycles'?"),
        ({"max_cycles": 2.5}, "must be a positive integer, got 2.5"),
        ({"max_cycles": True}, "must be a positive integer, got True"),
        ({"rel_tol": "small"}, "must be a positive number, got 'small'"),
    ]:
        with pytest.raises(OptionError, match=fragment.replace("?", r"\?")):
            resolve("iterative", options)
    with pytest.raises(OptionError, match=r"unknown value 'simulaton'; did you mean 'simulation'"):
        resolve("continuation", {"start": "simulaton"})
    with pytest.raises(OptionError, match=r"has no such option \(its options: refine\)"):
        resolve("simultaneous", {"start": "simulation"})


@pytest.mark.parametrize(
    ("override", "message"),
    [
        (
            "strategy={name: iterative, options: {max_cycle: 3}}",
            "--set strategy (strategy.options.max_cycle): strategy 'iterative' has no such "
            "option; did you mean 'max_cycles'?",
        ),
        (
            "strategy={name: nested, options: {start: initial_plant}}",
            "unknown value 'initial_plant'",
        ),
    ],
)
def test_bad_strategy_options_in_a_file_exit_2(override, message, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(["check", str(ACTUATOR), "--set", override]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and message in err, err


def test_shipped_files_pass_only_options_their_strategy_takes():
    """ground_short.yaml passed continuation's options to simultaneous, which ignored them."""
    from codesign_ocp.io import load_config

    for path in SHIPPED:
        strategy = load_config(path)["strategy"]
        resolve(strategy["name"], strategy["options"])


def test_compare_checks_each_runs_options():
    assert parse_run("nested_mpc:horizon_s=0.05").options == (("horizon_s", 0.05),)
    with pytest.raises(
        InputError,
        match="'nested_mpc:horizon=0.05': strategy 'nested_mpc' has no such option; did you "
        "mean 'horizon_s'",
    ):
        parse_run("nested_mpc:horizon=0.05")


def test_a_python_call_with_a_misspelt_option_raises():
    with pytest.raises(OptionError, match="did you mean 'max_cycles'"):
        run_strategy(
            "iterative", examples.actuator_sizing(N=10), {"scheme": "trapezoidal"}, {}, max_cycle=2
        )
