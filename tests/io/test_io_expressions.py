"""The whitelist expression parser: what it accepts, what it evaluates to, what it refuses."""

import math

import casadi as ca
import pytest

from codesign_ocp.errors import InputError
from codesign_ocp.io.expressions import evaluate_constant, parse_expression

x, u = ca.SX.sym("x"), ca.SX.sym("u")
NAMES = {"x": x, "u": u, "g": 9.81}


def value(text, xv=0.7, uv=-1.3, **kw):
    e = parse_expression(text, NAMES, **kw)
    return float(ca.Function("f", [x, u], [e])(xv, uv))


@pytest.mark.parametrize(
    "text,expected",
    [
        ("x + u", 0.7 - 1.3),
        ("x - u * 2 / 4", 0.7 + 1.3 / 2),
        ("x^2", 0.49),
        ("x**2", 0.49),
        ("-x^2", -0.49),  # ^ binds like **: -(x^2)
        ("2 + x^2", 2.49),
        ("-(u)", 1.3),
        ("+x", 0.7),
        ("g*x", 9.81 * 0.7),
        ("sin(x) + cos(u) + tan(x)", math.sin(0.7) + math.cos(-1.3) + math.tan(0.7)),
        ("exp(x) * log(2) / sqrt(4)", math.exp(0.7) * math.log(2) / 2),
        ("tanh(u) + atan2(x, u)", math.tanh(-1.3) + math.atan2(0.7, -1.3)),
        ("abs(u)", 1.3),
        ("min(x, u, 0)", -1.3),
        ("max(x, u)", 0.7),
        ("if_else(x > 0, 1, 2)", 1.0),
        ("if_else(u >= 0, 1, 2)", 2.0),
        ("x < u", 0.0),
        ("x <= 0.7", 1.0),
        ("x == 0.7", 1.0),
        ("x != 0.7", 0.0),
        ("0 < x < 1", 1.0),
        ("0 < x < 0.5", 0.0),
        ("x > 0 and u > 0", 0.0),
        ("x > 0 or u > 0", 1.0),
        ("not u > 0", 1.0),
        ("2*pi", 2 * math.pi),
        ("1e-3 * x", 0.7e-3),
        (3, 3.0),
        (2.5, 2.5),
        ("+".join(["x"] * 1000), 700.0),  # a flat sum is not deeply nested
        ("-".join(["u"] * 3000), -1.3 + 2999 * 1.3),
        ("*".join(["1"] * 2000) + "*x", 0.7),
    ],
)
def test_accepted(text, expected):
    assert value(text) == pytest.approx(expected)


@pytest.mark.parametrize(
    "text,fragment",
    [
        ("__import__('os')", "function '__import__' is not allowed"),
        ("__import__('os').system('ls')", "attribute access is not allowed"),
        ("x.__class__", "attribute access is not allowed"),
        ("x[0]", "subscript is not allowed"),
        ("lambda: 1", "lambda is not allowed"),
        ("(lambda: 1)()", "lambda is not allowed"),
        ("[x for x in u]", "comprehension is not allowed"),
        ("sum(y for y in x)", "function 'sum' is not allowed"),
        ("'abc'", "strings are not allowed"),
        ("f'{x}'", "string is not allowed"),
        ("sin(x=1)", "keyword arguments are not allowed"),
        ("sin(*x)", "starred arguments are not allowed"),
        ("y + 1", "unknown name 'y'"),
        ("xx + 1", "did you mean 'x'?"),
        ("sinh(x)", "did you mean 'sin'?"),
        ("x if u else 1", "write if_else(cond, a, b)"),
        ("x // 2", "operator '//' is not allowed"),
        ("x % 2", "operator '%' is not allowed"),
        ("x & u", "operator '&' is not allowed"),
        ("x is u", "comparison 'is' is not allowed"),
        ("x in u", "comparison 'in' is not allowed"),
        ("sin(x, u)", "sin() takes 1 argument, got 2"),
        ("atan2(x)", "atan2() takes 2 arguments, got 1"),
        ("max(x)", "max() takes two or more arguments"),
        ("x(1)", "'x' is not a function"),
        ("sin", "'sin' is a function"),
        ("True", "True is not allowed"),
        ("None", "None is not allowed"),
        ("1j", "1j is not a real number"),
        ("1e999", "not finite"),
        ("10**1000", "not finite"),
        ("(a := 1)", "assignment expression"),
        ("[x, u]", "list is not allowed"),
        ("(x, u)", "tuple is not allowed"),
        ("{x: 1}", "dictionary is not allowed"),
        ("_x", "underscore"),
        ("x +", "invalid syntax"),
        ("", "empty expression"),
        ("initial(x)", "function 'initial' is not allowed"),
        ("-" * 5000 + "x", "too deeply nested"),
        ("x" * 10001, "longer than"),
    ],
)
def test_refused(text, fragment):
    with pytest.raises(InputError) as err:
        parse_expression(text, NAMES)
    assert fragment in str(err.value)


def test_a_long_bad_expression_is_quoted_short():
    """A 10 kB expression with a fault far inside: one short line, the place named."""
    text = "+".join(["x"] * 3000) + " * * u " + "+".join(["u"] * 1800)
    assert 9000 < len(text) < 10000
    with pytest.raises(InputError) as err:
        parse_expression(text, NAMES)
    message = str(err.value)
    assert len(message) < 250 and "\n" not in message
    assert f"({len(text)} characters): invalid syntax at column" in message
    assert "* * u" in message  # the text near the fault
    with pytest.raises(InputError) as err:
        parse_expression("+".join(["x"] * 1000) + "+" + "y" * 5000, NAMES)
    assert len(str(err.value)) < 250 and "unknown name 'yyy" in str(err.value)


def test_unavailable_names_give_the_reason():
    with pytest.raises(InputError, match="write initial"):
        parse_expression("x + 1", {}, unavailable={"x": "is a state: write initial(x)"})


def test_endpoint_functions_take_a_state_name():
    x0 = ca.SX.sym("x_0")
    ends = {"initial": lambda n: x0, "final": lambda n: ca.SX.sym(n + "_f")}
    e = parse_expression("initial(x) + 1", {}, endpoints=ends, states=("x",))
    assert ca.depends_on(e, x0)
    with pytest.raises(InputError, match="'speed' is not a state; did you mean 'sped'"):
        parse_expression("final(speed)", {}, endpoints=ends, states=("x", "sped"))
    with pytest.raises(InputError, match="takes the name of one state"):
        parse_expression("final(2*x)", {}, endpoints=ends, states=("x",))


def test_nothing_is_executed(monkeypatch):
    """The parser must not reach eval/exec/compile-and-run, whatever the input."""
    import builtins

    def forbidden(*a, **k):
        raise AssertionError("eval/exec called")

    monkeypatch.setattr(builtins, "eval", forbidden)
    monkeypatch.setattr(builtins, "exec", forbidden)
    assert value("sin(x) + u^2") == pytest.approx(math.sin(0.7) + 1.69)
    with pytest.raises(InputError):
        parse_expression("__import__('os').system('echo hacked')", NAMES)


def test_constants():
    assert evaluate_constant("1/9", {}) == pytest.approx(1 / 9)
    assert evaluate_constant("pi/2", {}) == pytest.approx(math.pi / 2)
    assert evaluate_constant("2*g", {"g": 9.81}) == pytest.approx(19.62)
    assert evaluate_constant(4, {}) == 4.0
    with pytest.raises(InputError, match="not a constant"):
        evaluate_constant("x", {"x": x})
    with pytest.raises(InputError, match="not finite"):
        evaluate_constant("1/0", {})
