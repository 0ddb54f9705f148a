"""An independent re-costing of a driven run: the oracle of
``tests/driving/test_driving_recost.py``.

Given the trajectory a :class:`aalrt.driving.DrivingResult` returns (its ``steps`` frame: rows
``s_start, s_end, v_start, v_end``, each driven at constant acceleration, i.e. v^2 linear in the
position s), :func:`recost` integrates the energy that trajectory really costs in steps of at
most ``h`` = 0.1 m, with the track *where the train is*: the gradient, curve radius and tunnel
looked up at the middle of every step, and every track breakpoint (gradient, curvature, tunnel
and speed-limit section starts) made a step boundary. The physics is written out again here
from the formulas in the package's docstrings; nothing of :mod:`aalrt.physics.resistance`,
:mod:`aalrt.physics.adhesion`, :mod:`aalrt.physics.traction`, :mod:`aalrt.physics.blending` or
:mod:`aalrt.driving` is
called, only the parameters of the :class:`aalrt.Vehicle` and the track lookups of the
:class:`aalrt.Segment` are read.

Physics (per step of length h between speeds u and w, constant acceleration a = (w^2 - u^2)/2h,
time dt = 2h/(u + w), exact for that motion)
    wheel force  F = M_ef a + R_b(v) + R_g(s) + R_c(s) + R_t(v, s), evaluated at the step's
                 distance midpoint (position s_m, speed v_m = sqrt((u^2 + w^2)/2), at which the
                 C v^2 term is the exact distance mean);
    R_b          Davis A + B v + C v^2 (eq. 2.4); coefficients of ``vehicle.davis``: the
                 thesis's eq. 3.8 scaled to the mass (A by 0.6 M + 20 n_axles, B by M, C as
                 printed), the AREA eq. 2.16 recomputed, or the tuple; times ``davis_scale``;
    R_g          M g sin(alpha) (eq. 2.26), M the total mass (not M_ef);
    R_c          Roeckl, standard gauge (eq. 2.18): 6.3/(r - 55) for r > 300 m, 5.19/(r - 35)
                 for 250 < r <= 300 m, 4.91/(r - 30) below, times M [kg] -> N; 0 on straight
                 track;
    R_t          inside a tunnel (tunnel_factor - 1) C v^2;
    F > 0        traction: work F h; supply energy = work / transfer_efficiency (eq. 2.41);
    F < 0        braking force F_b = -F: the electric brake takes F_e = min(F_b, F_e,max(v_m),
                 M_ef decel_limit) (electric first; all of F_b under ``"wang_rakha"``), friction
                 the rest. F_e,max = the tractive-effort limit min(adhesion, eta P_max / v,
                 traction force limit) when the vehicle has no electric-brake limits of its
                 own, else min(adhesion, regen_power_W / v, regen_force_N); under
                 ``"physical"`` times the fade-out factor (1 above ``regen_fade_speeds[0]``,
                 0 below ``[1]``, linear between). Adhesion mu(v) M g cos(alpha): SNCF
                 0.24 (8 + 0.1 V)/(8 + 0.2 V), Curtius-Kniffler 7.5/(V + 44) + 0.16, JNR
                 13.6/(85 + V), V in km/h;
    P_el         electrical power to the DC link, at the step's time-mean speed
                 v_t = (u + w)/2 (so that P dt = F h exactly): ``"physical"``
                 max(eta_c F_e v_t - P_0, 0) (P_0 only while F_e > 0); ``"constant"``
                 eta F_e v_t; ``"wang_rakha"`` exp(-alpha/d) F_b v_t; ``"thesis"``
                 exp(-alpha/d) F_e v_t, d = -a the deceleration (0 efficiency if d <= 0);
    used         auxiliaries first: P_aux,served = min(P_el, aux_power_W); used = P_aux,served
                 + receptivity (P_el - P_aux,served); each times dt;
    net          traction supply - used (the auxiliaries' own draw P_aux T is not in it).

The result also carries a mechanical ledger (traction work = running + grade + curve + tunnel
+ electric + friction brake work + kinetic-energy change, a bookkeeping check) and the largest
excursions beyond the vehicle's limits (traction force over the tractive effort, accelerations,
friction force, speed limits), which the DP's own checks make only at its sub-step mean speeds.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

KMH = 1 / 3.6

STEP_M = 0.1
"""Largest integration step. [m]"""


# ----------------------------------------------------------------- physics, rewritten
def _davis_abc(vehicle):
    """(A [N], B [N/(m/s)], C [N/(m/s)^2]) of the vehicle's running resistance."""
    if isinstance(vehicle.davis, str) and vehicle.davis == "thesis":
        a0, b0, c0 = vehicle.thesis_davis
        m_t, m_rated_t = vehicle.mass_kg / 1000.0, vehicle.rated_mass_kg / 1000.0
        n = vehicle.n_axles
        abc = (a0 * (0.6 * m_t + 20 * n) / (0.6 * m_rated_t + 20 * n), b0 * m_t / m_rated_t, c0)
    elif isinstance(vehicle.davis, str) and vehicle.davis == "area":
        # eq. 2.16: 4.4482 M (0.6 + 20/w_p + 0.01 V/1.61 + C_d (V/1.61)^2/(w_p n)), V km/h
        m_t = vehicle.mass_kg / 1000.0
        n = vehicle.n_axles
        w_p = m_t / n
        a = 4.4482 * m_t * (0.6 + 20 / w_p)
        b_kmh = 4.4482 * m_t * 0.01 / 1.61
        c_kmh = 4.4482 * m_t * vehicle.drag_coefficient / (1.61**2 * w_p * n)
        abc = (a, b_kmh / KMH, c_kmh / KMH**2)
    else:
        abc = tuple(float(x) for x in vehicle.davis)
    return tuple(vehicle.davis_scale * float(x) for x in abc)


