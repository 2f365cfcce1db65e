"""Extension points of a model component (problem.Extensions): declared, set by `extend`, used
by the continuation strategy when present; a problem without them is solved as before."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from codesign_ocp import examples
from codesign_ocp.errors import ProblemError
from codesign_ocp.io import load_problem
from codesign_ocp.strategies import run_strategy

TRANSCRIPTION = {"scheme": "trapezoidal"}
ROOT = Path(__file__).resolve().parents[2]


def continuation(problem, **options):
    return run_strategy("continuation", problem, TRANSCRIPTION, {"tol": 1e-9}, **options)


def test_only_declared_extension_points_can_be_set():
    p = examples.actuator_sizing(N=10)
    with pytest.raises(
        ProblemError, match="no extension point 'validate'; did you mean 'validation'"
    ):
        p.extend(validate=lambda design: {})
    with pytest.raises(ProblemError, match="is not callable"):
        p.extend(validation=3)


def test_validation_extension_is_stored_with_the_result_and_absent_without_it():
    p = examples.actuator_sizing(N=100)
    plain = continuation(p, start="problem").to_dict()
    assert "validation" not in plain

    seen = []

    def validation(design):  # the closed form J(b) = 12 / b^2 + 3 b^2 as the "finer model"
        seen.append(dict(design))
        return {"cost": 12 / design["b"] ** 2 + 3 * design["b"] ** 2}

    p.extend(validation=validation)
    res = continuation(p, start="problem")
    v = res.to_dict()["validation"]
    assert seen == [res.solution.design]
    assert v["cost"] == pytest.approx(12.0, rel=1e-6) and v["nlp_objective"] == res.objective
    assert abs(v["relative_difference"]) < 5e-3  # trapezoidal N = 100 against the closed form
    assert "validation" not in continuation(p, start="problem", validate=False).to_dict()


def test_design_search_extension_sets_the_start_design():
    p = examples.actuator_sizing(N=100)
    with pytest.raises(ProblemError, match="has no design_search extension"):
        continuation(p, design_search="hook")
    p.extend(design_search=lambda parameters: {"design": {"b": 1.25}})
    res = continuation(p, design_search="hook")
    fixed = next(s for s in res.stages if s["stage"] == "searched design fixed")
    assert fixed["objective"] == pytest.approx(12 / 1.25**2 + 3 * 1.25**2, rel=1e-2)
    assert res.solution.design["b"] == pytest.approx(np.sqrt(2), rel=1e-3)


def test_the_drone_component_declares_both():
    p = load_problem(ROOT / "problems" / "tethered_drone" / "ground_short.yaml").problem
    assert p.extensions.design_search is not None and p.extensions.validation is not None


def test_a_stop_after_the_design_search_keeps_the_search_in_the_result():
    """A time limit or Ctrl-C during the NLP that follows the design search: the result is the
    point reached, and its stages still hold the search (it had lost them)."""
    from codesign_ocp.stopping import STOP

    p = examples.actuator_sizing(N=20)

    def search_then_stop(parameters):
        STOP.request("time limit (1 s) reached")  # as if the limit passed right after it
        stage = {"stage": "design search: test", "status": "done", "success": True}
        return {"design": {"b": 1.25}, "stage": {**stage, "objective": 1.0, "iterations": 3}}

    p.extend(design_search=search_then_stop)
    res = continuation(p, design_search="hook")
    assert res.interrupted and res.status == "time limit (1 s) reached"
    assert [s["stage"] for s in res.stages][0] == "design search: test"
    assert res.stages[-1]["status"] == "time limit (1 s) reached"


def _limited_validation(b_max: float):
    """The closed form J(b) = 12 / b^2 + 3 b^2 as the "finer model", with a limit b <= b_max
    that the NLP does not know (as the drone's dynamic tether's ground clearance)."""
    calls = []

    def validation(design):
        b = design["b"]
        calls.append(b)
        lim = {"max": b, "ub": b_max, "t_max": 0.5, "ok": b <= b_max}
        return {"cost": 12 / b**2 + 3 * b**2, "within_limits": lim["ok"], "limits": {"b": lim}}

    return validation, calls


@pytest.mark.parametrize("straight", [False, True])
def test_validated_choice_reports_the_nlp_near_the_search_when_its_optimum_breaks_a_limit(
    straight,
):
    """b in [0.1, 10], the searched b = 1.25, the box 0.01 of the range: b <= 1.349, which holds
    b <= 1.36; the NLP's optimum sqrt(2) breaks it."""
    p = examples.actuator_sizing(N=100)
    validation, calls = _limited_validation(1.36)
    p.extend(design_search=lambda parameters: {"design": {"b": 1.25}}, validation=validation)
    opts = {"fixed_start": False} if straight else {}
    res = continuation(p, design_search="hook", validated_choice=True, choice_box=0.01, **opts)
    d = res.to_dict()
    edge = 1.25 + 0.01 * 9.9
    assert res.success and res.solution.design["b"] == pytest.approx(edge, rel=1e-6)
    assert res.objective == pytest.approx(12 / edge**2 + 3 * edge**2, rel=1e-2)
    assert d["validation"]["within_limits"] and d["validation"]["nlp_objective"] == res.objective
    opt = d["nlp_optimum"]
    assert opt["design"]["b"] == pytest.approx(np.sqrt(2), rel=1e-3)
    assert opt["objective"] < res.objective and not opt["validation"]["within_limits"]
    assert opt["broken_limits"] == ["b 1.414 above 1.36 at t = 0.5 s"]
    assert d["design_source"].startswith("the NLP with the design within 0.01 of each range")
    assert "b 1.414 above 1.36" in d["design_source"]
    assert calls == [pytest.approx(np.sqrt(2), rel=1e-3), pytest.approx(edge)]  # once each
    assert [s["stage"] for s in res.stages][-2:] == [
        "design within 0.01 of each range of the searched design (the NLP's optimum breaks a "
        "limit)",
        "validation of that design",
    ]


