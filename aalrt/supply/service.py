"""Service-day studies: totals of a day, scans over headway and store size.

:func:`service_day` drives a regular timetable (both directions, dwell times, headway,
service span) through :func:`~aalrt.supply.timetable.train_powers` and either the DC load
flow (:func:`~aalrt.supply.loadflow.load_flow`) or the energy-exchange model
(:func:`~aalrt.supply.exchange.energy_exchange`), and returns one row of energy totals
(the ledger of :meth:`~aalrt.supply.LoadFlowResult.ledger`, in kWh, plus the net supply
energy with and without the line's limits). :func:`headway_scan` and :func:`storage_curve`
map it over headways or store sizes through any ``concurrent.futures.Executor``
(a process pool, or ``dask.distributed.Client(...).get_executor()``); ``executor=None`` runs in
the calling process.

Net energy, three ways (all [kWh] over the day):

``net_ideal_kWh``
    the thesis's assumption: every kWh of regeneration offered to the line is used,
    demand - offered (no line losses).
``net_supply_kWh``
    what the substations deliver under the load flow, minus what inverters return.
``net_no_exchange_kWh``
    nothing is exchanged between trains: the demand.

Receptivity, two ways (both [-], shares of the regeneration *offered* to the line):

``receptivity_injected``
    the load flow's ``receptivity``: the energy the regenerating trains inject into the
    line over the offered. It counts as absorbed the line losses the regenerated current
    itself causes, so it overstates what the regeneration saves.
``receptivity_effective``
    what the substations actually save: (net supply of the same trains with no regeneration
    reaching the line - net supply) / offered. The second load flow (:func:`no_regen`) runs
    the same timetable with every train's offered regeneration burned on board (its own
    auxiliaries and traction within a step still use it, as in the first). This is the
    figure to quote; ``substation_saved_kWh`` is its numerator.

``receptivity`` (kept for callers of the ledger) is ``receptivity_injected``.

Line-level figures depend on the timetable's free phase, the offset between the two
directions; :func:`offset_sweep` evaluates them over offsets in [0, H) and :func:`band`
reduces them to min / median / max. :func:`period_row` evaluates one period of a regular
timetable's steady state (every train of the day's middle on the line, away from the first
and last trips), which is exactly periodic, in a fraction of a second: the span the sweeps
and the timetable search (:mod:`aalrt.supply.schedule_opt`) use, named ``span="period"``.
"""

from __future__ import annotations

import dataclasses
import functools

import numpy as np
import pandas as pd

from .exchange import energy_exchange
from .loadflow import load_flow
from .network import Network
from .timetable import (
    DIRECTIONS,
    LineProfiles,
    Timetable,
    TrainPowers,
    first_departures,
    train_powers,
)

KWH = 3.6e6  # J per kWh


def _kwh(ledger: dict) -> dict:
    out = {}
    for k, v in ledger.items():
        if k.endswith("_J"):
            out[k[:-2] + "_kWh"] = float(v) / KWH
        elif np.ndim(v) == 0:
            out[k] = float(v)
    return out


def no_regen(trains: TrainPowers) -> TrainPowers:
    """The same trains with no regeneration reaching the line (the effective receptivity's
    reference): every step's pantograph power clipped at 0, the offered part burned on board.
    A train's own auxiliaries and traction still use its regeneration within a step."""
    return dataclasses.replace(trains, power_W=np.maximum(trains.power_W, 0.0))


def _ledger_row(tp: TrainPowers, network: Network, model, efficiency, sections, effective,
                options) -> dict:
    """The ledger of one sampled timetable in kWh, with both receptivities (module doc)."""
    if model == "loadflow":
        led = load_flow(tp, network, **options).ledger()
        net_supply = led["substation_J"] - led["regen_returned_J"]
        if effective:
            ref = load_flow(no_regen(tp), network, **options).ledger()
            net_ref = ref["substation_J"] - ref["regen_returned_J"]
        else:
            net_ref = np.nan
    elif model == "exchange":
        led = energy_exchange(tp, network, efficiency, sections)
        net_supply = led["substation_J"]
        net_ref = led["demand_J"]  # no regeneration exchanged: the substations deliver it all
    else:
        raise ValueError(f"model must be 'loadflow' or 'exchange', got {model!r}")
    row = _kwh(led)
    offered = led["regen_offered_J"]
    saved = net_ref - net_supply
    row.update(net_supply_kWh=net_supply / KWH,
               net_ideal_kWh=(led["demand_J"] - offered) / KWH,
               net_no_exchange_kWh=led["demand_J"] / KWH,
               net_no_regen_kWh=net_ref / KWH, substation_saved_kWh=saved / KWH,
               receptivity_injected=led["receptivity"],
               receptivity_effective=saved / offered if offered > 0 else np.nan)
    return row


