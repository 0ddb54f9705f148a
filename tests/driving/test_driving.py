"""Energy-optimal driving (aalrt.driving): structure, exactness, convergence, an independent
NLP, the ledger, monotonicity, blending and bad input.

Grids: most tests use ds = 2 m, dv = 0.1 m/s (4x fewer nodes than the 1 m / 0.05 m/s default)
to keep the file fast; the numbers pinned below were measured on those grids.
"""

from __future__ import annotations

import dataclasses
import itertools
import math

import numpy as np
import pytest

import aalrt
from aalrt.driving import REGIMES, edge_energy, flat_out, minimum_running_time, optimal_run
from aalrt.driving.graph import _Graph
from aalrt.physics.resistance import grade_resistance

GRID = dict(ds=2.0, dv=0.1)


@pytest.fixture(scope="module")
def line():
    return aalrt.Line.aalrt()


@pytest.fixture(scope="module")
def vehicle():
    return aalrt.Vehicle.aalrt()


def level(length=800.0, limit=None):
    return aalrt.Segment("A", "B", length, 0.0, 0, "forward", limit)


def _phases(res, min_len):
    """Regime sequence: consecutive rows of one regime joined (a limit curve is many short
    rows), runs shorter than ``min_len`` dropped, neighbours of one regime joined again."""
    st = res.steps
    runs = []
    for r, grp in itertools.groupby(zip(st.regime, st.s_end - st.s_start, strict=True),
                                    key=lambda x: x[0]):
        runs.append((r, sum(x[1] for x in grp)))
    return [r for r, _ in itertools.groupby(r for r, ln in runs if ln >= min_len - 1e-9)]


# ------------------------------------------------------------- Pontryagin
def test_pontryagin_structure_level_constant_receptivity_zero():
    """Constant efficiencies, nothing to gain from regeneration: full traction, hold, coast,
    full brake -- in that order (the brake at the deceleration limit)."""
    v = aalrt.Vehicle.aalrt(regen_model="constant", aux_power_W=0.0)
    seg = level(800.0)
    t_min = minimum_running_time(v, seg, **GRID)
    res = optimal_run(v, seg, running_time_s=1.1 * t_min, receptivity=0.0, **GRID)
    rank = {"traction": 0, "hold": 1, "coast": 2, "electric": 3, "friction": 3}
    seq = _phases(res, 2 * GRID["ds"])
    ranks = [rank[r] for r in seq]
    assert ranks == sorted(ranks), seq
    assert seq[0] == "traction" and rank[seq[-1]] == 3 and "coast" in seq
    brake = res.steps[res.steps.regime.isin(["electric", "friction"])]
    # the brake phase runs at the deceleration limit (full brake) but for the grid's rounding
    # where it starts (one or two edges of a few metres)
    d = brake.s_end - brake.s_start
    assert float((-brake.accel * d).sum() / d.sum()) > 0.97 * v.decel_limit
    # (a limit curve is one row per lattice piece: the share of the brake distance driven
    # at the deceleration limit exactly, not the longest row)
    at_limit = np.isclose(-brake.accel, v.decel_limit, rtol=1e-6)
    assert float(d[at_limit].sum() / d.sum()) > 0.5
    assert res.regen_used_J == 0.0  # receptivity 0 and no auxiliaries: regeneration is worthless


def test_minimum_time_equals_flat_out():
    """At the minimum running time the optimum is flat-out driving: within 0.5 % in time and
    0.5 % in energy of the off-grid integration (measured 0.1 % and 0.05 % at 1 m / 0.05 m/s,
    0.6 %/0.03 % at 2 m / 0.1 m/s; the DP's time converges from below as ds shrinks)."""
    v = aalrt.Vehicle.aalrt(regen_model="constant", aux_power_W=0.0)
    seg = level(1000.0)
    fo = flat_out(v, seg, receptivity=0.0)
    res = optimal_run(v, seg, time_penalty=1e9, receptivity=0.0, ds=1.0, dv=0.05)
    assert res.time_s == pytest.approx(fo.time_s, rel=5e-3)
    assert res.traction_energy_J == pytest.approx(fo.traction_energy_J, rel=5e-3)
    # flat-out driving reproduces simulate_run's CBR run (accelerate, cruise, CBR)
    line = aalrt.Line.aalrt()
    seg = line.segment("Ayat-2", "Ayat-1")
    from aalrt.driving.run import simulate_run

    cbr = simulate_run(aalrt.Vehicle.aalrt(), seg, "cbr")
    fo = flat_out(aalrt.Vehicle.aalrt(), seg)
    assert fo.time_s == pytest.approx(cbr.time_s, rel=1e-3)
    assert fo.traction_energy_J == pytest.approx(cbr.traction_energy_J, rel=2e-3)


