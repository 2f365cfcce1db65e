"""Strategies that search one part of the design at a time (thesis 1.2–1.4).

passive: plant only, control inputs held at a passive value (0) and control parameters at their
initial values. sequential: passive, then control only for that plant. iterative: alternate
plant-only and control-only solves of the same total cost until the cost stops falling.
"""

from __future__ import annotations

from typing import Any

from ..problem import Problem
from ..solution import Solution
from .base import (
    CoDesignSetup,
    StrategyResult,
    register,
    running_stages,
    setup_for,
    stage_summary,
)
from .options import PASSIVE_INPUT, PLANT_GROUP, Option


def passive_stage(
    setup: CoDesignSetup, passive_input: float, guess: Any, label: str = "plant (passive)"
) -> tuple[Solution, dict]:
    """The setup's passive solve and its stage record (marked reused, with no solve time, when
    another strategy on the same setup already solved it)."""
    sol, reused = setup.passive(passive_input, guess)
    stage = stage_summary(label, sol)
    if reused:
        stage.update(reused=True, time_solve_s=0.0)
    return sol, stage


def _control_only(setup: CoDesignSetup, sol: Solution) -> Solution:
    return setup.solver.solve(guess=sol.w, fixed=setup.values(sol, setup.plant))


def _plant_only(setup: CoDesignSetup, sol: Solution) -> Solution:
    return setup.solver.solve(
        guess=sol.w,
        fixed=setup.values(sol, setup.control),
        fix_controls=sol if setup.nlp.nu else None,
    )


def _result(name: str, sol: Solution, stages: list[dict]) -> StrategyResult:
    ok = all(s["success"] for s in stages)
    return StrategyResult(
        name, sol, ok, sol.status, sum(s["iterations"] for s in stages), 0.0, stages
    )


@register("passive", options=(PASSIVE_INPUT, PLANT_GROUP))
def passive(
    problem: Problem,
    transcription: dict,
    solver_options: dict,
    *,
    guess: Any,
    passive_input: float,
    plant_group: str,
) -> StrategyResult:
    """The plant alone, with the inputs held passive."""
    setup = setup_for(problem, transcription, solver_options, plant_group)
    sol, stage = passive_stage(setup, passive_input, guess)
    return _result("passive", sol, [stage])


@register("sequential", options=(PASSIVE_INPUT, PLANT_GROUP))
def sequential(
    problem: Problem,
    transcription: dict,
    solver_options: dict,
    *,
    guess: Any,
    passive_input: float,
    plant_group: str,
) -> StrategyResult:
    """The passive plant, then the control for that plant."""
    setup = setup_for(problem, transcription, solver_options, plant_group)
    s1, stage = passive_stage(setup, passive_input, guess)
    stages = running_stages([stage])
    s2 = _control_only(setup, s1)
    stages.append(stage_summary("control", s2))
    return _result("sequential", s2, stages)


@register(
    "iterative",
    options=(
        PASSIVE_INPUT,
        PLANT_GROUP,
        Option(
            "max_cycles",
            "positive integer",
            30,
            "at most this many plant/control cycles (alternating converges linearly: 12 on "
            "thesis.yaml); reaching it is not success",
        ),
        Option(
            "rel_tol",
            "positive number",
            1e-4,
            "stop when a cycle lowers the cost by less than this, relative",
        ),
    ),
)
def iterative(
    problem: Problem,
    transcription: dict,
    solver_options: dict,
    *,
    guess: Any,
    passive_input: float,
    plant_group: str,
    max_cycles: int,
    rel_tol: float,
) -> StrategyResult:
    """Cycle 1 is the sequential strategy; each later cycle re-optimizes the plant for the
    current control, then the control for the new plant."""
    setup = setup_for(problem, transcription, solver_options, plant_group)
    sol, stage = passive_stage(setup, passive_input, guess)
    stages = running_stages([stage])
    sol = _control_only(setup, sol)
    stages.append(stage_summary("control, cycle 1", sol))
    best, converged = sol, False
    for cycle in range(2, max_cycles + 1):
        plant = _plant_only(setup, best)
        stages.append(stage_summary(f"plant, cycle {cycle}", plant))
        ctrl = _control_only(setup, plant if plant.success else best)
        stages.append(stage_summary(f"control, cycle {cycle}", ctrl))
        if not ctrl.success:
            break
        gain = best.objective - ctrl.objective
        if gain >= 0:
            best = ctrl
        if gain <= rel_tol * abs(best.objective):
            converged = True
            break
    res = _result("iterative", best, stages)
    res.success = best.success and converged
    if best.success and not converged:
        res.status = f"cycle limit ({max_cycles}) reached before the cost settled"
    return res
