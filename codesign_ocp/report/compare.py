"""`codesign compare`: several co-design strategies on one problem, beside published values.

Each run is a registered strategy with options (`nested_mpc:horizon_s=0.1`). The comparison holds,
per run, the cost and its terms, the design and the derived quantities (a spring rate, say),
status, iterations and times; it is written as `comparison.json` and `comparison.md` (costs beside
the published ones, the orderings that co-design theory predicts, the design between its bounds)
with figures. Published values come from the file's `model.options.published` (`objective`,
`design`, `derived` by run label) and its `reference` (for the file's own strategy).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import casadi as ca
import numpy as np
import yaml

from ..errors import InputError

if TYPE_CHECKING:
    from ..io.loader import ProblemSpec
    from ..problem import Problem
    from ..strategies import StrategyResult

JSON_NAME = "comparison.json"
MARKDOWN_NAME = "comparison.md"
FIGURES = "figures"
#: a design constraint within this (scaled) distance of a bound is reported as active
ACTIVE_TOL = 1e-6
#: published values agree when within this relative difference (the issue's 0.5 %)
AGREE_RTOL = 5e-3
#: the order of the thesis (from no co-design to the full problem), then the nested variants
ORDER = ("passive", "sequential", "iterative", "simultaneous", "nested", "nested_qp", "nested_mpc")


# ---- runs ---------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Run:
    """One strategy with its options; `label` names it in tables (`name:key=value,...`)."""

    strategy: str
    options: tuple[tuple[str, Any], ...] = ()

    @property
    def label(self) -> str:
        """The run's name in tables: strategy[:key=value,...]."""
        if not self.options:
            return self.strategy
        return self.strategy + ":" + ",".join(f"{k}={v}" for k, v in self.options)


def parse_run(text: str) -> Run:
    """`name` or `name:key=value,key=value` (values read as YAML: numbers, booleans, strings)."""
    from ..io.loader import YamlLoader  # YAML 1.2 numbers: 1e3 is a float

    name, _, rest = str(text).strip().partition(":")
    if not name.isidentifier():
        raise InputError(
            f"{text!r}: expected a strategy name, optionally followed by :key=value,...",
            location="--strategies",
        )
    opts = []
    for part in filter(None, (p.strip() for p in rest.split(","))):
        key, eq, value = part.partition("=")
        if not eq or not key.strip().isidentifier():
            raise InputError(f"{text!r}: option {part!r} is not key=value", location="--strategies")
        opts.append((key.strip(), yaml.load(value.strip(), Loader=YamlLoader)))
    run = Run(name, tuple(opts))
    check_options(run)
    return run


def check_options(run: Run, own: Mapping[str, Any] | None = None) -> None:
    """InputError (at --strategies) if the run's options, over `own` (the file's options of
    its strategy), do not match the strategy's declaration."""
    from ..strategies import STRATEGIES
    from ..strategies.options import OptionError, resolve

    if run.strategy not in STRATEGIES:
        return  # reported with the registered names by run_all
    try:
        resolve(run.strategy, {**dict(own or {}), **dict(run.options)})
    except OptionError as e:
        raise InputError(f"{run.label!r}: {e.message}", location="--strategies") from None


def published(config: Mapping[str, Any]) -> dict[str, Any]:
    """Published values of the file: `model.options.published`, plus `reference` for its strategy.

    Returns {"source": str, "objective": {label: J}, "design": {label: {...}}, "derived": {...},
    "notes": [str]} (the notes are printed on the page, to read the comparison by).
    """
    model = config.get("model") or {}
    pub = dict((model.get("options") or {}).get("published") or {})
    out: dict[str, Any] = {
        "source": str(pub.get("source", "")),
        "objective": {str(k): float(v) for k, v in (pub.get("objective") or {}).items()},
        "design": {str(k): dict(v) for k, v in (pub.get("design") or {}).items()},
        "derived": {str(k): dict(v) for k, v in (pub.get("derived") or {}).items()},
        "notes": [str(n) for n in (pub.get("notes") or [])],
    }
    ref = config.get("reference") or {}
    strategy = (config.get("strategy") or {}).get("name", "simultaneous")
    if ref.get("value") is not None and strategy not in out["objective"]:
        out["objective"][strategy] = float(ref["value"])
        out["source"] = out["source"] or str(ref.get("source", ""))
    return out


