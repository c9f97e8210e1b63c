"""The 3D viewer against hostile plan files (items 9 and 10 of the hardening issue).

9. Text the page shows (a segment's kind, a face, a pusher placement, a patch or obstacle name, the
   scenario file's name as the title) once went into the page's JSON with only ``</`` escaped:
   ``<!--<script>`` in any of them made the HTML tokenizer read past the data script's end tag
   (the "script data double escaped" state), and the viewer stayed blank without an error. Now
   the data script holds no ``<``, ``>``, ``&``, U+2028 or U+2029 at all; real headless Chromium
   runs every such page (no console error, the panel filled, the strings read back as written).
10. ``graspless view`` accepted a z up to 1e308 and finger bases far from the object, which
    overflowed the page's float32 z and float16 finger links (a numpy RuntimeWarning on stderr):
    every number it reads now keeps the limits of docs/formats/plan.md, refused in one line.
"""

from __future__ import annotations

import base64
import copy
import itertools
import json
import re
import tomllib
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from conftest import PLAN_BUDGETS, ROOT, offline_page, write_plan
from planner.cli import main
from planner.cli.view import viewed_scenario, page
from planner.plans.plan_file import MAX_POSITION, MAX_REACH, check_plan, plan_text, read_plan
from stability import GrasplessError
from stability.validation import MAX_MAGNITUDE

SCENARIOS = ROOT / "examples" / "scenarios"
NAMES = {"push": "push_around_wall", "pivot": "pivot_walk", "tumble": "flip_then_push"}

#: Everything HTML gives a meaning to, in a script and out of one; it ends as a script opened in a
#: comment (a "-->" after it would close the comment again and hide the defect).
HOSTILE = "</script><script>alert(1)</script> & &amp; ' \" \u2028\u2029 </SCRIPT > --> ]]> <!--<script>"
#: The same for a file name (no "/").
HOSTILE_FILE = "<!--<script> & &amp; ' \" \u2028 <SCRIPT>"
#: Strings the viewer needs as they are (a z's "inf" and "-inf" are kept too).
KEEP = {"mode", "robot", "scenario"}
DATA_SCRIPT = '<script id="plan-data" type="application/json">'


class Plans(dict):
    """{mode: plan dict}, shown by name (hypothesis prints its arguments)."""

    def __repr__(self) -> str:
        return f"Plans({', '.join(self)})"


@pytest.fixture(scope="module")
def plans(tmp_path_factory) -> Plans:
    """A push (push_around_wall), pivot (pivot_walk) and tumble plan (flip_then_push, a tumble then a
    push, with rests), as dicts: short runs on budgets, the same plans on any machine."""
    out = tmp_path_factory.mktemp("plans")
    return Plans({mode: write_plan(name, out / f"{name}.json", budget=PLAN_BUDGETS[name])
                  for mode, name in NAMES.items()})


@pytest.fixture(scope="module")
def short_plans(plans) -> Plans:
    """The plans cut to their first two segments (the number tests edit only those, and the rests)."""
    return Plans({mode: {**plan, "segments": plan["segments"][:2]} for mode, plan in plans.items()})


def _with_texts(plan: dict, texts: list[str]) -> dict:
    """``plan`` with every string (but those of KEEP and z's "inf", "-inf") replaced by ``texts`` in turn."""
    turn = itertools.count()

    def walk(value, key=None):
        if isinstance(value, dict):
            return {k: walk(v, k) for k, v in value.items()}
        if isinstance(value, list):
            return [walk(v, key) for v in value]
        if isinstance(value, str) and key not in KEEP and value not in ("inf", "-inf"):
            return texts[next(turn) % len(texts)]
        return value

    return walk(plan)


def _scenario_document(mode: str, texts: list[str]) -> dict:
    """The plan's scenario as a document, its obstacles renamed and a small obstacle and a friction
    patch added in a corner of the bounds (named from ``texts``), its description one of ``texts``."""
    doc = tomllib.loads((SCENARIOS / f"{NAMES[mode]}.toml").read_text())
    x1, (y0, y1) = doc["planning"]["bounds"]["x"][1], doc["planning"]["bounds"]["y"]
    env = doc["environment"]
    for i, o in enumerate(env.get("obstacles", [])):
        o["name"] = f"{texts[i % len(texts)]} {i}"  # distinct, and never "table"
    env["obstacles"] = env.get("obstacles", []) + [{
        "name": f"{texts[-1]} {len(env.get('obstacles', []))}", "shape": "box", "size": [0.05, 0.05, 0.05], "friction": 0.5,
        "pose": {"position": [x1 - 0.05, y1 - 0.05, env["table"]["height"] + 0.025]}}]
    env["table"]["patches"] = [{"name": f"{texts[len(texts) // 2]} p", "friction": 0.3,
                                "polygon": [[x1 - 0.2, y0 + 0.05], [x1 - 0.05, y0 + 0.05], [x1 - 0.05, y0 + 0.2],
                                            [x1 - 0.2, y0 + 0.2]]}]
    doc["planning"]["stability"] = "live"  # patches need it
    doc["description"] = texts[0]
    return doc


