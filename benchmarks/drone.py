"""Tethered-drone co-design benchmark (issue 10): NLP size, build and solve times, the design
search alone against the NLP after it, validated costs on both flights, and the old drone NLP
side by side.

    python benchmarks/drone.py [--files ground,above_ground] [--skip speed,sequential,...]
                               [--figures docs/results/figures] [--out results/drone.json]
                               [--update]  (keep the JSON's sections not run again)

For each configuration file (problems/tethered_drone/<name>.yaml):
  - initial: the initial design validated on the co-design and the long flight;
  - search: the design search alone (single shooting, the first stage of the co-design);
  - codesign: `codesign solve` of the file (the continuation strategy: search, then the NLP),
    its IPOPT profile (function and derivative evaluations against the rest: linear solver and
    algorithm), the design validated on both flights;
  - sequential: plant first with the initial gains, then the gains (single shooting);
  - for a file with adaptive thresholds: the same with fixed thresholds (the malfunction of
    SPEC §4 at the initial design, and a co-design with fixed thresholds).
`before`: the ground co-design of the drone code before this issue (commit fdcc2ae: the chain's
Newton steps unrolled inside every expression), run from a temporary git worktree of that
commit in a subprocess, with its IPOPT profile: before and after on this machine in one run.
`speed`: issue 10's speed-up of the design search side by side: `codesign solve ground.yaml`
of the code before it (SPEED_BEFORE) and of this tree, each in a subprocess (its search, NLP
build and solve, total without the validation, validated costs), and one search evaluation
(simulation with sensitivities) of ground.yaml, of its two-flight search and of
two_drones.yaml in both.
`derivatives`: the final NLP of each file at its shipped size, its constraint Jacobian and
Lagrangian Hessian by CasADi's AD against block derivatives (`solver.derivatives`: on the
virtual machine, and compiled from an empty cache and from a full one): set-up and one
evaluation of each, and the largest difference.
Validation = the 51-segment dynamic tether and the exact switching law. The load average is
recorded beside every timing (this machine has 2 cores, often shared).
"""

from __future__ import annotations

import argparse
import json
import os
import re
import subprocess
import sys
import tempfile
import time
from contextlib import contextmanager
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from codesign_ocp.errors import RunFailed  # noqa: E402
from codesign_ocp.io.loader import load_problem  # noqa: E402
from codesign_ocp.models.drone.component import parse_options  # noqa: E402
from codesign_ocp.models.drone.shooting import sequential_design, single_shooting  # noqa: E402
from codesign_ocp.models.drone.validation import summary_entry, validate_flights  # noqa: E402
from codesign_ocp.report.sparsity import nlp_counts  # noqa: E402
from codesign_ocp.strategies import run_strategy  # noqa: E402

BEFORE = "fdcc2ae"  # the drone code before issue 10
SPEED_BEFORE = "b99dc7d"  # the search before its simulations were compiled (issue 10's speed)
#: one search evaluation of each: (file, overrides)
EVALUATIONS = {
    "ground": ("ground", []),
    "ground_two_flights": ("ground", ["model.options.nlp.flights=[codesign, long]"]),
    "two_drones": ("two_drones", []),
}
#: one evaluation of a search objective, run in the code of a tree (PYTHONPATH): JSON out
_EVALUATE = """
import json, sys, time, numpy as np
from codesign_ocp.io.loader import load_problem
from codesign_ocp.models.drone.shooting import search_objective
spec = load_problem(sys.argv[1], json.loads(sys.argv[2]))
cfg = spec.problem.drone_config
t = time.perf_counter(); obj = search_objective(cfg); build = time.perf_counter() - t
d, out = cfg.initial_design_vector(), []
for k in range(3):  # three designs: the memo on the last design is not what is timed
    t = time.perf_counter(); J = obj.evaluate(d * (1 + 0.01 * k))[0]
    out.append({"time_s": time.perf_counter() - t, "J": float(J)})
parts = getattr(obj, "parts", [obj])
print(json.dumps({"build_s": build, "evaluations": out, "failures": obj.failures,
                  "simulator": [getattr(o, "simulator", "virtual machine") for o in parts]}))
"""
#: configurations beside the shipped files: name -> (file, overrides). ``ground_as_before``
#: is ground.yaml without the ground-clearance limit (SPEC §3.4 added it after `before`): the
#: same problem as `before`, to compare the validated result of the new NLP with the old one
VARIANTS = {
    # above_ground.yaml co-designed over both flights as two scenarios sharing the design
    # (issue 10: its 60 s co-design runs the tether onto the ground on the 200 s flight)
    "above_ground_two_flights": ("above_ground", ["model.options.nlp.flights=[codesign, long]"]),
    "ground_as_before": (
        "ground",
        ["model.options.tether.clearance_radius=1000", "model.options.nlp.clearance_margin=0"],
    ),
}


