"""The flat-out run: the fastest run the limits allow (:func:`speed_envelope`), and that run
costed as a driving result (:func:`flat_out`, the minimum running time).
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from ..braking.problem import BRAKE_MARGIN
from ..io.line import Segment
from ..io.vehicle import Vehicle
from ..physics.blending import electric_brake_limit
from ..physics.resistance import curve_resistance, davis_coefficients, grade_resistance
from ..physics.traction import tractive_effort
from .edge import edge_energy
from .result import DrivingResult, _steps_frame
from .search import _check_boundary, _check_inputs

GRID_M = 1.0  # target cell length of the position grid of a profiled run's approach [m]


def _accel_limit(vehicle: Vehicle, accel_limit) -> float:
    """``accel_limit``, or the vehicle's own when ``None``; checked > 0. [m/s^2]"""
    from .._validation import check_nonnegative

    value = vehicle.accel_limit if accel_limit is None else accel_limit
    return float(check_nonnegative("accel_limit", value, allow_zero=False))



def speed_envelope(vehicle: Vehicle, segment: Segment, accel_limit: float | None = None,
                   cell_m: float = GRID_M, min_accel: float = 0.05,
                   brake_margin: float = BRAKE_MARGIN, v_start: float = 0.0,
                   v_end: float = 0.0) -> pd.DataFrame:
    """The fastest run the limits allow, from ``v_start`` to ``v_end``, on a position grid.

    The one flat-out envelope of the package: :func:`aalrt.simulate_run` drives it (the
    approach of a profiled run, with the service margin ``brake_margin`` = 1.02 and the climb
    hold ``min_accel`` = 0.05 m/s^2) and :func:`flat_out` drives it at the limits themselves
    (``brake_margin`` = 1, ``min_accel`` = 0).

    Forward: traction at min(tractive effort (eq. 2.42), M_ef ``accel_limit`` + resistance),
    capped by the speed limit where the train is and the line speed; where the net
    acceleration on a climb falls below ``min_accel`` the train holds its speed (as
    :func:`peak_speed` does in the constant case: a balancing speed is approached only
    asymptotically), and where traction cannot hold it the speed falls; backward: braking at
    ``decel_limit``/``brake_margin`` ahead of every lower limit and into the stop (for a vehicle
    whose friction brake is limited, ``friction_force_N``, at most the brakes' capacity
    there: electric limit + friction_force_N + resistance, over M_ef, /``brake_margin``);
    the traction is capped by ``accel_limit`` (``vehicle.accel_limit`` by default). Per cell the
    gradient, curve resistance (:func:`aalrt.physics.resistance.curve_resistance`) and tunnel
    resistance (:func:`aalrt.physics.resistance.tunnel_resistance`) of its midpoint apply.

    ``v_start`` and ``v_end`` are the speeds at the two ends (0: standstill; at most the
    speed limit there).

    Returns
    -------
    pandas.DataFrame
        One row per node: ``s`` [m] and ``v`` [m/s], plus per-cell columns (the cell
        that *starts* at the node; NaN on the last node) ``gradient_deg``,
        ``grade_force``, ``curve_force`` [N], ``in_tunnel``.

    Raises
    ------
    ValueError
        Where even full traction cannot keep the train moving (naming the position), or a
        boundary speed outside [0, the speed limit there].
    """
    accel_limit = _accel_limit(vehicle, accel_limit)
    if not brake_margin >= 1.0:
        raise ValueError(f"brake_margin must be >= 1 (braking at decel_limit / brake_margin), "
                         f"got {brake_margin!r}")
    L = segment.length_m
    n = max(int(np.ceil(L / cell_m)), 20)
    s = np.linspace(0.0, L, n + 1)
    h = L / n
    mid = 0.5 * (s[:-1] + s[1:])
    grad = np.asarray(segment.gradient_at(mid), dtype=float)
    rg = np.asarray(grade_resistance(grad, vehicle), dtype=float)
    rc = np.asarray(curve_resistance(segment.radius_at(mid), vehicle), dtype=float)
    tunnel = np.asarray(segment.in_tunnel_at(mid), dtype=bool)
    cap_cell = np.minimum(segment.speed_limit_at(s[:-1], vehicle),
                          segment.speed_limit_at(np.maximum(s[1:] - 1e-6, 0), vehicle))
    cap_cell = np.minimum(cap_cell, vehicle.line_speed)
    cap = np.minimum(np.r_[cap_cell[0], cap_cell], np.r_[cap_cell, cap_cell[-1]])
    A, B, C = davis_coefficients(vehicle)
    c_cell = C * np.where(tunnel, vehicle.tunnel_factor, 1.0)
    m = vehicle.effective_mass_kg
    for name, v_end_, cap_end in (("v_start", v_start, cap[0]), ("v_end", v_end, cap[-1])):
        if not (0.0 <= float(v_end_) <= cap_end + 1e-9):
            raise ValueError(f"{segment.label}: {name} must lie in [0, {cap_end:.3f}] m/s (the "
                             f"speed limit there), got {v_end_!r}")
    a_b = vehicle.decel_limit / brake_margin
    vb = np.empty(n + 1)
    vb[n] = float(v_end)
    if vehicle.friction_force_N is None:
        for i in range(n - 1, -1, -1):
            vb[i] = min(cap[i], np.sqrt(vb[i + 1] ** 2 + 2 * a_b * h))
    else:  # the brakes' capacity at the cell's mean speed (predictor-corrector)
        A0, B0, C0 = davis_coefficients(vehicle)

        def a_cap(vm, i):
            f = float(electric_brake_limit(vm, grad[i], vehicle)) + vehicle.friction_force_N
            r = A0 + B0 * vm + C0 * (vehicle.tunnel_factor if tunnel[i] else 1.0) * vm * vm
            return min(vehicle.decel_limit, (f + r + rg[i] + rc[i]) / m) / brake_margin

        for i in range(n - 1, -1, -1):
            a1 = a_cap(vb[i + 1], i)
            if a1 <= 0:
                raise ValueError(f"{segment.label}: at s = {s[i]:.0f} m ({grad[i]:+.3f} deg) "
                                 f"the brakes (electric limit + friction_force_N "
                                 f"{vehicle.friction_force_N:g} N) cannot slow the train")
            v1 = np.sqrt(vb[i + 1] ** 2 + 2 * a1 * h)
            a2 = min(a1, a_cap(0.5 * (vb[i + 1] + v1), i), a_cap(v1, i))
            vb[i] = min(cap[i], np.sqrt(vb[i + 1] ** 2 + 2 * max(a2, 0.0) * h))
    # tractive effort tables, one per distinct gradient (exact at 0.005 m/s spacing)
    vgrid = np.linspace(0.0, float(cap.max()) + 1.0, int((cap.max() + 1.0) / 0.005) + 2)
    grads, gi = np.unique(grad, return_inverse=True)
    ft = {k: np.asarray(tractive_effort(vgrid, g, vehicle), dtype=float)
          for k, g in enumerate(grads)}
    vf = np.empty(n + 1)
    if float(v_start) > vb[0] + 1e-6:
        raise ValueError(f"v_start={float(v_start):g} m/s is too fast for run {segment.label}: "
                         f"braking at decel_limit={vehicle.decel_limit:g} m/s^2 (/ "
                         f"{brake_margin:g}) into v_end={float(v_end):g} m/s (and the lower "
                         f"speed limits on the way) allows at most {vb[0]:.4g} m/s at the "
                         f"start; v_start must lie in [0, {vb[0]:.4g}] m/s here")
    vf[0] = float(v_start)
    for i in range(n):
        table, r_fixed, c = ft[gi[i]], rg[i] + rc[i], c_cell[i]
        v = vf[i]

        def acc(vm, table=table, r_fixed=r_fixed, c=c):
            f = float(np.interp(vm, vgrid, table))
            return min(accel_limit, (f - A - B * vm - c * vm * vm - r_fixed) / m)

        a1 = acc(v)
        ve = np.sqrt(max(v * v + 2 * a1 * h, 0.0))
        a2 = acc(0.5 * (v + ve))
        if v > 0 and 0 <= a2 < min_accel:
            a2 = 0.0  # hold the speed on the climb
        ve2 = v * v + 2 * a2 * h
        if ve2 <= 0 and vb[i + 1] > 0:
            raise ValueError(f"{segment.label}: the vehicle stalls at s = {s[i]:.0f} m "
                             f"({grad[i]:+.3f} deg): full traction cannot keep it moving")
        vf[i + 1] = min(np.sqrt(max(ve2, 0.0)), vb[i + 1])
    if vf[n] < float(v_end) - 1e-6:
        raise ValueError(f"v_end={float(v_end):g} m/s cannot be reached on run {segment.label}: "
                         f"full traction from v_start={float(v_start):g} m/s reaches "
                         f"{vf[n]:.4g} m/s by its end ({L:g} m); v_end must lie in "
                         f"[0, {vf[n]:.4g}] m/s here")
    nan = np.nan
    return pd.DataFrame({"s": s, "v": vf, "gradient_deg": np.r_[grad, nan],
                         "grade_force": np.r_[rg, nan], "curve_force": np.r_[rc, nan],
                         "in_tunnel": np.r_[tunnel, False], "c_davis": np.r_[c_cell, nan]})


