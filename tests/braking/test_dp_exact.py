"""The DP is exact to DP_RTOL: no feasible profile of another method beats it (issue 10).

Each case is one the issue found the 401-level grid DP beaten on: IABC on the thesis's runs,
a jerk limit of 0.01 m/s^3 (ramps finer than the grid), 1e-9 m/s^3 (no grid level reachable)
and decel_limit=10 (a grid too coarse around alpha). Checked under the thesis's regeneration
model (where the issue measured them) and the default physical model.
"""

import numpy as np
import pytest

import aalrt
from aalrt.braking.solvers import DP_RTOL, solve_dp

PAIRS = list(zip(aalrt.thesis_results().query("table < 4.4").from_station,
                 aalrt.thesis_results().query("table < 4.4").to_station, strict=True))
MODELS = [("thesis", "thesis"), ("thesis", "force-balance"), ("physical", "force-balance")]


def problem(pair, model, accounting, **kw):
    return aalrt.thesis_problem(*pair, accounting=accounting, regen_model=model, **kw)


def assert_not_beaten(dp, other):
    """``other`` (a feasible result of any method) does not beat the DP by more than DP_RTOL."""
    assert dp.feasible, dp.violations
    if other.feasible:
        assert other.energy_J <= dp.energy_J * (1 + DP_RTOL) + 1e-9, (
            f"{other.method} {other.energy_J:.6f} J beats the DP {dp.energy_J:.6f} J by "
            f"{other.energy_J / dp.energy_J - 1:.2e}")


@pytest.mark.parametrize("model,accounting", MODELS, ids=lambda x: x)
@pytest.mark.parametrize("pair", PAIRS, ids=lambda p: f"{p[0]}->{p[1]}")
def test_iabc_never_beats_the_dp_on_the_thesis_runs(pair, model, accounting):
    p = problem(pair, model, accounting)
    dp = aalrt.solve(p, "dp")
    # the thesis's IABC settings; under the physical model fewer cycles keep the test fast
    opts = {} if accounting == "thesis" else {"max_iter": 40}
    study = aalrt.solve(p, "iabc", seeds=range(2 if accounting == "thesis" else 1), **opts)
    for r in study.results:  # every seed, so the mean too
        assert_not_beaten(dp, r)
    for method in ("cbr", "cbr-ramp"):
        assert_not_beaten(dp, aalrt.solve(p, method))
    # the refinement is what closes the gap: the 401-level grid alone is beaten
    coarse = solve_dp(p, refine=False)
    assert dp.energy_J >= coarse.energy_J
    assert dp.options["refined_gain_J"] == pytest.approx(dp.energy_J - coarse.energy_J,
                                                         rel=1e-9, abs=1e-6)


@pytest.mark.parametrize("model,accounting", MODELS, ids=lambda x: x)
def test_jerk_limit_0_01_dp_follows_the_ramp(model, accounting):
    """J = 0.01 m/s^3: the issue's grid DP gave 1.116 MJ where IABC found 1.331 MJ."""
    p = problem(PAIRS[0], model, accounting, jerk_limit=0.01)
    dp = aalrt.solve(p, "dp")
    iabc = aalrt.solve(p, "iabc", seed=0, max_iter=30)
    assert iabc.feasible
    assert_not_beaten(dp, iabc)
    assert_not_beaten(dp, aalrt.solve(p, "cbr-ramp"))
    # a ramp at the jerk limit from a0 is feasible: the DP is at least as good
    ramp, prev = np.empty(p.n_steps), p.a0
    for k in range(p.n_steps):
        ramp[k] = prev = p.jerk_bounds(k, prev)[1]
    assert not p.check_profile(ramp)
    assert dp.energy_J >= p.energy(ramp) * (1 - 1e-12)


@pytest.mark.parametrize("model,accounting", MODELS, ids=lambda x: x)
def test_jerk_limit_1e_9_is_feasible(model, accounting):
    """A constant a = a0 profile meets J = 1e-9 on a gentle climb; the DP must not say
    infeasible (the grid alone had no level within 1e-10 m/s^2 of a0)."""
    p = problem(PAIRS[0], model, accounting, jerk_limit=1e-9)
    const = np.full(p.n_steps, p.a0)
    assert not p.check_profile(const)
    dp = aalrt.solve(p, "dp")
    assert dp.feasible, dp.violations
    assert dp.energy_J >= p.energy(const) * (1 - DP_RTOL)
    assert np.allclose(dp.decel, p.a0, rtol=0, atol=1e-7 * p.n_steps)


@pytest.mark.parametrize("model,accounting", MODELS, ids=lambda x: x)
def test_larger_decel_limit_never_loses(model, accounting):
    """Raising the deceleration limit only widens the feasible set."""
    e = {lim: aalrt.solve(problem(PAIRS[0], model, accounting, decel_limit=lim), "dp").energy_J
         for lim in (1.0, 5.0, 10.0)}
    assert e[5.0] >= e[1.0] * (1 - DP_RTOL)
    assert e[10.0] >= e[5.0] * (1 - DP_RTOL)


@pytest.mark.parametrize("model,accounting", MODELS, ids=lambda x: x)
@pytest.mark.parametrize("grad", [0.00905, -2.767, 2.767])
def test_without_jerk_dp_reaches_a_fine_brute_force(grad, model, accounting):
    """Without the jerk coupling the steps are independent: a 20,001-level brute force per
    step is a lower bound on the optimum, within ~1e-7 of it (spacing 5e-5 m/s^2)."""
    veh = aalrt.Vehicle.aalrt(regen_model=model)
    p = aalrt.BrakingProblem(veh, grad, accounting=accounting, jerk_limit=None)
    fine = p.a_lower[:, None] + (p.a_upper - p.a_lower)[:, None] * np.linspace(0, 1, 20001)
    brute = p.step_energy(fine).max(axis=1).sum()
    dp = solve_dp(p)
    assert dp.energy_J >= brute * (1 - 1e-12)
    assert dp.energy_J <= brute * (1 + DP_RTOL)


def test_tolerance_is_stated_in_the_docstring():
    assert "DP_RTOL = 1e-5" in solve_dp.__doc__


def test_refusing_a_dp_that_needs_gigabytes():
    p = aalrt.BrakingProblem(aalrt.Vehicle.aalrt(), 0.0, n_steps=200_000)
    with pytest.raises(MemoryError, match=r"n_steps=200000 x levels=4001 would need about "
                                          r"35\.8 GiB"):
        solve_dp(p, levels=4001)