def evaluate(timetable: Timetable, network: Network, model: str = "loadflow", dt: float = 1.0,
             efficiency: float = 0.9, sections: str = "substations", effective: bool = True,
             **options) -> dict:
    """Energy totals of one timetable over its whole span, in kWh (module docstring).

    The row holds the ledger (``*_kWh``), the three net energies, ``net_no_regen_kWh`` (the
    same timetable with no regeneration reaching the line), ``substation_saved_kWh`` and the
    two receptivities ``receptivity_injected`` and ``receptivity_effective`` [-]. The
    effective one may exceed 1 where a braking train feeds a drawing one next to it: the
    substations then also save part of the traction current's line loss.

    Parameters
    ----------
    model : {"loadflow", "exchange"}
    dt : float
        Time step. [s]
    efficiency, sections
        Of the exchange model (:func:`aalrt.supply.energy_exchange`).
    effective : bool
        Run the second load flow with no regeneration reaching the line, for
        ``receptivity_effective`` and ``substation_saved_kWh`` (NaN if False).
    **options
        Passed to :func:`aalrt.supply.load_flow` (``tol``, ``method``).
    """
    tp = train_powers(timetable, dt=dt)
    row = _ledger_row(tp, network, model, efficiency, sections, effective, options)
    row.update(n_trains=timetable.n_trains, driving=timetable.profiles.driving, model=model)
    return row


def service_day(profiles: LineProfiles, network: Network, headway_s: float, dwell_s=30.0,
                span_s: float | str = 18 * 3600.0, offset_s: float | None = None,
                model: str = "loadflow", dt: float = 1.0, **options) -> dict:
    """Totals of a regular service day (:meth:`Timetable.regular` + :func:`evaluate`). [kWh]

    Parameters
    ----------
    headway_s : float
        Interval between trains from each terminus (> 0). [s]
    dwell_s : float or array
        Dwell at each intermediate stop. [s]
    span_s : float or "period"
        Service span (18 h by default) [s], or ``"period"``: one period of the steady state
        (:func:`period_row`; energies per period, and per hour in the ``*_kWh_per_h`` keys).
    offset_s : float, optional
        Reverse-direction first departure after the forward one, in [0, headway) (default
        half a headway). [s]
    **options
        ``effective`` (:func:`evaluate`) and :func:`aalrt.supply.load_flow`'s options.
    """
    if isinstance(span_s, str):
        if span_s != "period":
            raise ValueError(f"span_s must be a time [s] or 'period', got {span_s!r}")
        return period_row(profiles, network, headway_s, dwell_s, offset_s=offset_s, model=model,
                          dt=dt, **options)
    tt = Timetable.regular(profiles, headway_s, dwell_s, span_s, offset_s=offset_s)
    row = evaluate(tt, network, model=model, dt=dt, **options)
    row.update(headway_s=float(headway_s), span_s=float(span_s),
               offset_s=float(0.5 * headway_s if offset_s is None else offset_s),
               stores_kWh=sum(s.energy_J for s in network.stores) / KWH,
               n_stores=len(network.stores), n_inverters=len(network.inverters))
    return row


def steady_window(profiles: LineProfiles, headway_s: float, first_departure_s: dict, dwells: dict,
                  dt: float = 1.0) -> tuple[float, float]:
    """Start of the steady state of a regular timetable and the span that covers one period.

    The steady state begins once the first train of each direction has reached its far
    terminus: from then on every train a period needs is on the line. Returns (t0, span) with
    t0 on the ``dt`` grid. [s]
    """
    t0 = max(float(first_departure_s[d]) + profiles.trip_time(d, dwells[d]) for d in DIRECTIONS)
    t0 = dt * np.ceil(t0 / dt - 1e-9)
    span = t0 + 2 * float(headway_s) - min(float(first_departure_s[d]) for d in DIRECTIONS)
    return float(t0), float(span)


