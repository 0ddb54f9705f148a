"""Trains on a timetable: run traces, timetables, and every train's power on a time grid.

Three steps, each a thin holder or a plain function:

1. :class:`LineProfiles` -- each run of the line driven once (``simulate_run`` with the chosen
   braking, or ``aalrt.optimal_run`` when that exists), kept as cumulative traction energy,
   cumulative regenerated energy and distance against time since departure (the run trace).
2. :class:`Timetable` -- one row per train and stop (train, direction, station, arrival,
   departure [s]), built regular (:meth:`Timetable.regular`: headway, dwell times, first
   departures, service span) or read from a CSV (:meth:`Timetable.from_csv`), and checked:
   a departure before its arrival, a run faster than its trace, stations out of order, or two
   trains of one direction overlapping (a train arriving before the one ahead has left, or
   overtaking) are rejected with the row named.
3. :func:`train_powers` -- every train's power at the pantograph and position on a time grid
   (1 s by default), exactly energy-conserving: the energy in each step is the difference of
   the cumulative trace at the step's edges. Trains share "slots" (columns) when their trips
   do not overlap in time, so the load flow has few nodes.

Power at the pantograph is traction (the supply power of eq. 2.41, traction work / eta) plus
the auxiliary load ``vehicle.aux_power_W``, minus the regenerated power P_el
(:func:`aalrt.physics.blending.regen_power`): positive while drawing, negative while offering
regeneration to the line. The auxiliaries are thus served first from regeneration
(:func:`aalrt.physics.blending.split_regen`), as is the train's own traction within one step.
Trains are counted from the departure of their first stop to the arrival at their last
(layovers at the termini are not modelled).
"""

from __future__ import annotations

import heapq
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from ..io.line import Line
from ..io.vehicle import Vehicle

DIRECTIONS = ("forward", "reverse")


def cell_energy(edges_s, t_s, cumulative_J) -> np.ndarray:
    """Energy in each interval between ``edges_s`` of a cumulative energy known at the knots
    ``t_s`` (linear between them, constant outside): how :func:`train_powers` puts every
    train's traction and regeneration on its time grid. [J]"""
    return np.diff(np.interp(edges_s, t_s, cumulative_J))


@dataclass(frozen=True)
class RunTrace:
    """One run's energy and distance against time since departure (knots, piecewise linear).

    Attributes
    ----------
    label : str
    t : numpy.ndarray
        Time since departure, non-decreasing, from 0 to ``duration``. [s]
    traction_J, regen_J : numpy.ndarray
        Cumulative supply energy for traction and regenerated electrical energy P_el. [J]
    s : numpy.ndarray
        Distance travelled along the run. [m]
    """

    label: str
    t: np.ndarray
    traction_J: np.ndarray
    regen_J: np.ndarray
    s: np.ndarray

    @property
    def duration(self) -> float:
        return float(self.t[-1])

    @property
    def length(self) -> float:
        return float(self.s[-1])

    def net_energy_in(self, edges_s, aux_power_W: float = 0.0) -> np.ndarray:
        """Net energy drawn in each interval between ``edges_s`` (time since departure):
        traction - regeneration, linear between the trace's knots, plus the auxiliaries over
        the part of the interval the run lasts; negative where the train offers energy. [J]"""
        tau = np.asarray(edges_s, dtype=float)
        # the difference sampled, then differenced: the MILP's cells bit for bit as before
        e = np.interp(tau, self.t, self.traction_J) - np.interp(tau, self.t, self.regen_J)
        return np.diff(e) + aux_power_W * np.diff(np.clip(tau, 0.0, self.duration))

    @classmethod
    def from_profile(cls, label: str, profile: pd.DataFrame) -> RunTrace:
        """From a :attr:`aalrt.driving.run.RunResult.profile` (a row: power over the step ending at
        t)."""
        t = np.r_[0.0, profile["t"].to_numpy(float)]
        dt = np.diff(t)
        if np.any(dt < -1e-9):
            raise ValueError(f"run {label!r}: profile times must not decrease")
        dt = np.maximum(dt, 0.0)
        t = np.r_[0.0, np.cumsum(dt)]
        tr = np.r_[0.0, np.cumsum(profile["supply_power_W"].to_numpy(float) * dt)]
        rg = np.r_[0.0, np.cumsum(profile["regen_power_W"].to_numpy(float) * dt)]
        s = np.r_[0.0, profile["s"].to_numpy(float)]
        return cls(label, t, tr, rg, s)

    @classmethod
    def synthetic(cls, label: str, powers_W, durations_s, length_m: float) -> RunTrace:
        """A run of constant-power phases (positive traction, negative regeneration), for tests.

        Distance grows linearly in time to ``length_m``.
        """
        p = np.asarray(powers_W, dtype=float)
        d = np.asarray(durations_s, dtype=float)
        t = np.r_[0.0, np.cumsum(d)]
        tr = np.r_[0.0, np.cumsum(np.maximum(p, 0) * d)]
        rg = np.r_[0.0, np.cumsum(np.maximum(-p, 0) * d)]
        return cls(label, t, tr, rg, length_m * t / t[-1])


