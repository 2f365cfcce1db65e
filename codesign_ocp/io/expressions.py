"""Expression strings from problem files to CasADi SX, by a whitelist walk of Python's `ast`.

Nothing is ever run by `eval`, `exec` or `compile`: the string is parsed in "eval" mode and each
node is translated only if its type is on the whitelist (numbers, declared names, arithmetic,
comparisons, `and`/`or`/`not` and calls of a fixed set of functions). Anything else raises
`InputError` naming the offending construct. `^` is read as a power, like `**`.
"""

from __future__ import annotations

import ast
import difflib
import math
import sys
from collections.abc import Callable, Iterator, Mapping
from contextlib import contextmanager

import casadi as ca

from ..errors import InputError

MAX_LENGTH = 10_000
#: at most this much of an expression is quoted in an error message
SHOWN = 60


@contextmanager
def _recursion_room(n: int) -> Iterator[None]:
    """Python builds the tree of `a - b - c ...` recursively, one level per operator, within the
    interpreter's recursion limit (1000): room for an expression of n characters (at most
    MAX_LENGTH, so the depth stays bounded)."""
    old = sys.getrecursionlimit()
    sys.setrecursionlimit(max(old, old + n))
    try:
        yield
    finally:
        sys.setrecursionlimit(old)


def shorten(text: str, n: int = SHOWN) -> str:
    """`text` cut to n characters, with an ellipsis where it was cut."""
    return text if len(text) <= n else text[: n - 3] + "..."


#: allowed functions: name -> (casadi function, number of arguments, or None for two or more)
FUNCTIONS: dict[str, tuple[Callable[..., ca.SX], int | None]] = {
    "sin": (ca.sin, 1),
    "cos": (ca.cos, 1),
    "tan": (ca.tan, 1),
    "exp": (ca.exp, 1),
    "log": (ca.log, 1),
    "sqrt": (ca.sqrt, 1),
    "tanh": (ca.tanh, 1),
    "atan2": (ca.atan2, 2),
    "abs": (ca.fabs, 1),
    "min": (ca.fmin, None),
    "max": (ca.fmax, None),
    "if_else": (ca.if_else, 3),
}
CONSTANTS: dict[str, float] = {"pi": math.pi}
#: functions of a state name that give its value at an end of the horizon (boundary terms)
ENDPOINT_FUNCTIONS = ("initial", "final")
#: names a problem file may not declare
RESERVED = frozenset(FUNCTIONS) | frozenset(CONSTANTS) | frozenset(ENDPOINT_FUNCTIONS) | {"t", "tf"}

_BINARY = {
    ast.Add: lambda a, b: a + b,
    ast.Sub: lambda a, b: a - b,
    ast.Mult: lambda a, b: a * b,
    ast.Div: lambda a, b: a / b,
    ast.Pow: lambda a, b: a**b,
}
_COMPARE = {
    ast.Lt: ca.lt,
    ast.LtE: ca.le,
    ast.Gt: ca.gt,
    ast.GtE: ca.ge,
    ast.Eq: ca.eq,
    ast.NotEq: ca.ne,
}
_OPERATOR_NAMES = {
    ast.FloorDiv: "//",
    ast.Mod: "%",
    ast.MatMult: "@",
    ast.BitAnd: "&",
    ast.BitOr: "|",
    ast.BitXor: "^",
    ast.LShift: "<<",
    ast.RShift: ">>",
    ast.Invert: "~",
    ast.Is: "is",
    ast.IsNot: "is not",
    ast.In: "in",
    ast.NotIn: "not in",
}
_CONSTRUCTS = {
    ast.Attribute: "attribute access",
    ast.Subscript: "subscript",
    ast.Lambda: "lambda",
    ast.ListComp: "comprehension",
    ast.SetComp: "comprehension",
    ast.DictComp: "comprehension",
    ast.GeneratorExp: "generator expression",
    ast.IfExp: "conditional expression (write if_else(cond, a, b))",
    ast.List: "list",
    ast.Tuple: "tuple",
    ast.Set: "set",
    ast.Dict: "dictionary",
    ast.Starred: "starred argument",
    ast.NamedExpr: "assignment expression (:=)",
    ast.JoinedStr: "string",
    ast.Await: "await",
    ast.Yield: "yield",
    ast.YieldFrom: "yield",
    ast.Slice: "slice",
}

Value = ca.SX | float | int
EndpointFn = Callable[[str], ca.SX]


def did_you_mean(name: str, candidates: object) -> str:
    """' ; did you mean 'x'?' for the closest candidate, or '' when none is close."""
    close = difflib.get_close_matches(str(name), [str(c) for c in candidates], n=1, cutoff=0.6)
    return f"; did you mean {close[0]!r}?" if close else ""