def default_runs(strategies: Sequence[str], published_objective: Mapping[str, float]) -> list[Run]:
    """Each of `strategies` (those of ORDER first, in that order); a strategy that the
    published values list with options (nested_mpc:horizon_s=0.05, ...) runs once per such
    variant instead."""
    runs: list[Run] = []
    variants = [parse_run(label) for label in published_objective]
    ordered = [n for n in ORDER if n in strategies] + [n for n in strategies if n not in ORDER]
    for name in ordered:
        mine = [r for r in variants if r.strategy == name and r.options]
        runs.extend(mine or [Run(name)])
    return runs


# ---- running ------------------------------------------------------------------------------------
@dataclass
class Outcome:
    """A run and what it gave: a StrategyResult, or the error that stopped it."""

    run: Run
    result: StrategyResult | None = None
    error: str | None = None
    wall_s: float = 0.0
    extra: dict[str, Any] = field(default_factory=dict)


def run_all(
    spec: ProblemSpec,
    runs: Sequence[Run],
    solver_options: Mapping[str, Any] | None = None,
    on_done: Callable[[Outcome], None] | None = None,
    jobs: int = 1,
) -> list[Outcome]:
    """Run each strategy on the file's problem (the file's strategy options apply to its own
    strategy). The runs share one NLP set-up and passive solve (the first run's time includes
    them); with jobs > 1 they run in that many worker processes, each with its own set-up.
    A strategy that raises is recorded as failed; Ctrl-C stops the whole comparison."""
    from ..strategies import STRATEGIES
    from ..strategies.base import shared_setups

    unknown = [r.strategy for r in runs if r.strategy not in STRATEGIES]
    if unknown:
        raise InputError(
            f"unknown strategy {unknown[0]!r}; registered: " + ", ".join(STRATEGIES),
            location="--strategies",
        )
    opts = dict(spec.solver_options if solver_options is None else solver_options)
    if jobs > 1 and len(runs) > 1:
        return _run_parallel(spec, runs, opts, on_done, min(jobs, len(runs)))
    out: list[Outcome] = []
    with shared_setups():
        for run in runs:
            out.append(_run_one(spec, run, opts))
            if on_done is not None:
                on_done(out[-1])
    return out


def _run_one(spec: ProblemSpec, run: Run, opts: Mapping[str, Any]) -> Outcome:
    from ..strategies import run_strategy

    options = dict(spec.strategy_options) if run.strategy == spec.strategy else {}
    options.update(dict(run.options))
    t = time.perf_counter()
    oc = Outcome(run)
    try:
        oc.result = run_strategy(run.strategy, spec.problem, spec.transcription, opts, **options)
    except (KeyboardInterrupt, InputError):
        raise
    except Exception as e:  # recorded, the other strategies still run
        oc.error = f"{type(e).__name__}: {e}"
    oc.wall_s = time.perf_counter() - t
    if oc.result is not None and oc.result.interrupted:
        raise KeyboardInterrupt  # Ctrl-C stopped this run's solve: the comparison stops
    return oc


_WORKER: dict[str, Any] = {}


def _engine_run(task: dict[str, Any], previous: Any = None) -> dict[str, Any]:
    """One strategy in a Dask worker: the file loaded from its text and overrides (once per
    worker while the file stays the same), the worker's runs sharing one set-up as in a serial
    comparison (strategies.base.shared_setups); the result as plain data (the Solution as its
    payload)."""
    from ..io.loader import load_problem
    from ..strategies import base
    from ..strategies.isolated import result_payload
    from ..studies.worker import problem_file

    key = (task["source"]["sha"], tuple(task["overrides"]))
    if _WORKER.get("key") != key:
        spec = load_problem(problem_file(task["source"]), list(task["overrides"]))
        _WORKER.clear()
        _WORKER.update(key=key, spec=spec, shared={})
    previous_shared, base._SHARED = base._SHARED, _WORKER["shared"]
    try:
        oc = _run_one(_WORKER["spec"], task["run"], task["opts"])
    finally:
        base._SHARED = previous_shared
    out: dict[str, Any] = {"index": task["index"], "error": oc.error, "wall_s": oc.wall_s}
    if oc.result is not None:
        out["result"] = result_payload(oc.result)
    return out


