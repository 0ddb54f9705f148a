"""Every bad option a user types gets an error naming the value and what is allowed (issue 10).

The line-file readers' bad inputs are tested with the readers (tests of issue 12); the batch
job's command line and ``run_batch`` arguments in ``tests/workbook/test_batch.py``.
"""

import warnings

import numpy as np
import pytest

import aalrt
from aalrt._validation import check_int, check_nonnegative, check_seeds
from aalrt.braking import bees as optimise
from aalrt.braking.solvers import solve_dp

VEH = aalrt.Vehicle.aalrt()
P = aalrt.BrakingProblem(VEH, 0.0, n_steps=20)
FAST = dict(max_iter=2)
SEG = aalrt.Line.aalrt().segment("Ayat-2", "Ayat-1")


# ------------------------------------------------------------------ CBR and DP options
def test_cbr_decel_nan():
    with pytest.raises(ValueError, match="decel must be a finite deceleration > 0 .* got nan"):
        aalrt.solve(P, "cbr", decel=float("nan"))


@pytest.mark.parametrize("value,error,message", [
    (-1.0, ValueError, "time_penalty must be >= 0, got -1.0"),
    (float("nan"), ValueError, "time_penalty must be finite, got nan"),
    ("1", TypeError, "time_penalty must be a number, got '1'"),
])
def test_dp_time_penalty(value, error, message):
    with pytest.raises(error, match=message):
        aalrt.solve(P, "dp", time_penalty=value)


@pytest.mark.parametrize("value,error,message", [
    (10.5, TypeError, r"levels must be an integer, got 10\.5 \(float\)"),
    (True, TypeError, "levels must be an integer, got True"),
    ("401", TypeError, "levels must be an integer, got '401'"),
    (1, ValueError, "levels must be an integer >= 2, got 1"),
])
def test_dp_levels(value, error, message):
    with pytest.raises(error, match=message):
        aalrt.solve(P, "dp", levels=value)


def test_dp_integral_float_levels_are_accepted():
    assert aalrt.solve(P, "dp", levels=41.0).options["levels"] == 41


def test_dp_that_would_need_gigabytes_is_refused_saying_how_much():
    big = aalrt.BrakingProblem(VEH, 0.0, n_steps=2_000_000)
    with pytest.raises(MemoryError, match=r"n_steps=2000000 x levels=401 would need about "
                                          r"35\.9 GiB \(limit 2 GiB"):
        aalrt.solve(big, "dp")


def test_solve_a_non_problem():
    with pytest.raises(TypeError, match="problem must be an aalrt.BrakingProblem .* got str"):
        aalrt.solve("Ayat-2 -> Ayat-1", "dp")
    with pytest.raises(TypeError, match="got Segment"):
        aalrt.solve(SEG, "iabc")
    with pytest.raises(TypeError, match="problem must be an aalrt.BrakingProblem"):
        optimise.solve_bees(None)
    with pytest.raises(TypeError, match="problem must be an aalrt.BrakingProblem"):
        solve_dp(VEH)


# ------------------------------------------------------------------ seeds
@pytest.mark.parametrize("seeds,error,message", [
    ([], ValueError, "seeds must name at least one seed, got an empty collection"),
    (range(0), ValueError, "seeds must name at least one seed"),
    (5, TypeError, r"got the integer 5; for 5 seeds pass range\(5\)"),
    ((s for s in range(2)), TypeError, "seeds must be a list, tuple, range or array of "
                                       "integers, got generator"),
    (iter([0, 1]), TypeError, "got list_iterator"),
    ("01", TypeError, "got str '01'"),
    ([0, -1], ValueError, r"seeds\[1\] must be an integer >= 0, got -1"),
    ([0, 1.5], TypeError, r"seeds\[1\] must be an integer, got 1\.5"),
    ([True], TypeError, r"seeds\[0\] must be an integer, got True"),
])
def test_bad_seeds(seeds, error, message):
    with pytest.raises(error, match=message):
        aalrt.solve(P, "iabc", seeds=seeds, **FAST)


def test_good_seeds_forms_agree():
    a = aalrt.solve(P, "iabc", seeds=range(2), **FAST)
    b = aalrt.solve(P, "iabc", seeds=[0, 1], **FAST)
    c = aalrt.solve(P, "iabc", seeds=np.array([0, 1]), **FAST)
    assert a.mean_J == b.mean_J == c.mean_J and a.seeds == [0, 1]


@pytest.mark.parametrize("seed,error,message", [
    (-1, ValueError, "seed must be an integer >= 0, got -1"),
    (1.5, TypeError, r"seed must be an integer, got 1\.5"),
    ("0", TypeError, "seed must be an integer, got '0'"),
])
def test_bad_seed(seed, error, message):
    with pytest.raises(error, match=message):
        aalrt.solve(P, "iabc", seed=seed, **FAST)


def test_a_generator_instance_is_a_valid_seed():
    r = aalrt.solve(P, "iabc", seed=np.random.default_rng(3), **FAST)
    assert r.feasible