def _jsonable(o):
    if isinstance(o, dict):
        return {k: _jsonable(v) for k, v in o.items()}
    if isinstance(o, list | tuple):
        return [_jsonable(v) for v in o]
    if isinstance(o, np.floating | np.integer):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    return o


def load() -> list[float]:
    return [round(v, 2) for v in os.getloadavg()]


def validated(design, cfg) -> dict:
    """Validation records of a design on every flight (without trajectories)."""
    return {k: summary_entry(v) for k, v in validate_flights(design, cfg).items()}


def brief(records: dict) -> str:
    return ", ".join(
        f"{k} J = {v['cost']:.4f}{'' if v['within_limits'] else ' (LIMITS)'}"
        if v["completed"] else f"{k}: {v['message']}"
        for k, v in records.items()
    )  # fmt: skip


def ipopt_profile(stats: dict, wall_s: float | None = None) -> dict:
    """Wall time of IPOPT's callbacks (function and derivative evaluations) against the rest
    (linear solver and algorithm), from CasADi's solver statistics; the solve's total from
    `wall_s` when the statistics lack it (a solve through the Solver's iteration callback)."""
    keys = ("nlp_f", "nlp_g", "nlp_grad_f", "nlp_jac_g", "nlp_hess_l")
    calls = {k: float(stats.get(f"t_wall_{k}", 0.0)) for k in keys}
    total = float(stats.get("t_wall_total") or wall_s or 0.0)
    return {
        "iterations": int(stats.get("iter_count", 0)),
        "total_s": total,
        "evaluations_s": sum(calls.values()),
        "by_function_s": calls,
        "linear_solver_and_algorithm_s": total - sum(calls.values()),
        "per_iteration_s": total / max(int(stats.get("iter_count", 0)), 1),
    }


def codesign(spec, cfg) -> tuple[dict, dict]:
    """The file's own strategy (as `codesign solve`, with its validation and, if the file
    sets `validated_choice`, the searched design when the NLP's breaks a limit): the result
    and the reported design. ``time_total_s`` leaves the validations out (they are
    ``time_validation_s``)."""
    t = time.perf_counter()
    res = run_strategy(spec.strategy, spec.problem, spec.transcription, spec.solver_options,
                       **spec.strategy_options)  # fmt: skip
    total = time.perf_counter() - t
    sol = res.solution
    d = res.to_dict()
    checks = [d.get("validation") or {}, (d.get("nlp_optimum") or {}).get("validation") or {}]
    t_val = sum(float(r.get("time_s") or 0.0) for c in checks for r in c.values()
                if isinstance(r, dict))  # fmt: skip
    out = {
        "load_before": load(),
        "status": res.status,
        "success": res.success,
        "iterations": res.iterations,
        "nlp": nlp_counts(sol.nlp),
        "time_build_s": sol.nlp.time_build_s,
        "time_total_s": total - t_val,
        "time_validation_s": t_val,
        "stages": res.stages,
        "nlp_objective": sol.objective,
        "design": sol.design,
        "final_nlp_profile": ipopt_profile(sol.stats, res.stages[-1].get("time_solve_s")),
    }
    if "design_source" in d:
        out["design_source"], out["nlp_optimum"] = d["design_source"], d["nlp_optimum"]
    search = [s for s in res.stages if s["stage"].startswith("design search")]
    if search:
        out["time_search_s"] = float(search[0].get("time_solve_s") or 0.0)
        out["time_nlp_s"] = out["time_total_s"] - out["time_search_s"]
    out["validated"] = d.get("validation") or validated(sol.design, cfg)
    out["load_after"] = load()
    return out, sol.design


