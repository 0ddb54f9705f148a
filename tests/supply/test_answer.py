"""The day's answer (issue 20 parts 4 and 6): slack allocated over a trip's runs by equal
marginal energy per second, optimal driving traces in the day, the store lever's periodic
steady state, and the lever table's shape and bands. Synthetic lines (seconds in total)."""

import warnings

import numpy as np
import pandas as pd
import pytest
from test_service_day import P, _net, _profiles  # the synthetic line and network there

from aalrt import Line, Vehicle
from aalrt.supply import service as V
from aalrt.supply.answer import (
    ReceptivityWarning,
    _receptivity_sweep,
    answer_table,
    receptivity_fixed_point,
    run_receptivity,
    store_period_row,
    trip_driving,
)

PENALTIES = np.r_[0.0, np.geomspace(3e4, 2e7, 9)]  # a coarser front than the default's 20


# ---------------------------------------------------------------- hull and allocation
def _brute(fronts, budget, step=0.01):
    """Least total energy over every split of the budget on a 0.01 s grid (hull
    interpolation), for two runs."""
    hulls = V._fronts(fronts)
    (ta, ea), (tb, eb) = hulls.values()
    best = np.inf
    for t in np.arange(ta[0], ta[-1] + 1e-9, step):
        last = budget - t
        if tb[0] - 1e-9 <= last <= tb[-1] + 1e-9:
            best = min(best, np.interp(t, ta, ea) + np.interp(last, tb, eb))
    return best


@pytest.mark.parametrize("seed", range(4))
def test_allocation_is_the_least_energy_split_of_the_budget(seed):
    """Against a brute-force search over splits of random convex-ish fronts: the greedy hull
    allocation is the optimum of the piecewise-linear fronts (to the brute force's 0.01 s
    grid)."""
    rng = np.random.default_rng(seed)
    fronts = {}
    for k in "ab":
        t = np.sort(rng.uniform(10, 20, 6))
        e = 50 * np.exp(-(t - 10) / rng.uniform(2, 6)) + rng.uniform(0, 0.5, 6)
        fronts[k] = (t, e)
    hulls = V._fronts(fronts)
    lo = sum(h[0][0] for h in hulls.values())
    hi = sum(h[0][-1] for h in hulls.values())
    budget = lo + 0.4 * (hi - lo)
    al = V.allocate_slack(fronts, budget)
    assert al.time_s.sum() == pytest.approx(budget, abs=1e-9)
    assert al.energy_J.sum() <= _brute(fronts, budget) + 1e-6
    assert al.energy_J.sum() >= _brute(fronts, budget) - 0.05   # the brute force's grid error


# ---------------------------------------------------------------- optimal driving in a day
@pytest.fixture(scope="module")
def little_line():
    table = pd.DataFrame(dict(station=["A", "B", "C", "D"], distance_m=[700.0, 450.0, 600.0,
                                                                          np.nan],
                              gradient_deg=[0.8, -1.2, 0.0, 0.0]))
    return Line(table, name="little", closed=True)


@pytest.fixture(scope="module")
def driven(little_line):
    return trip_driving(Vehicle.aalrt(), little_line, supplements=(0.05,), ds=4.0, dv=0.2,
                        penalties=PENALTIES)


def test_trip_driving_meets_the_trip_time_and_allocation_beats_uniform(driven):
    profiles, table = driven
    assert set(profiles) == {"optimal +5 % uniform", "optimal +5 % allocated"}
    for _direction, g in table.groupby("direction"):
        g = g.set_index("allocation")
        # every run meets its target to the time search's tolerance (0.02 s per run)
        assert (g.max_run_miss_s < 0.05).all()
        assert g.time_s.to_numpy() == pytest.approx(g.target_time_s.to_numpy(), abs=0.15)
        # the same trip time, distributed where it saves most: never dearer than uniform
        # beyond the DP's own discreteness (duality gap of the time search, 0.1 %)
        assert g.loc["allocated", "net_MJ"] <= g.loc["uniform", "net_MJ"] * 1.001
        # the hull (chords between the fronts' DP points) estimates the driven energy to the
        # coarse grid's duality gap (4 m / 0.2 m/s: measured 0.24 %, bound 1 %)
        assert g.loc["allocated", "net_MJ"] == pytest.approx(g.loc["allocated", "hull_MJ"],
                                                             rel=0.01)