class _Translator:
    """Walks a parsed expression, translating whitelisted nodes to SX."""

    def __init__(
        self,
        text: str,
        shown: str,
        names: Mapping[str, Value],
        endpoints: Mapping[str, EndpointFn],
        unavailable: Mapping[str, str],
        states: tuple[str, ...],
    ) -> None:
        self.text, self.shown, self.names, self.endpoints = text, shown, names, endpoints
        self.unavailable, self.states = unavailable, states

    def fail(self, message: str) -> InputError:
        return InputError(f"in {shorten(self.shown)!r}: {message}")

    def source(self, node: ast.AST) -> str:
        seg = ast.get_source_segment(self.text, node) or "?"
        return seg if len(seg) <= 40 else seg[:37] + "..."

    def snippet(self, node: ast.AST) -> str:
        seg = ast.get_source_segment(self.text, node)
        return f": {seg!r}" if seg and len(seg) <= 60 and seg != self.text else ""

    def visit(self, node: ast.AST) -> ca.SX:
        if isinstance(node, ast.Constant):
            return self.constant(node)
        if isinstance(node, ast.Name):
            return self.name(node.id)
        if isinstance(node, ast.UnaryOp):
            return self.unary(node)
        if isinstance(node, ast.BinOp):
            return self.binary(node)
        if isinstance(node, ast.Compare):
            return self.compare(node)
        if isinstance(node, ast.BoolOp):
            fn = ca.logic_and if isinstance(node.op, ast.And) else ca.logic_or
            out = self.visit(node.values[0])
            for v in node.values[1:]:
                out = fn(out, self.visit(v))
            return out
        if isinstance(node, ast.Call):
            return self.call(node)
        what = _CONSTRUCTS.get(type(node), type(node).__name__)
        raise self.fail(f"{what} is not allowed{self.snippet(node)}")

    def binary(self, node: ast.BinOp) -> ca.SX:
        """A chain a + b - c ... (left-nested in the tree) folded in a loop, not by recursion:
        a flat sum of thousands of terms is not deeply nested."""
        chain = []
        while isinstance(node, ast.BinOp):
            chain.append(node)
            node = node.left
        out = self.visit(node)
        for link in reversed(chain):
            op = _BINARY.get(type(link.op))
            if op is None:
                raise self.fail(
                    f"operator {_OPERATOR_NAMES.get(type(link.op), '?')!r} is not "
                    "allowed (use + - * / ** ^)"
                )
            out = op(out, self.visit(link.right))
            if out.is_constant() and not math.isfinite(float(ca.evalf(out))):
                raise self.fail(f"{self.source(link)} is not finite")
        return out

    def constant(self, node: ast.Constant) -> ca.SX:
        v = node.value
        if isinstance(v, bool) or v is None:
            raise self.fail(f"{v!r} is not allowed (write 1 or 0)")
        if isinstance(v, str | bytes):
            raise self.fail(f"strings are not allowed{self.snippet(node)}")
        if not isinstance(v, int | float):
            raise self.fail(f"{self.source(node)} is not a real number")
        try:
            f = float(v)
        except OverflowError:
            raise self.fail(f"the number {self.source(node)} is too large") from None
        if not math.isfinite(f):
            raise self.fail(f"the number {self.source(node)} is not finite")
        return ca.SX(f)

    def name(self, name: str) -> ca.SX:
        if name.startswith("_"):
            raise self.fail(f"names starting with an underscore are not allowed ({name!r})")
        if name in self.names:
            v = self.names[name]
            return v if isinstance(v, ca.SX) else ca.SX(float(v))
        if name in CONSTANTS:
            return ca.SX(CONSTANTS[name])
        if name in self.unavailable:
            raise self.fail(f"{name!r} {self.unavailable[name]}")
        if name in FUNCTIONS or name in self.endpoints:
            raise self.fail(f"{name!r} is a function: call it, e.g. {name}(...)")
        known = [*self.names, *CONSTANTS, *self.unavailable]
        raise self.fail(f"unknown name {shorten(name, 40)!r}{did_you_mean(name, known)}")

    def unary(self, node: ast.UnaryOp) -> ca.SX:
        v = self.visit(node.operand)
        if isinstance(node.op, ast.USub):
            return -v
        if isinstance(node.op, ast.UAdd):
            return v
        if isinstance(node.op, ast.Not):
            return ca.logic_not(v)
        raise self.fail("operator '~' is not allowed")

    def compare(self, node: ast.Compare) -> ca.SX:
        left = self.visit(node.left)
        out = None
        for op, right_node in zip(node.ops, node.comparators, strict=True):
            fn = _COMPARE.get(type(op))
            if fn is None:
                raise self.fail(
                    f"comparison {_OPERATOR_NAMES.get(type(op), '?')!r} is not "
                    "allowed (use < <= > >= == !=)"
                )
            right = self.visit(right_node)
            term = fn(left, right)
            out = term if out is None else ca.logic_and(out, term)
            left = right
        return out

    def call(self, node: ast.Call) -> ca.SX:
        if not isinstance(node.func, ast.Name):
            what = _CONSTRUCTS.get(type(node.func), "calling an expression")
            raise self.fail(
                f"{what} is not allowed{self.snippet(node.func)} (only the "
                "allowed functions may be called, by name)"
            )
        fname = node.func.id
        if node.keywords:
            raise self.fail(f"keyword arguments are not allowed (in the call of {fname!r})")
        if any(isinstance(a, ast.Starred) for a in node.args):
            raise self.fail(f"starred arguments are not allowed (in the call of {fname!r})")
        if fname in self.endpoints:
            return self.endpoint(fname, node)
        if fname not in FUNCTIONS:
            if fname in self.names or fname in CONSTANTS:
                raise self.fail(f"{fname!r} is not a function")
            if fname in self.unavailable:
                raise self.fail(f"{fname!r} {self.unavailable[fname]}")
            allowed = ", ".join(FUNCTIONS)
            raise self.fail(
                f"function {fname!r} is not allowed"
                f"{did_you_mean(fname, [*FUNCTIONS, *self.endpoints])} "
                f"(allowed: {allowed})"
            )
        fn, arity = FUNCTIONS[fname]
        n = len(node.args)
        if arity is None and n < 2:
            raise self.fail(f"{fname}() takes two or more arguments, got {n}")
        if arity is not None and n != arity:
            raise self.fail(f"{fname}() takes {arity} argument{'s' * (arity > 1)}, got {n}")
        args = [self.visit(a) for a in node.args]
        out = args[0]
        if arity is None:
            for a in args[1:]:
                out = fn(out, a)
            return out
        return fn(*args)

    def endpoint(self, fname: str, node: ast.Call) -> ca.SX:
        if len(node.args) != 1 or not isinstance(node.args[0], ast.Name):
            raise self.fail(f"{fname}() takes the name of one state, e.g. {fname}(x)")
        state = node.args[0].id
        if state not in self.states:
            raise self.fail(
                f"{fname}({state}): {state!r} is not a state{did_you_mean(state, self.states)}"
            )
        return self.endpoints[fname](state)


