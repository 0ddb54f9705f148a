"""Exact costing of the optimal-driving DP on profiled track (issue 18, part 1), boundary speeds
in the DP, flat_out, the ledger and the NLP check (issue 18, part 2), and running-time targets
that cannot be met as asked (issue 19, part 5).

Every returned path is re-costed by a fine integration of its motion (0.1 m steps, the track
looked up at each step: :meth:`aalrt.driving.DrivingResult.recost`); the DP's own energy
must agree within 0.05 % of the run's traction supply energy, on constant, stepped and smooth
profiles, at receptivity 1 and 0. Before the fix the DP charged each edge the track force
averaged over it and reported up to 1.2 % too little on the example TTOBench line.

Grids are coarse (4 m / 0.2 m/s) and the solves use a time penalty (one DP pass) to keep the
file fast; the agreement does not depend on the grid (each edge is costed exactly).
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pandas as pd
import pytest

import aalrt
from aalrt.driving import flat_out, minimum_running_time, optimal_run, optimal_runs
from aalrt.io.line import Profile, Segment

GRID = dict(ds=4.0, dv=0.2)


def _segment(length, grads, name):
    """A run with gradient sections [(start [m], gradient [deg]), ...], straight, no limit."""
    prof = Profile(float(length), np.asarray(grads, dtype=float), np.array([[0.0, np.inf]]),
                   np.array([[0.0, 0.0, 0.0]]), np.zeros((0, 3)))
    mean = prof.mean_gradient_deg()
    return Segment("A", name, float(length), mean, 0, "forward", None, prof)


def _profiles():
    constant = aalrt.Line.aalrt().segment("Ayat-2", "Ayat-1")
    # stepped: a crest (climb 1.5 deg, then descend 2 deg): the wheel force changes sign
    stepped = _segment(1200.0, [[0.0, 0.0], [300.0, 1.5], [650.0, -2.0], [1000.0, 0.0]],
                       "stepped")
    # smooth: climb, level, descent with smooth transitions (a section every 20 m)
    s = np.arange(0.0, 1600.0, 20.0)
    g = 1.2 * (np.tanh((s - 300) / 80) - np.tanh((s - 800) / 80)) / 2 \
        - 1.5 * (np.tanh((s - 1000) / 80) - np.tanh((s - 1400) / 80)) / 2
    smooth = _segment(1600.0, np.c_[s, g], "smooth")
    return {"constant": constant, "stepped": stepped, "smooth": smooth}


PROFILES = _profiles()


@pytest.mark.parametrize("receptivity", [1.0, 0.0])
@pytest.mark.parametrize("name", list(PROFILES))
def test_returned_path_recosted_finely_agrees(name, receptivity):
    veh = aalrt.Vehicle.aalrt()
    seg = PROFILES[name]
    res = optimal_run(veh, seg, receptivity=receptivity, time_penalty=4e4, **GRID)
    fine = res.recost()
    scale = res.traction_energy_J
    # the DP's own sum over its tables is what the result reports (round-off), where every
    # section of the grid is one piece of track; a run of short pieces (MERGE_STEPS) is
    # costed by the DP on its mean and reported re-costed on its pieces
    if res.options["merged_sections"] == 0:
        assert res.options["dp_net_energy_J"] == pytest.approx(res.net_energy_J, abs=1.0)
    assert fine["time_s"] == pytest.approx(res.time_s, rel=1e-9)
    assert abs(fine["net_energy_J"] - res.net_energy_J) <= 5e-4 * scale, (
        name, receptivity, res.net_energy_J, fine["net_energy_J"])
    s = res.summary()
    assert abs(s["recost_diff_pct"]) <= 0.05
    assert s["recost_net_MJ"] == pytest.approx(fine["net_energy_J"] / 1e6)


def test_no_edge_crosses_a_change_of_the_track():
    """The grid has a node on every breakpoint of the profile; every piece of the returned
    path lies on one gradient."""
    veh = aalrt.Vehicle.aalrt()
    seg = PROFILES["stepped"]
    res = optimal_run(veh, seg, time_penalty=4e4, **GRID)
    st = res.steps
    for b in (300.0, 650.0, 1000.0):
        assert not np.any((st.s_start < b - 1e-9) & (st.s_end > b + 1e-9)), b


def test_ledger_balances_on_a_profiled_run():
    veh = aalrt.Vehicle.aalrt()
    res = optimal_run(veh, PROFILES["smooth"], time_penalty=4e4, **GRID)
    led = res.ledger()
    assert abs(res.ledger_residual_J()) < 1e-9 * led.traction_work_J


# ----------------------------------------------------------- issue 19 part 5
def test_target_missed_early_says_so():
    """More time than the least-energy driving needs: the result arrives early, with a
    warning naming running_time_s and options['time_short_s'] > 0 (it was silent)."""
    veh = aalrt.Vehicle.aalrt()
    seg = aalrt.Line.aalrt().segment("Ayat-2", "Ayat-1")
    with pytest.warns(UserWarning, match=r"running_time_s=1e\+06 s is more than"):
        res = optimal_run(veh, seg, running_time_s=1e6, **GRID)
    assert res.options["time_short_s"] == pytest.approx(1e6 - res.time_s)
    assert res.options["time_short_s"] > 0


def test_target_just_below_the_grid_minimum():
    """A target a hair below the grid's minimum (as the README's 79.6 s against 79.66 s) gets
    the flat-out run with a warning saying how late; far below: an error naming the minimum
    and what to do."""
    veh = aalrt.Vehicle.aalrt()
    seg = aalrt.Line.aalrt().segment("Ayat-2", "Ayat-1")
    t_min = minimum_running_time(veh, seg, **GRID)
    T = t_min - 0.05
    with pytest.warns(UserWarning, match=r"s late"):
        res = optimal_run(veh, seg, running_time_s=T, **GRID)
    assert res.time_s == pytest.approx(t_min, abs=1e-6)
    assert res.options["time_short_s"] == pytest.approx(T - t_min, abs=1e-6)
    with pytest.raises(ValueError, match=r"at_least_minimum=True"):
        optimal_run(veh, seg, running_time_s=0.9 * t_min, **GRID)
    # a target the grid meets: no warning
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        ok = optimal_runs(veh, seg, [1.05 * t_min], **GRID)[0]
    assert math.isclose(ok.time_s, 1.05 * t_min, abs_tol=0.1) or ok.time_s <= 1.05 * t_min


# ------------------------------------------------- a profile sampled every metre
def _sampled_hill():
    """800 m: a raised-cosine hill 10 m high over 500 m from 150 m (slope up to +/-63
    permil), the gradient in 1 m sections (as tests/driving/test_driving_recost.py's hill)."""
    L, H, s0, W = 800.0, 10.0, 150.0, 500.0
    s = np.arange(0.0, L, 1.0)
    x = s + 0.5
    g = np.where((x > s0) & (x < s0 + W), np.degrees(np.arctan(
        0.5 * H * 2 * np.pi / W * np.sin(2 * np.pi * (x - s0) / W))), 0.0)
    return _segment(L, np.c_[s, g], "sampled hill")


def test_minimum_time_on_a_profile_sampled_every_metre_is_near_flat_out():
    """A profile with a section every metre: each section was a section of the grid and no
    edge could leave one, so on the hill of tests/driving/test_driving_recost.py the train could not
    go faster than about 5 m/s ("running time 114 s below the minimum 305.24 s" against
    103.3 s flat-out). Runs of short pieces are now joined into sections of at least
    MERGE_STEPS distance steps. The grid's minimum running time lies within 8 % of the
    off-grid flat-out time (measured +1.1 % at 4 m / 0.2 m/s since merged sections are
    costed in z, graph.MERGE_BEND, its true time now; +3.3 % before, since full-traction edges are
    built for up to three track forces of a section, +5.3 % with them for the most
    favourable one only, against +0.007 % on the level run at this grid (+0.05 % on the 0.05 m/s
    costing lattice): full traction on a
    merged section is planned on its steepest piece, and a 32 m section of this hill spans
    up to 25 permil of gradient; before the fix +200 %), and the returned path costs what
    the result says (re-costed every 0.1 m)."""
    from aalrt.driving import flat_out

    veh = aalrt.Vehicle.aalrt()
    seg = _sampled_hill()
    t_flat = flat_out(veh, seg).time_s
    t_min = minimum_running_time(veh, seg, **GRID)
    assert t_flat <= t_min <= 1.08 * t_flat, (t_min, t_flat)
    res = optimal_run(veh, seg, running_time_s=1.1 * t_flat, **GRID)
    assert res.options["merged_sections"] > 0
    assert res.time_s <= 1.1 * t_flat + 1e-6
    fine = res.recost()
    assert abs(fine["net_energy_J"] - res.net_energy_J) <= 5e-4 * res.traction_energy_J


def _cld():
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).parent))
    import test_driving_recost as trc

    return trc.climb_level_descent_segment(), trc.TIMES["climb-level-descent"]