def _labels(plan: dict) -> list[str]:
    """The panel's "mode" text of each segment (the page's rests aside)."""
    out = []
    for s in plan["segments"]:
        if s["mode"] == "push":
            out.append(f"push ({s['kind']}, {s['pusher']['placement']})")
        elif s["mode"] == "tumble":
            out.append(f"tumble {s['support']['from_face']} -> {s['support']['to_face']}")
        else:
            out.append(f"pivot on {s['support']['face']}")
    return out


def _data_script(html: str) -> str:
    start = html.index(DATA_SCRIPT) + len(DATA_SCRIPT)
    return html[start:html.index("</script>", start)]


def _check_markup(html: str, plan: dict, scenario, title: str) -> None:
    """The page's markup whatever the strings: three script elements and no comment, a data script
    without one character that HTML reads, whose JSON gives back every string as it was."""
    from planner.outputs.viewer import viewer_data

    assert len(re.findall("<script", html, re.IGNORECASE)) == len(re.findall("</script", html, re.IGNORECASE)) == 3
    assert "<!--" not in html
    data = _data_script(html)
    assert not set(data) & set("<>&\u2028\u2029"), sorted(set(data) & set("<>&\u2028\u2029"))
    expected = viewer_data(plan, scenario, title)
    got = json.loads(data)
    assert got == json.loads(json.dumps(expected))
    assert got["title"] == title and [s["label"] for s in got["segments"] if s["mode"] != "rest"] == _labels(plan)
    shown = html[html.index("<title>") + 7:html.index("</title>")]
    assert "<" not in shown and shown.count("&") == shown.count("&amp;") + shown.count("&lt;") + shown.count(
        "&gt;") + shown.count("&quot;") + shown.count("&#x27;")


@pytest.fixture(scope="module")
def browser(chromium):
    """One headless Chromium page (network off, WebGL on the CPU) for the module, and its logged
    errors and outside requests."""
    with offline_page(chromium, 900, 640, "--use-angle=swiftshader", "--enable-unsafe-swiftshader") as opened:
        yield opened


def _render(browser, path: Path) -> dict:
    """Load the page at ``path``: the viewer ran (``window.graspless.ready``, as in test_viewer), nothing was logged as an
    error and nothing requested; the panel's texts at the first and last frames and the strings
    of the page's JSON, as the browser reads them."""
    tab, errors, requests = browser
    errors.clear()
    requests.clear()
    tab.goto(path.as_uri())  # waits for the load event: viewer.js runs before it, in one go
    ran = tab.evaluate("() => Boolean(window.graspless && window.graspless.ready)")
    assert ran, ("the viewer did not run", errors)
    got = tab.evaluate("""() => {
        const text = (id) => document.getElementById(id).textContent;
        const data = JSON.parse(document.getElementById("plan-data").textContent);
        const first = {mode: text("mode"), segment: text("segment"), minz: text("minz"), z: text("z")};
        window.graspless.show(window.graspless.frames - 1);
        return {documentTitle: document.title, title: text("title"), first: first, lastMode: text("mode"),
                scripts: document.scripts.length, dataTitle: data.title,
                labels: data.segments.map((s) => s.label), patches: data.table.patches.map((p) => p.name),
                obstacles: data.obstacles.map((o) => o.name)};
    }""")
    assert not errors and not requests, (errors, requests)
    return got


def _squashed(text: str) -> str:
    return re.sub("[\x00-\x20\x7f\ufffd]", "", text)


def _check_rendered(got: dict, title: str, labels: list[str], scenario) -> None:
    """The page ran and shows the strings as they were written."""
    env = scenario.environment
    assert got["scripts"] == 3
    assert got["title"] == got["dataTitle"] == title
    # <title> is read as HTML text: the browser collapses or drops spaces and control characters, no more.
    assert _squashed(got["documentTitle"]) == _squashed(title)
    assert [s for s in got["labels"] if s != "rest"] == labels
    assert got["first"]["mode"] == got["labels"][0] and got["lastMode"] == got["labels"][-1]
    assert got["first"]["segment"] == f"1 / {len(got['labels'])}" and got["first"]["minz"] and got["first"]["z"]
    assert got["patches"] == [p.name for p in env.table.patches] and got["obstacles"] == [o.name for o in env.obstacles]


