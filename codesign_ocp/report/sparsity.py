"""Sparsity of an NLP: constraint Jacobian and Lagrangian Hessian, by block, and structural rank.

The patterns come from CasADi's sparsity propagation on the MX graph (no numeric evaluation):
the Jacobian of g(w, p) and the Hessian of f + lam' g with respect to w. The structural-rank check
runs a Dulmage-Mendelsohn decomposition (`Sparsity.btf`) of the equality rows of the Jacobian
restricted to the free variables (those with lb < ub; IPOPT removes the others), and names the
constraint rows that are structurally dependent or constant and the free variables that nothing
uses.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import casadi as ca
import numpy as np

if TYPE_CHECKING:
    from ..naming import IndexTable
    from ..nlp import TranscribedNLP

#: how many names the report lists for each finding
MAX_NAMES = 20
#: variable groups that couple to every interval by construction (left out of the bandwidth)
STATIC_GROUPS = ("design", "final_time")


@dataclass
class Pattern:
    """A sparsity pattern as coordinate arrays."""

    shape: tuple[int, int]
    rows: np.ndarray
    cols: np.ndarray

    @classmethod
    def of(cls, sp: ca.Sparsity) -> Pattern:
        """The pattern of a CasADi sparsity."""
        colind = np.asarray(sp.colind(), dtype=np.int64)
        cols = np.repeat(np.arange(sp.size2(), dtype=np.int64), np.diff(colind))
        return cls((sp.size1(), sp.size2()), np.asarray(sp.row(), dtype=np.int64), cols)

    @property
    def nnz(self) -> int:
        """Number of nonzeros."""
        return int(self.rows.size)

    @property
    def density(self) -> float:
        """Nonzeros over entries."""
        cells = self.shape[0] * self.shape[1]
        return self.nnz / cells if cells else 0.0

    def bandwidth(
        self, keep_rows: np.ndarray | None = None, keep_cols: np.ndarray | None = None
    ) -> tuple[int, int]:
        """(lower, upper): the largest row - col and col - row offsets of the kept entries."""
        sel = np.ones(self.nnz, bool)
        if keep_rows is not None:
            sel &= keep_rows[self.rows]
        if keep_cols is not None:
            sel &= keep_cols[self.cols]
        d = self.rows[sel] - self.cols[sel]
        if not d.size:
            return 0, 0
        return max(int(d.max()), 0), max(int(-d.min()), 0)


def jacobian_pattern(nlp: TranscribedNLP) -> ca.Sparsity:
    """Sparsity of dg/dw."""
    return nlp.g_function().sparsity_jac(0, 0)


def hessian_pattern(nlp: TranscribedNLP) -> ca.Sparsity:
    """Sparsity of the Hessian of the Lagrangian f + lam' g with respect to w (full, symmetric)."""
    lam = ca.MX.sym("lam", nlp.g.numel())
    lagrangian = nlp.f_obj + (ca.dot(lam, nlp.g) if nlp.g.numel() else 0)
    return ca.hessian(lagrangian, nlp.w)[0].sparsity()


def lower_nnz(h: Pattern) -> int:
    """Entries on and below the diagonal (what IPOPT counts for the Hessian)."""
    return int(np.count_nonzero(h.rows >= h.cols))


def nlp_counts(
    nlp: TranscribedNLP, jac: Pattern | None = None, hess: Pattern | None = None
) -> dict[str, int]:
    """Sizes and nonzeros as in summary.json: n_variables, n_constraints, nnz_jacobian, nnz_hessian.

    nnz_hessian counts the lower triangle, as IPOPT's log does. Without patterns given, the
    counts of the IPOPT set-up that solved `nlp` where there is one (`nlp.ipopt_nonzeros`).
    """
    if jac is None and hess is None and nlp.ipopt_nonzeros is not None:
        nj, nh = nlp.ipopt_nonzeros
        return {**nlp.sizes(), "nnz_jacobian": nj, "nnz_hessian": nh}
    jac = jac or Pattern.of(jacobian_pattern(nlp))
    hess = hess or Pattern.of(hessian_pattern(nlp))
    return {**nlp.sizes(), "nnz_jacobian": jac.nnz, "nnz_hessian": lower_nnz(hess)}


# ---- blocks ------------------------------------------------------------------------------------
def block_ids(table: IndexTable, n: int) -> tuple[list[str], np.ndarray]:
    """Block names (merged by name, in order) and the block number of each of the n entries."""
    names = table.block_names()
    number = {name: k for k, name in enumerate(names)}
    ids = np.zeros(n, dtype=np.int64)
    for name, a, b in table.blocks:
        ids[a:b] = number[name]
    return names, ids


