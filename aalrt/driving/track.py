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
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..physics.resistance import curve_resistance, grade_resistance

CLOTHOID_PIECE_M = 50.0
"""Longest piece of a clothoid (curvature linear in s) over which the curve force is taken
at its mean (the force varies by a few per cent of a kN along such a piece). [m]"""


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
    """

    start: np.ndarray
    end: np.ndarray
    force: np.ndarray
    gradient: np.ndarray
    tunnel: np.ndarray

    @property
    def n(self) -> int:
        return len(self.start)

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
    force = np.asarray(grade_resistance(grad, vehicle), dtype=float) + curve.mean(axis=1)
    tun = np.asarray(segment.in_tunnel_at(mid), dtype=float).reshape(mid.shape)
    return TrackPieces(start, end, force, grad, tun)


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


def fine_recost(result, step_m: float = 0.1) -> dict:
    """Re-cost a driven path (a :class:`aalrt.driving.DrivingResult`) in steps of at most
    ``step_m``, with the track looked up at each step's midpoint.

    Each row of ``result.steps`` is a motion with v^2 linear in s; it is cut into
    ceil(length / step_m) equal steps, each with the forces at its mean speed and the local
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
    n = np.maximum(np.ceil((s_b - s_a) / step_m - 1e-9), 1).astype(np.int64)
    parent = np.repeat(np.arange(len(st)), n)
    first = np.r_[0, np.cumsum(n)[:-1]]
    q = np.arange(parent.size) - first[parent]
    nn = n[parent]
    length = (s_b - s_a)[parent]
    x0 = s_a[parent] + length * q / nn
    x1 = s_a[parent] + length * (q + 1) / nn
    v2a, v2b = v_a[parent] ** 2, v_b[parent] ** 2
    u = np.sqrt(np.maximum(v2a + (v2b - v2a) * q / nn, 0.0))
    w = np.sqrt(np.maximum(v2a + (v2b - v2a) * (q + 1) / nn, 0.0))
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
