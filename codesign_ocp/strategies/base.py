"""What every co-design strategy returns, and the registry of strategies by name."""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

from ..errors import ProblemError
from ..problem import Problem
from ..solution import Solution


@dataclass
class StrategyResult:
    """The outcome of a strategy: final design, its cost on the full problem, status, timing.

    `solution` is the full problem's Solution at the final design (what result files and plots
    show); `stages` lists each sub-solve (name, status, objective, iterations, time).
    """

    strategy: str
    solution: Solution
    success: bool
    status: str
    iterations: int
    time_s: float
    stages: list[dict] = field(default_factory=list)

    @property
    def objective(self) -> float:
        return self.solution.objective

    @property
    def design(self) -> dict[str, float]:
        return self.solution.design

    def to_dict(self) -> dict:
        d = self.solution.to_dict()
        d.update(
            {
                "strategy": self.strategy,
                "status": self.status,
                "success": self.success,
                "iterations": self.iterations,
                "time_s": self.time_s,
                "stages": self.stages,
            }
        )
        return d


StrategyFn = Callable[..., StrategyResult]
STRATEGIES: dict[str, StrategyFn] = {}


def register(name: str) -> Callable[[StrategyFn], StrategyFn]:
    def deco(fn: StrategyFn) -> StrategyFn:
        STRATEGIES[name] = fn
        return fn

    return deco


def stage_summary(name: str, sol: Solution) -> dict:
    return {
        "stage": name,
        "status": sol.status,
        "success": sol.success,
        "objective": sol.objective,
        "iterations": sol.iterations,
        "time_build_s": sol.time_build_s,
        "time_solve_s": sol.time_solve_s,
    }


def run_strategy(
    name: str,
    problem: Problem,
    transcription: Mapping[str, Any] | None = None,
    solver_options: Mapping[str, Any] | None = None,
    **options: Any,
) -> StrategyResult:
    """Run the strategy `name` on `problem` (transcription: scheme, degree; IPOPT options)."""
    fn = STRATEGIES.get(name)
    if fn is None:
        raise ProblemError(f"unknown strategy {name!r}; choose one of " + ", ".join(STRATEGIES))
    from ..solver import SolveInterrupted

    t = time.perf_counter()
    try:
        res = fn(problem, dict(transcription or {}), dict(solver_options or {}), **options)
    except SolveInterrupted as stop:  # Ctrl-C: keep what the interrupted solve had reached
        sol = stop.solution
        res = StrategyResult(
            name,
            sol,
            False,
            f"interrupted ({sol.status})",
            sol.iterations,
            0.0,
            [stage_summary("interrupted", sol)],
        )
    res.time_s = time.perf_counter() - t
    return res


class CoDesignSetup:
    """The full problem's NLP and solver, with its design variables split into plant and control.

    Every strategy searches parts of this one NLP (fixing the rest), so that each stage's result
    is a point of the full problem and its cost is the full problem's cost.
    """

    def __init__(
        self,
        problem: Problem,
        transcription: Mapping[str, Any],
        solver_options: Mapping[str, Any],
        plant_group: str = "plant",
    ) -> None:
        from ..nlp import TranscribedNLP
        from ..solver import Solver

        opts = dict(solver_options)
        expand = bool(opts.pop("expand", False))
        self.problem = problem
        self.nlp = TranscribedNLP(problem, **dict(transcription))
        self.solver = Solver(self.nlp, opts, expand=expand)
        self.plant = [v.name for v in problem.designs if v.group == plant_group]
        self.control = [v.name for v in problem.designs if v.group != plant_group]
        if not self.plant:
            raise ProblemError(f"this strategy needs design variables in group {plant_group!r}")

    def initial(self, names: list[str]) -> dict[str, float]:
        return {n: self.problem.variables[n].init for n in names}

    @staticmethod
    def values(sol: Solution, names: list[str]) -> dict[str, float]:
        return {n: sol.design[n] for n in names}
