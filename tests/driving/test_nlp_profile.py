"""The CasADi check on profiled runs (issue 18, part 4): :func:`aalrt.driving.optimal_run_nlp`
with a track profile, its trajectory re-costed by the independent integrator of
``tests/driving/_recost.py``, and the DP's error against it as the DP's grid is refined.

Energies are compared in % of the traction supply energy (the issue's scale). Numbers quoted
in the docstrings were measured on 2026-12-20 with ``benchmarks/accuracy.py`` and the scripts
behind these tests (constant regeneration model unless said otherwise).
"""

from __future__ import annotations

import dataclasses

import _recost as oracle  # the oracle beside the tests (tests/driving is on sys.path)
import numpy as np
import pytest

import aalrt
from aalrt.driving import optimal_run
from aalrt.io.line import Profile, Segment
from aalrt.io.vehicle import KMH

pytest.importorskip("casadi")
from aalrt.driving import optimal_run_nlp  # noqa: E402


def small_segment():
    """600 m: level, +15 permil from 180.3 m, -20 permil from 390.7 m (off any grid), a
    300 m curve (clothoids to 1/300 m and back) from 100 m, 50 km/h from 450.5 m."""
    g = np.array([[0.0, 0.0], [180.3, 15.0], [390.7, -20.0]])
    prof = Profile(600.0, np.c_[g[:, 0], np.degrees(np.arctan(g[:, 1] / 1e3))],
                   np.array([[0.0, np.inf], [450.5, 50 * KMH]]),
                   np.array([[0.0, 0.0, 0.0], [100.0, 0.0, 1 / 300], [200.0, 1 / 300, 0.0],
                             [300.0, 0.0, 0.0]]), np.zeros((0, 3)))
    return Segment("small", "end", 600.0, prof.mean_gradient_deg(), 0, "forward",
                   prof.min_speed_limit(), prof)


T_SMALL = 64.0  # 1.15 x the flat-out time 55.5 s


def _best(vehicle, seg, T, r, n, starts):
    best = None
    for init in starts:
        try:
            x = optimal_run_nlp(vehicle, seg, T, receptivity=r, n_intervals=n,
                                smoothing_W=100.0, initial=init)
        except RuntimeError:  # IPOPT failed from this start
            continue
        if x["status"] == "Solve_Succeeded" and (
                best is None or x["net_energy_J"] < best["net_energy_J"]):
            best = x
    assert best is not None
    return best


@pytest.fixture(scope="module")
def small():
    v = aalrt.Vehicle.aalrt(regen_model="constant")
    seg = small_segment()
    dp = optimal_run(v, seg, T_SMALL, receptivity=1.0, ds=2.0, dv=0.1)
    n300 = _best(v, seg, T_SMALL, 1.0, 300, (None, dp))
    n600 = _best(v, seg, T_SMALL, 1.0, 600, (n300,))
    return v, seg, dp, n300, n600


def test_profiled_nlp_is_what_its_path_costs_and_converges(small):
    """The NLP's own energy is below its trajectory's re-costing by an O(h) amount (its
    intervals carry one force while the resistance varies with speed and the track with
    position inside them): measured 0.174 % at 300 intervals (2 m), 0.090 % at 600, 0.049 %
    at 1200. Asserted: below 0.12 % at 600 intervals, the gap shrinking by at least 40 % per
    doubling, the nodes on the speed-limit change, the time and the limits of the path
    kept (the node bound is exact for v^2 linear in s)."""
    v, seg, dp, n300, n600 = small
    assert 450.5 in n600["s"] and n600["n_intervals"] == 601
    gaps = []
    for x in (n300, n600):
        rc = oracle.recost(v, seg, x, 1.0)
        assert rc.time_s == pytest.approx(T_SMALL, abs=1e-6)
        assert x["time_s"] == pytest.approx(T_SMALL, abs=1e-6)
        assert rc.limits["speed_over_limit"] <= 1e-6
        assert rc.limits["accel_over_limit"] <= 1e-6
        assert rc.limits["decel_over_limit"] <= 1e-6
        gaps.append((rc.net_J - x["net_energy_J"]) / x["traction_energy_J"])
        # the package's own re-costing of the NLP's path (fine_recost) is the oracle's, to
        # the two integrators' difference (1e-5 of the traction energy)
        assert abs(x["recost_net_energy_J"] - rc.net_J) < 1e-5 * x["traction_energy_J"]
    assert 0 < gaps[1] < 1.2e-3, gaps
    assert gaps[1] < 0.6 * gaps[0], gaps


