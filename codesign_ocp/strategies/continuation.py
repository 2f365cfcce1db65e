"""Simultaneous co-design by a sequence of warm-started solves of the one NLP (any problem).

For closed loops where a single solve from the initial design stalls (large design steps
break the loop's trajectory faster than IPOPT can restore it), the same simultaneous NLP is
solved in stages:

0. ``design_search: hook``: the model's own cheap search of the design first (the problem's
   ``design_search`` extension, `problem.Extensions`: ``(parameters) -> {"design": {...}, "x0":
   {...}, "stage": {...}, "guess": {scenario: {variable: (t, values)}}}``, e.g. a single
   shooting over the design
   variables of a reduced model); the NLP then starts from that design and the search's
   trajectory (``guess``; else the simulation from ``x0``) instead of the initial design: the
   NLP refines a design a cheaper method found, and all that follows is the same; the search's
   stage holds the design it found (``design``), which is kept when the NLP does not finish
   (the solving process crashed or was killed: `strategies.isolated`);
1. ``start``: the trajectory at the initial design — ``simulation`` (the generic CVODES
   simulation of the problem, sampled at every collocation point), ``scheme`` (the
   transcription's own equations stepped interval by interval, `stepping.scheme_guess`) or
   ``problem`` (the problem's guesses), with the NLP parameters ``start_parameters`` if given
   (a softer smoothing for the integrator); then a solve with every design variable fixed,
   which makes the start a point of the NLP (``fixed_start: false``: the first solve already
   lets the design move in its first box, for an initial design that violates a constraint);
2. ``design_step`` > 0: trust-region steps on the design — each solve lets every design
   variable move by at most ``design_step`` x its bound range around the last design; a
   successful step that ends at the edge of its box grows the box (x ``step_growth``), a failed
   one shrinks it (x ``step_shrink``), the box never exceeding ``max_design_step``; each
   solve is an IPOPT warm start from the last (point and multipliers; ``warm: false`` for
   cold starts) capped at ``step_max_iter`` IPOPT iterations if given (a step that needs more
   counts as failed: cheaper than a long restoration phase); ``restore: true``: a failed
   step's design is simulated (CVODES) and solved with the design fixed there, and kept if
   that lowers the objective (the step's direction, feasibility from the simulation; that
   solve capped at ``restore_max_iter`` iterations if given); the box is then kept;
   it stops when a step ends inside
   its box (a local optimum of the full problem) or after ``max_steps``;
3. ``parameter`` / ``values``: a continuation in one NLP parameter (a smoothing sharpness),
   each solve warm-started from the last; stages 1–2 run at ``values[0]``;
4. a last solve with the full design bounds from the final point: the reported solution;
5. ``refine`` ({tol, max_rounds, max_split}; ``solver.refine`` or ``--refine`` sets it): the
   final solution refined over new meshes (`codesign_ocp.refine`, round 0 being that solution,
   every round at the last parameter values), the refined one reported;
6. if the problem has a ``validation`` extension (``(design) -> dict``) and ``validate`` is
   set, its record is stored as ``validation`` in the result (summary.json of a run);
7. ``validated_choice`` (with ``design_search: hook``, without ``refine``): when the final
   design breaks a limit of that validation, the NLP is solved again from the search's
   trajectory with each design variable within ``choice_box`` x its bound range of the
   searched design, and that design is reported if its validation holds every limit, with
   ``design_source`` saying why and the NLP's own optimum and its validation under
   ``nlp_optimum``. The NLP's model is a reduced one (a tether at rest, say): an optimum a
   hair lower on it, far from the searched design, can break a limit of the validation
   model, and a reported design has to hold there. (The searched design itself is seldom a
   point of the NLP: the search's model is coarser still.)

Options come from the problem file's ``strategy.options``.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import ProblemError, SolveError
from ..problem import Problem
from ..solution import Solution
from .base import CoDesignSetup, StrategyResult, register, running_stages, stage_summary
from .options import Option
from .simultaneous import RefinedResult, refined_status, refinement_stages


@dataclass
class ContinuationResult(RefinedResult):
    """A StrategyResult with the problem's own validation of the final design (if any), and
    the mesh refinement's rounds (if refined)."""

    validation: dict | None = None
    design_source: str | None = None  # set when the reported design is not the NLP's optimum
    nlp_optimum: dict | None = None  # then: the NLP's optimum and its validation

    def to_dict(self) -> dict:
        """The result, with the problem's validation and the refinement if any."""
        d = super().to_dict()
        if self.validation is not None:
            d["validation"] = self.validation
        if self.design_source is not None:
            d["design_source"] = self.design_source
            d["nlp_optimum"] = self.nlp_optimum
        return d


