"""Build once, solve many: NLPs of the same structure share one IPOPT set-up, with the answers
of a fresh build."""

from __future__ import annotations

import math

import numpy as np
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
    # the NLP and its IPOPT set-up built once each, reused once each
    assert (cache.stats.misses, cache.stats.hits) == (2, 2)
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


# ---- the assembled NLP kept across problems that differ only in numbers ----------------------
def _transcribed(cache: setup_cache.SetupCache, path: str, overrides: list[str]):
    spec = load_problem(path, overrides)
    with setup_cache.reusing(cache):
        return setup_cache.transcribe(spec.problem, spec.transcription), spec


@pytest.mark.parametrize(
    "path,override",
    [
        (SHORT, "model.options.roads.1.speed=15"),
        (SHORT, "model.options.roads.0.grade=0.2"),
        (SHORT, "model.options.plant_init.d=0.02"),
        (ACTUATOR, "parameters.c=2"),
        (ACTUATOR, "design.b.init=2"),
    ],
)
def test_rebound_nlp_is_the_fresh_assembly(path: str, override: str) -> None:
    """A point that changes only numbers gets the kept NLP rebound to its numbers: the same
    bounds, scales, parameter vector (data samples included), guess and constraint values as
    assembling it afresh."""
    cache = setup_cache.SetupCache()
    first, _ = _transcribed(cache, path, [])
    hits = cache.stats.hits
    nlp, spec = _transcribed(cache, path, [override])
    assert cache.stats.hits == hits + 1
    assert nlp.problem is spec.problem and nlp is not first
    fresh = TranscribedNLP(spec.problem, **spec.transcription)
    for name in ("lbw", "ubw", "w_scale", "lbg", "ubg", "g_scale"):
        np.testing.assert_array_equal(getattr(nlp, name), getattr(fresh, name), err_msg=name)
    p, w0 = fresh.parameter_vector(), fresh.initial_guess()
    np.testing.assert_array_equal(nlp.parameter_vector(), p)
    np.testing.assert_array_equal(nlp.initial_guess(), w0)
    np.testing.assert_allclose(
        np.array(nlp.g_function()(w0, p)), np.array(fresh.g_function()(w0, p)), rtol=0, atol=1e-12
    )
    assert setup_cache.structure_key(nlp) == setup_cache.structure_key(fresh)
    if override.startswith("model.options.roads"):  # a data input: its samples moved
        assert not np.array_equal(p, first.parameter_vector())


def test_a_strategy_editing_bounds_leaves_the_kept_nlp_alone() -> None:
    cache = setup_cache.SetupCache()
    a, _ = _transcribed(cache, ACTUATOR, [])
    lbw = a.lbw.copy()
    a.lbw[:] = -1.0
    b, _ = _transcribed(cache, ACTUATOR, ["parameters.c=2"])
    np.testing.assert_array_equal(b.lbw, lbw)


@pytest.mark.parametrize("override", ["parameters.ms=300", "parameters.u_max=1500"])
def test_a_structural_change_assembles_again(override: str) -> None:
    cache = setup_cache.SetupCache()
    _transcribed(cache, SHORT, [])
    _transcribed(cache, SHORT, [override])
    assert (cache.stats.hits, cache.stats.misses) == (0, 2)


def test_a_problem_holding_a_model_object_is_assembled_each_time() -> None:
    spec = load_problem(ACTUATOR)
    spec.problem.tool = object()  # as a model keeps its configuration on the problem
    assert setup_cache.problem_key(spec.problem) is None
    cache = setup_cache.SetupCache()
    with setup_cache.reusing(cache):
        setup_cache.transcribe(spec.problem, spec.transcription)
    assert len(cache) == 0


def test_a_lifted_nlp_is_reused_for_other_initial_values() -> None:
    """Lifted design copies are scaled by the designs' scales, not by initial values: a
    lifted NLP is reused for another start, and packs that start into its copies."""
    lift = ["transcription.lift_designs=true"]
    cache = setup_cache.SetupCache()
    a, _ = _transcribed(cache, SHORT, lift)
    assert a.lift
    b, spec = _transcribed(cache, SHORT, [*lift, "model.options.plant_init.d=0.02"])
    assert cache.stats.hits == 1 and b.problem is not a.problem
    fresh = TranscribedNLP(spec.problem, **spec.transcription)
    w0 = b.initial_guess()
    np.testing.assert_array_equal(w0, fresh.initial_guess())
    d_copies = [
        i
        for i in b.variables.block_indices("design_copies.rough")
        if b.variables.entry(int(i))["component"] == "d"
    ]
    assert len(d_copies) == b.layouts[1].N  # one per interval
    np.testing.assert_allclose(w0[d_copies] * b.w_scale[d_copies], 0.02, rtol=1e-15)
