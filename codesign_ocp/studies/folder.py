"""A study's folder: `points/NNNN/` run folders, the table as CSV and JSON, `plots/`.

The folder is filled point by point, never replaced whole: each point folder appears atomically
when its result arrives, and the table is rewritten atomically after every point, so Ctrl-C or a
crash leaves a consistent table of the points done. A point folder whose `point.json` holds the
same identity (file, overrides, start, settings) is complete: rerunning the command skips it.
"""

from __future__ import annotations

import csv
import io
import json
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from ..atomic import MARKER, check_replaceable, staged_folder, write_json, write_text
from .points import Point

POINTS = "points"
POINT_FILE = "point.json"
#: columns that lead every table, in this order; the varied keys come right after `index`
HEAD = ("index",)
TAIL = (
    "status",
    "success",
    "objective",
    "iterations",
    "time_point_s",
    "time_solve_s",
    "time_build_s",
    "nlp_reused",
    "warm_start_from",
    "nlp_builds",
    "nlp_assembled",
    "worker",
    "pid",
    "folder",
    "message",
)


#: column groups after the status columns, in this order
GROUPS = ("front", "term", "design", "validation")


class StudyFolder:
    """The output folder of one study command."""

    def __init__(self, root: str | Path, kind: str) -> None:
        self.root, self.kind = Path(root), kind

    def prepare(self) -> None:
        """Make the folder (refusing one that is not ours, as every command does)."""
        check_replaceable(self.root)
        (self.root / POINTS).mkdir(parents=True, exist_ok=True)
        marker = self.root / MARKER
        if not marker.is_file():
            write_text(marker, f"{self.kind}\n")

    def point_dir(self, point: Point) -> Path:
        return self.root / POINTS / point.name

    def finished_row(self, point: Point, identity: str) -> dict[str, Any] | None:
        """The row of a point solved before with this identity, or None."""
        folder = self.point_dir(point)
        try:
            info = json.loads((folder / POINT_FILE).read_text(encoding="utf-8"))
        except (OSError, ValueError):
            return None
        if info.get("identity") != identity or not isinstance(info.get("row"), dict):
            return None
        return info["row"]

    def write_point(self, point: Point, files: Mapping[str, bytes], info: dict) -> Path:
        """The point's run folder, atomically (its files, then point.json with the row)."""
        target = self.point_dir(point)
        with staged_folder(target, f"{self.kind} point") as tmp:
            for rel, data in files.items():
                path = tmp / rel
                path.parent.mkdir(parents=True, exist_ok=True)
                path.write_bytes(data)
            write_json(tmp / POINT_FILE, info)
        return target

    def write_table(
        self, name: str, rows: Sequence[Mapping[str, Any]], keys: Sequence[str], meta: dict
    ) -> None:
        """`name.csv` (one row per point done) and `name.json` (`meta` and the rows)."""
        columns = table_columns(rows, keys)
        buf = io.StringIO()
        w = csv.DictWriter(buf, columns, extrasaction="ignore", lineterminator="\n")
        w.writeheader()
        for r in rows:
            w.writerow({c: _cell(r.get(c)) for c in columns})
        write_text(self.root / f"{name}.csv", buf.getvalue())
        write_json(self.root / f"{name}.json", {**meta, "columns": columns, "rows": list(rows)})

    def update_json(self, name: str, extra: Mapping[str, Any]) -> None:
        """Add what a study found after its points (optima, the front) to `name.json`."""
        path = self.root / f"{name}.json"
        data = json.loads(path.read_text(encoding="utf-8"))
        data.update(extra)
        write_json(path, data)


def table_columns(rows: Sequence[Mapping[str, Any]], keys: Sequence[str]) -> list[str]:
    """index, the varied keys, the status columns, then terms, design and the rest as found."""
    seen: list[str] = []
    for r in rows:
        seen.extend(k for k in r if k not in seen)
    first = [*HEAD, *keys]
    mid = [c for c in TAIL if c in seen and c not in first][:3]
    groups = [c for c in seen if c.split(".")[0] in GROUPS and c not in first]
    rest = [c for c in TAIL if c in seen and c not in first and c not in mid]
    others = [c for c in seen if c not in first + mid + groups + rest]
    return [*first, *mid, *sorted(groups, key=_group_order), *others, *rest]


def _group_order(column: str) -> int:
    return GROUPS.index(column.split(".")[0])


def _cell(value: Any) -> Any:
    if value is None:
        return ""
    if isinstance(value, float) and not math.isfinite(value):
        return repr(value)
    if isinstance(value, dict | list | tuple):
        return json.dumps(value, default=repr)
    return value
