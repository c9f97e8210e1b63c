# The two commands of the README: `make demo` (the main job) and `make test` (the whole suite).
# The demo's plans run on budgets (search work units): the same plans on any machine.
# Both create or reuse .venv/ at the repo root and install the project into it.
PYTHON ?= python3
VENV := .venv
STAMP := $(VENV)/.installed

.PHONY: demo test docs clean viewer-bundle

$(STAMP): pyproject.toml setup.py stability/_kernel.cpp $(wildcard stability/kernel/*.hpp)
	test -x $(VENV)/bin/python || $(PYTHON) -m venv $(VENV)
	$(VENV)/bin/python -m pip install --quiet --upgrade pip
	$(VENV)/bin/python -m pip install --quiet -e '.[test]'
	touch $(STAMP)

demo: $(STAMP)
	$(VENV)/bin/graspless z --radius examples/paper/*.json examples/scenes/*.toml
	mkdir -p out
	$(VENV)/bin/graspless plan examples/scenarios/push_around_wall.toml --budget 60000 -o out/push_around_wall_plan.json --plot out/push_around_wall_plan.png --html out/push_around_wall.html
	$(VENV)/bin/graspless plan examples/scenarios/flip_then_push.toml --budget 3000 -o out/flip_then_push_plan.json --plot out/flip_then_push_plan.png
	$(VENV)/bin/graspless plan examples/scenarios/pivot_walk.toml --budget 3000 -o out/pivot_walk_plan.json --plot out/pivot_walk_plan.png --html out/pivot_walk.html
	$(VENV)/bin/graspless plan examples/scenarios/push_along_wall.toml --budget 2000 -o out/push_along_wall_plan.json --plot out/push_along_wall_plan.png
	$(VENV)/bin/graspless plan examples/scenarios/push_up_ramp.toml --budget 3000 -o out/push_up_ramp_plan.json --plot out/push_up_ramp_plan.png
	$(VENV)/bin/graspless plan examples/scenarios/icy_patch.toml --budget 3000 -o out/icy_patch_plan.json --plot out/icy_patch_plan.png
	$(VENV)/bin/graspless plan examples/scenarios/stand_up_the_ramp.toml --budget 1000 -o out/stand_up_the_ramp_plan.json --plot out/stand_up_the_ramp_plan.png
	$(VENV)/bin/graspless plan examples/scenarios/corridor_turn.toml -o out/corridor_turn_plan.json --plot out/corridor_turn_plan.png
	$(VENV)/bin/graspless plan examples/scenarios/goal_on_platform.toml --budget 1500 -o out/goal_on_platform_plan.json --plot out/goal_on_platform_plan.png
	$(VENV)/bin/graspless plan examples/scenarios/tip_onto_platform.toml --budget 1000 -o out/tip_onto_platform_plan.json --plot out/tip_onto_platform_plan.png
	$(VENV)/bin/graspless sweep examples/sweeps/one_vs_two_point_push.toml -o out/one_vs_two_point_push.csv --plot out/one_vs_two_point_push.png

test: $(STAMP)
	$(VENV)/bin/python -m pytest

# The documentation site into docs/_build/html (the tests build it too, with warnings as errors).
docs: $(STAMP)
	$(VENV)/bin/python -m sphinx -W --keep-going -b html docs docs/_build/html

# The viewer's three.js bundle (committed; rebuild after changing entry.js or the versions in package.json).
viewer-bundle:
	cd planner/outputs/viewer_assets && npm ci --silent && npm run --silent build && rm -rf node_modules

clean:
	rm -rf $(VENV) build *.egg-info docs/_build docs/auto_gallery docs/api/stability.md docs/api/robots.md docs/api/planner.md
