"""graspless.planner: OMPL planning that maximizes the minimum stability along the path.

The OMPL plugin arrives with the planner issue; the command-line interface lives here
(:mod:`planner.cli`) because planning is its main job.
"""
