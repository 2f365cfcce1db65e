"""`codesign sweep`: the problem solved at every point of a grid (or a zip) of `--set` values.

Writes DIR/points/NNNN/ (run folders), DIR/sweep.csv and DIR/sweep.json (one row per point:
the varied values, status, success, objective and its terms, design, iterations, times, worker)
and DIR/plots/ (the objective and each design variable against the varied keys). With
`warm=True` each point of a chain of `chain` neighbours starts from its predecessor's solution
(a primal start, as a guess: the solve itself is the same), so the results do not depend on
which worker ran what.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from ..atomic import staged_folder
from ..errors import InputError
from .engine import Engine
from .folder import StudyFolder
from .plots import write_study_plots
from .points import Point, combine, file_source, model_name, parse_vary, validate_points
from .runner import Outcome, Study, run_study

TABLE = "sweep"


def sweep_points(
    varies: Sequence[str],
    sets: Sequence[str] = (),
    zipped: bool = False,
    warm: bool = False,
    chain: int = 4,
) -> list[Point]:
    """The points of `--vary` texts: the grid (last key fastest) or the zip; with `warm`,
    point i starts from point i - 1 unless i is a multiple of `chain`."""
    if not varies:
        raise InputError("give at least one --vary KEY=V1,V2,...", location="--vary")
    if chain < 1:
        raise InputError(f"{chain}: expected a chain length >= 1", location="--chain")
    combos = combine([parse_vary(v) for v in varies], zipped)
    points = []
    for i, combo in enumerate(combos):
        overrides = (*sets, *(f"{k}={text}" for k, (text, _) in combo.items()))
        after = i - 1 if warm and i % chain else None
        points.append(Point(i, {k: v for k, (_, v) in combo.items()}, overrides, after=after))
    return points


def plan(
    file: str,
    varies: Sequence[str],
    sets: Sequence[str] = (),
    zipped: bool = False,
    strategy: str | None = None,
    out: str | None = None,
    warm: bool = False,
    chain: int = 4,
    plots: bool = False,
    command: Sequence[str] = (),
) -> tuple[Study, Path]:
    """The sweep's points, checked (every point loads), and its folder; nothing is written."""
    from ..strategies.base import check_strategy_name

    if strategy is not None:
        check_strategy_name(strategy, file)
    source = file_source(file)
    points = sweep_points(varies, sets, zipped, warm, chain)
    config = validate_points(file, sets, points)
    folder = Path(out) if out else Path(config["output"]["dir"] + "-" + TABLE)
    settings = {
        "strategy": strategy or config["strategy"]["name"],
        "warm": warm,
        "chain": chain if warm else 1,
        "plots": plots,
    }
    keys = list(points[0].values)
    meta, model = {"grid": not zipped}, model_name(config)
    study = Study(TABLE, source, points, keys, settings, list(command), meta, model=model)
    return study, folder


def execute(study: Study, out: Path, engine: Engine, quiet: bool = True) -> Outcome:
    """Run a planned sweep on `engine`: its folder, table and plots."""
    folder = StudyFolder(out, TABLE)
    folder.prepare()
    outcome = run_study(study, folder, engine, TABLE, quiet)
    with staged_folder(out / "plots", "sweep plots") as tmp:
        write_study_plots(tmp, outcome.ordered(), study.keys)
    return outcome
