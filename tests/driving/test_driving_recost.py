"""Every path :func:`aalrt.optimal_run` returns costs what the DP says it costs (issue 18.1).

The oracle, ``tests/driving/_recost.py``, re-costs the returned trajectory (the ``steps`` rows, v^2
linear in s in each) in steps of at most 0.1 m with the track where the train is -- gradient,
curve and tunnel forces looked up at every step, every track breakpoint a step boundary -- and
the same physics written out again from the package's docstrings (it calls none of the
package's force or energy functions). Its net supply energy must agree with the DP's
``net_energy_J`` within 0.05 % (and so must its traction supply and regenerated-used parts),
and its running time with ``time_s``.

Normaliser of the 0.05 %: |DP net energy|; for a near-zero net (|net| < 10 % of the DP's
traction supply energy, e.g. a descent at receptivity 0) the traction supply energy
(``_recost.relative_error``).

Cases (``CASES``): a constant gradient (the level Table A.1 run Ayat-2 -> Ayat-1 and the
2.767 degree descent Legehar -> Meskel square-1), a stepped profile with off-grid gradient
steps, a clothoid curve, a tunnel (vehicle with ``tunnel_factor`` 2) and a lower speed limit,
a smooth raised-cosine hill, a climb-level-descent run with raised-cosine transitions, and
Market -> Ridge of ``data/lines/example_ttobench.json``; physical and constant regeneration
models at receptivity 1 and 0 (every combination on the level run, two per profiled run,
so that each profile sees both models and both receptivities across the file). Running
times about 1.1 x the flat-out minimum. Grid ``GRID`` (5 m / 0.2 m/s), coarse on purpose:
the exactness asked for holds on any grid.

The oracle's own checks come first: it equals the package's own edge physics integrated on
0.1 m sub-steps on a constant track (so a disagreement with the DP there is the DP's
quadrature, not a different physics); a frictionless coast over a hill costs nothing and
conserves energy; a coast under every resistance (Davis, grade, Roeckl curve, tunnel; the
ODE integrated with the package's force functions) needs neither traction nor brake; and
hand values of traction, constant-efficiency regeneration and physical blending in the
fade-out zone.

Run ``python tests/driving/test_driving_recost.py`` to print the table of every case (DP and
re-costed energies, their difference, the traction-force excursion over the tractive
effort along the path).
"""

from __future__ import annotations

import dataclasses
import functools
import math

import _recost as oracle  # the oracle beside the tests (tests/driving is on sys.path)
import numpy as np
import pytest

import aalrt
from aalrt.io.line import Profile, Segment
from aalrt.io.vehicle import KMH, data_dir

GRID = dict(ds=5.0, dv=0.2)
RTOL = 5e-4  # 0.05 %: issue 18, part 1


# ------------------------------------------------------------------- profiles
def _segment(name, length, grad, limit=None, curv=None, tunnels=None):
    """A Segment with a Profile: grad [[start m, deg]], limit [[start m, m/s]], curv
    [[start m, 1/r at start, 1/r at end]], tunnels [[start m, end m, cross section m^2]]."""
    prof = Profile(float(length), np.asarray(grad, dtype=float),
                   np.asarray([[0.0, np.inf]] if limit is None else limit, dtype=float),
                   np.asarray([[0.0, 0.0, 0.0]] if curv is None else curv, dtype=float),
                   np.asarray(np.zeros((0, 3)) if tunnels is None else tunnels, dtype=float))
    low = prof.min_speed_limit()
    return Segment(name, "end", float(length), prof.mean_gradient_deg(), 0, "forward",
                   None if math.isinf(low) else low, prof)


def _deg(permil):
    return np.degrees(np.arctan(np.asarray(permil, dtype=float) / 1e3))


def stepped_segment():
    """1.2 km: gradient steps 0 / +20 / 0 / -25 / +5 permil at off-grid positions, a
    400 m curve with 100 m clothoids, a 300 m tunnel, 50 km/h from 1050.5 m."""
    g = np.array([[0.0, 0.0], [213.3, 20.0], [507.7, 0.0], [711.1, -25.0], [957.9, 5.0]])
    curv = [[0.0, 0.0, 0.0], [251.3, 0.0, 1 / 400], [351.3, 1 / 400, 1 / 400],
            [451.3, 1 / 400, 0.0], [551.3, 0.0, 0.0]]
    return _segment("stepped", 1200.0, np.c_[g[:, 0], _deg(g[:, 1])],
                    limit=[[0.0, np.inf], [1050.5, 50 * KMH]], curv=curv,
                    tunnels=[[603.7, 903.7, 40.0]])


