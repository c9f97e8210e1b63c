"""stability.evaluate_batch / equilibrium_batch: many known wrenches of one layout in one kernel
call, and Problem.with_known_wrench (issue 31).

Row b of a batch must be what evaluate answers for ``problem.with_known_wrench(W[b])`` on an engine
that evaluated rows 0 .. b-1 before it, bit for bit: the batch runs the same LPs with the same kept
bases. That is checked on the generators' random problems (force fingers, sliding fingers,
surfaces in rotation) under the three rules, with and without a threshold, and on the HiGHS
fallback path (every LP handed to it). The value itself is checked against problems built anew."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

import stability
from stability import FastEngine, Pieces, TooManyPieces
from stability.errors import GrasplessError
from stability.generators import random_problem, tilted

SEEDS = range(60)


def wrenches(problem: stability.Problem, seed: int, count: int = 6) -> np.ndarray:
    """The problem's known wrench, then gravity turned by 0.05 rad steps, and one pulling upward:
    feasible and infeasible rows in one batch."""
    rng = np.random.default_rng(seed)
    rows, q = [problem.known_wrench], problem
    for _ in range(count - 2):
        q = tilted(q, rng, 0.05)
        rows.append(q.known_wrench)
    rows.append(-problem.known_wrench)
    return np.array(rows)


def same(a: float, b: float) -> bool:
    return (math.isnan(a) and math.isnan(b)) or a == b


@pytest.mark.parametrize("rule", [Pieces.UNION, Pieces.ADMISSIBLE, Pieces.RIGID])
def test_each_row_is_what_evaluate_answers_in_turn(rule):
    feasible = infeasible = 0
    for seed in SEEDS:
        p = random_problem(seed)
        rows = wrenches(p, seed)
        sequential = FastEngine()
        try:
            expected = [sequential.evaluate(p.with_known_wrench(w), pieces=rule) for w in rows]
        except TooManyPieces:
            with pytest.raises(TooManyPieces):
                FastEngine().evaluate_batch(p, rows, pieces=rule)
            continue
        out = FastEngine().evaluate_batch(p, rows, pieces=rule)
        assert len(out) == len(rows) and out.meets_threshold is None
        for b, r in enumerate(expected):
            assert bool(out.feasible[b]) is r.feasible, (seed, b)
            assert same(float(out.z[b]), r.z), (seed, b, out.z[b], r.z)
            assert bool(out.exact[b]) is (r.feasible and not math.isnan(r.z))
        assert list(FastEngine().equilibrium_batch(p, rows, pieces=rule)) == [r.feasible for r in expected]
        feasible += sum(r.feasible for r in expected)
        infeasible += sum(not r.feasible for r in expected)
    assert feasible >= 80 and infeasible >= 80  # both answers, many times


def test_the_values_are_those_of_problems_built_anew():
    """A batch row, a with_known_wrench sibling and a Problem built from scratch with that known
    wrench give one z (to 1e-9: a cold engine may settle another optimal basis)."""
    for seed in range(30):
        p = random_problem(seed)
        rows = wrenches(p, seed)
        out = stability.evaluate_batch(p, rows)
        for b, w in enumerate(rows):
            anew = FastEngine().evaluate(dataclasses.replace(p, known_wrench=w))
            sibling = FastEngine().evaluate(p.with_known_wrench(w))
            assert bool(out.feasible[b]) is anew.feasible is sibling.feasible
            if anew.feasible:
                assert out.z[b] == pytest.approx(anew.z, rel=1e-9, abs=1e-12), (seed, b)
                assert sibling.z == pytest.approx(anew.z, rel=1e-9, abs=1e-12)


def test_thresholds_answer_each_row():
    count = 0
    for seed in range(60):
        p = random_problem(seed)
        rows = wrenches(p, seed)
        exact = [FastEngine().evaluate(p.with_known_wrench(w)) for w in rows]
        finite = [r.z for r in exact if r.feasible and math.isfinite(r.z) and r.z > 0]
        if not finite:
            continue
        t = float(np.median(finite))
        sequential = FastEngine()
        expected = [sequential.evaluate(p.with_known_wrench(w), threshold=t * (1 - 1e-9)) for w in rows]
        out = FastEngine().evaluate_batch(p, rows, threshold=t * (1 - 1e-9))
        for b, (r, e) in enumerate(zip(expected, exact)):
            assert bool(out.meets_threshold[b]) is r.meets_threshold, (seed, b)
            assert bool(out.meets_threshold[b]) is (e.feasible and e.z >= t * (1 - 1e-9)), (seed, b)
            assert same(float(out.z[b]), r.z)
            count += 1
        # the public entry relaxes the threshold as evaluate does: t = z answers yes
        z0 = exact[0].z
        if exact[0].feasible and math.isfinite(z0):
            assert stability.evaluate_batch(p, rows[:1], threshold=z0).meets_threshold[0]
    assert count >= 120


def test_the_fallback_solves_the_row_being_answered():
    """With no simplex pivots allowed every LP goes to HiGHS, which must read the current row."""
    for seed in range(15):
        p = random_problem(seed)
        rows = wrenches(p, seed)
        expected = [FastEngine().evaluate(p.with_known_wrench(w)) for w in rows]
        out = FastEngine(max_iterations=0).evaluate_batch(p, rows)
        for b, r in enumerate(expected):
            assert bool(out.feasible[b]) is r.feasible
            if r.feasible:
                assert out.z[b] == pytest.approx(r.z, rel=1e-7, abs=1e-9), (seed, b)


def test_torques_are_part_of_the_layout():
    """Two problems differing only in a force finger's torque share the LP matrix but not the rhs:
    one engine must not answer the second with the first's torques."""
    p = next(q for q in (random_problem(s, fingers=2) for s in range(200))
             if any(c.torque is not None for c in q.contacts) and stability.evaluate(q).feasible)
    contacts = tuple(dataclasses.replace(c, torque=0.5 * c.torque) if c.torque is not None else c
                     for c in p.contacts)
    q = dataclasses.replace(p, contacts=contacts)
    engine = FastEngine()
    for problem in (p, q, p, q):
        assert engine.evaluate(problem).z == pytest.approx(FastEngine().evaluate(problem).z, rel=1e-9)
    assert stability.evaluate(p).z != pytest.approx(stability.evaluate(q).z, rel=1e-6)