def parse_expression(
    text: str | float | int,
    names: Mapping[str, Value],
    *,
    endpoints: Mapping[str, EndpointFn] | None = None,
    states: tuple[str, ...] = (),
    unavailable: Mapping[str, str] | None = None,
) -> ca.SX:
    """The scalar SX of an expression string over `names` (name -> SX symbol or number).

    `endpoints` maps `initial` / `final` to functions of a state name (one of `states`) for
    boundary terms. `unavailable` maps names that exist but may not be used here to the reason,
    which the error then gives. Raises InputError (without file or line) on any fault.
    """
    if isinstance(text, bool):
        raise InputError(f"expected an expression, got {text!r}")
    if isinstance(text, int | float):
        text = repr(float(text)) if isinstance(text, float) else str(text)
    if not isinstance(text, str):
        raise InputError(f"expected an expression string, got {type(text).__name__}")
    if not text.strip():
        raise InputError("empty expression")
    if len(text) > MAX_LENGTH:
        raise InputError(f"expression longer than {MAX_LENGTH} characters")
    source = text.replace("^", "**")
    try:
        with _recursion_room(len(source)):
            tree = ast.parse(source.strip(), mode="eval")
    except SyntaxError as e:
        stripped = text.strip()
        if e.offset and len(stripped) > SHOWN:
            near = stripped[max(0, e.offset - 1 - SHOWN // 2) : e.offset - 1 + SHOWN // 2]
            raise InputError(
                f"in {shorten(stripped)!r} ({len(stripped)} characters): invalid syntax at "
                f"column {e.offset}, near {near!r}"
            ) from None
        detail = f" at column {e.offset}" if e.offset else ""
        raise InputError(f"in {shorten(stripped)!r}: invalid syntax{detail}") from None
    except (RecursionError, MemoryError, ValueError):
        raise InputError(f"in {shorten(text.strip())!r}: expression too deeply nested") from None
    tr = _Translator(
        source.strip(),
        text.strip(),
        names,
        dict(endpoints or {}),
        dict(unavailable or {}),
        tuple(states),
    )
    try:
        out = tr.visit(tree.body)
    except RecursionError:
        raise InputError("expression too deeply nested") from None
    if not isinstance(out, ca.SX) or out.numel() != 1:
        raise InputError(f"in {shorten(text.strip())!r}: expected a scalar expression")
    return out


def evaluate_constant(text: str | float | int, numbers: Mapping[str, float]) -> float:
    """The number given by a constant expression over named numbers (and `pi`)."""
    e = parse_expression(text, numbers)
    if not e.is_constant():
        raise InputError(f"in {shorten(str(text).strip())!r}: not a constant")
    v = float(ca.evalf(e))
    if not math.isfinite(v):
        raise InputError(f"{shorten(str(text).strip())!r} evaluates to {v}, not a finite number")
    return v


def free_symbols(expr: ca.SX) -> list[str]:
    """Names of the symbols an expression depends on."""
    return [s.name() for s in ca.symvar(expr)]
