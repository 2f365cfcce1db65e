"""The `codesign` command line: solve, check, sparsity, simulate, plot, list, compare.

Exit codes: 0 success; 1 the solver did not converge or was interrupted (results are still
written, marked so); 2 bad input (one line on stderr, nothing written); 3 an internal error (a
bug: its traceback is printed).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import signal
import sys
import threading
import traceback
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING, Any

from .atomic import staged_folder
from .errors import InputError, ProblemError, RunFailed, Stopped, Terminated
from .report import run_folder as rf

if TYPE_CHECKING:
    from .io.loader import ProblemSpec
    from .nlp import TranscribedNLP

EXIT_OK, EXIT_FAILED, EXIT_INPUT, EXIT_BUG = 0, 1, 2, 3
#: the shell's code for a process ended by SIGTERM (128 + 15)
EXIT_TERMINATED = 143
PROGRAM = "codesign"
#: constraint violations below this are not listed in the terminal (summary.json has them all)
SHOWN_VIOLATION = 1e-6


# ---- shared steps --------------------------------------------------------------------------
def load_spec(path: str, overrides: Sequence[str] = ()) -> ProblemSpec:
    """The problem file with its `--set` overrides (raises InputError), refused if its NLP
    would not fit in this machine's memory (an estimate, before anything is built) or if it
    asks for a linear solver this IPOPT build lacks."""
    from .io.loader import load_problem
    from .resources import check_memory
    from .solver import check_linear_solver

    spec = load_problem(path, list(overrides))
    check_memory(spec.problem, spec.transcription, file=path)
    try:
        check_linear_solver(spec.solver_options)
    except ProblemError as e:
        raise InputError(str(e), file=path) from None
    return spec


def output_dir(spec: ProblemSpec, out: str | None, suffix: str = "") -> Path:
    """--out, else the file's output directory, else runs/<problem name>; plus `suffix`."""
    if out:
        return Path(out)
    return Path((spec.output_dir or f"runs/{spec.problem.name}") + suffix)


def build_nlp(spec: ProblemSpec) -> TranscribedNLP:
    """The file's NLP (its transcription settings)."""
    from .nlp import TranscribedNLP

    return TranscribedNLP(spec.problem, **spec.transcription)


def solver_options(spec: ProblemSpec) -> dict[str, Any]:
    """The file's solver options, with IPOPT printing its iterations (for the log and progress)."""
    opts = dict(spec.solver_options)
    if "print_level" not in opts and "ipopt.print_level" not in opts:
        opts["print_level"] = 5
    return opts


def one_line(text: str) -> str:
    """A message on one line (its lines joined by '; ')."""
    return "; ".join(part.strip() for part in str(text).splitlines() if part.strip())


def say(args: argparse.Namespace, text: str = "") -> None:
    """Print unless --quiet."""
    if not getattr(args, "quiet", False):
        print(text)


# ---- commands -----------------------------------------------------------------------------------
def strategy_of(spec: ProblemSpec, name: str | None) -> tuple[str, dict]:
    """The strategy to run (--strategy, else the file's) and its options: the file's options
    belong to the file's strategy, so another one runs with its defaults."""
    from .strategies.base import check_strategy_name

    strategy = name or spec.strategy
    check_strategy_name(strategy, str(spec.path))
    return strategy, dict(spec.strategy_options) if strategy == spec.strategy else {}


