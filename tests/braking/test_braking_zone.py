"""The braking zone of a profiled run is where the solver's braking happens (issue 19, part 7).

The speed-step model (section 2.2) used to take the gradient over the full-rate braking
distance, 1.02 v0^2 / (2 a_max), while its optimum brakes over a longer stretch where the
track differs: the reported energy was that of a track the train is not on. ``solve`` now
re-takes the track of every speed step where that step of the solution lies until the two
agree (:func:`aalrt.braking.solvers.solve`, Notes). The test track is level for the last 200 m
before the stop and climbs at 30 permil before that: the full-rate zone from 70 km/h
(193 m) is level, the optimum brakes over about 300 m, partly on the climb.
"""

import dataclasses
import json
import warnings
from pathlib import Path

import numpy as np
import pytest

import aalrt
import aalrt.driving.run
from aalrt.braking import step_track
from aalrt.braking.solvers import ZoneConvergenceWarning, solve_cbr, solve_dp
from aalrt.io.line import Profile
from aalrt.physics.blending import electric_brake_limit, regen_power
from aalrt.physics.resistance import running_resistance

VEH = aalrt.Vehicle.aalrt()  # physical blending
L, BREAK_M, CLIMB = 1500.0, 1300.0, 30.0  # run [m], where the level starts [m], permil
TTOBENCH = Path("/work/shared/ttobench")
FAST_BEES = dict(max_iter=20)  # a short colony: these tests are about the zone, not IABC


@pytest.fixture(scope="module")
def seg(tmp_path_factory):
    raw = {"metadata": {"id": "step", "library version": "TTOBench v1.5"},
           "stops": {"unit": "m", "values": [0.0, L]},
           "speed limits": {"units": {"position": "m", "velocity": "km/h"},
                            "values": [[0.0, 70]]},
           "gradients": {"units": {"position": "m", "slope": "permil"},
                         "values": [[0.0, CLIMB], [BREAK_M, 0.0]]}}
    p = tmp_path_factory.mktemp("zone") / "step.json"
    p.write_text(json.dumps(raw))
    return aalrt.Line.from_file(p).segment("stop 1", "stop 2")


@pytest.fixture(scope="module")
def problem(seg):
    return aalrt.BrakingProblem.from_segment(VEH, seg)


def local_slope(a, b):
    """Mean slope (tan) of the test track on [a, b], from its definition. [-]"""
    climb = np.clip(np.minimum(b, BREAK_M) - a, 0.0, None)
    return CLIMB / 1e3 * climb / (b - a)


def recost(result):
    """Energy of a result's profile on the test track where each of its steps lies, computed
    here from the profile's own distances and the track's definition. [J]"""
    p, prof = result.problem, result.profile
    ds, a = prof.ds.to_numpy(), prof.decel.to_numpy()
    end = L - (np.cumsum(ds[::-1])[::-1] - ds)
    theta = np.arctan([local_slope(s - d, s) for s, d in zip(end, ds, strict=True)])
    v = 0.5 * (prof.v_start.to_numpy() + prof.v_end.to_numpy())
    r = running_resistance(v, VEH) + VEH.mass_kg * VEH.g * np.sin(theta)
    f_b = VEH.effective_mass_kg * a - r
    f_max = electric_brake_limit(v, np.degrees(theta), VEH)
    f_eb = np.clip(f_b, 0.0, np.minimum(f_max, VEH.effective_mass_kg * p.decel_limit))
    dv = prof.v_start.to_numpy() - prof.v_end.to_numpy()
    return float(np.sum(regen_power(f_eb, f_b, v, a, VEH) * dv / a))