def collocation_simulation_guess(
    setup: CoDesignSetup,
    parameters: dict,
    design: dict | None = None,
    x0_from: Solution | None = None,
    x0: dict | None = None,
) -> np.ndarray:
    """The problem simulated (CVODES) at its initial design (or `design`), sampled at every
    grid and interior point of the transcription, as a scaled NLP vector. `x0_from`: take each
    scenario's initial state from this solution (for a design whose start differs); `x0`:
    {state name: value}, the initial state of every scenario."""
    from ..simulation import simulate

    nlp = setup.nlp
    source: dict = {}
    for lay in nlp.layouts:
        sc = lay.scenario
        tt = np.unique(np.r_[lay.grid(sc.tf), nlp.interior_times(lay, sc.tf).ravel()])
        start = x0
        if x0_from is not None:
            X0 = x0_from.scenarios[sc.name].X[:, 0]
            start = {v.name: float(X0[i]) for i, v in enumerate(nlp.states)}
        sim = simulate(
            setup.problem,
            sc,
            design=design,
            x0=start,
            parameters=parameters,
            t_eval=tt,
            rtol=1e-7,
            atol=1e-8,
        )
        src = sim.guess_source()
        source.setdefault("__design__", {}).update(src["__design__"])
        source[sc.name] = src[sc.name]
    return nlp.initial_guess(source)


def _start(setup: CoDesignSetup, start: str, guess: Any, parameters: dict) -> tuple[Any, str]:
    if guess is not None or start == "problem":
        return guess, "problem guess"
    tried = []
    order = {"simulation": ("simulation", "scheme"), "scheme": ("scheme", "simulation")}
    for kind in order.get(start, (start,)):
        try:
            if kind == "simulation":
                return collocation_simulation_guess(setup, parameters), "simulation"
            if kind == "scheme":
                from ..stepping import scheme_guess

                return scheme_guess(setup.nlp, parameters=parameters), "scheme"
        except (RuntimeError, SolveError) as e:
            tried.append(f"{kind}: {str(e).splitlines()[0][:120]}")
            continue
        raise ProblemError(f"continuation: start {start!r} is not simulation, scheme or problem")
    return None, "problem guess (" + "; ".join(tried) + ")"


def _design_search(problem: Problem, parameters: dict) -> dict:
    """The model's own design search (``design_search: hook``: its design_search extension)."""
    hook = problem.extensions.design_search
    if hook is None:
        raise ProblemError(
            f"continuation: design_search: problem {problem.name!r} has no design_search "
            "extension (its model component sets one with problem.extend(design_search=...); "
            "formerly design_search_hook)"
        )
    t = time.perf_counter()
    found = dict(hook(dict(parameters)))
    found.setdefault(
        "stage",
        {
            "stage": "design search (the model's own)",
            "status": "done",
            "success": True,
            "objective": None,
            "iterations": 0,
        },
    )
    found["stage"].setdefault("time_solve_s", time.perf_counter() - t)
    found["stage"].setdefault("time_build_s", 0.0)
    return found


def _box(setup: CoDesignSetup, design: dict, delta: float) -> dict:
    out = {}
    for v in setup.nlp.designs:
        span = (v.ub - v.lb) * delta if np.isfinite(v.ub - v.lb) else abs(design[v.name]) * delta
        out[v.name] = (max(v.lb, design[v.name] - span), min(v.ub, design[v.name] + span))
    return out