def _run_parallel(
    spec: ProblemSpec,
    runs: Sequence[Run],
    opts: Mapping[str, Any],
    on_done: Callable[[Outcome], None] | None,
    jobs: int,
) -> list[Outcome]:
    """The runs on a Dask LocalCluster of `jobs` workers (the studies' engine); Solutions
    rebuilt here on a copy of the same NLP from what the workers send back."""
    from ..nlp import TranscribedNLP
    from ..strategies.isolated import result_from_payload
    from ..studies.engine import Engine, Failure, Task
    from ..studies.points import file_source, model_name

    source = file_source(spec.path)
    nlp = TranscribedNLP(spec.problem, **dict(spec.transcription))
    out: list[Outcome | None] = [None] * len(runs)

    def finish(oc: Outcome, i: int) -> None:
        out[i] = oc
        if on_done is not None:
            on_done(oc)

    def on_result(res: dict[str, Any]) -> None:
        i = res["index"]
        oc = Outcome(runs[i], error=res["error"], wall_s=res["wall_s"])
        if res.get("result") is not None:
            oc.result = result_from_payload(nlp, res["result"])
        finish(oc, i)

    def on_failure(f: Failure) -> None:
        finish(Outcome(runs[f.index], error=f.error), f.index)

    tasks = [
        Task(
            i,
            {
                "index": i,
                "source": source,
                "overrides": list(spec.overrides),
                "run": run,
                "opts": dict(opts),
            },
        )
        for i, run in enumerate(runs)
    ]
    with Engine.start(workers=jobs, models=[model_name(spec.config)]) as engine:
        engine.run(_engine_run, tasks, on_result, on_failure)
    return [oc for oc in out if oc is not None]


# ---- evaluation ---------------------------------------------------------------------------------
def derived_values(problem: Problem, design: Mapping[str, float]) -> dict[str, float]:
    """The problem's derived quantities (functions of the design) at `design`."""
    dq = problem.of_kind("derived")
    if not dq:
        return {}
    d = [design[v.name] for v in problem.designs]
    p = [v.init for v in problem.parameters]
    vals = np.array(problem.derived_function()(d, p)).ravel()
    return {v.name: float(x) for v, x in zip(dq, vals)}


def active_design_constraints(problem: Problem, design: Mapping[str, float]) -> list[str]:
    """Names (with a component index if a vector) of the design constraints at a bound."""
    d = [design[v.name] for v in problem.designs]
    p = [v.init for v in problem.parameters]
    der = list(derived_values(problem, design).values())
    args = [problem.syms("design"), problem.syms("parameter"), problem.syms("derived")]
    names = []
    for c in problem.constraints:
        if c.kind != "design":
            continue
        g = np.array(ca.Function("g", args, [c.expr])(d, p, der)).ravel()
        for k in range(c.size):
            near = [abs(g[k] - b) / c.scale[k] for b in (c.lb[k], c.ub[k]) if math.isfinite(b)]
            if near and min(near) <= ACTIVE_TOL:
                names.append(c.name if c.size == 1 else f"{c.name}[{k}]")
    return names


def resimulate(problem: Problem, sol: Any) -> dict[str, Any]:
    """The solution's design and inputs applied to an accurate integration (cvodes, data inputs
    through a spline): each scenario's cost and the weighted total against the NLP's."""
    from ..simulation import simulate

    total, per = 0.0, {}
    for sc in problem.scenarios:
        sim = simulate(problem, sc, design=sol.design, controls=sol.control_profiles(sc.name))
        nlp_cost = sum(sol.objective_terms[sc.name].values())
        per[sc.name] = {"simulated": sim.objective, "nlp": nlp_cost}
        total += sc.weight * sim.objective
    return {
        "objective": total,
        "scenarios": per,
        "relative_difference": (total - sol.objective) / abs(sol.objective),
    }


