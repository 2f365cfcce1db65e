"""One point of a study, solved inside a Dask worker process (or in this one, for a baseline).

The task is plain data: the problem file's text and path, `--set` overrides, a start design, the
strategy. The worker loads the file as `codesign solve` would, solves with BLAS and OpenMP on
one thread, and returns the point's row and its run folder as file contents (written by the
client, so a cluster needs no shared disk). It keeps one `SetupCache` for every point it
solves: a point whose NLP has the structure of one it built before reuses that IPOPT set-up.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import tempfile
import time
import traceback
from pathlib import Path
from typing import Any

import numpy as np

from ..atomic import write_text
from ..errors import InputError, ProblemError
from ..setup_cache import SetupCache, reusing, structure_key

#: one per worker process: the IPOPT set-ups of the structures this worker has built
CACHE = SetupCache()
#: NLP sizes and nonzeros by structure (summary.json's `nlp`; a Hessian pattern costs time)
_COUNTS: dict[str, dict[str, int]] = {}
#: free memory /dev/shm needs to draft point folders there (else the temporary directory)
SCRATCH_MIN_BYTES = 1 << 30
#: the name prefix of a point's draft folder (then the worker's pid)
DRAFT = "codesign-point-"
#: failed-point statuses that are not IPOPT's
BAD_INPUT, ERROR = "bad input", "error"


def worker_name() -> str:
    """The Dask worker's address, or `local` outside a worker."""
    try:
        from distributed import get_worker

        return str(get_worker().address)
    except (ImportError, ValueError):
        return "local"


def problem_file(source: dict[str, str]) -> Path:
    """The problem file at its path when this machine has it unchanged (its tables resolve),
    else a copy of its text in a folder of this worker."""
    path = Path(source["path"])
    try:
        if hashlib.sha256(path.read_bytes()).hexdigest() == source["sha"]:
            return path
    except OSError:
        pass
    folder = Path(tempfile.gettempdir()) / "codesign-studies" / source["sha"][:16]
    folder.mkdir(parents=True, exist_ok=True)
    copy = folder / path.name
    if not copy.is_file():
        write_text(copy, source["text"])
    return copy


def scratch() -> str | None:
    """Where a point's run folder is drafted before it is sent: memory (/dev/shm) where there
    is one, since its atomic writes' fsyncs and the clean-up are wasted on a draft. The first
    call of a process removes the drafts of workers that died (killed before their clean-up)."""
    shm = Path("/dev/shm")
    try:
        st = os.statvfs(shm)
    except OSError:
        return None
    roomy = st.f_bavail * st.f_frsize >= SCRATCH_MIN_BYTES  # a container's is often 64 MB
    if not (roomy and os.access(shm, os.W_OK)):
        return None
    if not _SWEPT:
        _SWEPT.append(remove_dead_drafts(shm))
    return str(shm)


_SWEPT: list[int] = []


def draft_prefix() -> str:
    """The name prefix of this process's point drafts: its pid, so that another worker can tell
    a dead worker's leftovers (`remove_dead_drafts`)."""
    return f"{DRAFT}{os.getpid()}-"


def remove_dead_drafts(folder: Path) -> int:
    """Remove the point drafts in `folder` whose worker process no longer runs (a worker
    killed by SIGKILL leaves its draft behind); the number removed."""
    removed = 0
    for path in folder.glob(f"{DRAFT}*-*"):
        pid = path.name[len(DRAFT) :].split("-", 1)[0]
        if not pid.isdigit() or _alive(int(pid)):
            continue
        shutil.rmtree(path, ignore_errors=True)
        removed += 1
    return removed


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # another user's process
        return True
    return True