def _sections(length, gradient_permil, step=1.0):
    s = np.arange(0.0, length, step)
    return np.c_[s, _deg(gradient_permil(s + 0.5 * step))]


def hill_segment():
    """1.5 km: a raised-cosine hill 15 m high over 1000 m from 250 m (slope up to
    +/-47 permil), gradient sampled in 1 m sections."""
    L, H, s0, W = 1500.0, 15.0, 250.0, 1000.0

    def g(s):
        inside = (s > s0) & (s < s0 + W)
        return np.where(inside, 1e3 * 0.5 * H * 2 * np.pi / W * np.sin(2 * np.pi * (s - s0) / W),
                        0.0)

    return _segment("hill", L, _sections(L, g))


def climb_level_descent_segment():
    """2.4 km: level, a +20 permil climb, level, a -20 permil descent, level, every change of
    gradient a 150 m raised-cosine transition (the shape of the classic climb-level-descent
    test problem, scaled down), 1 m sections."""
    knots = [(0, 0), (200, 0), (350, 20), (700, 20), (850, 0), (1350, 0), (1500, -20),
             (1850, -20), (2000, 0), (2400, 0)]

    def g(s):
        out = np.zeros_like(s)
        for (a, ga), (b, gb) in zip(knots[:-1], knots[1:], strict=True):
            m = (s >= a) & (s < b)
            out[m] = ga + (gb - ga) * 0.5 * (1 - np.cos(np.pi * (s[m] - a) / (b - a)))
        return out

    return _segment("climb-level-descent", 2400.0, _sections(2400.0, g))


@functools.cache
def _aalrt_line():
    return aalrt.Line.aalrt()


def _segment_of(name):
    if name == "level":
        return _aalrt_line().segment("Ayat-2", "Ayat-1")
    if name == "descent":
        return _aalrt_line().segment("Legehar", "Meskel square-1")
    if name == "stepped":
        return stepped_segment()
    if name == "hill":
        return hill_segment()
    if name == "climb-level-descent":
        return climb_level_descent_segment()
    if name == "market-ridge":
        line = aalrt.Line.from_file(data_dir() / "lines" / "example_ttobench.json")
        return line.segment("Market", "Ridge")
    raise KeyError(name)


# running time [s] per profile: about 1.1 x the flat-out minimum (aalrt.driving.flat_out at
# ds = 0.5 m: level 79.6 s (85 s, as in tests/driving/test_driving.py), descent 63.4 s, stepped
# 87.2 s, hill 103.3 s, climb-level-descent 147.2 s, market-ridge 72.8 s)
TIMES = {"level": 85.0, "descent": 70.0, "stepped": 96.0, "hill": 114.0,
         "climb-level-descent": 162.0, "market-ridge": 80.0}
TUNNEL_FACTOR = {"stepped": 2.0}  # assumed, so that the tunnel force is not zero

CASES = [("level", m, r) for m in ("physical", "constant") for r in (1.0, 0.0)] + [
    ("descent", "physical", 0.0), ("descent", "constant", 1.0),
    ("stepped", "physical", 1.0), ("stepped", "constant", 0.0),
    ("hill", "physical", 0.0), ("hill", "constant", 1.0),
    ("climb-level-descent", "physical", 1.0), ("climb-level-descent", "constant", 0.0),
    ("market-ridge", "physical", 1.0), ("market-ridge", "physical", 0.0),
]


def _ids(case):
    return f"{case[0]}-{case[1]}-r{case[2]:g}"


def vehicle_for(profile, model):
    v = aalrt.Vehicle.aalrt(regen_model=model)
    if profile in TUNNEL_FACTOR:
        v = dataclasses.replace(v, tunnel_factor=TUNNEL_FACTOR[profile])
    return v


@functools.cache
def solved(profile, model, receptivity):
    """(vehicle, segment, DP result, re-costed) of one case, computed once per session."""
    v = vehicle_for(profile, model)
    seg = _segment_of(profile)
    res = aalrt.optimal_run(v, seg, TIMES[profile], receptivity=receptivity, **GRID)
    return v, seg, res, oracle.recost(v, seg, res, receptivity)


