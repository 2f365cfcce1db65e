"""Simultaneous co-design (thesis 1.7): one NLP in plant, control parameters, inputs and states."""

from __future__ import annotations

from typing import Any

from ..problem import Problem
from .base import StrategyResult, register, setup_for, stage_summary


@register("simultaneous")
def simultaneous(
    problem: Problem, transcription: dict, solver_options: dict, *, guess: Any
) -> StrategyResult:
    setup = setup_for(problem, transcription, solver_options, require_plant=False)
    sol = setup.solver.solve(guess=guess)
    return StrategyResult(
        "simultaneous",
        sol,
        sol.success,
        sol.status,
        sol.iterations,
        0.0,
        [stage_summary("simultaneous", sol)],
    )
