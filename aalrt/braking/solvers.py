"""Solvers for :class:`~aalrt.braking.BrakingProblem`, behind one entry point :func:`solve`.

* ``"cbr"``  constant braking rate, the thesis's baseline (instant onset);
* ``"cbr-ramp"`` the same rate reached within the jerk limit (the baseline a referee accepts);
* ``"dp"``   the exact optimum of the discretised problem by dynamic programming;
* ``"abc"``, ``"iabc"``  the bee colonies of :mod:`aalrt.braking.bees` (sequential or joint).

The closed-form optimum behind the DP's high-speed behaviour
------------------------------------------------------------
Where the electric brake is power-limited, F_eb = F_max (force-balance, when
M a - R >= F_max) or F_max - R (thesis), a constant c for the step. The step's energy is

    E(a) = exp(-alpha/a) * c * dv2 / (2 a),
    dE/da = c dv2/2 * exp(-alpha/a) * (alpha - a) / a^3,

which vanishes only at a = alpha and changes sign from + to -: the optimum deceleration
is a = alpha = 0.65 m/s^2, whatever the speed. Below the speed where M alpha falls under
F_max + R the force limit binds instead and E grows with a, so the optimum moves to the
deceleration at which the electric brake just saturates, or to a_max.
"""

from __future__ import annotations

import numpy as np

from .._validation import check_int, check_nonnegative
from .problem import BrakingProblem, BrakingResult, InfeasibleBrakingError

#: Most solves of the braking-zone fixed point (:func:`solve` on a profiled run). [-]
ZONE_MAX_ITER = 20
#: The fixed point has converged when no speed step's equivalent gradient differs from
#: the one at the solution's own position by more than this. [degree]
ZONE_TOL_DEG = 1e-3
#: ... and no step's tunnel share by more than this. [-]
ZONE_TOL_TUNNEL = 1e-3
#: For the bee colonies, also when the energy of the solution on the track it was solved on
#: and on the track where it brakes agree to this relative tolerance. [-]
ZONE_RTOL = 1e-6
_ZONE_DAMP_AFTER = 6  # from this solve on, a gap not halved in two solves is damped


class ZoneConvergenceWarning(UserWarning):
    """The braking-zone fixed point stopped at its iteration cap before the track agreed."""


