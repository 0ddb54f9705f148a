"""Running and grade resistance against the thesis's published numbers (ch. 3, Table A.1)."""

import numpy as np
import pandas as pd
import pytest
from hypothesis import given
from hypothesis import strategies as st
from numpy.testing import assert_allclose

import aalrt
from aalrt.io.vehicle import data_dir
from aalrt.physics import resistance

VEH = aalrt.Vehicle.aalrt()


def test_rated_mass_and_axle_load_eq_3_6():
    assert VEH.mass_kg == 59240
    assert_allclose(VEH.axle_load_t, 9.8733, rtol=5e-6)  # printed to 5 figures


def test_thesis_davis_coefficients_eq_3_7_3_8():
    a, b, c = aalrt.davis_coefficients(VEH)
    assert_allclose([a, b, c], [691.891, 0.58910, 1.556599], rtol=1e-12)
    # eq. 3.7 in km/h units is eq. 3.8 divided by 3.6 and 3.6**2
    assert_allclose([b / 3.6, c / 3.6**2], [0.16364, 0.120108], rtol=2e-5)


def test_area_formula_eq_2_16_and_the_thesis_b_slip():
    a, b, c = aalrt.area_davis_coefficients(59240, 6, 0.07)
    assert_allclose(a, 691.891, rtol=2e-6)  # A agrees with eq. 3.7
    assert_allclose(c / 3.6**2, 0.120108, rtol=2e-4)  # C agrees to 0.02 %
    # B from eq. 2.16 is 1.6367 N/(km/h): ten times the printed 0.16364
    assert_allclose(b / 3.6, 1.6367, rtol=1e-4)
    assert_allclose(b / 3.6 / 0.16364, 10.0, rtol=2e-4)


def test_running_resistance_values():
    assert_allclose(aalrt.running_resistance(0.0, VEH), 691.891)
    v = np.array([5.0, 19.444])
    assert_allclose(aalrt.running_resistance(v, VEH), 691.891 + 0.5891 * v + 1.556599 * v**2)


def test_area_coefficients_follow_the_load():
    light = aalrt.Vehicle.aalrt(passenger_load_kg=0, davis="area")
    a0, b0, c0 = aalrt.davis_coefficients(light)
    a1, b1, c1 = aalrt.davis_coefficients(VEH.__class__.aalrt(davis="area"))
    assert_allclose(a0, 4.4482 * (0.6 * 44.0 + 20 * 6))
    assert_allclose(b0 / b1, 44000 / 59240)
    assert_allclose(c0, c1)  # eq. 2.16's C does not depend on mass
    # the thesis coefficients scale the same way and stay exact at rated load
    t0 = aalrt.davis_coefficients(aalrt.Vehicle.aalrt(passenger_load_kg=0))
    assert_allclose(t0[0] / 691.891, a0 / a1)


def test_grade_resistance_eq_3_5():
    alpha = np.array([-5.0, -0.5, 0.0, 1.0, 2.767, 9.9])
    assert_allclose(aalrt.grade_resistance(alpha, VEH), 581144.4 * np.sin(np.radians(alpha)),
                    rtol=1e-12)


@pytest.mark.parametrize("grad, published", [(0.00905, 91.7931), (0.491, 4980.0947),
                                              (2.767, 28054.4490)])
def test_grade_resistance_table_3_2(grad, published):
    assert_allclose(aalrt.grade_resistance(grad, VEH), published, rtol=2e-6)


def test_grade_resistance_table_a1_last_column():
    table = pd.read_csv(data_dir() / "lines" / "aalrt_ayat_torhailoch.csv", comment="#")
    got = aalrt.grade_resistance(table["gradient_deg"].to_numpy(), VEH)
    # Printed to 6-7 significant figures; the caption's g = 9.8 would miss by 0.1 %.
    assert_allclose(got, table["grade_force_n"], rtol=2e-6)
    g98 = aalrt.grade_resistance(table["gradient_deg"].to_numpy(), aalrt.Vehicle.aalrt(g=9.8))
    assert np.all(np.abs(g98 / table["grade_force_n"] - 1) > 9e-4)


