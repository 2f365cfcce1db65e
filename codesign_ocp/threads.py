"""One thread for BLAS and OpenMP inside a strategy run, whatever the environment says.

The strategies' dense products are small (condensed QPs, MPC windows) and their sparse
factorizations (MUMPS) call BLAS on small fronts: on a busy 2-core machine, threads of
OpenBLAS (or of an OpenMP runtime) waiting for a core made them up to 100x slower. The limit
covers every BLAS and OpenMP library `threadpoolctl` finds, including CasADi's own OpenBLAS
under IPOPT and MUMPS (which it does not know by name, so it is registered here), so users
need not set OMP_NUM_THREADS / OPENBLAS_NUM_THREADS themselves.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager

import casadi as ca
from threadpoolctl import OpenBLASController, register, threadpool_limits


class _CasadiOpenBLAS(OpenBLASController):
    """CasADi's bundled OpenBLAS (libcasadi-tp-openblas), used by IPOPT and MUMPS."""

    filename_prefixes = ("libcasadi-tp-openblas",)


register(_CasadiOpenBLAS)


_DEPTH = 0


@contextmanager
def one_thread() -> Iterator[None]:
    """A block in which BLAS and OpenMP run on one thread (restored after). Inside another
    such block it does nothing (finding the libraries costs milliseconds: a study point
    would pay it twice, around the point and around its strategy run)."""
    global _DEPTH
    if _DEPTH:
        yield
        return
    ca.has_nlpsol("ipopt")  # loads IPOPT and CasADi's OpenBLAS now: the limit reaches them
    _DEPTH += 1
    try:
        with threadpool_limits(limits=1):
            yield
    finally:
        _DEPTH -= 1
