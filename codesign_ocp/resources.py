"""Will a problem fit in memory? An estimate from its size, made before anything is built.

The NLP's size follows from the problem and the scheme without building it: per scenario, the
grid and interior states, the held inputs, the defects and the path constraints. Memory grows
about linearly with it: measured peak resident memory of a solve (NLP, IPOPT and MUMPS) on
cart-pole, Radau-3, expand: 0.26 GB at 33 000 variables and constraints, 1.5 GB at 264 000,
5.9 GB at 1.06 million, i.e. about 5.6-7.9 kB per variable or constraint over a base of a
few hundred MB. A problem whose estimate exceeds the machine's physical memory is refused
before it is built (it would otherwise run the machine out of memory, or be killed).
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass

from .errors import InputError
from .problem import Problem
from .transcription import make_transcription

#: bytes per NLP variable or constraint (the largest of the measurements above)
BYTES_PER_ENTRY = 8_000
#: the interpreter, CasADi, IPOPT and their libraries
BASE_BYTES = 300e6


@dataclass(frozen=True)
class SizeEstimate:
    n_variables: int
    n_constraints: int
    bytes: float
    largest_scenario: int  # index of the scenario that contributes most


def estimate(problem: Problem, scheme: str = "radau", degree: int = 3) -> SizeEstimate:
    """The NLP's number of variables and constraints, and the memory a solve needs."""
    nc = make_transcription(scheme, degree).n_interior
    nx, nd = len(problem.states), len(problem.designs)
    n_var, n_con, worst, worst_size = nd, 0, 0, -1
    for i, sc in enumerate(problem.scenarios):
        N = int(sc.N)
        path = sum(c.size for c in problem.constraints if c.kind == "path" and c.applies(sc.name))
        v = nx * (N + 1) + nx * nc * N + sum(math.ceil(N / c.hold) for c in problem.controls)
        c = nx * (nc + 1) * N + path * (N + 1)
        v += int(sc.free_tf)
        n_var, n_con = n_var + v, n_con + c
        if v + c > worst_size:
            worst, worst_size = i, v + c
    n_con += sum(c.size for c in problem.constraints if c.kind != "path")
    return SizeEstimate(n_var, n_con, BASE_BYTES + BYTES_PER_ENTRY * (n_var + n_con), worst)


def physical_memory() -> float | None:
    """Bytes of physical memory of this machine (None where unknown)."""
    try:
        return float(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES"))
    except (ValueError, OSError, AttributeError):
        return None


def _gb(x: float) -> str:
    return f"{x / 1e9:.3g} GB" if x < 1e12 else f"{x / 1e12:.3g} TB"


def check_memory(
    problem: Problem,
    transcription: dict,
    file: str | None = None,
    limit: float | None = None,
) -> SizeEstimate:
    """InputError (naming the scenario's N) if the problem's estimate exceeds `limit` bytes
    (default: the physical memory)."""
    est = estimate(problem, transcription.get("scheme", "radau"), transcription.get("degree", 3))
    limit = physical_memory() if limit is None else limit
    if limit is not None and est.bytes > limit:
        i = est.largest_scenario
        raise InputError(
            f"N = {problem.scenarios[i].N} makes an NLP of about "
            f"{est.n_variables + est.n_constraints:.3g} variables and constraints, which needs "
            f"about {_gb(est.bytes)} of memory (estimate); this machine has {_gb(limit)}",
            file=file,
            location=f"scenarios[{i}].N",
        )
    return est
