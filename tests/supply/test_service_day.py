"""The service day as the substations see it (issue 20 parts 1-3, issue 19 parts 4-5):
effective receptivity, the steady period and the offset band, the timetable search judged by
the load flow, and the timetable reader's and grid's refusals.

Synthetic lines and power profiles (seconds in total); the AALRT day is in notebook 10.
"""

import warnings

import numpy as np
import pytest
from scipy.optimize import brentq

from aalrt import supply as S
from aalrt.supply import service as V
from aalrt.supply.schedule_opt import search_timetable
from aalrt.supply.timetable import dt_error

P = 300e3  # W


def _net(positions=(0.0, 2000.0), length=2000.0, **kw):
    subs = tuple(S.Substation(f"SS{i}", x) for i, x in enumerate(positions))
    return S.Network(subs, length, **kw)


def _profiles(aux=5e3, powers=(P, 20e3, -P), durations=(20, 20, 20)):
    runs = {d: [S.RunTrace.synthetic(f"{d}{k}", powers, durations, 1000.0) for k in range(2)]
            for d in ("forward", "reverse")}
    return S.LineProfiles.synthetic(["A", "B", "C"], [0, 1000, 2000], runs["forward"],
                                    runs["reverse"], aux)


# ---------------------------------------------------------------- effective receptivity
def test_effective_receptivity_counts_the_loss_the_regenerated_current_causes():
    """Train A regenerates q at the end of a 1.5 km line, train B draws p at the only
    substation (the load-flow test's hand case). All of A's injected q reaches B through R,
    losing I^2 R on the way, so the substation saves q - I^2 R: the effective receptivity is
    1 - I^2 R / q while the injected share is 1."""
    q, p, L = 250e3, 400e3, 1500.0
    net = S.Network((S.Substation("SS", 0.0, 825.0, 0.02),), L, 0.03, 0.01)
    R = 0.04e-3 * L
    tp = S.TrainPowers.from_arrays(np.array([[-q, p]]), np.array([[L, 0.0]]))
    row = V._ledger_row(tp, net, "loadflow", 0.9, "substations", True, dict(tol=1e-9))

    def v_a(vb):
        return 0.5 * (vb + np.sqrt(vb**2 + 4 * q * R))

    vb = brentq(lambda vb: (825.0 - vb) / 0.02 - (p / vb - q / v_a(vb)), 600, 825)
    loss = (q / v_a(vb)) ** 2 * R
    # the substation's own R_s loss changes too (less current): the saving is measured at its
    # terminals, so only the conductor loss between A and B separates the two figures
    assert row["receptivity_injected"] == pytest.approx(1.0, rel=1e-9)
    vb0 = brentq(lambda v: (825.0 - v) / 0.02 - p / v, 600, 825)  # B alone, no regeneration
    saved = vb0 * (825 - vb0) / 0.02 - vb * (825 - vb) / 0.02
    assert row["substation_saved_kWh"] * V.KWH == pytest.approx(saved, rel=1e-6)
    assert saved == pytest.approx(q - loss, rel=1e-6)
    assert row["receptivity_effective"] == pytest.approx(1 - loss / q, rel=1e-6)
    assert row["receptivity_effective"] < row["receptivity_injected"]


def test_effective_equals_injected_on_a_lossless_line_and_in_the_exchange_model():
    prof = _profiles()
    tt = S.Timetable.regular(prof, headway_s=120, dwell_s=15, span_s=600, offset_s=40)
    lossless = V.evaluate(tt, _net().lossless())
    assert lossless["receptivity_effective"] == pytest.approx(lossless["receptivity_injected"],
                                                              rel=1e-6)
    lossy = V.evaluate(tt, _net())
    assert lossy["receptivity_effective"] < lossy["receptivity_injected"]
    assert lossy["receptivity"] == lossy["receptivity_injected"]  # the ledger's name, kept
    assert lossy["net_no_regen_kWh"] > lossy["net_supply_kWh"]
    ex = V.evaluate(tt, _net(), model="exchange", efficiency=0.9, sections="line")
    assert ex["substation_saved_kWh"] == pytest.approx(ex["regen_absorbed_by_trains_kWh"])
    off = V.evaluate(tt, _net(), effective=False)
    assert np.isnan(off["receptivity_effective"])


