"""Nested co-design with a condensed-QP inner problem (thesis 2.17–2.39).

Outer: SLSQP over the plant. Inner: for each plant, the control problem condensed into a QP
(see `condensed_qp`), constraints softened with one slack alpha, gamma = 1000. The outer cost is
the inner optimum plus a large multiple of the slack (the inner maximum violation); its gradient
is the envelope-theorem derivative from the QP's multipliers.

QP solver: DAQP by default (each outer step changes the QP's matrices, so nothing is hot-started;
from a cold start DAQP's dual active set solved these QPs, 16000 rows by 201 unknowns on
thesis.yaml, 3x faster than qpOASES), with qpOASES as the fallback for a QP DAQP fails.
`qp_solver: qpoases` (or any CasADi conic plugin) selects another.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..problem import Problem
from . import options as opt
from .base import StrategyResult, register, setup_for, stage_summary
from .condensed_qp import CondensedQP
from .nested import outer_search
from .options import GAMMA, PASSIVE_INPUT, PLANT_GROUP, Option
from .partial import passive_stage


@register(
    "nested_qp",
    options=(
        PLANT_GROUP,
        PASSIVE_INPUT,
        GAMMA,
        Option(
            "violation_penalty",
            "positive number",
            1e4,
            "outer cost added per unit of the QP's slack (its constraint violation)",
        ),
        opt.max_outer(100),
        opt.outer_tol(1e-9),
        opt.qp_solver("daqp"),
    ),
)
def nested_qp(
    problem: Problem,
    transcription: dict,
    solver_options: dict,
    *,
    guess: Any,
    plant_group: str,
    passive_input: float,
    gamma: float,
    violation_penalty: float,
    max_outer: int,
    outer_tol: float,
    qp_solver: str,
) -> StrategyResult:
    """Plant searched outside; the inner problem a condensed QP per plant, gradients from
    its multipliers."""
    setup = setup_for(problem, transcription, solver_options, plant_group)
    nlp = setup.nlp
    first, first_stage = passive_stage(setup, passive_input, guess, "plant (passive), outer start")
    plant_idx = np.array([nlp.design_index(n) for n in setup.plant])
    qp = CondensedQP(nlp, plant_idx, gamma, qp_solver)
    p = nlp.parameter_vector()
    scale = nlp.w_scale[plant_idx]
    state = {"w": first.w.copy(), "evals": 0, "best": None}

    def inner(xp: np.ndarray):
        lbw, ubw = nlp.lbw.copy(), nlp.ubw.copy()
        lbw[plant_idx] = ubw[plant_idx] = xp / scale
        w0 = np.clip(state["w"], lbw, ubw)
        res = qp.solve(w0, p, lbw, ubw, nlp.lbg, nlp.ubg)
        state["evals"] += 1
        state["w"] = res.w
        J = res.objective + violation_penalty * res.alpha
        grad = qp.plant_gradient(res.w, p, res.lam_g) / scale
        if res.alpha <= 1e-9 and (state["best"] is None or J < state["best"][0]):
            state["best"] = (J, xp.copy(), res.w.copy())
        return J, grad

    x0 = np.array([first.design[n] for n in setup.plant])
    res, plant = outer_search(setup, inner, x0, max_outer, outer_tol)
    # the final design, evaluated on the full NLP (plant fixed; inputs from the last QP)
    final = setup.solver.solve(guess=state["w"], fixed=plant)
    stages = [
        first_stage,
        {
            "stage": "outer (SLSQP) over condensed QPs",
            "status": res.message,
            "success": bool(res.success),
            "objective": float(res.fun),
            "iterations": int(res.nit),
            "qp_solves": state["evals"],
        },
        stage_summary("inner NLP at the outer optimum", final),
    ]
    ok = bool(res.success) and final.success
    status = final.status if ok else f"outer: {res.message}; inner: {final.status}"
    return StrategyResult("nested_qp", final, ok, status, int(res.nit), 0.0, stages)