def _adhesion_coefficient(v, model):
    kmh = 3.6 * v
    if model == "sncf":
        return 0.24 * (8 + 0.1 * kmh) / (8 + 0.2 * kmh)
    if model == "curtius_kniffler":
        return 7.5 / (kmh + 44) + 0.16
    if model == "jnr":
        return 13.6 / (85 + kmh)
    raise ValueError(f"unknown adhesion model {model!r}")


def _adhesion_force(v, grad_deg, vehicle):
    return (_adhesion_coefficient(v, vehicle.adhesion_model) * vehicle.mass_kg * vehicle.g
            * np.cos(np.radians(grad_deg)))


def _power_force(v, power_W):
    with np.errstate(divide="ignore"):
        return np.where(v > 0, power_W / np.where(v > 0, v, 1.0), np.inf)


def _tractive_effort(v, grad_deg, vehicle):
    p = (vehicle.transfer_efficiency * vehicle.n_motors * vehicle.motor_power_W
         if vehicle.traction_power_W is None else vehicle.traction_power_W)
    f = np.minimum(_adhesion_force(v, grad_deg, vehicle), _power_force(v, p))
    if vehicle.traction_force_N is not None:
        f = np.minimum(f, vehicle.traction_force_N)
    return f


def _electric_limit(v, grad_deg, vehicle, model):
    if vehicle.regen_power_W is None and vehicle.regen_force_N is None:
        f = _tractive_effort(v, grad_deg, vehicle)
    else:
        f = _adhesion_force(v, grad_deg, vehicle)
        if vehicle.regen_power_W is not None:
            f = np.minimum(f, _power_force(v, vehicle.regen_power_W))
        if vehicle.regen_force_N is not None:
            f = np.minimum(f, vehicle.regen_force_N)
    if model == "physical":
        full, zero = (float(x) for x in vehicle.regen_fade_speeds)
        if full <= zero:
            fade = (v >= full).astype(float)
        else:
            fade = np.clip((v - zero) / (full - zero), 0.0, 1.0)
        f = f * fade
    return f