# ------------------------------------------------------------ brute force
def test_dp_equals_brute_force_on_a_tiny_grid():
    """Every path through a tiny graph (all speed sequences its edges allow), each edge
    evaluated on its own with edge_energy (all three realisations): the DP's objective is the
    minimum over all of them."""
    from aalrt.driving.graph import _edge_tables

    v = aalrt.Vehicle.aalrt()
    seg = aalrt.Segment("A", "B", 14.0, 0.5, 0, "forward", 2.0)
    lam = 2e4
    g = _Graph(v, seg, 2.0, 0.5, 1.0, 3)
    assert g.N == 7 and g.J == 5
    path, obj = g.solve(lam)
    G = float(grade_resistance(seg.gradient_deg, v))
    memo = {}

    def edge_value(j, k, d):
        if (j, k, d) not in memo:
            parts = _edge_tables(
                v, np.array([g.v[j]]), np.array([g.v[j + d]]), np.array([k * g.ds]),
                seg.gradient_deg, G, 1.0, np.array([True]), dv=g.dv)
            memo[j, k, d] = min(c[0] + lam * t[0] for c, t in parts)  # three realisations
        return memo[j, k, d]

    best, count = math.inf, 0
    stack = [(0, 0, 0.0)]
    while stack:
        i, j, acc = stack.pop()
        if i == g.N:
            if j == 0:
                count += 1
                best = min(best, acc)
            continue
        for e in np.flatnonzero(g.valid[j]):
            k, d = int(g.K[j, e]), int(g.D[j, e])
            if i + k > g.N or not 0 <= j + d < g.J:
                continue
            val = edge_value(j, k, d)
            if np.isfinite(val):
                stack.append((i + k, j + d, acc + val))
    assert count > 500  # a real search, not a handful of paths
    assert obj == pytest.approx(best, rel=1e-9)
    t, c = g.totals(path)
    assert c + lam * t == pytest.approx(obj, rel=1e-9)


# -------------------------------------------------------- grid convergence
# Net energy [MJ] of the optimal driving at 1.05 x the CBR run's time (physical model,
# receptivity 1) on the default grid (1 m, 0.05 m/s) and on the grid with both steps halved
# (0.5 m, 0.025 m/s): measured and pinned on the 0.01 m/s costing lattice with long coasting
# and limit-curve edges (DV_FINE, LONG_SPAN; issue 18, 2026-12-20). At 1 m, for the four runs
# below in order: the old optimistic costing 7.66123 / 7.45254 / 11.84418 / 3.00814, the exact
# costing on sub-steps 7.77577 / 7.56436 / 11.97481 / 3.12155, the 0.05 m/s lattice with spans
# of 48 steps 7.68941 / 7.48702 / 11.89609 / 3.07217; each re-costed every 0.1 m within 0.05 %.
CONVERGENCE = {  # re-pinned 2026-12-22 (fourth session), each constant-acceleration
    # sub-step's traction and braking parts costed apart where its force changes sign, its
    # electric and friction brakes where its braking force crosses the electric limit, and
    # its running resistance at its distance mean (edge.sign_split, edge.limit_split;
    # 7.67484 at 1 m, the time search ending 0.4 ms shorter on a path 0.18 kJ dearer, and
    # 7.66282, 7.45466, 11.84430, 3.01574 at 0.5 m before); second session at 0.5 m, with the
    # full-traction
    # edges of graph.TRACTION_REACH on fine grids (7.66284, 7.45518, 11.84619, 3.01682 MJ
    # before); earlier that day at 0.5 m, where the coasts and limit curves now reach as far
    # in m/s and metres as at 1 m (graph.COAST_DV, LONG_REACH_M; 7.66343, 7.45685, 11.84800,
    # 3.01928 MJ before); 2026-12-20 under the time search's gap_tol 5e-5 (GAP_TOL; the
    # former 1e-3 left bounds of up to 15 kJ, and 7.67484 / 7.66997, 7.46816 / 7.45720,
    # 11.85416 / 11.85223, 3.03201 / 3.01929 MJ); 1 m -> 0.5 m in % of the scale below
    ("Ayat-2", "Ayat-1"): (7.67505, 7.66283),  # -0.08 %
    ("Ayat-1", "Ayat-2"): (7.46508, 7.45469),  # -0.07 %
    ("Mazoria", "Chemical Co."): (11.85416, 11.84431),  # -0.06 %
    ("Chemical Co.", "Mazoria"): (3.03198, 3.01575),  # -0.14 %
}


