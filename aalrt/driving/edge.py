"""The physics of one edge of the optimal-driving graph: the wheel energy, regeneration and time of
a speed change over a stretch of constant track, in sub-steps (:func:`edge_energy`).
"""

from __future__ import annotations

import math

import numpy as np

from ..io.vehicle import Vehicle
from ..physics.blending import electric_brake_limit, regen_power, split_regen
from ..physics.resistance import (
    curve_resistance,
    running_resistance,
    tunnel_resistance,
)
from ..physics.traction import tractive_effort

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
    """Curve resistance [N] at radii ``radius``
    (:func:`aalrt.physics.resistance.curve_resistance`)."""
    return np.asarray(curve_resistance(np.asarray(radius, dtype=float), vehicle), dtype=float)


# ------------------------------------------------------------------- one edge
N_SUB = 4
"""Sub-steps over which an edge's constant-acceleration motion is integrated (forces, limits
and power at each sub-step's mean speed): with edges of up to tens of metres, limits checked
at the edge's mean speed alone would let the train exceed its power limits at the edge's
fast end (by 15 % over a 20 m braking edge from 19 m/s)."""


def sign_split(force, spread):
    """A step's wheel force split into its traction and braking parts where it changes sign
    inside the step.

    Along a constant-acceleration step the wheel force F = M_ef a + R(v) + F_track varies
    only through the running resistance R(v) (v^2 linear in s, so its C v^2 term is linear
    in s, and B v nearly so), by ``spread`` = |R(v_b) - R(v_a)| from end to end. Taken
    affine in s with its distance mean ``force`` (F_m), it runs from F_lo = F_m - spread/2
    to F_hi = F_m + spread/2. Where F_lo < 0 < F_hi the step pulls over the share
    F_hi / spread of its length and brakes over the rest, -F_lo / spread: costed at the mean
    force alone, the two would cancel and the traction energy be undercounted by up to
    spread d / 8 (a 48.5 km intercity run's coasting edges, whose 0.05 m/s sub-steps of
    ~23 m each cross F = 0 once: 0.67 kJ below the path re-costed every 0.1 m, issue 18).
    Elsewhere the step is as before, bit for bit.

    Parameters
    ----------
    force : numeric
        Distance-mean wheel force F_m (+ traction). [N]
    spread : numeric
        |F(v_b) - F(v_a)|, the force's change along the step. [N]

    Returns
    -------
    tuple of numpy.ndarray
        (distance-mean traction force over the step, F_hi^2 / (2 spread) where it crosses,
        else max(F_m, 0) [N]; mean braking force over its braking part, -F_lo / 2 where it
        crosses, else max(-F_m, 0) [N]; the braking part's share of the step, -F_lo /
        spread where it crosses, else 1 [-]).
    """
    force = np.asarray(force, dtype=float)
    spread = np.asarray(spread, dtype=float)
    hi, lo = force + 0.5 * spread, force - 0.5 * spread
    cross = (lo < 0) & (hi > 0)
    trac, brake = np.maximum(force, 0.0), np.maximum(-force, 0.0)
    if not np.any(cross):
        return trac, brake, np.ones(np.shape(force))
    sp = np.where(cross, spread, 1.0)
    return (np.where(cross, hi * hi / (2 * sp), trac), np.where(cross, -0.5 * lo, brake),
            np.where(cross, -lo / sp, 1.0))


def limit_split(brake, f_lim, change):
    """The electric brake's force over a step where the braking force crosses the electric
    brake's limit inside it.

    The electric brake takes min(F_b, F_e,max) and friction the rest. Along a step the excess
    F_b - F_e,max changes by ``change`` (the braking force through the running resistance,
    the limit through its speed dependence: power, adhesion). Taken affine in s with its mean
    (F_b - F_e,max at the step's mean, E_m), it runs from E_m - |change|/2 to E_m + |change|/2;
    where that straddles 0 the friction brake works only over the part above it, on average
    E_hi^2 / (2 |change|), and the electric brake takes the rest (at least 0; only where the
    step brakes at its mean). Costed at the mean alone,
    min(F_b, F_e,max) is the larger (min is concave): on the 48 per mille descent at
    receptivity 1 (0.25 m grid) such steps, braking at the limit while gaining speed,
    reported 0.27 kJ more regenerated than their path gives re-costed every 0.1 m (issue 18).
    Elsewhere min(F_b, F_e,max), bit for bit.

    Parameters
    ----------
    brake : numeric
        Braking force F_b at the step's mean (>= 0). [N]
    f_lim : numeric
        The electric brake's limit at the step's mean. [N]
    change : numeric
        The excess's change along the step (either sign). [N]

    Returns
    -------
    numpy.ndarray
        The electric brake's distance-mean force over the step. [N]
    """
    brake = np.asarray(brake, dtype=float)
    f_e = np.minimum(brake, f_lim)
    spread = np.abs(np.asarray(change, dtype=float))
    excess = brake - f_lim
    hi, lo = excess + 0.5 * spread, excess - 0.5 * spread
    cross = (lo < 0) & (hi > 0) & (brake > 0)
    if not np.any(cross):
        return f_e
    sp = np.where(cross, spread, 1.0)
    # at least 0: where the limit is near 0 (the electric brake's fade-out) the affine
    # excess would take it below
    return np.where(cross, np.maximum(brake - hi * hi / (2 * sp), 0.0), f_e)


