"""Batches of problems, spread over processes."""

from __future__ import annotations

import os
from collections.abc import Iterable
from concurrent.futures import ProcessPoolExecutor

from tqdm import tqdm

from .errors import GrasplessError
from .measure import evaluate
from .problem import Problem
from .result import Result
from .validation import check_integer


def _evaluate(args: tuple[Problem, dict]) -> Result:
    problem, options = args
    result = evaluate(problem, **options)
    result.internal_force_unbounded  # computed here, in the worker, not in the parent
    return result


def evaluate_many(
    problems: Iterable[Problem],
    *,
    workers: int = 1,
    progress: bool = False,
    chunksize: int | None = None,
    **options,
) -> list[Result]:
    """Evaluate many problems, in order, on ``workers`` processes.

    Parameters
    ----------
    problems:
        The problems (each evaluated as by :func:`stability.evaluate`).
    workers:
        Processes to use; 1 evaluates in this process (sharing its geometry caches), 0 means one
        per CPU.
    progress:
        Show a progress bar (tqdm, on stderr).
    chunksize:
        Problems handed to a worker at a time (default: spread evenly, at most 64). Problems of one
        geometry in one chunk share that worker's caches.
    **options:
        Passed to :func:`stability.evaluate` (``method``, ``threshold``, ``per_direction``).

    Returns
    -------
    list[Result]
        One result per problem, in the order given.
    """
    problems = list(problems)
    for i, p in enumerate(problems):
        if not isinstance(p, Problem):
            raise GrasplessError(f"Expected a stability.Problem, got {type(p).__name__}", f"problems[{i}]")
    workers = check_integer(workers, "workers", minimum=0)
    workers = workers or os.cpu_count() or 1
    bar = tqdm(total=len(problems), desc="z", unit="problem", disable=not progress)
    try:
        if workers == 1 or len(problems) <= 1:
            results = []
            for p in problems:
                results.append(evaluate(p, **options))
                bar.update()
            return results
        if chunksize is None:
            chunksize = max(1, min(64, len(problems) // (4 * workers)))
        with ProcessPoolExecutor(max_workers=workers) as pool:
            results = []
            for result in pool.map(_evaluate, [(p, options) for p in problems], chunksize=chunksize):
                results.append(result)
                bar.update()
            return results
    finally:
        bar.close()