def test_the_old_zone_is_wrong_on_the_stepped_track(problem):
    """Without the fixed point: the problem sees the level full-rate zone, the DP's optimum
    brakes far beyond it, up the climb, and its energy there is 16 % lower."""
    assert problem.zone["zone_m"] == pytest.approx(1.02 * (70 / 3.6) ** 2 / 2)  # 192.8 m
    assert problem.gradient_deg == 0.0 and problem.zone["start_m"] > BREAK_M
    old = solve_dp(problem)  # the method alone, on the zone's constant gradient
    assert old.distance_m > L - BREAK_M + 100  # 389 m: 189 m of it on the climb
    where = recost(old)
    assert old.energy_J / where - 1 > 0.10  # 8.83 MJ reported, 7.62 MJ where it brakes


@pytest.fixture(scope="module")
def coarse(seg):
    """30 speed steps: the bee colonies run one colony per step."""
    return aalrt.BrakingProblem.from_segment(VEH, seg, n_steps=30)


@pytest.mark.parametrize("method", ["cbr", "cbr-ramp", "dp", "iabc"])
def test_every_solver_brakes_in_the_zone_it_was_given(problem, coarse, method):
    opts = FAST_BEES if method == "iabc" else {}
    problem = coarse if method == "iabc" else problem
    with warnings.catch_warnings():
        warnings.simplefilter("error", ZoneConvergenceWarning)
        r = aalrt.solve(problem, method, **opts)
    info = r.options["zone"]
    assert info["converged"]
    zone = r.problem.zone  # the zone reported is the stretch the solution brakes over
    assert zone["zone_m"] == pytest.approx(r.distance_m, rel=1e-12)
    assert zone["start_m"] == pytest.approx(L - r.distance_m, rel=1e-12)
    assert zone["track_gradient_deg"] == pytest.approx(
        np.degrees(np.arctan(local_slope(L - r.distance_m, L))), rel=1e-9)
    # each step's gradient is the track's under that step of the solution
    ds = r.profile.ds.to_numpy()
    end = L - (np.cumsum(ds[::-1])[::-1] - ds)
    expect = np.degrees(np.arctan([local_slope(s - d, s) for s, d in zip(end, ds, strict=True)]))
    np.testing.assert_allclose(r.problem.step_gradient_deg, expect, rtol=0, atol=1e-9)
    # the energy re-costed here with the local gradient is the energy reported
    assert r.energy_J == pytest.approx(recost(r), rel=1e-9)
    led = r.ledger()
    assert led.ke_released_J == pytest.approx(led.drop(["ke_released_J", "regen_energy_J",
                                                        "conversion_loss_J"]).sum(), rel=1e-9)
    if method != "iabc":  # deterministic: the track the solver used is the one it lies on
        assert info["track_gap_deg"][-1] <= aalrt.braking.solvers.ZONE_TOL_DEG
    else:  # the bee colonies: the energy it saw is the energy where it brakes
        assert info["energy_gap_rel"][-1] <= aalrt.braking.solvers.ZONE_RTOL


def test_dp_fixed_point_is_the_optimum_on_its_own_track(problem):
    """The DP's result is (to its tolerance) the optimum of the problem whose every step
    lies where the result's does, and that optimum brakes where it says."""
    r = aalrt.solve(problem, "dp")
    again = solve_dp(r.problem.on_track(r.profile.ds.to_numpy()))
    assert again.energy_J == pytest.approx(r.energy_J, rel=aalrt.braking.solvers.DP_RTOL)
    assert again.distance_m == pytest.approx(r.distance_m, abs=0.5)
    # the numbers of the module docstring: 192.8 m zone, ~305 m braking, 16 % below the
    # 8.83 MJ the level zone gave
    assert 290 < r.distance_m < 320
    assert r.problem.zone["track_gradient_deg"] > 0.5  # 105 m of 305 m at 1.72 deg
    assert r.energy_J / solve_dp(problem).energy_J - 1 == pytest.approx(-0.162, abs=0.01)


