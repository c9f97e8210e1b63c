"""The compiled kernel frees what the engine forgets: an evicted geometry (its kernel and what the
kernel kept) is collected. The kernel used to keep the call's HiGHS fallback, a closure over the
geometry that owns the kernel: a cycle through C++ that Python's collector cannot see, so every
evicted kernel leaked (planning across a friction patch, where every pose has its own contact
structure, grew to 12 GB in a minute)."""

from __future__ import annotations

import gc
import weakref

from stability.backends.fast import FastEngine
from stability.generators import random_problem


def test_evicted_geometries_are_collected():
    engine = FastEngine(max_geometries=2)
    problems = [random_problem(seed) for seed in range(12)]
    refs = []
    for problem in problems:
        engine.evaluate(problem)
        refs += [weakref.ref(geo) for geo in engine._cache.values()]
    kept = {id(geo) for geo in engine._cache.values()}
    gc.collect()
    alive = [r() for r in refs if r() is not None and id(r()) not in kept]
    assert len({id(g) for g in alive}) == 0  # only the engine's two remain
    engine.clear()
    gc.collect()
    assert all(r() is None for r in refs)


def test_a_fallback_still_answers_after_the_kernel_drops_it():
    """With every LP handed to HiGHS (``max_iterations=0``), twice on one kernel: the second call
    brings its own fallback (the first was dropped when the call returned)."""
    problem = random_problem(3)
    reference = FastEngine().evaluate(problem).z
    engine = FastEngine(max_iterations=0)
    assert engine.evaluate(problem).z == reference or abs(engine.evaluate(problem).z - reference) < 1e-9
    assert abs(engine.evaluate(problem).z - reference) < 1e-9
