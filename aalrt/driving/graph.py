"""The optimal-driving graph: distance stages on the track's breakpoints, a speed lattice, the
edges between them costed on the track as it is (:class:`_Lattice`, :class:`_Graph`).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from ..physics.blending import electric_brake_limit, electric_force_for_power, regen_power
from ..physics.resistance import (
    grade_resistance,
    running_resistance,
)
from ..physics.traction import tractive_effort
from . import kernel as _dp_kernel
from .edge import (
    _TOL,
    N_SUB,
    V_LOW,
    _curve_force,
    _resistance,
    _track,
    _uniform_step,
    edge_energy,
    limit_split,
    sign_split,
)
from .result import _steps_frame
from .track import bend_sections, split_on_track, track_pieces


# ----------------------------------------------------------------- the DP
def _spans(max_span, dense):
    """Edge lengths in distance steps: every k up to ``dense``, then about 20 % apart."""
    ks = list(range(2, min(dense, max_span) + 1))
    k = float(max(dense, 2))
    while k < max_span:
        k *= 1.2 if dense > 4 else 1.4
        ks.append(min(int(round(k)), max_span))
    return sorted(set(ks))


LONG_SPAN = 4
"""The coasting (b) and limit-curve (c) edges reach up to this many times ``max_span``
distance steps (the slow rates (d) stop at ``max_span``). Each such edge ends with a hold of
under one distance step (a little traction or friction, or lost regeneration, where the
track does not allow holding freely: on a descent the hold after gaining speed under the
electric brake needs friction), so the fewer edges a long arc takes, the less it pays for
ending on grid speeds: on the level run (85 s, 1 m / 0.05 m/s, constant model) spans of 48
steps left the DP +0.17 % of the traction energy above the converged NLP, 192 steps (with
:data:`DV_FINE` 0.01) +0.07 % (issue 18; ``benchmarks/accuracy.py``). The added edges are
few (a handful per speed level). [-]"""

COAST_STEPS = (1, 2, 3, 4, 5, 6, 8, 10, 13, 16, 20, 25, 32, 40, -1, -2, -3, -4, -5, -6, -8,
               -10, -13, -16, -20, -25, -32, -40)
"""Speed changes [speed steps] of the natural-coast edges (b), each at the floor and ceiling
span of the coast on each of the run's chief track forces: as many slowing as gaining, for
coasts up a climb (on Market -> Ridge's 40 permil, 2 m per speed step, changes of at most 6
steps left each coasting edge about 1 m off the coast, made up by ~1 kN of traction). [-]"""

COAST_DV = 2.0
"""On grids finer than 0.05 m/s the natural-coast edges (b) also change the speed by more
than :data:`COAST_STEPS`' 40 steps, up to this many m/s (about 25 % apart), so that a long
coast takes as few edges on a fine grid as on the 0.05 m/s one: each edge is off the coast
by up to a distance step, and where the number of edges grew as 1 / dv while each edge's
mismatch shrank only as ds, the error did not shrink with the grid. The descent of Table
A.1 at receptivity 1 (70 s, constant model): -9.36151 MJ at 0.5 m / 0.025 m/s, -9.35906 MJ
with the speed step alone halved, -9.35801 MJ at 0.25 m / 0.0125 m/s before; -9.36224,
-9.36076 and -9.36080 MJ with this and :data:`LONG_REACH_M` (0.25 m is still dearer than
0.5 m there: the start's holds, README "How exact"). [m/s]"""

LONG_REACH_M = 192.0
"""The coasting (b) and limit-curve (c) edges reach at least this far [m] whatever the step:
:data:`LONG_SPAN` x ``max_span`` steps, or more on grids finer than 1 m (the same reason as
:data:`COAST_DV`: a long coast or braking arc as few edges on a fine grid as at 1 m). [m]"""


def _fine(dv):
    """Whether a speed step ``dv`` [m/s] makes a fine grid, finer than 0.05 m/s: more than
    :data:`COAST_STEPS`' 40 steps in :data:`COAST_DV`. Such grids get the longer coasts of
    :func:`_coast_steps` and the traction edges of :data:`TRACTION_REACH`."""
    return int(round(COAST_DV / dv)) > 40


def _coast_steps(dv):
    """:data:`COAST_STEPS`, and on grids finer than 0.05 m/s the larger changes up to
    :data:`COAST_DV` (25 % apart), both signs. [speed steps]"""
    top = int(round(COAST_DV / dv))
    more, x = [], 40.0
    while x * 1.25 < top:
        x *= 1.25
        more.append(int(round(x)))
    if _fine(dv):
        more.append(top)
    return COAST_STEPS + tuple(more) + tuple(-d for d in more)


TRACTION_REACH = True
"""On fine grids (:func:`_fine`: finer than 0.05 m/s), from every speed level and for every
span k of a geometric set (:func:`_spans` up to the coasts' reach), the full-traction edge
to the highest grid speed the traction curve reaches within k distance steps: the edge's
hold of its remainder is then under one speed step's distance (the (c) edges, over a
geometric set of speed changes, can leave most of a distance step to hold). Where the
track does not let the train hold freely the hold costs: on Table A.1's 48 permil descent
a hold takes 27 kN of braking, lost at receptivity 0. There (70 s, constant model, the
re-costed net energy against the converged NLP, % of its traction energy) the error at
0.5 m / 0.025 m/s and 0.25 m / 0.0125 m/s was +0.13 / +0.21 % at receptivity 1 and +0.19 /
+0.87 % at receptivity 0 without these edges (it grew with the grid: the 0.25 m path's
first edge reached 3.91 m/s after 7.65 m and held that speed for 0.10 m), +0.13 / +0.08 %
and +0.12 / +0.12 % with them (2026-12-22; README "How exact"). Not on coarser grids: on
the level run at 2 m / 0.1 m/s, receptivity 1, they made the time search end 19 kJ dearer
(8.00460 against 7.98574 MJ; its single-edge deviations from the hull's paths found no
cheaper path of the target time on the new edge set). False: none on any grid. [-]"""


TF_CURVES = 5
"""The track forces of the run's sections that cover the most distance, at most this many, get
edges following their own coast, full-traction and braking curves (besides the lowest and
highest force, which always do). [-]"""

MERGE_STEPS = 8
"""A run of consecutive track pieces each shorter than this many distance steps (a profile
sampled every metre or so: a smooth hill, a vertical curve) is one section of the DP's grid,
of at least this length, rather than a section per piece (where no edge could span more than
one piece and the train could neither coast nor keep its speed on a coarse speed grid:
issue 18's 305 s minimum on a 103 s hill). The DP costs such a section exactly in the speed
coordinate z (:data:`MERGE_BEND`; the former costing: on its pieces' mean track force, full
traction planned on the largest, the electric brake on the smallest); the result's energies
are its path re-costed on the pieces in true speeds (:meth:`_Graph.evaluate`), the DP's own
sum is ``options["dp_net_energy_J"]``. [-]"""


MERGE_BEND = True
"""Cost a merged section (:data:`MERGE_STEPS`) exactly: at its pieces' mean track force in the
speed coordinate z = v^2 + 2 psi(s) / M_ef, psi the potential of the pieces' deviation from
the mean (:func:`aalrt.driving.track.bend_sections`, as inside clothoids), so that its edges
are the true motions on its pieces and the sections can be long (:data:`MERGE_BEND_M`);
``False``: the former costing, the mean force with v^2 linear in s and the limits planned on
the extreme pieces (``_Lattice.approx``), sections of :data:`MERGE_STEPS` steps. On the 2.4 km
climb-level-descent profile (150 m transitions sampled every metre, constant model,
receptivity 1) the former left the DP +1.89 / +1.61 / +1.36 / +1.34 % of the traction energy
above the converged NLP at 4 / 2 / 1 / 0.5 m (no edge could coast through a transition), this
+0.50 / +0.36 / +0.18 / +0.10 % (with the braking curves of :data:`TF_CURVES`; issue 18). [-]"""

MERGE_BEND_M = 400.0
"""Longest merged section when :data:`MERGE_BEND` (at least :data:`MERGE_STEPS` steps, and
within :data:`BEND_SHIFT_MAX`): long enough for coasting edges through a smooth transition
(a 150 m one is one section). [m]"""


BEND_SHIFT_MAX = 20.0
"""Largest |2 psi / M_ef| of a merged section when :data:`MERGE_BEND` (the potential of its
pieces' deviation from their mean, :func:`aalrt.driving.track.bend_sections`): a section
grows past :data:`MERGE_STEPS` steps only while its potential stays within this (a 150 m
transition of 20 permil: about 9). The DP's speeds sqrt(z) then differ from the true speeds
by up to 20 / (2 v) (0.5 m/s at 20 m/s); the energies are re-costed in true speeds, the
speed-dependent limits are taken at their lowest over the true speeds a lattice speed stands
for (``_Lattice(shift=...)``), the rate limits are tightened by the section's largest
deviation, and the running time the search meets is the true one
(:data:`aalrt.driving.search.TRUE_TIME_TOL_S`). Measured on the climb-level-descent profile at
1 m: a bound of 2 left +0.26 % (sections cut short), 20 and none +0.18 %; the sampled hill's
minimum running time (tests/driving/test_driving_exact.py) is +1.1 % over flat-out at 20,
+2.2 % with none (the limits taken over too wide a range of speeds). [m^2/s^2]"""


def _exact(x):
    """A float as a key that tells every value apart (-0.0 from 0.0 too); None as it is."""
    return None if x is None else float(x).hex()


def _shift_ok(x, f, m, bound):
    """Whether the potential of forces ``f`` on the intervals between positions ``x`` (its
    deviation from their mean) stays within |2 psi / m| <= ``bound``."""
    work = np.r_[0.0, np.cumsum(f * np.diff(x))]
    psi = work - work[-1] * (x - x[0]) / (x[-1] - x[0])
    return float(np.max(np.abs(psi))) * 2.0 / m <= bound


def _shift_range(tp, a, b, m):
    """(lowest, highest) of 2 psi / m over [a, b] (psi piecewise linear: its extremes are at
    the ends or at its tabulated points inside), each bounded by 0 (psi is 0 at a section's
    ends). [m^2/s^2]"""
    x = np.r_[a, b, tp.psi_x[(tp.psi_x > a) & (tp.psi_x < b)]]
    sh = 2.0 * tp.psi(x) / m
    return min(float(sh.min()), 0.0), max(float(sh.max()), 0.0)


def _merge_short(bps, min_len, hard, max_len=None, force=None, m=None):
    """Section bounds with runs of pieces shorter than ``min_len`` joined into sections of at
    least ``min_len`` (never across a bound in ``hard``: the speed limits), and growing up to
    ``max_len`` where given (while the potential of the forces ``force`` on the pieces stays
    within :data:`BEND_SHIFT_MAX` for the mass ``m``); a lone short piece stays a section of
    its own (exact). Returns (bounds, merged flag per section)."""
    lens = np.diff(bps)
    max_len = min_len if max_len is None else max(float(max_len), min_len)
    out, merged = [float(bps[0])], []
    acc = 0  # pieces in the open group of short pieces
    bps_start = out[0]  # where the open group starts
    q0 = 0  # the open group's first piece
    for q, ln in enumerate(lens.tolist()):
        b = float(bps[q + 1])
        start_hard = any(abs(out[-1] - h) < 1e-9 for h in hard)
        open_len = out[-1] - bps_start
        grow = open_len < min_len or (
            open_len + ln <= max_len + 1e-9
            and (force is None or _shift_ok(bps[q0:q + 2], force[q0:q + 1], m,
                                            BEND_SHIFT_MAX)))
        if ln < min_len and acc and grow and not start_hard:
            out[-1] = b  # extend the open group
            acc += 1
            merged[-1] = True
            continue
        if ln < min_len:
            bps_start = out[-1]
            q0 = q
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
        # a bound between two pieces of the same track is none of the grid's (a profile
        # sampled every metre: its level and constant-grade stretches are one section each,
        # not short pieces merged into sections MERGE_STEPS long, too short for a coast)
        same = ((np.diff(tp.force) == 0) & (np.diff(tp.gradient) == 0)
                & (np.diff(tp.tunnel) == 0))
        if tp.deviation is not None:
            same &= (tp.deviation[:-1] == 0) & (tp.deviation[1:] == 0)
        bps = np.r_[tp.start[np.r_[True, ~same]], L]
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
        f_int = tp.force[tp.index(0.5 * (bps[:-1] + bps[1:]))] if MERGE_BEND else None
        bps, self.merged = _merge_short(bps, MERGE_STEPS * ds, hard,
                                        MERGE_BEND_M if MERGE_BEND else None, f_int,
                                        vehicle.effective_mass_kg)
        self.bend = MERGE_BEND and bool(self.merged.any())
        if self.bend:  # merged sections costed exactly in z (track.bend_sections)
            tp = self.track = bend_sections(tp, bps, self.merged)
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
        if tp.bent:  # clothoids, bent merged sections: the DP's speeds are sqrt(z),
            # z = v^2 + 2 psi / M_ef (track.py), within the line speed in true speeds too
            self._bend_nodes(bps, n_cells, np.minimum(lim, vehicle.line_speed))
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
        # the track forces of the run's sections (a few: quantiles where there are many), for
        # the coasts (b) and full-traction curves (c) of every kind of track, not only the
        # most favourable one: on a profile with a descent, full traction on the level
        # otherwise has no edge of its own and accelerates with holds (issue 18)
        # the DP's force on each section: a merged one's mean (bent: exact in z), else its
        # piece's; the TF_CURVES forces that cover the most distance, besides the extremes
        f_of, g_of = np.empty(len(n_cells)), np.empty(len(n_cells))
        for q in range(len(n_cells)):
            lo_, hi_ = int(tp.index(bps[q] + 1e-9)), int(tp.index(bps[q + 1] - 1e-9))
            sl = slice(lo_, hi_ + 1)
            wt = np.minimum(tp.end[sl], bps[q + 1]) - np.maximum(tp.start[sl], bps[q])
            f_of[q] = float(np.average(tp.force[sl], weights=wt))
            g_of[q] = float(tp.gradient[sl][int(np.argmax(np.abs(tp.gradient[sl])))])
        f_key = np.round(f_of, 6)
        tf_sec, inv = np.unique(f_key, return_inverse=True)
        cover = np.bincount(inv, weights=np.diff(bps))
        top = np.argsort(-cover, kind="stable")[:TF_CURVES]
        tf_curve = {float(tf_sec[i_]): float(g_of[np.flatnonzero(inv == i_)[0]]) for i_ in top}
        tf_set = sorted(set(tf_set) | set(tf_curve))
        jj = np.arange(J)
        extra = []  # (levels j, distances, change d) per call of add, in the order of calls
        long_span = max(LONG_SPAN * max_span, int(math.ceil(LONG_REACH_M / ds - 1e-9)))

        def add(j_idx, dist, d_):  # the edge of ceil(dist / ds) steps for a change of d_
            extra.append((j_idx, dist, d_))  # (the spans made at once, below)

        # (b) the natural coast over d speed steps (no force): floor and ceil spans (several
        # speed steps per span where the coast is fast, on descents)
        for d_ in _coast_steps(dv):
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
        made = {}  # the lattices of this grid by their exact arguments (each made once)

        def lattice(veh_, g_, f_, tun_, tf_hi=None, tf_lo=None, shift=None):
            key_ = (id(veh_), _exact(g_), _exact(f_), _exact(tun_), _exact(tf_hi),
                    _exact(tf_lo), None if shift is None else tuple(map(_exact, shift)))
            if key_ not in made:
                made[key_] = _Lattice(veh_, dv, J, g_, f_, tun_, receptivity, tf_hi, tf_lo,
                                      dv_fine=dv_fine, shift=shift)
            return made[key_]

        lat_fav = lattice(vehicle, g_fav, tf_min, 0.0)
        lat_trac = [lat_fav] + [lattice(vehicle, g_, f_, 0.0)
                                for f_, g_ in tf_curve.items() if f_ != tf_min]
        lat_brk = {tf_: lattice(vehicle, g_brk, tf_, 0.0) for tf_ in {tf_min, tf_max}}
        for f_, g_ in tf_curve.items():  # the braking curves on the commonest tracks too
            if f_ not in lat_brk:
                lat_brk[f_] = lattice(vehicle, g_, f_, 0.0)
        mv = lat_fav.mv

        def curve_dist(cv, p_a, p_b, bad="B"):  # inf where the curve cannot make the change
            lo_, hi_ = np.minimum(p_a, p_b), np.maximum(p_a, p_b)
            return np.where(cv[bad][hi_] == cv[bad][lo_], cv["D"][hi_] - cv["D"][lo_], np.inf)

        if TRACTION_REACH and _fine(dv):  # full traction as far as each span reaches
            for k_ in _spans(long_span, 12):
                for lt in lat_trac:
                    dist_ = lt.trac["D"]
                    p_far = np.searchsorted(dist_, dist_[jj * mv] + k_ * self.ds * (1 - 1e-12),
                                            "right") - 1
                    d_far = np.minimum(p_far // mv, J - 1) - jj  # speed steps reached
                    for d_ in np.unique(d_far[d_far >= 1]).tolist():
                        j_idx = jj[d_far == d_]
                        add(j_idx, curve_dist(lt.trac, j_idx * mv, (j_idx + d_) * mv), d_)
        for d_ in sorted({int(round(x)) for x in np.geomspace(3, J, 40)}):
            j_idx = jj[jj + d_ < J]
            if j_idx.size:
                for lt in lat_trac:
                    add(j_idx, curve_dist(lt.trac, j_idx * mv, (j_idx + d_) * mv), d_)
                if lat_fav.el is not None and tf_min < 0:  # gaining speed under the brake
                    add(j_idx, curve_dist(lat_fav.el, j_idx * mv, (j_idx + d_) * mv,
                                          "bad_up"), d_)
                if lat_fav.aux is not None and tf_min < 0:  # ... at the auxiliaries' power
                    add(j_idx, curve_dist(lat_fav.aux, j_idx * mv, (j_idx + d_) * mv,
                                          "bad_up"), d_)
            j_idx = jj[jj - d_ >= 0]
            if j_idx.size:
                va_, vb_ = self.v[j_idx], self.v[j_idx - d_]
                add(j_idx, (va_**2 - vb_**2) / (2 * vehicle.decel_limit), -d_)
                for lb in lat_brk.values():
                    for cv in (lb.el, lb.aux):
                        if cv is not None:
                            add(j_idx, curve_dist(cv, j_idx * mv, (j_idx - d_) * mv,
                                                  "bad_dn"), -d_)

        slow = _spans(max_span, 12)
        ds_reach = float(np.max(self.section_ds))
        # every level's row of edges, in this order, each (k, d) kept where it first comes:
        # (a) every speed step within reach over one distance step
        hi_a = np.minimum(np.floor(np.sqrt(self.v**2 + 2 * a_up * ds_reach) / dv).astype(
            np.int64), J - 1) - jj
        lo_a = jj - np.ceil(np.sqrt(np.maximum(self.v**2 - 2 * a_dn * ds_reach, 0.0))
                            / dv).astype(np.int64)
        n_a = np.maximum(hi_a, 0) + np.maximum(lo_a, 0) + 1
        j_a = np.repeat(jj, n_a)
        parts = [(j_a, np.ones(j_a.size, dtype=np.int64),
                  np.arange(j_a.size) - np.repeat(np.cumsum(n_a) - n_a, n_a)
                  - np.repeat(np.maximum(lo_a, 0), n_a))]
        # (d) one speed step over k distance steps: the slow rates
        for k in slow:
            for d in ((1, -1, 2, -2) if k in (3, 5) else (1, -1)):
                parts.append((jj, np.full(J, k, dtype=np.int64), np.full(J, d, dtype=np.int64)))
        if extra:  # the edges of add, in the order of its calls
            j_x = np.concatenate([x[0] for x in extra])
            k_x = np.ceil(np.concatenate([x[1] for x in extra]) / self.ds - 1e-9)
            d_x = np.repeat(np.array([x[2] for x in extra], dtype=np.int64),
                            [x[0].size for x in extra])
            sel = np.isfinite(k_x) & (k_x > 1) & (k_x <= long_span)  # k = 1: edges (a)
            parts.append((j_x[sel], k_x[sel].astype(np.int64), d_x[sel]))
        ej = np.concatenate([p[0] for p in parts])
        ek = np.concatenate([p[1] for p in parts])
        ed = np.concatenate([p[2] for p in parts])
        keep = (ej + ed >= 0) & (ej + ed < J)
        ej, ek, ed = ej[keep], ek[keep], ed[keep]
        order = np.argsort(ej, kind="stable")  # by level, then as made
        ej, ek, ed = ej[order], ek[order], ed[order]
        code = (ej * (int(ek.max()) + 1) + ek) * (2 * J + 1) + ed + J
        _, first = np.unique(code, return_index=True)
        first = np.sort(first)
        ej, ek, ed = ej[first], ek[first], ed[first]
        # speed levels in blocks, each with the edge table padded to its own widest row (one
        # block on small grids, where numpy's per-call overhead outweighs the padding)
        counts = np.bincount(ej, minlength=J)
        self.blocks, start = [], 0
        for j in range(1, J + 1):
            if j == J or (J > 150 and counts[j] < 0.8 * counts[start:j].max()):
                self.blocks.append((start, j))
                start = j
        self.E = E = int(counts.max())
        K = np.ones((J, E), dtype=np.int64)
        D = np.zeros((J, E), dtype=np.int64)
        valid = np.zeros((J, E), dtype=bool)
        col = np.arange(ej.size) - (np.cumsum(counts) - counts)[ej]
        K[ej, col], D[ej, col], valid[ej, col] = ek, ed, True
        self.K, self.D, self.valid = K, D, valid
        self.counts = counts.astype(np.int64)  # edges of each speed level (the first ones)
        self.widths = [int(counts[a:b].max()) for a, b in self.blocks]
        self.kmax = int(K.max())
        self.offset = K * J + np.arange(J)[:, None] + D  # flat index step in the value array

        # ---- cost tables: one per distinct section (its step, track and none crossing it)
        sel = np.flatnonzero(valid)
        keys, self.table_track = {}, []
        self.stacked = []  # per table: (cost, time), each (realisation, J, E)
        lattices, geom = {}, None
        ja = np.broadcast_to(np.arange(J)[:, None], (J, E)).ravel()[sel]
        jb = np.clip(np.arange(J)[:, None] + D, 0, J - 1).ravel()[sel]
        sec_row = np.empty(len(n_cells), dtype=np.int64)
        for q in range(len(n_cells)):
            shift = None
            if self.merged[q] and self.bend:  # exact in z at the pieces' mean force
                lo_ = int(tp.index(bps[q] + 1e-9))
                hi_ = int(tp.index(bps[q + 1] - 1e-9))
                sl = slice(lo_, hi_ + 1)
                wt = np.minimum(tp.end[sl], bps[q + 1]) - np.maximum(tp.start[sl], bps[q])
                g_ = tp.gradient[sl][int(np.argmax(np.abs(tp.gradient[sl])))]
                shift = tuple(round(x, 9) for x in _shift_range(tp, bps[q], bps[q + 1], m))
                tkey = (round(float(tp.section_force[q]), 6), round(float(g_), 9),
                        float(np.average(tp.tunnel[sl], weights=wt)), None, None, shift)
            elif self.merged[q]:  # a run of short pieces: the costing lattice of its mix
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
                if tp.bent and tp.deviation[p0] > 0:  # a clothoid: its limits as above
                    shift = tuple(round(x, 9)
                                  for x in _shift_range(tp, bps[q], bps[q + 1], m))
                    tkey = tkey + (None, None, shift)
            # inside a clothoid the true acceleration is the lattice's minus dF / M_ef: the
            # rate limits tightened by the piece's largest deviation |dF| (track.py)
            lo_ = int(tp.index(bps[q] + 1e-9))
            hi_ = int(tp.index(bps[q + 1] - 1e-9))
            dev = (0.0 if tp.deviation is None
                   else round(float(np.max(tp.deviation[lo_:hi_ + 1])), 6))
            key = (round(float(self.section_ds[q]), 9),) + tkey + (dev,)
            if key not in keys:
                keys[key] = len(self.stacked)
                if tkey + (dev,) not in lattices:
                    veh_q = vehicle if dev == 0 else dataclasses.replace(
                        vehicle, accel_limit=vehicle.accel_limit - dev / m,
                        decel_limit=vehicle.decel_limit - dev / m)
                    lattices[tkey + (dev,)] = lattice(veh_q, tkey[1], tkey[0], tkey[2],
                                                      *tkey[3:5], shift=shift)
                lat = lattices[tkey + (dev,)]
                self.table_track.append((lat, float(self.section_ds[q])))
                d = (K * self.section_ds[q]).ravel()[sel]
                if geom is None:  # (the compiled tables make their sub-steps themselves)
                    geom = {} if lat.compiled else lat.geometry(ja * lat.mv, jb * lat.mv)
                parts = lat.tables(ja, jb, d, geom=geom)
                # the realisations' tables stacked (M, J, E)
                cf, tf_full = (np.full((len(parts), J * E), np.inf) for _ in range(2))
                for m_, (c_, t_) in enumerate(parts):
                    cf[m_, sel], tf_full[m_, sel] = c_, t_
                cf, tf_full = cf.reshape(-1, J, E), tf_full.reshape(-1, J, E)
                self.stacked.append((cf, tf_full))
            sec_row[q] = keys[key]
        self.row_of_stage = sec_row[self.section]
        self._cut = None  # (made on first use: cut)
        self.kept = None  # the tables of a pass solved with keep=True (deviations)

    def _bend_nodes(self, bps, n_cells, lim):
        """Nodes of sections holding a clothoid piece (speeds sqrt(z), z = v^2 + 2 psi / M_ef;
        :mod:`aalrt.driving.track`): feasible only where the true speed sqrt(z - 2 psi / M_ef)
        stays real and within the node's speed limit all along the section's edges (z is
        linear along an edge, so its bounds are its ends'; psi is taken at its extremes over
        the section). The run's two end nodes keep their boundary speeds (psi = 0 there)."""
        tp, m, N = self.track, self.vehicle.effective_mass_kg, self.N
        sh_lo, sh_hi = np.zeros(len(n_cells)), np.zeros(len(n_cells))
        for q in range(len(n_cells)):
            a_, b_ = float(bps[q]), float(bps[q + 1])
            sh_lo[q], sh_hi[q] = _shift_range(tp, a_, b_, m)
        sec = self.section
        lo = np.zeros(N + 1)
        hi = np.zeros(N + 1)
        lo[:-1], hi[:-1] = sh_lo[sec], sh_hi[sec]  # the section after each node ...
        lo[1:], hi[1:] = np.minimum(lo[1:], sh_lo[sec]), np.maximum(hi[1:], sh_hi[sec])
        v2 = self.v[None, :] ** 2
        ok = (v2 - lo[:, None] <= lim[:, None] ** 2 * (1 + 1e-12) + 1e-12) & (
            v2 >= hi[:, None] - 1e-12)
        ok[0], ok[N] = True, True
        self.node_ok &= ok

    def solve(self, lam, w_energy=1.0, keep=False, window=None):
        """One backward DP pass minimising w_energy * cost + lam * time.

        Returns (path as list of (i, j, k, d, mode), objective). ``keep``: store the value
        function, the policy and the policy's time-to-go for :meth:`deviations`. ``window``:
        (lo, hi), the speed levels lo[i] <= j <= hi[i] of stage i the pass visits (the
        others: value inf), by default every level."""
        N, J = self.N, self.J
        if window is None:
            window = self.full_window()
        lo, hi = window
        V = np.full((N + 1 + self.kmax) * J, np.inf)
        V[N * J + self.j_end] = 0.0
        choice = np.zeros((N, J), dtype=np.int32)
        rows = self.row_of_stage
        ok = self.node_ok
        masked = ~ok.all(axis=1)
        if _dp_kernel.enabled():  # the same pass compiled (aalrt.driving.kernel), bit for bit
            R = len(self.stacked)
            Wst, fst = np.empty((R, J, self.E)), np.empty((R, J, self.E), dtype=np.int64)
            Tst = np.empty((R, J, self.E)) if keep else np.empty((R, 1, 1))
            for r_, (Cs, Ts) in enumerate(self.stacked):  # each edge's best realisation
                _dp_kernel.best_mode(Cs, Ts, float(lam), float(w_energy), keep, Wst[r_],
                                     fst[r_], Tst[r_])
            if getattr(self, "offset32", None) is None:  # narrower copies: less memory
                self.offset32, self.K32 = self.offset.astype(np.int32), self.K.astype(np.int32)
            _dp_kernel.backward(V, Wst, self.offset32, self.counts, self.K32, rows,
                                self.remaining, self.kmax, ok, masked, N, J, choice, lo, hi)
            return self._finish(V, choice, list(fst), keep, lam, Wst, window,
                                Tst if keep else None)
        W, fast = [], []
        for Cs, Ts in self.stacked:  # the best realisation of each edge at this multiplier
            ws = w_energy * Cs + lam * Ts if lam else w_energy * Cs
            f = np.argmin(ws, axis=0)
            W.append(np.take_along_axis(ws, f[None], 0)[0])
            fast.append(f)
        blocks = []  # (a, b, offsets, cost tables) per block of speed levels
        for (a, b), w in zip(self.blocks, self.widths, strict=True):
            blocks.append((a, b, np.ascontiguousarray(self.offset[a:b, :w]),
                           [np.ascontiguousarray(t[a:b, :w]) for t in W],
                           np.arange(b - a) * w))
        rem, cut = self.remaining, self.cut
        for i in range(N - 1, -1, -1):
            base = i * J
            masks = cut.get(int(rem[i]))
            lo_i, hi_i = int(lo[i]), int(hi[i]) + 1
            for q, (a, b, off, Wb, flat) in enumerate(blocks):
                x, y = max(a, lo_i) - a, min(b, hi_i) - a  # the window's rows of the block
                if x >= y:
                    continue
                if x == 0 and y == b - a:
                    cand = Wb[rows[i]] + V[base + off]
                    if masks is not None:
                        cand[masks[q]] = np.inf
                else:
                    cand = Wb[rows[i]][x:y] + V[base + off[x:y]]
                    if masks is not None:
                        cand[masks[q][x:y]] = np.inf
                arg = cand.argmin(axis=1)
                V[base + a + x:base + a + y] = cand.ravel()[flat[:y - x] + arg]
                choice[i, a + x:a + y] = arg
            if masked[i]:  # nodes over a speed limit (and the ends' nonzero speeds)
                V[base:base + J][~ok[i]] = np.inf
        return self._finish(V, choice, fast, keep, lam, np.stack(W) if keep else None,
                            window)

    @property
    def cut(self):
        """The numpy pass's masks of the edges that would leave their section (near its
        end), masked in every pass: remaining cells r < kmax -> per block, K > r (the
        compiled pass compares K with the remaining cells itself)."""
        if self._cut is None:
            self._cut = {r_: [np.ascontiguousarray(self.K[a_:b_, :w] > r_)
                              for (a_, b_), w in zip(self.blocks, self.widths, strict=True)]
                         for r_ in np.unique(self.remaining[self.remaining
                                                            < self.kmax]).tolist()}
        return self._cut

    @property
    def tables(self):
        """Per table, per realisation: (cost [J], time [s]) of every edge (J, E), views of
        :attr:`stacked`."""
        return [list(zip(Cs, Ts, strict=True)) for Cs, Ts in self.stacked]

    def full_window(self):
        """Every speed level at every stage: (lo, hi) for :meth:`solve`."""
        if getattr(self, "_full_window", None) is None:
            self._full_window = (np.zeros(self.N + 1, dtype=np.int64),
                                 np.full(self.N + 1, self.J - 1, dtype=np.int64))
        return self._full_window

    def _finish(self, V, choice, fast, keep, lam, Wst, window, Tst=None):
        """:meth:`solve` after the backward pass: the policy's time-to-go (``keep``, in the
        pass's window; ``Tst``: the best realisations' times, where made already) and the
        path from the start node."""
        N, J, rows = self.N, self.J, self.row_of_stage
        lo, hi = window
        obj = V[self.j_start]
        if not np.isfinite(obj):
            raise ValueError(
                f"no feasible trajectory for run {self.segment.label} on the grid "
                f"ds={self.ds:.3g} m, dv={self.dv:.3g} m/s: the grid is too coarse to "
                f"represent the run (or the vehicle cannot drive it)")
        if keep:
            if Tst is None:
                Tst = np.stack([np.take_along_axis(Ts, f[None], 0)[0]
                                for (_Cs, Ts), f in zip(self.stacked, fast, strict=True)])
            # time-to-go under the policy, stage by stage
            tpol = np.full_like(V, np.inf)
            tpol[N * J + self.j_end] = 0.0
            if _dp_kernel.enabled():
                _dp_kernel.time_to_go(tpol, Tst, self.K, self.D, rows, choice, N, J, lo, hi)
            else:
                for i in range(N - 1, -1, -1):
                    jj = np.arange(lo[i], hi[i] + 1)
                    e = choice[i, lo[i]:hi[i] + 1]
                    nxt = (i + self.K[jj, e]) * J + jj + self.D[jj, e]
                    tpol[i * J + lo[i]:i * J + hi[i] + 1] = Tst[rows[i]][jj, e] + tpol[nxt]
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
            blocks = lat.rows(j, j + d, k * ds_sec, mode, pre=pre.get(n))
            s0 = float(self.s[i])
            for a, b, u, x, e in blocks:
                sa.append(s0 + a)
                sb.append(s0 + b)
                va.append(u)
                vb.append(x)
                parts.append(e)
                approx.append(np.full(a.size, lat.approx))
                elen.append(np.full(a.size, k * ds_sec))
            sb[-1][-1] = float(self.s[i + k])  # the edge's last row ends on its node exactly
        sa, sb, va, vb, approx, elen = map(np.concatenate, (sa, sb, va, vb, approx, elen))
        e = {key: np.concatenate([p[key] for p in parts]) for key in parts[0]}
        if self.track.bent:  # rows through clothoids: in true speeds, costed as they are
            sa, sb, va, vb, e, approx, elen = _unbend(self.vehicle, self.segment, self.track,
                                                      sa, sb, va, vb, e, approx, elen,
                                                      self.receptivity)
        if approx.any():  # rows in merged sections: re-costed on the pieces as they are
            ex = _exact_rows(self.vehicle, self.track, sa[approx], sb[approx], va[approx],
                             vb[approx], self.receptivity)
            for key in e:
                e[key][approx] = ex[key]
        e["accel"] = (vb**2 - va**2) / (2 * (sb - sa))
        return e, _steps_frame(self.vehicle, e, sa, sb, va, vb, self.ds, self.dv, elen)

    def totals(self, path):
        """(time [s], cost [J]) of a path, summed from the edge tables (the numbers the DP
        minimised; :meth:`evaluate` recomputes them piece by piece, equal to round-off)."""
        t = c = 0.0
        rows = self.row_of_stage
        for (i, j, e), (*_, mode) in zip(self._edge_index(path), path, strict=True):
            c_tab, t_tab = self.stacked[rows[i]]
            c += float(c_tab[mode, j, e])
            t += float(t_tab[mode, j, e])
        return t, c


REALISATIONS = ("constant rate", "limit rate", "electric limit", "auxiliaries' power")
"""How an edge is driven (``mode`` 0, 1, 2, 3): at constant acceleration; at the limit rate
(full traction along the tractive-effort curve, then holding v_b; or holding v_a, then
braking at the deceleration limit); braking along the electric brake's limit (holding v_a,
then the electric brake at its power/adhesion limit down to v_b, no friction); braking with
the electric brake at the auxiliaries' power, P_el = P_aux (the kink of the cost where
regenerated energy beyond the auxiliaries' draw is worth only the receptivity; only at
receptivity below 1, under the ``"constant"`` and ``"physical"`` models, whose P_el(F, v)
inverts in closed form)."""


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


BEND_STEP_M = 0.5
"""Longest row of a path inside a clothoid as reported (:func:`_unbend`): the true motion,
v^2 = z - 2 psi(s) / M_ef with z linear along each edge, in rows with v^2 linear of at most
this length (the curve force varies by about 6 N along one on the example line's clothoids,
so costing such a row at its midpoint force is exact to well under a joule). [m]"""


def _unbend(vehicle, segment, tp, sa, sb, va, vb, e, approx, elen, receptivity):
    """The rows of a path that run through clothoid pieces, whose DP speeds are sqrt(z)
    (z = v^2 + 2 psi / M_ef, :mod:`aalrt.driving.track`), as rows in true speeds: each cut at
    the track's breakpoints and, inside a clothoid piece, into rows of at most
    :data:`BEND_STEP_M`, every part costed by :func:`edge_energy` with the track force at its
    midpoint (sub-steps of at most :data:`DV_SUB`). Other rows are returned as they are."""
    m = vehicle.effective_mass_kg
    bent = np.flatnonzero(tp.deviation > 0)
    lo_b, hi_b = tp.start[bent], tp.end[bent]
    csum = np.r_[0, np.cumsum(tp.deviation > 0)]  # bent pieces up to each piece
    p_lo = tp.index(sa)
    p_hi = np.maximum(tp.index(sb - 1e-9 * np.maximum(1.0, np.abs(sb))), p_lo)
    hit = (csum[p_hi + 1] - csum[p_lo] > 0) & (sb > sa)
    if not hit.any():
        return sa, sb, va, vb, e, approx, elen
    cuts, owner = [], []
    for r in np.flatnonzero(hit).tolist():
        a, b = float(sa[r]), float(sb[r])
        x = [a, b] + [float(y) for y in tp.start if a < y < b]
        for p in bent[(lo_b < b) & (hi_b > a)].tolist():
            c0, c1 = max(a, float(tp.start[p])), min(b, float(tp.end[p]))
            n = max(int(math.ceil((c1 - c0) / BEND_STEP_M - 1e-9)), 1)
            x += np.linspace(c0, c1, n + 1).tolist()
        x = np.unique(np.asarray(x))
        x = x[np.r_[True, np.diff(x) > 1e-9 * max(1.0, b - a)]]
        x[0], x[-1] = a, b
        cuts.append(x)
        owner.append(np.full(x.size - 1, r))
    parent = np.concatenate(owner)
    xa = np.concatenate([x[:-1] for x in cuts])
    xb = np.concatenate([x[1:] for x in cuts])
    length = np.where(sb > sa, sb - sa, 1.0)[parent]

    def speed(x):  # the true speed: z linear along the row, minus 2 psi / M_ef
        z = va[parent] ** 2 + (vb[parent] ** 2 - va[parent] ** 2) * (x - sa[parent]) / length
        return np.sqrt(np.maximum(z - 2.0 * tp.psi(x) / m, 0.0))

    ua, ub = speed(xa), speed(xb)
    mid = 0.5 * (xa + xb)
    idx = tp.index(mid)
    in_bent = tp.deviation[idx] > 0
    rad = np.broadcast_to(np.asarray(segment.radius_at(mid), dtype=float), mid.shape)
    tf = np.where(in_bent,
                  np.asarray(grade_resistance(tp.gradient[idx], vehicle), dtype=float)
                  + _curve_force(rad, vehicle), tp.force[idx])
    ex = edge_energy(vehicle, ua, ub, xb - xa, tp.gradient[idx], tf, receptivity, n_sub=N_SUB,
                     tunnel_fraction=tp.tunnel[idx], check=False, dv_sub=DV_SUB)
    keep = np.flatnonzero(~hit)
    # the rows in order along the path: kept rows and the parts of the cut ones
    order_key = np.r_[keep.astype(float), parent + (np.arange(parent.size) + 1.0)
                      / (parent.size + 2.0)]
    order = np.argsort(order_key, kind="stable")
    cat = {}
    for key in e:
        part = ex[key] if key in ex else np.zeros(parent.size)
        cat[key] = np.r_[np.asarray(e[key], dtype=float)[keep], part][order]
    new = (np.r_[sa[keep], xa][order], np.r_[sb[keep], xb][order], np.r_[va[keep], ua][order],
           np.r_[vb[keep], ub][order], cat, np.r_[approx[keep], np.zeros(parent.size,
                                                                         bool)][order],
           np.r_[elen[keep], elen[parent]][order])
    return new


def _edge_tables(vehicle, va, vb, d, gradient_deg, track_force_N, receptivity, valid, *,
                 dv):
    """(cost, time) of every edge under each realisation of :data:`REALISATIONS` on a
    constant track (gradient, track force) (inf where infeasible or not ``valid``), costed on
    the lattice of the speed grid of step ``dv`` (:class:`_Lattice`; the speeds must be on
    that grid): a list of (cost [J], time [s]) pairs, one per realisation (three; four at
    receptivity below 1)."""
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
DV_FINE = 0.01
"""Largest speed step of the costing lattice (:class:`_Lattice`): every edge is integrated in
sub-steps bounded by lattice speeds, each with its forces, limits and power at the sub-step's
mean speed, and the limit curves are made of lattice pieces, each at the lowest rate the
limits allow over it (so that the curve is within them all along). The finer the lattice,
the less the full-traction and electric-brake curves fall short of the limits: 0.05 m/s left
the DP +0.17 % of the traction energy above the converged NLP on the level run at 1 m /
0.05 m/s (constant model, 85 s), 0.01 m/s (with :data:`LONG_SPAN`) +0.07 % (issue 18). [m/s]"""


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
                 receptivity, tf_max=None, tf_min=None, dv_fine=None, shift=None):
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
            if shift is not None:  # a bent merged section: the limits at their lowest over
                # the true speeds sqrt(x^2 - 2 psi / M_ef) (both monotone or unimodal in v,
                # so the lowest is at one end of the range)
                # ... less the resistance's excess over its value at x (taken for the motion)
                # at the other true speeds: the wheel force the true motion needs is the
                # lattice's plus R(v) - R(x)
                for v_ in (np.sqrt(np.maximum(x**2 - shift[1], 0.0)),
                           np.sqrt(np.maximum(x**2 - shift[0], 0.0))):
                    d_r = _resistance(v_, vehicle, self.tunnel) - r
                    ft = np.minimum(ft, tractive_effort(v_, self.gradient, vehicle)
                                    - np.maximum(d_r, 0.0))
                    if vehicle.regen_model != "wang_rakha":
                        fe = np.minimum(fe, electric_brake_limit(v_, self.gradient, vehicle)
                                        - np.maximum(-d_r, 0.0))
                fe = np.maximum(fe, 0.0)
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
            self.el = self._curve(u_e, v_e, d_e, a_e == 0, kink=True)
            bad = self.el["bad"]
            self.el["bad_dn"] = np.r_[0, np.cumsum(bad | ~dn)]
            self.el["bad_up"] = np.r_[0, np.cumsum(bad | ~upw)]
        else:
            self.el = None
        # the electric brake at the auxiliaries' power (P_el = P_aux at each piece's mean
        # speed): where regenerated energy beyond the auxiliaries' draw is worth only the
        # receptivity (< 1), the cost has a kink at P_el = P_aux and the optimum follows it
        # (issue 18: on the descent at receptivity 0 the DP was ~10 % of the traction energy
        # above the NLP without this arc, on every grid)
        self.aux = None
        p_aux = float(vehicle.aux_power_W)
        if (self.el is not None and self.receptivity < 1.0 and p_aux > 0
                and vehicle.regen_model in ("constant", "physical")):
            f_x = electric_force_for_power(p_aux, c, vehicle)
            a_x = (f_x + Rc + self.tf) / m  # deceleration: > 0 slowing, < 0 gaining speed
            bad_x = ~np.isfinite(f_x) | (f_x > FEc * (1 + 1e-12)) | (a_x == 0) | (
                a_x > vehicle.decel_limit) | (a_x < -vehicle.accel_limit)
            a_x = np.where(bad_x, 1.0, a_x)
            dn_x, up_x = a_x > 0, a_x < 0
            d_x = dw2 / (2 * np.abs(a_x))
            u_x, v_x = np.where(dn_x, w[1:], w[:-1]), np.where(dn_x, w[:-1], w[1:])
            if np.any(~bad_x):
                self.aux = self._curve(u_x, v_x, d_x, bad_x, kink=True)
                bad = self.aux["bad"]
                self.aux["bad_dn"] = np.r_[0, np.cumsum(bad | ~dn_x)]
                self.aux["bad_up"] = np.r_[0, np.cumsum(bad | ~up_x)]

    def _step(self, u, w, d, look, idx=None, changes=None):
        """_uniform_step on sub-steps (u -> w over d) with the lookups ``look`` (at the
        positions ``idx`` of the lookup arrays, or the arrays as they are); ``changes``: the
        running resistance's and the electric brake limit's changes along each sub-step, for
        the force's sign change and the limit's crossing inside it
        (:func:`aalrt.driving.edge.sign_split`, :func:`~aalrt.driving.edge.limit_split`; None:
        the forces constant along it)."""
        lk = look if idx is None else tuple(x[idx] for x in look)
        return _uniform_step(self.vehicle, u, w, d, self.gradient, self.tf, self.receptivity,
                             self.tunnel, True, lookups=lk, changes=changes)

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

    def _curve(self, u, w, d, bad, kink=False):
        """Pieces of a limit curve (u -> w over d, lookups at the pieces' mean speeds):
        energies per piece and their cumulative sums along the lattice. ``kink``: at
        receptivity below 1, the auxiliaries' share of the regenerated energy integrated
        along each piece (:meth:`_kink`), not taken at its mean power."""
        fin = np.isfinite(d)
        e = self._step(u, w, np.where(fin, d, 0.0), self.mid)
        bad = bad | ~fin | ~e["ok"]
        if kink and self.receptivity < 1.0:
            e = self._kink(e, u, w, np.where(fin & ~bad, d, 0.0))
        if self.approx:
            bad |= ~self._limits_ok(u, w, np.where(fin, d, 0.0), self.mid)
        out = dict(piece=e, u=u, w=w, d=np.where(fin, d, np.inf), bad=bad)
        cost = e["traction_work"] / self.vehicle.transfer_efficiency - e["used"]
        for key, val in (("D", out["d"]), ("T", e["dt"]), ("C", cost)):
            out[key] = np.r_[0.0, np.cumsum(np.where(bad, 0.0, val))]
        out["B"] = np.r_[0, np.cumsum(bad)]
        return out

    def _kink(self, e, u, w, d):
        """The energies ``e`` of pieces u -> w over d (:meth:`_step`, forces at the mean
        speed) with the auxiliaries' share of their regenerated energy integrated along
        each piece, not taken at its mean power.

        On a piece (v^2 linear in s, so v linear in t; the piece's wheel force, hence its
        electric force F_e) the regenerated power P_el(v) of the ``"constant"`` and
        ``"physical"`` models is affine in v, hence in t, from P_el(u) to P_el(w) (where
        neither is cut at 0 by the physical model's no-load loss; there, as before). The
        auxiliaries take min(P_el, P_aux) and the line the rest, worth only the receptivity:
        the energy above P_aux is (P_hi - P_aux)^2 / (2 (P_hi - P_lo)) dt where the piece
        crosses P_aux (P_lo < P_aux < P_hi), all of (P_mean - P_aux) dt where it lies above.
        The pieces of the auxiliaries'-power curve (realisation 3, :data:`REALISATIONS`) are
        at P_aux at their mean speed, so each crosses it, and one costed at its mean power
        alone took all its energy as served to the auxiliaries: on Legehar -> Meskel
        square-1 at 127 s and receptivity 0 (default grid, physical model), whose train
        creeps down the 48 per mille descent at ~2.2 m/s on pieces up to 25 m long (the
        power +-0.2 % along each), the DP reported 1.45 kJ less than its path re-costed
        every 0.1 m (3.4 % of its 43 kJ of traction; 39 J with this, and its re-costed
        energy 0.85 kJ lower: the honest costs chose a better path). [J]"""
        veh = self.vehicle
        ok = e["ok"] & (d > 0) & np.isfinite(e["dt"]) & (e["dt"] > 0)
        if not ok.any():
            return e
        f_e = e["electric_force"]
        brake = np.maximum(-e["force"], 0.0)
        with np.errstate(divide="ignore", invalid="ignore"):
            decel = np.maximum(-(w**2 - u**2) / (2 * np.where(d > 0, d, 1.0)), 0.0)
            p_u = regen_power(f_e, brake, u, decel, veh)
            p_w = regen_power(f_e, brake, w, decel, veh)
            lo, hi = np.minimum(p_u, p_w), np.maximum(p_u, p_w)
            p_aux = float(veh.aux_power_W)
            dt = np.where(ok, e["dt"], 0.0)
            # affine only where neither end is cut at 0 (the physical model's no-load loss
            # at the lowest speeds): elsewhere the mean power as before
            p_mean = e["regen"] / np.where(dt > 0, dt, 1.0)
            ok &= np.abs(0.5 * (p_u + p_w) - p_mean) <= 1e-9 * np.abs(p_mean)
            above = np.where(lo >= p_aux, e["regen"] - p_aux * dt,
                             np.where(hi <= p_aux, 0.0, (hi - p_aux) ** 2
                                      / (2 * np.where(hi > lo, hi - lo, 1.0)) * dt))
        above = np.where(ok, np.clip(above, 0.0, None), 0.0)
        out = dict(e)
        out["aux_served"] = np.where(ok, e["regen"] - above, e["aux_served"])
        out["to_line"] = np.where(ok, above, e["to_line"])
        out["used"] = np.where(ok, out["aux_served"] + self.receptivity * above, e["used"])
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
        # the running resistance at its distance mean along each sub-step, the mean of its
        # ends (v^2 linear in s: exact for the C v^2 term, B v as at the mid speed); at the
        # mid speed alone C v^2 fell short by C (w - u)^2 / 4 (0.01 N on a 0.05 m/s
        # sub-step of the intercity train: 0.33 kJ over its 48.5 km, issue 18)
        Rn, FTn, FEn = self.node
        look = (0.5 * (Rn[b0] + Rn[b1]),) + look[1:]
        if not full:
            return self._mode0_fast(parent, first, u, x, dd, look, b0, b1, pa, pb, L)
        e = self._step(u, x, dd, look, changes=(Rn[b1] - Rn[b0], FEn[b1] - FEn[b0]))
        # traction within the tractive effort at both ends of each sub-step too (the power
        # limit bends over a sub-step of DV_SUB_HIGH)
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
        """Whether :meth:`mode0`'s tables are compiled (:mod:`aalrt.driving.kernel`: numba
        present, and a regeneration model without ``exp``)."""
        return _dp_kernel.enabled() and self.vehicle.regen_model in _dp_kernel.MODEL_CODES

    def _mode0_compiled(self, pa, pb, L, geom=None):
        """:meth:`_mode0_fast` compiled (:func:`aalrt.driving.kernel.mode0_table`, the same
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
        # the energies with the force's sign change inside each sub-step (sign_split) and the
        # braking force's crossing of the electric brake's limit (limit_split)
        d_r = Rn[b1] - Rn[b0]
        trac, brake, share = sign_split(force, np.abs(d_r))
        if veh.regen_model == "wang_rakha":
            f_e = brake
        else:
            FEn = self.node[2]
            f_e = limit_split(brake, f_lim, d_r + (FEn[b1] - FEn[b0]))
        vm = 0.5 * vsum
        p_el = regen_power(f_e, brake, vm, np.maximum(-a, 0.0), veh)
        aux = np.minimum(p_el, veh.aux_power_W)
        used = aux + self.receptivity * (p_el - aux)
        with np.errstate(invalid="ignore"):
            cost = trac * dd / veh.transfer_efficiency - np.where(np.isfinite(dt),
                                                                  used * (dt * share), 0.0)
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
        """Realisations 1, 2 and, where the lattice has the auxiliaries' curve, 3
        (:data:`REALISATIONS`) of edges pa -> pb over L: (cost, time) pairs, inf where
        infeasible (and where pa == pb)."""
        if _dp_kernel.enabled():  # the same compiled (aalrt.driving.kernel), bit for bit
            return self._limit_modes_compiled(pa, pb, L)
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
        # 3: the electric brake at the auxiliaries' power (only where it exists: receptivity
        # below 1, :attr:`aux`), the same way
        curves = [self.el] if self.aux is None else [self.el, self.aux]
        for el in curves:
            if el is None:
                out.append((np.full(pa.shape, np.inf), np.full(pa.shape, np.inf)))
                continue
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

    def _limit_modes_compiled(self, pa, pb, L):
        """:meth:`limit_modes` compiled (:func:`aalrt.driving.kernel.limit_table`)."""
        pa, pb = (np.ascontiguousarray(x, dtype=np.int64) for x in (pa, pb))
        L = np.ascontiguousarray(np.broadcast_to(np.asarray(L, dtype=float), pa.shape))
        tr, de, h = self.trac, self.dec, self.hold
        curves = [c for c in ((self.el,) if self.aux is None else (self.el, self.aux))
                  if c is not None]
        rows = 2 if self.aux is None else 3
        cost, t = np.full((rows, pa.size), np.inf), np.full((rows, pa.size), np.inf)
        arrays = [(c["D"], c["C"], c["T"], c["bad_dn"], c["bad_up"]) for c in curves]
        arrays += [arrays[0] if arrays else (tr["D"], tr["C"], tr["T"], tr["B"], tr["B"])] * (
            2 - len(arrays))  # (unused where n_el says so)
        _dp_kernel.limit_table(pa, pb, L, tr["D"], tr["B"], tr["C"], tr["T"], de["D"], de["B"],
                               de["C"], de["T"], len(curves), *arrays[0], *arrays[1],
                               h["traction_work"], h["used"], h["dt"], h["ok"],
                               float(self.vehicle.transfer_efficiency), cost, t)
        return [(cost[m], t[m]) for m in range(rows)]

    def tables(self, ja, jb, L, geom=None):
        """(cost, time) of edges between speed levels ja -> jb over L under the three
        realisations; ``geom``: :meth:`geometry` of the edges, reused across tables."""
        pa, pb = ja * self.mv, jb * self.mv
        return [self.mode0(pa, pb, L, geom=geom)] + self.limit_modes(pa, pb, L)

    # ---------------------------------------------------------- a path's rows
    def rows(self, ja, jb, L, mode, pre=None):
        """The motion of one edge as rows, each with v^2 linear in s, in order along the
        edge, in blocks of rows: (s_start, s_end relative to the edge, v_start, v_end,
        energies dict), each an array over the block's rows; ``pre``: the energies of a
        constant-acceleration edge, costed already (:meth:`mode0`)."""
        pa, pb = int(ja) * self.mv, int(jb) * self.mv
        L = float(L)
        w = self.w
        rows = []

        def one(a, b, u, x, e):  # a block of one row
            rows.append((np.array([a], dtype=float), np.array([b], dtype=float),
                         np.array([u], dtype=float), np.array([x], dtype=float),
                         {k: np.array([v], dtype=float) for k, v in e.items()}))

        def hold(p, a, b):
            if b - a > 1e-9 * L:
                h = {k: np.asarray(v)[p] for k, v in self.hold.items()}
                e = {k: h[k] * (b - a) for k in _ENERGY_KEYS}
                e["dt"] = h["dt"] * (b - a)
                for k in ("force", "electric_force", "friction_force"):
                    e[k] = h[k]
                one(a, b, w[p], w[p], e)

        keys = _ENERGY_KEYS + ("force", "electric_force", "friction_force")

        def curve(cv, ps, a0):  # the pieces ps of a limit curve, the lookups in one go
            ps = np.asarray(ps, dtype=np.int64)
            if ps.size == 0:
                return a0
            cols = {k: np.asarray(cv["piece"][k], dtype=float)[ps] for k in keys}
            ds_, us, ws = (np.asarray(cv[k], dtype=float)[ps] for k in ("d", "u", "w"))
            # consecutive pieces at the same rate (the acceleration or deceleration limit) are
            # one motion with v^2 linear in s: one row (exact, and no rows of a few micrometres
            # at low speed, whose accelerations the rounding of their positions would blur)
            acc = (ws**2 - us**2) / (2 * ds_)
            new = np.r_[True, np.abs(np.diff(acc)) > 1e-12 * np.maximum(np.abs(acc[1:]), 1e-9)]
            first = np.flatnonzero(new)
            last = np.r_[first[1:] - 1, ps.size - 1]
            ends = np.cumsum(ds_)[last]
            starts = np.r_[0.0, ends[:-1]]
            sums = {k: np.add.reduceat(cols[k], first) for k in _ENERGY_KEYS}
            for k in ("force", "electric_force", "friction_force"):
                sums[k] = np.add.reduceat(cols[k] * ds_, first) / (ends - starts)
            rows.append((a0 + starts, a0 + ends, us[first], ws[last], sums))
            return a0 + float(ends[-1])

        if mode == 0 or pa == pb:
            if pre is None:
                e = self.mode0(np.array([pa]), np.array([pb]), np.array([L]), full=True)
                pre = {k: float(v[0]) for k, v in e.items() if k != "ok"}
            one(0.0, L, w[pa], w[pb], pre)
        elif mode == 1 and pb > pa:
            end = curve(self.trac, range(pa, pb), 0.0)
            hold(pb, end, L)
        elif mode == 1:
            r = float(self._rest(L, self.dec["D"][pa] - self.dec["D"][pb]))
            hold(pa, 0.0, r)
            curve(self.dec, range(pa - 1, pb - 1, -1), r)
        elif pb < pa:  # electric limit (mode 2) or auxiliaries' power (3), slowing
            cv = self.el if mode == 2 else self.aux
            r = float(self._rest(L, cv["D"][pa] - cv["D"][pb]))
            hold(pa, 0.0, r)
            curve(cv, range(pa - 1, pb - 1, -1), r)
        else:  # the same, gaining speed
            cv = self.el if mode == 2 else self.aux
            end = curve(cv, range(pa, pb), 0.0)
            hold(pb, end, L)
        # close the last row on the edge's end exactly
        rows[-1][1][-1] = L
        return rows


def _graph(vehicle, segment, receptivity, ds, dv, max_span, regen_model, v_start=0.0,
           v_end=0.0):
    if regen_model is not None and regen_model != vehicle.regen_model:
        vehicle = dataclasses.replace(vehicle, regen_model=regen_model)
    return _Graph(vehicle, segment, ds, dv, receptivity, max_span, v_start=v_start,
                  v_end=v_end)
