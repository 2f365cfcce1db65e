"""Figures of a chain of drones like the thesis's Fig. 1.11-1.12 and 5.4 (SPEC §5).

From `simulation.SimulationResult`s of an N-drone configuration: every drone's X, Y, Z against
its reference (one column per drone), the unwound length of every tether against the distance
of its drone from its anchor, every spring with the thresholds in use, the tension at both
ends of every tether, and the drones with their tethers in 3-D at several instants (and, as a
GIF, over the whole flight). Several results (e.g. initial and co-designed design) share the
time figures; the 3-D pictures show one result.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from ...report.plots import _figure, save
from .simulation import SimulationResult

COLORS = ("tab:blue", "tab:red", "tab:green", "tab:purple")
DRONE_COLORS = ("tab:orange", "tab:cyan", "tab:olive", "tab:pink", "tab:brown")


def _grid(fig, rows: int, cols: int):
    return np.atleast_2d(fig.subplots(rows, cols, sharex=True, squeeze=False))


def positions_figure(results: Mapping[str, SimulationResult], path: str | Path) -> Path:
    """Fig. 1.12: X, Y, Z of each drone (columns) against its reference."""
    items = list(results.items())
    n = items[0][1].loop.n_drones
    fig = _figure(4.0 * n + 1.0, 7.0)
    axes = _grid(fig, 3, n)
    for k in range(1, n + 1):
        for j, (label, res) in enumerate(items):
            for i in range(3):
                ax = axes[i, k - 1]
                if j == 0:
                    ax.plot(res.t, res.reference(k)[:, i], "k--", lw=1, label="reference")
                ax.plot(res.t, res.position(k)[:, i], color=COLORS[j % 4], label=label)
        axes[0, k - 1].set_title(f"drone {k}")
        axes[-1, k - 1].set_xlabel("t [s]")
    for i, c in enumerate("XYZ"):
        axes[i, 0].set_ylabel(f"{c} [m]")
    for ax in axes.ravel():
        ax.grid(alpha=0.3)
    axes[0, 0].legend(fontsize=8)
    fig.suptitle("each drone's position against its reference")
    return save(fig, path)


def anchor_positions(res: SimulationResult, k: int) -> np.ndarray:
    """Position of tether k's anchor along the flight: the base, or drone k - 1 (nt, 3)."""
    if k == 1:
        return np.tile(np.asarray(res.loop.params.base, float), (res.t.size, 1))
    return res.position(k - 1)


def tether_lengths_figure(results: Mapping[str, SimulationResult], path: str | Path) -> Path:
    """Unwound length lt of every tether against its drone's distance from the anchor."""
    items = list(results.items())
    n = items[0][1].loop.n_drones
    fig = _figure(8.0, 2.6 * n + 0.6)
    axes = _grid(fig, n, 1)[:, 0]
    for k, ax in enumerate(axes, start=1):
        for j, (label, res) in enumerate(items):
            dist = np.linalg.norm(res.position(k) - anchor_positions(res, k), axis=1)
            ax.plot(res.t, res.station_state("lt", k), color=COLORS[j % 4], label=f"{label}: lt")
            ax.plot(res.t, dist, ":", color=COLORS[j % 4], label=f"{label}: distance")
        where = "the base" if k == 1 else f"drone {k - 1}"
        ax.set_title(f"tether {k}: from {where} to drone {k}", fontsize=9)
        ax.set_ylabel("[m]")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    axes[-1].set_xlabel("t [s]")
    fig.suptitle("unwound tether length and the drone's distance from its anchor")
    return save(fig, path)


def springs_figure(results: Mapping[str, SimulationResult], path: str | Path) -> Path:
    """Spring compression xs of every station (columns) with XI(lt), XII(lt) and xsmax, one row
    per result."""
    items = list(results.items())
    n = items[0][1].loop.n_drones
    fig = _figure(4.0 * n + 1.0, 2.6 * len(items) + 0.6)
    axes = _grid(fig, len(items), n)
    for j, (label, res) in enumerate(items):
        for k in range(1, n + 1):
            ax = axes[j, k - 1]
            xI, xII = res.thresholds(k)
            ax.plot(res.t, res.station_state("xs", k), color=COLORS[j % 4], label="xs")
            ax.plot(res.t, xI, "--", color="gray", lw=0.9, label="XI(lt)")
            ax.plot(res.t, xII, "-.", color="gray", lw=0.9, label="XII(lt)")
            ax.axhline(res.station_design(k)[0], color="k", lw=0.8, label="xsmax")
            ax.axhline(0.0, color="k", lw=0.5)
            ax.set_title(f"{label}: station {k}", fontsize=9)
            ax.grid(alpha=0.3)
        axes[j, 0].set_ylabel("xs [m]")
    for ax in axes[-1]:
        ax.set_xlabel("t [s]")
    axes[0, 0].legend(fontsize=7, loc="upper right")
    fig.suptitle("spring compression of every station and the thresholds in use")
    return save(fig, path)