# ---------------------------------------------------------- the oracle's own checks
def _rows(s, v):
    """A steps-like frame of the path through nodes (s, v), v^2 linear in each row."""
    import pandas as pd

    return pd.DataFrame({"s_start": s[:-1], "s_end": s[1:], "v_start": v[:-1],
                         "v_end": v[1:]})


@pytest.mark.parametrize("model", ["physical", "constant"])
@pytest.mark.parametrize("receptivity", [1.0, 0.0])
def test_oracle_equals_the_package_physics_finely_integrated(model, receptivity):
    """On a constant track the oracle and the package's own edge physics
    (``aalrt.driving.edge_energy`` on sub-steps of <= 0.1 m, row by row) cost the DP's path
    alike within 0.002 % of the traction supply energy (measured: <= 0.00025 %; the rest
    is mean-speed against midpoint evaluation), and the running times are equal: where the
    DP disagrees with the oracle on such a track, it is the DP's coarser quadrature."""
    from aalrt.driving import edge_energy
    from aalrt.physics.resistance import grade_resistance

    v, seg, res, rc = solved("level", model, receptivity)
    st = res.steps
    s_a, s_b = st.s_start.to_numpy(), st.s_end.to_numpy()
    v2a, v2b = st.v_start.to_numpy() ** 2, st.v_end.to_numpy() ** 2
    n = np.maximum(np.ceil((s_b - s_a) / 0.1 - 1e-9).astype(int), 1)
    k = np.repeat(np.arange(len(n)), n)  # row of each sub-step
    q = np.arange(k.size) - np.repeat(np.cumsum(n) - n, n)  # its index within the row
    f0, f1 = q / n[k], (q + 1) / n[k]
    va = np.sqrt(np.maximum(v2a[k] + (v2b[k] - v2a[k]) * f0, 0.0))
    vb = np.sqrt(np.maximum(v2a[k] + (v2b[k] - v2a[k]) * f1, 0.0))
    g = seg.gradient_deg
    e = edge_energy(v, va, vb, (s_b - s_a)[k] / n[k], g, float(grade_resistance(g, v)),
                    receptivity, n_sub=1)
    supply, used, dt = (float(e[key].sum()) for key in ("supply", "used", "dt"))
    assert abs(rc.net_J - (supply - used)) <= 2e-5 * supply
    # the time of the last centimetres to a standstill is sqrt(2 ds / a): where the two cut the
    # final row at positions that differ by rounding (1e-13 m at 1 km), it moves by ~1e-7 s
    assert rc.time_s == pytest.approx(dt, abs=1e-6)


def test_oracle_frictionless_coast_over_a_hill_costs_nothing():
    """No running resistance, effective mass 1.08 M: coasting over the raised-cosine hill,
    0.5 M_ef v^2 + M g z is constant, so v^2 is linear in s on every 1 m section; the
    oracle charges no traction and no braking (1e-9 of the potential energy), its grade
    work is M g (z_end - z_start) = 0 and its time is the sum of 2 d / (v_a + v_b)."""
    v = aalrt.Vehicle.aalrt(davis=(0.0, 0.0, 0.0), rotary_mass_coefficient=1.08)
    seg = hill_segment()
    prof = seg.profile
    s = np.r_[prof.gradient[:, 0], seg.length_m]
    dz = np.sin(np.radians(prof.gradient[:, 1])) * np.diff(s)
    z = np.r_[0.0, np.cumsum(dz)]
    v0 = 19.0
    speed = np.sqrt(v0**2 - 2 * v.mass_kg * v.g * z / v.effective_mass_kg)
    rc = oracle.recost(v, seg, _rows(s, speed), 1.0)
    pe = v.mass_kg * v.g * z.max()  # 15 m of height
    assert rc.traction_work_J < 1e-9 * pe
    assert rc.electric_work_J + rc.friction_work_J < 1e-9 * pe
    assert abs(rc.grade_work_J) < 1e-9 * pe
    assert abs(rc.ledger_residual_J()) < 1e-9 * pe
    t = float(np.sum(2 * np.diff(s) / (speed[:-1] + speed[1:])))
    assert rc.time_s == pytest.approx(t, rel=1e-12)
    # the same coast with a brake force of 1 kN: all of it electric, 0.7 of it regenerated
    v2 = dataclasses.replace(v, regen_model="constant", aux_power_W=0.0)
    speed2 = np.sqrt(v0**2 - 2 * (v.mass_kg * v.g * z + 1e3 * s) / v.effective_mass_kg)
    rc2 = oracle.recost(v2, seg, _rows(s, speed2), 1.0)
    assert rc2.electric_work_J == pytest.approx(1e3 * seg.length_m, rel=1e-9)
    assert rc2.regen_J == pytest.approx(0.7e3 * seg.length_m, rel=1e-9)
    assert rc2.traction_work_J < 1e-9 * pe