def _at_edge(setup: CoDesignSetup, design: dict, box: dict, rtol: float = 1e-3, skip=()) -> bool:
    """True if some design variable ends on an edge of its box that is not its own bound."""
    for v in setup.nlp.designs:
        if v.name in skip:
            continue
        lo, hi = box[v.name]
        tol = rtol * max(hi - lo, 1e-12)
        x = design[v.name]
        if (x - lo < tol and lo > v.lb) or (hi - x < tol and hi < v.ub):
            return True
    return False


def _restore(
    setup: CoDesignSetup, trial: Solution, params: dict, stages: list, name: str, solver=None
) -> Solution:
    """A failed step's design made feasible: the closed loop simulated at that design (start
    from the trial's initial state), then the NLP solved with the design fixed there."""
    design = {k: float(v) for k, v in trial.design.items()}
    try:
        w = collocation_simulation_guess(setup, params, design=design, x0_from=trial)
    except (RuntimeError, SolveError, ValueError) as e:
        stages.append(
            {
                "stage": f"{name}: restore by simulation",
                "status": "simulation failed",
                "success": False,
                "objective": None,
                "iterations": 0,
                "error": str(e).strip().splitlines()[-1][:200],
            }
        )
        return trial
    sol = (solver or setup.solver).solve(guess=w, fixed=design, parameters=params)
    stages.append(stage_summary(f"{name}: restored (simulation, design fixed)", sol))
    return sol


def trust_region_steps(
    setup: CoDesignSetup,
    cur: Solution,
    params: dict,
    design_step: float,
    step_growth: float = 2.0,
    step_shrink: float = 0.5,
    min_step: float = 1e-3,
    max_steps: int = 40,
    fixed: dict | None = None,
    warm: bool = False,
    max_design_step: float = 1.0,
    step_solver=None,
    restore: bool = False,
    restore_solver=None,
) -> tuple[Solution, list[dict]]:
    """Solves with every free design variable in a box around the last design (see the module
    text); `fixed` designs stay put. Returns the last successful solution and the stages.
    `step_solver`, `restore_solver`: the Solvers of the steps and of the restorations
    (default: the setup's)."""
    stages = []
    solver = step_solver or setup.solver
    delta = min(float(design_step), float(max_design_step))
    for k in range(int(max_steps)):
        box = _box(setup, cur.design, delta)
        for n, v in (fixed or {}).items():
            box[n] = (float(v), float(v))
        trial = solver.solve(
            guess=cur.w, design_bounds=box, parameters=params, warm_start=cur if warm else None
        )
        stages.append(stage_summary(f"design step {k + 1} (box {delta:.3g})", trial))
        restored = False
        if restore and not trial.success and np.isfinite(trial.objective):
            trial = _restore(setup, trial, params, stages, f"design step {k + 1}", restore_solver)
            restored = True
        if trial.success and trial.objective <= cur.objective + 1e-9 * abs(cur.objective):
            cur = trial
            if restored:  # the coupled solve failed at this box size: keep it, go on
                continue
            if not _at_edge(setup, cur.design, box, skip=tuple(fixed or ())):
                break
            delta = min(delta * step_growth, float(max_design_step), 1.0)
        else:
            delta *= step_shrink
            if delta < min_step:
                break
    return cur, stages


def _capped_solver(nlp, solver_options: dict, max_iter):
    """A Solver of the same NLP and options with IPOPT's max_iter set (None: none needed)."""
    if max_iter is None:
        return None
    from ..solver import Solver

    opts = dict(solver_options or {})
    expand = bool(opts.pop("expand", False))
    return Solver(nlp, {**opts, "max_iter": int(max_iter)}, expand=expand)