def cmd_solve(args: argparse.Namespace) -> int:
    """`codesign solve`: run the strategy in a child process (Ctrl-C, time limit), write the
    run folder."""
    from .report import plots
    from .report.progress import ProgressLine
    from .stopping import TERMINATED, counting_sigint
    from .strategies.isolated import ChildCrashed, run_isolated

    spec = load_spec(args.file, args.set)
    strategy, options = strategy_of(spec, args.strategy)
    refine = refine_options(args, spec, strategy)
    if refine is not None:
        options["refine"] = refine
    out = output_dir(spec, args.out)
    progress = None if args.quiet else ProgressLine(sys.stderr)
    with staged_folder(out, "solve") as tmp:
        if progress is not None:
            progress.message(f"{spec.problem.name}: building the NLP and solving ({strategy})")
        nlp = build_nlp(spec)
        try:
            run = run_isolated(
                strategy,
                spec.problem,
                spec.transcription,
                solver_options(spec),
                spec.time_limit_s,
                nlp=nlp,
                log_path=tmp / rf.IPOPT_LOG,
                progress=progress,
                while_solving=plots.preload,
                **options,
            )
        except ChildCrashed as e:  # no IPOPT iterate: the log, the stages that finished
            unfinished = rf.write_unfinished_folder(
                tmp, spec.problem, strategy, str(e), spec.config, args.argv,
                {"file": str(spec.path)}, e.stages,
            )  # fmt: skip
            crash = e
        else:
            crash = unfinished = None
            if run.result is None:
                if not run.stages:  # stopped before anything finished: nothing to keep
                    if run.stopped == TERMINATED:
                        raise Terminated
                    raise Stopped(
                        f"{PROGRAM}: {run.stopped} before there was a result; nothing written"
                    )
                with counting_sigint(sigterm=True):  # the stages that finished, the log
                    unfinished = rf.write_unfinished_folder(
                        tmp, spec.problem, strategy, str(run.stopped), spec.config, args.argv,
                        {"file": str(spec.path)}, run.stages, crashed=False,
                    )  # fmt: skip
            else:
                with counting_sigint(sigterm=True):  # Ctrl-C, SIGTERM now: written all the same
                    summary = rf.write_solve_folder(
                        tmp,
                        run.result,
                        spec.config,
                        args.argv,
                        run.result.interrupted,
                        run.iterates,
                        {"file": str(spec.path)},
                        staged=False,
                    )
    if unfinished is not None:
        print_unfinished_summary(args, unfinished, out)
    if crash is not None:
        kept = "the stages that finished, " if crash.stages else ""
        raise RunFailed(
            f"{PROGRAM}: {spec.problem.name}: {crash}, with no IPOPT iterate of the full "
            f"problem to keep; {kept}IPOPT's log and the configuration written to {out}"
        )
    if unfinished is not None:
        return EXIT_TERMINATED if run.stopped == TERMINATED else EXIT_FAILED
    print_solve_summary(args, summary, out)
    if run.stopped == TERMINATED:
        return EXIT_TERMINATED
    return EXIT_OK if summary["success"] else EXIT_FAILED


def print_unfinished_summary(args: argparse.Namespace, s: dict, out: Path) -> None:
    """The terminal summary of a solve that ended before the NLP's first iterate: the stages
    that finished, and the design one of them found (a design search's)."""
    if len(s["stages"]) < 2:
        return  # a crash with nothing finished: the one line on stderr says it all
    say(args, f"{s['problem']}: {s['status']} with {s['strategy']}, before the NLP's first "
              "iterate")  # fmt: skip
    say(args, "  stages     " + ", ".join(f"{g['stage']}: {g['status']}" for g in s["stages"]))
    for name, v in (s["design"] or {}).items():
        say(args, f"  design     {name} = {v:.8g}")
    if s["design"]:
        say(args, f"  (the design of {s['design_source']})")
    say(args, f"  results    {out}")


