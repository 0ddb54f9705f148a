"""Energy-optimal driving of a whole run with regeneration: exact dynamic programming over
position, running-time targets through a Lagrange multiplier on time.

The problem
-----------
Drive one run of length L from standstill to standstill (or from ``v_start`` to ``v_end``,
each the nearest speed of the grid) in a running time T, minimising

    J = E_supply - E_used,   E_supply = W_traction / eta_t,
    E_used = E_aux,served + receptivity * (E_el - E_aux,served),

where W_traction is the traction work at the wheels, eta_t the vehicle's
``transfer_efficiency`` (eq. 2.41: the wheels get eta_t of the supply's power), E_el the
electrical energy the traction chain delivers while braking
(:func:`aalrt.blending.regen_power` of the vehicle's ``regen_model``), of which the auxiliary
load takes its share first (:func:`aalrt.blending.split_regen`): that share saves supply energy
whatever the line's receptivity, the surplus goes to the line, where the fraction
``receptivity`` is used. The auxiliaries' own draw P_aux T depends on the running time only,
so at a given T it is a constant: it is left out of J (and of ``net_energy_J``) and reported
beside it (``aux_energy_J``). At ``receptivity=1`` J is the net energy of
:class:`aalrt.run.RunResult` (traction supply minus all regenerated energy).

The method
----------
A distance grid s_i = i ds (i = 0..N, ds = L/N) and a speed grid v_j = j dv (j = 0..J,
v_J <= the line speed). A transition (an *edge*) from node (i, j) to node (i + k, j + d)
covers k ds at constant acceleration a = (v_b^2 - v_a^2) / (2 k ds); it implies the wheel
force F = M_ef a + R_b(v_mean) + R_g + R_c (running, grade and curve resistance, the track
ones averaged over the edge). F > 0 is traction, allowed up to the tractive effort at v_mean
(power and adhesion, :func:`aalrt.traction.tractive_effort`) with a <= ``accel_limit``;
F < 0 is braking, allowed up to the deceleration limit, met by the electric brake up to
:func:`aalrt.blending.electric_brake_limit` (electric first; all of it under
``"wang_rakha"``), the rest by friction; F = 0 within the grid's force resolution is
coasting, a = 0 is speed holding. The track (``segment.gradient_at``, ``radius_at`` with
:func:`aalrt.resistance.curve_resistance`, ``speed_limit_at``; the run's constant gradient and
limit without a profile) is cut into sections of constant track at every breakpoint
(gradient, curvature piece -- a clothoid in pieces of at most 50 m at its mean curve force --,
tunnel, speed limit: :mod:`aalrt._driving_track`); the distance grid is uniform within each
section with a node on every breakpoint, and no edge leaves its section, so every edge is
costed on the track as it is along it (a wheel force that changes sign at a crest falls on
two edges, traction and braking each at its own efficiency). Tunnel resistance
(:func:`aalrt.resistance.tunnel_resistance`) is part of the running resistance inside a
tunnel. A run of consecutive pieces each shorter than :data:`MERGE_STEPS` distance steps (a
profile sampled every metre) is joined into one section of at least that length, costed by
the DP on its pieces' mean track force (full traction planned on the largest, the electric
brake on the smallest, every sub-step feasible on every piece); the result then reports its
path costed on the pieces as they are, and the DP's own sum in
``options["dp_net_energy_J"]`` (``options["merged_sections"]`` counts such sections).

Each edge is costed on a speed lattice (:class:`_Lattice`: the speed grid's step cut into
parts of at most :data:`DV_FINE`, 0.05 m/s): sub-steps are bounded by lattice speeds (every
lattice interval; forces, limits and powers at each sub-step's mean speed, looked up once
per lattice speed), and the limit curves are built from lattice pieces of constant rate that
stay within the limits all along each piece, summed once, so that a curve from v_a to v_b
costs a difference of two cumulative sums. Every result carries the path re-costed by a fine
integration (:meth:`DrivingResult.recost`, 0.1 m, the track looked up at each step) beside
its reported energy (``summary()["recost_diff_pct"]``): within 0.05 % of the traction
energy on constant, stepped, sampled and smooth profiles (``tests/test_driving_exact.py``,
``tests/test_driving_recost.py``). The DP is the exact optimum over all trajectories made
of such edges (``tests/test_driving.py`` checks it against brute force).

Why edges of several steps: with ds = 1 m and dv = 0.05 m/s, one speed step per distance step
at 19 m/s is an acceleration of v dv / ds = 0.97 m/s^2; coasting (0.02-0.03 m/s^2) and the
power-limited traction at top speed (0.28 m/s^2) are not on such a grid. A DP restricted to
one-step edges would fake coasting with speed holding (traction) and brake notches, and could
not accelerate past about 11 m/s. The edge set of speed level j therefore holds (a) every
speed change within reach over one distance step, (b) the natural coast (no force) over
d = 1..20 speed steps, the spans rounded up and down, so that coasting needs at most a
1/k-th of the running resistance from the brakes or the motors, (c) for speed changes of d
steps (a geometric set of d), the span of each limit curve rounded up -- full traction along
the tractive-effort curve, braking at the deceleration limit, the electric brake at its limit
(slowing, or gaining speed under it on a descent) -- so that the hold in the edge's limit
realisation is under one distance step, and (d) one speed step over k = 2..``max_span``
distance steps (every k up to 12, then about 20 % apart; two speed steps over k = 3, 5), the
slow rates.

Each edge has three realisations (:data:`REALISATIONS`) and the DP takes the best under the
current multiplier: constant acceleration; the limit rate -- full traction along the
tractive-effort curve up to v_b and then holding v_b, or holding v_a and then braking at the
deceleration limit down to v_b (the Pontryagin arcs, so the minimum running time is flat-out
driving to within a fraction of a speed step); and the electric brake at its limit, no
friction (the arc the regeneration models favour: without it the DP mixes friction notches
with partial braking, 1-3 % dearer). Forces, limits and powers are evaluated on every lattice
sub-step, and traction within the tractive effort is checked at both ends of each sub-step
too, so a long edge never exceeds the power limits at its fast end.

Running time: the Lagrangian J + lam T is minimised by one DP pass per multiplier lam; the
first multiplier comes from the same search on a grid 4x coarser in distance and speed
(:class:`_CoarseGuess`, 16x fewer nodes), then the bracket is closed by regula falsi in log(lam)
and by the hull (secant) method on the lower convex hull of (T, J) -- the multiplier analogue
of bisection. The hull's vertices alone would leave the path up to seconds short of the
target where the front is nearly straight (under physical blending it is, at the electric
brake's power limit), so every pass keeps its value function and its policy's time-to-go,
and :meth:`_Graph.deviations` searches the paths one edge away from the pass's optimum (the
base path up to a node, another edge, then the policy): the cheapest with time <= T, which
meets T to within ``time_tol_s`` (0.02 s) in nearly all runs. Weak duality bounds how much
better the true optimum at T could be: ``duality_gap_bound_J`` = J(path) - max over the
evaluated lam of [L(lam) - lam T] >= 0; the search stops when it is below ``gap_tol`` (0.1 %)
of the larger of |J| and the kinetic energy at the top speed. Arriving early is feasible
(the train waits), so a path under T is a valid answer at T, and the bound covers the rest.
``time_penalty=mu`` minimises J + mu T directly (one point of the front per mu).

What is left out: the jerk limit. Carrying it would make the acceleration part of the state
(one more grid dimension, 20-50x the work). Its cost is small: each change of regime
(traction -> coast -> brake) takes |delta a| / J, about 0.5 s at J = 2 m/s^3, during which the
train runs at an intermediate rate; over the four switches of a run that is about 1-2 s of
blended driving and well under 1 % of the energy. The baseline CBR of the thesis brakes with
an instant onset too.
"""

from __future__ import annotations

import dataclasses
import math
import warnings
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from . import _dp_kernel
from ._driving_track import (
    fine_recost,
    split_on_track,
    track_pieces,
)
from .blending import electric_brake_limit, regen_power, split_regen
from .line import Segment
from .resistance import (
    curve_resistance,
    grade_resistance,
    running_resistance,
    tunnel_resistance,
)
from .traction import tractive_effort
from .vehicle import Vehicle

REGIMES = ("traction", "hold", "coast", "electric", "friction")
"""Regime of a step: traction, speed holding (a = 0, by traction or brake), coasting (no force
within the grid's force resolution), electric braking (electric brake only), friction braking
(electric brake at its limit and friction for the rest)."""

_TOL = 1e-9


# ------------------------------------------------------------------------ track
def _track(segment, s):
    """Gradient [deg], speed limit [m/s, inf where none] and radius [m] at positions s."""
    s = np.asarray(s, dtype=float)
    grad = np.broadcast_to(np.asarray(segment.gradient_at(s), dtype=float), s.shape).astype(float)
    lim = np.broadcast_to(np.asarray(segment.speed_limit_at(s), dtype=float), s.shape).astype(float)
    radius = np.broadcast_to(np.asarray(segment.radius_at(s), dtype=float), s.shape)
    return grad, lim, radius


def _curve_force(radius, vehicle):
    """Curve resistance [N] at radii ``radius`` (:func:`aalrt.resistance.curve_resistance`)."""
    return np.asarray(curve_resistance(np.asarray(radius, dtype=float), vehicle), dtype=float)


# ------------------------------------------------------------------- one edge
N_SUB = 4
"""Sub-steps over which an edge's constant-acceleration motion is integrated (forces, limits
and power at each sub-step's mean speed): with edges of up to tens of metres, limits checked
at the edge's mean speed alone would let the train exceed its power limits at the edge's
fast end (by 15 % over a 20 m braking edge from 19 m/s)."""


def _uniform_step(vehicle, v_a, v_b, d, gradient_deg, track_force_N, receptivity,
                  tunnel_fraction=0.0, check=True, lookups=None):
    """One constant-acceleration step, forces at the mean speed (see :func:`edge_energy`).

    ``lookups``: (running + tunnel resistance [N], tractive effort [N], electric-brake limit
    capped at M_ef decel_limit [N]) at the steps' mean speeds, precomputed (the costing
    lattice, :class:`_Lattice`); None: evaluated here."""
    m = vehicle.effective_mass_kg
    vsum = v_a + v_b
    vm = 0.5 * vsum
    empty = np.asarray(d) <= 0  # a zero-length sub-step (the low-speed split): no effect
    with np.errstate(divide="ignore", invalid="ignore"):
        dt = np.where(vsum > 0, 2 * d / np.where(vsum > 0, vsum, 1.0), np.inf)
        dt = np.where(empty, 0.0, dt)
        a = np.where(empty, 0.0, (v_b**2 - v_a**2) / (2 * np.where(empty, 1.0, d)))
    if lookups is None:
        r_b = running_resistance(vm, vehicle)
        if vehicle.tunnel_factor != 1.0 and np.any(tunnel_fraction):
            r_b = r_b + tunnel_resistance(vm, vehicle) * np.asarray(tunnel_fraction,
                                                                    dtype=float)
        f_t = tractive_effort(vm, gradient_deg, vehicle)
    else:
        r_b, f_t, f_lim = lookups
    force = m * a + r_b + track_force_N
    trac = np.maximum(force, 0.0)
    brake = np.maximum(-force, 0.0)
    ok = np.isfinite(dt)
    ok &= (trac <= f_t * (1 + _TOL) + _TOL) & ~((force > 0) & (a > vehicle.accel_limit + _TOL))
    ok &= -a <= vehicle.decel_limit + _TOL
    if vehicle.regen_model == "wang_rakha":
        f_e = brake
    else:
        if lookups is None:
            f_lim = np.minimum(electric_brake_limit(vm, gradient_deg, vehicle),
                               m * vehicle.decel_limit)
        f_e = np.minimum(brake, f_lim)
    f_f = brake - f_e
    if vehicle.friction_force_N is not None:
        ok &= f_f <= vehicle.friction_force_N * (1 + _TOL)
    if not check:  # re-costing a given motion: every step counts, feasible or not
        ok = np.isfinite(dt)
    p_el = regen_power(f_e, brake, vm, np.maximum(-a, 0.0), vehicle)
    dtt = np.where(ok, dt, 0.0)
    aux, line, used_line = split_regen(np.where(ok, p_el, 0.0), vehicle, receptivity)
    return dict(ok=ok, dt=dt, force=force, electric_force=f_e, friction_force=f_f,
                traction_work=trac * d, running_work=r_b * d,
                track_work=np.asarray(track_force_N) * d + 0 * d, electric_work=f_e * d,
                friction_work=f_f * d, regen=np.where(ok, p_el, 0.0) * dtt, aux_served=aux * dtt,
                to_line=line * dtt, used=(aux + used_line) * dtt)


def _sub_fractions(v_a, v_b, n_sub):
    """Distance fractions [0 .. 1] of the bounds of an edge's ``n_sub`` sub-steps.

    The mean of equal-distance and equal-speed (equal-time at constant acceleration) bounds:
    equal distances alone put most of the time of a stop into its last sub-step (v ~ sqrt(s)
    near standstill), where the electric brake fades and the auxiliaries' share is taken,
    equal speeds alone put a near-constant-speed edge into one sub-step."""
    if n_sub == 1:
        return [0.0, 1.0]
    v_a, v_b = np.asarray(v_a, dtype=float), np.asarray(v_b, dtype=float)
    den = v_b**2 - v_a**2
    flat = np.abs(den) <= 1e-12 * np.maximum(v_a**2 + v_b**2, 1e-30)
    out = []
    for q in range(n_sub + 1):
        x = q / n_sub
        vq = v_a + (v_b - v_a) * x
        with np.errstate(divide="ignore", invalid="ignore"):
            g = np.where(flat, x, (vq**2 - v_a**2) / np.where(flat, 1.0, den))
        out.append(0.5 * x + 0.5 * g if q not in (0, n_sub) else np.full(np.shape(den), x))
    return out


V_LOW = 3.0
"""Below this speed an edge is integrated in :data:`N_LOW` equal speed (equal time)
sub-steps: there the electric brake fades out, and the regenerated power falls through the
no-load loss and the auxiliaries' draw within a few tenths of a m/s (on a stop, the last
second's 40 kW of auxiliary supply at stake). [m/s]"""
N_LOW = 24


def _low_fractions(v_a, v_b, n_sub):
    """Sub-step bounds (distance fractions) of edges reaching below :data:`V_LOW`: ``n_sub``
    hybrid sub-steps (:func:`_sub_fractions`) above it, :data:`N_LOW` of equal speed below,
    zero-length where a part is absent (``n_sub + N_LOW`` sub-steps in all)."""
    v_a, v_b = np.asarray(v_a, dtype=float), np.asarray(v_b, dtype=float)
    den = v_b**2 - v_a**2
    flat = np.abs(den) <= 1e-12 * np.maximum(v_a**2 + v_b**2, 1e-30)
    lo, hi = np.minimum(v_a, v_b), np.maximum(v_a, v_b)
    vc = np.clip(V_LOW, lo, hi)  # the split speed (an end where the edge is on one side)

    def g(x):
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(flat, 0.0, (x**2 - v_a**2) / np.where(flat, 1.0, den))

    fc = np.where(flat, np.where(lo < V_LOW, 0.0, 1.0), g(vc))
    up = v_b >= v_a
    # accelerating: low part first [0, fc], then the high part [fc, 1]; slowing: reverse
    low_a, low_b = np.where(up, 0.0, fc), np.where(up, fc, 1.0)
    high_a, high_b = np.where(up, fc, 0.0), np.where(up, 1.0, fc)
    v_la, v_lb = np.where(up, v_a, vc), np.where(up, vc, v_b)
    low = []
    for q in range(N_LOW + 1):
        x = q / N_LOW
        vq = v_la + (v_lb - v_la) * x
        f = np.where(flat, low_a + (low_b - low_a) * x, g(vq))
        low.append(np.clip(f, low_a, low_b) if 0 < q < N_LOW else (low_a if q == 0 else low_b))
    vh_a, vh_b = np.where(up, vc, v_a), np.where(up, v_b, vc)
    hf = _sub_fractions(vh_a, vh_b, n_sub)
    high = [high_a + (high_b - high_a) * np.asarray(f) for f in hf]
    # along the edge: accelerating, the low part then the high one; slowing, the reverse
    acc, dec = low + high[1:], high + low[1:]
    return [np.where(up, x, y) for x, y in zip(acc, dec, strict=True)]


