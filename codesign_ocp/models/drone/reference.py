"""Minimum-jerk position reference through waypoints reached at given times (SPEC §3.4).

Between consecutive waypoints the reference moves on the straight segment with the quintic
10τ³ - 15τ⁴ + 6τ⁵ (zero velocity and acceleration at every waypoint), and holds the end points
outside the time range. ``sample`` gives numpy arrays on a time grid (data of the NLP);
``expression`` the same reference as a CasADi expression of t (simulations).
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from .switching import Num


def _blend(tau):
    """Quintic s(τ) and its first two τ-derivatives."""
    return (
        tau**3 * (10 - 15 * tau + 6 * tau**2),
        30 * tau**2 * (1 - tau) ** 2,
        60 * tau * (1 - tau) * (1 - 2 * tau),
    )


@dataclass(frozen=True)
class MinJerkReference:
    """Waypoints (n x 3) reached at strictly increasing times (n,)."""

    times: tuple[float, ...]
    waypoints: tuple[tuple[float, float, float], ...]

    def __post_init__(self) -> None:
        t, w = np.asarray(self.times, float), np.asarray(self.waypoints, float)
        if t.ndim != 1 or t.size < 2:
            raise ValueError("times: at least two waypoint times are needed")
        if w.shape != (t.size, 3):
            raise ValueError(f"waypoints: expected shape ({t.size}, 3), got {w.shape}")
        if np.any(np.diff(t) <= 0):
            raise ValueError("times: waypoint times must increase strictly")

    @property
    def t0(self) -> float:
        return float(self.times[0])

    @property
    def tf(self) -> float:
        return float(self.times[-1])

    def sample(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Position, velocity, acceleration (each len(t) x 3) at the times t."""
        times, w = np.asarray(self.times, float), np.asarray(self.waypoints, float)
        t = np.clip(np.atleast_1d(np.asarray(t, float)), times[0], times[-1])
        k = np.clip(np.searchsorted(times, t, side="right") - 1, 0, times.size - 2)
        dt = (times[k + 1] - times[k])[:, None]
        s, ds, dds = _blend((t[:, None] - times[k][:, None]) / dt)
        d = w[k + 1] - w[k]
        return w[k] + s * d, ds * d / dt, dds * d / dt**2

    def expression(self, t: Num) -> tuple[Num, Num, Num]:
        """The same reference as CasADi expressions of t (piecewise, by if_else)."""
        times, w = np.asarray(self.times, float), np.asarray(self.waypoints, float)
        tc = ca.fmin(ca.fmax(t, times[0]), times[-1])
        out = None
        for k in range(times.size - 2, -1, -1):  # innermost branch: the last segment
            dt = times[k + 1] - times[k]
            s, ds, dds = _blend((tc - times[k]) / dt)
            d = ca.DM(w[k + 1] - w[k])
            seg = ca.vertcat(w[k] + s * d, ds * d / dt, dds * d / dt**2)
            out = seg if out is None else ca.if_else(tc < times[k + 1], seg, out)
        return out[0:3], out[3:6], out[6:9]


def check_reach(waypoints: np.ndarray, base: np.ndarray, tether_length: float) -> None:
    """Every waypoint within the total tether length of the base (the straight reference
    segments then stay within it too); ValueError names the waypoint at fault."""
    w = np.asarray(waypoints, float).reshape(-1, 3)
    dist = np.linalg.norm(w - np.asarray(base, float).ravel(), axis=1)
    for i, dd in enumerate(dist):
        if dd > tether_length:
            raise ValueError(
                f"waypoints[{i}]: {w[i].tolist()} is {dd:.2f} m from the base, beyond the "
                f"tether length {tether_length} m"
            )