def steady_powers(profiles: LineProfiles, headway_s: float, first_departure_s: dict, dwells,
                  dt: float = 1.0, n_periods: int = 1) -> tuple[Timetable, TrainPowers, float]:
    """``n_periods`` periods of a regular timetable's steady state (:func:`steady_window`):
    the timetable, every train's power from the window's start ``t0`` to ``t0 + n_periods
    headway_s``, and ``t0`` [s]. ``dwells``: one dwell [s] for every stop, or per direction
    ``{"forward": array, "reverse": array}``."""
    H = float(headway_s)
    dw = {d: (dwells[d] if isinstance(dwells, dict) else dwells) for d in DIRECTIONS}
    dw = {d: np.broadcast_to(np.asarray(v, float), (len(profiles.runs[d]) - 1,))
          for d, v in dw.items()}
    t0, span = steady_window(profiles, H, first_departure_s, dw, dt)
    span += (n_periods - 1) * H
    tt = Timetable.regular(profiles, H, span_s=span, first_departure_s=first_departure_s,
                           dwells=dw)
    return tt, train_powers(tt, dt=dt, t0=t0, t_end=t0 + n_periods * H), t0


def period_row(profiles: LineProfiles, network: Network, headway_s: float, dwell_s=30.0,
               offset_s: float | None = None, dwells: dict | None = None,
               first_departure_s: dict | None = None, model: str = "loadflow",
               dt: float = 1.0, effective: bool = True, **options) -> dict:
    """Totals of one period of a regular timetable's steady state (``span="period"``). [kWh]

    A regular timetable repeats every headway H once the line is full, so one period
    [t0, t0 + H) of it (:func:`steady_window`) gives the day's middle exactly: the next period
    gives the same energies to round-off (tested). Energies are per period; the
    ``*_kWh_per_h`` keys scale the substation energy, the net supply and the saving to one
    hour of service; the receptivities are ratios and need no scaling. A day's total differs
    by its first and last trips (the line filling and emptying), measured in notebook 10.
    Wayside stores carry charge from one period to the next, so a network with stores is
    refused (use a span in seconds).

    Parameters
    ----------
    dwells, first_departure_s
        As :meth:`Timetable.regular` (per-direction dwells; first departures [s]).
    Other parameters as :func:`service_day`.
    """
    if network.stores:
        raise ValueError("span='period' needs a network without stores (their charge carries "
                         "over between periods); give span_s in seconds")
    H, first_departure_s = first_departures(headway_s, offset_s, first_departure_s)
    tt, tp, t0 = steady_powers(profiles, H, first_departure_s, dwells or dwell_s, dt)
    row = _ledger_row(tp, network, model, 0.9, "substations", effective, options)
    per_h = 3600.0 / H
    for k in ("substation", "net_supply", "substation_saved", "regen_offered"):
        row[f"{k}_kWh_per_h"] = row[f"{k}_kWh"] * per_h
    row.update(n_trains=tt.n_trains, driving=profiles.driving, model=model, headway_s=H,
               span_s=H, span="period", steady_from_s=t0,
               offset_s=float(first_departure_s["reverse"] - first_departure_s["forward"]),
               stores_kWh=0.0, n_stores=0, n_inverters=len(network.inverters))
    return row


def _call(kwargs, **fixed):
    return service_day(**fixed, **kwargs)


def _map(executor, fn, items):
    if executor is None:
        return [fn(x) for x in items]
    return list(executor.map(fn, items))


def _check_headways(headways_s):
    hs = [float(h) for h in headways_s]
    for h in hs:
        if not np.isfinite(h) or h <= 0:
            raise ValueError(f"every headway must be > 0 s, got {h!r}")
    return hs