def solve(problem: BrakingProblem, method: str = "dp", *, zone_max_iter: int = ZONE_MAX_ITER,
          zone_tol_deg: float = ZONE_TOL_DEG, **options) -> BrakingResult:
    """Solve a braking problem.

    Parameters
    ----------
    problem : BrakingProblem
    method : {"cbr", "cbr-ramp", "dp", "abc", "iabc"}
        ``"cbr-ramp"`` is CBR with a jerk-limited onset (:func:`solve_cbr` with ``ramp=True``).
    zone_max_iter : int
        Most solves of the braking-zone fixed point (below), >= 1. [-]
    zone_tol_deg : float
        Its tolerance on each step's equivalent gradient. [degree]
    **options
        Passed to the method: :func:`solve_cbr`, :func:`solve_dp`,
        :func:`aalrt.braking.bees.solve_bees`.

    Returns
    -------
    BrakingResult
        ``options["zone"]`` holds the fixed point's diagnostics on a profiled run.

    Warns
    -----
    ZoneConvergenceWarning
        When the fixed point stops at ``zone_max_iter`` with the track still moving.

    Notes
    -----
    **The braking zone.** A problem :meth:`BrakingProblem.from_segment` sets up on a run
    with a track profile (without a given ``zone_m``) starts from the track of the
    full-rate braking distance, but the solver's optimum may brake over a longer (or
    shorter) stretch, where the track differs. ``solve`` therefore iterates: the track of
    every speed step is re-taken where that step of the solution lies
    (:meth:`BrakingProblem.on_track`) and the problem solved again, until no step's
    equivalent gradient moves by more than ``zone_tol_deg`` and no tunnel share by more
    than :data:`ZONE_TOL_TUNNEL`. From the sixth solve on, where the gap has not halved in
    two solves, the next track is taken half-way between the last two (against two-cycles).
    The result returned is always the last profile costed on the track *at its own
    positions* (:meth:`BrakingProblem.on_track`), so its energy,
    ledger and ``problem.zone`` are those of the braking it describes; if the track has not
    settled within ``zone_max_iter`` solves a :class:`ZoneConvergenceWarning` says by how
    much, and the profile may then not be the optimum for that track. Every method goes
    through the same iteration. The bee colonies leave the slowest steps, where the
    electric brake regenerates nothing, anywhere within their bounds, so their positions
    never settle; for ``"abc"`` and ``"iabc"`` the iteration also ends when the energy of
    the solution on the track it was solved on and on the track where it brakes agree to
    :data:`ZONE_RTOL`. A problem without a track profile (every Table A.1 run) is solved
    once, as before; so is one whose ``zone_m`` was given.
    """
    from .bees import solve_bees

    if not isinstance(problem, BrakingProblem):
        raise TypeError(f"problem must be an aalrt.BrakingProblem (e.g. "
                        f"BrakingProblem.from_segment(vehicle, segment)), got "
                        f"{type(problem).__name__} {problem!r:.60}")

    methods = {"cbr": solve_cbr, "cbr-ramp": lambda p, **kw: solve_cbr(p, ramp=True, **kw),
               "dp": solve_dp,
               "abc": lambda p, **kw: solve_bees(p, algorithm="abc", **kw),
               "iabc": lambda p, **kw: solve_bees(p, algorithm="iabc", **kw)}
    if method not in methods:
        raise ValueError(f"method must be one of {sorted(methods)}, got {method!r}")
    if not getattr(problem, "zone_from_solution", False):
        return methods[method](problem, **options)
    zone_max_iter = check_int("zone_max_iter", zone_max_iter, minimum=1)
    zone_tol_deg = float(check_nonnegative("zone_tol_deg", zone_tol_deg, allow_zero=False))
    if options.get("seeds") is not None and method in ("abc", "iabc"):
        from .._validation import check_seeds
        from .bees import SeedStudy

        seeds = check_seeds(options.pop("seeds"))
        return SeedStudy([_solve_zone(problem, methods[method], dict(options, seed=s),
                                      zone_max_iter, zone_tol_deg, True) for s in seeds], seeds)
    return _solve_zone(problem, methods[method], options, zone_max_iter, zone_tol_deg,
                       method in ("abc", "iabc"))


def _track_gap(problem: BrakingProblem, track: dict) -> float:
    """Largest per-step mismatch between a problem's track and ``track`` (:func:`step_track`):
    the equivalent gradient's, or the tunnel share's counted as ZONE_TOL_DEG /
    ZONE_TOL_TUNNEL degrees per unit. [degree]"""
    g = np.abs(problem.step_gradient_deg - track["gradient_deg"])
    t = np.abs(problem.step_tunnel_fraction - track["tunnel_fraction"])
    return float(max(g.max(), t.max() * ZONE_TOL_DEG / ZONE_TOL_TUNNEL))


