"""Nested co-design (thesis 1.5–1.6): an outer search over the plant, an inner optimal control.

Every outer evaluation solves the inner problem (control parameters, inputs and states for the
fixed plant) to optimality. The outer gradient is the parametric sensitivity of the inner
optimum: with the plant fixed as variables held at their bounds, IPOPT's bound multipliers of the
plant are minus the derivative of the optimal cost (envelope theorem), so no finite differences
are needed. The outer problem (SLSQP) carries the design constraints that involve the plant only;
an inner problem that fails adds a penalty on its constraint violation.
"""

from __future__ import annotations

from typing import Any

import casadi as ca
import numpy as np
from scipy.optimize import minimize

from ..problem import Problem
from ..solution import Solution
from .base import CoDesignSetup, StrategyResult, register, stage_summary
from .partial import _passive


class InnerProblem:
    """J*(xp) and its gradient, for plant values xp, with warm starts between calls."""

    def __init__(self, setup: CoDesignSetup, start: Solution, penalty: float) -> None:
        self.setup, self.penalty = setup, penalty
        self.last = start
        self.best: Solution | None = None
        self.evaluations: list[dict] = []
        nlp = setup.nlp
        self.idx = np.array([nlp.design_index(n) for n in setup.plant])
        self.scale = nlp.w_scale[self.idx]

    def __call__(self, xp: np.ndarray) -> tuple[float, np.ndarray]:
        fixed = dict(zip(self.setup.plant, map(float, xp)))
        sol = self.setup.solver.solve(guess=self.last.w, fixed=fixed)
        if not sol.success:  # a cold start from the last good point may still succeed
            sol = self.setup.solver.solve(guess=self.last.w, fixed=fixed, warm_start=None)
        grad = -sol.lam_x[self.idx] / self.scale
        J = sol.objective
        if sol.success:
            self.last = sol
            if self.best is None or J < self.best.objective:
                self.best = sol
        else:
            J += self.penalty * sol.max_violation
        self.evaluations.append(
            {"plant": fixed, "objective": J, "success": sol.success, "iterations": sol.iterations}
        )
        return J, grad


def plant_only_constraints(setup: CoDesignSetup) -> list[dict]:
    """SLSQP inequality constraints (>= 0) from design constraints that involve the plant only."""
    pb = setup.problem
    dsyms = {v.name: v.sym for v in pb.designs}
    xp = ca.vertcat(*[dsyms[n] for n in setup.plant])
    others = ca.vertcat(*[dsyms[n] for n in setup.control]) if setup.control else ca.SX(0, 1)
    pvals = {v.name: v.init for v in pb.parameters}
    rows, lo, hi = [], [], []
    for c in pb.constraints:
        if c.kind != "design":
            continue
        pnum = ca.DM([pvals[v.name] for v in pb.parameters])
        e = ca.substitute(
            c.expr, pb.syms("derived"), pb.derived_function()(pb.syms("design"), pnum)
        )
        e = ca.substitute(e, pb.syms("parameter"), pnum) if pvals else e
        if others.numel() and ca.depends_on(e, others):
            continue
        for k in range(c.size):
            if np.isfinite(c.ub[k]):
                rows.append((c.ub[k] - e[k]) / c.scale[k])
            if np.isfinite(c.lb[k]):
                rows.append((e[k] - c.lb[k]) / c.scale[k])
    if not rows:
        return []
    g = ca.vertcat(*rows)
    fg = ca.Function("outer_g", [xp], [g, ca.jacobian(g, xp)])
    return [
        {
            "type": "ineq",
            "fun": lambda x: np.array(fg(x)[0]).ravel(),
            "jac": lambda x: np.array(fg(x)[1]),
        }
    ]


@register("nested")
def nested(
    problem: Problem,
    transcription: dict,
    solver_options: dict,
    guess: Any = None,
    plant_group: str = "plant",
    start: str = "passive",
    passive_input: float = 0.0,
    penalty: float = 1e3,
    max_outer: int = 100,
    outer_tol: float = 1e-9,
    **_: Any,
) -> StrategyResult:
    setup = CoDesignSetup(problem, transcription, solver_options, plant_group)
    stages = []
    if start == "passive":
        first = _passive(setup, passive_input, guess)
        stages.append(stage_summary("plant (passive), outer start", first))
    else:
        first = setup.solver.solve(guess=guess, fixed=setup.initial(setup.plant))
        stages.append(stage_summary("inner at the initial plant", first))
    inner = InnerProblem(setup, first, penalty)
    lo = np.array([problem.variables[n].lb for n in setup.plant])
    hi = np.array([problem.variables[n].ub for n in setup.plant])
    x0 = np.array([first.design[n] for n in setup.plant])
    span = np.where(np.isfinite(hi - lo), hi - lo, 1.0)

    def fun(z):  # the outer search in plant values scaled to O(1)
        J, g = inner(lo + span * z if np.all(np.isfinite(lo)) else z * span)
        return J, g * span

    to_z = (lambda x: (x - lo) / span) if np.all(np.isfinite(lo)) else (lambda x: x / span)
    from_z = (lambda z: lo + span * z) if np.all(np.isfinite(lo)) else (lambda z: z * span)
    cons = [
        {
            "type": c["type"],
            "fun": (lambda z, c=c: c["fun"](from_z(z))),
            "jac": (lambda z, c=c: c["jac"](from_z(z)) * span[None, :]),
        }
        for c in plant_only_constraints(setup)
    ]
    bounds = [
        (
            to_z(np.array([a]))[0] if np.isfinite(a) else None,
            to_z(np.array([b]))[0] if np.isfinite(b) else None,
        )
        for a, b in zip(lo, hi)
    ]
    bounds = [(None if a is None else a, None if b is None else b) for a, b in bounds]
    res = minimize(
        fun,
        to_z(x0),
        jac=True,
        method="SLSQP",
        bounds=bounds,
        constraints=cons,
        options={"maxiter": max_outer, "ftol": outer_tol},
    )
    final = setup.solver.solve(
        guess=inner.last.w, fixed=dict(zip(setup.plant, map(float, from_z(res.x))))
    )
    if not final.success and inner.best is not None:
        final = inner.best
    stages.append(
        {
            "stage": "outer (SLSQP)",
            "status": res.message,
            "success": bool(res.success),
            "objective": float(res.fun),
            "iterations": int(res.nit),
            "inner_solves": len(inner.evaluations),
            "inner_iterations": sum(e["iterations"] for e in inner.evaluations),
        }
    )
    stages.append(stage_summary("inner at the outer optimum", final))
    ok = bool(res.success) and final.success
    status = final.status if ok else f"outer: {res.message}; inner: {final.status}"
    return StrategyResult("nested", final, ok, status, int(res.nit), 0.0, stages)