def test_no_regen_only_removes_what_is_offered():
    tp = S.TrainPowers.from_arrays(np.array([[-P, P], [P, -2 * P]]), np.array([[0.0, 9.0]] * 2))
    ref = V.no_regen(tp)
    np.testing.assert_array_equal(ref.power_W, [[0, P], [P, 0]])
    np.testing.assert_array_equal(tp.power_W, [[-P, P], [P, -2 * P]])  # input untouched


# ------------------------------------------------------------- steady period and band
def test_steady_period_repeats_exactly_and_matches_a_long_day():
    prof, net = _profiles(), _net()
    H = 120.0
    row = V.period_row(prof, net, H, dwell_s=15, offset_s=40)
    first = {"forward": 0.0, "reverse": 40.0}
    dw = {d: np.full(1, 15.0) for d in first}
    t0, span = V.steady_window(prof, H, first, dw)
    tt = S.Timetable.regular(prof, H, span_s=span + 3 * H, first_departure_s=first, dwells=dw)
    for k in (1, 2):  # later periods of the steady state
        tp = S.train_powers(tt, t0=t0 + k * H, t_end=t0 + (k + 1) * H)
        led = S.load_flow(tp, net).ledger()
        assert led["substation_J"] / V.KWH == pytest.approx(row["substation_kWh"], rel=1e-9)
    assert row["substation_kWh_per_h"] == pytest.approx(row["substation_kWh"] * 30)
    with pytest.raises(ValueError, match="without stores"):
        V.period_row(prof, net.with_storage(1e6), H)
    with pytest.raises(ValueError, match="'period'"):
        V.service_day(prof, net, H, span_s="day")


def test_offset_band_sweep_equals_period_rows():
    """The stacked, circularly shifted sweep is the period of each offset, to round-off."""
    prof, net = _profiles(), _net((0.0, 1000.0, 2000.0))
    H = 120.0
    sw = V.offset_band_sweep(prof, net, H, dwell_s=15, offset_step_s=10, max_steps=500)
    assert list(sw.offset_s) == list(np.arange(0.0, 120.0, 10.0))
    for o in (0.0, 30.0, 70.0, 110.0):
        ref = V.period_row(prof, net, H, dwell_s=15, offset_s=o)
        got = sw.set_index("offset_s").loc[o]
        for k in ("substation_kWh", "regen_offered_kWh", "receptivity_injected",
                  "receptivity_effective", "net_no_regen_kWh"):
            assert got[k] == pytest.approx(ref[k], rel=1e-7, abs=1e-9), (o, k)
    # the free phase matters on this line: the band is not a point
    b = V.band(sw, ["receptivity_effective", "substation_kWh_per_h"])
    assert b.loc["receptivity_effective", "max"] > b.loc["receptivity_effective", "min"] + 0.05
    conv = V.band_convergence(sw, "receptivity_effective")
    assert list(conv.index) == [1, 2, 3, 4, 6, 12]
    np.testing.assert_allclose(conv.loc[12].to_numpy(), b.loc["receptivity_effective"])
    assert (conv["min"].diff().dropna() <= 1e-12).all()  # nested grids: the band only widens
    with pytest.raises(ValueError, match="multiple of dt"):
        V.offset_band_sweep(prof, net, H, offset_step_s=2.5)
    with pytest.raises(ValueError, match="does not divide"):
        V.band_convergence(sw, "receptivity_effective", ns=[5])


def test_offset_sweep_and_headway_scan_rows():
    prof, net = _profiles(), _net()
    sw = V.offset_sweep(prof, net, 120, n_offsets=4, dwell_s=15)
    assert list(sw.offset_s) == [0.0, 30.0, 60.0, 90.0] and (sw.span == "period").all()
    scan = V.headway_scan(prof, net, [120, 240], n_offsets=2, span_s=900, dwell_s=15)
    assert len(scan) == 4 and list(scan.offset_s) == [0.0, 60.0, 0.0, 120.0]
    banded = V.band(scan, "receptivity_effective", by="headway_s")
    assert list(banded.index) == [120.0, 240.0]
    with pytest.raises(ValueError, match="n_offsets must be a whole number"):
        V.headway_scan(prof, net, [120], n_offsets=0)


