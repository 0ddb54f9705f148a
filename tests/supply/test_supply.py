"""The electrical supply (aalrt.supply): timetables, the DC load flow, the exchange model,
storage and inverters, the optimised timetable, scans through an executor, bad input.

Unit tests use synthetic lines and power profiles (seconds in total); the full AALRT day is in
benchmarks/supply.py.
"""

from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest
from scipy.optimize import brentq

from aalrt import supply as S
from aalrt.supply.schedule_opt import optimise_timetable
from aalrt.supply.service import headway_scan, service_day, storage_curve

P = 300e3  # W, a train's regenerative peak order of magnitude


def _net(positions=(0.0, 2000.0), length=2000.0, **kw):
    subs = tuple(S.Substation(f"SS{i}", x) for i, x in enumerate(positions))
    return S.Network(subs, length, **kw)


def _profiles(aux=0.0):
    """Three stations 1 km apart; each run: 20 s traction at P, 20 s cruise, 20 s braking."""
    runs = {d: [S.RunTrace.synthetic(f"{d}{k}", [P, 20e3, -P], [20, 20, 20], 1000.0)
                for k in range(2)] for d in ("forward", "reverse")}
    return S.LineProfiles.synthetic(["A", "B", "C"], [0, 1000, 2000], runs["forward"],
                                    runs["reverse"], aux)


# ----------------------------------------------------------------------- load flow physics
def test_energy_balance_holds_at_every_step():
    """substation + injected + discharged = drawn + losses + charged + returned, to round-off."""
    rng = np.random.default_rng(1)
    T, n = 300, 6
    p = rng.uniform(-P, 1.5 * P, (T, n))
    x = rng.uniform(0, 2000, (T, n))
    net = _net((0.0, 1000.0, 2000.0)).with_storage(0.2e6, at=["SS1"], power_W=200e3)
    net = net.reversible(at=["SS2"])
    lf = S.load_flow(S.TrainPowers.from_arrays(p, x), net)
    assert lf.converged.all()
    scale = np.abs(p).sum(1)
    np.testing.assert_array_less(np.abs(lf.balance_W()), 1e-6 * scale)
    # a blocking diode leaks G_OFF (1 uS): at most 1e-6 S x 75 V x 900 V = 0.07 W backwards
    assert lf.inverter_W.min() >= -1e-6 and lf.substation_W.min() >= -0.1
    # the ledger's parts add up: offered = injected + wasted; injected = trains + store + grid
    led = lf.ledger()
    assert led["regen_offered_J"] == pytest.approx(led["regen_injected_J"] + led["regen_wasted_J"])
    assert led["regen_stored_J"] > 0 and led["regen_returned_J"] > 0


def test_one_train_alone_absorbs_nothing():
    """Diode substations cannot take regeneration: it is all curtailed, the pantograph at U_max1."""
    tp = S.TrainPowers.from_arrays(np.full((5, 1), -P), np.full((5, 1), 700.0))
    lf = S.load_flow(tp, _net())
    led = lf.ledger()
    assert led["regen_injected_J"] < 1e-6 * led["regen_offered_J"]  # only the diodes' leakage
    assert led["regen_wasted_J"] == pytest.approx(led["regen_offered_J"], rel=1e-6)
    np.testing.assert_allclose(lf.train_voltage, 900.0, atol=1e-6)
    assert led["receptivity"] < 1e-6


def test_two_trains_at_one_point_exchange_without_loss():
    p = np.array([[-P, P]])
    tp = S.TrainPowers.from_arrays(p, np.array([[700.0, 700.0]]))
    lf = S.load_flow(tp, _net())
    led = lf.ledger()
    assert led["regen_injected_J"] == pytest.approx(P, rel=1e-6)
    assert lf.substation_W.sum() < 1e-6 * P and lf.loss_W.sum() < 1e-6 * P
    # the substations see no current, so every node sits at the no-load voltage
    np.testing.assert_allclose(lf.train_voltage, 825.0, atol=1e-3)