def test_an_empty_batch_and_bad_rows():
    p = random_problem(1)
    out = stability.evaluate_batch(p, np.zeros((0, 6)))
    assert out.z.shape == out.feasible.shape == (0,)
    for bad, what in (
        (np.zeros((3, 5)), r"shape \(n, 6\), got \(3, 5\)"),
        ([[0, 0, math.nan, 0, 0, 0]], "finite"),
        (np.array([[0, 0, math.inf, 0, 0, 0]]), "finite"),
        ("gravity", "got str"),
        ([[1, 2, 3]], "shape"),
    ):
        for call in (stability.evaluate_batch, stability.equilibrium_batch):
            with pytest.raises(GrasplessError, match=what) as err:
                call(p, bad)
            assert err.value.field == "known_wrenches"
    with pytest.raises(GrasplessError, match="Expected a stability.Problem"):
        stability.evaluate_batch("problem", np.zeros((1, 6)))
    with pytest.raises(GrasplessError) as err:
        p.with_known_wrench([0, 0, -9.8])
    assert err.value.field == "known_wrench"


def test_with_known_wrench_shares_the_layout_only():
    p = random_problem(3)
    q = p.with_known_wrench(-p.known_wrench)
    assert q.contacts is p.contacts and q.layout_memo is p.layout_memo and q.memo is not p.memo
    assert np.array_equal(q.known_wrench, -p.known_wrench)
    assert np.array_equal(p.known_wrench, random_problem(3).known_wrench)


def test_explicit_directions_apart_by_less_than_print_precision_are_two_layouts():
    """The layout key holds explicit directions' values bit for bit (a repr of numpy rows rounds
    them: two problems 4e-9 apart shared the first one's rays; found in review)."""
    from stability.problem import clear_layouts

    base = random_problem(1)
    rng = np.random.default_rng(0)
    u = rng.normal(size=(40, 6))
    u = np.round(np.sign(u) * (0.2 + np.abs(u)), 7)
    clear_layouts()
    p1 = dataclasses.replace(base, directions=[r + 2e-9 for r in u])
    p2 = dataclasses.replace(base, directions=[r - 2e-9 for r in u])
    assert p1.layout_memo is not p2.layout_memo
    assert dataclasses.replace(p2).layout_memo is p2.layout_memo  # the same values: one layout
    z2 = FastEngine().evaluate(p2)
    clear_layouts()
    fresh = FastEngine().evaluate(dataclasses.replace(base, directions=[r - 2e-9 for r in u]))
    assert z2.z == fresh.z and np.array_equal(z2.directions, fresh.directions)