@dataclass
class LineProfiles:
    """Run traces of a line in both directions, and where its stations are.

    Attributes
    ----------
    stations : list of str
        Stations in forward order.
    chainage : numpy.ndarray
        Position of each station along the forward direction. [m]
    runs : dict
        ``{"forward": [RunTrace, ...], "reverse": [...]}`` in the order a train drives them.
    aux_power_W : float
        Auxiliary load of each train. [W]
    driving : str
        How the runs were driven (``"cbr"``, ``"dp"``, ``"optimal"``, ``"synthetic"``).
    """

    stations: list
    chainage: np.ndarray
    runs: dict
    aux_power_W: float
    driving: str = "cbr"
    results: dict = field(default_factory=dict, repr=False)

    @property
    def length_m(self) -> float:
        return float(self.chainage[-1])

    def stops(self, direction: str) -> list:
        """Station indices (forward order) in the order a train of ``direction`` calls."""
        n = len(self.stations)
        return list(range(n)) if direction == "forward" else list(range(n - 1, -1, -1))

    def trip_time(self, direction: str, dwell_s=0.0) -> float:
        """Running time of one end-to-end trip plus its intermediate dwells. [s]"""
        runs = self.runs[direction]
        return float(sum(r.duration for r in runs) + np.sum(_dwells(dwell_s, len(runs) - 1)))

    @classmethod
    def from_line(cls, vehicle: Vehicle, line: Line | None = None, driving: str = "cbr",
                  **run_options) -> LineProfiles:
        """Drive every run of ``line`` (default the AALRT) once; open ends are skipped.

        Parameters
        ----------
        driving : str
            ``"cbr"``, ``"dp"`` or another method of :func:`aalrt.solve` (via
            :func:`aalrt.driving.run.simulate_run`: full traction, cruise, then the braking method),
            or ``"optimal"`` for optimal driving (``aalrt.optimal_run`` of
            :mod:`aalrt.driving`) in ``time_factor`` (default 1.05) times the CBR run's time,
            because the minimum-energy driving with no time target would crawl.
        **run_options
            Passed to the run function (e.g. ``n_steps``; ``ds``, ``dv``, ``receptivity`` and
            ``time_factor`` for ``"optimal"``).
        """
        from ..driving.run import simulate_run
        from ..driving.search import optimal_run

        line = line or Line.aalrt()
        segs = [s for s in line.runs() if not s.is_open_end]
        fwd = [s for s in segs if s.direction == "forward"]
        rev = [s for s in segs if s.direction == "reverse"]
        if driving == "optimal":
            optimal = optimal_run
            factor = float(run_options.pop("time_factor", 1.05))

            def drive(v, s, **kw):  # the CBR run's time, times time_factor
                t = simulate_run(v, s, "cbr").time_s * factor
                return optimal(v, s, running_time_s=t, **kw)
        else:
            def drive(v, s, **kw):
                return simulate_run(v, s, driving, **kw)
        results, runs = {}, {}
        for d, ss in (("forward", fwd), ("reverse", rev)):
            res = [drive(vehicle, s, **run_options) for s in ss]
            results[d] = res
            runs[d] = [RunTrace.from_profile(s.label, r.profile) for s, r in zip(ss, res,
                                                                                  strict=True)]
        stations = [fwd[0].from_station] + [s.to_station for s in fwd]
        chainage = np.r_[0.0, np.cumsum([s.length_m for s in fwd])]
        return cls(stations, chainage, runs, float(vehicle.aux_power_W), driving, results)

    @classmethod
    def synthetic(cls, stations, chainage, forward, reverse, aux_power_W=0.0) -> LineProfiles:
        """From :class:`RunTrace` lists (e.g. :meth:`RunTrace.synthetic`), for tests."""
        return cls(list(stations), np.asarray(chainage, float),
                   {"forward": list(forward), "reverse": list(reverse)}, float(aux_power_W),
                   "synthetic")


