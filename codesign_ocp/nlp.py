"""Assembly of a `Problem` into one NLP by a transcription scheme.

Per scenario, the scheme's interval Function (SX inside) is mapped over the N intervals, the path
constraints over the N + 1 grid points; nothing is built element by element. Variables are scaled
(x = scale * x_scaled) and constraints divided by their scale, so IPOPT sees O(1) quantities.

Variable layout: [design variables | per scenario: final time (if free), grid states
(nx x N+1), interior states (nx x n_interior*N), controls (one row per control, held blocks)].
Constraint layout: per scenario [defects | path | boundary], then the design constraints.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import casadi as ca
import numpy as np

from .errors import ProblemError
from .naming import IndexTable
from .problem import Problem, Scenario, Variable
from .transcription import Transcription, make_transcription


def _vals(vs: list[Variable], attr: str) -> np.ndarray:
    return np.array([getattr(v, attr) for v in vs], dtype=float)


def evaluate_source(spec, t: np.ndarray, what: str) -> np.ndarray:
    """Values of a guess or data source at times t: a constant, a table (t, v) or a callable."""
    if callable(spec):
        out = np.asarray(spec(np.asarray(t)), dtype=float)
        out = np.broadcast_to(out, np.shape(t)) if out.ndim == 0 else out
    elif isinstance(spec, (tuple, list)) and len(spec) == 2 and np.ndim(spec[0]) == 1:
        tt, vv = np.asarray(spec[0], float), np.asarray(spec[1], float)
        if tt.shape != vv.shape or tt.size < 1:
            raise ProblemError(f"{what}: table times and values differ in length")
        if np.any(np.diff(tt) <= 0):
            raise ProblemError(f"{what}: table times must increase")
        out = np.interp(t, tt, vv)
    else:
        try:
            out = np.full(np.shape(t), float(spec))
        except (TypeError, ValueError):
            raise ProblemError(
                f"{what}: expected a number, a table (t, values) or a function"
            ) from None
    if out.shape != np.shape(t):
        raise ProblemError(f"{what}: gives shape {out.shape}, expected {np.shape(t)}")
    if not np.isfinite(out).all():
        raise ProblemError(f"{what}: gives non-finite values")
    return out


@dataclass
class ScenarioLayout:
    """Where one scenario's quantities sit in the NLP vectors, and its grid."""

    scenario: Scenario
    index: int
    tf: slice | None  # free final time variable
    X: slice
    Xc: slice
    U: list[slice]
    n_blocks: list[int]
    cum: np.ndarray  # grid points as fractions of the horizon, N + 1

    @property
    def N(self) -> int:
        return self.scenario.N

    def grid(self, tf: float) -> np.ndarray:
        s = self.scenario
        return s.t0 + (tf - s.t0) * self.cum


class _Collector:
    """Blocks of NLP variables or constraints with their bounds, scales and names."""

    def __init__(self, table: IndexTable) -> None:
        self.table = table
        self.parts: list[ca.MX] = []
        self.lb: list[np.ndarray] = []
        self.ub: list[np.ndarray] = []
        self.scale: list[np.ndarray] = []

    def add(
        self,
        expr: ca.MX,
        lb,
        ub,
        scale,
        group: str,
        component,
        scenario: str | None,
        time,
        scaled: bool = False,
    ) -> slice:
        """Append a block; lb, ub are physical unless `scaled` (then already divided)."""
        n = int(expr.numel())
        sc = np.broadcast_to(np.asarray(scale, float), (n,))
        lo = np.broadcast_to(np.asarray(lb, float), (n,))
        hi = np.broadcast_to(np.asarray(ub, float), (n,))
        if not scaled:
            lo, hi = lo / sc, hi / sc
        self.parts.append(ca.vec(expr))
        self.lb.append(lo)
        self.ub.append(hi)
        self.scale.append(sc)
        return self.table.add(group, component, scenario, time, n)

    def add_constraints(
        self, values: ca.MX, items: list, group: str, scenario: str | None, times=np.nan
    ) -> slice:
        """Constraint items (stacked expressions, one column per time) divided by their scales."""
        cols = int(values.size2())
        scale = np.concatenate([c.scale for c in items])
        comp = np.concatenate([[c.name] * c.size for c in items])
        lo = np.tile(np.concatenate([c.lb for c in items]), cols)
        hi = np.tile(np.concatenate([c.ub for c in items]), cols)
        t = np.repeat(np.broadcast_to(np.asarray(times, float), (cols,)), scale.size)
        sc = np.tile(scale, cols)
        return self.add(
            ca.vec(values) / ca.DM(sc), lo, hi, sc, group, np.tile(comp, cols), scenario, t
        )

    def finish(self) -> tuple[ca.MX, np.ndarray, np.ndarray, np.ndarray]:
        cat = lambda a: np.concatenate(a) if a else np.zeros(0)  # noqa: E731
        expr = ca.vertcat(*self.parts) if self.parts else ca.MX(0, 1)
        return expr, cat(self.lb), cat(self.ub), cat(self.scale)


