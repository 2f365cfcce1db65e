"""Closed loop drone + controller + tether + winch-spring station as one ODE (SPEC §3.3-§3.4).

ẋ = f(x, design, ref) with x = [drone (12), station (5), tether nodes (4 (Ns - 1))], design =
[xsmax, r, KINT, KPROP, XI, XII] and ref = [Pref, Vref] sampled from the reference at time t.
The pieces take the anchor of the tether as an argument, so a station riding on a drone (the
chain of SPEC §5) reuses them. Also the cost integrand and path constraints of §3.4, the static
equilibrium initial state of §3.3, the scenarios and a CVODES simulator.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import casadi as ca
import numpy as np
from scipy.optimize import brentq

from . import quadcopter, station, tether
from .controller import ControllerGains, ControllerSpec, control_law, design_gains
from .quadcopter import QuadParams
from .reference import MinJerkReference, check_reach
from .station import StationDesign, StationParams
from .switching import EXACT, Num, Switching
from .tether import TetherParams

REF_NAMES: tuple[str, ...] = ("X_ref", "Y_ref", "Z_ref", "vX_ref", "vY_ref", "vZ_ref")


@dataclass(frozen=True)
class CostWeights:
    """Weights of the cost integrand of SPEC §3.4 [R]."""

    wp: float = 1.0  # [1/m^2] tracking
    wF: float = 1.0  # tether force on the drone, relative to its weight
    wT: float = 0.1  # winch torque, relative to T_max


@dataclass(frozen=True)
class SystemParams:
    """Every fixed parameter of the tethered-drone system with ground (or raised) base."""

    quad: QuadParams = field(default_factory=QuadParams)
    tether: TetherParams = field(default_factory=TetherParams)
    station: StationParams = field(default_factory=StationParams)
    controller: ControllerSpec = field(default_factory=ControllerSpec)
    weights: CostWeights = field(default_factory=CostWeights)
    base: tuple[float, float, float] = (0.0, 0.0, 0.0)


@dataclass(frozen=True)
class Scenario:
    """One flight: a reference and the output step of simulations."""

    name: str
    reference: MinJerkReference
    dt: float = 0.1

    @property
    def tf(self) -> float:
        return self.reference.tf


CODESIGN_60S = Scenario(
    "codesign_60s",
    MinJerkReference(
        (0.0, 20.0, 40.0, 60.0), ((10, 0, 20), (25, 10, 35), (35, -5, 45), (15, 5, 25))
    ),
)
VALIDATION_200S = Scenario(
    "validation_200s",
    MinJerkReference(
        (0.0, 40.0, 80.0, 120.0, 160.0, 200.0),
        ((10, 0, 20), (30, 15, 45), (40, -10, 55), (20, 5, 30), (35, 0, 50), (15, 0, 20)),
    ),
)


@dataclass(frozen=True)
class StateLayout:
    """Order and names of the state components."""

    n_segments: int

    @property
    def blocks(self) -> dict[str, slice]:
        nd, ns = quadcopter.NX, len(station.STATE_NAMES)
        return {
            "drone": slice(0, nd),
            "station": slice(nd, nd + ns),
            "tether": slice(nd + ns, nd + ns + tether.n_states(self.n_segments)),
        }

    @property
    def names(self) -> list[str]:
        return (
            [f"drone.{n}" for n in quadcopter.STATE_NAMES]
            + [f"station.{n}" for n in station.STATE_NAMES]
            + [f"tether.{n}" for n in tether.state_names(self.n_segments)]
        )

    @property
    def size(self) -> int:
        return self.blocks["tether"].stop

    def index(self, name: str) -> int:
        return self.names.index(name)


def drone_closed_loop(
    xd: Num, ref: Num, f_ext: Num, gains: ControllerGains, qp: QuadParams, switching: Switching
) -> Num:
    """Drone state derivative under its controller and an external inertial force."""
    u_cmd = control_law(xd, ref[0:3], ref[3:6], gains, qp, switching)
    omega, u = quadcopter.rotor_speeds(u_cmd, qp, switching)
    return quadcopter.rigid_body_rhs(xd, u, quadcopter.rotor_imbalance(omega), f_ext, qp)


@dataclass(frozen=True)
class TetheredDroneModel:
    """The closed loop for one tether length discretisation and one switching law."""

    params: SystemParams = field(default_factory=SystemParams)
    n_segments: int = 51
    switching: Switching = EXACT

    def __post_init__(self) -> None:
        tether.check_segments(self.n_segments)

    @cached_property
    def gains(self) -> ControllerGains:
        return design_gains(self.params.quad, self.params.controller)

    @property
    def layout(self) -> StateLayout:
        return StateLayout(self.n_segments)

    def signals(self, x: Num, design: Num, ref: Num) -> dict[str, Num]:
        """All the model's signals at one instant: ``xdot`` and those of the cost/constraints."""
        p, b = self.params, self.layout.blocks
        xd, xst, xi = x[b["drone"]], x[b["station"]], x[b["tether"]]
        base = ca.DM(p.base)
        l_free = xst[2] + xst[0]
        teth = tether.tether_dynamics(
            xi,
            base,
            ca.DM.zeros(3),
            xd[0:3],
            xd[3:6],
            l_free,
            p.tether,
            self.n_segments,
            self.switching,
        )
        f_w = ca.norm_2(teth.f_anchor)
        st = station.station_rhs(xst, f_w, design, p.station, self.switching)
        xd_dot = drone_closed_loop(xd, ref, teth.f_end, self.gains, p.quad, self.switching)
        return {
            "xdot": ca.vertcat(xd_dot, st.s_dot, teth.xi_dot),
            "f_drone": teth.f_end,
            "f_base": teth.f_anchor,
            "tension": teth.tension,
            "torque": st.torque,
            "error": st.error,
            "f_stop": st.f_stop,
            "nodes": teth.nodes,
        }

    def cost_terms(self, x: Num, sig: dict[str, Num], ref: Num) -> Num:
        """[tracking, tether force, torque] terms of the integrand, weights applied."""
        p = self.params
        w, qp = p.weights, p.quad
        err = x[0:3] - ref[0:3]
        return ca.vertcat(
            w.wp * ca.sumsqr(err),
            w.wF * ca.sumsqr(sig["f_drone"]) / (qp.md * qp.g) ** 2,
            w.wT * (sig["torque"] / p.station.T_max) ** 2,
        )

    def path_constraints(self, x: Num, sig: dict[str, Num], design: Num) -> Num:
        """Expressions <= 0: every segment tension - Fmax/2, then xs - xsmax."""
        xs = x[self.layout.blocks["station"]][0]
        return ca.vertcat(sig["tension"].T - self.params.tether.f_max / 2, xs - design[0])

    @cached_property
    def functions(self) -> dict[str, ca.Function]:
        """CasADi Functions (x, design, ref) -> xdot, cost integrand, path constraints, signals."""
        x = ca.SX.sym("x", self.layout.size)
        d = ca.SX.sym("design", len(station.DESIGN_NAMES))
        r = ca.SX.sym("ref", len(REF_NAMES))
        sig = self.signals(x, d, r)
        terms = self.cost_terms(x, sig, r)
        args, names = [x, d, r], ["x", "design", "ref"]
        g = self.path_constraints(x, sig, d)
        outs = {
            "ode": ca.Function("ode", args, [sig["xdot"]], names, ["xdot"]),
            "cost": ca.Function("cost", args, [ca.sum1(terms)], names, ["L"]),
            "path": ca.Function("path", args, [g], names, ["g"]),
        }
        keys = ["f_drone", "torque", "tension", "error", "f_stop", "f_base"]
        outs["signals"] = ca.Function(
            "signals", args, [terms] + [sig[k] for k in keys], names, ["terms"] + keys
        )
        return outs

    # ------------------------------------------------------------------ initial state
    def initial_state(self, design: Num, p_ref: np.ndarray) -> np.ndarray:
        """Static equilibrium (§3.3): drone hovering under its controller at the reference
        p_ref, tether at rest between base and drone, spring in the middle of zone II (so the
        base tension equals ks·xs), winch at rest, integral zero.

        The drone settles slightly off p_ref (the position loops have no integral action);
        the free length follows from the tension, not from the distance. Newton on the whole
        loop at rest, from the catenary that balances the spring with the drone at p_ref.
        """
        dv = np.asarray(design.vector if isinstance(design, StationDesign) else design, float)
        p_ref = np.asarray(p_ref, float).ravel()
        sp, b, n = self.params.station, self.layout.blocks, self.n_segments - 1

        def xs_mid(lt):
            return 0.5 * sum(station.thresholds(dv, lt, sp))

        # unknowns: drone position and attitude, node positions, lt; every velocity is zero
        z = ca.SX.sym("z", 6 + 2 * n + 1)
        x = ca.SX.zeros(self.layout.size)
        x[0:3], x[6:9] = z[0:3], z[3:6]
        x[b["station"].start + 0], x[b["station"].start + 2] = xs_mid(z[-1]), z[-1]
        t0, t1 = b["tether"].start, b["tether"].stop  # nodes: [x, vx, y, vy] each
        x[t0:t1:4], x[t0 + 2 : t1 : 4] = z[6 : 6 + n], z[6 + n : -1]
        xdot = self.signals(x, ca.DM(dv), ca.DM(np.r_[p_ref, 0, 0, 0]))["xdot"]
        res = ca.vertcat(  # accelerations: drone, body rates, nodes, pulley
            xdot[3:6],
            xdot[9:12],
            xdot[t0 + 1 : t1 : 4],
            xdot[t0 + 3 : t1 : 4],
            xdot[b["station"].start + 1],
        )
        l_free, xi0 = self._balanced_catenary(dv, p_ref)
        z0 = np.r_[p_ref, 0, 0, 0, xi0[0::4], xi0[2::4], l_free - float(xs_mid(l_free))]
        solver = ca.rootfinder(
            "equilibrium", "newton", ca.Function("r", [z], [res]), tether.NEWTON_OPTS
        )
        return np.array(ca.Function("x0", [z], [x])(solver(z0))).ravel()

    def _balanced_catenary(self, dv: np.ndarray, p_ref: np.ndarray) -> tuple[float, np.ndarray]:
        """Free length whose static catenary to p_ref pulls the base with ks·xs_mid, and the
        lumped nodes at rest on it."""
        p = self.params
        d = p_ref - np.asarray(p.base, float)
        span, rise = float(np.hypot(d[0], d[1])), float(d[2])
        ea = p.tether.effective_EA(self.n_segments)
        ks = float(station.spring_stiffness(dv[0], p.station))

        def tension_gap(L):
            cat = tether.elastic_catenary(span, rise, L, p.tether.rho * p.tether.g, ea)
            return np.linalg.norm(cat.f_start) - ks * 0.5 * float(
                sum(station.thresholds(dv, L, p.station))
            )

        chord = float(np.hypot(span, rise))
        lo, hi = chord / (1 + 10 * ks * dv[0] / ea), chord * 1.5  # from taut to slack
        if tension_gap(hi) > 0:
            # the gap is not monotone in the free length (a very slack tether hangs below the
            # base and pulls harder again): take the first sign change on a grid
            grid = np.linspace(lo, hi, 400)
            vals = np.array([_or_nan(tension_gap, L) for L in grid])
            sv = np.sign(vals)  # NaN where the catenary solver failed (very slack): skipped
            k = np.nonzero(sv[:-1] * sv[1:] < 0)[0]
            if not k.size:
                raise ValueError("design: the spring cannot balance the static tether tension")
            lo, hi = grid[k[0]], grid[k[0] + 1]
        l_free = brentq(tension_gap, lo, hi, xtol=1e-10)
        xi0, _, _ = tether.static_nodes(span, rise, l_free, p.tether, self.n_segments)
        return l_free, xi0


