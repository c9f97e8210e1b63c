"""The documentation: it builds with warnings as errors (a public name without a docstring, or one
that leaves a parameter unnamed, is a warning), every code block of its pages and of the README
runs, every internal link of the built site resolves, and the file-format tables list exactly
the keys the readers accept.

Code blocks, by fence language:

- ``python``: executed, in one namespace per page, from the repository root;
- ``pycon``: a doctest (``>>>`` examples, their output compared with ``...`` as a wildcard);
- ``console``: each ``$ graspless ...`` line is run (exit status 0) and its output compared as a
  doctest's (``...`` a wildcard);
- ``toml`` / ``json``: parsed; a TOML block whose first line is ``# file: KIND`` is loaded by
  the reader of KIND (problem, scene, scenario, sweep);
- ``sh``: the README's ``make`` commands, which CI runs itself: each must name a Makefile target;
- ``text``: output, not code.

Any other language fails the test, so no block escapes it.
"""

from __future__ import annotations

import doctest
import html.parser
import importlib
import io
import json
import os
import re
import shlex
import subprocess
import sys
import time
import tomllib
from pathlib import Path
from urllib.parse import unquote, urlsplit

import pytest

from conftest import PLAN_BUDGETS, offline_page, write_plan

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
PAGES = sorted(p for p in DOCS.rglob("*.md") if not p.relative_to(DOCS).parts[0] in ("_build", "api", "auto_gallery"))
FLAGS = doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE
FENCE = re.compile(r"^(?P<indent> *)(?P<fence>```+)(?P<info>[^\n`]*)\n(?P<body>.*?)^(?P=indent)(?P=fence)[ \t]*$",
                   re.MULTILINE | re.DOTALL)
LANGUAGES = {"python", "pycon", "console", "toml", "json", "sh", "text"}


def blocks(path: Path) -> list[tuple[str, str, int]]:
    """(language, body, line) of every fenced block of a Markdown file; MyST directives
    (```` ```{name} ````) are not code."""
    text = path.read_text()
    return [(m["info"].strip(), m["body"], text.count("\n", 0, m.start()) + 1) for m in FENCE.finditer(text)
            if not m["info"].strip().startswith("{")]


# --- the build ---------------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def site(tmp_path_factory) -> Path:
    """The site built as `make docs` builds it (warnings are errors), into a temporary folder."""
    out = tmp_path_factory.mktemp("docs") / "html"
    started = time.perf_counter()
    run = subprocess.run([sys.executable, "-m", "sphinx", "-W", "--keep-going", "-q", "-b", "html", str(DOCS), str(out)],
                         cwd=ROOT, capture_output=True, text=True, timeout=600,
                         env={**os.environ, "MPLBACKEND": "Agg"})
    print(f"docs built in {time.perf_counter() - started:.1f} s")
    assert run.returncode == 0, f"sphinx-build failed:\n{run.stderr[-6000:]}"
    return out


def test_the_site_builds_without_a_warning(site):
    for page in ("index", "getting-started", "measure", "scenes", "planning", "sweeps", "benchmarks", "errors",
                 "formats/index", "formats/problem", "formats/scene", "formats/scenario", "formats/sweep",
                 "formats/plan", "api/stability", "api/robots", "api/planner", "auto_gallery/index"):
        assert (site / f"{page}.html").is_file(), page


class _Links(html.parser.HTMLParser):
    def __init__(self):
        super().__init__()
        self.links: list[str] = []
        self.ids: set[str] = set()

    def handle_starttag(self, tag, attrs):
        for key, value in attrs:
            if key == "id" and value:
                self.ids.add(value)
            if (key == "href" and tag in ("a", "link")) or (key == "src" and tag in ("img", "script")):
                if value:
                    self.links.append(value)


def test_every_internal_link_resolves(site):
    """Every relative href and src of every page: the file exists, and its anchor is an id there."""
    parsed: dict[Path, _Links] = {}

    def parse(path: Path) -> _Links:
        if path not in parsed:
            p = _Links()
            p.feed(path.read_text(errors="replace"))
            parsed[path] = p
        return parsed[path]

    broken = []
    pages = sorted(site.rglob("*.html"))
    assert len(pages) > 20
    for page in pages:
        for link in parse(page).links:
            parts = urlsplit(link)
            if parts.scheme or link.startswith("//"):
                continue
            target = (page.parent / unquote(parts.path)).resolve() if parts.path else page
            if not target.exists():
                broken.append(f"{page.relative_to(site)}: {link} (no such file)")
            elif parts.fragment and target.suffix == ".html" and unquote(parts.fragment) not in parse(target).ids:
                broken.append(f"{page.relative_to(site)}: {link} (no such anchor)")
    assert not broken, "\n".join(broken[:40])