def refine_options(args: argparse.Namespace, spec: ProblemSpec, strategy: str) -> dict | None:
    """Mesh refinement settings: the file's solver.refine, `--refine [TOL]` over them."""
    from .io.schema import RefineSpec
    from .strategies.base import refinable

    refine = dict(spec.refine) if spec.refine is not None else None
    where = "solver.refine"
    if args.refine is not None:
        where = "--refine"
        refine = refine or RefineSpec().model_dump()
        if args.refine:
            try:
                tol = float(args.refine)
            except ValueError:
                tol = math.nan
            if not (math.isfinite(tol) and tol > 0):
                raise InputError(
                    f"TOL must be a positive number, got {args.refine!r}",
                    file=args.file,
                    location="--refine",
                )
            refine["tol"] = tol
    if refine is not None and not refinable(strategy):
        raise InputError(
            f"mesh refinement runs with strategy simultaneous or continuation, not {strategy}",
            file=args.file,
            location=where,
        )
    return refine


def print_solve_summary(args: argparse.Namespace, s: dict, out: Path) -> None:
    """The terminal summary of a solve."""
    verdict = "" if s["success"] or s["interrupted"] else " (not successful)"
    say(
        args,
        f"{s['problem']}: {s['status']}{verdict} with {s['strategy']} in "
        f"{s['iterations']} iterations (build {s['time_build_s']:.2f} s, total "
        f"{s['time_total_s'] or 0.0:.2f} s)",
    )
    stages = s.get("stages") or []
    ref = s.get("refinement")
    if ref is not None:
        for r in ref["rounds"]:
            say(
                args,
                f"  round {r['round']}    {sum(r['intervals'].values())} intervals, max error "
                f"{r['max_error']:.3g}, objective {r['objective']:.10g} ({r['status']})",
            )
        if not ref["converged"]:
            say(args, f"  refinement stopped before every interval met tol = {ref['tol']:g}")
    elif len(stages) > 1:
        say(args, "  stages     " + ", ".join(f"{g['stage']}: {g['status']}" for g in stages))
    obj = s["objective"]
    say(args, f"  objective  {obj:.10g}" if obj is not None else "  objective  (none)")
    for name, v in s["design"].items():
        say(args, f"  design     {name} = {v:.8g}")
    if s.get("design_source"):
        say(args, f"  (the design of {s['design_source']})")
    n = s["nlp"]
    say(
        args,
        f"  NLP        {n['n_variables']} variables, {n['n_constraints']} constraints, "
        f"nnz Jacobian {n['nnz_jacobian']}, nnz Hessian {n['nnz_hessian']}",
    )
    if not s["success"]:
        worst = [w for w in s.get("worst_violations") or [] if w["violation"] > SHOWN_VIOLATION]
        say(
            args,
            "  largest constraint violations:"
            if worst
            else f"  no constraint is violated by more than {SHOWN_VIOLATION:g}",
        )
        for w in worst[:5]:
            say(args, f"    {w['violation']:.3e}  {w['name']}")
    at = s.get("designs_at_bounds") or []
    if at:
        say(args, "  design variables at their bounds:")
    for d in at:
        say(args, f"    {d['name']} = {d['value']:.6g} at its {d['bound']} bound")
    say(args, f"  results    {out}")


def cmd_check(args: argparse.Namespace) -> int:
    """`codesign check`: validate the file and print the NLP sizes."""
    from .report.sparsity import nlp_counts

    spec = load_spec(args.file, args.set)
    nlp = build_nlp(spec)
    c = nlp_counts(nlp)
    p = spec.problem
    print(f"{args.file}: {p.name} is valid")
    print(f"  scheme       {nlp.transcription!r}")
    print("  scenarios    " + ", ".join(f"{s.name} (N = {s.N})" for s in p.scenarios))
    print(
        f"  symbols      {nlp.nx} states, "
        + (f"{nlp.nz} algebraics, " if nlp.nz else "")
        + f"{nlp.nu} controls, {nlp.nd} design variables, "
        f"{nlp.np_} parameters, {nlp.nw} data inputs"
    )
    print(f"  variables    {c['n_variables']}")
    print(f"  constraints  {c['n_constraints']}")
    print(
        f"  nnz          Jacobian {c['nnz_jacobian']}, Hessian {c['nnz_hessian']} (lower triangle)"
    )
    print(f"  build        {nlp.time_build_s:.2f} s")
    return EXIT_OK