@contextmanager
def tree_of(rev: str | None):
    """The source tree of revision `rev` (a temporary git worktree), or this tree (None)."""
    if rev is None:
        yield ROOT
        return
    with tempfile.TemporaryDirectory() as tmp:
        tree = Path(tmp) / "tree"
        subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "--detach", str(tree), rev],
                       check=True, capture_output=True)  # fmt: skip
        try:
            yield tree
        finally:
            subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force", str(tree)],
                           check=False, capture_output=True)  # fmt: skip


def _env(tree: Path) -> dict:
    return {**os.environ, "PYTHONPATH": str(tree), "OMP_NUM_THREADS": "1"}


def cli_solve(tree: Path, file: str = "ground", extra: tuple[str, ...] = ()) -> dict:
    """`codesign solve problems/tethered_drone/<file>.yaml` with the code of `tree` in a
    subprocess: wall time, summary.json and IPOPT's log."""
    with tempfile.TemporaryDirectory() as tmp:
        run = Path(tmp) / "run"
        cmd = [sys.executable, "-m", "codesign_ocp.cli", "solve",
               f"problems/tethered_drone/{file}.yaml", "--out", str(run), "--quiet",
               *extra]  # fmt: skip
        load0 = load()
        t = time.perf_counter()
        subprocess.run(cmd, cwd=tree, env=_env(tree), check=False, capture_output=True)
        wall = time.perf_counter() - t
        return {
            "wall_s": wall,
            "load_before": load0,
            "load_after": load(),
            "summary": json.loads((run / "summary.json").read_text()),
            "log": (run / "ipopt.log").read_text(),
        }


def before(rev: str = BEFORE) -> dict:
    """The ground co-design of revision `rev` in a subprocess from a temporary worktree, with
    IPOPT's timing statistics of its final solve."""
    with tree_of(rev) as tree:
        r = cli_solve(tree, extra=("--set", "solver.ipopt.print_timing_statistics=yes"))
    s, log, wall = r["summary"], r["log"], r["wall_s"]
    last = log[log.rfind("Timing Statistics") :]

    def seconds(label: str) -> float | None:
        m = re.search(rf"{label}\.*:\s+([0-9.]+)", last)
        return float(m.group(1)) if m else None

    return {
        "revision": rev,
        "what": "ground.yaml co-design before issue 10: the chain's two unknowns by Newton "
        "steps unrolled inside every expression (MX, not expanded)",
        "status": s["status"],
        "iterations": s["iterations"],
        "time_build_s": s["time_build_s"],
        "time_total_s": wall,
        "nlp_objective": s["objective"],
        "nlp": s["nlp"],
        "design": s["design"],
        "final_nlp_profile": {  # IPOPT's own timing statistics (CPU seconds)
            "total_s": seconds("OverallAlgorithm"),
            "evaluations_s": seconds("Function Evaluations"),
            "lagrangian_hessian_s": seconds(" Lagrangian Hessian"),
            "constraint_jacobian_s": seconds(" Inequality constraint Jacobian"),
            "linear_factorization_s": seconds(" LinearSystemFactorization"),
        },
    }


