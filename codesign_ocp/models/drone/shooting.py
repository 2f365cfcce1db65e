"""Single shooting over the drone design: the NLP's design search and its two yardsticks.

- `single_shooting`: the design variables only; the closed loop of the NLP model simulated
  inside the objective by CVODES, its gradient from CVODES forward sensitivities; SLSQP with
  the bounds, the threshold constraints and the path constraints sampled along the flight.
- `sequential_design`: plant first with the control parameters fixed at their initial values,
  then the control parameters for that plant, both by the single shooting.
"""

from __future__ import annotations

import hashlib
import re
import time
from collections import Counter
from dataclasses import dataclass, field

import casadi as ca
import numpy as np
from scipy.optimize import minimize

from ... import compiled
from ...casadi_messages import kept_messages, reason
from ...errors import RunFailed
from ...stopping import STOP
from . import station, tether
from .config import DroneProblemConfig, rest_state
from .flights import Flight
from .simulation import simulate
from .station import DESIGN_NAMES
from .tether_parts import TetherAtRest


def base_name(name: str) -> str:
    """``xsmax`` of ``xsmax`` or of a per-station ``xsmax_2``."""
    return name if name in DESIGN_NAMES else name.rsplit("_", 1)[0]


def design_vector(design, names=DESIGN_NAMES, tol: float = 1e-6) -> np.ndarray:
    """The design in the order of `names`, each station's round-off projected back
    (`station.project_design`)."""
    if isinstance(design, dict):
        d = np.array([float(design[n]) for n in names])
    else:
        d = np.asarray(design, float).ravel().copy()
    return np.concatenate([station.project_design(d[j : j + 6], tol) for j in range(0, d.size, 6)])


#: how far the NLP's start may unwind a tether past L_tot (a fraction of it): the search
#: samples its limit lt <= L_tot on the NLP's grid, and between samples, or on the NLP's finer
#: chain, a searched design passes it by a little (per-station, long flight: 8 mm on the
#: search's chain, 12 cm on the NLP's); the NLP then enforces the limit at its own points
START_UNWOUND_TOLERANCE = 0.01


