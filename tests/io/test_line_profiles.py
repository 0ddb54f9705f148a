"""Segments with a track profile: lookups, reversal, curve and tunnel resistance, and runs
whose braking uses the track where the braking happens (issue 12)."""

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest

import aalrt
from aalrt.braking import braking_zone
from aalrt.driving.run import simulate_run
from aalrt.io.line import Profile
from aalrt.physics.resistance import (
    curve_resistance,
    davis_coefficients,
    roeckl,
    tunnel_resistance,
)

DATA = Path(__file__).parents[1] / "data"
LINE = aalrt.Line.from_file(DATA / "tto_km_ms.json")  # positions in km, speeds in m/s
TRAIN = aalrt.Vehicle.from_file(DATA / "tto_train.json")
AALRT = aalrt.Line.aalrt()
VEH = aalrt.Vehicle.aalrt()


def permil_deg(p):
    return float(np.degrees(np.arctan(p / 1e3)))


# ---------------------------------------------------------------------------- lookups
def test_constant_case_lookups_are_the_table_row():
    seg = AALRT.segment("Meskel square-1", "Legehar")
    s = np.linspace(0, seg.length_m, 7)
    np.testing.assert_array_equal(seg.gradient_at(s), np.full(7, 2.767))
    assert seg.gradient_at(10.0) == 2.767 and np.ndim(seg.gradient_at(10.0)) == 0
    assert np.all(np.isinf(seg.speed_limit_at(s)))
    np.testing.assert_allclose(seg.speed_limit_at(s, VEH), VEH.line_speed)
    assert np.all(np.isinf(seg.radius_at(s))) and not seg.in_tunnel_at(s).any()
    assert seg.mean_gradient_deg() == 2.767 and not seg.has_profile


@pytest.mark.parametrize("s", [-1.0, 851.0, np.nan])
def test_positions_outside_the_run_rejected(s):
    seg = AALRT.segment("Meskel square-1", "Legehar")
    with pytest.raises(ValueError, match=r"position s = .* m is outside the run .*\(0 to 850 m\)"):
        seg.gradient_at([0.0, s])


def test_profile_lookups_piecewise_and_clothoid():
    seg = LINE.segment("West", "Middle")
    s = np.array([0.0, 299.9, 300.0, 2330.0, 2331.0, 2631.0])
    np.testing.assert_allclose(seg.gradient_at(s), [permil_deg(-9.7)] * 4 + [permil_deg(11.5)] * 2)
    np.testing.assert_allclose(seg.speed_limit_at(s), [12.5, 12.5, 25, 25, 25, 20])
    # clothoid 1000-1100 m: curvature linear from 0 to 1/400; 400 m arc; -500 m (left) arc
    np.testing.assert_allclose(seg.radius_at([999.0, 1050.0, 1075.0, 1200.0, 1400.0, 1600.0]),
                               [np.inf, 800.0, 400 / 0.75, 400.0, 500.0, np.inf])
    tunnel = LINE.segment("Middle", "East")  # tunnel 2.9-3.5 km: 269-869 m of this run
    np.testing.assert_array_equal(tunnel.in_tunnel_at([268.0, 269.0, 868.0, 869.0]),
                                  [False, True, True, False])
    # summaries: length-weighted mean gradient, lowest limit
    mean = (2331 * -9.7 + 300 * 11.5) / 2631
    assert seg.gradient_deg == pytest.approx(permil_deg(mean))
    assert seg.speed_limit == pytest.approx(12.5)


def test_reversed_profile_mirrors_the_track():
    seg = LINE.segment("West", "Middle")
    back = LINE.segment("Middle", "West")
    L = seg.length_m
    s = np.linspace(0.5, L - 0.5, 400)
    np.testing.assert_allclose(back.gradient_at(s), -seg.gradient_at(L - s))
    np.testing.assert_allclose(back.speed_limit_at(s), seg.speed_limit_at(L - s))
    np.testing.assert_allclose(back.radius_at(s), seg.radius_at(L - s))
    twice = back.reversed()
    np.testing.assert_allclose(twice.gradient_at(s), seg.gradient_at(s))
    np.testing.assert_allclose(twice.radius_at(s), seg.radius_at(s))
    t = LINE.segment("Middle", "East")
    np.testing.assert_array_equal(t.reversed().in_tunnel_at(t.length_m - s[s < t.length_m]),
                                  t.in_tunnel_at(s[s < t.length_m]))
    assert back.mean_gradient_deg() == pytest.approx(-seg.mean_gradient_deg())