def _solve_zone(problem, run, options, max_iter, tol_deg, by_energy=False):
    """The braking-zone fixed point of :func:`solve` (its Notes); ``by_energy``: the energy
    agreement also ends it (the bee colonies)."""
    import warnings

    seg = problem.segment
    p, used, gaps, de, owns = problem, None, [], [], []
    for it in range(1, max_iter + 1):
        result = run(p, **options)
        ds = result.profile["ds"].to_numpy()
        own = BrakingResult(problem.on_track(ds), result.decel, result.method, result.options,
                            history=result.history)  # the profile where it brakes
        owns.append(own)
        gaps.append(_track_gap(p, own.problem.track))
        de.append(abs(own.energy_J - result.energy_J) / max(own.energy_J, 1.0))
        if gaps[-1] <= tol_deg or (by_energy and de[-1] <= ZONE_RTOL):
            break
        stalled = (it >= _ZONE_DAMP_AFTER and gaps[-1] > 0.5 * gaps[-3])
        nxt = 0.5 * (ds + used) if stalled else ds
        if it < max_iter:
            p, used = (problem.on_track(nxt) if stalled else own.problem), nxt
    converged = gaps[-1] <= tol_deg or (by_energy and de[-1] <= ZONE_RTOL)
    note = ""
    if not converged and not own.feasible:
        # the last profile breaks a bound on the track where it brakes (typically a decel
        # below the coasting bound there: it would need traction, i.e. negative friction
        # work): return the best iterate that is drivable where it brakes, if any
        ok = [o for o in owns if o.feasible]
        if ok:
            pick = max(ok, key=lambda o: o.energy_J)
            note = (f"; the last profile is not drivable where it brakes "
                    f"({own.violations[0]}), so the best drivable iterate (solve "
                    f"{owns.index(pick) + 1} of {len(owns)}) is returned")
            own = pick
        else:
            note = (f"; no iterate is drivable where it brakes ({own.violations[0]}): "
                    f"the result is marked infeasible (result.feasible is False)")
    own.options = dict(own.options)
    own.options["zone"] = {"iterations": len(gaps), "converged": converged,
                           "track_gap_deg": gaps, "energy_gap_rel": de,
                           "returned_solve": next(i for i, o in enumerate(owns) if o is own) + 1}
    if not converged:
        warnings.warn(
            f"{seg.label}: the braking zone did not settle within zone_max_iter={max_iter} "
            f"solves ({result.method}): the track under a speed step still moves by "
            f"{gaps[-1]:.3g} deg (zone_tol_deg={tol_deg:g}) and the energy the solver saw "
            f"differs by {100 * de[-1]:.3g} % from the energy where it brakes; the "
            f"{own.energy_J / 1e6:.4f} MJ returned are those of its profile costed on the "
            f"track where it brakes ({own.distance_m:.1f} m), but that profile may not be the "
            f"optimum there{note}", ZoneConvergenceWarning, stacklevel=3)
    return own


SERVICE_DECEL = 0.7
"""A service braking rate below the 1.0 m/s^2 limit, for the second CBR baseline. [m/s^2]

Assumed (not in the thesis): light-rail and metro timetables are usually run with service
braking of about 0.6-0.8 m/s^2, keeping the normal limit in reserve."""


def solve_cbr(problem: BrakingProblem, decel: float | None = None,
              ramp: bool = False) -> BrakingResult:
    """Constant braking rate: a_k = ``decel`` (a_max by default) in every step.

    The thesis's CBR (``ramp=False``) starts at full deceleration, so with the jerk limit on it
    breaks the limit at brake onset (about 4 m/s^3 from coasting on level track); the result
    lists that in ``violations`` rather than hiding it. ``ramp=True`` is the baseline a referee
    accepts: the deceleration rises from ``problem.a0`` as fast as the jerk limit allows,
    a_k = min(decel, upper jerk bound after a_{k-1}) (:meth:`BrakingProblem.jerk_bounds`),
    and stays at ``decel`` once reached; its method is reported as ``"cbr-ramp"``.

    Parameters
    ----------
    problem : BrakingProblem
    decel : float, optional
        Braking rate; the problem's deceleration limit by default (:data:`SERVICE_DECEL` is a
        service rate). [m/s^2]
    ramp : bool
        Ramp the onset within the jerk limit (ignored when the problem has no jerk limit).

    Raises
    ------
    InfeasibleBrakingError
        If ``decel`` is above the limit or below a step's coasting bound.
    """
    a = problem.decel_limit if decel is None else float(decel)
    if not np.isfinite(a) or a <= 0:
        raise ValueError(f"decel must be a finite deceleration > 0 [m/s^2], got {decel!r}")
    if a > problem.decel_limit * (1 + 1e-12):
        raise InfeasibleBrakingError(f"decel={a:g} m/s^2 exceeds the deceleration limit "
                                     f"{problem.decel_limit:g} m/s^2")
    low = np.flatnonzero(problem.a_lower > a * (1 + 1e-12))
    if low.size:
        k = int(low[0])
        raise InfeasibleBrakingError(
            f"decel={a:g} m/s^2 is below step {k + 1}'s coasting bound "
            f"{problem.a_lower[k]:.4f} m/s^2 ({problem.v_start[k]:.3f} -> "
            f"{problem.v_end[k]:.3f} m/s): the train cannot brake that gently")
    profile = np.full(problem.n_steps, a)
    if ramp and problem.jerk_limit is not None:
        prev = problem.a0
        for k in range(problem.n_steps):
            lo, hi = problem.jerk_bounds(k, prev)
            profile[k] = max(min(a, hi), problem.a_lower[k])
            if profile[k] >= a:
                break
            prev = profile[k]
    method = "cbr-ramp" if ramp else "cbr"
    return BrakingResult(problem, profile, method, {"decel": a, "ramp": bool(ramp)})


