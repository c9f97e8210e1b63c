"""The ``graspless`` command line.

``graspless z FILE... [--json]`` evaluates the stability measure of problem files and of scene
files (an ``[object]`` table: the problem is built through coal and Pinocchio). Invalid input
exits with status 2 and one line on stderr naming the file and the field; nothing else is
written, since every file is read and checked before any result is printed.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from collections.abc import Sequence

from tqdm import tqdm

import robots
import stability
from robots.scene_file import is_scene
from stability import GrasplessError
from stability.problem_file import problem_from_dict, read_document


class _Parser(argparse.ArgumentParser):
    """An argument parser whose usage errors are one line and exit 2."""

    def error(self, message: str) -> None:  # type: ignore[override]
        raise GrasplessError(f"{message} (see '{self.prog} --help')")


def _parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="graspless", description="Stability measure and planning for graspless manipulation.")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    z = sub.add_parser("z", help="evaluate the stability measure z of problem or scene files (JSON or TOML)")
    z.add_argument("files", nargs="+", metavar="FILE", help="problem or scene files (.json or .toml)")
    z.add_argument("--json", action="store_true", help="print one JSON object per file instead of a table")
    z.add_argument(
        "--method", choices=sorted(stability.METHODS), default="fast", help="LP backend (default: fast)"
    )
    return parser


def _format_z(z: float) -> str:
    if math.isnan(z):
        return "-"
    return "inf" if math.isinf(z) else f"{z:.4f}"


def load(path: str) -> stability.Problem:
    """The problem of a problem file, or of a scene file built through its geometry."""
    data = read_document(path)
    if is_scene(data):
        return robots.load_scene(data, name=path).problem()
    try:
        return problem_from_dict(data)
    except GrasplessError as exc:
        raise exc.within(source=path) from None


def command_z(args: argparse.Namespace) -> int:
    problems = [load(path) for path in args.files]
    rows = []
    for path, problem in tqdm(
        list(zip(args.files, problems)), desc="z", unit="file", disable=None if len(problems) > 1 else True, leave=False
    ):
        start = time.perf_counter()
        # JSON lists every z_i, so compute them all exactly; the table needs only z.
        result = stability.evaluate(problem, method=args.method, per_direction=args.json)
        rows.append((path, result, time.perf_counter() - start))
    if args.json:
        for path, result, seconds in rows:
            print(json.dumps({"file": path, **result.to_dict(), "time_s": round(seconds, 6)}))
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
            f"{path:<{width}}  {feasible:>8}  {_format_z(r.z):>8}  {pieces:>9}  {len(r.points):>6}  "
            f"{internal:>8}  {seconds * 1e3:>6.1f}ms"
        )
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Run the CLI; returns the exit status (0 success, 2 invalid input)."""
    try:
        args = _parser().parse_args(argv)
        return {"z": command_z}[args.command](args)
    except GrasplessError as exc:
        print(f"graspless: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