def cmd_sparsity(args: argparse.Namespace) -> int:
    """`codesign sparsity`: the sparsity report folder."""
    from .report.sparsity import SparsityReport

    spec = load_spec(args.file, args.set)
    out = output_dir(spec, args.out, "-sparsity")
    with staged_folder(out, "sparsity") as tmp:
        report = SparsityReport.from_nlp(build_nlp(spec))
        d = rf.write_sparsity(tmp, report)
        rf.write_config(tmp, spec.config, args.argv)
    j, h, st = d["jacobian"], d["hessian"], d["structure"]
    print(
        f"{spec.problem.name}: {d['sizes']['n_variables']} variables, "
        f"{d['sizes']['n_constraints']} constraints"
    )
    print(f"  Jacobian  nnz {j['nnz']}, density {j['density']:.3g}")
    print(f"  Hessian   nnz {h['nnz']} ({h['nnz_lower']} lower), density {h['density']:.3g}")
    rank = (
        "full row rank"
        if st["full_row_rank"]
        else (f"RANK DEFICIENT: {st['n_dependent_rows']} dependent rows")
    )
    print(f"  structural rank {st['structural_rank']} of {st['n_rows']} equality rows: {rank}")
    if st["n_empty_rows"]:
        print(f"  {st['n_empty_rows']} rows without a free variable (constant)")
    if st["n_unused_variables"]:
        print(f"  {st['n_unused_variables']} free variables are used nowhere")
    print(f"  report    {out / 'sparsity.md'}")
    return EXIT_OK


def run_design(run_dir: str, spec: ProblemSpec) -> dict[str, float]:
    """The design of a run folder (its summary.json), checked against the problem's design
    variables (InputError naming the folder and the variable)."""
    path = Path(run_dir) / rf.SUMMARY
    try:
        design = json.loads(path.read_text(encoding="utf-8"))["design"]
    except (OSError, ValueError, KeyError, TypeError):
        raise InputError(f"not a run folder with a design (no readable {rf.SUMMARY})",
                         file=run_dir, location="--design") from None  # fmt: skip
    if not isinstance(design, dict):  # a solve that ended before anything found a design
        raise InputError(f"the run has no design ({rf.SUMMARY}: \"design\": null)",
                         file=run_dir, location="--design")  # fmt: skip
    names = [v.name for v in spec.problem.designs]
    for n in names:
        if not isinstance(design.get(n), (int, float)):
            raise InputError(f"the run has no value of design variable {n!r} of this problem",
                             file=str(path), location="--design")  # fmt: skip
    for n in design:
        if n not in names:
            raise InputError(
                f"design variable {n!r} of the run is not one of this problem's "
                f"({', '.join(names)})", file=str(path), location="--design",
            )  # fmt: skip
    return {n: float(design[n]) for n in names}