# ------------------------------------------------------------------- timetable search
def test_search_never_loses_to_the_best_regular_timetable_and_keeps_its_bounds():
    prof, net = _profiles(), _net((0.0, 1000.0, 2000.0))
    H = 120.0
    sw = V.offset_band_sweep(prof, net, H, dwell_s=30, offset_step_s=1)
    res = search_timetable(prof, net, H, regular_sweep=sw, dwell_s=30, dwell_bounds_s=(20, 40),
                           trip_change_s=(-10, 10), steps_s=(8.0, 4.0, 2.0, 1.0),
                           max_evals=150)
    best = sw.net_supply_kWh.min()
    assert res.regular_kWh == pytest.approx(best)
    assert res.energy_kWh <= best + 1e-9
    # judged again, independently: the searched timetable's steady period
    again = V.period_row(res.profiles, net, H, dwells=res.dwells_s,
                         first_departure_s={"forward": 0.0, "reverse": res.offset_s})
    assert again["net_supply_kWh"] == pytest.approx(res.energy_kWh, rel=1e-9)
    for d in ("forward", "reverse"):
        assert np.all(res.dwells_s[d] >= 20 - 1e-9) and np.all(res.dwells_s[d] <= 40 + 1e-9)
        assert -10 - 1e-9 <= res.shifts_s[d][-1] <= 10 + 1e-9
    assert res.n_evals <= 150 and 0 <= res.offset_s < H
    tt = res.timetable(900.0)
    tt._validate()  # a valid timetable
    assert set(res.table().columns) >= {"variant", "shift_s", "dwell_before_s"}


def test_search_with_a_supplement_variant_counts_its_running_time():
    """A slower variant of each run (10 s more, same energy) is a supplement: choosing it uses
    the trip-change budget, so with a budget of 5 s it can never be chosen."""
    prof = _profiles()
    slow = _profiles(durations=(20, 30, 20), powers=(P, 20e3 * 20 / 30, -P))
    net = _net((0.0, 1000.0, 2000.0))
    res = search_timetable([prof, slow], net, 120.0, dwell_s=30, dwell_bounds_s=(20, 40),
                           trip_change_s=(-5, 5), steps_s=(4.0,), max_evals=40)
    assert all((res.variant[d] == 0).all() for d in ("forward", "reverse"))
    res2 = search_timetable([prof, slow], net, 120.0, dwell_s=30, dwell_bounds_s=(20, 40),
                            trip_change_s=(-30, 30), steps_s=(4.0,), max_evals=40)
    for d in ("forward", "reverse"):
        extra = 10.0 * res2.variant[d].sum()
        assert -30 - 1e-9 <= res2.shifts_s[d][-1] + extra <= 30 + 1e-9
    # an offset-only search (the refined regular timetable) seeds a full one, which keeps it
    ref = search_timetable(prof, net, 120.0, dwell_s=30, moves=("offset",), steps_s=(2.0,),
                           max_evals=20)
    assert all((ref.shifts_s[d] == 0).all() for d in ("forward", "reverse"))
    full = search_timetable([prof, slow], net, 120.0, dwell_s=30, dwell_bounds_s=(20, 40),
                            seeds=[ref], steps_s=(4.0,), max_evals=30)
    assert full.energy_kWh <= ref.energy_kWh + 1e-12
    with pytest.raises(ValueError, match="moves must be some of"):
        search_timetable(prof, net, 120.0, moves=("swap",))
    with pytest.raises(ValueError, match="base's stations"):
        search_timetable([prof, S.LineProfiles.synthetic(["A", "B"], [0, 1000], prof.runs[
            "forward"][:1], prof.runs["reverse"][:1])], net, 120.0)