@pytest.mark.parametrize("mode", ["push", "pivot", "tumble"])
def test_html_in_every_string_of_a_plan_and_its_scenario_runs_in_chromium(plans, mode, tmp_path, browser):
    """`graspless view` of a plan whose every string is HTML (comments, script tags, entities,
    quotes, U+2028), on a scenario file named so, whose obstacles and patch are named so: Chromium
    runs the page and shows each string as written."""
    scenario_path = tmp_path / f"{HOSTILE_FILE}.json"
    scenario_path.write_text(json.dumps(_scenario_document(mode, [HOSTILE])))
    plan = _with_texts(plans[mode], [HOSTILE])
    plan["scenario"] = str(scenario_path)
    plan_path, html = tmp_path / "plan.json", tmp_path / "plan.html"
    plan_path.write_text(json.dumps(plan))
    assert main(["view", str(plan_path), "-o", str(html)]) == 0
    scenario = viewed_scenario(str(scenario_path))
    _check_rendered(_render(browser, html), HOSTILE_FILE, _labels(plan), scenario)
    _check_markup(html.read_text(encoding="utf-8"), plan, scenario, HOSTILE_FILE)


def test_plan_html_of_a_scenario_named_with_html_runs_in_chromium(tmp_path, browser):
    """`graspless plan --html`: the page of a scenario file and obstacle named with HTML runs."""
    doc = tomllib.loads((SCENARIOS / "push_around_wall.toml").read_text())
    doc["environment"]["obstacles"][0]["name"] = HOSTILE
    scenario_path = tmp_path / f"{HOSTILE_FILE}.json"
    scenario_path.write_text(json.dumps(doc))
    html = tmp_path / "plan.html"
    assert main(["plan", str(scenario_path), "--budget", str(PLAN_BUDGETS["push_around_wall"]),
                 "-o", str(tmp_path / "plan.json"), "--html", str(html)]) == 0
    plan = json.loads((tmp_path / "plan.json").read_text())
    scenario = viewed_scenario(str(scenario_path))
    _check_rendered(_render(browser, html), HOSTILE_FILE, _labels(plan), scenario)
    _check_markup(html.read_text(encoding="utf-8"), plan, scenario, HOSTILE_FILE)


#: Pieces of hostile text, joined; any other text too.
TOKENS = ["<!--", "-->", "<script>", "<script", "</script>", "</SCRIPT >", "<ScRiPt/>", "<", ">", "/", "!", "-",
          "&", "&amp;", "&lt;", "&#60;", "'", '"', "\\", "\\u003c", "\u2028", "\u2029", "\0", "\r\n", " ", "]]>",
          "<![CDATA[", "{{data}}", "{{three}}", "{{title}}", "é", "\U0001f600"]
hostile_texts = st.lists(st.lists(st.sampled_from(TOKENS) | st.text(max_size=3), max_size=8).map("".join),
                         min_size=1, max_size=6)


def _hostile(plans: dict, mode: str, texts: list[str]):
    """The plan of ``mode`` with ``texts`` in its strings, its scenario with them in its names, a title of them."""
    from planner.scenarios.modes import is_mode_scenario, load_mode_scenario
    from planner.scenarios.push import load_scenario

    doc = _scenario_document(mode, texts)
    scenario = load_mode_scenario(doc, name="s.json").base if is_mode_scenario(doc) else load_scenario(doc, name="s.json")
    return _with_texts(plans[mode], texts), scenario, "".join(texts)


@given(st.sampled_from(["push", "pivot", "tumble"]), hostile_texts)
@settings(max_examples=60, deadline=None, derandomize=True, database=None,
          suppress_health_check=[HealthCheck.too_slow])
def test_generated_html_in_strings_never_reaches_the_markup(plans, mode, texts):
    """Hypothesis: strings built of HTML's tokens (and any text) in every string field, the names
    and the title; the page's data script holds no "<" (nor ">", "&", U+2028, U+2029), parses
    back to every string, and the page has its three scripts and no comment."""
    plan, scenario, title = _hostile(plans, mode, texts)
    check_plan(plan, "plan.json")
    _check_markup(page(plan, scenario, title, "plan.json"), plan, scenario, title)


@given(st.sampled_from(["push", "pivot", "tumble"]), hostile_texts)
@example("pivot", ["<!--", "<script>"])  # the comment in one string, the tag in the next: still one script
@settings(max_examples=5, deadline=None, derandomize=True, database=None,
          suppress_health_check=[HealthCheck.too_slow])
