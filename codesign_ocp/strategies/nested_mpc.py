"""Nested co-design with a receding-horizon MPC as the inner loop (thesis §2, nested MPC).

For a plant, each scenario is run in closed loop: at the start of every input block the MPC
solves the condensed QP of a window of `horizon_s` seconds that sees only the data (road) inside
it, from the current state; the first block of its inputs is applied, and the plant is advanced
by the transcription's own equations — the window's plan over its first block, which sees the
plant's model and data — so that the closed-loop cost is the full problem's cost of that
trajectory (the assembled run satisfies the full NLP's defects). The outer search over the plant
(SLSQP with forward-difference gradients: the closed-loop cost has no exact sensitivity; they
are computed only at the points SLSQP asks a gradient for, not at its line-search points)
minimizes the closed-loop cost subject to the closed loop keeping the full problem's inequality
constraints (the windows only soften them, so a short horizon can break one: without this the
search preferred plants whose loop broke the ramp's rattle space by 2.7 cm at H = 50 ms).
Success means the outer search converged and the closed loop keeps the constraints; reaching
`max_outer` is reported as such.

The closed-loop cost is piecewise smooth: each of the windows' QPs changes its active set as the
plant moves, so its derivative jumps at kinks that lie about 1e-5 of a bound range apart
(thesis.yaml, H = 50 ms). A forward difference must stay inside one piece: with a step of 1e-4 of
the range, some components of the gradient had the wrong sign and SLSQP stopped on "Positive
directional derivative for linesearch"; from 1e-6 down to 1e-8 they agree to 1e-5 (the cost is
exact to about 1e-13) and SLSQP converges (docs/results/suspension.md).

Speed: for a plant, the windows' QPs share their matrices (an LQ inner problem sees the data and
the current state as offsets only), so a run builds them once (`OffsetFamily`) and qpOASES
hot-starts each window from the last one's working set.
"""

from __future__ import annotations

import copy
import math
from typing import Any

import numpy as np

from ..errors import ProblemError
from ..nlp import TranscribedNLP, evaluate_source
from ..problem import Problem, Scenario
from . import options as opt
from .base import CoDesignSetup, StrategyResult, register, setup_for
from .condensed_qp import CondensedQP, OffsetFamily
from .nested import outer_search
from .options import GAMMA, PASSIVE_INPUT, PLANT_GROUP, Option
from .partial import passive_stage

#: the largest constraint violation of a closed loop that counts as keeping the constraints
MAX_VIOLATION = 1e-6