def add_resimulations(problem: Problem, outcomes: Sequence[Outcome]) -> None:
    """Re-simulate the runs drawn in the figures (sequential, simultaneous) into `extra`."""
    from .comparison_plots import shown_runs

    done = {oc.run.label: oc for oc in outcomes if oc.result is not None}
    for label in shown_runs(list(done)):
        t = time.perf_counter()
        try:
            res = resimulate(problem, done[label].result.solution)
        except RuntimeError as e:  # the integrator gave up
            res = {"error": str(e).splitlines()[0] if str(e) else type(e).__name__}
        res["time_s"] = time.perf_counter() - t
        done[label].extra["resimulation"] = res


def _solve_time(result: StrategyResult) -> float:
    return float(sum(s.get("time_solve_s") or 0.0 for s in result.stages))


def entry(oc: Outcome, problem: Problem, pub: Mapping[str, Any]) -> dict[str, Any]:
    """The comparison record of one run."""
    label = oc.run.label
    ref = pub["objective"].get(label)
    e: dict[str, Any] = {
        "label": label,
        "strategy": oc.run.strategy,
        "options": dict(oc.run.options),
        "published_objective": ref,
    }
    if oc.result is None:
        e.update(
            {
                "objective": None,
                "objective_terms": {},
                "design": {},
                "derived": {},
                "status": oc.error,
                "success": False,
                "iterations": 0,
                "time_s": oc.wall_s,
                "relative_difference": None,
            }
        )
        return e
    r = oc.result
    J = float(r.objective)
    e.update(
        {
            "objective": J,
            "objective_terms": r.solution.objective_terms,
            "design": dict(r.design),
            "derived": derived_values(problem, r.design),
            "active_design_constraints": active_design_constraints(problem, r.design),
            "status": r.status,
            "success": bool(r.success),
            "iterations": int(r.iterations),
            "time_s": float(r.time_s),
            "solve_time_s": _solve_time(r),
            "max_violation": float(r.solution.max_violation),
            "relative_difference": None if ref is None else (J - ref) / abs(ref),
            "stages": r.stages,
            **oc.extra,
        }
    )
    return e


def orderings(entries: Sequence[Mapping[str, Any]]) -> list[dict[str, Any]]:
    """The orderings that hold for any problem (a tolerance of 1e-6 relative for round-off).

    sequential ≤ passive (it starts from the passive optimum); iterative ≤ sequential (its first
    cycle is the sequential strategy); simultaneous ≤ every other strategy (it searches all the
    variables at once); nested = simultaneous when both are solved exactly; an MPC (nested_mpc)
    that sees a longer horizon does no worse, and none does better than the whole-run optimum.
    """
    J = {e["label"]: e["objective"] for e in entries if e.get("objective") is not None}
    checks: list[dict[str, Any]] = []

    def check(text: str, a: str, b: str, rtol: float = 1e-6, equal: bool = False) -> None:
        if a in J and b in J:
            diff = (J[a] - J[b]) / abs(J[b]) if J[b] else J[a] - J[b]
            ok = abs(diff) <= AGREE_RTOL if equal else diff <= rtol
            checks.append(
                {
                    "check": text,
                    "left": a,
                    "right": b,
                    "J_left": J[a],
                    "J_right": J[b],
                    "relative_difference": diff,
                    "holds": bool(ok),
                }
            )

    check("J_sequential ≤ J_passive", "sequential", "passive")
    check("J_iterative ≤ J_sequential", "iterative", "sequential")
    for other in J:
        if other != "simultaneous":
            check(f"J_simultaneous ≤ J_{other}", "simultaneous", other)
    for nested in ("nested", "nested_qp"):
        check(
            f"J_{nested} = J_simultaneous within {AGREE_RTOL:.1%}",
            nested,
            "simultaneous",
            equal=True,
        )
    mpc = sorted(
        (float(dict(parse_run(lab).options).get("horizon_s", math.nan)), lab)
        for lab in J
        if parse_run(lab).strategy == "nested_mpc"
    )
    for (h1, a), (h2, b) in zip(mpc, mpc[1:]):
        check(f"J_MPC(H = {h2:g} s) ≤ J_MPC(H = {h1:g} s)", b, a)
    return checks