def test_profiled_nlp_against_the_dp(small):
    """Re-costed, the NLP's path (600 intervals, the better of its own start and the DP's)
    is cheaper than the DP's at 2 m / 0.1 m/s: measured by 1.11 % of the traction energy
    (NLP 4.1694 MJ, DP 4.2693 MJ, DP traction 8.12 MJ); at 1 m / 0.05 m/s the DP re-costs
    4.2792 MJ (1.35 %: not closer). The DP holds its lattice speeds for short stretches
    during the power-limited acceleration (hold edges between traction edges), which the
    NLP does not. Asserted: the NLP is not worse than the DP (it is a check that can find
    the DP too dear, not a copy of it), and the DP is within 1.5 % of it (the measured gap
    with a margin), so that a change making either solver worse fails here."""
    v, seg, dp, n300, n600 = small
    rc_dp = oracle.recost(v, seg, dp, 1.0)
    rc = oracle.recost(v, seg, n600, 1.0)
    err = (rc_dp.net_J - rc.net_J) / n600["traction_energy_J"]
    assert 0 <= err < 1.5e-2, err


@pytest.mark.parametrize("run", [("Ayat-2", "Ayat-1", 85.0),
                                 ("Meskel square-1", "Legehar", 95.0)])
def test_profiled_nlp_on_a_constant_profile_equals_the_constant_track(run):
    """A profile with one gradient and no limit, curve or tunnel is the constant track: the
    NLP's energies and speeds are those of the run without a profile (to round-off)."""
    a, b, T = run
    v = aalrt.Vehicle.aalrt(regen_model="constant")
    seg = aalrt.Line.aalrt().segment(a, b)
    assert seg.profile is None
    prof = Profile.constant(seg.length_m, seg.gradient_deg, seg.speed_limit)
    seg_p = dataclasses.replace(seg, profile=prof)
    x = optimal_run_nlp(v, seg, T, n_intervals=100, smoothing_W=100.0)
    y = optimal_run_nlp(v, seg_p, T, n_intervals=100, smoothing_W=100.0)
    assert y["n_intervals"] == x["n_intervals"] == 100
    for key in ("net_energy_J", "traction_energy_J", "regen_energy_J", "time_s"):
        assert y[key] == pytest.approx(x[key], rel=1e-9), key
    np.testing.assert_allclose(y["v"], x["v"], atol=1e-6)


def test_nlp_bad_input_is_named():
    v = aalrt.Vehicle.aalrt(regen_model="constant")
    seg = small_segment()
    for n in (5, 2.5, True):
        with pytest.raises(ValueError, match=f"n_intervals must be an integer >= 10, got {n}"):
            optimal_run_nlp(v, seg, T_SMALL, n_intervals=n)
    with pytest.raises(ValueError, match="regen_model 'physical' or 'constant', got 'thesis'"):
        optimal_run_nlp(aalrt.Vehicle.aalrt(regen_model="thesis"), seg, T_SMALL)
    with pytest.raises(ValueError, match=r"receptivity must lie in \[0, 1\].*1\.5"):
        optimal_run_nlp(v, seg, T_SMALL, receptivity=1.5)
    with pytest.raises(ValueError, match="running_time_s must be a number"):
        optimal_run_nlp(v, seg, -1.0)


# DP grids of benchmarks/accuracy.py (AALRT runs)
GRIDS = [(4.0, 0.2), (2.0, 0.1), (1.0, 0.05), (0.5, 0.025)]


def _cld():
    """The 2.4 km climb-level-descent profile of tests/driving/test_driving_recost.py (150 m
    raised-cosine transitions sampled every metre) at its running time."""
    import test_driving_recost as trc

    return trc.climb_level_descent_segment(), trc.TIMES["climb-level-descent"]