OPTIONS = (
    Option(
        "start",
        "text",
        "simulation",
        "the first trajectory: a CVODES simulation, the scheme's own equations stepped, or the "
        "problem's guesses (the other of simulation and scheme is tried if one fails)",
        choices=("simulation", "scheme", "problem"),
    ),
    Option(
        "start_parameters",
        "mapping",
        None,
        "NLP parameter values of the start's simulation only (a softer smoothing, say)",
    ),
    Option(
        "fixed_start",
        "bool",
        True,
        "first solve with the design fixed at the start (false: already in the first box)",
    ),
    Option(
        "design_search",
        "text",
        None,
        "`hook`: start at the design the model's own design search finds (its design_search "
        "extension)",
        choices=("hook",),
    ),
    Option(
        "design_step",
        "number",
        0.0,
        "trust-region box around the last design, as a fraction of each bound range "
        "(0: no design steps)",
    ),
    Option("step_growth", "positive number", 2.0, "box growth after a step ending at its edge"),
    Option("step_shrink", "positive number", 0.5, "box shrink after a failed step"),
    Option("min_step", "positive number", 1e-3, "stop when the box is smaller than this"),
    Option("max_design_step", "positive number", 1.0, "the largest box"),
    Option("max_steps", "positive integer", 40, "at most this many design steps"),
    Option(
        "step_max_iter",
        "positive integer",
        None,
        "IPOPT iterations a design step may take (more: the step failed)",
    ),
    Option(
        "restore",
        "bool",
        False,
        "a failed step's design is simulated and solved fixed there; kept if it is better",
    ),
    Option("restore_max_iter", "positive integer", None, "IPOPT iterations of such a restoration"),
    Option("warm", "bool", True, "warm-start each step from the last (point and multipliers)"),
    Option(
        "parameter",
        "text",
        None,
        "an NLP parameter stepped through `values` (a smoothing sharpness, say)",
    ),
    Option("values", "numbers", None, "the parameter's values; steps and starts at the first"),
    Option(
        "validate",
        "bool",
        True,
        "run the model component's validation extension on the final design, if it has one",
    ),
    Option(
        "validated_choice",
        "bool",
        False,
        "if the final design breaks a limit of the validation, solve the NLP again near the "
        "searched design (`choice_box`); report that design if its validation holds",
    ),
    Option(
        "choice_box",
        "positive number",
        0.1,
        "validated_choice's box around the searched design, a fraction of each bound range",
    ),
    Option(
        "refine",
        "mapping",
        None,
        "mesh refinement of the final solution {tol, max_rounds, max_split} (solver.refine or "
        "--refine sets it)",
    ),
)


