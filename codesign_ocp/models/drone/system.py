"""The tethered-drone system assembled from its parts (SPEC §3–§5).

A chain of N drones: station 1 stands on the base (a fixed point) and reels tether 1, which
holds drone 1; for N > 1 drone k carries station k + 1 (its mass added to the drone's), whose
tether holds drone k + 1. Each part's physics is written once in its own module — quadcopter
and controller, tether (lumped masses in `tether`, or at rest in `quasi_static`), station —
and this module connects them: the anchor of tether k is the base or drone k - 1; the tension
at the anchor loads station k's spring; drone k feels its own tether's pull and, if it carries
a station, the next tether's pull on it.

The same `ClosedLoop` is the validation model (lumped tethers, exact switching law) and the
NLP's model (tethers at rest, smoothed law): the cost integrand, the path constraints and the
rest state are defined once, here.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from functools import cached_property
from typing import Protocol

import casadi as ca
import numpy as np
from scipy.optimize import brentq

from . import station, tether
from .controller import ControllerGains, ControllerSpec, control_law, design_gains
from .quadcopter import QuadParams, rigid_body_rhs, rotor_imbalance, rotor_speeds
from .station import DESIGN_NAMES, StationParams
from .switching import EXACT, Num, Switching
from .tether import TetherForces, TetherParams
from .tether_parts import LumpedTether, TetherAtRest

DRONE_STATES = (
    "X", "Y", "Z", "vX", "vY", "vZ", "phi", "theta", "psi", "p_rate", "q_rate", "r_rate",
)  # fmt: skip
#: state magnitudes (the NLP scales by them)
DRONE_SCALES = (10, 10, 10, 2, 2, 2, 0.2, 0.2, 0.2, 0.5, 0.5, 0.5)
STATION_SCALES = {"xs": 0.2, "vxs": 0.2, "lt": 30.0, "omega": 20.0, "eint": 1.0}
#: a rest state: each position-like state is an unknown whose velocity's derivative vanishes
DRONE_REST = (
    ("X", "vX"), ("Y", "vY"), ("Z", "vZ"), ("phi", "p_rate"), ("theta", "q_rate"),
    ("psi", "r_rate"),
)  # fmt: skip
#: the station at rest: lt is unknown and the pulley at rest (vxs' derivative vanishes, or
#: without the pulley's inertia xs' own); xs is set mid-zone, omega and eint are zero
STATION_REST = {True: (("lt", "vxs"),), False: (("lt", "xs"),)}
REF_NAMES: tuple[str, ...] = ("X_ref", "Y_ref", "Z_ref", "vX_ref", "vY_ref", "vZ_ref")
COST_TERMS = ("tracking", "tether_force", "torque")


@dataclass(frozen=True)
class CostWeights:
    """Weights of the cost integrand of SPEC §3.4 [R]."""

    wp: float = 1.0  # [1/m^2] tracking
    wF: float = 1.0  # tether force on the drone, relative to its weight
    wT: float = 0.1  # winch torque, relative to T_max


@dataclass(frozen=True)
class SystemParams:
    """Every fixed parameter of a configuration: the parts' constants, the base position, the
    number of drones in the chain and the mass of a station riding on a drone."""

    quad: QuadParams = field(default_factory=QuadParams)
    tether: TetherParams = field(default_factory=TetherParams)
    station: StationParams = field(default_factory=StationParams)
    controller: ControllerSpec = field(default_factory=ControllerSpec)
    weights: CostWeights = field(default_factory=CostWeights)
    base: tuple[float, float, float] = (0.0, 0.0, 0.0)
    n_drones: int = 1
    station_mass: float = 2.0  # [R] SPEC §5: the on-drone station's mass

    def __post_init__(self) -> None:
        if int(self.n_drones) != self.n_drones or self.n_drones < 1:
            raise ValueError(f"n_drones: an integer >= 1 is needed, got {self.n_drones}")
        if len(self.base) != 3:
            raise ValueError(f"base: three coordinates are needed, got {self.base}")
        gz = self.tether.ground_z
        if gz is not None and self.base[2] < gz:
            raise ValueError(f"base: {list(self.base)} is below the ground (z = {gz:g} m)")
        if self.station_mass < 0:
            raise ValueError(f"station_mass: must be >= 0, got {self.station_mass}")

    def drone_quad(self, k: int) -> QuadParams:
        """Drone k's constants: a drone that carries the next station is heavier by it."""
        if k < self.n_drones:
            return replace(self.quad, md=self.quad.md + self.station_mass)
        return self.quad