def _sub_speeds(v_a, v_b, n_sub):
    """Speeds at the ends of ``n_sub`` equal-distance sub-steps of constant acceleration."""
    f = np.linspace(0.0, 1.0, n_sub + 1)
    v2a, v2b = np.asarray(v_a, dtype=float) ** 2, np.asarray(v_b, dtype=float) ** 2
    return [np.sqrt(np.maximum(v2a + (v2b - v2a) * x, 0.0)) for x in f]


def edge_energy(vehicle: Vehicle, v_a, v_b, length_m, gradient_deg, track_force_N,
                receptivity: float = 1.0, n_sub: int = N_SUB, *, tunnel_fraction=0.0,
                check: bool = True, dv_sub: float | None = None) -> dict:
    """Forces, energies and feasibility of moving from ``v_a`` to ``v_b`` over ``length_m``.

    Constant acceleration a = (v_b^2 - v_a^2) / (2 d), integrated over ``n_sub`` equal
    sub-steps with the forces, the limits (tractive effort, electric brake) and the power at
    each sub-step's mean speed; a sub-step of speeds (u, w) over d/n lasts 2 (d/n) / (u + w).

    Parameters
    ----------
    vehicle : Vehicle
    v_a, v_b : numeric
        Speeds at the start and end. [m/s]
    length_m : numeric
        Distance d > 0. [m]
    gradient_deg : numeric
        Gradient for the traction and electric-brake limits (adhesion). [degree]
    track_force_N : numeric
        Grade plus curve resistance over the edge (positive opposing motion). [N]
    receptivity : float
        Share of the regenerated surplus (after the auxiliaries) the line uses. [-]
    n_sub : int
        Sub-steps (:data:`N_SUB`). [-]
    tunnel_fraction : numeric
        Share of the edge inside a tunnel, 0 or 1 on a piece of constant track
        (:func:`aalrt.resistance.tunnel_resistance` at each sub-step's mean speed). [-]
    dv_sub : float, optional
        Largest speed change of a sub-step: an edge changing speed by more gets
        ceil(|v_b - v_a| / dv_sub) sub-steps (the electric brake's power limit and the
        regenerated power bend with speed). [m/s]
    check : bool
        False: cost the motion as given, whether or not it respects the limits (``ok`` is
        then only False where the motion never moves). [-]

    Returns
    -------
    dict of numpy.ndarray
        ``ok`` (feasible), ``dt`` [s], ``accel`` [m/s^2], ``force`` (wheel force, + traction,
        distance mean), ``electric_force``, ``friction_force`` [N], ``traction_work``,
        ``running_work``, ``track_work``, ``electric_work``, ``friction_work``, ``regen``
        (E_el to the DC link), ``aux_served``, ``to_line``, ``used`` (aux_served +
        receptivity x to_line), ``supply`` (traction work / eta_t), ``cost`` (supply - used)
        [J].
    """
    v_a, v_b = np.asarray(v_a, dtype=float), np.asarray(v_b, dtype=float)
    d = np.asarray(length_m, dtype=float)
    if dv_sub is not None and np.ndim(v_a) + np.ndim(v_b) > 0:
        v_a, v_b = np.broadcast_arrays(v_a, v_b)
        shape = v_a.shape
        n_e = np.maximum(np.ceil(np.abs(v_b - v_a) / dv_sub - 1e-9), n_sub).astype(np.int64)
        # rounded up to n_sub x a power of 2: a few batches (numpy's per-call overhead)
        n_e = (n_sub * 2 ** np.ceil(np.log2(n_e / n_sub) - 1e-9)).astype(np.int64)
        groups = np.unique(n_e)
        if len(groups) > 1:
            args = [np.broadcast_to(np.asarray(x, dtype=float), shape)
                    for x in (d, gradient_deg, track_force_N, tunnel_fraction)]
            out = None
            for n in groups.tolist():
                sel = n_e == n
                e = edge_energy(vehicle, v_a[sel], v_b[sel], args[0][sel], args[1][sel],
                                args[2][sel], receptivity, n, tunnel_fraction=args[3][sel],
                                check=check, dv_sub=None)
                if out is None:
                    out = {k: np.zeros(shape, dtype=val.dtype) for k, val in e.items()}
                for k, val in e.items():
                    out[k][sel] = val
            return out
        n_sub = int(groups[0]) if groups.size else n_sub
    elif dv_sub is not None:
        n_e = max(int(math.ceil(abs(float(v_b) - float(v_a)) / dv_sub - 1e-9)), n_sub)
        n_sub = int(n_sub * 2 ** math.ceil(math.log2(n_e / n_sub) - 1e-9))
    if n_sub > 1 and np.any(np.minimum(v_a, v_b) < V_LOW):
        frac = _low_fractions(v_a, v_b, n_sub)
        n_sub = len(frac) - 1
    else:
        frac = _sub_fractions(v_a, v_b, n_sub)
    v2a, v2b = v_a**2, v_b**2
    speeds = [np.sqrt(np.maximum(v2a + (v2b - v2a) * f, 0.0)) for f in frac]
    out = None
    forces = ("force", "electric_force", "friction_force")
    for q in range(n_sub):
        w = frac[q + 1] - frac[q]
        e = _uniform_step(vehicle, speeds[q], speeds[q + 1], d * w,
                          gradient_deg, track_force_N, receptivity, tunnel_fraction, check)
        for key in forces:  # distance-weighted means over the sub-steps
            e[key] = e[key] * w
        if out is None:
            out = e
        else:
            out["ok"] = out["ok"] & e["ok"]
            for key, val in e.items():
                if key != "ok":
                    out[key] = out[key] + val
    out["accel"] = (v_b**2 - v_a**2) / (2 * d)
    out["v_mean"] = 0.5 * (v_a + v_b)
    out["supply"] = out["traction_work"] / vehicle.transfer_efficiency
    out["cost"] = np.where(out["ok"], out["supply"] - out["used"], np.inf)
    out["dt"] = np.where(out["ok"] | np.isfinite(out["dt"]), out["dt"], np.inf)
    return out


# --------------------------------------------------------------------- result
@dataclass
class DrivingResult:
    """One driven run (optimal or flat-out), compatible with :class:`aalrt.run.RunResult`.

    Attributes
    ----------
    segment, vehicle
    method : str
        ``"optimal"`` or ``"flat-out"``.
    time_s : float
        Running time, from ``v_start`` to ``v_end`` (standstill to standstill by default). [s]
    traction_energy_J : float
        Supply energy for traction, traction work / eta_t. [J]
    regen_energy_J : float
        Electrical energy regenerated to the DC link (before the auxiliaries' share). [J]
    regen_used_J : float
        Of it, what saves supply energy: the auxiliaries' share + receptivity x the rest. [J]
    net_energy_J : float
        traction_energy_J - regen_used_J: the objective. [J] With non-zero boundary speeds
        it is the energy of the run alone: the kinetic energy the train enters with and
        leaves with is not in it (:meth:`ledger`'s ``kinetic_change_J`` and
        ``summary()["kinetic_change_MJ"]`` carry it).
    aux_energy_J : float
        The auxiliaries' draw P_aux T over the run (not in the objective; constant at given T).
        [J]
    receptivity : float
    steps : pandas.DataFrame
        One row per edge: s_start, s_end, v_start, v_end, t_end, regime, forces and energies.
    options : dict
        Grid, multiplier and diagnostics: ``ds_m``, ``dv_m_s``, ``lagrange_multiplier``
        [J/s], ``duality_gap_bound_J``, ``target_time_s``, ``min_time_s`` (the grid's
        minimum running time where the search needed it, else None), ``passes``.
    """

    segment: Segment
    vehicle: Vehicle
    method: str
    steps: pd.DataFrame
    receptivity: float = 1.0
    options: dict = field(default_factory=dict)

    def __post_init__(self):
        st = self.steps
        self.time_s = float(st.dt.sum())
        self.traction_work_J = float(st.traction_work_J.sum())
        self.traction_energy_J = self.traction_work_J / self.vehicle.transfer_efficiency
        self.regen_energy_J = float(st.regen_J.sum())
        self.regen_used_J = float(st.used_J.sum())
        self.aux_from_regen_J = float(st.aux_served_J.sum())
        self.net_energy_J = self.traction_energy_J - self.regen_used_J
        self.aux_energy_J = self.vehicle.aux_power_W * self.time_s
        self.v_peak = float(st.v_end.max()) if len(st) else 0.0
        self.cruise_m = self.distance_in("hold")
        self.coasting_m = self.distance_in("coast")
        self.braking_m = self.distance_in("electric") + self.distance_in("friction")

    # --------------------------------------------------------------- views
    def distance_in(self, regime: str) -> float:
        """Distance driven in ``regime`` (one of :data:`REGIMES`). [m]"""
        st = self.steps
        return float((st.s_end - st.s_start)[st.regime == regime].sum())

    @property
    def distance_m(self) -> float:
        return float(self.steps.s_end.iloc[-1] - self.steps.s_start.iloc[0])

    @property
    def braking_time_s(self) -> float:
        st = self.steps
        return float(st.dt[st.regime.isin(["electric", "friction"])].sum())

    @property
    def profile(self) -> pd.DataFrame:
        """Speed, time and power against distance (as :attr:`aalrt.run.RunResult.profile`)."""
        st = self.steps
        head = pd.DataFrame({"phase": [st.regime.iloc[0]], "regime": [st.regime.iloc[0]],
                             "s": [0.0], "v": [float(st.v_start.iloc[0])], "t": [0.0],
                             "supply_power_W": [0.0], "regen_power_W": [0.0]})
        body = pd.DataFrame({"phase": st.regime, "regime": st.regime, "s": st.s_end,
                             "v": st.v_end, "t": st.t_end,
                             "supply_power_W": st.traction_work_J
                             / self.vehicle.transfer_efficiency / st.dt,
                             "regen_power_W": st.regen_J / st.dt})
        return pd.concat([head, body], ignore_index=True)

    def ledger(self) -> pd.Series:
        """Mechanical energy ledger. [J]; traction work = the sum of the other rows, which
        include ``kinetic_change_J`` = M_ef (v_end^2 - v_start^2) / 2, the kinetic energy the
        run leaves the train with minus what it started with (0 from standstill to
        standstill; negative when it ends slower than it started); electric work = regen +
        conversion loss."""
        st = self.steps
        return pd.Series({
            "traction_work_J": self.traction_work_J,
            "running_work_J": float(st.running_work_J.sum()),
            "grade_work_J": float(st.track_work_J.sum()),
            "electric_brake_work_J": float(st.electric_work_J.sum()),
            "friction_brake_work_J": float(st.friction_work_J.sum()),
            "holding_brake_work_J": 0.0,
            "kinetic_change_J": self.kinetic_change_J,
        })

    @property
    def v_start(self) -> float:
        """Speed at the run's start. [m/s]"""
        return float(self.steps.v_start.iloc[0])

    @property
    def v_end(self) -> float:
        """Speed at the run's end. [m/s]"""
        return float(self.steps.v_end.iloc[-1])

    @property
    def kinetic_change_J(self) -> float:
        """M_ef (v_end^2 - v_start^2) / 2: kinetic energy gained over the run. [J]"""
        return 0.5 * self.vehicle.effective_mass_kg * (self.v_end ** 2 - self.v_start ** 2)

    def ledger_residual_J(self) -> float:
        """traction work - (running + grade + electric + friction work + kinetic energy
        change), from the rows of :meth:`ledger`. [J]; zero to round-off."""
        led = self.ledger()
        return float(led.traction_work_J - led.drop("traction_work_J").sum())

    def recost(self, step_m: float = 0.1) -> dict:
        """The path re-costed by a fine integration of its motion, the track looked up every
        ``step_m`` (:func:`aalrt._driving_track.fine_recost`): the check of the DP's own
        costing. Cached for the default step. Returns net, traction and regenerated energy
        [J] and time [s]."""
        if step_m == 0.1 and getattr(self, "_recost", None) is not None:
            return self._recost
        out = fine_recost(self, step_m)
        if step_m == 0.1:
            self._recost = out
        return out

    @property
    def recost_net_energy_J(self) -> float:
        """Net energy of the path re-costed every 0.1 m (:meth:`recost`). [J]"""
        return self.recost()["net_energy_J"]

    def summary(self) -> dict:
        """One row: the run, the driving, its energies [MJ], and the check of its costing:
        ``recost_net_MJ`` (the path re-costed every 0.1 m) and ``recost_diff_pct`` (re-costed
        minus ``net_MJ``, % of the traction supply energy); ``dp_net_MJ``, the sum the DP
        minimised over its edge tables (equal to ``net_MJ`` but where runs of short track
        pieces were merged, ``merged_sections`` > 0: there the DP costs its mean track and
        the result reports the path costed on the pieces); ``time_short_s`` (target minus
        time where a target was given: > 0 early, < 0 late); ``v_start_m_s``,
        ``v_end_m_s`` and ``kinetic_change_MJ`` (M_ef (v_end^2 - v_start^2) / 2), which
        telescopes to the whole trip's when consecutive runs' rows are summed
        (:func:`aalrt.tradeoff.sum_trips`)."""
        seg = self.segment
        rc = self.recost()
        dp_net = self.options.get("dp_net_energy_J", self.net_energy_J)
        scale = max(abs(self.traction_energy_J), 1.0)
        return dict(run=seg.label, direction=seg.direction, gradient_deg=seg.gradient_deg,
                    length_m=seg.length_m, braking=self.method, v_peak_m_s=self.v_peak,
                    time_s=self.time_s, braking_time_s=self.braking_time_s,
                    cruise_m=self.cruise_m, coasting_m=self.coasting_m,
                    braking_m=self.braking_m, traction_MJ=self.traction_energy_J / 1e6,
                    regen_MJ=self.regen_energy_J / 1e6, used_MJ=self.regen_used_J / 1e6,
                    net_MJ=self.net_energy_J / 1e6, receptivity=self.receptivity,
                    regen_model=self.vehicle.regen_model,
                    gap_bound_kJ=self.options.get("duality_gap_bound_J", 0.0) / 1e3,
                    dp_net_MJ=dp_net / 1e6, recost_net_MJ=rc["net_energy_J"] / 1e6,
                    recost_diff_pct=100 * (rc["net_energy_J"] - self.net_energy_J) / scale,
                    merged_sections=self.options.get("merged_sections", 0),
                    time_short_s=self.options.get("time_short_s"),
                    v_start_m_s=self.v_start, v_end_m_s=self.v_end,
                    kinetic_change_MJ=self.kinetic_change_J / 1e6)

    def __repr__(self) -> str:
        return (f"DrivingResult({self.method!r}, {self.segment.label}, time={self.time_s:.1f} s, "
                f"traction={self.traction_energy_J / 1e6:.3f} MJ, "
                f"regen={self.regen_energy_J / 1e6:.3f} MJ, net={self.net_energy_J / 1e6:.3f} MJ)")


def _steps_frame(vehicle, e, s_a, s_b, v_a, v_b, ds_res, dv_res, edge_len=None):
    """Table of a trajectory's edges with regimes (see :data:`REGIMES`); ``edge_len``: the
    length of the DP edge each row belongs to (a limit curve is many rows)."""
    m = vehicle.effective_mass_kg
    d = s_b - s_a
    # force resolution: one speed step over the edge's length
    f_res = m * np.maximum(0.5 * (v_a + v_b), dv_res) * dv_res / (
        d if edge_len is None else edge_len)
    force = e["force"]
    regime = np.where(force > 0, "traction", "electric").astype(object)
    regime[(e["friction_force"] > 1e-6 * m)] = "friction"
    coast = (np.abs(force) <= f_res) & (v_a != v_b)
    regime[coast & (e["friction_force"] <= 1e-6 * m)] = "coast"
    regime[v_a == v_b] = "hold"
    return pd.DataFrame({
        "s_start": s_a, "s_end": s_b, "v_start": v_a, "v_end": v_b, "dt": e["dt"],
        "t_end": np.cumsum(e["dt"]), "accel": e["accel"], "regime": regime,
        "force_N": force, "electric_force_N": e["electric_force"],
        "friction_force_N": e["friction_force"], "traction_work_J": e["traction_work"],
        "running_work_J": e["running_work"], "track_work_J": e["track_work"],
        "electric_work_J": e["electric_work"], "friction_work_J": e["friction_work"],
        "regen_J": e["regen"], "aux_served_J": e["aux_served"], "used_J": e["used"],
    })


# ----------------------------------------------------------------- the DP
def _spans(max_span, dense):
    """Edge lengths in distance steps: every k up to ``dense``, then about 20 % apart."""
    ks = list(range(2, min(dense, max_span) + 1))
    k = float(max(dense, 2))
    while k < max_span:
        k *= 1.2 if dense > 4 else 1.4
        ks.append(min(int(round(k)), max_span))
    return sorted(set(ks))