def block_table(
    p: Pattern,
    row_names: list[str],
    row_ids: np.ndarray,
    col_names: list[str],
    col_ids: np.ndarray,
    lower_only: bool = False,
) -> list[dict]:
    """nnz and density of every (column block, row block) pair that holds entries.

    The pair is named `column block × row block` (for the Jacobian: variables × constraints).
    lower_only keeps one of the two mirror pairs of a symmetric pattern (row block >= column
    block).
    """
    nr, nc = len(row_names), len(col_names)
    counts = np.bincount(row_ids[p.rows] * nc + col_ids[p.cols], minlength=nr * nc)
    counts = counts.reshape(nr, nc)
    rsize = np.bincount(row_ids, minlength=nr)
    csize = np.bincount(col_ids, minlength=nc)
    out = []
    for j in range(nc):
        for i in range(nr):
            if counts[i, j] == 0 or (lower_only and i < j):
                continue
            out.append(
                {
                    "block": f"{col_names[j]} × {row_names[i]}",
                    "columns": col_names[j],
                    "rows": row_names[i],
                    "n_rows": int(rsize[i]),
                    "n_cols": int(csize[j]),
                    "nnz": int(counts[i, j]),
                    "density": float(counts[i, j] / (rsize[i] * csize[j])),
                }
            )
    return out


# ---- structural rank -------------------------------------------------------------------------
def structural_check(
    jac: Pattern, grad_cols: np.ndarray, free: np.ndarray, equality: np.ndarray
) -> dict:
    """Structural rank of the equality rows of the Jacobian over the free columns.

    Inequality rows are left out of the rank: IPOPT gives each a slack, so they never make the
    system singular. Returns indices: `dependent_rows` (equality rows in the overdetermined part
    of the Dulmage-Mendelsohn decomposition: more rows than the columns they share, so no
    full-rank matching exists), `empty_rows` (rows of either kind without a free variable),
    `unused_variables` (free, in no constraint and not in the objective).
    """
    m, n = jac.shape
    eq_rows = np.nonzero(equality)[0]
    new_row = np.cumsum(equality) - 1
    new_col = np.cumsum(free) - 1
    keep = free[jac.cols]
    row_count = np.bincount(jac.rows[keep], minlength=m)
    keep &= equality[jac.rows]
    n_free, n_eq = int(free.sum()), int(eq_rows.size)
    if n_eq and n_free:
        sp = ca.Sparsity.triplet(
            n_eq, n_free, new_row[jac.rows[keep]].tolist(), new_col[jac.cols[keep]].tolist()
        )
        _, rowperm, _, _, _, crb, ccb = sp.btf()
        dependent = np.sort(eq_rows[np.asarray(rowperm[crb[0] : crb[2]], dtype=np.int64)])
        rank = int(ccb[3])
    else:
        dependent, rank = eq_rows, 0
    used = np.zeros(n, bool)
    used[jac.cols] = True
    used[grad_cols] = True
    return {
        "rank": rank,
        "n_free": n_free,
        "n_equality": n_eq,
        "dependent_rows": dependent,
        "empty_rows": np.nonzero(row_count == 0)[0],
        "unused_variables": np.nonzero(free & ~used)[0],
    }


