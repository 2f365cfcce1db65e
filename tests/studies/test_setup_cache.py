"""Build once, solve many: NLPs of the same structure share one IPOPT set-up, with the answers
of a fresh build."""

from __future__ import annotations

import math

import pytest
from studies_helpers import ACTUATOR, SHORT

from codesign_ocp import setup_cache
from codesign_ocp.io.loader import load_problem
from codesign_ocp.nlp import TranscribedNLP
from codesign_ocp.solver import Solver
from codesign_ocp.strategies import run_strategy


def key(path: str, overrides: list[str]) -> str:
    spec = load_problem(path, overrides)
    return setup_cache.structure_key(TranscribedNLP(spec.problem, **spec.transcription))


@pytest.mark.parametrize(
    "override",
    ["parameters.c=2", "design.b.init=2", "scenarios.0.final.x=2", "scenarios.0.initial.v=0.5"],
)
def test_values_keep_the_structure(override: str) -> None:
    assert key(ACTUATOR, [override]) == key(ACTUATOR, [])


@pytest.mark.parametrize(
    "override",
    [
        "scenarios.0.N=50",
        "scenarios.0.tf=2",
        "cost.mayer.0.weight=2",
        "scenarios.0.weight=2",
        "design.b.scale=2",
        "design.b.ub=5",  # the default scale is the bound range
        "transcription.degree=2",
    ],
)
def test_structural_keys_change_the_key(override: str) -> None:
    assert key(ACTUATOR, [override]) != key(ACTUATOR, [])


def test_suspension_road_speed_is_data_and_its_constants_are_structure() -> None:
    base = key(SHORT, [])
    assert key(SHORT, ["model.options.roads.1.speed=15"]) == base
    assert key(SHORT, ["parameters.ms=300"]) != base


def test_reused_setup_gives_the_fresh_answer() -> None:
    """c = 2 solved on the set-up built for c = 3: one build, and J* = 2 sqrt(12 c), b* =
    (12/c)^(1/4) as a fresh build gives them."""
    cache = setup_cache.SetupCache()
    results = []
    with setup_cache.reusing(cache):
        for c in (3.0, 2.0):
            spec = load_problem(ACTUATOR, [f"parameters.c={c}"])
            results.append(run_strategy("simultaneous", spec.problem, spec.transcription, {}))
    assert (cache.stats.misses, cache.stats.hits) == (1, 1)
    sol = results[1].solution
    assert sol.success
    assert sol.objective == pytest.approx(2 * math.sqrt(12 * 2.0), rel=1e-4)
    assert sol.design["b"] == pytest.approx((12 / 2.0) ** 0.25, rel=1e-4)
    spec = load_problem(ACTUATOR, ["parameters.c=2"])
    fresh = run_strategy("simultaneous", spec.problem, spec.transcription, {}).solution
    assert sol.objective == pytest.approx(fresh.objective, rel=1e-10)


def test_solver_options_are_part_of_the_key() -> None:
    spec = load_problem(ACTUATOR)
    nlp = TranscribedNLP(spec.problem, **spec.transcription)
    cache = setup_cache.SetupCache()
    with setup_cache.reusing(cache):
        a = Solver(nlp, {"tol": 1e-8})
        a.function()
        b = Solver(nlp, {"tol": 1e-6})
        b.function()
        c = Solver(nlp, {"tol": 1e-8})
        c.function()
    assert (a.reused_setup, b.reused_setup, c.reused_setup) == (False, False, True)
    assert c.function() is a.function()


def test_cache_keeps_at_most_its_entries() -> None:
    cache = setup_cache.SetupCache(max_entries=2)
    for k in range(3):
        cache.get_or_build((k,), lambda k=k: k)
    assert len(cache) == 2
    _, reused = cache.get_or_build((0,), lambda: 0)
    assert not reused
