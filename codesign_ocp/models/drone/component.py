"""YAML component ``model: tethered_drone`` (SPEC §3): every constant visible in the file.

``model.options`` (all optional; the defaults are SPEC §3, [R] = reconstructed):

- ``mode``: ``codesign`` (default) builds the co-design NLP Problem over the co-design flight;
  ``validation`` builds the validation model (dynamic lumped tether with
  ``validation.segments`` segments, exact switching law) over the validation flight, which is
  what ``codesign simulate`` integrates.
- ``configuration``: ``base`` (position of the base station, [0, 0, 0]), ``drones`` (the number
  N of drones in the chain, 1), ``station_mass`` (of a station riding on a drone, SPEC §5).
- ``nlp``: ``tether`` (quasi_static | dynamic), ``segments``, ``N``, ``sharpness``, ``stops``,
  ``per_station`` (one design per station instead of one shared design), ``clearance_margin``
  (the NLP keeps this much more ground clearance than the limit, 0.5 m), ``unwound_margin``
  (the NLP keeps this much tether on each drum, 0 m), ``search_segments``
  (of the single-shooting search's chain, 10), ``search_ftol`` (SLSQP's tolerance there, 1e-5),
  ``search_rtol`` (CVODES' relative tolerance there, 1e-6), ``search_jit`` (its simulations
  compiled by gcc, true),
  ``flights`` (the flights co-designed over as scenarios sharing the design: a list of names,
  each mean cost weighted 1, or a mapping name: weight; ``[codesign]``), ``long_N`` (grid
  intervals over the long flight when the NLP flies it; default: the co-design flight's step).
- ``validation``: ``segments`` (51), ``N`` (output intervals of the simulation), ``flight``
  (the flight of ``mode: validation``: ``long`` or ``codesign``).
- ``quad``, ``tether``, ``station``, ``controller``, ``weights``: the physical constants, by the
  field names of QuadParams, TetherParams, StationParams, ControllerSpec, CostWeights.
- ``initial_design``: xsmax, r, KINT, KPROP, XI, XII.
- ``flights``: ``codesign`` and ``long``, each ``{times: [...], waypoints: [[x,y,z],...]}`` for
  one drone, or ``{times: [...], drones: [{waypoints: ...}, {times: ..., waypoints: ...}]}``.

Faults are ProblemErrors naming the key (``model.options.station.m0: must be positive``), which
the loader reports as one line with the file's line number (exit code 2).
"""

from __future__ import annotations

from dataclasses import fields
from pathlib import Path
from typing import Any

import numpy as np

from ...errors import ProblemError
from ...problem import Problem
from ...strategies import continuation as _continuation  # noqa: F401  (registers the strategy)
from .. import registry
from .controller import ControllerSpec
from .flights import (
    GROUND_CODESIGN,
    GROUND_LONG,
    TWO_CODESIGN,
    TWO_LONG,
    Flight,
)
from .problem import DroneProblemConfig, build_problem, build_validation_problem
from .quadcopter import QuadParams
from .reference import MinJerkReference
from .station import StationDesign, StationParams
from .system import CostWeights, SystemParams
from .tether import TetherParams

#: the flights a configuration of N drones flies unless the file gives its own
DEFAULT_FLIGHTS = {1: (GROUND_CODESIGN, GROUND_LONG), 2: (TWO_CODESIGN, TWO_LONG)}

NAME = "tethered_drone"
_TOP = {
    "mode", "configuration", "nlp", "validation", "quad", "tether", "station", "controller",
    "weights", "initial_design", "flights",
}  # fmt: skip
_NLP = {
    "tether", "segments", "N", "sharpness", "stops", "per_station", "clearance_margin",
    "search_segments", "search_ftol", "search_rtol", "search_jit", "pulley_inertia",
    "unwound_margin", "flights", "long_N",
}  # fmt: skip
_VAL = {"segments", "N", "flight"}
_CONF = {"base", "drones", "station_mass"}


def _drone_key(msg: str) -> str:
    """A Flight's message "drone2.waypoints...: ..." as the YAML key "drones[1].waypoints..."."""
    if not msg.startswith("drone"):
        return msg
    k = int(msg[5 : msg.index(".")])
    return f"drones[{k - 1}]" + msg[msg.index(".") :]


def _keys(where: str, given: dict, allowed: set[str]) -> None:
    if not isinstance(given, dict):
        raise ProblemError(f"{where}: must be a mapping, got {given!r}")
    for k in given:
        if k not in allowed:
            raise ProblemError(f"{where}.{k}: unknown key (allowed: {', '.join(sorted(allowed))})")