class TetherModel(Protocol):
    """A representation of one tether in the closed loop (dynamic lumped, or at rest)."""

    kind: str
    n_states: int
    n_unknowns: int

    def state_names(self, suffix: str = "") -> list[str]: ...
    def state_scales(self) -> list[float]: ...
    def unknown_names(self, suffix: str = "") -> list[str]: ...
    def unknown_scales(self) -> list[float]: ...
    def unknown_bounds(self) -> list[tuple[float, float]]: ...
    def rest_pairs(self, suffix: str = "") -> list[tuple[str, str]]: ...
    def rest_guess(
        self, span: float, rise: float, l_free: float, anchor_z: float = 0.0
    ) -> tuple[np.ndarray, np.ndarray]: ...
    def evaluate(
        self, xi, z, anchor_pos, anchor_vel, end_pos, end_vel, l_free, switching
    ) -> TetherForces: ...
    def anchor_acceleration(self, anchor_pos: Num, end_pos: Num, anchor_acc: Num) -> Num: ...


def drone_closed_loop(
    xd: Num, ref: Num, f_ext: Num, gains: ControllerGains, qp: QuadParams, switching: Switching
) -> Num:
    """Drone state derivative under its controller and an external inertial force."""
    u_cmd = control_law(xd, ref[0:3], ref[3:6], gains, qp, switching)
    omega, u = rotor_speeds(u_cmd, qp, switching)
    return rigid_body_rhs(xd, u, rotor_imbalance(omega), f_ext, qp)


@dataclass(frozen=True)
class PathLimit:
    """A limit that holds along the whole flight: lb <= expr <= ub (scale for the NLP)."""

    name: str
    expr: Num
    lb: float
    ub: float
    scale: float


