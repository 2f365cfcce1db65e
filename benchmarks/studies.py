"""Speed of the study engine: a sweep of short.yaml on 2 Dask workers against one process.

The sweep varies the rough road's speed (`model.options.roads.1.speed`, 16 values from 10 to
25 m/s): a data input, sampled into NLP parameters, so every point has the NLP structure of the
first. Each run writes the same study folder (point run folders, table, plots):

- serial, fresh: the points one after the other in this process, each building its NLP and
  IPOPT set-up anew (what a shell loop over `codesign solve` does, minus process start-up);
- serial, reused: the same, keeping the set-up across points (build once, solve many);
- engine, 2 workers and 1 worker: a Dask LocalCluster (its start-up timed apart).

Reported: the ratio serial / 2 workers over the points (the study's plots, drawn once at the
end, timed apart; issue target >= 1.7), the engine's overhead per point (1 worker: wall time
minus the points' own time in the worker, over the points; target <= 0.5 s), the time of a
point with a reused set-up against its solve (target <= 1.10): the whole point (loading the
file, the NLP, the solve, drafting its run folder) and its load + NLP + solve alone; and
against a fresh build; the load average beside every number. Also: which `--set` keys of
short.yaml and actuator_sizing.yaml keep the NLP's structure (docs/studies.md has the table).

    nice -n 10 python benchmarks/studies.py [--points 16] [--repeat 5]

`--repeat R`: the serial (set-up reused) and 2-worker sweeps are run R times, alternately; the
ratio is taken of their medians, its range beside it (a 16-point sweep of short.yaml is 5 s:
one slow moment of the shared machine moved a single ratio from 1.70 to 1.18).

Writes benchmarks/results/studies.json.
"""

from __future__ import annotations

import argparse
import os
import platform
import shutil
import statistics
import tempfile
import time
from pathlib import Path

from codesign_ocp.atomic import write_json
from codesign_ocp.io.loader import load_problem
from codesign_ocp.nlp import TranscribedNLP
from codesign_ocp.setup_cache import structure_key
from codesign_ocp.studies import sweep, worker
from codesign_ocp.studies.engine import Engine, InProcessEngine, warm_up
from codesign_ocp.studies.points import model_name

ROOT = Path(__file__).resolve().parents[1]
SHORT = ROOT / "problems" / "suspension" / "short.yaml"
ACTUATOR = ROOT / "problems" / "benchmarks" / "actuator_sizing.yaml"
RESULTS = ROOT / "benchmarks" / "results" / "studies.json"
KEY = "model.options.roads.1.speed"
#: its model component: the workers import it as they start, as this process has before the
#: serial runs (as the sweep CLI passes the file's own)
MODEL = model_name(load_problem(SHORT).config)

#: keys whose effect on the NLP's structure is recorded (file, override)
KEYS = [
    (SHORT, "model.options.roads.1.speed=15"),
    (SHORT, "model.options.roads.0.grade=0.2"),
    (SHORT, "model.options.plant_init.d=0.02"),
    (SHORT, "parameters.u_max=1500"),
    (SHORT, "model.options.roads.1.weight=0.5"),
    (SHORT, "parameters.ms=300"),
    (SHORT, "parameters.rate_hz=100"),
    (SHORT, "parameters.hold=1"),
    (SHORT, "transcription.scheme=hermite_simpson"),
    (SHORT, "solver.ipopt.tol=1e-6"),
    (ACTUATOR, "parameters.c=2"),
    (ACTUATOR, "design.b.init=2"),
    (ACTUATOR, "scenarios.0.final.x=2"),
    (ACTUATOR, "scenarios.0.initial.v=0.5"),
    (ACTUATOR, "design.b.ub=5"),
    (ACTUATOR, "design.b.scale=2"),
    (ACTUATOR, "scenarios.0.tf=2"),
    (ACTUATOR, "scenarios.0.N=50"),
    (ACTUATOR, "scenarios.0.weight=2"),
    (ACTUATOR, "cost.mayer.0.weight=2"),
]


def load() -> list[float]:
    return [round(x, 2) for x in os.getloadavg()]


def structure_table() -> list[dict]:
    """For each key: does the NLP keep its structure (same graph: the set-up is reused)?"""
    out = []
    bases: dict[Path, str] = {}
    for path, override in KEYS:
        if path not in bases:
            spec = load_problem(path)
            bases[path] = structure_key(TranscribedNLP(spec.problem, **spec.transcription))
        spec = load_problem(path, [override])
        key = structure_key(TranscribedNLP(spec.problem, **spec.transcription))
        same = key == bases[path]
        options = override.startswith("solver.")
        out.append(
            {
                "file": path.relative_to(ROOT).as_posix(),
                "override": override,
                "same_structure": same,
                "setup_reused": same and not options,
            }
        )
    return out