def cmd_simulate(args: argparse.Namespace) -> int:
    """`codesign simulate`: every scenario (or --scenario) at the initial design (or --design)
    and guessed inputs, with what each trajectory violates."""
    from .simulation import simulate, violations

    spec = load_spec(args.file, args.set)
    p = spec.problem
    out = output_dir(spec, args.out, "-simulation")
    design = run_design(args.design, spec) if args.design else None
    hook = p.extensions.simulation
    if hook is not None:  # the model simulates its own cases (e.g. its validation model)
        return _simulate_with_hook(args, spec, hook, design, out)
    scenarios = p.scenarios
    if args.scenario is not None:
        scenarios = [sc for sc in p.scenarios if sc.name == args.scenario]
        if not scenarios:
            raise InputError(f"no scenario {args.scenario!r} (scenarios: "
                             + ", ".join(sc.name for sc in p.scenarios) + ")",
                             file=args.file, location="--scenario")  # fmt: skip
    with staged_folder(out, "simulate") as tmp:
        sims, faults = [], {}
        for sc in scenarios:
            controls = {c.name: sc.guess[c.name] for c in p.controls if c.name in sc.guess}
            try:
                sims.append(simulate(p, sc, design=design, controls=controls))
            except RuntimeError as e:  # the integrator gave up (stiff, blow-up): not a bug here
                raise RunFailed(
                    f"{args.file}: scenario {sc.name}: the simulation failed: {one_line(e)[:300]}"
                ) from None
            faults[sc.name] = violations(p, sims[-1])
        summary = rf.simulation_summary(p, sims, {"file": str(spec.path), "command": args.argv})
        summary["violations"] = faults
        summary["feasible"] = not any(faults.values())
        rf.write_json(tmp / rf.SUMMARY, summary)
        rf.write_trajectories(tmp, rf.simulation_trajectories(sims))
        rf.write_config(tmp, spec.config, args.argv)
        rf.write_plots(tmp)
    for s in sims:
        print(
            f"{p.name}: scenario {s.scenario}: cost {s.objective:.8g} over "
            f"[{s.t[0]:g}, {s.t[-1]:g}] s"
        )
        worst = faults[s.scenario]
        if worst:
            print(f"  the trajectory violates {len(worst)} bounds or constraints; the largest:")
        for f in worst[:5]:
            at = "" if f["time"] is None else f" at t = {f['time']:.6g} s"
            print(f"    {f['violation']:.3e}  {f['name']}{at}")
    print(f"  results  {out}")
    return EXIT_OK


def _simulate_with_hook(args, spec, hook, design, out: Path) -> int:
    """`codesign simulate` of a problem whose model simulates its own cases: the hook
    returns a record per case (cost, metrics, limits, completed, message) and their
    trajectories, and draws its figures into the folder. A case that stopped early is
    reported in one line (exit 1); its trajectory up to there is written."""
    p = spec.problem
    with staged_folder(out, "simulate") as tmp:
        res = hook(design, args.scenario, tmp)
        records = res["records"]
        rf.write_json(tmp / rf.SUMMARY, {
            "problem": p.name, "command": "simulate", "file": str(spec.path),
            "argv": args.argv, "design": res.get("design", design), "validation": records,
            "versions": rf.versions(),
        })  # fmt: skip
        rf.write_trajectories(tmp, res["trajectories"])
        rf.write_config(tmp, spec.config, args.argv)
        rf.write_plots(tmp)
    failed = False
    for name, r in records.items():
        if not r.get("completed", True):
            failed = True
            print(f"{args.file}: {name}: the simulation stopped: {r['message']} (the "
                  f"trajectory up to there is written)", file=sys.stderr)  # fmt: skip
            continue
        bad = [f"{k} ({_limit_text(v)})" for k, v in (r.get("limits") or {}).items()
               if not v["ok"]]  # fmt: skip
        verdict = "within limits" if not bad else "LIMITS VIOLATED: " + "; ".join(bad)
        print(f"{p.name}: {name}: cost {r['cost']:.8g}, {verdict}")
    print(f"  results  {out}")
    return EXIT_FAILED if failed else EXIT_OK


def _limit_text(v: dict) -> str:
    """The worst value of a violated limit, its bound and when."""
    if "ub" in v and v["max"] > v["ub"]:
        return f"max {v['max']:.4g} > {v['ub']:.4g} at t = {v['t_max']:.4g} s"
    return f"min {v['min']:.4g} < {v['lb']:.4g} at t = {v['t_min']:.4g} s"


def cmd_plot(args: argparse.Namespace) -> int:
    """`codesign plot`: redraw a run folder's plots."""
    folder = Path(args.run_dir)
    if not (folder / rf.SUMMARY).is_file():
        raise InputError(f"not a run folder (no {rf.SUMMARY})", file=str(folder))
    for path in rf.write_plots(folder):
        print(path)
    return EXIT_OK