# ------------------------------------------------------------------ colony options
@pytest.mark.parametrize("option,value,error,message", [
    ("max_iter", 2.5, TypeError, r"max_iter must be an integer, got 2\.5"),
    ("max_iter", 0, ValueError, "max_iter must be an integer >= 1, got 0"),
    ("max_evals", 100.5, TypeError, r"max_evals must be an integer, got 100\.5"),
    ("max_evals", 0, ValueError, "max_evals must be an integer >= 1"),
    ("n_employed", 2.5, TypeError, r"n_employed must be an integer, got 2\.5"),
    ("n_employed", 1, ValueError, "n_employed must be an integer >= 2, got 1"),
    ("n_onlookers", 2.5, TypeError, r"n_onlookers must be an integer, got 2\.5"),
    ("n_onlookers", -1, ValueError, "n_onlookers must be an integer >= 0"),
    ("n_scouts", 0.5, TypeError, "n_scouts must be an integer"),
    ("limit", 1.5, TypeError, "limit must be an integer"),
    ("chaos_length", 1.5, TypeError, "chaos_length must be an integer"),
    ("w_min", float("nan"), ValueError, "w_min must be finite, got nan"),
    ("w_max", float("inf"), ValueError, "w_max must be finite, got inf"),
    ("c1", "1", TypeError, "c1 must be a number, got '1'"),
    ("w_min", 1.5, ValueError, "w_min=1.5 exceeds w_max=1.0"),
    ("swarm", 3, TypeError, r"unknown option\(s\) \['swarm'\] for iabc"),
])
def test_bad_colony_options(option, value, error, message):
    with pytest.raises(error, match=message):
        aalrt.solve(P, "iabc", **{**FAST, option: value})


def test_iabc_only_options_are_unknown_to_abc():
    with pytest.raises(TypeError, match=r"unknown option\(s\) \['w_min'\] for abc"):
        aalrt.solve(P, "abc", w_min=0.5, **FAST)


def test_general_optimiser_options_are_checked_too():
    with pytest.raises(TypeError, match=r"max_iter must be an integer, got 2\.5"):
        optimise.iabc(lambda x: x.sum(axis=1), [0.0], [1.0], np.random.default_rng(0),
                      max_iter=2.5)


@pytest.mark.parametrize("algorithm", ["pso", None, "IABC"])
def test_unknown_algorithm(algorithm):
    with pytest.raises(ValueError, match=rf"algorithm must be one of \['abc', 'iabc'\], got "
                                         rf"{algorithm!r}"):
        optimise.solve_bees(P, algorithm=algorithm)


def test_penalty_negative_or_nan():
    with pytest.raises(ValueError, match="penalty_J_per_m must be >= 0"):
        optimise.solve_bees(P, mode="joint", penalty_J_per_m=-1.0, **FAST)
    with pytest.raises(ValueError, match="penalty_J_per_m must be finite"):
        optimise.solve_bees(P, mode="joint", penalty_J_per_m=float("nan"), **FAST)


# ------------------------------------------------------------------ loads and steps
def test_string_passenger_load():
    with pytest.raises(TypeError, match="passenger_load_kg must be a number, got '15240'"):
        aalrt.Vehicle.aalrt(passenger_load_kg="15240")


def test_a_load_beyond_overload_capacity_is_named():
    """(Where the balancing speed could still be found the vehicle warns; the batch job,
    where a user types the load, refuses it: tests/workbook/test_batch.py.)"""
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        aalrt.Vehicle.aalrt(passenger_load_kg=1e6)
    assert any("exceeds the overload capacity 19020 kg" in str(x.message) for x in w)


@pytest.mark.parametrize("value,error,message", [
    (True, TypeError, "n_steps must be an integer, got True"),
    (10.5, TypeError, r"n_steps must be an integer, got 10\.5"),
    (0, ValueError, "n_steps must be an integer >= 1, got 0"),
])
def test_solve_run_n_steps(value, error, message):
    with pytest.raises(error, match=message):
        aalrt.analysis.tables.solve_run(VEH, SEG, ["cbr"], n_steps=value)


@pytest.mark.parametrize("kw,error,message", [
    (dict(seeds=0), ValueError, r"seeds \(number of IABC seeds\) must be an integer >= 1"),
    (dict(seeds=[0, 1]), TypeError, r"seeds \(number of IABC seeds\) must be an integer"),
    (dict(methods=["cbr", "pso"]), ValueError, "methods must be a non-empty list of"),
    (dict(methods=[]), ValueError, "methods must be a non-empty list of"),
    (dict(dp_levels=1), ValueError, "dp_levels must be an integer >= 2"),
])
def test_solve_run_options(kw, error, message):
    kw.setdefault("methods", ["cbr"])
    with pytest.raises(error, match=message):
        aalrt.analysis.tables.solve_run(VEH, SEG, **kw)


def test_solve_run_types():
    with pytest.raises(TypeError, match="vehicle must be an aalrt.Vehicle, got str"):
        aalrt.analysis.tables.solve_run("AALRT", SEG)
    with pytest.raises(TypeError, match=r"segment must be an aalrt.Segment \(Line.segment"):
        aalrt.analysis.tables.solve_run(VEH, ("Ayat-2", "Ayat-1"))


# ------------------------------------------------------------------ the helpers themselves
def test_validation_helpers():
    assert check_int("n", 3.0) == 3 and check_int("n", np.int64(4), minimum=4) == 4
    with pytest.raises(TypeError, match="n must be an integer, got nan"):
        check_int("n", float("nan"))
    with pytest.raises(TypeError, match="x must be a number, got None"):
        check_nonnegative("x", None)
    with pytest.raises(TypeError, match="x must be a number, got True"):
        check_nonnegative("x", True)
    with pytest.raises(TypeError, match="x must be a number or an array of numbers"):
        check_nonnegative("x", [1, "a"])
    assert check_seeds(range(3)) == [0, 1, 2]