def test_grid_convergence_pinned(line, vehicle):
    """Halving ds and dv (1 m / 0.05 m/s -> 0.5 m / 0.025 m/s) lowers the net energy at a
    fixed running time by < 0.5 % of the energy the driving moves around -- the run's
    traction supply energy, or the kinetic energy at line speed (11.2 MJ) where that is
    larger (measured 0.06-0.14 % with the time search's gap_tol 5e-5, 0.01-0.11 % with 1e-3, on
    the 0.01 m/s lattice with long edges; 0.04-0.34 % on the
    0.05 m/s lattice with 48-step spans before it; 0.34-0.47 % with the exact costing on
    sub-steps before that, whose coarser curves cost more). Each path takes at most the
    target time, its duality-gap bound is below 0.2 % of the same scale, and the re-costed
    path agrees with the DP within 0.05 % of its traction energy."""
    from aalrt.driving.run import simulate_run

    for (a, b), pinned in CONVERGENCE.items():
        seg = line.segment(a, b)
        T = 1.05 * simulate_run(vehicle, seg, "cbr").time_s
        res = [optimal_run(vehicle, seg, running_time_s=T, ds=ds, dv=dv)
               for ds, dv in ((1.0, 0.05), (0.5, 0.025))]
        vals = [r.net_energy_J / 1e6 for r in res]
        scale = max(res[0].traction_energy_J, vehicle.kinetic_energy_at_line_speed_J) / 1e6
        for r in res:
            assert r.time_s <= T + 1e-6, seg.label
            assert r.options["duality_gap_bound_J"] / 1e6 < 2e-3 * scale, seg.label
            assert abs(r.summary()["recost_diff_pct"]) < 0.05, seg.label
        assert vals == pytest.approx(list(pinned), abs=2e-4), seg.label
        assert -5e-3 * scale < vals[1] - vals[0] < 0, (seg.label, vals)


def _holds_past_the_farthest(g):
    """Per (speed level j, span k of the grid's spans) where the traction curve from v_j
    reaches a higher grid speed within k distance steps: the shortest hold among the
    full-traction edges of k steps from j that the curve can drive (k ds minus the curve's
    distance), in units of the curve's distance for one more speed step past the farthest
    speed it reaches (so < 1 when the edge to that farthest speed is in the graph)."""
    from aalrt.driving.graph import LONG_REACH_M, LONG_SPAN, _spans

    lat = g.table_track[0][0]  # one section of constant track: its lattice's curve
    cum, mv, J = lat.trac["D"], lat.mv, g.J
    long_span = max(LONG_SPAN * 48, math.ceil(LONG_REACH_M / g.ds - 1e-9))
    out = []
    for k in _spans(long_span, 12):
        for j in range(0, J - 1, 7):
            reach = cum[j * mv] + k * g.ds  # the curve's distance at the span's end
            far = int(np.searchsorted(cum[::mv], reach * (1 - 1e-12), "right")) - 1
            if far <= j or far >= J - 1 or not np.isfinite(cum[(far + 1) * mv]):
                continue
            step = cum[(far + 1) * mv] - cum[far * mv]  # one more speed step on the curve
            if math.ceil((cum[far * mv] - cum[j * mv]) / g.ds - 1e-9) != k:
                continue  # the farthest speed is reached in fewer steps: another span's
            edges = g.valid[j] & (g.K[j] == k) & (g.D[j] > 0)
            dist = cum[(j + g.D[j][edges]) * mv] - cum[j * mv]
            hold = k * g.ds - dist[dist <= k * g.ds * (1 + 1e-12)]
            if hold.size:
                out.append(float(hold.min()) / step)
    return np.array(out)


