"""The DP is exact inside clothoids (issue 18.1): on every run of the example TTOBench line
(``data/lines/example_ttobench.json``, AALRT vehicle, physical blending, the default grid
1 m / 0.05 m/s) at receptivity 1 and 0, the DP's net energy -- the result's and the DP's own
sum of its edge tables -- lies within 0.05 % of its path re-costed every 0.1 m by the
independent oracle ``tests/driving/_recost.py`` (normaliser as in
``tests/driving/test_driving_recost.py``), and ``optimal_run`` raises no ``CostingWarning``.

Before the clothoid costing of :mod:`aalrt.driving.track` (the DP's speeds sqrt(z), z = v^2 +
2 psi(s) / M_ef inside a clothoid piece) the DP took the curve force at its mean over 50 m
pieces with v^2 linear, and Ridge -> Market (80 s) reported -4.9085 MJ for a path that costs
-4.9044 MJ (0.084 % of |net| at receptivity 1; 0.09 % at receptivity 0): these cases failed.

Running times: 80 s between Market and Ridge both ways (issue 18's case), 75 s Hill Foot ->
Market and 73 s back (about 1.1 x flat-out, ``aalrt.driving.flat_out``: 72.8, 70.7, 68.3 and
66.4 s).
"""

from __future__ import annotations

import functools
import warnings

import _recost as oracle  # the oracle beside the tests (tests/driving is on sys.path)
import numpy as np
import pytest

import aalrt
import aalrt.driving.track as track
from aalrt.driving.search import CostingWarning
from aalrt.io.vehicle import data_dir

RTOL = 5e-4  # 0.05 %: issue 18, part 1
RUNS = {("Hill Foot", "Market"): 75.0, ("Market", "Ridge"): 80.0, ("Ridge", "Market"): 80.0,
        ("Market", "Hill Foot"): 73.0}
CASES = [pytest.param(a, b, r, id=f"{a}-{b}-r{r:g}".replace(" ", "_"))
         for (a, b) in RUNS for r in (1.0, 0.0)]




@functools.cache
def _line():
    return aalrt.Line.from_file(data_dir() / "lines" / "example_ttobench.json")


@functools.cache
def solved(a, b, receptivity):
    veh, seg = aalrt.Vehicle.aalrt(), _line().segment(a, b)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        res = aalrt.optimal_run(veh, seg, RUNS[(a, b)], receptivity=receptivity)
    costing = [w for w in caught if issubclass(w.category, CostingWarning)]
    return veh, seg, res, oracle.recost(veh, seg, res.steps, receptivity), costing


@pytest.mark.parametrize("a, b, receptivity", CASES)
def test_dp_energy_is_what_its_path_costs_on_the_example_line(a, b, receptivity):
    veh, seg, res, rc, costing = solved(a, b, receptivity)
    rel, _ = oracle.relative_error(res.net_energy_J, res.traction_energy_J, rc.net_J)
    own = res.options["dp_net_energy_J"]  # the DP's own sum of its tables
    rel_own, _ = oracle.relative_error(own, res.traction_energy_J, rc.net_J)
    msg = (f"{seg.label}, receptivity {receptivity:g}: DP {res.net_energy_J / 1e6:.5f} MJ "
           f"(tables {own / 1e6:.5f} MJ), re-costed {rc.net_J / 1e6:.5f} MJ")
    assert abs(rel) <= RTOL, f"{msg} ({100 * rel:+.3f} %)"
    assert abs(rel_own) <= RTOL, f"{msg} (tables {100 * rel_own:+.3f} %)"
    assert not costing, [str(w.message) for w in costing]
    assert rc.time_s == pytest.approx(res.time_s, abs=1e-6)
    lim = rc.limits  # the path in true speeds respects the limits all along
    assert lim["speed_over_limit"] <= 1e-6
    assert lim["accel_over_limit"] <= 1e-9
    assert lim["decel_over_limit"] <= 1e-9


