"""Control parameterizations: the NLP values of one control in a scenario, and its value at any
point of the grid as a fixed linear combination of them.

- ``constant``: one value per block of ``hold`` intervals, held (piecewise constant);
- ``linear``: values at the grid points, linear inside each interval (continuous);
- ``node``: values at the scheme's control nodes of every interval (`Transcription.
  control_taus`), the interpolating polynomial inside; nodes at both ends of an interval
  (Hermite–Simpson: 0, 1/2, 1) are shared with the neighbours, so the control is continuous;
  Radau's and Legendre's nodes are the collocation points (degree d - 1 inside each interval).

At a grid point (path constraints, boundary terms) a constant control takes the value of the
interval that starts there (the last interval's at tf); a node control the value at the node on
the grid point if there is one (the interval ending there first), else the polynomial of the
interval starting there (of the last interval at tf) extrapolated to it.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

#: parameterizations by name
KINDS = ("constant", "linear", "node")

Weights = tuple[tuple[int, float], ...]


def lagrange_weights(nodes: np.ndarray, tau: float) -> np.ndarray:
    """Values at tau of the Lagrange basis polynomials on `nodes`."""
    out = np.ones(len(nodes))
    for j in range(len(nodes)):
        for r in range(len(nodes)):
            if r != j:
                out[j] *= (tau - nodes[r]) / (nodes[j] - nodes[r])
    return out


def lagrange_derivative_weights(nodes: np.ndarray, tau: float) -> np.ndarray:
    """Derivatives (per unit tau) at tau of the Lagrange basis polynomials on `nodes`."""
    n = len(nodes)
    out = np.zeros(n)
    for j in range(n):
        for m in range(n):
            if m == j:
                continue
            term = 1.0 / (nodes[j] - nodes[m])
            for r in range(n):
                if r not in (j, m):
                    term *= (tau - nodes[r]) / (nodes[j] - nodes[r])
            out[j] += term
    return out


@functools.lru_cache(maxsize=1024)
def _node_weights(nodes: tuple[float, ...], tau: float) -> tuple[tuple[int, float], ...]:
    """(node, weight) pairs of the value at tau in one interval: the node itself when tau is
    one, else the interpolating polynomial's nonzero weights (the transcription asks for the
    same few tau in every interval: computed once each)."""
    for m, node in enumerate(nodes):
        if abs(node - tau) <= 1e-12:
            return ((m, 1.0),)
    w = lagrange_weights(np.asarray(nodes), tau)
    return tuple((m, float(c)) for m, c in enumerate(w) if abs(c) > 1e-15)


@functools.lru_cache(maxsize=64)
def _node_rates(nodes: tuple[float, ...]) -> tuple[tuple[float, ...], ...]:
    """Per node, the derivative weights of the interpolating polynomial there."""
    arr = np.asarray(nodes)
    return tuple(tuple(float(c) for c in lagrange_derivative_weights(arr, t)) for t in nodes)


@dataclass(frozen=True)
class ControlGrid:
    """Where one control's NLP values sit on a scenario's grid of N intervals."""

    kind: str
    N: int
    hold: int = 1
    nodes: tuple[float, ...] = ()  # relative times inside an interval (linear, node)

    @functools.cached_property
    def shared(self) -> bool:
        """Node values at both interval ends are shared with the neighbouring intervals."""
        return len(self.nodes) > 1 and self.nodes[0] == 0.0 and self.nodes[-1] == 1.0

    @functools.cached_property
    def per_interval(self) -> int:
        """Values per interval (the shared end node counted once)."""
        return len(self.nodes) - 1 if self.shared else len(self.nodes)

    @property
    def size(self) -> int:
        """Number of NLP values."""
        if self.kind == "constant":
            return math.ceil(self.N / self.hold)
        return self.N * self.per_interval + (1 if self.shared else 0)

    def value_index(self, k: int, m: int) -> int:
        """Index of node m of interval k."""
        return k * self.per_interval + m

    def value_times(self, cum: np.ndarray) -> np.ndarray:
        """Where each value sits, as fractions of the horizon (cum: the grid, N + 1)."""
        if self.kind == "constant":
            return cum[np.arange(self.size) * self.hold]
        h = np.diff(cum)
        t = np.zeros(self.size)
        for k in range(self.N):
            for m, tau in enumerate(self.nodes):
                t[self.value_index(k, m)] = cum[k] + h[k] * tau
        return t

    def at(self, k: int, tau: float) -> Weights:
        """The value inside interval k at relative time tau, as (index, weight) pairs."""
        if self.kind == "constant":
            return ((k // self.hold, 1.0),)
        first = self.value_index(k, 0)
        return tuple((first + m, c) for m, c in _node_weights(self.nodes, float(tau)))

    def at_grid(self, g: int) -> Weights:
        """The value at grid point g (see the module docstring for which side)."""
        if self.kind == "constant":
            return self.at(min(g, self.N - 1), 0.0)
        if g >= 1 and self.nodes[-1] == 1.0:
            return self.at(g - 1, 1.0)
        return self.at(g, 0.0) if g < self.N else self.at(self.N - 1, 1.0)

    def rate(self, k: int) -> list[Weights]:
        """du/dtau (per unit relative time) at each node of interval k, as weights."""
        first = self.value_index(k, 0)
        return [tuple((first + j, c) for j, c in enumerate(w)) for w in _node_rates(self.nodes)]


def weights_matrix(weights: list[Weights], size: int):
    """The weights as a sparse matrix (len(weights) x size): values at the points = M @ values."""
    import scipy.sparse as sp

    rows = [r for r, w in enumerate(weights) for _ in w]
    cols = [i for w in weights for i, _ in w]
    vals = [v for w in weights for _, v in w]
    return sp.csr_matrix((vals, (rows, cols)), shape=(len(weights), size))


@dataclass(frozen=True)
class ControlProfile:
    """One control over a scenario as the NLP parameterizes it (grid, parameterization,
    values): its value at any time, exactly, for re-simulation, plots and guesses."""

    grid: np.ndarray  # the N + 1 grid times
    control: ControlGrid
    values: np.ndarray

    @property
    def degree(self) -> int:
        """Polynomial degree inside an interval."""
        return 0 if self.control.kind == "constant" else len(self.control.nodes) - 1

    def on_interval(self, k: int, s: np.ndarray) -> np.ndarray:
        """Values at relative times s of interval k (its own polynomial, ends included)."""
        s = np.atleast_1d(np.asarray(s, float))
        return weights_matrix([self.control.at(k, float(x)) for x in s], self.control.size) @ (
            self.values
        )

    def __call__(self, t: np.ndarray) -> np.ndarray:
        """Values at times t: at a grid point the value the NLP sees there (path constraints),
        elsewhere the polynomial of the interval holding t."""
        t = np.asarray(t, float)
        flat = np.atleast_1d(t).ravel()
        grid, N = self.grid, self.control.N
        k = np.clip(np.searchsorted(grid, flat, side="right") - 1, 0, N - 1)
        h = grid[k + 1] - grid[k]
        s = (flat - grid[k]) / h
        tol = 1e-12 * max(1.0, abs(grid[-1]))
        ws = []
        for x, kk, ss in zip(flat, k, s):
            g = int(np.searchsorted(grid, x - tol))
            on_grid = g <= N and abs(grid[g] - x) <= tol
            ws.append(self.control.at_grid(g) if on_grid else self.control.at(int(kk), float(ss)))
        out = weights_matrix(ws, self.control.size) @ self.values
        return out.reshape(t.shape) if t.ndim else float(out[0])
