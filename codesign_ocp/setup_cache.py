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

The assembled NLP itself is kept too (`transcribe`): a problem that differs from an earlier one
only in parameter values, data sources and guesses (`problem_key`: everything else the assembly
reads, hashed) gets the earlier NLP rebound to its numbers, without assembling it again.
"""

from __future__ import annotations

import dataclasses
import hashlib
import time
from collections import OrderedDict
from collections.abc import Callable, Iterator, Mapping
from contextlib import contextmanager
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import casadi as ca
import numpy as np

if TYPE_CHECKING:
    from .nlp import TranscribedNLP
    from .problem import Problem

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
    """What a cache did: entries built (misses) and reused (hits), and the time the hits did not
    spend (each hit counts the time its entry took to build)."""

    hits: int = 0
    misses: int = 0
    saved_s: float = 0.0
    built_s: float = 0.0
    #: of the misses, NLPs assembled (`transcribe`); the rest are IPOPT set-ups
    assembled: int = 0

    def to_dict(self) -> dict:
        return {
            "hits": self.hits,
            "misses": self.misses,
            "saved_s": self.saved_s,
            "built_s": self.built_s,
            "assembled": self.assembled,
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
            return self.get(key), True
        t = time.perf_counter()
        value = build()
        self.put(key, value, time.perf_counter() - t)
        return value, False

    def get(self, key: tuple) -> Any:
        """The entry under `key` (counted as reused), or None."""
        if key not in self._entries:
            return None
        self._entries.move_to_end(key)
        value, cost = self._entries[key]
        self.stats.hits += 1
        self.stats.saved_s += cost
        return value

    def put(self, key: tuple, value: Any, cost: float) -> None:
        """Keep `value`, built in `cost` seconds (counted as built)."""
        self.stats.misses += 1
        self.stats.built_s += cost
        self._entries[key] = (value, cost)
        while len(self._entries) > self.max_entries:
            self._entries.popitem(last=False)

    def __len__(self) -> int:
        return len(self._entries)

    def __contains__(self, key: tuple) -> bool:
        return key in self._entries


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


# ---- the assembled NLP, kept across problems that differ only in numbers ---------------------
_PLAIN = (str, int, float, bool, type(None), np.integer, np.floating, np.bool_)
#: Problem attributes the assembly does not read (the model's extension hooks)
_UNREAD = {"extensions"}
#: Scenario fields the NLP takes as numbers at solve time (`TranscribedNLP.parameter_vector`,
#: `initial_guess`): only their names are structure (so are variables' `init`)
_SOLVE_TIME = {"data", "parameters", "guess"}
#: Variable fields the NLP takes as numbers at solve time (a parameter's scale follows its
#: value; no NLP reads it)
_SOLVE_TIME_FIELDS = {False: {"init"}, True: {"init", "scale"}}


class _Unhashable(Exception):
    """The problem holds something `problem_key` cannot hash: it is not reused."""


def _plain(value: Any, exprs: list) -> Any:
    """`value` as plain data for a hash; SX expressions go to `exprs` (hashed together)."""
    if isinstance(value, _PLAIN):
        return value
    if isinstance(value, ca.SX):
        exprs.append(value)
        return f"<sx {len(exprs) - 1}>"
    if isinstance(value, np.ndarray):
        return ("<array>", value.shape, value.tolist())
    if isinstance(value, list | tuple):
        return [_plain(v, exprs) for v in value]
    if isinstance(value, dict):
        return sorted((str(k), _plain(v, exprs)) for k, v in value.items())
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return (type(value).__name__, _fields(value, exprs, skip=set()))
    raise _Unhashable(type(value).__name__)


def _fields(obj: Any, exprs: list, skip: set[str]) -> list:
    return [
        (f.name, _plain(getattr(obj, f.name), exprs))
        for f in dataclasses.fields(obj)
        if f.name not in skip
    ]


def problem_key(problem: Problem) -> str | None:
    """A hash of everything the NLP's assembly reads from `problem` but the initial values (of
    designs, parameters and the rest), data sources and guesses. Every attribute is hashed
    unless known to be unread, so an attribute added later is structure by default; None when
    one is not plain data (a model's own object): such a problem is assembled every time."""
    exprs: list = []
    try:
        parts: list = []
        for name, value in sorted(vars(problem).items()):
            if name in _UNREAD:
                continue
            if name == "variables":
                value = [
                    _fields(v, exprs, skip=_SOLVE_TIME_FIELDS[v.kind == "parameter"])
                    for v in value.values()
                ]
            elif name == "scenarios":
                value = [
                    (
                        _fields(sc, exprs, skip=_SOLVE_TIME),
                        [sorted(getattr(sc, k)) for k in sorted(_SOLVE_TIME)],
                    )
                    for sc in value
                ]
            parts.append((name, _plain(value, exprs)))
    except _Unhashable:
        return None
    if exprs:
        flat = [ca.vec(e) for e in exprs]
        graph = ca.Function("problem", ca.symvar(ca.vertcat(*flat)), flat)
        parts.append(graph.serialize())
    return hashlib.sha256(repr(parts).encode()).hexdigest()


def transcribe(problem: Problem, transcription: Mapping[str, Any]) -> TranscribedNLP:
    """`TranscribedNLP(problem, **transcription)`; inside `reusing`, the NLP assembled for an
    earlier problem of the same `problem_key` structure, rebound to this problem's numbers."""
    from .nlp import TranscribedNLP

    cache = active()
    key = problem_key(problem) if cache is not None else None
    if key is None:
        return TranscribedNLP(problem, **transcription)

    t = time.perf_counter()
    k = ("transcribed", key, options_key(transcription))
    entry = cache.get(k)
    if entry is not None:
        problem.validate()  # what TranscribedNLP checks first: a reused NLP checks it too
        nlp = entry.rebound(problem)  # a copy: the kept entry is never handed out
        nlp.time_build_s = time.perf_counter() - t
        return nlp
    entry = TranscribedNLP(problem, **transcription)
    structure_key(entry)  # computed once, kept by every rebound copy
    cache.put(k, entry, time.perf_counter() - t)
    cache.stats.assembled += 1
    return entry.rebound(problem)
