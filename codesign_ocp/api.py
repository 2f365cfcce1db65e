"""The Python front door: load, solve, compare and simulate as the CLI does, in a notebook.

Each function returns the object the CLI writes its files from (a `ProblemSpec`, a
`StrategyResult` whose `.solution` is a `Solution`, a `Comparison`, `Simulation`s) and, given
`out=`, writes the same run folder.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from .errors import ProblemError
from .io.loader import ProblemSpec, load_problem
from .problem import Problem
from .simulation import Simulation
from .simulation import simulate as _simulate
from .solution import Solution
from .strategies import StrategyResult, run_strategy
from .strategies.base import refinable


def load(path: str | Path, set: Mapping[str, Any] | None = None) -> ProblemSpec:  # noqa: A002
    """A problem file with overrides, as `--set KEY=VALUE` gives them: set={"scenarios.0.N": 50}.

    Raises InputError naming the file, line and key of a mistake."""
    overrides = []
    for key, value in (set or {}).items():
        text = value if isinstance(value, str) else yaml.safe_dump(value, default_flow_style=True)
        overrides.append(f"{key}={text.replace(chr(10) + '...', '').strip()}")
    return load_problem(path, overrides)


def _parts(target: Problem | ProblemSpec, scheme, degree, options) -> tuple:
    """(problem, transcription, solver options, spec or None) of a Problem or a loaded file."""
    if isinstance(target, ProblemSpec):
        transcription = dict(target.transcription)
        opts = dict(target.solver_options)
        problem, spec = target.problem, target
    elif isinstance(target, Problem):
        transcription, opts, problem, spec = {"scheme": "radau", "degree": 3}, {}, target, None
    else:
        raise ProblemError(f"expected a Problem or a loaded problem file, got {type(target)}")
    if scheme is not None:
        transcription["scheme"] = scheme
    if degree is not None:
        transcription["degree"] = degree
    opts.update(options or {})
    return problem, transcription, opts, spec


def solve(
    target: Problem | ProblemSpec,
    *,
    strategy: str | None = None,
    scheme: str | None = None,
    degree: int | None = None,
    options: Mapping[str, Any] | None = None,
    refine: Mapping[str, Any] | bool | None = None,
    guess: Any = None,
    out: str | Path | None = None,
    **strategy_options: Any,
) -> StrategyResult:
    """Solve a Problem (default: Radau-3, simultaneous) or a loaded file (its own settings).

    scheme, degree, IPOPT `options` and the strategy override the file's; `refine`: True or
    {tol, max_rounds, max_split} for mesh refinement (simultaneous or continuation); `out`:
    also write the run folder `codesign solve` writes. The result's `.solution` is the full
    Solution."""
    problem, transcription, opts, spec = _parts(target, scheme, degree, options)
    name = strategy or (spec.strategy if spec is not None else "simultaneous")
    kw = dict(spec.strategy_options) if spec is not None and name == spec.strategy else {}
    kw.update(strategy_options)
    ref = spec.refine if spec is not None else None
    if refine:
        ref = {**(ref or {}), **(refine if isinstance(refine, Mapping) else {})}
    if ref is not None:
        if not refinable(name):
            raise ProblemError(
                f"mesh refinement runs with strategy simultaneous or continuation, not {name}"
            )
        kw["refine"] = ref
    if guess is not None:
        kw["guess"] = guess
    result = run_strategy(name, problem, transcription, opts, **kw)
    if out is not None:
        from .report import run_folder as rf

        rf.write_solve_folder(
            Path(out), result, spec.config if spec is not None else None, ["python"]
        )
    return result


@dataclass
class Comparison:
    """What `compare` found: `summary` is comparison.json's content, `results` each run's
    StrategyResult by label (None where the run failed)."""

    summary: dict
    results: dict[str, StrategyResult | None] = field(default_factory=dict)


def compare(
    spec: ProblemSpec,
    strategies: Sequence[str] | None = None,
    jobs: int = 1,
    out: str | Path | None = None,
) -> Comparison:
    """Run several strategies (labels as `codesign compare --strategies` takes them, e.g.
    "nested_mpc:horizon_s=0.1"; default: every co-design strategy) on a loaded file, with
    re-simulations; `out`: also write the comparison folder."""
    import time

    from .report import compare as cmp
    from .strategies import COMPARED

    pub = cmp.published(spec.config)
    runs = (
        [cmp.parse_run(s) for s in strategies]
        if strategies
        else cmp.default_runs(list(COMPARED), pub["objective"])
    )
    t = time.perf_counter()
    outcomes = cmp.run_all(spec, runs, jobs=jobs)
    cmp.add_resimulations(spec.problem, outcomes)
    summary = cmp.comparison(spec, outcomes, ["python"], time.perf_counter() - t, jobs)
    if out is not None:
        from .atomic import staged_folder

        with staged_folder(Path(out), "compare") as tmp:
            cmp.write(tmp, summary, outcomes, spec.problem)
    return Comparison(summary, {oc.run.label: oc.result for oc in outcomes})


def simulate(
    target: Problem | ProblemSpec,
    scenario: str | None = None,
    *,
    solution: Solution | StrategyResult | None = None,
    design: Mapping[str, float] | None = None,
    controls: Mapping[str, Any] | None = None,
    **kw: Any,
) -> Simulation | dict[str, Simulation]:
    """Integrate the model (CVODES; IDAS with algebraics): one scenario, or every scenario
    (a dict by name). With `solution`: its design and its controls followed exactly (the
    re-simulation check); else `design` and `controls` as `simulation.simulate` takes them
    (default: the initial design, the scenario's guesses of the inputs)."""
    problem = target.problem if isinstance(target, ProblemSpec) else target
    if isinstance(solution, StrategyResult):
        solution = solution.solution
    names = [scenario] if scenario is not None else [s.name for s in problem.scenarios]
    out = {}
    for name in names:
        sc = next((s for s in problem.scenarios if s.name == name), None)
        if sc is None:
            raise ProblemError(f"simulate: no scenario {name!r}")
        if solution is not None:
            d, u = dict(solution.design), solution.control_profiles(name)
        else:
            d = dict(design or {})
            u = (
                dict(controls)
                if controls is not None
                else {c.name: sc.guess[c.name] for c in problem.controls if c.name in sc.guess}
            )
        out[name] = _simulate(problem, sc, design=d, controls=u, **kw)
    return out[scenario] if scenario is not None else out
