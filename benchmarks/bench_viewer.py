"""The 3D plan viewer's page: its size and the time to its first frame in headless Chromium.

Run from the repo root::

    .venv/bin/python benchmarks/bench_viewer.py            # 50 pivot segments with two fingers, and the demo plans
    .venv/bin/python benchmarks/bench_viewer.py --quick    # 5 segments, 1 load, short plans

The 50-segment plan is pivot_walk's plan (one pivot segment of two Pinocchio fingers, 225 poses)
repeated 50 times, each copy moved 0.4 m further along x (the issue's size: 50 segments, two
fingers, every pose with its finger links and nominal contact forces). The first frame is timed
from the navigation's start to the viewer's first render (``window.graspless.ready``), median of
5 loads, network off. Prints a table and writes ``benchmarks/results/viewer.json`` and a screenshot
of each demo plan's page at its middle frame (``viewer_<scenario>.png``).
"""

from __future__ import annotations

import argparse
import copy
import json
import shutil
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from bench_stability import cpu_name  # noqa: E402
from planner.cli import main as cli  # noqa: E402
from planner.cli.view import viewed_scenario, page  # noqa: E402

SCENARIOS = ROOT / "examples" / "scenarios"


def repeated(plan: dict, copies: int, step: float) -> dict:
    """``plan`` with its segments repeated ``copies`` times, copy i moved by i·step [m] along x."""
    out = copy.deepcopy(plan)
    out["segments"] = []
    for i in range(copies):
        for s in copy.deepcopy(plan["segments"]):
            for p in s["poses"]:
                p[0] += i * step
            for phase in s.get("phases", []):
                for base in phase["finger_bases"]:
                    base[0] += i * step
            out["segments"].append(s)
    out["rests"] = []
    return out


def first_frame_s(path: Path, loads: int, screenshot: Path | None = None) -> float:
    """Median seconds from the navigation's start to the first render, over ``loads`` fresh pages
    (and a screenshot of the middle frame, if asked)."""
    from playwright.sync_api import sync_playwright

    times = []
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=shutil.which("chromium"), args=[
            "--no-sandbox", "--disable-gpu", "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
            "--disable-background-networking", "--no-first-run"])
        try:
            for _ in range(loads):
                context = browser.new_context(viewport={"width": 1200, "height": 800}, offline=True)
                tab = context.new_page()
                start = time.perf_counter()
                tab.goto(path.as_uri())
                tab.wait_for_function("window.graspless && window.graspless.ready", timeout=60_000)
                times.append(time.perf_counter() - start)
                if screenshot is not None:
                    tab.evaluate("window.graspless.show(Math.floor(window.graspless.frames / 2))")
                    tab.screenshot(path=str(screenshot))
                    screenshot = None
                context.close()
        finally:
            browser.close()
    return statistics.median(times)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="5 segments, 1 load")
    parser.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "results")
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    copies, loads = (5, 1) if args.quick else (50, 5)
    import subprocess

    if shutil.which("chromium") is None:
        print("bench_viewer.py needs Debian's chromium: apt-get install chromium", file=sys.stderr)
        return 2
    browser = subprocess.run([shutil.which("chromium"), "--version"], capture_output=True, text=True).stdout.strip()
    print(f"machine: {cpu_name()}; first frame: median of {loads} loads in headless {browser} (SwiftShader)")
    rows = {}
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        # on budgets (search work units), the demo's or the tests' smaller ones: the same plans on any machine
        for name, budget in (("push_around_wall", "1000" if args.quick else "60000"),
                             ("pivot_walk", "400" if args.quick else "3000")):
            plan_file, html = tmp / f"{name}.json", tmp / f"{name}.html"
            assert cli(["plan", str(SCENARIOS / f"{name}.toml"), "--budget", budget, "-o", str(plan_file),
                        "--html", str(html)]) == 0
            plan = json.loads(plan_file.read_text())
            rows[name] = {"segments": len(plan["segments"]), "poses": sum(len(s["poses"]) for s in plan["segments"]),
                          "html_mb": html.stat().st_size / 1e6,
                          "first_frame_s": first_frame_s(html, loads, args.out / f"viewer_{name}.png")}
        big = repeated(json.loads((tmp / "pivot_walk.json").read_text()), copies, 0.4)
        started = time.perf_counter()
        text = page(big, viewed_scenario(big["scenario"]), f"pivot_walk x {copies}")
        write_s = time.perf_counter() - started
        html = tmp / "big.html"
        html.write_text(text, encoding="utf-8")
        rows[f"{copies} pivot segments, two fingers"] = {
            "segments": len(big["segments"]), "poses": sum(len(s["poses"]) for s in big["segments"]),
            "html_mb": html.stat().st_size / 1e6, "first_frame_s": first_frame_s(html, loads), "write_s": write_s}
    print("| plan | segments | poses | HTML (target < 5 MB) | first frame (target < 2 s) |")
    print("|---|---|---|---|---|")
    for name, row in rows.items():
        print(f"| {name} | {row['segments']} | {row['poses']} | {row['html_mb']:.2f} MB | {row['first_frame_s']:.2f} s |")
    args.out.mkdir(parents=True, exist_ok=True)
    out = args.out / ("viewer_quick.json" if args.quick else "viewer.json")
    out.write_text(json.dumps({"machine": cpu_name(), "browser": browser, "loads": loads, **rows}, indent=1) + "\n")
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