# ------------------------------------------------------------------------ DP
def _sparse_table(values):
    """Range-maximum sparse table: list of (max, argmax) arrays for windows of 2**p."""
    vals, idx = [values], [np.arange(values.size)]
    width = 1
    while 2 * width <= values.size:
        v, i = vals[-1], idx[-1]
        left, right = v[:-width], v[width:]
        take_right = right >= left  # ties: the higher level (harder braking), see _dp_pass
        vals.append(np.where(take_right, right, left))
        idx.append(np.where(take_right, i[width:], i[:-width]))
        width *= 2
    return vals, idx


def _range_argmax(table, lo, hi):
    """Max and argmax of values[lo..hi] (inclusive) for arrays of bounds; -inf if empty."""
    vals, idx = table
    n = hi - lo + 1
    ok = n > 0
    p = np.zeros_like(n)
    p[ok] = np.floor(np.log2(n[ok])).astype(int)
    best = np.full(lo.shape, -np.inf)
    arg = np.zeros(lo.shape, dtype=int)
    for q in np.unique(p[ok]):
        m = ok & (p == q)
        a_lo, a_hi = lo[m], hi[m] - (1 << q) + 1
        v1, v2 = vals[q][a_lo], vals[q][a_hi]
        right = v2 >= v1
        best[m] = np.where(right, v2, v1)
        arg[m] = np.where(right, idx[q][a_hi], idx[q][a_lo])
    return best, arg


_REFINE_SHRINK = 8  # band contraction when the profile stays inside it
_REFINE_FLOOR = 1e-6  # refinement stops at band half-widths below this x a_max
_DENSE_LEVELS = 64  # grids up to this many levels per step use dense transitions