@pytest.mark.parametrize("receptivity", [1.0, 0.0])
def test_merged_sections_bent_coast_through_transitions_within_the_limits(receptivity):
    """Merged sections costed in z = v^2 + 2 psi / M_ef (``graph.MERGE_BEND``) on the 2.4 km
    climb-level-descent profile (150 m transitions sampled every metre), 2 m / 0.1 m/s,
    constant model: the path is cheaper than with the former costing (mean force, v^2 linear,
    sections of MERGE_STEPS steps: measured 12.5182 -> 12.3781 MJ at receptivity 1,
    18.0006 -> 17.7058 MJ at 0; the converged NLP is 12.3037 / 17.6504 MJ), it costs what
    the result says, and in true speeds it stays within every limit (tractive effort, the
    line speed: the DP's speeds are sqrt(z), so the limits are taken at their lowest over
    the true speeds a lattice speed stands for) and arrives within the running time."""
    import _recost as oracle

    from aalrt.driving import graph
    from aalrt.driving.search import TRUE_TIME_TOL_S

    veh = aalrt.Vehicle.aalrt(regen_model="constant")
    seg, T = _cld()
    grid = dict(ds=2.0, dv=0.1)
    res = optimal_run(veh, seg, running_time_s=T, receptivity=receptivity, **grid)
    assert res.options["merged_sections"] > 0
    assert res.time_s <= T + TRUE_TIME_TOL_S
    rc = oracle.recost(veh, seg, res, receptivity)
    assert abs(rc.net_J - res.net_energy_J) <= 5e-4 * res.traction_energy_J
    lim = rc.limits
    assert lim["traction_over_effort"] <= 1e-6, lim
    assert lim["speed_over_limit"] <= 1e-6, lim
    assert lim["accel_over_limit"] <= 1e-6 and lim["decel_over_limit"] <= 1e-6, lim
    old = graph.MERGE_BEND
    try:
        graph.MERGE_BEND = False
        before = optimal_run(veh, seg, running_time_s=T, receptivity=receptivity, **grid)
    finally:
        graph.MERGE_BEND = old
    assert res.net_energy_J < before.net_energy_J - 5e-3 * res.traction_energy_J, (
        res.net_energy_J, before.net_energy_J)


