"""The thesis's published chapter-4 results and the braking problems behind them.

``data/thesis_results.csv`` keeps Tables 4.1-4.4 as printed. :func:`thesis_problem`
builds the problem of one of its six runs: braking from min(line speed, balancing speed)
to rest on the run's gradient, rated load, N = 100 speed steps (the thesis does not give
N; CBR results change by under 0.01 % from N = 50 to N = 1000).
"""

from __future__ import annotations

import pandas as pd

from ..io.line import Line
from ..io.vehicle import Vehicle, data_dir
from .problem import BrakingProblem


def thesis_results() -> pd.DataFrame:
    """Tables 4.1-4.4 as printed, one row per table and run."""
    return pd.read_csv(data_dir() / "thesis_results.csv", comment="#")


def thesis_runs() -> pd.DataFrame:
    """The six runs of Tables 4.1-4.3 (one row each)."""
    df = thesis_results()
    return df[df["table"] < 4.4].reset_index(drop=True)


def thesis_problem(from_station: str, to_station: str, accounting: str = "thesis",
                   vehicle: Vehicle | None = None, **kwargs) -> BrakingProblem:
    """Braking problem of one thesis run (the line's gradient; no distance limit).

    The thesis brakes from top speed without regard to the station spacing, so no
    ``max_distance_m`` is set unless passed in ``kwargs``. The regeneration model is the
    thesis's own application of eq. 2.79 (``regen_model="thesis"``) unless ``kwargs`` name
    another.
    """
    seg = Line.aalrt().segment(from_station, to_station)
    vehicle = vehicle or Vehicle.aalrt()
    kwargs.setdefault("regen_model", "thesis")
    problem = BrakingProblem(vehicle, seg.gradient_deg, accounting=accounting, **kwargs)
    problem.segment = seg
    return problem
