"""The tethered-drone co-design Problem (SPEC §3-§5) from a `config.DroneProblemConfig`:
plant xp = [xsmax, r], control xc = [KINT, KPROP, XI, XII] of each station (one design shared
by every station, or one per station), the closed loop of `system.ClosedLoop` on the NLP's
model of the tether, the cost and path limits of SPEC §3.4, and the rest state at the first
waypoints as boundary constraints of the design (when the design changes, the start stays at
rest), over each flight of `DroneProblemConfig.nlp_flights` as a scenario sharing the
design. Every switch is smoothed with one NLP parameter ``sharpness`` (continuation without
a rebuild). The problem's design search (single shooting) and validation (re-simulation on every
flight) are in `shooting` and `validation`."""

from __future__ import annotations

import casadi as ca
import numpy as np

from ...problem import Problem
from . import station
from .config import XP_UNITS, DroneProblemConfig, at_rest, ref_names, rest_state
from .flights import Flight
from .shooting import shooting_search
from .station import DESIGN_NAMES
from .system import COST_TERMS
from .validation import simulation_cases, validation_record


def build_problem(cfg: DroneProblemConfig | None = None, name: str = "tethered_drone") -> Problem:
    """The simultaneous co-design Problem on the NLP model of `cfg`."""
    cfg = cfg or DroneProblemConfig()
    p = cfg.params
    pb = Problem(name)
    k = pb.parameter("sharpness", cfg.sharpness)
    loop = cfg.nlp_loop(k)
    d0 = cfg.initial_design_vector()
    x0, z0 = rest_state(cfg, d0, cfg.sharpness)
    X = ca.vertcat(*[
        pb.state(n, init=float(v), scale=s)
        for n, v, s in zip(loop.state_names, x0, loop.state_scales)
    ])  # fmt: skip
    dsym = []
    for n, v in zip(cfg.design_names(), d0):
        base = n.rsplit("_", 1)[0] if n not in DESIGN_NAMES else n
        lo, hi = station.BOUNDS[base]
        grp = "plant" if base in station.XP_NAMES else "control"
        dsym.append(pb.design(n, group=grp, lb=lo, ub=hi, init=float(v), unit=XP_UNITS[base]))
    D = cfg.station_designs(ca.vertcat(*dsym))
    R = ca.vertcat(*[pb.data(n) for n in ref_names(p.n_drones)])
    # the tethers' unknowns at rest: algebraic variables, their residuals equations (1 m)
    zs = [
        pb.algebraic(n, lb=lo, ub=hi, init=float(v), scale=sc)
        for n, v, sc, (lo, hi) in zip(loop.unknown_names, z0, loop.unknown_scales,
                                      loop.unknown_bounds)
    ]  # fmt: skip
    Z = ca.vertcat(*zs) if zs else ca.SX(0, 1)
    sig = loop.signals(X, Z, D, R)
    pb.set_dynamics({n: sig["xdot"][i] for i, n in enumerate(loop.state_names)})
    if zs:
        pb.set_algebraic({z: sig["residual"][i] for i, z in enumerate(zs)}, scale=0.1)
    # cost of SPEC §3.4, (1/T) ∫ ..., three named terms per flight of the NLP (the co-design
    # flight's without a suffix); each flight a scenario weighted by its weight (0: a flight
    # whose limits the design must hold, its cost only reported)
    flights = cfg.nlp_flight_grid()
    terms = loop.cost_terms(X, sig, R)
    for fl, _, _ in flights:
        sfx = "" if fl.name == "codesign" else f"_{fl.name}"
        for i, n in enumerate(COST_TERMS):
            pb.lagrange(n + sfx, terms[i], weight=1 / fl.duration, scenarios=fl.name)
    for lim in loop.path_limits(X, sig, D):
        if lim.name == "spring_stroke_min" and cfg.stops:
            continue  # the stop springs keep xs >= 0
        pb.path_constraint(lim.name, lim.expr, lb=lim.lb, ub=lim.ub, scale=lim.scale)
    # design: threshold order relative to the spring length, per station
    names = ("XI_min", "XI_below_XII", "XII_max")
    dvars = ca.vertcat(*dsym)
    for j in range(dvars.numel() // 6):
        g = station.design_constraints(dvars[6 * j : 6 * j + 6])
        sfx = "" if dvars.numel() == 6 else f"_{j + 1}"
        for i, nm in enumerate(names):
            pb.design_constraint(nm + sfx, g[i], ub=0.0, scale=0.05)
    # initial state: the loop at rest at the first waypoints, for any design
    x0s = ca.vertcat(*[pb.initial(n) for n in loop.state_names])
    z0s = ca.vertcat(*[pb.initial(n) for n in loop.unknown_names]) if zs else Z
    # (one constraint per distinct start: the flights of both shipped files start alike)
    starts: dict[bytes, list[str]] = {}
    for fl, _, _ in flights:
        starts.setdefault(fl.start().tobytes(), []).append(fl.name)
    for i, names in enumerate(starts.values()):
        ref0 = np.hstack([np.r_[w, 0, 0, 0] for w in cfg.flights()[names[0]].start()])
        rest = loop.rest_residual(x0s, z0s, D, ca.DM(ref0), algebraic=False)
        pb.boundary_constraint("rest_at_start" + ("" if i == 0 else f"_{names[0]}"), rest,
                               lb=0.0, ub=0.0, scale=1.0, scenarios=names)  # fmt: skip
    for fl, weight, n_grid in flights:
        data = {
            n: (lambda t, j=j, fl=fl: fl.sample(np.asarray(t, float))[:, j])
            for j, n in enumerate(ref_names(p.n_drones))
        }
        pb.scenario(fl.name, tf=fl.tf, t0=fl.t0, N=n_grid, data=data, weight=weight,
                    initial=dict.fromkeys(at_rest(loop), 0.0))  # fmt: skip
    pb.drone_config = cfg  # for tools: validation, figures
    pb.extend(validation=lambda design: validation_record(cfg, design))
    pb.extend(design_search=lambda parameters: shooting_search(cfg, parameters))
    pb.extend(
        simulation=lambda design, flight, folder: simulation_cases(cfg, design, flight, folder)
    )
    return pb


def build_validation_problem(
    cfg: DroneProblemConfig,
    flight: Flight,
    segments: int = 51,
    N: int | None = None,
    name: str = "tethered_drone_validation",
) -> Problem:
    """The validation model as a Problem (for the generic simulator, ``codesign simulate``):
    dynamic lumped tethers of `segments` segments, exact switching law, the rest state of the
    initial design as the initial state, the cost of §3.4 over `flight`."""
    p = cfg.params
    loop = cfg.validation_loop(segments)
    pb = Problem(name)
    d0 = cfg.initial_design_vector()
    x0, _ = loop.rest_state(d0, flight.start())
    X = ca.vertcat(*[pb.state(n, init=float(v)) for n, v in zip(loop.state_names, x0)])
    dsym = []
    for n, v in zip(cfg.design_names(), d0):
        base = n.rsplit("_", 1)[0] if n not in DESIGN_NAMES else n
        dsym.append(
            pb.design(
                n,
                group="plant" if base in station.XP_NAMES else "control",
                lb=station.BOUNDS[base][0],
                ub=station.BOUNDS[base][1],
                init=float(v),
                unit=XP_UNITS[base],
            )
        )
    D = cfg.station_designs(ca.vertcat(*dsym))
    R = ca.vertcat(*[pb.data(n) for n in ref_names(p.n_drones)])
    sig = loop.signals(X, ca.SX(0, 1), D, R)
    pb.set_dynamics({n: sig["xdot"][i] for i, n in enumerate(loop.state_names)})
    terms = loop.cost_terms(X, sig, R)
    for i, n in enumerate(COST_TERMS):
        pb.lagrange(n, terms[i], weight=1 / flight.duration)
    data = {
        n: (lambda t, j=j: flight.sample(np.asarray(t, float))[:, j])
        for j, n in enumerate(ref_names(p.n_drones))
    }
    pb.scenario(
        flight.name,
        tf=flight.tf,
        t0=flight.t0,
        N=int(N or round(flight.duration / flight.dt)),
        data=data,
        initial=dict(zip(loop.state_names, map(float, x0))),
    )
    pb.drone_config = cfg
    return pb
