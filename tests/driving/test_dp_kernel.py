"""The optimal-driving DP's compiled inner loops (:mod:`aalrt.driving.kernel`) against its numpy
path.

Where numba is installed the DP's backward pass, its policy's time-to-go, the
constant-acceleration and the limit-curve cost tables run compiled; ``AALRT_NUMBA=0`` forces
the numpy path. The kernels do the numpy path's operations in the same order (the sums as
``numpy.add.reduceat``'s pairwise summation), so the two must agree bit for bit; the tests
ask for what a user sees -- net energy to 1e-9 relative, the same running time -- and for
equal cost tables. Without numba the same kernels run as plain Python on a small grid, so
that their logic is tested in CI too; the comparisons on full-size runs are skipped there.
"""

from __future__ import annotations

import dataclasses
import os

import numpy as np
import pytest

import aalrt
from aalrt.driving import kernel as _dp_kernel
from aalrt.driving import optimal_run
from aalrt.driving.graph import _graph
from aalrt.io.vehicle import data_dir

needs_numba = pytest.mark.skipif(not _dp_kernel.AVAILABLE, reason="numba not installed")


def _level():
    return aalrt.Line.aalrt().segment("Ayat-2", "Ayat-1")


def _market_ridge():
    line = aalrt.Line.from_file(data_dir() / "lines" / "example_ttobench.json")
    return line.segment("Market", "Ridge")


def _hill():
    """800 m, 15 m/s: a raised-cosine hill 6 m high over 500 m from 150 m, sampled in 1 m
    sections (every section of the DP's grid over it a merged one: ``_Lattice.approx``)."""
    from aalrt.io.line import Profile, Segment

    L, H, s0, W = 800.0, 6.0, 150.0, 500.0
    s = np.arange(0.0, L, 1.0) + 0.5
    inside = (s > s0) & (s < s0 + W)
    slope = np.where(inside, 0.5 * H * 2 * np.pi / W * np.sin(2 * np.pi * (s - s0) / W), 0.0)
    grad = np.c_[s - 0.5, np.degrees(np.arctan(slope))]
    prof = Profile(L, grad, np.array([[0.0, 15.0]]), np.array([[0.0, 0.0, 0.0]]),
                   np.zeros((0, 3)))  # 15 m/s: a small lattice, for the plain-Python kernels
    return Segment("hill", "end", L, prof.mean_gradient_deg(), 0, "forward", 15.0, prof)


def _tto_train():
    """tests/data/tto_train.json: constant regeneration, a friction-brake force limit."""
    from pathlib import Path

    return aalrt.Vehicle.from_file(Path(__file__).resolve().parents[1] / "data" / "tto_train.json")


GRID = {"level": (2.0, 0.1), "market_ridge": (2.0, 0.1), "hill": (5.0, 0.25)}
"""Grids [m, m/s] of the comparisons (coarse: they compare two paths, not accuracy)."""


def _case(case):
    if case == "level":
        return aalrt.Vehicle.aalrt(), _level()
    if case == "market_ridge":
        return aalrt.Vehicle.aalrt(), _market_ridge()
    return _tto_train(), _hill()


def test_segment_sum_is_numpy_reduceat():
    """The kernels' per-edge sum is numpy.add.reduceat's, to the last bit (lengths 1 .. 600:
    every branch of the pairwise summation)."""
    rng = np.random.default_rng(7)
    lens = np.r_[np.arange(1, 140), rng.integers(140, 600, 40)]
    x = rng.standard_normal(lens.sum()) * 10.0 ** rng.uniform(-3, 6, lens.sum())
    first = np.r_[0, np.cumsum(lens)[:-1]]
    ref = np.add.reduceat(x, first)
    mine = np.array([_dp_kernel._segment_sum(x, int(f), int(n))
                     for f, n in zip(first, lens, strict=True)])
    assert np.array_equal(mine, ref)