# ------------------------------------------------------------------------- bad input
def test_regular_timetable_refuses_offset_outside_headway_and_short_headway():
    prof = _profiles()
    with pytest.raises(ValueError, match=r"offset_s must lie in \[0, headway_s\) = \[0, 120\)"):
        S.Timetable.regular(prof, 120, offset_s=120)
    with pytest.raises(ValueError, match=r"offset_s .* got -5"):
        S.Timetable.regular(prof, 120, offset_s=-5)
    with pytest.raises(ValueError, match=r"headway_s=20 s is below the minimum 30 s .* 'B'"):
        S.Timetable.regular(prof, 20, dwell_s=30)
    # the regular builder skips the row-by-row check: it must pass it anyway
    for h, off, dw in ((120, 40, 15), (60, 0, 60), (300, 299, 0)):
        S.Timetable.regular(prof, h, dw, 900, offset_s=off)._validate()


@pytest.mark.parametrize("content, match", [
    ("train,station,arrival,departure\nT1,A,,0\nT1,B,00:99:10,100\nT1,C,200,\n",
     r"row 3, column 'arrival': '00:99:10': minutes 99 must be below 60"),
    ("train,station,arrival,departure\nT1,A,,0\nT1,B,60:00:75,100\nT1,C,200,\n",
     r"seconds 75 must be below 60"),
    ("train,station,arrival,departure\nT1,A,,0\nT1,B,60,90\nT1,C,1e9,\n",
     r"row 4, column 'arrival': '1e9': the time must lie in \[0, 604800\] s"),
    ("train,station,arrival,departure\nT1,A,,-5\nT1,B,60,90\nT1,C,150,\n",
     r"'-5': the time must lie in"),
    ("train,station,arrival,departure\nT1,A,,inf\nT1,B,60,90\nT1,C,150,\n", r"'inf'"),
    ("train,station,arrival,departure\nT1,A,,0:-1:00\nT1,B,60,90\nT1,C,150,\n",
     r"'0:-1:00' is not a time"),
    ("", r"the file is empty"),
    ("train,station,arrival,departure\n", r"no timetable rows"),
])
def test_timetable_csv_refuses_bad_times_and_files(tmp_path, content, match):
    f = tmp_path / "tt.csv"
    f.write_text(content)
    with pytest.raises(ValueError, match=match):
        S.Timetable.from_csv(f, _profiles())


def test_timetable_csv_refuses_a_binary_file(tmp_path):
    f = tmp_path / "tt.csv"
    f.write_bytes(bytes(range(256)) * 8)
    with pytest.raises(ValueError, match=r"tt.csv: (not a readable CSV|missing column)"):
        S.Timetable.from_csv(f, _profiles())


def test_timetable_csv_overlapping_row_is_named(tmp_path):
    f = tmp_path / "tt.csv"
    f.write_text("train,station,arrival,departure\nT1,A,,0\nT1,B,60,120\nT1,C,180,\n"
                 "T2,A,,30\nT2,B,100,150\nT2,C,210,\n")
    with pytest.raises(ValueError, match=r"row 5 \(train 'T2', 'B'\): arrives at 100 s, before "
                                         r"train 'T1' \(forward\) leaves 'B' at 120 s"):
        S.Timetable.from_csv(f, _profiles())


def test_dt_error_by_hand_and_the_grid_warns_or_refuses():
    """One run: 20 s traction at P, then 40 s regeneration at P (no aux). At dt = 3 s the step
    [18, 21) s nets 2 s of traction against 1 s of regeneration: 1 s of 40 s lost (2.5 %)."""
    prof = _profiles(aux=0.0, powers=(P, -P), durations=(20, 40))
    assert dt_error(prof, 1.0) == pytest.approx(0.0, abs=1e-12)
    assert dt_error(prof, 3.0) == pytest.approx(1 / 40, rel=1e-9)
    tt = S.Timetable.regular(prof, 120, 15, 600)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        S.train_powers(tt, dt=1.0)  # no warning at the default step
    with pytest.warns(UserWarning, match=r"dt=3 s .* loses 2.5 % of the regeneration offered"):
        S.train_powers(tt, dt=3.0)
    # dt = 15 s: [15, 30) nets 5 s of traction against 10 s of regeneration: 5 of 40 s lost
    assert dt_error(prof, 15.0) == pytest.approx(5 / 40, rel=1e-9)
    with pytest.raises(ValueError, match=r"dt=15 s .* loses 12.5 % .* refused above 10 %"):
        S.train_powers(tt, dt=15.0)
    with pytest.raises(ValueError, match=r"dt=100 s is longer than the shortest run"):
        S.train_powers(tt, dt=100.0)


