"""The run folder: the files a command writes (a contract other tools rely on), read back too.

A solve folder holds `summary.json`, `trajectories.npz`, one `<scenario>.csv` per scenario,
`mesh.json` (each scenario's final grid, when the mesh was refined),
`ipopt.log`, `convergence.csv`, `config.resolved.yaml` and `plots/*.png`; a sparsity folder
`sparsity.json`, `sparsity.md`, `jacobian.png` and `hessian.png`. Every file is written atomically;
whole folders are staged by `codesign_ocp.atomic.staged_folder`.
"""

from __future__ import annotations

import csv
import functools
import io
import json
import math
import platform
import re
from collections.abc import Iterable, Mapping, Sequence
from importlib import metadata
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import yaml

from ..atomic import staged_folder, write_bytes, write_text
from . import plots
from .progress import Iterate

if TYPE_CHECKING:
    from ..problem import Problem
    from ..simulation import Simulation
    from ..solution import Solution
    from ..strategies import StrategyResult
    from .sparsity import SparsityReport

SUMMARY = "summary.json"
TRAJECTORIES = "trajectories.npz"
IPOPT_LOG = "ipopt.log"
CONVERGENCE = "convergence.csv"
CONFIG = "config.resolved.yaml"
PLOTS = "plots"

#: a trajectory: {"t": times, "states": {name: values}, "algebraics": {name: values},
#: "controls": {name: values at t}}
Trajectories = dict[str, dict[str, Any]]


@functools.cache
def _versions() -> dict[str, str]:
    import casadi

    try:
        own = metadata.version("codesign_ocp")
    except metadata.PackageNotFoundError:
        own = "unknown"
    return {
        "codesign_ocp": own,
        "casadi": casadi.__version__,
        "numpy": np.__version__,
        "python": platform.python_version(),
    }


def versions() -> dict[str, str]:
    """Versions of codesign_ocp, CasADi, NumPy and Python (looked up once per process: the
    package metadata took 2.4 ms, 1 % of a study point's reused solve; a copy each call)."""
    return dict(_versions())


def jsonable(value: Any) -> Any:
    """Plain JSON values: numpy scalars and arrays unpacked, NaN and infinities as null."""
    if isinstance(value, Mapping):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple, np.ndarray)):
        return [jsonable(v) for v in value]
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        return float(value) if math.isfinite(value) else None
    if value is None or isinstance(value, str):
        return value
    return str(value)


def write_json(path: Path, data: Mapping[str, Any]) -> None:
    """Write JSON atomically (NaN and infinities as null)."""
    write_text(path, json.dumps(jsonable(data), indent=2, allow_nan=False) + "\n")


def read_json(path: Path) -> dict:
    """Read a JSON file."""
    return json.loads(Path(path).read_text(encoding="utf-8"))


def write_config(folder: Path, config: Mapping[str, Any], command: Sequence[str]) -> None:
    """The resolved configuration, headed by the command line that used it."""
    head = "# resolved by: codesign " + " ".join(command) + "\n"
    dumper = getattr(yaml, "CSafeDumper", yaml.SafeDumper)  # libyaml's where there is one
    text = yaml.dump(jsonable(config), Dumper=dumper, sort_keys=False)
    write_text(folder / CONFIG, head + text)


# ---- trajectories -----------------------------------------------------------------------------
def solution_trajectories(sol: Solution) -> Trajectories:
    """Grid states, algebraics and controls of each scenario (a held control: the value held
    from each grid point, the last one repeated at tf); `held` names the held controls."""
    out: Trajectories = {}
    for name, tr in sol.scenarios.items():
        out[name] = {
            "t": np.asarray(tr.t),
            "states": dict(tr.states),
            "algebraics": dict(tr.algebraics),
            "controls": dict(tr.controls),
            "held": list(tr.held),
        }
    return out


def simulation_trajectories(sims: Iterable[Simulation]) -> Trajectories:
    """The trajectories of simulations, by scenario."""
    return {
        s.scenario: {
            "t": np.asarray(s.t),
            "states": dict(s.states),
            "algebraics": dict(s.algebraics),
            "controls": dict(s.controls),
        }
        for s in sims
    }


def _safe(name: str) -> str:
    return re.sub(r"[^\w.-]", "_", name)


def write_trajectories(folder: Path, trajs: Trajectories) -> None:
    """trajectories.npz (keys `<scenario>/t`, `<scenario>/<variable>`) and one CSV per scenario."""
    arrays: dict[str, np.ndarray] = {"scenarios": np.array(list(trajs), dtype=str)}
    for sc, tr in trajs.items():
        arrays[f"{sc}/t"] = np.asarray(tr["t"], float)
        arrays[f"{sc}/state_names"] = np.array(list(tr["states"]), dtype=str)
        arrays[f"{sc}/control_names"] = np.array(list(tr["controls"]), dtype=str)
        algebraics = tr.get("algebraics", {})
        arrays[f"{sc}/algebraic_names"] = np.array(list(algebraics), dtype=str)
        if "held" in tr:
            arrays[f"{sc}/held_names"] = np.array(list(tr["held"]), dtype=str)
        for n, v in {**tr["states"], **algebraics, **tr["controls"]}.items():
            arrays[f"{sc}/{n}"] = np.asarray(v, float)
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        cols = {"time": tr["t"], **tr["states"], **algebraics, **tr["controls"]}
        w.writerow(list(cols))
        w.writerows(zip(*[[f"{x:.17g}" for x in np.asarray(v, float)] for v in cols.values()]))
        write_text(folder / f"{_safe(sc)}.csv", buf.getvalue())
    buf = io.BytesIO()
    np.savez_compressed(buf, **arrays)
    write_bytes(folder / TRAJECTORIES, buf.getvalue())


