"""`codesign compare`: run labels, published values, orderings, the folder it writes."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest
from suspension_helpers import SHORT, THESIS

from codesign_ocp.cli import main
from codesign_ocp.errors import InputError
from codesign_ocp.io import load_config
from codesign_ocp.report import compare

PER_STRATEGY = {
    "objective",
    "objective_terms",
    "design",
    "status",
    "success",
    "iterations",
    "time_s",
}


def test_parse_run():
    assert compare.parse_run("passive") == compare.Run("passive")
    r = compare.parse_run("nested_mpc:horizon_s=0.05,gamma=1e3")
    assert r.strategy == "nested_mpc" and dict(r.options) == {"horizon_s": 0.05, "gamma": 1000.0}
    assert r.label == "nested_mpc:horizon_s=0.05,gamma=1000.0"
    for bad in ("", "1x", "nested:horizon", "nested:=3"):
        with pytest.raises(InputError):
            compare.parse_run(bad)


def test_published_values_of_the_thesis_file():
    pub = compare.published(load_config(THESIS))
    assert pub["objective"]["passive"] == 3.8564
    assert pub["objective"]["nested_mpc:horizon_s=0.1"] == 3.0731
    assert pub["design"]["simultaneous"]["Na"] == 4.2587
    assert pub["derived"]["sequential"]["ks"] == 3.86e4


def test_default_runs_expand_the_published_variants():
    runs = compare.default_runs(
        ["simultaneous", "nested_mpc", "passive", "mine"],
        {"nested_mpc:horizon_s=0.05": 1.0, "nested_mpc:horizon_s=0.2": 1.0, "passive": 2.0},
    )
    assert [r.label for r in runs] == [
        "passive",
        "simultaneous",
        "nested_mpc:horizon_s=0.05",
        "nested_mpc:horizon_s=0.2",
        "mine",
    ]


def entry(label: str, J: float) -> dict:
    return {"label": label, "objective": J}


def test_orderings_flag_what_does_not_hold():
    checks = compare.orderings(
        [
            entry("passive", 3.0),
            entry("sequential", 3.5),
            entry("simultaneous", 2.0),
            entry("nested", 2.2),
            entry("nested_mpc:horizon_s=0.1", 2.5),
            entry("nested_mpc:horizon_s=0.05", 2.4),
        ]
    )
    bad = {c["check"] for c in checks if not c["holds"]}
    assert bad == {
        "J_sequential ≤ J_passive",
        "J_nested = J_simultaneous within 0.5%",
        "J_MPC(H = 0.1 s) ≤ J_MPC(H = 0.05 s)",
    }


def test_compare_command_writes_json_markdown_and_figures(tmp_path: Path, capsys):
    out = tmp_path / "cmp"
    md = tmp_path / "docs" / "page.md"
    code = main(
        [
            "compare",
            str(SHORT),
            "--strategies",
            "passive",
            "simultaneous",
            "--out",
            str(out),
            "--markdown",
            str(md),
            "--set",
            "model.options.published.objective.simultaneous=2.7",
        ]
    )
    assert code == 0
    printed = capsys.readouterr().out
    assert "simultaneous" in printed and "published 2.7" in printed
    data = json.loads((out / compare.JSON_NAME).read_text())
    assert list(data["strategies"]) == ["passive", "simultaneous"]
    for e in data["strategies"].values():
        assert PER_STRATEGY <= set(e) and e["success"]
    sim = data["strategies"]["simultaneous"]
    assert sim["relative_difference"] == pytest.approx(sim["objective"] / 2.7 - 1)
    assert set(sim["derived"]) >= {"ks", "cs"}
    assert "g8_damper_stroke" in sim["active_design_constraints"]
    assert math.isfinite(sim["resimulation"]["relative_difference"])
    assert all(c["holds"] for c in data["orderings"])
    text = (out / compare.MARKDOWN_NAME).read_text()
    assert "codesign compare" in text and "| `simultaneous` |" in text
    assert "`ks` [N/m] (derived)" in text
    figs = sorted(p.name for p in (out / compare.FIGURES).iterdir())
    assert figs == ["controls_u.png", "designs.png", "states_ramp.png", "states_rough.png"]
    page = md.read_text()
    assert "](../cmp/figures/controls_u.png)" in page


def test_unknown_strategy_is_an_input_error(tmp_path: Path, capsys):
    code = main(["compare", str(SHORT), "--strategies", "magic", "--out", str(tmp_path / "x")])
    assert code == 2
    assert "unknown strategy 'magic'" in capsys.readouterr().err
    assert not (tmp_path / "x").exists()