def _dwells(dwell_s, n: int) -> np.ndarray:
    d = np.broadcast_to(np.asarray(dwell_s, dtype=float), (n,)).copy() if np.ndim(dwell_s) == 0 \
        else np.asarray(dwell_s, dtype=float)
    if d.shape != (n,):
        raise ValueError(f"dwell_s must be a number or {n} values (one per intermediate stop), "
                         f"got {np.shape(dwell_s)}")
    if np.any(~np.isfinite(d)) or np.any(d < 0):
        raise ValueError(f"dwell_s must be finite and >= 0, got {dwell_s!r}")
    return d


class Timetable:
    """Train calls: one row per train and stop.

    Columns ``train``, ``direction``, ``stop`` (0-based in the trip), ``station``,
    ``arrival`` and ``departure`` (seconds from the start of service; NaN arrival at a train's
    first stop and NaN departure at its last). Validated against the run traces of
    :class:`LineProfiles` on construction (module docstring); errors name the row.
    """

    COLUMNS = ["train", "direction", "stop", "station", "arrival", "departure"]

    def __init__(self, table: pd.DataFrame, profiles: LineProfiles, source: str | None = None,
                 validate: bool = True):
        self.table = table[self.COLUMNS].reset_index(drop=True)
        self.profiles = profiles
        self.source = source
        if validate:
            self._validate()

    # ----------------------------------------------------------------- build
    @classmethod
    def regular(cls, profiles: LineProfiles, headway_s: float, dwell_s=30.0,
                span_s: float = 18 * 3600.0, first_departure_s=None, offset_s=None,
                dwells: dict | None = None) -> Timetable:
        """A regular timetable: a train from each terminus every ``headway_s``.

        Parameters
        ----------
        headway_s : float
            Interval between departures from each terminus (> 0). [s]
        dwell_s : float or array
            Dwell at each intermediate stop (one value, or one per stop). [s]
        span_s : float
            Service span: departures from the first terminus at
            first_departure, first_departure + headway, ... while < first_departure + span. [s]
        first_departure_s : dict, optional
            ``{"forward": t, "reverse": t}``; by default 0 and ``offset_s``. [s]
        offset_s : float, optional
            Reverse-direction offset when ``first_departure_s`` is not given (default half a
            headway). [s]
        dwells : dict, optional
            ``{"forward": array, "reverse": array}`` dwell per stop and direction; overrides
            ``dwell_s``. [s]
        """
        span = float(span_s)
        h, first_departure_s = first_departures(headway_s, offset_s, first_departure_s,
                                                both_allowed=True)
        if not np.isfinite(span) or span <= 0:
            raise ValueError(f"span_s must be > 0, got {span_s!r}")
        for d in DIRECTIONS:
            t = float(first_departure_s[d])
            if not np.isfinite(t):
                raise ValueError(f"first_departure_s[{d!r}] must be finite, got {t!r}")
        rows, train = [], 0
        for d in DIRECTIONS:
            runs = profiles.runs[d]
            dw = _dwells(dwells[d] if dwells else dwell_s, len(runs) - 1)
            if dw.size and h < dw.max():
                j = int(np.argmax(dw))
                st = profiles.stations[profiles.stops(d)[j + 1]]
                raise ValueError(f"headway_s={h:g} s is below the minimum {dw.max():g} s of "
                                 f"these dwells: the next {d} train would reach {st!r} before "
                                 f"the one ahead leaves it ({dw.max():g} s dwell)")
            dur = np.array([r.duration for r in runs])
            # departure offsets of each stop relative to the first departure
            dep_rel = np.r_[0.0, np.cumsum(dur[:-1] + dw)]
            arr_rel = dep_rel + dur
            stops = profiles.stops(d)
            t0 = float(first_departure_s[d])
            for k in range(int(np.ceil(span / h - 1e-12))):
                start = t0 + k * h
                if start >= t0 + span:
                    break
                for j, st in enumerate(stops):
                    arr = np.nan if j == 0 else start + arr_rel[j - 1]
                    dep = np.nan if j == len(stops) - 1 else start + dep_rel[j]
                    rows.append((train, d, j, profiles.stations[st], arr, dep))
                train += 1
        # valid by construction: every train of a direction runs the traces' own times with
        # the same dwells, one headway after the one ahead, and the headway is at least the
        # longest dwell (checked above), so none overlaps or overtakes (tested against
        # _validate); skipping the row-by-row check makes a period 5x faster to build
        return cls(pd.DataFrame(rows, columns=cls.COLUMNS), profiles, validate=False)

    @classmethod
    def from_csv(cls, path: str | Path, profiles: LineProfiles) -> Timetable:
        """Read a timetable CSV with columns ``train, station, arrival, departure``.

        Times in seconds or ``HH:MM[:SS]``; a train's first stop may leave ``arrival`` empty
        and its last stop ``departure``. Rows of one train must be in calling order; the
        direction follows from the station order. Errors name the file and the row.
        """
        path = Path(path)
        try:
            raw = pd.read_csv(path, comment="#", skipinitialspace=True, dtype=str)
        except pd.errors.EmptyDataError:
            raise ValueError(f"{path}: the file is empty; a timetable CSV needs the columns "
                             f"train, station, arrival, departure") from None
        except (pd.errors.ParserError, UnicodeDecodeError) as e:
            raise ValueError(f"{path}: not a readable CSV text file ({type(e).__name__}: "
                             f"{str(e).splitlines()[0][:120]}); a timetable CSV needs the "
                             f"columns train, station, arrival, departure") from None
        raw.columns = [str(c).strip() for c in raw.columns]
        missing = {"train", "station", "arrival", "departure"} - set(raw.columns)
        if missing:
            raise ValueError(f"{path}: missing column(s) {sorted(missing)}; "
                             f"found {list(raw.columns)}")
        if raw.empty:
            raise ValueError(f"{path}: no timetable rows below the header")
        lookup = {s.casefold(): i for i, s in enumerate(profiles.stations)}
        rows = []
        for train, g in raw.groupby("train", sort=False):
            idx = []
            for i, r in g.iterrows():
                name = str(r["station"]).strip()
                if name.casefold() not in lookup:
                    raise ValueError(f"{path}: row {i + 2}: unknown station {name!r}; stations "
                                     f"are {profiles.stations}")
                idx.append(lookup[name.casefold()])
            if len(idx) < 2:
                raise ValueError(f"{path}: train {train!r} (row {g.index[0] + 2}) has fewer "
                                 f"than two stops")
            d = "forward" if idx[1] > idx[0] else "reverse"
            for j, (i, r) in enumerate(g.iterrows()):
                arr = _seconds(r["arrival"], path, i + 2, "arrival")
                dep = _seconds(r["departure"], path, i + 2, "departure")
                rows.append((str(train), d, j, profiles.stations[idx[j]], arr, dep, i + 2,
                             idx[j]))
        table = pd.DataFrame(rows, columns=[*cls.COLUMNS, "_row", "_idx"])
        cls._check_order(table, path)
        return cls(table, profiles, source=str(path))

    @staticmethod
    def _check_order(table, path):
        for _train, g in table.groupby("train", sort=False):
            step = np.diff(g["_idx"].to_numpy())
            if np.any(np.abs(step) != 1) or np.any(step != step[0]):
                k = int(np.flatnonzero((np.abs(step) != 1) | (step != step[0]))[0]) + 1
                r = g.iloc[k]
                raise ValueError(f"{path}: row {r['_row']}: station {r['station']!r} does not "
                                 f"follow {g.iloc[k - 1]['station']!r} on the line (stops must "
                                 f"be neighbouring stations in one direction)")

    # ------------------------------------------------------------- validate
    def _where(self, i: int) -> str:
        r = self.table.iloc[i]
        where = f"{self.source}: " if self.source else ""
        return f"{where}row {i + 1} (train {r['train']!r}, {r['station']!r})"

    def _validate(self):
        tb, prof = self.table, self.profiles
        for i, (a, dep) in enumerate(zip(tb["arrival"], tb["departure"], strict=True)):
            if np.isfinite(a) and np.isfinite(dep) and dep < a:
                raise ValueError(f"{self._where(i)}: departure {dep:g} s is before arrival "
                                 f"{a:g} s")
        for _train, g in tb.groupby("train", sort=False):
            d = g["direction"].iloc[0]
            runs = prof.runs[d]
            order = [prof.stations[k] for k in prof.stops(d)]
            n = len(g)
            first = order.index(g["station"].iloc[0]) if g["station"].iloc[0] in order else -1
            if first < 0 or list(g["station"]) != order[first:first + n]:
                raise ValueError(f"{self._where(g.index[0])}: stations are not in the "
                                 f"{d} calling order")
            if not np.isfinite(g["departure"].iloc[0]):
                raise ValueError(f"{self._where(g.index[0])}: first stop needs a departure")
            for j in range(1, n):
                i = g.index[j]
                dep_prev = g["departure"].iloc[j - 1]
                arr = g["arrival"].iloc[j]
                if not (np.isfinite(dep_prev) and np.isfinite(arr)):
                    raise ValueError(f"{self._where(i)}: an intermediate call needs an arrival "
                                     f"and the previous call a departure")
                need = runs[first + j - 1].duration
                if arr - dep_prev < need - 1e-6:
                    raise ValueError(f"{self._where(i)}: arrival {arr:g} s is "
                                     f"{arr - dep_prev:g} s after the previous departure; the run "
                                     f"{runs[first + j - 1].label!r} takes {need:.1f} s")
        # overlap: trains of one direction keep their order and never share a station
        for d in DIRECTIONS:
            sub = tb[tb["direction"] == d]
            for st, g in sub.groupby("station", sort=False):
                times = np.where(np.isfinite(g["arrival"]), g["arrival"], g["departure"])
                leave = np.where(np.isfinite(g["departure"]), g["departure"], g["arrival"])
                order = np.argsort(times, kind="stable")
                for a, b in zip(order[:-1], order[1:], strict=True):
                    if times[b] < leave[a]:
                        ia, ib = g.index[a], g.index[b]
                        raise ValueError(f"{self._where(ib)}: arrives at {times[b]:g} s, before "
                                         f"train {tb.loc[ia, 'train']!r} ({d}) leaves "
                                         f"{st!r} at {leave[a]:g} s ({self._where(ia)}): "
                                         f"overlapping trains on one track")
        # overtaking between stations: the order at consecutive stops must not change
        for d in DIRECTIONS:
            sub = tb[tb["direction"] == d]
            if sub.empty:
                continue
            dep = sub.pivot_table(index="train", columns="station", values="departure",
                                  aggfunc="first")
            cols = [c for c in [prof.stations[k] for k in prof.stops(d)] if c in dep.columns]
            for c1, c2 in zip(cols[:-1], cols[1:], strict=True):
                arr2 = sub[sub["station"] == c2].set_index("train")["arrival"]
                both = pd.concat([dep[c1], arr2], axis=1, keys=["d", "a"]).dropna()
                if len(both) < 2:
                    continue
                both = both.sort_values("d")
                bad = np.flatnonzero(np.diff(both["a"].to_numpy()) < 0)
                if bad.size:
                    t1, t2 = both.index[bad[0]], both.index[bad[0] + 1]
                    i = int(sub[(sub["train"] == t2) & (sub["station"] == c2)].index[0])
                    raise ValueError(f"{self._where(i)}: train {t2!r} overtakes train {t1!r} "
                                     f"between {c1!r} and {c2!r} ({d}): overlapping trains "
                                     f"on one track")

    # -------------------------------------------------------------- queries
    def trips(self) -> list[dict]:
        """One dict per train: direction, first stop in the trip, departures, arrivals. [s]"""
        out = []
        prof = self.profiles
        for train, g in self.table.groupby("train", sort=False):
            d = g["direction"].iloc[0]
            order = [prof.stations[k] for k in prof.stops(d)]
            first = order.index(g["station"].iloc[0])
            out.append(dict(train=train, direction=d, first=first,
                            departure=g["departure"].to_numpy()[:-1],
                            arrival=g["arrival"].to_numpy()[1:]))
        return out

    @property
    def n_trains(self) -> int:
        return int(self.table["train"].nunique())

    def span(self) -> tuple[float, float]:
        """First departure and last arrival. [s]"""
        return (float(np.nanmin(self.table["departure"])),
                float(np.nanmax(self.table["arrival"])))

    def dwells(self) -> pd.Series:
        """Dwell time of every intermediate call. [s]"""
        return (self.table["departure"] - self.table["arrival"]).dropna()

    def __repr__(self) -> str:
        a, b = self.span()
        return f"Timetable({self.n_trains} trains, {a:g}-{b:g} s)"