def _dataclass(where: str, cls, given: dict | None, convert: dict | None = None):
    given = dict(given or {})
    _keys(where, given, {f.name for f in fields(cls)} | set(convert or {}))
    for k, fn in (convert or {}).items():
        if k in given:
            name, value = fn(given.pop(k))
            given[name] = value
    for f in fields(cls):
        v = given.get(f.name)
        if isinstance(v, list):
            given[f.name] = tuple(v)
        if isinstance(v, bool) and f.type not in ("bool",):
            pass
        if isinstance(v, int) and not isinstance(v, bool) and f.type == "float":
            given[f.name] = float(v)
    try:
        return cls(**given)
    except (ValueError, TypeError) as e:
        raise ProblemError(f"{where}.{e}") from None


def _flight(where: str, spec: dict | None, default: Flight, name: str, n_drones: int) -> Flight:
    if spec is None:
        if default.n_drones != n_drones:
            raise ProblemError(
                f"{where}: needed for {n_drones} drones (the default has {default.n_drones})"
            )
        return default
    _keys(where, spec, {"times", "waypoints", "drones", "dt"})
    times = spec.get("times", default.reference.times)
    if "drones" in spec:
        if "waypoints" in spec:
            raise ProblemError(f"{where}.waypoints: give the waypoints under `drones` only")
        drones = spec["drones"]
        if not isinstance(drones, list) or len(drones) != n_drones:
            raise ProblemError(f"{where}.drones: a list of {n_drones} drone flights is needed")
        per = []
        for k, dk in enumerate(drones, start=1):
            _keys(f"{where}.drones[{k - 1}]", dk, {"times", "waypoints"})
            if "waypoints" not in dk:
                raise ProblemError(f"{where}.drones[{k - 1}].waypoints: missing")
            per.append((dk.get("times", times), dk["waypoints"], f"{where}.drones[{k - 1}]"))
    else:
        if n_drones != 1:
            raise ProblemError(f"{where}.drones: {n_drones} drones need one flight each")
        per = [(times, spec.get("waypoints", default.reference.waypoints), where)]
    refs = []
    for t, w, at in per:
        try:
            refs.append(
                MinJerkReference(
                    tuple(float(v) for v in t), tuple(tuple(float(c) for c in p) for p in w)
                )
            )
        except (ValueError, TypeError) as e:
            raise ProblemError(f"{at}.{e}") from None
    try:
        return Flight(name, tuple(refs), float(spec.get("dt", default.dt)))
    except ValueError as e:
        raise ProblemError(f"{where}.{_drone_key(str(e))}") from None


