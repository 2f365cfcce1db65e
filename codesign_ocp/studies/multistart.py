"""`codesign multistart`: the problem solved from K initial designs, and the local optima found.

Point 0 starts from the file's own initial design (the solve `codesign solve` reports); points
1..K from a Latin hypercube sample of the design box (scipy's, seeded), keeping the samples that
satisfy the design constraints. Successful points are
grouped into distinct optima: two are one optimum when their designs differ by at most `tol`
of each variable's bound range. multistart.json lists the optima (best first) with their cost,
design, how many starts reached each and which; and whether the file's start reached the best.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..atomic import staged_folder
from ..errors import InputError
from .engine import Engine
from .folder import StudyFolder
from .plots import write_study_plots
from .points import Point, file_source, model_name, validate_points
from .runner import Outcome, Study, run_study

TABLE = "multistart"


def latin_hypercube(
    bounds: Mapping[str, tuple[float, float]], k: int, seed: int
) -> list[dict[str, float]]:
    """K designs, one in each of K equal slices of every variable's range."""
    from scipy.stats import qmc

    names = list(bounds)
    lo = np.array([bounds[n][0] for n in names])
    hi = np.array([bounds[n][1] for n in names])
    u = qmc.LatinHypercube(d=len(names), seed=seed).random(k)
    return [dict(zip(names, (lo + row * (hi - lo)).tolist())) for row in u]


def feasible_starts(
    spec: Any, box: Mapping[str, tuple[float, float]], k: int, seed: int, file: str
) -> list[dict[str, float]]:
    """K sampled designs that satisfy the problem's design constraints (a start the problem
    would refuse teaches nothing): the first K feasible ones of Latin hypercubes of K, 2K, ...
    64K points."""
    from ..nlp import TranscribedNLP

    nlp = TranscribedNLP(spec.problem, **spec.transcription)
    rows = nlp.constraints.block_indices("design_constraints")
    if not len(rows):
        return latin_hypercube(box, k, seed)
    g, w0, p = nlp.g_function(), nlp.initial_guess(), nlp.parameter_vector()
    idx = {n: nlp.design_index(n) for n in box}

    def feasible(d: Mapping[str, float]) -> bool:
        w = w0.copy()
        for n, v in d.items():
            w[idx[n]] = v / nlp.w_scale[idx[n]]
        gv = np.array(g(w, p)).ravel()[rows]
        return bool(np.all(gv >= nlp.lbg[rows] - 1e-9) and np.all(gv <= nlp.ubg[rows] + 1e-9))

    for m in (k * 2**j for j in range(7)):
        ok = [d for d in latin_hypercube(box, m, seed) if feasible(d)]
        if len(ok) >= k:
            return ok[:k]
    raise InputError(
        f"fewer than {k} of {64 * k} sampled designs satisfy the design constraints",
        file=file,
        location="--starts",
    )


def start_key_for(start_key: str, name: str) -> str:
    """The `--set` key of a start value: START_KEY.NAME, or START_KEY with {name} replaced
    (`design.{name}.init` for a problem file's own declarations)."""
    return start_key.replace("{name}", name) if "{name}" in start_key else f"{start_key}.{name}"


def design_box(problem: Any, file: str) -> dict[str, tuple[float, float]]:
    box = {}
    for v in problem.designs:
        if not (math.isfinite(v.lb) and math.isfinite(v.ub)):
            raise InputError(
                f"design variable {v.name!r} has no finite bounds ([{v.lb:g}, {v.ub:g}]); "
                "multistart samples the design box",
                file=file,
            )
        box[v.name] = (float(v.lb), float(v.ub))
    if not box:
        raise InputError("the problem has no design variables to start from", file=file)
    return box