MAX_TIME_S = 7 * 86400.0
"""Latest time a timetable CSV may give (a week after the start of service). [s]"""


def _seconds(value, path, row, col) -> float:
    """A time in seconds or HH:MM[:SS] (minutes and seconds below 60), in [0, MAX_TIME_S]."""
    if value is None or (isinstance(value, float) and np.isnan(value)) or str(value).strip() == "":
        return np.nan
    s = str(value).strip()
    where = f"{path}: row {row}, column {col!r}: {value!r}"
    try:
        if ":" in s:
            parts = [float(x) for x in s.split(":")]
            if len(parts) not in (2, 3):
                raise ValueError
            parts += [0.0] * (3 - len(parts))
            if not all(np.isfinite(parts)) or min(parts) < 0:
                raise ValueError
            for name, v in (("minutes", parts[1]), ("seconds", parts[2])):
                if v >= 60:
                    raise ValueError(f"{where}: {name} {v:g} must be below 60 (HH:MM:SS)")
            t = 3600 * parts[0] + 60 * parts[1] + parts[2]
        else:
            t = float(s)
    except ValueError as e:
        if str(e).startswith(str(path)):
            raise
        raise ValueError(f"{where} is not a time (seconds or HH:MM:SS)") from None
    if not np.isfinite(t) or t < 0 or t > MAX_TIME_S:
        raise ValueError(f"{where}: the time must lie in [0, {MAX_TIME_S:g}] s (a week from the "
                         f"start of service), got {t:g} s")
    return t