def derivatives_speed(file: str, repeats: int = 3) -> dict:
    """The file's final NLP: nlpsol set-up and one evaluation of nlp_jac_g and nlp_hess_l
    (best of `repeats`) with CasADi's AD and with block derivatives (virtual machine;
    compiled from an empty cache, then from the cache), at the initial guess."""
    import casadi as ca

    from codesign_ocp.derivatives import BlockDerivatives
    from codesign_ocp.nlp import TranscribedNLP

    spec = load_problem(ROOT / "problems" / "tethered_drone" / f"{file}.yaml")
    tr = spec.transcription
    t = time.perf_counter()
    nlp = TranscribedNLP(spec.problem, tr["scheme"], tr["degree"], lift_designs=True)
    rec = {"nlp": nlp.sizes(), "time_transcribe_s": time.perf_counter() - t, "load": load()}
    x = np.asarray(nlp.initial_guess(), float).ravel()
    p = np.asarray(nlp.parameter_vector(), float).ravel()
    lam = np.random.default_rng(0).standard_normal(nlp.g.numel())
    quiet = {"ipopt.print_level": 0, "print_time": False}
    ref = None
    with tempfile.TemporaryDirectory() as cache:
        os.environ["CODESIGN_CACHE"] = cache
        for how in ("casadi", "blocks", "compiled (empty cache)", "compiled (cached)"):
            t = time.perf_counter()
            opts = dict(quiet)
            if how != "casadi":
                bd = BlockDerivatives(nlp.w, nlp.P, nlp.f_obj, nlp.g, nlp.sites,
                                      compile=how.startswith("compiled"))  # fmt: skip
                opts.update(bd.options())
            fn = ca.nlpsol("bench", "ipopt", nlp.nlp_dict(), opts)
            row = {"setup_s": time.perf_counter() - t, "load": load()}
            vals = []
            for name, args in (("jac_g", [x, p]), ("hess_l", [x, p, 1.0, lam])):
                f = fn.get_function(f"nlp_{name}")
                best = np.inf
                for _ in range(repeats):
                    t = time.perf_counter()
                    v = f(*args)
                    best = min(best, time.perf_counter() - t)
                row[f"{name}_s"] = best
                vals.append(ca.DM(v[-1] if isinstance(v, (list, tuple)) else v))
            if ref is None:
                ref = vals
            else:
                row["max_rel_difference"] = max(
                    float(ca.norm_inf(a - b)) / max(float(ca.norm_inf(a)), 1e-300)
                    for a, b in zip(ref, vals)
                )
            rec[how] = row
            print(f"derivatives {file} {how}: set-up {row['setup_s']:.1f} s, jac "
                  f"{row['jac_g_s']:.3f} s, hess {row['hess_l_s']:.3f} s", flush=True)  # fmt: skip
        os.environ.pop("CODESIGN_CACHE")
    return rec


SEARCH_KEYS = ("objective", "iterations", "simulations", "failed_simulations", "time_solve_s")


def solve_record(r: dict) -> dict:
    """A `cli_solve` run as the speed table's row: the search, the NLP's build and solve, the
    total without the validation of the design (which `codesign solve` runs after)."""
    s = r["summary"]
    stages = s.get("stages", [])
    search = next((st for st in stages if st["stage"].startswith("design search")), {})
    final = stages[-1] if stages else {}
    checks = sum(float(v.get("time_s") or 0.0) for v in (s.get("validation") or {}).values())
    return {
        "status": s["status"],
        "nlp_objective": s["objective"],
        "design": s["design"],
        "search": {k: search.get(k) for k in SEARCH_KEYS},
        "nlp_iterations": final.get("iterations"),
        "nlp_build_s": final.get("time_build_s"),
        "nlp_solve_s": final.get("time_solve_s"),
        "validation_s": checks,
        "time_total_s": float(s["time_total_s"]) - checks,
        "wall_s": r["wall_s"],
        "validated": {
            k: {"cost": v.get("cost"), "within_limits": v.get("within_limits")}
            for k, v in (s.get("validation") or {}).items()
        },  # fmt: skip
        "load_before": r["load_before"],
        "load_after": r["load_after"],
    }