def test_merged_section_grows_only_while_its_potential_is_small():
    """``_merge_short``: a run of 1 m pieces grows past MERGE_STEPS steps up to MERGE_BEND_M
    while |2 psi / M| of its forces' deviation stays within BEND_SHIFT_MAX; a bend stays
    exact at the section's ends (psi = 0 there, so its nodes are true speeds)."""
    from aalrt.driving.graph import BEND_SHIFT_MAX, _merge_short
    from aalrt.driving.track import bend_sections, track_pieces

    m = 1000.0
    bps = np.arange(0.0, 301.0, 1.0)
    level = np.zeros(300)
    b, merged = _merge_short(bps, 8.0, {0.0, 300.0}, 400.0, level, m)
    assert merged.all() and list(b) == [0.0, 300.0]  # no deviation: one section
    ramp = np.linspace(-1.0, 1.0, 300) * 40.0 * m  # F - mean: +/- 40 N/kg, psi grows ~ L^2
    b, merged = _merge_short(bps, 8.0, {0.0, 300.0}, 400.0, ramp, m)
    assert merged.all() and len(b) > 2
    for a_, b_ in zip(b[:-1], b[1:], strict=True):
        sl = slice(int(a_), int(b_))
        f = ramp[sl]
        x = bps[int(a_):int(b_) + 1]
        work = np.r_[0.0, np.cumsum(f)]
        psi = work - work[-1] * (x - x[0]) / (x[-1] - x[0])
        assert b_ - a_ <= 8.0 or 2 * np.max(np.abs(psi)) / m <= BEND_SHIFT_MAX + 1e-9
    seg, _ = _cld()
    veh = aalrt.Vehicle.aalrt()
    tp = track_pieces(seg, veh)
    bounds = np.array([0.0, 200.0, 350.0, 2400.0])
    bt = bend_sections(tp, bounds, np.array([False, True, False]))
    assert bt.psi(np.array([200.0, 350.0, 100.0, 1000.0])) == pytest.approx(0.0, abs=1e-6)
    assert abs(bt.psi(275.0)) > 1e3  # J: the transition's deviation as potential
    f_mean = bt.section_force[1]
    inside = (tp.start >= 200.0) & (tp.end <= 350.0)
    assert f_mean == pytest.approx(np.mean(tp.force[inside]), rel=1e-12)


