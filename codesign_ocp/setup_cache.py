"""IPOPT set-ups kept across NLPs of the same structure: build once, solve many.

Two NLPs have the same structure when their objective and constraints are the same functions of
(variables, parameters): the same CasADi graph, constants included. They may still differ in
everything IPOPT receives as numbers at solve time: variable and constraint bounds, the initial
point, and the parameter vector (the problem's parameters and every sampled data input). The
`nlpsol` object built for one of them then solves the other exactly, so its set-up (derivative
graphs, sparsity patterns, colourings: most of the time of a small solve) is paid once.

The key is a hash of the serialized graph plus the solver options, so no list of "structural"
problem-file keys is assumed: a key that bakes a constant into the model (a suspension constant,
a cost or scenario weight, the grid) changes the hash; one that only moves a bound, a guess, a
parameter value or a data input does not (docs/studies.md has the table, measured).
"""

from __future__ import annotations

import hashlib
import time
from collections import OrderedDict
from collections.abc import Callable, Iterator, Mapping
from contextlib import contextmanager
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import casadi as ca

if TYPE_CHECKING:
    from .nlp import TranscribedNLP

#: NLP set-ups a cache keeps (least recently used dropped first): a sweep over a structural key
#: would otherwise hold one IPOPT set-up per point
MAX_ENTRIES = 8


def structure_key(nlp: TranscribedNLP) -> str:
    """The hash of the NLP's objective and constraints as functions of (w, p), constants
    included (computed once per NLP)."""
    key = getattr(nlp, "_structure_key", None)
    if key is None:
        fg = ca.Function("structure", [nlp.w, nlp.P], [nlp.f_obj, nlp.g])
        key = hashlib.sha256(fg.serialize().encode()).hexdigest()
        nlp._structure_key = key
    return key


def options_key(options: Mapping[str, Any]) -> str:
    return repr(sorted((str(k), repr(v)) for k, v in options.items()))


@dataclass
class CacheStats:
    """What a cache did: set-ups built (misses) and reused (hits), and the set-up time the hits
    did not spend (each hit counts the time its entry took to build)."""

    hits: int = 0
    misses: int = 0
    saved_s: float = 0.0
    built_s: float = 0.0

    def to_dict(self) -> dict:
        return {
            "hits": self.hits,
            "misses": self.misses,
            "saved_s": self.saved_s,
            "built_s": self.built_s,
        }


class SetupCache:
    """nlpsol objects (and constraint-Jacobian sparsities) by NLP structure and options."""

    def __init__(self, max_entries: int = MAX_ENTRIES) -> None:
        self.max_entries = max_entries
        self._entries: OrderedDict[tuple, tuple[Any, float]] = OrderedDict()
        self.stats = CacheStats()

    def get_or_build(self, key: tuple, build: Callable[[], Any]) -> tuple[Any, bool]:
        """The entry under `key`, built by `build()` when absent; and whether it was reused."""
        if key in self._entries:
            self._entries.move_to_end(key)
            value, cost = self._entries[key]
            self.stats.hits += 1
            self.stats.saved_s += cost
            return value, True
        t = time.perf_counter()
        value = build()
        cost = time.perf_counter() - t
        self.stats.misses += 1
        self.stats.built_s += cost
        self._entries[key] = (value, cost)
        while len(self._entries) > self.max_entries:
            self._entries.popitem(last=False)
        return value, False

    def __len__(self) -> int:
        return len(self._entries)


_ACTIVE: SetupCache | None = None


def active() -> SetupCache | None:
    """The cache in force (inside `reusing`), else None: every Solver builds its own set-up."""
    return _ACTIVE


@contextmanager
def reusing(cache: SetupCache) -> Iterator[SetupCache]:
    """Within this block every `Solver` takes its IPOPT set-ups from `cache` (a study's worker
    keeps one cache for all the points it solves)."""
    global _ACTIVE
    previous, _ACTIVE = _ACTIVE, cache
    try:
        yield cache
    finally:
        _ACTIVE = previous