def headway_scan(profiles: LineProfiles, network: Network, headways_s, executor=None,
                 n_offsets: int | None = None, **options) -> pd.DataFrame:
    """:func:`service_day` at each headway, one row each (mapped through ``executor``).

    Parameters
    ----------
    headways_s : sequence of float
        Headways to evaluate (each > 0). [s]
    executor : concurrent.futures.Executor, optional
        Any executor with ``map`` (process pool, Dask's ``client.get_executor()``).
    n_offsets : int, optional
        Sweep the offset between the directions over k H / n_offsets, k = 0..n_offsets - 1, at
        each headway (one row per headway and offset; :func:`band` reduces them). By default
        one row per headway at half a headway.
    **options
        Passed to :func:`service_day` (``dwell_s``, ``span_s``, ``model``, ``dt``...).
    """
    hs = _check_headways(headways_s)
    fn = functools.partial(_call, profiles=profiles, network=network, **options)
    if n_offsets is None:
        items = [{"headway_s": h} for h in hs]
    else:
        n = _check_n(n_offsets)
        items = [{"headway_s": h, "offset_s": k * h / n} for h in hs for k in range(n)]
    return pd.DataFrame(_map(executor, fn, items))


def _check_n(n_offsets):
    if isinstance(n_offsets, bool) or not float(n_offsets).is_integer() or n_offsets < 1:
        raise ValueError(f"n_offsets must be a whole number >= 1, got {n_offsets!r}")
    return int(n_offsets)


def offset_sweep(profiles: LineProfiles, network: Network, headway_s: float,
                 n_offsets: int = 24, executor=None, **options) -> pd.DataFrame:
    """:func:`service_day` at offsets k H / n_offsets, k = 0..n_offsets - 1, one row each.

    The offset between the two directions is the regular timetable's free phase; every
    line-level figure moves with it. ``span_s="period"`` (the default here) evaluates the
    steady state's period, in a fraction of a second per offset.
    """
    options.setdefault("span_s", "period")
    return headway_scan(profiles, network, [headway_s], executor=executor,
                        n_offsets=n_offsets, **options)


def _direction_period(profiles, H, dw, t0, span, dt):
    """Each direction's trains alone over one steady period, both first departures at 0."""
    tt = Timetable.regular(profiles, H, span_s=span, first_departure_s={d: 0.0 for d in
                                                                        DIRECTIONS}, dwells=dw)
    out = {}
    for d in DIRECTIONS:
        sub = Timetable(tt.table[tt.table["direction"] == d], profiles, validate=False)
        out[d] = train_powers(sub, dt=dt, t0=t0, t_end=t0 + H)
    return out


def _sums(lf, n_off, n):
    """Per-offset totals of a stacked load flow (n_off blocks of n steps). [J]"""
    dt = lf.dt

    def per(x):
        return x.reshape(n_off, n, -1).sum(axis=(1, 2)) * dt

    p, req = lf.train_power_W, lf.requested_W
    return dict(substation_J=per(lf.substation_W), regen_returned_J=per(lf.inverter_W),
                regen_offered_J=per(np.maximum(-req, 0)), regen_injected_J=per(np.maximum(-p, 0)),
                demand_J=per(np.maximum(req, 0)), drawn_J=per(np.maximum(p, 0)),
                line_loss_J=per(lf.loss_W[:, None]), unconverged_steps=per(
                    (~lf.converged)[:, None].astype(float)) / dt)


