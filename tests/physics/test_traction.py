"""Tractive effort, braking limits, regeneration efficiency and balancing speed."""

import warnings

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from numpy.testing import assert_allclose

import aalrt

VEH = aalrt.Vehicle.aalrt()


def test_power_limit_eq_3_10():
    v = np.array([8.0, 12.0, 19.444])  # above ~6.1 m/s the power limit binds
    assert_allclose(aalrt.tractive_effort(v, 0.0, VEH), 364e3 / v, rtol=1e-12)
    assert_allclose(aalrt.max_regen_force(v, 0.0, VEH), 364e3 / v, rtol=1e-12)


def test_tractive_effort_finite_and_silent_at_standstill():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        f0 = aalrt.tractive_effort(0.0, 0.0, VEH)
        f = aalrt.tractive_effort(np.array([0.0, 0.5]), 0.0, VEH)
    assert_allclose(f0, 139474.656)
    assert np.all(np.isfinite(f))


def test_max_braking_force_eq_3_12():
    assert_allclose(aalrt.max_braking_force(VEH), 59240.0)
    assert_allclose(aalrt.max_braking_force(VEH, decel_limit=2.0), 118480.0)


def test_kinetic_energy_eq_4_1():
    assert_allclose(VEH.kinetic_energy_at_line_speed_J, 11.19891975e6, rtol=1e-9)


def test_wang_rakha_efficiency_eq_2_79():
    assert_allclose(aalrt.regen_efficiency(1.0), np.exp(-0.65))
    assert_allclose(aalrt.regen_efficiency(0.65), np.exp(-1))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert aalrt.regen_efficiency(0.0) == 0.0
        assert_allclose(aalrt.regen_efficiency(np.array([-1.0, 0.0, 2.0])),
                        [0, 0, np.exp(-0.325)])
    assert aalrt.regen_efficiency(0.5, model="constant", constant=0.8) == 0.8
    veh = aalrt.Vehicle.aalrt(regen_model="constant", regen_constant=0.6)
    assert aalrt.regen_efficiency(0.5, veh) == 0.6


def test_balancing_speed_meskel_legehar():
    """The thesis reports 12.5661 m/s (and KE 4.6772 MJ) on the 2.767 degree climb.

    Printed coefficients (eq. 3.8) with g = 9.8 (Table A.1's caption) give 12.5643 m/s,
    within 0.015 %; we allow 2e-4, a residual of 4 N in a 29 kN force balance, the size one
    expects from a time-stepping search. g = 9.81 (Table 3.1) misses by 0.11 %, and the
    corrected AREA B coefficient by 0.24 %: neither is what the thesis ran.
    """
    v98 = aalrt.balancing_speed(2.767, aalrt.Vehicle.aalrt(g=9.8))
    assert_allclose(v98, 12.5661, rtol=2e-4)
    assert_allclose(0.5 * 59240 * v98**2, 4.6772e6, rtol=4e-4)
    v981 = aalrt.balancing_speed(2.767, VEH)
    assert abs(v981 / 12.5661 - 1) > 1e-3
    v_area = aalrt.balancing_speed(2.767, aalrt.Vehicle.aalrt(g=9.8, davis="area"))
    assert abs(v_area / 12.5661 - 1) > 2e-3


def test_balancing_speed_level_and_downhill_exceed_line_speed():
    assert aalrt.balancing_speed(0.0, VEH) > VEH.line_speed
    assert aalrt.balancing_speed(-2.767, VEH) == np.inf


def test_balancing_speed_too_steep():
    # JNR adhesion (0.16 at standstill) cannot hold the vehicle on a 10 degree climb
    with pytest.raises(ValueError, match="cannot start"):
        aalrt.balancing_speed(10.0, aalrt.Vehicle.aalrt(adhesion_model="jnr"))


@given(st.floats(0, 40), st.floats(0, 40), st.floats(-10, 10))
def test_tractive_effort_non_increasing(v1, v2, grad):
    f1, f2 = aalrt.tractive_effort(v1, grad, VEH), aalrt.tractive_effort(v2, grad, VEH)
    assert 0 < f1 < np.inf
    if v1 < v2:
        assert f1 >= f2


@given(st.floats(0.01, 5), st.floats(0.01, 5))
def test_efficiency_increases_with_deceleration(a1, a2):
    e1, e2 = aalrt.regen_efficiency(a1), aalrt.regen_efficiency(a2)
    assert 0 <= e1 < 1
    if a1 < a2:
        assert e1 <= e2


@given(st.floats(-3, 3), st.floats(0, 19020))
def test_balancing_speed_decreases_uphill_with_load(grad, load):
    veh = VEH.with_load(load)
    v = aalrt.balancing_speed(grad, veh)
    assert v > 0
    if np.isfinite(v):
        assert aalrt.balancing_speed(grad + 0.5, veh) < v
