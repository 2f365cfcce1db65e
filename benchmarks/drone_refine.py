"""Mesh refinement of the tethered-drone co-design (issue 14): does refining the mesh where the
transcription's error is largest (near the winch's threshold crossings) keep or lower the
validated cost?

    python benchmarks/drone_refine.py [--file ground] [--tol 1e-3] [--max-rounds 2]
                                      [--out benchmarks/results/drone_refine_FILE.json]

1. the file's own co-design (its continuation strategy, as `codesign solve`): NLP size, time,
   NLP objective, the design validated on every flight (51-segment dynamic tether, exact
   switching law: docs/results/tethered_drone.md);
2. the per-interval error estimate of that solution (codesign_ocp.refine.interval_errors) and
   where the largest errors lie against the times the spring's xs crosses the thresholds XI and
   XII (the switches of the winch law);
3. mesh refinement from that solution (`refine(first=...)`, at the continuation's last NLP
   parameters, every design variable free): per round the mesh size, the largest estimated
   error, the objective and the times; then the refined design validated the same way.
The load average is recorded beside every time (2 shared cores).
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from drone import _jsonable, brief, load, validated  # noqa: E402

from codesign_ocp.atomic import write_json  # noqa: E402
from codesign_ocp.io.loader import load_problem  # noqa: E402
from codesign_ocp.models.drone.component import parse_options  # noqa: E402
from codesign_ocp.refine import interval_errors, refine  # noqa: E402
from codesign_ocp.report.sparsity import nlp_counts  # noqa: E402
from codesign_ocp.strategies import run_strategy  # noqa: E402


def crossing_times(sol, scenario: str) -> np.ndarray:
    """Grid-interval midpoints where xs crosses XI or XII (a sign change between grid points)."""
    tr = sol.scenarios[scenario]
    names = [v.name for v in sol.nlp.states]
    xs = tr.X[names.index("xs")]
    out = []
    for key in ("XI", "XII"):
        d = np.sign(xs - float(sol.design[key]))
        k = np.nonzero(d[:-1] * d[1:] < 0)[0]
        out += list(0.5 * (tr.t[k] + tr.t[k + 1]))
    return np.sort(np.array(out))


def error_profile(sol, scenario: str, crossings: np.ndarray, top: int = 20) -> dict:
    """The interval errors of a solution and how far its `top` worst intervals lie from the
    nearest threshold crossing (in intervals' widths)."""
    t = time.perf_counter()
    e = interval_errors(sol, scenario)
    took = time.perf_counter() - t
    grid = sol.scenarios[scenario].t
    mid = 0.5 * (grid[:-1] + grid[1:])
    h = np.diff(grid)
    worst = np.argsort(-e)[:top]
    dist = (
        [float(np.min(np.abs(crossings - mid[k])) / h[k]) for k in worst] if crossings.size else []
    )
    return {
        "time_estimate_s": took,
        "max_error": float(e.max()),
        "median_error": float(np.median(e)),
        "quantiles": {q: float(np.quantile(e, float(q))) for q in ("0.5", "0.9", "0.99")},
        "worst_intervals": [int(k) for k in worst],
        "worst_errors": [float(e[k]) for k in worst],
        "worst_distance_to_crossing_h": dist,
        "errors": e.tolist(),
    }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--file", default="ground")
    ap.add_argument("--set", action="append", default=[], help="KEY=VALUE override")
    ap.add_argument("--tol", type=float, default=None, help="default: a tenth of the worst")
    ap.add_argument("--max-rounds", type=int, default=2)
    ap.add_argument("--max-split", type=int, default=4)
    ap.add_argument(
        "--out", default=None, help="default: benchmarks/results/drone_refine_FILE.json"
    )
    args = ap.parse_args(argv)
    path = ROOT / "problems" / "tethered_drone" / f"{args.file}.yaml"
    args.out = args.out or str(ROOT / "benchmarks" / "results" / f"drone_refine_{args.file}.json")
    spec = load_problem(path, args.set)
    _, cfg, _ = parse_options(spec.config["model"]["options"])
    out: dict = {"file": str(path.relative_to(ROOT)), "overrides": args.set, "cpus": os.cpu_count()}
    out["load_start"] = load()

    t = time.perf_counter()
    res = run_strategy(spec.strategy, spec.problem, spec.transcription, spec.solver_options,
                       **{**spec.strategy_options, "validate": False})  # fmt: skip
    sol0 = res.solution
    scenario = sol0.nlp.layouts[0].scenario.name
    out["codesign"] = {
        "status": res.status,
        "success": res.success,
        "time_total_s": time.perf_counter() - t,
        "stages": res.stages,
        "nlp": nlp_counts(sol0.nlp),
        "intervals": len(sol0.scenarios[scenario].t) - 1,
        "nlp_objective": sol0.objective,
        "design": sol0.design,
        "load": load(),
    }
    crossings = crossing_times(sol0, scenario)
    out["codesign"]["threshold_crossings_t"] = crossings.tolist()
    out["codesign"]["errors"] = error_profile(sol0, scenario, crossings)
    out["codesign"]["validated"] = validated(sol0.design, cfg)
    c = out["codesign"]
    print(f"co-design: {res.status}, {c['time_total_s']:.0f} s, N = {c['intervals']}, "
          f"J = {sol0.objective:.6f}, max error {c['errors']['max_error']:.3g} (median "
          f"{c['errors']['median_error']:.3g}); {brief(c['validated'])}", flush=True)  # fmt: skip
    dist = np.round(c["errors"]["worst_distance_to_crossing_h"], 1).tolist()
    print(f"  {crossings.size} threshold crossings; worst intervals' distance to one [h]: {dist}",
          flush=True)  # fmt: skip

    tol = args.tol if args.tol is not None else c["errors"]["max_error"] / 10
    opts = dict(spec.solver_options)
    expand = bool(opts.pop("expand", False))
    t = time.perf_counter()
    ref = refine(
        spec.problem,
        spec.transcription,
        opts,
        tol=tol,
        max_rounds=args.max_rounds,
        max_split=args.max_split,
        expand=expand,
        first=sol0,
        parameters=sol0.parameters(scenario),
        callback=lambda r: print(
            f"  round {r.round}: N = {sum(r.intervals.values())}, max error {r.max_error:.3g}, "
            f"J = {r.objective:.6f} ({r.status}, {r.iterations} it., build "
            f"{r.time_build_s:.1f} s, solve {r.time_solve_s:.1f} s, estimate "
            f"{r.time_estimate_s:.1f} s)",
            flush=True,
        ),
    )
    sol = ref.solution
    out["refined"] = {
        "tol": tol,
        "converged": ref.converged,
        "time_total_s": time.perf_counter() - t,
        "rounds": [r.to_dict() for r in ref.rounds],
        "nlp": nlp_counts(sol.nlp),
        "intervals": len(sol.scenarios[scenario].t) - 1,
        "mesh_t": sol.scenarios[scenario].t.tolist(),
        "nlp_objective": sol.objective,
        "status": sol.status,
        "design": sol.design,
        "load": load(),
    }
    r = out["refined"]
    if sol is not sol0:
        cr = crossing_times(sol, scenario)
        r["threshold_crossings_t"] = cr.tolist()
        r["errors"] = error_profile(sol, scenario, cr)
        r["validated"] = validated(sol.design, cfg)
        print(f"refined: {sol.status}, N = {r['intervals']}, J = {sol.objective:.6f}; "
              f"{brief(r['validated'])}", flush=True)  # fmt: skip
    out["load_end"] = load()
    write_json(Path(args.out), _jsonable(out))
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
