"""`codesign pareto`: the front of two named cost terms of the simultaneous NLP.

A term is `SCENARIO` (that scenario's cost), `TERM` (a cost term over the scenarios it applies
to, each with its scenario weight) or `SCENARIO.TERM`. The problem's NLP is extended by one
parameter block q = (a, 1/sA, 1/sB, capA, capB): minimize (1 - a) A/sA + a B/sB, and for the
ε-constraint points subject to A/sA <= capA and B/sB <= capB. So the points of the front are
two NLPs with other numbers (one IPOPT set-up each per worker), each point warm-started from
its neighbour's point and multipliers.

1. Anchors (two tasks): min A, then min A + 1e-3 B (each divided by its value at the first
   solve), warm-started, so the end of the front is Pareto optimal, not only weakly (a term
   that leaves variables free, as one road's cost leaves the other road's inputs, has a
   whole set of minimizers); if that second solve fails the anchor is the first one's
   (`front.held` false). The same the other way round.
2. The K - 2 inner points, in two chains that start at the anchors and meet in the middle:
   `epsilon` (default): min A with B <= eps, eps evenly spaced between the anchors' B values —
   it finds any front, convex or not; `weighted`: min (1 - a) A + a B over evenly spaced a on
   the anchors' ranges — it finds only the convex hull of the front.
pareto.json holds the front (A, B by point), the anchors, the method, and whether the points
found lie on their lower convex hull.
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from ..atomic import staged_folder
from ..errors import InputError
from .engine import Engine
from .folder import StudyFolder
from .plots import front as front_plot
from .points import Point, file_source, model_name, validate_points
from .runner import Outcome, Study, run_study

TABLE = "pareto"
#: the role of the point solved with the file's own objective (placed beside the front)
FILE_ROLE = "the file's weighting"
#: the weight of the other term in an anchor's second solve, each term divided by its value
#: at the first (holding the first term at its minimum by a constraint instead made the
#: suspension's second solve fail in restoration after 1100 iterations: a degenerate row)
ANCHOR_WEIGHT = 1e-3


@dataclass(frozen=True)
class TermPick:
    """A named cost quantity: (scenario index, term position, factor) summed."""

    name: str
    parts: tuple[tuple[int, int, float], ...]


def pick_term(problem: Any, text: str, file: str) -> TermPick:
    """`SCENARIO`, `TERM` or `SCENARIO.TERM` of the problem (positions as in the NLP's term
    vector: Lagrange terms, then Mayer terms)."""
    terms = [c for c in problem.costs if c.kind == "lagrange"]
    terms += [c for c in problem.costs if c.kind == "mayer"]
    scenarios = list(problem.scenarios)
    names = [s.name for s in scenarios]
    term_names = [c.name for c in terms]
    sc_name, dot, term_name = text.partition(".")
    parts: list[tuple[int, int, float]] = []
    if dot:
        if sc_name not in names or term_name not in term_names:
            raise InputError(
                f"{text!r}: no scenario {sc_name!r} with a term {term_name!r} (scenarios: "
                f"{', '.join(names)}; terms: {', '.join(term_names)})",
                file=file,
                location="--terms",
            )
        k = term_names.index(term_name)
        parts = [(names.index(sc_name), k, 1.0)] if terms[k].applies(sc_name) else []
    elif text in names:
        si = names.index(text)
        parts = [(si, k, 1.0) for k, c in enumerate(terms) if c.applies(text)]
    elif text in term_names:
        k = term_names.index(text)
        parts = [(si, k, s.weight) for si, s in enumerate(scenarios) if terms[k].applies(s.name)]
    else:
        raise InputError(
            f"{text!r} is neither a scenario ({', '.join(names)}) nor a cost term "
            f"({', '.join(term_names)})",
            file=file,
            location="--terms",
        )
    if not parts:
        raise InputError(f"{text!r} selects no cost term", file=file, location="--terms")
    return TermPick(text, tuple(parts))


# ---- the front NLP (in the worker) ------------------------------------------------------------
class FrontNLP:
    """The problem's NLP with the front's objective and q as parameters; `capped`: with the
    two rows A/sA <= capA, B/sB <= capB (the ε-constraint points only: each row depends on a
    whole horizon, and a dense row makes CasADi's Jacobian colouring need about one direction
    per variable: a set-up 9 times the plain NLP's on short.yaml, far more on thesis.yaml)."""

    def __init__(
        self, nlp: Any, picks: Sequence[TermPick], options: dict, capped: bool = False
    ) -> None:
        import casadi as ca

        from .. import setup_cache
        from ..solver import WARM_START, _prefixed, ipopt_options

        self.nlp = nlp
        out = nlp.term_values  # f_obj's own nodes: a call of term_function would evaluate
        # every interval a second time (a set-up 9 times the plain NLP's on short.yaml)
        a_b = [sum(f * out[si][k] for si, k, f in pick.parts) for pick in picks]
        q = ca.MX.sym("front", 5)
        f = (1 - q[0]) * a_b[0] * q[1] + q[0] * a_b[1] * q[2]
        self.capped = capped
        g = ca.vertcat(nlp.g, a_b[0] * q[1], a_b[1] * q[2]) if capped else nlp.g
        self.dict = {"x": nlp.w, "f": f, "g": g, "p": ca.vertcat(nlp.P, q)}
        self.values = ca.Function("front_terms", [nlp.w, nlp.P], a_b)
        opts = dict(options)
        expand = bool(opts.pop("expand", False))
        warm = opts.pop("warm_start", None) or {}
        base = {**ipopt_options(opts), "expand": expand}
        self.options = {False: base, True: {**base, **_prefixed({**WARM_START, **dict(warm)})}}
        self.key = (setup_cache.structure_key(nlp), "front", repr([p.parts for p in picks]))

    def function(self, warm: bool) -> Any:
        import casadi as ca

        from .. import setup_cache
        from ..setup_cache import options_key

        opts = self.options[warm]

        def build() -> Any:
            return ca.nlpsol("front", "ipopt", self.dict, opts)

        cache = setup_cache.active()
        if cache is None:
            return build()
        return cache.get_or_build((*self.key, self.capped, options_key(opts)), build)[0]

    def solve(self, q: Sequence[float], start: dict | None) -> tuple[Any, dict]:
        """One solve at q (a, 1/sA, 1/sB, capA, capB), from `start` (w, lam_x, lam_g) if
        given; the Solution on the problem's NLP and the raw point."""
        from ..solution import Solution

        nlp = self.nlp
        inf = np.inf
        extra = 2 if self.capped else 0
        lbg = np.concatenate([nlp.lbg, [-inf, -inf][:extra]])
        ubg = np.concatenate([nlp.ubg, [q[3], q[4]][:extra]])
        pvec = nlp.parameter_vector()
        args = {
            "x0": np.clip(start["w"] if start else nlp.initial_guess(), nlp.lbw, nlp.ubw),
            "lbx": nlp.lbw,
            "ubx": nlp.ubw,
            "lbg": lbg,
            "ubg": ubg,
            "p": np.concatenate([pvec, np.asarray(q, float)]),
        }
        if start:  # multipliers of the capped rows: zero when coming from an uncapped point
            lam_g = np.zeros(lbg.size)
            k = min(lam_g.size, start["lam_g"].size)
            lam_g[:k] = start["lam_g"][:k]
            args["lam_x0"], args["lam_g0"] = start["lam_x"], lam_g
        solver = self.function(warm=start is not None)
        t = time.perf_counter()
        res = solver(**args)
        t_solve = time.perf_counter() - t
        stats = dict(solver.stats())
        raw = {k: np.array(res[k]).ravel() for k in ("x", "lam_x", "lam_g")}
        sol = Solution(
            nlp,
            raw["x"],
            stats,
            pvec,
            nlp.lbw,
            nlp.ubw,
            lbg[: nlp.lbg.size],
            ubg[: nlp.ubg.size],
            lam_x=raw["lam_x"],
            lam_g=raw["lam_g"][: nlp.lbg.size],
            time_build_s=nlp.time_build_s,
            time_solve_s=t_solve,
        )
        return sol, {"w": raw["x"], "lam_x": raw["lam_x"], "lam_g": raw["lam_g"]}

    def terms(self, sol: Any) -> tuple[float, float]:
        a, b = self.values(sol.w, sol.p)
        return float(a), float(b)


def solve_front_point(
    spec: Any, solver_options: dict, front: dict, carry: dict
) -> tuple[Any, dict | None, int | None, dict]:
    """The worker's solve of one anchor or inner point: (StrategyResult, carry for the next
    point, the point warm-started from, the row's front columns)."""
    from ..nlp import TranscribedNLP
    from ..strategies.base import StrategyResult, stage_summary

    t0 = time.perf_counter()
    nlp = TranscribedNLP(spec.problem, **spec.transcription)
    picks = [pick_term(spec.problem, t, str(spec.path)) for t in front["terms"]]
    fnlp = FrontNLP(nlp, picks, solver_options, capped=front.get("eps") is not None)
    start = carry.get("point") if front.get("warm") and carry.get("key") == fnlp.key else None
    warm_from = carry.get("index") if start else None
    inf = math.inf
    stages = []
    if front["role"] == FILE_ROLE:  # the file's own weighting of its terms, for comparison
        from ..strategies import run_strategy

        res = run_strategy("simultaneous", spec.problem, spec.transcription, solver_options)
        a, b = fnlp.terms(res.solution)
        row = {"front.role": FILE_ROLE, "front.A": a, "front.B": b}
        return res, None, None, row
    if front["role"] in ("anchor A", "anchor B"):
        first = 0 if front["role"] == "anchor A" else 1
        q = [float(first), 1.0, 1.0, inf, inf]
        sol, point = fnlp.solve(q, start)
        stages.append(stage_summary(f"min {front['terms'][first]}", sol))
        held = False
        if sol.success:  # both terms, the other with a small weight: not only weakly optimal
            own, other = (
                abs(v) or 1.0 for v in (fnlp.terms(sol)[first], fnlp.terms(sol)[1 - first])
            )
            scale = [1.0 / own, 1.0 / other][:: 1 if first == 0 else -1]
            alpha = ANCHOR_WEIGHT if first == 0 else 1.0 - ANCHOR_WEIGHT
            sol2, point2 = fnlp.solve([alpha, *scale, inf, inf], point)
            stages.append(stage_summary(f"min {front['terms'][first]} + small other", sol2))
            if sol2.success:  # else the anchor is the first solve's: optimal, perhaps weakly
                sol, point, held = sol2, point2, True
    else:
        sol, point = fnlp.solve(front["q"], start)
        stages.append(stage_summary(front["role"], sol))
        held = None
    a, b = fnlp.terms(sol)
    ok, status = sol.success, sol.status
    result = StrategyResult(
        "pareto", sol, ok, status, sum(s["iterations"] for s in stages), 0.0, stages
    )
    result.time_s = time.perf_counter() - t0
    row = {
        "front.role": front["role"],
        "front.A": a,
        "front.B": b,
        "front.eps": front.get("eps"),
        "front.weight": front.get("weight"),
        "front.held": held,  # anchors: whether the second solve made it Pareto optimal
    }
    carry_out = {"key": fnlp.key, "point": point, "index": front.get("index")} if ok else None
    return result, carry_out, warm_from, row


# ---- the study (in the client) ----------------------------------------------------------------
def plan(
    file: str,
    terms: str,
    points: int = 9,
    sets: Sequence[str] = (),
    method: str = "epsilon",
    warm: bool = True,
    out: str | None = None,
    plots: bool = False,
    command: Sequence[str] = (),
) -> tuple[Study, Path]:
    """The anchors of the front, checked; the inner points follow from them (`execute`)."""
    from ..io.loader import load_problem

    if method not in ("epsilon", "weighted"):
        raise InputError(f"{method!r}: expected epsilon or weighted", location="--method")
    if points < 2:
        raise InputError(f"{points}: the front needs at least 2 points", location="--points")
    names = [t.strip() for t in str(terms).split(",")]
    if len(names) != 2 or not all(names) or names[0] == names[1]:
        raise InputError(f"{terms!r}: expected two different terms A,B", location="--terms")
    source = file_source(file)
    spec = load_problem(file, list(sets))
    for n in names:
        pick_term(spec.problem, n, file)
    roles = {0: "anchor A", 1: "anchor B", points: FILE_ROLE}
    anchors = [
        Point(i, {"front.role": role}, tuple(sets), extra={"front": _front(names, role, warm, i)})
        for i, role in roles.items()
    ]
    config = validate_points(file, sets, anchors[:1])
    folder = Path(out) if out else Path(config["output"]["dir"] + "-" + TABLE)
    settings = {"strategy": "pareto", "terms": names, "method": method, "warm": warm}
    settings["plots"] = plots
    meta = {"terms": names, "method": method, "front_points": points}
    study = Study(TABLE, source, anchors, ["front.role"], settings, list(command), meta)
    study.keep_carries, study.model = True, model_name(config)
    return study, folder


def _front(names: Sequence[str], role: str, warm: bool, index: int, **kw: Any) -> dict:
    return {"terms": list(names), "role": role, "warm": warm, "index": index, **kw}


def inner_points(study: Study, anchors: dict[int, dict], carries: dict[int, Any]) -> list[Point]:
    """The K - 2 inner points between the anchors, in two chains from the ends to the middle."""
    names, method = study.meta["terms"], study.meta["method"]
    k = int(study.meta["front_points"])
    warm = bool(study.settings["warm"])
    a0, b0 = anchors[0]["front.A"], anchors[0]["front.B"]  # min A: A smallest, B largest
    a1, b1 = anchors[1]["front.A"], anchors[1]["front.B"]
    sa, sb = max(abs(a1 - a0), 1e-12), max(abs(b0 - b1), 1e-12)
    inner = list(range(1, k - 1))
    half = (len(inner) + 1) // 2
    chains = [inner[:half], inner[half:][::-1]]  # from anchor A down, from anchor B up
    sets = study.points[0].overrides
    out: list[Point] = []
    for chain, anchor in zip(chains, (0, 1)):
        prev = anchor
        for j in chain:
            t = j / (k - 1)  # 0 at anchor A, 1 at anchor B
            index = 1 + j
            if method == "epsilon":
                eps = b0 + t * (b1 - b0)
                q, extra = [0.0, 1.0 / sa, 1.0 / sb, math.inf, eps / sb], {"eps": eps}
            else:
                q, extra = [t, 1.0 / sa, 1.0 / sb, math.inf, math.inf], {"weight": t}
            fr = _front(names, f"{method} {j}/{k - 1}", warm, index, q=q, **extra)
            after = prev if prev > 1 else None
            p = Point(index, {"front.role": fr["role"]}, sets, after=after, extra={"front": fr})
            if prev <= 1 and carries.get(prev) is not None:
                p.extra["carry"] = carries[prev]
            out.append(p)
            prev = index
    return out


def dominates(p: tuple[float, float], q: tuple[float, float], rtol: float = 1e-4) -> bool:
    """Whether p is better than q in both terms by more than `rtol` (relative)."""
    return all(a < b - rtol * max(abs(b), 1e-12) for a, b in zip(p, q))


def lower_hull(points: Sequence[tuple[float, float]], rtol: float = 1e-6) -> list[bool]:
    """Whether each (A, B) lies on the lower-left convex hull of the points (a convex front
    has all its points there; a point above it shows a non-convex part)."""
    pts = sorted(set(points))
    hull: list[tuple[float, float]] = []
    for p in pts:
        while len(hull) >= 2:
            (x1, y1), (x2, y2) = hull[-2], hull[-1]
            if (x2 - x1) * (p[1] - y1) - (y2 - y1) * (p[0] - x1) <= 0:
                hull.pop()
            else:
                break
        hull.append(p)
    span = max(max(b for _, b in pts) - min(b for _, b in pts), 1e-300)
    out = []
    for a, b in points:
        on = any(abs(a - ha) <= 0 and abs(b - hb) <= rtol * span for ha, hb in hull)
        if not on:
            for (x1, y1), (x2, y2) in zip(hull, hull[1:]):
                if x1 <= a <= x2 and x2 > x1:
                    on = b <= y1 + (y2 - y1) * (a - x1) / (x2 - x1) + rtol * span
                    break
        out.append(on)
    return out


def execute(study: Study, out: Path, engine: Engine, quiet: bool = True) -> Outcome:
    """Anchors, then the inner points from them; pareto.csv/json and the front plot."""
    folder = StudyFolder(out, TABLE)
    folder.prepare()
    first = run_study(study, folder, engine, TABLE, quiet, "pareto anchors")
    anchors = {i: first.rows.get(i) for i in (0, 1)}
    if first.interrupted or not all(r and r.get("success") for r in anchors.values()):
        folder.update_json(TABLE, {"front": [], "note": "an anchor did not succeed: no front"})
        return first
    inner = inner_points(study, anchors, first.carries)
    second_study = replace(study, points=inner, keep_carries=False)
    rest = run_study(second_study, folder, engine, TABLE, quiet, "pareto front", first.rows)
    rest.solved += first.solved
    rest.skipped += first.skipped
    rest.time_s += first.time_s
    rows = rest.ordered()
    own = [r for r in rows if r.get("front.role") == FILE_ROLE and r.get("success")]
    done = [r for r in rows if r.get("success") and r.get("front.role") != FILE_ROLE]
    pts = [(r["front.A"], r["front.B"]) for r in done]
    on_hull = lower_hull(pts) if pts else []
    front = [
        {"index": r["index"], "A": a, "B": b, "on_convex_hull": h, "role": r["front.role"]}
        for r, (a, b), h in zip(done, pts, on_hull)
    ]
    front.sort(key=lambda f: f["A"])
    file_point = None
    if own:
        fa, fb = own[0]["front.A"], own[0]["front.B"]
        file_point = {
            "A": fa,
            "B": fb,
            "objective": own[0]["objective"],
            "dominated_by": [f["index"] for f in front if dominates((f["A"], f["B"]), (fa, fb))],
        }
    folder.update_json(
        TABLE,
        {
            "front": front,
            "time_s": rest.time_s,
            "convex": all(on_hull),
            "file_point": file_point,
            "not_successful": [r["index"] for r in rows if not r.get("success")],
        },
    )
    with staged_folder(out / "plots", "pareto plots") as tmp:
        anchor_pts = [pts[k] for k, r in enumerate(done) if r["index"] in (0, 1)]
        extra = [(file_point["A"], file_point["B"])] if file_point else []
        names = tuple(study.meta["terms"])
        front_plot(tmp / "front.png", pts, anchor_pts, names, study.meta["method"], extra)
    return rest


def describe_front(out: Path) -> list[str]:
    data = json.loads((Path(out) / f"{TABLE}.json").read_text(encoding="utf-8"))
    a, b = data["terms"]
    lines = [f"  front of {a} against {b} ({data['method']}), {len(data.get('front', []))} points:"]
    for f in data.get("front", []):
        lines.append(f"    {a} = {f['A']:.6g}  {b} = {f['B']:.6g}  ({f['role']})")
    fp = data.get("file_point")
    if fp:
        by = fp["dominated_by"]
        lines.append(
            f"  the file's weighting: {a} = {fp['A']:.6g}, {b} = {fp['B']:.6g}"
            + (f", dominated by points {by}" if by else ", not dominated by the front")
        )
    if data.get("front"):
        lines.append(
            "  the points lie on their convex hull"
            if data.get("convex")
            else "  some points lie above their convex hull: the front is not convex there"
        )
    return lines