class TranscribedNLP:
    """One NLP for all scenarios of a problem: symbolic parts, bounds, guess, names, scaling."""

    def __init__(
        self,
        problem: Problem,
        scheme: str | Transcription = "radau",
        degree: int = 3,
        path_at_interior: bool = False,
    ) -> None:
        t_start = time.perf_counter()
        problem.validate()
        self.problem = problem
        self.transcription = make_transcription(scheme, degree)
        self.path_at_interior = path_at_interior
        pb = problem
        self.states, self.controls = pb.states, pb.controls
        self.designs, self.params, self.data_inputs = pb.designs, pb.parameters, pb.data_inputs
        self.nx, self.nu, self.nd = len(self.states), len(self.controls), len(self.designs)
        self.np_, self.nw = len(self.params), len(self.data_inputs)
        self.x_scale = _vals(self.states, "scale")
        self.u_scale = _vals(self.controls, "scale")
        self.d_scale = _vals(self.designs, "scale")
        self._build_functions()
        self._assemble()
        self.time_build_s = time.perf_counter() - t_start

    # ---- symbolic model Functions -------------------------------------------------------
    def _build_functions(self) -> None:
        pb = self.problem
        x, u, d = pb.syms("state"), pb.syms("control"), pb.syms("design")
        p, w, t = pb.parameter_syms(), pb.syms("data"), pb.t
        self.derived = pb.derived_function()
        args, names = [x, u, d, p, w, t], ["x", "u", "d", "p", "w", "t"]
        self.f = ca.Function("f", args, [pb.rhs()], names, ["xdot"])
        self.lagrange_terms = [c for c in pb.costs if c.kind == "lagrange"]
        self.mayer_terms = [c for c in pb.costs if c.kind == "mayer"]
        L = (
            ca.vertcat(*[c.expr for c in self.lagrange_terms])
            if self.lagrange_terms
            else ca.SX(0, 1)
        )
        self.L = ca.Function("L", args, [L], names, ["integrand"])
        self.interval = self.transcription.interval_function(self.f, self.L)
        x0, xf = pb.boundary_syms()
        self._end_args = [x0, xf, d, p, pb.final_time]
        self._model_args = args

    # ---- assembly -----------------------------------------------------------------------
    def _assemble(self) -> None:
        pb = self.problem
        V, G = _Collector(IndexTable()), _Collector(IndexTable())

        # design variables, group by group (one block name per group); NLP position k holds
        # design variable perm[k]
        perm = np.array(
            [i for grp in pb.design_groups for i, v in enumerate(self.designs) if v.group == grp],
            dtype=int,
        )
        self.design_perm = perm
        by_group = []
        for grp in pb.design_groups:
            k = perm[[self.designs[i].group == grp for i in perm]]
            Dg = ca.MX.sym(f"design_{grp}", len(k))
            V.add(
                Dg,
                _vals(self.designs, "lb")[k],
                _vals(self.designs, "ub")[k],
                self.d_scale[k],
                f"design.{grp}",
                [self.designs[i].name for i in k],
                None,
                np.nan,
            )
            by_group.append(Dg)
        D = (
            ca.vertcat(*by_group)[np.argsort(perm).tolist()] * ca.DM(self.d_scale)
            if self.nd
            else ca.MX(0, 1)
        )

        # NLP parameters: fixed parameters (defaults, then one block per scenario), then each
        # scenario's data samples, so that neither needs a rebuild to change
        S = len(pb.scenarios)
        data_times = [self._data_times(sc) for sc in pb.scenarios]
        sizes = [self.np_ * (1 + S)] + [self.nw * t.size for t in data_times]
        offsets = np.concatenate([[0], np.cumsum(sizes)]).astype(int)
        P = ca.MX.sym("p", int(offsets[-1]))
        self.P = P
        self.layouts: list[ScenarioLayout] = []
        objective, term_values = 0, []
        for si, sc in enumerate(pb.scenarios):
            Ps = P[self.np_ * (1 + si) : self.np_ * (2 + si)]
            Ps = ca.vertcat(Ps, self.derived(D, Ps))  # derived quantities: once, not per node
            W = ca.reshape(P[offsets[1 + si] : offsets[2 + si]], self.nw, data_times[si].size)
            lay, terms = self._scenario(si, sc, V, G, D, Ps, W)
            self.layouts.append(lay)
            term_values.append(terms)
            objective = objective + sc.weight * ca.sum1(terms)

        # design constraints, once
        dcon = [c for c in pb.constraints if c.kind == "design"]
        if dcon:
            fd = ca.Function(
                "design_constraints",
                [pb.syms("design"), pb.parameter_syms()],
                [ca.vertcat(*[c.expr for c in dcon])],
            )
            P0 = P[: self.np_]
            G.add_constraints(
                fd(D, ca.vertcat(P0, self.derived(D, P0))), dcon, "design_constraints", None
            )
        self.design_constraints = dcon

        self.w, self.lbw, self.ubw, self.w_scale = V.finish()
        self.g, self.lbg, self.ubg, self.g_scale = G.finish()
        self.f_obj = objective
        self.variables, self.constraints = V.table, G.table
        self.term_function = ca.Function("terms", [self.w, P], term_values)

    def _scenario(
        self, si: int, sc: Scenario, V: _Collector, G: _Collector, D: ca.MX, Ps: ca.MX, W: ca.MX
    ) -> tuple[ScenarioLayout, ca.MX]:
        """One scenario's variables, defects, path and boundary constraints, and cost terms."""
        pb, tr = self.problem, self.transcription
        nx, nc, N = self.nx, tr.n_interior, sc.N
        names = [v.name for v in self.states]
        frac = sc.interval_fractions()
        cum = np.concatenate([[0.0], np.cumsum(frac)])
        cum[-1] = 1.0
        grid = sc.t0 + (sc.tf - sc.t0) * cum  # at the guess of tf when it is free
        # final time
        tf_sl, T = None, ca.MX(sc.tf)
        if sc.free_tf:
            Tv = ca.MX.sym(f"tf_{sc.name}")
            tf_sl = V.add(
                Tv,
                sc.tf_bounds[0],
                sc.tf_bounds[1],
                max(abs(sc.tf), 1e-9),
                "final_time",
                "tf",
                sc.name,
                np.nan,
            )
            T = Tv * max(abs(sc.tf), 1e-9)
        # grid states (initial and final values fixed by their bounds) and interior states
        lo, hi = self._state_bounds(sc)
        lb_x, ub_x = np.tile(lo, (N + 1, 1)).T, np.tile(hi, (N + 1, 1)).T
        for key, col in (("initial", 0), ("final", N)):
            for n, v in getattr(sc, key).items():
                lb_x[names.index(n), col] = ub_x[names.index(n), col] = float(v)
        Xs = ca.MX.sym(f"X_{sc.name}", nx, N + 1)
        x_sl = V.add(
            Xs,
            lb_x.ravel(order="F"),
            ub_x.ravel(order="F"),
            np.tile(self.x_scale, N + 1),
            "states",
            np.tile(names, N + 1),
            sc.name,
            np.repeat(grid, nx),
        )
        Xcs = ca.MX.sym(f"Xc_{sc.name}", nx, nc * N)
        t_int = (grid[:-1, None] + np.diff(grid)[:, None] * tr.interior_taus[None, :]).ravel()
        xc_sl = V.add(
            Xcs,
            np.tile(lo, nc * N),
            np.tile(hi, nc * N),
            np.tile(self.x_scale, nc * N),
            "interior",
            np.tile(names, nc * N),
            sc.name,
            np.repeat(t_int, nx),
        )
        # controls, each with its own hold
        u_rows, u_sls, n_blocks = [], [], []
        for cv in self.controls:
            nb = math.ceil(N / cv.hold)
            Uj = ca.MX.sym(f"U_{cv.name}_{sc.name}", 1, nb)
            clo, chi = sc.bounds.get(cv.name, (cv.lb, cv.ub))
            u_sls.append(
                V.add(
                    Uj,
                    clo,
                    chi,
                    cv.scale,
                    "controls",
                    cv.name,
                    sc.name,
                    grid[np.arange(nb) * cv.hold],
                )
            )
            n_blocks.append(nb)
            u_rows.append(Uj[:, (np.arange(N) // cv.hold).tolist()] * cv.scale)
        U = ca.vertcat(*u_rows) if u_rows else ca.MX(0, N)

        # defects and quadrature, mapped over the intervals
        Xp = Xs * ca.repmat(ca.DM(self.x_scale), 1, N + 1)
        Xcp = Xcs * ca.repmat(ca.DM(self.x_scale), 1, nc * N) if nc else ca.MX(nx, 0)
        n_int = len(tr.data_taus) * N
        t0row = sc.t0 + (T - sc.t0) * ca.DM(cum[:-1]).T
        hrow = (T - sc.t0) * ca.DM(frac).T
        defect, quad = self.interval.map(N)(
            Xp[:, :N], Xp[:, 1:], Xcp, U, D, Ps, W[:, :n_int], t0row, hrow
        )
        dscale = np.tile(self.x_scale, (nc + 1) * N)
        t_def = grid[:-1, None] + np.diff(grid)[:, None] * tr.defect_taus[None, :]
        G.add(
            ca.vec(defect) / ca.DM(dscale),
            0.0,
            0.0,
            dscale,
            "defects",
            np.tile(names, (nc + 1) * N),
            sc.name,
            np.repeat(t_def, nx, axis=1).ravel(),
            scaled=True,
        )

        # path constraints at the grid points (and interior points if asked)
        path = [c for c in pb.constraints if c.kind == "path" and c.applies(sc.name)]
        if path:
            fp = ca.Function("path", self._model_args, [ca.vertcat(*[c.expr for c in path])])
            node_u = U[:, np.minimum(np.arange(N + 1), N - 1).tolist()]
            t_nodes = sc.t0 + (T - sc.t0) * ca.DM(cum).T
            val = fp.map(N + 1)(Xp, node_u, D, Ps, W[:, n_int : n_int + N + 1], t_nodes)
            G.add_constraints(val, path, "path", sc.name, grid)
            if self.path_at_interior and nc:
                t_rel = (cum[:-1, None] + frac[:, None] * tr.interior_taus[None, :]).ravel()
                uc = U[:, np.repeat(np.arange(N), nc).tolist()]
                val = fp.map(N * nc)(
                    Xcp, uc, D, Ps, W[:, n_int + N + 1 :], sc.t0 + (T - sc.t0) * ca.DM(t_rel).T
                )
                G.add_constraints(val, path, "path", sc.name, t_int)

        # boundary constraints and Mayer terms
        x0, xf = Xp[:, 0], Xp[:, N]
        bnd = [c for c in pb.constraints if c.kind == "boundary" and c.applies(sc.name)]
        if bnd:
            fb = ca.Function("boundary", self._end_args, [ca.vertcat(*[c.expr for c in bnd])])
            G.add_constraints(fb(x0, xf, D, Ps, T), bnd, "boundary", sc.name)

        # cost terms of this scenario (term weight applied, scenario weight not)
        qsum = ca.sum2(quad) if self.lagrange_terms else ca.MX(0, 1)
        terms = [
            c.weight * qsum[k] if c.applies(sc.name) else ca.MX(0)
            for k, c in enumerate(self.lagrange_terms)
        ]
        for c in self.mayer_terms:
            fm = ca.Function("mayer", self._end_args, [c.expr])
            terms.append(c.weight * fm(x0, xf, D, Ps, T) if c.applies(sc.name) else ca.MX(0))
        lay = ScenarioLayout(sc, si, tf_sl, x_sl, xc_sl, u_sls, n_blocks, cum)
        return lay, ca.vertcat(*terms)

    def _state_bounds(self, sc: Scenario) -> tuple[np.ndarray, np.ndarray]:
        lo = np.array([sc.bounds.get(v.name, (v.lb, v.ub))[0] for v in self.states], float)
        hi = np.array([sc.bounds.get(v.name, (v.lb, v.ub))[1] for v in self.states], float)
        return lo, hi

    def _data_times(self, sc: Scenario) -> np.ndarray:
        """Where a scenario's data are sampled: the scheme's evaluation points of every interval,
        then the grid points (path constraints), then the interior points if constrained there."""
        tr = self.transcription
        frac = sc.interval_fractions()
        cum = np.concatenate([[0.0], np.cumsum(frac)])
        cum[-1] = 1.0
        grid = sc.t0 + (sc.tf - sc.t0) * cum
        h = np.diff(grid)
        parts = [(grid[:-1, None] + h[:, None] * np.asarray(tr.data_taus)[None, :]).ravel(), grid]
        if self.path_at_interior and tr.n_interior:
            parts.append((grid[:-1, None] + h[:, None] * tr.interior_taus[None, :]).ravel())
        return np.concatenate(parts)

    def data_matrix(self, lay: ScenarioLayout, sources: dict | None = None) -> np.ndarray:
        """Data samples of a scenario (nw, n): the first len(data_taus) * N columns are the
        interval evaluation points, interval by interval. `sources` overrides `scenario.data`."""
        src = dict(lay.scenario.data)
        src.update(sources or {})
        t = self._data_times(lay.scenario)
        return (
            np.vstack(
                [
                    evaluate_source(
                        src[v.name], t, f"scenario {lay.scenario.name!r} data {v.name!r}"
                    )
                    for v in self.data_inputs
                ]
            )
            if self.nw
            else np.zeros((0, t.size))
        )

    def sample_data(self, sc: Scenario, t: np.ndarray) -> np.ndarray:
        """Data inputs of a scenario at times t: (nw, len(t))."""
        return (
            np.vstack(
                [
                    evaluate_source(sc.data[v.name], t, f"scenario {sc.name!r} data {v.name!r}")
                    for v in self.data_inputs
                ]
            )
            if self.nw
            else np.zeros((0, len(t)))
        )

    # ---- numeric helpers -------------------------------------------------------------
    def parameter_vector(
        self, overrides: dict[str, float] | None = None, data: dict[str, dict] | None = None
    ) -> np.ndarray:
        """NLP parameter values: defaults, then scenario overrides, then `overrides` (all
        scenarios); then the data samples, from `data` (scenario -> {name: source}) where given."""
        base = {v.name: v.init for v in self.params}
        base.update(overrides or {})
        blocks = [np.array([base[v.name] for v in self.params], float)]
        for sc in self.problem.scenarios:
            vals = dict(base)
            vals.update({k: v for k, v in sc.parameters.items() if k not in (overrides or {})})
            blocks.append(np.array([vals[v.name] for v in self.params], float))
        if not hasattr(self, "_default_data"):
            self._default_data = [self.data_matrix(lay).ravel(order="F") for lay in self.layouts]
        for lay, default in zip(self.layouts, self._default_data):
            given = (data or {}).get(lay.scenario.name)
            blocks.append(self.data_matrix(lay, given).ravel(order="F") if given else default)
        return np.concatenate(blocks) if blocks else np.zeros(0)

    def model_parameters(self, design: np.ndarray, params: np.ndarray) -> np.ndarray:
        """The `p` argument of the model Functions: parameters, then derived quantities."""
        return np.concatenate([params, np.array(self.derived(design, params)).ravel()])

    def control_indices(self) -> np.ndarray:
        """Indices of every control-input variable in the NLP vector."""
        idx = [np.arange(sl.start, sl.stop) for lay in self.layouts for sl in lay.U]
        return np.concatenate(idx) if idx else np.zeros(0, int)

    def design_index(self, name: str) -> int:
        """Index of a design variable in the NLP vector."""
        names = [v.name for v in self.designs]
        if name not in names:
            raise ProblemError(f"unknown design variable {name!r}")
        return int(np.nonzero(self.design_perm == names.index(name))[0][0])

    def design_vector(self, w: np.ndarray) -> np.ndarray:
        """Physical design values in declaration order from a scaled NLP vector."""
        d = np.zeros(self.nd)
        d[self.design_perm] = np.asarray(w)[: self.nd] * self.d_scale[self.design_perm]
        return d

    def unpack(self, w: np.ndarray) -> dict:
        """Physical values by scenario from a scaled NLP vector."""
        w = np.asarray(w, float).ravel() * self.w_scale
        out = {"design": self.design_vector(w / self.w_scale), "scenarios": {}}
        nc = self.transcription.n_interior
        for lay in self.layouts:
            tf = float(w[lay.tf][0]) if lay.tf is not None else lay.scenario.tf
            X = w[lay.X].reshape((self.nx, lay.N + 1), order="F")
            Xc = w[lay.Xc].reshape((self.nx, nc, lay.N), order="F")
            U = [w[sl] for sl in lay.U]
            out["scenarios"][lay.scenario.name] = {
                "tf": tf,
                "X": X,
                "Xc": Xc,
                "U": U,
                "t": lay.grid(tf),
            }
        return out

    def control_on_intervals(self, lay: ScenarioLayout, U_blocks: list[np.ndarray]) -> np.ndarray:
        """Controls per interval (nu, N) from the held blocks."""
        if not self.nu:
            return np.zeros((0, lay.N))
        return np.vstack(
            [U_blocks[j][np.arange(lay.N) // c.hold] for j, c in enumerate(self.controls)]
        )

    def pack(self, design: np.ndarray, scenarios: dict[str, dict]) -> np.ndarray:
        """Scaled NLP vector from physical values (the inverse of `unpack`)."""
        w = np.zeros(self.w.numel())
        w[: self.nd] = np.asarray(design, float)[self.design_perm]
        for lay in self.layouts:
            v = scenarios[lay.scenario.name]
            if lay.tf is not None:
                w[lay.tf] = v["tf"]
            w[lay.X] = np.asarray(v["X"]).ravel(order="F")
            w[lay.Xc] = np.asarray(v["Xc"]).ravel(order="F")
            for sl, u in zip(lay.U, v["U"]):
                w[sl] = u
        return w / self.w_scale

    def interior_times(self, lay: ScenarioLayout, tf: float) -> np.ndarray:
        """Times of the interior state columns (n_interior, N)."""
        grid = lay.grid(tf)
        return (
            grid[:-1][None, :] + np.diff(grid)[None, :] * self.transcription.interior_taus[:, None]
        )

    # ---- the initial guess -----------------------------------------------------------
    def initial_guess(self, source=None) -> np.ndarray:
        """Scaled initial point from the problem's guesses, or from `source`.

        `source` may be a mapping scenario name -> {variable name: constant, table or callable of
        time} (missing entries fall back to the problem's guesses), or an object with a
        `guess_source()` method giving that mapping (a Solution or a Simulation).
        """
        if source is not None and hasattr(source, "guess_source"):
            source = source.guess_source()
        source = source or {}
        start = self.problem.initial_design()
        design = np.array([start[v.name] for v in self.designs], float)
        extra_design = source.get("__design__", {}) if isinstance(source, dict) else {}
        for i, v in enumerate(self.designs):
            if v.name in extra_design:
                design[i] = float(extra_design[v.name])
        scen = {}
        for lay in self.layouts:
            sc = lay.scenario
            given = dict(sc.guess)
            given.update(source.get(sc.name, {}))
            tf = float(given.get("tf", sc.tf)) if sc.free_tf else sc.tf
            grid, tint = lay.grid(tf), self.interior_times(lay, tf)
            X = np.zeros((self.nx, lay.N + 1))
            Xc = np.zeros((self.nx, self.transcription.n_interior, lay.N))
            for i, v in enumerate(self.states):
                spec = given.get(v.name)
                if spec is None:
                    spec = self._default_state_guess(sc, v, grid)
                what = f"scenario {sc.name!r} guess {v.name!r}"
                X[i] = evaluate_source(spec, grid, what)
                Xc[i] = evaluate_source(spec, tint, what) if tint.size else Xc[i]
            U = []
            for j, c in enumerate(self.controls):
                spec = given.get(c.name, c.init)
                tb = grid[np.arange(lay.n_blocks[j]) * c.hold]
                U.append(evaluate_source(spec, tb, f"scenario {sc.name!r} guess {c.name!r}"))
            scen[sc.name] = {"tf": tf, "X": X, "Xc": Xc, "U": U}
        w0 = self.pack(design, scen)
        return np.clip(w0, self.lbw, self.ubw)

    @staticmethod
    def _default_state_guess(sc: Scenario, v: Variable, grid: np.ndarray):
        a, b = sc.initial.get(v.name), sc.final.get(v.name)
        if a is not None and b is not None:
            return (np.array([grid[0], grid[-1]]), np.array([a, b], float))
        if a is not None:
            return a
        if b is not None:
            return b
        return v.init

    def g_function(self) -> ca.Function:
        """Function(w, p) -> scaled constraint values (built on first use)."""
        if not hasattr(self, "_g_fn"):
            self._g_fn = ca.Function("g", [self.w, self.P], [self.g])
        return self._g_fn

    # ---- sizes -------------------------------------------------------------------------
    def nlp_dict(self) -> dict:
        return {"x": self.w, "f": self.f_obj, "g": self.g, "p": self.P}

    def sizes(self) -> dict:
        return {"n_variables": int(self.w.numel()), "n_constraints": int(self.g.numel())}
