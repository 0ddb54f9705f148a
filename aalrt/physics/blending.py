"""Brake blending: how a braking force is shared between the electric and friction brakes,
and what fraction of the electric brake's work reaches the DC link.

The thesis (section 2.2.3) splits the braking force into electric and friction parts
(eqs. 2.67-2.74) and then multiplies the electric part by the Wang-Rakha efficiency
eta = exp(-alpha/|a|) of eq. 2.79, evaluated at the *total* deceleration a. Read that way, a
friction force that raises a also raises the efficiency credited to the electric brake, so an
optimiser "buys" efficiency with friction -- no brake controller works like that. Four named
models (``Vehicle.regen_model``), each a statement of what eta is a fraction of:

``"physical"`` (default)
    Electric brake first: F_e = min(F_b, F_e,max(v)), friction F_f = F_b - F_e only beyond the
    electric brake's force and power limits (:func:`aalrt.physics.traction.max_regen_force`) and
    below its fade-out speed (``regen_fade_speeds``). The traction chain converts the
    mechanical power P_m = F_e v with an efficiency that depends on power through its
    no-load losses: P_el = max(eta_c P_m - P_0, 0) (:func:`chain_efficiency`). The auxiliary
    load ``aux_power_W`` is served first from P_el (:func:`split_regen`). All four
    parameters are assumed (``data/vehicle/aalrt.yaml``, ``assumed_blending``).
``"thesis"``
    The thesis's application, kept to reproduce its tables: P_el = eta(a) F_e v with
    eta(a) = exp(-alpha/a) of the total deceleration and F_e from the problem's accounting
    (:class:`aalrt.braking.BrakingProblem`). Not physically consistent: see above.
``"wang_rakha"``
    Eq. 2.79 as its authors use it (J. Wang and H. A. Rakha, "Electric train energy
    consumption modeling", Applied Energy 193, 2017): an empirical fraction of *all* the
    braking energy at the wheels, P_el = eta(a) F_b v, calibrated on whole-vehicle data from
    Portland and validated on Chicago. There is no separate friction term: the blending with
    friction and the chain losses are inside the fitted eta (the thesis's own words,
    section 2.2.3: "the part of total braking energy that can be successfully restored").
``"constant"``
    Electric brake first as in ``"physical"`` (without fade-out or no-load losses), a
    constant efficiency ``regen_constant``: the model of TTOBench train files
    ("efficiency reg brake").

Under ``"thesis"``, ``"constant"`` and ``"wang_rakha"`` the electric-brake force limit is
eq. 2.43 (or a train file's own limits); only ``"physical"`` adds the fade-out.
"""

from __future__ import annotations

import numpy as np

from ..io.vehicle import REGEN_MODELS, Vehicle
from .traction import max_regen_force, wang_rakha_efficiency

MODELS = REGEN_MODELS


def fade_factor(speed, vehicle: Vehicle):
    """Share of the electric brake's force available at ``speed`` (physical model). [-]

    1 above ``regen_fade_speeds[0]``, 0 below ``regen_fade_speeds[1]``, linear in between.
    """
    v = np.asarray(speed, dtype=float)
    full, zero = vehicle.regen_fade_speeds
    if full <= zero:
        out = (v >= full).astype(float)
    else:
        out = np.clip((v - zero) / (full - zero), 0.0, 1.0)
    return out if out.ndim else float(out)


def electric_brake_limit(speed, gradient_deg, vehicle: Vehicle, model: str | None = None):
    """Largest electric braking force at ``speed`` under the blending model. [N]

    Eq. 2.43 (:func:`aalrt.physics.traction.max_regen_force`), times :func:`fade_factor` under the
    physical model.
    """
    model = model or vehicle.regen_model
    f = max_regen_force(speed, gradient_deg, vehicle)
    if model == "physical":
        f = f * fade_factor(speed, vehicle)
    return f


def chain_efficiency(mech_power_W, vehicle: Vehicle):
    """Efficiency of the traction chain in braking, P_el / P_m, physical model. [-]

    P_el = max(eta_c P_m - P_0, 0) with eta_c = ``regen_chain_efficiency`` and
    P_0 = ``regen_noload_loss_W``: 0.85 - 10 kW / P_m for the AALRT (0.83 at the 364 kW
    power limit, 0.75 at 100 kW, 0 below 11.8 kW). 0 where P_m <= 0.
    """
    p = np.asarray(mech_power_W, dtype=float)
    el = np.maximum(vehicle.regen_chain_efficiency * p - vehicle.regen_noload_loss_W, 0.0)
    out = np.divide(el, p, out=np.zeros_like(p), where=p > 0)
    return out if out.ndim else float(out)


