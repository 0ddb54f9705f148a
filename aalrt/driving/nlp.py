"""An independent check of the optimal-driving DP: the same run as a nonlinear program solved by
CasADi/IPOPT (:func:`optimal_run_nlp`).
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pandas as pd

from ..io.line import Segment
from ..io.vehicle import Vehicle
from ..physics.blending import regen_power, split_regen
from ..physics.resistance import (
    curve_resistance,
    grade_resistance,
    tunnel_resistance,
)
from .result import DrivingResult
from .search import _check_boundary, _check_inputs
from .track import fine_recost

QUAD_STEP_M = 0.1
"""Largest step of the midpoint quadrature of the track forces over an interval. [m]"""


def _nodes(segment: Segment, n: int) -> np.ndarray:
    """Node positions: ``n`` equal intervals, plus a node at every speed-limit change. [m]

    A limit change closer than 1e-6 of an interval to a node moves that node onto it, so
    that every interval lies inside one speed-limit section."""
    L = float(segment.length_m)
    s = np.linspace(0.0, L, n + 1)
    prof = getattr(segment, "profile", None)
    if prof is None or len(prof.speed_limit) < 2:
        return s
    h = L / n
    for x in prof.speed_limit[1:, 0]:
        if not 0.0 < x < L:
            continue
        k = int(np.argmin(np.abs(s - x)))
        if abs(s[k] - x) <= 1e-6 * h and 0 < k < len(s) - 1:
            s[k] = x
        elif abs(s[k] - x) > 1e-6 * h:
            s = np.sort(np.r_[s, x])
    return s


def interval_track(vehicle: Vehicle, segment: Segment, s_nodes, step_m: float = QUAD_STEP_M):
    """The position-only track terms of each interval [s_k, s_k+1], as interval means.

    The interval is cut at every track breakpoint (gradient, curvature and tunnel section
    starts and tunnel ends) and each piece into equal steps of at most ``step_m``; the
    forces are evaluated at the steps' midpoints with the package's physics
    (:func:`~aalrt.physics.resistance.grade_resistance`,
    :func:`~aalrt.physics.resistance.curve_resistance`,
    :func:`~aalrt.physics.resistance.tunnel_resistance`) and the segment's track lookups,
    not with the DP's track pieces (:mod:`aalrt.driving.track`), so that the check stays
    independent. Piecewise-constant gradients and tunnels are integrated exactly; a
    clothoid's Roeckl force to the midpoint rule's accuracy.

    Returns
    -------
    dict
        ``force_N``: mean of grade + curve resistance [N]; ``cos``: mean cos(gradient) [-]
        (the adhesion's normal force); ``tunnel_C``: mean of the tunnel's extra
        aerodynamic coefficient (k_t - 1) C times the share in a tunnel [N/(m/s)^2];
        ``limit_m_s``: the speed limit over the interval (``inf`` where none) [m/s].
    """
    s_nodes = np.asarray(s_nodes, dtype=float)
    n = len(s_nodes) - 1
    prof = getattr(segment, "profile", None)
    if prof is None:
        g = float(segment.gradient_deg)
        lim = np.inf if getattr(segment, "speed_limit", None) is None else segment.speed_limit
        return dict(force_N=np.full(n, float(grade_resistance(g, vehicle))),
                    cos=np.full(n, math.cos(math.radians(g))), tunnel_C=np.zeros(n),
                    limit_m_s=np.full(n, float(lim)))
    L = float(segment.length_m)
    pts = [s_nodes, prof.gradient[:, 0], prof.curvature[:, 0]]
    if prof.tunnels.size:
        pts += [prof.tunnels[:, 0], prof.tunnels[:, 1]]
    cuts = np.unique(np.clip(np.concatenate(pts), 0.0, L))
    cuts = cuts[np.r_[True, np.diff(cuts) > 1e-9]]
    cuts[-1] = L
    d = np.diff(cuts)
    m = np.maximum(np.ceil(d / step_m - 1e-9).astype(int), 1)
    piece = np.repeat(np.arange(len(d)), m)
    q = np.arange(piece.size) - np.repeat(np.cumsum(m) - m, m)
    w = d[piece] / m[piece]  # step lengths
    x = cuts[piece] + (q + 0.5) * w  # midpoints
    grad = np.asarray(segment.gradient_at(x), dtype=float)
    f = (np.asarray(grade_resistance(grad, vehicle), dtype=float)
         + np.asarray(curve_resistance(segment.radius_at(x), vehicle), dtype=float))
    tun = np.asarray(tunnel_resistance(1.0, vehicle, segment.in_tunnel_at(x)), dtype=float)
    k = np.clip(np.searchsorted(s_nodes, x, side="right") - 1, 0, n - 1)
    h = np.diff(s_nodes)

    def mean(y):
        return np.bincount(k, weights=y * w, minlength=n) / h

    mid = 0.5 * (s_nodes[:-1] + s_nodes[1:])
    return dict(force_N=mean(f), cos=mean(np.cos(np.radians(grad))),
                tunnel_C=mean(tun * np.ones_like(x)),
                limit_m_s=np.asarray(segment.speed_limit_at(mid), dtype=float))


# ------------------------------------------------------- direct method (check)
def optimal_run_nlp(vehicle: Vehicle, segment: Segment, running_time_s: float,
                    receptivity: float = 1.0, n_intervals: int = 200, smoothing_W: float = 300.0,
                    initial: DrivingResult | dict | None = None,
                    ipopt_options: dict | None = None,
                    *, v_start: float | None = None, v_end: float | None = None) -> dict:
    """The same problem as a collocation NLP solved by CasADi + IPOPT: an independent check.

    Distance-based direct transcription on ``n_intervals`` equal intervals, plus one node at
    every speed-limit change of a track profile (so every interval lies inside one limit
    section): node speeds v_n (``v_start`` and ``v_end`` at the ends, at least 0.02 m/s
    inside, at most the line speed and the lowest limit of the node's two neighbouring
    intervals -- exact, since v^2 is linear in s inside an interval), per interval a traction
    force F_t, an electric braking force F_e and a friction force F_f >= 0, constant over
    the interval, with M_ef (v_{n+1}^2 - v_n^2) / (2 h_n) = F_t - F_e - F_f - R_b(v_mean)
    - (R_g + R_c)_n - (k_t - 1) C tau_n (v_n^2 + v_{n+1}^2) / 2 and dt = 2 h_n / (v_n +
    v_{n+1}). The position-only track terms are the interval means of :func:`interval_track`
    (gradient and Roeckl curve force integrated on the profile's breakpoints and 0.1 m
    midpoint steps with the package's physics functions, the tunnel share tau_n, the
    adhesion's cos(gradient)), so a profile is charged exactly per interval; on a
    constant track they are the run's gradient force and cosine, as before. Inside an
    interval the forces are constant while the track may change: the NLP converges to the
    trajectory's true cost as the intervals shrink (the re-costing of ``steps`` by an
    independent integrator shows by how much it differs at a given ``n_intervals``).
    Bounds, at each interval's mean speed as :func:`edge_energy`
    evaluates them: F_t <= min(adhesion, eta P / v_mean, ``traction_force_N``) (SNCF
    adhesion), acceleration <= ``accel_limit``, deceleration <= ``decel_limit``,
    F_f <= ``friction_force_N`` where the vehicle gives one (0: no friction brake),
    F_e <= the electric brake's limit (power, adhesion, fade-out under ``"physical"``,
    M_ef a_max). The regenerated power is that of :func:`aalrt.physics.blending.regen_power` for the
    ``"physical"`` and ``"constant"`` models, the no-load loss's max(., 0) smoothed over
    ``smoothing_W``; the split between the electric and friction brakes is the NLP's choice
    (it never prefers friction where electric braking pays). Running time: sum(dt) = T.

    ``v_start``, ``v_end``: the boundary speeds [m/s]. By default those of ``initial``
    (a DP result: the speeds of its grid, ``options["v_start_m_s"]``/``["v_end_m_s"]``), else
    0 (standstill); a value that differs from ``initial``'s by more than 1e-6 m/s is
    refused, so that a check against the DP compares the same problem. Out of [0, min(line
    speed, speed limit there)]: ValueError naming the value and the range. The net energy
    is that of the run alone, as the DP's (the kinetic energy at the ends is not in it).

    ``initial``: a DP result or an earlier result of this function (e.g. at half the
    intervals: its node speeds interpolated), else a guess of its own.

    Any track (constant or profiled), the SNCF adhesion model and the
    ``"physical"``/``"constant"`` regeneration models; needs ``casadi``.
    ``n_intervals``: an integer >= 10 (ValueError naming it otherwise).

    Returns
    -------
    dict
        time_s, net_energy_J, traction_energy_J, regen_energy_J, solve_s, status, s, v,
        v_start_m_s, v_end_m_s, kinetic_change_J, n_intervals (with the limit nodes), and
        ``steps``: one row per interval (s_start, s_end, v_start, v_end, the three forces,
        dt), v^2 linear in s in each, the frame an independent re-costing reads;
        ``recost_net_energy_J`` and ``recost_traction_energy_J``: that path re-costed as a
        DP result's is (:func:`aalrt.driving.track.fine_recost`, every 0.1 m, the track
        where the train is), the cost of a real trajectory. The NLP's own energies take
        each interval's forces at its mean speed and lie below it by up to about 0.2 % of
        the traction energy at a few hundred intervals, shrinking as they are refined.
    """
    import time as _time

    import casadi as ca

    from ..physics.resistance import davis_coefficients

    if vehicle.regen_model not in ("physical", "constant"):
        raise ValueError(f"optimal_run_nlp supports regen_model 'physical' or 'constant', got "
                         f"{vehicle.regen_model!r}")
    if vehicle.adhesion_model != "sncf":
        raise ValueError(f"optimal_run_nlp supports adhesion_model 'sncf', got "
                         f"{vehicle.adhesion_model!r}")
    if (isinstance(n_intervals, bool) or not isinstance(n_intervals, (int, np.integer))
            or n_intervals < 10):
        raise ValueError(f"n_intervals must be an integer >= 10, got {n_intervals!r}")
    r = _check_inputs(vehicle, segment, receptivity, segment.length_m / n_intervals, 0.05,
                      running_time_s, None)
    ends = []
    if isinstance(initial, dict):  # an earlier optimal_run_nlp result (e.g. a coarser one)
        init_ends = (initial["v_start_m_s"], initial["v_end_m_s"])
    else:
        init_ends = (getattr(initial, "v_start", None), getattr(initial, "v_end", None))
    for name, val, from_initial in (("v_start", v_start, init_ends[0]),
                                    ("v_end", v_end, init_ends[1])):
        if val is None:
            val = 0.0 if from_initial is None else from_initial
        elif from_initial is not None and not abs(float(val) - from_initial) <= 1e-6:
            raise ValueError(f"{name}={val!r} m/s differs from the initial guess's "
                             f"{from_initial:.6g} m/s; give the speed the DP used "
                             f"(initial.options['{name}_m_s']) or leave {name} unset")
        ends.append(val)
    _check_boundary(vehicle, segment, *ends)
    v_s, v_e = (float(x) for x in ends)
    L = float(segment.length_m)
    s_nodes = _nodes(segment, int(n_intervals))
    n = len(s_nodes) - 1
    h = np.diff(s_nodes)
    m = vehicle.effective_mass_kg
    A, B, C = davis_coefficients(vehicle)
    trk = interval_track(vehicle, segment, s_nodes)
    G, cos_g, C_t = trk["force_N"], trk["cos"], trk["tunnel_C"]
    lim_int = np.minimum(trk["limit_m_s"], vehicle.line_speed)
    v_top = np.minimum(np.r_[lim_int[0], lim_int], np.r_[lim_int, lim_int[-1]])  # per node
    p_trac = (vehicle.max_power_W * vehicle.transfer_efficiency
              if vehicle.traction_power_W is None else vehicle.traction_power_W)
    p_reg = p_trac if vehicle.regen_power_W is None else vehicle.regen_power_W
    eta = vehicle.transfer_efficiency
    mg_cos = vehicle.mass_kg * vehicle.g * cos_g

    opti = ca.Opti()
    v = opti.variable(n + 1)
    ft, fe, ff = opti.variable(n), opti.variable(n), opti.variable(n)
    va, vb = v[:-1], v[1:]
    vm = 0.5 * (va + vb)
    h_, G_, Ct_, mg_cos_ = (ca.DM(x) for x in (h, G, C_t, mg_cos))  # numpy arrays as DM
    a = (vb**2 - va**2) / (2 * h_)
    dt = 2 * h_ / (va + vb)
    opti.subject_to(v[0] == v_s)
    opti.subject_to(v[n] == v_e)
    opti.subject_to(opti.bounded(0.02, v[1:n], v_top[1:n]))
    # the C term's exact distance mean, the tunnel's extra C term by its interval share
    r_run = A + B * vm + (C + Ct_) * 0.5 * (va**2 + vb**2)
    opti.subject_to(m * a == ft - fe - ff - r_run - G_)
    opti.subject_to(ft >= 0)
    opti.subject_to(fe >= 0)
    opti.subject_to(ff >= 0)
    kmh = 3.6 * vm
    f_adh = 0.24 * (8 + 0.1 * kmh) / (8 + 0.2 * kmh) * mg_cos_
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
    elif vehicle.regen_power_W is None and vehicle.traction_force_N is not None:
        opti.subject_to(fe <= vehicle.traction_force_N)  # the tractive effort's own limit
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
    supply = ca.sum1(ft * h_) / eta
    opti.subject_to(ca.sum1(dt) == float(running_time_s))
    opti.minimize((supply - ca.sum1(used * dt)) / 1e6)

    if isinstance(initial, dict):
        v0 = np.interp(s_nodes, np.asarray(initial["s"]), np.asarray(initial["v"]))
    elif initial is not None:
        v0 = np.interp(s_nodes, initial.profile.s.to_numpy(), initial.profile.v.to_numpy())
    else:
        v_c = 1.25 * L / float(running_time_s)
        v0 = np.minimum.reduce([np.full(n + 1, max(v_c, v_s, v_e)),
                                np.sqrt(v_s**2 + 2 * 0.6 * s_nodes),
                                np.sqrt(v_e**2 + 2 * 0.6 * (L - s_nodes))])
    v0 = np.clip(v0, 0.05, v_top)
    v0[0], v0[-1] = v_s, v_e
    opti.set_initial(v, v0)
    a0 = (v0[1:]**2 - v0[:-1]**2) / (2 * h)
    vm0 = 0.5 * (v0[1:] + v0[:-1])
    f0 = m * a0 + A + B * vm0 + (C + C_t) * vm0**2 + G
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
    vv = np.maximum(np.asarray(sol.value(v)).ravel(), 0.0)  # v_start = 0 can come back as -1e-15
    fts, fes = np.asarray(sol.value(ft)).ravel(), np.asarray(sol.value(fe)).ravel()
    vms = 0.5 * (vv[1:] + vv[:-1])
    dts = 2 * h / (vv[1:] + vv[:-1])
    # the energies evaluated exactly (no smoothing) from the NLP's forces
    p = regen_power(fes, fes, vms, 0.0, vehicle)
    aux_e, _, used_line = split_regen(p, vehicle, r)
    traction = float(np.sum(fts * h) / eta)
    used_e = float(np.sum((aux_e + used_line) * dts))
    steps = pd.DataFrame({
        "s_start": s_nodes[:-1], "s_end": s_nodes[1:], "v_start": vv[:-1], "v_end": vv[1:],
        "traction_force_N": fts, "electric_force_N": fes,
        "friction_force_N": np.asarray(sol.value(ff)).ravel(), "dt": dts})
    # the path as a DP result's is re-costed: every 0.1 m, the track where the train is
    rc = fine_recost(SimpleNamespace(steps=steps, segment=segment, vehicle=vehicle,
                                     receptivity=r))
    return dict(time_s=float(np.sum(dts)), net_energy_J=traction - used_e,
                traction_energy_J=traction, regen_energy_J=float(np.sum(p * dts)),
                objective_J=float(sol.value(opti.f)) * 1e6, solve_s=solve_s,
                status=sol.stats()["return_status"], s=s_nodes, v=vv, v_start_m_s=v_s,
                v_end_m_s=v_e, kinetic_change_J=0.5 * m * (v_e**2 - v_s**2),
                n_intervals=n, steps=steps, recost_net_energy_J=rc["net_energy_J"],
                recost_traction_energy_J=rc["traction_energy_J"])