def _or_nan(f, x: float) -> float:
    try:
        return float(f(x))
    except RuntimeError:
        return np.nan


# ---------------------------------------------------------------------------- simulation
@dataclass
class SimulationResult:
    """Trajectories on the output grid and the validated cost."""

    t: np.ndarray
    x: np.ndarray  # (nt, nx)
    layout: StateLayout
    ref: np.ndarray  # (nt, 6)
    f_drone: np.ndarray  # (nt, 3)
    torque: np.ndarray  # (nt,)
    tension_max: np.ndarray  # (nt,)
    cost: float
    cost_terms: dict[str, float]
    design: np.ndarray

    def state(self, name: str) -> np.ndarray:
        return self.x[:, self.layout.index(name)]

    @property
    def position(self) -> np.ndarray:
        return self.x[:, 0:3]

    def metrics(self) -> dict[str, float]:
        """Time averages and spring use over the grid."""
        T = self.t[-1] - self.t[0]
        mean = lambda v: float(np.trapezoid(v, self.t) / T)  # noqa: E731
        xs, xsmax = self.state("station.xs"), self.design[0]
        return {
            "mean_tracking_error": mean(np.linalg.norm(self.position - self.ref[:, :3], axis=1)),
            "max_tracking_error": float(
                np.max(np.linalg.norm(self.position - self.ref[:, :3], axis=1))
            ),
            "mean_tether_force": mean(np.linalg.norm(self.f_drone, axis=1)),
            "max_tension": float(np.max(self.tension_max)),
            "xs_min": float(xs.min()),
            "xs_max": float(xs.max()),
            "stroke_used": float((xs.max() - max(xs.min(), 0.0)) / xsmax),
            "time_at_stop": mean((xs >= xsmax) | (xs <= 0.0)),
            "time_zone_I": mean(xs < self.design[4]),
            "time_zone_III": mean(xs > self.design[5]),
        }