@dataclass
class TrainPowers:
    """Every train's power and position on a time grid (columns are slots, see module doc).

    Attributes
    ----------
    t0, dt : float
        Start of the grid and its step; step k covers [t0 + k dt, t0 + (k+1) dt). [s]
    power_W : numpy.ndarray, shape (T, S)
        Mean pantograph power in each step, traction + aux - regeneration. [W]
    traction_W, regen_W, aux_W : numpy.ndarray, shape (T, S)
        Its parts: supply power for traction, regenerated P_el, auxiliaries. [W]
    position_m : numpy.ndarray, shape (T, S)
        Chainage at the step's midpoint (0 for an idle slot). [m]
    active : numpy.ndarray of bool, shape (T, S)
    slot_of_train : dict
    """

    t0: float
    dt: float
    power_W: np.ndarray
    traction_W: np.ndarray
    regen_W: np.ndarray
    aux_W: np.ndarray
    position_m: np.ndarray
    active: np.ndarray
    slot_of_train: dict

    @property
    def n_steps(self) -> int:
        return self.power_W.shape[0]

    @property
    def time_s(self) -> np.ndarray:
        """Start of each step. [s]"""
        return self.t0 + self.dt * np.arange(self.n_steps)

    @classmethod
    def from_arrays(cls, power_W, position_m, dt: float = 1.0, t0: float = 0.0) -> TrainPowers:
        """Synthetic trains: given pantograph powers and positions (T, S); all active."""
        p = np.atleast_2d(np.asarray(power_W, dtype=float))
        x = np.broadcast_to(np.asarray(position_m, dtype=float), p.shape).copy()
        return cls(t0, dt, p, np.maximum(p, 0), np.maximum(-p, 0), np.zeros_like(p), x,
                   np.ones(p.shape, bool), {})