def test_profile_slice_keeps_the_clothoid():
    prof = LINE.segment("West", "Middle").profile
    part = prof.slice(1050.0, 1250.0)  # starts half-way up the clothoid
    assert part.length_m == 200.0
    np.testing.assert_allclose(1 / np.abs(part.curvature_at(np.array([0.0, 25.0, 100.0]))),
                               [800.0, 400 / 0.75, 400.0])


# ------------------------------------------------------------------------- resistance
def test_curve_resistance_is_roeckl_on_the_radius_profile():
    m = VEH.mass_kg
    np.testing.assert_allclose(curve_resistance([1000.0, -1000.0, 280.0, 200.0], VEH),
                               [6.3 / 945 * m, 6.3 / 945 * m, 5.19 / 245 * m, 4.91 / 170 * m])
    assert curve_resistance(np.inf, VEH) == 0.0
    assert curve_resistance(500.0, VEH) == pytest.approx(roeckl(500.0, m))
    with pytest.raises(ValueError, match="nonzero radius"):
        curve_resistance(0.0, VEH)
    with pytest.raises(ValueError, match="must exceed 30 m"):
        curve_resistance(25.0, VEH)


def test_tunnel_resistance_from_the_train_file():
    c = davis_coefficients(TRAIN)[2]
    # the file's 15 kg/m at 24 m^2: c_t v^2 extra inside, nothing outside
    assert tunnel_resistance(20.0, TRAIN, True) == pytest.approx(15.0 * 400)
    assert tunnel_resistance(20.0, TRAIN, False) == 0.0
    assert (TRAIN.tunnel_factor - 1) * c == pytest.approx(15.0)
    assert tunnel_resistance(20.0, VEH, True) == 0.0  # the AALRT: no tunnel factor


# ------------------------------------------------------- braking where braking happens
def test_braking_uses_the_zone_not_the_run_mean():
    """The last 300 m climb at +11.5 permil; the run's mean is -7.3 permil and its lowest
    limit 12.5 m/s (45 km/h, at the departure). Braking into the stop starts at the 20 m/s
    limit there, on +11.5 permil: CBR regenerates 2.2 times what the summaries give."""
    seg = LINE.segment("West", "Middle")
    p = aalrt.BrakingProblem.from_segment(TRAIN, seg)
    assert p.v0 == pytest.approx(20.0, rel=1e-12)  # the limit there, not 12.5 m/s
    assert p.gradient_deg == pytest.approx(permil_deg(11.5))
    zone = p.zone
    assert zone["zone_m"] == pytest.approx(1.02 * p.v0**2 / (2 * 1.1))
    assert zone["zone_m"] < 300  # wholly on the climb
    direct = aalrt.BrakingProblem(TRAIN, permil_deg(11.5), v0=p.v0, max_distance_m=seg.length_m)
    assert aalrt.solve(p, "cbr").energy_J == pytest.approx(aalrt.solve(direct, "cbr").energy_J,
                                                           rel=1e-12)
    summary = aalrt.BrakingProblem(TRAIN, seg.gradient_deg, v0=seg.speed_limit,
                                   max_distance_m=seg.length_m)
    ratio = aalrt.solve(p, "cbr").energy_J / aalrt.solve(summary, "cbr").energy_J
    assert ratio > 2.0  # 21.2 MJ against 9.5 MJ


@pytest.mark.parametrize("method", ["cbr", "dp"])
def test_simulated_profiled_run_brakes_on_the_zone(method):
    seg = LINE.segment("West", "Middle")
    run = simulate_run(TRAIN, seg, method)
    assert run.zone["v0"] == pytest.approx(20.0)
    assert run.zone["gradient_deg"] == pytest.approx(permil_deg(11.5))
    assert run.zone["zone_m"] == pytest.approx(run.braking.distance_m)
    assert run.distance_m == pytest.approx(seg.length_m)
    direct = aalrt.BrakingProblem(TRAIN, permil_deg(11.5), v0=20.0,
                                  max_distance_m=run.braking.problem.max_distance_m)
    assert run.braking.energy_J == pytest.approx(aalrt.solve(direct, method).energy_J,
                                                 rel=1e-9)
    led = run.ledger()  # traction work = every other term (kinetic energy 0 at both ends)
    assert led.traction_work_J == pytest.approx(led.drop("traction_work_J").sum(), rel=1e-9)
    assert led.curve_work_J > 0  # the curves at 1.0-1.5 km cost traction
    prof = run.profile
    lim = seg.speed_limit_at(np.clip(prof.s.to_numpy(), 0, seg.length_m))
    assert np.all(prof.v.to_numpy() <= lim + 1e-6)  # every limit respected


