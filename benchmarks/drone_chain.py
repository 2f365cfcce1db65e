"""Chain-of-drones benchmark (issue 11, SPEC §5): NLP size and build time for N = 1, 2, 3; the
two-drone co-design (shared and per-station designs) against the initial and the sequential
design, validated on both flights; the three-drone chain's long flight.

    python benchmarks/drone_chain.py [--skip size,size_unlifted,initial,search,from_search,
                                             codesign,per_station,sequential,three]
                                     [--time-limit S] [--figures docs/results/figures]
                                     [--animation]
                                     [--out benchmarks/results/drone_chain.json]

- size: the co-design NLP of N = 1 (drone 1 of two_drones.yaml alone, its §5 flights),
  N = 2 (two_drones.yaml) and N = 3 (three_drones.yaml): the Problem's build (symbolic model,
  rest state), the NLP's build, IPOPT's set-up, variables, constraints and nonzeros, and the
  per-drone increments (linear growth: ratio 1); the grid and tethers of the files;
- size_unlifted: the same without the files' design lifting (the dense design rows of the
  Hessian make IPOPT's set-up superlinear);
- initial: the initial design validated on both flights (51-segment tethers, exact law);
- search: the design search alone (the co-design's first stage), shared and per station, with
  the rest state's Newton started per trial design (shipped) and from the initial design's
  rest state (`InitialRestStart`, before);
- from_search: the NLP (as `codesign solve`) from the design of part `search`'s shared search
  instead of its own search (SLSQP's path, and so its local optimum, depends on round-off);
- codesign / per_station: `codesign solve two_drones.yaml` (and with nlp.per_station=true),
  status, iterations, wall and CPU times (search and NLP), the NLP objective, the design
  validated on both flights with the metrics per drone and station;
- sequential: plant first with the initial gains, then the gains (single shooting);
- three: three_drones.yaml's initial design over its long flight.
Each record has the load average beside its times (2 shared cores: CPU seconds are the
steadier measure).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from benchmarks.drone import _jsonable, brief, codesign, load, validated  # noqa: E402
from codesign_ocp.io.loader import load_problem  # noqa: E402
from codesign_ocp.models.drone.component import parse_options  # noqa: E402
from codesign_ocp.models.drone.shooting import (  # noqa: E402
    ShootingObjective,
    StagedResult,
    sequential_design,
    shooting_search,
    single_shooting,
)
from codesign_ocp.nlp import TranscribedNLP  # noqa: E402
from codesign_ocp.report.sparsity import nlp_counts  # noqa: E402
from codesign_ocp.solver import Solver  # noqa: E402
from codesign_ocp.stopping import time_limit  # noqa: E402

FILES = ROOT / "problems" / "tethered_drone"
TWO, THREE = FILES / "two_drones.yaml", FILES / "three_drones.yaml"
PART_NAMES = (
    "size",
    "size_unlifted",
    "initial",
    "search",
    "from_search",
    "codesign",
    "per_station",
    "sequential",
    "three",
)


def one_drone_overrides() -> list[str]:
    """two_drones.yaml with drone 1 alone: its §5 flights, no station on it."""
    spec = load_problem(TWO)
    flights = spec.config["model"]["options"]["flights"]
    sets = ["model.options.configuration.drones=1"]
    for name, fl in flights.items():
        one = {"times": fl["times"], "waypoints": fl["drones"][0]["waypoints"]}
        sets.append(f"model.options.flights.{name}={json.dumps(one)}")
    return sets


def size(path: Path, overrides: list[str], setup: bool = True) -> dict:
    """Sizes and build times of a file's co-design NLP: the Problem (symbolic model and rest
    state), the NLP's transcription, and IPOPT's set-up (the nlpsol object: derivative
    functions and their sparsity), wall and CPU seconds each."""
    t, c = time.perf_counter(), time.process_time()
    spec = load_problem(path, overrides)
    t_problem, c_problem = time.perf_counter() - t, time.process_time() - c
    t, c = time.perf_counter(), time.process_time()
    nlp = TranscribedNLP(spec.problem, **dict(spec.transcription))
    out = {
        "load": load(),
        "transcription": dict(spec.transcription),
        "time_problem_s": t_problem,
        "cpu_problem_s": c_problem,
        "time_build_s": nlp.time_build_s,
        "cpu_build_s": time.process_time() - c,
        "n_states": nlp.nx,
        "n_algebraic": len(spec.problem.algebraics),
        "n_design": len(nlp.designs),
        **nlp_counts(nlp),
    }
    if setup:
        t, c = time.perf_counter(), time.process_time()
        opts = dict(spec.solver_options)
        Solver(nlp, opts, expand=bool(opts.pop("expand", False))).function()
        out["time_ipopt_setup_s"] = time.perf_counter() - t
        out["cpu_ipopt_setup_s"] = time.process_time() - c
    out["load_after"] = load()
    return out


def growth(sizes: dict) -> dict:
    """Per-drone increments of every count and time from N = 1 to 2 and 2 to 3, and their
    ratio (1 for growth linear in N)."""
    out = {}
    for key, v1 in sizes["1"].items():
        if not isinstance(v1, (int, float)) or key.startswith(("load", "n_design")):
            continue
        d12, d23 = sizes["2"][key] - v1, sizes["3"][key] - sizes["2"][key]
        out[key] = {"from_1_to_2": d12, "from_2_to_3": d23,
                    "ratio": d23 / d12 if d12 else None}  # fmt: skip
    return out


def tracking(records: dict) -> dict:
    """Mean and max tracking error of every drone on every flight [m]."""
    return {
        flight: {k: v for k, v in r["metrics"].items() if "tracking_error" in k}
        for flight, r in records.items()
    }


def solved(
    path: Path, overrides: list[str], found: StagedResult | None = None
) -> tuple[dict, dict, object]:
    """The file's co-design (as `codesign solve`, within the file's `solver.time_limit_s`),
    with CPU time and tracking errors; `found`: the NLP from this search's design instead of
    the file's own search."""
    spec = load_problem(path, overrides)
    _, cfg, _ = parse_options(spec.config["model"]["options"])
    if found is not None:
        spec.problem.extend(design_search=lambda p: shooting_search(cfg, p, found=found))
    c = time.process_time()
    with time_limit(spec.time_limit_s):
        out, design = codesign(spec, cfg)
    out["time_limit_s"] = spec.time_limit_s
    out["cpu_total_s"] = time.process_time() - c
    out["tracking"] = tracking(out["validated"])
    v = out["validated"]["codesign"]
    if v["cost"] is not None:
        out["validated_vs_nlp"] = (v["cost"] - out["nlp_objective"]) / out["nlp_objective"]
    return out, design, cfg