def test_fine_grids_follow_full_traction_as_far_as_each_span_reaches(line, monkeypatch):
    """graph.TRACTION_REACH: on a grid finer than 0.05 m/s, wherever the full-traction curve
    from a speed level reaches a higher grid speed in a span of k distance steps, the graph
    has the edge of k steps to the highest such speed: the edge's hold of the remainder is
    under one more speed step's distance along the curve. On the 48 permil descent of Table
    A.1 such a hold needs 27 kN of braking, lost at receptivity 0: without these edges the
    DP's error there grew from 0.5 m to 0.25 m (+0.19 -> +0.87 % of the NLP's traction
    energy; +0.12 / +0.12 % with them). Measured at 0.5 m / 0.025 m/s: the holds at most
    0.998 of a step's distance (median 0.48) with the edges, up to 214 (median 1.7) without
    them; on the 0.05 m/s grid, which has none, up to 110 (median 1.25). So the check fails
    without the edges."""
    from aalrt.driving import graph as G

    veh = aalrt.Vehicle.aalrt(regen_model="constant")
    seg = line.segment("Legehar", "Meskel square-1")  # the descent
    fine = _holds_past_the_farthest(_Graph(veh, seg, 0.5, 0.025, 0.0, 48))
    assert fine.size > 100 and fine.max() < 1.0
    coarse = _holds_past_the_farthest(_Graph(veh, seg, 1.0, 0.05, 0.0, 48))
    assert coarse.size > 100 and coarse.max() > 1.0
    monkeypatch.setattr(G, "TRACTION_REACH", False)
    without = _holds_past_the_farthest(_Graph(veh, seg, 0.5, 0.025, 0.0, 48))
    assert without.max() > 1.0


# ------------------------------------------------------------------ ledger
@pytest.mark.parametrize("a,b,T", [("Meskel square-1", "Legehar", 100.0),
                                   ("Lideta", "Mexico square", 100.0),
                                   # steep descents with time to spare: the train gains speed
                                   # under the electric brake (realisation 2 of an up edge)
                                   ("Legehar", "Meskel square-1", 127.0),
                                   ("Lideta", "Coca cola", None)])
def test_ledger_balances_and_energies_add_up(line, vehicle, a, b, T):
    seg = line.segment(a, b)
    res = optimal_run(vehicle, seg, running_time_s=T, **GRID)
    st0 = res.steps  # the pieces tile the run: contiguous, from 0 to its length
    assert st0.s_start.iloc[0] == 0.0
    np.testing.assert_allclose(st0.s_start.to_numpy()[1:], st0.s_end.to_numpy()[:-1],
                               atol=1e-9)
    assert (st0.s_end - st0.s_start).sum() == pytest.approx(seg.length_m, abs=1e-6)
    led = res.ledger()
    assert abs(res.ledger_residual_J()) < 1e-9 * max(led.traction_work_J, 1e6)
    st = res.steps
    assert res.net_energy_J == pytest.approx(res.traction_energy_J - res.regen_used_J)
    assert res.regen_used_J <= res.regen_energy_J + 1e-6
    assert res.distance_m == pytest.approx(seg.length_m)
    assert st.v_start.iloc[0] == 0.0 and st.v_end.iloc[-1] == 0.0
    assert set(st.regime) <= set(REGIMES)
    # electric brake work = regeneration + conversion loss >= regeneration
    assert led.electric_brake_work_J >= res.regen_energy_J
    s = res.summary()
    for key in ("time_s", "traction_MJ", "regen_MJ", "net_MJ", "coasting_m", "braking_m"):
        assert np.isfinite(s[key])


# -------------------------------------------------------------- monotone
def test_net_energy_never_increases_with_more_time(line, vehicle):
    seg = line.segment("Ayat-2", "Ayat-1")
    t_min = minimum_running_time(vehicle, seg, **GRID)
    nets, gaps = [], []
    for f in (1.0, 1.03, 1.06, 1.1, 1.2):
        r = optimal_run(vehicle, seg, running_time_s=f * t_min + 1e-6, **GRID)
        assert r.time_s <= f * t_min + 1e-6
        nets.append(r.net_energy_J)
        gaps.append(r.options["duality_gap_bound_J"])
    # each value is within its duality-gap bound of the optimum at its time
    for k in range(1, len(nets)):
        assert nets[k] <= nets[k - 1] + gaps[k] + 1.0
    assert nets[-1] < 0.7 * nets[0]


