"""Optimal driving for a running time: the DP over the graph with a time penalty, searched until
the running time is met (:func:`optimal_run`, :func:`optimal_front`,
:func:`minimum_running_time`).
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pandas as pd

from ..io.line import Segment
from ..io.vehicle import Vehicle
from .edge import _track
from .graph import _Graph, _graph
from .result import DrivingResult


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
    if g.track.bent:  # the DP's own time is in sqrt(z): the path's true time
        return float(np.sum(g.evaluate(path)[0]["dt"]))
    return g.totals(path)[0]


GAP_TOL = 5e-5
"""Default ``gap_tol`` of :func:`optimal_run` and :func:`optimal_runs`: the time search stops
once its duality-gap bound is below this fraction of the larger of |net energy| and the
kinetic energy at the top speed. The former 1e-3 let bounds of 10-15 kJ stand, most of issue
18's 0.1 % accuracy budget: on the level run at 0.5 m / 0.025 m/s, receptivity 0, a bound of
10.6 kJ and a path 4.4 kJ dearer than the 1 m one (now 1.2 kJ, 11.66968 MJ, 4.5 kJ cheaper);
on the 2.767 degree climb at 1 m a bound of 14.9 kJ and 35.12960 MJ (now 1.0 kJ, 35.12122
MJ; the converged NLP 35.1206 MJ). On the 44 AALRT runs at 2 m (1.05 x CBR's time) the batch
takes 250 passes against 152, in about the same time, and costs 73 kJ less in all (some
runs' bounds cannot close: the target lies on a facet of the front). [-]"""


def optimal_run(vehicle: Vehicle, segment: Segment, running_time_s: float | None = None,
                receptivity: float = 1.0, *, time_penalty: float | None = None,
                ds: float = 1.0, dv: float = 0.05, max_span: int = 48,
                regen_model: str | None = None, time_tol_s: float = 0.02,
                gap_tol: float = GAP_TOL, lam_guess: float = 3e5,
                max_passes: int = 30, v_start: float = 0.0,
                v_end: float = 0.0, band: bool = True) -> DrivingResult:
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
        Longest slow-rate edge in distance steps; coasting and limit-curve edges reach
        :data:`aalrt.driving.LONG_SPAN` times it (module docstring). [-]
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
    band : bool
        The search's passes on the grid visit only a band of speeds around the coarse
        grid's optimum at the same multiplier, widened until the path touches no edge of it
        (:class:`_Band`); False: every node of the grid in every pass. [-]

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
    search = _TimeSearch(g, lam_guess, _CoarseGuess.make(g, max_span, lam_guess), band=band)
    path, info = _meet_true(search, float(running_time_s), time_tol_s, gap_tol, max_passes)
    opts.update(info)
    res = _result(g, path, "optimal", r, opts)
    _warn_time(res, float(running_time_s), time_tol_s)
    _warn_costing(res)
    return res


def optimal_runs(vehicle: Vehicle, segment: Segment, running_times_s, receptivity: float = 1.0,
                 *, ds: float = 1.0, dv: float = 0.05, max_span: int = 48,
                 regen_model: str | None = None, time_tol_s: float = 0.02,
                 gap_tol: float = GAP_TOL, lam_guess: float = 3e5,
                 max_passes: int = 30, at_least_minimum: bool = False,
                 v_start: float = 0.0, v_end: float = 0.0,
                 band: bool = True) -> list[DrivingResult]:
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
    search = _TimeSearch(g, lam_guess, _CoarseGuess.make(g, max_span, lam_guess), band=band)
    out = []
    for T in times:
        if at_least_minimum and (search.fast is not None or T < search.guess_t_fast() + 1.0):
            T = max(T, search.t_fast)
        try:
            path, info = _meet_true(search, T, time_tol_s, gap_tol, max_passes)
        except ValueError:
            if not (at_least_minimum and search.fast is not None and T < search.fast[0]):
                raise
            T = search.fast[0]  # below the grid's minimum after all: raised to it
            path, info = _meet_true(search, T, time_tol_s, gap_tol, max_passes)
        opts = dict(ds_m=g.ds, dv_m_s=g.dv, max_span=max_span, target_time_s=T,
                    time_penalty=None, **bounds, **info)
        out.append(_result(g, path, "optimal", r, opts))
        _warn_time(out[-1], T, time_tol_s)
        _warn_costing(out[-1])
    return out


TRUE_TIME_TOL_S = 1e-3
"""Where the DP works in the speed coordinate z = v^2 + 2 psi / M_ef (clothoids, merged
sections: :mod:`aalrt.driving.track`), its own running time takes the speeds sqrt(z) for the
true speeds; a path whose true running time exceeds the target by more than this is searched
again for the target less the difference (up to 3 times), so that the result is not late by
the coordinate's bias (0.2 s over 15 km on a section of CH_StGallen_Wil at 20 m). [s]"""


def _meet_true(search, T, time_tol_s, gap_tol, max_passes):
    """:meth:`_TimeSearch.meet` at T, then, where the grid bends (z coordinate), again at T
    less the path's true lateness until it is within :data:`TRUE_TIME_TOL_S` (or 3 times);
    ``info["time_short_s"]`` is then T less the path's true running time."""
    path, info = search.meet(T, time_tol_s, gap_tol, max_passes)
    g = search.g
    if not g.track.bent or info.get("time_short_s", 0.0) < 0:
        return path, info
    target, tries = T, 0
    while True:
        late = float(np.sum(g.evaluate(path)[0]["dt"])) - T
        info["time_short_s"] = -late
        if late <= TRUE_TIME_TOL_S or tries == 3:
            return path, info
        tries += 1
        target -= late + 0.5 * TRUE_TIME_TOL_S
        try:
            path_n, info_n = search.meet(target, time_tol_s, gap_tol, max_passes)
        except ValueError:
            return path, info
        if info_n.get("time_short_s", 0.0) < 0:
            return path, info  # below the grid's minimum: the path found stays
        path, info = path_n, dict(info_n, true_time_target_s=target)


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
        self.paths = {}  # (lam, w_energy) -> coarse paths (paths_at)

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

    def fresh(self):
        """A guess on the same coarse grid with a search of its own, as new."""
        out = object.__new__(_CoarseGuess)
        out.search = _TimeSearch(self.search.g, self.search.lam_guess)
        out.paths = {}
        return out

    def paths_at(self, lam, w_energy=1.0):
        """Coarse optima near lam: the coarse search's pass at lam, or its two passes
        bracketing lam, or else a pass of its own at lam (not one of the search's points, so
        that its guesses stay as they were); [] where the coarse grid has no feasible
        path."""
        key = (float(lam), float(w_energy))
        if key in self.paths:
            return self.paths[key]
        out = None
        if w_energy == 1.0:
            pts = self.search.points
            same = [p[4] for p in pts if p[0] == lam]
            below = max((p for p in pts if p[0] < lam), key=lambda p: p[0], default=None)
            above = min((p for p in pts if p[0] > lam), key=lambda p: p[0], default=None)
            if same:
                out = same[:1]
            elif below is not None and above is not None:
                out = [below[4], above[4]]
        elif self.search.fast is not None and (lam, w_energy) == (1.0, 1e-9):
            out = [self.search.fast[2]]
        if out is None:
            try:
                out = [self.search.g.solve(lam, w_energy=w_energy)[0]]
            except ValueError:
                out = []
        self.paths[key] = out
        return out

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


BAND_DV = 0.75
"""Half-width of the speed band of a banded pass (:class:`_Band`) around the coarse
grid's optimum at the same multiplier [m/s] ..."""

BAND_DS = 8.0
"""... taken over this distance either side of each stage [m]: the band at s holds every
speed the coarse path has within s +- BAND_DS, widened by +- BAND_DV. Measured on the first
six runs of Table A.1 (1 m / 0.05 m/s against 4 m / 0.2 m/s, multipliers 0 .. 1e6 J/s):
the fine optimum lies at most 0.41 m/s outside the band of half-width 0."""


def _path_nodes(g, path):
    """Positions [m] and speeds [m/s] of a path's nodes (its start and every edge's end)."""
    i = np.array([p[0] for p in path] + [g.N])
    j = np.array([p[1] for p in path] + [path[-1][1] + path[-1][3]])
    return i, j


class _Band:
    """Speed windows for the fine grid's passes from the coarse grid's optimum at the same
    multiplier (or the two coarse optima the coarse search found on either side of it,
    :meth:`_CoarseGuess.paths_at`): a pass visits only the speed levels within
    :data:`BAND_DV` of the coarse paths' speeds near each stage (:data:`BAND_DS`), about a
    fifth of the grid's nodes on the AALRT runs.

    The checks: a banded pass is kept only when its optimal path touches no edge of its
    window (no node of it on the window's lowest or highest level where the level beyond is
    a speed the grid allows there); else the band is doubled in speed and distance and the
    pass repeated, up to the whole grid. And a search whose result the banded passes do not
    certify (its duality-gap bound above ``gap_tol`` without the search closing the hull's
    facet at the target: the deviations from a pass, which cannot leave its band, may then
    be what the result rests on) is made again on the whole grid
    (:meth:`_TimeSearch.meet`). The band also holds the speeds of the search's passes
    nearest the multiplier on either side (whose paths the deviations start from). A path
    touching no edge is optimal among the paths within the band, not provably among all:
    how often the band changes a result is measured on every run of Table A.1
    (``benchmarks/band.py``: at 1 m / 0.05 m/s none of the 176 results of its four running
    times per run moved, to 1 J); pass ``band=False`` for the whole grid in every pass."""

    def __init__(self, g, coarse):
        self.g, self.coarse = g, coarse
        self.widened = 0  # passes repeated with a wider band
        self.cache = {}  # (id(path), scale, coarse) -> (path, window)

    def window(self, cpath, scale, gc=None):
        """(lo, hi) speed levels per stage: the coarse path's speeds at each stage (v^2
        linear in s along a constant-rate edge; between that and the higher end speed along
        the others, which reach it sooner), their least and greatest within +-
        BAND_DS x scale, widened by BAND_DV x scale."""
        g = self.g
        gc = self.coarse.search.g if gc is None else gc  # (the fine grid for its own paths)
        p = np.asarray([x[:5] for x in cpath], dtype=np.int64)
        s0, s1 = gc.s[p[:, 0]], gc.s[p[:, 0] + p[:, 2]]
        v0, v1 = gc.v[p[:, 1]], gc.v[p[:, 1] + p[:, 3]]
        n = np.clip(np.searchsorted(s0, g.s, "right") - 1, 0, len(p) - 1)
        x = np.clip((g.s - s0[n]) / (s1[n] - s0[n]), 0.0, 1.0)
        v_lin = np.sqrt(np.maximum(v0[n] ** 2 + (v1[n] ** 2 - v0[n] ** 2) * x, 0.0))
        v_max = np.where((p[n, 4] == 0) | (p[n, 3] == 0), v_lin, np.maximum(v0[n], v1[n]))
        k = max(int(math.ceil(BAND_DS * scale / g.ds)), 1)
        win = np.lib.stride_tricks.sliding_window_view
        lo = win(np.pad(v_lin, k, mode="edge"), 2 * k + 1).min(axis=1)
        hi = win(np.pad(v_max, k, mode="edge"), 2 * k + 1).max(axis=1)
        dvb = BAND_DV * scale
        lo = np.clip(np.floor((lo - dvb) / g.dv + 1e-9), 0, g.J - 1).astype(np.int64)
        hi = np.clip(np.ceil((hi + dvb) / g.dv - 1e-9), 0, g.J - 1).astype(np.int64)
        lo[0] = min(lo[0], g.j_start)
        hi[0] = max(hi[0], g.j_start)
        return lo, hi

    def _window(self, path, scale, gc=None):
        """:meth:`window`, kept per path (the same coarse paths bound several passes)."""
        key = (id(path), scale, gc is None)
        hit = self.cache.get(key)
        if hit is None or hit[0] is not path:
            hit = self.cache[key] = (path, self.window(path, scale, gc))
        return hit[1]

    def touched(self, path, window):
        """Whether a node of ``path`` lies on an edge of ``window`` that binds (the level
        beyond it allowed at that stage)."""
        lo, hi = window
        i, j = _path_nodes(self.g, path)
        ok = self.g.node_ok
        down = (j == lo[i]) & (j > 0) & ok[i, np.maximum(j - 1, 0)]
        up = (j == hi[i]) & (j < self.g.J - 1) & ok[i, np.minimum(j + 1, self.g.J - 1)]
        return bool(np.any(down | up))

    def solve(self, lam, w_energy=1.0, keep=False, near=()):
        """:meth:`_Graph.solve` in the band, widened until its path touches no edge."""
        g = self.g
        cpaths = self.coarse.paths_at(lam, w_energy)
        scale = 1.0
        while cpaths and BAND_DV * scale < g.v_top:
            wins = ([self._window(p, scale) for p in cpaths]
                    + [self._window(p, scale, g) for p in near])
            win = (np.min([w[0] for w in wins], axis=0), np.max([w[1] for w in wins], axis=0))
            try:
                path, obj = g.solve(lam, w_energy=w_energy, keep=keep, window=win)
            except ValueError:  # no path within the band: a wider one
                path = None
            if path is not None and not self.touched(path, win):
                return path, obj
            self.widened += 1
            scale *= 2.0
        return g.solve(lam, w_energy=w_energy, keep=keep)


LAM_MAX = 1e8
"""Multiplier [J/s] past which the search takes the minimum-time pass (flat-out driving)."""


class _TimeSearch:
    """The multiplier search on the lower hull of (time, objective), reusing its passes.

    Every pass keeps its tables, and :meth:`_Graph.deviations` turns its policy into the
    cheapest path found with running time <= the target; the search stops when that path is
    within ``time_tol_s`` of the target and its duality-gap bound is below ``gap_tol``.
    ``guess`` maps a target time to a first multiplier (from a coarser grid's search).
    """

    def __init__(self, g, lam_guess, guess=None, band=False):
        self.g, self.lam_guess, self.guess = g, float(lam_guess), guess
        # the fine passes in a band around the coarse optimum (_Band), where there is one
        self.band = _Band(g, guess) if band and guess is not None else None
        self.history = []  # the arguments of every search (meet), with a band
        self.shadow = None  # the search of the whole grid where the band fails (meet)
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
            p_fast, _ = self._solve(1.0, w_energy=1e-9)
            self.passes += 1
            t, c = self.g.totals(p_fast)
            self.fast = (t, c, p_fast)
        return self.fast[0]

    def _solve(self, lam, w_energy=1.0, keep=False):
        if self.band is not None:  # the band also around the passes nearest lam either side
            below = max((p for p in self.points if p[0] < lam), key=lambda p: p[0],
                        default=None)
            above = min((p for p in self.points if p[0] > lam), key=lambda p: p[0],
                        default=None)
            near = [p[4] for p in (below, above) if p is not None and w_energy == 1.0]
            return self.band.solve(lam, w_energy=w_energy, keep=keep, near=near)
        return self.g.solve(lam, w_energy=w_energy, keep=keep)

    def _eval(self, lam):
        path, obj = self._solve(lam, keep=True)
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
        (``info["time_short_s"]`` < 0), further below: ValueError naming the minimum.

        With a band (:class:`_Band`): a target whose banded search ends with its
        duality-gap bound above ``gap_tol`` other than on a closed facet of the hull (two
        bracketing vertices and no other between them), or raises, is searched again on the
        whole grid,
        by a search of the whole grid kept beside this one (:attr:`shadow`, with a coarse
        search of its own) that first replays every earlier target it has not seen, so that
        its result is what the search without the band gives (``info["banded"]``: whether
        the result came from banded passes; ``info["passes"]`` counts both searches')."""
        args = (T, time_tol_s, gap_tol, max_passes, deviate)
        if self.band is None:
            return self._meet_once(*args)
        start = self.passes
        self.history.append(args)
        try:
            path, info = self._meet_once(*args)
            if self.closed or info["duality_gap_bound_J"] <= gap_tol * self.scale(
                    self.g.totals(path)[1]):
                info["banded"] = True
                return path, info
        except ValueError:
            pass
        # the banded passes did not certify the result: the search on the whole grid
        if self.shadow is None:
            self.shadow = _TimeSearch(self.g, self.lam_guess, self.guess.fresh())
            self.replayed = 0
        sh = self.shadow
        start_sh = sh.passes
        for old in self.history[self.replayed:-1]:
            try:
                sh.meet(*old)
            except ValueError:
                pass
        self.replayed = len(self.history)
        path, info = sh.meet(*args)
        info["passes"] = self.passes - start + sh.passes - start_sh
        info["banded"] = False
        return path, info

    def _meet_once(self, T, time_tol_s, gap_tol, max_passes, deviate=True):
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
        self.closed = False  # the search ended on a facet of the hull holding no other vertex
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
                self.closed = hv is not None and lv is not None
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
            elif hv is None:  # every pass too slow: a multiplier larger than all of theirs
                step = 1.25 if self.guess is not None and len(tried) < 4 else 4.0
                top = max(p[0] for p in self.points if p[1] > T)
                lam = top * step if top > 0 else self.lam_guess
            elif lv is None:  # every pass fast enough: one smaller than all of theirs (not
                # the slowest pass's: passes of equal time at several multipliers, flat-out
                # ones, would step back to a multiplier already tried and stop the search)
                step = 1.25 if self.guess is not None and len(tried) < 4 else 4.0
                low = min(p[0] for p in self.points if p[1] <= T)
                lam = low / step if low > 100.0 else 0.0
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
"""Largest share [%] of a result's gross energy -- the larger of its traction supply energy
and the regenerated energy it uses -- by which its net energy may lie below its path
re-costed every 0.1 m (:meth:`DrivingResult.recost`) before :func:`optimal_run` warns
(issue 18's bound: "within 0.05 % of what the DP reports"). On most runs the traction energy
is the larger, the scale of ``summary()["recost_diff_pct"]``. Not on a slow run down a steep
descent, which draws a few kJ of traction and regenerates MJ: Legehar -> Meskel square-1 at
127 s (1 m / 0.05 m/s, physical model) re-costs 47 / 39 J above its net energy at
receptivity 1 / 0, 0.46 / 0.09 % of its 10 / 43 kJ of traction, mostly the re-costing's own
step (1.7 / 25 J with steps of 0.025 m). (At receptivity 0 it was 1.45 kJ, 3.4 %, before the
auxiliaries' share was integrated along each lattice piece, ``graph._Lattice._kink``.) The
case that passes the bound: coasts inside a clothoid under the former costing (the curve
force at its mean over pieces with v^2 linear, ``aalrt.driving.track.CLOTHOID_BEND =
False``; Ridge -> Market of ``data/lines/example_ttobench.json``: 0.23 % of its 5.5 MJ used
at 1 m / 0.05 m/s, 80 s), exact since (:mod:`aalrt.driving.track`)."""


class CostingWarning(UserWarning):
    """A driving result's net energy is below its own path re-costed finely."""


def _warn_costing(res) -> None:
    """Warn when ``res`` reports less energy than its path costs (:data:`COSTING_TOL` of the
    larger of its traction supply energy and the regenerated energy it uses)."""
    rc = res.recost()["net_energy_J"]
    scale = max(abs(res.traction_energy_J), abs(res.regen_used_J), 1.0)
    gap = 100.0 * (rc - res.net_energy_J) / scale
    if gap > COSTING_TOL:
        of = ("the traction energy" if scale == abs(res.traction_energy_J)
              else "the regenerated energy used")
        warnings.warn(
            f"{res.segment.label}: the DP's net energy {res.net_energy_J / 1e6:.4f} MJ is "
            f"{gap:.3f} % of {of} below its path re-costed every 0.1 m "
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
