"""Batches of tasks, spread over local processes or an existing Dask cluster.

:func:`run_tasks` is the one executor of graspless: ``evaluate_many``, ``graspless sweep`` and
``graspless bench`` all hand it a module-level function and a list of picklable inputs. A task
that raises, or whose worker process dies, comes back as a :class:`TaskFailure` that carries its
input: it is reported, never lost, and the other tasks still run.
"""

from __future__ import annotations

import multiprocessing
import os
import signal
import time
from collections.abc import Callable, Iterable, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from typing import Any

from tqdm import tqdm

from .backends.fast import clear_caches
from .errors import GrasplessError
from .measure import evaluate
from .problem import Problem, check_problem
from .result import Result
from .validation import check_integer, check_list


#: Problems per task of :func:`evaluate_many` (fixed, so that results do not depend on the workers).
CHUNK = 16
#: [s] How long a Dask scheduler given by address may take to have a worker.
WORKERS_TIMEOUT_S = 30.0


@dataclass(frozen=True)
class TaskFailure:
    """A task that raised or whose worker died: its position in the batch, its input, the error."""

    index: int
    input: Any
    error: str  # "ExceptionType: message", one line

    def __str__(self) -> str:
        return f"task {self.index} failed: {self.error}"


class BatchError(GrasplessError):
    """Some tasks of a batch failed; ``failures`` holds each one with its input.

    ``failures`` are the :class:`TaskFailure` of the batch (the message shows the first and counts
    the others); ``field`` and ``source`` are as for :class:`GrasplessError`: the dotted path of the
    field concerned (e.g. ``"problems"``) and the file it was read from.
    """

    def __init__(self, failures: Sequence[TaskFailure], field: str | None = None, source: str | None = None):
        self.failures = list(failures)
        first = self.failures[0] if self.failures else None
        more = f" (and {len(self.failures) - 1} more)" if len(self.failures) > 1 else ""
        super().__init__(f"{first}{more}" if first else "no task failed", field, source)

    def within(self, prefix: str | None = None, source: str | None = None) -> GrasplessError:
        """A :class:`BatchError` copy with the same ``failures``, its field nested under ``prefix``
        and its source set to ``source`` (see :meth:`GrasplessError.within`)."""
        copy = super().within(prefix, source)
        return BatchError(self.failures, copy.field, copy.source)


def describe_error(exc: BaseException) -> str:
    """``"Type: message"`` of the exception ``exc`` on one line, with a hint where the fix is known."""
    text = " ".join(str(exc).split()) or repr(exc)
    if isinstance(exc, ModuleNotFoundError):
        text += " (are graspless and its dependencies installed where the workers run?)"
    return f"{type(exc).__name__}: {text}"


def run_tasks(
    fn: Callable[[Any], Any],
    items: Iterable[Any],
    *,
    workers: int = 1,
    dask: Any = None,
    progress: bool = False,
    desc: str = "tasks",
    unit: str = "task",
    sizes: Sequence[int] | None = None,
) -> list[Any]:
    """``[fn(item) for item in items]``, in order, each entry a result or a :class:`TaskFailure`.

    ``fn`` is a module-level function (workers import it by name) and ``items`` the tasks'
    inputs (picklable). ``workers`` is the number of local processes: 1 (the default) runs the
    tasks in this process, 0 means one per CPU; it is ignored with ``dask``, the address of an
    existing Dask scheduler (``"tcp://host:8786"``) or a ``distributed.Client``: the tasks then
    run on that cluster instead. ``progress`` shows a progress bar (tqdm, on stderr) of ``desc``
    in ``unit`` (default ``"tasks"`` in ``"task"``), counting ``sizes`` for each task (e.g. the
    points of a chunk; default 1 each).
    """
    items = list(items)
    sizes = [1] * len(items) if sizes is None else list(sizes)
    if len(sizes) != len(items):
        raise GrasplessError(f"Expected {len(items)} sizes, got {len(sizes)}", "sizes")
    workers = check_integer(workers, "workers", minimum=0) or os.cpu_count() or 1
    client, own = _client(dask) if dask is not None else (None, False)  # refuse a bad address before any work
    bar = tqdm(total=sum(sizes), desc=desc, unit=unit, disable=None if progress else True, leave=False)
    try:
        if client is not None:
            return _on_dask(fn, items, client, bar, sizes)
        if workers == 1 or len(items) <= 1:
            return [_in_process(fn, i, item, bar, sizes[i]) for i, item in enumerate(items)]
        return _on_processes(fn, items, workers, bar, sizes)
    finally:
        bar.close()
        if own:
            client.close()


