"""The braking run of the thesis: the problem and its energy ledger (:mod:`~aalrt.braking.problem`,
:class:`BrakingProblem`, :class:`BrakingResult`, the braking zone), the exact solvers CBR and DP
(:mod:`~aalrt.braking.solvers`, :func:`solve`), the bee colonies (:mod:`~aalrt.braking.bees`)
and the thesis's own problems and published results (:mod:`~aalrt.braking.thesis`).
"""

from . import bees, problem, solvers, thesis
from .bees import (
    ALGORITHMS,
    OptimResult,
    SeedStudy,
    abc,
    fitness,
    iabc,
    joint_objective,
    joint_profile,
    solve_bees,
)
from .problem import (
    ACCOUNTINGS,
    BRAKE_MARGIN,
    COASTING,
    LEDGER_COLUMNS,
    BrakingProblem,
    BrakingResult,
    InfeasibleBrakingError,
    braking_zone,
    step_track,
)
from .solvers import (
    DP_MAX_BYTES,
    DP_RTOL,
    SERVICE_DECEL,
    ZONE_MAX_ITER,
    ZONE_RTOL,
    ZONE_TOL_DEG,
    ZONE_TOL_TUNNEL,
    ZoneConvergenceWarning,
    solve,
    solve_cbr,
    solve_dp,
)
from .thesis import thesis_problem, thesis_results, thesis_runs

__all__ = [
    "ACCOUNTINGS",
    "ALGORITHMS",
    "BRAKE_MARGIN",
    "BrakingProblem",
    "BrakingResult",
    "COASTING",
    "DP_MAX_BYTES",
    "DP_RTOL",
    "InfeasibleBrakingError",
    "LEDGER_COLUMNS",
    "OptimResult",
    "SERVICE_DECEL",
    "SeedStudy",
    "ZONE_MAX_ITER",
    "ZONE_RTOL",
    "ZONE_TOL_DEG",
    "ZONE_TOL_TUNNEL",
    "ZoneConvergenceWarning",
    "abc",
    "bees",
    "braking_zone",
    "fitness",
    "iabc",
    "joint_objective",
    "joint_profile",
    "problem",
    "solve",
    "solve_bees",
    "solve_cbr",
    "solve_dp",
    "solvers",
    "step_track",
    "thesis",
    "thesis_problem",
    "thesis_results",
    "thesis_runs",
]
