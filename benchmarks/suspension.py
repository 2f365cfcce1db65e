"""Time of every co-design strategy on thesis.yaml, beside single-shooting baselines.

The fair baseline (`exact`) is single shooting as a competent user would write it today: the
same RK4 simulation, cost and constraints as below, as a CasADi graph, with exact gradients by
automatic differentiation through the integrator, solved by the same SLSQP from the same start.
The older ones are the simultaneous problem written as a MATLAB user of fmincon would: SLSQP (an
active-set SQP, like fmincon's `sqp`) over the 7 plant variables and the 200 held inputs, each
evaluation simulating both roads with a fixed-step RK4 at 1000 Hz (u held over 10 steps, the
road velocity from its cubic spline at the RK4 sub-steps), the cost by the trapezoidal rule on
the samples, the state constraints as their maxima over the samples (one row per limit and road)
and the nine plant constraints; gradients by forward differences with fmincon's step,
sqrt(eps) max(|x|, 1) on variables scaled to [0, 1] (plant) and [-1, 1] (inputs). Nothing else
is given to it. It runs twice:

- unbatched, as written by a fmincon user: the objective simulates once per call, so one
  forward-difference gradient is 208 simulations one after the other (fmincon's default). It is
  stopped after `--unbatched-max-s` seconds; if its J is then still above ours, the time ratio
  at equal J is at least that budget over our time (reported as a lower bound).
- batched: the 208 simulations of one gradient as one numpy batch, the equivalent of fmincon's
  `UseParallel` without its overhead (about 2 ms a simulation), run to convergence.

    python benchmarks/suspension.py [--strategies S ...] [--baseline-maxiter 400]
        [--baseline-max-s 1800] [--unbatched-max-s 900] [--skip-baseline]

Writes benchmarks/results/suspension.json: per strategy J, status, iterations, time (set-up
included) and solve time; the baseline's J, iterations, evaluations, time and status; the ratio
of the baseline's time to the simultaneous strategy's; and both optima evaluated by the
baseline's own RK4 objective (equal footing for "equal or better J").
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np
from scipy.optimize import minimize

from codesign_ocp.atomic import write_json, write_text
from codesign_ocp.io import load_problem
from codesign_ocp.models import suspension as q
from codesign_ocp.models.suspension_problem import DAMPER_LIMITS, XI3_LIMITS, Road
from codesign_ocp.report import compare
from codesign_ocp.strategies import COMPARED

ROOT = Path(__file__).resolve().parents[1]
THESIS = ROOT / "problems" / "suspension" / "thesis.yaml"
RESULTS = ROOT / "benchmarks" / "results" / "suspension.json"
#: the single-shooting baselines: forward differences one simulation at a time (fmincon's
#: default), the same batched in numpy, and exact gradients by CasADi's AD (a fair baseline)
BASELINES = ("unbatched", "batched", "exact")
FD_STEP = float(np.sqrt(np.finfo(float).eps))  # fmincon's forward-difference step
C = q.DEFAULT_CONSTANTS
XI3_SCALE = 0.05  # ξ3 limits are compared in units of a typical stroke (as the NLP does)


class ShootingBaseline:
    """Single shooting: z = [plant scaled to [0, 1] (7), inputs / u_max (one block per road)]."""

    def __init__(
        self,
        roads: list[Road],
        tf: float,
        rate_hz: float,
        hold: int,
        u_max: float,
        batched: bool = True,
    ):
        self.roads, self.hold, self.u_max, self.batched = roads, hold, u_max, batched
        self.N = int(round(tf * rate_hz))
        self.h = tf / self.N
        self.nu = -(-self.N // hold)
        t = np.linspace(0.0, tf, self.N + 1)
        self.z0 = {r.name: r.velocity()(t) for r in roads}
        self.z0_mid = {r.name: r.velocity()(t[:-1] + self.h / 2) for r in roads}
        self.lo, self.hi = np.array(q.PLANT_LOWER), np.array(q.PLANT_UPPER)
        self.n = 7 + self.nu * len(roads)
        self.evaluations = 0
        self._values: dict[bytes, tuple[float, np.ndarray]] = {}
        self._grads: dict[bytes, tuple[np.ndarray, np.ndarray]] = {}

    def z_of(self, xp: np.ndarray, inputs: dict[str, np.ndarray]) -> np.ndarray:
        """The scaled vector of a plant and its inputs per road."""
        u = [np.asarray(inputs[r.name], float)[:: self.hold][: self.nu] for r in self.roads]
        return np.concatenate(
            [(np.asarray(xp) - self.lo) / (self.hi - self.lo), *[ui / self.u_max for ui in u]]
        )

    def evaluate(self, Z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Costs (B,) and constraints (B, m), feasible when ≥ 0, of a batch Z (B, n)."""
        Z = np.atleast_2d(Z)
        self.evaluations += Z.shape[0]
        xp = (self.lo + Z[:, :7] * (self.hi - self.lo)).T  # (7, B)
        der = q.derived(xp, C)
        ks, cs = der["ks"], der["cs"]
        limits = q.state_constraint_bounds(xp, C)
        g = q.plant_constraints(xp, C)
        scale = {
            "g3_buckling": C.L0max,
            "g4_free_length": C.L0max,
            "g5_outer_diameter": C.DoMax,
            "g6_spring_damper_interference": C.DoMax,
            "g8_damper_stroke": C.L0max,
            "g9_damper_length": C.L0max,
        }
        cons = [-np.asarray(v) / scale.get(n, 1.0) for n, v in g.items()]
        J = np.zeros(Z.shape[0])
        for i, road in enumerate(self.roads):
            U = self.u_max * Z[:, 7 + i * self.nu : 7 + (i + 1) * self.nu]
            X, acc = self.rk4(U, road.name, ks, cs)
            u_nodes = np.repeat(U, self.hold, axis=1)[:, : self.N]
            u_nodes = np.concatenate([u_nodes, u_nodes[:, -1:]], axis=1)
            L = C.r1 * X[:, 0] ** 2 + C.r2 * acc**2 + C.r3 * u_nodes**2
            J += road.weight * self.h * (L.sum(axis=1) - 0.5 * (L[:, 0] + L[:, -1]))
            for n in XI3_LIMITS[road.kind]:
                cons.append((limits[n] - X[:, 2].max(axis=1)) / XI3_SCALE)
            dv = np.abs(X[:, 3] - X[:, 1]).max(axis=1)
            for n in DAMPER_LIMITS:
                cons.append(1.0 - dv / limits[n])
        return J, np.column_stack(np.broadcast_arrays(*cons))

    def rk4(self, U: np.ndarray, road: str, ks: np.ndarray, cs: np.ndarray):
        """States (B, 4, N + 1) and sprung-mass accelerations (B, N + 1) by RK4 at the grid."""
        B, h = U.shape[0], self.h
        z, zm = self.z0[road], self.z0_mid[road]
        x = np.zeros((4, B))
        X = np.zeros((B, 4, self.N + 1))
        acc = np.zeros((B, self.N + 1))
        for k in range(self.N):
            u = U[:, k // self.hold]
            k1 = q.dynamics(x, u, z[k], ks, cs, C)
            acc[:, k] = k1[3]
            k2 = q.dynamics(x + 0.5 * h * k1, u, zm[k], ks, cs, C)
            k3 = q.dynamics(x + 0.5 * h * k2, u, zm[k], ks, cs, C)
            k4 = q.dynamics(x + h * k3, u, z[k + 1], ks, cs, C)
            x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
            X[:, :, k + 1] = x.T
        acc[:, -1] = q.dynamics(x, U[:, -1], z[-1], ks, cs, C)[3]
        return X, acc

    def _value(self, z: np.ndarray) -> tuple[float, np.ndarray]:
        """J and the constraints at z (the last point is cached: SLSQP asks for both)."""
        key = z.tobytes()
        if key not in self._values:
            J, c = self.evaluate(z)
            self._values = {key: (float(J[0]), c[0])}
        return self._values[key]

    def _gradient(self, z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Gradient of J and Jacobian (m, n) of the constraints by forward differences."""
        key = z.tobytes()
        if key not in self._grads:
            J0, c0 = self._value(z)
            steps = FD_STEP * np.maximum(np.abs(z), 1.0)
            steps = np.where(z + steps > self._ub, -steps, steps)  # stay inside the bounds
            if self.batched:
                J, c = self.evaluate(z + np.diag(steps))
            else:  # one simulation per objective call, as fmincon's finite differences do
                J, c = np.zeros(z.size), np.zeros((z.size, c0.size))
                for i in range(z.size):
                    zi = z.copy()
                    zi[i] += steps[i]
                    Ji, ci = self.evaluate(zi)
                    J[i], c[i] = Ji[0], ci[0]
            self._grads = {key: ((J - J0) / steps, ((c - c0) / steps[:, None]).T)}
        return self._grads[key]

    def solve(self, z0: np.ndarray, maxiter: int, max_s: float) -> dict:
        """SLSQP from z0 with forward-difference gradients; stops at maxiter or after max_s."""
        self._lb = np.r_[np.zeros(7), -np.ones(self.n - 7)]
        self._ub = np.r_[np.ones(7), np.ones(self.n - 7)]
        t0 = time.perf_counter()
        history = []
        budget = {"spent": False}

        def stop(intermediate_result):
            history.append((time.perf_counter() - t0, float(intermediate_result.fun)))
            if time.perf_counter() - t0 > max_s:
                budget["spent"] = True
                raise StopIteration

        res = minimize(
            lambda z: self._value(z)[0],
            z0,
            jac=lambda z: self._gradient(z)[0],
            method="SLSQP",
            bounds=list(zip(self._lb, self._ub)),
            constraints=[
                {
                    "type": "ineq",
                    "fun": lambda z: self._value(z)[1],
                    "jac": lambda z: self._gradient(z)[1],
                }
            ],
            options={"maxiter": maxiter, "ftol": 1e-9},
            callback=stop,
        )
        elapsed = time.perf_counter() - t0
        J, c = self.evaluate(res.x)
        return {
            "J": float(J[0]),
            "max_violation": float(max(0.0, -c.min())),
            "success": bool(res.success),
            "status": (
                f"stopped by its time budget ({max_s:g} s)" if budget["spent"] else str(res.message)
            ),
            "iterations": int(res.nit),
            "simulations": self.evaluations,
            "time_s": elapsed,
            "z": res.x,
            "history": history,
            "stopped_by_time_budget": budget["spent"],
        }


class ExactShootingBaseline(ShootingBaseline):
    """The same single shooting (the same RK4, cost, constraints, scaling, start and SLSQP) as
    a competent user would write it today: the simulation as a CasADi graph (each road's RK4
    steps one mapaccum of one SX step), its exact gradient and constraint Jacobian by automatic
    differentiation through the integrator instead of 208 simulations per gradient. What is
    left of the baseline's time is the shooting method itself, not Python."""

    def __init__(self, *args, **kw) -> None:
        import casadi as ca

        super().__init__(*args, **kw)
        t = time.perf_counter()
        z = ca.MX.sym("z", self.n)
        zx = ca.SX.sym("zx", 7)
        xp = [self.lo[i] + zx[i] * (self.hi[i] - self.lo[i]) for i in range(7)]
        der = q.derived(xp, C)
        ks, cs = der["ks"], der["cs"]
        limits = q.state_constraint_bounds(xp, C)
        g = q.plant_constraints(xp, C)
        scale = {
            "g3_buckling": C.L0max,
            "g4_free_length": C.L0max,
            "g5_outer_diameter": C.DoMax,
            "g6_spring_damper_interference": C.DoMax,
            "g8_damper_stroke": C.L0max,
            "g9_damper_length": C.L0max,
        }
        plant = ca.Function(
            "plant",
            [zx],
            [ks, cs, ca.vertcat(*[-g[n] / scale.get(n, 1.0) for n in g]), *limits.values()],
        )
        # one RK4 step: x, its input and the road velocity at the step's ends and middle
        x, u, zk, zm, z1 = (
            ca.SX.sym(n, d) for n, d in (("x", 4), ("u", 1), ("zk", 1), ("zm", 1), ("z1", 1))
        )
        ksym, csym = ca.SX.sym("ks"), ca.SX.sym("cs")
        k1 = q.dynamics(x, u, zk, ksym, csym, C)
        k2 = q.dynamics(x + 0.5 * self.h * k1, u, zm, ksym, csym, C)
        k3 = q.dynamics(x + 0.5 * self.h * k2, u, zm, ksym, csym, C)
        k4 = q.dynamics(x + self.h * k3, u, z1, ksym, csym, C)
        xn = x + self.h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        step = ca.Function("rk4", [x, ca.vertcat(u, zk, zm, z1, ksym, csym)], [xn, k1[3]])
        sim = step.mapaccum("sim", self.N)
        out = plant(z[:7])
        ks_, cs_, gplant = out[0], out[1], out[2]
        lim = dict(zip(limits, out[3:]))
        J, cons = 0, [gplant]
        for i, road in enumerate(self.roads):
            U = self.u_max * z[7 + i * self.nu : 7 + (i + 1) * self.nu]
            u_steps = ca.reshape(ca.repmat(U, 1, self.hold).T, 1, self.nu * self.hold)[:, : self.N]
            zt = self.z0[road.name]
            data = ca.vertcat(
                u_steps,
                ca.DM(zt[:-1]).T,
                ca.DM(self.z0_mid[road.name]).T,
                ca.DM(zt[1:]).T,
                ca.repmat(ks_, 1, self.N),
                ca.repmat(cs_, 1, self.N),
            )
            Xn, acc = sim(ca.DM.zeros(4), data)
            X = ca.horzcat(ca.DM.zeros(4), Xn)
            last = q.dynamics(Xn[:, -1], u_steps[-1], zt[-1], ks_, cs_, C)[3]
            acc = ca.horzcat(acc, last)
            u_nodes = ca.horzcat(u_steps, u_steps[-1])
            L = C.r1 * X[0, :] ** 2 + C.r2 * acc**2 + C.r3 * u_nodes**2
            J = J + road.weight * self.h * (ca.sum2(L) - 0.5 * (L[0] + L[-1]))
            for n in XI3_LIMITS[road.kind]:
                cons.append((lim[n] - ca.mmax(X[2, :])) / XI3_SCALE)
            dv = ca.mmax(ca.fabs(X[3, :] - X[1, :]))
            for n in DAMPER_LIMITS:
                cons.append(1.0 - dv / lim[n])
        cons = ca.vertcat(*cons)
        self._f = ca.Function("J", [z], [J, ca.gradient(J, z)])
        self._c = ca.Function("c", [z], [cons, ca.jacobian(cons, z)])
        self.time_build_s = time.perf_counter() - t

    def evaluate(self, Z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        Z = np.atleast_2d(Z)
        self.evaluations += Z.shape[0]
        J = np.array([float(self._f(zi)[0]) for zi in Z])
        c = np.vstack([np.array(self._c(zi)[0]).ravel() for zi in Z])
        return J, c

    def _gradient(self, z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        key = z.tobytes()
        if key not in self._grads:
            self.gradients += 1
            self._grads = {key: (np.array(self._f(z)[1]).ravel(), np.array(self._c(z)[1]))}
        return self._grads[key]

    gradients = 0


def strategy_times(spec, labels: list[str] | None) -> dict:
    pub = compare.published(spec.config)
    runs = (
        [compare.parse_run(s) for s in labels]
        if labels
        else compare.default_runs(list(COMPARED), pub["objective"])
    )
    out = {}
    for oc in compare.run_all(
        spec,
        runs,
        on_done=lambda oc: print(
            f"  {oc.run.label:<28} "
            + (
                f"J = {oc.result.objective:.6g}, {oc.wall_s:.1f} s"
                if oc.result
                else f"failed: {oc.error}"
            ),
            flush=True,
        ),
    ):
        e = compare.entry(oc, spec.problem, pub)
        e.pop("stages", None)
        out[oc.run.label] = {
            **{
                k: e.get(k)
                for k in (
                    "objective",
                    "published_objective",
                    "relative_difference",
                    "status",
                    "success",
                    "iterations",
                    "time_s",
                    "solve_time_s",
                )
            },
            "design": e.get("design"),
            "derived": {k: e["derived"][k] for k in ("ks", "cs") if k in e.get("derived", {})},
        }
        out[oc.run.label]["solution"] = oc.result.solution if oc.result else None
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--strategies", nargs="+", help="default: every registered strategy")
    ap.add_argument("--baseline-maxiter", type=int, default=400)
    ap.add_argument("--baseline-max-s", type=float, default=1800.0)
    ap.add_argument("--unbatched-max-s", type=float, default=900.0)
    ap.add_argument("--skip-baseline", action="store_true")
    ap.add_argument(
        "--baselines",
        nargs="+",
        choices=BASELINES,
        default=list(BASELINES),
        help="which single-shooting baselines to run (default: all)",
    )
    ap.add_argument("--out", type=Path, default=RESULTS)
    ap.add_argument(
        "--markdown-only",
        action="store_true",
        help="only rewrite the Markdown summary from an existing --out JSON",
    )
    args = ap.parse_args(argv)
    md_path = args.out.with_suffix(".md")
    if args.markdown_only:
        import json

        write_text(md_path, markdown(json.loads(args.out.read_text())))
        print(f"written {md_path}")
        return 0

    load_at_start = os.getloadavg()
    spec = load_problem(THESIS)
    print(f"strategies on {THESIS.relative_to(ROOT)}", flush=True)
    t = time.perf_counter()
    strategies = strategy_times(spec, args.strategies)
    total = time.perf_counter() - t
    result: dict = {
        "command": "python benchmarks/suspension.py " + " ".join(argv or sys.argv[1:]),
        "problem": str(THESIS.relative_to(ROOT)),
        "machine": {
            "python": platform.python_version(),
            "processor": platform.processor(),
            "cpus": os.cpu_count(),
            "load_average_at_start": load_at_start,
            "created": time.strftime("%Y-%m-%d %H:%M:%S %Z"),
        },
        "strategies_total_s": total,
        "strategies": {
            k: {kk: vv for kk, vv in v.items() if kk != "solution"} for k, v in strategies.items()
        },
    }
    # in the comparison the strategies share one NLP set-up: time the simultaneous strategy on
    # its own (NLP build, IPOPT set-up and solve) for the ratio to the baseline
    sim = standalone_simultaneous(spec)
    result["simultaneous_standalone"] = {k: v for k, v in sim.items() if k != "solution"}
    print(
        f"  simultaneous on its own: {sim['time_s']:.1f} s (solve {sim['solve_time_s']:.1f} s)",
        flush=True,
    )
    if not args.skip_baseline:
        from codesign_ocp.models.suspension_problem import config_from_file

        cfg = config_from_file(spec.config)
        modes = {
            "unbatched": (ShootingBaseline, False, args.unbatched_max_s),
            "batched": (ShootingBaseline, True, args.baseline_max_s),
            "exact": (ExactShootingBaseline, True, args.baseline_max_s),
        }
        for mode in args.baselines:
            cls, batched, max_s = modes[mode]
            base = cls(cfg.roads, cfg.tf, cfg.rate_hz, cfg.hold, cfg.u_max, batched)
            entry, z = run_baseline(base, spec, cfg, args.baseline_maxiter, max_s, mode)
            result[f"baseline_{mode}"] = entry
            if sim and sim["solution"] is not None:
                result[f"ratio_{mode}"] = ratios(base, entry, sim, result)
    result["machine"]["load_average_at_end"] = os.getloadavg()
    write_json(args.out, compare_jsonable(result))
    write_text(md_path, markdown(compare_jsonable(result)))
    print(f"written {args.out}")
    return 0


def standalone_simultaneous(spec) -> dict:
    """The simultaneous strategy from a fresh start: J, time with set-up, solve time."""
    from codesign_ocp.strategies import run_strategy

    r = run_strategy("simultaneous", spec.problem, spec.transcription, spec.solver_options)
    st = r.stages[0]
    return {
        "objective": r.objective,
        "success": r.success,
        "time_s": r.time_s,
        "solve_time_s": st["time_solve_s"],
        "build_time_s": st["time_build_s"],
        "solution": r.solution,
    }


def run_baseline(base: ShootingBaseline, spec, cfg, maxiter: int, max_s: float, mode: str):
    """Solve with the baseline from the mid-range plant and zero inputs; its record and z."""
    x0 = np.array([v.init for v in spec.problem.designs])
    z0 = base.z_of(x0, {r.name: np.zeros(base.N) for r in cfg.roads})
    print(
        f"single-shooting SLSQP baseline ({mode}), {base.n} variables "
        f"(at most {maxiter} iterations, {max_s:g} s)",
        flush=True,
    )
    t = time.perf_counter()
    for _ in range(10):  # one simulation at a time
        base.evaluate(z0)
    per_sim = (time.perf_counter() - t) / 10
    base.evaluations = 0
    b = base.solve(z0, maxiter, max_s)
    print(
        f"  J = {b['J']:.6g} after {b['iterations']} iterations, {b['time_s']:.1f} s: "
        f"{b['status']}",
        flush=True,
    )
    entry = {k: v for k, v in b.items() if k not in ("z", "history")}
    entry["time_per_single_simulation_s"] = per_sim
    entry["history"] = b["history"][:: max(1, len(b["history"]) // 50)]
    common = (
        "scipy SLSQP, fixed-step RK4 at the grid rate, state constraints as maxima over the "
        "samples, start: mid-range plant, zero inputs; "
    )
    if isinstance(base, ExactShootingBaseline):
        entry["time_build_s"] = base.time_build_s
        entry["gradients"] = base.gradients
        entry["method"] = common + (
            "the simulation a CasADi graph (one mapaccum of an SX RK4 step per road), exact "
            "gradient and constraint Jacobian by automatic differentiation through it"
        )
    else:
        entry["time_build_s"] = 0.0
        entry["method"] = common + (
            "forward differences (step sqrt(eps) max(|z|, 1)), gradient simulations "
            + ("batched in numpy" if base.batched else "one at a time")
        )
    xpb = base.lo + b["z"][:7] * (base.hi - base.lo)
    entry["design"] = dict(zip(q.PLANT_NAMES, map(float, xpb)))
    dq = q.derived(xpb, C)
    entry["derived"] = {"ks": float(dq["ks"]), "cs": float(dq["cs"])}
    return entry, b["z"]


def ratios(base: ShootingBaseline, entry: dict, sim: dict, result: dict) -> dict:
    """Time ratios against the simultaneous strategy, with both optima through the baseline's
    own RK4 objective (equal footing for "equal or better J")."""
    sol = sim["solution"]
    xp = np.array([sol.design[n] for n in q.PLANT_NAMES])
    zs = base.z_of(xp, {r: tr.controls["u"] for r, tr in sol.scenarios.items()})
    Js, cs_ = base.evaluate(zs)
    result["simultaneous_in_baseline_objective"] = {
        "J": float(Js[0]),
        "max_violation": float(max(0.0, -cs_.min())),
        "note": "the simultaneous optimum's plant and inputs through the baseline's RK4 "
        "objective and constraints",
    }
    gap = entry["J"] - float(Js[0])
    total = entry["time_s"] + entry.get("time_build_s", 0.0)
    out = {
        "baseline_time_over_simultaneous_time": total / sim["time_s"],
        "baseline_time_over_simultaneous_solve_time": total / sim["solve_time_s"],
        "baseline_solve_time_over_simultaneous_solve_time": entry["time_s"] / sim["solve_time_s"],
        "J_baseline_minus_J_simultaneous_rk4": gap,
        "simultaneous_J_equal_or_better": gap >= -1e-6 * abs(float(Js[0])),
        "is_lower_bound": bool(entry["stopped_by_time_budget"] and gap > 0),
    }
    kind = "at least " if out["is_lower_bound"] else ""
    print(
        f"  simultaneous through the baseline's objective: J = {Js[0]:.6g}; time ratio "
        f"{kind}{out['baseline_time_over_simultaneous_time']:.0f}x",
        flush=True,
    )
    return out


def markdown(r: dict) -> str:
    """A short page of the benchmark's numbers (generated with the JSON, not typed)."""
    m = r["machine"]
    lines = [
        "# Suspension co-design: speed (generated by benchmarks/suspension.py)",
        "",
        f"Command: `{r['command']}`; {m['created']}, {m['cpus']} CPUs, load average "
        f"{m['load_average_at_start'][0]:.1f} at the start, {m['load_average_at_end'][0]:.1f} "
        "at the end.",
        "",
        f"All strategies of the comparison, one after the other (shared NLP set-up): "
        f"{r['strategies_total_s']:.1f} s.",
        "",
        "| strategy | J | time [s] | of which solving [s] |",
        "|---|---|---|---|",
    ]
    for label, e in r["strategies"].items():
        solve = e.get("solve_time_s")
        lines.append(
            f"| `{label}` | {e['objective']:.6g} | {e['time_s']:.1f} | "
            + ("–" if solve is None else f"{solve:.2f}")
            + " |"
        )
    s = r.get("simultaneous_standalone")
    if s:
        lines += [
            "",
            f"The simultaneous strategy on its own: J = {s['objective']:.6g}, "
            f"{s['time_s']:.2f} s in all (NLP build and IPOPT set-up {s['build_time_s']:.2f}"
            f" s, solve {s['solve_time_s']:.2f} s).",
        ]
    rk4 = r.get("simultaneous_in_baseline_objective")
    titles = {
        "unbatched": "fmincon-style single-shooting baseline, unbatched",
        "batched": "fmincon-style single-shooting baseline, batched",
        "exact": "single shooting with exact gradients (CasADi AD), the fair baseline",
    }
    for mode in BASELINES:
        b, q_ = r.get(f"baseline_{mode}"), r.get(f"ratio_{mode}")
        if not b:
            continue
        build = b.get("time_build_s") or 0.0
        lines += [
            "",
            f"## {titles[mode]}",
            "",
            f"{b['method']}.",
            "",
            f"- J = {b['J']:.6g} (max violation {b['max_violation']:.1e}) after "
            f"{b['iterations']} SLSQP iterations and {b['simulations']} simulations"
            + (f" and {b['gradients']} exact gradients" if b.get("gradients") else "")
            + f", {b['time_s']:.1f} s"
            + (f" (and {build:.1f} s to build the CasADi graph)" if build else "")
            + f": {b['status']}",
        ]
        if q_ and rk4:
            kind = "at least " if q_["is_lower_bound"] else ""
            lines += [
                f"- the simultaneous optimum through the baseline's own RK4 objective: "
                f"J = {rk4['J']:.6g}; baseline minus ours: "
                f"{q_['J_baseline_minus_J_simultaneous_rk4']:+.2e}",
                f"- time ratio baseline / simultaneous: {kind}"
                f"{q_['baseline_time_over_simultaneous_time']:.1f}x (against the solve "
                f"alone: {kind}{q_['baseline_time_over_simultaneous_solve_time']:.1f}x"
                + (
                    f"; solve against solve: "
                    f"{q_['baseline_solve_time_over_simultaneous_solve_time']:.1f}x"
                    if build and "baseline_solve_time_over_simultaneous_solve_time" in q_
                    else ""
                )
                + ")",
            ]
    return "\n".join(lines) + "\n"


def compare_jsonable(d):
    from codesign_ocp.report.run_folder import jsonable

    return jsonable(d)


if __name__ == "__main__":
    sys.exit(main())
