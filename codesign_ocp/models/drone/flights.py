"""Flights: one minimum-jerk reference per drone over a common horizon (SPEC §3.4, §4, §5).

A flight is what a drone scenario flies: the co-design flight (60 s) of the NLP and the long
validation flight (200 s) of each configuration. Every flight below is reconstructed [R]
(the thesis's figures are lost); the YAML files state them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .reference import MinJerkReference, check_reach


@dataclass(frozen=True)
class Flight:
    """References of drones 1..N over the same horizon, and the output step of simulations."""

    name: str
    references: tuple[MinJerkReference, ...]
    dt: float = 0.1

    def __post_init__(self) -> None:
        if not self.references:
            raise ValueError("references: at least one drone's reference is needed")
        t0, tf = self.references[0].t0, self.references[0].tf
        for k, r in enumerate(self.references[1:], start=2):
            if (r.t0, r.tf) != (t0, tf):
                raise ValueError(
                    f"drone{k}.times: the flight of drone {k} spans [{r.t0:g}, {r.tf:g}] s, "
                    f"drone 1's [{t0:g}, {tf:g}] s: every drone flies the same horizon"
                )
        if not self.dt > 0:
            raise ValueError(f"dt: must be positive, got {self.dt}")

    @property
    def reference(self) -> MinJerkReference:
        """Drone 1's reference (the single-drone configurations)."""
        return self.references[0]

    @property
    def n_drones(self) -> int:
        return len(self.references)

    @property
    def t0(self) -> float:
        return self.references[0].t0

    @property
    def tf(self) -> float:
        return self.references[0].tf

    @property
    def duration(self) -> float:
        return self.tf - self.t0

    def grid(self, dt: float | None = None) -> np.ndarray:
        """Output times from t0 to tf every `dt` (default: the flight's)."""
        step = self.dt if dt is None else dt
        n = max(1, int(round(self.duration / step)))
        return np.linspace(self.t0, self.tf, n + 1)

    def sample(self, t: np.ndarray) -> np.ndarray:
        """[Pref_k, Vref_k] of every drone at the times t: (len(t), 6 N)."""
        cols = []
        for r in self.references:
            p, v, _ = r.sample(np.asarray(t, float))
            cols += [p, v]
        return np.hstack(cols)

    def start(self) -> np.ndarray:
        """Each drone's first waypoint: (N, 3)."""
        return np.array([r.waypoints[0] for r in self.references], float)

    def check(self, base, ground_z: float | None, tether_length: float) -> None:
        """No waypoint below the ground; every waypoint of drone 1 within a tether length of
        the base, and drone k's reference within a tether length of drone k - 1's at every
        time (sampled every 0.1 s); ValueError naming the waypoint."""
        for k, r in enumerate(self.references, start=1):
            w = np.asarray(r.waypoints, float)
            prefix = "" if self.n_drones == 1 else f"drone{k}."
            if ground_z is not None:
                for i, p in enumerate(w):
                    if p[2] < ground_z:
                        raise ValueError(
                            f"{prefix}waypoints[{i}]: {p.tolist()} is below the ground "
                            f"(z = {ground_z:g} m)"
                        )
            if k == 1:
                try:
                    check_reach(w, np.asarray(base, float), tether_length)
                except ValueError as e:
                    raise ValueError(prefix + str(e)) from None
                continue
            t = self.grid(0.1)
            gap = np.linalg.norm(r.sample(t)[0] - self.references[k - 2].sample(t)[0], axis=1)
            if gap.max() > tether_length:
                j = int(np.argmax(gap))
                i = int(np.clip(np.searchsorted(r.times, t[j]), 0, len(r.times) - 1))
                raise ValueError(
                    f"{prefix}waypoints[{i}]: drone {k}'s reference is {gap[j]:.2f} m from "
                    f"drone {k - 1}'s at t = {t[j]:g} s, beyond the tether length "
                    f"{tether_length:g} m"
                )


def flight(name: str, times, *waypoints_per_drone, dt: float = 0.1) -> Flight:
    """A Flight from the waypoint times and each drone's waypoints."""
    t = tuple(float(v) for v in times)
    return Flight(
        name,
        tuple(
            MinJerkReference(t, tuple(tuple(map(float, p)) for p in w)) for w in waypoints_per_drone
        ),
        dt,
    )


_T60, _T200 = (0, 20, 40, 60), (0, 40, 80, 120, 160, 200)

#: SPEC §3.4: base station on the ground
GROUND_CODESIGN = flight("codesign", _T60, [(10, 0, 20), (25, 10, 35), (35, -5, 45), (15, 5, 25)])
GROUND_LONG = flight(
    "long",
    _T200,
    [(10, 0, 20), (30, 15, 45), (40, -10, 55), (20, 5, 30), (35, 0, 50), (15, 0, 20)],
)
#: SPEC §4: base station 30 m above the ground; the drone flies below it as well
ABOVE_CODESIGN = flight("codesign", _T60, [(10, 0, 20), (25, 10, 45), (35, -5, 10), (15, 5, 30)])
ABOVE_LONG = flight(
    "long",
    _T200,
    [(10, 0, 20), (30, 15, 50), (45, -10, 10), (20, 5, 40), (40, 0, 5), (15, 0, 25)],
)
#: SPEC §5: two drones, drone 2 tethered to drone 1
TWO_CODESIGN = flight(
    "codesign",
    _T60,
    [(20, 0, 20), (30, 10, 40), (40, -5, 50), (25, 5, 30)],
    [(-10, 5, 30), (-20, 20, 50), (-30, 10, 70), (-15, 25, 45)],
)
TWO_LONG = flight(
    "long",
    _T200,
    [(20, 0, 20), (35, 15, 45), (40, -10, 55), (25, 5, 10), (30, 0, 40), (20, 0, 20)],
    [(-10, 5, 30), (-25, 25, 60), (-30, 10, 80), (-15, 20, 40), (-20, 30, 70), (-10, 5, 30)],
)
#: a chain of three drones [R] (not in the thesis or SPEC: chosen for the N = 3 checks):
#: drones 1 and 2 as in §5, drone 3 beyond drone 2 (x < -30 m), 20-32 m from it, so that
#: tether 3 pulls drone 2 against tether 2's pull towards drone 1
THREE_CODESIGN = flight(
    "codesign",
    _T60,
    *(r.waypoints for r in TWO_CODESIGN.references),
    [(-35, 0, 35), (-50, 20, 60), (-50, 0, 75), (-35, 25, 50)],
)
THREE_LONG = flight(
    "long",
    _T200,
    *(r.waypoints for r in TWO_LONG.references),
    [(-35, 0, 35), (-55, 25, 70), (-50, 0, 85), (-35, 15, 45), (-40, 35, 80), (-35, 0, 35)],
)