def test_the_api_reference_has_every_public_name(site):
    sys.path.insert(0, str(DOCS / "_ext"))
    try:
        from docstring_check import public_objects
    finally:
        sys.path.remove(str(DOCS / "_ext"))
    ids = set()
    for package in ("stability", "robots", "planner"):
        p = _Links()
        p.feed((site / "api" / f"{package}.html").read_text())
        ids |= p.ids
    names = [name for name, _, _ in public_objects()]
    assert len(names) > 500
    missing = [name for name in names if name not in ids]
    assert not missing, missing[:20]


def test_the_site_fetches_nothing(site):
    """Offline: no page loads a script, a style sheet or an image from another host."""
    remote = []
    for page in site.rglob("*.html"):
        p = _Links()
        p.feed(page.read_text(errors="replace"))
        text = page.read_text(errors="replace")
        for src in re.findall(r'<(?:script|img)[^>]+src="([^"]+)"', text) + re.findall(
                r'<link[^>]+rel="stylesheet"[^>]+href="([^"]+)"', text):
            if urlsplit(src).scheme in ("http", "https") or src.startswith("//"):
                remote.append(f"{page.name}: {src}")
    assert not remote, remote[:10]
    assert list(site.rglob("tex-chtml*.js")) or list(site.rglob("tex-mml-chtml*.js")), "MathJax is not bundled"


def test_chromium_renders_the_site_offline(site, chromium, tmp_path):
    """Headless Chromium, network off, pages opened from disk: no request leaves the site, no
    console error, the maths is typeset by the bundled MathJax, the gallery's pictures load."""
    shown = {}
    with offline_page(chromium, 1200, 900) as (page, errors, requests):
        page.goto((site / "measure.html").as_uri())
        page.wait_for_function("document.querySelectorAll('mjx-container').length > 5", timeout=30_000)
        shown["maths"] = page.evaluate("document.querySelectorAll('mjx-container').length")
        page.screenshot(path=str(tmp_path / "measure.png"))
        page.goto((site / "auto_gallery" / "plot_push_plans.html").as_uri())
        page.wait_for_load_state("load")
        shown["images"] = page.evaluate(
            "[...document.images].filter(i => i.src.includes('sphx_glr') && i.naturalWidth > 100).length")
        page.goto((site / "index.html").as_uri())
        page.wait_for_load_state("load")
        shown["title"] = page.title()
    assert not errors and not requests, (errors, requests)
    assert shown["maths"] > 5 and shown["images"] >= 4 and "graspless" in shown["title"], shown


# --- the docstring rule ------------------------------------------------------------------------------------


def test_the_docstring_rule_finds_what_is_missing():
    sys.path.insert(0, str(DOCS / "_ext"))
    try:
        from docstring_check import problems
    finally:
        sys.path.remove(str(DOCS / "_ext"))

    def bare(x):
        pass

    def half(mass, length):
        """Something of ``mass`` [kg]."""

    def full(mass, length, *args, **kwargs):
        """Something.

        Args:
            mass: [kg].
            length: [m].
            *args: more.
            **kwargs: options.
        """

    class Plain:
        def __init__(self, size):
            """Make it."""

    assert problems(bare, "function") == ["no docstring"]
    assert problems(half, "function") == ["parameter length not named in the docstring"]
    assert problems(full, "function") == []
    assert problems(Plain, "class") == ["no docstring"]
    Plain.__doc__ = "A plain thing."
    assert problems(Plain, "class") == ["parameter size not named in the docstring"]
    Plain.__doc__ = "A plain thing of ``size`` [m]."
    assert problems(Plain, "class") == []


# --- the code blocks ---------------------------------------------------------------------------------------


def _graspless() -> str:
    return str(Path(sys.executable).parent / "graspless")


def _check_output(expected: str, got: str, where: str) -> None:
    checker = doctest.OutputChecker()
    if not checker.check_output(expected, got, FLAGS):
        raise AssertionError(f"{where}: output differs\n" + checker.output_difference(
            doctest.Example("", expected), got, FLAGS))