def parse_options(options: dict | None) -> tuple[str, DroneProblemConfig, dict]:
    """(mode, NLP configuration, validation options) from ``model.options``; ProblemError
    naming the key at fault."""
    o = dict(options or {})
    w = "model.options"
    _keys(w, o, _TOP)
    mode = o.get("mode", "codesign")
    if mode not in ("codesign", "validation"):
        raise ProblemError(f"{w}.mode: 'codesign' or 'validation', got {mode!r}")
    quad = _dataclass(f"{w}.quad", QuadParams, o.get("quad"))
    teth = _dataclass(f"{w}.tether", TetherParams, o.get("tether"))
    stat = _dataclass(f"{w}.station", StationParams, o.get("station"))
    ctrl = _dataclass(
        f"{w}.controller",
        ControllerSpec,
        o.get("controller"),
        {"tilt_limit_deg": lambda v: ("tilt_limit", float(np.deg2rad(float(v))))},
    )
    weights = _dataclass(f"{w}.weights", CostWeights, o.get("weights"))
    if teth.rho != stat.rho or teth.g != stat.g:
        raise ProblemError(f"{w}.station.rho: must equal tether.rho (and g the same)")
    conf = dict(o.get("configuration") or {})
    _keys(f"{w}.configuration", conf, _CONF)
    n = conf.get("drones", 1)
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise ProblemError(f"{w}.configuration.drones: an integer >= 1 is needed, got {n!r}")
    base = conf.get("base", [0.0, 0.0, 0.0])
    if (
        not isinstance(base, list)
        or len(base) != 3
        or not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in base)
    ):
        raise ProblemError(f"{w}.configuration.base: three numbers [x, y, z] are needed")
    try:
        params = SystemParams(
            quad=quad, tether=teth, station=stat, controller=ctrl, weights=weights,
            base=tuple(float(v) for v in base), n_drones=n,
            station_mass=float(conf.get("station_mass", 2.0)),
        )  # fmt: skip
    except (ValueError, TypeError) as e:
        raise ProblemError(f"{w}.configuration.{e}") from None
    design = _dataclass(f"{w}.initial_design", StationDesign, o.get("initial_design"))
    flights = o.get("flights") or {}
    _keys(f"{w}.flights", flights, {"codesign", "long"})
    defaults = DEFAULT_FLIGHTS.get(n, (GROUND_CODESIGN, GROUND_LONG))
    parsed = {}
    for key, default in zip(("codesign", "long"), defaults):
        at = f"{w}.flights.{key}"
        fl = _flight(at, flights.get(key), default, key, n)
        try:
            fl.check(params.base, teth.ground_z, stat.L_tot)
        except ValueError as e:
            raise ProblemError(f"{at}.{_drone_key(str(e))}") from None
        parsed[key] = fl
    nlp = dict(o.get("nlp") or {})
    _keys(f"{w}.nlp", nlp, _NLP)
    val = dict(o.get("validation") or {})
    _keys(f"{w}.validation", val, _VAL)
    for key, v in list(nlp.items()) + [("validation." + k, v) for k, v in val.items()]:
        if key.endswith(("segments", "N", "steps")) and (
            isinstance(v, bool) or not isinstance(v, int) or v < 0
        ):
            raise ProblemError(
                f"{w}.{'nlp.' if '.' not in key else ''}{key}: a non-negative "
                f"integer is needed, got {v!r}"
            )
    if val.get("segments", 51) < 2:
        raise ProblemError(f"{w}.validation.segments: an integer >= 2 is needed")
    for key in ("stops", "per_station", "pulley_inertia"):
        if key in nlp and not isinstance(nlp[key], bool):
            raise ProblemError(f"{w}.nlp.{key}: true or false, got {nlp[key]!r}")
    nlp_flights = nlp.get("flights", ["codesign"])
    if isinstance(nlp_flights, list) and all(isinstance(f, str) for f in nlp_flights):
        nlp_flights = dict.fromkeys(nlp_flights, 1.0)
    if not isinstance(nlp_flights, dict):
        raise ProblemError(
            f"{w}.nlp.flights: a list of flight names or a mapping flight: weight, "
            f"got {nlp_flights!r}"
        )
    try:
        cfg = DroneProblemConfig(
            params=params,
            flight=parsed["codesign"],
            long_flight=parsed["long"],
            N=nlp.get("N", 300),
            tether_model=nlp.get("tether", "quasi_static"),
            segments=nlp.get("segments", 51),
            sharpness=float(nlp.get("sharpness", 1000.0)),
            design=design,
            stops=nlp.get("stops", False),
            per_station=nlp.get("per_station", False),
            clearance_margin=float(nlp.get("clearance_margin", 0.5)),
            unwound_margin=float(nlp.get("unwound_margin", 0.0)),
            validation_segments=val.get("segments", 51),
            search_segments=nlp.get("search_segments", 10),
            search_ftol=nlp.get("search_ftol", 1e-5),
            search_rtol=nlp.get("search_rtol", 1e-6),
            search_jit=nlp.get("search_jit", True),
            pulley_inertia=nlp.get("pulley_inertia", False),
            nlp_flights=nlp_flights,
            long_N=nlp.get("long_N"),
        )
    except ValueError as e:
        msg = str(e)
        key = msg.split(":")[0]
        for old, new in (("n_segments", "segments"), ("tether_model", "tether")):
            if key == old:
                msg, key = new + msg[len(old) :], new
        where = w if key.startswith("tether.") else f"{w}.nlp"
        raise ProblemError(f"{where}.{msg}") from None
    vflight = val.get("flight", "long")
    if vflight not in parsed:
        raise ProblemError(f"{w}.validation.flight: 'long' or 'codesign', got {vflight!r}")
    vopts = {"segments": val.get("segments", 51), "N": val.get("N", None),
             "flight": parsed[vflight]}  # fmt: skip
    return mode, cfg, vopts


def build(config: dict[str, Any], spec_path: Path) -> Problem:
    """Registry builder: the Problem of ``model.options.mode``."""
    options = (config.get("model") or {}).get("options") or {}
    mode, cfg, vopts = parse_options(options)
    name = config.get("name") or NAME
    if mode == "validation":
        return build_validation_problem(
            cfg, vopts["flight"], vopts["segments"], vopts["N"], name=name
        )
    try:
        return build_problem(cfg, name=name)
    except ValueError as e:  # the initial design has no rest state (a user's numbers)
        msg = str(e)
        if not msg.startswith("design: "):
            raise
        design = ", ".join(
            f"{k} = {v:g}" for k, v in zip(cfg.design_names(), cfg.initial_design_vector())
        )
        raise ProblemError(
            f"model.options.initial_design: {msg[len('design: ') :]} at the start of the "
            f"co-design flight ({design})"
        ) from None


registry.register(
    NAME,
    build,
    "tethered drones with winch-spring stations: ground, elevated base, chains (SPEC §3-§5)",
    replace=True,
)