def flat_out(vehicle: Vehicle, segment: Segment, receptivity: float = 1.0,
             ds: float = 0.1, *, v_start: float = 0.0, v_end: float = 0.0) -> DrivingResult:
    """Flat-out driving off the grid: the minimum running time. [s]

    The run along :func:`speed_envelope` at the limits themselves (no service margin on the
    braking, no hold on a climb): full traction (tractive effort and ``accel_limit``), the
    speed limit, full braking (``decel_limit``, or the brakes' capacity where a limited
    friction brake gives less) into the stop and ahead of every lower limit, on a grid of
    ``ds``, each step costed by :func:`aalrt.driving.edge.edge_energy` on its own track
    (gradient, curve and tunnel).

    ``v_start``, ``v_end``: speeds at the run's start and end [m/s] (0: standstill, the
    default), used as given (no grid). Refused (ValueError naming the value and the allowed
    range) outside [0, min(line speed, speed limit there)], and where the run cannot join
    them: ``v_end`` above what full traction from ``v_start`` reaches by the end, or
    ``v_start`` above what full braking can slow to ``v_end`` (and to the lower limits on
    the way).
    """
    r = _check_inputs(vehicle, segment, receptivity, ds, 0.05, None, None)
    _check_boundary(vehicle, segment, v_start, v_end)
    v_start, v_end = float(v_start), float(v_end)
    env = speed_envelope(vehicle, segment, vehicle.accel_limit, cell_m=ds, min_accel=0.0,
                         brake_margin=1.0, v_start=v_start, v_end=v_end)
    s, v = env.s.to_numpy(), env.v.to_numpy()
    h = float(s[1] - s[0])
    grad = env.gradient_deg.to_numpy()[:-1]
    tf = (env.grade_force.to_numpy() + env.curve_force.to_numpy())[:-1]
    tunnel = env.in_tunnel.to_numpy()[:-1].astype(float)
    e = edge_energy(vehicle, v[:-1], v[1:], np.full(len(grad), h), grad, tf, r,
                    tunnel_fraction=tunnel)
    steps = _steps_frame(vehicle, e, s[:-1], s[1:], v[:-1], v[1:], h, 0.05)
    return DrivingResult(segment, vehicle, "flat-out", steps, r,
                         dict(ds_m=h, v_start_m_s=v_start, v_end_m_s=v_end))