def test_reverse_run_brakes_from_the_limit_at_its_stop():
    run = simulate_run(TRAIN, LINE.segment("Middle", "West"), "cbr")
    assert run.zone["v0"] == pytest.approx(12.5)  # 45 km/h in the last 300 m before West
    assert run.zone["start_m"] > LINE.segment("Middle", "West").length_m - 300


def _track_with(tmp_path, **extra):
    raw = {"metadata": {"id": "zone", "library version": "TTOBench v1.5"},
           "stops": {"unit": "m", "values": [0.0, 1500.0]},
           "speed limits": {"units": {"position": "m", "velocity": "km/h"},
                            "values": [[0.0, 60]]}}
    raw.update(extra)
    p = tmp_path / "zone.json"
    p.write_text(json.dumps(raw))
    return aalrt.Line.from_file(p).segment("stop 1", "stop 2")


def test_curve_and_tunnel_in_the_braking_zone(tmp_path):
    seg = _track_with(tmp_path,
                      curvatures={"units": {"position": "m", "radius at start": "m",
                                            "radius at end": "m"},
                                  "values": [[0.0, "infinity", "infinity"], [1000.0, 300, 300]]},
                      tunnels={"units": {"position": "m", "length": "m", "cross section": "m^2"},
                               "values": [[1400.0, 100.0, 24.0]]})
    z = braking_zone(TRAIN, seg)
    assert z["start_m"] > 1000  # the whole zone in the 300 m curve
    rc = float(curve_resistance(300.0, TRAIN))
    assert z["curve_force_N"] == pytest.approx(rc)
    expected = np.degrees(np.arcsin(rc / (TRAIN.mass_kg * TRAIN.g)))  # level track + curve
    assert z["gradient_deg"] == pytest.approx(expected)
    frac = 100 / z["zone_m"]
    assert z["tunnel_fraction"] == pytest.approx(frac)
    c0 = davis_coefficients(TRAIN)[2]
    assert davis_coefficients(z["vehicle"])[2] == pytest.approx(
        c0 * (1 + frac * (TRAIN.tunnel_factor - 1)))
    p = aalrt.BrakingProblem.from_segment(TRAIN, seg)
    assert p.gradient_deg == pytest.approx(expected) and p.vehicle.davis == z["vehicle"].davis


@pytest.mark.parametrize("pair", [("Ayat-2", "Ayat-1"), ("Legehar", "Meskel square-1"),
                                  ("Lideta", "Coca cola"), ("Meskel square-1", "Legehar")])
def test_constant_profile_matches_the_table_run(pair):
    """The position-domain approach reproduces the speed-step run on a constant track:
    within 0.1 % (the 1 m grid against 0.05 m/s steps), the steep climb's held speed
    (net acceleration < 0.05 m/s^2) included."""
    seg = AALRT.segment(*pair)
    prof = dataclasses.replace(seg, profile=Profile.constant(seg.length_m, seg.gradient_deg))
    a, b = simulate_run(VEH, seg, "cbr"), simulate_run(VEH, prof, "cbr")
    for attr in ("v_peak", "time_s", "traction_energy_J", "regen_energy_J"):
        assert getattr(b, attr) == pytest.approx(getattr(a, attr), rel=1e-3), attr
    assert b.braking.energy_J == pytest.approx(a.braking.energy_J, rel=1e-3)


def test_table_a1_runs_unchanged():
    """Every Table A.1 run is the constant case: from_segment is the thesis's set-up."""
    seg = AALRT.segment("Meskel square-1", "Legehar")
    p = aalrt.BrakingProblem.from_segment(VEH, seg)
    assert p.gradient_deg == 2.767 and not hasattr(p, "zone")
    assert p.v0 == pytest.approx(12.5522, abs=1e-4)  # balancing speed, README
