"""The distinct points of a scenario's grid where the model is evaluated, for point-wise
variables (algebraic variables) and their equations.

A scheme evaluates the dynamics and integrands at `data_taus` of every interval; path
constraints and boundary terms read the grid points (and the interior points if asked). Two of
these needed points are one column when they lie at the same time and see the same controls:
then the algebraic value there is one NLP variable with one equation, never two variables tied
by an extra equation. Without controls (or with continuous ones) a grid point shared by two
intervals is one column; with a control held constant per interval the two sides of a grid point
see different control values and are two columns (the algebraic value jumps with the control).

Columns per scenario without controls: trapezoidal N + 1, Hermite–Simpson 2N + 1, Radau
N·d + 1 (its last collocation point is the next grid point: one column; plus the initial
point), Legendre N·d + N + 1 (its grid points are not collocation points).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .base import Transcription
from .controls import ControlGrid, Weights


def _time_key(k: int, tau: float) -> tuple:
    if tau <= 1e-14:
        return ("g", k)
    if tau >= 1 - 1e-14:
        return ("g", k + 1)
    return ("i", k, round(float(tau), 12))


@dataclass(frozen=True)
class PointLayout:
    """Columns of point-wise variables in one scenario, and where each needed point reads."""

    n: int
    #: relative position of each column: (interval, tau); a grid point g is (g, 0) (N: (N-1, 1))
    interval: np.ndarray
    tau: np.ndarray
    eval_cols: np.ndarray  # (N, len(data_taus))
    grid_cols: np.ndarray  # (N + 1,)
    interior_cols: np.ndarray  # (N, n_interior), only where path constraints read them
    state_index: np.ndarray  # (n,) column of [grid states | interior states, interval-major]
    data_index: np.ndarray  # (n,) column of the scenario's data samples (nlp._data_times)
    #: per control, the weights of its values at each column
    control_weights: tuple[tuple[Weights, ...], ...]

    def times(self, grid: np.ndarray) -> np.ndarray:
        """Times of the columns on a grid of N + 1 points."""
        h = np.diff(grid)
        return grid[self.interval] + h[self.interval] * self.tau


def point_layout(
    tr: Transcription,
    N: int,
    controls: Sequence[ControlGrid],
    with_interior: bool,
) -> PointLayout:
    """The distinct columns of a scenario's needed points (see the module docstring)."""
    taus, itaus = np.asarray(tr.data_taus, float), np.asarray(tr.interior_taus, float)
    nt, nc = len(taus), len(itaus)
    itau_list = itaus.tolist()
    n_eval = nt * N
    keys: dict[tuple, int] = {}
    interval, tau_of, state_index, data_index, weights = [], [], [], [], []

    def column(k: int, tau: float, data_col: int, w: tuple[Weights, ...]) -> int:
        tk = _time_key(k, tau)
        key = (tk, w)
        if key not in keys:
            keys[key] = len(keys)
            interval.append(k)
            tau_of.append(float(tau))
            if tk[0] == "g":
                state_index.append(tk[1])
            else:
                j = next(i for i, t in enumerate(itau_list) if abs(t - tau) <= 1e-12)
                state_index.append(N + 1 + k * nc + j)
            data_index.append(data_col)
            weights.append(w)
        return keys[key]

    eval_cols = np.zeros((N, nt), int)
    grid_cols = np.zeros(N + 1, int)
    interior_cols = np.zeros((N, nc if with_interior else 0), int)
    for k in range(N):
        grid_cols[k] = column(k, 0.0, n_eval + k, tuple(c.at_grid(k) for c in controls))
        for j, tau in enumerate(taus):
            eval_cols[k, j] = column(k, tau, k * nt + j, tuple(c.at(k, tau) for c in controls))
        if with_interior:
            for j, tau in enumerate(itaus):
                interior_cols[k, j] = column(
                    k, tau, n_eval + N + 1 + k * nc + j, tuple(c.at(k, tau) for c in controls)
                )
    grid_cols[N] = column(N - 1, 1.0, n_eval + N, tuple(c.at_grid(N) for c in controls))
    by_control = tuple(tuple(w[i] for w in weights) for i in range(len(controls)))
    return PointLayout(
        n=len(keys),
        interval=np.array(interval, int),
        tau=np.array(tau_of, float),
        eval_cols=eval_cols,
        grid_cols=grid_cols,
        interior_cols=interior_cols,
        state_index=np.array(state_index, int),
        data_index=np.array(data_index, int),
        control_weights=by_control,
    )