def test_loss_between_two_trains_is_i2r_by_hand():
    """Train A (regenerating q) at the end of a 1.5 km line, train B (drawing p) at the only
    substation. All of A's current flows to B: loss = I^2 R, I = q / V_A, V_A - V_B = I R;
    V_B from the substation's balance (E - V_B) / R_s = p / V_B - I, solved here by brentq."""
    q, p, L = 250e3, 400e3, 1500.0
    net = S.Network((S.Substation("SS", 0.0, 825.0, 0.02),), L, 0.03, 0.01)
    R = 0.04e-3 * L
    tp = S.TrainPowers.from_arrays(np.array([[-q, p]]), np.array([[L, 0.0]]))
    lf = S.load_flow(tp, net, tol=1e-9)

    def v_a(vb):
        return 0.5 * (vb + np.sqrt(vb**2 + 4 * q * R))

    vb = brentq(lambda vb: (825.0 - vb) / 0.02 - (p / vb - q / v_a(vb)), 600, 825)
    current = q / v_a(vb)
    # rtol 1e-7: B and the substation are two nodes joined by R_MIN = 1e-7 ohm (~5e-5 V drop)
    np.testing.assert_allclose(lf.train_voltage[0], [v_a(vb), vb], rtol=1e-7)
    np.testing.assert_allclose(lf.loss_W[0], current**2 * R, rtol=1e-6)
    assert lf.substation_W[0, 0] == pytest.approx(vb * (825 - vb) / 0.02, rel=1e-6)


def test_lossless_line_agrees_with_exchange_model():
    """Zero conductor resistance: the whole line one node, so the load flow uses
    min(offered, demand) at each step, as the exchange model over the whole line with eta = 1."""
    rng = np.random.default_rng(7)
    T, n = 400, 5
    p = rng.uniform(-P, P, (T, n))
    x = rng.uniform(0, 2000, (T, n))
    tp = S.TrainPowers.from_arrays(p, x)
    net = _net((0.0, 1000.0, 2000.0)).lossless()
    lf = S.load_flow(tp, net).ledger()
    ex = S.energy_exchange(tp, net, efficiency=1.0, sections="line")
    assert ex["regen_injected_J"] < ex["regen_offered_J"]  # some steps have a surplus
    for key in ("regen_injected_J", "substation_J", "regen_wasted_J"):
        assert lf[key] == pytest.approx(ex[key], rel=1e-6), key
    # with resistance, the load flow loses energy in the line and takes less than all
    lossy = S.load_flow(tp, _net((0.0, 1000.0, 2000.0))).ledger()
    assert lossy["line_loss_J"] > 0 and lossy["substation_J"] > lf["substation_J"]


def test_banded_and_sparse_solvers_agree():
    rng = np.random.default_rng(3)
    tp = S.TrainPowers.from_arrays(rng.uniform(-P, P, (50, 4)), rng.uniform(0, 2000, (50, 4)))
    a = S.load_flow(tp, _net(), method="banded")
    b = S.load_flow(tp, _net(), method="sparse")
    np.testing.assert_allclose(a.train_voltage, b.train_voltage, rtol=1e-9)


def test_low_voltage_is_flagged_and_traction_limited():
    """A heavy train far from the only substation falls below 500 V: flagged, and it draws
    p (V / 500 V)^2, a constant resistance, instead of p (no constant-power solution exists:
    2 MW through 10 ohm from 825 V is beyond the line's maximum power transfer E^2 / 4R)."""
    net = S.Network((S.Substation("SS", 0.0),), 10000.0, 0.5, 0.5)
    tp = S.TrainPowers.from_arrays(np.array([[2e6]]), np.array([[10000.0]]))
    lf = S.load_flow(tp, net)
    assert lf.low_voltage.all()
    led = lf.ledger()
    assert led["shortfall_J"] > 0 and led["low_voltage_s"] == 1.0
    v = lf.train_voltage[0, 0]
    assert lf.train_power_W[0, 0] == pytest.approx(2e6 * (v / 500) ** 2, rel=1e-6)
    assert v == pytest.approx(825 * 0.125 / (0.125 + 10.02), rel=1e-6)  # divider, R = 500^2/p


