"""The track of one run as pieces of constant properties, for the exact costing of the
optimal-driving DP (:mod:`aalrt.driving`), and the package's fine re-costing of a driven path.

A run's track (``segment.gradient_at``, ``radius_at``, ``in_tunnel_at``) is piecewise: the
gradient is constant between the section starts of its profile, the curvature constant or
linear (clothoids), a tunnel starts and ends. :func:`track_pieces` cuts the run at every
such breakpoint (and a clothoid into pieces of at most ``CLOTHOID_PIECE_M``) into pieces on
which the grade force and the tunnel flag are constant and the curve force is taken at its
mean over the piece (exact on straight track and circular curves). An edge of the DP that
crosses breakpoints is split there (:func:`split_on_track`) and each part is costed with its
own track force, so a wheel force that changes sign inside an edge is costed by traction on
one side and braking on the other.

Inside a clothoid the curve force F_c(s) varies along the piece. It is a force of position
alone, so its deviation from the piece's mean, dF(s) = F_c(s) - mean, has a potential
psi(s) = integral of dF from the piece's start (zero at both ends of the piece,
:meth:`TrackPieces.psi`). The DP works there in the speed coordinate z = v^2 + 2 psi(s) / M_ef
(M_ef the effective mass): a motion with z linear in s between two nodes has the wheel force,
and so the energy, of the same motion on a track of constant force (the piece's mean) -- the
deviation goes into kinetic energy, as on a hill -- so the DP's tables, costed at the mean, are
exact for it (the speed-dependent terms aside, taken at sqrt(z), within about 0.01 m/s of the
speed). The driven path is reported in true speeds, v^2 = z - 2 psi(s) / M_ef
(:data:`CLOTHOID_BEND`; ``False``: the former costing, the mean force with v^2 linear, kept for
the benchmark ``benchmarks/clothoid.py``).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from ..physics.resistance import curve_resistance, grade_resistance
from .edge import V_LOW

CLOTHOID_PIECE_M = 50.0
"""Longest piece of a clothoid (curvature linear in s) over which the DP's tables take the
curve force at its mean (the force varies by a few per cent of a kN along such a piece; the
deviation is exact as the potential psi, :data:`CLOTHOID_BEND`). [m]"""

CLOTHOID_BEND = True
"""Cost motions inside clothoids exactly in the coordinate z = v^2 + 2 psi(s) / M_ef (module
docstring); ``False``: the curve force at the piece's mean with v^2 linear in s (the costing
before, cheaper than the path really costs by up to 0.68 % of the traction energy on Ridge ->
Market of ``data/lines/example_ttobench.json``). [-]"""

PSI_STEP_M = 0.25
"""Step of the tabulated potential psi inside a clothoid piece (3-point Gauss-Legendre on each
step, linear interpolation between steps: psi within about 0.1 J of its integral). [m]"""


_GAUSS_T = np.array([-math.sqrt(0.15), 0.0, math.sqrt(0.15)])  # offsets from a step's middle
_GAUSS_W = np.array([5.0, 8.0, 5.0]) / 18.0  # their weights (of the step's length)


@dataclass(frozen=True)
class TrackPieces:
    """Pieces of constant track along one run.

    Attributes
    ----------
    start, end : numpy.ndarray
        Piece bounds, contiguous from 0 to the run's length. [m]
    force : numpy.ndarray
        Grade plus curve resistance on each piece (curve: the piece's mean). [N]
    gradient : numpy.ndarray
        Gradient on each piece. [degree]
    tunnel : numpy.ndarray
        1.0 on pieces inside a tunnel, else 0.0. [-]
    deviation : numpy.ndarray
        Largest |curve force - its mean| on each piece (0 outside clothoids). [N]
    psi_x, psi_v : numpy.ndarray
        Positions [m] and values [J] of the potential psi of the curve force's deviation from
        each clothoid piece's mean (module docstring), linear between them, zero outside;
        with the DP grid's merged sections' potentials added (:func:`bend_sections`).
    section_force : numpy.ndarray or None
        The mean track force of each merged section of the DP's grid, NaN for the others
        (:func:`bend_sections`; None: not made for a grid). [N]
    """

    start: np.ndarray
    end: np.ndarray
    force: np.ndarray
    gradient: np.ndarray
    tunnel: np.ndarray
    deviation: np.ndarray | None = None
    psi_x: np.ndarray | None = None
    psi_v: np.ndarray | None = None
    section_force: np.ndarray | None = None

    @property
    def n(self) -> int:
        return len(self.start)

    @property
    def bent(self) -> bool:
        """Whether any piece has a curve force varying along it (psi not zero)."""
        return self.psi_x is not None and self.psi_x.size > 0

    def psi(self, s):
        """The potential psi at positions s (0 outside clothoid pieces). [J]"""
        s = np.asarray(s, dtype=float)
        if not self.bent:
            return np.zeros(s.shape)
        return np.interp(s, self.psi_x, self.psi_v, left=0.0, right=0.0)

    def index(self, s):
        """Index of the piece holding each position s (right-continuous). [-]"""
        return np.clip(np.searchsorted(self.start, s, side="right") - 1, 0, self.n - 1)


def track_pieces(segment, vehicle) -> TrackPieces:
    """Cut the run at every breakpoint of its track (gradient, curvature, tunnels)."""
    L = float(segment.length_m)
    prof = getattr(segment, "profile", None)
    cuts = [0.0, L]
    clothoids = []
    if prof is not None:
        cuts += prof.gradient[:, 0].tolist() + prof.curvature[:, 0].tolist()
        if prof.tunnels.size:
            cuts += prof.tunnels[:, 0].tolist() + prof.tunnels[:, 1].tolist()
        c = prof.curvature
        ends = np.r_[c[1:, 0], L]
        for k in range(len(c)):
            if c[k, 1] != c[k, 2] and ends[k] > c[k, 0]:
                n = max(int(math.ceil((ends[k] - c[k, 0]) / CLOTHOID_PIECE_M)), 1)
                clothoids += np.linspace(c[k, 0], ends[k], n + 1).tolist()
    cuts = np.unique(np.clip(np.r_[cuts, clothoids], 0.0, L))
    # merge cuts closer than 1 um (round-off of the profile's section starts)
    keep = np.r_[True, np.diff(cuts) > 1e-6]
    cuts = cuts[keep]
    cuts[-1] = L
    if len(cuts) < 2:
        cuts = np.array([0.0, L])
    start, end = cuts[:-1], cuts[1:]
    mid = 0.5 * (start + end)
    grad = np.broadcast_to(np.asarray(segment.gradient_at(mid), dtype=float), mid.shape)
    grad = grad.astype(float)
    # the curve force's mean over each piece (4 points; exact where the radius is constant)
    xs = start[:, None] + (end - start)[:, None] * (np.arange(4) + 0.5)[None, :] / 4
    rad = np.asarray(segment.radius_at(xs.ravel()), dtype=float).reshape(xs.shape)
    curve = np.asarray(curve_resistance(rad, vehicle), dtype=float).reshape(xs.shape)
    curve_mean = curve.mean(axis=1)
    dev = np.zeros(start.shape)
    psi_x, psi_v = [], []
    if CLOTHOID_BEND:
        bent = np.zeros(start.shape, dtype=bool)
        if clothoids:  # the pieces inside a clothoid: the curve force varies along them
            c = prof.curvature
            ends = np.r_[c[1:, 0], L]
            for k in range(len(c)):
                if c[k, 1] != c[k, 2] and ends[k] > c[k, 0]:
                    bent |= (start >= c[k, 0] - 1e-9) & (end <= ends[k] + 1e-9)
        pieces = np.flatnonzero(bent).tolist()
        grids, queries = [], []
        for p in pieces:
            a, b = float(start[p]), float(end[p])
            n = max(int(math.ceil((b - a) / PSI_STEP_M - 1e-9)), 1)
            x = np.linspace(a, b, n + 1)
            h = x[1:] - x[:-1]
            eps = 1e-7 * (b - a)
            grids.append(x)
            # 3-point Gauss-Legendre per step (no point on a step's ends, where Roeckl's
            # formula may jump, at r = 300 m), and just inside the piece's ends (the
            # one-sided limits, for the largest deviation)
            queries.append(np.r_[(x[:-1] + h * (0.5 + _GAUSS_T[:, None])).ravel(),
                                 a + eps, b - eps])
        if pieces:  # one look-up for every clothoid piece
            q_all = np.concatenate(queries)
            f_all = np.asarray(curve_resistance(np.asarray(segment.radius_at(q_all),
                                                           dtype=float), vehicle), dtype=float)
            splits = np.cumsum([len(q) for q in queries])[:-1]
        for p, x, f_p in zip(pieces, grids, np.split(f_all, splits) if pieces else [],
                             strict=True):
            a, b = float(start[p]), float(end[p])
            f = f_p[:-2].reshape(3, x.size - 1)
            # the work of the curve force from a to each x
            work = np.r_[0.0, np.cumsum((x[1:] - x[:-1]) * (_GAUSS_W @ f))]
            mean = work[-1] / (b - a)
            curve_mean[p] = mean
            psi = work - mean * (x - a)
            psi[-1] = 0.0
            dev[p] = float(np.max(np.abs(f_p - mean)))
            psi_x.append(x)
            psi_v.append(psi)
    force = np.asarray(grade_resistance(grad, vehicle), dtype=float) + curve_mean
    tun = np.asarray(segment.in_tunnel_at(mid), dtype=float).reshape(mid.shape)
    return TrackPieces(start, end, force, grad, tun, dev,
                       np.concatenate(psi_x) if psi_x else np.zeros(0),
                       np.concatenate(psi_v) if psi_v else np.zeros(0))


def bend_sections(tp: TrackPieces, bounds, merged) -> TrackPieces:
    """The track with the potential of every merged section of the DP's grid added.

    A merged section (a run of short pieces of different track force, a profile sampled every
    metre: :data:`aalrt.driving.graph.MERGE_STEPS`) is costed by the DP at its pieces' mean
    force F_bar; the deviation F(s) - F_bar has the potential
    psi(s) = integral of (F - F_bar) from the section's start (zero at both its ends,
    piecewise linear on its pieces), which is added to the clothoids' (module docstring), so
    that the DP's motions with z = v^2 + 2 psi / M_ef linear in s are the true motions on the
    section's pieces as they are. Each piece of a merged section gets the section's largest
    |F - F_bar| (plus its own clothoid deviation) as its ``deviation`` (the rate limits are
    tightened by it). ``bounds``: the sections' bounds [m]; ``merged``: a flag per section.

    Returns
    -------
    TrackPieces
        ``tp`` with ``deviation``, ``psi_x`` and ``psi_v`` extended (the pieces, forces and
        gradients as they are), and the mean force of every merged section in
        ``section_force`` (NaN for the others). [N]
    """
    bounds = np.asarray(bounds, dtype=float)
    merged = np.asarray(merged, dtype=bool)
    dev = np.array(tp.deviation if tp.deviation is not None else np.zeros(tp.n), dtype=float)
    xs, vs = [], []
    sec_force = np.full(merged.size, np.nan)
    for q in np.flatnonzero(merged).tolist():
        a, b = float(bounds[q]), float(bounds[q + 1])
        lo, hi = int(tp.index(a + 1e-9)), int(tp.index(b - 1e-9))
        sl = slice(lo, hi + 1)
        x = np.r_[a, np.clip(tp.end[sl], a, b)]
        x[-1] = b
        f = tp.force[sl]
        mean = float(np.sum(f * np.diff(x)) / (b - a))
        sec_force[q] = mean
        psi = np.r_[0.0, np.cumsum((f - mean) * np.diff(x))]
        psi[-1] = 0.0
        dev[sl] = dev[sl] + float(np.max(np.abs(f - mean)))
        xs.append(x)
        vs.append(psi)
    if not xs:
        return dataclasses.replace(tp, section_force=sec_force)
    x_m, v_m = np.concatenate(xs), np.concatenate(vs)
    x_all = np.unique(np.r_[x_m, tp.psi_x if tp.bent else np.zeros(0)])
    v_all = np.interp(x_all, x_m, v_m, left=0.0, right=0.0) + tp.psi(x_all)
    return dataclasses.replace(tp, deviation=dev, psi_x=x_all, psi_v=v_all,
                               section_force=sec_force)


def split_on_track(tp: TrackPieces, s_a, s_b, v_a, v_b, n_sub):
    """Split motion pieces (v^2 linear in s from (s_a, v_a) to (s_b, v_b)) at the track's
    breakpoints.

    Returns
    -------
    tuple of numpy.ndarray
        (parent index, s_a, s_b, v_a, v_b, n_sub, track force [N], gradient [degree],
        tunnel [-]) of the parts, in order along each parent; each part keeps at least one
        sub-step and about its share of the parent's ``n_sub``.
    """
    s_a, s_b, v_a, v_b = (np.asarray(x, dtype=float) for x in (s_a, s_b, v_a, v_b))
    n_sub = np.broadcast_to(np.asarray(n_sub, dtype=np.int64), s_a.shape)
    length = s_b - s_a
    lo = tp.index(s_a)
    hi = np.maximum(tp.index(s_b - 1e-9 * np.maximum(1.0, np.abs(s_b))), lo)
    hi = np.where(length > 0, hi, lo)
    count = hi - lo + 1
    parent = np.repeat(np.arange(s_a.size), count)
    first = np.r_[0, np.cumsum(count)[:-1]]
    idx = lo[parent] + (np.arange(parent.size) - first[parent])
    pa = np.maximum(s_a[parent], tp.start[idx])
    pb = np.minimum(s_b[parent], tp.end[idx])
    pa[first] = s_a  # the parents' own ends exactly
    last = first + count - 1
    pb[last] = s_b
    L = np.where(length > 0, length, 1.0)[parent]
    v2a, v2b = v_a[parent] ** 2, v_b[parent] ** 2

    def speed(x):
        return np.sqrt(np.maximum(v2a + (v2b - v2a) * (x - s_a[parent]) / L, 0.0))

    va, vb = speed(pa), speed(pb)
    va[first], vb[last] = v_a, v_b
    single = count[parent] == 1
    va = np.where(single, v_a[parent], va)
    vb = np.where(single, v_b[parent], vb)
    share = np.where(length[parent] > 0, (pb - pa) / L, 1.0)
    ns = np.where(single, n_sub[parent],
                  np.maximum(np.ceil(n_sub[parent] * share - 1e-9), 1)).astype(np.int64)
    return (parent, pa, pb, va, vb, ns, tp.force[idx], tp.gradient[idx], tp.tunnel[idx])


FINE_DV = 0.05
"""Largest speed change of a step of :func:`fine_recost` (besides its ``step_m``), above
:data:`aalrt.driving.edge.V_LOW`; below it :data:`FINE_DV_LOW`, where the electric brake
fades out and the no-load loss takes the regenerated power to 0 (at 0.1 m steps alone the
re-costing of Market -> Ridge's optimum, physical model, lay 50 J above its converged
value, 0.75 J; with these cuts 0.82 J). [m/s]"""

FINE_DV_LOW = 0.01
"""Largest speed change of a step of :func:`fine_recost` below V_LOW. [m/s]"""


def fine_recost(result, step_m: float = 0.1) -> dict:
    """Re-cost a driven path (a :class:`aalrt.driving.DrivingResult`) in steps of at most
    ``step_m``, with the track looked up at each step's midpoint.

    Each row of ``result.steps`` is a motion with v^2 linear in s; it is cut into
    ceil(length / step_m) equal steps and, besides, wherever it passes a multiple of
    :data:`FINE_DV` (:data:`FINE_DV_LOW` at low speed; near a standstill a 0.1 m step spans
    up to 0.45 m/s, over which the electric brake's fade-out and the no-load loss bend),
    each step costed with the local
    gradient, curve and tunnel resistance (:func:`aalrt.driving.edge_energy` on one
    sub-step). Independent of the DP's tables and track pieces.

    Returns
    -------
    dict
        ``net_energy_J``, ``traction_energy_J``, ``regen_energy_J``, ``regen_used_J``,
        ``time_s``, ``step_m``. [J], [s], [m]
    """
    from .edge import edge_energy

    st = result.steps
    seg, veh = result.segment, result.vehicle
    s_a, s_b = st.s_start.to_numpy(float), st.s_end.to_numpy(float)
    v_a, v_b = st.v_start.to_numpy(float), st.v_end.to_numpy(float)
    rows = np.arange(len(st))
    n = np.maximum(np.ceil((s_b - s_a) / step_m - 1e-9), 1).astype(np.int64)
    parent = np.repeat(rows, n)
    frac = (np.arange(parent.size) - np.r_[0, np.cumsum(n)[:-1]][parent]) / n[parent]
    # ... and the cuts at every multiple of FINE_DV (FINE_DV_LOW below V_LOW) strictly
    # between a row's two speeds
    den = v_b**2 - v_a**2
    for dv, v_max in ((FINE_DV, np.inf), (FINE_DV_LOW, V_LOW)):
        lo, hi = np.minimum(v_a, v_b), np.minimum(np.maximum(v_a, v_b), v_max)
        k_lo = np.floor(lo / dv).astype(np.int64) + 1
        n_v = np.maximum(np.ceil(hi / dv).astype(np.int64) - k_lo, 0)
        r_v = np.repeat(rows, n_v)
        vk = (k_lo[r_v] + np.arange(r_v.size) - np.r_[0, np.cumsum(n_v)[:-1]][r_v]) * dv
        f_v = (vk**2 - v_a[r_v] ** 2) / np.where(den[r_v] != 0, den[r_v], 1.0)
        keep = (f_v > 1e-9) & (f_v < 1 - 1e-9)  # not on a row's ends
        parent, frac = np.r_[parent, r_v[keep]], np.r_[frac, f_v[keep]]
    order = np.lexsort((frac, parent))
    parent, frac = parent[order], frac[order]
    new_pt = np.r_[True, (np.diff(parent) != 0) | (np.diff(frac) > 1e-9)]
    parent, frac = parent[new_pt], frac[new_pt]
    last = np.r_[np.diff(parent) != 0, True]
    frac1 = np.where(last, 1.0, np.r_[frac[1:], 1.0])
    length = (s_b - s_a)[parent]
    x0 = s_a[parent] + length * frac
    x1 = s_a[parent] + length * frac1
    v2a, v2b = v_a[parent] ** 2, v_b[parent] ** 2
    u = np.sqrt(np.maximum(v2a + (v2b - v2a) * frac, 0.0))
    w = np.sqrt(np.maximum(v2a + (v2b - v2a) * frac1, 0.0))
    mid = np.clip(0.5 * (x0 + x1), 0.0, float(seg.length_m))
    grad = np.broadcast_to(np.asarray(seg.gradient_at(mid), dtype=float), mid.shape)
    rad = np.broadcast_to(np.asarray(seg.radius_at(mid), dtype=float), mid.shape)
    tf = (np.asarray(grade_resistance(grad, veh), dtype=float)
          + np.asarray(curve_resistance(rad, veh), dtype=float))
    tun = np.broadcast_to(np.asarray(seg.in_tunnel_at(mid), dtype=float), mid.shape)
    e = edge_energy(veh, u, w, x1 - x0, grad, tf, result.receptivity, n_sub=1,
                    tunnel_fraction=tun, check=False)
    traction = float(np.sum(e["supply"]))
    used = float(np.sum(e["used"]))
    return dict(net_energy_J=traction - used, traction_energy_J=traction,
                regen_energy_J=float(np.sum(e["regen"])), regen_used_J=used,
                time_s=float(np.sum(e["dt"])), step_m=float(step_m))