def train_powers(timetable: Timetable, dt: float = 1.0, t0: float | None = None,
                 t_end: float | None = None) -> TrainPowers:
    """Sample every train of ``timetable`` on a grid of step ``dt`` (module docstring).

    Parameters
    ----------
    dt : float
        Time step (> 0). [s]
    t0, t_end : float, optional
        Grid start and end; default the first departure and the last arrival. [s]

    Returns
    -------
    TrainPowers
    """
    if not np.isfinite(dt) or dt <= 0:
        raise ValueError(f"dt must be > 0, got {dt!r}")
    prof = timetable.profiles
    check_dt(prof, dt)
    trips = timetable.trips()
    a, b = timetable.span()
    t0 = a if t0 is None else float(t0)
    t_end = b if t_end is None else float(t_end)
    if not (np.isfinite(t0) and np.isfinite(t_end) and t_end > t0):
        raise ValueError(f"the grid needs t0 < t_end, got t0={t0!r}, t_end={t_end!r} s")
    n = int(np.ceil((t_end - t0) / dt - 1e-9))
    if n > MAX_STEPS:
        raise ValueError(f"the grid from {t0:g} s to {t_end:g} s at dt={dt:g} s has {n:,} steps "
                         f"(more than {MAX_STEPS:,}, a week of 1-s steps): check the timetable's "
                         f"times or give t0 / t_end")
    # per trip: absolute knots
    spans = []
    for trip in trips:
        d = trip["direction"]
        runs = prof.runs[d][trip["first"]:trip["first"] + len(trip["departure"])]
        stops = prof.stops(d)[trip["first"]:]
        sign = 1.0 if d == "forward" else -1.0
        start = float(trip["departure"][0])
        end = float(trip["departure"][-1] + runs[-1].duration)
        spans.append((start, end, d, runs, stops, sign, trip))
    order = sorted(range(len(spans)), key=lambda i: spans[i][0])
    free: list = []  # heap of (first free step, slot)
    slot_of, n_slots = {}, 0
    rng = []
    for i in order:
        start, end = spans[i][0], spans[i][1]
        j0 = max(int(np.floor((start - t0) / dt)), 0)
        j1 = min(int(np.ceil((end - t0) / dt)), n)
        if free and free[0][0] <= j0:
            _, s = heapq.heappop(free)
        else:
            s, n_slots = n_slots, n_slots + 1
        heapq.heappush(free, (j1, s))
        slot_of[spans[i][6]["train"]] = s
        rng.append((i, s, j0, j1))
    shape = (n, max(n_slots, 1))
    tr, rg, aux = np.zeros(shape), np.zeros(shape), np.zeros(shape)
    pos, active = np.zeros(shape), np.zeros(shape, bool)
    for i, s, j0, j1 in rng:
        if j1 <= j0:
            continue
        start, end, d, runs, stops, sign, trip = spans[i]
        deps = trip["departure"]
        tk = np.concatenate([dep + r.t for dep, r in zip(deps, runs, strict=True)])
        e_tr = np.concatenate(_offsets([r.traction_J for r in runs]))
        e_rg = np.concatenate(_offsets([r.regen_J for r in runs]))
        xk = np.concatenate([prof.chainage[st] + sign * r.s
                             for st, r in zip(stops, runs, strict=False)])
        edges = t0 + dt * np.arange(j0, j1 + 1)
        tr[j0:j1, s] = cell_energy(edges, tk, e_tr) / dt
        rg[j0:j1, s] = cell_energy(edges, tk, e_rg) / dt
        aux[j0:j1, s] = prof.aux_power_W * np.diff(np.clip(edges, start, end)) / dt
        pos[j0:j1, s] = np.interp(0.5 * (edges[:-1] + edges[1:]), tk, xk)
        active[j0:j1, s] = True
    return TrainPowers(t0, dt, tr + aux - rg, tr, rg, aux, pos, active, slot_of)