def _console(body: str, where: str) -> None:
    commands: list[tuple[str, list[str]]] = []
    for line in body.splitlines():
        if line.startswith("$ "):
            commands.append((line[2:], []))
        else:
            assert commands, f"{where}: a console block starts with '$ '"
            commands[-1][1].append(line)
    for command, expected in commands:
        args = shlex.split(command)
        assert args[0] == "graspless", f"{where}: only graspless commands run in the docs, got {command!r}"
        run = subprocess.run([_graspless(), *args[1:]], cwd=ROOT, capture_output=True, text=True, timeout=300,
                             env={**os.environ, "MPLBACKEND": "Agg"})
        assert run.returncode == 0, f"{where}: {command} exited {run.returncode}: {run.stderr[-2000:]}"
        if expected:
            _check_output("\n".join(expected) + "\n", run.stdout, f"{where}: {command}")


def _load(kind: str, body: str, where: str, tmp: Path) -> None:
    readers = {"problem": ("stability", "load_problem"), "scene": ("robots", "load_scene"),
               "scenario": ("planner.scenarios.modes", "load_any_scenario"), "sweep": ("robots.sweep", "load_sweep")}
    assert kind in readers, f"{where}: unknown file kind {kind!r}"
    path = tmp / f"{kind}.toml"
    path.write_text(body)
    module, name = readers[kind]
    getattr(importlib.import_module(module), name)(path)


def _makefile_targets() -> set[str]:
    return set(re.findall(r"^([a-z][\w-]*):", (ROOT / "Makefile").read_text(), re.MULTILINE))


@pytest.mark.parametrize("page", [*PAGES, ROOT / "README.md"], ids=lambda p: str(p.relative_to(ROOT)))
def test_every_code_block_runs(page, monkeypatch, tmp_path):
    monkeypatch.chdir(ROOT)
    monkeypatch.setenv("MPLBACKEND", "Agg")
    namespace: dict = {"__name__": f"docs:{page.name}"}
    found = blocks(page)
    for language, body, line in found:
        where = f"{page.relative_to(ROOT)}:{line}"
        assert language in LANGUAGES, f"{where}: a code block in {language or 'no language'}; use one of {sorted(LANGUAGES)}"
        if language == "python":
            exec(compile(body, where, "exec"), namespace)
        elif language == "pycon":
            test = doctest.DocTestParser().get_doctest(body, namespace, where, str(page), line)
            assert test.examples, f"{where}: a pycon block without >>> examples"
            report = io.StringIO()
            runner = doctest.DocTestRunner(optionflags=FLAGS)
            runner.run(test, out=report.write, clear_globs=False)
            namespace.update(test.globs)  # a DocTest runs in a copy of the namespace
            assert runner.failures == 0, report.getvalue()
        elif language == "console":
            _console(body, where)
        elif language == "toml":
            data = tomllib.loads(body)
            first = body.lstrip().splitlines()[0] if body.strip() else ""
            if first.startswith("# file:"):
                _load(first.split(":", 1)[1].strip(), body, where, tmp_path)
            else:
                assert data or body.strip().startswith("#"), where
        elif language == "json":
            json.loads(body)
        elif language == "sh":
            for command in body.splitlines():
                command = command.split("#")[0].strip()
                if command:
                    words = command.split()
                    assert words[0] == "make" and set(words[1:]) <= _makefile_targets(), \
                        f"{where}: an sh block holds only make commands of the Makefile, got {command!r}"


def test_the_readme_is_short_and_links_into_the_docs():
    readme = (ROOT / "README.md").read_text()
    assert len(readme.splitlines()) <= 160
    links = re.findall(r"\]\(([^)#\s]+)(?:#[^)]*)?\)", readme)
    local = [link for link in links if not urlsplit(link).scheme]
    assert any(link.startswith("docs/") for link in local)
    missing = [link for link in local if not (ROOT / link).exists()]
    assert not missing, missing


# --- the file-format tables --------------------------------------------------------------------------------

