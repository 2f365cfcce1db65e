"""CasADi functions compiled to machine code (CasADi's JIT through the system's C compiler).

A function compiled by gcc evaluates its expression graph about ten times faster than
CasADi's virtual machine, which pays where one function is called very often: an integrator's
right-hand sides and their forward derivatives, called thousands of times per simulation
(issue 10: the drone's design search spends nearly all its time there). Compiling costs
seconds, so a caller compiles once per process what it builds once per process (`memo`).

If the compiler is missing or fails, the caller builds the same functions for the virtual
machine (`build`): the same numbers to round-off, only slower, and `Built.how` says which
one ran and why. ``CODESIGN_JIT=0`` in the environment never compiles (the test suite runs
so, but for the tests of the compiled path: a compile takes seconds per function).
"""

from __future__ import annotations

import contextlib
import glob
import hashlib
import os
import shutil
import subprocess
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Generic, TypeVar

T = TypeVar("T")

ENV = "CODESIGN_JIT"
#: gcc's optimisation: -O1 evaluates the drone's right-hand sides 2x faster than -O0 and
#: compiles them in 4x the time (15 s against 4 s for the search's integrator); -O2 compiles
#: slower still and runs no faster (measured in benchmarks/drone.py's notes)
FLAGS = ("-O1",)
_DIR: list[str] = []


def enabled() -> bool:
    """False when ``CODESIGN_JIT`` is ``0`` (or ``false``, ``no``, ``off``)."""
    return os.environ.get(ENV, "1").strip().lower() not in ("0", "false", "no", "off")


def _directory() -> str:
    """The folder for the compiler's files, the user's own in the temporary folder (CasADi 3.8
    still writes an integrator's C source to the working directory while it compiles it: see
    `_remove_sources`; where that is not writable the build falls back to the virtual
    machine). CasADi gives each file a random name and deletes it with its function, which it
    does not always do when a process ends: files older than a day are removed here."""
    if not _DIR:
        path = os.path.join(tempfile.gettempdir(), f"codesign_jit_{os.getuid()}")
        os.makedirs(path, mode=0o700, exist_ok=True)
        old = time.time() - 86400
        for f in glob.glob(os.path.join(path, "*")):
            with contextlib.suppress(OSError):
                if os.path.getmtime(f) < old:
                    os.remove(f)
        _DIR.append(path)
    return _DIR[0]


def _name() -> str:
    """The file name prefix of this process's generated code and objects."""
    return f"codesign_jit_{os.getpid()}_"


def jit_options(compiler: str = "gcc", flags: tuple[str, ...] = FLAGS) -> dict:
    """CasADi options that compile a function (and, given to an integrator, every function it
    derives, its sensitivities' included) by `compiler` through CasADi's shell compiler."""
    return {
        "jit": True,
        "compiler": "shell",
        "jit_name": _name(),
        "jit_options": {
            "compiler": compiler,
            "linker": compiler,
            "flags": list(flags),
            "directory": _directory(),
            "name": _name(),
            "verbose": False,
        },
    }


def _remove_sources() -> None:
    """An integrator's generated C source, which CasADi (3.8) writes to the working directory
    as well as to the compiler's folder, and removes from the folder only."""
    for f in glob.glob(_name() + "*.c"):
        with contextlib.suppress(OSError):
            os.remove(f)


@dataclass
class Built(Generic[T]):
    """What `build` made and how: ``compiled`` or ``virtual machine (why)``."""

    value: T
    compiled: bool
    how: str


def build(make: Callable[[dict], T], jit: bool = True, compiler: str = "gcc") -> Built[T]:
    """``make(options)`` with the compiling options (`jit_options`), and if that fails (no
    compiler, a compiler error) ``make({})``: the same functions on the virtual machine. With
    `jit` False or `enabled` False, ``make({})`` at once."""
    if not jit or not enabled():
        why = "off" if not jit else f"{ENV}={os.environ.get(ENV)}"
        return Built(make({}), False, f"virtual machine ({why})")
    if shutil.which(compiler) is None:
        return Built(make({}), False, f"virtual machine (no compiler {compiler!r} found)")
    try:
        made = make(jit_options(compiler))
    except RuntimeError as e:
        _remove_sources()
        lines = [ln.strip() for ln in str(e).strip().splitlines() if ln.strip()]
        why = lines[-1][:160] if lines else type(e).__name__
        return Built(make({}), False, f"virtual machine (compiling failed: {why})")
    _remove_sources()
    return Built(made, True, "compiled")


