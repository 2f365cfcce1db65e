"""The active-suspension co-design problem (SPEC §2) assembled from the quarter-car physics.

Seven plant variables shared by two road scenarios (ramp, rough), the actuator force held over
`hold` samples, the nine plant constraints as design constraints, and the state constraints of
each road as path constraints whose limits depend on the plant. Registered as the model component
`suspension` (`model: suspension` in a problem file, see `build_from_config`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any

import casadi as ca

from ..errors import ProblemError
from ..problem import Problem
from . import registry
from . import suspension as q

STATE_NAMES = ("xi1", "xi2", "xi3", "xi4")  # zus - z0, zus', zs - zus, zs'
STATE_SCALES = (0.01, 1.0, 0.05, 1.0)
STATE_UNITS = ("m", "m/s", "m", "m/s")
PLANT_UNITS = ("m", "m", "m", "", "m", "m", "m")
#: units of the state-constraint limits (ξ3 bounds in m, damper-velocity limits in m/s)
LIMIT_UNITS = {
    "rattle_space": "m",
    "spring_linearity": "m",
    "fatigue": "m",
    "zimmerli": "m",
    "damper_pressure": "m/s",
    "damper_velocity": "m/s",
    "valve_lift": "m/s",
}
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
        """The road's vertical velocity as a function of time."""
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
    xi = ca.vertcat(
        *[p.state(n, scale=s, unit=un) for n, s, un in zip(STATE_NAMES, STATE_SCALES, STATE_UNITS)]
    )
    u = p.control("u", lb=-cfg.u_max, ub=cfg.u_max, init=0.0, hold=cfg.hold, unit="N")
    inits = cfg.plant_init or [None] * 7
    xp = ca.vertcat(
        *[
            p.design(n, group="plant", lb=lo, ub=hi, init=v0, unit=un)
            for n, lo, hi, v0, un in zip(
                q.PLANT_NAMES, q.PLANT_LOWER, q.PLANT_UPPER, inits, PLANT_UNITS
            )
        ]
    )
    z0dot = p.data("z0dot", unit="m/s")
    d = q.derived(xp, c)
    ks, cs = p.derived("ks", d["ks"], unit="N/m"), p.derived("cs", d["cs"], unit="N s/m")
    p.set_dynamics(dict(zip(STATE_NAMES, ca.vertsplit(q.dynamics(xi, u, z0dot, ks, cs, c)))))
    p.lagrange("ride", q.integrand(xi, u, z0dot, ks, cs, c))
    for gname, g in q.plant_constraints(xp, c, d).items():
        p.design_constraint(gname, g, ub=0.0, scale=1.0)
    bounds = {
        n: p.derived(n, b, unit=LIMIT_UNITS[n])
        for n, b in q.state_constraint_bounds(xp, c, d).items()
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


# ---- the YAML model component ------------------------------------------------------------------
#: scalar settings of SuspensionConfig that a problem file gives under `parameters:`
CONFIG_PARAMETERS = ("tf", "rate_hz", "hold", "u_max")
#: keys of a road under `model.options.roads`
ROAD_KEYS = ("name", "kind", "speed", "weight", "grade")
#: keys of `model.options` read by other tools, not by the builder (e.g. `codesign compare`)
PASSIVE_OPTIONS = ("published",)


def _number(where: str, value: Any, positive: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ProblemError(f"{where}: expected a finite number, got {value!r}")
    if positive and value <= 0:
        raise ProblemError(f"{where}: must be positive, got {value!r}")
    return float(value)


def _road(i: int, spec: Any) -> Road:
    where = f"options.roads.{i}"
    if not isinstance(spec, dict):
        raise ProblemError(f"{where}: expected a mapping with {', '.join(ROAD_KEYS)}")
    unknown = sorted(set(spec) - set(ROAD_KEYS))
    if unknown:
        raise ProblemError(f"{where}: unknown key {unknown[0]!r} (known: {', '.join(ROAD_KEYS)})")
    kind = spec.get("kind")
    if kind not in ("ramp", "rough"):
        raise ProblemError(f"{where}.kind: expected 'ramp' or 'rough', got {kind!r}")
    name = spec.get("name", kind)
    if not isinstance(name, str) or not name.isidentifier():
        raise ProblemError(f"{where}.name: {name!r} is not an identifier")
    default_speed = 10.0 if kind == "ramp" else 20.0
    return Road(
        name,
        kind,
        _number(f"{where}.speed", spec.get("speed", default_speed), positive=True),
        _number(f"{where}.weight", spec.get("weight", 1.0)),
        _number(f"{where}.grade", spec.get("grade", 0.25)),
    )


def config_from_file(config: dict[str, Any]) -> SuspensionConfig:
    """A SuspensionConfig from a resolved problem file.

    `parameters:` holds numbers: tf, rate_hz, hold, u_max and any SuspensionConstants field (ms,
    kt, r1, ...); `model.options.roads` lists the roads (name, kind ramp|rough, speed, weight,
    grade) and `model.options.plant_init` the initial plant guess by name.
    """
    params = dict(config.get("parameters") or {})
    options = dict((config.get("model") or {}).get("options") or {})
    consts = {f.name for f in fields(q.SuspensionConstants)}
    unknown = sorted(set(params) - set(CONFIG_PARAMETERS) - consts)
    if unknown:
        raise ProblemError(
            f"parameters: {unknown[0]!r} is not a setting of the suspension model "
            f"(settings: {', '.join(CONFIG_PARAMETERS)}; constants: {', '.join(sorted(consts))})"
        )
    cfg = SuspensionConfig()
    kw: dict[str, Any] = {}
    for n in ("tf", "rate_hz", "u_max"):
        if n in params:
            kw[n] = _number(f"parameters.{n}", params[n], positive=True)
    if "hold" in params:
        hold = params["hold"]
        if isinstance(hold, bool) or int(hold) != hold or hold < 1:
            raise ProblemError(f"parameters.hold: expected a positive integer, got {hold!r}")
        kw["hold"] = int(hold)
    n_float = kw.get("tf", cfg.tf) * kw.get("rate_hz", cfg.rate_hz)
    if abs(n_float - round(n_float)) > 1e-9 * max(1.0, n_float):
        raise ProblemError(f"parameters: tf * rate_hz = {n_float:g} is not a whole number")
    kw["constants"] = replace(
        q.SuspensionConstants(),
        **{n: _number(f"parameters.{n}", v) for n, v in params.items() if n in consts},
    )
    known = {"roads", "plant_init", *PASSIVE_OPTIONS}
    unknown = sorted(set(options) - known)
    if unknown:
        raise ProblemError(f"options: unknown key {unknown[0]!r} (known: {', '.join(known)})")
    if "roads" in options:
        roads = options["roads"]
        if not isinstance(roads, list) or not roads:
            raise ProblemError("options.roads: expected a non-empty list of roads")
        kw["roads"] = [_road(i, r) for i, r in enumerate(roads)]
        names = [r.name for r in kw["roads"]]
        if len(set(names)) != len(names):
            raise ProblemError(f"options.roads: road names repeat: {names}")
    x_road = q.rough_road_profile()[0]
    tf = kw.get("tf", cfg.tf)
    for i, r in enumerate(kw.get("roads", cfg.roads)):
        if r.kind == "rough" and r.speed * tf > x_road[-1] - x_road[0]:
            raise ProblemError(
                f"options.roads.{i}: {r.speed:g} m/s for {tf:g} s drives "
                f"{r.speed * tf:g} m, the rough road profile is {x_road[-1] - x_road[0]:g} m long"
            )
    if "plant_init" in options:
        init = options["plant_init"]
        if not isinstance(init, dict) or set(init) - set(q.PLANT_NAMES):
            raise ProblemError(
                f"options.plant_init: expected values by name among {', '.join(q.PLANT_NAMES)}"
            )
        mids = [(lo + hi) / 2 for lo, hi in zip(q.PLANT_LOWER, q.PLANT_UPPER)]
        kw["plant_init"] = tuple(
            _number(f"options.plant_init.{n}", init.get(n, m)) for n, m in zip(q.PLANT_NAMES, mids)
        )
    return replace(cfg, **kw)


def build_from_config(config: dict[str, Any], spec_path: Path) -> Problem:
    """The model component `suspension`: `build_problem` with the file's settings."""
    return build_problem(config_from_file(config), name=str(config.get("name") or "suspension"))


registry.register(
    "suspension", build_from_config, "quarter-car active suspension, spring and damper geometry"
)