def closed_loop_trajectory(
    cfg: DroneProblemConfig,
    design: np.ndarray,
    sharpness: float,
    dt: float = 0.02,
    flight: Flight | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The NLP model's closed loop over `flight` (default: the co-design flight) on a grid of
    `dt` (the NLP's guess at a searched design):
    (t, X (nx, nt), Z (nz, nt)); RuntimeError if the simulation stops early. The NLP's own
    DAE by IDAS (its defects and residuals then vanish at the start but for the scheme's
    error); if that fails, the search's model by CVODES, the tethers' unknowns (H, V0 of the
    NLP's chain, Lg = 0: in the air) taken along. A tether may pass L_tot by
    `START_UNWOUND_TOLERANCE` of it (a start, not a validation)."""
    d = design_vector(design, cfg.design_names())
    fl, loop = flight or cfg.flight, cfg.nlp_loop(sharpness)
    opts = dict(rtol=1e-7, atol=1e-8,
                unwound_tolerance=START_UNWOUND_TOLERANCE * cfg.params.station.L_tot)  # fmt: skip
    res = simulate(loop, d, fl, fl.grid(dt), **opts)
    if res.completed:
        return res.t, res.x.T, res.z.T
    search = cfg.search_loop(sharpness)
    res = simulate(search, d, fl, fl.grid(dt), **opts)
    if not res.completed:
        raise RuntimeError(res.message)
    return res.t, res.x.T, air_unknowns(cfg, search, res)


def air_unknowns(cfg: DroneProblemConfig, search, res) -> np.ndarray:
    """The NLP's tether unknowns along a trajectory of the search's model: (H, V0) of the
    NLP's free chain (its own segment count) and, with a ground, Lg = 0 (nz, nt)."""
    loop = cfg.nlp_loop(search.switching.sharpness)
    chain = TetherAtRest(cfg.params.tether, cfg.segments, inline=True)
    x = ca.SX.sym("x", search.nx)
    p = search.params
    zs = []
    for k in range(1, search.n_drones + 1):
        a = ca.DM(p.base) if k == 1 else x[search.blocks[f"drone{k - 1}"]][0:3]
        e = x[search.blocks[f"drone{k}"]][0:3]
        axis = tether.plane_axis(a, e)
        span, rise = tether.to_plane(e, a, axis)
        sfx = search.suffix(k)
        l_free = x[search.index("xs" + sfx)] + x[search.index("lt" + sfx)]
        hv = chain.inline_unknowns(span, rise, l_free, search.switching)
        zs += [hv, ca.DM.zeros(loop.tether.n_unknowns - 2)]
    f = ca.Function("z", [x], [ca.vertcat(*zs)]).map(res.t.size)
    return np.array(f(res.x.T))


@dataclass
class StagedResult:
    """Design, objective and the stages of a design search."""

    design: dict
    objective: float
    success: bool
    stages: list = field(default_factory=list)
    time_s: float = 0.0


class _Evaluations:
    """A search objective's evaluations: memoized on the last design, counted, with their
    history (design, cost, whether every sampled limit held) and a failure's stand-in (the
    failure cost, zero gradient, every margin -1). Subclasses give `_simulate(d)`: (J, dJ/dd,
    margins, d margins/dd), or None when the simulation failed."""

    names: list[str]

    def _record(self, n_margins: int, failure_cost: float) -> None:
        self.n_margins, self.failure_cost = n_margins, failure_cost
        self.evaluations = 0
        self.failures = 0
        self.history: list[tuple[np.ndarray, float, bool]] = []
        self._last: tuple[np.ndarray, tuple] | None = None

    def _simulate(self, d: np.ndarray) -> tuple | None:
        raise NotImplementedError

    def evaluate(self, d: np.ndarray) -> tuple[float, np.ndarray, np.ndarray, np.ndarray]:
        """(J, dJ/dd, margins >= 0, d margins/dd) at design `d` (memoized on the last d)."""
        d = np.asarray(d, float).ravel()
        if self._last is not None and np.array_equal(self._last[0], d):
            return self._last[1]
        self.evaluations += 1
        out = self._simulate(d)
        ok = out is not None
        if not ok:
            self.failures += 1
            n, nm = len(self.names), self.n_margins
            out = (self.failure_cost, np.zeros(n), -np.ones(nm), np.zeros((nm, n)))
        J, g, c, dc = out
        self.history.append((d.copy(), J, bool(ok and np.all(c >= -1e-6))))
        self._last = (d.copy(), (J, g, c, dc))
        return J, g, c, dc

    def __call__(self, d: np.ndarray) -> tuple[float, np.ndarray]:
        J, g, _, _ = self.evaluate(d)
        return J, g


class ShootingObjective(_Evaluations):
    """J(design), the sampled path constraints and their gradients, of the NLP model by
    CVODES with forward sensitivities, over `flight` (default: the co-design flight).

    The path limits of the NLP (`ClosedLoop.path_limits`: tensions, spring stroke, unwound
    length, ground clearance) sampled every `sample_dt` seconds (default: at the NLP's grid
    points), as margins >= 0. The initial
    state is the rest state as an implicit function of the design, its Newton iteration
    started from the trial design's own rest state (`rest_start`). A design whose
    simulation fails (CVODES gives up, or NaN) costs `failure_cost` with zero gradients, so
    that a line search backs off from it; such calls are counted.

    The integrator's functions are compiled by gcc (`jit`, default the configuration's
    ``search_jit``; `compiled.build`), once per process for the same DAE and grid; CVODES at
    `rtol` (default the configuration's ``search_rtol``) and `atol` (default rtol / 10)."""

    def __init__(
        self,
        cfg: DroneProblemConfig,
        sharpness: float | None = None,
        rtol: float | None = None,
        atol: float | None = None,
        failure_cost: float = 1e3,
        max_num_steps: int = 2000,
        sample_dt: float | None = None,
        flight: Flight | None = None,
        jit: bool | None = None,
    ) -> None:
        self.cfg = cfg
        jit = cfg.search_jit if jit is None else bool(jit)
        rtol = cfg.search_rtol if rtol is None else float(rtol)
        atol = 0.1 * rtol if atol is None else float(atol)
        self.names = cfg.design_names()
        k = float(sharpness or cfg.sharpness)
        loop = cfg.search_loop(k)
        fl = flight or cfg.flight
        fn = loop.functions
        t, x, z = ca.SX.sym("t"), ca.SX.sym("x", loop.nx), ca.SX.sym("z", loop.nz)
        dsym = ca.SX.sym("d", len(self.names))
        D = cfg.station_designs(dsym)
        ref = ca.vertcat(*[ca.vertcat(*r.expression(t)[:2]) for r in fl.references])
        L = ca.sum1(fn["cost"](x, z, D, ref)) / fl.duration
        dae = {"x": x, "p": dsym, "t": t, "ode": fn["ode"](x, z, D, ref), "quad": L}
        if loop.nz:  # tethers at rest: a DAE (IDAS)
            dae.update(z=z, alg=fn["residual"](x, z, D, ref))
        opts = {
            "abstol": atol,
            "reltol": rtol,
            "max_num_steps": int(max_num_steps),
            "verbose": False,
            "show_eval_warnings": False,
            # the Newton iteration of the sensitivities' augmented system with the states'
            # Jacobian only: without the second-order terms (d(df/dx S)/dx) each step's
            # Jacobian costs a seventh and the iteration converges to the same tolerance
            # (ground.yaml: 0.43 s a simulation instead of 1.2 s on the virtual machine)
            "second_order_correction": False,
        }
        n_out = (
            cfg.grid_intervals(fl)
            if sample_dt is None
            else max(1, int(round(fl.duration / sample_dt)))
        )
        self.t_samples = fl.t0 + fl.duration * np.arange(1, n_out + 1) / n_out
        plugin = "idas" if loop.nz else "cvodes"
        n_d = len(self.names)

        def make(extra: dict) -> tuple[ca.Function, ca.Function]:
            F = ca.integrator("shoot", plugin, dae, fl.t0, list(self.t_samples), opts | extra)
            return F, F.forward(n_d)  # the sensitivities' integrator, compiled now and kept

        # the right-hand sides and their sensitivities compiled by gcc (10x faster than
        # CasADi's virtual machine), once per process for the same DAE, grid and options
        dae_fn = ca.Function("dae", [x, z, dsym, t], [dae["ode"], L, dae.get("alg", ca.SX())])
        key = (hashlib.sha1(dae_fn.serialize().encode()).hexdigest(), loop.nz,
               repr(sorted(opts.items())), self.t_samples.tobytes(), fl.t0,
               jit and compiled.enabled())  # fmt: skip
        built = compiled.memo(key, lambda: compiled.build(make, jit))
        F = built.value[0]
        #: how the simulations run: "compiled" or "virtual machine (why)" (`compiled.build`)
        self.simulator = built.how
        # initial state: the rest equilibrium as an implicit function of the design
        u, xu, res = loop.rest_equations(D, fl.start())
        rf = ca.rootfinder(
            "rest", "newton", ca.Function("G", [u, dsym], [res]),
            {"abstol": 1e-10, "max_iter": 60, "line_search": False},
        )  # fmt: skip
        nu = u.numel() - loop.nz  # the rest state's unknowns: states, then algebraics
        X0 = ca.Function("X0", [u, dsym], [xu, u[nu:]])
        d = ca.MX.sym("d", len(self.names))
        u0 = ca.MX.sym("u0", u.numel())
        xs0, zs0 = X0(rf(u0, d), d)
        out = F(x0=xs0, z0=zs0, p=d)
        J = out["qf"][0, -1]
        # the NLP's path limits at the sample times, as margins >= 0
        skip = ("spring_stroke_min",) if cfg.stops else ()
        zsym = ca.SX.sym("z", loop.nz)
        rsym = ca.SX.sym("r", 6 * loop.n_drones)
        m = ca.Function("m", [x, zsym, dsym, rsym],
                        [loop.limit_margins(x, zsym, D, rsym, skip)])  # fmt: skip
        zf = out["zf"] if loop.nz else ca.MX(0, n_out)
        margins = ca.vec(m.map(n_out)(out["xf"], zf, ca.repmat(d, 1, n_out),
                                      ca.DM(fl.sample(self.t_samples).T)))  # fmt: skip
        # one Jacobian of cost and margins together: one forward-sensitivity integration
        # (two jacobian calls integrated the sensitivities twice)
        both = ca.vertcat(J, margins)
        jac = ca.jacobian(both, d)
        self.fun = ca.Function("J", [d, u0], [J, jac[0, :], margins, jac[1:, :]])
        self.loop, self.p_start = loop, fl.start()
        unknown, _, _ = loop.rest_roles
        xr, zr = loop.rest_state(cfg.initial_design_vector(), fl.start())
        self.u0 = self._rest_last = np.r_[xr[unknown], zr]  # the initial design's rest state
        self._record(int(margins.numel()), float(failure_cost))
        #: why each failed simulation failed (one line each)
        self.failure_messages: list[str] = []

    def rest_start(self, d: np.ndarray) -> np.ndarray:
        """The rest state's unknowns at design `d` (`ClosedLoop.rest_state`, from the
        catenaries that balance its springs): the start of the rest-state Newton inside the
        objective. Started from the initial design's rest state instead, Newton diverges at
        designs far from it (two drones: at the initial design drone 1 rests at its tilt limit
        11.5 m off its reference; 143 of 206 simulations of the search failed so). Where `d`
        has no rest state of its own (from that start), the last trial design's that had one
        (the initial design's at first): the nearest start known."""
        unknown, _, _ = self.loop.rest_roles
        try:
            xr, zr = self.loop.rest_state(d, self.p_start)
        except (ValueError, RuntimeError):
            return self._rest_last
        self._rest_last = np.r_[xr[unknown], zr]
        return self._rest_last

    def _simulate(self, d: np.ndarray) -> tuple | None:
        error = None
        with kept_messages() as said:  # CasADi's ~10 lines per failure: one, kept below
            try:
                vals = [np.array(v) for v in self.fun(d, self.rest_start(d))]
                J, g, c, dc = vals[0].item(), vals[1].ravel(), vals[2].ravel(), vals[3]
                if np.isfinite(J) and all(np.all(np.isfinite(v)) for v in (g, c, dc)):
                    return J, g, c, dc
            except RuntimeError as e:
                error = e
        why = reason(said, error) if error is not None else "a cost or gradient not finite"
        self.failure_messages.append(why)
        return None


class FlightsObjective(_Evaluations):
    """The weighted sum of each flight's mean cost and every flight's sampled limits: the
    search over the NLP's flights (`DroneProblemConfig.nlp_flights`), one `ShootingObjective`
    per flight, with the same interface (a design that fails on any flight fails)."""

    def __init__(self, cfg: DroneProblemConfig, sharpness: float | None = None) -> None:
        self.cfg, self.names = cfg, cfg.design_names()
        grid = cfg.nlp_flight_grid()
        self.parts = [ShootingObjective(cfg, sharpness, flight=fl) for fl, _, _ in grid]
        self.weights = [w for _, w, _ in grid]
        self._record(sum(o.n_margins for o in self.parts), self.parts[0].failure_cost)

    @property
    def failure_messages(self) -> list[str]:
        return [m for o in self.parts for m in o.failure_messages]

    @property
    def simulator(self) -> str:
        """How the flights' simulations run (`ShootingObjective.simulator`), once if alike."""
        return "; ".join(dict.fromkeys(o.simulator for o in self.parts))

    def _simulate(self, d: np.ndarray) -> tuple | None:
        fails = sum(o.failures for o in self.parts)
        vals = [o.evaluate(d) for o in self.parts]
        if sum(o.failures for o in self.parts) != fails:
            return None
        J = sum(w * v[0] for w, v in zip(self.weights, vals))
        g = sum(w * v[1] for w, v in zip(self.weights, vals))
        return J, g, np.concatenate([v[2] for v in vals]), np.vstack([v[3] for v in vals])


def search_objective(cfg: DroneProblemConfig, sharpness: float | None = None):
    """The single shooting's objective over the NLP's flights: `ShootingObjective` of the
    co-design flight alone, or `FlightsObjective` of several."""
    if list(cfg.nlp_flights) == ["codesign"] and cfg.nlp_flights["codesign"] == 1:
        return ShootingObjective(cfg, sharpness)
    return FlightsObjective(cfg, sharpness)


def _counted(messages: list[str]) -> dict[str, int]:
    """How often each reason of a failed simulation occurred (the time in SUNDIALS' message,
    `At t = 51.562`, left out so that the same failure at other times counts together)."""
    return dict(Counter(re.sub(r"t = [-+0-9.eE]+", "t = …", m) for m in messages))


class _SearchStopped(Exception):
    """A stop request (Ctrl-C, a time limit) seen between two simulations of the search."""


def single_shooting(
    cfg: DroneProblemConfig | None = None,
    sharpness: float | None = None,
    maxiter: int = 100,
    start: np.ndarray | None = None,
    free: tuple[str, ...] | None = None,
    objective: ShootingObjective | None = None,
    ftol: float | None = None,
) -> StagedResult:
    """SLSQP over the design variables `free` (default: all; the others fixed at `start`,
    default the initial design) with gradients from forward sensitivities; the bounds, the
    threshold order and the sampled path constraints (`ShootingObjective`)."""
    cfg = cfg or DroneProblemConfig()
    t = time.perf_counter()
    obj = objective or search_objective(cfg, sharpness)
    names = obj.names
    free = tuple(names) if free is None else tuple(free)
    n0, f0, m0 = obj.evaluations, obj.failures, len(obj.failure_messages)
    idx = np.array([names.index(n) for n in free])
    lo = np.array([station.BOUNDS[base_name(n)][0] for n in names])
    hi = np.array([station.BOUNDS[base_name(n)][1] for n in names])
    span = hi - lo
    d_start = np.array(cfg.initial_design_vector() if start is None else start, float)

    def full(z):
        d = d_start.copy()
        d[idx] = lo[idx] + span[idx] * z
        return d

    dsym = ca.SX.sym("d", len(names))
    g = -ca.vertcat(*[station.design_constraints(dsym[j : j + 6]) for j in range(0, len(names), 6)])
    gf = ca.Function("g", [dsym], [g, ca.jacobian(g, dsym)])

    def evaluate(z):  # a stop request (Ctrl-C, time limit) ends the search between simulations
        if STOP.check() is not None:
            raise _SearchStopped
        return obj.evaluate(full(z))

    cons = [
        {
            "type": "ineq",
            "fun": lambda z: np.array(gf(full(z))[0]).ravel(),
            "jac": lambda z: np.array(gf(full(z))[1])[:, idx] * span[None, idx],
        },
        {
            "type": "ineq",
            "fun": lambda z: evaluate(z)[2],
            "jac": lambda z: evaluate(z)[3][:, idx] * span[None, idx],
        },
    ]

    def f(z):
        J, gr = evaluate(z)[:2]
        return J, gr[idx] * span[idx]

    def feasible(d: np.ndarray, tol: float = 1e-6) -> bool:
        inside = np.all(d >= lo - tol) and np.all(d <= hi + tol)
        return bool(inside and np.all(np.array(gf(d)[0]).ravel() >= -tol))

    z0 = (d_start[idx] - lo[idx]) / span[idx]
    try:
        res = minimize(
            f, z0, jac=True, method="SLSQP", bounds=[(0, 1)] * len(idx), constraints=cons,
            options={"maxiter": maxiter, "ftol": ftol or cfg.search_ftol},
        )  # fmt: skip
        d, J, status, nit = full(res.x), float(res.fun), str(res.message), int(res.nit)
        d = np.concatenate([station.project_design(d[j : j + 6]) for j in range(0, len(d), 6)])
        success, stopped = bool(res.success), False
    except _SearchStopped:
        d, J, status, nit, success, stopped = d_start, np.nan, str(STOP.check()), -1, False, True
    if stopped or not feasible(d):  # SLSQP may end outside its constraints: the best point
        seen = [(Jh, dh, ok) for dh, Jh, ok in obj.history[n0:] if feasible(dh)]
        kept = [e for e in seen if e[2]] or seen  # within the limits too, if any
        if kept:
            J, d = min(kept, key=lambda e: e[0])[:2]
        elif not stopped:
            J, d = obj(d_start)[0], d_start
        status += (
            " (stopped: the best design evaluated)"
            if stopped
            else " (its last point outside the design constraints: the best design evaluated)"
        )
        success = False
    return StagedResult(
        dict(zip(names, map(float, d))),
        J,
        success,
        [
            {
                "stage": "SLSQP over " + ", ".join(free),
                "status": status,
                "success": success,
                "objective": float(J) if np.isfinite(J) else None,
                "iterations": nit,
                "simulations": obj.evaluations - n0,
                "failed_simulations": obj.failures - f0,
                "failures": _counted(obj.failure_messages[m0:]),
                "simulator": obj.simulator,
            }
        ],
        time.perf_counter() - t,
    )


def sequential_design(
    cfg: DroneProblemConfig | None = None, sharpness: float | None = None
) -> StagedResult:
    """Sequential design by the same single shooting: the plant [xsmax, r] with KINT, KPROP,
    XI, XII at their initial values, then the control parameters for that plant."""
    cfg = cfg or DroneProblemConfig()
    t = time.perf_counter()
    obj = search_objective(cfg, sharpness)
    plant_names = tuple(n for n in obj.names if base_name(n) in station.XP_NAMES)
    ctrl_names = tuple(n for n in obj.names if base_name(n) in station.XC_NAMES)
    plant = single_shooting(cfg, free=plant_names, objective=obj)
    d_plant = np.array([plant.design[n] for n in obj.names])
    ctrl = single_shooting(cfg, free=ctrl_names, start=d_plant, objective=obj)
    return StagedResult(
        ctrl.design,
        ctrl.objective,
        plant.success and ctrl.success,
        [
            dict(plant.stages[0], stage="plant: " + plant.stages[0]["stage"]),
            dict(ctrl.stages[0], stage="control: " + ctrl.stages[0]["stage"]),
        ],
        time.perf_counter() - t,
    )


def shooting_search(
    cfg: DroneProblemConfig, parameters: dict, found: StagedResult | None = None
) -> dict:
    """The continuation strategy's ``design_search: hook``: single shooting over the design
    variables on the NLP's own model (IDAS with sensitivities: a minute, not the NLP's many
    iterations from the initial design), and the model's trajectory at the design found as
    the NLP's start. `found`: a search already run (the NLP then starts from its design)."""
    k = float(parameters.get("sharpness", cfg.sharpness))
    res = found or single_shooting(cfg, sharpness=k)
    d = np.array([res.design[n] for n in cfg.design_names()])
    loop = cfg.nlp_loop(k)
    x0, _ = rest_state(cfg, design_vector(d, cfg.design_names()), k)
    stage = dict(
        res.stages[0],
        stage="design search: single shooting (" + res.stages[0]["status"] + ")",
        time_solve_s=res.time_s,
        time_build_s=0.0,
    )
    guess = {}
    for fl, _, _ in cfg.nlp_flight_grid():  # each flight of the NLP: its own trajectory
        try:
            t, X, Z = closed_loop_trajectory(cfg, d, k, flight=fl)
        except RuntimeError as e:  # the search ended where a flight fails: no start for it
            design = ", ".join(f"{n} = {v:.6g}" for n, v in res.design.items())
            raise RunFailed(
                f"design search ({res.stages[0]['status'].rstrip('.')}): its design ({design}) "
                f"does not fly the {fl.name} flight: {e}; the NLP has no start there"
            ) from None
        traj = dict(zip(loop.state_names, X)) | dict(zip(loop.unknown_names, Z))
        guess[fl.name] = {n: (t, v) for n, v in traj.items()}
    return {
        "design": res.design,
        "x0": dict(zip(loop.state_names, map(float, x0))),
        "stage": stage,
        "guess": guess,
    }