def _dp_pass(problem, grid, gain, lam):
    """One DP pass maximising sum(gain - lam*ds); returns (decel profile, objective).

    Ties are broken towards the higher deceleration level (the shorter braking): where the
    objective cannot tell levels apart -- below the electric brake's fade-out speed every
    deceleration regenerates nothing under the physical model -- the DP brakes rather than
    creep to a stop at ``min_decel``.
    """
    n, n_levels = grid.shape
    ds = problem.dv2[:, None] / (2 * grid)
    value = gain - lam * ds if lam else gain
    if problem.jerk_limit is None:
        j = n_levels - 1 - np.argmax(value[:, ::-1], axis=1)  # last maximum: ties brake harder
        return grid[np.arange(n), j], float(value[np.arange(n), j].sum())
    c = problem.jerk_limit * problem.dv[:, None] / grid  # allowed |a_k - a_{k-1}| per level
    tol = 1e-12 * problem.decel_limit
    total = np.where(np.abs(grid[0] - problem.a0) <= c[0] + tol, value[0], -np.inf)
    back = np.zeros(grid.shape, dtype=int)
    if n_levels <= _DENSE_LEVELS and n > 1:
        # small grids (the refinement bands): every pair of levels at once, one masked
        # maximum per step; columns reversed so that ties go to the higher previous level
        prev = grid[:-1, ::-1]
        mask = np.abs(grid[1:, :, None] - prev[:, None, :]) <= c[1:, :, None] + tol
        penalty = np.where(mask, 0.0, -np.inf)
        rows = np.arange(n_levels)
    for k in range(1, n):
        if n_levels <= _DENSE_LEVELS:
            cand = penalty[k - 1] + total[::-1]
            arg = np.argmax(cand, axis=1)
            best = cand[rows, arg]
            arg = n_levels - 1 - arg
        else:
            prev = grid[k - 1]
            lo = np.searchsorted(prev, grid[k] - c[k] - tol, side="left")
            hi = np.searchsorted(prev, grid[k] + c[k] + tol, side="right") - 1
            best, arg = _range_argmax(_sparse_table(total), lo, hi)
        total = best + value[k]
        back[k] = arg
        if not np.isfinite(total).any():
            raise InfeasibleBrakingError(
                f"no deceleration of step {k + 1} ({problem.v_start[k]:.3f} -> "
                f"{problem.v_end[k]:.3f} m/s) within [{grid[k, 0]:.4f}, {grid[k, -1]:.4f}] "
                f"m/s^2 meets the jerk limit {problem.jerk_limit:g} m/s^3 after step {k}")
    if not np.isfinite(total).any():
        raise InfeasibleBrakingError(
            f"no first-step deceleration meets the jerk limit from a0={problem.a0:.4f} m/s^2")
    j = n_levels - 1 - int(np.argmax(total[::-1]))
    obj = float(total[j])
    path = np.empty(n, dtype=int)
    for k in range(n - 1, -1, -1):
        path[k] = j
        j = back[k, j]
    return grid[np.arange(n), path], obj


#: Relative optimality the DP guarantees after its refinement: no feasible profile (of any
#: method) regenerates more than ``(1 + DP_RTOL)`` times the DP's energy. [-]
DP_RTOL = 1e-5
#: Largest working memory a DP solve may allocate; larger grids are refused. [bytes]
DP_MAX_BYTES = 2 * 1024**3
_DP_BYTES_PER_CELL = 6 * 8  # grid, gain, value, distances, jerk allowance, back-pointers


def _reachable(problem):
    """Per-step envelope [lo_k, hi_k] of the decelerations reachable from ``problem.a0``.

    Step k's own bounds intersected with what the jerk limit admits after any deceleration
    reachable at step k-1: the upper side (a_prev + sqrt(a_prev^2 + 4 J dv))/2 grows with
    a_prev, so the envelope's top follows the fastest ramp from a0; the lower side is the
    main branch (a_prev + sqrt(a_prev^2 - 4 J dv))/2 of the lowest reachable a_prev, or the
    step's own bound when the near-coasting branch (see :meth:`BrakingProblem.jerk_bounds`)
    or a negative discriminant admits it. The envelope is a superset of the reachable set
    (its convex hull), so a grid spanning it loses no feasible profile. [m/s^2]
    """
    lo, hi = problem.a_lower.copy(), problem.a_upper.copy()
    if problem.jerk_limit is None:
        return lo, hi
    p_lo = p_hi = problem.a0
    for k in range(problem.n_steps):
        c = problem.jerk_limit * problem.dv[k]
        up = 0.5 * (p_hi + np.sqrt(p_hi**2 + 4 * c))
        disc = p_lo**2 - 4 * c
        if disc < 0 or problem.a_lower[k] <= 0.5 * (p_lo - np.sqrt(disc)):
            down = problem.a_lower[k]
        else:
            down = 0.5 * (p_lo + np.sqrt(disc))
        lo[k], hi[k] = max(lo[k], down), min(hi[k], up)
        if lo[k] > hi[k] * (1 + 1e-12):
            raise InfeasibleBrakingError(
                f"no deceleration of step {k + 1} ({problem.v_start[k]:.3f} -> "
                f"{problem.v_end[k]:.3f} m/s) within its bounds [{problem.a_lower[k]:.4f}, "
                f"{problem.a_upper[k]:.4f}] m/s^2 is reachable from a0={problem.a0:.4f} "
                f"m/s^2 within the jerk limit {problem.jerk_limit:g} m/s^3 (reachable: "
                f"[{down:.4f}, {up:.4f}] m/s^2)")
        hi[k] = max(hi[k], lo[k])
        p_lo, p_hi = lo[k], hi[k]
    return lo, hi