class ClosedLoopMPC:
    """Closed-loop runs of every scenario of a problem under MPC, for given plant values."""

    def __init__(self, setup: CoDesignSetup, horizon_s: float, gamma: float, qp_solver: str):
        nlp, pb = setup.nlp, setup.problem
        if len(nlp.controls) == 0:
            raise ProblemError("nested_mpc: the problem has no control input for the MPC")
        for c, cg in zip(nlp.controls, nlp.layouts[0].control_grids):
            if cg.kind != "constant":
                raise ProblemError(
                    f"nested_mpc: control {c.name!r} is {cg.kind}; the MPC applies inputs held "
                    "per interval (give it hold: or parameterization: constant)"
                )
        self.setup, self.nlp = setup, nlp
        self.windows = []
        for lay in nlp.layouts:
            sc = lay.scenario
            h = (sc.tf - sc.t0) / sc.N
            if sc.mesh is not None or sc.free_tf:
                raise ProblemError(f"nested_mpc: scenario {sc.name!r} needs a uniform, fixed grid")
            hold = max(c.hold for c in nlp.controls)
            n_h = max(hold, int(math.ceil(round(horizon_s / h, 9) / hold)) * hold)
            wpb = copy.copy(pb)  # the same model and constraints, one window scenario
            wpb.constraints = [
                c for c in pb.constraints if c.applies(sc.name) and c.kind != "design"
            ]
            wpb.costs = [c for c in pb.costs if c.applies(sc.name)]
            wpb.scenarios = [
                Scenario(
                    sc.name,
                    tf=n_h * h,
                    N=n_h,
                    weight=1.0,
                    data=dict(sc.data),
                    parameters=dict(sc.parameters),
                    initial=dict.fromkeys([v.name for v in pb.states], 0.0),
                )
            ]
            wnlp = TranscribedNLP(wpb, nlp.transcription)
            pidx = np.array([wnlp.design_index(n) for n in setup.plant])
            self.windows.append((lay, wnlp, CondensedQP(wnlp, pidx, gamma, qp_solver), hold))

    @staticmethod
    def _window_parameters(wnlp: TranscribedNLP, sc: Scenario, t_start: float) -> np.ndarray:
        """The window's parameter vector: the scenario's data seen from t_start on."""
        shift = t_start - sc.t0
        data = {
            v.name: (
                lambda t, s=sc.data[v.name], d=shift: evaluate_source(s, np.asarray(t) + d, "data")
            )
            for v in wnlp.data_inputs
        }
        return wnlp.parameter_vector(data={sc.name: data} if data else None)

    def run(self, design: dict[str, float]) -> tuple[np.ndarray, float, int]:
        """Closed-loop runs for `design`: the full NLP point, its objective, the QP count."""
        nlp = self.nlp
        dvec = np.array([design[v.name] for v in nlp.designs], float)
        pvec = nlp.parameter_vector()
        scen, n_qp = {}, 0
        for lay, wnlp, qp, hold in self.windows:
            sc = lay.scenario
            grid = lay.grid(sc.tf)
            lbw, ubw = wnlp.lbw.copy(), wnlp.ubw.copy()
            for n, v in design.items():
                k = wnlp.design_index(n)
                lbw[k] = ubw[k] = v / wnlp.w_scale[k]
            wlay = wnlp.layouts[0]
            x0_idx = np.arange(wlay.X.start, wlay.X.start + nlp.nx)
            lbw[x0_idx] = ubw[x0_idx] = 0.0  # fixed; the values come with each window
            starts = list(range(0, sc.N, hold))
            P = np.column_stack([self._window_parameters(wnlp, sc, grid[k0]) for k0 in starts])
            family = OffsetFamily(
                qp,
                np.clip(wnlp.initial_guess(), lbw, ubw),
                P,
                lbw,
                ubw,
                wnlp.lbg,
                wnlp.ubg,
                x0_idx,
            )
            X = np.zeros((nlp.nx, sc.N + 1))
            X[:, 0] = [sc.initial.get(v.name, v.init) for v in nlp.states]
            Xc = np.zeros((nlp.nx, nlp.transcription.n_interior, sc.N))
            U = np.zeros((nlp.nu, sc.N))
            for j, k0 in enumerate(starts):
                w_win, _ = family.solve(j, X[:, k0] / wnlp.x_scale)
                n_qp += 1
                # apply the plan's first block: over it the window sees the plant's own model
                # and data, so its states are the plant's response, exactly
                plan = wnlp.unpack(w_win)["scenarios"][sc.name]
                k1 = min(k0 + hold, sc.N)
                U[:, k0:k1] = wnlp.control_on_intervals(wlay, plan["U"])[:, : k1 - k0]
                X[:, k0 + 1 : k1 + 1] = plan["X"][:, 1 : k1 - k0 + 1]
                Xc[:, :, k0:k1] = plan["Xc"][:, :, : k1 - k0]
            blocks = [U[j, :: c.hold] for j, c in enumerate(nlp.controls)]
            scen[sc.name] = {"tf": sc.tf, "X": X, "Xc": Xc, "U": blocks}
        w = nlp.pack(dvec, scen)
        f = float(self.setup.solver.nlp_function(w, pvec))
        return w, f, n_qp

    def margin(self, w: np.ndarray) -> float:
        """How far a closed-loop point of the full NLP is from breaking its inequality
        constraints: the largest of (g - ub, lb - g) over them, scaled (negative: all hold with
        room; the windows' softened constraints let the loop break them)."""
        nlp = self.nlp
        g = np.array(nlp.g_function()(w, nlp.parameter_vector())).ravel()
        rows = nlp.lbg < nlp.ubg
        excess = np.maximum(g[rows] - nlp.ubg[rows], nlp.lbg[rows] - g[rows])
        return float(np.nan_to_num(excess, nan=np.inf).max(initial=-np.inf))


def forward_differences(
    fun, x: np.ndarray, lo: np.ndarray, hi: np.ndarray, step: float
) -> np.ndarray:
    """Forward differences of a vector function `fun` in each component of x, the step `step`
    times that component's bound range (or times max(1, |x_i|) if unbounded), taken backwards at
    an upper bound; one column per component."""
    f0 = np.asarray(fun(x), float)
    d = np.zeros((f0.size, x.size))
    for i in range(x.size):
        span = hi[i] - lo[i]
        dx = step * (span if np.isfinite(span) else max(1.0, abs(x[i])))
        dx = dx if x[i] + dx <= hi[i] else -dx
        xi = x.copy()
        xi[i] += dx
        d[:, i] = (np.asarray(fun(xi), float) - f0) / dx
    return d


