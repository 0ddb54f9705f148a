"""Station-to-station runs: ledger, timing, short runs, and the trade-off helpers."""

import dataclasses

import numpy as np
import pytest

import aalrt
from aalrt.analysis.tradeoff import annual_estimate, front_energy_at, pareto_front
from aalrt.driving.run import acceleration_phase, simulate_run

VEH = aalrt.Vehicle.aalrt(regen_model="thesis")  # these tests pin the thesis's model
LINE = aalrt.Line.aalrt()


@pytest.mark.parametrize("pair", [("Ayat-2", "Ayat-1"), ("Meskel square-1", "Leghar"),
                                  ("Leghar", "Meskel square-1"),
                                  ("Saint Michael Church", "Civil service college")])
@pytest.mark.parametrize("braking", ["cbr", "dp"])
def test_run_ledger_balances_and_covers_the_segment(pair, braking):
    seg = LINE.segment(*pair)
    r = simulate_run(VEH, seg, braking)
    led = r.ledger()
    assert led.traction_work_J == pytest.approx(led.drop("traction_work_J").sum(), rel=1e-9)
    assert r.distance_m == pytest.approx(seg.length_m, abs=1e-6)
    assert r.traction_energy_J == pytest.approx(r.traction_work_J / 0.7)
    assert r.net_energy_J == pytest.approx(r.traction_energy_J - r.regen_energy_J)
    assert r.time_s > seg.length_m / VEH.line_speed
    prof = r.profile
    assert prof.s.is_monotonic_increasing and prof.v.iloc[-1] == pytest.approx(0, abs=1e-9)


def test_run_time_decreases_as_line_speed_rises():
    seg = LINE.segment("Ayat-2", "Ayat-1")
    times = [simulate_run(dataclasses.replace(VEH, line_speed=v / 3.6), seg).time_s
             for v in (40, 50, 60, 70, 80)]
    assert np.all(np.diff(times) < 0)


def test_short_run_reaches_the_highest_speed_that_fits():
    seg = dataclasses.replace(LINE.segment("Ayat-2", "Ayat-1"), length_m=150.0)
    r = simulate_run(VEH, seg, "cbr")
    assert r.v_peak < VEH.line_speed
    # no cruise beyond the 2 % margin kept for the jerk-limited brake onset
    assert r.cruise_m == pytest.approx(0.02 * r.braking.distance_m, rel=1e-3)
    assert r.distance_m == pytest.approx(150.0, abs=1e-6)


def test_climb_cruises_below_its_balancing_speed():
    seg = LINE.segment("Meskel square-1", "Leghar")
    r = simulate_run(VEH, seg)
    assert r.v_peak < aalrt.balancing_speed(seg.gradient_deg, VEH)
    acc = acceleration_phase(VEH, seg.gradient_deg, r.v_peak)
    assert acc.accel.max() <= 1.0 + 1e-12  # the assumed acceleration limit


def test_optimal_braking_saves_net_energy_but_costs_time():
    seg = LINE.segment("Ayat-2", "Ayat-1")
    cbr, dp = simulate_run(VEH, seg, "cbr"), simulate_run(VEH, seg, "dp")
    assert dp.regen_energy_J > cbr.regen_energy_J
    assert dp.net_energy_J < cbr.net_energy_J
    assert dp.time_s > cbr.time_s


@pytest.mark.parametrize("pair", list(aalrt.thesis_results().query("table < 4.4")[
    ["from_station", "to_station"]].itertuples(index=False, name=None)))
def test_pareto_front_monotone_with_cbr_and_optimum_on_or_under(pair):
    p = aalrt.thesis_problem(*pair, accounting="force-balance", jerk_limit=None)
    front = pareto_front(p, n_points=10)
    assert len(front) >= 2  # on the steep climb the optimum is almost CBR itself
    assert np.all(np.diff(front.time_s) > 0) and np.all(np.diff(front.energy_MJ) > 0)
    opt, cbr = aalrt.solve(p, "dp"), aalrt.solve(p, "cbr")
    assert front.energy_MJ.iloc[-1] == pytest.approx(opt.energy_J / 1e6, rel=1e-12)
    assert cbr.energy_J / 1e6 <= front_energy_at(front, cbr.time_s) + 1e-9
    assert front.time_s.iloc[0] == pytest.approx(cbr.time_s, rel=0.02)  # fastest ~ full rate


def test_annual_estimate_arithmetic_and_labels():
    import pandas as pd
    tot = pd.DataFrame(dict(direction=["forward"], braking=["dp"], net_saving_MJ=[3.6],
                            extra_time_s=[30.0]))
    est = annual_estimate(tot, trips_per_day=10, tariff_per_kWh=0.1, days_per_year=100)
    assert est.saving_MWh_per_year.iloc[0] == pytest.approx(1.0)
    assert est.saving_USD_per_year.iloc[0] == pytest.approx(100.0)
    assert "all regenerated energy used" in est.assumptions.iloc[0]


