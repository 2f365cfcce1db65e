"""Assembly of a `Problem` into one NLP by a transcription scheme.

Per scenario, the scheme's interval Function (SX inside) is mapped over the N intervals, the path
constraints over the N + 1 grid points; nothing is built element by element. Variables are scaled
(x = scale * x_scaled) and constraints divided by their scale, so IPOPT sees O(1) quantities.

Variable layout: [design variables | per scenario: final time (if free), grid states
(nx x N+1), interior states (nx x n_interior*N), controls (one row per control: its values, see
`transcription.controls`), algebraics (nz x the scenario's distinct points, see
`transcription.points`)].
Constraint layout: per scenario [defects | algebraic equations | path | boundary], then the
design constraints.
"""

from __future__ import annotations

import copy
import dataclasses
import time
from dataclasses import dataclass

import casadi as ca
import numpy as np

from .derivatives import Site, mapped_call
from .errors import ProblemError
from .naming import IndexTable
from .problem import Problem, Scenario, Variable
from .transcription import Transcription, make_transcription
from .transcription.controls import ControlGrid, Weights, weights_matrix
from .transcription.points import PointLayout, point_layout


def _vals(vs: list[Variable], attr: str) -> np.ndarray:
    return np.array([getattr(v, attr) for v in vs], dtype=float)