def test_oracle_coast_under_every_resistance_needs_no_force():
    """Coasting on the stepped profile (grade steps, clothoid curve, tunnel with factor 2):
    the ODE d(v^2)/ds = -2 (R_b + R_g + R_c + R_t) / M_ef integrated section by section with
    the package's force functions, sampled every 0.25 m (and at every breakpoint); the
    oracle finds neither traction nor braking beyond 1e-4 of the resistance work (measured
    3.3e-5 each, equal and opposite: each 0.25 m row is a chord of the curved v^2(s)), and
    its running, grade, curve and tunnel work each equal the ODE's integrals
    within 1e-5 (the oracle's forces are the package's)."""
    from scipy.integrate import solve_ivp

    from aalrt.physics.resistance import (
        curve_resistance,
        grade_resistance,
        running_resistance,
        tunnel_resistance,
    )

    v = dataclasses.replace(aalrt.Vehicle.aalrt(), tunnel_factor=2.0)
    seg = stepped_segment()
    m = v.effective_mass_kg

    def forces(s, u):
        speed = math.sqrt(max(u, 0.0))
        return (float(running_resistance(speed, v)),
                float(grade_resistance(seg.gradient_at(s), v)),
                float(curve_resistance(seg.radius_at(s), v)),
                float(tunnel_resistance(speed, v, seg.in_tunnel_at(s))))

    def rhs(s, y):
        f = forces(s, y[0])
        return [-2 * sum(f) / m, *f]

    bp = oracle._breakpoints(seg)
    edges = np.r_[0.0, bp[(bp > 0) & (bp < seg.length_m)], seg.length_m]
    nodes, u2 = [0.0], [19.0**2]
    y = np.r_[19.0**2, 0.0, 0.0, 0.0, 0.0]
    for a, b in zip(edges[:-1], edges[1:], strict=True):
        # evaluate inside the section (the track lookups are right-continuous)
        ss = np.linspace(a, b, max(int(math.ceil((b - a) / 0.25)), 1) + 1)
        sol = solve_ivp(lambda s, yy, a=a, b=b: rhs(min(max(s, a + 1e-9), b - 1e-9), yy), (a, b), y,
                        t_eval=ss, rtol=1e-11, atol=1e-9, method="DOP853")
        nodes += list(ss[1:])
        u2 += list(sol.y[0, 1:])
        y = sol.y[:, -1]
    work = y[1:]
    s = np.asarray(nodes)
    speed = np.sqrt(np.asarray(u2))
    assert speed.min() > 5.0
    rc = oracle.recost(v, seg, _rows(s, speed), 1.0)
    total = float(work.sum())
    assert rc.traction_work_J < 1e-4 * total
    assert rc.electric_work_J + rc.friction_work_J < 1e-4 * total
    for got, want in zip((rc.running_work_J, rc.grade_work_J, rc.curve_work_J,
                          rc.tunnel_work_J), work, strict=True):
        assert got == pytest.approx(want, rel=1e-5, abs=1e-5 * total)
    assert rc.tunnel_work_J > 0.01 * total and rc.curve_work_J > 0.01 * total


