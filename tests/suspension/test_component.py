"""The `suspension` model component: problem files, their settings and their errors."""

from __future__ import annotations

from pathlib import Path

import pytest
from suspension_helpers import SHORT, THESIS

from codesign_ocp.errors import InputError
from codesign_ocp.io import load_problem
from codesign_ocp.models import registry
from codesign_ocp.models import suspension as q
from codesign_ocp.models.suspension_problem import build_problem
from codesign_ocp.nlp import TranscribedNLP


def sizes(problem) -> tuple[int, int]:
    nlp = TranscribedNLP(problem, scheme="trapezoidal")
    return int(nlp.w.numel()), int(nlp.g.numel())


def test_registered_by_name():
    comp = registry.get("suspension")
    assert "suspension" in comp.description


def test_thesis_file_is_the_thesis_configuration():
    """thesis.yaml builds the NLP of build_problem()'s defaults (SPEC §2)."""
    spec = load_problem(THESIS)
    p = spec.problem
    assert [(s.name, s.tf, s.N, s.weight) for s in p.scenarios] == [
        ("ramp", 1.0, 1000, 0.01),
        ("rough", 1.0, 1000, 1.0),
    ]
    u = p.variables["u"]
    assert (u.lb, u.ub, u.hold) == (-2000.0, 2000.0, 10)
    assert [v.name for v in p.designs] == list(q.PLANT_NAMES)
    assert [(v.lb, v.ub) for v in p.designs] == list(zip(q.PLANT_LOWER, q.PLANT_UPPER))
    assert len([c for c in p.constraints if c.kind == "design"]) == 9
    assert sizes(p) == sizes(build_problem())
    assert spec.transcription["scheme"] == "trapezoidal"


def test_short_file():
    p = load_problem(SHORT).problem
    assert [s.N for s in p.scenarios] == [200, 200]
    assert p.variables["u"].hold == 2


def test_parameters_and_roads_by_override():
    spec = load_problem(
        SHORT,
        [
            "parameters.rate_hz=50",
            "parameters.hold=5",
            "parameters.u_max=1500",
            "parameters.ms=300",
            "model.options.roads.1.speed=10",
        ],
    )
    p = spec.problem
    assert [s.N for s in p.scenarios] == [50, 50]
    assert (p.variables["u"].ub, p.variables["u"].hold) == (1500.0, 5)
    z = p.scenarios[1].data["z0dot"]
    t = [0.1, 0.5]
    assert list(z(t)) == pytest.approx(list(q.rough_road_velocity(t, 10.0)))


def test_one_road_only(tmp_path: Path):
    text = SHORT.read_text().replace(
        "      - {name: ramp, kind: ramp, speed: 10.0, grade: 0.25, weight: 0.01}", ""
    )
    path = tmp_path / "rough_only.yaml"
    path.write_text(text)
    p = load_problem(path).problem
    assert [s.name for s in p.scenarios] == ["rough"]
    assert "rattle_space" not in {c.name for c in p.constraints}


@pytest.mark.parametrize(
    "override, message",
    [
        ("parameters.speed=3", r"parameters: 'speed' is not a setting"),
        ("parameters.hold=0", r"parameters.hold: expected a positive integer"),
        ("parameters.rate_hz=333.3", r"tf \* rate_hz = 333.3 is not a whole number"),
        ("model.options.roads.0.kind=hill", r"options.roads.0.kind: expected 'ramp' or 'rough'"),
        ("model.options.roads.0.slope=1", r"options.roads.0: unknown key 'slope'"),
        ("model.options.roads.1.speed=200", r"drives 200 m, the rough road profile is"),
        ("model.options.colour=red", r"options: unknown key 'colour'"),
        ("model.options.plant_init.q=1", r"options.plant_init: expected values by name"),
    ],
)
def test_bad_settings_are_input_errors(override: str, message: str):
    """Each is reported at the file's `model:` line with the key path."""
    with pytest.raises(InputError, match=message) as info:
        load_problem(SHORT, [override])
    assert "short.yaml" in str(info.value)


def test_plant_init():
    p = load_problem(SHORT, ["model.options.plant_init.d=0.01"]).problem
    assert p.variables["d"].init == 0.01
    assert p.variables["D"].init == pytest.approx((0.05 + 0.4) / 2)