class InitialRestStart(ShootingObjective):
    """The search before its rest start per trial design: the rest state's Newton started
    from the initial design's rest state at every trial design (for the comparison)."""

    def rest_start(self, d):
        return self.u0


def searches() -> dict:
    """The design search alone (the co-design's first stage), shared and per station, with
    the rest state's Newton started per trial design (shipped) and from the initial design's
    rest state (before), each design validated on both flights."""
    out = {}
    for key, sets in (("shared", []), ("per_station", ["model.options.nlp.per_station=true"])):
        spec = load_problem(TWO, sets)
        _, cfg, _ = parse_options(spec.config["model"]["options"])
        for start, cls in (("initial_rest", InitialRestStart), ("per_design", ShootingObjective)):
            c = time.process_time()
            s = single_shooting(cfg, objective=cls(cfg))
            rec = validated(s.design, cfg)
            out[f"{key}_{start}"] = {
                "objective": s.objective, "success": s.success, "design": s.design,
                "time_s": s.time_s, "cpu_s": time.process_time() - c, "stages": s.stages,
                "validated": rec, "tracking": tracking(rec), "load": load(),
            }  # fmt: skip
            print(f"search {key}, rest start {start}: J = {s.objective:.4f}, "
                  f"{s.stages[0]['failed_simulations']} of {s.stages[0]['simulations']} "
                  f"simulations failed, {s.time_s:.0f} s; {brief(rec)}", flush=True)  # fmt: skip
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--skip", default="", help=f"comma list of: {', '.join(PART_NAMES)}")
    ap.add_argument("--time-limit", type=float, default=None,
                    help="wall-clock limit of each co-design [s]: it stops there with the "
                    "point reached")  # fmt: skip
    ap.add_argument("--out", default=str(ROOT / "benchmarks/results/drone_chain.json"))
    ap.add_argument("--figures", default=None, help="folder for the chain figures")
    ap.add_argument("--animation", action="store_true", help="also the long flight as a GIF")
    args = ap.parse_args(argv)
    skip = set(filter(None, args.skip.split(",")))
    path = Path(args.out)
    out: dict = json.loads(path.read_text()) if path.is_file() else {}
    out["machine"] = {"cpus": os.cpu_count(), "load_start": load()}

    def save():
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(".json.tmp")
        tmp.write_text(json.dumps(_jsonable(out), indent=2) + "\n")
        tmp.replace(path)

    for key, sets in (("size", []), ("size_unlifted", ["transcription.lift_designs=false"])):
        if key in skip:
            continue
        out[key] = {}
        for n, (file, over) in (("1", (TWO, one_drone_overrides())), ("2", (TWO, [])),
                                ("3", (THREE, []))):  # fmt: skip
            s = out[key][n] = size(file, [*over, *sets])
            print(f"{key} N = {n}: {s['n_variables']} variables, {s['n_constraints']} "
                  f"constraints, problem {s['time_problem_s']:.1f} s, NLP build "
                  f"{s['time_build_s']:.2f} s, IPOPT set-up {s['time_ipopt_setup_s']:.1f} s, "
                  f"load {s['load'][0]}", flush=True)  # fmt: skip
            save()
        out[key]["growth"] = growth(out[key])
        save()
    spec = load_problem(TWO)
    _, cfg, _ = parse_options(spec.config["model"]["options"])
    designs = {"initial": cfg.initial_design_vector()}
    if "initial" not in skip:
        t = time.perf_counter()
        rec = validated(cfg.initial_design_vector(), cfg)
        out["initial"] = {"validated": rec, "tracking": tracking(rec),
                          "time_s": time.perf_counter() - t, "load": load()}  # fmt: skip
        print(f"initial design: {brief(rec)}", flush=True)
        save()
    if "search" not in skip:
        out["search"] = searches()
        save()
    if "from_search" not in skip:  # the NLP from the better (shared) search of part `search`
        s = out["search"]["shared_per_design"]
        found = StagedResult(s["design"], s["objective"], s["success"], s["stages"], s["time_s"])
        out["from_search"], designs["from_search"], _ = solved(TWO, [], found)
        c = out["from_search"]
        print(f"NLP from the search's design: {c['status']}, {c['iterations']} iterations, "
              f"{c['time_nlp_s']:.0f} s, NLP J = {c['nlp_objective']:.4f}; "
              f"{brief(c['validated'])}", flush=True)  # fmt: skip
        save()
    for key, sets in (("codesign", []), ("per_station", ["model.options.nlp.per_station=true"])):
        if key in skip:
            continue
        limit = [] if args.time_limit is None else [f"solver.time_limit_s={args.time_limit}"]
        out[key], design, _ = solved(TWO, [*sets, *limit])
        designs[key] = design
        c = out[key]
        print(f"{key}: {c['status']}, {c['iterations']} iterations, {c['time_total_s']:.0f} s "
              f"(CPU {c['cpu_total_s']:.0f} s), NLP J = {c['nlp_objective']:.4f}; "
              f"{brief(c['validated'])}", flush=True)  # fmt: skip
        save()
    if "sequential" not in skip:
        c = time.process_time()
        q = sequential_design(cfg)
        rec = validated(q.design, cfg)
        out["sequential"] = {"objective": q.objective, "success": q.success, "design": q.design,
                             "time_s": q.time_s, "cpu_s": time.process_time() - c,
                             "stages": q.stages, "validated": rec, "tracking": tracking(rec),
                             "load": load()}  # fmt: skip
        designs["sequential"] = q.design
        print(f"sequential: {brief(rec)}", flush=True)
        save()
    if "three" not in skip:
        s3 = load_problem(THREE)
        _, cfg3, _ = parse_options(s3.config["model"]["options"])
        t = time.perf_counter()
        rec = validated(cfg3.initial_design_vector(), cfg3)
        out["three"] = {"validated": rec, "tracking": tracking(rec),
                        "time_s": time.perf_counter() - t, "load": load()}  # fmt: skip
        print(f"three drones, initial design: {brief(rec)}", flush=True)
        save()
    if args.figures:
        figures(cfg, designs, args.figures, args.animation)
    out["machine"]["load_end"] = load()
    save()
    return 0


def figures(cfg, designs: dict, folder: str, animation: bool) -> None:
    """Chain figures of the designs on both flights (the last design in 3-D and as a GIF)."""
    from codesign_ocp.models.drone.chain_figures import chain_animation, chain_figures
    from codesign_ocp.models.drone.validation import validate

    for flight, fl in cfg.flights().items():
        runs = {label: validate(d, cfg, fl)["result"] for label, d in designs.items()}
        chain_figures(runs, folder, prefix=f"two_drones_{flight}_")
        if animation and flight == "long":
            chain_animation(list(runs.values())[-1], Path(folder) / "two_drones_long.gif")


if __name__ == "__main__":
    raise SystemExit(main())
