"""aalrt: regenerative braking on the Addis Ababa Light Rail Transit.

Data flow: :class:`Vehicle` and :class:`Line` (data/) -> physics functions
(:mod:`~aalrt.physics.resistance`, :mod:`~aalrt.physics.adhesion`, :mod:`~aalrt.physics.traction`)
-> :class:`BrakingProblem` -> :func:`solve` -> :class:`BrakingResult` -> :mod:`aalrt.plots`.
"""

from . import io, supply
from .analysis import tables
from .braking.problem import BrakingProblem, BrakingResult, InfeasibleBrakingError
from .braking.solvers import solve
from .braking.thesis import thesis_problem, thesis_results
from .driving.search import optimal_run
from .io.line import Line, Segment
from .io.vehicle import Vehicle
from .physics import blending
from .physics.adhesion import adhesion_force, curtius_kniffler, jnr_adhesion, sncf_adhesion
from .physics.resistance import (
    area_davis,
    area_davis_coefficients,
    davis,
    davis_coefficients,
    grade_resistance,
    running_resistance,
)
from .physics.traction import (
    balancing_speed,
    max_braking_force,
    max_regen_force,
    regen_efficiency,
    tractive_effort,
)

__version__ = "0.1.0"

__all__ = [
    "BrakingProblem", "BrakingResult", "InfeasibleBrakingError", "Line", "Segment", "Vehicle",
    "solve", "tables", "thesis_problem", "thesis_results",
    "adhesion_force", "area_davis", "area_davis_coefficients", "balancing_speed",
    "curtius_kniffler", "davis", "davis_coefficients", "grade_resistance", "jnr_adhesion",
    "max_braking_force", "max_regen_force", "regen_efficiency", "running_resistance",
    "sncf_adhesion", "tractive_effort", "optimal_run", "blending", "io", "supply",
]
