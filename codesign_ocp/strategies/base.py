"""What every co-design strategy returns, and the registry of strategies by name."""

from __future__ import annotations

import inspect
import time
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from contextlib import contextmanager
from contextvars import ContextVar
from dataclasses import dataclass, field
from typing import Any

from ..errors import InputError, ProblemError
from ..problem import Problem
from ..solution import Solution
from .options import DECLARED, Option, resolve


@dataclass
class StrategyResult:
    """The outcome of a strategy: final design, its cost on the full problem, status, timing.

    `solution` is the full problem's Solution at the final design (what result files and plots
    show); `stages` lists each sub-solve (name, status, objective, iterations, time);
    `interrupted`: stopped early (Ctrl-C, a time limit), `solution` being the point reached.
    """

    strategy: str
    solution: Solution
    success: bool
    status: str
    iterations: int
    time_s: float
    stages: list[dict] = field(default_factory=list)
    interrupted: bool = False

    @property
    def objective(self) -> float:
        """The full problem's objective at the final solution."""
        return self.solution.objective

    @property
    def design(self) -> dict[str, float]:
        """The final design by name."""
        return self.solution.design

    def trajectory(self, name: str, t, scenario: str | None = None):
        """`Solution.trajectory` of the final solution."""
        return self.solution.trajectory(name, t, scenario)

    def plot(self, scenario: str | None = None, path=None):
        """`Solution.plot` of the final solution."""
        return self.solution.plot(scenario, path)

    def to_dataframe(self, scenario: str | None = None):
        """`Solution.to_dataframe` of the final solution."""
        return self.solution.to_dataframe(scenario)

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
                "interrupted": self.interrupted,
            }
        )
        return d


StrategyFn = Callable[..., StrategyResult]
STRATEGIES: dict[str, StrategyFn] = {}
#: the strategies that `codesign compare` runs by default (the ways of searching plant and
#: control); the others are ways of getting one solve to converge (continuation)
COMPARED: list[str] = []


def check_strategy_name(name: str, file: str | None = None, location: str = "--strategy") -> None:
    """InputError naming `location` (and `file`) unless `name` is a registered strategy."""
    if name not in STRATEGIES:
        raise InputError(
            f"unknown strategy {name!r}; choose one of " + ", ".join(sorted(STRATEGIES)),
            file=file,
            location=location,
        )


def register(
    name: str, compared: bool = True, options: Sequence[Option] = ()
) -> Callable[[StrategyFn], StrategyFn]:
    """Register a strategy with its declared options (strategies.options): the function takes
    (problem, transcription, solver_options, *, guess, <each option>), no option defaults of
    its own, so that the declaration is the one place they are written."""

    def deco(fn: StrategyFn) -> StrategyFn:
        params = inspect.signature(fn).parameters
        taken = [n for n, p in params.items() if p.kind is inspect.Parameter.KEYWORD_ONLY]
        declared = [o.name for o in options]
        if sorted(taken) != sorted(["guess", *declared]):
            raise TypeError(
                f"strategy {name!r}: keyword parameters {taken} do not match its declared "
                f"options {declared} (and guess)"
            )
        STRATEGIES[name] = fn
        DECLARED[name] = tuple(options)
        if compared and name not in COMPARED:
            COMPARED.append(name)
        return fn

    return deco


def refinable(name: str) -> bool:
    """Whether strategy `name` takes mesh refinement (declares the option `refine`)."""
    return any(o.name == "refine" for o in DECLARED.get(name, ()))


def stage_summary(name: str, sol: Solution) -> dict:
    """One stage of a strategy as result files list it."""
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
    time_limit_s: float | None = None,
    guess: Any = None,
    **options: Any,
) -> StrategyResult:
    """Run the strategy `name` on `problem` (transcription: scheme, degree; IPOPT options;
    `options`: the strategy's own, checked against its declaration, defaults filled in:
    OptionError for an unknown one or a bad value; `guess`: the initial point, see
    `Solver.solve`).

    `time_limit_s`: wall-clock limit of the whole strategy; when it passes, the running IPOPT
    solve stops at its next iteration and the result is the point reached, marked so (as after
    Ctrl-C). A solve stuck inside one factorization is only ended by running the strategy in a
    child process (`strategies.isolated.run_isolated`).

    BLAS and OpenMP run on one thread (`threads.one_thread`): the strategies' dense products
    are small (condensed QPs, MPC windows), and threads waiting for a busy core made them up to
    100x slower.
    """
    fn = STRATEGIES.get(name)
    if fn is None:
        raise ProblemError(f"unknown strategy {name!r}; choose one of " + ", ".join(STRATEGIES))
    from ..solver import SolveInterrupted
    from ..stopping import time_limit
    from ..threads import one_thread

    options = resolve(name, options)
    t = time.perf_counter()
    record = _StageRecord()
    token = _RUNNING.set(record)
    try:
        with one_thread(), time_limit(time_limit_s):
            res = fn(
                problem,
                dict(transcription or {}),
                dict(solver_options or {}),
                guess=guess,
                **options,
            )
    except SolveInterrupted as stop:  # keep what the stopped solve had reached
        res = interrupted_result(name, stop.solution, stop.reason, record.stages)
    finally:
        _RUNNING.reset(token)
    res.time_s = time.perf_counter() - t
    return res


