"""The discrete braking model: bounds, the two accountings and the energy ledger."""

import dataclasses

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose

import aalrt
from aalrt.braking import LEDGER_COLUMNS

VEH = aalrt.Vehicle.aalrt(regen_model="thesis")  # these tests pin the thesis's model


def test_speed_grid_eq_2_45_and_default_v0():
    p = aalrt.BrakingProblem(VEH, 0.0, n_steps=10)
    assert_allclose(p.speeds, np.linspace(70 / 3.6, 0, 11))
    up = aalrt.BrakingProblem(VEH, 2.767)
    assert up.v0 == pytest.approx(aalrt.balancing_speed(2.767, VEH))


def test_coasting_bounds_physical_and_thesis():
    down = aalrt.BrakingProblem(VEH, -2.767)
    assert np.all(down.a_lower == down.min_decel)  # gravity accelerates: no coasting bound
    down_t = aalrt.BrakingProblem(VEH, -2.767, coasting="thesis")
    assert_allclose(down_t.a_lower, np.abs(down_t.resistance) / VEH.mass_kg)  # eq. 2.54
    up = aalrt.BrakingProblem(VEH, 2.767)
    assert_allclose(up.a_lower, up.resistance / VEH.mass_kg)


def test_jerk_bounds_are_two_sided():
    p = aalrt.BrakingProblem(VEH, 0.0, n_steps=400)
    k, a_prev = 50, 1.0
    lo, hi = p.jerk_bounds(k, a_prev)
    c = p.jerk_limit * p.dv[k]
    assert lo > 0.8 and hi == 1.0  # a drop from 1.0 is limited too
    assert_allclose(abs(lo - a_prev) * lo / p.dv[k], p.jerk_limit)  # |da|/dt = J at the bound
    assert lo == pytest.approx(0.5 * (a_prev + np.sqrt(a_prev**2 - 4 * c)))
    assert p.jerk_bounds(k, 0.3)[1] == pytest.approx(0.5 * (0.3 + np.sqrt(0.09 + 4 * c)))
    free = aalrt.BrakingProblem(VEH, 0.0, jerk_limit=None)
    assert free.jerk_bounds(3, 0.1) == (free.a_lower[3], 1.0)


def test_accountings_differ_as_documented():
    v = 15.0  # power-limited: F_max = 24.3 kN
    up_fb = aalrt.BrakingProblem(VEH, 2.767, v0=v, n_steps=1)
    up_th = aalrt.BrakingProblem(VEH, 2.767, v0=v, n_steps=1, accounting="thesis")
    a = np.array([1.0])
    r, fmax = up_fb.resistance[0], up_fb.f_max[0]
    assert up_th.electric_force(a)[0] == pytest.approx(max(fmax - r, 0))
    assert up_fb.electric_force(a)[0] == pytest.approx(min(VEH.mass_kg - r, fmax))
    dn_th = aalrt.BrakingProblem(VEH, -2.767, v0=3.0, n_steps=1, accounting="thesis")
    dn_fb = aalrt.BrakingProblem(VEH, -2.767, v0=3.0, n_steps=1)
    assert dn_th.electric_force(np.array([0.5]))[0] == pytest.approx(0.5 * VEH.mass_kg)
    assert dn_fb.electric_force(np.array([0.5]))[0] == pytest.approx(
        0.5 * VEH.mass_kg - dn_fb.resistance[0])


@settings(max_examples=60, deadline=None)
@given(grad=st.floats(-5, 5), load=st.floats(0, 19020), n=st.integers(1, 60),
       accounting=st.sampled_from(["thesis", "force-balance"]),
       u=st.lists(st.floats(0, 1), min_size=60, max_size=60))
def test_ledger_balances_for_random_profiles(grad, load, n, accounting, u):
    p = aalrt.BrakingProblem(VEH.with_load(load), grad, n_steps=n, accounting=accounting)
    a = p.a_lower + (p.a_upper - p.a_lower) * np.array(u[:n])
    df = p.profile(a)
    scale = df["ke_released_J"].abs().max()
    rhs = df[["grade_work_J", "running_work_J", "electric_work_J", "friction_work_J"]].sum(axis=1)
    assert_allclose(df["ke_released_J"], rhs, rtol=1e-10, atol=1e-9 * scale)
    assert_allclose(df["electric_work_J"], df["regen_energy_J"] + df["conversion_loss_J"],
                    rtol=1e-12, atol=1e-9 * scale)
    assert_allclose(df["ke_released_J"], 0.5 * p.mass_ef * (df.v_start**2 - df.v_end**2))
    assert np.all(df["friction_force"] >= -1e-6)  # the electric brake never over-supplies
    assert np.all(df["regen_force"] <= np.minimum(p.f_max, p.f_br) + 1e-6)
    assert p.energy(a) == pytest.approx(df["regen_energy_J"].sum())


def test_result_totals():
    p = aalrt.BrakingProblem(VEH, 0.491)
    r = aalrt.solve(p, "cbr")
    assert r.time_s == pytest.approx(p.v0 / 1.0)
    assert r.distance_m == pytest.approx(p.v0**2 / 2)
    assert r.avg_power_W == pytest.approx(r.energy_J / r.time_s)
    assert r.energy_pct_of_ke == pytest.approx(100 * r.energy_J / p.kinetic_energy_J)
    assert set(LEDGER_COLUMNS) <= set(r.profile.columns)
    assert r.ledger()["ke_released_J"] == pytest.approx(p.kinetic_energy_J)
    assert r.history is None and r.method == "cbr"