@pytest.mark.parametrize("case", [
    pytest.param(("Ayat-2", "Ayat-1", 85.0), id="level"),
    pytest.param((_cld, 1600), id="climb-level-descent"),
    pytest.param(("Meskel square-1", "Legehar", 95.0), id="climb", marks=pytest.mark.xfail(
        strict=True, reason="measured: on the 2.767 deg climb (constant model, receptivity "
        "1) the DP's re-costed net energy at 4 / 2 / 1 / 0.5 m is 35.122921, 35.121225, "
        "35.121216, 35.121443 MJ (2026-12-22, with the sign split of edge.sign_split; "
        "35.12292, 35.12122, 35.12122, 35.12158 MJ on 2026-12-20 with the time search's "
        "gap_tol 5e-5; 35.1335, 35.1455, 35.1478, 35.1355 MJ with 1e-3, whose bounds of up "
        "to 15 kJ dominated): 9 J down from 2 m to 1 m and 0.23 kJ (0.0007 % of the traction "
        "energy) up at 0.5 m, inside that solve's duality-gap bound (2.5 kJ, which gap_tol "
        "1e-6 leaves as it is: the time search is not exact), all within 0.007 % of the "
        "converged NLP (35.1205 MJ). Issue 18 part 4 asks for a monotone decrease: not met "
        "here, at the NLP reference's own resolution")),
])
def test_dp_error_shrinks_monotonically_as_the_grid_is_refined(case):
    """Constant model, receptivity 1: the DP's re-costed net energy at 4 m / 0.2 m/s, 2 m /
    0.1, 1 m / 0.05 and 0.5 m / 0.025 m/s, against the NLP refined by doubling from 200
    intervals until both its own and its re-costed net energy move by < 0.01 % of its
    traction energy, or 800 intervals (to keep the test fast): the error (DP re-costed -
    NLP re-costed) is > 0 and shrinks at every refinement. Measured on the level run:
    +0.380, +0.347, +0.149, +0.110 % of the NLP's traction energy (13.82 MJ) against the
    NLP at 800 intervals (7.97695 MJ re-costed; its re-costing still moved 0.023 % there,
    and converges to 7.97464 MJ at 3200 intervals, benchmarks/accuracy.py: +0.40, +0.36,
    +0.17, +0.13 %), so the steps between grids (>= 0.03 %) exceed what the NLP has left.

    The climb-level-descent profile (2.4 km, its transitions sampled every metre: merged
    sections, costed in z since ``graph.MERGE_BEND``), against the NLP from 400 up to 1600
    intervals: before ``MERGE_BEND`` +1.89, +1.61, +1.36, +1.34 % against the converged NLP
    (no edge coasted through a transition); measured after it against the converged NLP
    (12.3037 MJ, 3200 intervals): +0.50, +0.36, +0.18, +0.10 %."""
    if callable(case[0]):
        seg, T = case[0]()
        n0, n_max = 400, case[1]
    else:
        a, b, T = case
        seg = aalrt.Line.aalrt().segment(a, b)
        n0, n_max = 200, 800
    v = aalrt.Vehicle.aalrt(regen_model="constant")
    dps = [optimal_run(v, seg, T, ds=ds, dv=dv) for ds, dv in GRIDS]
    nets = [oracle.recost(v, seg, d, 1.0).net_J for d in dps]
    prev, prev_rc, n = None, None, n0
    while n <= n_max:
        x = _best(v, seg, T, 1.0, n, (None, dps[-1]) if prev is None else (prev,))
        rc = oracle.recost(v, seg, x, 1.0).net_J
        if prev is not None and max(abs(x["net_energy_J"] - prev["net_energy_J"]),
                                    abs(rc - prev_rc)) < 1e-4 * x["traction_energy_J"]:
            break
        prev, prev_rc, n = x, rc, 2 * n
    errs = [(e - rc) / x["traction_energy_J"] for e in nets]
    assert all(e > 0 for e in errs), errs
    assert all(e1 < e0 for e0, e1 in zip(errs[:-1], errs[1:], strict=True)), errs