def test_trip_driving_traces_carry_the_driven_runs(driven, little_line):
    profiles, _ = driven
    p = profiles["optimal +5 % allocated"]
    assert p.stations == ["A", "B", "C", "D"]
    for d in ("forward", "reverse"):
        for trace, res in zip(p.runs[d], p.results[d], strict=True):
            assert trace.duration == pytest.approx(res.time_s)
            assert trace.traction_J[-1] == pytest.approx(res.traction_energy_J, rel=1e-9)
            assert trace.regen_J[-1] == pytest.approx(res.regen_energy_J, rel=1e-9)


def test_trip_driving_refuses_a_supplement_off_range(little_line):
    with pytest.raises(ValueError, match="supplements must lie in"):
        trip_driving(Vehicle.aalrt(), little_line, supplements=(-0.1,), ds=4.0, dv=0.2)


# ---------------------------------------------------------------- stores over periods
def test_store_period_with_empty_stores_is_the_steady_period():
    prof, net = _profiles(), _net()
    a = V.period_row(prof, net, 240.0, offset_s=60.0)
    b = store_period_row(prof, net.with_storage(0.0, power_W=1e6), 240.0, 60.0, n_periods=4)
    assert b["net_supply_kWh"] == pytest.approx(a["net_supply_kWh"], rel=1e-6)
    assert b["receptivity_effective"] == pytest.approx(a["receptivity_effective"], rel=1e-6)
    assert b["store_drift_kWh"] == 0.0


def test_store_takes_what_the_line_would_curtail():
    """One train regenerating alone: with no store most of its surplus is curtailed; a store
    at the near substation takes some of it and gives it back to the next traction."""
    prof, net = _profiles(), _net()
    a = V.period_row(prof, net, 600.0, offset_s=300.0)
    b = store_period_row(prof, net.with_storage(2 * V.KWH, power_W=1e6, charge_voltage=830,
                                                discharge_voltage=820), 600.0, 300.0,
                         n_periods=6)
    assert b["net_supply_kWh"] < a["net_supply_kWh"]
    assert abs(b["store_drift_kWh"]) < 0.01 * b["net_supply_kWh"]


def test_store_period_needs_two_periods():
    with pytest.raises(ValueError, match="n_periods must be >= 2"):
        store_period_row(_profiles(), _net().with_storage(0.0), 240.0, 0.0, n_periods=1)


# ---------------------------------------------------------------- the table
def test_answer_table_bands_and_shares():
    prof = _profiles()
    slow = _profiles(powers=(0.8 * P, 20e3, -0.8 * P), durations=(22, 22, 22))
    net = _net()
    table, details = answer_table({"base": prof, "gentle": slow}, net, headways_s=(240.0,),
                                  n_offsets=6, n_periods=3, store_kWh=2.0)
    levers = table.index.get_level_values("lever")
    assert list(levers[:2]) == ["base", "gentle"]
    assert any(lv.startswith("gentle + 2 kWh stores") for lv in levers)
    assert "gentle + one reversible substation" in set(levers)
    assert details[("reversible site", 240.0)] in {"SS0", "SS1"}
    e = table["net_supply_kWh_day"]
    assert (e["min"] <= e["median"]).all() and (e["median"] <= e["max"]).all()
    assert table.loc[("base", 4.0), ("share_of_reference", "median")] == pytest.approx(1.0)
    # a cell is its sweep's band, scaled to the 18-h span
    sw = details[("base", 240.0)]
    assert e.loc[("base", 4.0), "median"] == pytest.approx(
        18 * sw.net_supply_kWh_per_h.median())
    # an inverter never costs the substations energy they would not spend anyway
    rev = [lv for lv in levers if "reversible" in lv][0]
    assert e.loc[(rev, 4.0), "median"] <= e.loc[("gentle", 4.0), "median"] + 1e-9


