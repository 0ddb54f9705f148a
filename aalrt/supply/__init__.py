"""The electrical supply: many trains on a timetable, the 750 V DC network, storage, and the
timetable that uses regeneration best (issue 13).

Modules, in the order data flows:

:mod:`~aalrt.supply.timetable`
    run traces (:class:`LineProfiles`), timetables (:class:`Timetable`), every train's power
    and position on a time grid (:func:`train_powers`).
:mod:`~aalrt.supply.network`
    substations, conductors, stores and inverters (:class:`Network`,
    ``data/power/aalrt_substations.yaml``: all values assumed).
:mod:`~aalrt.supply.loadflow`
    the DC load flow at every step (:func:`load_flow`), with curtailment above 900 V.
:mod:`~aalrt.supply.exchange`
    the energy-exchange approximation of timetable papers (:func:`energy_exchange`).
:mod:`~aalrt.supply.service`
    service-day totals with the effective receptivity, the steady period, offset sweeps and
    their min / median / max bands, headway scans through any ``concurrent.futures.Executor``,
    store sizes.
:mod:`~aalrt.supply.schedule_opt`
    the timetable that uses regeneration best: a MILP on the exchange proxy
    (:func:`optimise_timetable`) and a search judged by the load flow (:func:`search_timetable`).
:mod:`~aalrt.supply.answer`
    the operator's answer: optimal driving inside the day (slack over a trip by equal
    marginal energy per second, :func:`~aalrt.supply.answer.trip_driving`; receptivity from
    the load flow fed back, :func:`~aalrt.supply.answer.receptivity_fixed_point`) and the
    day's energy per lever and headway over the offsets
    (:func:`~aalrt.supply.answer.answer_table`).
:mod:`~aalrt.plots.supply`
    the figures of notebook ``10_line_receptivity``.

Quick start::

    import aalrt
    from aalrt import supply as S
    prof = S.LineProfiles.from_line(aalrt.Vehicle.aalrt(), driving="cbr")   # or "dp", "optimal"
    net = S.Network.aalrt(prof.length_m)            # .with_storage(E_J), .reversible()
    tt = S.Timetable.regular(prof, headway_s=360, dwell_s=30, span_s=18 * 3600)
    lf = S.load_flow(S.train_powers(tt, dt=1.0), net)
    lf.ledger()["receptivity"]                      # injected / offered (counts line losses)
    S.evaluate(tt, net)["receptivity_effective"]    # substation energy saved / offered
    S.band(S.offset_band_sweep(prof, net, 360), "receptivity_effective")  # over the free phase
"""

from .exchange import energy_exchange
from .loadflow import LoadFlowResult, load_flow
from .network import EN50163_750V, Inverter, Network, Store, Substation
from .schedule_opt import TimetableOptimum, TimetableSearch, optimise_timetable, search_timetable
from .service import (
    band,
    band_convergence,
    evaluate,
    headway_scan,
    no_regen,
    offset_band_sweep,
    offset_sweep,
    period_row,
    service_day,
    storage_curve,
)
from .timetable import LineProfiles, RunTrace, Timetable, TrainPowers, train_powers

__all__ = [
    "EN50163_750V", "Inverter", "LineProfiles", "LoadFlowResult", "Network", "RunTrace",
    "Store", "Substation", "Timetable", "TimetableOptimum", "TimetableSearch", "TrainPowers",
    "band", "band_convergence", "energy_exchange", "evaluate", "headway_scan", "load_flow",
    "no_regen", "offset_band_sweep", "offset_sweep", "optimise_timetable", "period_row",
    "search_timetable", "service_day", "storage_curve", "train_powers",
]