def test_sensitivity_tornado_and_monte_carlo():
    from concurrent.futures import ThreadPoolExecutor

    from aalrt.analysis import sensitivity
    nominal = sensitivity.evaluate()  # physical blending, whole runs, vs jerk-feasible CBR
    assert nominal["regen_model"] == "physical" and 20 < nominal["saving_pct"] < 35
    thesis = sensitivity.evaluate(regen_model="thesis")
    assert 0 < thesis["saving_pct"] < 5  # the thesis's model: a few per cent
    lo_alpha = sensitivity.evaluate({"regen_alpha@thesis": 0.5})
    assert lo_alpha["regen_model"] == "thesis"
    assert lo_alpha["saving_pct"] > thesis["saving_pct"]  # gentler optimum, larger gap
    with ThreadPoolExecutor(2) as ex:
        mc = sensitivity.monte_carlo(4, seed=1, executor=ex)
    assert len(mc) == 4 and mc.saving_pct.gt(0).all() and set(mc.regen_model) == {"physical"}
    with pytest.raises(ValueError, match="unknown parameter"):
        sensitivity.evaluate({"mass": 1.0})


# ------------------------------------------------- vehicle limits the simulator honours
NO_FRICTION = aalrt.Vehicle.aalrt(regen_model="constant", regen_power_W=200e3,
                                  friction_force_N=0.0)


def test_simulate_run_accelerates_at_the_vehicles_own_limit():
    seg = LINE.segment("Ayat-2", "Ayat-1")
    slow = simulate_run(dataclasses.replace(VEH, accel_limit=0.5), seg, "cbr")
    assert slow.accel.accel.max() == pytest.approx(0.5, rel=1e-9)
    base = simulate_run(VEH, seg, "cbr")
    assert base.accel.accel.max() == pytest.approx(VEH.accel_limit, rel=1e-9)
    assert slow.time_s > base.time_s
    assert simulate_run(VEH, seg, "cbr", accel_limit=0.5).time_s == slow.time_s  # explicit


@pytest.mark.parametrize("braking", ["cbr", "cbr-ramp", "dp"])
def test_a_train_without_friction_brake_brakes_earlier_with_the_electric_brake(braking):
    """friction_force_N = 0: no newton of friction braking anywhere; CBR brakes at the
    electric brake's capacity where its rate is more, the run still ends at the stop."""
    seg = LINE.segment("Ayat-2", "Ayat-1")
    r = simulate_run(NO_FRICTION, seg, braking, n_steps=40)
    b = r.braking
    assert b.feasible, b.violations
    assert b.profile.friction_force.abs().max() < 1e-6 * NO_FRICTION.effective_mass_kg
    assert np.all(b.decel <= b.problem.a_upper * (1 + 1e-12))
    assert r.distance_m == pytest.approx(seg.length_m, abs=1e-6)
    assert r.ledger().friction_brake_work_J == pytest.approx(0.0, abs=1.0)
    if braking != "dp":  # the DP brakes gently anyway: it regenerates most that way
        free = simulate_run(dataclasses.replace(NO_FRICTION, friction_force_N=None), seg,
                            braking, n_steps=40)
        assert b.distance_m > free.braking.distance_m * 1.2  # much earlier
    if braking == "cbr":
        assert b.options["capacity_steps"] > 0


def test_a_descent_the_brakes_cannot_hold_is_refused_naming_speed_and_forces():
    seg = LINE.segment("Leghar", "Meskel square-1")  # -2.767 deg
    weak = dataclasses.replace(NO_FRICTION, regen_force_N=5e3)
    with pytest.raises(ValueError, match=r"holding .* m/s \(.* km/h\) on -2\.767 deg needs "
                                         r"\d+ N of braking, but the brakes give at most "
                                         r"\d+ N \(electric"):
        simulate_run(weak, seg, "cbr", n_steps=20)


def test_a_run_too_short_for_the_vehicle_is_named_not_a_scipy_error():
    seg = dataclasses.replace(LINE.segment("Ayat-2", "Ayat-1"), length_m=50.0)
    with pytest.raises(ValueError, match=r"the run of 50 m is too short for this vehicle to "
                                         r"reach even 0.5 m/s"):
        simulate_run(dataclasses.replace(VEH, accel_limit=0.002), seg, "cbr")


def test_a_profiled_run_without_friction_brake_uses_none():
    line = aalrt.Line.from_file(aalrt.io.vehicle.data_dir() / "lines" / "example_ttobench.json")
    for seg in line.runs()[:2]:
        r = simulate_run(NO_FRICTION, seg, "cbr-ramp", n_steps=40)
        assert r.accel.friction_force.max() < 1.0 + 1e-6 * NO_FRICTION.effective_mass_kg
        assert r.braking.profile.friction_force.abs().max() < 1e-6 * NO_FRICTION.effective_mass_kg
        assert np.all(r.braking.decel <= r.braking.problem.a_upper * (1 + 1e-12))
        assert r.distance_m == pytest.approx(seg.length_m, abs=1e-6)
