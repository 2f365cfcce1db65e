"""The active-suspension co-design problem (SPEC §2) assembled from the quarter-car physics.

Seven plant variables shared by two road scenarios (ramp, rough), the actuator force held over
`hold` samples, the nine plant constraints as design constraints, and the state constraints of
each road as path constraints whose limits depend on the plant.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import casadi as ca

from ..problem import Problem
from . import suspension as q

STATE_NAMES = ("xi1", "xi2", "xi3", "xi4")  # zus - z0, zus', zs - zus, zs'
STATE_SCALES = (0.01, 1.0, 0.05, 1.0)
XI3_LIMITS = {"ramp": ("rattle_space",), "rough": ("spring_linearity", "fatigue", "zimmerli")}
DAMPER_LIMITS = ("damper_pressure", "damper_velocity", "valve_lift")


@dataclass
class Road:
    """One road scenario: its kind (ramp or rough), speed, grade (ramp) and weight in J."""

    name: str
    kind: str
    speed: float
    weight: float
    grade: float = 0.25

    def velocity(self):
        if self.kind == "ramp":
            return lambda t: q.ramp_road_velocity(t, self.speed, self.grade)
        return lambda t: q.rough_road_velocity(t, self.speed)


@dataclass
class SuspensionConfig:
    """The thesis configuration by default: 1 s at 1000 Hz, u held over 10 samples."""

    tf: float = 1.0
    rate_hz: float = 1000.0
    hold: int = 10
    u_max: float = 2000.0
    roads: list[Road] = field(
        default_factory=lambda: [
            Road("ramp", "ramp", 10.0, 0.01),
            Road("rough", "rough", 20.0, 1.0),
        ]
    )
    plant_init: tuple[float, ...] | None = None
    constants: q.SuspensionConstants = field(default_factory=q.SuspensionConstants)


def build_problem(cfg: SuspensionConfig | None = None, name: str = "suspension") -> Problem:
    """The co-design Problem: plant group = the seven spring/damper variables, input u."""
    cfg = cfg or SuspensionConfig()
    c = cfg.constants
    p = Problem(name)
    xi = ca.vertcat(*[p.state(n, scale=s) for n, s in zip(STATE_NAMES, STATE_SCALES)])
    u = p.control("u", lb=-cfg.u_max, ub=cfg.u_max, init=0.0, hold=cfg.hold, unit="N")
    inits = cfg.plant_init or [None] * 7
    xp = ca.vertcat(
        *[
            p.design(n, group="plant", lb=lo, ub=hi, init=v0)
            for n, lo, hi, v0 in zip(q.PLANT_NAMES, q.PLANT_LOWER, q.PLANT_UPPER, inits)
        ]
    )
    z0dot = p.data("z0dot", unit="m/s")
    d = q.derived(xp, c)
    ks, cs = p.derived("ks", d["ks"], unit="N/m"), p.derived("cs", d["cs"], unit="N s/m")
    p.set_dynamics(dict(zip(STATE_NAMES, ca.vertsplit(q.dynamics(xi, u, z0dot, ks, cs, c)))))
    p.lagrange("ride", q.integrand(xi, u, z0dot, ks, cs, c))
    for gname, g in q.plant_constraints(xp, c).items():
        p.design_constraint(gname, g, ub=0.0, scale=1.0)
    bounds = {
        n: p.derived(n, b)
        for n, b in q.state_constraint_bounds(xp, c).items()
        if not isinstance(b, float)
    }
    bounds["damper_velocity"] = c.vmax
    kinds = {r.kind for r in cfg.roads}
    for kind, names in XI3_LIMITS.items():
        roads = [r.name for r in cfg.roads if r.kind == kind]
        if kind in kinds:
            for n in names:  # xi3 <= limit(xp), normalized by a typical stroke
                p.path_constraint(n, (xi[2] - bounds[n]) / 0.05, ub=0.0, scenarios=roads)
    for n in DAMPER_LIMITS:
        p.path_constraint(n, (xi[3] - xi[1]) / bounds[n], lb=-1.0, ub=1.0)
    N = int(round(cfg.tf * cfg.rate_hz))
    for r in cfg.roads:
        p.scenario(
            r.name,
            tf=cfg.tf,
            N=N,
            weight=r.weight,
            data={"z0dot": r.velocity()},
            initial=dict.fromkeys(STATE_NAMES, 0.0),
        )
    return p