def comparison(
    spec: ProblemSpec,
    outcomes: Sequence[Outcome],
    command: Sequence[str],
    total_s: float,
    jobs: int = 1,
) -> dict[str, Any]:
    """The whole comparison (what comparison.json holds)."""
    from .run_folder import design_bounds, versions

    pub = published(spec.config)
    entries = [entry(oc, spec.problem, pub) for oc in outcomes]
    return {
        "problem": spec.problem.name,
        "file": str(spec.path),
        "command": "codesign " + " ".join(command),
        "transcription": dict(spec.transcription),
        "solver_options": dict(spec.solver_options),
        "scenarios": {
            s.name: {"tf": s.tf, "N": s.N, "weight": s.weight} for s in spec.problem.scenarios
        },
        "design_bounds": design_bounds(spec.problem),
        "units": {v.name: v.unit for v in spec.problem.variables.values() if v.unit},
        "published": pub,
        "strategies": {e["label"]: e for e in entries},
        "orderings": orderings(entries),
        "time_total_s": total_s,
        "machine": {
            **_machine(),
            "jobs": jobs,
            "scheduler": "local" if jobs > 1 else "this process",
            "workers": jobs if jobs > 1 else 0,
        },
        "versions": versions(),
        "created": time.strftime("%Y-%m-%d %H:%M:%S %Z"),
    }


# ---- markdown -----------------------------------------------------------------------------------
def _num(v: Any, fmt: str = ".5g") -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "–"
    return format(v, fmt)


def _scheme(tr: Mapping[str, Any]) -> str:
    scheme = str(tr.get("scheme", "?"))
    return f"{scheme} (degree {tr['degree']})" if scheme in ("radau", "legendre") else scheme


def _table(head: Sequence[str], rows: Sequence[Sequence[str]]) -> list[str]:
    out = ["| " + " | ".join(head) + " |", "|" + "|".join("---" for _ in head) + "|"]
    out += ["| " + " | ".join(r) + " |" for r in rows]
    return out


def markdown(comp: Mapping[str, Any], figures: Sequence[str] = (), fig_dir: str = FIGURES) -> str:
    """The comparison as a Markdown page (figure links relative to `fig_dir`)."""
    runs = comp["strategies"]
    pub = comp["published"]
    lines = [
        f"# Co-design strategies compared: {comp['problem']}",
        "",
        f"Generated by `{comp['command']}` on {comp['created']} "
        f"(codesign_ocp {comp['versions']['codesign_ocp']}, casadi {comp['versions']['casadi']}). "
        f"Problem file `{comp['file']}`; transcription {_scheme(comp['transcription'])}; scenarios "
        + ", ".join(
            f"{n} (tf = {s['tf']:g} s, N = {s['N']}, weight {s['weight']:g})"
            for n, s in comp["scenarios"].items()
        )
        + f". Total time {comp['time_total_s']:.1f} s"
        + _machine_text(comp.get("machine"))
        + ".",
        "",
        "## Cost",
        "",
    ]
    if pub["source"]:
        lines += [f"Published values: {pub['source']}.", ""]
    rows = []
    for lab, e in runs.items():
        rel = e.get("relative_difference")
        rows.append(
            [
                f"`{lab}`",
                _num(e["objective"], ".6g"),
                _num(e.get("published_objective"), ".5g"),
                "–" if rel is None else f"{100 * rel:+.2f} %",
                str(e["status"]),
                str(e["iterations"]),
                _num(e["time_s"], ".1f"),
                _num(e.get("solve_time_s"), ".2f"),
            ]
        )
    lines += _table(
        [
            "strategy",
            "J (ours)",
            "J (published)",
            "difference",
            "status",
            "iterations",
            "time [s]",
            "of which solving [s]",
        ],
        rows,
    )
    lines += [
        "",
        "Time is wall-clock time of the strategy. The runs (of one worker process, if "
        "several) share one NLP set-up and one passive solve, paid by the first run that "
        "needs them (the others mark that stage reused); a window NLP of its own (MPC) is "
        "in its run's time. Solving "
        "is the sum of the IPOPT calls of its stages (an outer loop's own work, QPs "
        "included, is in the first figure only).",
        "",
    ]
    scen = list(comp["scenarios"])
    rows = [
        [f"`{lab}`"]
        + [
            _num(
                sum((e["objective_terms"].get(s) or {}).values()) if e["objective_terms"] else None,
                ".6g",
            )
            for s in scen
        ]
        for lab, e in runs.items()
    ]
    lines += ["Cost of each scenario (unweighted):", ""]
    lines += _table(["strategy", *scen], rows) + [""]
    if comp["orderings"]:
        lines += ["## Orderings", ""]
        rows = [
            [
                c["check"],
                _num(c["J_left"], ".6g"),
                _num(c["J_right"], ".6g"),
                f"{100 * c['relative_difference']:+.3f} %",
                "yes" if c["holds"] else "**no**",
            ]
            for c in comp["orderings"]
        ]
        lines += _table(["expected", "left", "right", "difference", "holds"], rows) + [""]
    if pub.get("notes"):
        lines += ["## Notes", ""] + [f"- {n}" for n in pub["notes"]] + [""]
    lines += _resimulation_section(comp)
    lines += _design_section(comp)
    if figures:
        lines += ["## Figures", ""]
        for f in figures:
            lines += [f"![{Path(f).stem}]({fig_dir}/{Path(f).name})", ""]
    return "\n".join(lines).rstrip() + "\n"