def test_answer_table_timetable_row_is_a_band_over_the_searches_starts():
    """The optimised-timetable row: the load-flow-judged search from each regular timetable
    of the sweep; the cells are min / median / max over those searches, each no worse than
    where it started, the least of them no worse than the best regular timetable."""
    prof, net = _profiles(), _net()
    tt_opts = dict(moves=("offset", "shift"), max_evals=20, steps_s=(10.0, 5.0))
    table, details = answer_table({"base": prof}, net, headways_s=(240.0,), n_offsets=4,
                                  store_kWh=0.0, timetable=tt_opts)
    starts = details[("timetable starts", 240.0)]
    assert starts.start_offset_s.tolist() == [0.0, 60.0, 120.0, 180.0]
    assert (starts.net_supply_kWh <= starts.start_kWh + 1e-9).all()
    sweep = details[("base", 240.0)]
    assert starts.net_supply_kWh.min() <= sweep.net_supply_kWh.min() + 1e-9
    row = table.loc[("base + optimised timetable", 4.0), "net_supply_kWh_day"]
    for b in ("min", "median", "max"):
        assert row[b] == pytest.approx(18 * getattr(starts.net_supply_kWh_per_h, b)())
    best = details[("timetable", 240.0)]
    assert best.energy_kWh == pytest.approx(starts.net_supply_kWh.min())
    assert best.regular_kWh == pytest.approx(sweep.net_supply_kWh.min())   # the one to beat
    # a representative subset, named by its count
    _, d2 = answer_table({"base": prof}, net, headways_s=(240.0,), n_offsets=4, store_kWh=0.0,
                         timetable=tt_opts, timetable_starts=2)
    assert d2[("timetable starts", 240.0)].start_offset_s.tolist() == [0.0, 120.0]
    with pytest.raises(ValueError, match="timetable_starts must be a whole number dividing"):
        answer_table({"base": prof}, net, headways_s=(240.0,), n_offsets=4, store_kWh=0.0,
                     timetable=tt_opts, timetable_starts=3)


def test_answer_table_refuses_a_network_with_devices_and_a_bad_best():
    net = _net()
    with pytest.raises(ValueError, match="no stores or inverters"):
        answer_table({"a": _profiles()}, net.with_storage(0.0), headways_s=(240.0,))
    with pytest.raises(ValueError, match="best='x' is not a lever"):
        answer_table({"a": _profiles()}, net, headways_s=(240.0,), best="x")
    with pytest.raises(ValueError, match="not a whole multiple of n_offsets"):
        answer_table({"a": _profiles()}, net, headways_s=(241.0,), n_offsets=4)


# ---------------------------------------------------------------- receptivity per run
def test_run_receptivity_splits_the_offered_energy_over_the_runs():
    prof, net = _profiles(), _net()
    rec = run_receptivity(prof, net, 240.0, n_offsets=4)
    sw = V.offset_band_sweep(prof, net, 240.0, offset_step_s=60.0)
    # every kWh offered in the four periods is assigned to exactly one run
    assert rec.offered_kWh.sum() == pytest.approx(sw.regen_offered_kWh.sum(), rel=1e-9)
    assert ((rec.receptivity_effective >= 0) & (rec.receptivity_effective <= 1)).all()
    assert list(rec.index.get_level_values("direction").unique()) == ["forward", "reverse"]


def test_run_receptivity_of_a_lone_train_is_what_its_own_line_takes():
    """A 10-min headway: one train at a time per direction, braking while the other
    dwells or coasts, so each run's share is far below 1; on a lossless line with an
    inverter at every substation all of it is taken."""
    prof, net = _profiles(), _net()
    lone = run_receptivity(prof, net, 600.0, n_offsets=4)
    assert lone.receptivity_injected.max() < 0.6
    full = run_receptivity(prof, net.lossless().reversible(), 600.0, n_offsets=4)
    assert full.receptivity_injected.to_numpy() == pytest.approx(1.0, abs=1e-6)