# ------------------------------------------------------ boundary speeds (issue 18 part 2)
def test_boundary_speeds_default_to_standstill():
    veh = aalrt.Vehicle.aalrt()
    seg = PROFILES["constant"]
    a = optimal_run(veh, seg, running_time_s=90.0, **GRID)
    b = optimal_run(veh, seg, running_time_s=90.0, v_start=0.0, v_end=0.0, **GRID)
    assert a.net_energy_J == b.net_energy_J and a.time_s == b.time_s
    assert a.options["v_start_m_s"] == 0.0 == a.options["v_end_m_s"]


def test_boundary_speeds_are_met_and_costed():
    """A run entered at about 10 m/s and left at about 6 m/s (each the nearest grid speed,
    with a warning naming it): the path starts and ends there, meets the running time, its
    mechanical ledger closes with the kinetic-energy change, its re-costing agrees within
    0.05 %, and the grid's minimum running time is below the standstill-to-standstill one."""
    veh = aalrt.Vehicle.aalrt()
    seg = PROFILES["constant"]
    with pytest.warns(UserWarning, match=r"v_start=10 m/s is not a speed of the grid"):
        res = optimal_run(veh, seg, running_time_s=80.0, v_start=10.0, v_end=6.0, **GRID)
    v0, v1 = res.options["v_start_m_s"], res.options["v_end_m_s"]
    assert abs(v0 - 10.0) <= 0.5 * res.options["dv_m_s"] and abs(v1 - 6.0) <= 0.5 * res.options[
        "dv_m_s"]
    st = res.steps
    assert st.v_start.iloc[0] == pytest.approx(v0) and st.v_end.iloc[-1] == pytest.approx(v1)
    assert res.time_s <= 80.0 + 1e-6
    assert abs(res.ledger_residual_J()) <= 1e-9 * res.traction_work_J
    fine = res.recost()
    assert abs(fine["net_energy_J"] - res.net_energy_J) <= 5e-4 * res.traction_energy_J
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        t_moving = minimum_running_time(veh, seg, v_start=10.0, v_end=6.0, **GRID)
    assert t_moving < minimum_running_time(veh, seg, **GRID)


@pytest.mark.parametrize("kw", [dict(v_start=-1.0), dict(v_end=float("nan")),
                                dict(v_start=30.0)])
def test_boundary_speeds_out_of_range_are_refused(kw):
    veh = aalrt.Vehicle.aalrt()
    name = next(iter(kw))
    with pytest.raises(ValueError, match=rf"{name} must be a speed in \[0, 19.4444\] m/s"):
        optimal_run(veh, PROFILES["constant"], running_time_s=90.0, **kw, **GRID)


def _level(length=800.0):
    return Segment("A", "B", float(length), 0.0, 0, "forward", None)