def test_iabc_seeds_each_run_the_fixed_point(coarse):
    study = aalrt.solve(coarse, "iabc", seeds=range(2), **FAST_BEES)
    assert len(study.results) == 2
    for r in study.results:
        assert r.options["zone"]["converged"]
        assert r.energy_J == pytest.approx(recost(r), rel=1e-9)


def test_no_convergence_warns_and_still_costs_where_it_brakes(problem):
    with pytest.warns(ZoneConvergenceWarning, match=r"stop 1 -> stop 2: the braking zone did "
                      r"not settle within zone_max_iter=1 solves \(dp\)"):
        r = aalrt.solve(problem, "dp", zone_max_iter=1)
    assert not r.options["zone"]["converged"] and r.options["zone"]["iterations"] == 1
    assert r.energy_J == pytest.approx(recost(r), rel=1e-9)  # never the level zone's number
    with pytest.raises(ValueError, match="zone_max_iter"):
        aalrt.solve(problem, "dp", zone_max_iter=0)
    with pytest.raises(ValueError, match="zone_tol_deg"):
        aalrt.solve(problem, "dp", zone_tol_deg=-1)


def test_an_unsettled_zone_returns_a_drivable_iterate_or_says_none_is(problem):
    """Where the fixed point stops unsettled and its last profile breaks a bound on the track
    where it brakes (here a deceleration below the coasting bound: it would need traction,
    negative friction work), solve returns the best iterate that is drivable there, or flags
    the result infeasible and says so -- never a negative-friction energy as a result."""
    from aalrt.braking import BrakingResult
    from aalrt.braking.solvers import _solve_zone

    calls = []

    def undrivable(p):  # the DP's optimum with its first three steps (on the 30 permil
        a = solve_dp(p).decel.copy()  # climb) braking at 0.05 m/s^2, below what the climb
        a[:3] = 0.05                  # alone decelerates the train by
        return BrakingResult(p, a, "dp")

    def run(p, **kw):  # solve 1: the DP's optimum; later solves: undrivable
        calls.append(1)
        return solve_dp(p) if len(calls) == 1 else undrivable(p)

    with pytest.warns(ZoneConvergenceWarning, match=r"the best drivable iterate \(solve 1 of "
                      r"3\) is returned"):
        r = _solve_zone(problem, run, {}, 3, 1e-12)
    assert r.feasible and r.options["zone"]["returned_solve"] == 1
    assert float(r.profile.friction_work_J.min()) >= -1e-6

    with pytest.warns(ZoneConvergenceWarning, match="no iterate is drivable where it brakes "
                      r"\(step 1: decel 0.0500 < coasting bound"):
        r = _solve_zone(problem, lambda p, **kw: undrivable(p), {}, 2, 1e-12)
    assert not r.feasible and r.violations


def test_a_given_zone_is_kept(seg):
    """zone_m given: the user's zone, solved once (what the old set-up did)."""
    p = aalrt.BrakingProblem.from_segment(VEH, seg, zone_m=150.0)
    assert not p.zone_from_solution
    r = aalrt.solve(p, "dp")
    assert "zone" not in r.options and r.energy_J == solve_dp(p).energy_J


def test_constant_track_solves_once_and_matches_the_thesis_set_up():
    """Table A.1 runs are untouched; a constant profile converges on its first solve to
    the constant problem's numbers."""
    seg = aalrt.Line.aalrt().segment("Meskel square-1", "Legehar")
    p = aalrt.BrakingProblem.from_segment(VEH, seg)
    assert not p.zone_from_solution
    for m in ("cbr", "dp"):
        r = aalrt.solve(p, m)
        assert "zone" not in r.options
        assert r.energy_J == (solve_cbr(p) if m == "cbr" else solve_dp(p)).energy_J
    prof = dataclasses.replace(seg, profile=Profile.constant(seg.length_m, seg.gradient_deg))
    q = aalrt.BrakingProblem.from_segment(VEH, prof, v0=p.v0)
    r = aalrt.solve(q, "dp")
    assert r.options["zone"]["iterations"] == 1 and r.options["zone"]["converged"]
    assert r.energy_J == pytest.approx(solve_dp(p).energy_J, rel=1e-12)