def _old_run_receptivity(profiles, network, headway_s, dwell_s=30.0, n_offsets=12, dt=1.0):
    """run_receptivity as it was before it read offset_band_sweep's load flows: one load flow
    per offset (the reference its numbers must keep)."""
    from aalrt.supply.loadflow import load_flow
    from aalrt.supply.timetable import TrainPowers

    H, n = float(headway_s), int(n_offsets)
    dw = {d: np.broadcast_to(np.asarray(dwell_s, float), (len(profiles.runs[d]) - 1,))
          for d in ("forward", "reverse")}
    t0, span = V.steady_window(profiles, H, {d: 0.0 for d in dw}, dw, dt)
    per = V._direction_period(profiles, H, dw, t0, span, dt)
    fw, rv = per["forward"], per["reverse"]
    nf, steps = fw.power_W.shape[1], int(round(H / dt))
    edges = np.asarray(profiles.chainage, float)
    offered = {d: np.zeros(len(profiles.runs[d])) for d in dw}
    injected = {d: np.zeros(len(profiles.runs[d])) for d in dw}
    tot_inj = tot_saved = 0.0
    for k in range(n):
        shift = int(round(k * steps / n))

        def cat(name, shift=shift):
            return np.hstack([getattr(fw, name), np.roll(getattr(rv, name), shift, axis=0)])

        tp = TrainPowers(t0, dt, cat("power_W"), cat("traction_W"), cat("regen_W"),
                         cat("aux_W"), cat("position_m"), cat("active"), {})
        lf, ref = load_flow(tp, network), load_flow(V.no_regen(tp), network)
        off = np.maximum(-lf.requested_W, 0) * dt
        inj = np.maximum(-lf.train_power_W, 0) * dt
        tot_inj += inj.sum()
        tot_saved += ((ref.substation_W.sum() - ref.inverter_W.sum())
                      - (lf.substation_W.sum() - lf.inverter_W.sum())) * dt
        seg = np.clip(np.searchsorted(edges, tp.position_m, side="right") - 1, 0,
                      len(edges) - 2)
        for d, cols in (("forward", slice(0, nf)), ("reverse", slice(nf, None))):
            idx = seg[:, cols] if d == "forward" else len(edges) - 2 - seg[:, cols]
            np.add.at(offered[d], idx.ravel(), off[:, cols].ravel())
            np.add.at(injected[d], idx.ravel(), inj[:, cols].ravel())
    scale = tot_saved / tot_inj
    rows = []
    for d in dw:
        for i, r in enumerate(profiles.runs[d]):
            rec = injected[d][i] / offered[d][i] if offered[d][i] > 0 else 1.0
            rows.append(dict(direction=d, run=r.label, offered_kWh=offered[d][i] / V.KWH,
                             receptivity_injected=rec,
                             receptivity_effective=min(1.0, max(0.0, rec * scale))))
    return pd.DataFrame(rows).set_index(["direction", "run"])


@pytest.mark.parametrize("headway", [240.0, 600.0])
def test_one_set_of_load_flows_gives_the_old_receptivities_and_sweep(headway):
    """The fixed point's drive reads each run's receptivity from the sweep's own load flows
    (one set instead of two): the numbers are those of the old per-offset path and of
    offset_band_sweep, to 1e-9."""
    prof, net = _profiles(), _net()
    rec, sweep = _receptivity_sweep(prof, net, headway, n_offsets=4)
    old = _old_run_receptivity(prof, net, headway, n_offsets=4)
    pd.testing.assert_frame_equal(rec, old, rtol=1e-9, atol=1e-12)
    ref = V.offset_band_sweep(prof, net, headway, offset_step_s=headway / 4)
    num = ref.select_dtypes("number").columns
    pd.testing.assert_frame_equal(sweep[num], ref[num], rtol=1e-9, atol=1e-12)
    pd.testing.assert_frame_equal(run_receptivity(prof, net, headway, n_offsets=4), old,
                                  rtol=1e-9, atol=1e-12)
    assert not rec.receptivity_injected.eq(1.0).all()   # a case where the line refuses some


@pytest.fixture(scope="module")
def fixed_point(little_line):
    net = _net(positions=(0.0, 1750.0), length=1750.0)
    with warnings.catch_warnings():
        warnings.simplefilter("error", ReceptivityWarning)   # it must settle here
        return receptivity_fixed_point(Vehicle.aalrt(), little_line, net, 600.0, n_offsets=4,
                                       max_iter=6, tol=0.02, ds=4.0, dv=0.2,
                                       penalties=PENALTIES), net


