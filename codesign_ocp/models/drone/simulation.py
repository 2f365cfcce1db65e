"""Closed-loop simulation of a drone configuration over a flight (CVODES), with its limits.

The flight is integrated in chunks of `chunk` output steps, and after every chunk the
trajectory is checked: a tether unwound past L_tot (the drum runs empty), a non-finite state or
an integrator failure ends the simulation at once with a one-line reason and the time, keeping
the trajectory up to there (a failing design fails in seconds, not after minutes of integrator
warnings). The cost J = (1/T) ∫ L dt is integrated as a quadrature.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from . import station
from .flights import Flight
from .station import DESIGN_NAMES
from .system import COST_TERMS, ClosedLoop

#: CVODES's and IDAS's highest BDF order: 2, the highest A-stable one. The validation model's
#: lumped tether has lightly damped modes near the imaginary axis, where BDF orders 3 to 5 are
#: unstable: CVODES then held its steps to about 0.1 ms whatever the tolerance. ground.yaml's
#: co-designed station over the 200 s flight: order 5 took 20.7 s at 1e-6 and 26.5 s at 1e-9,
#: order 2 at 1e-6 took 1.2 s. Against order 5 at 1e-9, relative errors, order 2 (order 5) at
#: 1e-6: cost 5.8e-7 (3.5e-7), largest tension 1.0e-5 (3.8e-4). Over the 60 s flight: 0.57 s
#: against 6.1 s; cost 1.3e-7 (1.5e-7), tension 1.9e-6 (1.2e-4). The fastest states, the
#: velocities of the tether nodes next to the station, are less accurate: 1.5 % of their range
#: against 0.14 %. Where the steps are short for another reason (two_drones.yaml's initial
#: design over the 200 s flight, 63 000 steps a second around t = 141 s), order 2 is no
#: slower: 78 s against 88 s. At 1e-7, order 2 took 184 s there, so the tolerance stays
#: 1e-6. tests/drone/test_simulation_order.py
MAX_ORDER = 2
#: the validation's tolerances (relative and absolute)
TOLERANCE = 1e-6


@dataclass
class SimulationResult:
    """Trajectories on the output grid, the signals along them and the validated cost.

    ``completed`` is False when the simulation stopped early (``message`` says why and when);
    the arrays then end at ``t[-1]`` and the cost covers [t0, t[-1]] only."""

    loop: ClosedLoop
    flight: Flight
    t: np.ndarray
    x: np.ndarray  # (nt, nx)
    ref: np.ndarray  # (nt, 6 N)
    design: np.ndarray  # one design per station (6 N)
    z: np.ndarray  # (nt, nz) algebraic unknowns of tethers at rest (none for lumped ones)
    cost: float
    cost_terms: dict[str, float]
    signals: dict[str, np.ndarray] = field(default_factory=dict)  # (nt, ...) each
    completed: bool = True
    message: str = ""
    #: the integrator's internal steps over the flight (CVODES's or IDAS's nsteps, summed)
    steps: int = 0

    def state(self, name: str) -> np.ndarray:
        return self.x[:, self.loop.index(name)]

    def station_state(self, name: str, k: int = 1) -> np.ndarray:
        return self.state(name + self.loop.suffix(k))

    def position(self, k: int = 1) -> np.ndarray:
        i = self.loop.blocks[f"drone{k}"].start
        return self.x[:, i : i + 3]

    def reference(self, k: int = 1) -> np.ndarray:
        return self.ref[:, 6 * (k - 1) : 6 * (k - 1) + 3]

    def station_design(self, k: int = 1) -> np.ndarray:
        return self.design[6 * (k - 1) : 6 * k]

    @property
    def f_drone(self) -> np.ndarray:
        return self.signals["f_drone"]

    @property
    def torque(self) -> np.ndarray:
        return self.signals["torque"]

    @property
    def tension_max(self) -> np.ndarray:
        return self.signals["tension_max"]

    def thresholds(self, k: int = 1) -> tuple[np.ndarray, np.ndarray]:
        """XI(lt), XII(lt) of station k along the flight (constant unless adaptive)."""
        lt = self.station_state("lt", k)
        xI, xII = station.thresholds(self.station_design(k), lt, self.loop.params.station)
        as_row = lambda v: np.broadcast_to(np.asarray(v, float).ravel(), lt.shape).copy()  # noqa: E731
        return as_row(xI), as_row(xII)

    def _mean(self, v: np.ndarray) -> float:
        T = self.t[-1] - self.t[0]
        return float(np.trapezoid(v, self.t) / T) if T > 0 else float(v[0])

    def _time(self, mask: np.ndarray) -> float:
        """Seconds for which `mask` holds (trapezoid on the output grid)."""
        return float(np.trapezoid(mask.astype(float), self.t))

    def metrics(self) -> dict[str, float]:
        """Tracking, forces, spring and winch use along the flight; with several drones the
        keys of drone / station k end in ``_k``. Times in seconds."""
        out: dict[str, float] = {}
        p = self.loop.params
        base = np.asarray(p.base, float)
        for k in range(1, self.loop.n_drones + 1):
            s = self.loop.suffix(k)
            err = np.linalg.norm(self.position(k) - self.reference(k), axis=1)
            f = np.linalg.norm(self.f_drone[:, 3 * (k - 1) : 3 * k], axis=1)
            d = self.station_design(k)
            xs, lt = self.station_state("xs", k), self.station_state("lt", k)
            xI, xII = self.thresholds(k)
            anchor_z = base[2] if k == 1 else self.position(k - 1)[:, 2]
            below = self.position(k)[:, 2] < anchor_z
            out.update({
                f"mean_tracking_error{s}": self._mean(err),
                f"max_tracking_error{s}": float(err.max()),
                f"mean_tether_force{s}": self._mean(f),
                f"max_tension{s}": float(self.tension_max[:, k - 1].max()),
                f"lt_max{s}": float(lt.max()),
                f"lt_min{s}": float(lt.min()),
                f"xs_min{s}": float(xs.min()),
                f"xs_max{s}": float(xs.max()),
                f"stroke_used{s}": float((xs.max() - max(xs.min(), 0.0)) / d[0]),
                f"time_at_stop{s}": self._time((xs >= d[0]) | (xs <= 0.0)),
                f"time_zone_I{s}": self._time(xs < xI),
                f"time_zone_III{s}": self._time(xs > xII),
                f"time_zone_III_below_anchor{s}": self._time((xs > xII) & below),
                f"time_below_anchor{s}": self._time(below),
                f"max_torque{s}": float(np.abs(self.torque[:, k - 1]).max()),
            })  # fmt: skip
        return out

    def limits(self) -> dict[str, dict]:
        """Each path limit of the configuration over the flight: its worst value, its bound
        and whether it held (a small tolerance for the integrator's round-off)."""
        fn = self.loop.functions["limits"]
        n = self.t.size
        vals = np.array(
            fn.map(n)(self.x.T, self.z.T, np.tile(self.design[:, None], n), self.ref.T)
        )  # (rows, nt)
        out, i = {}, 0
        for name, size, lb, ub in self.loop.limit_rows():
            v = vals[i : i + size]
            i += size
            rec: dict = {}
            tol = 1e-6 * max(1.0, abs(ub) if np.isfinite(ub) else abs(lb))
            if np.isfinite(ub):
                j = np.unravel_index(np.argmax(v), v.shape)
                rec.update(max=float(v[j]), ub=float(ub), t_max=float(self.t[j[1]]))
            if np.isfinite(lb):
                j = np.unravel_index(np.argmin(v), v.shape)
                rec.update(min=float(v[j]), lb=float(lb), t_min=float(self.t[j[1]]))
            rec["ok"] = bool(
                (not np.isfinite(ub) or v.max() <= ub + tol)
                and (not np.isfinite(lb) or v.min() >= lb - tol)
            )
            out[name] = rec
        return out

    def within_limits(self) -> bool:
        """The flight completed and every path limit held along it."""
        return self.completed and all(r["ok"] for r in self.limits().values())


def simulate(
    loop: ClosedLoop,
    design: np.ndarray,
    flight: Flight,
    t_grid: np.ndarray | None = None,
    x0: np.ndarray | None = None,
    rtol: float = TOLERANCE,
    atol: float = TOLERANCE,
    chunk: int = 10,
    max_num_steps: int = 50000,
    z0: np.ndarray | None = None,
    unwound_tolerance: float = 0.0,
    max_order: int = MAX_ORDER,
) -> SimulationResult:
    """Simulate `loop` at `design` (one per station, or one shared) over `flight` from its
    rest state at the first waypoints (or from `x0`, with `z0` the algebraic unknowns of
    tethers at rest: a DAE, integrated by IDAS); J = (1/T) ∫ L dt. It stops where a drum is
    empty: a tether unwound past L_tot (+ `unwound_tolerance`, for a start of the NLP that only
    has to be near its limits)."""
    dv = loop.design_vector(design)
    for k in range(loop.n_drones):  # round-off projected back, larger faults refused
        dv[6 * k : 6 * k + 6] = station.project_design(dv[6 * k : 6 * k + 6])
        station.StationDesign.from_vector(dv[6 * k : 6 * k + 6])
    p = loop.params
    flight.check(p.base, p.tether.ground_z, p.station.L_tot)
    t_grid = flight.grid() if t_grid is None else np.asarray(t_grid, float)
    if x0 is None:
        x0, z0 = loop.rest_state(dv, flight.start())
    fn = loop.functions
    nx, nz = loop.nx, loop.nz
    zs0 = np.zeros(nz) if z0 is None else np.asarray(z0, float).ravel()
    # integrators over n steps of length h from t_off: time tau in steps, t = t_off + h tau
    tau, x, z = ca.SX.sym("tau"), ca.SX.sym("x", nx), ca.SX.sym("z", nz)
    d, t_off, h = ca.SX.sym("d", dv.size), ca.SX.sym("t_off"), ca.SX.sym("h")
    t = t_off + h * tau
    ref = ca.vertcat(*[ca.vertcat(*r.expression(t)[:2]) for r in flight.references])
    dae = {
        "x": x,
        "p": ca.vertcat(d, t_off, h),
        "t": tau,
        "ode": h * fn["ode"](x, z, d, ref),
        "quad": h * fn["cost"](x, z, d, ref),
    }
    if nz:
        dae.update(z=z, alg=fn["residual"](x, z, d, ref))
    plugin = "idas" if nz else "cvodes"
    opts = {"abstol": atol, "reltol": rtol, "max_num_steps": int(max_num_steps),
            "max_order": float(max_order), "verbose": False,
            "show_eval_warnings": False}  # fmt: skip
    steps: dict[int, ca.Function] = {}
    X = np.zeros((t_grid.size, nx))
    Zt = np.zeros((t_grid.size, nz))
    Q = np.zeros((t_grid.size, len(COST_TERMS)))
    X[0], Zt[0] = x0, zs0
    lt_idx = [loop.index("lt" + loop.suffix(k)) for k in range(1, loop.n_drones + 1)]
    dts = np.diff(t_grid)
    uniform = dts.size > 0 and np.allclose(dts, dts[0], rtol=1e-9, atol=1e-12)
    message, i, n_steps = "", 0, 0
    while i < t_grid.size - 1:
        n = min(chunk, t_grid.size - 1 - i) if uniform else 1
        if n not in steps:
            grid = [float(j) for j in range(1, n + 1)]
            steps[n] = ca.integrator("flight", plugin, dae, 0.0, grid, opts)
        try:
            sol = steps[n](x0=X[i], z0=Zt[i], p=np.r_[dv, t_grid[i], dts[i]])
            n_steps += int(steps[n].stats().get("nsteps", 0))
            xs, qs = np.array(sol["xf"]).T, np.array(sol["qf"]).T
            zs = np.array(sol["zf"]).T if nz else np.zeros((n, 0))
        except RuntimeError as e:
            if n > 1:  # step by step from here, to find the step that fails
                chunk = 1
                continue
            message = f"the integrator failed at t = {t_grid[i]:.4g} s ({_reason(e)})"
            break
        for j in range(n):
            X[i + 1 + j], Zt[i + 1 + j], Q[i + 1 + j] = xs[j], zs[j], Q[i] + qs[j]
            message = _fault(loop, xs[j], lt_idx, t_grid[i + 1 + j], unwound_tolerance)
            if message:
                n = j + 1
                break
        i += n
        if message:
            break
    last = i if message else t_grid.size - 1
    t_out, X, Zt, Q = t_grid[: last + 1], X[: last + 1], Zt[: last + 1], Q[: last + 1]
    R = flight.sample(t_out)
    nt = t_out.size
    sig = fn["signals"].map(nt)(x=X.T, z=Zt.T, design=np.tile(dv[:, None], nt), ref=R.T)
    span = t_out[-1] - t_out[0] if nt > 1 else 1.0
    terms = Q[-1] / span
    return SimulationResult(
        loop=loop,
        flight=flight,
        t=t_out,
        x=X,
        ref=R,
        design=dv,
        z=Zt,
        cost=float(terms.sum()),
        cost_terms=dict(zip(COST_TERMS, terms.tolist())),
        signals={k: np.array(v).T for k, v in sig.items()},
        completed=not message,
        message=message,
        steps=n_steps,
    )


def _fault(
    loop: ClosedLoop, x: np.ndarray, lt_idx: list[int], t: float, tolerance: float = 0.0
) -> str:
    """Why the trajectory cannot go on at this point ('' if it can)."""
    if not np.all(np.isfinite(x)):
        return f"a state is not finite at t = {t:.4g} s"
    L_tot = loop.params.station.L_tot
    for k, i in enumerate(lt_idx, start=1):
        if x[i] > L_tot + tolerance:
            which = "tether" if loop.n_drones == 1 else f"tether {k}"
            return f"{which} unwound past L_tot = {L_tot:g} m at t = {t:.4g} s"
    return ""


def _reason(e: Exception) -> str:
    text = str(e)
    for key in (
        "TOO_MUCH_WORK",
        "CONV_FAIL",
        "ERR_FAIL",
        "RHSFUNC_FAIL",
        "FIRST_RHSFUNC_ERR",
        "RES_FAIL",
        "IC_FAIL",
    ):
        if key in text:
            return ("IDA_" if "IDA" in text else "CV_") + key
    return text.strip().splitlines()[-1][:120] if text.strip() else type(e).__name__


def design_dict(loop: ClosedLoop, design: np.ndarray) -> dict[str, float]:
    """Design values by name (``xsmax``..., or ``xsmax_1``... per station)."""
    dv = loop.design_vector(design)
    if loop.n_drones == 1:
        return dict(zip(DESIGN_NAMES, map(float, dv)))
    return {
        f"{n}_{k}": float(dv[6 * (k - 1) + j])
        for k in range(1, loop.n_drones + 1)
        for j, n in enumerate(DESIGN_NAMES)
    }
