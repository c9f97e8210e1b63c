import contextlib
import json
import os
import shutil
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PAPER = ROOT / "examples" / "paper"


@pytest.fixture
def paper_dir() -> Path:
    return PAPER


def set_field(data, path, value):
    """Set ``data[path[0]][path[1]]...`` to ``value`` in place (``KeyError``: delete that field)."""
    *keys, last = path
    for k in keys:
        data = data[k]
    if value is KeyError:
        del data[last]
    else:
        data[last] = value


def write_plan(scenario: str, path: Path, *, budget: int) -> dict:
    """``graspless plan examples/scenarios/<scenario>.toml --budget budget -o path``; the plan file
    as a dict: one counted run [work units], the same plan on any machine and under any load."""
    from planner.cli import main

    args = ["plan", str(ROOT / "examples" / "scenarios" / f"{scenario}.toml"), "-o", str(path)]
    assert main([*args, "--budget", str(budget)]) == 0, f"{scenario}: no plan on a budget of {budget}"
    return json.loads(Path(path).read_text())


def assert_forces_balance(segment: dict, weight: float) -> None:
    """At every written pose of the plan file's ``segment`` its forces and their moments about the
    COM balance gravity of ``weight`` [N] (in the object's own frame, where the plan writes them)
    to 1e-5 of the weight."""
    import numpy as np
    import pinocchio as pin

    assert len(segment["forces"]) == len(segment["poses"])
    for pose, field in zip(segment["poses"], segment["forces"]):
        assert field is not None
        total = np.zeros(6)
        for c in field["contacts"]:
            for p, f in zip(c["points_in_object"], c["forces_in_object"]):
                total += np.concatenate([f, np.cross(p, f)])
        qx, qy, qz, qw = pose[3:]
        rotation = pin.Quaternion(qw, qx, qy, qz).normalized().toRotationMatrix()
        gravity = rotation.T @ np.array([0.0, 0.0, -weight])  # the object frame's
        assert total[:3] == pytest.approx(-gravity, abs=1e-5 * weight)
        assert total[3:] == pytest.approx(np.zeros(3), abs=1e-5 * weight)


#: Budgets [work units] that plan the shipped scenarios the tests read plans of, each with its
#: seed (the scenario's), with margin and in well under a second of search. push_around_wall: its
#: first plan (z 1.0332, 6 segments, a re-placement on the way) from ~500 units; the certified
#: plans from 2500 are weaves of 20 to 30 segments, which make the fuzzing tests twice as slow. pivot_walk's and flip_then_push's
#: first paths take ~200 units, paper_push's lifted direct motion ~200, push_along_wall's ~30.
PLAN_BUDGETS = {"push_around_wall": 1000, "pivot_walk": 400, "flip_then_push": 1000, "paper_push": 1000,
                "push_along_wall": 300}


@contextlib.contextmanager
def offline_page(chromium: str, width: int, height: int, *args: str):
    """A page of headless Chromium with the network off, and the console errors and the requests
    to other hosts it logs (``errors``, ``requests``: lists, filled while the block runs);
    ``args``: more Chromium flags."""
    from playwright.sync_api import sync_playwright

    errors, requests = [], []
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=chromium, args=[
            "--no-sandbox", "--disable-gpu", "--disable-background-networking", "--no-first-run", *args])
        try:
            context = browser.new_context(viewport={"width": width, "height": height}, offline=True)
            page = context.new_page()
            page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
            page.on("pageerror", lambda e: errors.append(str(e)))
            page.on("request", lambda r: None if r.url.startswith(("file:", "data:", "blob:")) else requests.append(r.url))
            yield page, errors, requests
        finally:
            browser.close()


@pytest.fixture(scope="session")
def chromium() -> str:
    """Debian's Chromium for the browser tests, installed with apt when missing and allowed (CI runs
    as root on a clean machine)."""
    path = shutil.which("chromium")
    if path is None and hasattr(os, "geteuid") and os.geteuid() == 0 and shutil.which("apt-get"):
        env = {**os.environ, "DEBIAN_FRONTEND": "noninteractive"}
        subprocess.run(["apt-get", "update", "-qq"], check=True, env=env, capture_output=True)
        subprocess.run(["apt-get", "install", "-y", "-qq", "chromium"], check=True, env=env, capture_output=True)
        path = shutil.which("chromium")
    if path is None:
        pytest.fail("the browser tests need Debian's chromium: apt-get install chromium")
    return path