def offset_band_sweep(profiles: LineProfiles, network: Network, headway_s: float, dwell_s=30.0,
                      offset_step_s: float = 1.0, dt: float = 1.0, max_steps: int = 40_000,
                      on_flow=None, **options) -> pd.DataFrame:
    """The steady period at every offset k * offset_step_s in [0, H), by one stacked load flow.

    Exact shortcut of :func:`offset_sweep` with ``span_s="period"``: in the steady state the
    reverse direction's trains at offset o are those at offset 0, o later; over one period
    that is a circular shift of their powers and positions by o / dt steps. Each direction is
    sampled once (:func:`train_powers`), the shifted periods are stacked along time (the load
    flow's steps are independent without stores) and solved ``max_steps`` steps at a time,
    with and without regeneration reaching the line (:func:`no_regen`). Agrees with
    :func:`period_row` to round-off (tested).

    Parameters
    ----------
    headway_s : float
        A multiple of ``dt``. [s]
    offset_step_s : float
        Resolution of the sweep, a multiple of ``dt`` (1 s: every offset the 1-s grid has). [s]
    max_steps : int
        Steps per load-flow call (memory). [-]
    on_flow : callable, optional
        Called as ``on_flow(shifts, trains, flow, flow_no_regen, n_forward)`` after each
        load-flow call (``shifts``: the reverse direction's shifts [steps] stacked in
        ``trains``, whose first ``n_forward`` columns are the forward trains), so that a
        caller can read more from the same load flows
        (:func:`aalrt.supply.answer.run_receptivity`).
    **options
        Passed to :func:`aalrt.supply.load_flow`.

    Returns
    -------
    pandas.DataFrame
        One row per offset: ``offset_s``, energies per period [kWh] and per hour
        (``*_kWh_per_h``), ``receptivity_injected``, ``receptivity_effective`` [-].
    """
    H, dt, step = float(headway_s), float(dt), float(offset_step_s)
    if network.stores:
        raise ValueError("offset_band_sweep needs a network without stores (their charge "
                         "carries over between periods)")
    n = H / dt
    m = step / dt
    if not (np.isfinite(n) and n >= 1 and abs(n - round(n)) < 1e-9):
        raise ValueError(f"headway_s={H:g} s must be a whole multiple of dt={dt:g} s")
    if not (np.isfinite(m) and m >= 1 and abs(m - round(m)) < 1e-9):
        raise ValueError(f"offset_step_s={step:g} s must be a whole multiple of dt={dt:g} s")
    n, m = int(round(n)), int(round(m))
    dw = {d: np.broadcast_to(np.asarray(dwell_s, float), (len(profiles.runs[d]) - 1,))
          for d in DIRECTIONS}
    t0, span = steady_window(profiles, H, {d: 0.0 for d in DIRECTIONS}, dw, dt)
    per = _direction_period(profiles, H, dw, t0, span, dt)
    fw, rv = per["forward"], per["reverse"]
    shifts = np.arange(0, n, m)
    per_call = max(1, int(max_steps) // n)
    acc, ref = [], []
    for i in range(0, shifts.size, per_call):
        ks = shifts[i:i + per_call]

        def stack(name, ks=ks):
            a, b = getattr(fw, name), getattr(rv, name)
            return np.vstack([np.hstack([a, np.roll(b, k, axis=0)]) for k in ks])

        tp = TrainPowers(t0, dt, stack("power_W"), stack("traction_W"), stack("regen_W"),
                         stack("aux_W"), stack("position_m"), stack("active"), {})
        lf = load_flow(tp, network, **options)
        lf0 = load_flow(no_regen(tp), network, **options)
        acc.append(_sums(lf, ks.size, n))
        ref.append(_sums(lf0, ks.size, n))
        if on_flow is not None:
            on_flow(ks, tp, lf, lf0, fw.power_W.shape[1])
    cat = {k: np.concatenate([a[k] for a in acc]) for k in acc[0]}
    base = np.concatenate([r["substation_J"] - r["regen_returned_J"] for r in ref])
    net_supply = cat["substation_J"] - cat["regen_returned_J"]
    off = cat["regen_offered_J"]
    with np.errstate(invalid="ignore", divide="ignore"):
        df = pd.DataFrame(dict(
            offset_s=shifts * dt, receptivity_injected=cat["regen_injected_J"] / off,
            receptivity_effective=(base - net_supply) / off,
            substation_kWh=cat["substation_J"] / KWH, net_supply_kWh=net_supply / KWH,
            net_no_regen_kWh=base / KWH, substation_saved_kWh=(base - net_supply) / KWH,
            regen_offered_kWh=off / KWH, regen_injected_kWh=cat["regen_injected_J"] / KWH,
            line_loss_kWh=cat["line_loss_J"] / KWH, demand_kWh=cat["demand_J"] / KWH,
            unconverged_steps=cat["unconverged_steps"]))
    for k in ("substation", "net_supply", "substation_saved", "regen_offered"):
        df[f"{k}_kWh_per_h"] = df[f"{k}_kWh"] * 3600.0 / H
    df["receptivity"] = df["receptivity_injected"]
    return df.assign(headway_s=H, span="period", steady_from_s=t0, driving=profiles.driving)


BAND = ["min", "median", "max"]


def band(df: pd.DataFrame, columns, by=None) -> pd.DataFrame:
    """min / median / max of ``columns`` over the rows of ``df`` (e.g. over offsets).

    Parameters
    ----------
    by : str or list of str, optional
        Group first (e.g. ``["driving", "headway_s"]``): one row per group.
    """
    cols = [columns] if isinstance(columns, str) else list(columns)
    if by is None:
        return df[cols].agg(BAND).T
    return df.groupby(by, sort=False)[cols].agg(BAND)


def band_convergence(df: pd.DataFrame, column: str, ns=None) -> pd.DataFrame:
    """How the band of ``column`` moves as the offset grid refines (a sweep of N offsets).

    For each n dividing N, the band over the coarser grid k H / n (every N/n-th offset of the
    sweep); the last row is the full sweep. A band has converged when its rows stop moving.
    """
    off = np.sort(df["offset_s"].unique())
    N = off.size
    ns = [n for n in range(1, N + 1) if N % n == 0] if ns is None else list(ns)
    rows = {}
    for n in ns:
        if N % n:
            raise ValueError(f"n={n} does not divide the sweep's {N} offsets")
        keep = off[:: N // n]
        sub = df[df["offset_s"].isin(keep)][column]
        rows[n] = dict(min=sub.min(), median=sub.median(), max=sub.max())
    return pd.DataFrame(rows).T.rename_axis("n_offsets")


def _store_call(energy_J, profiles, network, at, store_options, options):
    net = network.with_storage(energy_J, at=at, **store_options) if energy_J > 0 else network
    row = service_day(profiles, net, **options)
    row["store_energy_kWh"] = energy_J / KWH
    return row


def storage_curve(profiles: LineProfiles, network: Network, energies_J, headway_s: float,
                  at=None, executor=None, store_options: dict | None = None,
                  **options) -> pd.DataFrame:
    """Regeneration absorbed against the size of a store at each substation in ``at``.

    Parameters
    ----------
    energies_J : sequence of float
        Store energy per site (0: no store). [J]
    at : list of str, optional
        Substations with a store (all by default).
    store_options : dict, optional
        Other :class:`aalrt.supply.Store` parameters (``power_W``, ``round_trip_efficiency``).
    """
    fn = functools.partial(_store_call, profiles=profiles, network=network, at=at,
                           store_options=store_options or {},
                           options=dict(options, headway_s=headway_s))
    return pd.DataFrame(_map(executor, fn, [float(e) for e in energies_J]))


def _lever_call(item, network, dwell_s, n_offsets, options):
    label, profiles, h = item
    step = h / n_offsets
    return offset_band_sweep(profiles, network, h, dwell_s, offset_step_s=step,
                             **options).assign(lever=label)


def lever_table(levers: dict, network: Network, headways_s, n_offsets: int = 20,
                dwell_s=30.0, span_h: float = 18.0, executor=None, **options) -> pd.DataFrame:
    """Substation energy of a service day per lever and headway, min / median / max over offsets.

    The skeleton of issue 20's closing table (part 6): so far the levers are sets of run
    traces (e.g. ``{"CBR": cbr, "optimal braking (DP)": dp}``; optimal driving at +3 / +5 %
    from :meth:`LineProfiles.from_line` fits the same slot); stores and reversible substations
    are later rows. Each (lever, headway) is an :func:`offset_band_sweep` over ``n_offsets``
    offsets, mapped through ``executor``. The day's energy is the steady period's net supply
    per hour times ``span_h``: the first and last trips (the line filling and emptying) are
    left out, an effect notebook 10 measures.

    Parameters
    ----------
    levers : dict
        ``{label: LineProfiles}``; the first is the reference of the ``share`` columns.
    headways_s : sequence of float
        Each a multiple of ``n_offsets`` x dt (1 s). [s]
    n_offsets : int
    span_h : float
        Service span the hourly figure is scaled to. [h]
    executor : concurrent.futures.Executor, optional

    Returns
    -------
    pandas.DataFrame
        Index (lever, headway [min]); columns ``net_supply_kWh_day`` and
        ``receptivity_effective`` each as min / median / max, and ``share_of_reference``
        (median day energy over the reference lever's median) [-].
    """
    hs = _check_headways(headways_s)
    n = _check_n(n_offsets)
    if not levers:
        raise ValueError("levers must name at least one set of run traces")
    items = [(label, prof, h) for label, prof in levers.items() for h in hs]
    fn = functools.partial(_lever_call, network=network, dwell_s=dwell_s, n_offsets=n,
                           options=options)
    df = pd.concat(_map(executor, fn, items), ignore_index=True)
    df["net_supply_kWh_day"] = df["net_supply_kWh_per_h"] * float(span_h)
    df["headway_min"] = df["headway_s"] / 60.0
    out = band(df, ["net_supply_kWh_day", "receptivity_effective"], by=["lever", "headway_min"])
    ref = out.loc[next(iter(levers)), ("net_supply_kWh_day", "median")]
    med = out[("net_supply_kWh_day", "median")]
    out[("share_of_reference", "median")] = med / ref.reindex(
        med.index.get_level_values("headway_min")).to_numpy()
    return out


# ------------------------------------------------------------ running-time slack over the runs
def _lower_hull(t, e):
    """Vertices of the lower convex hull of the points (t, e), t ascending (Andrew's chain)."""
    pts = []
    for p in zip(t, e, strict=True):
        while len(pts) >= 2 and ((pts[-1][0] - pts[-2][0]) * (p[1] - pts[-2][1])
                                 - (pts[-1][1] - pts[-2][1]) * (p[0] - pts[-2][0])) <= 0:
            pts.pop()
        pts.append(p)
    h = np.array(pts, float)
    return h[:, 0], h[:, 1]


def _fronts(fronts) -> dict:
    """``{label: (times [s], energies [J])}`` checked, each reduced to its lower convex hull."""
    if not fronts:
        raise ValueError("fronts must hold at least one run: {label: (times_s, energies_J)}")
    out = {}
    for label, (t, e) in fronts.items():
        t, e = np.asarray(t, float), np.asarray(e, float)
        if t.ndim != 1 or t.shape != e.shape or t.size < 1:
            raise ValueError(f"front {label!r}: times and energies must be 1-d arrays of one "
                             f"length, got shapes {t.shape} and {e.shape}")
        if not (np.isfinite(t).all() and np.isfinite(e).all()):
            raise ValueError(f"front {label!r}: times and energies must be finite")
        if np.any(np.diff(t) <= 0):
            raise ValueError(f"front {label!r}: running times must increase, got {t.tolist()}")
        out[label] = _lower_hull(t, e)
    return out


def _energy_at(hull, t):
    ht, he = hull
    return float(np.interp(t, ht, he))


def allocate_slack(fronts, total_time_s: float) -> pd.DataFrame:
    """Running time of each run for a trip of ``total_time_s`` at least energy (issue 20 part 4).

    Each run's front -- net energy against running time, e.g. :func:`aalrt.optimal_runs` at a
    few running times -- is taken as its lower convex hull, piecewise linear between the points
    given (the optimal driving of a time between two points is no worse than mixing theirs). The
    slack (``total_time_s`` - the sum of the shortest times) goes to the runs where a second
    saves most: the hulls' segments are filled in order of their slope, so at the optimum every
    run that received slack and is not at an end of its front has the same marginal energy per
    second, ``marginal_J_per_s`` (the multiplier of the trip-time constraint; equal marginal
    energy on each run's front). Exact for the piecewise-linear hulls.

    Parameters
    ----------
    fronts : dict
        ``{label: (times_s, energies_J)}``, each run's running times (increasing) and net energy
        at each. [s], [J]
    total_time_s : float
        Sum of the runs' running times (dwells not included), within the fronts' range. [s]

    Returns
    -------
    pandas.DataFrame
        One row per run: ``time_s``, ``slack_s`` (beyond its shortest time), ``energy_J`` and
        ``marginal_J_per_s`` (the slope of its hull where the allocation ends: the multiplier for
        the run the last second went to, the slope it stopped below or above for the others);
        ``attrs["multiplier_J_per_s"]`` is the common marginal energy.
    """
    hulls = _fronts(fronts)
    T = float(total_time_s)
    lo = sum(h[0][0] for h in hulls.values())
    hi = sum(h[0][-1] for h in hulls.values())
    if not (np.isfinite(T) and lo - 1e-9 <= T <= hi + 1e-9):
        raise ValueError(f"total_time_s={total_time_s!r} s must lie within the fronts' range "
                         f"[{lo:.6g}, {hi:.6g}] s (the sums of their shortest and longest times)")
    segs = []  # (slope, label, dt)
    for label, (ht, he) in hulls.items():
        for k in range(len(ht) - 1):
            dt = ht[k + 1] - ht[k]
            segs.append(((he[k + 1] - he[k]) / dt, label, dt))
    segs.sort(key=lambda s: s[0])  # a hull's slopes increase, so each run fills in order
    time = {label: h[0][0] for label, h in hulls.items()}
    left = T - lo
    lam = np.nan
    for slope, label, dt in segs:
        if left <= 0:
            break
        take = min(dt, left)
        time[label] += take
        left -= take
        lam = slope
    rows = []
    for label, h in hulls.items():
        ht, he = h
        t = min(max(time[label], ht[0]), ht[-1])
        k = int(np.clip(np.searchsorted(ht, t, side="left") - 1, 0, max(len(ht) - 2, 0)))
        slope = (he[k + 1] - he[k]) / (ht[k + 1] - ht[k]) if len(ht) > 1 else np.nan
        rows.append(dict(run=label, time_s=t, slack_s=t - ht[0], energy_J=_energy_at(h, t),
                         marginal_J_per_s=slope))
    out = pd.DataFrame(rows).set_index("run")
    out.attrs["multiplier_J_per_s"] = float(lam)
    return out


def uniform_slack(fronts, base_times_s, fraction: float) -> pd.DataFrame:
    """Each run at its base time (e.g. the CBR run's) plus the same share ``fraction`` (+x %),
    its energy on its front's lower hull (:func:`allocate_slack`); one row per run."""
    hulls = _fronts(fronts)
    f = float(fraction)
    if not np.isfinite(f) or f < 0:
        raise ValueError(f"fraction must be >= 0 (the share added to each run's time), got "
                         f"{fraction!r}")
    rows = []
    for label, h in hulls.items():
        if label not in base_times_s:
            raise ValueError(f"base_times_s has no time for run {label!r}")
        t = float(base_times_s[label]) * (1 + f)
        if not h[0][0] - 1e-9 <= t <= h[0][-1] + 1e-9:
            raise ValueError(f"run {label!r}: {t:.6g} s (+{100 * f:g} %) lies outside its front "
                             f"[{h[0][0]:.6g}, {h[0][-1]:.6g}] s")
        rows.append(dict(run=label, time_s=t, energy_J=_energy_at(h, t)))
    return pd.DataFrame(rows).set_index("run")


def slack_comparison(fronts, base_times_s, fraction: float) -> pd.DataFrame:
    """Uniform +x % on every run against the same trip time allocated by equal marginal energy
    (:func:`uniform_slack`, :func:`allocate_slack`): per run the two times and energies, and a
    ``total`` row. The allocation's total energy is never above the uniform one's (same total
    time, and the uniform times are one feasible allocation)."""
    uni = uniform_slack(fronts, base_times_s, fraction)
    opt = allocate_slack(fronts, float(uni["time_s"].sum()))
    out = pd.DataFrame({"uniform_time_s": uni["time_s"], "uniform_energy_J": uni["energy_J"],
                        "allocated_time_s": opt["time_s"], "allocated_energy_J": opt["energy_J"],
                        "marginal_J_per_s": opt["marginal_J_per_s"]})
    out.loc["total"] = out.sum(numeric_only=True)
    out.loc["total", "marginal_J_per_s"] = opt.attrs["multiplier_J_per_s"]
    out.attrs["saving_J"] = float(out.loc["total", "uniform_energy_J"]
                                  - out.loc["total", "allocated_energy_J"])
    return out
