"""The operator's answer: the substation energy of a day of service, lever by lever.

Issue 20, parts 4 and 6. Two steps:

1. **Driving inside the day** (:func:`trip_driving`). Each run's energy-optimal driving
   (:func:`aalrt.driving.optimal_front`) traces its front of net energy E_i against running
   time T_i. A trip (every run of one direction) given a total running time sum_i T_i = B
   uses least energy when every run sits at the same slope dE_i/dT_i of its front (equal
   marginal energy per second; the Lagrange condition of min sum_i E_i s.t. sum_i T_i = B):
   :func:`aalrt.supply.service.allocate_slack` finds it on the fronts' lower convex hulls,
   exactly for the piecewise-linear hulls (greedy on the hull segments, steepest saving per
   second first). The hull's energy at an allocated time is an estimate: between two points
   of a DP front the run driven at that time differs from the chord by the grid's duality
   gap (either way).
   The alternative it is measured against is the uniform supplement, every run at
   (1 + x) times its CBR time. Either set of running times is then driven by
   :func:`aalrt.driving.optimal_runs` (the time search meets each target), so the traces the
   load flow sees are real optimal runs, not hull interpolations.

2. **The table** (:func:`answer_table`): the net supply energy of an 18-h day (the steady
   period's hourly figure times the span: the first and last trips, the line filling and
   emptying, are left out, an effect notebook 10 measures) at each headway, under each lever,
   as min / median / max over the offset between the two directions (the regular
   timetable's free phase), with the effective receptivity beside it. Levers:

   * ``CBR``, ``optimal braking``, ``optimal driving +x %`` (uniform and allocated): sets of
     run traces, each on the regular timetable over the offsets
     (:func:`aalrt.supply.service.offset_band_sweep`);
   * ``+ optimised timetable``: :func:`aalrt.supply.schedule_opt.search_timetable` (offset,
     dwell shifts, the base or a slower trace per run, judged by the load flow) on top of the
     best driving row, started from each regular timetable of the sweep (or an evenly spaced
     subset, ``timetable_starts``): a local search, so its result depends on where it
     starts; the band is min / median / max over the starting offsets;
   * ``+ stores``: a wayside store at every substation on top of the best driving row; stores
     carry charge between periods, so each offset runs ``n_periods`` steady periods and takes
     the last (:func:`store_period_row`, the drift between the last two periods reported);
   * ``+ one reversible substation``: an inverter at the one substation where it saves most
     at the median offset (every substation tried, at each headway), on top of the best
     driving row.

   Each ``+`` row adds its lever alone to the best driving row (not to each other), so that
   the rows say which lever pays most at which headway.
"""

from __future__ import annotations

import dataclasses
import functools
import warnings

import numpy as np
import pandas as pd

from ..driving.run import simulate_run
from ..driving.search import optimal_front, optimal_runs
from ..io.line import Line
from ..io.vehicle import Vehicle
from .loadflow import load_flow
from .network import Network
from .service import (
    BAND,
    KWH,
    _map,
    _sums,
    allocate_slack,
    no_regen,
    offset_band_sweep,
    period_row,
    steady_powers,
)
from .timetable import (
    DIRECTIONS,
    LineProfiles,
    RunTrace,
    TrainPowers,
    first_departures,
)

#: Time penalties of the fronts [J/s]: 0 (least energy) to past the flat-out driving of the
#: AALRT runs (about 5 MW/s gives the minimum running time to 0.1 s there).
FRONT_PENALTIES = np.r_[0.0, np.geomspace(2e4, 2e7, 19)]


# ------------------------------------------------------------------ optimal driving in the day
def _segments(line):
    segs = [s for s in line.runs() if not s.is_open_end]
    return {d: [s for s in segs if s.direction == d] for d in DIRECTIONS}


def _receptivity_of(receptivity, seg) -> float:
    if isinstance(receptivity, dict):
        try:
            return float(receptivity[(seg.direction, seg.label)])
        except KeyError:
            raise ValueError(f"receptivity has no entry for run {seg.label!r} ({seg.direction}); "
                             f"give a float or a dict keyed (direction, run label)") from None
    return float(receptivity)


