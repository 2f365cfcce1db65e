"""Simultaneous co-design (thesis 1.7): one NLP in plant, control parameters, inputs and states."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from ..problem import Problem
from ..refine import Refinement
from ..refine import refine as refine_mesh
from .base import StrategyResult, register, setup_for, stage_summary
from .options import Option


@dataclass
class RefinedResult(StrategyResult):
    """A simultaneous solve refined over several meshes: the rounds and the final mesh."""

    refinement: Refinement | None = None

    def to_dict(self) -> dict:
        """The result, with the refinement rounds if any."""
        d = super().to_dict()
        if self.refinement is not None:
            d["refinement"] = self.refinement.to_dict()
        return d


@register(
    "simultaneous",
    options=(
        Option(
            "refine",
            "mapping",
            None,
            "mesh refinement {tol, max_rounds, max_split} (solver.refine or --refine sets it)",
        ),
    ),
)
def simultaneous(
    problem: Problem,
    transcription: dict,
    solver_options: dict,
    *,
    guess: Any,
    refine: dict | None,
) -> StrategyResult:
    """One NLP; with `refine` ({tol, max_rounds, max_split}) solved again on refined meshes
    until the estimated error of every interval is at most tol (codesign_ocp.refine)."""
    if refine is not None:
        return _refined(problem, transcription, solver_options, guess, refine)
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


def _refined(problem, transcription, solver_options, guess, options) -> RefinedResult:
    opts = dict(solver_options)
    expand = bool(opts.pop("expand", False))
    ref = refine_mesh(problem, transcription, opts, guess=guess, expand=expand, **options)
    sol = ref.solution
    return RefinedResult(
        "simultaneous",
        sol,
        sol.success,
        refined_status(ref),
        sum(r.iterations for r in ref.rounds),
        0.0,
        refinement_stages(ref.rounds),
        refinement=ref,
    )


def refinement_stages(rounds: list) -> list[dict]:
    """The rounds of a mesh refinement as strategy stages (mesh size and largest error)."""
    return [
        {
            "stage": f"round {r.round}: {sum(r.intervals.values())} intervals",
            "status": r.status,
            "success": r.success,
            "objective": r.objective,
            "iterations": r.iterations,
            "time_build_s": r.time_build_s,
            "time_solve_s": r.time_solve_s,
            "max_error": r.max_error,
        }
        for r in rounds
    ]


def refined_status(ref: Refinement) -> str:
    """The final solve's status, saying so when the refinement stopped before tol."""
    sol = ref.solution
    return sol.status if ref.converged or not sol.success else f"{sol.status} (tol not met)"
