"""Running a study's points on the engine: skip the finished ones, write each as it arrives.

Every result is written at once (its point folder; the table at most every second, and when
the study ends or is interrupted), so what is on disk is always a consistent part of the
study; a point the engine could not run (its workers died too often) is a row with status
`lost`; Ctrl-C stops the study and leaves the table of the points done, marked interrupted.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

from ..errors import Terminated
from ..report.progress import StudyProgress
from .engine import Engine, Failure, Task
from .folder import StudyFolder
from .points import Point, identity
from .worker import BAD_INPUT, ERROR, solve_point

#: the table is rewritten after a point at most this often (and at the end, and on Ctrl-C):
#: a study of thousands of points would otherwise rewrite its table thousands of times
TABLE_EVERY_S = 1.0
#: statuses of points solved again when the command is rerun (not a result of the point)
RETRIED = (ERROR, BAD_INPUT, "lost")


@dataclass
class Study:
    """What a study command runs: its points of one problem file, with shared settings."""

    kind: str  # sweep | multistart | pareto
    source: dict[str, str]
    points: list[Point]
    keys: list[str]  # the columns that say where a point is (varied keys, start design)
    settings: dict[str, Any]  # strategy, warm start, plots: part of every point's identity
    command: list[str]
    meta: dict[str, Any] = field(default_factory=dict)
    #: keep what each point passes on (the pareto anchors start the inner chains)
    keep_carries: bool = False
    #: the file's model component (imported by every worker as it starts)
    model: str | None = None


@dataclass
class Outcome:
    """The rows of a study run (by point index) and what happened."""

    rows: dict[int, dict[str, Any]]
    total: int = 0
    solved: int = 0
    skipped: int = 0
    interrupted: bool = False
    #: stopped by SIGTERM (interrupted too)
    terminated: bool = False
    time_s: float = 0.0
    #: what each point solved now passes on to a point warm-started from it
    carries: dict[int, Any] = field(default_factory=dict)

    @property
    def failed(self) -> int:
        return sum(1 for r in self.rows.values() if not r.get("success"))

    def ordered(self) -> list[dict[str, Any]]:
        return [self.rows[i] for i in sorted(self.rows)]


def run_study(
    study: Study,
    folder: StudyFolder,
    engine: Engine,
    table: str,
    quiet: bool = False,
    progress_label: str | None = None,
    rows: dict[int, dict[str, Any]] | None = None,
) -> Outcome:
    """Solve the points not finished in `folder`, writing each point and the table `table`
    as results come; `rows` are rows of an earlier phase of the same study (kept in the table)."""
    t0 = time.perf_counter()
    out = Outcome(dict(rows or {}), total=len(study.points) + len(rows or {}))
    engine_info = engine.describe()
    by_index = {p.index: p for p in study.points}
    idents = {p.index: identity(study.source, p, study.settings) for p in study.points}
    tasks: list[Task] = []
    for p in study.points:
        row = folder.finished_row(p, idents[p.index])
        if row is not None and row.get("status") not in RETRIED:
            out.rows[p.index] = row
            out.skipped += 1
            continue
        after = p.after if p.after in {t.index for t in tasks} else None
        payload = {
            "kind": study.kind,
            "index": p.index,
            "source": study.source,
            "overrides": list(p.overrides),
            "values": p.values,
            "start": p.start,
            "front": p.extra.get("front"),
            "carry": p.extra.get("carry"),
            "identity": idents[p.index],
            "engine": engine_info,
            "command": study.command,
            **study.settings,
        }
        tasks.append(Task(p.index, payload, after))
    progress = None if quiet else StudyProgress(sys.stderr, progress_label or study.kind, out.total)

    def write_table() -> None:
        out.time_s = time.perf_counter() - t0
        meta = {
            "kind": study.kind,
            "file": study.source["path"],
            "command": study.command,
            "engine": engine_info,
            "settings": study.settings,
            "points": out.total,
            "done": len(out.rows),
            "failed": out.failed,
            "solved": out.solved,
            "skipped": out.skipped,
            "interrupted": out.interrupted,
            "time_s": out.time_s,
            **study.meta,
        }
        folder.write_table(table, out.ordered(), study.keys, meta)

    last_write = [time.perf_counter()]

    def record(p: Point, row: dict[str, Any], files: dict[str, bytes]) -> None:
        row = {
            "index": p.index,
            **p.values,
            **row,
            "folder": str(folder.point_dir(p).relative_to(folder.root)),
            "scheduler": engine_info["scheduler"],
            "workers": engine_info["workers"],
        }
        folder.write_point(p, files, {"identity": idents[p.index], "row": row})
        out.rows[p.index] = row
        out.solved += 1
        now = time.perf_counter()
        if now - last_write[0] >= TABLE_EVERY_S or len(out.rows) == out.total:
            write_table()
            last_write[0] = now
        if progress is not None:
            progress.point(len(out.rows), out.failed, out.solved)

    def on_result(res: dict[str, Any]) -> None:
        if study.keep_carries:
            out.carries[res["index"]] = res.get("carry")
        record(by_index[res["index"]], res["row"], res["files"])

    def on_failure(f: Failure) -> None:
        row = {"status": "lost", "success": False, "message": f.error}
        record(by_index[f.index], row, {"error.txt": (f.error + "\n").encode()})

    write_table()
    if progress is not None and out.skipped:
        progress.message(f"{study.kind}: {out.skipped} points already done, {len(tasks)} to solve")
    try:
        engine.run(solve_point, tasks, on_result, on_failure)
    except (KeyboardInterrupt, Terminated) as stop:  # the table keeps the points done
        out.interrupted = True
        out.terminated = isinstance(stop, Terminated)
    finally:
        if progress is not None:
            progress.close()
        write_table()
    return out


def points_with_values(points: Sequence[Point]) -> list[str]:
    """The varied keys of the points, in order of first appearance."""
    keys: list[str] = []
    for p in points:
        keys.extend(k for k in p.values if k not in keys)
    return keys
