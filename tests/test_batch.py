"""evaluate_many and the threshold query."""

import math

import numpy as np
import pytest

import stability
from conftest import PAPER
from stability.generators import random_problem


def test_evaluate_many_in_processes_matches_one_by_one():
    problems = [random_problem(seed, directions={"sphere": 16}) for seed in range(12)]
    problems += [stability.load_problem(PAPER / "two_point_push.json")]
    alone = [stability.evaluate(p) for p in problems]
    batch = stability.evaluate_many(problems, workers=2, chunksize=3)
    assert len(batch) == len(problems)
    for a, b in zip(alone, batch):
        assert a.feasible == b.feasible
        assert (math.isnan(a.z) and math.isnan(b.z)) or a.z == pytest.approx(b.z, rel=1e-9)
        if a.feasible:
            assert a.internal_force_unbounded == b.internal_force_unbounded
    assert stability.evaluate_many(problems[:3], workers=1, method="brute_force")[2].method == "brute_force"


def test_evaluate_many_rejects_what_is_not_a_problem():
    with pytest.raises(stability.GrasplessError, match=r"problems\[1\]"):
        stability.evaluate_many([random_problem(0), "stationary.json"])


@pytest.mark.parametrize("name", ["stationary", "two_point_push", "rotation_cor_vertices_boundary", "one_point_push"])
def test_threshold_answers_like_the_full_value(name):
    problem = stability.load_problem(PAPER / f"{name}.json")
    z = stability.evaluate(problem, method="brute_force").z
    for t in (0.0, 0.5 * z, max(z - 1e-6, 0.0), z + 1e-6, 2 * z + 0.1):  # z is never below 0: nor is a threshold
        r = stability.evaluate(problem, threshold=t)
        assert r.meets_threshold == (z >= t), (t, z)
        if r.meets_threshold:
            assert r.z >= t - 1e-12 and r.z <= z + 1e-9  # a proven lower bound
        else:
            assert z - 1e-9 <= r.z < t  # the value of a direction below t: an upper bound on z
        if r.z_exact:
            assert r.z == pytest.approx(z, rel=1e-9, abs=1e-12)


def test_threshold_on_an_infeasible_problem_is_no():
    r = stability.evaluate(stability.Problem(np.eye(6), [0, 0, -9.8, 0, 0, 0]), threshold=0.0)
    assert r.meets_threshold is False and not r.feasible


def test_threshold_at_the_value_itself_and_with_per_direction():
    problem = stability.load_problem(PAPER / "two_point_push.json")
    ref = stability.evaluate(problem, method="brute_force")
    for t in (ref.z, stability.evaluate(problem).z):
        assert stability.evaluate(problem, threshold=t).meets_threshold
        assert stability.evaluate(problem, threshold=t, method="brute_force").meets_threshold
    r = stability.evaluate(problem, threshold=2 * ref.z + 0.1, per_direction=True)
    assert r.meets_threshold is False and r.z_exact and r.direction_exact.all()
    assert r.z == pytest.approx(ref.z, rel=1e-9)
    np.testing.assert_allclose(r.direction_values, ref.direction_values, rtol=1e-7, atol=1e-9)


def test_no_contact_and_no_known_wrench_is_z_zero():
    problem = stability.Problem(np.eye(6), np.zeros(6), directions={"sphere": 12})
    for method in ("fast", "brute_force"):
        r = stability.evaluate(problem, method=method)
        assert r.feasible and r.z == 0.0