def test_flat_out_from_speed_is_faster_and_meets_the_minimum_running_time():
    """flat_out entered at 10 m/s and left at 6 m/s (given exactly: no grid) starts and ends
    there and is faster than from standstill to standstill; the DP's minimum running time at
    the same boundary speeds (the grid's nearest) agrees with it within 0.5 %, the tolerance
    of test_driving.py::test_minimum_time_equals_flat_out for standstill runs."""
    veh = aalrt.Vehicle.aalrt()
    seg = _level()
    still = flat_out(veh, seg, ds=0.5)
    moving = flat_out(veh, seg, ds=0.5, v_start=10.0, v_end=6.0)
    st = moving.steps
    assert st.v_start.iloc[0] == 10.0 and st.v_end.iloc[-1] == 6.0
    assert moving.options["v_start_m_s"] == 10.0 and moving.options["v_end_m_s"] == 6.0
    assert moving.time_s < still.time_s
    assert flat_out(veh, seg, ds=0.5, v_start=10.0).time_s < still.time_s
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # 10 and 6 m/s are not grid speeds
        t_dp = minimum_running_time(veh, seg, ds=1.0, dv=0.05, v_start=10.0, v_end=6.0)
    assert t_dp == pytest.approx(moving.time_s, rel=5e-3)


def test_ledger_closes_with_nonzero_end_speeds():
    """With v_start != v_end the mechanical ledger closes only with the kinetic-energy change
    (a row of its own, M_ef (v_end^2 - v_start^2) / 2): for the DP's optimum and for
    flat_out; the work rows alone miss exactly that; summary() carries it, and summed over a
    trip of two consecutive runs (0 -> 8 m/s -> 0) it telescopes to zero."""
    veh = aalrt.Vehicle.aalrt()
    m = veh.effective_mass_kg
    seg = PROFILES["constant"]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        dp = optimal_run(veh, seg, running_time_s=80.0, v_start=10.0, v_end=6.0, **GRID)
    fo = flat_out(veh, seg, ds=0.5, v_start=10.0, v_end=6.0)
    for res in (dp, fo):
        v0, v1 = res.steps.v_start.iloc[0], res.steps.v_end.iloc[-1]
        led = res.ledger()
        dke = 0.5 * m * (v1**2 - v0**2)
        assert led.kinetic_change_J == pytest.approx(dke, rel=1e-12) and dke < -1e6
        assert abs(res.ledger_residual_J()) <= 1e-9 * res.traction_work_J
        works = led.drop(["traction_work_J", "kinetic_change_J"]).sum()
        assert led.traction_work_J - works == pytest.approx(dke, rel=1e-6)
        assert res.summary()["kinetic_change_MJ"] == pytest.approx(dke / 1e6, rel=1e-12)
    from aalrt.analysis.tradeoff import sum_trips

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # 8 m/s: the grid's nearest speed, the same in both
        first = optimal_run(veh, _level(600.0), time_penalty=4e4, v_end=8.0, **GRID)
        second = optimal_run(veh, _level(600.0), time_penalty=4e4, v_start=8.0, **GRID)
    rows = pd.DataFrame([dict(r.summary(), braking="optimal") for r in (first, second)])
    assert rows.kinetic_change_MJ.iloc[0] > 0.1
    trip = sum_trips(rows, "optimal")
    assert abs(float(trip.kinetic_change_MJ.iloc[0])) < 1e-9


@pytest.mark.parametrize("kw,match", [
    (dict(v_start=-1.0), r"v_start must be a speed in \[0, 19.4444\] m/s .*got -1.0"),
    (dict(v_end=float("nan")), r"v_end must be a speed in \[0, 19.4444\] m/s .*got nan"),
    (dict(v_start=30.0), r"v_start must be a speed in \[0, 19.4444\] m/s .*got 30.0"),
    # 100 m from standstill: full traction reaches about 11 m/s, not 19
    (dict(v_end=19.0), r"v_end=19 m/s cannot be reached .* must lie in \[0, \d+\.?\d*\] m/s"),
    (dict(v_start=19.0), r"v_start=19 m/s is too fast .* must lie in \[0, \d+\.?\d*\] m/s"),
])
def test_flat_out_refuses_bad_boundary_speeds(kw, match):
    veh = aalrt.Vehicle.aalrt()
    with pytest.raises(ValueError, match=match):
        flat_out(veh, _level(100.0), ds=0.5, **kw)