def test_oracle_hand_values():
    """(a) Level, Davis (A, 0, 0), 0 -> 10 m/s at 0.5 m/s^2 over 100 m: traction work
    (M_ef a + A) L, supply / eta_t, time 20 s. (b) Constant model (0.7), no resistance,
    15 -> 10 m/s at 0.3 m/s^2 (electric brake not limiting): regen 0.7 M_ef a L; at
    receptivity 0 only the 40 kW auxiliaries, for 16.67 s. (c) Physical model, holding
    1.2 m/s on a -5 degree descent (fade-out zone): the electric brake gives its faded
    adhesion limit, friction the rest; P_el = 0.85 F_e v - 10 kW; at receptivity 0
    min(P_el, 40 kW)."""
    from aalrt.physics.adhesion import adhesion_force

    A = 700.0
    v = aalrt.Vehicle.aalrt(davis=(A, 0.0, 0.0))
    m = v.effective_mass_kg
    level = Segment("a", "b", 100.0, 0.0, 0, "forward")
    s = np.linspace(0.0, 100.0, 11)
    rc = oracle.recost(v, level, _rows(s, np.sqrt(2 * 0.5 * s)), 1.0)
    assert rc.traction_work_J == pytest.approx((m * 0.5 + A) * 100.0, rel=1e-12)
    assert rc.traction_supply_J == pytest.approx((m * 0.5 + A) * 100.0 / 0.7, rel=1e-12)
    assert rc.time_s == pytest.approx(20.0, rel=1e-12)
    assert rc.regen_J == 0.0

    v = aalrt.Vehicle.aalrt(davis=(0.0, 0.0, 0.0), regen_model="constant")
    L = (15.0**2 - 10.0**2) / (2 * 0.3)
    seg = Segment("a", "b", L, 0.0, 0, "forward")
    s = np.linspace(0.0, L, 7)
    speed = np.sqrt(15.0**2 - 2 * 0.3 * s)
    for r, used in ((1.0, 0.7 * m * 0.3 * L), (0.0, 40e3 * 5.0 / 0.3)):
        rc = oracle.recost(v, seg, _rows(s, speed), r)
        assert rc.regen_J == pytest.approx(0.7 * m * 0.3 * L, rel=1e-12)
        assert rc.used_J == pytest.approx(used, rel=1e-9)
        assert rc.net_J == pytest.approx(-used, rel=1e-9)
        assert rc.friction_work_J == 0.0

    v = aalrt.Vehicle.aalrt()
    grad, u = -5.0, 1.2
    seg = Segment("a", "b", 30.0, grad, 0, "forward")
    A_, B_, C_ = 691.891, 0.58910, 1.556599  # eq. 3.8 at rated load
    f_b = v.mass_kg * v.g * math.sin(math.radians(5.0)) - (A_ + B_ * u + C_ * u * u)
    fade = (u - 3 * KMH) / (5 * KMH)
    f_e = min(f_b, fade * float(adhesion_force(u, grad, v)))
    assert f_e < f_b  # the fade-out binds
    p_el = 0.85 * f_e * u - 10e3
    t = 30.0 / u
    for r, used in ((1.0, p_el * t), (0.0, min(p_el, 40e3) * t)):
        rc = oracle.recost(v, seg, _rows(np.array([0.0, 30.0]), np.array([u, u])), r)
        assert rc.electric_work_J == pytest.approx(f_e * 30.0, rel=1e-9)
        assert rc.friction_work_J == pytest.approx((f_b - f_e) * 30.0, rel=1e-9)
        assert rc.regen_J == pytest.approx(p_el * t, rel=1e-9)
        assert rc.used_J == pytest.approx(used, rel=1e-9)


# ----------------------------------------------------------------- the DP, re-costed
# Opt-in (AALRT_RECOST=1) until issue 18's costing lattice: every case now runs by default
# (2-7 s each on 2 cores, solved once for the three tests below).
DP_CASES = [pytest.param(c, id=_ids(c)) for c in CASES]


@pytest.mark.parametrize("case", DP_CASES)
def test_dp_energy_is_what_its_path_costs(case):
    """The DP's net energy equals the re-costed net energy of its own path within 0.05 %
    (normaliser: module docstring), and the running times agree to 1e-6 s."""
    v, seg, res, rc = solved(*case)
    rel, _ = oracle.relative_error(res.net_energy_J, res.traction_energy_J, rc.net_J)
    assert rc.time_s == pytest.approx(res.time_s, abs=1e-6)
    assert abs(rel) <= RTOL, (
        f"{_ids(case)}: DP {res.net_energy_J / 1e6:.5f} MJ, re-costed {rc.net_J / 1e6:.5f} MJ "
        f"({100 * rel:+.3f} %)")