@register(
    "nested_mpc",
    options=(
        PLANT_GROUP,
        Option("horizon_s", "positive number", 0.1, "the MPC's horizon [s]"),
        PASSIVE_INPUT,
        GAMMA,
        opt.max_outer(60),
        # SLSQP stops when an iteration changes the cost by less than this: on thesis.yaml the
        # point it stops at is within 2e-6 of a derivative-free search's (H = 50, 200 ms)
        opt.outer_tol(1e-5),
        Option(
            "fd_step",
            "positive number",
            1e-7,
            "forward-difference step of the outer gradient, relative to each bound range (small "
            "enough to stay between the kinks of the closed-loop cost)",
        ),
        opt.qp_solver("qpoases"),
    ),
)
def nested_mpc(
    problem: Problem,
    transcription: dict,
    solver_options: dict,
    *,
    guess: Any,
    plant_group: str,
    horizon_s: float,
    passive_input: float,
    gamma: float,
    max_outer: int,
    outer_tol: float,
    fd_step: float,
    qp_solver: str,
) -> StrategyResult:
    """Plant searched outside (forward differences), each plant's closed loop run under
    receding-horizon condensed QPs."""
    setup = setup_for(problem, transcription, solver_options, plant_group)
    if setup.control:
        raise ProblemError("nested_mpc: control design variables are not supported (inputs only)")
    first, first_stage = passive_stage(setup, passive_input, guess, "plant (passive), outer start")
    loop = ClosedLoopMPC(setup, horizon_s, gamma, qp_solver)
    stats = {"runs": 0, "qps": 0}

    memo: dict[bytes, tuple[float, float]] = {}

    def run(x: np.ndarray) -> tuple[float, float]:
        """The closed-loop cost and constraint margin of a plant (each plant run once)."""
        key = np.asarray(x, float).tobytes()
        if key not in memo:
            w, f, n = loop.run(dict(zip(setup.plant, map(float, x))))
            stats["runs"] += 1
            stats["qps"] += n
            memo[key] = (f, loop.margin(w))
        return memo[key]

    lo = np.array([problem.variables[n].lb for n in setup.plant])
    hi = np.array([problem.variables[n].ub for n in setup.plant])

    def derivatives(x: np.ndarray) -> np.ndarray:
        """Forward differences of (cost, margin) in each plant variable."""
        return forward_differences(lambda x: np.array(run(x)), x, lo, hi, fd_step)

    # the closed loop must keep the full problem's constraints (its windows only soften them):
    # a plant whose loop breaks one does not pass for a better one
    keeps = {
        "type": "ineq",
        "fun": lambda x: np.array([-run(x)[1]]),
        "jac": lambda x: -derivatives(x)[1:2],
    }

    x0 = np.array([first.design[n] for n in setup.plant])
    res, design = outer_search(
        setup,
        lambda x: run(x)[0],
        x0,
        max_outer,
        outer_tol,
        gradient=lambda x: derivatives(x)[0],
        constraints=[keeps],
    )
    w, f, _ = loop.run(design)
    # the closed-loop point, evaluated as a Solution of the full NLP (no optimization)
    final = setup.solver.evaluate(w)
    stages = [
        first_stage,
        {
            "stage": f"outer (SLSQP, forward differences) over MPC runs, H = {horizon_s} s",
            "status": res.message,
            "success": bool(res.success),
            "objective": f,
            "iterations": int(res.nit),
            "closed_loop_runs": stats["runs"],
            "qp_solves": stats["qps"],
        },
    ]
    # success: the outer search converged and the closed loop keeps the constraints
    violation = final.max_violation
    if not res.success:
        status = f"outer: {res.message} ({int(res.nit)} iterations)"
    elif violation > MAX_VIOLATION:
        status = f"the closed loop breaks a constraint by {violation:.3g}"
    else:
        status = "converged (outer SLSQP; closed loop evaluated)"
    ok = bool(res.success) and violation <= MAX_VIOLATION
    return StrategyResult("nested_mpc", final, ok, status, int(res.nit), 0.0, stages)