def test_simulated_run_reports_the_zone_it_brakes_over(seg):
    run = aalrt.driving.run.simulate_run(VEH, seg, "dp")
    assert run.zone["zone_m"] == pytest.approx(run.braking.distance_m, rel=1e-12)
    assert run.distance_m == pytest.approx(L)
    assert run.braking.energy_J == pytest.approx(recost(run.braking), rel=1e-9)
    led = run.ledger()
    assert led.traction_work_J == pytest.approx(led.drop("traction_work_J").sum(), rel=1e-9)


def test_per_step_track_of_the_problem():
    """A per-step gradient is the thesis's set-up step by step; bad shapes are refused."""
    a = aalrt.BrakingProblem(VEH, 1.0, v0=15.0, n_steps=20)
    b = aalrt.BrakingProblem(VEH, np.full(20, 1.0), v0=15.0, n_steps=20)
    np.testing.assert_allclose(b.resistance, a.resistance, rtol=1e-15)
    assert solve_dp(b).energy_J == pytest.approx(solve_dp(a).energy_J, rel=1e-12)
    with pytest.raises(ValueError, match=r"gradient_deg must be one number or one per speed "
                                         r"step \(n_steps=20\), got shape \(3,\)"):
        aalrt.BrakingProblem(VEH, [0.0, 1.0, 2.0], v0=15.0, n_steps=20)
    with pytest.raises(ValueError, match=r"tunnel_fraction must lie in \[0, 1\]"):
        aalrt.BrakingProblem(VEH, 0.0, v0=15.0, n_steps=20, tunnel_fraction=2.0)
    with pytest.raises(ValueError, match="on_track needs a problem set up on a run with a "
                                         "track profile"):
        a.on_track(np.ones(20))


def test_step_track_and_on_track_errors(seg, problem):
    t = step_track(VEH, seg, [100.0, 150.0])
    np.testing.assert_allclose(t["start_m"], [L - 250, L - 150])
    np.testing.assert_allclose(np.tan(np.radians(t["gradient_deg"])), [0.5 * 0.03, 0.0],
                               atol=1e-15)
    with pytest.raises(ValueError, match=r"exceed the run stop 1 -> stop 2 \(1500 m\)"):
        step_track(VEH, seg, [1000.0, 600.0])
    with pytest.raises(ValueError, match="finite step distances"):
        step_track(VEH, seg, [1.0, np.nan])
    with pytest.raises(ValueError, match=r"one step distance per speed step \(n_steps=100\)"):
        problem.on_track(np.ones(5))


@pytest.mark.skipif(not (TTOBENCH / "tracks" / "CH_StGallen_Wil.json").exists(),
                    reason="TTOBench files not present")
def test_stgallen_wil_return_run():
    """A real line: into St. Gallen the full-rate zone (433 m, -0.035 deg equivalent) is
    on the descent, the DP's optimum brakes over 655 m, reaching the climb before it; where
    the solution brakes it regenerates 5 % less than the full-rate zone's number."""
    line = aalrt.Line.from_file(TTOBENCH / "tracks" / "CH_StGallen_Wil.json")
    train = aalrt.Vehicle.from_file(TTOBENCH / "trains" / "CH_Stadler_KISS_SBB.json")
    seg = line.segment("stop 2", "stop 1")
    p = aalrt.BrakingProblem.from_segment(train, seg)
    old = solve_dp(p)
    r = aalrt.solve(p, "dp")
    assert r.options["zone"]["converged"]
    assert r.problem.zone["zone_m"] == pytest.approx(r.distance_m)
    assert r.distance_m > p.zone["zone_m"] + 100
    assert r.energy_J / old.energy_J - 1 == pytest.approx(-0.053, abs=0.01)