def one_evaluation(tree: Path, file: str, overrides: list[str]) -> dict:
    """One search evaluation (a simulation with sensitivities) with the code of `tree`."""
    path = ROOT / "problems" / "tethered_drone" / f"{file}.yaml"
    cmd = [sys.executable, "-c", _EVALUATE, str(path), json.dumps(overrides)]
    load0 = load()
    p = subprocess.run(cmd, cwd=tree, env=_env(tree), capture_output=True, text=True)
    if p.returncode != 0:
        return {"error": p.stderr.strip().splitlines()[-1:] or ["failed"], "load": load0}
    return {**json.loads(p.stdout.strip().splitlines()[-1]), "load": [load0, load()]}


def speed(rev: str = SPEED_BEFORE) -> dict:
    """Issue 10's speed target side by side: ground.yaml's co-design and one search evaluation
    of each configuration, with the code of `rev` and with this tree."""
    out: dict = {"before_revision": rev}
    for label, r in (("before", rev), ("after", None)):
        with tree_of(r) as tree:
            out[label] = {"evaluation": {n: one_evaluation(tree, f, o)
                                         for n, (f, o) in EVALUATIONS.items()}}  # fmt: skip
            out[label]["codesign"] = solve_record(cli_solve(tree))
        c = out[label]["codesign"]
        costs = ", ".join(f"{k} {v['cost']:.5f}" for k, v in c["validated"].items())
        evals = ", ".join(
            f"{n} {e['evaluations'][1]['time_s']:.2f} s" if "evaluations" in e else f"{n} failed"
            for n, e in out[label]["evaluation"].items()
        )
        print(f"speed, {label}: {c['status']} in {c['time_total_s']:.0f} s (search "
              f"{c['search']['time_solve_s']:.0f} s, NLP {c['nlp_iterations']} it. "
              f"{c['nlp_build_s']:.0f} + {c['nlp_solve_s']:.0f} s), validated {costs}; "
              f"one evaluation: {evals}", flush=True)  # fmt: skip
    return out


def bench_file(name: str, skip: set, figures: str | None) -> dict:
    file, overrides = VARIANTS.get(name, (name, []))
    path = ROOT / "problems" / "tethered_drone" / f"{file}.yaml"
    spec = load_problem(path, overrides)
    _, cfg, _ = parse_options(spec.config["model"]["options"])
    out: dict = {"file": str(path.relative_to(ROOT)), "overrides": overrides, "load_start": load()}
    t = time.perf_counter()
    out["initial"] = validated(cfg.initial_design_vector(), cfg)
    print(f"{name}: initial design: {brief(out['initial'])} ({time.perf_counter() - t:.0f} s)",
          flush=True)  # fmt: skip
    if "search" not in skip:
        s = single_shooting(cfg)
        out["search"] = {"objective": s.objective, "success": s.success, "design": s.design,
                         "time_s": s.time_s, "stages": s.stages,
                         "validated": validated(s.design, cfg)}  # fmt: skip
        print(f"{name}: search alone: J = {s.objective:.4f} in {s.time_s:.0f} s; "
              f"{brief(out['search']['validated'])}", flush=True)  # fmt: skip
    out["codesign"], design = codesign(spec, cfg)
    c = out["codesign"]
    print(f"{name}: co-design: {c['status']}, {c['iterations']} iterations, "
          f"{c['time_total_s']:.0f} s (search {c.get('time_search_s', 0):.0f} s), NLP J = "
          f"{c['nlp_objective']:.4f}; {brief(c['validated'])}", flush=True)  # fmt: skip
    if "sequential" not in skip:
        q = sequential_design(cfg)
        out["sequential"] = {"objective": q.objective, "success": q.success,
                             "design": q.design, "time_s": q.time_s, "stages": q.stages,
                             "validated": validated(q.design, cfg)}  # fmt: skip
        print(f"{name}: sequential: {brief(out['sequential']['validated'])}", flush=True)
    if cfg.params.station.adaptive_thresholds and "fixed" not in skip:
        fspec = load_problem(path, [*overrides, "model.options.station.adaptive_thresholds=false"])
        _, fcfg, _ = parse_options(fspec.config["model"]["options"])
        out["fixed_thresholds"] = {"initial": validated(fcfg.initial_design_vector(), fcfg)}
        print(f"{name}: fixed thresholds, initial design: "
              f"{brief(out['fixed_thresholds']['initial'])}", flush=True)  # fmt: skip
        t = time.perf_counter()
        try:
            out["fixed_thresholds"]["codesign"], _ = codesign(fspec, fcfg)
        except RunFailed as e:  # a failure is a result: recorded, the benchmark goes on
            out["fixed_thresholds"]["codesign"] = {
                "error": str(e),
                "time_s": time.perf_counter() - t,
                "load": load(),
            }
            print(f"{name}: co-design with fixed thresholds failed: {e}", flush=True)
        else:
            fc = out["fixed_thresholds"]["codesign"]
            print(f"{name}: co-design with fixed thresholds: {fc['status']}, "
                  f"{fc['time_total_s']:.0f} s; {brief(fc['validated'])}", flush=True)  # fmt: skip
    if figures:
        figure_set(name, cfg, design, out, figures)
    return out