# ------------------------------------------------------------- blending
def test_no_friction_while_electric_brake_has_headroom(line, vehicle):
    from aalrt.physics.blending import electric_brake_limit

    for a, b in [("Ayat-2", "Ayat-1"), ("Lideta", "Mexico square")]:
        seg = line.segment(a, b)
        res = optimal_run(vehicle, seg, running_time_s=90.0, **GRID)
        st = res.steps
        # pieces reaching below V_LOW (3 m/s) are integrated in fine sub-steps through the
        # electric brake's fade-out: their mean electric force is not the limit at one speed
        from aalrt.driving import V_LOW
        fr = st[(st.friction_force_N > 1e-6) & (np.minimum(st.v_start, st.v_end) >= V_LOW)]
        vm = 0.5 * (fr.v_start + fr.v_end)
        lim = np.minimum(electric_brake_limit(vm.to_numpy(), seg.gradient_deg, vehicle),
                         vehicle.effective_mass_kg * vehicle.decel_limit)
        # the electric force is at its limit (lowest over the piece's sub-steps) wherever
        # friction helps; the limit falls with speed, so compare with the piece's fastest end
        lim_hi = np.minimum(electric_brake_limit(np.maximum(fr.v_start, fr.v_end).to_numpy(),
                                                 seg.gradient_deg, vehicle), lim)
        assert np.all(fr.electric_force_N.to_numpy() >= lim_hi * (1 - 1e-9))


def test_thesis_model_buys_efficiency_with_friction_physical_does_not(line):
    """The thesis's eta(a_total) rewards braking harder than the electric brake can (friction
    raises a, hence eta); the physical model does not. At a generous running time the
    optimum under "thesis" brakes with friction; under "physical" it uses (almost) none."""
    seg = line.segment("Ayat-2", "Ayat-1")
    out = {}
    for model in ("physical", "thesis"):
        v = aalrt.Vehicle.aalrt(regen_model=model)
        r = optimal_run(v, seg, running_time_s=100.0, **GRID)
        out[model] = r.steps.friction_work_J.sum() / (r.steps.electric_work_J.sum()
                                                      + r.steps.friction_work_J.sum())
    assert out["physical"] < 0.05
    assert out["thesis"] > out["physical"] + 0.05


def test_receptivity_zero_values_only_the_auxiliaries(line, vehicle):
    seg = line.segment("Ayat-2", "Ayat-1")
    r1 = optimal_run(vehicle, seg, running_time_s=90.0, receptivity=1.0, **GRID)
    r0 = optimal_run(vehicle, seg, running_time_s=90.0, receptivity=0.0, **GRID)
    assert r0.net_energy_J > r1.net_energy_J
    assert r0.regen_used_J == pytest.approx(r0.aux_from_regen_J)
    # braking beyond what the auxiliaries take earns nothing at receptivity 0: less of it
    assert r0.regen_energy_J < 0.8 * r1.regen_energy_J


def test_receptivity_zero_descends_braking_at_the_auxiliaries_power(line):
    """At receptivity 0 regenerated power is worth the auxiliaries' draw and nothing beyond, so
    the cost has a kink at P_el = P_aux, and down the 2.767 degree descent the optimum brakes
    there all the way from the end of traction to the speed limit (the converged NLP does,
    issue 18: 75 m to 450 m of the 850 m run). The DP follows that arc (realisation 3 of
    REALISATIONS); before it had the arc it alternated lighter and harder braking around it
    on every grid (~10 % of the traction energy dearer than the NLP). Here: at least 30 % of
    the run's length regenerates within 1 % of P_aux, and the re-costed path is within 0.05 %
    (of the traction energy) of what the DP reports."""
    v = aalrt.Vehicle.aalrt(regen_model="constant")
    seg = line.segment("Legehar", "Meskel square-1")
    r = optimal_run(v, seg, running_time_s=70.0, receptivity=0.0, **GRID)
    st = r.steps
    p_el = st.regen_J / st["dt"]
    at_aux = np.abs(p_el / v.aux_power_W - 1) < 0.01
    assert (st.s_end - st.s_start)[at_aux].sum() > 0.3 * seg.length_m
    assert abs(r.recost_net_energy_J - r.net_energy_J) < 5e-4 * r.traction_energy_J


# ---------------------------------------------------------------- edges
def test_edge_energy_constant_model_by_hand(vehicle):
    v = dataclasses.replace(vehicle, regen_model="constant", aux_power_W=0.0)
    e = edge_energy(v, 10.0, 9.0, 50.0, 0.0, 0.0, n_sub=1)
    m = v.effective_mass_kg
    a = (81 - 100) / 100
    # the running resistance's distance mean (v^2 linear in s: exact for C v^2)
    r = 0.5 * (aalrt.running_resistance(10.0, v) + aalrt.running_resistance(9.0, v))
    f_b = -(m * a + r)
    assert e["ok"] and e["dt"] == pytest.approx(100 / 19)
    assert e["electric_force"] == pytest.approx(f_b)  # below the electric limit
    assert e["regen"] == pytest.approx(0.7 * f_b * 9.5 * 100 / 19)