MAX_STEPS = 7 * 86400
"""Largest time grid :func:`train_powers` builds (a week of 1-s steps)."""

DT_WARN, DT_REFUSE = 0.02, 0.10
"""Share of the offered regeneration a step ``dt`` loses (:func:`dt_error`) above which
:func:`train_powers` warns, and above which it refuses."""


def dt_error(profiles: LineProfiles, dt: float) -> float:
    """Share of the offered regeneration lost by sampling the runs on steps of ``dt``. [-]

    Within one step a train's traction, auxiliaries and regeneration are netted, so a coarse
    step hides regeneration behind the same train's traction a few seconds earlier or later:
    the surplus offered to the line falls and the receptivity rises with it (3-h day at 6 min,
    CBR: 1,522 kWh offered and 94.7 % injected at dt = 1 s, 200 kWh and 98.7 % at 60 s). This
    is that loss, each run sampled alone from its departure, against the run traces' own
    resolution (their knots). It is a lower bound of the error in the receptivity: the
    exchange between trains is averaged over the step as well.
    """
    exact = grid = 0.0
    aux = profiles.aux_power_W
    for d in DIRECTIONS:
        for r in profiles.runs[d]:
            exact += np.maximum(-r.net_energy_in(r.t, aux), 0.0).sum()
            edges = np.r_[np.arange(0.0, r.duration, dt), r.duration]
            grid += np.maximum(-r.net_energy_in(edges, aux), 0.0).sum()
    return float(1.0 - grid / exact) if exact > 0 else 0.0