#: Every field list of the readers: each is the key column of exactly one table in docs/formats/.
FIELD_LISTS = [
    "stability.problem_file.TOP_KEYS", "stability.problem_file.CONTACT_NAMES", "stability.problem_file.SURFACE_NAMES",
    "robots.scene_keys.TOP_KEYS", "robots.scene_file.OBJECT_KEYS", "robots.scene_file.OBSTACLE_KEYS",
    "robots.scene_file.FINGER_KEYS", "robots.scene_file.PATCH_KEYS", "robots.scene_file.MEASURE_KEYS",
    "robots.scene_file.MOTION_KEYS", "robots.scene_file.REST_KEYS", "robots.scene_file.ENVIRONMENT_KEYS",
    "robots.scene_file.TABLE_KEYS", "robots.poses.POSE_KEYS",
    "robots.sweep.TOP_KEYS", "robots.sweep.AXIS_KEYS", "robots.sweep.RANGE_KEYS",
    "planner.scenarios.push.TOP_KEYS", "planner.scenarios.push.PUSHER_KEYS", "planner.scenarios.push.POSE_KEYS",
    "planner.scenarios.push.GOAL_KEYS", "planner.scenarios.push.PLANNING_KEYS", "planner.scenarios.push.BOUNDS_KEYS",
    "planner.scenarios.push.PLACEMENT_KEYS", "planner.scenarios.push.MEASURE_KEYS", "planner.plugin.cost.OBJECTIVE_KEYS",
    "planner.scenarios.modes.MODE_KEYS", "planner.scenarios.modes.TUMBLE_KEYS", "planner.scenarios.modes.PIVOT_KEYS",
    "planner.scenarios.modes.PIVOT_FINGER_KEYS",
]
PLAN_TABLES = ["plan:push", "plan:modes", "plan:segment:push", "plan:segment:tumble", "plan:segment:pivot"]
TABLE = re.compile(r"<!-- fields: (?P<name>[\w.:]+) -->\s*\n\s*\n?(?P<table>(?:\|.*\|[ \t]*\n)+)")


def documented_tables() -> dict[str, list[str]]:
    """{field-list name: the keys of its table} over docs/formats/ (each name once)."""
    out: dict[str, list[str]] = {}
    for page in sorted((DOCS / "formats").glob("*.md")):
        text = page.read_text()
        assert text.count("<!-- fields:") == len(TABLE.findall(text)), f"{page.name}: a fields comment without its table"
        for m in TABLE.finditer(text):
            rows = m["table"].strip().splitlines()
            assert [c.strip() for c in rows[0].strip("|").split("|")] == ["key", "type", "unit", "default", "meaning"], \
                f"{page.name}: {m['name']}: expected the columns key | type | unit | default | meaning"
            keys = []
            for row in rows[2:]:
                cell = row.strip().strip("|").split("|")[0].strip()
                key = re.fullmatch(r"`([^`]+)`", cell)
                assert key, f"{page.name}: {m['name']}: expected a key in backticks, got {cell!r}"
                keys.append(key[1])
            assert m["name"] not in out, f"{m['name']} documented twice"
            out[m["name"]] = keys
    return out


def test_every_reader_field_list_has_its_table():
    tables = documented_tables()
    assert sorted(tables) == sorted(FIELD_LISTS + PLAN_TABLES)
    for name in FIELD_LISTS:
        module, constant = name.rsplit(".", 1)
        accepted = set(getattr(importlib.import_module(module), constant))
        keys = tables[name]
        assert len(keys) == len(set(keys)), f"{name}: a key listed twice"
        assert set(keys) == accepted, f"{name}: documented but unknown {sorted(set(keys) - accepted)}, " \
                                      f"accepted but undocumented {sorted(accepted - set(keys))}"


@pytest.fixture(scope="module")
def plans(tmp_path_factory) -> dict[str, dict]:
    """A push plan, a live push plan (its segments add ``pose_z``), a tumble-and-push plan and a
    pivot plan, as written by `graspless plan -o`."""
    folder = tmp_path_factory.mktemp("plans")
    return {name: write_plan(name, folder / f"{name}.json", budget=PLAN_BUDGETS[name])
            for name in ("paper_push", "push_along_wall", "flip_then_push", "pivot_walk")}


def test_the_plan_tables_list_what_plans_hold(plans):
    tables = documented_tables()
    segments: dict[str, set[str]] = {"push": set(), "tumble": set(), "pivot": set()}
    for plan in plans.values():
        for segment in plan["segments"]:
            segments[segment["mode"]] |= set(segment)
    assert set(tables["plan:push"]) == set(plans["paper_push"]) == set(plans["push_along_wall"])
    assert set(tables["plan:modes"]) == set(plans["flip_then_push"]) == set(plans["pivot_walk"])
    for mode, keys in segments.items():
        assert keys, mode
        assert set(tables[f"plan:segment:{mode}"]) == keys, \
            f"{mode}: documented but not written {sorted(set(tables[f'plan:segment:{mode}']) - keys)}, " \
            f"written but undocumented {sorted(keys - set(tables[f'plan:segment:{mode}']))}"