def _in_process(fn, index: int, item, bar, size: int):
    try:
        return fn(item)
    except Exception as exc:  # reported with its input, the batch goes on
        return TaskFailure(index, item, describe_error(exc))
    finally:
        bar.update(size)


def _on_processes(fn, items: list, workers: int, bar, sizes: list[int]) -> list:
    """A pool of fresh (spawned) processes; when a worker dies, the tasks it took down are rerun
    one process each, so that only the task that kills its process is reported."""
    results: list[Any] = [None] * len(items)
    orphans = _pool_run(fn, items, range(len(items)), min(workers, len(items)), results, bar, sizes)
    for i in orphans:
        if _pool_run(fn, items, [i], 1, results, bar, sizes):
            results[i] = TaskFailure(i, items[i], "the worker process died running this task (a crash in native "
                                                  "code, or out of memory)")
            bar.update(sizes[i])
    return results


def _pool_run(fn, items: list, indices: Iterable[int], workers: int, results: list, bar, sizes) -> list[int]:
    """Run ``indices`` on a new pool; returns those lost to a dead worker."""
    context = multiprocessing.get_context("spawn")  # no inherited OMPL/coal threads or locks
    lost = []
    with ProcessPoolExecutor(max_workers=workers, mp_context=context, initializer=_ignore_interrupts) as pool:
        try:
            pending: dict[Future, int] = {pool.submit(fn, items[i]): i for i in indices}
            while pending:
                done, _ = wait(pending, return_when=FIRST_COMPLETED)
                for future in done:
                    i = pending.pop(future)
                    try:
                        results[i] = future.result()
                    except BrokenProcessPool:
                        lost.append(i)
                        continue
                    except Exception as exc:
                        results[i] = TaskFailure(i, items[i], describe_error(exc))
                    bar.update(sizes[i])
        except KeyboardInterrupt:  # Ctrl-C: stop now, not after the queued tasks
            processes = list((getattr(pool, "_processes", None) or {}).values())  # shutdown forgets them
            for process in processes:
                process.terminate()
            pool.shutdown(wait=True, cancel_futures=True)  # joins the pool's thread: its queues are released
            raise
    return sorted(lost)