def test_generated_html_in_strings_runs_in_chromium(plans, browser, tmp_path_factory, mode, texts):
    """Hypothesis, a few examples in Chromium: the page runs and shows every string as written."""
    plan, scenario, title = _hostile(plans, mode, texts)
    check_plan(plan, "plan.json")
    html = tmp_path_factory.mktemp("generated") / "page.html"
    html.write_text(page(plan, scenario, title, "plan.json"), encoding="utf-8")
    _check_rendered(_render(browser, html), title, _labels(plan), scenario)


def test_the_inlined_scripts_hold_no_markup():
    """three.js and viewer.js go into the page as they are: neither may open or close a script or a
    comment (a rebuilt bundle is checked here)."""
    folder = Path(__file__).resolve().parent.parent / "planner" / "outputs" / "viewer_assets"
    for name in ("three.bundle.min.js", "viewer.js"):
        text = (folder / name).read_text(encoding="utf-8")
        assert not re.search(r"<!--|<script|</script", text, re.IGNORECASE), name


# --- numbers: the documented limits, refused in one line --------------------------------------------------------

#: (plan, where the value goes, the field the error names)
PLACES = [
    ("push", ("min_z",), "min_z"),
    ("push", ("segments", 0, "z"), "segments[0].z"),
    ("push", ("segments", 0, "weakest", "z"), "segments[0].weakest.z"),
    ("pivot", ("segments", 0, "pose_z", 0), "segments[0].pose_z[0]"),
    ("push", ("segments", 0, "poses", 0, 0), "segments[0].poses[0]"),
    ("push", ("segments", 0, "forces", 0, "contacts", 0, "forces_in_object", 0, 2),
     "segments[0].forces[0].contacts[0].forces_in_object[0]"),
    ("pivot", ("segments", 0, "phases", 0, "finger_bases", 0, 0), "segments[0].phases[0].finger_bases[0]"),
    ("pivot", ("segments", 0, "phases", 1, "finger_bases", 1, 2), "segments[0].phases[1].finger_bases[1]"),
    ("pivot", ("segments", 0, "fingers", 0, "q", 0, 1), "segments[0].fingers[0].q[0]"),
    ("tumble", ("rests", 0, "z"), "rests[0].z"),
    ("tumble", ("rests", 0, "pose", 1), "rests[0].pose"),
]
#: JSON spellings: beyond the limits, beyond a float (1e999 reads as inf), and the non-standard tokens.
TOKENS_OUT = ["1e13", "-1e13", "1e308", "1e999", "-1e999", "NaN", "Infinity", "-Infinity"]


def _place(plan: dict, path: tuple, value) -> dict:
    out = copy.deepcopy(plan)
    if path[:3] == ("segments", 0, "pose_z"):  # a live plan's: one z per pose
        out["segments"][0]["pose_z"] = [1.0] * len(out["segments"][0]["poses"])
    target = out
    for key in path[:-1]:
        target = target[key]
    target[path[-1]] = value
    return out


@pytest.mark.filterwarnings("error")  # a RuntimeWarning (an overflow in the page's packing) fails the test
@pytest.mark.parametrize("token", TOKENS_OUT)
@pytest.mark.parametrize("mode, path, field", PLACES, ids=[p[2] for p in PLACES])
def test_view_refuses_numbers_beyond_the_limits_in_one_line(short_plans, mode, path, field, token, tmp_path, capsys):
    """z, poses, finger bases, joint angles and forces of 1e13, 1e308, inf (1e999) and nan: exit 2,
    one line naming the plan file (and the field, for the numbers JSON has), nothing written."""
    text = json.dumps(_place(short_plans[mode], path, "@value@")).replace('"@value@"', token)
    plan_path = tmp_path / "plan.json"
    plan_path.write_text(text)
    html = tmp_path / "plan.html"
    assert main(["view", str(plan_path), "-o", str(html)]) == 2
    captured = capsys.readouterr()
    err = captured.err
    assert err.count("\n") == 1 and err.startswith("graspless: error: ") and str(plan_path) in err, err
    if token in ("1e13", "-1e13", "1e308"):
        assert f": {field}: " in err, err
    assert not html.exists() and sorted(tmp_path.iterdir()) == [plan_path]


@pytest.mark.parametrize("value", [1e13, -1e13, 1e308, 10**300, float("inf"), float("-inf"), float("nan")])
@pytest.mark.parametrize("mode, path, field", PLACES, ids=[p[2] for p in PLACES])
def test_check_plan_names_the_field_of_a_number_beyond_the_limits(short_plans, mode, path, field, value):
    """The same values as Python numbers, given to check_plan: a GrasplessError naming the field."""
    with pytest.raises(GrasplessError) as info:
        check_plan(_place(short_plans[mode], path, value), "plan.json")
    assert info.value.field == field and info.value.source == "plan.json" and "\n" not in str(info.value)


