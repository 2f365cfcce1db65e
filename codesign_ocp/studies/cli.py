"""The study commands of `codesign`: sweep, multistart, pareto (registered by codesign_ocp.cli).

Each checks every point and the engine before writing anything (a bad key, value or scheduler is
one line and exit 2), runs, and prints where the table is. Exit 0 when every point succeeded,
1 when some did not or the study was interrupted (the table then holds the points done).
"""

from __future__ import annotations

import argparse
from collections.abc import Callable
from pathlib import Path
from typing import Any

from ..atomic import check_replaceable
from .engine import Engine
from .runner import Outcome, Study

EXIT_OK, EXIT_FAILED = 0, 1
#: the shell's code for a process ended by SIGTERM (as `codesign solve`)
EXIT_TERMINATED = 143


def _common(p: argparse.ArgumentParser) -> None:
    p.add_argument("file", metavar="FILE", help="problem file (YAML)")
    p.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a key of the file for every point (repeatable)",
    )
    p.add_argument("--out", metavar="DIR", help="study folder (default: <run folder>-<command>)")
    p.add_argument(
        "--workers",
        type=int,
        metavar="N",
        help="worker processes of the embedded Dask LocalCluster (default: the CPU count, "
        "at most 4)",
    )
    p.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="run on an existing Dask cluster, e.g. tcp://10.0.0.5:8786 (docs/studies.md)",
    )
    p.add_argument(
        "--plots",
        action="store_true",
        help="also draw every point's run-folder plots (about 1 s a point; "
        "`codesign plot DIR/points/NNNN` draws them later)",
    )
    p.add_argument("--quiet", action="store_true", help="no progress line and no summary")


def add_commands(sub: Any) -> None:
    """Add sweep, multistart and pareto to the `codesign` subcommands."""
    p = sub.add_parser("sweep", help="solve the problem at every point of a grid of --set values")
    _common(p)
    p.add_argument(
        "--vary",
        action="append",
        default=[],
        metavar="KEY=V1,V2,...",
        help="a key and its values (repeatable); also KEY=linspace(A, B, N) or geomspace",
    )
    how = p.add_mutually_exclusive_group()
    how.add_argument("--grid", action="store_true", help="every combination (default)")
    how.add_argument("--zip", action="store_true", help="the i-th values together")
    p.add_argument("--strategy", metavar="S", help="co-design strategy (default: the file's)")
    p.add_argument(
        "--warm-start",
        action="store_true",
        help="start each point from its predecessor's solution (chains of --chain points)",
    )
    p.add_argument("--chain", type=int, default=4, metavar="N", help="points per warm chain")
    p.set_defaults(func=cmd_sweep)

    p = sub.add_parser(
        "multistart", help="solve from K initial designs (Latin hypercube within the bounds)"
    )
    _common(p)
    p.add_argument("--starts", type=int, required=True, metavar="K", help="number of starts")
    p.add_argument("--seed", type=int, default=0, metavar="S", help="seed of the sample")
    p.add_argument("--strategy", metavar="S", help="co-design strategy (default: the file's)")
    p.add_argument(
        "--tol",
        type=float,
        default=1e-3,
        metavar="T",
        help="optima closer than T (design distance relative to the bound ranges) are one",
    )
    p.add_argument(
        "--start-key",
        metavar="PREFIX",
        help="give each start as --set PREFIX.NAME=value (a model's own initial-design "
        "option, e.g. model.options.initial_design; or design.{name}.init), not as the "
        "variables' initial values set after loading",
    )
    p.set_defaults(func=cmd_multistart)

    p = sub.add_parser("pareto", help="the front of two named cost terms")
    _common(p)
    p.add_argument(
        "--terms",
        required=True,
        metavar="A,B",
        help="two cost terms: SCENARIO (its cost), TERM (over the scenarios) or SCENARIO.TERM",
    )
    p.add_argument("--points", type=int, default=9, metavar="K", help="points of the front")
    p.add_argument(
        "--method",
        choices=("epsilon", "weighted"),
        default="epsilon",
        help="epsilon: min A with B <= eps (any front); weighted: min (1-a) A + a B "
        "(convex fronts only)",
    )
    p.add_argument("--cold", action="store_true", help="solve every point from the file's guess")
    p.set_defaults(func=cmd_pareto)


def _run(
    args: argparse.Namespace,
    plan: Callable[[], tuple[Study, Path]],
    execute: Callable[[Study, Path, Engine, bool], Outcome],
    table: str,
) -> tuple[Outcome, Path]:
    study, out = plan()
    check_replaceable(out)  # before any process starts or anything is written
    with Engine.start(args.workers, args.scheduler, models=[study.model]) as engine:
        info = engine.describe()
        outcome = execute(study, out, engine, args.quiet)
    if not args.quiet:
        where = "local cluster" if info["scheduler"] == "local" else info["scheduler"]
        head = f"{study.kind}: {len(outcome.rows)} of {outcome.total} points"
        if outcome.interrupted:
            head += " (terminated by SIGTERM)" if outcome.terminated else " (interrupted)"
        print(
            f"{head}: {outcome.solved} solved, {outcome.skipped} already done, "
            f"{outcome.failed} not successful, in {outcome.time_s:.1f} s on "
            f"{info['workers']} workers ({where})"
        )
        print(f"  table    {out / (table + '.csv')}")
    return outcome, out


def _code(outcome: Outcome) -> int:
    if outcome.terminated:
        return EXIT_TERMINATED
    return EXIT_FAILED if outcome.interrupted or outcome.failed else EXIT_OK


def cmd_sweep(args: argparse.Namespace) -> int:
    from . import sweep

    def plan() -> tuple[Study, Path]:
        return sweep.plan(
            args.file,
            args.vary,
            args.set,
            zipped=args.zip,
            strategy=args.strategy,
            out=args.out,
            warm=args.warm_start,
            chain=args.chain,
            plots=args.plots,
            command=args.argv,
        )

    outcome, _ = _run(args, plan, sweep.execute, sweep.TABLE)
    return _code(outcome)


def cmd_multistart(args: argparse.Namespace) -> int:
    from . import multistart

    def plan() -> tuple[Study, Path]:
        return multistart.plan(
            args.file,
            args.starts,
            args.seed,
            args.set,
            strategy=args.strategy,
            out=args.out,
            tol=args.tol,
            plots=args.plots,
            command=args.argv,
            start_key=args.start_key,
        )

    outcome, out = _run(args, plan, multistart.execute, multistart.TABLE)
    if not args.quiet:
        for line in multistart.describe_optima(out):
            print(line)
    return _code(outcome)


def cmd_pareto(args: argparse.Namespace) -> int:
    from . import pareto

    def plan() -> tuple[Study, Path]:
        return pareto.plan(
            args.file,
            args.terms,
            args.points,
            args.set,
            method=args.method,
            warm=not args.cold,
            out=args.out,
            plots=args.plots,
            command=args.argv,
        )

    outcome, out = _run(args, plan, pareto.execute, pareto.TABLE)
    if not args.quiet:
        for line in pareto.describe_front(out):
            print(line)
    return _code(outcome)
