"""Result tables shared by the run notebook, the whole-line notebook and the batch job.

One row per run and method, with the columns of ``results/summary.csv``.
"""

from __future__ import annotations

import pandas as pd

from .._validation import check_int
from ..braking.problem import BrakingProblem
from ..braking.solvers import solve
from ..io.line import OPEN_END, Line, Segment
from ..io.vehicle import Vehicle

METHODS = ("cbr", "cbr-ramp", "dp", "iabc")
"""Default methods: the thesis's CBR (instant onset, breaks the jerk limit), the jerk-feasible
baseline ``"cbr-ramp"`` every gain is measured against, the DP optimum and IABC."""
#: Columns of a results table (and of ``results/summary.csv`` after its parameter columns).
RESULT_COLUMNS = ["run", "from_station", "to_station", "direction", "open_end", "length_m",
                  "gradient_deg", "method", "accounting", "regen_model", "v0_m_s",
                  "kinetic_energy_MJ", "energy_MJ", "energy_pct_of_ke", "gain_over_cbr_pct",
                  "gain_over_cbr_ramp_pct",
                  "time_s", "distance_m", "avg_power_kW", "max_decel", "max_jerk", "feasible",
                  "seed_best_MJ", "seed_worst_MJ", "seed_spread_kJ", "n_seeds"]


def solve_run(vehicle: Vehicle, segment: Segment, methods=METHODS, seeds: int = 5,
              accounting: str = "force-balance", n_steps: int = 100, dp_levels: int = 401):
    """Solve one run with each method; returns (table, {method: result or SeedStudy}).

    The problem is :meth:`BrakingProblem.from_segment` (braking distance at most the
    station spacing). IABC runs ``seeds`` seeds (0, 1, ...) and reports their statistics.
    """
    if not isinstance(vehicle, Vehicle):
        raise TypeError(f"vehicle must be an aalrt.Vehicle, got {type(vehicle).__name__}")
    if not isinstance(segment, Segment):
        raise TypeError(f"segment must be an aalrt.Segment (Line.segment(...)), got "
                        f"{type(segment).__name__}")
    if isinstance(methods, str):
        methods = [m.strip() for m in methods.split(",") if m.strip()]
    methods = list(methods)
    allowed = ("cbr", "cbr-ramp", "dp", "iabc", "abc")
    bad = [m for m in methods if m not in allowed]
    if bad or not methods:
        raise ValueError(f"methods must be a non-empty list of {list(allowed)}, got {methods!r}")
    seeds = check_int("seeds (number of IABC seeds)", seeds, minimum=1)
    n_steps = check_int("n_steps", n_steps, minimum=1)
    dp_levels = check_int("dp_levels", dp_levels, minimum=2)
    problem = BrakingProblem.from_segment(vehicle, segment, n_steps=n_steps,
                                          accounting=accounting)
    out = {}
    for m in methods:
        if m == "iabc" or m == "abc":
            out[m] = solve(problem, m, seeds=range(seeds))
        elif m == "dp":
            out[m] = solve(problem, m, levels=dp_levels)
        else:
            out[m] = solve(problem, m)
    return results_table(segment, out), out


def results_table(segment: Segment, results: dict) -> pd.DataFrame:
    """Rows for ``results`` ({method: BrakingResult or SeedStudy}) of one segment.

    ``gain_over_cbr_ramp_pct`` is the gain over the jerk-feasible baseline ``"cbr-ramp"`` (the
    one the workbook's headlines use); ``gain_over_cbr_pct`` over the thesis's instant-onset CBR.
    """
    cbr, ramp = results.get("cbr"), results.get("cbr-ramp")
    rows = []
    for method, r in results.items():
        study = r if hasattr(r, "results") else None
        best = study.best if study else r
        row = best.summary()
        row.update(method=method, run=segment.label,
                   from_station=segment.from_station or OPEN_END,
                   to_station=segment.to_station or OPEN_END, direction=segment.direction,
                   length_m=segment.length_m, open_end=segment.is_open_end)
        if study:
            row.update(energy_MJ=study.mean_J / 1e6, seed_best_MJ=study.best_J / 1e6,
                       seed_worst_MJ=study.worst_J / 1e6, seed_spread_kJ=study.spread_J / 1e3,
                       n_seeds=len(study.results))
            row["energy_pct_of_ke"] = 100 * study.mean_J / best.problem.kinetic_energy_J
        if cbr is not None:
            row["gain_over_cbr_pct"] = 100 * (row["energy_MJ"] * 1e6 / cbr.energy_J - 1)
        if ramp is not None:
            row["gain_over_cbr_ramp_pct"] = 100 * (row["energy_MJ"] * 1e6 / ramp.energy_J - 1)
        rows.append(row)
    cols = RESULT_COLUMNS
    df = pd.DataFrame(rows)
    return df.reindex(columns=[c for c in cols if c in df.columns])


def line_summary(vehicle: Vehicle | None = None, line: Line | None = None,
                 methods=("cbr", "cbr-ramp", "dp"), **kwargs) -> pd.DataFrame:
    """:func:`solve_run` for every run of the line, both directions, in one table."""
    vehicle = vehicle or Vehicle.aalrt()
    line = line or Line.aalrt()
    return pd.concat([solve_run(vehicle, s, methods, **kwargs)[0] for s in line.runs()],
                     ignore_index=True)