def test_clothoid_potential_vanishes_at_piece_ends_and_is_the_force_deviation():
    """psi(s) = integral of (F_c - mean) over each clothoid piece: zero at both ends, its
    slope the curve force's deviation (Roeckl's formula written out in the oracle), the
    piece's force the exact mean (the work of the curve force over the piece, to 1e-6)."""
    veh, seg = aalrt.Vehicle.aalrt(), _line().segment("Ridge", "Market")
    tp = track.track_pieces(seg, veh)
    bent = np.flatnonzero(tp.deviation > 0)
    assert bent.size == 4  # two clothoids of 100 m, 50 m pieces
    grade = np.asarray(aalrt.physics.resistance.grade_resistance(tp.gradient, veh), dtype=float)
    for p in bent.tolist():
        a, b = float(tp.start[p]), float(tp.end[p])
        assert abs(tp.psi(a)) < 1e-9 and abs(tp.psi(b)) < 1e-9
        x = np.linspace(a, b, 20001)
        xm = 0.5 * (x[:-1] + x[1:])
        f = oracle._roeckl(np.asarray(seg.radius_at(xm), dtype=float), veh.mass_kg)
        mean = float(np.mean(f))
        assert tp.force[p] - grade[p] == pytest.approx(mean, rel=1e-6)
        s = np.linspace(a + 1.0, b - 1.0, 9)
        slope = (tp.psi(s + 0.5) - tp.psi(s - 0.5)) / 1.0
        f_s = oracle._roeckl(np.asarray(seg.radius_at(s), dtype=float), veh.mass_kg)
        np.testing.assert_allclose(slope, f_s - mean, atol=0.5)  # N; the force moves ~12 N/m
        assert tp.deviation[p] == pytest.approx(np.max(np.abs(f - mean)), rel=1e-3)
    # straight track and circular curves: no potential
    flat = track.track_pieces(aalrt.Line.aalrt().segment("Ayat-2", "Ayat-1"), veh)
    assert not flat.bent and np.all(flat.deviation == 0)



def _sharp_curve_segment():
    """900 m level: a clothoid from straight track to an 80 m radius over 150 m from 200 m,
    100 m of that radius, a clothoid back over 150 m; 40 km/h from 150 m to 650 m."""
    import math

    from aalrt.io.line import Profile, Segment
    from aalrt.io.vehicle import KMH

    k = 1 / 80.0
    curv = [[0.0, 0.0, 0.0], [200.0, 0.0, k], [350.0, k, k], [450.0, k, 0.0], [600.0, 0.0, 0.0]]
    prof = Profile(900.0, np.array([[0.0, 0.0]]),
                   np.array([[0.0, np.inf], [150.0, 40 * KMH], [650.0, np.inf]]),
                   np.asarray(curv, dtype=float), np.zeros((0, 3)))
    low = prof.min_speed_limit()
    return Segment("sharp curve", "end", 900.0, prof.mean_gradient_deg(), 0, "forward",
                   None if math.isinf(low) else low, prof)


@pytest.mark.parametrize("receptivity", [1.0, 0.0])
def test_a_sharp_clothoid_is_costed_exactly(receptivity):
    """Clothoids into and out of an 80 m curve (the curve force varies by 2.2-2.5 kN along
    each 50 m piece, four times the example line's): the DP's path costs what the DP says --
    the result and its own sum of its tables -- (the oracle, 0.05 %), within every limit (the
    rate limits tightened there by the piece's largest deviation from its mean). Grid 5 m /
    0.2 m/s, no merged sections; running time 1.1 x flat-out (98.0 s). The former costing
    (``track.CLOTHOID_BEND = False``) reported 0.47 % (receptivity 1) and 0.49 % (0) of |net|
    less than its path cost here."""
    veh, seg = aalrt.Vehicle.aalrt(), _sharp_curve_segment()
    tp = track.track_pieces(seg, veh)
    assert np.count_nonzero(tp.deviation > 0) == 6 and tp.deviation.max() > 1000.0
    t = 1.1 * aalrt.driving.flat_out(veh, seg).time_s
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        res = aalrt.optimal_run(veh, seg, t, receptivity=receptivity, ds=5.0, dv=0.2)
    assert not [w for w in caught if issubclass(w.category, CostingWarning)]
    assert res.options["merged_sections"] == 0
    rc = oracle.recost(veh, seg, res.steps, receptivity)
    for e in (res.net_energy_J, res.options["dp_net_energy_J"]):
        rel, _ = oracle.relative_error(e, res.traction_energy_J, rc.net_J)
        assert abs(rel) <= RTOL, (e / 1e6, rc.net_J / 1e6)
    lim = rc.limits
    assert lim["speed_over_limit"] <= 1e-6
    assert lim["accel_over_limit"] <= 1e-9
    assert lim["decel_over_limit"] <= 1e-9