def cmd_compare(args: argparse.Namespace) -> int:
    """`codesign compare`: several strategies side by side."""
    from .report.compare import run_command

    spec = load_spec(args.file, args.set)
    if args.jobs is not None and args.jobs < 1:
        raise InputError(f"{args.jobs}: expected a number of processes >= 1", location="--jobs")
    jobs = args.jobs or min(4, os.cpu_count() or 1)
    ok = run_command(
        spec,
        args.strategies,
        output_dir(spec, args.out, "-compare"),
        args.argv,
        args.quiet,
        Path(args.markdown) if args.markdown else None,
        jobs,
    )
    return EXIT_OK if ok else EXIT_FAILED


# ---- list --------------------------------------------------------------------------------------
def problem_dirs() -> list[Path]:
    """problems/ under the current directory and beside the installed package, each once."""
    pkg = Path(__file__).resolve().parent
    out: list[Path] = []
    for d in (Path.cwd() / "problems", pkg / "problems", pkg.parent / "problems"):
        if d.is_dir() and d.resolve() not in [o.resolve() for o in out]:
            out.append(d)
    return out


def describe(path: Path) -> str:
    """The first line of a problem file's description."""
    import yaml

    try:
        data = yaml.safe_load(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, yaml.YAMLError):
        return "(unreadable)"
    text = str(data.get("description") or "").strip() if isinstance(data, dict) else ""
    return text.splitlines()[0] if text else "(no description)"


def _shown(path: Path) -> str:
    try:
        return str(path.resolve().relative_to(Path.cwd().resolve()))
    except ValueError:
        return str(path)


def cmd_list(args: argparse.Namespace) -> int:
    """`codesign list`: the shipped problem files."""
    dirs = problem_dirs()
    files = [f for d in dirs for f in sorted(d.rglob("*.yaml"))]
    if not files:
        where = ", ".join(str(d) for d in dirs) or "the current directory or the package"
        print(f"no problem files found (looked for problems/ in {where})", file=sys.stderr)
        return EXIT_OK
    rows = [(_shown(f), describe(f)) for f in files]
    width = max(len(r[0]) for r in rows)
    for path, text in rows:
        print(f"{path:<{width}}  {text}")
    return EXIT_OK