def test_receptivity_fixed_point_settles_and_its_history_is_honest(fixed_point, little_line):
    (prof, hist, rec), net = fixed_point
    assert hist.attrs["converged"] and hist.largest_move.iloc[-1] <= 0.02
    assert (hist.largest_move.iloc[:-1] > 0.02).all()     # it stopped at the first fixed point
    assert len(hist) >= 2                                 # r = 1 is not one on this line
    assert hist.assumed_mean.iloc[0] == 1.0               # drive 0: the thesis's assumption
    # the last drive's receptivities are what it assumed to within tol, and the history's
    # residual is exactly that difference
    assert (rec.receptivity_effective - rec.assumed).abs().max() == pytest.approx(
        hist.largest_move.iloc[-1], abs=1e-12)
    assert rec.assumed.mean() == pytest.approx(hist.assumed_mean.iloc[-1], abs=1e-12)
    # the receptivities returned are those of the traces returned, through the same sweep
    again, sweep = _receptivity_sweep(prof, net, 600.0, n_offsets=4)
    assert again.receptivity_effective.to_numpy() == pytest.approx(
        rec.receptivity_effective.to_numpy(), abs=1e-12)
    assert hist.net_supply_kWh_per_h_median.iloc[-1] == pytest.approx(
        sweep.net_supply_kWh_per_h.median(), rel=1e-12)
    assert hist.day_kWh_median.to_numpy() == pytest.approx(
        18 * hist.net_supply_kWh_per_h_median.to_numpy())
    # a run's step is its weight (<= 1) times its residual; none after the last drive
    assert (hist.step.iloc[:-1] <= hist.largest_move.iloc[:-1] + 1e-12).all()
    assert np.isnan(hist.step.iloc[-1])
    assert hist.day_change_from_first_pct.iloc[0] == 0.0
    assert hist.day_change_from_first_pct.iloc[-1] == pytest.approx(
        100 * (hist.day_kWh_median.iloc[-1] / hist.day_kWh_median.iloc[0] - 1))
    # assuming the line takes less makes braking pay less: never less coasting than at r = 1
    assert hist.coasting_m.iloc[-1] >= hist.coasting_m.iloc[0] - 1e-6
    assert "fixed point" in prof.driving


def test_receptivity_fixed_point_relaxed_step_is_the_share_asked(little_line):
    """w = 0.5 without adaptation: every run moves half its residual, so the next drive
    assumes, on average, half-way between what the last assumed and found."""
    net = _net(positions=(0.0, 1750.0), length=1750.0)
    with pytest.warns(ReceptivityWarning, match="not settled in 2 drives"):
        _, hist, _ = receptivity_fixed_point(Vehicle.aalrt(), little_line, net, 600.0,
                                             n_offsets=4, max_iter=2, tol=0.02,
                                             relaxation=0.5, adaptive=False, ds=4.0, dv=0.2,
                                             penalties=PENALTIES)
    assert hist.step.iloc[0] == pytest.approx(0.5 * hist.largest_move.iloc[0], abs=1e-12)
    assert hist.assumed_mean.iloc[1] == pytest.approx(
        0.5 * (hist.assumed_mean.iloc[0] + hist.found_mean.iloc[0]), abs=1e-12)


def test_receptivity_fixed_point_says_when_it_did_not_settle(little_line):
    net = _net(positions=(0.0, 1750.0), length=1750.0)
    with pytest.warns(ReceptivityWarning, match=r"not settled in 1 drives .* largest move"):
        prof, hist, rec = receptivity_fixed_point(Vehicle.aalrt(), little_line, net, 600.0,
                                                  n_offsets=4, max_iter=1, tol=0.02, ds=4.0,
                                                  dv=0.2, penalties=PENALTIES)
    assert not hist.attrs["converged"] and len(hist) == 1
    assert hist.largest_move.iloc[0] > 0.02 and "not settled" in prof.driving


def test_receptivity_fixed_point_quantum_rounds_the_assumptions(little_line):
    net = _net(positions=(0.0, 1750.0), length=1750.0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ReceptivityWarning)   # two drives may not settle
        _, hist, rec = receptivity_fixed_point(Vehicle.aalrt(), little_line, net, 600.0,
                                               n_offsets=4, max_iter=2, tol=1e-6,
                                               quantum=0.05, ds=4.0, dv=0.2,
                                               penalties=PENALTIES)
    q = rec.assumed.to_numpy() / 0.05
    assert q == pytest.approx(np.round(q), abs=1e-9)          # multiples of the quantum
    assert len(hist) == 2 and hist.attrs["quantum"] == 0.05


def test_receptivity_fixed_point_refuses_bad_options(little_line):
    net = _net(positions=(0.0, 1750.0), length=1750.0)
    for kw, msg in ((dict(relaxation=0.0), "relaxation must lie in"),
                    (dict(quantum=0.0), "quantum must lie in"),
                    (dict(max_iter=0), "max_iter must be >= 1")):
        with pytest.raises(ValueError, match=msg):
            receptivity_fixed_point(Vehicle.aalrt(), little_line, net, 600.0, **kw)
