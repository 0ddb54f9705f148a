"""The flat-out run: full traction to the line speed, holding, and the latest braking
(:func:`flat_out`).
"""

from __future__ import annotations

import math

import numpy as np

from ..io.line import Segment
from ..io.vehicle import Vehicle
from ..physics.resistance import (
    grade_resistance,
)
from ..physics.traction import tractive_effort
from .edge import _curve_force, _track, edge_energy
from .graph import _resistance
from .result import DrivingResult, _steps_frame
from .search import _check_boundary, _check_inputs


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