@pytest.mark.parametrize("case", DP_CASES)
def test_dp_traction_and_regeneration_are_what_its_path_costs(case):
    """The parts of the net energy agree too, each within 0.05 % of the same normaliser:
    the traction supply energy and the regenerated energy used (an exact costing gets both
    right, not only their difference)."""
    v, seg, res, rc = solved(*case)
    _, norm = oracle.relative_error(res.net_energy_J, res.traction_energy_J, rc.net_J)
    d_tr = rc.traction_supply_J - res.traction_energy_J
    d_used = rc.used_J - res.regen_used_J
    assert abs(d_tr) <= RTOL * norm, f"{_ids(case)}: traction {d_tr / 1e3:+.1f} kJ"
    assert abs(d_used) <= RTOL * norm, f"{_ids(case)}: regeneration used {d_used / 1e3:+.1f} kJ"


@pytest.mark.parametrize("case", DP_CASES)
def test_dp_path_respects_speed_and_rate_limits(case):
    """Along the whole path (every 0.1 m): speed <= the local limit and the line speed,
    acceleration under traction <= accel_limit, deceleration <= decel_limit; the mechanical
    ledger of the re-costing closes."""
    v, seg, res, rc = solved(*case)
    lim = rc.limits
    assert lim["speed_over_limit"] <= 1e-6
    assert lim["accel_over_limit"] <= 1e-9
    assert lim["decel_over_limit"] <= 1e-9
    assert abs(rc.ledger_residual_J()) <= 1e-9 * rc.traction_work_J



@pytest.mark.parametrize("model", ["physical", "constant"])
def test_a_step_whose_force_changes_sign_is_costed_by_both_parts(model):
    """A constant-acceleration step on the level whose wheel force is zero at its mid speed
    (a slowing at the resistance's own rate: pulling at its fast end, braking at its slow
    one) costs its traction and braking parts apart (``aalrt.driving.edge.sign_split``): its
    traction work and regenerated energy within 1 % of the oracle's every 1 mm (measured
    0.03 %). Costed at its mean force alone its traction work was 0 and its regenerated
    energy 6 % of the oracle's (the force spreads over 52 N along the 868 m step: 5.6 kJ of
    traction missed)."""
    from aalrt.driving import edge_energy
    from aalrt.physics.resistance import running_resistance

    v = dataclasses.replace(aalrt.Vehicle.aalrt(regen_model=model), aux_power_W=0.0)
    va, vb = 17.0, 16.0
    # the step's length such that its deceleration is the resistance's distance mean's
    r_mean = 0.5 * float(running_resistance(va, v) + running_resistance(vb, v))
    d = (va**2 - vb**2) * v.effective_mass_kg / (2 * r_mean)
    seg = Segment("a", "b", d, 0.0, 0, "forward")
    rc = oracle.recost(v, seg, _rows(np.array([0.0, d]), np.array([va, vb])), 0.0, h=1e-3)
    e = edge_energy(v, va, vb, d, 0.0, 0.0, 0.0, n_sub=1)
    assert rc.traction_work_J > 1e3
    assert float(e["traction_work"]) == pytest.approx(rc.traction_work_J, rel=1e-2)
    # the physical model's no-load loss takes all of the braking part's ~0.3 kW
    assert rc.regen_J > 1e3 if model == "constant" else rc.regen_J == 0.0
    assert float(e["regen"]) == pytest.approx(rc.regen_J, rel=1e-2)
    # the ledger closes: traction less braking work is the mean force's work (0 here)
    brake = float(e["electric_work"] + e["friction_work"])
    assert float(e["traction_work"]) - brake == pytest.approx(0.0, abs=1e-6 * brake)



@pytest.mark.parametrize("model", ["physical", "constant"])
def test_a_step_whose_brake_crosses_the_electric_limit_is_costed_by_both_brakes(model):
    """A constant-acceleration step gaining speed down the 2.767 deg descent (15.5 ->
    16.5 m/s) whose braking force equals the electric brake's limit at its mid speed: the
    power limit falls from 23.5 to 22.1 kN along it, so friction works over its faster half
    (``aalrt.driving.edge.limit_split``). Its friction work within 1 % of the oracle's every
    1 mm and its regenerated energy within 0.01 % (measured 0.10 % and 0.001 %). Costed at
    its mid speed alone the electric brake took 88 J of the oracle's 38.6 kJ of friction and
    the step regenerated 0.8 % too much."""
    from aalrt.driving import edge_energy
    from aalrt.physics.blending import electric_brake_limit
    from aalrt.physics.resistance import grade_resistance, running_resistance

    v = aalrt.Vehicle.aalrt(regen_model=model)
    g, va, vb = -2.767, 15.5, 16.5
    tf = float(grade_resistance(g, v))
    r_mean = 0.5 * float(running_resistance(va, v) + running_resistance(vb, v))
    # the acceleration at which the braking force is the limit at the mid speed
    a = (-tf - r_mean - float(electric_brake_limit(16.0, g, v))) / v.effective_mass_kg
    d = (vb**2 - va**2) / (2 * a)
    seg = Segment("a", "b", d, g, 0, "forward")
    rc = oracle.recost(v, seg, _rows(np.array([0.0, d]), np.array([va, vb])), 1.0, h=1e-3)
    e = edge_energy(v, va, vb, d, g, tf, 1.0, n_sub=1)
    assert rc.friction_work_J > 3e4
    assert float(e["friction_work"]) == pytest.approx(rc.friction_work_J, rel=1e-2)
    assert float(e["regen"]) == pytest.approx(rc.regen_J, rel=1e-4)


