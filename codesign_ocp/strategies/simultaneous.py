"""Simultaneous co-design (thesis 1.7): one NLP in plant, control parameters, inputs and states."""

from __future__ import annotations

from typing import Any

from ..nlp import TranscribedNLP
from ..problem import Problem
from ..solver import Solver
from .base import StrategyResult, register, stage_summary


@register("simultaneous")
def simultaneous(
    problem: Problem, transcription: dict, solver_options: dict, guess: Any = None, **_: Any
) -> StrategyResult:
    opts = dict(solver_options)
    expand = opts.pop("expand", False)
    nlp = TranscribedNLP(problem, **transcription)
    sol = Solver(nlp, opts, expand=expand).solve(guess=guess)
    return StrategyResult(
        "simultaneous",
        sol,
        sol.success,
        sol.status,
        sol.iterations,
        0.0,
        [stage_summary("simultaneous", sol)],
    )
