"""The continuation strategy's options used by the 60 s drone co-design, on a problem with a
closed-form optimum (actuator sizing: b* = sqrt(2), J* = 12): capped trust-region steps and
the restoration of a failed step by simulation at its design."""

from __future__ import annotations

import numpy as np
import pytest

from codesign_ocp.errors import ProblemError
from codesign_ocp.examples import actuator_sizing
from codesign_ocp.strategies import run_strategy

TRANSCRIPTION = {"scheme": "trapezoidal", "degree": 1}


def _run(**options):
    return run_strategy(
        "continuation",
        actuator_sizing(N=40),
        TRANSCRIPTION,
        {"tol": 1e-9},
        **{"start": "simulation", "validate": False, **options},
    )


def test_failed_steps_are_restored_by_simulation_and_the_optimum_is_reached():
    # one IPOPT iteration per step cannot converge: every step is restored from a simulation
    res = _run(design_step=0.05, step_max_iter=1, restore=True, max_steps=60)
    restored = [s for s in res.stages if "restored" in s["stage"]]
    assert restored and all(s["success"] for s in restored)
    objectives = [s["objective"] for s in restored]
    assert all(b <= a + 1e-9 for a, b in zip(objectives, objectives[1:]))  # each one kept
    assert res.success
    assert res.solution.design["b"] == pytest.approx(np.sqrt(2), rel=1e-3)
    assert res.objective == pytest.approx(12.0, rel=2e-3)  # N = 40, trapezoidal


def test_without_restore_a_capped_step_counts_as_failed():
    res = _run(design_step=0.05, step_max_iter=1, restore=False, max_steps=3)
    steps = [s for s in res.stages if s["stage"].startswith("design step")]
    assert steps and not any(s["success"] for s in steps)
    assert not any("restored" in s["stage"] for s in res.stages)


def test_max_design_step_caps_the_box():
    res = _run(design_step=0.05, max_design_step=0.05, max_steps=4)
    boxes = [s["stage"] for s in res.stages if s["stage"].startswith("design step")]
    assert boxes and all("box 0.05)" in b for b in boxes)


def test_step_max_iter_must_be_a_positive_integer():
    with pytest.raises(ProblemError, match="step_max_iter"):
        _run(design_step=0.05, step_max_iter=0)


def test_design_search_hook_sets_the_start_design():
    """`design_search: hook`: the problem's own search supplies the start design; the NLP
    is solved there with the design fixed (J(b) = 12 / b² + 3 b²), then refined."""
    pb = actuator_sizing(N=40)
    calls = []

    def hook(parameters):
        calls.append(parameters)
        return {
            "design": {"b": 1.3},
            "stage": {
                "stage": "design search: test",
                "status": "ok",
                "success": True,
                "objective": None,
                "iterations": 0,
            },
        }

    pb.extend(design_search=hook)
    res = run_strategy(
        "continuation", pb, TRANSCRIPTION, {"tol": 1e-9}, design_search="hook", validate=False
    )
    assert calls == [{}]
    assert res.stages[0]["stage"] == "design search: test"
    fixed = next(s for s in res.stages if s["stage"] == "searched design fixed")
    assert fixed["objective"] == pytest.approx(12 / 1.3**2 + 3 * 1.3**2, rel=5e-3)
    assert res.success and res.solution.design["b"] == pytest.approx(np.sqrt(2), rel=1e-3)


def test_design_search_needs_the_hook():
    with pytest.raises(ProblemError, match="design_search_hook"):
        _run(design_search="hook")