MERGE_STEPS = 8
"""A run of consecutive track pieces each shorter than this many distance steps (a profile
sampled every metre or so: a smooth hill, a vertical curve) is one section of the DP's grid,
of at least this length, rather than a section per piece (where no edge could span more than
one piece and the train could neither coast nor keep its speed on a coarse speed grid:
issue 18's 305 s minimum on a 103 s hill). The DP costs such a section on its pieces' mean
track force (full traction planned on the largest, the electric brake on the smallest, so
the path stays within the limits on every piece); the result's energies are its path
re-costed exactly on the pieces (:meth:`_Graph.evaluate`), the DP's own sum is
``options["dp_net_energy_J"]``. [-]"""


def _merge_short(bps, min_len, hard):
    """Section bounds with runs of pieces shorter than ``min_len`` joined into sections of at
    least ``min_len`` (never across a bound in ``hard``: the speed limits); a lone short
    piece stays a section of its own (exact). Returns (bounds, merged flag per section)."""
    lens = np.diff(bps)
    out, merged = [float(bps[0])], []
    acc = 0  # pieces in the open group of short pieces
    bps_start = out[0]  # where the open group starts
    for q, ln in enumerate(lens.tolist()):
        b = float(bps[q + 1])
        start_hard = any(abs(out[-1] - h) < 1e-9 for h in hard)
        if ln < min_len and acc and out[-1] - bps_start < min_len and not start_hard:
            out[-1] = b  # extend the open group
            acc += 1
            merged[-1] = True
            continue
        if ln < min_len:
            bps_start = out[-1]
            acc = 1
        else:
            acc = 0
        out.append(b)
        merged.append(False)
    return np.asarray(out), np.asarray(merged, dtype=bool)


class _Graph:
    """Distance x speed grid, edge set and cost tables of one run (internal)."""

    def __init__(self, vehicle, segment, ds, dv, receptivity, max_span, dv_fine=None,
                 v_start=0.0, v_end=0.0):
        L = float(segment.length_m)
        self.dv_fine = dv_fine  # the costing lattice's step (None: DV_FINE)
        self.vehicle, self.segment, self.receptivity = vehicle, segment, receptivity
        # the distance grid: uniform within each section of constant track (gradient,
        # curvature piece, tunnel, speed limit), with a node on every breakpoint, so that
        # no edge crosses a change of the track and each is costed exactly
        tp = self.track = track_pieces(segment, vehicle)
        prof = getattr(segment, "profile", None)
        bps = np.r_[tp.start, L]
        if prof is not None:
            bps = np.r_[bps, prof.speed_limit[:, 0]]
        bps = np.unique(np.clip(bps, 0.0, L))
        bps = bps[np.r_[True, np.diff(bps) > 1e-6]]
        bps[-1] = L
        if len(bps) < 2:
            bps = np.array([0.0, L])
        hard = {0.0, L}
        if prof is not None:
            hard |= {float(x) for x in np.clip(prof.speed_limit[:, 0], 0.0, L)}
        bps, self.merged = _merge_short(bps, MERGE_STEPS * ds, hard)
        n_cells = np.maximum(np.ceil(np.diff(bps) / ds - 1e-9), 1).astype(np.int64)
        nodes = [np.array([0.0])]
        for a_, b_, n_ in zip(bps[:-1], bps[1:], n_cells, strict=True):
            nodes.append(np.linspace(a_, b_, n_ + 1)[1:])
        self.s = np.concatenate(nodes)
        self.N = N = len(self.s) - 1
        self.ds = L / N  # the mean step (the grid's nominal resolution)
        self.section = np.repeat(np.arange(len(n_cells)), n_cells)  # of each stage
        ends = np.cumsum(n_cells)
        self.remaining = ends[self.section] - np.arange(N)  # cells to the section's end
        self.section_ds = np.diff(bps) / n_cells
        mid = 0.5 * (self.s[:-1] + self.s[1:])
        grad_mid, lim_mid, rad_mid = _track(segment, mid)
        _, lim_node, _ = _track(segment, self.s)
        lim_step = np.minimum(lim_mid, np.inf)
        # a node's speed limit: the lowest of its own and its two neighbouring steps'
        lim = lim_node.copy()
        lim[:-1] = np.minimum(lim[:-1], lim_step)
        lim[1:] = np.minimum(lim[1:], lim_step)
        self.v_top = min(vehicle.line_speed, float(np.max(lim)))
        n_dv = max(int(round(self.v_top / dv)), 1)  # the top speed on the grid exactly
        self.dv = dv = self.v_top / n_dv
        self.J = J = n_dv + 1
        self.v = np.arange(J) * dv
        self.node_ok = self.v[None, :] <= lim[:, None] + 1e-9  # (N+1, J)
        # the boundary speeds: the grid speeds nearest v_start and v_end (0: standstill)
        self.j_start, self.j_end = (min(int(round(x / dv)), J - 1) for x in (v_start, v_end))
        self.node_ok[0, :] = np.arange(J) == self.j_start
        self.node_ok[N, :] = self.node_ok[N] & (np.arange(J) == self.j_end)
        m = vehicle.effective_mass_kg
        track_force = grade_resistance(grad_mid, vehicle) + _curve_force(rad_mid, vehicle)
        self.grad_mid, self.track_force_mid = grad_mid, np.asarray(track_force, dtype=float)

        # ---- edge set per speed level j: (k steps, d speed steps)
        g_max = float(np.max(np.abs(self.track_force_mid))) / m
        a_up = max(vehicle.accel_limit, g_max) * 1.05 + 1e-9
        a_dn = (max(vehicle.decel_limit, g_max + float(running_resistance(self.v_top, vehicle))
                    / m) * 1.05 + 1e-9)
        tf_min, tf_max = float(np.min(self.track_force_mid)), float(np.max(self.track_force_mid))
        g_fav = float(grad_mid[int(np.argmin(self.track_force_mid))])
        g_brk = float(grad_mid[int(np.argmax(self.track_force_mid))])
        tf_set = sorted({tf_min, tf_max, float(np.mean(self.track_force_mid))})
        jj = np.arange(J)
        extra = [[] for _ in range(J)]  # (k, d) per level from the curves below

        def add(j_idx, dist, d_):  # the edge of ceil(dist / ds) steps for a change of d_
            k = np.ceil(dist / self.ds - 1e-9)
            sel = np.isfinite(k) & (k > 1) & (k <= max_span)  # k = 1: edges (a)
            for j_, k_ in zip(j_idx[sel].tolist(), k[sel].astype(int).tolist(), strict=True):
                extra[j_].append((k_, d_))

        # (b) the natural coast over d speed steps (no force): floor and ceil spans (several
        # speed steps per span where the coast is fast, on descents)
        for d_ in (1, 2, 3, 4, 5, 6, 8, 10, 13, 16, 20, 25, 32, 40, -1, -2, -3, -4, -6):
            j_idx = jj[(jj + d_ >= 0) & (jj + d_ < J)]
            va_, vb_ = self.v[j_idx], self.v[j_idx + d_]
            r_b = running_resistance(0.5 * (va_ + vb_), vehicle)
            for tf_ in tf_set:
                a_c = -(r_b + tf_) / m
                with np.errstate(divide="ignore", invalid="ignore"):
                    k_x = np.where(a_c * d_ > 0, (vb_**2 - va_**2) / (2 * a_c), np.inf)
                add(j_idx, k_x, d_)
                add(j_idx, k_x - self.ds, d_)  # the floor: k_x rounded down
        # (c) the limit curves over d speed steps (a geometric set of d): full traction, the
        # deceleration limit, the electric brake's limit (the lattice's curves, _Lattice):
        # the edge of ceil(curve distance / ds) steps, so that its hold is under one step
        # (the curves' distances from the costing lattice, as the tables cost them)
        lat_fav = _Lattice(vehicle, dv, J, g_fav, tf_min, 0.0, receptivity, dv_fine=dv_fine)
        lat_brk = {tf_: _Lattice(vehicle, dv, J, g_brk, tf_, 0.0, receptivity, dv_fine=dv_fine)
                   for tf_ in {tf_min, tf_max}}
        mv = lat_fav.mv

        def curve_dist(cv, p_a, p_b, bad="B"):  # inf where the curve cannot make the change
            lo_, hi_ = np.minimum(p_a, p_b), np.maximum(p_a, p_b)
            return np.where(cv[bad][hi_] == cv[bad][lo_], cv["D"][hi_] - cv["D"][lo_], np.inf)

        for d_ in sorted({int(round(x)) for x in np.geomspace(3, J, 40)}):
            j_idx = jj[jj + d_ < J]
            if j_idx.size:
                add(j_idx, curve_dist(lat_fav.trac, j_idx * mv, (j_idx + d_) * mv), d_)
                if lat_fav.el is not None and tf_min < 0:  # gaining speed under the brake
                    add(j_idx, curve_dist(lat_fav.el, j_idx * mv, (j_idx + d_) * mv,
                                          "bad_up"), d_)
            j_idx = jj[jj - d_ >= 0]
            if j_idx.size:
                va_, vb_ = self.v[j_idx], self.v[j_idx - d_]
                add(j_idx, (va_**2 - vb_**2) / (2 * vehicle.decel_limit), -d_)
                for lb in lat_brk.values():
                    if lb.el is not None:
                        add(j_idx, curve_dist(lb.el, j_idx * mv, (j_idx - d_) * mv,
                                              "bad_dn"), -d_)

        slow = _spans(max_span, 12)
        ds_reach = float(np.max(self.section_ds))
        edges = []
        for j in range(J):
            va = self.v[j]
            # (a) every speed step within reach over one distance step
            hi = min(int(math.floor(math.sqrt(va**2 + 2 * a_up * ds_reach) / dv)), J - 1) - j
            lo = j - int(math.ceil(math.sqrt(max(va**2 - 2 * a_dn * ds_reach, 0.0)) / dv))
            row = [(1, d) for d in range(-max(lo, 0), max(hi, 0) + 1)]
            for k in slow:  # (d) one speed step over k distance steps: the slow rates
                row += [(k, d) for d in (1, -1) if 0 <= j + d < J]
                if k in (3, 5):
                    row += [(k, d) for d in (2, -2) if 0 <= j + d < J]
            row += extra[j]
            row = list(dict.fromkeys(row))
            edges.append(row)
        # speed levels in blocks, each with the edge table padded to its own widest row (one
        # block on small grids, where numpy's per-call overhead outweighs the padding)
        counts = np.array([len(r) for r in edges])
        self.blocks, start = [], 0
        for j in range(1, J + 1):
            if j == J or (J > 150 and counts[j] < 0.8 * counts[start:j].max()):
                self.blocks.append((start, j))
                start = j
        self.E = E = int(counts.max())
        K = np.ones((J, E), dtype=np.int64)
        D = np.zeros((J, E), dtype=np.int64)
        valid = np.zeros((J, E), dtype=bool)
        for j, row in enumerate(edges):
            arr = np.asarray(row, dtype=np.int64)
            K[j, :len(row)], D[j, :len(row)], valid[j, :len(row)] = arr[:, 0], arr[:, 1], True
        self.K, self.D, self.valid = K, D, valid
        self.counts = counts.astype(np.int64)  # edges of each speed level (the first ones)
        self.widths = [int(counts[a:b].max()) for a, b in self.blocks]
        self.kmax = int(K.max())
        self.offset = K * J + np.arange(J)[:, None] + D  # flat index step in the value array

        # ---- cost tables: one per distinct section (its step, track and none crossing it)
        sel = np.flatnonzero(valid)
        keys, self.tables, self.table_track = {}, [], []
        lattices, geom = {}, None
        ja = np.broadcast_to(np.arange(J)[:, None], (J, E)).ravel()[sel]
        jb = np.clip(np.arange(J)[:, None] + D, 0, J - 1).ravel()[sel]
        sec_row = np.empty(len(n_cells), dtype=np.int64)
        for q in range(len(n_cells)):
            if self.merged[q]:  # a run of short pieces: the costing lattice of its mix
                lo_ = int(tp.index(bps[q] + 1e-9))
                hi_ = int(tp.index(bps[q + 1] - 1e-9))
                sl = slice(lo_, hi_ + 1)
                wt = np.minimum(tp.end[sl], bps[q + 1]) - np.maximum(tp.start[sl], bps[q])
                f_ = tp.force[sl]
                g_ = tp.gradient[sl][int(np.argmax(np.abs(tp.gradient[sl])))]
                tkey = (round(float(np.average(f_, weights=wt)), 6), round(float(g_), 9),
                        float(np.average(tp.tunnel[sl], weights=wt)),
                        round(float(f_.max()), 6), round(float(f_.min()), 6))
            else:
                p0 = int(tp.index(0.5 * (bps[q] + bps[q + 1])))
                tkey = (round(float(tp.force[p0]), 6), round(float(tp.gradient[p0]), 9),
                        float(tp.tunnel[p0]))
            key = (round(float(self.section_ds[q]), 9),) + tkey
            if key not in keys:
                keys[key] = len(self.tables)
                if tkey not in lattices:
                    lattices[tkey] = _Lattice(vehicle, dv, J, tkey[1], tkey[0], tkey[2],
                                              receptivity, *tkey[3:], dv_fine=dv_fine)
                lat = lattices[tkey]
                self.table_track.append((lat, float(self.section_ds[q])))
                d = (K * self.section_ds[q]).ravel()[sel]
                if geom is None:  # (the compiled tables make their sub-steps themselves)
                    geom = {} if lat.compiled else lat.geometry(ja * lat.mv, jb * lat.mv)
                parts = lat.tables(ja, jb, d, geom=geom)
                table = []
                for c_, t_ in parts:
                    cf, tf_full = np.full(J * E, np.inf), np.full(J * E, np.inf)
                    cf[sel], tf_full[sel] = c_, t_
                    table.append((cf.reshape(J, E), tf_full.reshape(J, E)))
                self.tables.append(table)
            sec_row[q] = keys[key]
        self.row_of_stage = sec_row[self.section]
        # edges that would leave their section (near its end): masked in every pass
        self.cut = {}  # remaining cells r < kmax -> per block, K > r
        for r_ in np.unique(self.remaining[self.remaining < self.kmax]).tolist():
            self.cut[r_] = [np.ascontiguousarray(K[a_:b_, :w] > r_)
                            for (a_, b_), w in zip(self.blocks, self.widths, strict=True)]
        self.kept = None  # the tables of a pass solved with keep=True (deviations)

    def solve(self, lam, w_energy=1.0, keep=False):
        """One backward DP pass minimising w_energy * cost + lam * time.

        Returns (path as list of (i, j, k, d, mode), objective). ``keep``: store the value
        function, the policy and the policy's time-to-go for :meth:`deviations`."""
        N, J = self.N, self.J
        V = np.full((N + 1 + self.kmax) * J, np.inf)
        V[N * J + self.j_end] = 0.0
        W, fast = [], []
        for table in self.tables:  # the best realisation of each edge at this multiplier
            ws = np.stack([w_energy * c + lam * t if lam else w_energy * c for c, t in table])
            f = np.argmin(ws, axis=0)
            W.append(np.take_along_axis(ws, f[None], 0)[0])
            fast.append(f)
        choice = np.zeros((N, J), dtype=np.int32)
        rows = self.row_of_stage
        ok = self.node_ok
        masked = ~ok.all(axis=1)
        if _dp_kernel.enabled():  # the same pass compiled (aalrt._dp_kernel), bit for bit
            Wst = np.ascontiguousarray(np.stack(W))
            if getattr(self, "offset32", None) is None:  # narrower copies: less memory
                self.offset32, self.K32 = self.offset.astype(np.int32), self.K.astype(np.int32)
            _dp_kernel.backward(V, Wst, self.offset32, self.counts, self.K32, rows,
                                self.remaining, self.kmax, ok, masked, N, J, choice)
            return self._finish(V, choice, fast, keep, lam, Wst)
        blocks = []  # (a, b, offsets, cost tables) per block of speed levels
        for (a, b), w in zip(self.blocks, self.widths, strict=True):
            blocks.append((a, b, np.ascontiguousarray(self.offset[a:b, :w]),
                           [np.ascontiguousarray(t[a:b, :w]) for t in W],
                           np.arange(b - a) * w))
        rem, cut = self.remaining, self.cut
        for i in range(N - 1, -1, -1):
            base = i * J
            masks = cut.get(int(rem[i]))
            for q, (a, b, off, Wb, flat) in enumerate(blocks):
                cand = Wb[rows[i]] + V[base + off]
                if masks is not None:
                    cand[masks[q]] = np.inf
                arg = cand.argmin(axis=1)
                V[base + a:base + b] = cand.ravel()[flat + arg]
                choice[i, a:b] = arg
            if masked[i]:  # nodes over a speed limit (and the ends' nonzero speeds)
                V[base:base + J][~ok[i]] = np.inf
        return self._finish(V, choice, fast, keep, lam, np.stack(W) if keep else None)

    def _finish(self, V, choice, fast, keep, lam, Wst):
        """:meth:`solve` after the backward pass: the policy's time-to-go (``keep``) and the
        path from the start node."""
        N, J, rows = self.N, self.J, self.row_of_stage
        obj = V[self.j_start]
        if not np.isfinite(obj):
            raise ValueError(
                f"no feasible trajectory for run {self.segment.label} on the grid "
                f"ds={self.ds:.3g} m, dv={self.dv:.3g} m/s: the grid is too coarse to "
                f"represent the run (or the vehicle cannot drive it)")
        if keep:
            tt = [np.take_along_axis(np.stack([t for _c, t in table]), f[None], 0)[0]
                  for table, f in zip(self.tables, fast, strict=True)]
            # time-to-go under the policy, stage by stage
            tpol = np.full_like(V, np.inf)
            tpol[N * J + self.j_end] = 0.0
            Tst = np.stack(tt)
            if _dp_kernel.enabled():
                _dp_kernel.time_to_go(tpol, Tst, self.K, self.D, rows, choice, N, J)
            else:
                jj = np.arange(J)
                for i in range(N - 1, -1, -1):
                    e = choice[i]
                    nxt = (i + self.K[jj, e]) * J + jj + self.D[jj, e]
                    tpol[i * J:(i + 1) * J] = tt[rows[i]][jj, e] + tpol[nxt]
            self.kept = dict(lam=float(lam), V=V, choice=choice, fast=fast, W=Wst,
                             T=Tst, tpol=tpol)
        path, i, j = [], 0, self.j_start
        while i < N:
            e = int(choice[i, j])
            k, d = int(self.K[j, e]), int(self.D[j, e])
            path.append((i, j, k, d, int(fast[rows[i]][j, e])))
            i, j = i + k, j + d
        return path, float(obj)

    def _edge_index(self, path):
        """Edge indices (i, j, e) of a path of (i, j, k, d, mode)."""
        if not path:
            return []
        p = np.asarray([x[:4] for x in path], dtype=np.int64)
        jn = p[:, 1]
        match = self.valid[jn] & (self.K[jn] == p[:, 2:3]) & (self.D[jn] == p[:, 3:4])
        if not match.any(axis=1).all():
            raise ValueError("a path edge is not in the graph's edge set")
        e = np.argmax(match, axis=1)  # the first matching edge
        return list(zip(p[:, 0].tolist(), jn.tolist(), e.tolist(), strict=True))

    def deviations(self, T, bases, rounds=4):
        """Paths of running time <= T near the kept pass's optimum (:meth:`solve` with
        ``keep``): from each base path, every single deviation -- the base up to one of its
        nodes, any other edge there, then the kept policy to the end -- is costed from the
        value function and the policy's time-to-go; the cheapest with time <= T becomes the
        next base (``rounds`` times). Returns (path, cost) of the cheapest found, or None.
        """
        kp = self.kept
        lam, V, tpol, choice = kp["lam"], kp["V"], kp["tpol"], kp["choice"]
        Wst, Tst, rows, J, N = kp["W"], kp["T"], self.row_of_stage, self.J, self.N
        best = None
        for base in bases:
            base = self._edge_index(base)
            for _ in range(rounds):
                In = np.array([b[0] for b in base])
                Jn = np.array([b[1] for b in base])
                E0 = np.array([b[2] for b in base])
                r = rows[In]
                w_b, t_b = Wst[r, Jn, E0], Tst[r, Jn, E0]
                F = np.r_[0.0, np.cumsum(w_b)][:-1]
                tp = np.r_[0.0, np.cumsum(t_b)][:-1]
                Kn, Dn = self.K[Jn], self.D[Jn]
                nxt = np.minimum((In[:, None] + Kn) * J + Jn[:, None] + Dn, V.size - 1)
                lag = F[:, None] + Wst[r, Jn, :] + V[nxt]
                tim = tp[:, None] + Tst[r, Jn, :] + tpol[nxt]
                ok = (self.valid[Jn] & np.isfinite(lag) & np.isfinite(tim) & (tim <= T - 1e-7)
                      & (Kn <= self.remaining[In][:, None]))
                if not ok.any():
                    break
                cost = np.full(lag.shape, np.inf)
                cost[ok] = lag[ok] - lam * tim[ok]
                n, e = np.unravel_index(int(np.argmin(cost)), cost.shape)
                c_new = float(cost[n, e])
                if best is not None and c_new >= best[1] - 1e-9 * max(abs(best[1]), 1.0):
                    break
                i, j = int(In[n]) + int(Kn[n, e]), int(Jn[n]) + int(Dn[n, e])
                base = base[:n] + [(int(In[n]), int(Jn[n]), int(e))]
                while i < N:
                    ee = int(choice[i, j])
                    base.append((i, j, ee))
                    i, j = i + int(self.K[j, ee]), j + int(self.D[j, ee])
                best = (base, c_new)
        if best is None:
            return None
        path = [(i, j, int(self.K[j, e]), int(self.D[j, e]), int(kp["fast"][rows[i]][j, e]))
                for i, j, e in best[0]]
        return path, best[1]

    def evaluate(self, path):
        """Energies and regimes of a path, piece by piece along the track (the same costing
        as the tables: :meth:`_Lattice.rows`; rows in merged sections re-costed on the
        pieces as they are, :func:`_exact_rows`)."""
        sa, sb, va, vb, parts, approx, elen = [], [], [], [], [], [], []
        # the constant-acceleration edges costed in one batch per lattice (numpy's per-call
        # overhead; each edge's numbers are the same as costed alone)
        batch = {}
        for n, (i, j, k, d, mode) in enumerate(path):
            lat, ds_sec = self.table_track[self.row_of_stage[i]]
            if mode == 0 or d == 0:
                batch.setdefault(id(lat), (lat, []))[1].append((n, j, j + d, k * ds_sec))
        pre = {}
        for lat, items in batch.values():
            idx, ja, jb, L = (np.array(x) for x in zip(*items, strict=True))
            e = lat.mode0(ja * lat.mv, jb * lat.mv, L.astype(float), full=True)
            for q, n in enumerate(idx.tolist()):
                pre[n] = {key: float(v[q]) for key, v in e.items() if key != "ok"}
        for n, (i, j, k, d, mode) in enumerate(path):
            lat, ds_sec = self.table_track[self.row_of_stage[i]]
            rows = lat.rows(j, j + d, k * ds_sec, mode, pre=pre.get(n))
            s0 = float(self.s[i])
            elen += [k * ds_sec] * len(rows)
            for n, (a, b, u, x, e) in enumerate(rows):
                sa.append(s0 + a)
                sb.append(float(self.s[i + k]) if n == len(rows) - 1 else s0 + b)
                va.append(u)
                vb.append(x)
                parts.append(e)
                approx.append(lat.approx)
        sa, sb, va, vb = (np.asarray(x, dtype=float) for x in (sa, sb, va, vb))
        e = {key: np.array([p[key] for p in parts], dtype=float) for key in parts[0]}
        approx = np.asarray(approx, dtype=bool)
        if approx.any():  # rows in merged sections: re-costed on the pieces as they are
            ex = _exact_rows(self.vehicle, self.track, sa[approx], sb[approx], va[approx],
                             vb[approx], self.receptivity)
            for key in e:
                e[key][approx] = ex[key]
        e["accel"] = (vb**2 - va**2) / (2 * (sb - sa))
        return e, _steps_frame(self.vehicle, e, sa, sb, va, vb, self.ds, self.dv,
                               np.asarray(elen))

    def totals(self, path):
        """(time [s], cost [J]) of a path, summed from the edge tables (the numbers the DP
        minimised; :meth:`evaluate` recomputes them piece by piece, equal to round-off)."""
        t = c = 0.0
        rows = self.row_of_stage
        for (i, j, e), (*_, mode) in zip(self._edge_index(path), path, strict=True):
            c_tab, t_tab = self.tables[rows[i]][mode]
            c += float(c_tab[j, e])
            t += float(t_tab[j, e])
        return t, c