@register("continuation", compared=False, options=OPTIONS)
def continuation(
    problem: Problem,
    transcription: dict,
    solver_options: dict,
    *,
    guess: Any,
    start: str,
    parameter: str | None,
    values: list[float] | None,
    design_step: float,
    step_growth: float,
    step_shrink: float,
    min_step: float,
    max_steps: int,
    start_parameters: dict | None,
    validate: bool,
    warm: bool,
    fixed_start: bool,
    max_design_step: float,
    step_max_iter: int | None,
    restore: bool,
    restore_max_iter: int | None,
    design_search: str | None,
    refine: dict | None,
    validated_choice: bool,
    choice_box: float,
) -> StrategyResult:
    """The simultaneous NLP solved in stages (see the module docstring)."""
    setup = CoDesignSetup(problem, transcription, solver_options)
    solver, nlp = setup.solver, setup.nlp
    step_solver = _capped_solver(nlp, solver_options, step_max_iter)
    restore_solver = _capped_solver(nlp, solver_options, restore_max_iter)
    values = list(values or [])
    if parameter is not None:
        if parameter not in {v.name for v in nlp.params}:
            raise ProblemError(f"continuation: {parameter!r} is not a declared parameter")
        if not values:
            raise ProblemError("continuation: `values` is needed with `parameter`")
    params = {parameter: float(values[0])} if parameter else {}
    if validated_choice and design_search is None:
        raise ProblemError(
            "strategy.options.validated_choice: needs design_search: hook (it solves again "
            "near the searched design)"
        )
    if validated_choice and refine is not None:
        raise ProblemError(
            "strategy.options.validated_choice: cannot be combined with mesh refinement "
            "(solver.refine or --refine): the searched design's NLP is on the unrefined mesh"
        )
    stages = running_stages()
    t0 = time.perf_counter()
    fixed = problem.initial_design()
    alternative = None
    sim_params = {**params, **(start_parameters or {})}
    if design_search is not None:
        found = _design_search(problem, params)
        fixed = {**fixed, **found["design"]}
        # the design it found, in its stage: what is left if the NLP after it does not finish
        stages.append({**found["stage"], "design": dict(fixed)})
        t0 = time.perf_counter()
        if found.get("guess"):  # the search's own trajectory
            w0 = nlp.initial_guess({"__design__": fixed, **found["guess"]})
            how = "the design search's trajectory"
        else:
            w0 = collocation_simulation_guess(setup, sim_params, design=fixed, x0=found.get("x0"))
            how = "simulation at the searched design"
        if validated_choice:
            box, w_searched = _box(setup, fixed, float(choice_box)), w0
            alternative = (
                f"design within {float(choice_box):g} of each range of the searched design",
                lambda: solver.solve(guess=w_searched, design_bounds=box, parameters=params),
            )
    else:
        w0, how = _start(setup, start, guess, sim_params)
    stages.append(_done_stage(f"start: {how}", time.perf_counter() - t0))
    if design_search is not None and not fixed_start and design_step <= 0:
        # straight to the full problem from the search's design and trajectory
        final = solver.solve(guess=w0, parameters=params)
        stages.append(stage_summary("full design bounds, from the searched design", final))
        return _result(
            problem, final, stages, validate, _refined(setup, final, params, refine), alternative
        )
    if fixed_start or design_step <= 0:
        cur = solver.solve(guess=w0, fixed=fixed, parameters=params)
        label = "searched design fixed" if design_search else "initial design fixed"
        stages.append(stage_summary(label, cur))
    else:  # the initial design may violate a path constraint: start in its box, free
        box = _box(setup, fixed, float(design_step))
        cur = solver.solve(guess=w0, design_bounds=box, parameters=params)
        stages.append(stage_summary(f"first design step (box {design_step:g})", cur))
    best = cur
    if design_step > 0 and cur.success:
        best, steps = trust_region_steps(
            setup,
            cur,
            params,
            design_step,
            step_growth,
            step_shrink,
            min_step,
            max_steps,
            warm=warm,
            max_design_step=max_design_step,
            step_solver=step_solver,
            restore=bool(restore),
            restore_solver=restore_solver,
        )
        stages += steps
    best_params, continued = dict(params), False
    for v in values[1:]:
        trial = solver.solve(guess=best.w, parameters={parameter: float(v)})
        stages.append(stage_summary(f"{parameter} = {v:g}", trial))
        if not trial.success:
            break
        best, best_params, continued = trial, {parameter: float(v)}, True
    if continued or (best.success and design_step <= 0 and best is not cur):
        final = best
    else:  # the full problem from the last good point
        final = solver.solve(
            guess=best.w, parameters=best_params, warm_start=best if warm and best.success else None
        )
        stages.append(stage_summary("full design bounds", final))
    refinement = _refined(setup, final, best_params, refine)
    return _result(problem, final, stages, validate, refinement, alternative)


def _refined(setup: CoDesignSetup, final: Solution, params: dict, options: dict | None):
    """The mesh refinement of the final solution (None without `refine`, or when that solve
    failed: nothing to refine)."""
    if options is None or not final.success:
        return None
    from ..refine import refine as refine_mesh

    return refine_mesh(
        setup.problem,
        setup.transcription,
        setup.solver_options,
        first=final,
        parameters=params,
        expand=setup.expand,
        **options,
    )


def _validation(hook, design: dict) -> dict:
    """The problem's validation of `design` (a single record gets its time, ``time_s``)."""
    t = time.perf_counter()
    check = dict(hook(dict(design)))
    if "cost" in check:
        check["time_s"] = time.perf_counter() - t
    return check


def _beside_nlp(check: dict, sol: Solution) -> dict:
    """`check` with each record beside the NLP's own cost of its case: the one marked
    `same_as_nlp` (or a single record) beside the objective, one marked `nlp_scenario` beside
    that scenario's cost terms (an NLP of several scenarios)."""
    for rec in _records(check).values():
        if rec.get("nlp_scenario") in sol.objective_terms:
            nlp_cost = sum(sol.objective_terms[rec["nlp_scenario"]].values())
        elif rec is check or rec.get("same_as_nlp"):
            nlp_cost = sol.objective
        else:
            continue
        rec.setdefault("nlp_objective", nlp_cost)
        if isinstance(rec.get("cost"), float) and nlp_cost:
            rec["relative_difference"] = (rec["cost"] - nlp_cost) / abs(nlp_cost)
    return check