def plain_guess(sol: Any) -> dict:
    """A solution as an initial guess of plain tables (picklable): the design, then per
    scenario each state at the grid and each input at the start of its intervals (or at the
    nodes, for node controls)."""
    out: dict[str, Any] = {"__design__": dict(sol.design)}
    for name, tr in sol.scenarios.items():
        entry: dict[str, Any] = {"tf": tr.tf}
        for i, s in enumerate(sol.nlp.states):
            entry[s.name] = (np.asarray(tr.t, float), np.asarray(tr.X[i], float))
        for j, c in enumerate(sol.nlp.controls):
            u = np.asarray(tr.U[j], float)  # per interval, or per node (node controls)
            entry[c.name] = (np.asarray(tr.t[: u.size], float), u)
        out[name] = entry
    return out


def _counts(nlp: Any) -> dict[str, int]:
    from ..report.sparsity import nlp_counts

    key = structure_key(nlp)
    if key not in _COUNTS:
        _COUNTS[key] = nlp_counts(nlp)
    return _COUNTS[key]


def _solver_options(spec: Any) -> dict[str, Any]:
    opts = dict(spec.solver_options)
    if "print_level" not in opts and "ipopt.print_level" not in opts:
        opts["print_level"] = 5  # the iterations go to ipopt.log and convergence.csv
    return opts


def _start_design(spec: Any, start: dict[str, float]) -> None:
    """Make `start` the problem's initial design (what every strategy starts from)."""
    for name, value in start.items():
        v = spec.problem.variables.get(name)
        if v is None or v.kind != "design":
            raise InputError(f"{name!r} is not a design variable of the problem")
        v.init = float(np.clip(value, v.lb, v.ub))


def _files(folder: Path) -> dict[str, bytes]:
    return {
        str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()
    }


def _flat_terms(terms: dict[str, dict[str, float]]) -> dict[str, float]:
    return {f"{sc}.{n}": v for sc, items in terms.items() for n, v in items.items()}


def solve_point(task: dict[str, Any], previous: dict[str, Any] | None = None) -> dict[str, Any]:
    """Solve one point; never raises for the point's own faults (they are its row's status).

    `previous` is the result of the point this one is warm-started from (its `carry`).
    Returns {"index", "row", "files", "carry"}.
    """
    from ..solver import SolveInterrupted
    from ..threads import one_thread

    t0 = time.perf_counter()
    cache = CACHE if task.get("reuse", True) else SetupCache()  # False: a fresh build (baseline)
    if not task.get("reuse", True):
        _COUNTS.clear()
    hits, misses, assembled = cache.stats.hits, cache.stats.misses, cache.stats.assembled
    try:
        with one_thread(), reusing(cache):
            out = _solve(task, previous)
    except (InputError, ProblemError) as e:
        out = _failed(task, BAD_INPUT, str(e))
    except SolveInterrupted as e:  # a front point past solver.time_limit_s: its row says so
        out = _failed(task, e.reason, str(e))
    except Exception as e:  # a bug in a point: its row says so, the study goes on
        out = _failed(task, ERROR, f"{type(e).__name__}: {e}", traceback.format_exc())
    out["row"].update(
        {
            "nlp_reused": cache.stats.hits > hits and cache.stats.misses == misses,
            # IPOPT set-ups built, and NLPs assembled (not rebound from a kept one)
            "nlp_builds": cache.stats.misses - misses - (cache.stats.assembled - assembled),
            "nlp_assembled": cache.stats.assembled - assembled,
            "time_point_s": time.perf_counter() - t0,
            "worker": worker_name(),
            "pid": os.getpid(),
        }
    )
    out["index"] = task["index"]
    return out


def _failed(task: dict, status: str, message: str, trace: str | None = None) -> dict[str, Any]:
    row = {"status": status, "success": False, "message": message.splitlines()[0][:500]}
    files = {"error.txt": ((trace or message) + "\n").encode()}
    return {"row": row, "files": files, "carry": None}