# ---- parser and entry point -------------------------------------------------------------------
def _version() -> str:
    v = rf.versions()
    return (
        f"{PROGRAM} {v['codesign_ocp']} (casadi {v['casadi']}, numpy {v['numpy']}, "
        f"python {v['python']})"
    )


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of every command."""
    parser = argparse.ArgumentParser(
        prog=PROGRAM,
        description="Optimal co-design of dynamic systems (CasADi + IPOPT).",
        epilog="exit codes: 0 success, 1 not converged or interrupted, 2 bad input, "
        "3 internal error",
    )
    parser.add_argument("--version", action="version", version=_version())
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    def with_file(name: str, help_: str, out: str | None = None) -> argparse.ArgumentParser:
        p = sub.add_parser(name, help=help_, description=help_)
        p.add_argument("file", metavar="FILE", help="problem file (YAML)")
        p.add_argument(
            "--set",
            action="append",
            default=[],
            metavar="KEY=VALUE",
            help="override a key of the file, e.g. scenarios.0.N=50 (repeatable)",
        )
        if out is not None:
            p.add_argument("--out", metavar="DIR", help=out)
        return p

    p = with_file(
        "solve",
        "solve a problem and write a run folder",
        "run folder (default: the file's output.dir, else runs/<problem name>)",
    )
    p.add_argument("--strategy", metavar="S", help="co-design strategy (default: the file's)")
    p.add_argument(
        "--refine",
        nargs="?",
        const="",
        metavar="TOL",
        help="refine the mesh until every interval's estimated error is at most TOL "
        "(default: the file's solver.refine, else 1e-6); simultaneous strategy only",
    )
    p.add_argument("--quiet", action="store_true", help="no progress line and no summary")
    p.set_defaults(func=cmd_solve)
    with_file("check", "validate a problem file and print the NLP sizes").set_defaults(
        func=cmd_check
    )
    with_file(
        "sparsity",
        "write the sparsity report of the NLP",
        "report folder (default: <run folder>-sparsity)",
    ).set_defaults(func=cmd_sparsity)
    p = with_file(
        "simulate",
        "simulate each scenario with the initial design and inputs (or a run's design)",
        "output folder (default: <run folder>-simulation)",
    )
    p.add_argument(
        "--design",
        metavar="RUN_DIR",
        help="simulate the design of this run folder (its summary.json)",
    )
    p.add_argument(
        "--scenario",
        "--flight",
        metavar="NAME",
        dest="scenario",
        help="only this scenario (a drone problem: a flight, e.g. long)",
    )
    p.set_defaults(func=cmd_simulate)
    p = sub.add_parser("plot", help="(re)draw the plots of a run folder")
    p.add_argument("run_dir", metavar="RUN_DIR")
    p.set_defaults(func=cmd_plot)
    sub.add_parser("list", help="list the shipped problems").set_defaults(func=cmd_list)
    p = with_file(
        "compare",
        "run several co-design strategies on one problem, side by side",
        "output folder (default: <run folder>-compare)",
    )
    p.add_argument(
        "--strategies",
        nargs="+",
        metavar="S",
        help="strategies, each NAME or NAME:key=value,... (default: every co-design "
        "strategy but continuation, with the variants the file's published "
        "values list)",
    )
    p.add_argument("--markdown", metavar="PATH", help="also write the page here")
    p.add_argument(
        "--jobs",
        type=int,
        metavar="N",
        help="worker processes running the strategies, each with its own NLP set-up "
        "(default: the CPU count, at most 4; 1: one after the other in this "
        "process, sharing one set-up)",
    )
    p.add_argument("--quiet", action="store_true", help="no progress lines")
    p.set_defaults(func=cmd_compare)
    from .studies.cli import add_commands  # sweep, multistart, pareto

    add_commands(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit code."""
    argv = list(sys.argv[1:] if argv is None else argv)
    try:
        args = build_parser().parse_args(argv)
    except SystemExit as e:  # --help, --version, argument errors (code 2)
        return EXIT_OK if e.code is None else e.code if isinstance(e.code, int) else EXIT_INPUT
    args.argv = argv
    with sigterm_unwinds():
        try:
            return args.func(args)
        except InputError as e:
            print(one_line(str(e)), file=sys.stderr)
        except ProblemError as e:
            print(one_line(f"{getattr(args, 'file', PROGRAM)}: {e}"), file=sys.stderr)
        except RunFailed as e:
            print(one_line(str(e)), file=sys.stderr)
            return EXIT_FAILED
        except KeyboardInterrupt:
            print(
                f"{PROGRAM}: interrupted before there was a result; nothing written",
                file=sys.stderr,
            )
            return EXIT_FAILED
        except Terminated:
            print(f"{PROGRAM}: terminated (SIGTERM); nothing written", file=sys.stderr)
            return EXIT_TERMINATED
        except Exception:  # a bug: show where, and do not pass for "did not converge"
            traceback.print_exc()
            print(
                f"{PROGRAM}: internal error (a bug; please report it with the traceback above)",
                file=sys.stderr,
            )
            return EXIT_BUG
    return EXIT_INPUT


@contextmanager
def sigterm_unwinds() -> Iterator[None]:
    """SIGTERM raises Terminated, so that staged folders and child processes are cleaned up
    on the way out (main thread only)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def handler(signum: int, frame: Any) -> None:
        raise Terminated

    previous = signal.signal(signal.SIGTERM, handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


if __name__ == "__main__":
    sys.exit(main())
