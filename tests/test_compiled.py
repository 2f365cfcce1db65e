"""Functions compiled by the system's C compiler (codesign_ocp/compiled.py): the same numbers
as CasADi's virtual machine, and the virtual machine when compiling is off or fails."""

from __future__ import annotations

import shutil

import casadi as ca
import numpy as np
import pytest

from codesign_ocp import compiled

needs_gcc = pytest.mark.skipif(shutil.which("gcc") is None, reason="no gcc")


def _pendulum(options: dict) -> ca.Function:
    """d/dp of a pendulum's state after 1 s (CVODES with forward sensitivities)."""
    x, p = ca.SX.sym("x", 2), ca.SX.sym("p")
    dae = {"x": x, "p": p, "ode": ca.vertcat(x[1], -p * ca.sin(x[0])), "quad": x[0] ** 2}
    F = ca.integrator("F", "cvodes", dae, 0, 1, {**options, "abstol": 1e-10, "reltol": 1e-10})
    pm = ca.MX.sym("p")
    out = F(x0=ca.DM([1, 0]), p=pm)
    return ca.Function("J", [pm], [out["xf"], out["qf"], ca.jacobian(out["xf"], pm)])


@needs_gcc
def test_a_compiled_integrator_gives_the_virtual_machines_numbers(monkeypatch):
    monkeypatch.setenv(compiled.ENV, "1")
    fast = compiled.build(_pendulum)
    slow = compiled.build(_pendulum, jit=False)
    assert fast.compiled and fast.how == "compiled"
    assert not slow.compiled and slow.how == "virtual machine (off)"
    kinds = {f.class_name() for f in fast.value.find_functions()}
    assert "External" in kinds  # the right-hand sides run as machine code
    assert "External" not in {f.class_name() for f in slow.value.find_functions()}
    for a, b in zip(fast.value(0.7), slow.value(0.7)):
        assert np.allclose(np.array(a), np.array(b), rtol=1e-12, atol=1e-14)


def test_a_missing_compiler_falls_back_to_the_virtual_machine(monkeypatch):
    monkeypatch.setenv(compiled.ENV, "1")
    b = compiled.build(_pendulum, compiler="/nonexistent/cc")
    assert not b.compiled
    assert b.how == "virtual machine (no compiler '/nonexistent/cc' found)"
    assert np.isfinite(float(b.value(0.7)[1]))


def test_a_failing_compiler_falls_back_and_says_why(monkeypatch, tmp_path):
    """A compiler that exists but fails (here `false`): the virtual machine, with the reason."""
    monkeypatch.setenv(compiled.ENV, "1")
    cc = shutil.which("false")
    if cc is None:
        pytest.skip("no `false` command")
    b = compiled.build(_pendulum, compiler=cc)
    assert not b.compiled and b.how.startswith("virtual machine (compiling failed: ")
    ref = compiled.build(_pendulum, jit=False).value(0.7)
    assert all(np.array_equal(np.array(u), np.array(v)) for u, v in zip(b.value(0.7), ref))


def test_the_environment_turns_compiling_off(monkeypatch):
    monkeypatch.setenv(compiled.ENV, "0")
    assert not compiled.enabled()
    b = compiled.build(_pendulum)
    assert not b.compiled and b.how == "virtual machine (CODESIGN_JIT=0)"
    monkeypatch.setenv(compiled.ENV, "1")
    assert compiled.enabled()


def test_memo_builds_once_per_key():
    calls = []
    make = lambda: calls.append(1) or len(calls)  # noqa: E731
    assert compiled.memo(("test_memo", 1), make) == 1
    assert compiled.memo(("test_memo", 1), make) == 1
    assert compiled.memo(("test_memo", 2), make) == 2


def _blocks() -> list[ca.Function]:
    x = ca.SX.sym("x", 3)
    y = ca.vertcat(ca.sin(x[0]) * x[1], x[2] ** 3 / (1 + x[0] ** 2))
    return [ca.Function("small_jac", [x], [ca.jacobian(y, x)]),
            ca.Function("small_val", [x], [y])]  # fmt: skip


@needs_gcc
def test_compiled_libraries_are_kept_and_give_the_same_numbers(monkeypatch, tmp_path):
    """`compiled.libraries`: shared libraries in the cache folder, loaded back with the virtual
    machine's numbers; a second process (here: call) with the same functions compiles none."""
    monkeypatch.setenv(compiled.ENV, "1")
    monkeypatch.setenv(compiled.CACHE_ENV, str(tmp_path))
    fns = _blocks()
    first = compiled.libraries(fns)
    assert first.compiled and first.how == "compiled (2 new)"
    files = sorted(p.name for p in (tmp_path / "compiled").iterdir())
    assert len(files) == 2 and all(f.endswith(".so") for f in files)  # no sources, no .tmp
    again = compiled.libraries(_blocks())
    assert again.how == "compiled"
    assert sorted(p.name for p in (tmp_path / "compiled").iterdir()) == files
    v = np.array([0.3, -1.2, 0.7])
    for fast, slow in zip(again.value, fns):
        assert fast.class_name() == "External"
        assert np.allclose(np.array(fast(v)), np.array(slow(v)), rtol=1e-13, atol=1e-15)


def test_libraries_fall_back_to_the_virtual_machine_and_say_why(monkeypatch, tmp_path):
    monkeypatch.setenv(compiled.CACHE_ENV, str(tmp_path))
    monkeypatch.setenv(compiled.ENV, "0")
    off = compiled.libraries(_blocks())
    assert not off.compiled and off.how == "virtual machine (CODESIGN_JIT=0)"
    monkeypatch.setenv(compiled.ENV, "1")
    none = compiled.libraries(_blocks(), compiler="/nonexistent/cc")
    assert none.how == "virtual machine (no compiler '/nonexistent/cc' found)"
    cc = shutil.which("false")
    if cc is not None:
        bad = compiled.libraries(_blocks(), compiler=cc)
        assert bad.how.startswith("virtual machine (compiling failed: ")
        assert not list((tmp_path / "compiled").iterdir())  # nothing half-written is left
    assert all(f.class_name() == "SXFunction" for f in none.value)
