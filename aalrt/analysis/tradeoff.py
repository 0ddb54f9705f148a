"""What optimal braking costs in time: energy-time Pareto fronts and whole-trip totals.

:func:`pareto_front` sweeps the time penalty mu of :func:`aalrt.braking.solvers.solve_dp`
(maximise sum(E_k - mu dt_k)): each mu gives a profile that no other profile beats in both
energy and braking time (a supported point of the front). mu = 0 is the unconstrained
optimum; large mu approaches the fastest braking the bounds allow.

:func:`trip_totals` drives every run of a line in one direction with
:func:`aalrt.driving.run.simulate_run` under each braking method; :func:`annual_estimate` turns the
difference into MWh and money per year -- an *estimate*, with its assumptions in the
returned table: every regenerated joule is used (a receptive line or storage), the same
trips every day, one flat tariff.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from ..braking.problem import BrakingProblem
from ..braking.solvers import solve_dp
from ..driving.run import simulate_run
from ..io.line import Line
from ..io.vehicle import Vehicle


def pareto_front(problem: BrakingProblem, n_points: int = 12, mu_max: float | None = None,
                 levels: int = 401) -> pd.DataFrame:
    """Energy-time Pareto front of a braking problem by a time-penalty sweep.

    Parameters
    ----------
    problem : BrakingProblem
    n_points : int
        Penalties: 0 and ``n_points - 1`` values geometric up to ``mu_max``.
    mu_max : float, optional
        Largest time penalty; by default 3 x the electric-brake power at v0, beyond which
        the fastest profile is reached. [J/s]
    levels : int
        DP deceleration levels.

    Returns
    -------
    pandas.DataFrame
        One row per penalty: mu [J/s], time_s, energy_MJ, distance_m, sorted by time;
        dominated duplicates dropped.
    """
    if mu_max is None:
        mu_max = 3.0 * float(np.max(np.minimum(problem.f_max, problem.f_br) * problem.v_mean))
    mus = np.r_[0.0, np.geomspace(mu_max / 1e3, mu_max, n_points - 1)]
    rows = []
    for mu in mus:
        r = solve_dp(problem, levels=levels, time_penalty=float(mu))
        rows.append(dict(mu=mu, time_s=r.time_s, energy_MJ=r.energy_J / 1e6,
                         distance_m=r.distance_m))
    df = pd.DataFrame(rows).sort_values(["time_s", "energy_MJ"]).reset_index(drop=True)
    keep = df.energy_MJ.cummax() == df.energy_MJ  # drop points beaten by a faster one
    return df[keep].drop_duplicates(subset=["time_s", "energy_MJ"]).reset_index(drop=True)


def front_energy_at(front: pd.DataFrame, time_s: float) -> float:
    """Best energy on the front reachable within ``time_s`` (step interpolation). [MJ]"""
    ok = front[front.time_s <= time_s + 1e-9]
    return float(ok.energy_MJ.max()) if len(ok) else -np.inf


def trip_totals(vehicle: Vehicle | None = None, line: Line | None = None,
                brakings=("cbr", "dp"), include_open_end: bool = False,
                **run_options) -> pd.DataFrame:
    """Whole end-to-end trips in each direction under each braking method.

    Returns
    -------
    pandas.DataFrame
        One row per direction and braking: runs, time_s, traction_MJ, regen_MJ, net_MJ;
        plus ``extra_time_s`` and ``net_saving_MJ`` relative to the first method.
    """
    vehicle = vehicle or Vehicle.aalrt()
    line = line or Line.aalrt()
    rows = []
    for seg in line.runs():
        if seg.is_open_end and not include_open_end:
            continue
        for b in brakings:
            rows.append(simulate_run(vehicle, seg, b, **run_options).summary())
    return sum_trips(pd.DataFrame(rows), brakings[0])


def sum_trips(runs: pd.DataFrame, base: str) -> pd.DataFrame:
    """Sum a table of runs (one row per run and ``braking``) into whole trips per direction.

    Columns summed where present: time_s, braking_time_s, traction_MJ, regen_MJ, net_MJ,
    coasting_m, braking_m, kinetic_change_MJ; ``runs`` counts the rows. ``extra_time_s`` and
    ``net_saving_MJ`` are relative to the rows whose ``braking`` is ``base``.

    Runs entered or left at speed (``v_start``/``v_end`` of :func:`aalrt.optimal_run`): a
    run's net energy leaves out the kinetic energy it takes in and leaves behind, so a trip's
    mechanical balance closes only with ``kinetic_change_MJ`` (one row per run, from
    :meth:`aalrt.driving.DrivingResult.summary`), whose sum over consecutive runs is the
    trip's M_ef (v_last^2 - v_first^2) / 2 -- zero for a trip from standstill to standstill.
    """
    cols = [c for c in ("time_s", "braking_time_s", "traction_MJ", "regen_MJ", "net_MJ",
                        "coasting_m", "braking_m", "kinetic_change_MJ") if c in runs.columns]
    tot = (runs.groupby(["direction", "braking"], sort=False)
               .agg(runs=("run", "count"), **{c: (c, "sum") for c in cols}).reset_index())
    ref = tot[tot.braking == base].set_index("direction")
    tot["extra_time_s"] = tot.time_s - tot.direction.map(ref.time_s)
    tot["net_saving_MJ"] = tot.direction.map(ref.net_MJ) - tot.net_MJ
    return tot


def annual_estimate(totals: pd.DataFrame, trips_per_day: float = 100.0,
                    tariff_per_kWh: float = 0.05, days_per_year: float = 365.0,
                    currency: str = "USD") -> pd.DataFrame:
    """Yearly energy and money of the net savings in ``totals`` -- an estimate.

    ``trips_per_day`` counts one-way trips in each direction (default 100, an assumption:
    about one train every 10 minutes for 17 hours); the tariff is a flat assumed price.

    Returns
    -------
    pandas.DataFrame
        Per direction and braking: net saving per trip [MJ], per year [MWh], money per
        year, extra running time per trip [s], and the assumptions.
    """
    df = totals[["direction", "braking", "net_saving_MJ", "extra_time_s"]].copy()
    df["saving_MWh_per_year"] = df.net_saving_MJ / 3600 * trips_per_day * days_per_year
    df[f"saving_{currency}_per_year"] = df.saving_MWh_per_year * 1e3 * tariff_per_kWh
    df["assumptions"] = (f"{trips_per_day:g} trips/day/direction, {days_per_year:g} days, "
                         f"{tariff_per_kWh:g} {currency}/kWh, all regenerated energy used")
    return df


__all__ = ["annual_estimate", "front_energy_at", "pareto_front", "sum_trips", "trip_totals"]