def _solve(task: dict[str, Any], previous: dict[str, Any] | None) -> dict[str, Any]:
    from ..io.loader import load_problem
    from ..report import run_folder as rf
    from ..report.progress import capture_ipopt, iterates_from_stats
    from ..stopping import time_limit
    from ..strategies import STRATEGIES, run_strategy

    t0 = time.perf_counter()
    spec = load_problem(problem_file(task["source"]), list(task["overrides"]))
    t_load = time.perf_counter() - t0
    if task.get("start"):
        _start_design(spec, task["start"])
    strategy = task.get("strategy") or spec.strategy
    if strategy not in STRATEGIES and task.get("front") is None:
        raise InputError(f"unknown strategy {strategy!r}")
    options = dict(spec.strategy_options)  # as `codesign solve --strategy S` passes them
    carry_in = (previous or {}).get("carry") or task.get("carry") or {}
    warm_from, front_row = None, {}
    with tempfile.TemporaryDirectory(prefix=draft_prefix(), dir=scratch()) as d:
        tmp = Path(d)
        t1 = time.perf_counter()
        with capture_ipopt(tmp / rf.IPOPT_LOG) as iterates:
            if task.get("front") is not None:
                from .pareto import solve_front_point

                with time_limit(spec.time_limit_s):
                    result, carry, warm_from, front_row = solve_front_point(
                        spec, _solver_options(spec), task["front"], carry_in
                    )
            else:
                if task.get("warm") and carry_in.get("guess") is not None:
                    options["guess"] = carry_in["guess"]
                    warm_from = carry_in.get("index")
                result = run_strategy(
                    strategy,
                    spec.problem,
                    spec.transcription,
                    _solver_options(spec),
                    spec.time_limit_s,  # solver.time_limit_s: per point, as for one solve
                    **options,
                )
                carry = (
                    {"guess": plain_guess(result.solution), "index": task["index"]}
                    if result.success
                    else None
                )
        t_strategy = time.perf_counter() - t1
        sol = result.solution
        study = {
            "kind": task.get("kind"),
            "index": task["index"],
            "values": task.get("values"),
            "start": task.get("start"),
            "front": task.get("front"),
            "warm_start_from": warm_from,
            "identity": task.get("identity"),
            "engine": task.get("engine"),
        }
        summary = rf.solve_summary(
            result,
            _counts(sol.nlp),
            False,
            {"file": task["source"]["path"], "command": task.get("command"), "study": study},
        )
        rf.write_json(tmp / rf.SUMMARY, summary)
        rf.write_trajectories(tmp, rf.solution_trajectories(sol))
        rf.write_convergence(tmp, list(iterates) or iterates_from_stats(sol.stats))
        rf.write_config(tmp, spec.config, list(task.get("command") or []))
        if task.get("plots"):
            rf.write_plots(tmp)
        files = _files(tmp)
    row = {
        "status": summary["status"],
        "success": summary["success"],
        "objective": summary["objective"],
        **{f"term.{k}": v for k, v in _flat_terms(summary["objective_terms"]).items()},
        **{f"design.{k}": v for k, v in summary["design"].items()},
        "iterations": summary["iterations"],
        "time_solve_s": _solve_time(result),
        "time_build_s": summary["time_build_s"],
        "time_load_s": t_load,
        "time_strategy_s": t_strategy,
        "time_write_s": time.perf_counter() - t1 - t_strategy,
        "warm_start_from": warm_from,
        **front_row,
        **_scalars("validation", summary.get("validation")),
    }
    return {"row": row, "files": files, "carry": carry}


def _scalars(prefix: str, value: Any, depth: int = 3) -> dict[str, Any]:
    """The numbers and flags of a nested record (a strategy's validation of its design) as
    `prefix.key.key` columns."""
    if isinstance(value, bool | int | float) and not isinstance(value, np.ndarray):
        return {prefix: value}
    if isinstance(value, dict) and depth > 0:
        out: dict[str, Any] = {}
        for k, v in value.items():
            out.update(_scalars(f"{prefix}.{k}", v, depth - 1))
        return out
    return {}


def _solve_time(result: Any) -> float:
    """IPOPT time of every stage of the strategy (the set-up excluded)."""
    stages = [s.get("time_solve_s") for s in result.stages]
    if stages and all(isinstance(s, int | float) for s in stages):
        return float(sum(stages))
    return float(result.solution.time_solve_s)