@pytest.mark.parametrize("receptivity", [1.0, 0.0])
def test_dp_and_nlp_agree_with_boundary_speeds(receptivity):
    """An 800 m level run entered at 10 m/s and left at 6 m/s (the DP grid's nearest speeds,
    which the NLP takes from the DP's result), constant model, 1.1 x flat-out's time: the
    collocation NLP (200 intervals, from its own guess and from the DP's profile, the better
    kept; at receptivity 0 from the DP's profile only) and the DP at 1 m / 0.05 m/s agree
    within 0.5 % of the larger of |net| and the kinetic energy at line speed -- the bound of
    test_driving.py::test_collocation_nlp_agrees for standstill runs (measured 0.10 % at
    receptivity 1, 0.05 % at 0, the DP above; 0.15 % and 0.19 % on the 0.05 m/s costing
    lattice with 48-step edges)."""
    pytest.importorskip("casadi")
    from aalrt.driving import optimal_run_nlp

    veh = aalrt.Vehicle.aalrt(regen_model="constant")
    seg = _level()
    T = 1.1 * flat_out(veh, seg, ds=0.5, v_start=10.0, v_end=6.0).time_s
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        dp = optimal_run(veh, seg, running_time_s=T, receptivity=receptivity, ds=1.0,
                         dv=0.05, v_start=10.0, v_end=6.0)
    v0, v1 = dp.options["v_start_m_s"], dp.options["v_end_m_s"]
    best = None
    starts = [(None, dict(v_start=v0, v_end=v1)), (dp, {})]
    if receptivity == 0.0:  # its own guess takes IPOPT ~10-20 s here; the warm start ~1 s
        starts = starts[1:]
    for init, kw in starts:
        nlp = optimal_run_nlp(veh, seg, dp.time_s, receptivity, initial=init,
                              smoothing_W=100.0, **kw)
        assert nlp["v"][0] == pytest.approx(v0, abs=1e-9)
        assert nlp["v"][-1] == pytest.approx(v1, abs=1e-9)
        if nlp["status"] == "Solve_Succeeded" and (
                best is None or nlp["net_energy_J"] < best["net_energy_J"]):
            best = nlp
    assert best is not None
    assert best["time_s"] == pytest.approx(dp.time_s, rel=1e-6)
    assert best["kinetic_change_J"] == pytest.approx(dp.kinetic_change_J, rel=1e-12)
    scale = max(abs(dp.net_energy_J), veh.kinetic_energy_at_line_speed_J)
    assert abs(best["net_energy_J"] - dp.net_energy_J) <= 5e-3 * scale