def _resimulation_section(comp: Mapping[str, Any]) -> list[str]:
    rows = []
    for lab, e in comp["strategies"].items():
        r = e.get("resimulation")
        if not r or "objective" not in r:
            continue
        per = "; ".join(
            f"{n} {v['simulated']:.6g} vs {v['nlp']:.6g}" for n, v in r["scenarios"].items()
        )
        rows.append(
            [
                f"`{lab}`",
                _num(e["objective"], ".6g"),
                _num(r["objective"], ".6g"),
                f"{100 * r['relative_difference']:+.3f} %",
                per,
            ]
        )
    if not rows:
        return []
    return (
        [
            "## Re-simulation",
            "",
            "The optimal design and inputs applied to an accurate integration (cvodes, rtol "
            "1e-9, data inputs through a spline of their values, not only at the grid points): "
            "how far the transcription's cost is from the cost of the continuous model.",
            "",
        ]
        + _table(
            [
                "strategy",
                "J (NLP)",
                "J (simulated)",
                "difference",
                "per scenario: simulated vs NLP",
            ],
            rows,
        )
        + [""]
    )


def _design_section(comp: Mapping[str, Any]) -> list[str]:
    runs = {lab: e for lab, e in comp["strategies"].items() if e["design"]}
    if not runs:
        return []
    pub = comp["published"]
    bounds = comp["design_bounds"]
    cols: list[tuple[str, Mapping[str, float]]] = []
    for lab, e in runs.items():
        if lab in pub["design"]:
            cols.append(
                (f"{lab} (published)", {**pub["design"][lab], **pub["derived"].get(lab, {})})
            )
        cols.append((lab, {**e["design"], **e["derived"]}))
    names = list(next(iter(runs.values()))["design"])
    rows = []
    for n in names:
        lb, ub = bounds.get(n, (None, None))
        unit = f" [{comp.get('units', {}).get(n)}]" if comp.get("units", {}).get(n) else ""
        rows.append(
            [f"`{n}`{unit}", _num(lb, ".4g")]
            + [_num(c.get(n), ".4g") for _, c in cols]
            + [_num(ub, ".4g")]
        )
    units = comp.get("units", {})
    for n in next(iter(runs.values()))["derived"]:
        unit = f" [{units[n]}]" if units.get(n) else ""
        rows.append(
            [f"`{n}`{unit} (derived)", ""] + [_num(c.get(n), ".4g") for _, c in cols] + [""]
        )
    lines = [
        "## Design",
        "",
        "Design variables between their bounds, then the quantities derived from them. The "
        "optimal design need not be unique: designs that give the same derived quantities "
        "the cost depends on, with the same active constraints, cost the same.",
        "",
    ]
    lines += _table(["variable", "lower", *[c for c, _ in cols], "upper"], rows) + [""]
    act = [
        [f"`{lab}`", ", ".join(e.get("active_design_constraints") or []) or "none"]
        for lab, e in runs.items()
    ]
    lines += ["Active design constraints:", ""] + _table(["strategy", "active"], act) + [""]
    return lines