def test_validated_choice_keeps_the_nlps_design_when_it_holds_or_both_break():
    p = examples.actuator_sizing(N=100)
    search = lambda parameters: {"design": {"b": 1.25}}  # noqa: E731
    validation, calls = _limited_validation(2.0)  # the NLP's optimum holds: no second solve
    p.extend(design_search=search, validation=validation)
    res = continuation(p, design_search="hook", validated_choice=True, choice_box=0.01)
    assert res.solution.design["b"] == pytest.approx(np.sqrt(2), rel=1e-3) and len(calls) == 1
    assert "design_source" not in res.to_dict()
    validation, calls = _limited_validation(1.3)  # both break it: the NLP's optimum stands
    p.extend(validation=validation)
    res = continuation(p, design_search="hook", validated_choice=True, choice_box=0.01)
    assert res.solution.design["b"] == pytest.approx(np.sqrt(2), rel=1e-3) and len(calls) == 2
    assert res.stages[-1]["stage"] == "validation of that design"
    assert res.stages[-1]["status"] == "limits broken"
    assert "design_source" not in res.to_dict()
    assert not res.to_dict()["validation"]["within_limits"]
    # without the option the NLP's optimum is reported, its broken limit in its validation
    res = continuation(p, design_search="hook")
    assert res.solution.design["b"] == pytest.approx(np.sqrt(2), rel=1e-3)


def test_validated_choice_needs_the_search_and_no_refinement():
    p = examples.actuator_sizing(N=20)
    with pytest.raises(ProblemError, match="validated_choice: needs design_search: hook"):
        continuation(p, validated_choice=True)
    p.extend(design_search=lambda parameters: {"design": {"b": 1.25}})
    with pytest.raises(ProblemError, match="validated_choice: cannot be combined with mesh"):
        continuation(p, design_search="hook", validated_choice=True, refine={"tol": 1e-3})
