"""Accurate simulation of a problem's model with CasADi's integrators (cvodes, idas).

Used to validate optima (re-simulate the optimal design and inputs, compare the cost) and to make
initial guesses. Inputs are piecewise constant on the scenario grid, or given by a feedback law
(symbolic expressions of the states, algebraics, design, parameters, data and time). Data inputs
are evaluated inside the integrator by a spline of their values, so that they vary within grid
intervals. A problem with algebraic variables is a semi-explicit index-1 DAE, integrated by IDAS
from consistent initial algebraics (Newton on the algebraic equations from their guesses).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import casadi as ca
import numpy as np

from .errors import ProblemError
from .nlp import evaluate_source
from .problem import Problem, Scenario
from .transcription.controls import ControlProfile


@dataclass
class Simulation:
    """A simulated trajectory with the cost terms integrated along it."""

    scenario: str
    t: np.ndarray
    states: dict[str, np.ndarray]
    controls: dict[str, np.ndarray]  # at t (the value held on the interval starting there)
    objective_terms: dict[str, float]
    objective: float  # sum of terms, not weighted by the scenario weight
    design: dict[str, float] = field(default_factory=dict)
    algebraics: dict[str, np.ndarray] = field(default_factory=dict)  # at t

    @property
    def X(self) -> np.ndarray:
        """States as one array (nx, len(t)), in declaration order."""
        return np.vstack(list(self.states.values()))

    def guess_source(self) -> dict:
        """This trajectory as an initial guess for a TranscribedNLP (linear interpolation)."""
        entry: dict[str, Any] = {}
        for n, v in {**self.states, **self.algebraics, **self.controls}.items():
            entry[n] = (self.t.copy(), np.asarray(v, float).copy())
        return {"__design__": dict(self.design), self.scenario: entry}


def _scenario(problem: Problem, scenario: str | Scenario) -> Scenario:
    if isinstance(scenario, Scenario):
        return scenario
    for s in problem.scenarios:
        if s.name == scenario:
            return s
    raise ProblemError(f"simulate: no scenario {scenario!r}")


def simulate(
    problem: Problem,
    scenario: str | Scenario,
    design: Mapping[str, float] | None = None,
    controls: Mapping[str, Any] | None = None,
    feedback: Mapping[str, Any] | None = None,
    x0: Mapping[str, float] | None = None,
    parameters: Mapping[str, float] | None = None,
    t_eval: np.ndarray | None = None,
    tf: float | None = None,
    plugin: str = "cvodes",
    rtol: float = 1e-9,
    atol: float = 1e-11,
    data_samples: int = 20,
    options: Mapping[str, Any] | None = None,
) -> Simulation:
    """Integrate the model over one scenario.

    design: values by name (defaults: the declared initial values). controls: per control, the
    values on each grid interval (array of N), a table (t, v), a callable of t or a constant,
    held constant on each grid interval; or a `ControlProfile` (`Solution.control_profiles`),
    followed exactly inside each interval (held, linear or polynomial as the NLP had it).
    feedback: per control an expression of the problem's symbols (states, algebraics, design,
    parameters, data, t), substituted into the dynamics instead. x0: initial states (defaults:
    the scenario's `initial`, then the declared initial values); it may also give starting
    values of algebraics, which are then made consistent (default start: the scenario's guess,
    then the declared initial value). With algebraics the integrator is IDAS (`plugin` cvodes
    is replaced). t_eval: output times (defaults: the scenario grid). Lagrange terms are
    integrated as quadratures; Mayer terms evaluated at the end.
    """
    sc = _scenario(problem, scenario)
    problem.validate()
    states, ctrls = problem.states, problem.controls
    des, prm, dat = problem.designs, problem.parameters, problem.data_inputs
    dvals = problem.initial_design()
    for n, v in (design or {}).items():
        if n not in dvals:
            raise ProblemError(f"simulate: unknown design variable {n!r}")
        dvals[n] = float(v)
    pvals = {v.name: v.init for v in prm}
    pvals.update(sc.parameters)
    pvals.update(parameters or {})
    tf = sc.tf if tf is None else float(tf)
    frac = sc.interval_fractions()
    grid = sc.t0 + (tf - sc.t0) * np.concatenate([[0.0], np.cumsum(frac)])
    t_out = grid if t_eval is None else np.asarray(t_eval, float)
    if t_out[0] < sc.t0 - 1e-12 or t_out[-1] > tf + 1e-9 or np.any(np.diff(t_out) <= 0):
        raise ProblemError("simulate: t_eval must increase within the scenario horizon")
    # output grid: the union of control switching times and requested times
    tg = np.union1d(np.union1d(grid, t_out), [sc.t0])
    tg = tg[(tg >= sc.t0) & (tg <= tf + 1e-12)]

    x, u, t = problem.syms("state"), problem.syms("control"), problem.t
    z, alg_vars = problem.syms("algebraic"), problem.algebraics
    d, p, w = problem.syms("design"), problem.parameter_syms(), problem.syms("data")
    rhs, alg = problem.rhs(), problem.residuals()
    lag = [c for c in problem.costs if c.kind == "lagrange" and c.applies(sc.name)]
    L = ca.vertcat(*[c.weight * c.expr for c in lag]) if lag else ca.SX(0, 1)
    fb_names = set((feedback or {}).keys())
    for n in fb_names:
        if n not in {c.name for c in ctrls}:
            raise ProblemError(f"simulate: feedback for unknown control {n!r}")
    if fb_names:
        law = [ca.SX(feedback[c.name]) if c.name in fb_names else c.sym for c in ctrls]
        rhs = ca.substitute(rhs, u, ca.vertcat(*law))
        alg = ca.substitute(alg, u, ca.vertcat(*law))
        L = ca.substitute(L, u, ca.vertcat(*law))
        u_law = ca.Function("law", [x, z, u, d, p, w, t], [ca.vertcat(*law)])
    else:
        u_law = None

    profiles = {n: v for n, v in (controls or {}).items() if isinstance(v, ControlProfile)}
    K = max([pr.degree + 1 for pr in profiles.values()], default=1)
    s_nodes = control_nodes(K)
    step, res, (xm, zm, um, pm, t0m, hm, tau) = step_integrator(
        problem, sc, tf, rhs, alg, L, K, plugin, rtol, atol, options, data_samples
    )

    # initial state and held controls
    x_init = np.array([v.init for v in states], float)
    for i, v in enumerate(states):
        if v.name in sc.initial:
            x_init[i] = sc.initial[v.name]
        if x0 and v.name in x0:
            x_init[i] = float(x0[v.name])
    t_start = np.array([sc.t0])
    z_start = np.array(
        [evaluate_source(sc.guess.get(v.name, v.init), t_start, "guess")[0] for v in alg_vars],
        float,
    )
    for i, v in enumerate(alg_vars):
        if x0 and v.name in x0:
            z_start[i] = float(x0[v.name])
    for n in x0 or {}:
        if n not in {v.name for v in [*states, *alg_vars]}:
            raise ProblemError(f"simulate: x0 names unknown state {n!r}")
    # control values of each step: at its K nodes (Us), at its start and its end
    n_steps = tg.size - 1
    Us = np.zeros((len(ctrls), K, n_steps))
    U_start, U_end = np.zeros((len(ctrls), n_steps)), np.zeros((len(ctrls), n_steps))
    k = np.clip(
        np.searchsorted(grid, tg[:-1] + 1e-12 * max(1.0, abs(tf)), side="right") - 1, 0, sc.N - 1
    )
    h = np.diff(grid)
    for j, c in enumerate(ctrls):
        if c.name in fb_names:
            continue
        spec = (controls or {}).get(c.name, c.init)
        if isinstance(spec, ControlProfile):
            if spec.control.N != sc.N or not np.allclose(spec.grid, grid, rtol=0, atol=1e-9):
                raise ProblemError(f"simulate: control {c.name!r}: profile of another grid")
            for i in range(n_steps):
                s0, s1 = (tg[i] - grid[k[i]]) / h[k[i]], (tg[i + 1] - grid[k[i]]) / h[k[i]]
                at = np.r_[s0 + (s1 - s0) * np.asarray(s_nodes), s0, s1]
                vals = spec.on_interval(int(k[i]), at)
                Us[j, :, i], U_start[j, i], U_end[j, i] = vals[:K], vals[K], vals[K + 1]
            continue
        arr = np.asarray(spec, float) if not callable(spec) and np.ndim(spec) == 1 else None
        if arr is not None and arr.size == sc.N:
            held = arr[k]
        else:
            held = evaluate_source(spec, grid[k], f"simulate: control {c.name!r}")
        Us[j] = held[None, :]
        U_start[j], U_end[j] = held, held
    dnum = np.array([dvals[v.name] for v in des], float)
    pnum = np.array([pvals[v.name] for v in prm], float)
    pnum = np.concatenate([dnum, pnum, np.array(problem.derived_function()(dnum, pnum)).ravel()])
    X = np.zeros((x.numel(), tg.size))
    X[:, 0] = x_init
    Z = np.zeros((z.numel(), tg.size))
    Q = np.zeros((L.numel(), tg.size))
    if alg_vars:
        # algebraics at a time: consistent with the control held from there on (the value
        # reported for the controls), by Newton; the start of the DAE's steps
        g0 = ca.Function("g", [zm, ca.vertcat(xm, um, pm, t0m, hm, tau)], [res])

        def consistent(i: int, z_from: np.ndarray) -> np.ndarray:
            u_i = Us[:, :, min(i, n_steps - 1)].ravel(order="F")
            return _consistent(g0, z_from, np.concatenate([X[:, i], u_i, pnum, [tg[i], 0, 0]]))

        Z[:, 0] = consistent(0, z_start)
    for i in range(tg.size - 1):
        u_i = Us[:, :, i].ravel(order="F")
        args = {"x0": X[:, i], "p": np.concatenate([u_i, pnum, [tg[i], tg[i + 1] - tg[i]]])}
        if alg_vars:
            args["z0"] = Z[:, i]
        out = step(**args)
        X[:, i + 1] = np.array(out["xf"]).ravel()
        if alg_vars:
            Z[:, i + 1] = np.array(out["zf"]).ravel()
            if i + 1 < n_steps and np.any(U_start[:, i + 1] != U_end[:, i]):
                Z[:, i + 1] = consistent(i + 1, Z[:, i + 1])
        Q[:, i + 1] = Q[:, i] + np.array(out["qf"]).ravel()
    # keep only requested times; controls at each time: from there on (at tf: the last value)
    sel = np.searchsorted(tg, t_out)
    U_at = np.column_stack([U_start, U_end[:, -1:]]) if n_steps else np.zeros((len(ctrls), 1))
    if u_law is not None:
        wv = (
            np.vstack([evaluate_source(sc.data[v.name], tg, "data") for v in dat])
            if dat
            else np.zeros((0, tg.size))
        )
        Ufull = np.column_stack(
            [
                np.array(
                    u_law(
                        X[:, i],
                        Z[:, i],
                        U_at[:, i],
                        pnum[: d.numel()],
                        pnum[d.numel() :],
                        wv[:, i],
                        tg[i],
                    )
                ).ravel()
                for i in range(tg.size)
            ]
        )
    else:
        Ufull = U_at
    terms = {c.name: float(Q[i, -1]) for i, c in enumerate(lag)} if lag else {}
    x0s, xfs = problem.boundary_syms()
    for c in problem.costs:
        if c.kind == "mayer" and c.applies(sc.name):
            fm = ca.Function("m", [x0s, xfs, d, p, problem.final_time], [c.weight * c.expr])
            ends = (np.r_[X[:, 0], Z[:, 0]], np.r_[X[:, -1], Z[:, -1]])
            terms[c.name] = float(fm(*ends, pnum[: d.numel()], pnum[d.numel() :], tf))
    return Simulation(
        sc.name,
        t_out,
        {v.name: X[i, sel] for i, v in enumerate(states)},
        {c.name: Ufull[j, sel] for j, c in enumerate(ctrls)},
        terms,
        float(sum(terms.values())),
        dvals,
        {v.name: Z[i, sel] for i, v in enumerate(alg_vars)},
    )


def control_nodes(K: int) -> np.ndarray:
    """Where a step's K control samples sit (relative times; Chebyshev points for K > 1)."""
    return 0.5 - 0.5 * np.cos(np.pi * (2 * np.arange(K) + 1) / (2 * K)) if K > 1 else np.zeros(1)


def step_integrator(
    problem: Problem,
    sc: Scenario,
    tf: float,
    rhs: ca.SX,
    alg: ca.SX,
    L: ca.SX,
    K: int = 1,
    plugin: str = "cvodes",
    rtol: float = 1e-9,
    atol: float = 1e-11,
    options: Mapping[str, Any] | None = None,
    data_samples: int = 20,
):
    """An integrator of one step [t0, t0 + h] of the model (dx/dt = rhs, 0 = alg, cost
    integrands L): time normalized to tau in [0, 1]; parameters p = [u (nu x K, the controls
    at the step's `control_nodes(K)`, interpolated inside), design, model parameters, t0, h];
    data through a spline of their values over the scenario, so they vary inside a step.
    Returns the integrator, the algebraic residual (MX) and its symbols (x, z, u, p, t0, h, tau).
    """
    x, u, t = problem.syms("state"), problem.syms("control"), problem.t
    z = problem.syms("algebraic")
    d, p, w = problem.syms("design"), problem.parameter_syms(), problem.syms("data")
    dat = problem.data_inputs
    xm, um, tau = ca.MX.sym("x", x.numel()), ca.MX.sym("u", u.numel() * K), ca.MX.sym("tau")
    zm = ca.MX.sym("z", z.numel())
    s_nodes = control_nodes(K)
    basis = ca.vertcat(*[ca.MX(1.0) if K == 1 else _lagrange(s_nodes, m, tau) for m in range(K)])
    u_tau = ca.mtimes(ca.reshape(um, u.numel(), K), basis)
    pm = ca.MX.sym("p", d.numel() + p.numel())
    t0m, hm = ca.MX.sym("t0"), ca.MX.sym("h")
    tm = t0m + hm * tau
    t_fine = np.linspace(sc.t0, tf, max(data_samples * sc.N, 4) + 1)
    if dat:
        wvals = np.vstack(
            [evaluate_source(sc.data[v.name], t_fine, f"data {v.name!r}") for v in dat]
        )
        spline = ca.interpolant("data", "bspline", [t_fine], wvals.ravel(order="F"))
        wm = spline(tm)
    else:
        wm = ca.MX(0, 1)
    fx = ca.Function("f", [x, z, u, d, p, w, t], [rhs, alg, L])
    dm, pm_ = pm[: d.numel()], pm[d.numel() :]
    ode, res, quad = fx(xm, zm, u_tau, dm, pm_, wm, tm)
    dae = {"x": xm, "p": ca.vertcat(um, pm, t0m, hm), "t": tau, "ode": hm * ode, "quad": hm * quad}
    if z.numel():
        dae.update({"z": zm, "alg": res})
        plugin = "idas" if plugin == "cvodes" else plugin
    # the cost terms are what a re-simulation checks: their quadratures under error control too
    opts = {"abstol": atol, "reltol": rtol, "max_num_steps": 100000, "quad_err_con": True}
    opts.update(options or {})
    step = ca.integrator("sim", plugin, dae, 0.0, 1.0, opts)
    return step, res, (xm, zm, um, pm, t0m, hm, tau)


def _lagrange(nodes: np.ndarray, m: int, tau: ca.MX) -> ca.MX:
    """The m-th Lagrange basis polynomial on `nodes`, at tau (symbolic)."""
    out = ca.MX(1.0)
    for r, tr in enumerate(nodes):
        if r != m:
            out = out * (tau - tr) / (nodes[m] - tr)
    return out


def _consistent(g: ca.Function, z0: np.ndarray, prm: np.ndarray) -> np.ndarray:
    """Algebraics solving g(z, prm) = 0 by Newton from z0 (the DAE's initial values)."""
    rf = ca.rootfinder("consistent", "newton", g, {"abstol": 1e-12, "max_iter": 100})
    try:
        return np.array(rf(z0, prm)).ravel()
    except RuntimeError as e:
        raise ProblemError(
            f"simulate: no consistent initial algebraics from the guess {z0} "
            f"({str(e).strip().splitlines()[-1][:120]})"
        ) from None


def violations(
    problem: Problem,
    sim: Simulation,
    parameters: Mapping[str, float] | None = None,
    tol: float = 1e-6,
) -> list[dict]:
    """What a simulated trajectory violates, worst first: state and input bounds, the
    scenario's final values, path constraints (at the simulation's times), boundary and design
    constraints. Each entry: name, violation (in the constraint's units), time (or None)."""
    sc = _scenario(problem, sim.scenario)
    out: list[dict] = []

    def add(name: str, excess: np.ndarray, times: np.ndarray | None) -> None:
        excess = np.where(np.isnan(excess), np.inf, np.asarray(excess, float))
        k = int(np.argmax(excess))
        if excess[k] > tol:
            t = None if times is None else float(times[k])
            out.append({"name": name, "violation": float(excess[k]), "time": t})

    for v in [*problem.states, *problem.algebraics, *problem.controls]:
        vals = {"state": sim.states, "algebraic": sim.algebraics}.get(v.kind, sim.controls)[v.name]
        lo, hi = sc.bounds.get(v.name, (v.lb, v.ub))
        add(f"{v.kind} {v.name} below its lower bound {lo:g}", lo - vals, sim.t)
        add(f"{v.kind} {v.name} above its upper bound {hi:g}", vals - hi, sim.t)
    for n, target in sc.final.items():
        end = float(sim.states[n][-1])
        add(
            f"final value of state {n} ({end:.6g}, not {target:g})",
            np.array([abs(end - target)]),
            sim.t[-1:],
        )

    start = problem.initial_design()
    dvals = np.array([sim.design.get(v.name, start[v.name]) for v in problem.designs], float)
    pvals = {v.name: v.init for v in problem.parameters}
    pvals.update(sc.parameters)
    pvals.update(parameters or {})
    pnum = np.array([pvals[v.name] for v in problem.parameters], float)
    pfull = np.concatenate([pnum, np.array(problem.derived_function()(dvals, pnum)).ravel()])
    X = np.vstack([sim.states[v.name] for v in problem.states])
    Z = (
        np.vstack([sim.algebraics[v.name] for v in problem.algebraics])
        if problem.algebraics
        else np.zeros((0, sim.t.size))
    )
    U = (
        np.vstack([sim.controls[c.name] for c in problem.controls])
        if problem.controls
        else np.zeros((0, sim.t.size))
    )
    W = (
        np.vstack([evaluate_source(sc.data[v.name], sim.t, "data") for v in problem.data_inputs])
        if problem.data_inputs
        else np.zeros((0, sim.t.size))
    )
    x, z = problem.syms("state"), problem.syms("algebraic")
    u, d = problem.syms("control"), problem.syms("design")
    p, w = problem.parameter_syms(), problem.syms("data")
    x0s, xfs = problem.boundary_syms()
    for c in problem.constraints:
        if not c.applies(sc.name):
            continue
        if c.kind == "path":
            f = ca.Function("g", [x, z, u, d, p, w, problem.t], [c.expr]).map(sim.t.size)
            g = np.array(f(X, Z, U, dvals, pfull, W, sim.t.reshape(1, -1))).reshape(c.size, -1)
            times = sim.t
        elif c.kind == "boundary":
            f = ca.Function("g", [x0s, xfs, d, p, problem.final_time], [c.expr])
            ends = np.vstack([X, Z])
            g = np.array(f(ends[:, 0], ends[:, -1], dvals, pfull, sim.t[-1])).reshape(c.size, 1)
            times = None
        else:
            g = np.array(ca.Function("g", [d, p], [c.expr])(dvals, pfull)).reshape(c.size, 1)
            times = None
        for k in range(c.size):
            label = c.name if c.size == 1 else f"{c.name}[{k}]"
            add(f"{c.kind} constraint {label} below {c.lb[k]:g}", c.lb[k] - g[k], times)
            add(f"{c.kind} constraint {label} above {c.ub[k]:g}", g[k] - c.ub[k], times)
    return sorted(out, key=lambda e: -e["violation"])
