"""The timetable that uses regeneration best: dwell times and the offset between directions.

A mixed-integer linear programme (``scipy.optimize.milp``, HiGHS), the formulation of the
timetable papers (Das Gupta, Tobin and Pavel, Transportation Research Part B 93, 2016) on
the periodic pattern of a regular timetable:

* The timetable is periodic with headway H: every train of a direction keeps the same dwell
  times, so one period [0, H) describes the whole day (away from its first and last trains).
* Decision: the departure shift delta_{d,k} of run k of direction d from its regular time, on
  a grid of ``step_s``, as one-hot binaries x_{d,k,c}. Forward run 0 is the reference
  (delta = 0); reverse run 0's shift moves the offset between the directions.
* Bounds (all linear in x): each dwell d0 + delta_k - delta_{k-1} in ``dwell_bounds_s``; each
  trip's running time within ``trip_change_s`` of the regular one; the reverse offset in
  ``offset_bounds_s``.
* Objective: the regeneration used under the energy-exchange model
  (:mod:`aalrt.supply.exchange`): max sum_{t, s} z_{t,s} with z <= eta_tr Q_s(t) and
  z <= D_s(t), Q and D the offered regeneration and the demand in section s at period step t
  (sums of the runs' shifted profiles: linear in x). Since the traction energy does not
  depend on the shifts, this is also the timetable of least substation energy under that
  model. The auxiliary load of dwelling trains is counted as the regular timetable's.

The regular timetable (all shifts 0) is feasible, so the MILP optimum never uses less than
it under the model the MILP optimises; when HiGHS stops at its time limit with a worse
incumbent, the regular timetable is returned. :func:`optimise_timetable` reports both
timetables' proxy values and returns both timetables, so that the caller can measure the gain
by the physics -- :func:`aalrt.supply.load_flow` over a service span -- rather than by the proxy,
as notebook ``10_line_receptivity`` does.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd
import scipy.sparse as sp
from scipy.optimize import Bounds, LinearConstraint, milp

from .exchange import section_index
from .network import Network
from .timetable import DIRECTIONS, LineProfiles, Timetable, _dwells


@dataclass
class TimetableOptimum:
    """Result of :func:`optimise_timetable`.

    Attributes
    ----------
    regular, optimised : Timetable
        Over the span asked for.
    shifts_s : dict
        Departure shift of every run from its regular time, per direction. [s]
    dwells_s : dict
        Dwell at every intermediate stop, per direction. [s]
    offset_s : float
        Reverse-direction first departure after the forward one. [s]
    proxy_regular_J, proxy_optimised_J : float
        Regeneration used in one period under the exchange model, regular and optimised. [J]
    status : str
        HiGHS's message.
    """

    regular: Timetable
    optimised: Timetable
    shifts_s: dict
    dwells_s: dict
    offset_s: float
    proxy_regular_J: float
    proxy_optimised_J: float
    status: str
    headway_s: float
    bounds: dict

    def table(self) -> pd.DataFrame:
        """Dwell times of both timetables, one row per stop and direction. [s]"""
        rows = []
        for d in DIRECTIONS:
            st = self.regular.profiles.stops(d)[1:-1]
            base = self.bounds["dwell0"][d]
            for j, k in enumerate(st):
                rows.append(dict(direction=d, station=self.regular.profiles.stations[k],
                                 regular_dwell_s=base[j], optimised_dwell_s=self.dwells_s[d][j],
                                 shift_s=self.shifts_s[d][j + 1]))
        return pd.DataFrame(rows)


def _run_cells(trace, depart, dt, n, aux_W, chainage0, sign, network, sections):
    """Offered regeneration and demand of one run, by (section, period cell). [J]"""
    m0 = int(np.floor(depart / dt))
    m1 = int(np.ceil((depart + trace.duration) / dt))
    edges = dt * np.arange(m0, m1 + 1)
    tau = edges - depart
    e = trace.net_energy_in(tau, aux_W)
    mid = 0.5 * (tau[:-1] + tau[1:])
    x = chainage0 + sign * np.interp(mid, trace.t, trace.s)
    sec = section_index(x, network, sections)
    cells = np.arange(m0, m1) % n
    return sec, cells, np.maximum(-e, 0.0), np.maximum(e, 0.0)


def optimise_timetable(profiles: LineProfiles, network: Network, headway_s: float,
                       dwell_s=30.0, offset_s: float | None = None,
                       dwell_bounds_s=(20.0, 60.0), trip_change_s=(-30.0, 60.0),
                       offset_bounds_s=None, step_s: float = 5.0, efficiency: float = 0.9,
                       sections: str = "line", span_s: float = 3600.0,
                       time_limit_s: float = 30.0) -> TimetableOptimum:
    """Shift dwell times and the offset within bounds to use the most regeneration.

    Parameters
    ----------
    headway_s : float
        Headway of the periodic timetable, a multiple of ``step_s``. [s]
    dwell_s : float or array
        Regular dwell at each intermediate stop. [s]
    offset_s : float, optional
        Regular reverse-direction offset (default half a headway). [s]
    dwell_bounds_s : (float, float)
        Every dwell stays within these. [s]
    trip_change_s : (float, float)
        Change of each trip's running time from the regular one, (shortest, longest). [s]
    offset_bounds_s : (float, float), optional
        Reverse offset bounds (default: the whole period, [0, H)). [s]
    step_s : float
        Resolution of the shifts and of the period's time grid. [s]
    efficiency, sections
        Of the exchange model the MILP maximises (``sections="line"``: trains anywhere on the
        line exchange, the model closest to the load flow on this line).
    span_s : float
        Service span of the two timetables returned. [s]
    time_limit_s : float
        HiGHS time limit. [s]

    Returns
    -------
    TimetableOptimum
    """
    H, step = float(headway_s), float(step_s)
    if not np.isfinite(H) or H <= 0:
        raise ValueError(f"headway_s must be > 0, got {headway_s!r}")
    if not np.isfinite(step) or step <= 0:
        raise ValueError(f"step_s must be > 0, got {step_s!r}")
    n = H / step
    if abs(n - round(n)) > 1e-9:
        raise ValueError(f"headway_s={H:g} s must be a multiple of step_s={step:g} s")
    n = int(round(n))
    o0 = 0.5 * H if offset_s is None else float(offset_s)
    dmin, dmax = (float(v) for v in dwell_bounds_s)
    tmin, tmax = (float(v) for v in trip_change_s)
    olo, ohi = (0.0, H - step) if offset_bounds_s is None else (float(v) for v in offset_bounds_s)
    if not dmin <= dmax:
        raise ValueError(f"dwell_bounds_s must be (low, high) with low <= high, got "
                         f"{dwell_bounds_s!r}")
    if not tmin <= 0 <= tmax:
        raise ValueError(f"trip_change_s must contain 0 (the regular trip), got {trip_change_s!r}")
    if not olo <= o0 <= ohi:
        raise ValueError(f"offset_bounds_s {offset_bounds_s!r} must contain the regular offset "
                         f"{o0:g} s")
    dwell0, first = {}, {"forward": 0.0, "reverse": o0}
    cols = []  # (direction, run, shift in cells)
    q_rows, q_cols, q_val, d_val = [], [], [], []
    blocks = {}
    n_sec = int(section_index(network.positions, network, sections).max()) + 1
    for d in DIRECTIONS:
        runs = profiles.runs[d]
        K = len(runs)
        dw = _dwells(dwell_s, K - 1)
        if np.any(dw < dmin - 1e-9) or np.any(dw > dmax + 1e-9):
            raise ValueError(f"regular dwells {dw.tolist()} s must lie within dwell_bounds_s "
                             f"{dwell_bounds_s!r}")
        dwell0[d] = dw
        dur = np.array([r.duration for r in runs])
        dep = first[d] + np.r_[0.0, np.cumsum(dur[:-1] + dw)]
        stops = profiles.stops(d)
        sign = 1.0 if d == "forward" else -1.0
        blocks[d] = []
        for k, r in enumerate(runs):
            if d == "forward" and k == 0:
                lo, hi = 0, 0
            else:
                lo_s = max(k * (dmin - np.max(dw)), tmin) if k else 0.0
                hi_s = min(k * (dmax - np.min(dw)), tmax) if k else 0.0
                lo, hi = int(np.ceil(lo_s / step - 1e-9)), int(np.floor(hi_s / step + 1e-9))
                if d == "reverse":
                    lo += int(np.ceil((olo - o0) / step - 1e-9))
                    hi += int(np.floor((ohi - o0) / step + 1e-9))
            sec, cells, q, dem = _run_cells(r, dep[k], step, n, profiles.aux_power_W,
                                            profiles.chainage[stops[k]], sign, network, sections)
            idx = []
            for c in range(lo, hi + 1):
                j = len(cols)
                cols.append((d, k, c))
                idx.append(j)
                rows = sec * n + (cells + c) % n
                q_rows.append(rows), q_cols.append(np.full(rows.size, j))
                q_val.append(q), d_val.append(dem)
            blocks[d].append(idx)
    nx, nz = len(cols), n_sec * n
    rows = np.concatenate(q_rows)
    cc = np.concatenate(q_cols)
    Q = sp.csr_matrix((np.concatenate(q_val) / step, (rows, cc)), shape=(nz, nx))
    D = sp.csr_matrix((np.concatenate(d_val) / step, (rows, cc)), shape=(nz, nx))
    # auxiliaries of dwelling trains (regular timetable), spread over the line's sections
    n_dwell = sum(len(dwell0[d]) * np.mean(dwell0[d]) for d in DIRECTIONS) / H
    d0 = np.full(nz, n_dwell * profiles.aux_power_W / n_sec)
    shift = np.array([c * step for _, _, c in cols])
    A_rows, lo_b, hi_b = [], [], []
    Iz = sp.identity(nz, format="csr")
    A_rows.append(sp.hstack([-efficiency * Q, Iz]))
    lo_b.append(np.full(nz, -np.inf)), hi_b.append(np.zeros(nz))
    A_rows.append(sp.hstack([-D, Iz]))
    lo_b.append(np.full(nz, -np.inf)), hi_b.append(d0)

    def row_of(idx_sets_signs):
        r = np.zeros(nx + nz)
        for idx, s in idx_sets_signs:
            r[idx] += s * shift[idx]
        return r

    extra = []
    for d in DIRECTIONS:
        for idx in blocks[d]:
            r = np.zeros(nx + nz)
            r[idx] = 1.0
            extra.append((r, 1.0, 1.0))
        for k in range(1, len(blocks[d])):
            base = dwell0[d][k - 1]
            extra.append((row_of([(blocks[d][k], 1), (blocks[d][k - 1], -1)]),
                          dmin - base, dmax - base))
        extra.append((row_of([(blocks[d][-1], 1), (blocks[d][0], -1)]), tmin, tmax))
    A_rows.append(sp.csr_matrix(np.array([e[0] for e in extra])))
    lo_b.append(np.array([e[1] for e in extra])), hi_b.append(np.array([e[2] for e in extra]))
    A = sp.vstack(A_rows, format="csr")
    cons = LinearConstraint(A, np.concatenate(lo_b) - 1e-9, np.concatenate(hi_b) + 1e-9)
    c_obj = np.r_[np.zeros(nx), -np.ones(nz)] * step
    integrality = np.r_[np.ones(nx), np.zeros(nz)]
    bounds = Bounds(np.zeros(nx + nz), np.r_[np.ones(nx), np.full(nz, np.inf)])
    res = milp(c_obj, constraints=cons, integrality=integrality, bounds=bounds,
               options={"time_limit": float(time_limit_s), "disp": False})
    x0 = np.array([1.0 if c == 0 else 0.0 for _, _, c in cols])
    z0 = np.minimum(efficiency * (Q @ x0), D @ x0 + d0)
    proxy_regular = float(z0.sum() * step)
    if res.x is None or -res.fun < proxy_regular:
        x, proxy_opt, status = x0, proxy_regular, f"{res.message} (regular kept)"
    else:
        x, proxy_opt, status = np.round(res.x[:nx]), float(-res.fun), res.message
    shifts, dwells = {}, {}
    for d in DIRECTIONS:
        shifts[d] = np.array([shift[idx][x[idx] > 0.5][0] for idx in blocks[d]])
        dwells[d] = dwell0[d] + np.diff(shifts[d])
    offset = o0 + shifts["reverse"][0]
    reg = Timetable.regular(profiles, H, span_s=span_s, offset_s=o0, dwells=dwell0)
    opt = Timetable.regular(profiles, H, span_s=span_s, dwells=dwells,
                            first_departure_s={"forward": 0.0, "reverse": offset})
    return TimetableOptimum(reg, opt, shifts, dwells, float(offset), proxy_regular, proxy_opt,
                            str(status), H, dict(dwell=(dmin, dmax), trip=(tmin, tmax),
                                                 offset=(olo, ohi), dwell0=dwell0, step=step))


# ------------------------------------------------------------------ judged by the load flow
@dataclass
class TimetableSearch:
    """Result of :func:`search_timetable`: a periodic timetable judged by the load flow.

    Attributes
    ----------
    headway_s, offset_s : float
        Headway and the reverse direction's first departure after the forward one. [s]
    shifts_s : dict
        Departure shift of every run of each direction from the pattern (regular dwells,
        chosen traces); run 0 of each direction is 0 (the offset moves the reverse one). [s]
    variant : dict
        Index into ``variants`` of the trace each run is driven with (0: the base driving;
        higher: a running-time supplement). [-]
    dwells_s : dict
        Dwell at each intermediate stop, per direction. [s]
    profiles : LineProfiles
        The runs as chosen (``variant``), for :meth:`timetable` and :func:`period_row`.
    energy_kWh, regular_kWh : float
        Net supply energy of one steady period (:func:`aalrt.supply.service.period_row`):
        this timetable's, and the best regular timetable's (the seed it must beat). [kWh]
    regular_offset_s : float
        Offset of that best regular timetable. [s]
    n_evals : int
        Load flows run.
    history : pandas.DataFrame
        Every accepted move: evaluation number, move, energy [kWh].
    """

    headway_s: float
    offset_s: float
    shifts_s: dict
    variant: dict
    dwells_s: dict
    profiles: LineProfiles
    energy_kWh: float
    regular_kWh: float
    regular_offset_s: float
    n_evals: int
    history: pd.DataFrame
    dwell_s: float

    @property
    def saving(self) -> float:
        """Net supply energy saved against the best regular timetable, a share of it. [-]"""
        return 1.0 - self.energy_kWh / self.regular_kWh

    def timetable(self, span_s: float) -> Timetable:
        """The searched timetable over ``span_s``. [s]"""
        return Timetable.regular(self.profiles, self.headway_s, span_s=span_s,
                                 dwells=self.dwells_s,
                                 first_departure_s={"forward": 0.0, "reverse": self.offset_s})

    def table(self) -> pd.DataFrame:
        """Per run: direction, run label, variant, departure shift [s], dwell before it [s]."""
        rows = []
        for d in DIRECTIONS:
            for k, r in enumerate(self.profiles.runs[d]):
                rows.append(dict(direction=d, run=r.label, variant=int(self.variant[d][k]),
                                 running_time_s=r.duration, shift_s=float(self.shifts_s[d][k]),
                                 dwell_before_s=float(self.dwells_s[d][k - 1]) if k else np.nan))
        return pd.DataFrame(rows)


def _mixed(variants, choice):
    base = variants[0]
    runs = {d: [variants[v].runs[d][k] for k, v in enumerate(choice[d])] for d in DIRECTIONS}
    return LineProfiles(base.stations, base.chainage, runs, base.aux_power_W,
                        base.driving if not any(np.any(choice[d]) for d in DIRECTIONS)
                        else f"{base.driving} + supplements")


def search_timetable(variants, network: Network, headway_s: float, regular_sweep=None,
                     dwell_s: float = 30.0, dwell_bounds_s=(20.0, 45.0),
                     trip_change_s=(-20.0, 40.0), steps_s=(20.0, 10.0, 5.0, 2.0),
                     seeds=(), max_evals: int = 300, dt: float = 1.0, rng=0,
                     moves=("offset", "shift", "variant"), **options) -> TimetableSearch:
    """A periodic timetable of least substation energy, searched with the load flow itself.

    The objective is the net supply energy (substation output minus what inverters return)
    of one period of the timetable's steady state, from :func:`aalrt.supply.load_flow`
    (:func:`aalrt.supply.service.period_row`, the short span: one headway, every train of the
    day's middle on the line). A coordinate pattern search moves, one at a time, the offset
    between the directions, the departure of each run (each move shifts one run and changes
    the dwells before and after it), and, when ``variants`` holds more than one set of traces,
    the trace each run is driven with (a running-time supplement: e.g. optimal driving at
    +3 % of the CBR time, ``LineProfiles.from_line(veh, driving="optimal",
    time_factor=1.03)``); a move is kept when the load flow says it saves energy; the step
    halves through ``steps_s`` when no move pays. It starts from the best regular timetable of
    ``regular_sweep`` (and from each of ``seeds``, e.g. the MILP's :class:`TimetableOptimum`,
    keeping the better), so it never returns a timetable the load flow rates worse than that.

    Parameters
    ----------
    variants : LineProfiles or sequence of LineProfiles
        The base traces first; further sets (same stations) are the per-run supplements.
    headway_s : float
        [s]
    regular_sweep : pandas.DataFrame, optional
        :func:`aalrt.supply.service.offset_band_sweep` of the base traces at this headway:
        its offset of least net supply is the seed and the timetable to beat. By default a
        sweep at 5-s offsets is run.
    dwell_s : float
        Regular dwell at every intermediate stop. [s]
    dwell_bounds_s : (float, float)
        Every dwell stays within these. [s]
    trip_change_s : (float, float)
        Change of each trip's end-to-end time (supplements included) from the regular one. [s]
    steps_s : sequence of float
        Move sizes of the departures and the offset, coarse to fine. [s]
    seeds : sequence
        Other starting points: :class:`TimetableOptimum`, :class:`TimetableSearch` (with the
        base traces) or dicts with ``offset_s`` and ``shifts_s``.
    max_evals : int
        Budget of load flows.
    dt : float
        Time step of the load flow. [s]
    rng : int or numpy.random.Generator
        Order in which the coordinates are tried.
    moves : sequence of {"offset", "shift", "variant"}
        The coordinates searched (``("offset",)``: the best regular timetable, its offset
        refined below the sweep's resolution; the fair reference for the other moves).
    **options
        Passed to :func:`aalrt.supply.load_flow`.

    Returns
    -------
    TimetableSearch
    """
    from .service import offset_band_sweep, period_row

    if isinstance(variants, LineProfiles):
        variants = [variants]
    variants = list(variants)
    base = variants[0]
    for v in variants[1:]:
        if list(v.stations) != list(base.stations) or any(
                len(v.runs[d]) != len(base.runs[d]) for d in DIRECTIONS):
            raise ValueError("every variant must have the base's stations and runs")
    H = float(headway_s)
    if not np.isfinite(H) or H <= 0:
        raise ValueError(f"headway_s must be > 0, got {headway_s!r}")
    dmin, dmax = (float(x) for x in dwell_bounds_s)
    tmin, tmax = (float(x) for x in trip_change_s)
    d0 = float(dwell_s)
    if not dmin <= d0 <= dmax:
        raise ValueError(f"dwell_s={d0:g} s must lie within dwell_bounds_s {dwell_bounds_s!r}")
    if not tmin <= 0 <= tmax:
        raise ValueError(f"trip_change_s must contain 0 (the regular trip), got {trip_change_s!r}")
    if int(max_evals) < 1:
        raise ValueError(f"max_evals must be >= 1, got {max_evals!r}")
    rng = np.random.default_rng(rng)
    if regular_sweep is None:
        regular_sweep = offset_band_sweep(base, network, H, d0, offset_step_s=5.0, dt=dt,
                                          **options)
    best_row = regular_sweep.loc[regular_sweep["net_supply_kWh"].idxmin()]
    reg_kwh, reg_off = float(best_row["net_supply_kWh"]), float(best_row["offset_s"])
    K = {d: len(base.runs[d]) for d in DIRECTIONS}
    dur = {d: np.array([[v.runs[d][k].duration for k in range(K[d])] for v in variants])
           for d in DIRECTIONS}
    cache, n_evals = {}, [0]

    def dwells_of(shifts):
        return {d: d0 + np.diff(shifts[d]) for d in DIRECTIONS}

    def feasible(off, shifts, choice):
        for d in DIRECTIONS:
            dw = d0 + np.diff(shifts[d])
            if np.any(dw < dmin - 1e-9) or np.any(dw > dmax + 1e-9) or dw.max() > H:
                return False
            extra = dur[d][choice[d], np.arange(K[d])].sum() - dur[d][0].sum()
            change = shifts[d][-1] + extra
            if not tmin - 1e-9 <= change <= tmax + 1e-9:
                return False
        return 0.0 <= off < H

    def energy(off, shifts, choice):
        key = (round(off, 6),) + tuple(np.round(np.r_[shifts["forward"], shifts["reverse"]], 6)) \
            + tuple(np.r_[choice["forward"], choice["reverse"]])
        if key not in cache:
            n_evals[0] += 1
            row = period_row(_mixed(variants, choice), network, H, dwells=dwells_of(shifts),
                             first_departure_s={"forward": 0.0, "reverse": off}, dt=dt,
                             effective=False, **options)
            cache[key] = row["net_supply_kWh"]
        return cache[key]

    zero = {d: np.zeros(K[d]) for d in DIRECTIONS}
    choice0 = {d: np.zeros(K[d], int) for d in DIRECTIONS}
    starts = [(reg_off, zero, "best regular")]
    for sd in seeds:
        if isinstance(sd, TimetableOptimum):
            sh = {d: np.asarray(sd.shifts_s[d], float) - sd.shifts_s[d][0] for d in DIRECTIONS}
            starts.append((float(sd.offset_s) % H, sh, "MILP"))
        elif isinstance(sd, TimetableSearch):  # its departures; its traces are not carried over
            if any(np.any(sd.variant[d]) for d in DIRECTIONS):
                raise ValueError("a TimetableSearch seed must use the base traces only")
            starts.append((float(sd.offset_s) % H, {d: np.asarray(sd.shifts_s[d], float)
                                                     for d in DIRECTIONS}, "earlier search"))
        else:
            starts.append((float(sd["offset_s"]) % H,
                           {d: np.asarray(sd["shifts_s"][d], float) for d in DIRECTIONS}, "seed"))
    x = None
    hist = []
    for off, sh, label in starts:
        if not feasible(off, sh, choice0):
            continue
        e = energy(off, sh, choice0)
        hist.append(dict(eval=n_evals[0], move=f"start: {label}", energy_kWh=e))
        if x is None or e < x[3]:
            x = (off, {d: sh[d].copy() for d in DIRECTIONS}, choice0, e)
    off, shifts, choice, f = x
    bad = set(moves) - {"offset", "shift", "variant"}
    if bad or not moves:
        raise ValueError(f"moves must be some of 'offset', 'shift', 'variant', got {moves!r}")
    coords = [("offset", None, 0)] if "offset" in moves else []
    if "shift" in moves:
        coords += [("shift", d, k) for d in DIRECTIONS for k in range(1, K[d])]
    if len(variants) > 1 and "variant" in moves:
        coords += [("variant", d, k) for d in DIRECTIONS for k in range(K[d])]
    for step in steps_s:
        improved = True
        while improved and n_evals[0] < max_evals:
            improved = False
            for i in rng.permutation(len(coords)):
                if n_evals[0] >= max_evals:
                    break
                kind, d, k = coords[i]
                trials = []
                if kind == "offset":
                    trials = [((off + s * step) % H, shifts, choice) for s in (1, -1)]
                elif kind == "shift":
                    for s in (1, -1):
                        sh = {dd: shifts[dd].copy() for dd in DIRECTIONS}
                        sh[d][k] += s * step
                        trials.append((off, sh, choice))
                else:
                    for v in range(len(variants)):
                        if v == choice[d][k]:
                            continue
                        ch = {dd: choice[dd].copy() for dd in DIRECTIONS}
                        ch[d][k] = v
                        trials.append((off, shifts, ch))
                for t_off, t_sh, t_ch in trials:
                    if n_evals[0] >= max_evals:
                        break
                    if not feasible(t_off, t_sh, t_ch):
                        continue
                    e = energy(t_off, t_sh, t_ch)
                    if e < f - 1e-9:
                        off, shifts, choice, f = t_off, t_sh, t_ch, e
                        hist.append(dict(eval=n_evals[0], move=f"{kind} {d or ''} {k} "
                                         f"(step {step:g} s)".replace("  ", " "), energy_kWh=e))
                        improved = True
                        break
    prof = _mixed(variants, choice)
    return TimetableSearch(H, float(off), shifts, choice, dwells_of(shifts), prof, float(f),
                           reg_kwh, reg_off, n_evals[0], pd.DataFrame(hist), d0)
