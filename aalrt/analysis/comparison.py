"""Optimal driving against the thesis's driving, run by run and trip by trip (:func:`compare_run`,
:func:`line_comparison`, :func:`trip_totals`).
"""

from __future__ import annotations

import pandas as pd

from ..driving.search import optimal_runs
from ..io.line import Segment
from ..io.vehicle import Vehicle


# ------------------------------------------------------------- comparisons
def compare_run(vehicle: Vehicle, segment: Segment, factors=(1.0, 1.03, 1.05, 1.10),
                receptivity: float = 1.0, **grid) -> list[dict]:
    """The issue's three drivings of one run, as table rows.

    1. ``"cbr"``: thesis-style flat-out acceleration, cruise, CBR
       (:func:`aalrt.driving.run.simulate_run` with ``braking="cbr"``);
    2. ``"dp-braking"``: :func:`aalrt.driving.run.simulate_run` with the exact optimal braking;
    3. ``"optimal x f"``: :func:`optimal_runs` at f x the running time of 1 for each factor
       (at least the grid's minimum running time).

    Rows hold run, direction, gradient_deg, strategy, time_s, traction_MJ, regen_MJ, net_MJ,
    coasting_m, braking_m (and the optimum's duality-gap bound). Net energies of 1 and 2
    count all regenerated energy (receptivity 1); the optimum uses ``receptivity``.
    """
    from ..driving.run import simulate_run

    rows = []
    base = simulate_run(vehicle, segment, "cbr")
    for name, res in (("cbr", base), ("dp-braking", simulate_run(vehicle, segment, "dp"))):
        rows.append(dict(run=segment.label, direction=segment.direction,
                         gradient_deg=segment.gradient_deg, strategy=name, time_s=res.time_s,
                         traction_MJ=res.traction_energy_J / 1e6,
                         regen_MJ=res.regen_energy_J / 1e6, net_MJ=res.net_energy_J / 1e6,
                         coasting_m=0.0, braking_m=res.braking.distance_m, gap_kJ=0.0))
    targets = [f * base.time_s for f in factors]
    for f, res in zip(factors, optimal_runs(vehicle, segment, targets, receptivity,
                                            at_least_minimum=True, **grid), strict=True):
        rows.append(dict(run=segment.label, direction=segment.direction,
                         gradient_deg=segment.gradient_deg, strategy=f"optimal x{f:g}",
                         time_s=res.time_s, traction_MJ=res.traction_energy_J / 1e6,
                         regen_MJ=res.regen_energy_J / 1e6, net_MJ=res.net_energy_J / 1e6,
                         coasting_m=res.coasting_m, braking_m=res.braking_m,
                         gap_kJ=res.options["duality_gap_bound_J"] / 1e3))
    return rows


def _compare_job(args):
    vehicle, seg, factors, grid = args
    return compare_run(vehicle, seg, factors, **grid)


def line_comparison(vehicle: Vehicle | None = None, line=None, factors=(1.0, 1.03, 1.05, 1.10),
                    include_open_end: bool = False, processes: int = 1,
                    **grid) -> pd.DataFrame:
    """:func:`compare_run` for every run of the line in both directions (one table).

    ``processes`` > 1 spreads the runs over a process pool (same results, in run order).
    """
    from ..io.line import Line

    vehicle = vehicle or Vehicle.aalrt()
    line = line or Line.aalrt()
    jobs = [(vehicle, seg, tuple(factors), grid) for seg in line.runs()
            if include_open_end or not seg.is_open_end]
    if processes > 1:
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor

        # spawned, not forked: a forked worker shares the Jupyter kernel's sockets, and the
        # kernel can lose its messages when the workers exit (the notebook then hangs)
        with ProcessPoolExecutor(max_workers=processes,
                                 mp_context=multiprocessing.get_context("spawn")) as pool:
            parts = list(pool.map(_compare_job, jobs))
    else:
        parts = [_compare_job(j) for j in jobs]
    return pd.DataFrame([row for part in parts for row in part])


def trip_totals(table: pd.DataFrame) -> pd.DataFrame:
    """Whole end-to-end trips per direction and strategy from :func:`line_comparison`, with
    ``extra_time_s`` and ``net_saving_MJ`` against ``"cbr"`` (the input of
    :func:`aalrt.analysis.tradeoff.annual_estimate`; summed by
    :func:`aalrt.analysis.tradeoff.sum_trips`).
    :func:`compare_run`'s runs are all from standstill to standstill (its CBR baseline has no
    boundary speeds), so the trips' kinetic energy is zero at both ends; a table of
    :meth:`DrivingResult.summary` rows of runs entered or left at speed carries
    ``kinetic_change_MJ``, which :func:`aalrt.analysis.tradeoff.sum_trips` sums too."""
    from .tradeoff import sum_trips

    return sum_trips(table.rename(columns={"strategy": "braking"}), "cbr")