def simulate(
    design: StationDesign | np.ndarray,
    scenario: Scenario,
    n_segments: int = 51,
    law: str = "exact",
    t_grid: np.ndarray | None = None,
    params: SystemParams | None = None,
    sharpness: float = 100.0,
    rtol: float = 1e-6,
    atol: float = 1e-6,
) -> SimulationResult:
    """Simulate the closed loop from its static equilibrium with CVODES; J = (1/T) ∫ L dt."""
    params = params or SystemParams()
    dv = design.vector if isinstance(design, StationDesign) else np.asarray(design, float)
    if not isinstance(design, StationDesign):
        StationDesign.from_vector(dv)  # validates
    ref_def = scenario.reference
    check_reach(ref_def.waypoints, params.base, params.station.L_tot)
    model = TetheredDroneModel(params, n_segments, Switching(law, sharpness))
    if t_grid is None:
        t_grid = np.arange(ref_def.t0, ref_def.tf + 0.5 * scenario.dt, scenario.dt)
    t_grid = np.asarray(t_grid, float)
    x0 = model.initial_state(dv, ref_def.sample(t_grid[:1])[0][0])

    fn = model.functions
    t, x, d = ca.SX.sym("t"), ca.SX.sym("x", model.layout.size), ca.SX.sym("d", dv.size)
    pr, vr, _ = ref_def.expression(t)
    ref = ca.vertcat(pr, vr)
    terms = fn["signals"](x=x, design=d, ref=ref)["terms"]
    dae = {"x": x, "p": d, "t": t, "ode": fn["ode"](x, d, ref), "quad": terms}
    opts = {"abstol": atol, "reltol": rtol, "max_num_steps": 200000}
    integ = ca.integrator("sim", "cvodes", dae, t_grid[0], t_grid[1:], opts)
    sol = integ(x0=x0, p=dv)
    X = np.vstack([x0, np.array(sol["xf"]).T])
    Q = np.array(sol["qf"]).T[-1]
    ps, vs, _ = ref_def.sample(t_grid)
    R = np.hstack([ps, vs])
    sig = fn["signals"].map(t_grid.size)(x=X.T, design=np.tile(dv[:, None], t_grid.size), ref=R.T)
    span = t_grid[-1] - t_grid[0]
    return SimulationResult(
        t=t_grid,
        x=X,
        layout=model.layout,
        ref=R,
        f_drone=np.array(sig["f_drone"]).T,
        torque=np.array(sig["torque"]).ravel(),
        tension_max=np.array(sig["tension"]).reshape(t_grid.size, n_segments).max(axis=1),
        cost=float(Q.sum() / span),
        cost_terms=dict(zip(("tracking", "tether_force", "torque"), (Q / span).tolist())),
        design=dv,
    )