def test_the_writer_checks_what_the_viewer_checks(plans, tmp_path, capsys):
    """plan_text, what graspless plan writes, runs the viewer's check_plan first: the planner's plans
    as they were written (json.dumps, indent 1), one beyond the limits refused naming the field. A
    plan without segments (not solved) is written and read back; graspless view refuses it."""
    for plan in plans.values():
        assert plan_text(plan) == json.dumps(plan, indent=1) + "\n"
    beyond = copy.deepcopy(plans["tumble"])
    beyond["segments"][0]["z"] = 1e13
    with pytest.raises(GrasplessError) as info:
        plan_text(beyond)
    assert info.value.field == "segments[0].z" and "\n" not in str(info.value)
    unsolved = {**plans["push"], "solved": False, "min_z": None, "rests": [], "segments": []}
    path = tmp_path / "unsolved.json"
    path.write_text(plan_text(unsolved))
    assert read_plan(str(path)) == unsolved
    assert main(["view", str(path), "-o", str(tmp_path / "unsolved.html")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and f"{path}: segments: " in err and "non-empty" in err, err
    assert sorted(tmp_path.iterdir()) == [path]


def _moved_bases(plan: dict, dx: float) -> dict:
    out = copy.deepcopy(plan)
    for phase in out["segments"][0]["phases"]:
        for base in phase["finger_bases"]:
            base[0] += dx
    return out


def _decoded(html: str, key: str, dtype) -> np.ndarray:
    frames = json.loads(_data_script(html))["frames"]
    return np.frombuffer(base64.b64decode(frames[key]), dtype=np.dtype(dtype).newbyteorder("<"))


@pytest.mark.filterwarnings("error")
def test_numbers_at_the_limits_give_a_page_that_holds_them(plans):
    """The limits are what the page can hold: z of 1e12 in float32, finger links of a base 0.9 of
    MAX_REACH from the object in float16 (beyond MAX_REACH: refused, naming the base), a pose at
    MAX_POSITION, forces of MAX_MAGNITUDE (scaled) beside tiny ones. No warning, every number finite."""
    scenario = viewed_scenario(plans["pivot"]["scenario"])
    far = _moved_bases(plans["pivot"], 0.9 * MAX_REACH)
    far = _place(far, ("segments", 0, "pose_z", 0), MAX_MAGNITUDE)
    check_plan(far, "plan.json")
    html = page(far, scenario, "far", "plan.json")
    assert np.isfinite(_decoded(html, "link_pose", np.float16)).all()
    assert _decoded(html, "z", np.float32)[0] == np.float32(MAX_MAGNITUDE)
    with pytest.raises(GrasplessError) as info:
        check_plan(_moved_bases(plans["pivot"], 1.1 * MAX_REACH), "plan.json")
    assert info.value.field == "segments[0].phases[0].finger_bases[0]" and "of the object" in str(info.value)

    push = copy.deepcopy(plans["push"])
    push["segments"][0]["poses"][0][:2] = [MAX_POSITION, -MAX_POSITION]
    push["segments"][0]["forces"][0]["contacts"][0]["forces_in_object"][0] = [MAX_MAGNITUDE, 1e-300, -MAX_MAGNITUDE]
    push["segments"][0]["z"] = -MAX_MAGNITUDE
    check_plan(push, "plan.json")
    html = page(push, viewed_scenario(plans["push"]["scenario"]), "push", "plan.json")
    for key, dtype in (("pose", np.float32), ("z", np.float32), ("force", np.float16)):
        assert np.isfinite(_decoded(html, key, dtype)).all(), key


def test_the_reach_limit_holds_every_robots_links():
    """MAX_REACH bounds the links in the page's float16 only because the robots' joints all turn
    (no prismatic joint reaches farther with a larger angle) and their arms are short."""
    from robots.loaders import ROBOTS, finger_visuals

    for robot in ROBOTS:
        model, visual = finger_visuals(robot)
        assert all(j.shortname().startswith("JointModelR") for j in model.joints[1:]), robot
        # A link's frame is at most the joints' offsets plus its own from the base, at any angle.
        arm = sum(np.linalg.norm(model.jointPlacements[i].translation) for i in range(1, model.njoints))
        reach = arm + max(np.linalg.norm(g.placement.translation) for g in visual.geometryObjects)
        assert reach < 2.0 and MAX_REACH + reach < np.finfo(np.float16).max, (robot, reach)