def end_tensions(res: SimulationResult, k: int) -> tuple[np.ndarray, np.ndarray]:
    """|force| of tether k on its anchor and on its drone along the flight [N]."""
    s = slice(3 * (k - 1), 3 * k)
    return (np.linalg.norm(res.signals["f_anchor"][:, s], axis=1),
            np.linalg.norm(res.signals["f_end"][:, s], axis=1))  # fmt: skip


def tensions_figure(results: Mapping[str, SimulationResult], path: str | Path) -> Path:
    """Tension at both ends of every tether (rows): at the anchor and at the drone."""
    items = list(results.items())
    n = items[0][1].loop.n_drones
    fig = _figure(8.0, 2.6 * n + 0.6)
    axes = _grid(fig, n, 1)[:, 0]
    for k, ax in enumerate(axes, start=1):
        for j, (label, res) in enumerate(items):
            fa, fe = end_tensions(res, k)
            ax.plot(res.t, fa, color=COLORS[j % 4], label=f"{label}: at the anchor")
            ax.plot(res.t, fe, ":", color=COLORS[j % 4], label=f"{label}: at drone {k}")
        where = "base" if k == 1 else f"station on drone {k - 1}"
        ax.set_title(f"tether {k} (anchor: {where})", fontsize=9)
        ax.set_ylabel("[N]")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    axes[-1].set_xlabel("t [s]")
    fig.suptitle("tension at both ends of every tether")
    return save(fig, path)


def tether_nodes(res: SimulationResult, k: int, i: int) -> np.ndarray:
    """3-D node positions of tether k at output i (3, nodes), anchor first: the lumped
    tether's node states, or the shape of the chain at rest from its unknowns."""
    loop = res.loop
    anchor, end = anchor_positions(res, k)[i], res.position(k)[i]
    d = end - anchor
    axis = np.r_[d[:2], 0.0] / max(np.hypot(d[0], d[1]), 1e-9)
    part = loop.tether
    if part.kind == "dynamic":
        xi = res.x[i, loop.blocks[f"tether{k}"]].reshape(-1, 4)
        px = np.r_[0.0, xi[:, 0], axis @ d]
        py = np.r_[0.0, xi[:, 2], d[2]]
    else:
        px, py = _chain_shape(res, k, i, part, axis @ d, d[2], anchor[2])
    return anchor[:, None] + axis[:, None] * px[None, :] + np.array([[0], [0], [1.0]]) * py


def _chain_shape(res, k, i, part, span, rise, anchor_z):
    """Planar node rows of the chain at rest (the NLP's tether) at output i."""
    import casadi as ca

    nz = part.n_unknowns
    s = res.loop.blocks[f"station{k}"].start
    L = res.x[i, s] + res.x[i, s + 2]
    height = anchor_z - (part.params.ground_z or 0.0)
    if nz:
        z = res.z[i, (k - 1) * nz : k * nz]
    else:  # inline: its Newton steps from the catenary start
        z = np.array(ca.evalf(part.inline_unknowns(span, rise, L, res.loop.switching))).ravel()
    _, c = part.residual(ca.DM(z), span, rise, L, height, res.loop.switching)
    return np.array(ca.evalf(c.x)).ravel(), np.array(ca.evalf(c.y)).ravel()


def _draw_chain(ax, res: SimulationResult, i: int, alpha: float = 1.0, label: bool = False):
    """Base, tethers and drones of one instant on a 3-D axis."""
    n = res.loop.n_drones
    for k in range(1, n + 1):
        p = tether_nodes(res, k, i)
        ax.plot(p[0], p[1], p[2], color="0.3", lw=1.0, alpha=alpha,
                label="tethers" if label and k == 1 else None)  # fmt: skip
        q = res.position(k)[i]
        ax.scatter(*q, color=DRONE_COLORS[(k - 1) % 5], s=25, alpha=alpha, depthshade=False,
                   label=f"drone {k}" if label else None)  # fmt: skip