def plan(
    file: str,
    starts: int,
    seed: int = 0,
    sets: Sequence[str] = (),
    strategy: str | None = None,
    out: str | None = None,
    tol: float = 1e-3,
    plots: bool = False,
    command: Sequence[str] = (),
    start_key: str | None = None,
) -> tuple[Study, Path]:
    """The file's start and `starts` sampled starts, checked; nothing is written.

    `start_key`: give each start as `--set START_KEY.NAME=value` overrides (a model component's
    own initial-design option, which its design search starts from too; `{name}` in it is
    replaced by the name instead) rather than setting the design variables' initial values
    after loading."""
    from ..io.loader import load_problem
    from ..strategies.base import check_strategy_name

    if starts < 1:
        raise InputError(f"{starts}: expected a number of starts >= 1", location="--starts")
    if not (tol > 0 and math.isfinite(tol)):
        raise InputError(f"{tol}: expected a positive tolerance", location="--tol")
    if strategy is not None:
        check_strategy_name(strategy, file)
    source = file_source(file)
    spec = load_problem(file, list(sets))
    box = design_box(spec.problem, file)
    init = {v.name: float(v.init) for v in spec.problem.designs}
    points = [Point(0, {f"start.{n}": x for n, x in init.items()}, tuple(sets))]
    for i, d in enumerate(feasible_starts(spec, box, starts, seed, file), start=1):
        values = {f"start.{n}": x for n, x in d.items()}
        if start_key:
            keyed = tuple(f"{start_key_for(start_key, n)}={x!r}" for n, x in d.items())
            points.append(Point(i, values, (*sets, *keyed)))
        else:
            points.append(Point(i, values, tuple(sets), start=d))
    config = validate_points(file, sets, points if start_key else points[:1])
    folder = Path(out) if out else Path(config["output"]["dir"] + "-" + TABLE)
    settings = {
        "strategy": strategy or config["strategy"]["name"],
        "seed": seed,
        "start_key": start_key,
        "plots": plots,
    }
    study = Study(
        TABLE,
        source,
        points,
        list(points[0].values),
        settings,
        list(command),
        {"starts": starts, "tol": tol, "bounds": box},
        model=model_name(config),
    )
    return study, folder


def distinct_optima(
    rows: Sequence[Mapping[str, Any]], box: Mapping[str, Sequence[float]], tol: float
) -> list[dict[str, Any]]:
    """The successful rows grouped by design (within `tol` of each bound range), best first."""
    names = list(box)
    span = np.array([max(box[n][1] - box[n][0], 1e-300) for n in names])
    ok = sorted(
        (r for r in rows if r.get("success") and r.get("objective") is not None),
        key=lambda r: r["objective"],
    )
    optima: list[dict[str, Any]] = []
    centres: list[np.ndarray] = []
    for r in ok:
        d = np.array([r[f"design.{n}"] for n in names]) / span
        for opt, c in zip(optima, centres):
            if np.max(np.abs(d - c)) <= tol:
                opt["count"] += 1
                opt["starts"].append(r["index"])
                opt["objective_max"] = max(opt["objective_max"], r["objective"])
                break
        else:
            optima.append(
                {
                    "objective": r["objective"],
                    "objective_max": r["objective"],
                    "design": {n: r[f"design.{n}"] for n in names},
                    "count": 1,
                    "starts": [r["index"]],
                }
            )
            centres.append(d)
    for k, opt in enumerate(optima, start=1):
        opt["rank"] = k
    return optima


def execute(study: Study, out: Path, engine: Engine, quiet: bool = True) -> Outcome:
    """Run a planned multistart: folder, table, optima (in multistart.json) and plots."""
    folder = StudyFolder(out, TABLE)
    folder.prepare()
    outcome = run_study(study, folder, engine, TABLE, quiet)
    rows = outcome.ordered()
    optima = distinct_optima(rows, study.meta["bounds"], study.meta["tol"])
    own = next((o["rank"] for o in optima if 0 in o["starts"]), None)
    folder.update_json(TABLE, {"optima": optima, "file_start_optimum": own})
    with staged_folder(out / "plots", "multistart plots") as tmp:
        write_study_plots(tmp, rows, ["index"])
    return outcome


def describe_optima(out: Path) -> list[str]:
    """Lines for the terminal: each optimum, and where the file's own start went."""
    data = json.loads((Path(out) / f"{TABLE}.json").read_text(encoding="utf-8"))
    optima = data.get("optima") or []
    lines = [f"  {len(optima)} distinct local optima among {data['done']} starts:"]
    for o in optima[:10]:
        design = ", ".join(f"{n} = {v:.6g}" for n, v in o["design"].items())
        lines.append(f"    #{o['rank']}  J = {o['objective']:.8g}  ({o['count']} starts)  {design}")
    own = data.get("file_start_optimum")
    lines.append(
        "  the file's start reached "
        + (f"optimum #{own}" if own else "no successful optimum")
        + (" (the best found)" if own == 1 else "")
    )
    return lines