def read_trajectories(folder: Path) -> Trajectories:
    """The trajectories of a run folder (trajectories.npz)."""
    out: Trajectories = {}
    with np.load(Path(folder) / TRAJECTORIES) as z:
        for sc in z["scenarios"]:
            out[str(sc)] = {
                "t": z[f"{sc}/t"],
                "states": {str(n): z[f"{sc}/{n}"] for n in z[f"{sc}/state_names"]},
                "algebraics": {
                    str(n): z[f"{sc}/{n}"]
                    for n in (z[f"{sc}/algebraic_names"] if f"{sc}/algebraic_names" in z else [])
                },
                "controls": {str(n): z[f"{sc}/{n}"] for n in z[f"{sc}/control_names"]},
            }
            if f"{sc}/held_names" in z:
                out[str(sc)]["held"] = [str(n) for n in z[f"{sc}/held_names"]]
    return out


MESH = "mesh.json"


def write_solve_folder(
    folder: Path,
    result: StrategyResult,
    config: Mapping[str, Any] | None,
    command: Sequence[str],
    interrupted: bool = False,
    iterates: Sequence[Iterate] = (),
    extra: Mapping[str, Any] | None = None,
    staged: bool = True,
) -> dict:
    """The files of a solve (summary.json, trajectories, mesh.json after a refinement,
    convergence.csv, config.resolved.yaml when a file was solved, plots) written into
    `folder` (staged and renamed into place unless `staged` is false: the caller stages it);
    returns the summary."""
    from .progress import iterates_from_stats
    from .sparsity import nlp_counts

    if staged:
        with staged_folder(Path(folder), "solve") as tmp:
            return write_solve_folder(
                tmp, result, config, command, interrupted, iterates, extra, staged=False
            )
    sol = result.solution
    summary = solve_summary(
        result, nlp_counts(sol.nlp), interrupted, {"command": list(command), **(extra or {})}
    )
    write_json(folder / SUMMARY, summary)
    write_trajectories(folder, solution_trajectories(sol))
    if getattr(result, "refinement", None) is not None:
        write_mesh(folder, sol)
    write_convergence(folder, list(iterates) or iterates_from_stats(sol.stats))
    if config is not None:
        write_config(folder, config, command)
    write_plots(folder)
    return summary


#: the stage an unfinished run folder ends with: the NLP, which did not finish
NLP_NOT_FINISHED = "the NLP (did not finish)"


def write_unfinished_folder(
    folder: Path,
    problem: Problem,
    strategy: str,
    how: str,
    config: Mapping[str, Any] | None,
    command: Sequence[str],
    extra: Mapping[str, Any] | None = None,
    stages: Sequence[dict] = (),
    crashed: bool = True,
) -> dict:
    """What a solve that ended before any IPOPT iterate of the full problem leaves (its process
    crashed, or was stopped and killed; the caller's staged folder already holds IPOPT's log):
    summary.json saying so (`how` as its status), the stages that had finished (a design
    search's, say) and a last one saying that the NLP did not finish, the design the last
    finished stage found if one did (`design`, with `design_source` naming that stage: not a
    converged co-design, but a start to resume from), the configuration and the design's plot;
    returns the summary."""
    found = next((g for g in reversed(stages) if isinstance(g.get("design"), dict)), None)
    last = {"stage": NLP_NOT_FINISHED, "status": how, "success": False, "objective": None,
            "iterations": 0}  # fmt: skip
    summary = {
        "problem": problem.name,
        "strategy": strategy,
        "status": how,
        "success": False,
        "interrupted": not crashed,
        "crashed": crashed,
        "objective": None,
        "design": None if found is None else dict(found["design"]),
        "design_bounds": design_bounds(problem),
        "stages": [*stages, last],
        "versions": versions(),
        "command": list(command),
        **(extra or {}),
    }
    if found is not None:
        summary["design_source"] = (
            f"stage {found['stage']!r}: the design it found, not a converged co-design (the "
            "NLP after it did not finish)"
        )
    write_json(folder / SUMMARY, summary)
    if config is not None:
        write_config(folder, config, command)
    write_plots(folder)
    return summary


def write_mesh(folder: Path, sol: Solution) -> None:
    """mesh.json: each scenario's grid (the final mesh of a refinement)."""
    grids = {n: {"N": len(tr.t) - 1, "t": np.asarray(tr.t)} for n, tr in sol.scenarios.items()}
    write_json(folder / MESH, grids)