def _roeckl(radius_m, mass_kg):
    r = np.abs(np.asarray(radius_m, dtype=float))
    out = np.zeros(r.shape)
    c = np.isfinite(r)
    rc = r[c]
    num = np.where(rc > 300, 6.3, np.where(rc > 250, 5.19, 4.91))
    off = np.where(rc > 300, 55.0, np.where(rc > 250, 35.0, 30.0))
    out[c] = num / (rc - off) * mass_kg
    return out


# ------------------------------------------------------------------------ the result
@dataclass
class Recost:
    """Energies [J] and time [s] of a trajectory re-costed step by step (see the module)."""

    time_s: float
    traction_work_J: float
    traction_supply_J: float
    regen_J: float
    aux_served_J: float
    used_J: float
    net_J: float
    running_work_J: float
    grade_work_J: float
    curve_work_J: float
    tunnel_work_J: float
    electric_work_J: float
    friction_work_J: float
    kinetic_change_J: float
    n_steps: int
    limits: dict = field(default_factory=dict)
    rows: pd.DataFrame | None = field(default=None, repr=False)

    def ledger_residual_J(self) -> float:
        """traction work - every opposing work - kinetic-energy change. [J]; zero to round-off."""
        return (self.traction_work_J - self.running_work_J - self.grade_work_J
                - self.curve_work_J - self.tunnel_work_J - self.electric_work_J
                - self.friction_work_J - self.kinetic_change_J)


def _breakpoints(segment):
    """Positions where the track changes (section starts; tunnel ends). [m]"""
    prof = getattr(segment, "profile", None)
    if prof is None:
        return np.zeros(0)
    pts = [prof.gradient[:, 0], prof.speed_limit[:, 0], prof.curvature[:, 0]]
    if prof.tunnels.size:
        pts += [prof.tunnels[:, 0], prof.tunnels[:, 1]]
    return np.unique(np.concatenate(pts))


def trajectory(steps: pd.DataFrame):
    """(s_a, s_b, v_a, v_b) arrays of a steps frame, checked to be one contiguous path."""
    s_a, s_b = steps.s_start.to_numpy(float), steps.s_end.to_numpy(float)
    v_a, v_b = steps.v_start.to_numpy(float), steps.v_end.to_numpy(float)
    if len(s_a) == 0:
        raise ValueError("empty trajectory")
    gap = np.abs(s_a[1:] - s_b[:-1])
    if gap.size and gap.max() > 1e-6:
        k = int(np.argmax(gap))
        raise ValueError(f"trajectory not contiguous in s after row {k}: {s_b[k]} -> "
                         f"{s_a[k + 1]}")
    jump = np.abs(v_a[1:] - v_b[:-1])
    if jump.size and jump.max() > 1e-6:
        k = int(np.argmax(jump))
        raise ValueError(f"speed jumps after row {k}: {v_b[k]} -> {v_a[k + 1]} m/s")
    if np.any(s_b < s_a - 1e-12) or np.any(v_a < 0) or np.any(v_b < 0):
        raise ValueError("trajectory has a negative length or speed")
    return s_a, s_b, v_a, v_b


