"""The graspless command line."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

from conftest import PAPER, ROOT
from planner.cli import main

FILES = sorted(str(p) for p in PAPER.glob("*.json"))


def test_table(capsys):
    assert main(["z", *FILES]) == 0
    out, err = capsys.readouterr()
    lines = out.splitlines()
    assert lines[0].split()[:3] == ["file", "feasible", "z"]
    rows = {line.split()[0]: line.split() for line in lines[2:]}
    assert len(rows) == len(FILES) == 6
    assert rows[str(PAPER / "stationary.json")][1:3] == ["yes", "1.3208"]
    assert rows[str(PAPER / "two_point_push.json")][2] == "0.2642"


def test_json(capsys):
    assert main(["z", "--json", *FILES]) == 0
    out, _ = capsys.readouterr()
    objects = [json.loads(line) for line in out.splitlines()]
    assert [o["file"] for o in objects] == FILES
    by_name = {Path(o["file"]).stem: o for o in objects}
    assert by_name["rotation_cor_vertices_boundary"]["z"] == pytest.approx(1.2474, abs=1e-4)
    assert all(o["feasible"] is True for o in objects)
    assert len(by_name["stationary"]["direction_values"]) == 76
    assert all(all(o["direction_exact"]) for o in objects)


def test_json_inf_and_infeasible(tmp_path, capsys):
    closure = {"mass_matrix": [[float(i == j) for j in range(6)] for i in range(6)], "known_wrench": [0, 0, -9.8, 0, 0, 0],
               "contacts": [{"type": "position_finger", "position": p, "normal": [-x for x in p], "friction": 0.5}
                            for p in ([0.577, 0.577, 0.577], [0.577, -0.577, -0.577], [-0.577, 0.577, -0.577])]}
    (tmp_path / "closure.json").write_text(json.dumps(closure))
    (tmp_path / "alone.toml").write_text('mass = 1\ninertia = [[1, 0, 0], [0, 1, 0], [0, 0, 1]]\nknown_wrench = [0, 0, -9.8, 0, 0, 0]\n')
    assert main(["z", "--json", str(tmp_path / "closure.json"), str(tmp_path / "alone.toml")]) == 0
    first, second = (json.loads(line) for line in capsys.readouterr()[0].splitlines())
    assert first["z"] == "inf" and first["feasible"] and first["internal_force_unbounded"]
    assert second["z"] is None and second["feasible"] is False


def test_toml_problem_equals_json(tmp_path):
    import stability

    data = json.loads((PAPER / "two_point_push.json").read_text())
    lines = [f'description = "{data["description"]}"', f"mass = {data['mass']}", f"inertia = {data['inertia']}",
             f"known_wrench = {data['known_wrench']}", f"twist = {data['twist']}", 'directions = "paper76"']
    for c in data["contacts"]:
        lines += ["[[contacts]]", f'type = "{c["type"]}"', f"position = {c['position']}", f"normal = {c['normal']}",
                  f"friction = {c['friction']}", f"edges = {c['edges']}"]
    s = data["surfaces"][0]
    lines += ["[[surfaces]]", 'type = "environment"', f"polygon = {s['polygon']}", f"normal = {s['normal']}",
              f"friction = {s['friction']}", f"edges = {s['edges']}", f'representation = "{s["representation"]}"']
    (tmp_path / "push.toml").write_text("\n".join(lines) + "\n")
    from_toml = stability.evaluate(stability.load_problem(tmp_path / "push.toml"))
    from_json = stability.evaluate(stability.load_problem(PAPER / "two_point_push.json"))
    assert from_toml.z == from_json.z == pytest.approx(0.2642, abs=1e-4)


def test_shipped_toml_example(capsys):
    assert main(["z", "--json", str(ROOT / "examples" / "problems" / "two_point_push.toml")]) == 0
    assert json.loads(capsys.readouterr()[0])["z"] == pytest.approx(0.26416, abs=1e-5)


def test_usage_errors_are_one_line(capsys):
    assert main(["zz"]) == 2
    assert main(["z"]) == 2
    err = capsys.readouterr()[1]
    assert err.count("\n") == 2 and all(line.startswith("graspless: error: ") for line in err.splitlines())


def test_installed_console_script_has_clean_stdout():
    """The real entry point: JSON on stdout only (no HiGHS banner), exit 2 without a traceback."""
    script = Path(sys.executable).parent / "graspless"
    done = subprocess.run([script, "z", "--json", FILES[0]], capture_output=True, text=True, cwd=ROOT, check=True)
    assert json.loads(done.stdout)["feasible"] is True
    bad = subprocess.run([script, "z", "missing.json"], capture_output=True, text=True, cwd=ROOT)
    assert bad.returncode == 2 and bad.stdout == "" and "Traceback" not in bad.stderr
    assert bad.stderr == "graspless: error: missing.json: cannot read the file: No such file or directory\n"


def test_stability_imports_neither_ompl_nor_coal():
    code = "import sys, stability; stability.evaluate(stability.load_problem(sys.argv[1])); " \
           "print(sorted(m for m in ('ompl', 'coal', 'pinocchio') if m in sys.modules))"
    done = subprocess.run([sys.executable, "-c", code, FILES[0]], capture_output=True, text=True, check=True)
    assert done.stdout.strip() == "[]"


def test_graspless_z_on_problem_files_loads_neither_ompl_coal_nor_pinocchio():
    """Each command's module is imported when it runs: ``z`` on problem files needs only the measure."""
    code = "import sys; from planner.cli import main; status = main(['z', sys.argv[1]]); " \
           "print(status, sorted(m for m in ('ompl', 'coal', 'pinocchio', 'matplotlib') if m in sys.modules))"
    done = subprocess.run([sys.executable, "-c", code, FILES[0]], capture_output=True, text=True, check=True)
    assert done.stdout.strip().splitlines()[-1] == "0 []"


@pytest.mark.parametrize("scenario", ["paper_push", "pivot_walk"])
def test_an_unknown_planner_is_refused_before_any_table_is_built(scenario, capsys, monkeypatch):
    """``--planner Nope`` took 1.7 s (push) and 2.9 s (pivot) to refuse: the z tables were built first."""
    import planner.models.build
    import planner.models.modes

    def no_tables(*args, **kwargs):
        raise AssertionError("a table was built")

    monkeypatch.setattr(planner.models.build, "push_model", no_tables)
    monkeypatch.setattr(planner.models.modes.ModeModel, "__init__", no_tables)
    path = ROOT / "examples" / "scenarios" / f"{scenario}.toml"
    assert main(["plan", str(path), "--planner", "Nope"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--planner: Unknown planner 'Nope'" in err