def regen_power(electric_force, brake_force, speed, decel, vehicle: Vehicle,
                model: str | None = None):
    """Electrical power delivered by the traction chain while braking. [W]

    Parameters
    ----------
    electric_force : numeric
        Force of the electric brake F_e (>= 0). [N]
    brake_force : numeric
        Total braking force F_b = F_e + F_f the brakes supply (used by ``"wang_rakha"``). [N]
    speed : numeric
        Train speed. [m/s]
    decel : numeric
        Total deceleration a, positive while braking (used by ``"thesis"``, ``"wang_rakha"``).
        [m/s^2]
    vehicle : Vehicle
    model : str, optional
        One of :data:`MODELS`; the vehicle's ``regen_model`` by default.

    Returns
    -------
    numeric
        P_el >= 0, before the auxiliary load takes its share (:func:`split_regen`). [W]
    """
    model = model or vehicle.regen_model
    v = np.asarray(speed, dtype=float)
    f_e = np.asarray(electric_force, dtype=float)
    if model == "thesis":
        out = wang_rakha_efficiency(decel, vehicle.regen_alpha) * f_e * v
    elif model == "wang_rakha":
        out = wang_rakha_efficiency(decel, vehicle.regen_alpha) * np.maximum(brake_force, 0) * v
    elif model == "constant":
        out = vehicle.regen_constant * f_e * v
    elif model == "physical":
        out = np.maximum(vehicle.regen_chain_efficiency * f_e * v
                         - np.where(f_e * v > 0, vehicle.regen_noload_loss_W, 0.0), 0.0)
    else:
        raise ValueError(f"model must be one of {list(MODELS)}, got {model!r}")
    out = np.asarray(out, dtype=float)
    return out if out.ndim else float(out)


def electric_force_for_power(power_W, speed, vehicle: Vehicle, model: str | None = None):
    """Electric braking force at which the traction chain delivers ``power_W``: the inverse
    of :func:`regen_power` in F_e, where it has one in closed form. [N]

    ``"constant"``: F_e = P / (eta v); ``"physical"``: F_e = (P + P_nl) / (eta_chain v), the
    no-load loss P_nl included. The efficiency of ``"thesis"`` and ``"wang_rakha"`` depends
    on the deceleration, so they have no such inverse (ValueError). inf where ``speed`` is 0.

    Parameters
    ----------
    power_W : numeric
        Electrical power P_el > 0, before the auxiliaries' share. [W]
    speed : numeric
        Train speed. [m/s]
    vehicle : Vehicle
    model : str, optional
        ``"constant"`` or ``"physical"``; the vehicle's ``regen_model`` by default.
    """
    model = model or vehicle.regen_model
    if model == "constant":
        eta, loss = float(vehicle.regen_constant), 0.0
    elif model == "physical":
        eta, loss = float(vehicle.regen_chain_efficiency), float(vehicle.regen_noload_loss_W)
    else:
        raise ValueError(f"electric_force_for_power: model must be 'constant' or 'physical' "
                         f"(P_el(F_e) inverts in closed form only there), got {model!r}")
    v = np.asarray(speed, dtype=float)
    with np.errstate(divide="ignore"):
        out = np.where(v > 0, (np.asarray(power_W, dtype=float) + loss)
                       / (eta * np.where(v > 0, v, 1.0)), np.inf)
    return out if out.ndim else float(out)


def split_regen(regen_power_W, vehicle: Vehicle, receptivity: float = 1.0):
    """Share regenerated power between the vehicle's auxiliaries and the line. [W]

    The auxiliary load is served first: P_aux_served = min(P_el, P_aux); the surplus
    P_el - P_aux_served goes to the line, where a fraction ``receptivity`` is used.

    Returns
    -------
    tuple of numeric
        (power to the auxiliaries, power offered to the line, power used on the line). [W]
    """
    p = np.asarray(regen_power_W, dtype=float)
    aux = np.minimum(p, vehicle.aux_power_W)
    line = p - aux
    return aux, line, receptivity * line