def _ignore_interrupts() -> None:
    """Workers leave Ctrl-C to the parent, which stops them (no traceback from each worker)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _on_dask(fn, items: list, client: Any, bar, sizes: list[int]) -> list:
    """Submit every task and collect them as they finish. When the cluster has had no worker for
    :data:`WORKERS_TIMEOUT_S` (all left, or none ever came), the tasks still waiting are cancelled
    and come back as lost: a run never waits forever."""
    from distributed import as_completed

    futures = client.map(fn, items, pure=False)
    index = {f.key: i for i, f in enumerate(futures)}
    results: list[Any] = [None] * len(items)
    done: set[int] = set()
    waiting = as_completed(futures, loop=client.loop)
    idle_since = None
    checked = time.monotonic()
    while not waiting.is_empty():
        batch = waiting.next_batch(block=False)
        if not batch:
            time.sleep(0.05)
            if time.monotonic() - checked >= 1.0:  # ask the scheduler about once a second
                checked = time.monotonic()
                idle_since = None if _workers(client) else (idle_since or checked)
                if idle_since is not None and checked - idle_since >= WORKERS_TIMEOUT_S:
                    for future in futures:
                        i = index[future.key]
                        if i not in done:
                            future.cancel()
                            results[i] = TaskFailure(i, items[i], "lost: the Dask cluster had no worker for "
                                                                  f"{WORKERS_TIMEOUT_S:g} s")
                            bar.update(sizes[i])
                    break
            continue
        for future in batch:
            i = index[future.key]
            if future.status == "finished":
                results[i] = future.result()
            elif future.status == "error":  # an exception in the task, or KilledWorker when it took down its workers
                results[i] = TaskFailure(i, items[i], describe_error(future.exception()))
            else:
                results[i] = TaskFailure(i, items[i], f"lost ({future.status}): the Dask scheduler or its workers "
                                                      f"went away")
            done.add(i)
            bar.update(sizes[i])
            future.release()
    return results


def _workers(client: Any) -> int:
    try:
        return len(client.scheduler_info().get("workers", {}))
    except Exception:  # the scheduler is gone: its futures are cancelled and come back as lost
        return 0


def _client(dask: Any) -> tuple[Any, bool]:
    """A ``distributed.Client`` for ``dask`` and whether this module opened it (and closes it)."""
    if not isinstance(dask, str):
        if not hasattr(dask, "map"):
            raise GrasplessError(f"Expected a Dask scheduler address or a distributed.Client, got "
                                 f"{type(dask).__name__}", "dask")
        return dask, False
    if not dask.strip():
        raise GrasplessError("Expected a Dask scheduler address such as tcp://127.0.0.1:8786, got ''", "dask")
    try:
        from distributed import Client
    except ImportError:
        raise GrasplessError("running on a Dask cluster needs dask.distributed: pip install 'graspless[dask]'",
                             "dask") from None
    try:
        client = Client(dask, timeout="10s", set_as_default=False)
    except Exception as exc:  # OSError, TimeoutError, TypeError for tls:// without a context, ...
        raise GrasplessError(f"cannot connect to the Dask scheduler at {dask!r}: {describe_error(exc)}",
                             "dask") from None
    try:
        client.wait_for_workers(1, timeout=WORKERS_TIMEOUT_S)
    except Exception:
        client.close()
        raise GrasplessError(f"the Dask scheduler at {dask!r} has no workers (none joined in "
                             f"{WORKERS_TIMEOUT_S:g} s)", "dask") from None
    return client, True


def _evaluate_chunk(args: tuple[list[Problem], dict]) -> list[Result]:
    problems, options = args
    clear_caches()  # a cold engine: the numbers do not depend on what this worker did before
    results = [evaluate(p, **options) for p in problems]
    for r in results:
        r.internal_force_unbounded  # computed here, in the worker, not in the parent
    return results


def evaluate_many(
    problems: Iterable[Problem],
    *,
    workers: int = 1,
    dask: Any = None,
    progress: bool = False,
    chunksize: int | None = None,
    **options,
) -> list[Result]:
    """Evaluate many ``problems`` (each as by :func:`stability.evaluate`), in order, on
    ``workers`` processes or a Dask cluster: a list of one :class:`Result` per problem, in the
    order given.

    ``workers`` is the number of processes to use: 1 (the default) evaluates in this process
    (sharing its geometry caches), 0 means one per CPU. ``dask``, a Dask scheduler address or
    ``distributed.Client``, evaluates on that cluster instead. ``progress`` shows a progress bar
    (tqdm, on stderr). ``**options`` are passed to :func:`stability.evaluate` (``method``,
    ``pieces``, ``threshold``, ``per_direction``).

    ``chunksize`` is the number of problems handed to a worker at a time (default
    :data:`CHUNK`). Each chunk starts on a cold engine and its problems share its caches, so
    local processes and Dask give identical numbers for the same chunks. In this process
    (``workers=1``) the engine stays warm across the whole batch: the same values to rounding
    (about 1e-15), often much sooner.

    Raises :class:`BatchError` when some problems could not be evaluated; its ``failures`` name
    each chunk's problems.
    """
    problems = check_list(problems, "problems", "stability.Problem")
    for i, p in enumerate(problems):
        check_problem(p, f"problems[{i}]")
    workers = check_integer(workers, "workers", minimum=0) or os.cpu_count() or 1
    if workers == 1 and dask is None:
        bar = tqdm(total=len(problems), desc="z", unit="problem", disable=not progress)
        with bar:
            return [_evaluate_one(p, options, bar) for p in problems]
    chunksize = check_integer(CHUNK if chunksize is None else chunksize, "chunksize", minimum=1)
    chunks = [problems[i:i + chunksize] for i in range(0, len(problems), chunksize)]
    outcomes = run_tasks(_evaluate_chunk, [(c, options) for c in chunks], workers=workers, dask=dask,
                         progress=progress, desc="z", unit="problem", sizes=[len(c) for c in chunks])
    failures = [TaskFailure(o.index, f"problems[{o.index * chunksize}:{o.index * chunksize + len(chunks[o.index])}]",
                            o.error) for o in outcomes if isinstance(o, TaskFailure)]
    if failures:
        raise BatchError(failures, "problems")
    return [r for chunk in outcomes for r in chunk]


def _evaluate_one(problem: Problem, options: dict, bar) -> Result:
    result = evaluate(problem, **options)
    bar.update()
    return result