def test_train_powers_refuses_a_grid_beyond_a_week():
    prof = _profiles()
    tt = S.Timetable.regular(prof, 120, 15, 600)
    with pytest.raises(ValueError, match=r"has 1,000,000 steps"):
        S.train_powers(tt, dt=1.0, t0=0.0, t_end=1e6)


def test_lever_table_bands_each_lever_and_headway():
    prof, net = _profiles(), _net()
    slow = _profiles(powers=(0.8 * P, 20e3, -0.8 * P))  # a lever that draws and offers less
    tab = V.lever_table({"base": prof, "gentle": slow}, net, [120, 240], n_offsets=4,
                        dwell_s=15, span_h=2.0)
    assert list(tab.index) == [("base", 2.0), ("base", 4.0), ("gentle", 2.0), ("gentle", 4.0)]
    np.testing.assert_allclose(tab.loc["base", ("share_of_reference", "median")], 1.0)
    ref = V.offset_band_sweep(prof, net, 120, 15, offset_step_s=30)
    assert tab.loc[("base", 2.0), ("net_supply_kWh_day", "median")] == pytest.approx(
        2.0 * ref.net_supply_kWh_per_h.median())
    assert (tab.loc["gentle", ("share_of_reference", "median")] < 1).all()
    with pytest.raises(ValueError, match="at least one"):
        V.lever_table({}, net, [120])


def test_steady_period_refuses_offset_outside_headway_and_short_headway():
    """The steady-period path (period_row, service_day(span_s="period"), offset_band_sweep)
    builds its timetable from first departures: the offset and the headway are checked there
    too, naming the value and what is allowed."""
    prof, net = _profiles(), _net()
    for off in (120.0, -5.0, float("nan")):
        with pytest.raises(ValueError, match=r"offset_s must lie in \[0, headway_s\) = "
                                             r"\[0, 120\) s .*got"):
            V.period_row(prof, net, 120.0, offset_s=off)
    with pytest.raises(ValueError, match=r"offset_s must lie in \[0, headway_s\) = \[0, 120\)"):
        V.service_day(prof, net, 120.0, span_s="period", offset_s=130.0)
    with pytest.raises(ValueError, match="not both"):
        V.period_row(prof, net, 120.0, offset_s=10.0,
                     first_departure_s={"forward": 0.0, "reverse": 10.0})
    with pytest.raises(ValueError, match=r"headway_s must be > 0, got 0"):
        V.period_row(prof, net, 0.0)
    with pytest.raises(ValueError, match=r"headway_s=20 s is below the minimum 30 s .* 'B'"):
        V.period_row(prof, net, 20.0, dwell_s=30.0)
    with pytest.raises(ValueError, match=r"headway_s=20 s is below the minimum 30 s .* 'B'"):
        V.offset_band_sweep(prof, net, 20.0, dwell_s=30.0)
    assert V.period_row(prof, net, 120.0, offset_s=0.0)["offset_s"] == 0.0


# ------------------------------------------------------------ running-time slack (part 4)
def _hyperbolic_fronts():
    """E_i(t) = c_i + a_i / t sampled every 0.05 s over [t0_i, 1.6 t0_i]: convex, and the trip
    of total time T at least energy has t_i = sqrt(a_i) T / sum_j sqrt(a_j) (equal marginal
    energy -a_i / t_i^2), inside every front for the T used below."""
    a = {"r1": 4e9, "r2": 2.25e9, "r3": 9e9}
    t0 = {"r1": 80.0, "r2": 60.0, "r3": 100.0}
    fronts = {k: (np.arange(t0[k], 1.6 * t0[k] + 1e-9, 0.05),) for k in a}
    fronts = {k: (t, 2e6 + a[k] / t) for k, (t,) in fronts.items()}
    return a, t0, fronts