def _solve_both(g0, g1, monkeypatch, lam, keep=True, window=None):
    monkeypatch.setenv("AALRT_NUMBA", "0")
    p0, o0 = g0.solve(lam, keep=keep, window=window)
    monkeypatch.setenv("AALRT_NUMBA", "1")
    p1, o1 = g1.solve(lam, keep=keep, window=window)
    return (p0, o0, g0.kept), (p1, o1, g1.kept)


def _window(g):
    """A speed window for a pass (:meth:`_Graph.solve`): no standstill and not the top two
    levels between the ends."""
    lo, hi = np.ones(g.N + 1, dtype=np.int64), np.full(g.N + 1, g.J - 3, dtype=np.int64)
    lo[0] = hi[0] = g.j_start
    return lo, hi


def _same_windowed_pass(g0, g1, monkeypatch, lam):
    """A pass in :func:`_window`: the same path, objective, value function and time-to-go
    on both paths, the value inf outside the window, and an objective no lower than the
    whole grid's."""
    win = _window(g0)
    (p0, o0, k0), (p1, o1, k1) = _solve_both(g0, g1, monkeypatch, lam, window=win)
    assert p0 == p1 and o0 == o1
    assert np.array_equal(k0["V"], k1["V"]) and np.array_equal(k0["tpol"], k1["tpol"])
    assert np.array_equal(k0["choice"], k1["choice"])
    V = k0["V"][:(g0.N + 1) * g0.J].reshape(g0.N + 1, g0.J)
    assert np.all(np.isinf(V[1:g0.N, 0])) and np.all(np.isinf(V[1:g0.N, -2:]))
    monkeypatch.setenv("AALRT_NUMBA", "0")
    assert o0 >= g0.solve(lam)[1]


def _same_tables(g0, g1):
    return all(np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1])
               for ta, tb in zip(g0.tables, g1.tables, strict=True)
               for a, b in zip(ta, tb, strict=True))


@pytest.mark.parametrize("model, receptivity", [
    ("physical", 1.0), ("constant", 1.0), ("hill", 1.0),
    ("constant", 0.0),  # the auxiliaries' power curve (realisation 3)
    ("wang_rakha", 1.0),  # no electric-brake limit curve (its realisation inf)
])
def test_kernels_as_python_match_numpy(monkeypatch, model, receptivity):
    """The kernels' logic, run as plain Python (no numba needed) on a coarse grid of the
    level run (physical, constant and Wang-Rakha regeneration, receptivity 1 and 0) and of
    a sampled hill (merged sections, a friction-brake limit), the tables split over three
    threads: the same tables, value function, policy and time-to-go as the numpy path."""
    monkeypatch.setattr(_dp_kernel, "AVAILABLE", True)
    monkeypatch.setattr(_dp_kernel, "enabled",
                        lambda: os.environ.get("AALRT_NUMBA", "1") != "0")
    monkeypatch.setattr(_dp_kernel, "backward", _dp_kernel._backward)
    monkeypatch.setattr(_dp_kernel, "time_to_go", _dp_kernel._time_to_go)
    monkeypatch.setattr(_dp_kernel, "best_mode", _dp_kernel._best_mode)
    monkeypatch.setattr(_dp_kernel, "limit_table", _dp_kernel._limit_table)
    # the tables split over 3 threads, as the compiled ones are on large grids
    monkeypatch.setattr(_dp_kernel, "mode0_table", lambda *a: _dp_kernel._split_edges(
        _dp_kernel._mode0_table, *a))
    monkeypatch.setattr(_dp_kernel, "SPLIT_MIN", 1)
    monkeypatch.setenv("AALRT_THREADS", "3")
    if model == "hill":
        veh, seg, grid = _tto_train(), _hill(), (20.0, 1.0)
    else:
        veh, seg, grid = aalrt.Vehicle.aalrt(regen_model=model), _level(), (40.0, 1.0)
    monkeypatch.setenv("AALRT_NUMBA", "0")
    g0 = _graph(veh, seg, receptivity, *grid, 12, None)
    monkeypatch.setenv("AALRT_NUMBA", "1")
    g1 = _graph(veh, seg, receptivity, *grid, 12, None)
    assert g1.merged.any() == (model == "hill")
    lat = g1.table_track[0][0]
    assert (lat.el is None) == (model == "wang_rakha")
    assert (lat.aux is not None) == (receptivity < 1)
    assert _same_tables(g0, g1)
    (p0, o0, k0), (p1, o1, k1) = _solve_both(g0, g1, monkeypatch, 3e5)
    assert p0 == p1 and o0 == o1
    assert np.array_equal(k0["V"], k1["V"]) and np.array_equal(k0["tpol"], k1["tpol"])
    assert np.array_equal(k0["choice"], k1["choice"])
    _same_windowed_pass(g0, g1, monkeypatch, 3e5)