def _done_stage(name: str, seconds: float, status: str = "done", success: bool = True) -> dict:
    """A stage that is not an NLP solve (a start, a validation), as result files list it."""
    return {"stage": name, "status": status, "success": success, "objective": None,
            "iterations": 0, "time_build_s": 0.0, "time_solve_s": seconds}  # fmt: skip


def _records(check: dict) -> dict[str, dict]:
    """The validation's records by case (a single record: case "")."""
    if "cost" in check:
        return {"": check}
    return {k: v for k, v in check.items() if isinstance(v, dict)}


def _broken(name: str, lim: dict) -> str:
    """One broken limit of a validation record, in words."""
    if "min" in lim and lim["min"] < lim["lb"]:
        return f"{name} {lim['min']:.4g} below {lim['lb']:g} at t = {lim['t_min']:.4g} s"
    return f"{name} {lim['max']:.4g} above {lim['ub']:g} at t = {lim['t_max']:.4g} s"


def broken_limits(check: dict) -> list[str]:
    """What a validation says failed, case by case ("long: ground_clearance 0.0019 below 1 at
    t = 129.2 s"); empty when every record holds its limits (a record without
    ``within_limits`` holds)."""
    out = []
    for case, rec in _records(check).items():
        if rec.get("within_limits", True) is True:
            continue
        where = f"{case}: " if case else ""
        bad = [_broken(name, lim) for name, lim in (rec.get("limits") or {}).items()
               if not lim.get("ok", True)]  # fmt: skip
        if not rec.get("completed", True):
            bad.insert(0, str(rec.get("message") or "did not complete"))
        out.append(where + ("; ".join(bad) or "not within limits"))
    return out


def _result(
    problem: Problem,
    sol: Solution,
    stages: list,
    validate: bool,
    refinement=None,
    alternative: tuple[str, Any] | None = None,
) -> StrategyResult:
    """The strategy's result, with the problem's own check of the design if it has one (e.g.
    re-simulation with a finer model); a refinement's final solution in place of `sol`.
    `alternative`: (its name, a solve of the NLP near the searched design), reported instead
    when the final design breaks a validated limit and that solve's design does not."""
    status = sol.status
    if refinement is not None:
        stages += refinement_stages(refinement.rounds[1:])  # round 0 is `sol`, already a stage
        sol, status = refinement.solution, refined_status(refinement)
    hook = problem.extensions.validation
    check = _beside_nlp(_validation(hook, sol.design), sol) if validate and hook else None
    source = optimum = None
    broken = broken_limits(check) if check is not None and alternative is not None else []
    if broken:
        name, solve_near = alternative
        near = solve_near()
        stages.append(stage_summary(f"{name} (the NLP's optimum breaks a limit)", near))
        if near.success:
            t = time.perf_counter()
            other = _validation(hook, near.design)
            held = not broken_limits(other)
            stages.append(
                _done_stage(
                    "validation of that design",
                    time.perf_counter() - t,
                    "within limits" if held else "limits broken",
                    held,
                )
            )
            if held:
                optimum = {
                    "design": dict(sol.design),
                    "objective": sol.objective,
                    "status": status,
                    "broken_limits": broken,
                    "validation": check,
                }
                source = (
                    f"the NLP with the {name} (objective {near.objective:.6g}): the NLP's "
                    f"optimum (objective {sol.objective:.6g}) breaks a limit of the validation "
                    "model (" + "; ".join(broken) + "), this design holds them all"
                )
                sol, status, check = near, near.status, _beside_nlp(other, near)
    return ContinuationResult(
        "continuation",
        sol,
        bool(sol.success),
        status,
        sum(int(s["iterations"] or 0) for s in stages),
        0.0,
        stages,
        refinement=refinement,
        validation=check,
        design_source=source,
        nlp_optimum=optimum,
    )