def _gain(problem, grid, time_penalty):
    gain = problem.step_energy(grid)
    if time_penalty:
        gain = gain - time_penalty * problem.dv[:, None] / grid
    return gain


def _objective(problem, decel, time_penalty):
    """sum(E_k - mu dt_k) of one profile. [J]"""
    return float(_gain(problem, np.asarray(decel)[:, None], time_penalty).sum())


def _solve_grid(problem, grid, gain, tol_m, max_bisections, lam_start=0.0, rel_tol=1e-9):
    """DP on one grid with the distance limit by a root search on lam: (decel, lam, gap).

    D(lam), the distance of the optimum of sum(E_k - lam ds_k), falls with lam (a step
    function on a grid). The root of D(lam) = limit is bracketed, then narrowed by regula
    falsi with the Illinois modification (bisection where that stalls) until
    limit - D <= tol_m, the bracket is ``rel_tol`` relative, or ``max_bisections`` steps.
    A warm start ``lam_start`` (the multiplier of the previous grid) is bracketed within
    0.1 % first.
    """
    limit = problem.max_distance_m
    decel, _ = _dp_pass(problem, grid, gain, 0.0)
    if limit is None or problem.distance(decel).sum() <= limit:
        return decel, 0.0, 0.0

    def dist(lam):
        d, _ = _dp_pass(problem, grid, gain, lam)
        return d, float(problem.distance(d).sum()) - limit

    lam_lo, f_lo = 0.0, float(problem.distance(decel).sum()) - limit
    lam_hi, grow = (lam_start * 1.001, 1.001) if lam_start > 0 else (1.0, 4.0)
    while True:
        decel_hi, f_hi = dist(lam_hi)
        if f_hi <= 0:
            break
        lam_lo, f_lo = lam_hi, f_hi
        grow = min(grow**2, 4.0) if grow < 4.0 else 4.0
        lam_hi *= grow
        if lam_hi > 1e12:
            raise InfeasibleBrakingError(
                f"max_distance_m={limit:g} m is shorter than the shortest braking distance "
                f"the bounds allow ({f_hi + limit:.1f} m)")
    if lam_start > 0 and lam_lo == 0.0:  # a warm start: bracket from below close to it
        trial, shrink = lam_hi, 0.998
        for _ in range(8):
            trial *= shrink
            d_try, f_try = dist(trial)
            if f_try > 0:
                lam_lo, f_lo = trial, f_try
                break
            lam_hi, decel_hi, f_hi = trial, d_try, f_try
            shrink = shrink**2
    side = 0
    for _ in range(max_bisections):
        if -f_hi <= tol_m or lam_hi - lam_lo <= rel_tol * lam_hi:
            break
        mid = (lam_hi * f_lo - lam_lo * f_hi) / (f_lo - f_hi)  # regula falsi
        width = lam_hi - lam_lo
        if not lam_lo + 0.01 * width < mid < lam_hi - 0.01 * width:
            mid = 0.5 * (lam_lo + lam_hi)
        d_mid, f_mid = dist(mid)
        if f_mid <= 0:
            lam_hi, decel_hi, f_hi = mid, d_mid, f_mid
            if side == 1:
                f_lo *= 0.5  # Illinois: the other end has not moved twice in a row
            side = 1
        else:
            lam_lo, f_lo = mid, f_mid
            if side == -1:
                f_hi *= 0.5
            side = -1
    return decel_hi, lam_hi, lam_hi * (limit - problem.distance(decel_hi).sum())