def test_slack_goes_where_a_second_saves_most():
    a, t0, fronts = _hyperbolic_fronts()
    T = 1.2 * sum(t0.values())
    alloc = V.allocate_slack(fronts, T)
    exact = {k: np.sqrt(a[k]) * T / sum(np.sqrt(list(a.values()))) for k in a}
    assert alloc["time_s"].sum() == pytest.approx(T, abs=1e-9)
    for k in a:  # the sampling (0.05 s) bounds how far the hull's optimum can sit
        assert alloc.loc[k, "time_s"] == pytest.approx(exact[k], abs=0.1)
    # equal marginal energy per second, to the slope change over one 0.05 s sample
    lam = alloc.attrs["multiplier_J_per_s"]
    np.testing.assert_allclose(alloc["marginal_J_per_s"], lam, rtol=2e-3)
    assert lam == pytest.approx(-a["r1"] / exact["r1"] ** 2, rel=2e-3)
    # against a uniform +20 % of each run's shortest time: same trip time, less energy
    cmp = V.slack_comparison(fronts, t0, 0.2)
    assert cmp.loc["total", "uniform_time_s"] == pytest.approx(T)
    assert cmp.loc["total", "allocated_time_s"] == pytest.approx(T)
    uniform_exact = sum(2e6 + a[k] / (1.2 * t0[k]) for k in a)
    optimum_exact = sum(2e6 + a[k] / exact[k] for k in a)
    assert cmp.loc["total", "uniform_energy_J"] == pytest.approx(uniform_exact, rel=1e-6)
    assert cmp.loc["total", "allocated_energy_J"] == pytest.approx(optimum_exact, rel=1e-6)
    assert cmp.attrs["saving_J"] == pytest.approx(uniform_exact - optimum_exact, rel=1e-3)
    assert cmp.attrs["saving_J"] > 0


def test_slack_on_fronts_with_ends_and_a_rising_part():
    """A run whose front ends (it cannot run slower) gets its whole range, and slack goes to a
    segment that costs energy (a rising front) only once every saving one is full."""
    fronts = {"short": ([50.0, 60.0], [5e6, 4e6]),         # saves 1e5 J/s, ends at 60 s
              "long": ([100.0, 110.0, 130.0], [8e6, 7.5e6, 7.6e6])}  # saves 5e4 J/s, then rises
    alloc = V.allocate_slack(fronts, 165.0)
    assert alloc.loc["short", "time_s"] == 60.0 and alloc.loc["long", "time_s"] == 105.0
    alloc = V.allocate_slack(fronts, 180.0)   # 10 s into the rising segment
    assert alloc.loc["long", "time_s"] == 120.0
    assert alloc.attrs["multiplier_J_per_s"] == pytest.approx(5e3)
    assert alloc.loc["long", "energy_J"] == pytest.approx(7.55e6)


def test_slack_refuses_what_no_front_can_give():
    fronts = {"r": ([50.0, 60.0], [5e6, 4e6])}
    with pytest.raises(ValueError, match=r"total_time_s=70.0 s must lie within the fronts' "
                                         r"range \[50, 60\] s"):
        V.allocate_slack(fronts, 70.0)
    with pytest.raises(ValueError, match=r"front 'r': running times must increase"):
        V.allocate_slack({"r": ([60.0, 50.0], [4e6, 5e6])}, 55.0)
    with pytest.raises(ValueError, match=r"run 'r': 66 s \(\+10 %\) lies outside its front"):
        V.uniform_slack(fronts, {"r": 60.0}, 0.1)
    with pytest.raises(ValueError, match=r"base_times_s has no time for run 'r'"):
        V.uniform_slack(fronts, {}, 0.1)
    with pytest.raises(ValueError, match=r"fraction must be >= 0"):
        V.uniform_slack(fronts, {"r": 50.0}, -0.1)