def _uniform_step(vehicle, v_a, v_b, d, gradient_deg, track_force_N, receptivity,
                  tunnel_fraction=0.0, check=True, lookups=None, changes=None):
    """One constant-acceleration step, its limits at the mean speed and its running
    resistance at its distance mean (see :func:`edge_energy`), the traction and braking parts
    costed apart where the wheel force changes sign inside it (:func:`sign_split`) and the
    electric and friction brakes where the braking force crosses the electric brake's limit
    (:func:`limit_split`).

    ``lookups``: (running + tunnel resistance [N], tractive effort [N], electric-brake limit
    capped at M_ef decel_limit [N]) at the steps' mean speeds, precomputed (the costing
    lattice, :class:`_Lattice`); None: evaluated here. ``changes``: the running resistance's
    and the electric-brake limit's changes along each step, (R(v_b) - R(v_a), F_e,max(v_b) -
    F_e,max(v_a)) [N] (or both the other way); None: evaluated here without ``lookups``, none
    (the forces taken constant along the step) with them."""
    m = vehicle.effective_mass_kg
    vsum = v_a + v_b
    vm = 0.5 * vsum
    empty = np.asarray(d) <= 0  # a zero-length sub-step (the low-speed split): no effect
    wang_rakha = vehicle.regen_model == "wang_rakha"
    with np.errstate(divide="ignore", invalid="ignore"):
        dt = np.where(vsum > 0, 2 * d / np.where(vsum > 0, vsum, 1.0), np.inf)
        dt = np.where(empty, 0.0, dt)
        a = np.where(empty, 0.0, (v_b**2 - v_a**2) / (2 * np.where(empty, 1.0, d)))
    if lookups is None:
        # the running resistance at its distance mean, the mean of its ends (v^2 linear in
        # s: exact for its C v^2 term, B v as at the mean speed)
        r_ends = (_resistance(v_a, vehicle, tunnel_fraction),
                  _resistance(v_b, vehicle, tunnel_fraction))
        r_b = 0.5 * (r_ends[0] + r_ends[1])
        f_t = tractive_effort(vm, gradient_deg, vehicle)
        if not wang_rakha:
            f_lim = _brake_limit(vm, gradient_deg, vehicle)
        if changes is None:
            changes = (r_ends[1] - r_ends[0], 0.0 if wang_rakha else (
                _brake_limit(v_b, gradient_deg, vehicle)
                - _brake_limit(v_a, gradient_deg, vehicle)))
    else:
        r_b, f_t, f_lim = lookups
    force = m * a + r_b + track_force_N
    trac = np.maximum(force, 0.0)
    brake = np.maximum(-force, 0.0)
    ok = np.isfinite(dt)
    ok &= (trac <= f_t * (1 + _TOL) + _TOL) & ~((force > 0) & (a > vehicle.accel_limit + _TOL))
    ok &= -a <= vehicle.decel_limit + _TOL
    f_e = brake if wang_rakha else np.minimum(brake, f_lim)
    f_f = brake - f_e
    if vehicle.friction_force_N is not None:
        ok &= f_f <= vehicle.friction_force_N * (1 + _TOL)
    if not check:  # re-costing a given motion: every step counts, feasible or not
        ok = np.isfinite(dt)
    # feasibility at the mean forces (above); the energies with the force's sign change
    # inside the step (the braking part: its mean force over its share of the step) and the
    # braking force's crossing of the electric brake's limit
    share = 1.0
    if changes is not None:
        d_r = np.where(empty, 0.0, changes[0])
        trac, brake, share = sign_split(force, np.abs(d_r))
        if not wang_rakha:
            # the excess F_b - F_e,max changes by -(dR + dF_e,max) along the step
            f_e = limit_split(brake, f_lim, np.where(empty, 0.0, d_r + changes[1]))
        else:
            f_e = brake
        f_f = brake - f_e
    p_el = regen_power(f_e, brake, vm, np.maximum(-a, 0.0), vehicle)
    dtt = np.where(ok, dt * share, 0.0)
    aux, line, used_line = split_regen(np.where(ok, p_el, 0.0), vehicle, receptivity)
    return dict(ok=ok, dt=dt, force=force, electric_force=f_e * share,
                friction_force=f_f * share, traction_work=trac * d, running_work=r_b * d,
                track_work=np.asarray(track_force_N) * d + 0 * d,
                electric_work=f_e * share * d, friction_work=f_f * share * d,
                regen=np.where(ok, p_el, 0.0) * dtt, aux_served=aux * dtt,
                to_line=line * dtt, used=(aux + used_line) * dtt)


def _brake_limit(v, gradient_deg, vehicle):
    """The electric brake's limit capped at M_ef decel_limit at speeds v. [N]"""
    return np.minimum(electric_brake_limit(v, gradient_deg, vehicle),
                      vehicle.effective_mass_kg * vehicle.decel_limit)


def _resistance(vm, vehicle, tunnel):
    """Running resistance plus the tunnel's extra at speeds vm (tunnel: 0..1). [N]"""
    r = running_resistance(vm, vehicle)
    if vehicle.tunnel_factor != 1.0 and np.any(tunnel):
        r = r + tunnel_resistance(vm, vehicle) * np.asarray(tunnel, dtype=float)
    return r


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
    sub-steps with the limits (tractive effort, electric brake) and the power at each
    sub-step's mean speed and the running resistance at its distance mean (the mean of its
    values at the sub-step's ends: exact for the C v^2 term, v^2 being linear in s); where
    the wheel force changes sign inside a sub-step its traction and braking parts are costed
    apart (:func:`sign_split`); a sub-step of speeds (u, w) over d/n lasts 2 (d/n) / (u + w).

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
        (:func:`aalrt.physics.resistance.tunnel_resistance` at each sub-step's mean speed). [-]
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