# ---- convergence -----------------------------------------------------------------------------
_CONV_FIELDS = ["solve", "iter", "objective", "inf_pr", "inf_du", "restoration"]


def write_convergence(folder: Path, iterates: Sequence[Iterate]) -> None:
    """convergence.csv: one row per IPOPT iteration."""
    buf = io.StringIO()
    w = csv.DictWriter(buf, _CONV_FIELDS, lineterminator="\n")
    w.writeheader()
    w.writerows(it.to_dict() for it in iterates)
    write_text(folder / CONVERGENCE, buf.getvalue())


def read_convergence(folder: Path) -> list[Iterate]:
    """The iterates of a run folder's convergence.csv (none if absent)."""
    path = Path(folder) / CONVERGENCE
    if not path.is_file():
        return []
    with open(path, newline="", encoding="utf-8") as fh:
        return [
            Iterate(
                int(r["solve"]),
                int(r["iter"]),
                float(r["objective"]),
                float(r["inf_pr"]),
                float(r["inf_du"]),
                r["restoration"] == "True",
            )
            for r in csv.DictReader(fh)
        ]


# ---- summary ----------------------------------------------------------------------------------
def design_bounds(problem: Problem) -> dict[str, list[float | None]]:
    """Each design variable's [lb, ub] (null where infinite)."""
    return {v.name: [v.lb, v.ub] for v in problem.designs}  # infinite bounds become null


def solve_summary(
    result: StrategyResult,
    nlp_counts: Mapping[str, int],
    interrupted: bool,
    extra: Mapping[str, Any] | None = None,
) -> dict:
    """summary.json of a solve: the contract keys first, then the strategy's own details."""
    d = result.to_dict()
    success = bool(d["success"]) and not interrupted
    head = {
        "problem": d["problem"],
        "strategy": d["strategy"],
        "status": d["status"],
        "success": success,
        "interrupted": bool(interrupted or d.get("interrupted")),
        "objective": d["objective"],
        "objective_terms": d["objective_terms"],
        "design": d["design"],
        "design_bounds": design_bounds(result.solution.nlp.problem),
        "iterations": d["iterations"],
        "time_build_s": d["time_build_s"],
        "time_solve_s": d["time_solve_s"],
        "time_total_s": d.get("time_s"),
        "nlp": dict(nlp_counts),
        "versions": versions(),
    }
    if not success:
        head["worst_violations"] = d.get("worst_violations") or result.solution.worst_violations(10)
        head["designs_at_bounds"] = d["designs_at_bounds"]
    rest = {k: v for k, v in d.items() if k not in head and k != "time_s"}
    return {**head, **rest, **(extra or {})}


def simulation_summary(
    problem: Problem, sims: Sequence[Simulation], extra: Mapping[str, Any] | None = None
) -> dict:
    """summary.json of `codesign simulate`."""
    weights = {s.name: s.weight for s in problem.scenarios}
    return {
        "problem": problem.name,
        "command": "simulate",
        "objective": sum(weights[s.scenario] * s.objective for s in sims),
        "objective_terms": {s.scenario: s.objective_terms for s in sims},
        "design": sims[0].design if sims else {},
        "design_bounds": design_bounds(problem),
        "final_times": {s.scenario: float(s.t[-1]) for s in sims},
        "versions": versions(),
        **(extra or {}),
    }


# ---- sparsity and plots ---------------------------------------------------------------------
def write_sparsity(folder: Path, report: SparsityReport) -> dict:
    """sparsity.json, sparsity.md, jacobian.png and hessian.png; returns the JSON content."""
    d = report.to_dict()
    write_json(folder / "sparsity.json", d)
    write_text(folder / "sparsity.md", report.to_markdown(d))
    plots.spy(
        folder / "jacobian.png",
        report.jacobian,
        report.constraints.blocks,
        report.variables.blocks,
        "constraint Jacobian (rows: constraints)",
    )
    plots.spy(
        folder / "hessian.png",
        report.hessian,
        report.variables.blocks,
        report.variables.blocks,
        "Lagrangian Hessian",
    )
    return d


def write_plots(folder: Path) -> list[Path]:
    """(Re)draw `plots/` of a run folder from its files: trajectories, design, convergence."""
    folder = Path(folder)
    summary = read_json(folder / SUMMARY)
    made: list[str] = []
    with staged_folder(folder / PLOTS, "plots") as tmp:
        if (folder / TRAJECTORIES).is_file():
            for sc, tr in read_trajectories(folder).items():
                made.append(plots.trajectories(tmp / f"trajectories_{_safe(sc)}.png", sc, tr).name)
        if summary.get("design"):
            made.append(
                plots.design(
                    tmp / "design.png", summary["design"], summary.get("design_bounds", {})
                ).name
            )
        iterates = read_convergence(folder)
        if iterates:
            made.append(plots.convergence(tmp / "convergence.png", iterates).name)
    return [folder / PLOTS / name for name in made]
