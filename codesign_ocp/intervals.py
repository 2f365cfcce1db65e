"""Enclosures of an SX Function's outputs over a box of its inputs, by interval arithmetic.

A lifted NLP copies derived quantities into NLP variables (`TranscribedNLP._design_copies`);
unbounded, a copy can take values the quantity never takes for designs inside their bounds,
and a model that divides by it (the suspension's damper limit 1/a4) then has a singularity
there that the unlifted NLP never meets. The enclosure bounds the copies. It is conservative:
an operation it does not know, or a division by an interval holding zero, gives (-inf, inf).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import casadi as ca
import numpy as np

Interval = tuple[float, float]
INF = math.inf
WHOLE: Interval = (-INF, INF)


def _mul(a: Interval, b: Interval) -> Interval:
    """Product, with 0 * inf = 0 (a factor that is exactly zero stays zero)."""
    p = [0.0 if x == 0.0 or y == 0.0 else x * y for x in a for y in b]
    return min(p), max(p)


def _inv(a: Interval) -> Interval:
    if a[0] > 0.0 or a[1] < 0.0:
        return 1.0 / a[1], 1.0 / a[0]
    return WHOLE


def _sq(a: Interval) -> Interval:
    lo, hi = a
    if lo >= 0.0:
        return lo * lo, hi * hi
    if hi <= 0.0:
        return hi * hi, lo * lo
    return 0.0, max(lo * lo, hi * hi)


def _abs(a: Interval) -> Interval:
    if a[0] >= 0.0:
        return a
    if a[1] <= 0.0:
        return -a[1], -a[0]
    return 0.0, max(-a[0], a[1])


def _monotone(f: Callable[[float], float], lo_domain: float = -INF) -> Callable:
    """An increasing function on [lo_domain, inf) (its value outside does not exist)."""

    def g(a: Interval) -> Interval:
        lo, hi = max(a[0], lo_domain), a[1]
        if hi < lo_domain:
            return WHOLE
        return f(lo), f(hi)

    return g


def _safe(f: Callable[[float], float], at_inf: float) -> Callable[[float], float]:
    def g(x: float) -> float:
        if math.isinf(x):
            return at_inf if x > 0 else f(x)
        try:
            return f(x)
        except OverflowError:
            return INF

    return g


def _log(x: float) -> float:
    return -INF if x <= 0.0 else (INF if math.isinf(x) else math.log(x))


def _power(a: Interval, e: Interval) -> Interval:
    """a ** e; a constant exponent exactly, else exp(e log a) for a > 0."""
    if e[0] != e[1]:
        if a[0] <= 0.0:
            return WHOLE
        return _exp(_mul(e, (_log(a[0]), _log(a[1]))))
    n = e[0]
    if n == 0.0:
        return 1.0, 1.0
    if n < 0.0:
        return _inv(_power(a, (-n, -n)))
    if n == int(n):
        if int(n) % 2 == 0:
            lo, hi = _sq(a)
            return _pow(lo, n / 2), _pow(hi, n / 2)
        return _pow(a[0], n), _pow(a[1], n)
    if a[1] < 0.0:  # not real
        return WHOLE
    return _pow(max(a[0], 0.0), n), _pow(a[1], n)


def _pow(x: float, n: float) -> float:
    """x ** n for n > 0, inf when it overflows."""
    if math.isinf(x):
        return x if x > 0 or int(n) % 2 else INF
    try:
        return math.copysign(abs(x) ** n, x) if x < 0 else x**n
    except OverflowError:
        return INF if x > 0 or int(n) % 2 == 0 else -INF


_LOGICAL = (ca.OP_LT, ca.OP_LE, ca.OP_EQ, ca.OP_NE, ca.OP_AND, ca.OP_OR)
_exp = _monotone(_safe(math.exp, INF))
_UNARY: dict[int, Callable[[Interval], Interval]] = {
    ca.OP_ASSIGN: lambda a: a,
    ca.OP_NEG: lambda a: (-a[1], -a[0]),
    ca.OP_TWICE: lambda a: (2.0 * a[0], 2.0 * a[1]),
    ca.OP_SQ: _sq,
    ca.OP_INV: _inv,
    ca.OP_SQRT: _monotone(_safe(math.sqrt, INF), 0.0),
    ca.OP_EXP: _exp,
    ca.OP_LOG: _monotone(_log, 0.0),
    ca.OP_FABS: _abs,
    ca.OP_TANH: _monotone(_safe(math.tanh, 1.0)),
    ca.OP_ATAN: _monotone(_safe(math.atan, math.pi / 2)),
    ca.OP_ASINH: _monotone(_safe(math.asinh, INF)),
    ca.OP_ERF: _monotone(_safe(math.erf, 1.0)),
    ca.OP_NOT: lambda a: (0.0, 1.0),
    ca.OP_SIN: lambda a: (-1.0, 1.0),
    ca.OP_COS: lambda a: (-1.0, 1.0),
}
_BINARY: dict[int, Callable[[Interval, Interval], Interval]] = {
    **{op: lambda a, b: (0.0, 1.0) for op in _LOGICAL},
    ca.OP_ADD: lambda a, b: (a[0] + b[0], a[1] + b[1]),
    ca.OP_SUB: lambda a, b: (a[0] - b[1], a[1] - b[0]),
    ca.OP_MUL: _mul,
    ca.OP_DIV: lambda a, b: _mul(a, _inv(b)),
    ca.OP_POW: _power,
    ca.OP_CONSTPOW: _power,
    ca.OP_IF_ELSE_ZERO: lambda c, a: (
        (0.0, 0.0) if c == (0.0, 0.0) else (min(a[0], 0.0), max(a[1], 0.0))
    ),
    ca.OP_FMIN: lambda a, b: (min(a[0], b[0]), min(a[1], b[1])),
    ca.OP_FMAX: lambda a, b: (max(a[0], b[0]), max(a[1], b[1])),
}


def output_ranges(
    f: ca.Function, lower: Sequence[np.ndarray], upper: Sequence[np.ndarray]
) -> tuple[np.ndarray, np.ndarray]:
    """Lower and upper bounds of every nonzero of f's outputs (stacked) when each input nonzero
    lies in [lower[i][k], upper[i][k]] (infinite allowed). f must be an SX Function."""
    if not f.is_a("SXFunction"):
        raise TypeError(f"{f.name()}: interval enclosures need an SX Function")
    offsets = np.concatenate([[0], np.cumsum([f.nnz_out(i) for i in range(f.n_out())])])
    lo, hi = np.full(int(offsets[-1]), -INF), np.full(int(offsets[-1]), INF)
    work: dict[int, Interval] = {}
    for k in range(f.n_instructions()):
        op, ins, outs = f.instruction_id(k), f.instruction_input(k), f.instruction_output(k)
        if op == ca.OP_CONST:
            c = float(f.instruction_constant(k))
            work[outs[0]] = (c, c)
        elif op == ca.OP_INPUT:
            i, nz = ins
            work[outs[0]] = (float(lower[i][nz]), float(upper[i][nz]))
        elif op == ca.OP_OUTPUT:
            i, nz = outs
            lo[offsets[i] + nz], hi[offsets[i] + nz] = work[ins[0]]
        else:
            args = [work[j] for j in ins]
            rule = {1: _UNARY, 2: _BINARY}.get(len(args), {}).get(op)
            r = rule(*args) if rule is not None and len(outs) == 1 else WHOLE
            for j in outs:  # a call node (an interpolant, say) may have several outputs
                work[j] = WHOLE if math.isnan(r[0]) or math.isnan(r[1]) else r
    return lo, hi