def solve_dp(problem: BrakingProblem, levels: int = 401, tol_m: float = 1e-3,
             max_bisections: int = 60, time_penalty: float = 0.0, refine: bool = True,
             refine_levels: int = 33, max_refinements: int = 60) -> BrakingResult:
    """Optimum of the braking problem by dynamic programming (Bellman), refined to DP_RTOL.

    **Grid.** Each step's deceleration is chosen from ``levels`` values spanning the
    decelerations *reachable* at that step (:func:`_reachable`: its own bounds
    [a_lower_k, a_upper_k] intersected with what the jerk limit admits from a0), so both
    bounds, CBR's a_max and the fastest jerk-limited ramp from a0 are on the grid, and a
    tiny jerk limit (1e-9 m/s^3) still leaves a grid of feasible levels. The jerk coupling
    is handled exactly by carrying the previous step's level as the DP state; the transition
    "any previous level within |a_k - a_{k-1}| <= J dv_k / a_k" is an interval of the
    sorted previous grid, whose best value a range-maximum sparse table finds, so a pass
    costs O(n L log L).

    **Refinement.** The grid's optimum is then refined: a band of ``refine_levels`` levels
    of half-width w_k around the current profile (the profile itself on the band, so a pass
    never loses), solved again; the band follows the profile while it improves or touches
    the band's edge, and shrinks eight-fold otherwise, until w_k < 1e-6 a_max. This removes
    the grid's resolution loss (IABC's continuous search beat the 401-level grid by up to
    0.013 %), the quantisation of jerk-limited ramps (J = 0.01 m/s^3) and the coarse grid a
    large ``decel_limit`` gives.

    **Tolerance.** No feasible profile found by another method (IABC, CBR, the jerk-limited
    CBR ramp, a maximal jerk ramp, a 20,001-level brute force) regenerates more than
    ``(1 + DP_RTOL)`` times the DP's energy, DP_RTOL = 1e-5, on the problems of
    ``tests/braking/test_dp_exact.py``: the thesis's six runs, jerk limits 2, 0.01 and 1e-9 m/s^3,
    decel_limit 1, 5 and 10 m/s^2, under the ``"thesis"`` and ``"physical"`` regeneration
    models, without a distance limit. The refinement is a local search around the grid's
    optimum, so this is a measured tolerance, not a proof for every problem.

    **Distance limit.** Handled with a Lagrange multiplier: maximise sum(E_k - lam ds_k) and
    search lam >= 0 until the distance is within the limit, on the grid and again on every
    refinement band (warm-started). The profile returned is optimal *on its last band* for
    its own distance D* <= limit, which exceeds it by at most lam* (limit - D*) (weak
    duality), reported in ``options["duality_gap_bound_J"]``. Because the energy is not
    concave in the step distances (the jerk coupling, the electric brake's limits), the
    Lagrangian of the first grid can leave a large gap (up to 5 % of the energy on the
    distance-limited runs of the line, where the refinement recovers it); with a binding
    distance limit DP_RTOL is not guaranteed, and such a solve costs about 30 times more
    (about 0.3-0.9 s on 2 cores).

    Parameters
    ----------
    problem : BrakingProblem
    levels : int
        Deceleration levels per step of the first grid, >= 2 (401 by default). [-]
    tol_m : float
        Bisection stops when limit - D* <= tol_m. [m]
    max_bisections : int
        Bisection steps on lam at most. [-]
    time_penalty : float
        mu >= 0: maximise sum(E_k - mu dt_k) instead, trading energy for braking time
        (the energy-time Pareto front of :func:`aalrt.analysis.tradeoff.pareto_front`). [J/s]
    refine : bool
        Refine the grid's optimum (``False``: the optimum of the ``levels`` grid only). [-]
    refine_levels : int
        Levels of each refinement band, >= 3. [-]
    max_refinements : int
        Refinement passes at most. [-]

    Returns
    -------
    BrakingResult
        ``options`` holds ``levels``, ``lagrange_multiplier`` [J/m],
        ``duality_gap_bound_J``, ``time_penalty`` [J/s], ``refinements`` (passes run) and
        ``refined_gain_J`` (what the refinement added to the objective). [J]

    Raises
    ------
    InfeasibleBrakingError
        When no profile meets the bounds, the jerk limit and the distance limit.
    MemoryError
        When the grid would need more than :data:`DP_MAX_BYTES` (the message says how much).
    """
    if not isinstance(problem, BrakingProblem):
        raise TypeError(f"problem must be an aalrt.BrakingProblem, got {type(problem).__name__}")
    levels = check_int("levels", levels, minimum=2)
    refine_levels = check_int("refine_levels", refine_levels, minimum=3)
    max_bisections = check_int("max_bisections", max_bisections, minimum=0)
    max_refinements = check_int("max_refinements", max_refinements, minimum=0)
    tol_m = float(check_nonnegative("tol_m", tol_m, allow_zero=False))
    time_penalty = float(check_nonnegative("time_penalty", time_penalty))
    need = problem.n_steps * max(levels, refine_levels + 1) * _DP_BYTES_PER_CELL
    if need > DP_MAX_BYTES:
        raise MemoryError(
            f"the DP over n_steps={problem.n_steps} x levels={levels} would need about "
            f"{need / 1024**3:.1f} GiB (limit {DP_MAX_BYTES / 1024**3:.0f} GiB, "
            f"aalrt.braking.solvers.DP_MAX_BYTES); use fewer steps or levels")
    env_lo, env_hi = _reachable(problem)
    frac = np.linspace(0.0, 1.0, levels)
    grid = env_lo[:, None] + (env_hi - env_lo)[:, None] * frac
    decel, lam, gap = _solve_grid(problem, grid, _gain(problem, grid, time_penalty), tol_m,
                                  max_bisections, rel_tol=1e-4 if refine else 1e-9)
    obj0 = best = _objective(problem, decel, time_penalty)
    passes = 0
    if refine and levels > 2:
        width = 4 * (env_hi - env_lo) / (levels - 1)
        floor = _REFINE_FLOOR * problem.decel_limit
        band = np.linspace(-1.0, 1.0, refine_levels)
        while passes < max_refinements and width.max() > floor:
            passes += 1
            lo = np.maximum(env_lo, decel - width)
            hi = np.minimum(env_hi, decel + width)
            g = np.sort(np.concatenate(
                [lo[:, None] + (hi - lo)[:, None] * (band + 1) / 2, decel[:, None]], axis=1),
                axis=1)
            try:
                d_new, lam_new, gap_new = _solve_grid(problem, g, _gain(problem, g, time_penalty),
                                                      tol_m, min(max_bisections, 12), lam)
            except InfeasibleBrakingError:  # round-off at a band's edge: keep what we have
                width = width / _REFINE_SHRINK
                continue
            obj = _objective(problem, d_new, time_penalty)
            if obj > best + 1e-13 * abs(best):
                step = np.abs(d_new - decel)
                edge = ((np.isclose(d_new, lo, rtol=0, atol=floor) & (lo > env_lo + floor))
                        | (np.isclose(d_new, hi, rtol=0, atol=floor) & (hi < env_hi - floor)))
                decel, best = d_new, obj
                if lam_new > 0 or problem.max_distance_m is None:
                    lam, gap = lam_new, gap_new
                else:  # the band's free optimum meets the limit: keep the binding lam
                    gap = lam * (problem.max_distance_m - problem.distance(decel).sum())
                if edge.any():  # the profile wants to move further: widen the band
                    width = np.minimum(2 * width if lam == 0 else width, env_hi - env_lo)
                elif step.max() < 0.5 * width.max():
                    width = width / _REFINE_SHRINK
            else:
                width = width / _REFINE_SHRINK
    return BrakingResult(problem, decel, "dp",
                         {"levels": levels, "lagrange_multiplier": lam,
                          "duality_gap_bound_J": gap, "time_penalty": time_penalty,
                          "refinements": passes, "refined_gain_J": best - obj0})