def test_store_takes_a_lone_trains_surplus_within_its_energy():
    E = 1.0e6  # J
    tp = S.TrainPowers.from_arrays(np.full((40, 1), -P), np.full((40, 1), 100.0))
    net = _net().with_storage(E, at=["SS0"], power_W=500e3, round_trip_efficiency=0.81,
                              initial_soc=0.0)
    lf = S.load_flow(tp, net)
    e = lf.store_energy_J[:, 0]
    assert e.min() >= -1e-6 and e.max() <= E * (1 + 1e-6)  # to the load flow's tolerance
    assert e[-1] == pytest.approx(E)  # filled up, then the surplus is curtailed again
    led = lf.ledger()
    assert led["regen_stored_J"] == pytest.approx(E / 0.9, rel=1e-3)  # sqrt(0.81) on the way in
    assert led["regen_wasted_J"] > 0
    np.testing.assert_array_less(np.abs(lf.balance_W()), 1e-3)


def test_inverting_substation_returns_a_lone_trains_surplus():
    tp = S.TrainPowers.from_arrays(np.full((3, 1), -P), np.full((3, 1), 100.0))
    lf = S.load_flow(tp, _net().reversible())
    led = lf.ledger()
    assert led["regen_returned_J"] > 0.9 * led["regen_offered_J"]
    assert led["regen_returned_J"] + led["line_loss_J"] == pytest.approx(
        led["regen_injected_J"], rel=1e-6)


# --------------------------------------------------------------------------- timetable
def test_regular_timetable_and_train_powers_conserve_energy():
    prof = _profiles(aux=10e3)
    tt = S.Timetable.regular(prof, headway_s=120, dwell_s=15, span_s=600, offset_s=40)
    assert tt.n_trains == 10
    np.testing.assert_allclose(tt.dwells(), 15.0)
    tp = S.train_powers(tt, dt=1.0)
    trip = 2 * 60 + 15  # two 60 s runs and one dwell
    # each trip: 2 runs x (20 s x P + 20 s x 20 kW) traction, 2 x 20 s x P regeneration
    assert tp.traction_W.sum() == pytest.approx(10 * 2 * (20 * P + 20 * 20e3), rel=1e-12)
    assert tp.regen_W.sum() == pytest.approx(10 * 2 * 20 * P, rel=1e-12)
    assert tp.aux_W.sum() == pytest.approx(10 * 10e3 * trip, rel=1e-12)
    assert tp.position_m.min() >= 0 and tp.position_m.max() <= 2000
    assert tp.power_W.shape[1] <= 4  # trips share slots: at most 2 per direction at once


def test_timetable_csv_round_trip_and_row_errors(tmp_path):
    prof = _profiles()
    ok = tmp_path / "tt.csv"
    ok.write_text("train,station,arrival,departure\n"
                  "T1,A,,0\nT1,B,60,90\nT1,C,150,\n"
                  "T2,C,,00:00:10\nT2,B,00:01:10,100\nT2,A,160,\n")
    tt = S.Timetable.from_csv(ok, prof)
    assert tt.n_trains == 2 and list(tt.table.direction) == ["forward"] * 3 + ["reverse"] * 3
    bad = tmp_path / "bad.csv"
    bad.write_text("train,station,arrival,departure\nT1,A,,0\nT1,B,60,50\nT1,C,150,\n")
    with pytest.raises(ValueError, match=r"row 2 .*departure 50 s is before arrival 60 s"):
        S.Timetable.from_csv(bad, prof)
    fast = tmp_path / "fast.csv"
    fast.write_text("train,station,arrival,departure\nT1,A,,0\nT1,B,30,60\nT1,C,150,\n")
    with pytest.raises(ValueError, match="takes 60.0 s"):
        S.Timetable.from_csv(fast, prof)
    overlap = tmp_path / "overlap.csv"
    overlap.write_text("train,station,arrival,departure\nT1,A,,0\nT1,B,60,120\nT1,C,180,\n"
                       "T2,A,,30\nT2,B,90,150\nT2,C,210,\n")
    with pytest.raises(ValueError, match="overlapping trains on one track"):
        S.Timetable.from_csv(overlap, prof)
    order = tmp_path / "order.csv"
    order.write_text("train,station,arrival,departure\nT1,A,,0\nT1,C,60,\n")
    with pytest.raises(ValueError, match="row 3: station 'C' does not follow 'A'"):
        S.Timetable.from_csv(order, prof)