@dataclass(frozen=True)
class ClosedLoop:
    """N drones, their controllers, tethers and stations as one ODE (and, for tethers with
    algebraic unknowns, their residuals): ẋ = f(x, z, design, ref), 0 = g(x, z, design).

    ``design`` stacks one station design [xsmax, r, KINT, KPROP, XI, XII] per station, ``ref``
    one [Pref, Vref] per drone.
    """

    params: SystemParams = field(default_factory=SystemParams)
    tether: TetherModel = field(default_factory=lambda: LumpedTether(TetherParams()))
    switching: Switching = EXACT

    # ---- layout --------------------------------------------------------------------------
    @property
    def n_drones(self) -> int:
        return self.params.n_drones

    def suffix(self, k: int) -> str:
        """Name suffix of drone / station / tether k (none for a single drone)."""
        return "" if self.n_drones == 1 else f"_{k}"

    @cached_property
    def blocks(self) -> dict[str, slice]:
        """State blocks in order: drone k, station k, tether k for k = 1..N."""
        out, i = {}, 0
        for k in range(1, self.n_drones + 1):
            ns = len(station.state_names(self.params.station))
            for part, n in (("drone", 12), ("station", ns), ("tether", self.tether.n_states)):
                out[f"{part}{k}"] = slice(i, i + n)
                i += n
        return out

    @cached_property
    def state_names(self) -> list[str]:
        names = []
        for k in range(1, self.n_drones + 1):
            s = self.suffix(k)
            names += [n + s for n in DRONE_STATES]
            names += [n + s for n in station.state_names(self.params.station)]
            names += self.tether.state_names(s)
        return names

    @cached_property
    def state_scales(self) -> list[float]:
        one = list(DRONE_SCALES) + [
            STATION_SCALES[n] for n in station.state_names(self.params.station)
        ]
        return (one + list(self.tether.state_scales())) * self.n_drones

    @cached_property
    def unknown_names(self) -> list[str]:
        return [
            n
            for k in range(1, self.n_drones + 1)
            for n in self.tether.unknown_names(self.suffix(k))
        ]

    @cached_property
    def unknown_scales(self) -> list[float]:
        return list(self.tether.unknown_scales()) * self.n_drones

    @cached_property
    def unknown_bounds(self) -> list[tuple[float, float]]:
        return list(self.tether.unknown_bounds()) * self.n_drones

    @property
    def nx(self) -> int:
        return len(self.state_names)

    @property
    def nz(self) -> int:
        return len(self.unknown_names)

    @property
    def n_design(self) -> int:
        return len(DESIGN_NAMES) * self.n_drones

    def index(self, name: str) -> int:
        return self.state_names.index(name)

    @cached_property
    def gains(self) -> tuple[ControllerGains, ...]:
        """Pole-placed gains of every drone (for its own mass)."""
        p = self.params
        return tuple(
            design_gains(p.drone_quad(k), p.controller) for k in range(1, self.n_drones + 1)
        )

    # ---- the closed loop at one instant ---------------------------------------------------
    def signals(self, x: Num, z: Num, design: Num, ref: Num) -> dict[str, Num]:
        """Every signal at one instant: ``xdot``, ``residual`` and those of the cost,
        constraints and figures (one column entry per drone or station where it applies)."""
        p, b, n = self.params, self.blocks, len(DESIGN_NAMES)
        nz1 = self.tether.n_unknowns
        drones = [x[b[f"drone{k}"]] for k in range(1, self.n_drones + 1)]
        links = []
        for k in range(1, self.n_drones + 1):
            xst, xi = x[b[f"station{k}"]], x[b[f"tether{k}"]]
            zk = z[(k - 1) * nz1 : k * nz1] if nz1 else ca.SX(0, 1)
            dk = design[(k - 1) * n : k * n]
            if k == 1:
                a_pos, a_vel = ca.DM(p.base), ca.DM.zeros(3)
            else:
                a_pos, a_vel = drones[k - 2][0:3], drones[k - 2][3:6]
            l_free = x[self.index("lt" + self.suffix(k))] + x[self.index("xs" + self.suffix(k))]
            tf = self.tether.evaluate(
                xi, zk, a_pos, a_vel, drones[k - 1][0:3], drones[k - 1][3:6], l_free,
                self.switching,
            )  # fmt: skip
            st = station.station_rhs(xst, ca.norm_2(tf.f_anchor), dk, p.station, self.switching)
            links.append((tf, st))
        xdot, f_drone, acc = [], [], []
        for k in range(1, self.n_drones + 1):
            f_ext = links[k - 1][0].f_end
            if k < self.n_drones:  # the station it carries is pulled by the next tether
                f_ext = f_ext + links[k][0].f_anchor
            f_drone.append(f_ext)
            xd_dot = drone_closed_loop(
                drones[k - 1], ref[6 * (k - 1) : 6 * k], f_ext, self.gains[k - 1],
                p.drone_quad(k), self.switching,
            )  # fmt: skip
            tf, st = links[k - 1]
            xi_dot = tf.xi_dot
            if k > 1:  # tether states relative to an accelerating anchor (drone k - 1)
                xi_dot = xi_dot - self.tether.anchor_acceleration(
                    drones[k - 2][0:3], drones[k - 1][0:3], acc[-1]
                )
            acc.append(xd_dot[3:6])
            xdot += [xd_dot, st.s_dot, xi_dot]
        col = lambda key: ca.vertcat(*[getattr(st, key) for _, st in links])  # noqa: E731
        return {
            "xdot": ca.vertcat(*xdot),
            "residual": ca.vertcat(*[tf.residual for tf, _ in links]),
            "f_drone": ca.vertcat(*f_drone),  # net tether force on each drone
            "f_base": links[0][0].f_anchor,
            # each tether's force on its anchor (the base, or the station on drone k - 1) and
            # on its drone: the tensions at both ends
            "f_anchor": ca.vertcat(*[tf.f_anchor for tf, _ in links]),
            "f_end": ca.vertcat(*[tf.f_end for tf, _ in links]),
            "tension": ca.vertcat(*[tf.tension for tf, _ in links]),
            "tension_max": ca.vertcat(*[ca.mmax(tf.tension) for tf, _ in links]),
            "clearance": ca.vertcat(*[tf.clearance for tf, _ in links]),
            "torque": col("torque"),
            "error": col("error"),
            "f_stop": col("f_stop"),
        }

    def station_states(self, x: Num, name: str) -> Num:
        """One station state (``xs``, ``lt``, ...) of every station, as a column."""
        return ca.vertcat(
            *[x[self.index(name + self.suffix(k))] for k in range(1, self.n_drones + 1)]
        )

    def cost_terms(self, x: Num, sig: dict[str, Num], ref: Num) -> Num:
        """[tracking, tether force, torque] terms of the integrand of SPEC §3.4, summed over
        the drones and the stations, weights applied."""
        p = self.params
        w = p.weights
        track, force = 0, 0
        for k in range(1, self.n_drones + 1):
            xd = x[self.blocks[f"drone{k}"]]
            qp = p.drone_quad(k)
            track += w.wp * ca.sumsqr(xd[0:3] - ref[6 * (k - 1) : 6 * (k - 1) + 3])
            force += w.wF * ca.sumsqr(sig["f_drone"][3 * (k - 1) : 3 * k]) / (qp.md * qp.g) ** 2
        torque = w.wT * ca.sumsqr(sig["torque"] / p.station.T_max)
        return ca.vertcat(track, force, torque)

    def path_limits(self, x: Num, sig: dict[str, Num], design: Num) -> list[PathLimit]:
        """The limits of SPEC §3.4 along the flight: every tension <= Fmax/2, 0 <= xs <= xsmax
        and lt <= L_tot for every station, and (with a ground) every tether's lowest point
        beyond the clearance radius from its anchor at least the clearance above the ground."""
        p, n = self.params, len(DESIGN_NAMES)
        fmax, L_tot = p.tether.f_max, p.station.L_tot
        xs, lt = self.station_states(x, "xs"), self.station_states(x, "lt")
        xsmax = ca.vertcat(*[design[k * n] for k in range(self.n_drones)])
        return [
            PathLimit("tension", sig["tension"], -np.inf, fmax / 2, fmax / 2),
            PathLimit("spring_stroke", xs - xsmax, -np.inf, 0.0, 0.1),
            PathLimit("spring_stroke_min", xs, 0.0, np.inf, 0.1),
            # the winch cannot unwind more than the whole tether (the drum radius needs
            # lw = L_tot - lt >= 0), less what the NLP keeps in reserve
            PathLimit("tether_unwound", lt - (L_tot - p.station.drum_reserve), -np.inf, 0.0,
                      10.0),  # fmt: skip
        ] + ([
            PathLimit("ground_clearance", sig["clearance"], p.tether.ground_clearance, np.inf,
                      1.0)
        ] if p.tether.ground_z is not None else [])  # fmt: skip

    @cached_property
    def functions(self) -> dict[str, ca.Function]:
        """SX Functions of (x, z, design, ref): ``ode``, ``residual``, ``cost`` (the three
        terms), ``limits`` (every path limit stacked) and ``signals``."""
        x, z = ca.SX.sym("x", self.nx), ca.SX.sym("z", self.nz)
        d, r = ca.SX.sym("design", self.n_design), ca.SX.sym("ref", 6 * self.n_drones)
        sig = self.signals(x, z, d, r)
        args, names = [x, z, d, r], ["x", "z", "design", "ref"]
        limits = self.path_limits(x, sig, d)
        keys = ["f_drone", "f_base", "f_anchor", "f_end", "tension_max", "torque", "error",
                "f_stop", "clearance"]  # fmt: skip
        return {
            "ode": ca.Function("ode", args, [sig["xdot"]], names, ["xdot"]),
            "residual": ca.Function("residual", args, [sig["residual"]], names, ["g"]),
            "cost": ca.Function("cost", args, [self.cost_terms(x, sig, r)], names, ["terms"]),
            "limits": ca.Function(
                "limits", args, [ca.vertcat(*[lim.expr for lim in limits])], names, ["values"]
            ),
            "signals": ca.Function("signals", args, [sig[k] for k in keys], names, keys),
        }

    def limit_margins(self, x: Num, z: Num, design: Num, ref: Num, skip=()) -> Num:
        """Every path limit as scaled margins, >= 0 where it holds (for a sampled search);
        the limits named in `skip` left out."""
        sig = self.signals(x, z, design, ref)
        out = []
        for lim in self.path_limits(x, sig, design):
            if lim.name in skip:
                continue
            if np.isfinite(lim.ub):
                out.append((lim.ub - lim.expr) / lim.scale)
            if np.isfinite(lim.lb):
                out.append((lim.expr - lim.lb) / lim.scale)
        return ca.vertcat(*out)

    def limit_rows(self) -> list[tuple[str, int, float, float]]:
        """(name, size, lb, ub) of each path limit in the order of ``functions["limits"]``."""
        x, z = ca.SX.sym("x", self.nx), ca.SX.sym("z", self.nz)
        d, r = ca.SX.sym("design", self.n_design), ca.SX.sym("ref", 6 * self.n_drones)
        lims = self.path_limits(x, self.signals(x, z, d, r), d)
        return [(lim.name, int(lim.expr.numel()), lim.lb, lim.ub) for lim in lims]

    # ---- the rest state -----------------------------------------------------------------
    @cached_property
    def rest_roles(self) -> tuple[list[int], list[int], list[int]]:
        """(unknown states, states fixed at zero, states whose derivative vanishes) of a rest
        state; every xs is set mid-zone."""
        unknown, moving = [], []
        station_rest = STATION_REST[self.params.station.pulley_inertia]
        for k in range(1, self.n_drones + 1):
            s = self.suffix(k)
            pairs = [(a + s, b + s) for a, b in DRONE_REST + station_rest]
            for a, v in pairs + self.tether.rest_pairs(s):
                unknown.append(self.index(a))
                moving.append(self.index(v))
        xs = {self.index("xs" + self.suffix(k)) for k in range(1, self.n_drones + 1)}
        zero = [i for i in moving if i not in xs] + [
            self.index(n + self.suffix(k))
            for k in range(1, self.n_drones + 1)
            for n in ("omega", "eint")
        ]
        return unknown, sorted(zero), moving

    def rest_residual(self, x: Num, z: Num, design: Num, ref: Num, algebraic: bool = True) -> Num:
        """At rest (velocities, winch speeds and integrals zero): the accelerations, the
        algebraic residuals (unless `algebraic` is False: where they hold anyway) and each
        spring's distance from the middle of its zone II (divided by 0.05 m); zero at the rest
        state."""
        _, _, moving = self.rest_roles
        sig = self.signals(x, z, design, ref)
        xs, lt = self.station_states(x, "xs"), self.station_states(x, "lt")
        mid = [
            xs[k] - self.zone_middle(design[len(DESIGN_NAMES) * k :], lt[k])
            for k in range(self.n_drones)
        ]
        res = sig["residual"] if algebraic else ca.SX(0, 1)
        return ca.vertcat(sig["xdot"][moving], res, ca.vertcat(*mid) / 0.05)

    def zone_middle(self, design: Num, lt: Num) -> Num:
        """The middle of zone II, (XI(lt) + XII(lt)) / 2."""
        return 0.5 * sum(station.thresholds(design, lt, self.params.station, self.switching))

    def rest_equations(self, design: Num, p_ref: np.ndarray) -> tuple[ca.SX, Num, Num]:
        """The rest state as equations in the unknowns u (positions, attitudes, unwound
        lengths, node positions, algebraic unknowns): (u, x(u), residual(u)), each spring set
        in the middle of its zone II, every velocity, winch speed and integral zero; `design`
        may be a symbol (the rest state as an implicit function of the design)."""
        unknown, _, moving = self.rest_roles
        u = ca.SX.sym("u", len(unknown) + self.nz)
        x = ca.SX.zeros(self.nx)
        for j, i in enumerate(unknown):
            x[i] = u[j]
        lt = self.station_states(x, "lt")
        for k in range(self.n_drones):
            x[self.blocks[f"station{k + 1}"].start] = self.zone_middle(design[6 * k :], lt[k])
        ref = ca.DM(np.hstack([np.r_[p, 0, 0, 0] for p in p_ref]))
        sig = self.signals(x, u[len(unknown) :], design, ref)
        return u, x, ca.vertcat(sig["xdot"][moving], sig["residual"])

    def rest_state(self, design: np.ndarray, p_ref: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The static equilibrium of SPEC §3.3 for a numeric design (6 per station, or 6
        shared): every drone hovering under its controller at its reference p_ref (N x 3; it
        settles off it: the position loops have no integral action, and a drone whose tethers
        pull harder than its tilt limit can hold settles where they pull less — drone 1 of
        two_drones.yaml 11.5 m short at the initial design, at 20 deg), the tethers at rest,
        each spring in the middle of its zone II (so the tension at its anchor equals ks·xs),
        the winches at rest, the integrals zero. Newton on the whole loop at rest from the
        catenaries that balance the springs with the drones at their references.
        Returns (x0, z0)."""
        d = self.design_vector(design)
        p_ref = np.asarray(p_ref, float).reshape(self.n_drones, 3)
        unknown, _, _ = self.rest_roles
        x0, z0 = self.rest_guess(d, p_ref)
        u, x, res = self.rest_equations(ca.DM(d), p_ref)
        solver = ca.rootfinder("rest", "newton", ca.Function("r", [u], [res]), tether.NEWTON_OPTS)
        us = solver(np.r_[x0[unknown], z0])
        r = np.array(ca.Function("r", [u], [res])(us)).ravel()
        if not np.all(np.isfinite(r)) or np.abs(r).max() > 1e-6:
            raise ValueError(
                "design: no rest state at the first waypoints (the loop at rest did not "
                f"converge: residual {np.abs(r).max():.3g})"
            )
        xf = np.array(ca.Function("x", [u], [x])(us)).ravel()
        return xf, np.array(us).ravel()[len(unknown) :]

    def design_vector(self, design) -> np.ndarray:
        """One design per station (a shared design is repeated)."""
        d = np.array(getattr(design, "vector", design), dtype=float).ravel()
        if d.size == len(DESIGN_NAMES):
            d = np.tile(d, self.n_drones)
        if d.size != self.n_design:
            raise ValueError(f"design: expected {self.n_design} values, got {d.size}")
        return d

    def rest_guess(self, design: np.ndarray, p_ref: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """A start for the rest state: drones at their references, level, each tether at rest
        with the free length that balances its spring in the middle of zone II.

        Lumped (dynamic) tethers: the drones, stations and free lengths where the same loop
        with its tethers at rest settles (a few unknowns per tether, converging from the
        references), each chain at rest between them. From the references, the stiff chains'
        Newton diverges once one drone is pulled by two tethers (N > 1): each drone settles
        off its reference by about the pull / 20 N/m, and a chain of 10^5 N/m springs
        linearised at the wrong ends steps far outside."""
        p, b = self.params, self.blocks
        if self.tether.kind == "dynamic":
            chain = ClosedLoop(
                p, TetherAtRest(p.tether, self.tether.segments), Switching("smooth", 1e3)
            )
            settled, _ = chain.rest_state(design, p_ref)
            x0, z0 = np.zeros(self.nx), []
            anchor = np.asarray(p.base, float)
            for k in range(1, self.n_drones + 1):
                for part in ("drone", "station"):
                    x0[b[f"{part}{k}"]] = settled[chain.blocks[f"{part}{k}"]]
                end = x0[b[f"drone{k}"].start : b[f"drone{k}"].start + 3]
                i = b[f"station{k}"].start
                d = end - anchor
                span, rise = float(np.hypot(d[0], d[1])), float(d[2])
                xi, zk = self.tether.rest_guess(span, rise, x0[i] + x0[i + 2], float(anchor[2]))
                x0[b[f"tether{k}"]] = xi
                z0.append(zk)
                anchor = end.copy()
            return x0, np.concatenate(z0)
        x0, z0 = np.zeros(self.nx), []
        anchor = np.asarray(p.base, float)
        for k in range(1, self.n_drones + 1):
            dk = design[6 * (k - 1) : 6 * k]
            x0[b[f"drone{k}"].start : b[f"drone{k}"].start + 3] = p_ref[k - 1]
            span, rise, l_free = balanced_link(dk, anchor, p_ref[k - 1], p, self.tether)
            xs = float(self.zone_middle(dk, l_free))
            s = self.suffix(k)
            x0[self.index("xs" + s)], x0[self.index("lt" + s)] = xs, l_free - xs
            xi, zk = self.tether.rest_guess(span, rise, l_free, float(anchor[2]))
            x0[b[f"tether{k}"]] = xi
            z0.append(zk)
            anchor = p_ref[k - 1]
        return x0, np.concatenate(z0) if z0 else np.zeros(0)


def balanced_link(
    design: np.ndarray, anchor: np.ndarray, end: np.ndarray, p: SystemParams, model: TetherModel
) -> tuple[float, float, float]:
    """(span, rise, free length) of the static catenary from `anchor` to `end` that pulls the
    anchor with ks·xs_mid (the spring in the middle of zone II)."""
    d = np.asarray(end, float) - np.asarray(anchor, float)
    span, rise = float(np.hypot(d[0], d[1])), float(d[2])
    segs = getattr(model, "segments", 51) or 51
    ea = p.tether.effective_EA(segs)
    ks = float(station.spring_stiffness(design[0], p.station))

    def tension_gap(L):
        cat = tether.elastic_catenary(span, rise, L, p.tether.rho * p.tether.g, ea)
        return np.linalg.norm(cat.f_start) - ks * 0.5 * float(
            sum(station.thresholds(design, L, p.station))
        )

    chord = float(np.hypot(span, rise))
    lo, hi = chord / (1 + 10 * ks * design[0] / ea), chord * 1.5  # from taut to slack
    if tension_gap(hi) > 0:
        # the gap is not monotone in the free length (a very slack tether hangs below the
        # anchor and pulls harder again): take the first sign change on a grid
        grid = np.linspace(lo, hi, 400)
        vals = np.array([_or_nan(tension_gap, L) for L in grid])
        sv = np.sign(vals)  # NaN where the catenary solver failed (very slack): skipped
        k = np.nonzero(sv[:-1] * sv[1:] < 0)[0]
        if not k.size:
            raise ValueError("design: the spring cannot balance the static tether tension")
        lo, hi = grid[k[0]], grid[k[0] + 1]
    return span, rise, brentq(tension_gap, lo, hi, xtol=1e-10)


def _or_nan(f, x: float) -> float:
    try:
        return float(f(x))
    except RuntimeError:
        return np.nan


__all__ = [
    "ClosedLoop",
    "CostWeights",
    "SystemParams",
    "StationParams",
    "drone_closed_loop",
]
