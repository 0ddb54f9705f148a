"""CBR and the exact DP optimum: optimality, brute force, convergence, the closed form."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

import aalrt
from aalrt.braking.solvers import solve_dp

VEH = aalrt.Vehicle.aalrt(regen_model="thesis")  # these tests pin the thesis's model
SIX = aalrt.thesis_results().query("table < 4.4")
PAIRS = list(zip(SIX.from_station, SIX.to_station, strict=True))
ACCOUNTINGS = ["thesis", "force-balance"]


@pytest.mark.parametrize("accounting", ACCOUNTINGS)
@pytest.mark.parametrize("pair", PAIRS, ids=lambda p: f"{p[0]}->{p[1]}")
def test_dp_at_least_cbr(pair, accounting):
    # without jerk coupling CBR is feasible and on the DP's grid
    p = aalrt.thesis_problem(*pair, accounting=accounting, jerk_limit=None)
    assert aalrt.solve(p, "dp").energy_J >= aalrt.solve(p, "cbr").energy_J * (1 - 1e-12)
    # with it, CBR is feasible only if braking is already at full rate (a0 = a_max)
    pj = aalrt.thesis_problem(*pair, accounting=accounting, a0=1.0)
    cbr = aalrt.solve(pj, "cbr")
    assert cbr.feasible
    assert aalrt.solve(pj, "dp").energy_J >= cbr.energy_J * (1 - 1e-12)


def test_cbr_reports_onset_jerk_violation():
    r = aalrt.solve(aalrt.thesis_problem("Ayat-2", "Ayat-1"), "cbr")
    assert not r.feasible and r.violations[0].startswith("step 1: |jerk|")
    assert r.max_jerk > 2


@pytest.mark.parametrize("accounting", ACCOUNTINGS)
@pytest.mark.parametrize("grad", [0.00905, -0.491, 2.767])
def test_dp_without_jerk_equals_per_step_brute_force(grad, accounting):
    p = aalrt.BrakingProblem(VEH, grad, accounting=accounting, jerk_limit=None)
    dp = solve_dp(p, levels=401, refine=False)
    # same grid: exactly the per-step maximum
    grid = p.a_lower[:, None] + (p.a_upper - p.a_lower)[:, None] * np.linspace(0, 1, 401)
    assert dp.energy_J == pytest.approx(p.step_energy(grid).max(axis=1).sum(), rel=1e-12)
    # a 20,001-level brute force per step: within the 401-level grid's resolution
    fine = p.a_lower[:, None] + (p.a_upper - p.a_lower)[:, None] * np.linspace(0, 1, 20001)
    assert dp.energy_J == pytest.approx(p.step_energy(fine).max(axis=1).sum(), rel=1e-4)


@pytest.mark.parametrize("accounting", ACCOUNTINGS)
@pytest.mark.parametrize("pair", PAIRS, ids=lambda p: f"{p[0]}->{p[1]}")
def test_grid_convergence_without_jerk(pair, accounting):
    e = [solve_dp(aalrt.thesis_problem(*pair, accounting=accounting, jerk_limit=None,
                                       n_steps=n), levels=lv).energy_J
         for n, lv in ((100, 401), (200, 801))]
    assert abs(e[1] / e[0] - 1) < 5e-4


def test_grid_convergence_with_jerk_needs_fine_speed_steps():
    """The jerk-limited brake onset spans ~0.1 m/s of speed; at N = 100 it hides inside the
    first step, so N = 100 overestimates the optimum of the steep climb by 0.5 %. By
    N = 800 -> 1600 the change is under 0.05 %."""
    pair = ("Meskel square-1", "Legehar")
    e = {n: solve_dp(aalrt.thesis_problem(*pair, accounting="force-balance", n_steps=n),
                     levels=4 * n + 1).energy_J for n in (100, 800, 1600)}
    assert abs(e[1600] / e[800] - 1) < 5e-4
    assert 1e-3 < e[100] / e[1600] - 1 < 1e-2


def test_dp_respects_jerk_and_decel_limits():
    for pair in PAIRS:
        r = aalrt.solve(aalrt.thesis_problem(*pair, accounting="force-balance"), "dp")
        assert r.feasible, r.violations
        assert r.max_jerk <= 2.0 + 1e-9 and r.max_decel <= 1.0


@pytest.mark.parametrize("accounting", ACCOUNTINGS)
@pytest.mark.parametrize("alpha", [0.5, 0.65, 0.8])
def test_closed_form_optimum_a_equals_alpha_at_high_speed(alpha, accounting):
    """Power-limited electric brake + eta = exp(-alpha/a) -> optimal a = alpha."""
    veh = aalrt.Vehicle.aalrt(regen_alpha=alpha, regen_model="thesis")
    p = aalrt.BrakingProblem(veh, 0.0, accounting=accounting, jerk_limit=None)
    r = solve_dp(p, levels=801)
    fast = r.profile[r.profile.v_start > 14]
    spacing = (1.0 - p.a_lower.min()) / 800
    assert_allclose(fast["decel"], alpha, atol=spacing)
    assert np.all(fast["regen_force"] >= p.f_max[: len(fast)] * 0.999 - p.resistance[: len(fast)])


def test_distance_limit_by_lagrange_multiplier():
    free = aalrt.solve(aalrt.BrakingProblem(VEH, 0.0), "dp")
    limited = aalrt.solve(aalrt.BrakingProblem(VEH, 0.0, max_distance_m=230.0), "dp")
    assert free.distance_m > 230
    assert limited.distance_m <= 230 and limited.distance_m > 229
    assert limited.energy_J < free.energy_J
    assert limited.options["lagrange_multiplier"] > 0
    assert 0 <= limited.options["duality_gap_bound_J"] < 1e-4 * limited.energy_J
    with pytest.raises(aalrt.InfeasibleBrakingError, match="shortest braking distance"):
        aalrt.solve(aalrt.BrakingProblem(VEH, 0.0, max_distance_m=100.0), "dp")


def test_unknown_method():
    allowed = r"\['abc', 'cbr', 'cbr-ramp', 'dp', 'iabc'\]"
    with pytest.raises(ValueError, match=r"method must be one of " + allowed):
        aalrt.solve(aalrt.BrakingProblem(VEH, 0.0), "ga")


def test_cbr_decel_option_and_errors():
    p = aalrt.BrakingProblem(VEH, 2.767)
    assert aalrt.solve(p, "cbr", decel=0.8).max_decel == 0.8
    with pytest.raises(aalrt.InfeasibleBrakingError, match="coasting bound"):
        aalrt.solve(p, "cbr", decel=0.3)
    with pytest.raises(aalrt.InfeasibleBrakingError, match="exceeds the deceleration limit"):
        aalrt.solve(p, "cbr", decel=1.5)