def _front_job(args):
    vehicle, seg, penalties, receptivity, grid = args
    cbr = simulate_run(vehicle, seg, "cbr").time_s
    f = optimal_front(vehicle, seg, _receptivity_of(receptivity, seg), penalties=penalties,
                      **grid)
    return f.assign(run=seg.label, direction=seg.direction, cbr_time_s=cbr)


def _drive_job(args):
    vehicle, seg, times, receptivity, grid = args
    return optimal_runs(vehicle, seg, times, _receptivity_of(receptivity, seg),
                        at_least_minimum=True, **grid)


def trip_driving(vehicle: Vehicle | None = None, line: Line | None = None,
                 supplements=(0.03, 0.05), receptivity: float = 1.0, executor=None,
                 penalties=None, **grid) -> tuple[dict, pd.DataFrame]:
    """Optimal driving of every run at a trip supplement, uniform and allocated.

    Parameters
    ----------
    supplements : sequence of float
        Trip running time = (1 + x) x the CBR trip's (running times only, dwells apart). [-]
    receptivity : float or dict
        Share of the surplus regeneration the line takes, assumed by the driving; a dict
        ``{(direction, run label): share}`` gives each run its own
        (:func:`receptivity_fixed_point`). [-]
    executor : concurrent.futures.Executor, optional
        Maps the runs (fronts, then the drives).
    penalties : sequence of float, optional
        Time penalties of the fronts (default :data:`FRONT_PENALTIES`). [J/s]
    **grid
        ``ds``, ``dv``, ``max_span`` of :func:`aalrt.driving.optimal_run`.

    Returns
    -------
    profiles : dict
        ``{"optimal +3 % uniform": LineProfiles, "optimal +3 % allocated": ..., ...}``.
    table : pandas.DataFrame
        One row per (direction, supplement, allocation): the trip's target and driven running
        time [s], its net energy driven [MJ] and estimated on the hulls [MJ] (allocated), the
        runs' largest time miss [s].
    """
    vehicle = vehicle or Vehicle.aalrt()
    line = line or Line.aalrt()
    pens = FRONT_PENALTIES if penalties is None else np.asarray(penalties, float)
    xs = [float(x) for x in supplements]
    for x in xs:
        if not (0.0 <= x <= 1.0):
            raise ValueError(f"supplements must lie in [0, 1] (a share of the CBR trip time), "
                             f"got {x!r}")
    segs = _segments(line)
    flat = [s for d in DIRECTIONS for s in segs[d]]
    fr = pd.concat(_map(executor, _front_job,
                        [(vehicle, s, pens, receptivity, grid) for s in flat]),
                   ignore_index=True)
    times, predicted = {}, {}
    for d in DIRECTIONS:
        fd = fr[fr.direction == d]
        cbr = fd.groupby("run", sort=False).cbr_time_s.first()
        fronts = {k: (g.time_s.to_numpy(), 1e6 * g.net_MJ.to_numpy())
                  for k, g in fd.groupby("run", sort=False)}
        for x in xs:
            budget = (1.0 + x) * float(cbr.sum())
            lo = sum(float(v[0][0]) for v in fronts.values())   # the fastest trip on the grid
            al = allocate_slack(fronts, max(budget, lo))
            times[(d, x, "uniform")] = ((1.0 + x) * cbr).to_dict()
            times[(d, x, "allocated")] = al.time_s.to_dict()
            predicted[(d, x)] = float(al.energy_J.sum()) / 1e6
    keys = [(x, a) for x in xs for a in ("uniform", "allocated")]
    jobs = [(vehicle, s, [times[(s.direction, x, a)][s.label] for x, a in keys], receptivity,
             grid) for s in flat]
    driven = dict(zip([s.label + "|" + s.direction for s in flat],
                      _map(executor, _drive_job, jobs), strict=True))
    stations = [segs["forward"][0].from_station] + [s.to_station for s in segs["forward"]]
    chainage = np.r_[0.0, np.cumsum([s.length_m for s in segs["forward"]])]
    profiles, rows = {}, []
    for j, (x, a) in enumerate(keys):
        label = f"optimal +{100 * x:g} % {a}"
        runs, results = {}, {}
        for d in DIRECTIONS:
            res = [driven[s.label + "|" + d][j] for s in segs[d]]
            results[d] = res
            runs[d] = [RunTrace.from_profile(s.label, r.profile) for s, r in zip(segs[d], res,
                                                                                  strict=True)]
            target = sum(times[(d, x, a)].values())
            miss = max(abs(r.time_s - times[(d, x, a)][s.label])
                       for s, r in zip(segs[d], res, strict=True))
            rows.append(dict(direction=d, supplement=x, allocation=a, target_time_s=target,
                             time_s=sum(r.time_s for r in res),
                             net_MJ=sum(r.net_energy_J for r in res) / 1e6,
                             hull_MJ=predicted[(d, x)] if a == "allocated" else np.nan,
                             max_run_miss_s=miss))
        profiles[label] = LineProfiles(stations, chainage, runs, float(vehicle.aux_power_W),
                                       label, results)
    return profiles, pd.DataFrame(rows)