def test_curve_resistance_models_agree_in_magnitude():
    m = VEH.mass_kg
    assert_allclose(resistance.roeckl(400.0, m), 6.3 / 345 * m)
    assert_allclose(resistance.roeckl(200.0, m), 4.91 / 170 * m)
    assert_allclose(resistance.profillidis(400.0, m, k=750), 0.01 * 750 / 400 * m)
    with pytest.raises(ValueError, match="radius_m"):
        resistance.roeckl(20.0, m)
    with pytest.raises(ValueError, match="gauge"):
        resistance.roeckl(400.0, m, gauge="broad")


def test_roeckl_limit_is_one_number_and_the_message_names_the_bad_radius():
    # the docstring's 30 m is the pole of eq. 2.18's tightest band, 4.91/(r - 30); a radius
    # in an array with wider curves was refused as "must exceed 55 m" (the widest band's)
    m = VEH.mass_kg
    assert resistance.ROECKL_MIN_RADIUS_M["standard"] == 30.0
    assert resistance.roeckl(30.5, m) == pytest.approx(4.91 / 0.5 * m)  # just inside: finite
    with pytest.raises(ValueError, match=r"radius_m must exceed 30 m .* got 25 m"):
        resistance.roeckl([25.0, 400.0], m)
    with pytest.raises(ValueError, match=r"must exceed 30 m .* got 30 m"):
        resistance.curve_resistance([np.inf, -30.0, 1000.0], VEH)
    with pytest.raises(ValueError, match=r"must exceed 20 m for Roeckl's formula \(metre gauge"):
        resistance.roeckl(19.0, m, gauge="metre")


def test_alternative_formulas_are_positive_and_of_the_same_order():
    v = np.linspace(0, 70 / 3.6, 8)
    geo = VEH.geometry
    area = aalrt.running_resistance(v, VEH)
    others = [
        resistance.sncf_locomotive(v, 59.24, 6),
        resistance.sncf_emu(v, 59.24, VEH.axle_load_t, geo["frontal_area_m2"], geo["length_m"]),
        resistance.strahl(v, VEH.mass_kg),
        resistance.sauthoff(v, VEH.mass_kg, 3),
        resistance.davis(v, *resistance.armstrong_swift_coefficients(
            14.0, 45.24, 1, 2, 520, geo["frontal_area_m2"], geo["perimeter_m"], geo["length_m"],
            geo["inter_vehicle_gap_m"], 3, 1)),
    ]
    for r in others:
        assert np.all(r > 0)
        assert np.all(np.diff(r) > 0)
        assert 0.1 < r[-1] / area[-1] < 10  # indicative models: within an order of magnitude


@given(st.floats(0, 40), st.floats(0, 40))
def test_running_resistance_monotone_and_positive(v1, v2):
    for model in ("thesis", "area"):
        veh = aalrt.Vehicle.aalrt(davis=model)
        r1, r2 = aalrt.running_resistance(v1, veh), aalrt.running_resistance(v2, veh)
        assert r1 > 0
        if v1 < v2:
            assert r1 <= r2


@given(st.floats(-10, 10, allow_subnormal=False), st.floats(-10, 10, allow_subnormal=False),
       st.floats(0, 19020))
def test_grade_resistance_sign_and_monotone(g1, g2, load):
    veh = VEH.with_load(load)
    r1, r2 = aalrt.grade_resistance(g1, veh), aalrt.grade_resistance(g2, veh)
    assert np.sign(r1) == np.sign(g1)
    if g1 < g2:
        assert r1 <= r2


@pytest.mark.parametrize("bad", [-1.0, np.nan, np.inf])
def test_bad_speed_rejected(bad):
    with pytest.raises(ValueError, match="speed"):
        aalrt.running_resistance(bad, VEH)


@pytest.mark.parametrize("bad", [10.5, -11, np.nan])
def test_bad_gradient_rejected(bad):
    with pytest.raises(ValueError, match="gradient_deg"):
        aalrt.grade_resistance(bad, VEH)
