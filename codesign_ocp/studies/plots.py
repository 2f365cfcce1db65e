"""The figures of a study: a quantity against the varied keys, and the Pareto front.

One figure per quantity (the objective, each design variable): against the first varied key,
one line per value of the other keys; points that did not succeed are drawn as crosses.
Non-numeric values are placed at their positions in the list.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from ..report.plots import _figure, save


def _number(v: Any) -> float | None:
    if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
        return None
    return float(v)


def _positions(values: Sequence[Any]) -> tuple[list[float], list[str] | None]:
    """x positions of the values: the numbers themselves, else their order (with labels)."""
    nums = [_number(v) for v in values]
    if all(n is not None for n in nums):
        return [float(n) for n in nums], None
    labels = list(dict.fromkeys(str(v) for v in values))
    return [float(labels.index(str(v))) for v in values], labels


def against_keys(
    path: Path, rows: Sequence[Mapping[str, Any]], keys: Sequence[str], column: str, label: str
) -> Path | None:
    """`column` of the rows against keys[0], one line per combination of the other keys."""
    rows = [r for r in rows if keys[0] in r]
    if not rows:
        return None
    groups: dict[str, list[Mapping[str, Any]]] = {}
    for r in rows:
        name = ", ".join(f"{k} = {r.get(k)}" for k in keys[1:])
        groups.setdefault(name, []).append(r)
    xs_all, labels = _positions([r[keys[0]] for r in rows])
    pos = {id(r): x for r, x in zip(rows, xs_all)}
    fig = _figure(6.4, 4.2)
    ax = fig.subplots()
    for name, members in groups.items():
        members = sorted(members, key=lambda r: pos[id(r)])
        ok = [(pos[id(r)], _number(r.get(column))) for r in members if r.get("success")]
        ok = [(x, y) for x, y in ok if y is not None]
        bad = [(pos[id(r)], _number(r.get(column))) for r in members if not r.get("success")]
        bad = [(x, y) for x, y in bad if y is not None]
        line = ax.plot([x for x, _ in ok], [y for _, y in ok], "o-", label=name or None)
        if bad:
            color = line[0].get_color()
            ax.plot([x for x, _ in bad], [y for _, y in bad], "x", color=color, markersize=8)
    if labels is not None:
        ax.set_xticks(range(len(labels)), labels)
    ax.set_xlabel(keys[0])
    ax.set_ylabel(label)
    ax.grid(True, alpha=0.3)
    if len(groups) > 1 or any(not r.get("success") for r in rows):
        handles, names = ax.get_legend_handles_labels()
        if any(not r.get("success") for r in rows):
            names.append("x: not successful")
            handles.append(ax.plot([], [], "kx")[0])
        ax.legend(handles, names, fontsize=8)
    return save(fig, path)


def quantities(rows: Sequence[Mapping[str, Any]]) -> list[tuple[str, str]]:
    """(column, label) of the objective and of each design variable found in the rows."""
    out = [("objective", "objective J")]
    for r in rows:
        for c in r:
            if c.startswith("design.") and (c, c[7:]) not in out:
                out.append((c, c[7:]))
    return out


def front(
    path: Path,
    points: Sequence[tuple[float, float]],
    anchors: Sequence[tuple[float, float]],
    names: tuple[str, str],
    method: str,
    extra: Sequence[tuple[float, float]] = (),
) -> Path:
    """The front: B against A, the anchors marked; `extra` (e.g. the file's own weighting)."""
    fig = _figure(6.4, 4.6)
    ax = fig.subplots()
    pts = sorted(points)
    ax.plot([a for a, _ in pts], [b for _, b in pts], "o-", label=f"front ({method})")
    if anchors:
        ax.plot([a for a, _ in anchors], [b for _, b in anchors], "s", label="anchors (one term)")
    if extra:
        ax.plot([a for a, _ in extra], [b for _, b in extra], "*", markersize=12, label="the file")
    ax.set_xlabel(names[0])
    ax.set_ylabel(names[1])
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    return save(fig, path)


def write_study_plots(folder: Path, rows: Sequence[Mapping[str, Any]], keys: Sequence[str]) -> list:
    """plots/objective.png and plots/design_NAME.png against the varied keys."""
    made = []
    folder.mkdir(parents=True, exist_ok=True)
    for column, label in quantities(rows):
        name = "objective" if column == "objective" else f"design_{label}"
        p = against_keys(folder / f"{name}.png", rows, keys, column, label)
        if p is not None:
            made.append(p)
    return made
