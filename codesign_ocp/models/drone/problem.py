"""The tethered-drone co-design Problem (SPEC §3.3–§3.4): plant xp = [xsmax, r], control
xc = [KINT, KPROP, XI, XII], the closed loop of drone, tether and winch-spring station.

Three tether models for the NLP:

- ``quasi_static`` (default): the ``segments``-segment lumped chain of the validation model in
  static equilibrium at every instant (its axial modes, near 10³ rad/s, are two orders faster
  than the drone and the winch). Its statics has two unknowns (horizontal tension H, vertical
  tension of the first segment), found by a fixed number of Newton steps inside the
  expression from the continuous catenary: closed expressions of the drone position and the
  free length, no stiff mode, no extra unknowns, the same cost for 10 or 51 segments.
- ``catenary``: the continuous elastic catenary (the chain's limit of many segments), the same
  way (two unknowns H, VA by Newton steps from the inextensible catenary).
- ``dynamic``: the lumped-mass tether of the validation model, 4 (Ns - 1) node states (stiff).

With a ground at the base (``tether.ground_z``), a slack tether lies on it up to a touchdown
point instead of hanging below the base.

The initial state is the static equilibrium of the loop at the first waypoint (SPEC §3.3), as
boundary constraints of the design: when the design changes, the start stays at rest.
All switches are smoothed with one NLP parameter ``sharpness`` (continuation without rebuild).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import casadi as ca
import numpy as np

from ...problem import Problem
from . import station, tether
from .reference import check_reach
from .station import DESIGN_NAMES, StationDesign
from .switching import Switching, softplus
from .system import (
    CODESIGN_60S,
    REF_NAMES,
    Scenario,
    SystemParams,
    TetheredDroneModel,
    drone_closed_loop,
)
from .tether import catenary_start

XP_UNITS = {"xsmax": "m", "r": "m", "KINT": "1/s^2", "KPROP": "1/s", "XI": "m", "XII": "m"}
#: state scales (magnitudes IPOPT sees as O(1))
DRONE_SCALES = (10, 10, 10, 2, 2, 2, 0.2, 0.2, 0.2, 0.5, 0.5, 0.5)
STATION_SCALES = {"xs": 0.2, "vxs": 0.2, "lt": 30.0, "omega": 20.0, "eint": 1.0}
DRONE_STATES = (
    "X", "Y", "Z", "vX", "vY", "vZ", "phi", "theta", "psi", "p_rate", "q_rate", "r_rate",
)  # fmt: skip
# the states that are fixed at zero at the start (the loop at rest)
AT_REST = ("vX", "vY", "vZ", "p_rate", "q_rate", "r_rate", "vxs", "omega", "eint")


@dataclass
class DroneProblemConfig:
    """How the co-design NLP is posed (defaults: SPEC §3.4's 60 s scenario)."""

    params: SystemParams = field(default_factory=SystemParams)
    scenario: Scenario = CODESIGN_60S
    N: int = 300
    tether_model: str = "quasi_static"  # or "catenary", "dynamic"
    segments: int = 10
    catenary_newton_steps: int = 6
    sharpness: float = 100.0
    design: StationDesign = field(default_factory=StationDesign)
    # the end stops of the spring as stiff one-sided springs (k_stop); False: no stop force in
    # the NLP, the stroke 0 <= xs <= xsmax is a path constraint instead (at the optimum the
    # stop force is zero, SPEC §3.4; the smoothed stops push before contact and are stiff)
    stops: bool = False

    def __post_init__(self) -> None:
        if self.tether_model not in ("quasi_static", "catenary", "dynamic"):
            raise ValueError(
                f"tether: 'quasi_static', 'catenary' or 'dynamic', got {self.tether_model!r}"
            )
        tether.check_segments(self.segments)
        if int(self.N) != self.N or self.N < 1:
            raise ValueError(f"N: a positive integer is needed, got {self.N}")
        if int(self.catenary_newton_steps) != self.catenary_newton_steps or (
            self.catenary_newton_steps < 1
        ):
            raise ValueError(
                "catenary_newton_steps: an integer >= 1 is needed, got "
                f"{self.catenary_newton_steps}"
            )
        if not self.sharpness > 0:
            raise ValueError(f"sharpness: must be positive, got {self.sharpness}")
        check_reach(self.scenario.reference.waypoints, self.params.base, self.params.station.L_tot)
        gz = self.params.tether.ground_z
        if self.tether_model != "dynamic" and gz is not None and gz != self.params.base[2]:
            raise ValueError(
                "tether.ground_z: the NLP's tether at rest models a ground at the "
                f"base's height {self.params.base[2]} only (or none), got {gz}"
            )


# ------------------------------------------------------------------ quasi-static tether
def catenary_end(H, VA, L, w, EA):
    """Planar end point (x, y) of the elastic catenary of unstretched length L from (0, 0)."""
    VB = VA + w * L
    x = H * L / EA + H / w * (ca.asinh(VB / H) - ca.asinh(VA / H))
    y = (VA * L + 0.5 * w * L**2) / EA + (ca.sqrt(H**2 + VB**2) - ca.sqrt(H**2 + VA**2)) / w
    return x, y


@dataclass
class QuasiStaticTether:
    """End forces of the tether in static equilibrium between base and drone, as closed
    expressions (no unknowns in the NLP).

    ``segments`` = 0: the continuous elastic catenary, by ``catenary_steps`` Newton steps from
    `catenary_start`. ``segments`` = Ns > 0: the Ns-segment lumped chain of the validation
    model at rest. Its statics has two unknowns too: with H the horizontal tension and V0 the
    vertical tension of the first segment, segment i carries V0 + i m g (m the node mass),
    its direction and stretched length ls (1 + T_i / EA) follow, and the sum of the segments
    must reach the drone — a discrete catenary, solved by ``chain_steps`` Newton steps from
    the continuous one (the same smoothness and cost as the catenary, for any Ns).
    """

    tp: tether.TetherParams
    segments: int
    catenary_steps: int = 6
    chain_steps: int = 2  # from the catenary's solution: 1e-8 relative (tests)
    # a ground at the base's height (tp.ground_z not None): a slack tether lies on it from the
    # base to a touchdown point and hangs from there (the mooring-line catenary; for the
    # chain: segments whose vertical tension would be negative lie flat); the switch between
    # hanging and lying is smoothed by `switching`
    switching: Switching | None = None

    @property
    def w(self) -> float:
        return self.tp.rho * self.tp.g

    @property
    def EA(self) -> float:
        return self.tp.effective_EA(max(self.segments, 1))

    def _newton(self, name, steps, end, z0, span, rise, L):
        """`steps` Newton steps on end(H, V, L, switching) = (span, rise) from z0 = (H, V);
        the sharpness is an input of the step Function (a symbol in the NLP)."""
        z = ca.SX.sym("z", 2)
        ps = ca.SX.sym("p", 4)  # span, rise, length, sharpness
        sw = self.switching or Switching("exact")
        x, y = end(z[0], z[1], ps[2], Switching(sw.law, ps[3]))
        r = ca.vertcat(x - ps[0], y - ps[1])
        J = ca.jacobian(r, z)
        det = J[0, 0] * J[1, 1] - J[0, 1] * J[1, 0]
        det = ca.if_else(ca.fabs(det) > 1e-200, det, 1e-200)
        dz = ca.vertcat(J[1, 1] * r[0] - J[0, 1] * r[1], -J[1, 0] * r[0] + J[0, 0] * r[1]) / det
        # far from the solution (states an integrator tries) keep H > 0 and the step bounded;
        # inactive near the solution, where the steps are small
        size = 0.5 * (ca.fabs(z[0]) + ca.fabs(z[1]))
        dz = ca.vertcat(ca.fmin(dz[0], 0.5 * z[0]), ca.fmin(ca.fmax(dz[1], -size), size))
        step = ca.Function(name, [z, ps], [z - dz, r])
        zk, p = z0, ca.vertcat(span, rise, L, sw.sharpness)
        for _ in range(steps):
            zk = step(zk, p)[0]
        return zk, step(zk, p)[1]

    def catenary(self, span, rise, L):
        """(H, VA) of the continuous elastic catenary, and the end residual."""
        H, VA = catenary_start(span, rise, L, self.w, self.EA, ground=self.tp.ground_z is not None)
        return self._newton(
            "catenary_newton", self.catenary_steps, self._end, ca.vertcat(H, VA), span, rise, L
        )

    def chain(self, span, rise, L):
        """(H, V0) of the lumped chain at rest, and the end residual."""
        z, _ = self.catenary(span, rise, L)
        W = self.w * L / self.segments
        return self._newton(
            "chain_newton",
            self.chain_steps,
            self._chain_end,
            ca.vertcat(z[0], z[1] + 0.5 * W),
            span,
            rise,
            L,
        )

    def _on_ground(self, VA, sw: Switching | None = None):
        """Vertical tension at the base with the ground taking any downward part, and the
        length lying on the ground."""
        if self.tp.ground_z is None:
            return VA, 0
        sw = sw or self.switching or Switching("exact")
        VAe = sw.max0(VA, self.tp.tension_scale)
        return VAe, (VAe - VA) / self.w

    def _end(self, H, VA, L, sw: Switching | None = None):
        VAe, on_ground = self._on_ground(VA, sw)
        x, y = catenary_end(H, VAe, L - on_ground, self.w, self.EA)
        return on_ground * (1 + H / self.EA) + x, y

    def _chain_verticals(self, V0, L, sw: Switching | None = None):
        """Vertical tension of every segment (a row), flat (zero) where lying on the ground.

        Smooth law: the corner of max(V, 0) is rounded over a quarter of a node's weight
        whatever the sharpness (a discrete chain touches down node by node; a sharper corner
        makes the fixed Newton steps jump between segments)."""
        n = self.segments
        W = self.w * L / n
        V = V0 + ca.DM(np.arange(n)).T * W
        if self.tp.ground_z is None:
            return V
        sw = sw or self.switching or Switching("exact")
        return ca.fmax(V, 0) if sw.law == "exact" else softplus(V, 0.25 * W)

    def _chain_end(self, H, V0, L, sw: Switching | None = None):
        V = self._chain_verticals(V0, L, sw)
        T = ca.sqrt(H**2 + V**2)
        stretch = (L / self.segments) * (1 + T / self.EA) / T
        return ca.sum2(stretch * H), ca.sum2(stretch * V)

    def planar_forces(self, span, rise, L):
        """(force on base, force on drone, [tension at base, tension at drone]) in the plane.

        With a ground, a tether longer than span + rise cannot lie straight on it and hang to
        the end: the excess (beyond 0.99 (span + rise)) is taken as piled up on the ground,
        without tension."""
        if self.tp.ground_z is not None:
            sw = self.switching or Switching("exact")
            L = L - sw.max0(L - 0.99 * (span + rise), 1.0)
        if self.segments == 0:
            z, _ = self.catenary(span, rise, L)
            H, VA = z[0], z[1]
            VB = VA + self.w * L
            VAe, _ = self._on_ground(VA)
            fa, fe = ca.vertcat(H, VAe), -ca.vertcat(H, VB)
            return fa, fe, ca.vertcat(ca.sqrt(H**2 + VAe**2), ca.sqrt(H**2 + VB**2))
        z, _ = self.chain(span, rise, L)
        H, V = z[0], self._chain_verticals(z[1], L)
        half = 0.5 * self.w * L / self.segments  # the end nodes carry half a segment each
        fa = ca.vertcat(H, V[0] - half)
        fe = -ca.vertcat(H, V[-1] + half)
        return fa, fe, ca.vertcat(ca.sqrt(H**2 + V[0] ** 2), ca.sqrt(H**2 + V[-1] ** 2))


def _plane(base, pos, vel):
    d = pos - base
    span = ca.sqrt(d[0] ** 2 + d[1] ** 2 + 1e-12)
    axis = ca.vertcat(d[0] / span, d[1] / span, 0)
    span_dot = (d[0] * vel[0] + d[1] * vel[1]) / span
    return span, d[2], axis, span_dot


def _to_3d(f, axis):
    return axis * f[0] + ca.vertcat(0, 0, f[1])


# ------------------------------------------------------------------ the Problem
@dataclass
class DroneModelParts:
    """Symbols and expressions the builder and the tools share."""

    x: ca.SX
    design: ca.SX
    ref: ca.SX
    xdot: ca.SX
    f_drone: ca.SX
    torque: ca.SX
    tensions: ca.SX
    state_names: list[str]
    scales: list[float]
    # boundary residuals of the rest equilibrium (for the initial state), and the states
    # they determine
    rest_rows: ca.SX


def model_parts(cfg: DroneProblemConfig, sharpness) -> DroneModelParts:
    """The closed-loop model of the NLP as SX expressions of (x, design, ref)."""
    p = cfg.params
    if not cfg.stops:
        p = replace(p, station=replace(p.station, k_stop=1e-12))
    sw = Switching("smooth", sharpness)
    base = ca.DM(p.base)
    d = ca.SX.sym("design", len(DESIGN_NAMES))
    ref = ca.SX.sym("ref", len(REF_NAMES))
    names = list(DRONE_STATES) + list(station.STATE_NAMES)
    scales = list(DRONE_SCALES) + [STATION_SCALES[n] for n in station.STATE_NAMES]
    if cfg.tether_model in ("quasi_static", "catenary"):
        x = ca.SX.sym("x", len(names))
        xd, xst = x[0:12], x[12:17]
        qs = QuasiStaticTether(
            p.tether,
            cfg.segments if cfg.tether_model == "quasi_static" else 0,
            cfg.catenary_newton_steps,
            switching=sw,
        )
        l_free = xst[0] + xst[2]
        span, rise, axis, _ = _plane(base, xd[0:3], xd[3:6])
        fa, fe, ten = qs.planar_forces(span, rise, l_free)
        f_base, f_drone = _to_3d(fa, axis), _to_3d(fe, axis)
        f_w = ca.norm_2(f_base)
        st = station.station_rhs(xst, f_w, d, p.station, sw)
        xdd = drone_closed_loop(xd, ref, f_drone, _gains(p), p.quad, sw)
        xdot = ca.vertcat(xdd, st.s_dot)
        rest = ca.vertcat(xdd[3:6], xdd[9:12], st.s_dot[1])
        tensions = ten
    else:
        model = TetheredDroneModel(p, cfg.segments, sw)
        tnames = tether.state_names(cfg.segments)
        names += [f"n{nm.replace('node', '').replace('.', '_')}" for nm in tnames]
        scales += [10.0, 1.0, 10.0, 1.0] * (cfg.segments - 1)
        x = ca.SX.sym("x", len(names))
        sig = model.signals(x, d, ref)
        xdot, f_drone, st_torque = sig["xdot"], sig["f_drone"], sig["torque"]
        tensions = sig["tension"].T
        t0 = 17
        rest = ca.vertcat(xdot[3:6], xdot[9:12], xdot[13], xdot[t0 + 1 :: 4], xdot[t0 + 3 :: 4])
        return DroneModelParts(x, d, ref, xdot, f_drone, st_torque, tensions, names, scales, rest)
    return DroneModelParts(x, d, ref, xdot, f_drone, st.torque, tensions, names, scales, rest)


def at_rest(names: list[str]) -> list[str]:
    """States fixed at zero at the start: velocities, winch speed, integral."""
    return [n for n in names if n in AT_REST or n.endswith(("_vx", "_vy"))]


def _gains(p: SystemParams):
    return TetheredDroneModel(p, 2).gains


def rest_state(cfg: DroneProblemConfig, design: np.ndarray, sharpness: float) -> np.ndarray:
    """The NLP model's static equilibrium at the first waypoint for a numeric design."""
    parts = model_parts(cfg, sharpness)
    ref = cfg.scenario.reference
    ref0 = np.r_[ref.sample(np.array([ref.t0]))[0][0], 0, 0, 0]
    # start from the lumped model's equilibrium (10 segments) for the drone and station
    n0 = cfg.segments if cfg.tether_model == "dynamic" else 10
    full = TetheredDroneModel(cfg.params, n0).initial_state(design, ref0[:3])
    x0 = np.zeros(len(parts.state_names))
    x0[:17] = full[:17]
    if cfg.tether_model == "dynamic":
        x0[17:] = full[17:]
    rest_names = at_rest(parts.state_names)
    free = [i for i, n in enumerate(parts.state_names) if n not in rest_names and n != "xs"]
    zf = ca.SX.sym("zf", len(free))
    xs_mid = 0.5 * sum(station.thresholds(design, full[14], cfg.params.station))
    xx = ca.SX(ca.DM(x0))
    for k, i in enumerate(free):
        xx[i] = zf[k]
    xx[12] = xs_mid
    res = ca.substitute(
        parts.rest_rows,
        ca.vertcat(parts.x, parts.design, parts.ref),
        ca.vertcat(xx, ca.DM(design), ca.DM(ref0)),
    )
    # the rest rows minus the xs one (xs is set to mid-zone here)
    rf = ca.rootfinder(
        "rest",
        "newton",
        ca.Function("r", [zf], [res]),
        {"abstol": 1e-10, "max_iter": 100, "line_search": False},
    )
    sol = np.array(rf(x0[free])).ravel()
    x0[free] = sol
    x0[12] = xs_mid
    return x0


def build_problem(cfg: DroneProblemConfig | None = None, name: str = "tethered_drone") -> Problem:
    """The simultaneous co-design Problem of SPEC §3 on the NLP model of `cfg`."""
    cfg = cfg or DroneProblemConfig()
    p = cfg.params
    pb = Problem(name)
    k = pb.parameter("sharpness", cfg.sharpness)
    parts = model_parts(cfg, k)
    d0 = cfg.design.vector
    x0 = rest_state(cfg, d0, cfg.sharpness)
    xs = [
        pb.state(n, init=float(v), scale=s) for n, v, s in zip(parts.state_names, x0, parts.scales)
    ]
    dsym = []
    for n, v in zip(DESIGN_NAMES, d0):
        lo, hi = station.BOUNDS[n]
        grp = "plant" if n in station.XP_NAMES else "control"
        dsym.append(pb.design(n, group=grp, lb=lo, ub=hi, init=float(v), unit=XP_UNITS[n]))
    refs = [pb.data(n) for n in REF_NAMES]
    X, D, R = ca.vertcat(*xs), ca.vertcat(*dsym), ca.vertcat(*refs)

    def sub(e):
        return ca.substitute(e, ca.vertcat(parts.x, parts.design, parts.ref), ca.vertcat(X, D, R))

    xdot = sub(parts.xdot)
    pb.set_dynamics({n: xdot[i] for i, n in enumerate(parts.state_names)})
    # cost of SPEC §3.4, (1/tf) ∫ ..., three named terms
    w, qp, sp = p.weights, p.quad, p.station
    T = cfg.scenario.tf - cfg.scenario.reference.t0
    pb.lagrange("tracking", w.wp * ca.sumsqr(X[0:3] - R[0:3]), weight=1 / T)
    pb.lagrange(
        "tether_force", w.wF * ca.sumsqr(sub(parts.f_drone)) / (qp.md * qp.g) ** 2, weight=1 / T
    )
    pb.lagrange("torque", w.wT * (sub(parts.torque) / sp.T_max) ** 2, weight=1 / T)
    # path constraints: tension <= Fmax/2, xs <= xsmax
    fmax = p.tether.f_max
    pb.path_constraint("tension", sub(parts.tensions), ub=fmax / 2, scale=fmax / 2)
    pb.path_constraint("spring_stroke", X[12] - D[0], ub=0.0, scale=0.1)
    # the winch cannot unwind more than the whole tether (the drum radius needs lw >= 0)
    pb.path_constraint("tether_unwound", X[14] - sp.L_tot, ub=0.0, scale=10.0)
    if not cfg.stops:
        pb.path_constraint("spring_stroke_min", X[12], lb=0.0, scale=0.1)
    # design: threshold order relative to the spring length
    g = station.design_constraints(D)
    for i, nm in enumerate(("XI_min", "XI_below_XII", "XII_max")):
        pb.design_constraint(nm, g[i], ub=0.0, scale=0.05)
    # initial state: the loop at rest at the first waypoint, for any design
    x0s = ca.vertcat(*[pb.initial(n) for n in parts.state_names])
    ref0 = np.r_[
        cfg.scenario.reference.sample(np.array([cfg.scenario.reference.t0]))[0][0], 0, 0, 0
    ]
    rest = ca.substitute(
        parts.rest_rows,
        ca.vertcat(parts.x, parts.design, parts.ref),
        ca.vertcat(x0s, D, ca.DM(ref0)),
    )
    lt0 = x0s[14]
    xI, xII = station.thresholds(D, lt0, sp)
    rest = ca.vertcat(rest, (x0s[12] - 0.5 * (xI + xII)) / 0.05)
    pb.boundary_constraint("rest_at_start", rest, lb=0.0, ub=0.0, scale=1.0)
    ref = cfg.scenario.reference
    sample = lambda j, t: np.hstack(ref.sample(np.asarray(t, float))[:2])[:, j]  # noqa: E731
    data = {n: (lambda t, j=j: sample(j, t)) for j, n in enumerate(REF_NAMES)}
    pb.scenario(
        "flight",
        tf=ref.tf,
        t0=ref.t0,
        N=cfg.N,
        data=data,
        initial=dict.fromkeys(at_rest(parts.state_names), 0.0),
    )
    pb.drone_config = cfg  # for tools: validation, figures
    pb.extend(validation=lambda design: validation_record(cfg, design))
    pb.extend(design_search=lambda parameters: shooting_search(cfg, parameters))
    return pb


def shooting_search(cfg: DroneProblemConfig, parameters: dict) -> dict:
    """The continuation strategy's ``design_search: hook``: single shooting over the six
    design variables (CVODES with sensitivities; a minute, not the NLP's many), and the rest
    state at the design found. With the lumped chain in the NLP the search runs on the
    continuous catenary (the chain's forces differ by about 0.5 %, its simulations cost 2-3
    times more); the NLP refines the design on its own model anyway."""
    from .validation import single_shooting

    k = float(parameters.get("sharpness", cfg.sharpness))
    search = replace(cfg, tether_model="catenary") if cfg.tether_model == "quasi_static" else cfg
    res = single_shooting(search, sharpness=k)
    d = np.array([res.design[n] for n in DESIGN_NAMES])
    x0 = rest_state(cfg, d, k)
    names = model_parts(cfg, k).state_names
    stage = dict(
        res.stages[0],
        stage="design search: single shooting (" + res.stages[0]["status"] + ")",
        time_solve_s=res.time_s,
        time_build_s=0.0,
    )
    try:  # the NLP's own model simulated at the design found
        t, X = _closed_loop(cfg, d, k, x0)
    except RuntimeError:  # else the search's model
        t, X = _closed_loop(search, d, k, rest_state(search, d, k))
    guess = {"flight": {n: (t, X[i]) for i, n in enumerate(names)}}
    return {
        "design": res.design,
        "x0": dict(zip(names, map(float, x0))),
        "stage": stage,
        "guess": guess,
    }


def timed_closed_loop(
    cfg: DroneProblemConfig, sharpness
) -> tuple[DroneModelParts, ca.SX, ca.SX, ca.SX]:
    """The NLP model and the co-design flight's analytic reference, for integrators over the
    flight: (parts, time symbol t, Pref(t), [Pref(t); Vref(t)] to substitute for parts.ref)."""
    parts = model_parts(cfg, sharpness)
    t = ca.SX.sym("t")
    pr, vr, _ = cfg.scenario.reference.expression(t)
    return parts, t, pr, ca.vertcat(pr, vr)


def _closed_loop(
    cfg: DroneProblemConfig, design: np.ndarray, sharpness: float, x0: np.ndarray, dt: float = 0.02
) -> tuple[np.ndarray, np.ndarray]:
    """The NLP model's closed loop simulated by CVODES with the analytic reference, on a grid
    of `dt` (the guess of the NLP at a searched design)."""
    parts, t, _, r = timed_closed_loop(cfg, sharpness)
    ode = ca.substitute(parts.xdot, parts.ref, r)
    ref = cfg.scenario.reference
    grid = np.linspace(ref.t0, ref.tf, int(round((ref.tf - ref.t0) / dt)) + 1)
    F = ca.integrator(
        "closed_loop",
        "cvodes",
        {"x": parts.x, "p": parts.design, "t": t, "ode": ode},
        ref.t0,
        list(grid[1:]),
        {"abstol": 1e-8, "reltol": 1e-7, "max_num_steps": 100000},
    )
    X = np.array(F(x0=x0, p=design)["xf"])
    return grid, np.column_stack([x0, X])


def validation_record(cfg: DroneProblemConfig, design: dict, segments: int = 51) -> dict:
    """The design re-simulated with `segments` lumped segments and the exact law (JSON)."""
    from .validation import summary_entry, validate

    return summary_entry(validate(design, cfg, segments=segments))


def build_validation_problem(
    cfg: DroneProblemConfig,
    scenario: Scenario,
    segments: int = 51,
    N: int | None = None,
    name: str = "tethered_drone_validation",
) -> Problem:
    """The validation model as a Problem (for the generic simulator, ``codesign simulate``):
    dynamic lumped tether of `segments` segments, exact switching law, the static equilibrium
    of the initial design as the initial state, the cost of §3.4 over `scenario`."""
    p = cfg.params
    model = TetheredDroneModel(p, segments)
    pb = Problem(name)
    names = list(DRONE_STATES) + list(station.STATE_NAMES)
    names += [f"n{nm.replace('node', '').replace('.', '_')}" for nm in tether.state_names(segments)]
    ref = scenario.reference
    x0 = model.initial_state(cfg.design.vector, ref.sample(np.array([ref.t0]))[0][0])
    X = ca.vertcat(*[pb.state(n, init=float(v)) for n, v in zip(names, x0)])
    D = ca.vertcat(
        *[
            pb.design(
                n,
                group="plant" if n in station.XP_NAMES else "control",
                lb=station.BOUNDS[n][0],
                ub=station.BOUNDS[n][1],
                init=float(v),
                unit=XP_UNITS[n],
            )
            for n, v in zip(DESIGN_NAMES, cfg.design.vector)
        ]
    )
    R = ca.vertcat(*[pb.data(n) for n in REF_NAMES])
    sig = model.signals(X, D, R)
    pb.set_dynamics({n: sig["xdot"][i] for i, n in enumerate(names)})
    terms = model.cost_terms(X, sig, R)
    T = ref.tf - ref.t0
    for i, n in enumerate(("tracking", "tether_force", "torque")):
        pb.lagrange(n, terms[i], weight=1 / T)
    sample = lambda j, t: np.hstack(ref.sample(np.asarray(t, float))[:2])[:, j]  # noqa: E731
    pb.scenario(
        scenario.name,
        tf=ref.tf,
        t0=ref.t0,
        N=int(N or round(T / scenario.dt)),
        data={n: (lambda t, j=j: sample(j, t)) for j, n in enumerate(REF_NAMES)},
        initial=dict(zip(names, map(float, x0))),
    )
    pb.drone_config = cfg
    return pb