def test_infeasible_climb_names_step_and_bounds():
    with pytest.raises(aalrt.InfeasibleBrakingError,
                       match=r"step 1 of 100 \(.* m/s\): coasting alone decelerates at 1\.3"):
        aalrt.BrakingProblem(VEH, 8.0)


@pytest.mark.parametrize("kwargs, match", [
    (dict(accounting="energy"), "accounting must be one of"),
    (dict(n_steps=0), "n_steps"),
    (dict(v0=-3.0), "v0"),
    (dict(jerk_limit=-1.0), "jerk_limit"),
    (dict(coasting="abs"), "coasting"),
    (dict(max_distance_m=np.nan), "max_distance_m"),
])
def test_bad_arguments(kwargs, match):
    with pytest.raises(ValueError, match=match):
        aalrt.BrakingProblem(VEH, 0.0, **kwargs)


def test_from_segment_uses_length_and_gradient():
    seg = aalrt.Line.aalrt().segment("Leghar", "Meskel square-1")
    p = aalrt.BrakingProblem.from_segment(VEH, seg)
    assert p.max_distance_m == 850 and p.gradient_deg == -2.767


# ------------------------------------------------- brake capacity (friction_force_N)
# A train without a friction brake whose electric brake is power-limited to 200 kW: at
# 70 km/h it gives 200e3 / 19.44 = 10.3 kN, far below M a_max = 59 kN.
WEAK = aalrt.Vehicle.aalrt(regen_model="constant", regen_power_W=200e3, friction_force_N=0.0)


def test_no_friction_brake_caps_each_step_at_the_electric_brake():
    from aalrt.physics.traction import max_regen_force

    p = aalrt.BrakingProblem(WEAK, 0.0, v0=70 / 3.6, n_steps=40)
    f_e = np.minimum(max_regen_force(p.v_mean, 0.0, WEAK), WEAK.effective_mass_kg * 1.0)
    cap = np.minimum(1.0, (f_e + p.resistance) / WEAK.effective_mass_kg)  # independent
    assert_allclose(p.a_upper, cap, rtol=1e-12)
    assert p.a_upper[0] < 0.25 and p.a_upper[-1] == 1.0  # weak at speed, full rate slow
    r = aalrt.solve(p, "dp")
    prof = r.profile
    assert r.feasible
    # every newton of braking is electric: no friction force anywhere
    assert prof.friction_force.abs().max() < 1e-6 * WEAK.effective_mass_kg
    shortest = float(p.distance(p.a_upper).sum())
    assert shortest > 2 * (70 / 3.6) ** 2 / 2  # more than twice the full-rate 189 m
    # 300 m: enough at the full rate with friction, not with the electric brake alone
    free = dataclasses.replace(WEAK, friction_force_N=None)
    assert aalrt.solve(aalrt.BrakingProblem(free, 0.0, v0=70 / 3.6, n_steps=40,
                                            max_distance_m=300), "dp").feasible
    with pytest.raises(aalrt.InfeasibleBrakingError, match=r"max_distance_m=300 m is shorter "
                                                           r"than the shortest braking"):
        aalrt.solve(aalrt.BrakingProblem(WEAK, 0.0, v0=70 / 3.6, n_steps=40,
                                         max_distance_m=300), "dp")


def test_unlimited_or_large_friction_brake_changes_nothing():
    free = aalrt.BrakingProblem(dataclasses.replace(WEAK, friction_force_N=None), 0.0)
    big = aalrt.BrakingProblem(dataclasses.replace(WEAK, friction_force_N=1e6), 0.0)
    assert free.brake_capacity is None and np.all(free.a_upper == free.decel_limit)
    assert np.all(big.a_upper == big.decel_limit)
    aalrt_p = aalrt.BrakingProblem(aalrt.Vehicle.aalrt(), 0.0)
    assert aalrt_p.brake_capacity is None  # the AALRT vehicle has no such cap


def test_a_descent_the_brakes_cannot_stop_on_is_named():
    weak = dataclasses.replace(WEAK, regen_force_N=5e3)
    with pytest.raises(aalrt.InfeasibleBrakingError,
                       match=r"step 1 of 20 \(19\.444 -> 18\.472 m/s\): the brakes give at "
                             r"most \d+ N \(electric \d+ N \+ friction_force_N 0 N\).*"
                             r"cannot stop here"):
        aalrt.BrakingProblem(weak, -2.767, v0=70 / 3.6, n_steps=20)


def test_cbr_beyond_the_brakes_lists_each_step_it_breaks():
    p = aalrt.BrakingProblem(WEAK, 0.0, v0=70 / 3.6, n_steps=20)
    r = aalrt.solve(p, "cbr")  # the thesis's CBR: a_max in every step, as asked
    assert not r.feasible
    over = int(np.sum(p.a_upper < 1.0))
    assert 0 < over < 20 and len(r.violations) == over
    assert r.violations[0].startswith("step 1 (19.44 -> 18.47 m/s): decel 1.0000 > ")
    assert "what the brakes give (electric limit + friction_force_N 0 N = " in r.violations[0]
