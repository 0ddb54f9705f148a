"""Adhesion models: eq. 3.3 and the standstill sanity check of each coefficient."""

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from numpy.testing import assert_allclose

import aalrt

VEH = aalrt.Vehicle.aalrt()


def test_adhesion_force_eq_3_3():
    v = np.array([0.0, 1.0, 6.0, 19.444])
    for alpha in (0.0, 2.767, -1.641):
        expected = 139474.656 * (8 + 0.36 * v) / (8 + 0.72 * v) * np.cos(np.radians(alpha))
        assert_allclose(aalrt.adhesion_force(v, alpha, VEH), expected, rtol=1e-12)


@pytest.mark.parametrize("func, mu0", [(aalrt.sncf_adhesion, 0.24),
                                       (aalrt.curtius_kniffler, 7.5 / 44 + 0.16),
                                       (aalrt.jnr_adhesion, 0.16)])
def test_standstill_coefficient_is_a_dry_rail_value(func, mu0):
    assert_allclose(func(0.0), mu0)
    assert 0.16 <= func(0.0) <= 0.335  # dry rail: about 0.16-0.33


def test_adhesion_model_switch():
    veh = aalrt.Vehicle.aalrt(adhesion_model="jnr")
    assert_allclose(aalrt.adhesion_force(0.0, 0.0, veh), 0.16 * 59240 * 9.81)
    with pytest.raises(ValueError, match="adhesion_model"):
        aalrt.Vehicle.aalrt(adhesion_model="polach")


@given(st.floats(0, 70), st.floats(0, 70))
def test_coefficients_decrease_with_speed(v1, v2):
    for f in (aalrt.sncf_adhesion, aalrt.curtius_kniffler, aalrt.jnr_adhesion):
        m1, m2 = f(v1), f(v2)
        assert 0 < m1 < 0.34
        if v1 < v2:
            assert m1 >= m2


@given(st.floats(0, 19020), st.floats(-10, 10))
def test_adhesion_force_scales_with_load(load, grad):
    veh = VEH.with_load(load)
    assert_allclose(aalrt.adhesion_force(5.0, grad, veh) / aalrt.adhesion_force(5.0, grad, VEH),
                    (44000 + load) / 59240)