# ---------------------------------------------------------------------- optimised timetable
def test_optimised_timetable_respects_bounds_and_never_uses_less():
    prof = _profiles(aux=5e3)
    net = _net()
    bounds = dict(dwell_bounds_s=(10.0, 40.0), trip_change_s=(-10.0, 20.0),
                  offset_bounds_s=(0.0, 110.0))
    res = optimise_timetable(prof, net, headway_s=120, dwell_s=20, offset_s=60, step_s=5,
                             span_s=600, time_limit_s=20, **bounds)
    assert res.proxy_optimised_J >= res.proxy_regular_J - 1e-6
    assert res.proxy_optimised_J > res.proxy_regular_J  # this pattern has room to improve
    for d in ("forward", "reverse"):
        dw = res.dwells_s[d]
        assert np.all(dw >= 10 - 1e-9) and np.all(dw <= 40 + 1e-9)
        change = res.shifts_s[d][-1] - res.shifts_s[d][0]
        assert -10 - 1e-9 <= change <= 20 + 1e-9
    assert 0 <= res.offset_s <= 110
    opt = S.train_powers(res.optimised)
    reg = S.train_powers(res.regular)
    used = [S.energy_exchange(tp, net, 0.9, "line")["regen_absorbed_by_trains_J"]
            for tp in (reg, opt)]
    assert used[1] >= used[0]
    assert set(res.table().columns) >= {"regular_dwell_s", "optimised_dwell_s"}


# ------------------------------------------------------------------------ scans, executors
def test_headway_scan_through_an_executor_matches_serial():
    prof, net = _profiles(aux=5e3), _net()
    opts = dict(span_s=900, dwell_s=20)
    serial = headway_scan(prof, net, [90, 300], **opts)
    with ThreadPoolExecutor(2) as ex:
        pooled = headway_scan(prof, net, [90, 300], executor=ex, **opts)
    np.testing.assert_allclose(pooled.receptivity, serial.receptivity)
    # denser service: more trains draw while others brake
    assert serial.receptivity.iloc[0] > serial.receptivity.iloc[1]


def test_headway_scan_on_a_dask_local_cluster():
    distributed = pytest.importorskip("dask.distributed")
    prof, net = _profiles(aux=5e3), _net()
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                                  dashboard_address=None) as cluster, \
            distributed.Client(cluster) as client:
        df = headway_scan(prof, net, [90, 300], executor=client.get_executor(), span_s=900,
                          dwell_s=20)
    ref = service_day(prof, net, 90, span_s=900, dwell_s=20)
    assert df.receptivity.iloc[0] == pytest.approx(ref["receptivity"])


def test_storage_curve_absorbs_more_with_a_bigger_store():
    prof, net = _profiles(aux=5e3), _net()
    df = storage_curve(prof, net, [0.0, 0.5e6, 2e6], headway_s=300, span_s=900, dwell_s=20)
    inj = df.regen_injected_kWh.to_numpy()
    assert inj[0] < inj[1] <= inj[2] + 1e-9


# ----------------------------------------------------------------------------- bad input
@pytest.mark.parametrize("make, match", [
    (lambda: _net((0.0, 2500.0)), r"'SS1' at 2500 m lies outside the line \[0, 2000\] m"),
    (lambda: _net(catenary_ohm_per_km=-0.1), r"catenary_ohm_per_km must be finite and >= 0"),
    (lambda: S.Substation("X", 0.0, internal_resistance=-0.01), r"internal_resistance .*-0.01"),
    (lambda: _net().with_storage(1e6, round_trip_efficiency=1.2),
     r"round_trip_efficiency must lie in \(0, 1\], got 1.2"),
    (lambda: _net().with_storage(1e6, at=["nowhere"]), r"unknown substation 'nowhere'"),
    (lambda: S.Timetable.regular(_profiles(), headway_s=0), r"headway_s must be > 0, got 0"),
    (lambda: headway_scan(_profiles(), _net(), [0.0]), r"every headway must be > 0 s, got 0.0"),
    (lambda: S.Network.aalrt(1000.0), r"outside the line \[0, 1000\] m"),
])
def test_bad_input_names_the_value(make, match):
    with pytest.raises(ValueError, match=match):
        make()


def test_trains_off_the_line_are_rejected():
    tp = S.TrainPowers.from_arrays(np.array([[P]]), np.array([[2500.0]]))
    with pytest.raises(ValueError, match=r"\[0, 2000\] m, got 2500.0"):
        S.load_flow(tp, _net())