REALISATIONS = ("constant rate", "limit rate", "electric limit")
"""How an edge is driven (``mode`` 0, 1, 2): at constant acceleration; at the limit rate
(full traction along the tractive-effort curve, then holding v_b; or holding v_a, then
braking at the deceleration limit); braking along the electric brake's limit (holding v_a,
then the electric brake at its power/adhesion limit down to v_b, no friction)."""


def _resistance(vm, vehicle, tunnel):
    """Running resistance plus the tunnel's extra at speeds vm (tunnel: 0..1). [N]"""
    r = running_resistance(vm, vehicle)
    if vehicle.tunnel_factor != 1.0 and np.any(tunnel):
        r = r + tunnel_resistance(vm, vehicle) * np.asarray(tunnel, dtype=float)
    return r


DV_SUB = 1.0
"""Largest speed change of one sub-step in the DP's costing (:func:`edge_energy`'s
``dv_sub``): with it, edges agree with a 0.1 m integration of the same motion to < 0.01 %
of the run's traction energy on the thesis's runs. [m/s]"""


def _exact_rows(vehicle, tp, sa, sb, va, vb, receptivity):
    """Energies of motions (v^2 linear in s from (sa, va) to (sb, vb)) on the track ``tp``
    as it is: each cut at the track's breakpoints (:func:`split_on_track`), every part costed
    by :func:`edge_energy` with its own track force, gradient and tunnel (sub-steps of at
    most :data:`DV_SUB`, :data:`N_LOW` below :data:`V_LOW`), summed per motion; forces are
    distance means. Costs the motion as given (``check=False``)."""
    parent, pa, pb, xa, xb, ns, tf, gr, tn = split_on_track(tp, sa, sb, va, vb,
                                                            np.full(sa.size, N_SUB))
    out = {key: np.zeros(sa.size) for key in _ENERGY_KEYS + ("force", "electric_force",
                                                              "friction_force")}
    e = edge_energy(vehicle, xa, xb, pb - pa, gr, tf, receptivity, n_sub=N_SUB,
                    tunnel_fraction=tn, check=False, dv_sub=DV_SUB)
    for key in _ENERGY_KEYS:
        np.add.at(out[key], parent, e[key])
    for key in ("force", "electric_force", "friction_force"):
        np.add.at(out[key], parent, e[key] * (pb - pa))
        out[key] /= np.where(sb > sa, sb - sa, 1.0)
    return out


def _edge_tables(vehicle, va, vb, d, gradient_deg, track_force_N, receptivity, valid, *,
                 dv):
    """(cost, time) of every edge under each realisation of :data:`REALISATIONS` on a
    constant track (gradient, track force) (inf where infeasible or not ``valid``), costed on
    the lattice of the speed grid of step ``dv`` (:class:`_Lattice`; the speeds must be on
    that grid): a list of three (cost [J], time [s]) pairs."""
    va, vb, d = (np.atleast_1d(np.asarray(x, dtype=float)) for x in (va, vb, d))
    va, vb, d = np.broadcast_arrays(va, vb, d)
    valid = np.broadcast_to(np.asarray(valid, dtype=bool), va.shape)
    ja, jb = np.rint(va / dv).astype(np.int64), np.rint(vb / dv).astype(np.int64)
    if not (np.allclose(ja * dv, va, atol=1e-9) and np.allclose(jb * dv, vb, atol=1e-9)):
        raise ValueError(f"speeds must lie on the grid of step dv={dv:g} m/s")
    lat = _Lattice(vehicle, dv, int(max(ja.max(), jb.max())) + 2,
                   float(np.mean(gradient_deg)), float(np.mean(track_force_N)), 0.0,
                   receptivity)
    sel = np.flatnonzero(valid)
    out = []
    for c_, t_ in lat.tables(ja[sel], jb[sel], d[sel]):
        c, t = np.full(va.shape, np.inf), np.full(va.shape, np.inf)
        c[sel], t[sel] = c_, t_
        out.append((c, t))
    return out


# ----------------------------------------------------------- the costing lattice
DV_FINE = 0.05
"""Largest speed step of the costing lattice (:class:`_Lattice`): every edge is integrated in
sub-steps bounded by lattice speeds, each with its forces, limits and power at the sub-step's
mean speed. [m/s]"""

DV_SUB_HIGH = 0.05
"""Largest speed change of a constant-acceleration sub-step above :data:`V_LOW` in the
lattice costing (below it every lattice interval is a sub-step). [m/s]"""

_ENERGY_KEYS = ("dt", "traction_work", "running_work", "track_work", "electric_work",
                "friction_work", "regen", "aux_served", "to_line", "used")