def _machine() -> dict[str, Any]:
    """CPU count and load average (1 min) at the end: how busy the machine was."""
    import os

    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else None
    return {"cpus": os.cpu_count(), "load_average_1min": load}


def _machine_text(m: Mapping[str, Any] | None) -> str:
    if not m or m.get("load_average_1min") is None:
        return ""
    jobs = m.get("jobs", 1)
    how = f"{jobs} workers of a Dask LocalCluster" if jobs > 1 else "one strategy after the other"
    return f" ({how}) on {m['cpus']} CPUs, load average {m['load_average_1min']:.1f} at the end"


# ---- writing ------------------------------------------------------------------------------------
def write(
    folder: Path, comp: Mapping[str, Any], outcomes: Sequence[Outcome], problem: Problem
) -> list[str]:
    """comparison.json, comparison.md and the figures into `folder`; returns the figure names."""
    from ..atomic import write_text
    from . import comparison_plots as cp
    from .run_folder import write_json

    sols = {oc.run.label: oc.result.solution for oc in outcomes if oc.result is not None}
    figs = cp.write_all(folder / FIGURES, problem, sols, comp["published"]["design"])
    names = [Path(f).name for f in figs]
    write_json(folder / JSON_NAME, comp)
    write_text(folder / MARKDOWN_NAME, markdown(comp, names))
    return names


# ---- the command --------------------------------------------------------------------------------
def run_command(
    spec: ProblemSpec,
    strategies: Sequence[str] | None,
    out: Path,
    argv: Sequence[str],
    quiet: bool = False,
    markdown_copy: Path | None = None,
    jobs: int = 1,
) -> bool:
    """`codesign compare`: run, print one line per strategy, write the folder; True if every
    strategy succeeded. `markdown_copy` also writes the page there, figure links adjusted;
    `jobs` worker processes run the strategies (1: one after the other, in this process)."""
    import os

    from ..atomic import staged_folder, write_text
    from ..strategies import COMPARED

    pub = published(spec.config)
    runs = (
        [parse_run(s) for s in strategies]
        if strategies
        else default_runs(list(COMPARED), pub["objective"])
    )

    def show(oc: Outcome) -> None:
        if quiet:
            return
        r = oc.result
        ref = pub["objective"].get(oc.run.label)
        if r is None:
            print(f"  {oc.run.label:<28} failed: {oc.error} ({oc.wall_s:.1f} s)")
            return
        rel = None if ref is None else 100 * (r.objective / ref - 1)
        vs = "" if ref is None else f"  (published {ref:.5g}, {rel:+.2f} %)"
        print(
            f"  {oc.run.label:<28} J = {r.objective:<12.6g} {r.status} in {r.iterations} "
            f"iterations, {r.time_s:.1f} s{vs}"
        )

    if not quiet:
        print(f"{spec.problem.name}: comparing " + ", ".join(r.label for r in runs))
    t = time.perf_counter()
    with staged_folder(out, "compare") as tmp:  # checked and locked before the runs
        outcomes = run_all(spec, runs, on_done=show, jobs=jobs)
        add_resimulations(spec.problem, outcomes)
        comp = comparison(spec, outcomes, argv, time.perf_counter() - t, jobs)
        figs = write(tmp, comp, outcomes, spec.problem)
    if markdown_copy is not None:
        rel = os.path.relpath(out / FIGURES, markdown_copy.parent)
        markdown_copy.parent.mkdir(parents=True, exist_ok=True)
        write_text(markdown_copy, markdown(comp, figs, Path(rel).as_posix()))
    if not quiet:
        for c in comp["orderings"]:
            if not c["holds"]:
                print(
                    f"  ordering does not hold: {c['check']} "
                    f"({c['J_left']:.6g} vs {c['J_right']:.6g})"
                )
        print(f"  total {comp['time_total_s']:.1f} s; results {out / MARKDOWN_NAME}")
    return all(e["success"] for e in comp["strategies"].values())
