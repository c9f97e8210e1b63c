"""stability.equilibrium: is the undisturbed motion possible (some piece holds the equilibrium),
the same answer as evaluate(...).feasible, without measuring a direction (issue 31's first part).

Checked on the generators' random problems under the three rules, on a fresh engine and after
other problems warmed its caches (a kept basis or Farkas ray must never give another answer),
and at tipping points: a known wrench pushed just inside and just outside the limit that
threshold_along finds."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import stability
from stability import FastEngine, Pieces, TooManyPieces
from stability.errors import GrasplessError
from stability.generators import random_problem

SEEDS = range(120)


def problems():
    out = []
    for seed in SEEDS:
        p = random_problem(seed)
        out.append(p)
        # the same contacts with the known wrench flipped: mostly infeasible (a pull off the table)
        out.append(dataclasses.replace(p, known_wrench=-p.known_wrench))
    return out


@pytest.mark.parametrize("rule", [Pieces.UNION, Pieces.ADMISSIBLE, Pieces.RIGID])
def test_the_answer_is_evaluates_feasibility_cold_and_warm(rule):
    cases = problems()
    expected = []
    for p in cases:
        try:
            expected.append(stability.evaluate(p, pieces=rule).feasible)
        except TooManyPieces:
            expected.append(None)
    assert sum(e is True for e in expected) >= 25 and sum(e is False for e in expected) >= 25  # both answers
    warm = FastEngine()
    for p, want in zip(cases, expected):
        if want is None:
            with pytest.raises(TooManyPieces):
                stability.equilibrium(p, pieces=rule)
            continue
        assert FastEngine().equilibrium(p, pieces=rule) is want  # cold
        assert warm.equilibrium(p, pieces=rule) is want  # after every problem before it
        assert stability.equilibrium(p, pieces=rule) is want  # the default engine, shared with evaluate
    for p, want in reversed(list(zip(cases, expected))):  # the other order: other kept certificates
        if want is not None:
            assert warm.equilibrium(p, pieces=rule) is want


def test_at_tipping_points_the_answer_flips_with_evaluate():
    """Along a disturbance d with a finite limit s (threshold_along), the known wrench plus
    (1 - 1e-6) s d is still held, plus (1 + 1e-6) s d no longer is: both queries agree on both sides."""
    checked = 0
    for seed in range(40):
        p = random_problem(seed)
        if not stability.evaluate(p).feasible:
            continue
        rng = np.random.default_rng(seed)
        d = rng.normal(size=6)
        s = float(stability.threshold_along(p, d))
        if not np.isfinite(s) or s <= 1e-6:
            continue
        for factor, held in ((1 - 1e-6, True), (1 + 1e-6, False)):
            q = dataclasses.replace(p, known_wrench=p.known_wrench + factor * s * d)
            assert stability.evaluate(q).feasible is held
            assert stability.equilibrium(q) is held and FastEngine().equilibrium(q) is held
        checked += 1
    assert checked >= 10


def test_bad_arguments_are_refused():
    p = random_problem(0)
    with pytest.raises(GrasplessError, match="pieces"):
        stability.equilibrium(p, pieces="some")
    with pytest.raises(GrasplessError, match="max_pieces"):
        stability.equilibrium(p, max_pieces=0)
    with pytest.raises(GrasplessError):
        stability.equilibrium("not a problem")


def test_the_cap_does_not_depend_on_what_the_engine_did_before():
    """12 non-coplanar contacts (924 pieces) with max_pieces=100: the rigid LP answers, cold or after
    an evaluate that built the pieces under the default cap (review: the second raised)."""
    rng = np.random.default_rng(5)
    p = rng.normal(size=(12, 3))
    p[:, 2] = -np.abs(p[:, 2]) - 0.3
    p /= np.linalg.norm(p, axis=1, keepdims=True)
    normals = -p + 0.05 * rng.normal(size=(12, 3)) * [1, 1, 0]
    problem = stability.Problem.from_inertia(1.0, np.eye(3) * 0.4, [0, 0, -9.8, 0, 0, 0], contacts=[
        stability.PointContact("environment", pi, ni, 0.3, 8) for pi, ni in zip(p, normals)])
    engine = FastEngine()
    assert engine.equilibrium(problem, max_pieces=100) is True
    with pytest.raises(TooManyPieces):
        FastEngine().evaluate(problem, max_pieces=100)
    assert engine.evaluate(problem).feasible
    assert engine.equilibrium(problem, max_pieces=100) is True


def test_explicit_directions_are_copied():
    """A list of directions changed after the problem was built changes nothing in it."""
    base = next(p for p in map(random_problem, range(60)) if stability.evaluate(p).feasible)
    rows = [list(r) for r in stability.paper76()[:30]]
    problem = dataclasses.replace(base, directions=rows)
    before = stability.evaluate(problem).z
    rows[0][0] += 5.0
    assert stability.evaluate(dataclasses.replace(problem)).z == pytest.approx(before, rel=1e-12)
    assert not problem.directions.flags.writeable
