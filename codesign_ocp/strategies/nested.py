"""Nested co-design (thesis 1.5–1.6): an outer search over the plant, an inner optimal control.

Every outer evaluation solves the inner problem (control parameters, inputs and states for the
fixed plant) to optimality. The outer gradient is the parametric sensitivity of the inner
optimum: with the plant fixed as variables held at their bounds, IPOPT's bound multipliers of the
plant are minus the derivative of the optimal cost (envelope theorem), so no finite differences
are needed. The outer problem (SLSQP) carries the design constraints that involve the plant only;
an inner problem that fails adds a penalty on its constraint violation.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np
from scipy.optimize import minimize

from ..problem import Problem
from ..solution import Solution
from . import options as opt
from .base import (
    CoDesignSetup,
    StrategyResult,
    register,
    running_stages,
    setup_for,
    stage_summary,
)
from .options import PASSIVE_INPUT, PLANT_GROUP, Option
from .partial import passive_stage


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
        # one solve: repeating a failed one (an infeasible plant, mostly) from the same point
        # with the same options only repeats it
        sol = self.setup.solver.solve(guess=self.last.w, fixed=fixed)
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
    rows = []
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


@dataclass
class OuterBox:
    """The outer search space: plant values scaled to [0, 1] by their bounds (or by 1)."""

    lo: np.ndarray
    span: np.ndarray

    def to_z(self, x: np.ndarray) -> np.ndarray:
        """Scaled outer variables from design values."""
        return (x - self.lo) / self.span

    def from_z(self, z: np.ndarray) -> np.ndarray:
        """Design values from scaled outer variables."""
        return self.lo + self.span * z

    def wrap(self, fun, z: np.ndarray) -> tuple[float, np.ndarray]:
        """fun(x) -> (J, dJ/dx) seen from z."""
        J, g = fun(self.from_z(z))
        return J, g * self.span

    @property
    def bounds(self) -> list[tuple[float | None, float | None]]:
        """Bounds of the scaled outer variables."""
        hi = self.to_z(self.lo + self.span)
        return [(0.0, float(h)) if np.isfinite(h) else (0.0, None) for h in hi]

    def constraints(self, cons: list[dict]) -> list[dict]:
        """The design constraints as SLSQP takes them."""
        return [
            {
                "type": c["type"],
                "fun": (lambda z, c=c: c["fun"](self.from_z(z))),
                "jac": (lambda z, c=c: c["jac"](self.from_z(z)) * self.span[None, :]),
            }
            for c in cons
        ]


def outer_search(
    setup: CoDesignSetup,
    fun,
    x0: np.ndarray,
    max_outer: int,
    outer_tol: float,
    gradient=None,
    constraints: list[dict] | None = None,
):
    """SLSQP over the plant (scaled by its bounds) from x0, with the plant-only design
    constraints. fun(xp) -> (J, dJ/dxp); or, with `gradient`, fun(xp) -> J and gradient(xp) ->
    dJ/dxp, so that line-search points cost no gradient. `constraints`: more SLSQP constraints
    of xp ({"type", "fun", "jac"}). Returns scipy's result and the plant."""
    box = outer_box(setup.problem, setup.plant)
    if gradient is None:
        f, jac = (lambda z: box.wrap(fun, z)), True
    else:
        f = lambda z: fun(box.from_z(z))  # noqa: E731
        jac = lambda z: gradient(box.from_z(z)) * box.span  # noqa: E731
    res = minimize(
        f,
        box.to_z(x0),
        jac=jac,
        method="SLSQP",
        bounds=box.bounds,
        constraints=box.constraints(plant_only_constraints(setup) + list(constraints or [])),
        options={"maxiter": max_outer, "ftol": outer_tol},
    )
    return res, dict(zip(setup.plant, map(float, box.from_z(res.x))))


def outer_box(problem: Problem, plant: list[str]) -> OuterBox:
    """The outer search's box of the plant variables."""
    lo = np.array([problem.variables[n].lb for n in plant], float)
    hi = np.array([problem.variables[n].ub for n in plant], float)
    start = problem.initial_design()
    x0 = np.array([start[n] for n in plant], float)
    fin = np.isfinite(lo) & np.isfinite(hi)
    span = np.where(fin, hi - lo, np.maximum(np.abs(x0), 1.0))
    lo = np.where(np.isfinite(lo), lo, x0 - span / 2)
    return OuterBox(lo, span)


@register(
    "nested",
    options=(
        PLANT_GROUP,
        Option(
            "start",
            "text",
            "passive",
            "outer start: the passive optimum, or the initial plant with its inner optimum",
            choices=("passive", "initial"),
        ),
        PASSIVE_INPUT,
        Option(
            "penalty",
            "positive number",
            1e3,
            "outer cost added per unit of constraint violation of a failed inner solve",
        ),
        opt.max_outer(100),
        opt.outer_tol(1e-9),
    ),
)
def nested(
    problem: Problem,
    transcription: dict,
    solver_options: dict,
    *,
    guess: Any,
    plant_group: str,
    start: str,
    passive_input: float,
    penalty: float,
    max_outer: int,
    outer_tol: float,
) -> StrategyResult:
    """Plant searched by SLSQP outside, the inner NLP solved to optimality (gradient by the
    envelope theorem)."""
    setup = setup_for(problem, transcription, solver_options, plant_group)
    stages = running_stages()
    if start == "passive":
        first, stage = passive_stage(setup, passive_input, guess, "plant (passive), outer start")
        stages.append(stage)
    else:
        first = setup.solver.solve(guess=guess, fixed=setup.initial(setup.plant))
        stages.append(stage_summary("inner at the initial plant", first))
    inner = InnerProblem(setup, first, penalty)
    x0 = np.array([first.design[n] for n in setup.plant])
    res, plant = outer_search(setup, inner, x0, max_outer, outer_tol)
    final = setup.solver.solve(guess=inner.last.w, fixed=plant)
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
