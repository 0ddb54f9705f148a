"""Brake blending and the regeneration models (aalrt.physics.blending), and the baselines built on
them."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import aalrt
from aalrt.braking.solvers import SERVICE_DECEL
from aalrt.driving.run import simulate_run
from aalrt.physics import blending

PHYS = aalrt.Vehicle.aalrt()
THESIS = aalrt.Vehicle.aalrt(regen_model="thesis")
LINE = aalrt.Line.aalrt()


def test_default_model_is_physical_and_thesis_runs_name_theirs():
    assert PHYS.regen_model == "physical"
    assert aalrt.thesis_problem("Ayat-2", "Ayat-1").regen_model == "thesis"
    with pytest.raises(ValueError, match="accounting='thesis' .* regen_model='thesis'"):
        aalrt.BrakingProblem(PHYS, 0.0, accounting="thesis")
    with pytest.raises(ValueError, match="regen_model must be one of"):
        aalrt.Vehicle.aalrt(regen_model="ideal")


def test_chain_efficiency_and_fade_by_hand():
    # 0.85 P - 10 kW: at 364 kW (the power limit at the wheels) 0.85 - 10/364
    np.testing.assert_allclose(blending.chain_efficiency(364e3, PHYS), 0.85 - 10 / 364, rtol=1e-12)
    np.testing.assert_allclose(blending.chain_efficiency([100e3, 5e3, 0.0], PHYS),
                               [0.75, 0.0, 0.0], atol=1e-12)
    # full force above 8 km/h, none below 3 km/h, linear between
    np.testing.assert_allclose(blending.fade_factor(np.array([10, 8, 5.5, 3, 1]) / 3.6, PHYS),
                               [1, 1, 0.5, 0, 0], atol=1e-12)
    f = blending.electric_brake_limit(15.0, 0.0, PHYS)
    np.testing.assert_allclose(f, 0.7 * 520e3 / 15.0, rtol=1e-12)  # eq. 2.43, power-limited
    assert blending.electric_brake_limit(0.5, 0.0, PHYS) == 0.0  # faded out
    assert blending.electric_brake_limit(0.5, 0.0, THESIS) > 0  # the thesis has no fade-out


def test_what_each_model_multiplies():
    f_e, f_b, v, a = 20e3, 50e3, 10.0, 0.8
    eta = np.exp(-0.65 / a)
    assert blending.regen_power(f_e, f_b, v, a, THESIS) == pytest.approx(eta * f_e * v)
    wr = aalrt.Vehicle.aalrt(regen_model="wang_rakha")
    assert blending.regen_power(f_e, f_b, v, a, wr) == pytest.approx(eta * f_b * v)
    const = aalrt.Vehicle.aalrt(regen_model="constant", regen_constant=0.8)
    assert blending.regen_power(f_e, f_b, v, a, const) == pytest.approx(0.8 * f_e * v)
    assert blending.regen_power(f_e, f_b, v, a, PHYS) == pytest.approx(0.85 * f_e * v - 10e3)
    aux, to_line, used = blending.split_regen(np.array([30e3, 100e3]), PHYS, receptivity=0.5)
    np.testing.assert_allclose(aux, [30e3, 40e3])
    np.testing.assert_allclose(to_line, [0.0, 60e3])
    np.testing.assert_allclose(used, [0.0, 30e3])


def test_friction_pathology_under_the_thesis_model():
    """The thesis's eta(a_total) rewards adding friction: the optimum of Ayat-2 -> Ayat-1 (force
    balance) sends 2.70 MJ of its 11.20 MJ into the friction brake (issue 9's numbers)."""
    p = aalrt.BrakingProblem(THESIS, 0.00905)
    led = aalrt.solve(p, "dp").ledger() / 1e6
    assert led.ke_released_J == pytest.approx(11.199, abs=1e-3)
    assert led.friction_work_J == pytest.approx(2.70, abs=0.01)
    assert led.regen_energy_J == pytest.approx(3.297, abs=1e-3)
    # the all-electric profile at the power limit exists and is feasible, yet earns less here
    prof = aalrt.solve(aalrt.BrakingProblem(PHYS, 0.00905), "dp").decel
    all_electric = aalrt.BrakingResult(p, prof, "all-electric")
    assert all_electric.ledger().friction_work_J / 1e6 < 0.05
    assert all_electric.energy_J < led.regen_energy_J * 1e6


def _friction_with_headroom(result, tol=1e-6):
    """Steps where friction brakes although the electric brake is below its limit."""
    p, prof = result.problem, result.profile
    limit = np.minimum(p.f_max, p.f_br)
    return prof[(prof.friction_force > tol * limit.max()) & (prof.regen_force < limit * (1 - tol))]


@pytest.mark.parametrize("grad", [0.00905, 0.491, -0.491, 2.767, -2.767])
def test_physical_optimum_never_brakes_by_friction_with_headroom(grad):
    p = aalrt.BrakingProblem(PHYS, grad)
    res = aalrt.solve(p, "dp", levels=401)
    assert _friction_with_headroom(res).empty
    # friction only where the electric brake fades, where even the gentlest allowed braking
    # needs more than the electric brake's limit (a steep descent at high speed), or less than
    # one deceleration level of the DP's grid (M_ef x level spacing) where the exact
    # saturation deceleration falls between two levels
    resolution = p.mass_ef * float(np.max(p.a_upper - p.a_lower)) / 400
    unavoidable = p.mass_ef * p.a_lower - p.resistance > p.f_max
    prof = res.profile
    fric = prof[(prof.friction_force > resolution * (1 + 1e-9)) & ~unavoidable]
    assert (fric.v_start <= PHYS.regen_fade_speeds[0] + 1e-9).all()


@settings(max_examples=25, deadline=None)
@given(grad=st.floats(-2.8, 2.8), load=st.floats(0, 19020), jerk=st.sampled_from([None, 2.0]))
def test_physical_dp_never_buys_efficiency_with_friction(grad, load, jerk):
    p = aalrt.BrakingProblem(PHYS.with_load(load), grad, n_steps=40, jerk_limit=jerk)
    assert _friction_with_headroom(aalrt.solve(p, "dp", levels=101)).empty


def test_physical_optimum_holds_the_electric_power_limit():
    """Level track: the optimum brakes at the electric brake's power limit (0.85 x 364 kW -
    10 kW = 299.4 kW to the DC link) wherever that is below the deceleration limit."""
    res = aalrt.solve(aalrt.BrakingProblem(PHYS, 0.0, n_steps=200), "dp", levels=801)
    fast = res.profile[(res.profile.v_start > 8) & (res.profile.v_start < 18)]
    np.testing.assert_allclose(fast.regen_power, 0.85 * 364e3 - 10e3, rtol=5e-3)
    assert (fast.decel < 0.9).all() and res.max_decel <= 1.0 + 1e-12


@pytest.mark.parametrize("model", ["physical", "thesis", "wang_rakha", "constant"])
def test_ledger_balances_under_every_model(model):
    veh = aalrt.Vehicle.aalrt(regen_model=model)
    for grad in (0.00905, 2.767, -2.247):
        res = aalrt.solve(aalrt.BrakingProblem(veh, grad), "dp")
        led = res.ledger()
        mech = led[["grade_work_J", "running_work_J", "electric_work_J", "friction_work_J"]].sum()
        assert led.ke_released_J == pytest.approx(mech, rel=1e-12)
        assert led.electric_work_J == pytest.approx(led.regen_energy_J + led.conversion_loss_J,
                                                    rel=1e-12)
        assert (res.profile.friction_force >= -1e-6).all()
        assert (res.profile.efficiency.between(0, 1)).all()


def test_jerk_feasible_cbr_baselines():
    p = aalrt.BrakingProblem(PHYS, 0.00905)
    thesis_cbr = aalrt.solve(p, "cbr")
    assert not thesis_cbr.feasible and thesis_cbr.max_jerk > 4.0  # instant onset: ~5 m/s^3
    for decel in (None, SERVICE_DECEL):
        ramp = aalrt.solve(p, "cbr-ramp", decel=decel)
        assert ramp.feasible, ramp.violations
        assert ramp.max_jerk <= p.jerk_limit * (1 + 1e-9)
        assert ramp.method == "cbr-ramp"
        target = p.decel_limit if decel is None else decel
        assert ramp.decel[0] < target and np.all(np.diff(ramp.decel) >= -1e-12)
        np.testing.assert_allclose(ramp.decel[-50:], target)
    with pytest.raises(ValueError, match="decel must be a finite"):
        aalrt.solve(p, "cbr-ramp", decel=float("nan"))


def test_gain_over_the_baselines_under_the_physical_model():
    """Ayat-2 -> Ayat-1, braking from 70 km/h on level track: the optimum regenerates 8.80 MJ
    against 4.87 MJ for jerk-feasible CBR at 1.0 m/s^2 and 6.33 MJ at the 0.7 m/s^2 service rate."""
    p = aalrt.BrakingProblem.from_segment(PHYS, LINE.segment("Ayat-2", "Ayat-1"))
    dp = aalrt.solve(p, "dp").energy_J / 1e6
    assert dp == pytest.approx(8.799, abs=2e-3)
    assert aalrt.solve(p, "cbr-ramp").energy_J / 1e6 == pytest.approx(4.868, abs=2e-3)
    assert aalrt.solve(p, "cbr-ramp", decel=SERVICE_DECEL).energy_J / 1e6 == pytest.approx(
        6.331, abs=2e-3)


def test_holding_brake_regenerates_under_physical_not_under_thesis():
    seg = LINE.segment("Legehar", "Meskel square-1")  # -2.767 deg
    phys, thesis = simulate_run(PHYS, seg, "cbr"), simulate_run(THESIS, seg, "cbr")
    assert thesis.holding_regen_J == 0.0
    f_hold = -float(aalrt.running_resistance(phys.v_peak, PHYS)
                    + aalrt.grade_resistance(seg.gradient_deg, PHYS))
    f_e = min(f_hold, 0.7 * 520e3 / phys.v_peak)  # the electric brake's power limit binds here
    assert f_e < f_hold
    t_cruise = phys.cruise_m / phys.v_peak
    assert phys.holding_regen_J == pytest.approx((0.85 * f_e * phys.v_peak - 10e3) * t_cruise,
                                                 rel=1e-9)
    led = phys.ledger()
    assert led.traction_work_J == pytest.approx(led.drop("traction_work_J").sum(), rel=1e-9)


@pytest.mark.parametrize("field, value", [("regen_chain_efficiency", 1.2),
                                          ("regen_chain_efficiency", 0.0),
                                          ("regen_noload_loss_W", -1.0),
                                          ("aux_power_W", float("nan")),
                                          ("regen_fade_speeds", (1.0, 2.0)),
                                          ("regen_power_W", 0.0)])
def test_bad_blending_parameters_are_named(field, value):
    with pytest.raises(ValueError, match=field):
        aalrt.Vehicle.aalrt(**{field: value})


@given(p=st.floats(1e3, 5e5), v=st.floats(0.5, 25.0))
@settings(max_examples=50, deadline=None)
def test_electric_force_for_power_inverts_regen_power(p, v):
    """F_e = electric_force_for_power(P, v) gives regen_power(F_e, v) = P under the two
    models where P_el(F_e) inverts in closed form (the DP's auxiliaries' arc uses it)."""
    for veh in (PHYS, aalrt.Vehicle.aalrt(regen_model="constant")):
        f = blending.electric_force_for_power(p, v, veh)
        assert blending.regen_power(f, f, v, 0.0, veh) == pytest.approx(p, rel=1e-12)
    assert blending.electric_force_for_power(p, 0.0, PHYS) == np.inf
    with pytest.raises(ValueError, match="'constant' or 'physical'"):
        blending.electric_force_for_power(p, v, THESIS)
