"""graspless.stability: the quantitative stability measure z of Maeda & Arai for graspless manipulation.

Usable on its own (no OMPL, no coal)::

    import stability
    problem = stability.load_problem("examples/paper/stationary.json")
    result = stability.evaluate(problem)
    result.z, result.feasible, result.limiting_disturbance
"""

from .batch import evaluate_many
from .contacts import ContactKind, ContactPoint, PointContact, Representation, SurfaceContact
from .directions import disturbance_directions, paper76, sphere, unit_directions
from .errors import GrasplessError, SolverError
from .backends.fast import FastEngine
from .measure import METHODS, equilibrium, equilibrium_batch, evaluate, evaluate_batch, threshold_along
from .pieces import MAX_PIECES, Pieces, TooManyPieces
from .problem import Problem, mass_matrix
from .problem_file import load_problem, problem_from_dict
from .radius import RadiusResult, radius
from .result import BatchResult, Result

__all__ = [
    "MAX_PIECES",
    "METHODS",
    "BatchResult",
    "ContactKind",
    "ContactPoint",
    "FastEngine",
    "GrasplessError",
    "Pieces",
    "PointContact",
    "Problem",
    "RadiusResult",
    "Representation",
    "Result",
    "SolverError",
    "SurfaceContact",
    "TooManyPieces",
    "disturbance_directions",
    "equilibrium",
    "equilibrium_batch",
    "evaluate",
    "evaluate_batch",
    "evaluate_many",
    "load_problem",
    "mass_matrix",
    "paper76",
    "problem_from_dict",
    "radius",
    "sphere",
    "threshold_along",
    "unit_directions",
]