# -------------------------------------------------------------- bad input
def test_bad_input_errors(line, vehicle):
    seg = line.segment("Ayat-2", "Ayat-1")
    with pytest.raises(ValueError, match=r"below the minimum running time \d+\.\d+ s"):
        optimal_run(vehicle, seg, running_time_s=40.0, **GRID)
    with pytest.raises(ValueError, match=r"receptivity must lie in \[0, 1\].*1\.5"):
        optimal_run(vehicle, seg, running_time_s=90.0, receptivity=1.5)
    with pytest.raises(ValueError, match="ds=500 m is too coarse"):
        optimal_run(vehicle, seg, running_time_s=90.0, ds=500.0)
    with pytest.raises(ValueError, match="dv=5 m/s is too coarse"):
        optimal_run(vehicle, seg, running_time_s=90.0, dv=5.0)
    with pytest.raises(ValueError, match="speed limit 0 m/s"):
        optimal_run(vehicle, dataclasses.replace(seg, speed_limit=0.0), running_time_s=90.0)
    with pytest.raises(TypeError, match="aalrt.Vehicle"):
        optimal_run("AALRT", seg, running_time_s=90.0)
    with pytest.raises(ValueError, match="speed limit nan"):
        optimal_run(vehicle, dataclasses.replace(seg, speed_limit=float("nan")), 90.0)
    with pytest.raises(ValueError, match="time_penalty must be finite and >= 0.*inf"):
        optimal_run(vehicle, seg, time_penalty=float("inf"))
    with pytest.raises(ValueError, match="penalties must be finite and >= 0.*-100000"):
        aalrt.driving.optimal_front(vehicle, seg, penalties=[-1e5])
    with pytest.raises(ValueError, match="max_span must be an integer >= 1, got 0"):
        optimal_run(vehicle, seg, 85.0, max_span=0)
    with pytest.raises(ValueError, match="max_passes must be an integer >= 1, got 0"):
        optimal_run(vehicle, seg, 85.0, max_passes=0)
    with pytest.raises(ValueError, match="running_times_s is empty"):
        aalrt.driving.optimal_runs(vehicle, seg, [])


def test_flat_out_brakes_ahead_of_a_lower_speed_limit(vehicle):
    """On the profiled example line (limit drops), flat-out driving brakes at the
    deceleration limit before each lower limit (it once dropped speed within one 0.1 m step,
    at -747 m/s^2), and never exceeds the limit."""
    from aalrt.io.vehicle import data_dir

    line = aalrt.Line.from_file(data_dir() / "lines" / "example_ttobench.json")
    for run in line.runs():
        fo = flat_out(vehicle, run)
        st = fo.steps
        assert st.accel.min() >= -vehicle.decel_limit * (1 + 1e-9), run.label
        lim = np.asarray(run.speed_limit_at(st.s_end.to_numpy()), dtype=float)
        assert np.all(st.v_end.to_numpy() <= lim + 1e-3), run.label


# ---------------------------------------------------------- CasADi + IPOPT
NLP_RUNS = [("Ayat-2", "Ayat-1", 85.0),             # level (0.009 deg)
            ("Meskel square-1", "Legehar", 95.0),   # the steep climb (2.767 deg)
            ("Legehar", "Meskel square-1", 70.0)]   # the steep descent (-2.767 deg)


