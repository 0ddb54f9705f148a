"""ABC and IABC: known optima, reproducibility, budgets, and the known failure modes of
public ABC codes (wrong onlooker index, scouts ignoring trial counts, negative objectives,
evaluation counts off budget). Plus the bee colonies on the thesis's braking runs."""

import numpy as np
import pytest

import aalrt
from aalrt.braking.bees import _Colonies, abc, fitness, iabc

ALGOS = [abc, iabc]


def sphere(x):
    return np.sum(x**2, axis=1)


def rosenbrock(x):
    return np.sum(100 * (x[:, 1:] - x[:, :-1] ** 2) ** 2 + (1 - x[:, :-1]) ** 2, axis=1)


def rastrigin(x):
    return np.sum(x**2 - 10 * np.cos(2 * np.pi * x) + 10, axis=1)


@pytest.mark.parametrize("algo", ALGOS, ids=lambda f: f.__name__)
@pytest.mark.parametrize("func, bound, dim, tol", [
    (sphere, 5.12, 5, 1e-12), (rosenbrock, 2.048, 2, 1e-2), (rastrigin, 5.12, 3, 1e-8)])
def test_known_optima(algo, func, bound, dim, tol):
    # 1000 cycles of the Table 1.1 colony; all three optima are 0 (at 0 or at 1 for Rosenbrock)
    r = algo(func, -bound * np.ones(dim), bound * np.ones(dim), np.random.default_rng(1),
             max_iter=1000)
    assert r.value < tol
    assert r.value == pytest.approx(func(r.x[None])[0])
    expected = np.ones(dim) if func is rosenbrock else np.zeros(dim)
    assert np.allclose(r.x, expected, atol=0.1)


@pytest.mark.parametrize("algo", ALGOS, ids=lambda f: f.__name__)
def test_same_seed_bit_identical(algo):
    runs = [algo(rastrigin, -5 * np.ones(3), 5 * np.ones(3), np.random.default_rng(s))
            for s in (7, 7, 8)]
    assert np.array_equal(runs[0].x, runs[1].x) and np.array_equal(runs[0].history,
                                                                    runs[1].history)
    assert not np.array_equal(runs[0].x, runs[2].x)


@pytest.mark.parametrize("algo", ALGOS, ids=lambda f: f.__name__)
@pytest.mark.parametrize("budget", [None, 1234])
def test_evaluation_count_matches_calls_and_budget(algo, budget):
    calls = []

    def f(x):
        calls.append(x.shape[0])
        return sphere(x)

    r = algo(f, -np.ones(4), np.ones(4), np.random.default_rng(0), max_iter=60, max_evals=budget)
    assert r.n_evals == sum(calls)
    if budget is not None:
        assert r.n_evals <= budget and r.n_iter < 60
    assert r.history.size == r.n_iter + 1
    assert np.all(np.diff(r.history) <= 0)  # best-so-far never worsens


@pytest.mark.parametrize("algo", ALGOS, ids=lambda f: f.__name__)
def test_negative_objectives_and_maximisation(algo):
    r = algo(lambda x: sphere(x) - 100.0, -np.ones(2), np.ones(2), np.random.default_rng(0))
    assert r.value == pytest.approx(-100.0, abs=1e-6)
    r = algo(lambda x: 5.0 - sphere(x - 0.5), -np.ones(2), np.ones(2), np.random.default_rng(0),
             sense="max")
    assert r.value == pytest.approx(5.0, abs=1e-6)
    assert fitness(-3.0) == 4.0 and fitness(3.0) == 0.25  # eq. 2.85


def _colony(n_sources=5, dim=1, batches=1):
    lb, ub = np.zeros((batches, dim)), np.ones((batches, dim))
    return _Colonies(lambda x, owner: x[:, 0], lb, ub, np.random.default_rng(0), "min",
                     n_sources, None)


def test_onlooker_candidates_update_their_own_source():
    col = _colony()
    x = np.linspace(0.5, 0.9, 5)[:, None].copy()
    cost = x[:, 0].copy()
    trials = np.zeros(5, dtype=int)
    idx = np.array([3, 3, 1, 3])  # three onlookers on source 3, one on source 1
    cand = np.array([[0.7], [0.2], [0.95], [0.4]])
    col.greedy(x, cost, trials, idx, cand)
    assert x[3, 0] == 0.2 and cost[3] == 0.2  # best of source 3's candidates
    assert x[1, 0] == 0.6  # 0.95 is worse: kept
    assert list(trials) == [0, 1, 0, 0, 0]  # improved source reset; source 1 one failed try
    assert list(x[[0, 2, 4], 0]) == [0.5, 0.7, 0.9]  # untouched


def test_scouts_replace_only_over_limit_sources_most_tried_first():
    col = _colony(n_sources=6)
    x = np.full((6, 1), 0.5)
    cost = x[:, 0].copy()
    trials = np.array([3, 16, 20, 15, 0, 17])
    col.scouts(x, cost, trials, limit=15, n_scouts=1)
    assert list(trials) == [3, 16, 0, 15, 0, 17] and x[2, 0] != 0.5
    col.scouts(x, cost, trials, limit=15, n_scouts=10)  # all over the limit, none other
    assert list(trials) == [3, 0, 0, 15, 0, 0]
    assert x[0, 0] == x[3, 0] == x[4, 0] == 0.5
    trials[:] = [15] * 6
    col.scouts(x, cost, trials, limit=15, n_scouts=1)  # equal to the limit is not over it
    assert list(trials) == [15] * 6