# ---- the report --------------------------------------------------------------------------------
@dataclass
class SparsityReport:
    """Everything `codesign sparsity` writes, computed once from a TranscribedNLP."""

    problem: str
    jacobian: Pattern
    hessian: Pattern
    variables: IndexTable
    constraints: IndexTable
    equality: np.ndarray
    structure: dict
    var_blocks: tuple[list[str], np.ndarray] = field(repr=False)
    con_blocks: tuple[list[str], np.ndarray] = field(repr=False)

    @classmethod
    def from_nlp(cls, nlp: TranscribedNLP) -> SparsityReport:
        """The report of an NLP (Jacobian, Hessian, structure)."""
        jac = Pattern.of(jacobian_pattern(nlp))
        hess = Pattern.of(hessian_pattern(nlp))
        grad = Pattern.of(ca.jacobian_sparsity(nlp.f_obj, nlp.w))
        free = np.asarray(nlp.lbw < nlp.ubw)
        equality = np.asarray(nlp.lbg == nlp.ubg)
        m, n = jac.shape
        return cls(
            nlp.problem.name,
            jac,
            hess,
            nlp.variables,
            nlp.constraints,
            equality,
            structural_check(jac, grad.cols, free, equality),
            block_ids(nlp.variables, n),
            block_ids(nlp.constraints, m),
        )

    @property
    def counts(self) -> dict[str, int]:
        """Sizes and nonzero counts."""
        m, n = self.jacobian.shape
        return {
            "n_variables": n,
            "n_constraints": m,
            "nnz_jacobian": self.jacobian.nnz,
            "nnz_hessian": lower_nnz(self.hessian),
        }

    def _static_cols(self) -> np.ndarray:
        names, ids = self.var_blocks
        static = np.array([nm.split(".")[0] in STATIC_GROUPS for nm in names], bool)
        return ~static[ids] if len(names) else np.ones(0, bool)

    def _named(self, table: IndexTable, idx: np.ndarray, eq: bool = False) -> list[dict]:
        out = []
        for i in idx[:MAX_NAMES]:
            item = {"index": int(i), "name": table.name(int(i))}
            if eq:
                item["type"] = "equality" if self.equality[i] else "inequality"
            out.append(item)
        return out

    def to_dict(self) -> dict:
        """sparsity.json's content."""
        jac, hess, st = self.jacobian, self.hessian, self.structure
        m, n = jac.shape
        moving = self._static_cols()
        jl, ju = jac.bandwidth()
        jl2, ju2 = jac.bandwidth(keep_cols=moving)
        hb = max(hess.bandwidth())
        hb2 = max(hess.bandwidth(keep_rows=moving, keep_cols=moving))
        vn, vi = self.var_blocks
        cn, ci = self.con_blocks
        return {
            "problem": self.problem,
            "sizes": {
                **self.counts,
                "n_free_variables": st["n_free"],
                "n_equality": int(self.equality.sum()),
                "n_inequality": int(m - self.equality.sum()),
            },
            "jacobian": {
                "shape": [m, n],
                "nnz": jac.nnz,
                "density": jac.density,
                "bandwidth_lower": jl,
                "bandwidth_upper": ju,
                "bandwidth_lower_trajectory": jl2,
                "bandwidth_upper_trajectory": ju2,
            },
            "hessian": {
                "shape": [n, n],
                "nnz": hess.nnz,
                "nnz_lower": lower_nnz(hess),
                "density": hess.density,
                "bandwidth": hb,
                "bandwidth_trajectory": hb2,
            },
            "blocks": {
                "variables": vn,
                "constraints": cn,
                "jacobian": block_table(jac, cn, ci, vn, vi),
                "hessian": block_table(hess, vn, vi, vn, vi, lower_only=True),
            },
            "structure": {
                "structural_rank": st["rank"],
                "n_rows": st["n_equality"],
                "full_row_rank": st["rank"] == st["n_equality"],
                "n_dependent_rows": int(st["dependent_rows"].size),
                "dependent_rows": self._named(self.constraints, st["dependent_rows"], eq=True),
                "n_empty_rows": int(st["empty_rows"].size),
                "empty_rows": self._named(self.constraints, st["empty_rows"], eq=True),
                "n_unused_variables": int(st["unused_variables"].size),
                "unused_variables": self._named(self.variables, st["unused_variables"]),
            },
        }

    def to_markdown(self, d: dict | None = None) -> str:
        """sparsity.md's content."""
        d = d or self.to_dict()
        s, j, h, st = d["sizes"], d["jacobian"], d["hessian"], d["structure"]
        lines = [
            f"# Sparsity of {d['problem']}",
            "",
            f"- variables: {s['n_variables']} ({s['n_free_variables']} free; the others are "
            "fixed by their bounds)",
            f"- constraints: {s['n_constraints']} ({s['n_equality']} equality, "
            f"{s['n_inequality']} inequality)",
            "",
            "## Constraint Jacobian",
            "",
            f"{j['shape'][0]} × {j['shape'][1]}, nnz {j['nnz']}, density {j['density']:.3g}; "
            f"bandwidth lower {j['bandwidth_lower']}, upper {j['bandwidth_upper']} "
            f"(without design and final-time columns: lower {j['bandwidth_lower_trajectory']}, "
            f"upper {j['bandwidth_upper_trajectory']}).",
            "",
            "## Lagrangian Hessian",
            "",
            f"{h['shape'][0]} × {h['shape'][1]}, nnz {h['nnz']} ({h['nnz_lower']} on and below "
            f"the diagonal), density {h['density']:.3g}; bandwidth {h['bandwidth']} (without "
            f"design and final-time variables: {h['bandwidth_trajectory']}).",
            "",
            "## Structural rank",
            "",
            f"Structural rank {st['structural_rank']} of the {st['n_rows']} equality rows over "
            f"the {s['n_free_variables']} free variables: "
            + ("full row rank." if st["full_row_rank"] else "**rank deficient**.")
            + " (Inequality rows get slack variables in IPOPT and cannot make it singular.)",
            "",
        ]
        for key, title in (
            ("dependent_rows", "Structurally dependent rows"),
            ("empty_rows", "Rows without a free variable (constant rows)"),
            ("unused_variables", "Free variables used nowhere"),
        ):
            count = st[f"n_{key}"]
            lines.append(f"- {title}: {count or 'none'}")
            for item in st[key]:
                kind = f" ({item['type']})" if "type" in item else ""
                lines.append(f"  - {item['name']}{kind}")
            if count > len(st[key]):
                lines.append(f"  - ... and {count - len(st[key])} more")
        for key, title in (
            ("jacobian", "Jacobian by block (variables × constraints)"),
            ("hessian", "Hessian by block (variables × variables)"),
        ):
            lines += [
                "",
                f"## {title}",
                "",
                "| block | rows | columns | nnz | density |",
                "|---|---:|---:|---:|---:|",
            ]
            lines += [
                f"| {b['block']} | {b['n_rows']} | {b['n_cols']} | {b['nnz']} | "
                f"{b['density']:.3g} |"
                for b in d["blocks"][key]
            ]
        lines += ["", "![Jacobian](jacobian.png)", "", "![Hessian](hessian.png)", ""]
        return "\n".join(lines)