class _Lattice:
    """Costing of edges on one piece of constant track (gradient, track force, tunnel), in
    sub-steps bounded by the speeds of a fine lattice (the speed grid's step ``dv`` cut into
    ``mv`` equal parts of at most :data:`DV_FINE`).

    The lattice fixes every sub-step's mean speed, so the running resistance, the tractive
    effort and the electric brake's limit are looked up once per lattice speed; the limit
    curves (full traction, braking at the deceleration limit, the electric brake at its
    limit) are built from lattice pieces (one constant rate per piece, the lowest the limits
    allow over the piece's ends and mean speed, so the curve is within the limits all along
    it) and summed once, so that a curve from v_a to v_b costs a difference of two
    cumulative sums. An edge at constant acceleration (realisation 0) is integrated over the
    lattice intervals between its two speeds (a hold in one step).
    """

    def __init__(self, vehicle, dv, n_levels, gradient_deg, track_force_N, tunnel,
                 receptivity, tf_max=None, tf_min=None, dv_fine=None):
        self.vehicle, self.receptivity = vehicle, float(receptivity)
        self.gradient, self.tf, self.tunnel = float(gradient_deg), float(track_force_N), float(
            tunnel)
        # a merged run of short pieces (:func:`_merge_short`): full traction planned on its
        # largest track force, the electric brake on its smallest (within the limits on
        # every piece), energies at the mean
        self.approx = tf_max is not None
        tf_t = self.tf if tf_max is None else float(tf_max)
        tf_e = self.tf if tf_min is None else float(tf_min)
        self.tf_t, self.tf_e = tf_t, tf_e
        self.mv = mv = max(int(math.ceil(dv / (dv_fine or DV_FINE) - 1e-9)), 1)
        self.h = dv / mv
        P = (n_levels - 1) * mv
        self.w = w = np.arange(P + 1) * self.h
        # the top lattice speed exactly the top grid speed
        w[-1] = (n_levels - 1) * dv
        self.c = c = 0.5 * (w[:-1] + w[1:])
        # the bounds of constant-acceleration sub-steps: every lattice speed below V_LOW,
        # then every G-th (sub-steps of at most DV_SUB_HIGH), and the grid's speeds
        G = max(int(math.floor(DV_SUB_HIGH / self.h + 1e-9)), 1)
        p_low = int(math.ceil(V_LOW / self.h - 1e-9))
        self.bounds = np.unique(np.r_[np.arange(min(p_low, P) + 1),
                                      np.arange(p_low, P + 1, G), P]).astype(np.int64)
        m = vehicle.effective_mass_kg
        self.m = m

        def look(x):
            r = _resistance(x, vehicle, self.tunnel)
            ft = np.asarray(tractive_effort(x, self.gradient, vehicle), dtype=float)
            if vehicle.regen_model == "wang_rakha":
                fe = np.full(x.shape, np.inf)
            else:
                fe = np.minimum(electric_brake_limit(x, self.gradient, vehicle),
                                m * vehicle.decel_limit)
            return (np.broadcast_to(np.asarray(r, dtype=float), x.shape).copy(),
                    np.broadcast_to(ft, x.shape).copy(),
                    np.broadcast_to(np.asarray(fe, dtype=float), x.shape).copy())

        self.node = look(w)
        self.mid = look(c)
        # holds (a = 0) at every lattice speed, per metre
        self.hold = self._step(w, w, np.ones(w.size), self.node)
        if self.approx:  # feasible on the steepest and the most favourable piece too
            self.hold["ok"] = self.hold["ok"] & self._limits_ok(w, w, np.ones(w.size),
                                                                self.node)
        # the limit curves, piece p between w[p] and w[p + 1]
        dw2 = w[1:] ** 2 - w[:-1] ** 2
        Rn, FTn, FEn = self.node
        Rc, FTc, FEc = self.mid
        spare = np.minimum(np.minimum(FTn[:-1] - Rn[:-1], FTn[1:] - Rn[1:]), FTc - Rc)
        a_t = np.minimum(vehicle.accel_limit, (spare - tf_t) / m)
        good = a_t > 0
        d_t = np.where(good, dw2 / (2 * np.where(good, a_t, 1.0)), np.inf)
        self.trac = self._curve(w[:-1], w[1:], d_t, ~good)
        d_d = dw2 / (2 * vehicle.decel_limit)
        self.dec = self._curve(w[1:], w[:-1], d_d, np.zeros(dw2.shape, dtype=bool))
        if vehicle.regen_model != "wang_rakha":
            hold_e = np.minimum(np.minimum(FEn[:-1] + Rn[:-1], FEn[1:] + Rn[1:]), FEc + Rc)
            a_e = np.minimum(vehicle.decel_limit, (hold_e + tf_e) / m)
            dn, upw = a_e > 0, a_e < 0
            d_e = np.where(a_e != 0, dw2 / (2 * np.abs(np.where(a_e != 0, a_e, 1.0))), np.inf)
            u_e, v_e = np.where(dn, w[1:], w[:-1]), np.where(dn, w[:-1], w[1:])
            self.el = self._curve(u_e, v_e, d_e, a_e == 0)
            bad = self.el["bad"]
            self.el["bad_dn"] = np.r_[0, np.cumsum(bad | ~dn)]
            self.el["bad_up"] = np.r_[0, np.cumsum(bad | ~upw)]
        else:
            self.el = None

    def _step(self, u, w, d, look, idx=None):
        """_uniform_step on sub-steps (u -> w over d) with the lookups ``look`` (at the
        positions ``idx`` of the lookup arrays, or the arrays as they are)."""
        lk = look if idx is None else tuple(x[idx] for x in look)
        return _uniform_step(self.vehicle, u, w, d, self.gradient, self.tf, self.receptivity,
                             self.tunnel, True, lookups=lk)

    def _limits_ok(self, u, w, d, look):
        """Merged sections: the sub-steps feasible under the largest and the smallest track
        force of the section's pieces (traction within the tractive effort, friction within
        its limit on every piece)."""
        veh, r_b, f_t, f_lim = self.vehicle, *look
        d = np.asarray(d, dtype=float)
        with np.errstate(divide="ignore", invalid="ignore"):
            a = np.where(d > 0, (w**2 - u**2) / (2 * np.where(d > 0, d, 1.0)), 0.0)
        force = self.m * a + r_b + self.tf_t
        ok = (np.maximum(force, 0.0) <= f_t * (1 + _TOL) + _TOL) & ~(
            (force > 0) & (a > veh.accel_limit + _TOL))
        if veh.friction_force_N is not None:
            brake = np.maximum(-(self.m * a + r_b + self.tf_e), 0.0)
            f_e = brake if veh.regen_model == "wang_rakha" else np.minimum(brake, f_lim)
            ok &= brake - f_e <= veh.friction_force_N * (1 + _TOL)
        return ok | (d <= 0)

    def _curve(self, u, w, d, bad):
        """Pieces of a limit curve (u -> w over d, lookups at the pieces' mean speeds):
        energies per piece and their cumulative sums along the lattice."""
        fin = np.isfinite(d)
        e = self._step(u, w, np.where(fin, d, 0.0), self.mid)
        bad = bad | ~fin | ~e["ok"]
        if self.approx:
            bad |= ~self._limits_ok(u, w, np.where(fin, d, 0.0), self.mid)
        out = dict(piece=e, u=u, w=w, d=np.where(fin, d, np.inf), bad=bad)
        cost = e["traction_work"] / self.vehicle.transfer_efficiency - e["used"]
        for key, val in (("D", out["d"]), ("T", e["dt"]), ("C", cost)):
            out[key] = np.r_[0.0, np.cumsum(np.where(bad, 0.0, val))]
        out["B"] = np.r_[0, np.cumsum(bad)]
        return out

    # ------------------------------------------------------------ tables
    def _mode0_substeps(self, pa, pb, L, geom=None):
        """Sub-steps of constant-acceleration edges from lattice index pa to pb over L:
        (edge index, first sub-step of each edge, u, w, length, lookups index, at-node flag,
        lower and upper lattice bound); ``geom``: :meth:`geometry` of (pa, pb), reused."""
        g = self.geometry(pa, pb) if geom is None or "parent" not in geom else geom
        dd = np.where(g["hold"], L[g["parent"]], L[g["parent"]] * g["frac"])
        return (g["parent"], g["first"], g["u"], g["x"], dd, g["idx"], g["at_node"], g["b0"],
                g["b1"])

    def geometry(self, pa, pb):
        """The lattice sub-steps of constant-acceleration edges pa -> pb, independent of the
        edges' lengths and of the track (shared by every table of a grid)."""
        B = self.bounds
        lo, hi = np.minimum(pa, pb), np.maximum(pa, pb)
        i_lo = np.searchsorted(B, lo, side="right")  # first bound strictly above lo
        i_hi = np.searchsorted(B, hi, side="left")  # first bound at or above hi
        n = np.maximum(i_hi - i_lo + 1, 1)
        parent = np.repeat(np.arange(pa.size), n)
        first = np.r_[0, np.cumsum(n)[:-1]]
        q = np.arange(parent.size) - first[parent]
        last = q == n[parent] - 1
        b0 = np.where(q == 0, lo[parent], B[np.minimum(i_lo[parent] + q - 1, B.size - 1)])
        b1 = np.where(last, hi[parent], B[np.minimum(i_lo[parent] + q, B.size - 1)])
        w = self.w
        down = (pb < pa)[parent]
        u, x = np.where(down, w[b1], w[b0]), np.where(down, w[b0], w[b1])
        va, vb = w[pa][parent], w[pb][parent]
        den = vb**2 - va**2
        hold = (pb == pa)[parent]
        with np.errstate(divide="ignore", invalid="ignore"):
            frac = np.where(hold, 1.0, (x**2 - u**2) / np.where(hold, 1.0, den))
        # the sub-step's mean speed: a lattice node (an even number of intervals) or the
        # mean of one lattice interval (odd)
        span = b1 - b0
        at_node = hold | (span % 2 == 0)
        idx = np.where(at_node, (b0 + b1) // 2, (b0 + b1 - 1) // 2)
        return dict(parent=parent, first=first, u=u, x=x, frac=frac, idx=idx, at_node=at_node,
                    b0=b0, b1=b1, hold=hold, dv2=den)

    def mode0(self, pa, pb, L, full=False, geom=None):
        """Realisation 0 (constant acceleration) of edges pa -> pb (lattice indices) over
        lengths L: (cost [J], time [s]) per edge, inf where infeasible; ``full``: the summed
        energies (dict as :func:`edge_energy`) instead."""
        if not full and self.compiled:
            return self._mode0_compiled(pa, pb, L, geom)
        parent, first, u, x, dd, idx, at_node, b0, b1 = self._mode0_substeps(pa, pb, L, geom)
        mi = np.minimum(idx, self.c.size - 1)
        look = tuple(np.where(at_node, n_[idx], m_[mi]) for n_, m_ in zip(self.node, self.mid,
                                                                            strict=True))
        if not full:
            return self._mode0_fast(parent, first, u, x, dd, look, b0, b1, pa, pb, L)
        e = self._step(u, x, dd, look)
        # traction within the tractive effort at both ends of each sub-step too (the power
        # limit bends over a sub-step of DV_SUB_HIGH)
        Rn, FTn = self.node[0], self.node[1]
        with np.errstate(divide="ignore", invalid="ignore"):
            a = np.where(dd > 0, (x**2 - u**2) / (2 * np.where(dd > 0, dd, 1.0)), 0.0)
        for b in (b0, b1):
            f = self.m * a + Rn[b] + self.tf_t
            e["ok"] &= (f <= FTn[b] * (1 + _TOL) + _TOL) | (f <= 0) | (dd <= 0)
        if self.approx:
            e["ok"] = e["ok"] & self._limits_ok(u, x, dd, look)
        ok = np.logical_and.reduceat(e["ok"], first) if first.size else np.zeros(0, bool)
        if full:
            out = {k: np.add.reduceat(e[k], first) for k in _ENERGY_KEYS}
            for k in ("force", "electric_force", "friction_force"):
                out[k] = np.add.reduceat(e[k] * dd, first) / L
            out["ok"] = ok
            return out
        cost = np.add.reduceat(e["traction_work"] / self.vehicle.transfer_efficiency - e["used"],
                               first)
        t = np.add.reduceat(e["dt"], first)
        return np.where(ok, cost, np.inf), np.where(ok, t, np.inf)

    @property
    def compiled(self):
        """Whether :meth:`mode0`'s tables are compiled (:mod:`aalrt._dp_kernel`: numba
        present, and a regeneration model without ``exp``)."""
        return _dp_kernel.enabled() and self.vehicle.regen_model in _dp_kernel.MODEL_CODES

    def _mode0_compiled(self, pa, pb, L, geom=None):
        """:meth:`_mode0_fast` compiled (:func:`aalrt._dp_kernel.mode0_table`, the same
        operations in the same order; the sub-steps of :meth:`geometry` made in the loop)."""
        veh, w, B = self.vehicle, self.w, self.bounds
        key = ("kernel", pa.size)
        if geom is not None and geom.get(key) is not None:
            e_lo, i_lo, n = geom[key]
        else:
            e_lo, hi = np.minimum(pa, pb), np.maximum(pa, pb)
            i_lo = np.searchsorted(B, e_lo, side="right")
            n = np.maximum(np.searchsorted(B, hi, side="left") - i_lo + 1, 1)
            e_lo, i_lo, n = (np.ascontiguousarray(x, dtype=np.int64) for x in (e_lo, i_lo, n))
            if geom is not None:  # shared by every table of the grid
                geom[key] = (e_lo, i_lo, n)
        L = np.ascontiguousarray(np.broadcast_to(np.asarray(L, dtype=float), pa.shape))
        a_e = (w[pb] ** 2 - w[pa] ** 2) / (2 * L)
        cost, t = np.empty(pa.shape), np.empty(pa.shape)
        fric = veh.friction_force_N
        _dp_kernel.mode0_table(
            np.ascontiguousarray(pa, dtype=np.int64), np.ascontiguousarray(pb, dtype=np.int64),
            e_lo, i_lo, n, B.astype(np.int64), w, L, a_e, *self.node, *self.mid,
            float(self.m), float(self.tf), float(self.tf_t), float(veh.accel_limit),
            float(veh.decel_limit), fric is not None, float(fric or 0.0),
            float(veh.transfer_efficiency), float(veh.aux_power_W), float(self.receptivity),
            _dp_kernel.MODEL_CODES[veh.regen_model], float(veh.regen_chain_efficiency),
            float(veh.regen_noload_loss_W), float(veh.regen_constant), False, self.approx,
            float(self.tf_e), cost, t)
        return cost, t

    def _mode0_fast(self, parent, first, u, x, dd, look, b0, b1, pa, pb, L):
        """:meth:`mode0`'s tables, the physics of :func:`_uniform_step` with only the cost,
        the time and the feasibility computed."""
        veh, m = self.vehicle, self.m
        r_b, f_t, f_lim = look
        w = self.w
        a_e = (w[pb] ** 2 - w[pa] ** 2) / (2 * L)  # one acceleration per edge
        a = a_e[parent]
        vsum = u + x
        with np.errstate(divide="ignore", invalid="ignore"):
            dt = np.where(vsum > 0, 2 * dd / np.where(vsum > 0, vsum, 1.0), np.inf)
        force = m * a + r_b + self.tf
        trac = np.maximum(force, 0.0)
        brake = np.maximum(-force, 0.0)
        ok = ((trac <= f_t * (1 + _TOL) + _TOL) & np.isfinite(dt)
              & ~((force > 0) & (a > veh.accel_limit + _TOL)))
        if veh.regen_model == "wang_rakha":
            f_e = brake
        else:
            f_e = np.minimum(brake, f_lim)
        if veh.friction_force_N is not None:
            ok &= brake - f_e <= veh.friction_force_N * (1 + _TOL)
        Rn, FTn = self.node[0], self.node[1]
        for b in (b0, b1):
            f = m * a + Rn[b] + self.tf_t
            ok &= (f <= FTn[b] * (1 + _TOL) + _TOL) | (f <= 0)
        if self.approx:
            ok &= self._limits_ok(u, x, dd, look)
        vm = 0.5 * vsum
        p_el = regen_power(f_e, brake, vm, np.maximum(-a, 0.0), veh)
        aux = np.minimum(p_el, veh.aux_power_W)
        used = aux + self.receptivity * (p_el - aux)
        with np.errstate(invalid="ignore"):
            cost = trac * dd / veh.transfer_efficiency - np.where(np.isfinite(dt), used * dt,
                                                                  0.0)
        ok = np.logical_and.reduceat(ok, first) & (-a_e <= veh.decel_limit + _TOL)
        c = np.add.reduceat(cost, first)
        t = np.add.reduceat(dt, first)
        return np.where(ok, c, np.inf), np.where(ok, t, np.inf)

    def _hold_cost(self, p, length):
        """(cost, time, ok) of holding lattice speed p over length (zero length: free)."""
        h = self.hold
        cost = (h["traction_work"][p] / self.vehicle.transfer_efficiency - h["used"][p]) * length
        t = np.where(length > 0, h["dt"][p] * length, 0.0)
        ok = h["ok"][p] | (length <= 0)  # zero-length holds (_rest) need no feasibility
        return np.where(length > 0, cost, 0.0), t, ok

    @staticmethod
    def _rest(L, dist):
        """The hold's length L - dist (0 where under 1e-9 L, or where dist is inf)."""
        r = L - np.where(np.isfinite(dist), dist, 0.0)
        return np.where(r > 1e-9 * L, r, 0.0)

    def limit_modes(self, pa, pb, L):
        """Realisations 1 and 2 (:data:`REALISATIONS`) of edges pa -> pb over L: two (cost,
        time) pairs, inf where infeasible (and where pa == pb)."""
        up, dn = pb > pa, pb < pa
        out = []
        tol = L * (1 + 1e-12)
        # 1: full traction up to v_b then hold; or hold v_a then the deceleration limit
        tr, de = self.trac, self.dec
        d_up = tr["D"][pb] - tr["D"][pa]
        d_dn = de["D"][pa] - de["D"][pb]
        ok_up = up & (tr["B"][pb] == tr["B"][pa]) & (d_up <= tol)
        ok_dn = dn & (de["B"][pa] == de["B"][pb]) & (d_dn <= tol)
        dist = np.where(up, d_up, d_dn)
        hold_p = np.where(up, pb, pa)
        hc, ht, hok = self._hold_cost(hold_p, self._rest(L, dist))
        c = np.where(up, tr["C"][pb] - tr["C"][pa], de["C"][pa] - de["C"][pb]) + hc
        t = np.where(up, tr["T"][pb] - tr["T"][pa], de["T"][pa] - de["T"][pb]) + ht
        ok = (ok_up | ok_dn) & hok
        out.append((np.where(ok, c, np.inf), np.where(ok, t, np.inf)))
        # 2: the electric brake at its limit (slowing: hold v_a first; gaining: hold v_b after)
        el = self.el
        if el is None:
            out.append((np.full(pa.shape, np.inf), np.full(pa.shape, np.inf)))
            return out
        lo, hi = np.minimum(pa, pb), np.maximum(pa, pb)
        d_e = el["D"][hi] - el["D"][lo]
        ok_e = ((dn & (el["bad_dn"][hi] == el["bad_dn"][lo]))
                | (up & (el["bad_up"][hi] == el["bad_up"][lo]))) & (d_e <= tol)
        hc, ht, hok = self._hold_cost(np.where(up, pb, pa), self._rest(L, d_e))
        c = el["C"][hi] - el["C"][lo] + hc
        t = el["T"][hi] - el["T"][lo] + ht
        ok = ok_e & hok
        out.append((np.where(ok, c, np.inf), np.where(ok, t, np.inf)))
        return out

    def tables(self, ja, jb, L, geom=None):
        """(cost, time) of edges between speed levels ja -> jb over L under the three
        realisations; ``geom``: :meth:`geometry` of the edges, reused across tables."""
        pa, pb = ja * self.mv, jb * self.mv
        return [self.mode0(pa, pb, L, geom=geom)] + self.limit_modes(pa, pb, L)

    # ---------------------------------------------------------- a path's rows
    def rows(self, ja, jb, L, mode, pre=None):
        """The motion of one edge as rows (s_start, s_end relative to the edge, v_start,
        v_end, energies dict), each with v^2 linear in s, in order along the edge; ``pre``:
        the energies of a constant-acceleration edge, costed already (:meth:`mode0`)."""
        pa, pb = int(ja) * self.mv, int(jb) * self.mv
        L = float(L)
        w = self.w
        rows = []

        def hold(p, a, b):
            if b - a > 1e-9 * L:
                h = {k: np.asarray(v)[p] for k, v in self.hold.items()}
                e = {k: h[k] * (b - a) for k in _ENERGY_KEYS}
                e["dt"] = h["dt"] * (b - a)
                for k in ("force", "electric_force", "friction_force"):
                    e[k] = h[k]
                rows.append((a, b, w[p], w[p], e))

        def curve(cv, ps, a0):
            pos = a0
            for p in ps:
                e = {k: np.asarray(v)[p] for k, v in cv["piece"].items()}
                d = float(cv["d"][p])
                e = {k: float(e[k]) for k in _ENERGY_KEYS + ("force", "electric_force",
                                                            "friction_force")}
                rows.append((pos, pos + d, float(cv["u"][p]), float(cv["w"][p]), e))
                pos += d
            return pos

        if mode == 0 or pa == pb:
            if pre is None:
                e = self.mode0(np.array([pa]), np.array([pb]), np.array([L]), full=True)
                pre = {k: float(v[0]) for k, v in e.items() if k != "ok"}
            rows.append((0.0, L, w[pa], w[pb], pre))
        elif mode == 1 and pb > pa:
            end = curve(self.trac, range(pa, pb), 0.0)
            hold(pb, end, L)
        elif mode == 1:
            r = float(self._rest(L, self.dec["D"][pa] - self.dec["D"][pb]))
            hold(pa, 0.0, r)
            curve(self.dec, range(pa - 1, pb - 1, -1), r)
        elif pb < pa:  # electric limit, slowing
            r = float(self._rest(L, self.el["D"][pa] - self.el["D"][pb]))
            hold(pa, 0.0, r)
            curve(self.el, range(pa - 1, pb - 1, -1), r)
        else:  # electric limit, gaining speed
            end = curve(self.el, range(pa, pb), 0.0)
            hold(pb, end, L)
        # close the last row on the edge's end exactly
        a, _b, u, x, e = rows[-1]
        rows[-1] = (a, L, u, x, e)
        return rows


def _check_inputs(vehicle, segment, receptivity, ds, dv, running_time_s, time_penalty):
    if not isinstance(vehicle, Vehicle):
        raise TypeError(f"vehicle must be an aalrt.Vehicle, got {type(vehicle).__name__}")
    if not hasattr(segment, "length_m"):
        raise TypeError(f"segment must be an aalrt.Segment, got {type(segment).__name__}")
    r = float(receptivity)
    if not (0.0 <= r <= 1.0) or math.isnan(r):
        raise ValueError(f"receptivity must lie in [0, 1] (1: all regenerated energy used, 0: "
                         f"none), got {receptivity!r}")
    L = float(segment.length_m)
    if not (L > 0 and math.isfinite(L)):
        raise ValueError(f"segment {segment.label}: length_m must be > 0, got {L!r}")
    for name, val in (("ds", ds), ("dv", dv)):
        if not (float(val) > 0 and math.isfinite(float(val))):
            raise ValueError(f"{name} must be a finite step > 0, got {val!r}")
    if L / ds < 10:
        raise ValueError(f"ds={ds:g} m is too coarse for run {segment.label} of {L:g} m: the "
                         f"grid needs at least 10 distance steps (ds <= {L / 10:g} m)")
    _, lim, _ = _track(segment, np.linspace(0.0, L, 201))
    if np.any(np.isnan(lim)):
        k = int(np.flatnonzero(np.isnan(lim))[0])
        raise ValueError(f"segment {segment.label}: speed limit nan at s={k * L / 200:g} m; a "
                         f"speed limit must be a number > 0 (or none)")
    if np.any(lim <= 0):
        k = int(np.flatnonzero(lim <= 0)[0])
        raise ValueError(f"segment {segment.label}: speed limit {lim[k]:g} m/s at s="
                         f"{k * L / 200:g} m; a speed limit must be > 0")
    v_top = min(vehicle.line_speed, float(np.max(lim)))
    if v_top / dv < 10:
        raise ValueError(f"dv={dv:g} m/s is too coarse: the speed grid needs at least 10 "
                         f"steps below the top speed {v_top:g} m/s (dv <= {v_top / 10:g} m/s)")
    if running_time_s is not None and time_penalty is not None:
        raise ValueError("give running_time_s or time_penalty, not both")
    if running_time_s is not None and (isinstance(running_time_s, (str, bytes, bool))
                                       or not math.isfinite(float(running_time_s))
                                       or float(running_time_s) <= 0):
        raise ValueError(f"running_time_s must be a number of seconds > 0 (or None for the "
                         f"least-energy driving), got {running_time_s!r}")
    if time_penalty is not None and not (0 <= float(time_penalty) < math.inf):
        raise ValueError(f"time_penalty must be finite and >= 0 [J/s], got {time_penalty!r}")
    return r


def _check_search(max_span, max_passes=1):
    for name, val, least in (("max_span", max_span, 1), ("max_passes", max_passes, 1)):
        if isinstance(val, bool) or not isinstance(val, (int, np.integer)) or val < least:
            raise ValueError(f"{name} must be an integer >= {least}, got {val!r}")


def _check_boundary(vehicle, segment, v_start, v_end):
    """Boundary speeds: finite, >= 0, within the line speed and the speed limit where the
    run starts / ends."""
    for name, val, s in (("v_start", v_start, 0.0), ("v_end", v_end, float(segment.length_m))):
        x = float(val)
        lim = min(vehicle.line_speed, float(np.asarray(segment.speed_limit_at(s))))
        if not (math.isfinite(x) and 0.0 <= x <= lim + 1e-9):
            raise ValueError(f"{name} must be a speed in [0, {lim:g}] m/s (0: standstill; at "
                             f"most the line speed and the speed limit at s={s:g} m of run "
                             f"{segment.label}), got {val!r}")


def _boundary_used(g, v_start, v_end):
    """The grid speeds used for v_start / v_end, with a warning where they moved."""
    import warnings

    out = {}
    for name, val, j in (("v_start", v_start, g.j_start), ("v_end", v_end, g.j_end)):
        used = float(g.v[j])
        if abs(used - float(val)) > 1e-6:
            warnings.warn(f"{name}={float(val):g} m/s is not a speed of the grid (dv="
                          f"{g.dv:.4g} m/s): the run uses {used:.4f} m/s", UserWarning,
                          stacklevel=3)
        out[f"{name}_m_s"] = used
    return out


def _graph(vehicle, segment, receptivity, ds, dv, max_span, regen_model, v_start=0.0,
           v_end=0.0):
    if regen_model is not None and regen_model != vehicle.regen_model:
        vehicle = dataclasses.replace(vehicle, regen_model=regen_model)
    return _Graph(vehicle, segment, ds, dv, receptivity, max_span, v_start=v_start,
                  v_end=v_end)


def minimum_running_time(vehicle: Vehicle, segment: Segment, ds: float = 1.0,
                         dv: float = 0.05, max_span: int = 48, _graph_=None, *,
                         v_start: float = 0.0, v_end: float = 0.0) -> float:
    """Shortest running time on the DP grid (flat-out driving). [s]

    The DP pass minimising time (energy as a tie-break). :func:`flat_out` gives the same
    driving by direct integration, off the grid (with the same ``v_start``, ``v_end``).
    """
    if _graph_ is None:
        _check_boundary(vehicle, segment, v_start, v_end)
    g = _graph_ or _graph(vehicle, segment, 1.0, ds, dv, max_span, None, v_start, v_end)
    path, _ = g.solve(1.0, w_energy=1e-9)
    return g.totals(path)[0]


def optimal_run(vehicle: Vehicle, segment: Segment, running_time_s: float | None = None,
                receptivity: float = 1.0, *, time_penalty: float | None = None,
                ds: float = 1.0, dv: float = 0.05, max_span: int = 48,
                regen_model: str | None = None, time_tol_s: float = 0.02,
                gap_tol: float = 1e-3, lam_guess: float = 3e5,
                max_passes: int = 30, v_start: float = 0.0,
                v_end: float = 0.0) -> DrivingResult:
    """Energy-optimal driving of one run (exact DP over position; module docstring).

    ``v_start``, ``v_end``: speeds at the run's start and end [m/s] (0: standstill, the
    default), each taken as the nearest speed of the grid (a warning where that moves it by
    more than 1e-6 m/s; ``options["v_start_m_s"]``, ``options["v_end_m_s"]`` the speeds used).

    Parameters
    ----------
    vehicle : Vehicle
        Its ``regen_model`` (physical by default) gives the regeneration; ``aux_power_W`` the
        auxiliaries served first from it; ``accel_limit``, ``decel_limit`` and the traction and
        electric-brake limits bound the forces.
    segment : Segment
        The run (standstill to standstill over ``length_m``); gradient, speed limit and curve
        radius from ``gradient_at``/``speed_limit_at``/``radius_at`` when it has a profile.
    running_time_s : float, optional
        Running time to meet; ``None`` (with no ``time_penalty``) gives the minimum-energy
        driving whatever its time. Below the minimum running time: ValueError naming it. [s]
    receptivity : float
        Fraction in [0, 1] of the regenerated surplus (after the auxiliaries) the line uses:
        1 (default) the thesis's assumption, 0 a line with no receptive load. [-]
    time_penalty : float, optional
        mu >= 0: minimise net energy + mu x running time instead (the front). [J/s]
    ds, dv : float
        Distance and speed steps of the grid (1 m, 0.05 m/s). [m], [m/s]
    max_span : int
        Longest edge in distance steps (module docstring). [-]
    regen_model : str, optional
        Override the vehicle's regeneration model.
    time_tol_s : float
        The search stops when the path's time is within this of the target ... [s]
    gap_tol : float
        ... and its duality-gap bound is below this fraction of the larger of |net energy| and
        the kinetic energy at the top speed (or when the bound alone is, and the hull holds
        no vertex nearer the target). [-]
    lam_guess : float
        First multiplier where no coarser grid gives one. [J/s]
    max_passes : int
        DP passes at most in the multiplier search. [-]

    Returns
    -------
    DrivingResult
        ``options`` holds ``lagrange_multiplier`` [J/s], ``duality_gap_bound_J``,
        ``target_time_s``, ``min_time_s`` (None where the search did not need it) and
        ``passes``.
    """
    r = _check_inputs(vehicle, segment, receptivity, ds, dv, running_time_s, time_penalty)
    _check_search(max_span, max_passes)
    _check_boundary(vehicle, segment, v_start, v_end)
    g = _graph(vehicle, segment, r, ds, dv, max_span, regen_model, v_start, v_end)
    opts = dict(ds_m=g.ds, dv_m_s=g.dv, max_span=max_span, target_time_s=running_time_s,
                time_penalty=time_penalty, **_boundary_used(g, v_start, v_end))
    if time_penalty is not None or running_time_s is None:
        lam = float(time_penalty or 0.0)
        path, _ = g.solve(lam)
        opts.update(lagrange_multiplier=lam, duality_gap_bound_J=0.0, passes=1)
        return _result(g, path, "optimal", r, opts)
    search = _TimeSearch(g, lam_guess, _CoarseGuess.make(g, max_span, lam_guess))
    path, info = search.meet(float(running_time_s), time_tol_s, gap_tol, max_passes)
    opts.update(info)
    res = _result(g, path, "optimal", r, opts)
    _warn_time(res, float(running_time_s), time_tol_s)
    _warn_costing(res)
    return res


def optimal_runs(vehicle: Vehicle, segment: Segment, running_times_s, receptivity: float = 1.0,
                 *, ds: float = 1.0, dv: float = 0.05, max_span: int = 48,
                 regen_model: str | None = None, time_tol_s: float = 0.02,
                 gap_tol: float = 1e-3, lam_guess: float = 3e5,
                 max_passes: int = 30, at_least_minimum: bool = False,
                 v_start: float = 0.0, v_end: float = 0.0) -> list[DrivingResult]:
    """:func:`optimal_run` at several running times of one run, sharing the grid, the edge
    tables and every DP pass (each pass is a point of the lower hull that serves all
    targets). Same parameters, and ``at_least_minimum``: a target below the grid's minimum
    running time is raised to it (instead of the error); returns one :class:`DrivingResult`
    per running time (``options["target_time_s"]`` the target used)."""
    times = [float(t) for t in np.atleast_1d(running_times_s)]
    if not times:
        raise ValueError("running_times_s is empty: give at least one running time [s]")
    r = _check_inputs(vehicle, segment, receptivity, ds, dv, times[0], None)
    _check_search(max_span, max_passes)
    _check_boundary(vehicle, segment, v_start, v_end)
    g = _graph(vehicle, segment, r, ds, dv, max_span, regen_model, v_start, v_end)
    bounds = _boundary_used(g, v_start, v_end)
    search = _TimeSearch(g, lam_guess, _CoarseGuess.make(g, max_span, lam_guess))
    out = []
    for T in times:
        if at_least_minimum and (search.fast is not None or T < search.guess_t_fast() + 1.0):
            T = max(T, search.t_fast)
        try:
            path, info = search.meet(T, time_tol_s, gap_tol, max_passes)
        except ValueError:
            if not (at_least_minimum and search.fast is not None and T < search.fast[0]):
                raise
            T = search.fast[0]  # below the grid's minimum after all: raised to it
            path, info = search.meet(T, time_tol_s, gap_tol, max_passes)
        opts = dict(ds_m=g.ds, dv_m_s=g.dv, max_span=max_span, target_time_s=T,
                    time_penalty=None, **bounds, **info)
        out.append(_result(g, path, "optimal", r, opts))
        _warn_time(out[-1], T, time_tol_s)
        _warn_costing(out[-1])
    return out


class _CoarseGuess:
    """First multipliers from the same problem on a grid ``factor`` times coarser in distance
    and speed (16x fewer nodes). ``guess(T)``: the multiplier meeting T there; ``time_at(lam)``:
    the coarse optimum's running time at lam (to calibrate the shift between the grids)."""

    def __init__(self, g, max_span, lam_guess, factor=4):
        ds, dv = g.ds * factor, g.dv * factor
        # a guess only: costed on the coarse speed grid itself (one lattice step per speed
        # step)
        gc = _Graph(g.vehicle, g.segment, ds, dv, g.receptivity, max_span, dv_fine=dv,
                    v_start=g.v[g.j_start], v_end=g.v[g.j_end])
        self.search = _TimeSearch(gc, lam_guess)

    @classmethod
    def make(cls, g, max_span, lam_guess, factor=4):
        """None where the coarse grid would have fewer than 10 steps."""
        if (float(g.segment.length_m) / (g.ds * factor) < 10
                or g.v_top / (g.dv * factor) < 10):
            return None
        return cls(g, max_span, lam_guess, factor)

    def guess(self, T):
        try:
            _, info = self.search.meet(T, 0.2, 1e-2, 6, deviate=False)  # a guess only
        except ValueError:  # below the coarse grid's minimum time: start near flat-out
            return 1e7
        return max(info["lagrange_multiplier"], 0.0)

    def time_at(self, lam):
        """The coarse optimum's running time at lam [s], or None where the coarse grid has
        no feasible path (its error would name the coarse grid, not the caller's)."""
        for p in self.search.points:
            if p[0] == lam:
                return p[1]
        try:
            t, _c, _o, _p = self.search._eval(lam)
        except ValueError:
            return None
        return t


class _TooFast(ValueError):
    """A running-time target below the grid's minimum."""


LATE_TOL = 0.005
"""A running-time target at most this fraction below the grid's minimum running time (the
grid's own error on the minimum time: 0.1-0.6 % at 1-2 m) gets the grid's flat-out run, late,
with a warning, rather than an error. [-]"""


def _warn_time(res, T, time_tol_s):
    """Warn where the driving misses its running-time target (early or late)."""
    import warnings

    short = res.options.get("time_short_s")
    if short is None or T is None:
        return
    if short < -1e-6:
        warnings.warn(
            f"running_time_s={T:g} s is {-short:.2f} s below the minimum running time "
            f"{res.time_s:.2f} s of run {res.segment.label} on the grid ds="
            f"{res.options.get('ds_m', 0):.3g} m, dv={res.options.get('dv_m_s', 0):.3g} m/s: "
            f"the result is that flat-out run, {-short:.2f} s late (a finer grid, or "
            f"aalrt.driving.flat_out for the minimum off the grid)", UserWarning, stacklevel=3)
    elif short > max(time_tol_s, 1e-3 * T) and res.options.get("lagrange_multiplier") == 0:
        warnings.warn(
            f"running_time_s={T:g} s is more than the least-energy driving of run "
            f"{res.segment.label} needs: the result arrives in {res.time_s:.1f} s, "
            f"{short:.1f} s early (more time saves no traction energy; the auxiliaries' draw "
            f"over the wait is not in net_energy_J)", UserWarning, stacklevel=3)
    elif short > max(time_tol_s, 1e-3 * T):
        gap = res.options.get("duality_gap_bound_J", float("nan"))
        warnings.warn(
            f"running_time_s={T:g} s: the result of run {res.segment.label} arrives in "
            f"{res.time_s:.1f} s, {short:.1f} s early; the front of energy against time is "
            f"flat there, so it is within the duality-gap bound ({gap / 1e3:.3g} kJ) of the "
            f"optimum at {T:g} s but does not use the time (lower gap_tol or time_tol_s to "
            f"meet it)", UserWarning, stacklevel=3)


LAM_MAX = 1e8
"""Multiplier [J/s] past which the search takes the minimum-time pass (flat-out driving)."""


class _TimeSearch:
    """The multiplier search on the lower hull of (time, objective), reusing its passes.

    Every pass keeps its tables, and :meth:`_Graph.deviations` turns its policy into the
    cheapest path found with running time <= the target; the search stops when that path is
    within ``time_tol_s`` of the target and its duality-gap bound is below ``gap_tol``.
    ``guess`` maps a target time to a first multiplier (from a coarser grid's search).
    """

    def __init__(self, g, lam_guess, guess=None):
        self.g, self.lam_guess, self.guess = g, float(lam_guess), guess
        self.points = []  # (lam, t, c, L(lam), path) of every pass
        self.passes = 0
        self.fast = None  # (t, c, path) of the minimum-time pass, computed when needed

    def guess_t_fast(self):
        """The coarse grid's minimum running time (cheap), or the fine one without it. [s]"""
        return self.guess.search.t_fast if self.guess is not None else self.t_fast

    def scale(self, cost):
        """Energy scale of the gap tolerance: the larger of |net energy| and the kinetic
        energy at the grid's top speed (the energy the driving moves around). [J]"""
        return max(abs(cost), 0.5 * self.g.vehicle.effective_mass_kg * self.g.v_top**2)

    @property
    def t_fast(self):
        """The grid's minimum running time (one DP pass minimising time). [s]"""
        if self.fast is None:
            p_fast, _ = self.g.solve(1.0, w_energy=1e-9)
            self.passes += 1
            t, c = self.g.totals(p_fast)
            self.fast = (t, c, p_fast)
        return self.fast[0]

    def _eval(self, lam):
        path, obj = self.g.solve(lam, keep=True)
        self.passes += 1
        t, c = self.g.totals(path)
        self.points.append((lam, t, c, obj, path))
        return t, c, obj, path

    def _too_fast(self, T):
        g = self.g
        raise _TooFast(
            f"running_time_s={T:g} s is below the minimum running time {self.t_fast:.2f} s "
            f"of run {g.segment.label} (flat-out driving on the grid ds={g.ds:.3g} m, "
            f"dv={g.dv:.3g} m/s, more than {100 * LATE_TOL:g} % below it); allowed: "
            f"running_time_s >= {self.t_fast * (1 - LATE_TOL):.2f} (a target up to "
            f"{100 * LATE_TOL:g} % below the grid's minimum gets its flat-out run, late, with "
            f"a warning); optimal_runs(..., at_least_minimum=True) raises a target to the "
            f"minimum; aalrt.driving.flat_out gives the minimum off the grid")

    def meet(self, T, time_tol_s, gap_tol, max_passes, deviate=True):
        """The cheapest path found with time <= T, and its diagnostics; a T below the grid's
        minimum running time by at most :data:`LATE_TOL` of it gets the minimum-time path
        (``info["time_short_s"]`` < 0), further below: ValueError naming the minimum."""
        try:
            path, info = self._meet(T, time_tol_s, gap_tol, max_passes, deviate)
        except _TooFast:
            if not (T >= self.t_fast * (1 - LATE_TOL)):
                raise
            path = self.fast[2]
            info = dict(lagrange_multiplier=LAM_MAX, duality_gap_bound_J=0.0, passes=0,
                        min_time_s=self.fast[0])
        info["time_short_s"] = T - self.g.totals(path)[0]
        return path, info

    def _meet(self, T, time_tol_s, gap_tol, max_passes, deviate=True):
        g = self.g
        if not (T > 0 and math.isfinite(T)):
            raise ValueError(f"running_time_s must be a finite time > 0 [s], got {T!r}")
        start = self.passes
        if self.fast is None and self.guess is not None and T < self.guess.search.t_fast + 1.0:
            _ = self.t_fast  # near the coarse grid's minimum time: the fine one first
        if self.fast is not None and T < self.fast[0] - 1e-6:
            self._too_fast(T)
        best = None  # cheapest path with time <= T: (t, c, path)
        for _lam, t, c, _obj, path in self.points:
            if t <= T and (best is None or c < best[1]):
                best = (t, c, path)
        if self.fast is not None and self.fast[0] <= T and best is None:
            best = self.fast

        def vertices():
            hv = max((p for p in self.points if p[1] <= T), key=lambda p: p[1], default=None)
            lv = min((p for p in self.points if p[1] > T), key=lambda p: p[1], default=None)
            return hv, lv

        def gap_of(best):
            duals = [p[3] - p[0] * T for p in self.points]
            return max(best[1] - max(duals), 0.0) if duals else math.inf

        hv, lv = vertices()
        if hv is not None and lv is not None:
            lam = (hv[2] - lv[2]) / (lv[1] - hv[1])
        elif self.guess is not None:
            lam = float(self.guess.guess(T))
        elif hv is not None:
            lam = hv[0] / 4
        elif lv is not None:
            lam = lv[0] * 4
        else:
            lam = self.lam_guess
        tried = set()
        n0 = len(self.points)
        while self.passes - start < max_passes:
            if lam in tried:
                break  # the facet between hv and lv holds no other vertex
            tried.add(lam)
            if lam > LAM_MAX:  # even time at LAM_MAX J/s is too slow: the minimum-time pass
                if T < self.t_fast - 1e-6:
                    self._too_fast(T)
                if best is None or self.fast[1] < best[1]:
                    best = self.fast
                break
            t, c, obj, path = self._eval(lam)
            if t <= T and (best is None or c < best[1]):
                best = (t, c, path)
            if lam == 0.0 and t <= T:  # the unconstrained optimum already meets the target
                best = (t, c, path)
                break
            if deviate:
                hv, lv = vertices()
                bases = [path] + [p[4] for p in self.points[:-1]]
                if best is not None:
                    bases.append(best[2])
                found = g.deviations(T, bases)
                if found is not None:
                    t_d, c_d = g.totals(found[0])
                    if t_d <= T + 1e-6 and (best is None or c_d < best[1]):
                        best = (t_d, c_d, found[0])
            hv, lv = vertices()
            if best is not None:
                gap = gap_of(best)
                if gap <= gap_tol * self.scale(best[1]) and (
                        best[0] >= T - time_tol_s or lv is None or not deviate):
                    break
            if (hv is None or lv is None) and self.guess is not None and len(tried) == 1:
                # one side only: shift the coarse front by the grids' time offset at lam
                t_c = self.guess.time_at(lam)
                lam_c = float(self.guess.guess(T - (t - t_c))) if t_c is not None else 0.0
                lam = lam_c if lam_c not in tried and lam_c > 0 else lam * (
                    1.25 if hv is None else 0.8)
            elif hv is None:  # every pass too slow: a larger multiplier
                step = 1.25 if self.guess is not None and len(tried) < 4 else 4.0
                lam = lv[0] * step if lv[0] > 0 else self.lam_guess
            elif lv is None:  # every pass fast enough: a smaller one
                step = 1.25 if self.guess is not None and len(tried) < 4 else 4.0
                lam = hv[0] / step if hv[0] > 100.0 else 0.0
            elif lv[1] - hv[1] > 0.3 and hv[0] > 0 and lv[0] > 0:
                # a wide bracket: interpolate the time in log(lam) (regula falsi), or bisect
                # in log(lam) when the last two passes fell on the same side (stagnation)
                x = (T - hv[1]) / (lv[1] - hv[1])
                if len(self.points) - n0 >= 2 and (
                        (self.points[-1][1] <= T) == (self.points[-2][1] <= T)):
                    x = 0.5
                x = min(max(x, 0.05), 0.95)
                lam = math.exp(math.log(hv[0]) + x * (math.log(lv[0]) - math.log(hv[0])))
            else:
                lam = (hv[2] - lv[2]) / (lv[1] - hv[1])  # slope of the hull between them
        g.kept = None
        if best is None:  # max_passes without a path fast enough: the minimum-time pass
            if T < self.t_fast - 1e-6:
                self._too_fast(T)
            best = self.fast
        hv, lv = vertices()
        lam_used = ((hv[2] - lv[2]) / (lv[1] - hv[1]) if hv is not None and lv is not None
                    else (hv[0] if hv is not None else 0.0))
        gap = gap_of(best)
        if best is self.fast and math.isinf(gap):
            gap = 0.0  # only the fastest paths meet T; the min-time pass took the cheapest
        return best[2], dict(lagrange_multiplier=lam_used, duality_gap_bound_J=gap,
                             passes=self.passes - start,
                             min_time_s=self.fast[0] if self.fast is not None else None)


COSTING_TOL = 0.05
"""Largest share [%] of the traction supply energy by which a result's net energy may lie
below its path re-costed every 0.1 m (:meth:`DrivingResult.recost`) before
:func:`optimal_run` warns (issue 18's bound). The known case past it: a coast or brake
edge inside a clothoid, whose curve force the DP takes at its mean over pieces of up to
:data:`aalrt._driving_track.CLOTHOID_PIECE_M` (Ridge -> Market of
``data/lines/example_ttobench.json``: 0.68 % at 1 m / 0.05 m/s, 80 s)."""


class CostingWarning(UserWarning):
    """A driving result's net energy is below its own path re-costed finely."""


def _warn_costing(res) -> None:
    """Warn when ``res`` reports less energy than its path costs (:data:`COSTING_TOL`)."""
    rc = res.recost()["net_energy_J"]
    scale = max(abs(res.traction_energy_J), 1.0)
    gap = 100.0 * (rc - res.net_energy_J) / scale
    if gap > COSTING_TOL:
        warnings.warn(
            f"{res.segment.label}: the DP's net energy {res.net_energy_J / 1e6:.4f} MJ is "
            f"{gap:.3f} % of the traction energy below its path re-costed every 0.1 m "
            f"({rc / 1e6:.4f} MJ; bound {COSTING_TOL:g} %): use recost_net_MJ of summary() "
            f"for this run's energy", CostingWarning, stacklevel=3)


def _result(g, path, method, receptivity, opts):
    _, steps = g.evaluate(path)
    opts = dict(opts)
    opts["dp_time_s"], opts["dp_net_energy_J"] = g.totals(path)
    opts["merged_sections"] = int(np.count_nonzero(g.merged))
    return DrivingResult(g.segment, g.vehicle, method, steps, receptivity, opts)


def optimal_front(vehicle: Vehicle, segment: Segment, receptivity: float = 1.0,
                  penalties=None, n_points: int = 12, **options) -> pd.DataFrame:
    """Front of net energy against running time by a sweep of the time penalty.

    Parameters
    ----------
    penalties : sequence of float, optional
        Time penalties mu [J/s]; by default 0 and ``n_points - 1`` geometric values from
        1 kW to 2 MW (past which the flat-out driving is reached on the AALRT).

    Returns
    -------
    pandas.DataFrame
        mu [J/s], time_s, net_MJ, traction_MJ, regen_MJ, coasting_m, braking_m; sorted by time,
        points beaten by a faster one dropped.
    """
    r = _check_inputs(vehicle, segment, receptivity, options.get("ds", 1.0),
                      options.get("dv", 0.05), None, 0.0)
    if penalties is None:
        penalties = np.r_[0.0, np.geomspace(1e3, 2e6, n_points - 1)]
    for mu in penalties:
        if not (0 <= float(mu) < math.inf):
            raise ValueError(f"penalties must be finite and >= 0 [J/s], got {mu!r}")
    _check_search(options.get("max_span", 48))
    g = _graph(vehicle, segment, r, options.get("ds", 1.0), options.get("dv", 0.05),
               options.get("max_span", 48), options.get("regen_model"))
    rows = []
    for mu in penalties:
        path, _ = g.solve(float(mu))
        res = _result(g, path, "optimal", r, {"time_penalty": float(mu)})
        rows.append(dict(mu=float(mu), time_s=res.time_s, net_MJ=res.net_energy_J / 1e6,
                         traction_MJ=res.traction_energy_J / 1e6,
                         regen_MJ=res.regen_energy_J / 1e6, coasting_m=res.coasting_m,
                         braking_m=res.braking_m))
    df = pd.DataFrame(rows).sort_values(["time_s", "net_MJ"]).reset_index(drop=True)
    keep = df.net_MJ.cummin() == df.net_MJ
    return df[keep].drop_duplicates(subset=["time_s"]).reset_index(drop=True)


# -------------------------------------------------------------- flat-out
def flat_out(vehicle: Vehicle, segment: Segment, receptivity: float = 1.0,
             ds: float = 0.1, *, v_start: float = 0.0, v_end: float = 0.0) -> DrivingResult:
    """Flat-out driving off the grid: full traction, then full braking at the deceleration limit.

    The speed at each position is the lower of the full-traction curve from the start
    (tractive effort and ``accel_limit``, from ``v_start``; running, grade, curve and tunnel
    resistance at each step's midpoint), the full-braking curve back from
    the end (``decel_limit``, into ``v_end`` and ahead of every lower limit) and the speed
    limit, integrated in steps of ``ds`` in v^2 (v_b^2 = v_a^2 + 2 a(v_a) ds). The minimum
    running time. [s]

    ``v_start``, ``v_end``: speeds at the run's start and end [m/s] (0: standstill, the
    default), used as given (no grid). Refused (ValueError naming the value and the allowed
    range) outside [0, min(line speed, speed limit there)], and where the run cannot join
    them: ``v_end`` above what full traction from ``v_start`` reaches by the end, or
    ``v_start`` above what full braking at ``decel_limit`` can slow to ``v_end`` (and to the
    lower limits on the way).
    """
    r = _check_inputs(vehicle, segment, receptivity, ds, 0.05, None, None)
    _check_boundary(vehicle, segment, v_start, v_end)
    v_start, v_end = float(v_start), float(v_end)
    L = float(segment.length_m)
    N = max(int(math.ceil(L / ds)), 1)
    s = np.linspace(0.0, L, N + 1)
    mid = 0.5 * (s[:-1] + s[1:])
    grad, lim_mid, rad = _track(segment, mid)
    tf = np.asarray(grade_resistance(grad, vehicle) + _curve_force(rad, vehicle), dtype=float)
    tun = np.broadcast_to(np.asarray(segment.in_tunnel_at(mid), dtype=float), mid.shape)
    _, lim_node, _ = _track(segment, s)
    lim = np.minimum(lim_node, vehicle.line_speed)
    lim[:-1] = np.minimum(lim[:-1], lim_mid)
    m = vehicle.effective_mass_kg
    h = L / N
    fwd = np.zeros(N + 1)
    fwd[0] = v_start
    for i in range(N):
        v = fwd[i]
        # mean-speed forces of a step at full traction, one fixed-point correction
        a = vehicle.accel_limit
        for _ in range(2):
            vb = math.sqrt(max(v * v + 2 * a * h, 0.0))
            vm = 0.5 * (v + vb)
            f = float(tractive_effort(vm, grad[i], vehicle))
            a = min((f - float(_resistance(vm, vehicle, tun[i])) - tf[i]) / m,
                    vehicle.accel_limit)
        fwd[i + 1] = min(math.sqrt(max(v * v + 2 * a * h, 0.0)), lim[i + 1])
    bwd = np.empty(N + 1)  # braking at decel_limit into v_end and ahead of lower limits
    bwd[N] = v_end
    for i in range(N - 1, -1, -1):
        bwd[i] = min(lim[i], math.sqrt(bwd[i + 1] ** 2 + 2 * vehicle.decel_limit * h))
    tol = 1e-6
    if fwd[N] < v_end - tol:
        raise ValueError(f"v_end={v_end:g} m/s cannot be reached on run {segment.label}: full "
                         f"traction from v_start={v_start:g} m/s reaches {fwd[N]:.4g} m/s by "
                         f"its end ({L:g} m); v_end must lie in [0, {fwd[N]:.4g}] m/s here")
    if bwd[0] < v_start - tol:
        raise ValueError(f"v_start={v_start:g} m/s is too fast for run {segment.label}: "
                         f"braking at decel_limit={vehicle.decel_limit:g} m/s^2 into "
                         f"v_end={v_end:g} m/s (and the lower speed limits on the way) "
                         f"allows at most {bwd[0]:.4g} m/s at the start; v_start must lie in "
                         f"[0, {bwd[0]:.4g}] m/s here")
    v = np.minimum(np.minimum(fwd, bwd), lim)
    v[0], v[-1] = v_start, v_end
    e = edge_energy(vehicle, v[:-1], v[1:], np.full(N, h), grad, tf, r, tunnel_fraction=tun)
    steps = _steps_frame(vehicle, e, s[:-1], s[1:], v[:-1], v[1:], h, 0.05)
    return DrivingResult(segment, vehicle, "flat-out", steps, r,
                         dict(ds_m=h, v_start_m_s=v_start, v_end_m_s=v_end))


# ------------------------------------------------------- direct method (check)
def optimal_run_nlp(vehicle: Vehicle, segment: Segment, running_time_s: float,
                    receptivity: float = 1.0, n_intervals: int = 200, smoothing_W: float = 300.0,
                    initial: DrivingResult | None = None, ipopt_options: dict | None = None,
                    *, v_start: float | None = None, v_end: float | None = None) -> dict:
    """The same problem as a collocation NLP solved by CasADi + IPOPT: an independent check.

    Distance-based direct transcription on ``n_intervals`` equal intervals: node speeds v_n
    (``v_start`` and ``v_end`` at the ends, at most the line speed and speed limit, at least
    0.02 m/s inside), per interval a traction force
    F_t, an electric braking force F_e and a friction force F_f >= 0, constant over the
    interval, with M_ef (v_{n+1}^2 - v_n^2) / (2 h) = F_t - F_e - F_f - R_b(v_mean) - R_g and
    dt = 2 h / (v_n + v_{n+1}). Bounds, at each interval's mean speed as :func:`edge_energy`
    evaluates them: F_t <= min(adhesion, eta P / v_mean, ``traction_force_N``) (SNCF
    adhesion), acceleration <= ``accel_limit``, deceleration <= ``decel_limit``,
    F_f <= ``friction_force_N`` where the vehicle gives one (0: no friction brake),
    F_e <= the electric brake's limit (power, adhesion, fade-out under ``"physical"``,
    M_ef a_max). The regenerated power is that of :func:`aalrt.blending.regen_power` for the
    ``"physical"`` and ``"constant"`` models, the no-load loss's max(., 0) smoothed over
    ``smoothing_W``; the split between the electric and friction brakes is the NLP's choice
    (it never prefers friction where electric braking pays). Running time: sum(dt) = T.

    ``v_start``, ``v_end``: the boundary speeds [m/s]. By default those of ``initial``
    (a DP result: the speeds of its grid, ``options["v_start_m_s"]``/``["v_end_m_s"]``), else
    0 (standstill); a value that differs from ``initial``'s by more than 1e-6 m/s is
    refused, so that a check against the DP compares the same problem. Out of [0, min(line
    speed, speed limit there)]: ValueError naming the value and the range. The net energy
    is that of the run alone, as the DP's (the kinetic energy at the ends is not in it).

    Only constant-gradient runs without a track profile, the SNCF adhesion model and the
    ``"physical"``/``"constant"`` regeneration models; needs ``casadi``.

    Returns
    -------
    dict
        time_s, net_energy_J, traction_energy_J, regen_energy_J, solve_s, status, s, v,
        v_start_m_s, v_end_m_s, kinetic_change_J.
    """
    import time as _time

    import casadi as ca

    from .resistance import davis_coefficients

    if vehicle.regen_model not in ("physical", "constant"):
        raise ValueError(f"optimal_run_nlp supports regen_model 'physical' or 'constant', got "
                         f"{vehicle.regen_model!r}")
    if vehicle.adhesion_model != "sncf":
        raise ValueError(f"optimal_run_nlp supports adhesion_model 'sncf', got "
                         f"{vehicle.adhesion_model!r}")
    r = _check_inputs(vehicle, segment, receptivity, segment.length_m / n_intervals, 0.05,
                      running_time_s, None)
    prof = getattr(segment, "profile", None)
    if prof is not None:
        varying = [name for name, bad in (
            ("gradient", len(prof.gradient) > 1),
            ("speed limit", len(prof.speed_limit) > 1),
            ("curvature", bool(np.any(prof.curvature[:, 1:] != 0))),
            ("tunnels", bool(prof.tunnels.size))) if bad]
        if varying:
            raise ValueError(f"optimal_run_nlp takes runs of constant track only; run "
                             f"{segment.label} has a profile with {', '.join(varying)} "
                             f"(use optimal_run, which costs the track as it is)")
    ends = []
    for name, val, from_initial in (("v_start", v_start, getattr(initial, "v_start", None)),
                                    ("v_end", v_end, getattr(initial, "v_end", None))):
        if val is None:
            val = 0.0 if from_initial is None else from_initial
        elif from_initial is not None and not abs(float(val) - from_initial) <= 1e-6:
            raise ValueError(f"{name}={val!r} m/s differs from the initial guess's "
                             f"{from_initial:.6g} m/s; give the speed the DP used "
                             f"(initial.options['{name}_m_s']) or leave {name} unset")
        ends.append(val)
    _check_boundary(vehicle, segment, *ends)
    v_s, v_e = (float(x) for x in ends)
    L, n = float(segment.length_m), int(n_intervals)
    h = L / n
    m = vehicle.effective_mass_kg
    A, B, C = davis_coefficients(vehicle)
    grad = float(segment.gradient_deg)
    G = float(grade_resistance(grad, vehicle))
    lim = segment.speed_limit if getattr(segment, "speed_limit", None) is not None else np.inf
    v_top = min(vehicle.line_speed, lim)
    p_trac = (vehicle.max_power_W * vehicle.transfer_efficiency
              if vehicle.traction_power_W is None else vehicle.traction_power_W)
    p_reg = p_trac if vehicle.regen_power_W is None else vehicle.regen_power_W
    eta = vehicle.transfer_efficiency
    mg_cos = vehicle.mass_kg * vehicle.g * math.cos(math.radians(grad))

    opti = ca.Opti()
    v = opti.variable(n + 1)
    ft, fe, ff = opti.variable(n), opti.variable(n), opti.variable(n)
    va, vb = v[:-1], v[1:]
    vm = 0.5 * (va + vb)
    a = (vb**2 - va**2) / (2 * h)
    dt = 2 * h / (va + vb)
    opti.subject_to(v[0] == v_s)
    opti.subject_to(v[n] == v_e)
    opti.subject_to(opti.bounded(0.02, v[1:n], v_top))
    r_run = A + B * vm + C * 0.5 * (va**2 + vb**2)  # the C term's exact distance mean
    opti.subject_to(m * a == ft - fe - ff - r_run - G)
    opti.subject_to(ft >= 0)
    opti.subject_to(fe >= 0)
    opti.subject_to(ff >= 0)
    kmh = 3.6 * vm
    f_adh = 0.24 * (8 + 0.1 * kmh) / (8 + 0.2 * kmh) * mg_cos
    opti.subject_to(ft <= f_adh)
    if vehicle.traction_force_N is not None:
        opti.subject_to(ft <= vehicle.traction_force_N)
    if vehicle.friction_force_N is not None:
        opti.subject_to(ff <= vehicle.friction_force_N)
    opti.subject_to(ft * vm <= p_trac)  # the limits at the mean speed, as edge_energy
    opti.subject_to(a <= vehicle.accel_limit)
    opti.subject_to(-a <= vehicle.decel_limit)
    opti.subject_to(fe <= m * vehicle.decel_limit)
    if vehicle.regen_force_N is not None:
        opti.subject_to(fe <= vehicle.regen_force_N)
    if vehicle.regen_model == "physical":
        full, zero = vehicle.regen_fade_speeds
        fade = ca.fmin(ca.fmax((vm - zero) / max(full - zero, 1e-9), 0), 1)
        opti.subject_to(fe <= fade * f_adh)
        opti.subject_to(fe * vm <= fade * p_reg)
        x = vehicle.regen_chain_efficiency * fe * vm - vehicle.regen_noload_loss_W
        p_el = 0.5 * (x + ca.sqrt(x**2 + smoothing_W**2))
    else:
        opti.subject_to(fe <= f_adh)
        opti.subject_to(fe * vm <= p_reg)
        p_el = vehicle.regen_constant * fe * vm
    p_aux = vehicle.aux_power_W
    aux = 0.5 * (p_el + p_aux - ca.sqrt((p_el - p_aux)**2 + smoothing_W**2))  # smooth min
    used = aux + r * (p_el - aux)
    supply = ca.sum1(ft) * h / eta
    opti.subject_to(ca.sum1(dt) == float(running_time_s))
    opti.minimize((supply - ca.sum1(used * dt)) / 1e6)

    s_nodes = np.linspace(0.0, L, n + 1)
    if initial is not None:
        v0 = np.interp(s_nodes, initial.profile.s.to_numpy(), initial.profile.v.to_numpy())
    else:
        v_c = min(1.25 * L / float(running_time_s), v_top)
        v0 = np.minimum.reduce([np.full(n + 1, max(v_c, v_s, v_e)),
                                np.sqrt(v_s**2 + 2 * 0.6 * s_nodes),
                                np.sqrt(v_e**2 + 2 * 0.6 * (L - s_nodes))])
    v0 = np.clip(v0, 0.05, v_top)
    v0[0], v0[-1] = v_s, v_e
    opti.set_initial(v, v0)
    a0 = (v0[1:]**2 - v0[:-1]**2) / (2 * h)
    vm0 = 0.5 * (v0[1:] + v0[:-1])
    f0 = m * a0 + A + B * vm0 + C * vm0**2 + G
    opti.set_initial(ft, np.maximum(f0, 0))
    opti.set_initial(fe, np.maximum(-f0, 0))
    opti.set_initial(ff, 0.0)
    options = {"ipopt.print_level": 0, "print_time": 0, "ipopt.sb": "yes",
               "ipopt.max_iter": 3000, "ipopt.tol": 1e-9}
    options.update(ipopt_options or {})
    opti.solver("ipopt", options)
    t0 = _time.perf_counter()
    sol = opti.solve()
    solve_s = _time.perf_counter() - t0
    vv = np.asarray(sol.value(v)).ravel()
    fts, fes = np.asarray(sol.value(ft)).ravel(), np.asarray(sol.value(fe)).ravel()
    vms = 0.5 * (vv[1:] + vv[:-1])
    dts = 2 * h / (vv[1:] + vv[:-1])
    # the energies evaluated exactly (no smoothing) from the NLP's forces
    p = regen_power(fes, fes, vms, 0.0, vehicle)
    aux_e, _, used_line = split_regen(p, vehicle, r)
    traction = float(np.sum(fts) * h / eta)
    used_e = float(np.sum((aux_e + used_line) * dts))
    return dict(time_s=float(np.sum(dts)), net_energy_J=traction - used_e,
                traction_energy_J=traction, regen_energy_J=float(np.sum(p * dts)),
                objective_J=float(sol.value(opti.f)) * 1e6, solve_s=solve_s,
                status=sol.stats()["return_status"], s=s_nodes, v=vv, v_start_m_s=v_s,
                v_end_m_s=v_e, kinetic_change_J=0.5 * m * (v_e**2 - v_s**2))




# ------------------------------------------------------------- comparisons
def compare_run(vehicle: Vehicle, segment: Segment, factors=(1.0, 1.03, 1.05, 1.10),
                receptivity: float = 1.0, **grid) -> list[dict]:
    """The issue's three drivings of one run, as table rows.

    1. ``"cbr"``: thesis-style flat-out acceleration, cruise, CBR
       (:func:`aalrt.run.simulate_run` with ``braking="cbr"``);
    2. ``"dp-braking"``: :func:`aalrt.run.simulate_run` with the exact optimal braking;
    3. ``"optimal x f"``: :func:`optimal_runs` at f x the running time of 1 for each factor
       (at least the grid's minimum running time).

    Rows hold run, direction, gradient_deg, strategy, time_s, traction_MJ, regen_MJ, net_MJ,
    coasting_m, braking_m (and the optimum's duality-gap bound). Net energies of 1 and 2
    count all regenerated energy (receptivity 1); the optimum uses ``receptivity``.
    """
    from .run import simulate_run

    rows = []
    base = simulate_run(vehicle, segment, "cbr")
    for name, res in (("cbr", base), ("dp-braking", simulate_run(vehicle, segment, "dp"))):
        rows.append(dict(run=segment.label, direction=segment.direction,
                         gradient_deg=segment.gradient_deg, strategy=name, time_s=res.time_s,
                         traction_MJ=res.traction_energy_J / 1e6,
                         regen_MJ=res.regen_energy_J / 1e6, net_MJ=res.net_energy_J / 1e6,
                         coasting_m=0.0, braking_m=res.braking.distance_m, gap_kJ=0.0))
    targets = [f * base.time_s for f in factors]
    for f, res in zip(factors, optimal_runs(vehicle, segment, targets, receptivity,
                                            at_least_minimum=True, **grid), strict=True):
        rows.append(dict(run=segment.label, direction=segment.direction,
                         gradient_deg=segment.gradient_deg, strategy=f"optimal x{f:g}",
                         time_s=res.time_s, traction_MJ=res.traction_energy_J / 1e6,
                         regen_MJ=res.regen_energy_J / 1e6, net_MJ=res.net_energy_J / 1e6,
                         coasting_m=res.coasting_m, braking_m=res.braking_m,
                         gap_kJ=res.options["duality_gap_bound_J"] / 1e3))
    return rows


def _compare_job(args):
    vehicle, seg, factors, grid = args
    return compare_run(vehicle, seg, factors, **grid)


def line_comparison(vehicle: Vehicle | None = None, line=None, factors=(1.0, 1.03, 1.05, 1.10),
                    include_open_end: bool = False, processes: int = 1,
                    **grid) -> pd.DataFrame:
    """:func:`compare_run` for every run of the line in both directions (one table).

    ``processes`` > 1 spreads the runs over a process pool (same results, in run order).
    """
    from .line import Line

    vehicle = vehicle or Vehicle.aalrt()
    line = line or Line.aalrt()
    jobs = [(vehicle, seg, tuple(factors), grid) for seg in line.runs()
            if include_open_end or not seg.is_open_end]
    if processes > 1:
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor

        # spawned, not forked: a forked worker shares the Jupyter kernel's sockets, and the
        # kernel can lose its messages when the workers exit (the notebook then hangs)
        with ProcessPoolExecutor(max_workers=processes,
                                 mp_context=multiprocessing.get_context("spawn")) as pool:
            parts = list(pool.map(_compare_job, jobs))
    else:
        parts = [_compare_job(j) for j in jobs]
    return pd.DataFrame([row for part in parts for row in part])


def trip_totals(table: pd.DataFrame) -> pd.DataFrame:
    """Whole end-to-end trips per direction and strategy from :func:`line_comparison`, with
    ``extra_time_s`` and ``net_saving_MJ`` against ``"cbr"`` (the input of
    :func:`aalrt.tradeoff.annual_estimate`; summed by :func:`aalrt.tradeoff.sum_trips`).
    :func:`compare_run`'s runs are all from standstill to standstill (its CBR baseline has no
    boundary speeds), so the trips' kinetic energy is zero at both ends; a table of
    :meth:`DrivingResult.summary` rows of runs entered or left at speed carries
    ``kinetic_change_MJ``, which :func:`aalrt.tradeoff.sum_trips` sums too."""
    from .tradeoff import sum_trips

    return sum_trips(table.rename(columns={"strategy": "braking"}), "cbr")


__all__ = ["COSTING_TOL", "CostingWarning", "REGIMES", "DrivingResult", "compare_run", "edge_energy", "flat_out",
           "line_comparison", "minimum_running_time", "optimal_front", "optimal_run",
           "optimal_run_nlp", "optimal_runs", "trip_totals"]
