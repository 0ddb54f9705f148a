"""An independent check of the optimal-driving DP: the same run as a nonlinear program solved by
CasADi/IPOPT (:func:`optimal_run_nlp`).
"""

from __future__ import annotations

import math

import numpy as np

from ..io.line import Segment
from ..io.vehicle import Vehicle
from ..physics.blending import regen_power, split_regen
from ..physics.resistance import (
    grade_resistance,
)
from .result import DrivingResult
from .search import _check_boundary, _check_inputs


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

    from ..physics.resistance import davis_coefficients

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
