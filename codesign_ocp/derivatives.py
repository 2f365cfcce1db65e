"""Exact NLP derivatives block by block: each mapped model Function differentiated once, in SX.

CasADi differentiates an MX graph by directional derivatives, one per colour of the whole
NLP's Jacobian or Lagrangian-Hessian pattern, and every direction evaluates the mapped
Functions' derivative sweeps densely over every interval. With about a hundred variables per
interval the Hessian then costs about a hundred forward-over-reverse sweeps of every interval,
most of them on zero seeds (the drone NLP: 78 % of IPOPT's time in its derivatives).

Here the Jacobian and the Lagrangian Hessian of one block (one column of a mapped Function)
are formed once, symbolically in SX, where structural zeros drop out, and mapped over the
blocks. The NLP's own derivatives follow by the chain rule through the rest of the graph, the
"glue" (scaling, slicing, control interpolation, boundary and design terms), whose derivatives
CasADi forms as usual: it holds no mapped model Function.

The blocks are differentiated with respect to their inputs, which must be linear in the
variables they are assembled over. A block input that is not linear in the NLP variables w
(the derived quantities of the design, ks(D), cs(D), ..., computed once and broadcast to every
interval) is cut: a symbol z stands for it, the blocks' derivatives are assembled over (w, z),
and the chain rule through z = a(w) gives those over w:

    J = J_w + J_z A,    H = H_ww + H_wz A + A' H_zw + A' H_zz A + sum_i nu_i hess(a_i),

with A = da/dw and nu = dL/dz. The cut inputs are a few numbers of the design, so these
products are small; a lifted NLP (design copies as the point Functions' arguments) has none.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import casadi as ca
import numpy as np
import scipy.sparse as sp

from . import compiled


@dataclass
class Site:
    """One mapped call of a model Function in the NLP: `function` over `n` columns."""

    function: ca.Function
    n: int
    args: list[ca.MX]
    outs: list[ca.MX]


def mapped_call(sites: list[Site], function: ca.Function, n: int, *args: ca.MX) -> list[ca.MX]:
    """`function.map(n)(*args)`, recorded in `sites` for `BlockDerivatives`."""
    outs = function.map(n)(*args)
    outs = list(outs) if isinstance(outs, (list, tuple)) else [outs]
    sites.append(Site(function, n, list(args), outs))
    return outs


class Unsupported(Exception):
    """The NLP does not have the structure block derivatives need (the reason)."""


def _columns(site: Site, active: Sequence[bool]) -> ca.MX:
    """The block inputs flagged in `active` as a matrix, one column per block: input i of
    block k is ``args[i][:, k c_i : (k + 1) c_i]`` (or the whole of args[i] when it is
    broadcast)."""
    F, n, rows = site.function, site.n, []
    for i, a in enumerate(site.args):
        r, c = F.size_in(i)
        if r * c == 0 or not active[i]:
            continue
        full = a if a.size2() == c * n else ca.repmat(a, 1, n)
        rows.append(ca.reshape(full, r * c, n))
    return ca.vertcat(*rows) if rows else ca.MX(0, n)


def _block_functions(
    F: ca.Function, active: Sequence[bool]
) -> tuple[ca.Function, ca.Function, int, int]:
    """SX Functions of one block: J(v, q) = dy/dv and H(v, q, mu) = (d2(mu'y)/dv2,
    d(mu'y)/dv), with v the block's `active` inputs (those that vary with the NLP variables),
    q the others (parameters, data) and y its outputs, each stacked column-wise (`_columns`).
    The inputs that are constants of the NLP are not differentiated."""
    if not F.is_a("SXFunction"):
        F = F.expand()
    ins = F.sx_in()
    v = ca.vertcat(*[ca.vec(s) for s, a in zip(ins, active) if a])
    q = ca.vertcat(*[ca.vec(s) for s, a in zip(ins, active) if not a])
    y = ca.vertcat(*[ca.vec(o) for o in F.call(ins)])
    mu = ca.SX.sym("mu", y.numel())
    J = ca.jacobian(y, v)
    H, grad = ca.hessian(ca.dot(mu, y), v)
    jf = ca.Function(f"{F.name()}_block_jac", [v, q], [J])
    hf = ca.Function(f"{F.name()}_block_hess", [v, q, mu], [H, grad])
    return jf, hf, int(v.numel()), int(y.numel())


def _block_diagonal(blocks: ca.MX, pattern: ca.Sparsity, n: int) -> ca.MX:
    """The mapped output `blocks` (n patterns side by side) as the block-diagonal matrix of
    its blocks: the same nonzeros in the same (column-major) order."""
    return ca.sparsity_cast(blocks, ca.diagcat(*([pattern] * n)))


class BlockDerivatives:
    """`jac_g` and `hess_lag` Functions for nlpsol, equal to CasADi's own to round-off."""

    def __init__(
        self,
        w: ca.MX,
        p: ca.MX,
        f: ca.MX,
        g: ca.MX,
        sites: Sequence[Site],
        compile: bool = False,  # noqa: A002
    ) -> None:
        if not sites:
            raise Unsupported("no mapped model Functions")
        self.w, self.p, self._nw = w, p, w.numel()
        self._cut_inputs(list(sites))
        outs, hats, self._Y = [], [], []
        for s in self.sites:
            F = s.function
            sizes = [F.size_out(j) for j in range(F.n_out())]
            ny = sum(r * c for r, c in sizes)
            Y = ca.MX.sym(f"Y_{F.name()}", ny, s.n)
            row = 0
            for (r, c), o in zip(sizes, s.outs):
                outs.append(o)
                hats.append(ca.reshape(Y[row : row + r * c, :], r, c * s.n))
                row += r * c
            self._Y.append(Y)
        # the glue: f and g with every mapped call replaced by a symbol of its outputs
        self.f_glue, self.g_glue = ca.graph_substitute([f, g], outs, hats)
        for what, e in (("constraints", self.g_glue), ("objective", self.f_glue)):
            called = _called(e)
            for s in self.sites:
                if any(s.function.name() in name for name in called):
                    raise Unsupported(f"the {what} call {s.function.name()} outside its map")
        self._Yall = ca.vertcat(*[ca.vec(Y) for Y in self._Y])
        nlp_vars = ca.vertcat(w, self.z)
        actives = [
            tuple(a.numel() > 0 and ca.depends_on(a, nlp_vars) for a in s.args) for s in self.sites
        ]
        self._V = [_columns(s, act) for s, act in zip(self.sites, actives)]
        self._Q = [_columns(s, [not x for x in act]) for s, act in zip(self.sites, actives)]
        # dV/d(w, z): constant, the inputs not linear in w being cut (`_cut_inputs`)
        self._JV = [
            ca.horzcat(ca.jacobian(ca.vec(V), w), ca.jacobian(ca.vec(V), self.z)) for V in self._V
        ]
        self._JVT = [JV.T for JV in self._JV]
        self._constants: dict[int, tuple[ca.MX, sp.csc_matrix | None]] = {}
        made: dict[int, tuple] = {}
        for s, act in zip(self.sites, actives):
            key = (id(s.function), act)
            if key not in made:
                made[key] = _block_functions(s.function, act)
        #: how the block derivatives run: "virtual machine", "compiled", "compiled (k new)"
        self.how = "virtual machine"
        if compile:
            keys = list(made)
            built = compiled.libraries([f for k in keys for f in made[k][:2]])
            for i, k in enumerate(keys):
                made[k] = (*built.value[2 * i : 2 * i + 2], *made[k][2:])
            self.how = built.how
        self._blocks = [made[(id(s.function), act)] for s, act in zip(self.sites, actives)]

    def _cut_inputs(self, sites: list[Site]) -> None:
        """`self.sites`: `sites` with every input that is not linear in w replaced by a part
        of the symbol `self.z`, one part per distinct input expression (a scenario's derived
        quantities, read by its interval and path Functions, are cut once); `self.a`: what z
        stands for, in (w, p)."""
        w = self.w
        cuts: dict[int, tuple[ca.MX, int]] = {}  # the input's node -> (input, start in z)
        n = 0
        for s in sites:
            # one Jacobian per site (an MX Jacobian costs mostly its pass over the graph)
            new = [a for a in s.args if a.numel() and hash(a) not in cuts and ca.depends_on(a, w)]
            J = ca.jacobian(ca.vertcat(*[ca.vec(a) for a in new]), w) if new else None
            row = 0
            for a in new:  # hash: the MX node's address
                if hash(a) not in cuts and ca.depends_on(J[row : row + a.numel(), :], w):
                    cuts[hash(a)] = (a, n)
                    n += a.numel()
                row += a.numel()
        self.z = ca.MX.sym("z_cut", n)
        self.a = ca.vertcat(*[ca.vec(a) for a, _ in cuts.values()]) if cuts else ca.MX(0, 1)
        self._A = ca.jacobian(self.a, w)  # A = da/dw, for the Jacobian and the Hessian

        def cut(a: ca.MX) -> ca.MX:
            if hash(a) not in cuts:
                return a
            _, start = cuts[hash(a)]
            return ca.reshape(self.z[start : start + a.numel()], *a.shape)

        self.sites = [Site(s.function, s.n, [cut(a) for a in s.args], s.outs) for s in sites]

    def _back(self, exprs: list[ca.MX]) -> list[ca.MX]:
        """Expressions of the glue's output symbols and of z as expressions of (w, p)."""
        return ca.graph_substitute(
            exprs, [*self._Y, self.z], [*(_stack(s) for s in self.sites), self.a]
        )

    def _padded(self, e: ca.MX, rows: bool) -> ca.MX:
        """`e` (over w) with zero columns (and rows, if `rows`) for z."""
        nz = self.z.numel()
        if not nz:
            return e
        e = ca.horzcat(e, ca.MX(e.size1(), nz))
        return ca.vertcat(e, ca.MX(nz, e.size2())) if rows else e

    def jac_g(self) -> ca.Function:
        """Function(x, p) -> (g, jac_g_x), nlpsol's signature."""
        w, Yall, g = self.w, self._Yall, self.g_glue
        J = ca.jacobian(g, w)
        Gy = ca.jacobian(g, Yall)
        blocks, lefts, start = [], [], 0
        for s, V, Q, Y, (jf, _, _, _) in zip(self.sites, self._V, self._Q, self._Y, self._blocks):
            size = Y.numel()
            blocks.append((jf.map(s.n)(V, Q), jf.sparsity_out(0), s.n))
            lefts.append(Gy[:, start : start + size])
            start += size
        J = self._assemble(self._padded(J, False), blocks, lefts, self._JV, upper=False)
        if self.z.numel():  # the chain rule through z = a(w)
            nw = self._nw
            J = J[:, :nw] + ca.mtimes(J[:, nw:], self._A)
        g_val, J = self._back([g, J])
        return ca.Function("block_jac_g", [w, self.p], [g_val, J], ["x", "p"], ["g", "jac_g_x"])

    def _constant(self, e: ca.MX) -> sp.csc_matrix | None:
        """`e` as a constant sparse matrix, or None when it depends on w or p (once per node:
        the Jacobian and the Hessian assemble over the same factors)."""
        key = hash(e)
        if key not in self._constants:
            value = None
            if not (ca.depends_on(e, self.w) or ca.depends_on(e, self.p)):
                value = _to_scipy(ca.DM(ca.Function("constant", [self.w, self.p], [e])(0, 0)))
            self._constants[key] = (e, value)  # e kept: its node's address is the key
        return self._constants[key][1]

    def _assemble(self, glue: ca.MX, blocks: list, lefts: list, rights: list, upper: bool):
        """glue + sum over sites of left_c blkdiag(B_c) right_c (its upper triangle if
        `upper`), the mapped blocks B_c given as (mapped output, block pattern, n).

        With constant left and right factors (the assembly's scaling and selection) every
        nonzero of the result is a fixed linear combination of the blocks' nonzeros: one
        constant sparse matrix per site, formed here once, maps them to the result's nonzeros
        (a scatter-add), instead of two sparse matrix products per site and evaluation."""
        consts = [(self._constant(L), self._constant(R)) for L, R in zip(lefts, rights)]
        if any(L is None or R is None for L, R in consts):
            out = glue
            for (B, pat, n), L, R in zip(blocks, lefts, rights):
                out = out + ca.mtimes([L, _block_diagonal(B, pat, n), R])
            return ca.triu(out) if upper else out
        if upper:
            glue = ca.triu(glue)
        m, ncol = glue.shape
        gsp = glue.sparsity()
        g_rows, g_cols = (np.asarray(v, np.int64) for v in gsp.get_triplet())
        terms = [_scatter(L, pat, n, R, upper) for (_, pat, n), (L, R) in zip(blocks, consts)]
        keys = np.concatenate(
            [g_cols * m + g_rows] + [c * m + r for r, c, _, _ in terms]
        )  # column-major order: CasADi's
        union = _sorted_unique(keys)
        rows, cols = union % m, union // m
        pattern = ca.Sparsity.triplet(m, ncol, rows.tolist(), cols.tolist())
        nnz = union.size
        pos_glue = np.searchsorted(union, g_cols * m + g_rows)
        select = sp.csc_matrix(
            (np.ones(pos_glue.size), (pos_glue, np.arange(pos_glue.size))),
            shape=(nnz, pos_glue.size),
        )
        total = ca.mtimes(_to_dm(select), _nonzeros(glue))
        for (B, pat, n), (r, c, k, coef) in zip(blocks, terms):
            M = sp.csc_matrix(
                (coef, (np.searchsorted(union, c * m + r), k)), shape=(nnz, pat.nnz() * n)
            )
            M.sum_duplicates()
            total = total + ca.mtimes(_to_dm(M), _nonzeros(B))
        return ca.sparsity_cast(total, pattern)

    def hess_lag(self) -> ca.Function:
        """Function(x, p, lam_f, lam_g) -> triu(Hessian of the Lagrangian), nlpsol's signature."""
        w, Yall = self.w, self._Yall
        lam_f = ca.MX.sym("lam_f")
        lam_g = ca.MX.sym("lam_g", self.g_glue.numel())
        L = lam_f * self.f_glue + ca.dot(lam_g, self.g_glue)
        H = ca.hessian(L, w)[0]
        mu = ca.gradient(L, Yall)
        if ca.jacobian(ca.vertcat(ca.gradient(L, w), mu), Yall).nnz():
            # the NLP's own assembly is linear in the block outputs (scaled defects, sums of
            # quadratures); their second derivatives through the glue are not formed here
            raise Unsupported("the objective or constraints are nonlinear in the block outputs")
        blocks, grads, start = [], [], 0
        for s, V, Q, (_, hf, _, ny), Y in zip(self.sites, self._V, self._Q, self._blocks, self._Y):
            size = Y.numel()
            M = ca.reshape(mu[start : start + size], ny, s.n)
            start += size
            Hb, Gb = hf.map(s.n)(V, Q, M)
            blocks.append((Hb, hf.sparsity_out(0), s.n))
            grads.append(ca.vec(Gb))
        H = self._assemble(self._padded(H, True), blocks, self._JVT, self._JV, upper=True)
        if self.z.numel():
            # nu = dL/dz: the blocks' gradients in their inputs, through the inputs' selection
            nu = 0
            for JV, G in zip(self._JV, grads):
                c = self._constant(JV)
                Jz_T = _to_dm(c[:, self._nw :].T) if c is not None else JV[:, self._nw :].T
                nu = nu + ca.mtimes(Jz_T, G)
            H = self._through_cut(H, nu)
        (H,) = self._back([H])
        return ca.Function(
            "block_hess_lag",
            [w, self.p, lam_f, lam_g],
            [H],
            ["x", "p", "lam_f", "lam_g"],
            ["triu_hess_gamma_x_x"],
        )

    def _through_cut(self, H: ca.MX, nu: ca.MX) -> ca.MX:
        """The upper triangle of the Hessian over w from that over (w, z) (upper triangle,
        `H`) and the Lagrangian's gradient `nu` in z, by the chain rule through z = a(w)."""
        w, z, a, A, nw = self.w, self.z, self.a, self._A, self._nw
        Hwz = H[:nw, nw:]
        Hzz = H[nw:, nw:]
        Hzz = Hzz + Hzz.T - ca.diag(ca.diag(Hzz))
        nu_sym = ca.MX.sym("nu", z.numel())
        curvature = ca.hessian(ca.dot(nu_sym, a), w)[0]
        curvature = ca.graph_substitute([curvature], [nu_sym], [nu])[0]
        C = ca.mtimes(Hwz, A)
        T = C + C.T + ca.mtimes([A.T, Hzz, A]) + curvature
        return H[:nw, :nw] + ca.triu(T)

    def options(self) -> dict:
        """nlpsol options that use these derivatives."""
        return {"jac_g": self.jac_g(), "hess_lag": self.hess_lag()}


def _sorted_unique(keys: np.ndarray) -> np.ndarray:
    """np.unique(keys) by one sort: numpy 2.4's hashing np.unique took 1.2 s for the 1.1 M
    keys of the suspension's Jacobian at 2 x 8000 intervals, a sort 0.03 s."""
    s = np.sort(keys)
    first = np.empty(s.size, bool)
    first[:1] = True
    np.not_equal(s[1:], s[:-1], out=first[1:])
    return s[first]


def _to_scipy(m: ca.DM) -> sp.csc_matrix:
    sp_ = m.sparsity()
    return sp.csc_matrix(
        (np.array(m.nonzeros()), np.array(sp_.row()), np.array(sp_.colind())), shape=m.shape
    )


def _to_dm(m: sp.csc_matrix) -> ca.DM:
    m = sp.csc_matrix(m)
    m.sort_indices()
    pattern = ca.Sparsity(m.shape[0], m.shape[1], m.indptr.tolist(), m.indices.tolist())
    return ca.DM(pattern, m.data.tolist())


def _nonzeros(e: ca.MX) -> ca.MX:
    """The nonzeros of `e` as a dense column (column-major order)."""
    return ca.sparsity_cast(e, ca.Sparsity.dense(e.nnz(), 1))


def _scatter(
    left: sp.csc_matrix, pattern: ca.Sparsity, n: int, right: sp.csc_matrix, upper: bool
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The entries of left blkdiag(B, ..., B) right (n blocks of `pattern`) as (row, col,
    k, coef): entry (row, col) gains coef times the k-th nonzero of the mapped blocks;
    `upper`: those with row <= col only."""
    br, bc = (np.asarray(v, np.int64) for v in pattern.get_triplet())
    nr, nc = pattern.shape
    blk = np.repeat(np.arange(n, dtype=np.int64), br.size)
    a = np.tile(br, n) + blk * nr  # row of the nonzero in the block-diagonal matrix
    b = np.tile(bc, n) + blk * nc  # its column
    k = np.arange(a.size, dtype=np.int64)
    L, R = sp.csc_matrix(left), sp.csr_matrix(right)
    # every (left column a, right row b) pair: the outer product of their nonzeros
    la, ra = np.diff(L.indptr)[a], np.diff(R.indptr)[b]
    cnt = la * ra
    if cnt.max(initial=0) <= 1:  # the assembly's selections: at most one pair per nonzero
        idx = np.flatnonzero(cnt)
        li, ri = L.indptr[a[idx]], R.indptr[b[idx]]
    else:
        idx = np.repeat(np.arange(a.size), cnt)
        off = np.arange(cnt.sum()) - np.repeat(np.cumsum(cnt) - cnt, cnt)
        li = L.indptr[a][idx] + off // ra[idx]
        ri = R.indptr[b][idx] + off % ra[idx]
    row, col = L.indices[li].astype(np.int64), R.indices[ri].astype(np.int64)
    coef = L.data[li] * R.data[ri]
    keep = row <= col if upper else slice(None)
    return row[keep], col[keep], k[idx][keep], coef[keep]


def _stack(site: Site) -> ca.MX:
    """A site's outputs stacked as the glue's symbol of them (rows per output, a column per
    block)."""
    F, rows = site.function, []
    for j, o in enumerate(site.outs):
        r, c = F.size_out(j)
        if r * c:
            rows.append(ca.reshape(o, r * c, site.n))
    return ca.vertcat(*rows) if rows else ca.MX(0, site.n)


def _called(expr: ca.MX) -> set[str]:
    """The names of the Functions that `expr`'s graph calls (a map: its own name)."""
    g = ca.Function("probe", ca.symvar(expr), [expr])
    calls = (g.instruction_MX(k) for k in range(g.n_instructions()))
    return {c.which_function().name() for c in calls if c.is_call()}