def run(eng, folder: Path, n: int, reuse: bool) -> dict:
    """One sweep of n points on `eng` into a new `folder`; wall time and per-point figures."""
    shutil.rmtree(folder, ignore_errors=True)
    study, out = sweep.plan(str(SHORT), [f"{KEY}=linspace(10, 25, {n})"], out=str(folder))
    study.settings["reuse"] = reuse
    t = time.perf_counter()
    outcome = sweep.execute(study, out, eng)
    wall_all = time.perf_counter() - t
    wall = outcome.time_s  # the points, without the study's plots drawn at the end
    rows = outcome.ordered()
    assert outcome.failed == 0, [r["status"] for r in rows if not r["success"]]
    reused = [r for r in rows if r["nlp_reused"]]
    return {
        "wall_s": wall,
        "wall_with_plots_s": wall_all,
        "points": len(rows),
        "load_average": load(),
        "sum_point_s": sum(r["time_point_s"] for r in rows),
        "mean_point_s": statistics.mean(r["time_point_s"] for r in rows),
        "mean_solve_s": statistics.mean(r["time_solve_s"] for r in rows),
        "mean_load_s": statistics.mean(r["time_load_s"] for r in rows),
        "mean_write_s": statistics.mean(r["time_write_s"] for r in rows),
        "mean_nlp_reused_s": statistics.mean(
            r["time_load_s"] + r["time_strategy_s"] for r in reused
        )
        if reused
        else None,
        "nlp_builds": sum(r["nlp_builds"] for r in rows),
        "reused_points": len(reused),
        "mean_point_reused_s": statistics.mean(r["time_point_s"] for r in reused)
        if reused
        else None,
        "mean_solve_reused_s": statistics.mean(r["time_solve_s"] for r in reused)
        if reused
        else None,
        "mean_point_built_s": statistics.mean(
            r["time_point_s"] for r in rows if not r["nlp_reused"]
        ),
        "objectives": [r["objective"] for r in rows],
        "workers": sorted({r["worker"] for r in rows}),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--points", type=int, default=16)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--out", type=Path, default=RESULTS)
    args = ap.parse_args()
    os.environ.update({"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1"})
    n = args.points
    tmp = Path(tempfile.mkdtemp(prefix="codesign-studies-bench-"))
    result: dict = {"machine": {"cpus": os.cpu_count(), "python": platform.python_version()}}
    try:
        result["structure"] = structure_table()
        warm_up()
        local = InProcessEngine()
        worker.CACHE = worker.SetupCache()
        result["serial_fresh"] = run(local, tmp / "serial_fresh", n, reuse=False)
        print("serial, fresh build per point:", result["serial_fresh"]["wall_s"], load())
        worker.CACHE = worker.SetupCache()
        result["serial_reused"] = run(local, tmp / "serial_reused", n, reuse=True)
        print("serial, set-up reused:", result["serial_reused"]["wall_s"], load())
        for w in (2, 1):
            t = time.perf_counter()
            with Engine.start(workers=w, models=[MODEL]) as eng:
                start_s = time.perf_counter() - t
                r = run(eng, tmp / f"engine_{w}", n, reuse=True)
            r["cluster_start_s"] = start_s
            result[f"engine_{w}"] = r
            print(f"engine, {w} workers:", r["wall_s"], f"(start {start_s:.1f} s)", load())
        walls = {"serial_reused": [result["serial_reused"]["wall_s"]],
                 "engine_2": [result["engine_2"]["wall_s"]]}  # fmt: skip
        for _ in range(args.repeat - 1):
            worker.CACHE = worker.SetupCache()
            walls["serial_reused"].append(run(local, tmp / "serial_again", n, True)["wall_s"])
            with Engine.start(workers=2, models=[MODEL]) as eng:
                walls["engine_2"].append(run(eng, tmp / "engine_again", n, True)["wall_s"])
            print("repeat:", walls["serial_reused"][-1], walls["engine_2"][-1], load())
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    e1, e2 = result["engine_1"], result["engine_2"]
    sf, sr = result["serial_fresh"], result["serial_reused"]
    ratios = [a / b for a, b in zip(walls["serial_reused"], walls["engine_2"])]
    result["repeats"] = {**walls, "ratios": ratios}
    result["summary"] = {
        "ratio_serial_reused_over_2_workers": statistics.median(walls["serial_reused"])
        / statistics.median(walls["engine_2"]),
        "ratio_range": [min(ratios), max(ratios)],
        "repeats": args.repeat,
        "ratio_serial_fresh_over_2_workers": sf["wall_s"] / e2["wall_s"],
        "overhead_per_point_s": (e1["wall_s"] - e1["sum_point_s"]) / e1["points"],
        "reused_point_over_solve": sr["mean_point_reused_s"] / sr["mean_solve_reused_s"],
        "reused_load_build_solve_over_solve": sr["mean_nlp_reused_s"] / sr["mean_solve_reused_s"],
        "reused_point_s": sr["mean_point_reused_s"],
        "fresh_point_s": sf["mean_point_s"],
        "solve_s": sr["mean_solve_reused_s"],
        "same_objectives": max(
            abs(a - b) / abs(b) for a, b in zip(e2["objectives"], sf["objectives"])
        ),
        "targets": {
            "ratio_serial_over_2_workers": ">= 1.7",
            "overhead_per_point_s": "<= 0.5",
            "reused_point_over_solve": "<= 1.10",
        },
    }
    result["command"] = (
        f"nice -n 10 python benchmarks/studies.py --points {n} --repeat {args.repeat}"
    )
    write_json(args.out, result)
    for k, v in result["summary"].items():
        print(f"{k}: {v}")


if __name__ == "__main__":
    main()