def recost(vehicle, segment, steps, receptivity: float = 1.0, h: float = STEP_M,
           regen_model: str | None = None) -> Recost:
    """Re-cost a trajectory with the local track, in steps of at most ``h``.

    Parameters
    ----------
    vehicle : aalrt.Vehicle
        Only its parameters are read.
    segment : aalrt.Segment
        ``gradient_at``, ``radius_at``, ``in_tunnel_at``, ``speed_limit_at`` and (for the
        breakpoints) ``profile`` are read.
    steps : pandas.DataFrame, DrivingResult or dict
        Rows ``s_start, s_end, v_start, v_end`` (a result's ``steps``; of the dict
        :func:`aalrt.driving.optimal_run_nlp` returns, its ``"steps"``: one row per interval),
        v^2 linear in s in each row.
    receptivity : float
        Share of the regenerated surplus (after the auxiliaries) the line uses. [-]
    h : float
        Largest step. [m]
    regen_model : str, optional
        Overrides ``vehicle.regen_model``.

    Returns
    -------
    Recost
        With ``rows``: per row of ``steps``, the re-costed ``traction_work_J``,
        ``electric_work_J``, ``friction_work_J``, ``regen_J``, ``used_J``, ``net_J`` and
        ``dt``.
    """
    if isinstance(steps, dict):  # an optimal_run_nlp result: its intervals
        steps = steps["steps"]
    if hasattr(steps, "steps"):
        steps = steps.steps
    model = regen_model or vehicle.regen_model
    if model not in ("physical", "constant", "wang_rakha", "thesis"):
        raise ValueError(f"unknown regen model {model!r}")
    s_a, s_b, v_a, v_b = trajectory(steps)
    n_rows = len(s_a)
    d = s_b - s_a
    # step boundaries: every row cut into ceil(d / h) equal steps, plus the track breakpoints
    n_cut = np.maximum(np.ceil(d / h - 1e-9).astype(int), 1)
    pieces = [s_a[k] + d[k] * np.arange(n_cut[k]) / n_cut[k] for k in range(n_rows)]
    bounds = np.concatenate(pieces + [s_b[-1:]])
    bp = _breakpoints(segment)
    bp = bp[(bp > s_a[0]) & (bp < s_b[-1])]
    bounds = np.unique(np.concatenate([bounds, bp, s_a, s_b[-1:]]))
    x0, x1 = bounds[:-1], bounds[1:]
    keep = x1 - x0 > 1e-9
    x0, x1 = x0[keep], x1[keep]
    xm = 0.5 * (x0 + x1)
    row = np.clip(np.searchsorted(s_a, xm, side="right") - 1, 0, n_rows - 1)
    pos = d > 0
    slope = np.where(pos, (v_b**2 - v_a**2) / np.where(pos, d, 1.0), 0.0)  # d(v^2)/ds

    def speed(x):
        return np.sqrt(np.maximum(v_a[row] ** 2 + slope[row] * (x - s_a[row]), 0.0))

    u, w = speed(x0), speed(x1)
    hh = x1 - x0
    acc = 0.5 * slope[row]
    with np.errstate(divide="ignore"):
        dt = np.where(u + w > 0, 2 * hh / np.where(u + w > 0, u + w, 1.0), np.inf)
    if not np.all(np.isfinite(dt)):
        raise ValueError("the trajectory stands still over a step (v = 0 at both ends)")
    v_m = np.sqrt(0.5 * (u**2 + w**2))  # speed at the step's distance midpoint
    v_t = 0.5 * (u + w)  # time-mean speed: P dt = F h
    # track at the midpoints
    grad = np.asarray(segment.gradient_at(xm), dtype=float) * np.ones_like(xm)
    radius = np.asarray(segment.radius_at(xm), dtype=float) * np.ones_like(xm)
    tunnel = np.asarray(segment.in_tunnel_at(xm), dtype=float) * np.ones_like(xm)
    lim = np.asarray(segment.speed_limit_at(xm), dtype=float) * np.ones_like(xm)
    M, M_ef = vehicle.mass_kg, vehicle.effective_mass_kg
    A, B, C = _davis_abc(vehicle)
    r_b = A + B * v_m + C * v_m**2
    r_g = M * vehicle.g * np.sin(np.radians(grad))
    r_c = _roeckl(radius, M)
    r_t = (vehicle.tunnel_factor - 1.0) * C * v_m**2 * tunnel
    force = M_ef * acc + r_b + r_g + r_c + r_t
    f_t = np.maximum(force, 0.0)
    f_b = np.maximum(-force, 0.0)
    if model == "wang_rakha":
        f_e = f_b
    else:
        f_lim = np.minimum(_electric_limit(v_m, grad, vehicle, model),
                           M_ef * vehicle.decel_limit)
        f_e = np.minimum(f_b, f_lim)
    f_f = f_b - f_e
    decel = np.maximum(-acc, 0.0)
    with np.errstate(divide="ignore", over="ignore"):
        wr = np.where(decel > 0, np.exp(-vehicle.regen_alpha / np.where(decel > 0, decel, 1.0)),
                      0.0)
    if model == "physical":
        p_el = np.where(f_e > 0, np.maximum(vehicle.regen_chain_efficiency * f_e * v_t
                                            - vehicle.regen_noload_loss_W, 0.0), 0.0)
    elif model == "constant":
        p_el = vehicle.regen_constant * f_e * v_t
    elif model == "wang_rakha":
        p_el = wr * f_b * v_t
    else:
        p_el = wr * f_e * v_t
    aux = np.minimum(p_el, vehicle.aux_power_W)
    used_p = aux + receptivity * (p_el - aux)

    # energies per step
    trac_w = f_t * hh
    e_el, e_aux, e_used = p_el * dt, aux * dt, used_p * dt
    supply = trac_w / vehicle.transfer_efficiency
    per_row = pd.DataFrame({
        "row": row, "dt": dt, "traction_work_J": trac_w, "electric_work_J": f_e * hh,
        "friction_work_J": f_f * hh, "regen_J": e_el, "used_J": e_used,
        "net_J": supply - e_used}).groupby("row").sum()
    per_row = per_row.reindex(range(n_rows), fill_value=0.0)

    # limits: excursions beyond the vehicle's (positive = beyond)
    te = _tractive_effort(v_m, grad, vehicle)
    trac_excess = np.where(f_t > 0, (f_t - te) / np.maximum(te, 1.0), -np.inf)
    k_t = int(np.argmax(trac_excess))
    limits = dict(
        traction_over_effort=float(trac_excess[k_t]),  # largest (F - F_T)/F_T while pulling
        traction_over_effort_at_m=float(xm[k_t]),
        accel_over_limit=float(np.max(np.where(force > 0, acc, -np.inf)) - vehicle.accel_limit),
        decel_over_limit=float(np.max(-acc) - vehicle.decel_limit),
        speed_over_limit=float(np.max(np.maximum(u, w) - np.minimum(lim, vehicle.line_speed))),
        friction_over_limit=(float(np.max(f_f) - vehicle.friction_force_N)
                             if vehicle.friction_force_N is not None else -math.inf),
    )
    traction_work = float(trac_w.sum())
    used = float(e_used.sum())
    return Recost(
        time_s=float(dt.sum()), traction_work_J=traction_work,
        traction_supply_J=traction_work / vehicle.transfer_efficiency,
        regen_J=float(e_el.sum()), aux_served_J=float(e_aux.sum()), used_J=used,
        net_J=traction_work / vehicle.transfer_efficiency - used,
        running_work_J=float((r_b * hh).sum()), grade_work_J=float((r_g * hh).sum()),
        curve_work_J=float((r_c * hh).sum()), tunnel_work_J=float((r_t * hh).sum()),
        electric_work_J=float((f_e * hh).sum()), friction_work_J=float((f_f * hh).sum()),
        kinetic_change_J=0.5 * M_ef * (v_b[-1] ** 2 - v_a[0] ** 2), n_steps=int(len(hh)),
        limits=limits, rows=per_row)


def relative_error(dp_net_J: float, dp_traction_J: float, recost_net_J: float) -> tuple:
    """(re-costed - DP) net energy over the normaliser, and the normaliser [J].

    The normaliser is |DP net energy|, except for a near-zero net (|net| < 10 % of the DP's
    traction supply energy), where it is max(|net|, traction supply energy)."""
    net = abs(dp_net_J)
    norm = net if net >= 0.1 * dp_traction_J else max(net, dp_traction_J)
    return (recost_net_J - dp_net_J) / norm, norm