def test_onlooker_choice_follows_probabilities_per_colony():
    col = _colony(n_sources=4, batches=2)
    prob = np.array([[0.1, 0.2, 0.3, 0.4], [0.0, 0.0, 1.0, 0.0]])
    idx = col.choose_onlookers(prob, 20000, np.ones(2))
    first, second = idx[:20000], idx[20000:]
    assert set(second) == {6}  # colony 2's rows are 4..7; all pick its source 2
    freq = np.bincount(first, minlength=4) / 20000
    assert np.allclose(freq, prob[0], atol=0.015)  # roulette proportional to P_i
    assert set(np.unique(col.choose_onlookers(prob, 25, prob.max(axis=1)) // 4)) == {0, 1}


def test_iabc_initialisation_uses_2sn_points_in_bounds():
    calls = []

    def f(x):
        calls.append(x.copy())
        return sphere(x)

    iabc(f, np.array([2.0, -3.0]), np.array([4.0, -1.0]), np.random.default_rng(0), max_iter=1)
    init = calls[0]
    assert init.shape == (50, 2)  # chaotic points and their opposites
    assert np.allclose(init[:25] + init[25:], [6.0, -4.0])  # opposite: lb + ub - x
    allx = np.vstack(calls)
    assert np.all(allx >= [2.0, -3.0]) and np.all(allx <= [4.0, -1.0])


def test_abc_initialisation_in_bounds_eq_2_84_corrected():
    calls = []
    abc(lambda x: calls.append(x.copy()) or sphere(x), np.array([2.0]), np.array([4.0]),
        np.random.default_rng(0), max_iter=1)
    assert np.all((calls[0] >= 2.0) & (calls[0] <= 4.0))


def test_bad_arguments():
    with pytest.raises(ValueError, match=r"lower\[0\]=2 exceeds upper\[0\]=1"):
        abc(sphere, [2.0], [1.0], np.random.default_rng(0))
    with pytest.raises(TypeError, match="Generator"):
        abc(sphere, [0.0], [1.0], 0)
    with pytest.raises(ValueError, match="sense"):
        iabc(sphere, [0.0], [1.0], np.random.default_rng(0), sense="maximise")


# ------------------------------------------------------------------- braking
SIX = aalrt.thesis_results().query("table < 4.4")
PAIRS = list(zip(SIX.from_station, SIX.to_station, strict=True))


@pytest.mark.parametrize("accounting", ["thesis", "force-balance"])
@pytest.mark.parametrize("pair", PAIRS, ids=lambda p: f"{p[0]}->{p[1]}")
def test_sequential_iabc_reaches_999_per_mille_of_dp_in_five_seeds(pair, accounting):
    p = aalrt.thesis_problem(*pair, accounting=accounting)
    dp = aalrt.solve(p, "dp").energy_J
    study = aalrt.solve(p, "iabc", seeds=range(5))
    assert study.worst_J >= 0.999 * dp
    assert all(r.feasible for r in study.results)
    assert study.spread_J == pytest.approx(study.best_J - study.worst_J)


def test_same_seed_same_braking_result():
    p = aalrt.thesis_problem("Mazoria", "Chemical Co.")
    a, b = (aalrt.solve(p, "iabc", seed=3) for _ in range(2))
    assert np.array_equal(a.decel, b.decel) and a.energy_J == b.energy_J
    assert a.history is not None and a.history.size == 101
    assert np.all(np.diff(a.history) >= -1e-9)  # summed best-so-far energies only rise


def test_sequential_meets_a_binding_distance_limit_but_is_myopic():
    """Step by step, the colony spends distance early and must brake hard at the end:
    under a binding limit it stays feasible but falls 2-3 % short of the DP optimum."""
    p = aalrt.thesis_problem("Ayat-2", "Ayat-1", accounting="force-balance",
                             max_distance_m=240.0)
    r = aalrt.solve(p, "iabc")
    dp = aalrt.solve(p, "dp").energy_J
    assert r.distance_m <= 240.0 + 1e-9 and r.feasible
    assert 0.95 * dp < r.energy_J < 0.99 * dp


def test_joint_mode_iabc_beats_abc_at_equal_budget():
    p = aalrt.thesis_problem("Ayat-2", "Ayat-1", accounting="force-balance")
    dp = aalrt.solve(p, "dp").energy_J
    kw = dict(mode="joint", max_evals=10000, max_iter=10000, seed=0)
    ri, ra = aalrt.solve(p, "iabc", **kw), aalrt.solve(p, "abc", **kw)
    assert ri.options["n_evals"] <= 10000 and ra.options["n_evals"] <= 10000
    assert ri.feasible and ra.feasible
    assert ra.energy_J < ri.energy_J < dp