@pytest.mark.parametrize("model", ["constant", "physical"])
def test_collocation_nlp_agrees(line, model):
    """CasADi + IPOPT collocation (an independent direct transcription, 200 intervals,
    started from its own guess and from the DP's profile, the better kept: IPOPT is a local
    method and the physical model's no-load loss makes the problem non-convex) at the DP's
    running time: net energies agree within 0.5 % of the larger of |net| and the kinetic
    energy at line speed. Measured (2026-12-20, the DP at 1 m with the time search's gap_tol
    5e-5; the NLP's own energy, not re-costed): constant +0.14 / +0.00 / +0.09 %, physical
    +0.39 / +0.00 / +0.34 % on the level run, the climb and the descent (+0.14 / +0.07 / +0.13
    and +0.40 / +0.11 / +0.34 % with gap_tol 1e-3 on the 0.01 m/s lattice; physical was
    +0.56 / +0.10 / +0.43 % on the 0.05 m/s lattice with 48-step spans, an expected failure
    of this bound)."""
    pytest.importorskip("casadi")
    from aalrt.driving import optimal_run_nlp

    v = aalrt.Vehicle.aalrt(regen_model=model)
    for a, b, T in NLP_RUNS:
        seg = line.segment(a, b)
        dp = optimal_run(v, seg, running_time_s=T, ds=1.0, dv=0.05)
        best = None
        for init in (None, dp):
            try:
                nlp = optimal_run_nlp(v, seg, dp.time_s, initial=init, smoothing_W=100.0)
            except RuntimeError:  # IPOPT failed from this start
                continue
            if nlp["status"] == "Solve_Succeeded" and (
                    best is None or nlp["net_energy_J"] < best["net_energy_J"]):
                best = nlp
        assert best is not None, (seg.label, model)
        assert best["time_s"] == pytest.approx(dp.time_s, rel=1e-6)
        scale = max(abs(dp.net_energy_J), v.kinetic_energy_at_line_speed_J)
        assert abs(best["net_energy_J"] - dp.net_energy_J) <= 5e-3 * scale, (seg.label, model)


def test_targets_below_the_minimum_are_raised_to_it_on_request(line, vehicle):
    """optimal_runs(..., at_least_minimum=True): a target below the grid's minimum running
    time is driven at that minimum (flat-out), one above it as asked; without the flag the
    same target is an error naming the minimum."""
    from aalrt.driving import optimal_runs

    seg = line.segment("Ayat-2", "Ayat-1")
    t_min = minimum_running_time(vehicle, seg, **GRID)
    low, ok = optimal_runs(vehicle, seg, [0.9 * t_min, 1.05 * t_min], at_least_minimum=True,
                           **GRID)
    assert low.options["target_time_s"] == pytest.approx(t_min)
    assert low.time_s == pytest.approx(t_min, abs=1e-6)
    assert ok.options["target_time_s"] == pytest.approx(1.05 * t_min)
    assert ok.time_s <= 1.05 * t_min + 1e-6 and ok.net_energy_J < low.net_energy_J
    with pytest.raises(ValueError, match=f"minimum running time {t_min:.2f} s"):
        optimal_runs(vehicle, seg, [0.9 * t_min], **GRID)


def test_targets_after_one_raised_to_the_minimum_are_still_searched(line, vehicle):
    """Saint Michael Church -> Civil service college (500 m), the line comparison's targets
    (1, 1.03, 1.05, 1.1 x the CBR run's 48.49 s, the first below the 1 m grid's minimum and
    raised to it): the first search left two flat-out passes of equal time, and the search
    for the next target stepped back to a multiplier already tried and stopped, returning
    7.23 MJ at 49.9 s for every later target with a duality-gap bound of 111-382 MJ
    (measured before the fix; 5.53 / 4.62 / 3.52 MJ after). Each result must be certified
    (gap bound within the search's gap_tol 1e-3 of its energy scale), use its time, and
    cost less than the one before."""
    from aalrt.driving import optimal_runs

    seg = line.segment("Saint Michael Church", "Civil service college")
    targets = [f * 48.4919 for f in (1.0, 1.03, 1.05, 1.10)]
    res = optimal_runs(vehicle, seg, targets, at_least_minimum=True, ds=1.0, dv=0.05)
    scale = vehicle.kinetic_energy_at_line_speed_J
    for r, T in zip(res[1:], targets[1:], strict=True):
        assert r.options["duality_gap_bound_J"] <= 1e-3 * max(scale, abs(r.net_energy_J))
        assert T - 0.02 <= r.time_s <= T + 1e-6
    nets = [r.net_energy_J for r in res]
    assert all(b < a for a, b in zip(nets, nets[1:], strict=False)), nets