_MEMO: dict = {}


def memo(key, make: Callable[[], T]) -> T:
    """``make()`` once per process for `key` (a hashable description of what it builds)."""
    if key not in _MEMO:
        _MEMO[key] = make()
    return _MEMO[key]


# ---- shared libraries kept between processes ------------------------------------------------
#: gcc's -Og: as fast as -O1 on CasADi's generated derivative code and compiled 8x sooner
#: (the drone's path-constraint Hessian block: 1.7 MB of C, 6 s against 49 s)
LIBRARY_FLAGS = ("-Og",)
CACHE_ENV = "CODESIGN_CACHE"


def cache_directory() -> str:
    """Where compiled libraries are kept: ``$CODESIGN_CACHE``, else the user's cache folder."""
    base = os.environ.get(CACHE_ENV) or os.path.join(
        os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache"),
        "codesign_ocp",
    )
    path = os.path.join(base, "compiled")
    os.makedirs(path, mode=0o700, exist_ok=True)
    return path


def _source(fn) -> str:
    import casadi as ca

    cg = ca.CodeGenerator(f"{fn.name()}.c", {"with_header": False})
    cg.add(fn)
    return cg.dump()


def libraries(
    functions: list, compiler: str = "gcc", flags: tuple[str, ...] = LIBRARY_FLAGS
) -> Built[list]:
    """Each of `functions` as a compiled shared library loaded back (``casadi.external``),
    kept in `cache_directory` under the hash of its C code, compiler and flags: a later
    process with the same functions loads them at once. Missing ones compile in parallel;
    the file appears by an atomic rename, so concurrent processes never load half a
    library. Without a compiler, with ``CODESIGN_JIT=0`` or on a compiler error: the
    functions themselves (virtual machine) and the reason in `Built.how`."""
    import casadi as ca

    if not enabled():
        return Built(functions, False, f"virtual machine ({ENV}={os.environ.get(ENV)})")
    if shutil.which(compiler) is None:
        return Built(functions, False, f"virtual machine (no compiler {compiler!r} found)")
    try:
        folder = cache_directory()
    except OSError as e:
        return Built(functions, False, f"virtual machine (no cache folder: {e})")
    paths, jobs = [], []
    for fn in functions:
        code = _source(fn)
        key = hashlib.sha256("\0".join([code, compiler, *flags]).encode()).hexdigest()[:24]
        so = os.path.join(folder, f"{fn.name()}_{key}.so")
        new = so not in paths and not os.path.exists(so)
        paths.append(so)
        if new:
            fd, src = tempfile.mkstemp(suffix=".c", dir=folder)
            with os.fdopen(fd, "w") as f:
                f.write(code)
            tmp = src[:-2] + ".so.tmp"
            cmd = [compiler, "-shared", "-fPIC", *flags, "-o", tmp, src]
            jobs.append((subprocess.Popen(cmd, stderr=subprocess.PIPE), src, tmp, so))
    failed = ""
    for proc, src, tmp, so in jobs:
        _, err = proc.communicate()
        with contextlib.suppress(OSError):
            os.remove(src)
        if proc.returncode == 0:
            os.replace(tmp, so)
        else:
            with contextlib.suppress(OSError):
                os.remove(tmp)
            lines = [ln for ln in err.decode(errors="replace").splitlines() if ln.strip()]
            failed = failed or (lines[-1][:160] if lines else f"exit {proc.returncode}")
    if failed:
        return Built(functions, False, f"virtual machine (compiling failed: {failed})")
    loaded = [ca.external(fn.name(), so) for fn, so in zip(functions, paths)]
    how = "compiled" if not jobs else f"compiled ({len(jobs)} new)"
    return Built(loaded, True, how)
