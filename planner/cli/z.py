"""``graspless z FILE... [--json]``: the stability measure of problem files and of scene files (an
``[object]`` table: the problem is built through coal and Pinocchio, imported only then)."""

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
from stability.problem_file import problem_from_dict, read_document


def format_z(z: float) -> str:
    if math.isnan(z):
        return "-"
    return "inf" if math.isinf(z) else f"{z:.4f}"


def load(path: str) -> stability.Problem:
    """The problem of a problem file, or of a scene file built through its geometry."""
    data = read_document(path)
    if is_scene(data):
        from robots.scene_file import load_scene  # coal and Pinocchio: only for scenes

        return load_scene(data, name=path).problem()
    try:
        return problem_from_dict(data)
    except GrasplessError as exc:
        raise exc.within(source=path) from None


def run(args: argparse.Namespace) -> int:
    if args.max_pieces < 1:
        raise GrasplessError(f"Expected at least 1 piece, got {args.max_pieces}", "--max-pieces")
    problems = [load(path) for path in args.files]
    rows = []
    for path, problem in tqdm(
        list(zip(args.files, problems)), desc="z", unit="file", disable=None if len(problems) > 1 else True, leave=False
    ):
        start = time.perf_counter()
        try:
            # JSON lists every z_i, so compute them all exactly; the table needs only z.
            result = stability.evaluate(problem, method=args.method, per_direction=args.json,
                                        max_pieces=args.max_pieces, progress=len(problems) == 1)
        except GrasplessError as exc:
            raise exc.within(source=path) from None
        rows.append((path, result, time.perf_counter() - start))
    for path, problem in zip(args.files, problems):
        if problem.merged_points:
            print(f"graspless: note: {path}: merged {problem.merged_points} duplicate contact point"
                  f"{'s' if problem.merged_points > 1 else ''} (same place, cone and motion as an earlier one)",
                  file=sys.stderr)
    if args.json:
        for (path, result, seconds), problem in zip(rows, problems):
            print(json.dumps({"file": path, **result.to_dict(), "merged_points": problem.merged_points,
                              "time_s": round(seconds, 6)}))
        return 0
    width = max(len("file"), *(len(p) for p, _, _ in rows))
    header = f"{'file':<{width}}  {'feasible':>8}  {'z':>8}  {'pieces':>9}  {'points':>6}  {'internal':>8}  {'time':>8}"
    print(header)
    print("-" * len(header))
    for path, r, seconds in rows:
        pieces = f"{len(r.pieces)}/{r.candidate_pieces}"
        internal = "yes" if r.internal_force_unbounded else "no"
        feasible = "yes" if r.feasible else "no"
        print(
            f"{path:<{width}}  {feasible:>8}  {format_z(r.z):>8}  {pieces:>9}  {len(r.points):>6}  "
            f"{internal:>8}  {seconds * 1e3:>6.1f}ms"
        )
    return 0