def test_dp_approaches_the_converged_nlp_from_above(line):
    """Level run, constant model, 85 s: the collocation NLP has converged by 400 intervals
    (400 -> 800 moves it by < 0.01 %), and the DP approaches it from above as its grid is
    refined: measured 7.9975 MJ at 1 m / 0.05 m/s (+0.29 %), 7.9922 MJ at 0.5 m / 0.025 m/s
    (+0.23 %) against 7.9740 MJ (800 intervals); bound 0.5 % at 1 m (it was +1.18 % with the
    exact costing on sub-steps before the costing lattice, 8.0688 MJ). The NLP evaluates its
    forces at its intervals' mean speeds and is not re-costed (issue 18 part 4: the 0.1 %
    target is not met at 1 m)."""
    pytest.importorskip("casadi")
    from aalrt.driving import optimal_run_nlp

    v = aalrt.Vehicle.aalrt(regen_model="constant")
    seg = line.segment("Ayat-2", "Ayat-1")
    dp1 = optimal_run(v, seg, running_time_s=85.0)
    dp05 = optimal_run(v, seg, running_time_s=85.0, ds=0.5, dv=0.025)
    nlp = [optimal_run_nlp(v, seg, dp1.time_s, n_intervals=n, smoothing_W=100.0)["net_energy_J"]
           for n in (400, 800)]
    assert abs(nlp[1] - nlp[0]) < 1e-4 * abs(nlp[1])
    assert dp1.net_energy_J > dp05.net_energy_J > nlp[1]
    assert dp1.net_energy_J - nlp[1] < 5e-3 * nlp[1]


# ------------------------------------------------------------- the band
@pytest.mark.parametrize("a,b,f", [("Ayat-2", "Ayat-1", 1.05),
                                   ("Legehar", "Meskel square-1", 1.1),
                                   ("Coca cola", "Lideta", 1.1)])
def test_banded_search_equals_the_whole_grid(line, vehicle, a, b, f):
    """The fine passes in a band around the coarse optimum (the default) give the whole
    grid's result: the same net energy (1e-6 J) and running time, from banded passes."""
    from aalrt.driving.run import simulate_run

    seg = line.segment(a, b)
    T = f * simulate_run(vehicle, seg, "cbr").time_s
    full, banded = (optimal_run(vehicle, seg, running_time_s=T, band=x, **GRID)
                    for x in (False, True))
    assert banded.net_energy_J == pytest.approx(full.net_energy_J, abs=1e-6)
    assert banded.time_s == pytest.approx(full.time_s, abs=1e-9)
    assert banded.options["banded"] and "banded" not in full.options


def test_a_band_too_narrow_is_widened(line, vehicle, monkeypatch):
    """A band of one speed step around the coarse path's speeds at the stage itself is
    touched by the fine optimum: the pass is repeated in wider bands, and the result is the
    whole grid's."""
    from aalrt.driving import search

    seg = line.segment("Ayat-2", "Ayat-1")
    full = optimal_run(vehicle, seg, running_time_s=85.0, band=False, **GRID)
    monkeypatch.setattr(search, "BAND_DV", GRID["dv"])
    monkeypatch.setattr(search, "BAND_DS", 0.0)
    widened = []
    orig = search._Band.solve

    def spy(self, *args, **kw):
        out = orig(self, *args, **kw)
        widened.append(self.widened)
        return out

    monkeypatch.setattr(search._Band, "solve", spy)
    banded = optimal_run(vehicle, seg, running_time_s=85.0, **GRID)
    assert widened and widened[-1] > 0
    assert banded.net_energy_J == pytest.approx(full.net_energy_J, abs=1e-6)


def test_an_uncertified_banded_search_falls_back_to_the_whole_grid(line, vehicle):
    """Where the banded passes leave the duality-gap bound above gap_tol (and the hull's
    facet at the target open), that target is searched again on the whole grid by a search
    that replays the earlier targets first: every result is the whole grid's search's own
    (the first and third targets here forced to fall back by a gap tolerance no search
    meets within two passes; the second certified in its band)."""
    from aalrt.driving.graph import _graph
    from aalrt.driving.search import _CoarseGuess, _TimeSearch

    seg = line.segment("Ayat-2", "Ayat-1")
    g = _graph(vehicle, seg, 1.0, GRID["ds"], GRID["dv"], 48, None)
    calls = [(85.0, 1e-12, 2), (88.0, 1e-3, 8), (92.0, 1e-12, 2), (88.5, 1e-3, 8)]
    out = {}
    for band in (False, True):
        search = _TimeSearch(g, 3e5, _CoarseGuess.make(g, 48, 3e5), band=band)
        out[band] = [search.meet(T, 0.02, tol, n) for T, tol, n in calls]
    assert [info["banded"] for _, info in out[True]][:3] == [False, True, False]
    for (pa, ia), (pb, ib) in zip(out[False], out[True], strict=True):
        assert pb == pa
        if not ib["banded"]:
            assert ib["duality_gap_bound_J"] == ia["duality_gap_bound_J"]