def braking_totals(summary: pd.DataFrame, include_open_end: bool = False) -> pd.DataFrame:
    """Braking-only totals per direction and method over a summary: energy, braking time.

    (Whole standstill-to-standstill trips, with traction, are
    :func:`aalrt.analysis.tradeoff.trip_totals`.)
    """
    df = summary if include_open_end else summary[~summary["open_end"].astype(bool)]
    df = df[df.get("status", "ok") != "failed"] if "status" in df else df
    return (df.groupby(["direction", "method"])
              .agg(runs=("run", "count"), energy_MJ=("energy_MJ", "sum"),
                   kinetic_energy_MJ=("kinetic_energy_MJ", "sum"),
                   braking_time_s=("time_s", "sum"))
              .reset_index())


#: Columns that must agree between the rows of one trip total (when present): the batch's
#: parameter columns (``regen_model`` there is the model each run actually used).
CONFIG_COLUMNS = ["line_file", "vehicle_file", "passenger_load_kg", "accounting", "regen_model",
                  "seeds", "n_steps", "methods", "source_hash", "notebook_hash"]


def trip_coverage(summary: pd.DataFrame, line: Line | None = None,
                  methods=None) -> pd.DataFrame:
    """Whether each direction and method of ``summary`` is a complete, consistent trip.

    A trip (one direction, one method) is complete when every named run of that direction
    on ``line`` has a successful row for the method, and consistent when all those rows
    share one configuration (:data:`CONFIG_COLUMNS` that are present: load, accounting,
    seeds, steps, code and notebook hashes, ...). Rows of the same run under two spellings
    count once (the last).

    Returns
    -------
    pandas.DataFrame
        One row per direction and method: ``runs_expected``, ``runs_present``,
        ``complete``, ``consistent``, ``usable`` and ``missing`` (what is missing or
        inconsistent, in words; empty when usable).
    """
    line = line or Line.aalrt()
    ok = successful_rows(summary, line)
    if methods is None:
        methods = [m for m in ok["method"].dropna().unique()] if "method" in ok else []
    config = [c for c in CONFIG_COLUMNS if c in ok.columns]
    rows = []
    for direction in ("forward", "reverse"):
        expected = [(s.from_station, s.to_station) for s in line.runs()
                    if s.direction == direction and not s.is_open_end]
        for m in methods:
            d = ok[(ok["method"] == m) & (ok["direction"] == direction)] if len(ok) else ok
            have = set(zip(d.get("from_station", []), d.get("to_station", []), strict=True))
            missing = [f"{a} -> {b}" for a, b in expected if (a, b) not in have]
            configs = d[config].astype(str).drop_duplicates() if config and len(d) else []
            consistent = len(configs) <= 1
            words = []
            if missing:
                shown = ", ".join(missing[:4]) + (f" and {len(missing) - 4} more"
                                                  if len(missing) > 4 else "")
                words.append(f"{len(missing)} of {len(expected)} runs missing ({shown})")
            if not consistent:
                diff = [c for c in config if d[c].astype(str).nunique() > 1]
                words.append("rows from different configurations (" + "; ".join(
                    f"{c}: {', '.join(sorted(d[c].astype(str).unique()))}" for c in diff) + ")")
            rows.append(dict(direction=direction, method=m, runs_expected=len(expected),
                             runs_present=len(expected) - len(missing),
                             complete=not missing, consistent=consistent,
                             usable=not missing and consistent, missing="; ".join(words)))
    return pd.DataFrame(rows, columns=["direction", "method", "runs_expected", "runs_present",
                                       "complete", "consistent", "usable", "missing"]).astype(
        {"runs_expected": int, "runs_present": int, "complete": bool, "consistent": bool,
         "usable": bool, "missing": str})


def successful_rows(summary: pd.DataFrame, line: Line) -> pd.DataFrame:
    """Rows with results (status ok or up to date), station names canonical, deduplicated."""
    needed = ["run", "from_station", "to_station", "direction", "method", "energy_MJ"]
    if summary is None or len(summary) == 0 or "method" not in summary:
        cols = [] if summary is None else list(summary.columns)
        return pd.DataFrame(columns=list(dict.fromkeys(cols + needed)))
    df = summary
    if "status" in df:
        df = df[df["status"].astype(str).isin(["ok", "skipped (up to date)"])]
    df = df[df["method"].notna() & df["energy_MJ"].notna()] if "energy_MJ" in df else df
    df = df.copy()

    def canon(name):
        if name == OPEN_END or pd.isna(name):
            return OPEN_END
        try:
            return line.stations[line.station_index(name)]
        except ValueError:
            return name
    df["from_station"] = [canon(n) for n in df["from_station"]]
    df["to_station"] = [canon(n) for n in df["to_station"]]
    return df.drop_duplicates(["from_station", "to_station", "method"], keep="last")


def complete_braking_totals(summary: pd.DataFrame, line: Line | None = None):
    """:func:`braking_totals` over the complete, consistent trips only.

    Returns ``(totals, coverage)``: the totals of the usable (direction, method) pairs and
    :func:`trip_coverage`, which says what is missing for the others.
    """
    line = line or Line.aalrt()
    coverage = trip_coverage(summary, line)
    ok = successful_rows(summary, line)
    usable = coverage[coverage.usable]
    keep = set(zip(usable.direction, usable.method, strict=True))
    if "open_end" in ok:
        ok = ok[~ok["open_end"].astype(str).isin(["True", "true", "1"])]
    ok = ok[[(d, m) in keep for d, m in zip(ok.direction, ok.method, strict=True)]] \
        if len(ok) else ok
    totals = braking_totals(ok) if len(ok) else pd.DataFrame(
        columns=["direction", "method", "runs", "energy_MJ", "kinetic_energy_MJ",
                 "braking_time_s"])
    return totals, coverage