@needs_numba
@pytest.mark.parametrize("case", ["level", "market_ridge", "hill"])
def test_compiled_tables_and_passes_equal_numpy(monkeypatch, case):
    """Compiled and numpy graphs of a run (``GRID``; the level run; Market -> Ridge,
    profiled: curve, tunnel, limit; the sampled hill with the TTOBench-like train): equal
    cost tables, and passes at three multipliers (energy only, a middle one, near flat-out)
    with the same path, objective, value function and time-to-go."""
    veh, seg = _case(case)
    monkeypatch.setenv("AALRT_NUMBA", "0")
    g0 = _graph(veh, seg, 1.0, *GRID[case], 48, None)
    monkeypatch.setenv("AALRT_NUMBA", "1")
    g1 = _graph(veh, seg, 1.0, *GRID[case], 48, None)
    if case == "hill":  # the merged sections' costing (``_Lattice.approx``) is covered
        assert g1.merged.any()
    assert _same_tables(g0, g1)
    for lam in (0.0, 3e5, 1e7):
        (p0, o0, k0), (p1, o1, k1) = _solve_both(g0, g1, monkeypatch, lam)
        assert p0 == p1 and o0 == o1, lam
        assert np.array_equal(k0["V"], k1["V"]) and np.array_equal(k0["tpol"], k1["tpol"])
    _same_windowed_pass(g0, g1, monkeypatch, 3e5)


@needs_numba
@pytest.mark.parametrize("case, model, receptivity, T", [
    ("level", "physical", 1.0, 85.0),
    ("level", "constant", 0.0, 85.0),
    ("level", "thesis", 1.0, 90.0),  # exp in its regeneration: its tables stay numpy
    ("market_ridge", "physical", 1.0, 80.0),
    ("hill", None, 1.0, 73.0),
])
def test_compiled_run_equals_numpy(monkeypatch, case, model, receptivity, T):
    """optimal_run with and without the compiled loops (``GRID``): net energy to 1e-9
    relative, the same running time and passes, and the path re-costs as before."""
    veh, seg = _case(case)
    if model is not None:
        veh = dataclasses.replace(veh, regen_model=model)
    out = []
    for flag in ("0", "1"):
        monkeypatch.setenv("AALRT_NUMBA", flag)
        ds, dv = GRID[case]
        out.append(optimal_run(veh, seg, running_time_s=T, receptivity=receptivity, ds=ds,
                               dv=dv))
    a, b = out
    assert b.net_energy_J == pytest.approx(a.net_energy_J, rel=1e-9, abs=1e-6)
    assert b.time_s == pytest.approx(a.time_s, rel=1e-12)
    assert b.options["passes"] == a.options["passes"]
    assert b.options.get("banded") == a.options.get("banded")
    assert b.summary()["recost_diff_pct"] == pytest.approx(a.summary()["recost_diff_pct"],
                                                           rel=1e-6, abs=1e-9)


def test_numpy_forced_by_env(monkeypatch):
    """AALRT_NUMBA=0 switches the compiled path off whatever is installed."""
    monkeypatch.setenv("AALRT_NUMBA", "0")
    assert not _dp_kernel.enabled()
    monkeypatch.setenv("AALRT_NUMBA", "1")
    assert _dp_kernel.enabled() == _dp_kernel.AVAILABLE
