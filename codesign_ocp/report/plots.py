"""The figures of a run: trajectories, design against its bounds, convergence, spy plots.

Drawn with matplotlib's object interface on the Agg canvas (no pyplot, no display, no global
backend switch) and saved atomically as PNG.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ..atomic import open_atomic

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from .progress import Iterate
    from .sparsity import Pattern

#: a trajectory: {"t": times, "states": {name: values}, "algebraics": {name: values},
#: "controls": {name: values}}
Trajectory = Mapping[str, object]
MAX_PANELS = 36
SPY_PIXELS = 1000
#: a block narrower than this fraction of its axis is drawn with thick marks (spy_figure)
NARROW = 0.01
#: margin around a spy plot, as a fraction of each axis
EDGE = 0.008
#: colour of the marks of narrow blocks
WIDE = "tab:orange"


def preload() -> None:
    """Import matplotlib's figure and Agg canvas (0.56 s), e.g. while a solve runs elsewhere;
    a failed import is left to the plots themselves."""
    try:
        from matplotlib.backends.backend_agg import FigureCanvasAgg  # noqa: F401
        from matplotlib.figure import Figure  # noqa: F401
    except ImportError:
        pass


def _figure(width: float, height: float) -> Figure:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width, height), layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def save(fig: Figure, path: str | Path, dpi: int = 120) -> Path:
    """Save a figure as PNG atomically; returns the path."""
    with open_atomic(path, "wb") as fh:
        fig.savefig(fh, format="png", dpi=dpi)
    return Path(path)


def trajectories(path: str | Path, scenario: str, traj: Trajectory) -> Path:
    """States and algebraics (lines) and controls (steps, held from each time) of one scenario,
    one panel each, saved as PNG."""
    return save(trajectory_figure(scenario, traj), path)


def trajectory_figure(scenario: str, traj: Trajectory) -> Figure:
    """The figure of `trajectories` (for notebooks: `Solution.plot`)."""
    t = np.asarray(traj["t"], float)
    series = [(n, v, False) for n, v in traj["states"].items()]
    series += [(n, v, False) for n, v in dict(traj.get("algebraics", {})).items()]
    held = traj.get("held")  # None: every control held (simulations, older run folders)
    series += [(n, v, held is None or n in held) for n, v in traj["controls"].items()]
    shown = series[:MAX_PANELS]
    ncol = min(3, max(len(shown), 1))
    nrow = max(math.ceil(len(shown) / ncol), 1)
    fig = _figure(4.0 * ncol, 2.2 * nrow + 0.6)
    title = f"scenario {scenario}"
    if len(series) > len(shown):
        title += f" (first {len(shown)} of {len(series)} variables)"
    fig.suptitle(title)
    axes = fig.subplots(nrow, ncol, squeeze=False).ravel()
    for ax, (name, values, held) in zip(axes, shown):
        v = np.asarray(values, float)
        if held:
            ax.step(t, v, where="post", color="tab:orange")
        else:
            ax.plot(t, v, color="tab:blue")
        ax.set_title(("input " if held else "") + name, fontsize=9)
        ax.set_xlabel("t [s]", fontsize=8)
        ax.grid(alpha=0.3)
    for ax in axes[len(shown) :]:
        ax.set_visible(False)
    return fig


def design(
    path: str | Path, values: Mapping[str, float], bounds: Mapping[str, Sequence[float | None]]
) -> Path:
    """Each design variable as a bar at (value - lb) / (ub - lb); red when at a bound."""
    names = list(values)
    fig = _figure(7.0, 0.45 * len(names) + 1.4)
    ax = fig.add_subplot()
    y = np.arange(len(names))
    for k, n in enumerate(names):
        lb, ub = bounds.get(n) or (None, None)
        v = float(values[n])
        finite = lb is not None and ub is not None and math.isfinite(lb) and math.isfinite(ub)
        if finite and ub > lb:
            x = (v - lb) / (ub - lb)
            at_bound = min(abs(x), abs(1 - x)) <= 1e-6
            ax.barh(k, x, color="tab:red" if at_bound else "tab:blue")
            note = f"{v:.4g} in [{lb:.4g}, {ub:.4g}]"
        else:
            x = 0.5
            ax.barh(k, x, color="lightgray", hatch="//")
            note = f"{v:.4g} (bounds {lb}, {ub})"
        ax.text(min(max(x, 0.0), 1.0) + 0.01, k, note, va="center", fontsize=8)
    ax.set_yticks(y, names)
    ax.invert_yaxis()
    ax.set_xlim(0, 1.45)
    ax.axvline(0, color="k", lw=0.8)
    ax.axvline(1, color="k", lw=0.8)
    ax.set_xticks([0, 0.5, 1], ["lower", "", "upper"])
    ax.set_title("design variables between their bounds")
    return save(fig, path)


def convergence(path: str | Path, iterates: Sequence[Iterate]) -> Path:
    """Objective and primal/dual infeasibility per iteration; dashed lines separate solves."""
    fig = _figure(7.5, 5.5)
    ax1, ax2 = fig.subplots(2, 1, sharex=True)
    k = np.arange(len(iterates))
    obj = np.array([it.objective for it in iterates], float)
    pr = np.array([it.inf_pr for it in iterates], float)
    du = np.array([it.inf_du for it in iterates], float)
    ax1.plot(k, obj, ".-", color="tab:blue")
    ax1.set_ylabel("objective")
    if obj.size and np.nanmin(obj) > 0 and np.nanmax(obj) > 100 * np.nanmin(obj):
        ax1.set_yscale("log")
    tiny = 1e-20
    ax2.semilogy(k, np.maximum(pr, tiny), ".-", label="inf_pr (primal)")
    ax2.semilogy(k, np.maximum(du, tiny), ".-", label="inf_du (dual)")
    ax2.set_ylabel("infeasibility")
    ax2.set_xlabel("iteration (all solves in order)")
    ax2.legend(fontsize=8)
    for i in range(1, len(iterates)):
        if iterates[i].solve != iterates[i - 1].solve:
            for ax in (ax1, ax2):
                ax.axvline(i - 0.5, color="gray", ls="--", lw=0.8)
    for ax in (ax1, ax2):
        ax.grid(alpha=0.3)
    ax1.set_title("IPOPT convergence")
    return save(fig, path)


# ---- spy plots ----------------------------------------------------------------------------------
def _merged(blocks: Sequence[tuple[str, int, int]]) -> list[tuple[str, int, int]]:
    """Consecutive blocks of the same name as one."""
    out: list[tuple[str, int, int]] = []
    for name, a, b in blocks:
        if b <= a:
            continue
        if out and out[-1][0] == name and out[-1][2] == a:
            out[-1] = (name, out[-1][1], b)
        else:
            out.append((name, a, b))
    return out


def _label_positions(mids: list[float], span: float, gap: float = 0.035) -> list[float]:
    """Block-label positions moved apart just enough not to overlap."""
    out: list[float] = []
    for m in mids:
        out.append(max(m, out[-1] + gap * span) if out else m)
    return out


def spy(
    path: str | Path,
    pattern: Pattern,
    row_blocks: Sequence[tuple[str, int, int]],
    col_blocks: Sequence[tuple[str, int, int]],
    title: str,
) -> Path:
    """The pattern as an image (one pixel per cell up to 1000 x 1000, binned beyond) with the
    block boundaries drawn and the blocks named on the axes; narrow blocks (design variables,
    a free final time, boundary and design constraints) are drawn wide, see `spy_figure`."""
    return save(spy_figure(pattern, row_blocks, col_blocks, title), path)


def _runs(idx: np.ndarray) -> list[tuple[int, int]]:
    """Contiguous runs [a, b] of sorted unique integers."""
    if idx.size == 0:
        return []
    cut = np.nonzero(np.diff(idx) > 1)[0]
    starts = np.r_[idx[0], idx[cut + 1]]
    ends = np.r_[idx[cut], idx[-1]]
    return list(zip(starts.tolist(), ends.tolist()))


def spy_figure(
    pattern: Pattern,
    row_blocks: Sequence[tuple[str, int, int]],
    col_blocks: Sequence[tuple[str, int, int]],
    title: str,
) -> Figure:
    """The figure of `spy`. A block narrower than NARROW of its axis (one design column beside
    thousands of states, a dense final-time column) would be a pixel wide or less, under the
    frame or a block boundary: its entries are drawn as thick orange marks instead, inside a
    margin kept free at the edges."""
    m, n = pattern.shape
    R, C = max(min(m, SPY_PIXELS), 1), max(min(n, SPY_PIXELS), 1)
    img = np.zeros(R * C, bool)
    if pattern.nnz:
        img[(pattern.rows * R // max(m, 1)) * C + pattern.cols * C // max(n, 1)] = True
    img = img.reshape(R, C)
    if R < m or C < n:  # binned: widen isolated entries by a pixel so that they stay visible
        img[1:] |= img[:-1].copy()
        img[:, 1:] |= img[:, :-1].copy()
    ratio = m / n if n else 1.0
    fig = _figure(8.5, min(max(8.5 * ratio, 3.5), 11.0))
    ax = fig.add_subplot()
    ax.imshow(
        img,
        cmap="Greys",
        interpolation="nearest",
        aspect="auto",
        extent=(0, n, m, 0),
        vmin=0,
        vmax=1,
    )
    rows, cols = _merged(row_blocks), _merged(col_blocks)
    for _, a, _ in rows[1:]:
        ax.axhline(a, color="tab:red", lw=0.6)
    for _, a, _ in cols[1:]:
        ax.axvline(a, color="tab:blue", lw=0.6)
    for _, a, b in cols:  # narrow column blocks: each column's entries as thick vertical marks
        if b - a < NARROW * n:
            for j in range(a, b):
                binned = np.unique(pattern.rows[pattern.cols == j] * R // max(m, 1))
                for r0, r1 in _runs(binned):
                    ax.vlines(j + 0.5, r0 * m / R, (r1 + 1) * m / R, colors=WIDE, lw=3, zorder=4)
    for _, a, b in rows:  # narrow row blocks likewise, horizontal
        if b - a < NARROW * m:
            for i in range(a, b):
                binned = np.unique(pattern.cols[pattern.rows == i] * C // max(n, 1))
                for c0, c1 in _runs(binned):
                    ax.hlines(i + 0.5, c0 * n / C, (c1 + 1) * n / C, colors=WIDE, lw=3, zorder=4)
    if rows:
        ax.set_yticks(
            _label_positions([(a + b) / 2 for _, a, b in rows], m), [r[0] for r in rows], fontsize=7
        )
    if cols:
        ax.set_xticks(
            _label_positions([(a + b) / 2 for _, a, b in cols], n),
            [c[0] for c in cols],
            fontsize=7,
            rotation=90,
        )
    ax.xaxis.tick_top()
    pad_x, pad_y = EDGE * n, EDGE * m  # the first and last columns and rows off the frame
    ax.set_xlim(-pad_x, n + pad_x)
    ax.set_ylim(m + pad_y, -pad_y)
    ax.set_title(f"{title}: {m} x {n}, nnz {pattern.nnz}", fontsize=10)
    return fig