# ------------------------------------------------------------------ stores over periods
def store_period_row(profiles: LineProfiles, network: Network, headway_s: float,
                     offset_s: float, dwell_s=30.0, n_periods: int = 16, dt: float = 1.0,
                     reference: Network | None = None, **options) -> dict:
    """Steady period of a regular timetable on a network with stores (their charge carries).

    Runs ``n_periods`` periods of the steady state (:func:`steady_window`) from stores at
    their initial charge and averages the last half of them; ``store_drift_kWh`` is the
    mean change per period of the energy the stores hold over those, and
    ``period_change_kWh`` the change of the net supply between the last two periods (both
    ~0 once periodic; the drift bounds what the stores lend to or borrow from the average).
    The effective receptivity's reference is the same trains with no regeneration reaching
    the line on ``reference`` (default ``network`` without its stores).

    Returns
    -------
    dict
        As a row of :func:`offset_band_sweep` (per period [kWh] and ``*_kWh_per_h``).
    """
    if int(n_periods) < 2:
        raise ValueError(f"n_periods must be >= 2 (one to settle, one to keep), got {n_periods!r}")
    n_periods = int(n_periods)
    dt = float(dt)
    H, first = first_departures(headway_s, offset_s)
    tt, tp, t0 = steady_powers(profiles, H, first, dwell_s, dt, n_periods)
    n = int(round(H / dt))
    lf = load_flow(tp, network, **options)
    ref_net = reference or dataclasses.replace(network, stores=(), inverters=())
    lf0 = load_flow(no_regen(_last(tp, n)), ref_net, **options)
    per = _sums(lf, n_periods, n)
    base = _sums(lf0, 1, n)
    keep = slice(n_periods - max(1, n_periods // 2), n_periods)   # the last half, averaged
    m = keep.stop - keep.start
    supply = per["substation_J"] - per["regen_returned_J"]
    net_supply = float(supply[keep].mean())
    held = lf.store_energy_J.sum(axis=1)
    offered = float(per["regen_offered_J"][keep].mean())
    b = float(base["substation_J"][0] - base["regen_returned_J"][0])
    row = dict(offset_s=float(offset_s), headway_s=H, span="period", n_periods=n_periods,
               periods_kept=m, net_supply_kWh=net_supply / KWH, net_no_regen_kWh=b / KWH,
               substation_kWh=float(per["substation_J"][keep].mean()) / KWH,
               substation_saved_kWh=(b - net_supply) / KWH, regen_offered_kWh=offered / KWH,
               receptivity_effective=(b - net_supply) / offered if offered > 0 else np.nan,
               receptivity_injected=float(per["regen_injected_J"][keep].mean()) / offered
               if offered > 0 else np.nan,
               store_drift_kWh=float(held[-1] - held[n * keep.start]) / m / KWH,
               period_change_kWh=float(supply[-1] - supply[-2]) / KWH,
               unconverged_steps=float(per["unconverged_steps"][keep].sum()))
    for key in ("net_supply", "substation_saved", "regen_offered", "substation"):
        row[f"{key}_kWh_per_h"] = row[f"{key}_kWh"] * 3600.0 / H
    return row


def _last(tp: TrainPowers, n: int) -> TrainPowers:
    """The last ``n`` steps of ``tp``."""
    return TrainPowers(tp.t0 + (tp.n_steps - n) * tp.dt, tp.dt, tp.power_W[-n:],
                       tp.traction_W[-n:], tp.regen_W[-n:], tp.aux_W[-n:],
                       tp.position_m[-n:], tp.active[-n:], tp.slot_of_train)


def _store_job(offset_s, profiles, network, headway_s, dwell_s, n_periods, options):
    return store_period_row(profiles, network, headway_s, offset_s, dwell_s, n_periods,
                            **options)


# ------------------------------------------------------------------ receptivity per run
class ReceptivityWarning(UserWarning):
    """:func:`receptivity_fixed_point` stopped at its iteration cap before it settled."""


def _receptivity_sweep(profiles: LineProfiles, network: Network, headway_s: float,
                       dwell_s=30.0, n_offsets: int = 12, dt: float = 1.0,
                       **options) -> tuple[pd.DataFrame, pd.DataFrame]:
    """:func:`run_receptivity` and :func:`offset_band_sweep` at the same offsets, from one
    set of load flows (the sweep's; each run's share read from them)."""
    H, n = float(headway_s), int(n_offsets)
    if n < 1:
        raise ValueError(f"n_offsets must be >= 1, got {n_offsets!r}")
    edges = np.asarray(profiles.chainage, float)
    offered = {d: np.zeros(len(profiles.runs[d])) for d in DIRECTIONS}
    injected = {d: np.zeros(len(profiles.runs[d])) for d in DIRECTIONS}
    tot = dict(inj=0.0, saved=0.0)

    def read(ks, tp, lf, ref, nf):
        off = np.maximum(-lf.requested_W, 0) * dt
        inj = np.maximum(-lf.train_power_W, 0) * dt
        tot["inj"] += inj.sum()
        tot["saved"] += ((ref.substation_W.sum() - ref.inverter_W.sum())
                         - (lf.substation_W.sum() - lf.inverter_W.sum())) * dt
        seg = np.clip(np.searchsorted(edges, tp.position_m, side="right") - 1, 0,
                      len(edges) - 2)
        for d, cols in (("forward", slice(0, nf)), ("reverse", slice(nf, None))):
            idx = seg[:, cols] if d == "forward" else len(edges) - 2 - seg[:, cols]
            np.add.at(offered[d], idx.ravel(), off[:, cols].ravel())
            np.add.at(injected[d], idx.ravel(), inj[:, cols].ravel())

    sweep = offset_band_sweep(profiles, network, H, dwell_s, offset_step_s=H / n, dt=dt,
                              on_flow=read, **options)
    scale = tot["saved"] / tot["inj"] if tot["inj"] > 0 else 1.0
    rows = []
    for d in DIRECTIONS:
        for i, r in enumerate(profiles.runs[d]):
            o = offered[d][i]
            rec = injected[d][i] / o if o > 0 else 1.0
            rows.append(dict(direction=d, run=r.label, offered_kWh=o / KWH,
                             receptivity_injected=rec,
                             receptivity_effective=min(1.0, max(0.0, rec * scale))))
    return pd.DataFrame(rows).set_index(["direction", "run"]), sweep


def run_receptivity(profiles: LineProfiles, network: Network, headway_s: float,
                    dwell_s=30.0, n_offsets: int = 12, dt: float = 1.0,
                    **options) -> pd.DataFrame:
    """Each run's share of its offered regeneration the line takes, over the offsets.

    The steady period (:func:`steady_window`) of a regular timetable at ``n_offsets``
    offsets k H / n_offsets (H / n_offsets a whole multiple of ``dt``), through the load
    flows of :func:`offset_band_sweep` (read through its ``on_flow``); every step of a train
    between two stations belongs to the run between them. ``receptivity_injected`` is the
    run's injected over its offered energy summed over the offsets (the expectation over a
    free phase); ``receptivity_effective`` scales it by the line's effective over injected
    share (the regenerated current's own line losses, which the load flow cannot assign to a
    run), clipped to [0, 1].

    Returns
    -------
    pandas.DataFrame
        Index (direction, run label); ``offered_kWh`` (per period, summed over offsets),
        ``receptivity_injected``, ``receptivity_effective`` [-].
    """
    return _receptivity_sweep(profiles, network, headway_s, dwell_s, n_offsets, dt,
                              **options)[0]


def receptivity_fixed_point(vehicle: Vehicle | None, line: Line | None, network: Network,
                            headway_s: float, supplement: float = 0.05, n_offsets: int = 12,
                            dwell_s=30.0, max_iter: int = 6, tol: float = 0.02,
                            relaxation: float = 1.0, adaptive: bool = True,
                            quantum: float | None = None,
                            executor=None, span_h: float = 18.0,
                            **grid) -> tuple[LineProfiles, pd.DataFrame, pd.DataFrame]:
    """Optimal driving that assumes the receptivity the load flow then gives it.

    Drive 0 drives every run (slack allocated, :func:`trip_driving`) assuming the thesis's
    receptivity r_0 = 1. Drive k runs the day's steady period over the offsets with the
    traces driven for r_k (:func:`run_receptivity`, the same load flows giving the day's
    band) and finds each run's effective receptivity F(r_k). The residual
    max |F(r_k) - r_k| over the runs is the test: drive k is a fixed point when it is at most
    ``tol``, and the iteration stops there. Otherwise the next drive assumes the relaxed
    update r_{k+1} = r_k + w (F(r_k) - r_k), w = ``relaxation`` (w = 1: the plain
    substitution). With ``adaptive`` each run keeps its own w, halved (down to 1/16) whenever
    its residual F(r) - r changes sign from the drive before: the run overshot (a driving
    for a lower receptivity offers less regeneration -- it brakes lighter, at the auxiliaries'
    power where it can (:data:`aalrt.driving.REALISATIONS`), or coasts -- which the line may
    then take a larger share of; a DP driving may flip between paths), so the
    damping is where the oscillation is and the runs that converge monotonically keep the
    full step. The update is rounded to a multiple of ``quantum`` if given (a coarser set of
    assumptions, so that a DP driving does not flip between paths on a small change) and
    clipped to [0, 1].
    A :class:`ReceptivityWarning` naming the last residual is issued if ``max_iter`` drives
    end without a fixed point; the result is then the last drive's.

    Parameters
    ----------
    max_iter : int
        Most drives (each an optimal driving of every run and one set of load flows). [-]
    tol : float
        Largest residual |F(r) - r| of a run accepted as a fixed point. [-]
    relaxation : float
        w in (0, 1], each run's starting weight. [-]
    adaptive : bool
        Halve a run's weight when its residual changes sign. [-]
    quantum : float, optional
        Step the assumed receptivities are rounded to (None: not rounded). [-]
    span_h : float
        Span the history's day energies are scaled to (the steady period per hour x it). [h]

    Returns
    -------
    profiles : LineProfiles
        The last drive's traces.
    history : pandas.DataFrame
        Per drive: the receptivity assumed and found (mean, smallest) [-], the residual
        ``largest_move`` = max |F(r_k) - r_k| [-], ``step`` = max |r_{k+1} - r_k| assumed next
        (NaN on the last drive) [-], ``smallest_weight`` (the least w a run stepped with),
        the day's net supply (median / min / max over the
        offsets) per hour [kWh/h] and over ``span_h`` [kWh], its change from drive 0 and from
        the drive before [%], the coasting and braking distance of all runs [m] and their
        regenerated energy ``regen_MJ`` (electrical, at the DC link) [MJ].
        ``attrs``: ``converged`` (bool), ``residual``, ``tol``, ``relaxation``, ``adaptive``,
        ``quantum``.
    receptivity : pandas.DataFrame
        :func:`run_receptivity` of the last drive, with the receptivity it assumed.
    """
    vehicle = vehicle or Vehicle.aalrt()
    line = line or Line.aalrt()
    w = float(relaxation)
    if not (0.0 < w <= 1.0):
        raise ValueError(f"relaxation must lie in (0, 1] (the share of the move taken), got "
                         f"{relaxation!r}")
    if quantum is not None and not (0.0 < float(quantum) <= 0.5):
        raise ValueError(f"quantum must lie in (0, 0.5] or be None, got {quantum!r}")
    if int(max_iter) < 1:
        raise ValueError(f"max_iter must be >= 1, got {max_iter!r}")
    if not (float(tol) > 0):
        raise ValueError(f"tol must be > 0, got {tol!r}")
    label = f"optimal +{100 * float(supplement):g} % allocated"
    assumed, rows, converged = None, [], False
    weight, last_gap = {}, {}
    for it in range(int(max_iter)):
        prof, _ = trip_driving(vehicle, line, (supplement,),
                               1.0 if assumed is None else assumed, executor, **grid)
        p = prof[label]
        rec, sweep = _receptivity_sweep(p, network, headway_s, dwell_s, n_offsets)
        found = rec.receptivity_effective.to_dict()
        prev = assumed if assumed is not None else {k: 1.0 for k in found}
        residual = max(abs(found[k] - prev[k]) for k in found)
        res = [r for d in DIRECTIONS for r in p.results[d]]
        net = sweep.net_supply_kWh_per_h
        rows.append(dict(iteration=it, assumed_mean=float(np.mean(list(prev.values()))),
                         assumed_min=float(min(prev.values())),
                         found_mean=float(np.mean(list(found.values()))),
                         found_min=float(min(found.values())), largest_move=residual,
                         step=np.nan, smallest_weight=np.nan,
                         net_supply_kWh_per_h_median=float(net.median()),
                         net_supply_kWh_per_h_min=float(net.min()),
                         net_supply_kWh_per_h_max=float(net.max()),
                         day_kWh_median=float(net.median()) * span_h,
                         coasting_m=sum(r.coasting_m for r in res),
                         braking_m=sum(r.braking_m for r in res),
                         regen_MJ=sum(r.regen_energy_J for r in res) / 1e6))
        rec = rec.assign(assumed=[prev[k] for k in rec.index])
        if residual <= tol:
            converged = True
            break
        if it == int(max_iter) - 1:
            break
        nxt = {}
        for k in found:
            gap = found[k] - prev[k]
            if adaptive and k in last_gap and gap * last_gap[k] < 0:
                weight[k] = max(weight.get(k, w) / 2, 1 / 16)   # it overshot: halve its step
            last_gap[k] = gap
            r = prev[k] + weight.get(k, w) * gap
            if quantum is not None:
                r = float(quantum) * round(r / float(quantum))
            nxt[k] = min(1.0, max(0.0, r))
        rows[-1]["step"] = max(abs(nxt[k] - prev[k]) for k in found)
        rows[-1]["smallest_weight"] = min(weight.get(k, w) for k in found)
        assumed = nxt
    hist = pd.DataFrame(rows)
    d0 = hist.day_kWh_median.iloc[0]
    hist["day_change_from_first_pct"] = 100 * (hist.day_kWh_median / d0 - 1)
    hist["day_change_from_previous_pct"] = 100 * (hist.day_kWh_median
                                                  / hist.day_kWh_median.shift() - 1)
    hist.attrs.update(converged=converged, residual=float(hist.largest_move.iloc[-1]),
                      tol=float(tol), relaxation=w, adaptive=bool(adaptive), quantum=quantum)
    if not converged:
        worst = max(found, key=lambda k: abs(found[k] - prev[k]))
        warnings.warn(f"receptivity_fixed_point: not settled in {len(hist)} drives (max_iter="
                      f"{int(max_iter)}): the largest move of a run's receptivity on the last "
                      f"drive is {hist.largest_move.iloc[-1]:.3f} > tol={float(tol):g} (run "
                      f"{worst[1]!r}, {worst[0]}: assumed {prev[worst]:.3f}, found "
                      f"{found[worst]:.3f}); the result is the last drive's",
                      ReceptivityWarning, stacklevel=2)
    p.driving = (f"{label}, receptivity from the load flow "
                 f"({'fixed point' if converged else 'not settled'}, {len(hist)} drives)")
    return p, hist, rec


# ------------------------------------------------------------------ the table
def _cells(df: pd.DataFrame, span_h: float) -> dict:
    out = {}
    day = df["net_supply_kWh_per_h"] * span_h
    for b in BAND:
        out[("net_supply_kWh_day", b)] = float(getattr(day, b)())
        out[("receptivity_effective", b)] = float(getattr(df["receptivity_effective"], b)())
    return out


def _starts(sweep: pd.DataFrame, n_starts) -> list:
    """Rows of ``sweep`` the timetable searches start from: every one, or ``n_starts``
    evenly spaced (every len / n_starts-th offset)."""
    n = len(sweep)
    if n_starts is None:
        return list(range(n))
    k = int(n_starts)
    if isinstance(n_starts, bool) or k != n_starts or not 1 <= k <= n or n % k:
        raise ValueError(f"timetable_starts must be a whole number dividing the sweep's {n} "
                         f"offsets (or None: all), got {n_starts!r}")
    return list(range(0, n, n // k))


def _timetable_job(k, variants, network, headway_s, sweep, dwell_s, options):
    """The load-flow-judged search started from the regular timetable at row k of ``sweep``
    (given to it as its only regular timetable: its seed)."""
    from .schedule_opt import search_timetable

    res = search_timetable(variants, network, headway_s, regular_sweep=sweep.iloc[[k]],
                           dwell_s=dwell_s, **options)
    best = sweep.loc[sweep["net_supply_kWh"].idxmin()]   # the timetable to beat, as before
    return dataclasses.replace(res, regular_kWh=float(best["net_supply_kWh"]),
                               regular_offset_s=float(best["offset_s"]))


def answer_table(levers: dict, network: Network, headways_s=(180.0, 360.0, 1200.0),
                 best: str | None = None, n_offsets: int = 12, dwell_s=30.0,
                 span_h: float = 18.0, store_kWh: float = 10.0, n_periods: int = 16,
                 timetable: dict | None = None, timetable_starts: int | None = None,
                 executor=None, progress=None) -> tuple[pd.DataFrame, dict]:
    """Net supply energy of a service day per lever and headway, min / median / max over offsets.

    Parameters
    ----------
    levers : dict
        ``{label: LineProfiles}``: the driving rows, the first the reference of the shares.
    network : Network
        Without stores or inverters (the ``+`` rows add them).
    headways_s : sequence of float
        Each a multiple of ``n_offsets`` s (the offsets are H / n_offsets apart). [s]
    best : str, optional
        The driving row the ``+`` rows build on (default the last of ``levers``).
    n_offsets : int
        Offsets per headway, k H / n_offsets. [-]
    span_h : float
        Service span the hourly figure is scaled to. [h]
    store_kWh : float
        Store energy at each substation of the ``+ stores`` row (0: no such row). [kWh]
    n_periods : int
        Periods the store row runs before it keeps the last. [-]
    timetable : dict, optional
        Options of :func:`aalrt.supply.schedule_opt.search_timetable` for the
        ``+ optimised timetable`` row (None: no such row); ``variants`` there may name
        labels of ``levers`` (slower traces a run may take). The search runs once from each
        regular timetable of the best row's sweep (``timetable_starts``), so the row's band
        is min / median / max over the searches' results by their starting offset.
    timetable_starts : int, optional
        Number of starting offsets, evenly spaced over the sweep's (dividing ``n_offsets``;
        None: every offset). [-]
    executor : concurrent.futures.Executor, optional
    progress : callable, optional
        Called with a short text after each cell (e.g. ``print``).

    Returns
    -------
    table : pandas.DataFrame
        Index (lever, headway [min]); columns (quantity, min/median/max) for
        ``net_supply_kWh_day`` and ``receptivity_effective``, and ``share_of_reference``
        (the median day over the reference lever's median, same headway).
    details : dict
        The sweeps behind every cell (``{(lever, headway_s): DataFrame}``), the timetable
        search of least energy (``("timetable", h)``) and every search's start and result
        (``("timetable starts", h)``), the store rows (``("stores", h)``), the
        reversible-substation trial (``("reversible", h)``: the median day with an inverter
        at each substation) and the site chosen (``("reversible site", h)``).
    """
    if network.stores or network.inverters:
        raise ValueError("answer_table's network must have no stores or inverters: the "
                         "'+ stores' and '+ reversible' rows add them")
    if not levers:
        raise ValueError("levers must name at least one set of run traces")
    best = best or list(levers)[-1]
    if best not in levers:
        raise ValueError(f"best={best!r} is not a lever; levers are {list(levers)}")
    n = int(n_offsets)
    if n < 1:
        raise ValueError(f"n_offsets must be >= 1, got {n_offsets!r}")
    hs = [float(h) for h in headways_s]
    note = progress or (lambda s: None)
    rows, details = {}, {}
    for h in hs:
        step = h / n
        if abs(step - round(step)) > 1e-9:
            raise ValueError(f"headway {h:g} s is not a whole multiple of n_offsets={n} s")
        sweeps = {}
        for label, prof in levers.items():
            sweeps[label] = offset_band_sweep(prof, network, h, dwell_s, offset_step_s=step)
            rows[(label, h / 60)] = _cells(sweeps[label], span_h)
            details[(label, h)] = sweeps[label]
            note(f"{label}, {h / 60:g} min")
        base = levers[best]
        if timetable is not None:
            opts = dict(timetable)
            var = [base] + [levers[v] if isinstance(v, str) else v
                            for v in opts.pop("variants", [])]
            sw = sweeps[best]
            starts = _starts(sw, timetable_starts)
            fn = functools.partial(_timetable_job, variants=var, network=network, headway_s=h,
                                   sweep=sw, dwell_s=dwell_s, options=opts)
            found = _map(executor, fn, starts)
            res_rows = []
            for k, res in zip(starts, found, strict=True):
                pr = period_row(res.profiles, network, h, dwells=res.dwells_s,
                                first_departure_s={"forward": 0.0, "reverse": res.offset_s})
                if abs(pr["net_supply_kWh"] - res.energy_kWh) > (1e-6 * abs(res.energy_kWh)
                                                                 + 1e-9):
                    raise RuntimeError(f"timetable search at {h:g} s from offset "
                                       f"{float(sw.offset_s.iloc[k]):g} s: its energy "
                                       f"{res.energy_kWh:.6f} kWh does not re-evaluate "
                                       f"({pr['net_supply_kWh']:.6f} kWh)")
                res_rows.append(dict(start_offset_s=float(sw.offset_s.iloc[k]),
                                     start_kWh=float(sw.net_supply_kWh.iloc[k]),
                                     offset_s=res.offset_s, n_evals=res.n_evals,
                                     net_supply_kWh=pr["net_supply_kWh"],
                                     net_supply_kWh_per_h=pr["net_supply_kWh_per_h"],
                                     receptivity_effective=pr["receptivity_effective"],
                                     below_best_regular=1.0 - pr["net_supply_kWh"]
                                     / float(sw.net_supply_kWh.min())))
            tt = pd.DataFrame(res_rows).assign(headway_s=h, n_starts=len(starts),
                                               n_offsets=len(sw))
            rows[(f"{best} + optimised timetable", h / 60)] = _cells(tt, span_h)
            details[("timetable", h)] = found[int(tt.net_supply_kWh.to_numpy().argmin())]
            details[("timetable starts", h)] = tt
            note(f"+ optimised timetable ({len(starts)} starts), {h / 60:g} min")
        if store_kWh > 0:
            fn = functools.partial(_store_job, profiles=base,
                                   network=network.with_storage(store_kWh * KWH),
                                   headway_s=h, dwell_s=dwell_s, n_periods=n_periods,
                                   options={})
            st = pd.DataFrame(_map(executor, fn, [k * step for k in range(n)]))
            rows[(f"{best} + {store_kWh:g} kWh stores", h / 60)] = _cells(st, span_h)
            details[("stores", h)] = st
            note(f"+ stores, {h / 60:g} min")
        trial = {}
        for sub in network.substations:
            sw = offset_band_sweep(base, network.reversible(at=[sub.name]), h, dwell_s,
                                   offset_step_s=step)
            trial[sub.name] = sw
        pick = min(trial, key=lambda k: float(trial[k].net_supply_kWh.median()))
        rows[(f"{best} + one reversible substation", h / 60)] = _cells(trial[pick], span_h)
        details[("reversible", h)] = pd.DataFrame(
            {k: {"median_net_supply_kWh_day": float(v.net_supply_kWh_per_h.median()) * span_h}
             for k, v in trial.items()}).T.rename_axis("substation")
        details[("reversible site", h)] = pick
        note(f"+ reversible, {h / 60:g} min")
    table = pd.DataFrame(rows).T
    table.index.names = ["lever", "headway [min]"]
    table.columns = pd.MultiIndex.from_tuples(table.columns)
    table = table[[(q, b) for q in ("net_supply_kWh_day", "receptivity_effective")
                   for b in BAND]]
    ref = table.xs(list(levers)[0], level="lever")[("net_supply_kWh_day", "median")]
    table[("share_of_reference", "median")] = (
        table[("net_supply_kWh_day", "median")]
        / ref.reindex(table.index.get_level_values("headway [min]")).to_numpy())
    return table, details


__all__ = ["FRONT_PENALTIES", "ReceptivityWarning", "answer_table", "receptivity_fixed_point",
           "run_receptivity", "store_period_row", "trip_driving"]
