"""``graspless z FILE... [--json] [--radius] [--pieces RULE]``: the stability measure of problem files
and of scene files (an ``[object]`` table: the problem is built through coal and Pinocchio, imported
only then), and with ``--radius`` the stability radius r* with its certified bounds; ``--pieces``
overrides the files' rule of measuring each ray (``union``, ``admissible`` or ``rigid``)."""

from __future__ import annotations

import argparse
import json
import math
import sys
import time

from tqdm import tqdm

import stability
from robots.scene_keys import is_scene
from stability import GrasplessError
from stability.documents import read_document
from stability.problem_file import problem_from_dict


def format_z(z: float) -> str:
    """``z`` for a table or a result line: 4 decimals, ``inf``, or ``-`` for NaN (no value)."""
    if math.isnan(z):
        return "-"
    return "inf" if math.isinf(z) else f"{z:.4f}"


def load(path: str) -> stability.Problem:
    """The problem of the problem file ``path``, or of the scene file ``path`` built through its
    geometry."""
    data = read_document(path)
    if is_scene(data):
        from robots.scene_file import load_scene  # coal and Pinocchio: only for scenes

        return load_scene(data, name=path).problem()
    try:
        return problem_from_dict(data)
    except GrasplessError as exc:
        raise exc.within(source=path) from None


def run(args: argparse.Namespace) -> int:
    """Run ``graspless z`` on the parsed ``args``: evaluate z (and with ``--radius`` the stability
    radius r*) of every file and print a table, or one JSON object per file; returns 0."""
    if args.max_pieces < 1:
        raise GrasplessError(f"Expected at least 1 piece, got {args.max_pieces}", "--max-pieces")
    if not (args.tol >= 0.0 and math.isfinite(args.tol)):
        raise GrasplessError(f"Expected a finite tolerance >= 0, got {args.tol}", "--tol")
    if not args.time_limit >= 0.0:
        raise GrasplessError(f"Expected a time limit >= 0 s, got {args.time_limit}", "--time-limit")
    rule = None if args.pieces is None else stability.Pieces.parse(args.pieces, "--pieces")
    problems = [load(path) for path in args.files]
    rows = _evaluate(args, problems, rule)
    for path, problem in zip(args.files, problems):
        if problem.merged_points:
            print(f"graspless: note: {path}: merged {problem.merged_points} duplicate contact point"
                  f"{'s' if problem.merged_points > 1 else ''} (same place, cone and motion as an earlier one)",
                  file=sys.stderr)
    if args.json:
        for (path, result, seconds, radius), problem in zip(rows, problems):
            extra = {} if radius is None else {"radius": radius.to_dict()}
            print(json.dumps({"file": path, **result.to_dict(), "merged_points": problem.merged_points,
                              "time_s": round(seconds, 6), **extra}))
        return 0
    _print_table(rows, args.radius)
    return 0


def _evaluate(args: argparse.Namespace, problems: list[stability.Problem], rule) -> list[tuple]:
    """(file, result, seconds, radius or None) of each of ``problems``, measured as ``args`` ask."""
    rows = []
    for path, problem in tqdm(
        list(zip(args.files, problems)), desc="z", unit="file", disable=None if len(problems) > 1 else True, leave=False
    ):
        start = time.perf_counter()
        try:
            # JSON lists every z_i, so compute them all exactly; the table needs only z.
            result = stability.evaluate(problem, method=args.method, pieces=rule, per_direction=args.json,
                                        max_pieces=args.max_pieces, progress=len(problems) == 1)
        except GrasplessError as exc:
            raise exc.within(source=path) from None
        seconds = time.perf_counter() - start
        radius = None
        if args.radius:
            try:
                radius = stability.radius(problem, tol=args.tol, time_limit=args.time_limit,
                                          method=args.method, pieces=rule, max_pieces=args.max_pieces)
            except GrasplessError as exc:
                raise exc.within(source=path) from None
        rows.append((path, result, seconds, radius))
    return rows


def _print_table(rows: list[tuple], with_radius: bool) -> None:
    """Print the table of ``rows`` (:func:`_evaluate`), with the r* columns if ``with_radius``."""
    width = max(len("file"), *(len(p) for p, *_ in rows))
    header = (f"{'file':<{width}}  {'feasible':>8}  {'z':>8}  {'rule':>10}  {'pieces':>9}  {'points':>6}  "
              f"{'internal':>8}  {'time':>8}")
    if with_radius:
        header += f"  {'r* lo':>10}  {'r* hi':>10}  {'certified':>9}  {'r* time':>8}"
    print(header)
    print("-" * len(header))
    for path, r, seconds, radius in rows:
        pieces = f"{len(r.pieces)}/{r.candidate_pieces}"
        internal = "yes" if r.internal_force_unbounded else "no"
        feasible = "yes" if r.feasible else "no"
        line = (f"{path:<{width}}  {feasible:>8}  {format_z(r.z):>8}  {r.pieces_rule.value:>10}  {pieces:>9}  "
                f"{len(r.points):>6}  {internal:>8}  {seconds * 1e3:>6.1f}ms")
        if radius is not None:
            certified = "yes" if radius.certified else "no"
            line += (f"  {format_radius(radius.lo):>10}  {format_radius(radius.hi):>10}  {certified:>9}  "
                     f"{radius.time_s * 1e3:>6.1f}ms")
        print(line)


def format_radius(r: float) -> str:
    """A bound ``r`` of the stability radius r* for the table: 8 decimals, ``inf``, or ``-`` for
    NaN."""
    if math.isnan(r):
        return "-"
    return "inf" if math.isinf(r) else f"{r:.8f}"
