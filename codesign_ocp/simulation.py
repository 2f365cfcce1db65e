"""Accurate simulation of a problem's model with CasADi's integrators (cvodes, idas).

Used to validate optima (re-simulate the optimal design and inputs, compare the cost) and to make
initial guesses. Inputs are piecewise constant on the scenario grid, or given by a feedback law
(symbolic expressions of the states, design, parameters, data and time). Data inputs are evaluated
inside the integrator by a spline of their values, so that they vary within grid intervals.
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

    @property
    def X(self) -> np.ndarray:
        return np.vstack(list(self.states.values()))

    def guess_source(self) -> dict:
        """This trajectory as an initial guess for a TranscribedNLP (linear interpolation)."""
        entry: dict[str, Any] = {}
        for n, v in {**self.states, **self.controls}.items():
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
    values on each grid interval (array of N), a table (t, v), a callable of t or a constant;
    held constant on each grid interval. feedback: per control an expression of the problem's
    symbols (states, design, parameters, data, t), substituted into the dynamics instead.
    x0: initial states (defaults: the scenario's `initial`, then the declared initial values).
    t_eval: output times (defaults: the scenario grid). Lagrange terms are integrated as
    quadratures; Mayer terms evaluated at the end.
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
    d, p, w = problem.syms("design"), problem.parameter_syms(), problem.syms("data")
    rhs = problem.rhs()
    lag = [c for c in problem.costs if c.kind == "lagrange" and c.applies(sc.name)]
    L = ca.vertcat(*[c.weight * c.expr for c in lag]) if lag else ca.SX(0, 1)
    fb_names = set((feedback or {}).keys())
    for n in fb_names:
        if n not in {c.name for c in ctrls}:
            raise ProblemError(f"simulate: feedback for unknown control {n!r}")
    if fb_names:
        law = [ca.SX(feedback[c.name]) if c.name in fb_names else c.sym for c in ctrls]
        rhs = ca.substitute(rhs, u, ca.vertcat(*law))
        L = ca.substitute(L, u, ca.vertcat(*law))
        u_law = ca.Function("law", [x, u, d, p, w, t], [ca.vertcat(*law)])
    else:
        u_law = None

    # MX graph: data through splines of their sampled values, so they vary within intervals;
    # time normalized to one step [t0, t0 + h], integrated step by step so that every control
    # switch restarts the integrator (a jump inside a step defeats its error test)
    xm, um, tau = ca.MX.sym("x", x.numel()), ca.MX.sym("u", u.numel()), ca.MX.sym("tau")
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
    fx = ca.Function("f", [x, u, d, p, w, t], [rhs, L])
    dm, pm_ = pm[: d.numel()], pm[d.numel() :]
    ode, quad = fx(xm, um, dm, pm_, wm, tm)
    dae = {"x": xm, "p": ca.vertcat(um, pm, t0m, hm), "t": tau, "ode": hm * ode, "quad": hm * quad}
    opts = {"abstol": atol, "reltol": rtol, "max_num_steps": 100000}
    opts.update(options or {})
    step = ca.integrator("sim", plugin, dae, 0.0, 1.0, opts)

    # initial state and held controls
    x_init = np.array([v.init for v in states], float)
    for i, v in enumerate(states):
        if v.name in sc.initial:
            x_init[i] = sc.initial[v.name]
        if x0 and v.name in x0:
            x_init[i] = float(x0[v.name])
    for n in x0 or {}:
        if n not in {v.name for v in states}:
            raise ProblemError(f"simulate: x0 names unknown state {n!r}")
    U = np.zeros((len(ctrls), tg.size - 1))
    k = np.clip(
        np.searchsorted(grid, tg[:-1] + 1e-12 * max(1.0, abs(tf)), side="right") - 1, 0, sc.N - 1
    )
    for j, c in enumerate(ctrls):
        if c.name in fb_names:
            continue
        spec = (controls or {}).get(c.name, c.init)
        arr = np.asarray(spec, float) if not callable(spec) and np.ndim(spec) == 1 else None
        if arr is not None and arr.size == sc.N:
            U[j] = arr[k]
        else:
            U[j] = evaluate_source(spec, grid[k], f"simulate: control {c.name!r}")
    dnum = np.array([dvals[v.name] for v in des], float)
    pnum = np.array([pvals[v.name] for v in prm], float)
    pnum = np.concatenate([dnum, pnum, np.array(problem.derived_function()(dnum, pnum)).ravel()])
    X = np.zeros((x.numel(), tg.size))
    X[:, 0] = x_init
    Q = np.zeros((L.numel(), tg.size))
    for i in range(tg.size - 1):
        res = step(x0=X[:, i], p=np.concatenate([U[:, i], pnum, [tg[i], tg[i + 1] - tg[i]]]))
        X[:, i + 1] = np.array(res["xf"]).ravel()
        Q[:, i + 1] = Q[:, i] + np.array(res["qf"]).ravel()
    # keep only requested times
    sel = np.searchsorted(tg, t_out)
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
                        np.r_[U[:, min(i, U.shape[1] - 1)]],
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
        Ufull = np.column_stack([U, U[:, -1:]]) if U.size else np.zeros((0, tg.size))
    terms = {c.name: float(Q[i, -1]) for i, c in enumerate(lag)} if lag else {}
    x0s, xfs = problem.boundary_syms()
    for c in problem.costs:
        if c.kind == "mayer" and c.applies(sc.name):
            fm = ca.Function("m", [x0s, xfs, d, p, problem.final_time], [c.weight * c.expr])
            terms[c.name] = float(fm(X[:, 0], X[:, -1], pnum[: d.numel()], pnum[d.numel() :], tf))
    return Simulation(
        sc.name,
        t_out,
        {v.name: X[i, sel] for i, v in enumerate(states)},
        {c.name: Ufull[j, sel] for j, c in enumerate(ctrls)},
        terms,
        float(sum(terms.values())),
        dvals,
    )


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

    for v in [*problem.states, *problem.controls]:
        vals = sim.states[v.name] if v.kind == "state" else sim.controls[v.name]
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
    x, u, d = problem.syms("state"), problem.syms("control"), problem.syms("design")
    p, w = problem.parameter_syms(), problem.syms("data")
    x0s, xfs = problem.boundary_syms()
    for c in problem.constraints:
        if not c.applies(sc.name):
            continue
        if c.kind == "path":
            f = ca.Function("g", [x, u, d, p, w, problem.t], [c.expr]).map(sim.t.size)
            g = np.array(f(X, U, dvals, pfull, W, sim.t.reshape(1, -1))).reshape(c.size, -1)
            times = sim.t
        elif c.kind == "boundary":
            f = ca.Function("g", [x0s, xfs, d, p, problem.final_time], [c.expr])
            g = np.array(f(X[:, 0], X[:, -1], dvals, pfull, sim.t[-1])).reshape(c.size, 1)
            times = None
        else:
            g = np.array(ca.Function("g", [d, p], [c.expr])(dvals, pfull)).reshape(c.size, 1)
            times = None
        for k in range(c.size):
            label = c.name if c.size == 1 else f"{c.name}[{k}]"
            add(f"{c.kind} constraint {label} below {c.lb[k]:g}", c.lb[k] - g[k], times)
            add(f"{c.kind} constraint {label} above {c.ub[k]:g}", g[k] - c.ub[k], times)
    return sorted(out, key=lambda e: -e["violation"])