def test_nlp_refuses_bad_boundary_speeds():
    pytest.importorskip("casadi")
    from aalrt.driving import optimal_run_nlp

    veh = aalrt.Vehicle.aalrt(regen_model="constant")
    seg = _level()
    with pytest.raises(ValueError, match=r"v_end must be a speed in \[0, 19.4444\] m/s"
                                         r".*got 25.0"):
        optimal_run_nlp(veh, seg, 70.0, v_end=25.0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        dp = optimal_run(veh, seg, time_penalty=4e4, v_start=8.0, **GRID)
    with pytest.raises(ValueError, match=r"v_start=10.0 m/s differs from the initial guess's "
                                         r"8\.0\d* m/s"):
        optimal_run_nlp(veh, seg, dp.time_s, initial=dp, v_start=10.0)
    # (profiled runs are taken since issue 18 part 4: tests/driving/test_nlp_profile.py)


def test_an_early_result_says_so_and_a_string_time_is_refused():
    """Issue 19 part 5: optimal_run(running_time_s=600) on Ayat-2 -> Ayat-1 returns a
    560.7 s run (the front is flat there, the gap criterion is met): it must say so."""
    import warnings

    import aalrt

    veh, seg = aalrt.Vehicle.aalrt(), aalrt.Line.aalrt().segment("Ayat-2", "Ayat-1")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        r = aalrt.optimal_run(veh, seg, 600.0)
    if 600.0 - r.time_s > 0.6:   # early beyond 1e-3 of the target
        assert any("s early" in str(w.message) and "running_time_s=600" in str(w.message)
                   for w in caught)
    for bad in ("600", True, -5.0, float("nan")):
        with pytest.raises(ValueError, match="running_time_s must be a number of seconds"):
            aalrt.optimal_run(veh, seg, bad)


def test_a_slow_descent_is_judged_on_its_gross_energy():
    """Legehar -> Meskel square-1 at 127 s (default grid, physical model) draws 10 / 43 kJ of
    traction and uses 19.0 / 4.9 MJ of regenerated energy (receptivity 1 / 0), and no
    CostingWarning: at receptivity 1 its path re-costs within 1 J of its net energy at 0.1,
    0.025 and 0.005 m steps (measured -0.002 / -0.03 / -0.15 J); at receptivity 0 about 21 J
    above, the same at every step (20.6 / 20.8 / 21.3 J: the DP's, not the re-costing's; not
    traced), 0.048 % of the traction energy and 0.0004 % of the gross (the larger of the two,
    :data:`aalrt.driving.COSTING_TOL`). History: before the re-costing cut its steps at every
    0.05 m/s (0.01 below 3 m/s, ``track.FINE_DV``) its own 0.1 m step put it 47 / 39 J above,
    0.46 % of the traction energy at receptivity 1, which falsely warned while the warning was
    scaled by the traction energy alone; at receptivity 0 it was 1.45 kJ before the
    auxiliaries' share was integrated along each lattice piece (``graph._Lattice._kink``)."""
    from aalrt.driving import CostingWarning

    veh = aalrt.Vehicle.aalrt()
    seg = aalrt.Line.aalrt().segment("Legehar", "Meskel square-1")
    for r in (1.0, 0.0):
        with warnings.catch_warnings():
            warnings.simplefilter("error", CostingWarning)
            warnings.simplefilter("ignore", UserWarning)  # the early-arrival note, if any
            res = aalrt.optimal_run(veh, seg, 127.0, receptivity=r)
        gaps = [res.recost(step_m=h)["net_energy_J"] - res.net_energy_J
                for h in (0.1, 0.025, 0.005)]
        assert res.traction_energy_J < 0.01 * res.regen_used_J
        if r == 1.0:
            assert max(map(abs, gaps)) < 1.0, gaps
        else:
            assert all(0.0 < g < 100.0 for g in gaps), gaps
            assert max(gaps) - min(gaps) < 2.0, gaps  # the re-costing has converged
            assert 100 * gaps[0] / res.regen_used_J < 0.05  # of the gross energy


@pytest.mark.parametrize("model", ["constant", "physical"])
def test_the_auxiliaries_share_is_integrated_along_each_curve_piece(model):
    """Every piece of the auxiliaries'-power and electric-limit curves of a lattice at
    receptivity 0.3 (the 48 per mille descent's track force) uses what 2,000 sub-steps of it
    use, each with its own mean speed for the power (to 1e-6 of the piece's regenerated
    energy), but for the lowest pieces under the physical model, where the no-load loss cuts
    the power at 0 and the piece keeps its mean power (under 1 J off); costed at its mean
    power alone (the former costing) the slow pieces of the auxiliaries' curve are off by
    more than 1e-4 of theirs."""
    from aalrt.driving import graph as G
    from aalrt.physics.blending import regen_power
    from aalrt.physics.resistance import grade_resistance

    veh = aalrt.Vehicle.aalrt(regen_model=model)
    g = -math.degrees(math.atan(0.048))
    lat = G._Lattice(veh, 0.05, 200, g, float(grade_resistance(g, veh)), 0.0, 0.3)
    assert lat.aux is not None and lat.el is not None
    n = 2000
    for cv in (lat.aux, lat.el):
        e, u, w, d = cv["piece"], cv["u"], cv["w"], cv["d"]
        sel = np.flatnonzero(~cv["bad"] & (e["regen"] > 0))
        assert sel.size > 20
        u_, w_, d_ = u[sel], w[sel], d[sel]
        q = np.arange(n)
        ua = np.sqrt(u_[:, None]**2 + (w_[:, None]**2 - u_[:, None]**2) * q / n)
        wb = np.sqrt(u_[:, None]**2 + (w_[:, None]**2 - u_[:, None]**2) * (q + 1) / n)
        idx = np.repeat(sel, n)
        fine = lat._step(ua.ravel(), wb.ravel(), np.repeat(d_ / n, n), lat.mid, idx=idx)
        used = fine["used"].reshape(sel.size, n).sum(axis=1)
        regen = fine["regen"].reshape(sel.size, n).sum(axis=1)
        # where the physical model's no-load loss cuts the power at 0 at one end (the
        # lowest speeds) the power is not affine and the piece keeps its mean power
        brake = np.maximum(-e["force"][sel], 0.0)
        cut = (regen_power(e["electric_force"][sel], brake, np.minimum(u_, w_), 0.0, veh) <= 0
               ) & (model == "physical")
        assert cut.sum() <= 2
        np.testing.assert_allclose(regen[~cut], e["regen"][sel][~cut], rtol=1e-9)
        err = np.abs(used - e["used"][sel])
        assert np.all(err[~cut] <= 1e-6 * regen[~cut] + 1e-9 * regen.max()), err.max()
        assert np.all(err[cut] < 1.0)  # [J]
        if cv is lat.aux:
            mean, p_aux = e["regen"][sel], veh.aux_power_W * e["dt"][sel]
            old_used = np.minimum(mean, p_aux) + 0.3 * np.maximum(mean - p_aux, 0)
            assert np.max(np.abs(old_used - used) / regen) > 1e-4


def test_a_result_cheaper_than_its_own_path_says_so(monkeypatch):
    """A result that reports less than its path re-costed every 0.1 m costs (past issue 18's
    0.05 %, of the larger of the traction energy and the regenerated energy used) says so: a
    CostingWarning naming the run, both energies and the scale. The case: the former clothoid
    costing (``track.CLOTHOID_BEND = False``: the curve force at its mean over 50 m pieces,
    v^2 linear) on the example line at 1 m / 0.05 m/s, measured: Ridge -> Market 12.6 kJ
    below (2.1 % of its 0.60 MJ of traction, 0.23 % of its 5.5 MJ used), Market -> Ridge
    11.0 kJ (0.084 % of its 13.1 MJ of traction). At 4 m / 0.2 m/s Ridge -> Market is 1.2 kJ
    below: 0.19 % of its traction, which ``summary()["recost_diff_pct"]`` shows, but 0.022 %
    of its gross energy, so no warning. The default costing (exact inside clothoids) gives
    none, nor a recost_diff_pct above 0.05 %."""
    import aalrt.driving.track as track
    from aalrt.driving import CostingWarning

    line = aalrt.Line.from_file(aalrt.io.vehicle.data_dir() / "lines" / "example_ttobench.json")
    veh = aalrt.Vehicle.aalrt()
    with monkeypatch.context() as mp:
        mp.setattr(track, "CLOTHOID_BEND", False)
        for a, b, of in (("Ridge", "Market", "the regenerated energy used"),
                         ("Market", "Ridge", "the traction energy")):
            with pytest.warns(CostingWarning, match=rf"{a} -> {b}: the DP's net energy .* "
                              rf"% of {of} below"):
                res = aalrt.optimal_run(veh, line.segment(a, b), 80.0, ds=1.0, dv=0.05)
            assert res.summary()["recost_diff_pct"] > 0.05
        with warnings.catch_warnings():
            warnings.simplefilter("error", CostingWarning)
            res = aalrt.optimal_run(veh, line.segment("Ridge", "Market"), 80.0, ds=4.0, dv=0.2)
        assert res.summary()["recost_diff_pct"] > 0.1
    for a, b in (("Ridge", "Market"), ("Market", "Ridge")):
        with warnings.catch_warnings():
            warnings.simplefilter("error", CostingWarning)
            res = aalrt.optimal_run(veh, line.segment(a, b), 80.0, ds=4.0, dv=0.2)
        assert abs(res.summary()["recost_diff_pct"]) <= 0.05
