"""Bad budgets: ``--budget`` and a scenario's ``budget`` key are checked before any work, with a
one-line message naming the option or the field and the file (exit status 2)."""

from __future__ import annotations

import re

import pytest

from planner.cli import main
from planner.scenarios.push import MAX_BUDGET, load_scenario
from stability.errors import GrasplessError

from conftest import ROOT

SCENARIO = ROOT / "examples" / "scenarios" / "paper_push.toml"


def with_budget(value: str) -> str:
    """paper_push's text with ``budget = value`` after its ``time``."""
    return re.sub(r"^time = .*$", lambda m: f"{m.group(0)}\nbudget = {value}", SCENARIO.read_text(), count=1,
                  flags=re.MULTILINE)


@pytest.mark.parametrize("value, words", [("0", "integer >= 1"), ("-5", "integer >= 1"),
                                          (str(MAX_BUDGET + 1), f"integer <= {MAX_BUDGET}"),
                                          ("1.5", "invalid int value"), ("many", "invalid int value")])
def test_a_bad_budget_option_is_refused_in_one_line(capsys, tmp_path, value, words):
    out = tmp_path / "plan.json"
    assert main(["plan", str(SCENARIO), "--budget", value, "-o", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and words in err and "budget" in err and "Traceback" not in err
    assert not out.exists()


@pytest.mark.parametrize("value, words", [("0", "integer >= 1"), ("2.5", "Expected an integer"),
                                          ('"lots"', "Expected an integer"), ("true", "Expected an integer"),
                                          ("1e12", f"integer <= {MAX_BUDGET}")])
def test_a_bad_budget_in_a_scenario_names_the_field_and_the_file(tmp_path, capsys, value, words):
    path = tmp_path / "bad.toml"
    path.write_text(with_budget(value))
    with pytest.raises(GrasplessError) as info:
        load_scenario(path)
    assert info.value.field == "budget" and words in str(info.value)
    assert main(["plan", str(path)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith(f"graspless: error: {path}: budget: ") and "\n" not in err


def test_a_budget_in_the_scenario_is_read_and_the_option_overrides_it(tmp_path, capsys):
    path = tmp_path / "budgeted.toml"
    path.write_text(with_budget("300"))
    assert load_scenario(path).budget == 300 and load_scenario(SCENARIO).budget is None
    out = tmp_path / "plan.json"
    assert main(["plan", str(path), "-o", str(out)]) == 0
    assert '"budget": 300' in out.read_text()
    assert main(["plan", str(path), "--budget", "200", "-o", str(out)]) == 0
    assert '"budget": 200' in out.read_text()
