"""A failing CasADi evaluation's messages kept aside and summed up in one line."""

import casadi as ca
import pytest

from codesign_ocp.casadi_messages import kept_messages, reason


def failing_call():
    x, p = ca.SX.sym("x", 2), ca.SX.sym("p")
    dae = {"x": x, "p": p, "ode": ca.vertcat(x[1], -p * x[0])}
    opts = {"max_num_steps": 5, "show_eval_warnings": False}
    F = ca.integrator("shoot", "cvodes", dae, 0, [1, 2, 3], opts)
    P = ca.MX.sym("p")
    xf = F(x0=ca.DM([1, 0]), p=P)["xf"]
    return ca.Function("G", [P], [xf, ca.jacobian(xf, P)])


def test_the_failure_is_one_line_and_nothing_is_printed(capsys):
    G = failing_call()
    with kept_messages() as lines:
        with pytest.raises(RuntimeError) as err:
            G(1000.0)
    assert capsys.readouterr().err == ""
    assert any(s.startswith("Input 0") for s in lines)  # CasADi's dump of the inputs, kept
    said = reason(lines, err.value)
    assert said.startswith("CV_TOO_MUCH_WORK: At t = ")
    assert "mxstep steps taken" in said and "\n" not in said


def test_without_messages_the_error_says_it():
    assert reason([], RuntimeError("first\nthe last line")) == "the last line"
    assert reason([]) == "no message"