def _combine(values: ca.MX, weights: list[Weights], size: int) -> ca.MX:
    """Values (1 x size) combined by per-point weights into 1 x len(weights): a gather when every
    point reads one value, else one sparse product."""
    if all(len(w) == 1 and w[0][1] == 1.0 for w in weights):
        return values[:, [w[0][0] for w in weights]]
    rows = [i for w in weights for i, _ in w]
    cols = [c for c, w in enumerate(weights) for _ in w]
    vals = [v for w in weights for _, v in w]
    M = ca.DM(ca.Sparsity.triplet(size, len(weights), rows, cols), vals)
    return ca.mtimes(values, M)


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
    Z: slice  # algebraics, nz x points.n
    algebraic: slice  # algebraic equations, nz x points.n
    points: PointLayout
    control_grids: list[ControlGrid]
    S: slice  # design copies (lifted designs), used static entries x (N + 1)

    @property
    def N(self) -> int:
        """Number of intervals."""
        return self.scenario.N

    def grid(self, tf: float) -> np.ndarray:
        """Grid times for a final time tf."""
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
        lift_designs: bool | str = "auto",
        lift_block: int = 1,
    ) -> None:
        t_start = time.perf_counter()
        problem.validate()
        self.problem = problem
        self.transcription = make_transcription(scheme, degree)
        self.path_at_interior = path_at_interior
        if lift_designs not in (True, False, "auto"):
            raise ProblemError(f"lift_designs must be true, false or auto, got {lift_designs!r}")
        if int(lift_block) != lift_block or lift_block < 1:
            raise ProblemError(f"lift_block must be a positive integer, got {lift_block!r}")
        self.lift_block = int(lift_block)
        pb = problem
        self.states, self.controls = pb.states, pb.controls
        self.algebraics = pb.algebraics
        self.designs, self.params, self.data_inputs = pb.designs, pb.parameters, pb.data_inputs
        self.nx, self.nu, self.nd = len(self.states), len(self.controls), len(self.designs)
        self.nz = len(self.algebraics)
        self.np_, self.nw = len(self.params), len(self.data_inputs)
        self.x_scale = _vals(self.states, "scale")
        self.z_scale = _vals(self.algebraics, "scale")
        self.residual_scale = np.array([pb.residual_scale(v.name) for v in self.algebraics], float)
        self.u_scale = _vals(self.controls, "scale")
        self.d_scale = _vals(self.designs, "scale")
        self._build_functions()
        # lift_designs "auto" does not lift. Block derivatives chain the unlifted NLP's derived
        # quantities through the design (`derivatives.BlockDerivatives`): no colouring of dense
        # design rows, fewer Hessian nonzeros than the copies' (the suspension at 2 x 8000:
        # 414 k against 982 k), and the unlifted NLP was as fast or faster at every size
        # measured (benchmarks/transcription.py --part lifting: 2 x 500 to 2 x 2000 solved,
        # built at 2 x 8000 in 3.6 s against 5.4 s)
        self.lift = lift_designs is True and bool(self.copied.any())
        # the interval and algebraic Functions as the point calls see them, once for all
        # scenarios (block derivatives differentiate each distinct Function once)
        self._interval_at = self._reading_copies(self.interval)
        self._g_alg_at = self._reading_copies(self.g_alg)
        self._assemble()
        self.time_build_s = time.perf_counter() - t_start
        #: (constraint-Jacobian, lower Lagrangian-Hessian) nonzeros of the IPOPT set-up that
        #: solves this NLP, set by the Solver (`report.sparsity.nlp_counts` then needs no
        #: patterns of its own: 0.3 s on short.yaml)
        self.ipopt_nonzeros: tuple[int, int] | None = None

    def rebound(self, problem: Problem) -> TranscribedNLP:
        """This NLP for `problem`, a problem that differs from its own only in what the NLP
        takes as numbers at solve time (parameter values, data sources, guesses): the same
        symbolic parts and bounds, the numbers read from `problem` (`setup_cache.transcribe`
        decides when that holds). Bounds and scales are copies: a strategy may edit them."""
        new = copy.copy(self)
        new.problem = problem
        new.states, new.controls, new.algebraics = (
            problem.states,
            problem.controls,
            problem.algebraics,
        )
        new.designs, new.params, new.data_inputs = (
            problem.designs,
            problem.parameters,
            problem.data_inputs,
        )
        new.layouts = [
            dataclasses.replace(lay, scenario=sc)
            for lay, sc in zip(self.layouts, problem.scenarios)
        ]
        for name in ("lbw", "ubw", "w_scale", "lbg", "ubg", "g_scale"):
            setattr(new, name, getattr(self, name).copy())
        new.__dict__.pop("_default_data", None)  # the data samples of `problem`, on first use
        return new

    # ---- symbolic model Functions -------------------------------------------------------
    def _build_functions(self) -> None:
        pb = self.problem
        x, u, d = pb.syms("state"), pb.syms("control"), pb.syms("design")
        z = pb.syms("algebraic")
        p, w, t = pb.parameter_syms(), pb.syms("data"), pb.t
        self.derived = pb.derived_function()
        args, names = [x, z, u, d, p, w, t], ["x", "z", "u", "d", "p", "w", "t"]
        self.f = ca.Function("f", args, [pb.rhs()], names, ["xdot"])
        self.g_alg = ca.Function("algebraic", args, [pb.residuals()], names, ["residual"])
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
        # the design variables a lifted NLP copies: those the point Functions read, directly
        # or through a derived quantity
        point = [pb.rhs(), L, pb.residuals()]
        point += [c.expr for c in pb.constraints if c.kind == "path"]
        static = ca.vertcat(d, pb.syms("derived"))
        used = set(ca.jacobian(ca.vertcat(*point), static).sparsity().get_col())
        der = [i - self.nd for i in sorted(used) if i >= self.nd]
        if der:
            used |= set(
                ca.jacobian(self.derived(d, pb.syms("parameter"))[der], d).sparsity().get_col()
            )
        self.copied = np.array([i in used for i in range(self.nd)], bool)
        self._model_names = names

    # ---- assembly -----------------------------------------------------------------------
    def _assemble(self) -> None:
        pb = self.problem
        V, G = _Collector(IndexTable()), _Collector(IndexTable())
        #: the mapped model Functions of the NLP (`derivatives.BlockDerivatives`)
        self.sites: list[Site] = []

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
        self.D = D
        for si, sc in enumerate(pb.scenarios):
            Pf = P[self.np_ * (1 + si) : self.np_ * (2 + si)]
            W = ca.reshape(P[offsets[1 + si] : offsets[2 + si]], self.nw, data_times[si].size)
            lay, terms = self._scenario(si, sc, V, G, D, Pf, W)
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
        #: per scenario its cost terms as expressions of (w, P), nodes of f_obj's graph (an NLP
        #: built on them, e.g. a Pareto front's, shares its interval calls with the defects)
        self.term_values = term_values

    def _scenario(
        self, si: int, sc: Scenario, V: _Collector, G: _Collector, D: ca.MX, Pf: ca.MX, W: ca.MX
    ) -> tuple[ScenarioLayout, ca.MX]:
        """One scenario's variables, defects, algebraic equations, path and boundary
        constraints, and cost terms. Pf: its fixed parameters."""
        pb, tr = self.problem, self.transcription
        Ps = ca.vertcat(Pf, self.derived(D, Pf))  # derived quantities: once, not per node
        nx, nz, nc, N = self.nx, self.nz, tr.n_interior, sc.N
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
        lo, hi = self._bounds(sc, self.states)
        lb_x, ub_x = np.tile(lo, (N + 1, 1)).T, np.tile(hi, (N + 1, 1)).T
        for key, col in (("initial", 0), ("final", N)):
            for n, v in getattr(sc, key).items():
                if n in names:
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
        # controls, each with its own parameterization
        cgrids = [self.control_grid(cv, N) for cv in self.controls]
        u_vals, u_sls, n_blocks = [], [], []
        for cv, cg in zip(self.controls, cgrids):
            Uj = ca.MX.sym(f"U_{cv.name}_{sc.name}", 1, cg.size)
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
                    sc.t0 + (sc.tf - sc.t0) * cg.value_times(cum),
                )
            )
            n_blocks.append(cg.size)
            u_vals.append(Uj * cv.scale)
        # the distinct points where algebraics (and point-wise quantities) live
        pts = point_layout(tr, N, cgrids, self.path_at_interior and nc > 0)
        t_pts = pts.times(grid)
        z_names = [v.name for v in self.algebraics]
        zlo, zhi = self._bounds(sc, self.algebraics)
        lb_z, ub_z = np.tile(zlo, (pts.n, 1)).T, np.tile(zhi, (pts.n, 1)).T
        for key, col in (("initial", pts.grid_cols[0]), ("final", pts.grid_cols[N])):
            for n, v in getattr(sc, key).items():
                if n in z_names:
                    lb_z[z_names.index(n), col] = ub_z[z_names.index(n), col] = float(v)
        z_sl = slice(len(V.table), len(V.table))
        Zp = ca.MX(0, pts.n)
        if nz:
            Zs = ca.MX.sym(f"Z_{sc.name}", nz, pts.n)
            z_sl = V.add(
                Zs,
                lb_z.ravel(order="F"),
                ub_z.ravel(order="F"),
                np.tile(self.z_scale, pts.n),
                "algebraics",
                np.tile(z_names, pts.n),
                sc.name,
                np.repeat(t_pts, nz),
            )
            Zp = Zs * ca.repmat(ca.DM(self.z_scale), 1, pts.n)

        static_at, s_sl = self._design_copies(sc, V, G, D, Pf, Ps, grid)

        def controls_at(which: list[tuple[int, float]] | str) -> ca.MX:
            """Control values (nu x n) at interval points [(k, tau)], 'grid' or 'points'."""
            n = {"grid": N + 1, "points": pts.n}.get(which) if isinstance(which, str) else None
            rows = []
            for j, cg in enumerate(cgrids):
                if which == "grid":
                    ws = [cg.at_grid(g) for g in range(N + 1)]
                elif which == "points":
                    ws = list(pts.control_weights[j])
                else:
                    ws = [cg.at(k, tau) for k, tau in which]
                rows.append(_combine(u_vals[j], ws, cg.size))
            return ca.vertcat(*rows) if rows else ca.MX(0, len(which) if n is None else n)

        # defects and quadrature, mapped over the intervals
        Xp = Xs * ca.repmat(ca.DM(self.x_scale), 1, N + 1)
        Xcp = Xcs * ca.repmat(ca.DM(self.x_scale), 1, nc * N) if nc else ca.MX(nx, 0)
        taus = np.asarray(tr.data_taus, float)
        n_int = len(taus) * N
        t0row = sc.t0 + (T - sc.t0) * ca.DM(cum[:-1]).T
        hrow = (T - sc.t0) * ca.DM(frac).T
        U_eval = controls_at([(k, tau) for k in range(N) for tau in taus])
        Z_eval = Zp[:, pts.eval_cols.ravel().tolist()] if nz else ca.MX(0, n_int)
        defect, quad = mapped_call(
            self.sites,
            self._interval_at,
            N,
            Xp[:, :N],
            Xp[:, 1:],
            Xcp,
            Z_eval,
            U_eval,
            *static_at(range(N)),
            W[:, :n_int],
            t0row,
            hrow,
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

        # algebraic equations, one per algebraic at every distinct point
        a_start = len(G.table)
        if nz:
            X_all = ca.horzcat(Xp, Xcp)[:, pts.state_index.tolist()]
            t_cols = sc.t0 + (T - sc.t0) * ca.DM(cum[pts.interval] + frac[pts.interval] * pts.tau).T
            (res,) = mapped_call(
                self.sites,
                self._g_alg_at,
                pts.n,
                X_all,
                Zp,
                controls_at("points"),
                *static_at(pts.interval),
                W[:, pts.data_index.tolist()],
                t_cols,
            )
            rscale = np.tile(self.residual_scale, pts.n)
            G.add(
                ca.vec(res) / ca.DM(rscale),
                0.0,
                0.0,
                rscale,
                "algebraic",
                np.tile(z_names, pts.n),
                sc.name,
                np.repeat(t_pts, nz),
                scaled=True,
            )
        a_sl = slice(a_start, len(G.table))

        # path constraints at the grid points (and interior points if asked)
        path = [c for c in pb.constraints if c.kind == "path" and c.applies(sc.name)]
        if path:
            fp = ca.Function(
                "path",
                self._model_args,
                [ca.vertcat(*[c.expr for c in path])],
                self._model_names,
                ["value"],
            )
            fp = self._reading_copies(fp)
            t_nodes = sc.t0 + (T - sc.t0) * ca.DM(cum).T
            (val,) = mapped_call(
                self.sites,
                fp,
                N + 1,
                Xp,
                Zp[:, pts.grid_cols.tolist()],
                controls_at("grid"),
                *static_at(range(N + 1)),
                W[:, n_int : n_int + N + 1],
                t_nodes,
            )
            G.add_constraints(val, path, "path", sc.name, grid)
            if self.path_at_interior and nc:
                t_rel = (cum[:-1, None] + frac[:, None] * tr.interior_taus[None, :]).ravel()
                itaus = tr.interior_taus
                (val,) = mapped_call(
                    self.sites,
                    fp,
                    N * nc,
                    Xcp,
                    Zp[:, pts.interior_cols.ravel().tolist()],
                    controls_at([(k, tau) for k in range(N) for tau in itaus]),
                    *static_at(np.repeat(np.arange(N), nc)),
                    W[:, n_int + N + 1 :],
                    sc.t0 + (T - sc.t0) * ca.DM(t_rel).T,
                )
                G.add_constraints(val, path, "path", sc.name, t_int)

        # rate bounds |du/dt| <= r at the nodes of each interval (linear: its slope); node
        # values that are not shared at the interval ends (Radau, Legendre) are then also made
        # continuous across the grid points, else the input could jump there
        for j, (cv, cg) in enumerate(zip(self.controls, cgrids)):
            if cv.rate is None:
                continue
            if not cg.shared and N > 1:
                jump = [
                    cg.at(k, 1.0) + tuple((i, -c) for i, c in cg.at(k + 1, 0.0))
                    for k in range(N - 1)
                ]
                G.add(
                    _combine(u_vals[j], jump, cg.size).T / cv.scale,
                    0.0,
                    0.0,
                    cv.scale,
                    "control_continuity",
                    cv.name,
                    sc.name,
                    grid[1:-1],
                    scaled=True,
                )
            per = 1 if cg.kind == "linear" else len(cg.nodes)  # a line has one slope
            ws = [w for k in range(N) for w in cg.rate(k)[:per]]
            k_of = np.repeat(np.arange(N), per)
            taus_r = np.tile(np.asarray(cg.nodes)[:per], N)
            rate = _combine(u_vals[j], ws, cg.size) / ((T - sc.t0) * ca.DM(frac[k_of]).T)
            G.add(
                rate.T / cv.rate,
                -1.0,
                1.0,
                cv.rate,
                "control_rate",
                cv.name,
                sc.name,
                grid[k_of] + np.diff(grid)[k_of] * taus_r,
                scaled=True,
            )

        # boundary constraints and Mayer terms: states, then algebraics, at both ends
        x0 = ca.vertcat(Xp[:, 0], Zp[:, int(pts.grid_cols[0])])
        xf = ca.vertcat(Xp[:, N], Zp[:, int(pts.grid_cols[N])])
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
        lay = ScenarioLayout(
            sc,
            si,
            tf_sl,
            x_sl,
            xc_sl,
            u_sls,
            n_blocks,
            cum,
            Z=z_sl,
            algebraic=a_sl,
            points=pts,
            control_grids=cgrids,
            S=s_sl,
        )
        return lay, ca.vertcat(*terms)

    def _design_copies(self, sc, V, G, D, Pf, Ps, grid):
        """Without lifting: every point Function sees the design D and parameters Ps as they
        are. Lifted: the design variables the point Functions read (`copied`) are copied, one
        copy per block of `lift_block` intervals, each tied to the design by the linear link
        D_j = D; an interval's Functions and those of its points (a grid point belongs to the
        interval it starts, tf to the last) read its block's copy and compute their derived
        quantities from it (`_reading_copies`). The Lagrangian Hessian then has no dense design
        rows (their colouring made CasADi's set-up superlinear in N), and IPOPT's iterates are
        those of the unlifted NLP: a step satisfies linear links exactly, and a free copy stays
        equal to the design. Returns static_at(intervals) -> (d, p) arguments, one column per
        interval given."""
        N = sc.N
        start = len(V.table)
        if not self.lift:
            return (lambda intervals: (D, Ps)), slice(start, start)
        M = self.lift_block
        nb = -(-N // M)
        used = np.nonzero(self.copied)[0]
        m, scale = used.size, self.d_scale[used]
        comp = [self.designs[i].name for i in used]
        t_blocks = grid[np.arange(nb) * M]
        C = ca.MX.sym(f"S_{sc.name}", m, nb)
        s_sl = V.add(
            C,
            np.full(m * nb, -np.inf),
            np.full(m * nb, np.inf),
            np.tile(scale, nb),
            "design_copies",
            np.tile(comp, nb),
            sc.name,
            np.repeat(t_blocks, m),
        )
        sc_dm = ca.DM(scale)
        G.add(
            ca.vec(C - ca.repmat(D[used.tolist()] / sc_dm, 1, nb)),
            0.0,
            0.0,
            np.tile(scale, nb),
            "design_links",
            np.tile(comp, nb),
            sc.name,
            np.repeat(t_blocks, m),
            scaled=True,
        )
        # the copy where a design is read, else the design itself (read by no point Function)
        Cp = C * ca.repmat(sc_dm, 1, nb)
        row_of = {int(i): j for j, i in enumerate(used)}
        D_all = ca.vertcat(
            *[Cp[row_of[i], :] if i in row_of else ca.repmat(D[i], 1, nb) for i in range(self.nd)]
        )

        def static_at(intervals) -> tuple[ca.MX, ca.MX]:
            blocks = np.minimum(np.asarray(intervals, int), N - 1) // M
            if blocks.size == nb and np.array_equal(blocks, np.arange(nb)):
                return D_all, Pf
            return D_all[:, blocks.tolist()], Pf

        return static_at, s_sl

    def _reading_copies(self, F: ca.Function) -> ca.Function:
        """Point Function F as a lifted NLP calls it: its argument p = [fixed parameters;
        derived quantities] replaced by the fixed parameters alone, the derived quantities
        computed inside from F's design argument (a block's copy). The block inputs so stay
        linear in the NLP variables (`derivatives`), the derived quantities' second
        derivatives in the blocks. Unlifted: F."""
        if not self.lift:
            return F
        ins = F.sx_in()
        i_d, i_p = F.index_in("d"), F.index_in("p")
        pf = ca.SX.sym("p", self.np_)
        args = list(ins)
        args[i_p] = ca.vertcat(pf, self.derived(ins[i_d], pf))
        ins[i_p] = pf
        return ca.Function(F.name(), ins, F.call(args), F.name_in(), F.name_out())

    def control_kind(self, cv: Variable) -> str:
        """The parameterization of control `cv` in this transcription (its own, else: constant
        if it is held over several intervals, else the scheme's default)."""
        tr = self.transcription
        kind = cv.parameterization or ("constant" if cv.hold > 1 else tr.default_control)
        what = f"control {cv.name!r}"
        if kind == "node" and tr.control_taus is None:
            raise ProblemError(
                f"{what}: parameterization node: {tr.name} has no collocation nodes inside "
                "its intervals (use linear or constant)"
            )
        if cv.rate is not None:
            if kind == "constant":
                raise ProblemError(
                    f"{what}: a piecewise-constant input has no rate bound (use linear or node)"
                )
            if kind == "node" and len(tr.control_taus) < 2:
                raise ProblemError(
                    f"{what}: node values of {tr!r} are constant in each interval: no rate "
                    "bound (use linear, or degree 2 or more)"
                )
        return kind

    def control_grid(self, cv: Variable, N: int) -> ControlGrid:
        """The parameterization of control `cv` on a grid of N intervals."""
        kind = self.control_kind(cv)
        if kind == "constant":
            return ControlGrid("constant", N, hold=cv.hold)
        nodes = (0.0, 1.0) if kind == "linear" else self.transcription.control_taus
        return ControlGrid(kind, N, nodes=tuple(float(t) for t in nodes))

    @staticmethod
    def _bounds(sc: Scenario, vs: list[Variable]) -> tuple[np.ndarray, np.ndarray]:
        """Lower and upper bounds of states or algebraics in a scenario (its overrides)."""
        lo = np.array([sc.bounds.get(v.name, (v.lb, v.ub))[0] for v in vs], float)
        hi = np.array([sc.bounds.get(v.name, (v.lb, v.ub))[1] for v in vs], float)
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
            Z = w[lay.Z].reshape((self.nz, lay.points.n), order="F")
            out["scenarios"][lay.scenario.name] = {
                "tf": tf,
                "X": X,
                "Xc": Xc,
                "U": U,
                "Z": Z,
                "t": lay.grid(tf),
            }
        return out

    def control_on_intervals(self, lay: ScenarioLayout, U_blocks: list[np.ndarray]) -> np.ndarray:
        """Controls per interval (nu, N) from the held blocks (piecewise-constant controls)."""
        if not self.nu:
            return np.zeros((0, lay.N))
        for c, cg in zip(self.controls, lay.control_grids):
            if cg.kind != "constant":
                raise ProblemError(f"control {c.name!r} is {cg.kind}, not held per interval")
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
            if "Z" in v:
                w[lay.Z] = np.asarray(v["Z"]).ravel(order="F")
            if lay.S.stop > lay.S.start:
                n = (lay.S.stop - lay.S.start) // int(self.copied.sum())
                w[lay.S] = np.tile(np.asarray(design, float)[self.copied], n)
        return w / self.w_scale

    def static_values(self, design: np.ndarray, lay: ScenarioLayout) -> np.ndarray:
        """[design; derived quantities] of a scenario at its default parameter values."""
        i = lay.index
        params = self.parameter_vector()[self.np_ * (1 + i) : self.np_ * (2 + i)]
        d = np.asarray(design, float)
        return np.concatenate([d, np.array(self.derived(d, params)).ravel()])

    def point_times(self, lay: ScenarioLayout, tf: float) -> np.ndarray:
        """Times of a scenario's point columns (where its algebraics sit)."""
        return lay.points.times(lay.grid(tf))

    def controls_at_points(self, lay: ScenarioLayout, U_values: list[np.ndarray]) -> np.ndarray:
        """Control values (nu, points.n) at the point columns from each control's values."""
        rows = [
            weights_matrix(list(lay.points.control_weights[j]), cg.size) @ np.asarray(U_values[j])
            for j, cg in enumerate(lay.control_grids)
        ]
        return np.vstack(rows) if rows else np.zeros((0, lay.points.n))

    def control_values_at(
        self, lay: ScenarioLayout, U_values: list[np.ndarray], where: list[tuple[int, float]]
    ) -> np.ndarray:
        """Control values (nu, len(where)) inside intervals: where = [(interval, tau)]."""
        rows = [
            weights_matrix([cg.at(k, tau) for k, tau in where], cg.size) @ np.asarray(U_values[j])
            for j, cg in enumerate(lay.control_grids)
        ]
        return np.vstack(rows) if rows else np.zeros((0, len(where)))

    def interval_end_columns(self, lay: ScenarioLayout) -> np.ndarray:
        """(N, 2) point columns that each interval sees at its start and its end (the grid
        column where the scheme does not evaluate there)."""
        taus = np.asarray(self.transcription.data_taus)
        pts = lay.points
        first = pts.eval_cols[:, 0] if taus[0] == 0.0 else pts.grid_cols[:-1]
        last = pts.eval_cols[:, -1] if taus[-1] == 1.0 else pts.grid_cols[1:]
        return np.column_stack([first, last])

    def _newton_function(self, n: int) -> ca.Function:
        """Newton on the algebraic equations of n points at once: (z0, x, u, d, p, w, t) ->
        (z, |residual| per point)."""
        cache = self.__dict__.setdefault("_newton_cache", {})
        if n not in cache:
            args = [ca.SX.sym(self.g_alg.name_in(i), self.g_alg.sparsity_in(i)) for i in range(7)]
            z, rest = args[1], [args[0], *args[2:]]
            prm = ca.vertcat(*rest)
            G = ca.Function("G", [z, prm], [self.g_alg(args[0], z, *args[2:])])
            rf = ca.rootfinder(
                "algebraic_newton",
                "newton",
                G,
                {"abstol": 1e-10, "max_iter": 50, "error_on_fail": False},
            )
            zs = rf(z, prm)
            res = ca.norm_inf(G(zs, prm) / ca.DM(self.residual_scale))
            one = ca.Function("newton", [z, *rest], [zs, res])
            cache[n] = one.map(n)
        return cache[n]

    def consistent_algebraics(
        self,
        lay: ScenarioLayout,
        X: np.ndarray,
        Xc: np.ndarray,
        U_values: list[np.ndarray],
        Z0: np.ndarray,
        design: np.ndarray,
        params: np.ndarray | None = None,
        tf: float | None = None,
        tol: float = 1e-8,
    ) -> np.ndarray:
        """Algebraic values (nz, points.n) solving their equations at every point for the given
        states and controls, by Newton from Z0; where Newton fails a column keeps Z0."""
        if not self.nz:
            return np.zeros((0, lay.points.n))
        pts = lay.points
        tf = lay.scenario.tf if tf is None else tf
        Xall = np.column_stack([X, np.asarray(Xc).reshape(self.nx, -1, order="F")])
        if params is None:
            i = lay.index
            params = self.parameter_vector()[self.np_ * (1 + i) : self.np_ * (2 + i)]
        pm = self.model_parameters(np.asarray(design, float), np.asarray(params, float))
        W = self.data_matrix(lay)[:, pts.data_index]
        Z, res = self._newton_function(pts.n)(
            Z0,
            Xall[:, pts.state_index],
            self.controls_at_points(lay, U_values),
            np.asarray(design, float),
            pm,
            W,
            self.point_times(lay, tf)[None, :],
        )
        Z, res = np.array(Z), np.array(res).ravel()
        ok = np.isfinite(res) & (res <= tol) & np.isfinite(Z).all(axis=0)
        return np.where(ok[None, :], Z, Z0)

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
        `guess_source()` method giving that mapping (a Solution or a Simulation). Algebraics
        that `source` does not give are solved from their equations at the guessed states and
        controls (Newton from their guesses; a point where that fails keeps the guess).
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
            from_source = source.get(sc.name, {})
            given.update(from_source)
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
            for c, cg in zip(self.controls, lay.control_grids):
                spec = given.get(c.name, c.init)
                tb = sc.t0 + (tf - sc.t0) * cg.value_times(lay.cum)
                U.append(evaluate_source(spec, tb, f"scenario {sc.name!r} guess {c.name!r}"))
            tz = self.point_times(lay, tf)
            Z = np.zeros((self.nz, lay.points.n))
            for i, v in enumerate(self.algebraics):
                spec = given.get(v.name)
                if spec is None:
                    spec = self._default_state_guess(sc, v, grid)
                Z[i] = evaluate_source(spec, tz, f"scenario {sc.name!r} guess {v.name!r}")
            solve = [i for i, v in enumerate(self.algebraics) if v.name not in from_source]
            if solve:
                Zn = self.consistent_algebraics(lay, X, Xc, U, Z, design, tf=tf)
                Z[solve] = Zn[solve]
            scen[sc.name] = {"tf": tf, "X": X, "Xc": Xc, "U": U, "Z": Z}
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
        """The NLP as nlpsol takes it: x, f, g, p."""
        return {"x": self.w, "f": self.f_obj, "g": self.g, "p": self.P}

    def sizes(self) -> dict:
        """Numbers of variables and constraints."""
        return {"n_variables": int(self.w.numel()), "n_constraints": int(self.g.numel())}