def test_the_limit_split_never_makes_the_electric_force_negative():
    """Where the electric brake's limit is near 0 (its fade-out), the affine excess of
    ``limit_split`` would take the limit below 0 inside a step: the electric force is then 0,
    not negative, and a step that does not brake has none (it was -spread / 8 there, energy
    neutral only because the physical model's power is cut at 0)."""
    from aalrt.driving.edge import limit_split

    f_e = limit_split(np.array([0.0, 10.0, 10.0, 5e3]), np.array([0.0, 0.0, 20.0, 1e4]),
                      np.array([100.0, 100.0, 100.0, 100.0]))
    assert f_e[0] == 0.0 and f_e[1] == 0.0  # no braking; a limit of ~0
    assert 0.0 < f_e[2] < 10.0  # crossing inside the step: friction over part of it
    assert f_e[3] == 5e3  # far below the limit: all electric

def test_a_long_coasting_run_is_not_cheaper_than_its_path():
    """A 3 km level run whose optimum coasts, at receptivity 0 and without auxiliaries (every
    joule braked is lost): the DP's net energy is within 1 J (1e-7 of its 12.4 MJ) of its
    path re-costed every 0.1 m (measured 0.03 J). Its coasting edges' 0.05 m/s sub-steps of
    ~20 m each cross F = 0 once; costed at their mean force, with the running resistance at
    their mid speed, the DP reported 38 J less than its path costs (on the 48.5 km intercity
    run of ``benchmarks/accuracy.py`` at 10 m, 0.37 kJ)."""
    from aalrt.driving import flat_out

    v = dataclasses.replace(aalrt.Vehicle.aalrt(regen_model="constant"), aux_power_W=0.0)
    seg = Segment("a", "b", 3000.0, 0.0, 0, "forward")
    T = 1.2 * flat_out(v, seg, ds=1.0).time_s
    res = aalrt.optimal_run(v, seg, T, receptivity=0.0, ds=4.0, dv=0.2)
    assert (res.steps.regime == "coast").sum() >= 10
    rc = oracle.recost(v, seg, res, 0.0)
    assert abs(rc.net_J - res.net_energy_J) <= 1.0, (rc.net_J, res.net_energy_J)

def _table():
    rows = []
    for case in CASES:
        v, seg, res, rc = solved(*case)
        rel, norm = oracle.relative_error(res.net_energy_J, res.traction_energy_J, rc.net_J)
        rows.append(dict(case=_ids(case), dp_net_MJ=res.net_energy_J / 1e6,
                         recost_net_MJ=rc.net_J / 1e6, diff_pct=100 * rel,
                         norm_MJ=norm / 1e6,
                         d_traction_kJ=(rc.traction_supply_J - res.traction_energy_J) / 1e3,
                         d_regen_kJ=(rc.regen_J - res.regen_energy_J) / 1e3,
                         d_used_kJ=(rc.used_J - res.regen_used_J) / 1e3,
                         tunnel_kJ=rc.tunnel_work_J / 1e3,
                         dt_s=rc.time_s - res.time_s, time_s=res.time_s,
                         trac_over_effort_pct=100 * rc.limits["traction_over_effort"]))
    return rows


if __name__ == "__main__":
    import pandas as pd

    pd.set_option("display.width", 250)
    print(pd.DataFrame(_table()).to_string(index=False, float_format=lambda x: f"{x:.5g}"))