def figure_set(name: str, cfg, design, out: dict, folder: str) -> None:
    """The flight figures of the initial and the co-designed design on both flights, and the
    threshold figure of the long flight."""
    from codesign_ocp.models.drone.figures import flight_figures, threshold_figure
    from codesign_ocp.models.drone.validation import validate

    for flight, fl in cfg.flights().items():
        runs = {"initial": validate(cfg.initial_design_vector(), cfg, fl)["result"],
                "co-design": validate(design, cfg, fl)["result"]}  # fmt: skip
        flight_figures(runs, folder, prefix=f"{name}_{flight}_")
        threshold_figure(runs, Path(folder) / f"{name}_{flight}_thresholds.png")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--files", default="ground,above_ground")
    ap.add_argument(
        "--skip",
        default="",
        help="comma list of: speed, derivatives, search, sequential, fixed, before",
    )
    ap.add_argument("--out", default=str(ROOT / "benchmarks/results/drone.json"))
    ap.add_argument("--figures", default=None, help="folder for the flight figures")
    keep = "keep the sections of the existing JSON that this run does not redo"
    ap.add_argument("--update", action="store_true", help=keep)
    args = ap.parse_args(argv)
    skip = set(filter(None, args.skip.split(",")))
    path = Path(args.out)
    out: dict = json.loads(path.read_text()) if args.update and path.exists() else {}
    out["machine"] = {"cpus": os.cpu_count(), "load_start": load()}

    def save():
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(".json.tmp")
        tmp.write_text(json.dumps(_jsonable(out), indent=2) + "\n")
        tmp.replace(path)

    if "speed" not in skip:
        out["speed"] = speed()
        save()
    if "derivatives" not in skip:
        out["derivatives"] = {
            name: derivatives_speed(name) for name in filter(None, args.files.split(","))
        }
        save()
    for name in filter(None, args.files.split(",")):
        out[name] = bench_file(name, skip, args.figures)
        save()
    if "before" not in skip:
        out["before"] = before()
        b = out["before"]
        print(f"before ({b['revision']}): {b['status']}, {b['time_total_s']:.0f} s, "
              f"NLP J = {b['nlp_objective']:.4f}", flush=True)  # fmt: skip
        save()
    out["machine"]["load_end"] = load()
    save()
    return 0


if __name__ == "__main__":
    sys.exit(main())