def check_dt(profiles: LineProfiles, dt: float) -> float:
    """Refuse a step that loses more than DT_REFUSE of the offered regeneration, warn above
    DT_WARN (:func:`dt_error`); returns the error. [-]"""
    shortest = min(r.duration for d in DIRECTIONS for r in profiles.runs[d])
    if dt > shortest:
        raise ValueError(f"dt={dt:g} s is longer than the shortest run ({shortest:.1f} s): "
                         f"the grid cannot resolve a run; use dt <= 1 s (the default)")
    err = dt_error(profiles, dt)
    msg = (f"dt={dt:g} s nets each train's traction and regeneration within a step and loses "
           f"{100 * err:.1f} % of the regeneration offered to the line (against the run "
           f"traces' resolution); the receptivity is overstated by at least that share's effect")
    if err > DT_REFUSE:
        raise ValueError(f"{msg}; refused above {100 * DT_REFUSE:g} %: use dt <= 1 s")
    if err > DT_WARN:
        warnings.warn(msg, stacklevel=3)
    return err


def first_departures(headway_s, offset_s=None, first_departure_s=None,
                     both_allowed: bool = False) -> tuple[float, dict]:
    """The checked headway [s] and each direction's first departure [s] of a regular
    timetable: ``first_departure_s`` as given, else forward at 0 and reverse at ``offset_s``
    (half a headway by default), an offset in [0, headway_s) (it repeats every headway).
    ``both_allowed``: ``offset_s`` is ignored when ``first_departure_s`` is given (else
    giving both is refused)."""
    h = float(headway_s)
    if not np.isfinite(h) or h <= 0:
        raise ValueError(f"headway_s must be > 0, got {headway_s!r}")
    if first_departure_s is None:
        off = 0.5 * h if offset_s is None else float(offset_s)
        if not (np.isfinite(off) and 0.0 <= off < h):
            raise ValueError(f"offset_s must lie in [0, headway_s) = [0, {h:g}) s (the offset "
                             f"repeats every headway), got {offset_s!r}")
        first_departure_s = {"forward": 0.0, "reverse": off}
    elif offset_s is not None and not both_allowed:
        raise ValueError("give offset_s or first_departure_s, not both")
    return h, first_departure_s


def _offsets(cums):
    out, base = [], 0.0
    for c in cums:
        out.append(base + c)
        base += c[-1]
    return out