class ReportedStages(list):
    """A strategy's stages list that hands each stage, as it is recorded, to `STAGE_SINK`
    (if set): a strategy run in a child process so hands its finished stages (a design
    search's, with the design it found) to the parent, which keeps them when the child dies
    before its result (`strategies.isolated`)."""

    def append(self, stage: dict) -> None:
        super().append(stage)
        _report([stage])

    def extend(self, stages: Iterable[dict]) -> None:
        new = list(stages)
        super().extend(new)
        _report(new)

    def __iadd__(self, stages: Iterable[dict]) -> ReportedStages:
        self.extend(stages)
        return self


#: called with each stage a strategy records (`running_stages`), as it is recorded; the
#: child process of `strategies.isolated.run_isolated` sets it to send the stage to its parent
STAGE_SINK: Callable[[dict], None] | None = None


def _report(stages: Sequence[dict]) -> None:
    if STAGE_SINK is not None:
        for stage in stages:
            STAGE_SINK(stage)


class _StageRecord:
    """The stages list of the strategy `run_strategy` is running (taken by its first
    `running_stages` call)."""

    def __init__(self) -> None:
        self.stages: list[dict] = ReportedStages()
        self.taken = False


_RUNNING: ContextVar[_StageRecord | None] = ContextVar("running_stages", default=None)


def running_stages(first: Sequence[dict] = ()) -> list[dict]:
    """The list a strategy records its stages in (starting with `first`). When a solve stops
    the strategy early (Ctrl-C, a time limit, SIGTERM), its result keeps the stages recorded
    before the stop (a design search's, say). Outside `run_strategy`, or at a second call
    within one strategy run, a list of its own."""
    record = _RUNNING.get()
    if record is None or record.taken:
        return list(first)
    record.taken = True
    record.stages.extend(first)
    return record.stages


def interrupted_result(
    name: str, sol: Solution, reason: str, earlier: Sequence[dict] = ()
) -> StrategyResult:
    """The result of a strategy stopped early: the point reached, its reason as the status;
    `earlier`: the stages completed before the stop."""
    stage = {**stage_summary("stopped", sol), "status": reason}
    stages = [*earlier, stage]
    return StrategyResult(name, sol, False, reason, sol.iterations, 0.0, stages, True)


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
        require_plant: bool = True,
    ) -> None:
        from ..setup_cache import transcribe
        from ..solver import Solver

        opts = dict(solver_options)
        expand = bool(opts.pop("expand", False))
        self.problem = problem
        self.transcription, self.solver_options, self.expand = dict(transcription), opts, expand
        self.nlp = transcribe(problem, dict(transcription))
        self.solver = Solver(self.nlp, opts, expand=expand)
        self.plant = [v.name for v in problem.designs if v.group == plant_group]
        self.control = [v.name for v in problem.designs if v.group != plant_group]
        if require_plant and not self.plant:
            raise ProblemError(f"this strategy needs design variables in group {plant_group!r}")
        self._passive: dict[float, Solution] = {}

    def passive(self, passive_input: float = 0.0, guess: Any = None) -> tuple[Solution, bool]:
        """The plant-only solve with the control held passive (inputs at `passive_input`,
        control parameters at their initial values), and whether it was reused: from the
        default guess it is solved once per setup, since several strategies start from it."""
        key = float(passive_input)
        if guess is None and key in self._passive:
            return self._passive[key], True
        sol = self.solver.solve(
            guess=guess,
            fixed=self.initial(self.control),
            fix_controls=passive_input if self.nlp.nu else None,
        )
        if guess is None:
            self._passive[key] = sol
        return sol, False

    def initial(self, names: list[str]) -> dict[str, float]:
        start = self.problem.initial_design()
        return {n: start[n] for n in names}

    @staticmethod
    def values(sol: Solution, names: list[str]) -> dict[str, float]:
        """Design values by name from a Solution."""
        return {n: sol.design[n] for n in names}


_SHARED: dict[tuple, CoDesignSetup] | None = None


@contextmanager
def shared_setups() -> Iterator[None]:
    """Within this block, strategies run on the same problem, transcription and solver options
    share one CoDesignSetup: one NLP build, one IPOPT set-up, one passive solve (used by
    `codesign compare`, where each strategy would otherwise rebuild the same NLP)."""
    global _SHARED
    previous, _SHARED = _SHARED, {}
    try:
        yield
    finally:
        _SHARED = previous


def setup_for(
    problem: Problem,
    transcription: Mapping[str, Any],
    solver_options: Mapping[str, Any],
    plant_group: str = "plant",
    require_plant: bool = True,
) -> CoDesignSetup:
    """A CoDesignSetup for these arguments: a new one, or inside `shared_setups` the shared one."""
    if _SHARED is None:
        return CoDesignSetup(problem, transcription, solver_options, plant_group, require_plant)
    key = (
        id(problem),
        repr(sorted(dict(transcription).items())),
        repr(sorted(dict(solver_options).items())),
        plant_group,
    )
    setup = _SHARED.get(key)
    if setup is None:
        setup = CoDesignSetup(problem, transcription, solver_options, plant_group, False)
        _SHARED[key] = setup
    if require_plant and not setup.plant:
        raise ProblemError(f"this strategy needs design variables in group {plant_group!r}")
    return setup