def _chain_axes(fig, res: SimulationResult, position=(1, 1, 1)):
    ax = fig.add_subplot(*position, projection="3d")
    n = res.loop.n_drones
    pts = np.vstack([res.position(k) for k in range(1, n + 1)] +
                    [res.reference(k) for k in range(1, n + 1)] +
                    [np.asarray(res.loop.params.base, float)[None, :]])  # fmt: skip
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    ground = res.loop.params.tether.ground_z
    if ground is not None:
        lo[2] = min(lo[2], ground)
    pad = 0.05 * (hi - lo).max()
    ax.set_xlim(lo[0] - pad, hi[0] + pad)
    ax.set_ylim(lo[1] - pad, hi[1] + pad)
    ax.set_zlim(lo[2], hi[2] + pad)
    ax.set_box_aspect(np.maximum(hi - lo + 2 * pad, 1.0))
    if ground is not None:
        gx, gy = np.meshgrid(ax.get_xlim(), ax.get_ylim())
        ax.plot_surface(gx, gy, np.full_like(gx, ground), color="0.85", alpha=0.3)
    b = res.loop.params.base
    ax.scatter(*b, marker="s", color="k", s=30, label="base station", depthshade=False)
    if b[2] > (ground or 0.0):
        ax.plot([b[0], b[0]], [b[1], b[1]], [ground or 0.0, b[2]], color="k", lw=2)
    for k in range(1, n + 1):
        r = res.reference(k)
        ax.plot(r[:, 0], r[:, 1], r[:, 2], "--", color=DRONE_COLORS[(k - 1) % 5], lw=0.7)
    ax.set_xlabel("X [m]")
    ax.set_ylabel("Y [m]")
    ax.set_zlabel("Z [m]")
    return ax


def snapshot_times(res: SimulationResult, count: int = 6) -> np.ndarray:
    """Output indices of `count` instants spread over the flight (first and last included)."""
    return np.unique(np.linspace(0, res.t.size - 1, count).round().astype(int))


def chain_3d_figure(
    res: SimulationResult, path: str | Path, instants: Sequence[int] | None = None,
    title: str = "",
) -> Path:  # fmt: skip
    """Fig. 1.11: the drones and their tethers at several instants (one panel each), the
    references dashed, the base on its structure, the ground shaded."""
    idx = list(snapshot_times(res) if instants is None else instants)
    cols = min(3, len(idx))
    rows = int(np.ceil(len(idx) / cols))
    fig = _figure(4.6 * cols, 4.2 * rows)
    for j, i in enumerate(idx):
        ax = _chain_axes(fig, res, (rows, cols, j + 1))
        _draw_chain(ax, res, i, label=j == 0)
        ax.set_title(f"t = {res.t[i]:.0f} s", fontsize=9)
        if j == 0:
            ax.legend(fontsize=7, loc="upper left")
    fig.suptitle(title or "drones and tethers at several instants (references dashed)")
    return save(fig, path)


def chain_animation(res: SimulationResult, path: str | Path, frames: int = 60, fps: int = 8):
    """The flight as a GIF (Pillow, matplotlib's own dependency): `frames` instants."""
    from matplotlib.animation import FuncAnimation, PillowWriter

    from ...atomic import write_bytes

    idx = snapshot_times(res, frames)
    fig = _figure(6.0, 5.0)
    fig.set_layout_engine("none")
    ax = _chain_axes(fig, res)
    lines = [ax.plot([], [], [], color="0.3", lw=1.0)[0] for _ in range(res.loop.n_drones)]
    dots = [ax.plot([], [], [], "o", color=DRONE_COLORS[k % 5], ms=5)[0]
            for k in range(res.loop.n_drones)]  # fmt: skip
    title = ax.set_title("")

    def draw(i):
        for k, (ln, dot) in enumerate(zip(lines, dots), start=1):
            p = tether_nodes(res, k, i)
            ln.set_data_3d(p[0], p[1], p[2])
            q = res.position(k)[i]
            dot.set_data_3d([q[0]], [q[1]], [q[2]])
        title.set_text(f"t = {res.t[i]:.1f} s")
        return [*lines, *dots, title]

    anim = FuncAnimation(fig, draw, frames=idx, blit=False)
    path = Path(path)
    tmp = path.with_suffix(".tmp.gif")
    anim.save(tmp, writer=PillowWriter(fps=fps), dpi=80)
    write_bytes(path, tmp.read_bytes())
    tmp.unlink()
    return path


def chain_figures(
    results: Mapping[str, SimulationResult], folder: str | Path, prefix: str = "",
    animation: bool = False,
) -> list[Path]:  # fmt: skip
    """The chain figures of the labelled results in `folder`: positions, tether lengths,
    springs, tensions, and the 3-D instants of the last result (and its GIF if `animation`)."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    last_label, last = list(results.items())[-1]
    out = [
        positions_figure(results, folder / f"{prefix}chain_positions.png"),
        tether_lengths_figure(results, folder / f"{prefix}chain_tether_lengths.png"),
        springs_figure(results, folder / f"{prefix}chain_springs.png"),
        tensions_figure(results, folder / f"{prefix}chain_tensions.png"),
        chain_3d_figure(last, folder / f"{prefix}chain_3d.png",
                        title=f"{last_label}: drones and tethers at several instants"),
    ]  # fmt: skip
    if animation:
        out.append(chain_animation(last, folder / f"{prefix}chain.gif"))
    return out
