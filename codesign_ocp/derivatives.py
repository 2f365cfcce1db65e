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
CasADi forms as usual: it holds no mapped model Function. The block inputs must be linear in
the NLP variables (their Jacobian a constant of the parameters): the point Functions' design
arguments are then lifted copies, not the nonlinear derived quantities of the design.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import casadi as ca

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


def _columns(site: Site) -> ca.MX:
    """The block inputs as a matrix, one column per block: input i of block k is
    ``args[i][:, k c_i : (k + 1) c_i]`` (or the whole of args[i] when it is broadcast)."""
    F, n, rows = site.function, site.n, []
    for i, a in enumerate(site.args):
        r, c = F.size_in(i)
        if r * c == 0:
            continue
        full = a if a.size2() == c * n else ca.repmat(a, 1, n)
        rows.append(ca.reshape(full, r * c, n))
    return ca.vertcat(*rows)


def _block_functions(F: ca.Function) -> tuple[ca.Function, ca.Function, int, int]:
    """SX Functions of one block: J(v) = dy/dv and H(v, mu) = d2(mu'y)/dv2, with v the
    block's inputs and y its outputs, each stacked column-wise (`_columns`)."""
    if not F.is_a("SXFunction"):
        F = F.expand()
    ins = F.sx_in()
    v = ca.vertcat(*[ca.vec(s) for s in ins])
    y = ca.vertcat(*[ca.vec(o) for o in F.call(ins)])
    mu = ca.SX.sym("mu", y.numel())
    J = ca.jacobian(y, v)
    H = ca.hessian(ca.dot(mu, y), v)[0]
    jf = ca.Function(f"{F.name()}_block_jac", [v], [J])
    hf = ca.Function(f"{F.name()}_block_hess", [v, mu], [H])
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
        self.w, self.p, self.sites = w, p, list(sites)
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
        self._outs, self._hats = outs, hats
        self.f_glue, self.g_glue = ca.graph_substitute([f, g], outs, hats)
        Yall = ca.vertcat(*[ca.vec(Y) for Y in self._Y])
        for what, e in (("constraints", self.g_glue), ("objective", self.f_glue)):
            for s in self.sites:
                if _calls(e, s.function):
                    raise Unsupported(f"the {what} call {s.function.name()} outside its map")
        self._Yall = Yall
        self._V = [_columns(s) for s in self.sites]
        self._JV = []
        for s, V in zip(self.sites, self._V):
            JV = ca.jacobian(ca.vec(V), w)
            if ca.depends_on(JV, w):
                raise Unsupported(
                    f"the inputs of {s.function.name()} are not linear in the NLP variables"
                )
            self._JV.append(JV)
        made: dict[int, tuple] = {}
        for s in self.sites:
            made.setdefault(id(s.function), _block_functions(s.function))
        #: how the block derivatives run: "virtual machine", "compiled", "compiled (k new)"
        self.how = "virtual machine"
        if compile:
            keys = list(made)
            built = compiled.libraries([f for k in keys for f in made[k][:2]])
            for i, k in enumerate(keys):
                made[k] = (*built.value[2 * i : 2 * i + 2], *made[k][2:])
            self.how = built.how
        self._blocks = [made[id(s.function)] for s in self.sites]

    def _back(self, exprs: list[ca.MX]) -> list[ca.MX]:
        """Expressions of the glue's output symbols as expressions of (w, p)."""
        return ca.graph_substitute(exprs, self._Y, [_stack(s) for s in self.sites])

    def _block_jacobians(self) -> list[ca.MX]:
        """Per site: d(outputs)/dw, the mapped block Jacobians times the input map."""
        out = []
        for s, V, JV, (jf, _, _, _) in zip(self.sites, self._V, self._JV, self._blocks):
            J = _block_diagonal(jf.map(s.n)(V), jf.sparsity_out(0), s.n)
            out.append(ca.mtimes(J, JV))
        return out

    def jac_g(self) -> ca.Function:
        """Function(x, p) -> (g, jac_g_x), nlpsol's signature."""
        w, Yall, g = self.w, self._Yall, self.g_glue
        J = ca.jacobian(g, w)
        Gy = ca.jacobian(g, Yall)
        start = 0
        for Y, DJ in zip(self._Y, self._block_jacobians()):
            size = Y.numel()
            J = J + ca.mtimes(Gy[:, start : start + size], DJ)
            start += size
        g_val, J = self._back([g, J])
        return ca.Function("block_jac_g", [w, self.p], [g_val, J], ["x", "p"], ["g", "jac_g_x"])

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
        start = 0
        for s, V, JV, (_, hf, _, ny), Y in zip(
            self.sites, self._V, self._JV, self._blocks, self._Y
        ):
            size = Y.numel()
            M = ca.reshape(mu[start : start + size], ny, s.n)
            start += size
            HB = _block_diagonal(hf.map(s.n)(V, M), hf.sparsity_out(0), s.n)
            H = H + ca.mtimes([JV.T, HB, JV])
        (H,) = self._back([ca.triu(H)])
        return ca.Function(
            "block_hess_lag",
            [w, self.p, lam_f, lam_g],
            [H],
            ["x", "p", "lam_f", "lam_g"],
            ["triu_hess_gamma_x_x"],
        )

    def options(self) -> dict:
        """nlpsol options that use these derivatives."""
        return {"jac_g": self.jac_g(), "hess_lag": self.hess_lag()}


def _stack(site: Site) -> ca.MX:
    """A site's outputs stacked as the glue's symbol of them (rows per output, a column per
    block)."""
    F, rows = site.function, []
    for j, o in enumerate(site.outs):
        r, c = F.size_out(j)
        if r * c:
            rows.append(ca.reshape(o, r * c, site.n))
    return ca.vertcat(*rows) if rows else ca.MX(0, site.n)


def _calls(expr: ca.MX, function: ca.Function) -> bool:
    """Whether `expr`'s graph still calls `function` (directly or mapped)."""
    g = ca.Function("probe", ca.symvar(expr), [expr])
    names = {g.instruction_MX(k).which_function().name()
             for k in range(g.n_instructions())
             if g.instruction_MX(k).is_call()} if g.n_instructions() else set()  # fmt: skip
    return any(function.name() in nm for nm in names)
