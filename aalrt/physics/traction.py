"""Tractive effort, electric braking limits, regeneration efficiency and balancing speed.

Thesis sections 2.1.8-2.1.9, 2.2.3 and 3.4-3.5.
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import brentq

from .._validation import check_choice, check_gradient, check_nonnegative
from ..io.vehicle import Vehicle
from .adhesion import adhesion_force
from .resistance import grade_resistance, running_resistance


def power_limited_effort(speed, power_W: float, efficiency: float = 0.7):
    """Power-limited tractive effort eta P_max / v, eq. 2.41 (364/v kN for the AALRT, eq. 3.10).

    Parameters
    ----------
    speed : numeric
        Train speed, >= 0; at v = 0 the result is +inf (no warning). [m/s]
    power_W : float
        Maximum motor power P_max. [W]
    efficiency : float
        Energy transfer efficiency eta. [-]

    Returns
    -------
    numeric
        Force the motors can deliver at that speed. [N]
    """
    v = check_nonnegative("speed", speed)
    with np.errstate(divide="ignore", over="ignore"):  # eta P / 0 -> inf, by design
        out = np.divide(efficiency * power_W, v)
    return out if out.ndim else float(out)


def tractive_effort(speed, gradient_deg, vehicle: Vehicle):
    """Available tractive effort min(F_a, eta P/v), eqs. 2.42 and 3.11.

    Finite at standstill (the adhesion limit applies there).

    Parameters
    ----------
    speed : numeric
        Train speed, >= 0. [m/s]
    gradient_deg : numeric
        Rail gradient within +/-10. [degree]
    vehicle : Vehicle

    Returns
    -------
    numeric
        Maximum tractive effort. [N]
    """
    if vehicle.traction_power_W is None:
        f_power = power_limited_effort(speed, vehicle.max_power_W, vehicle.transfer_efficiency)
    else:  # a wheel-power limit of its own (TTOBench train files)
        f_power = power_limited_effort(speed, vehicle.traction_power_W, 1.0)
    f = np.minimum(adhesion_force(speed, gradient_deg, vehicle), f_power)
    if vehicle.traction_force_N is not None:
        f = np.minimum(f, vehicle.traction_force_N)
    return f


def max_regen_force(speed, gradient_deg, vehicle: Vehicle):
    """Maximum electric (regenerative) braking force F_eb^max, eq. 2.43.

    The thesis takes it equal in magnitude to the tractive effort at the same speed:
    power-limited (0.7 x 520 kW / v) above about 6.1 m/s, adhesion-limited below. A vehicle
    with limits of its own (``regen_power_W``, ``regen_force_N``, as TTOBench train files
    give) uses min(regen_force_N, adhesion, regen_power_W / v) instead. The fade-out of the
    electric brake at low speed belongs to the physical blending model,
    :func:`aalrt.physics.blending.electric_brake_limit`.

    Returns
    -------
    numeric
        Magnitude of the maximum electric braking force. [N]
    """
    if vehicle.regen_power_W is None and vehicle.regen_force_N is None:
        return tractive_effort(speed, gradient_deg, vehicle)
    f = adhesion_force(speed, gradient_deg, vehicle)
    if vehicle.regen_power_W is not None:
        f = np.minimum(f, power_limited_effort(speed, vehicle.regen_power_W, 1.0))
    if vehicle.regen_force_N is not None:
        f = np.minimum(f, vehicle.regen_force_N)
    return f


def max_braking_force(vehicle: Vehicle, decel_limit: float | None = None) -> float:
    """Braking force allowed by the deceleration limit, F_br^max = M_ef a_max, eq. 2.71.

    Parameters
    ----------
    vehicle : Vehicle
    decel_limit : float, optional
        Deceleration limit; the vehicle's normal limit (1 m/s^2) by default. [m/s^2]

    Returns
    -------
    float
        59,240 N at rated load (eq. 3.12). [N]
    """
    a = vehicle.decel_limit if decel_limit is None else decel_limit
    return vehicle.effective_mass_kg * float(check_nonnegative("decel_limit", a))


def wang_rakha_efficiency(decel, alpha: float = 0.65):
    """Wang-Rakha regeneration efficiency eta = exp(-alpha/|a|) while braking, eq. 2.79.

    Parameters
    ----------
    decel : numeric
        Braking deceleration, positive while braking; zero or negative gives 0. [m/s^2]
    alpha : float
        Model parameter alpha_re (0.65 m/s^2, calibrated on Portland/Chicago data). [m/s^2]

    Returns
    -------
    numeric
        Efficiency in [0, 1); 0.5220 at 1 m/s^2, exp(-1) = 0.3679 at a = alpha. [-]
    """
    a = np.asarray(decel, dtype=float)
    ratio = np.divide(alpha, a, out=np.full_like(a, np.inf), where=a > 0)
    out = np.exp(-ratio)  # exp(-inf) = 0 where not braking
    return out if out.ndim else float(out)


def regen_efficiency(decel, vehicle: Vehicle | None = None, model: str | None = None,
                     alpha: float | None = None, constant: float | None = None):
    """Regeneration efficiency of the vehicle's model (Wang-Rakha by default).

    Parameters
    ----------
    decel : numeric
        Braking deceleration, positive while braking. [m/s^2]
    vehicle : Vehicle, optional
        Supplies ``regen_model``, ``regen_alpha`` and ``regen_constant``.
    model : {"wang_rakha", "thesis", "constant"}, optional
        Overrides the vehicle's model (``"thesis"`` and ``"wang_rakha"`` both evaluate
        eq. 2.79; they differ in what it multiplies, see :mod:`aalrt.physics.blending`). The
        physical model's efficiency depends on power, not deceleration: it is
        :func:`aalrt.physics.blending.chain_efficiency`, and asking for it here is an error.
    alpha, constant : float, optional
        Override the vehicle's Wang-Rakha parameter [m/s^2] or constant efficiency [-].

    Returns
    -------
    numeric
        Efficiency eta_re; eq. 2.79 or the constant while braking, 0 otherwise. [-]
    """
    model = model or (vehicle.regen_model if vehicle else "wang_rakha")
    check_choice("model", model, ("wang_rakha", "thesis", "constant", "physical"))
    if model == "physical":
        raise ValueError("regen_model='physical' has no efficiency of the deceleration: its "
                         "chain efficiency depends on power, "
                         "aalrt.physics.blending.chain_efficiency")
    if model in ("wang_rakha", "thesis"):
        alpha = alpha if alpha is not None else (vehicle.regen_alpha if vehicle else 0.65)
        return wang_rakha_efficiency(decel, alpha)
    c = constant if constant is not None else (vehicle.regen_constant if vehicle else 0.7)
    a = np.asarray(decel, dtype=float)
    out = np.where(a > 0, c, 0.0)
    return out if out.ndim else float(out)


def balancing_speed(gradient_deg: float, vehicle: Vehicle, v_max: float = 100.0) -> float:
    """Speed at which the tractive effort equals running plus grade resistance.

    Solves ``tractive_effort(v) = R_b(v) + R_g`` with Brent's method. Where traction
    exceeds resistance up to ``v_max`` (level or downhill track) there is no balance
    point below it and ``inf`` is returned; the braking run then starts at line speed.

    With the thesis's coefficients and g = 9.8 m/s^2 the 2.767 degree climb
    Meskel Square-1 -> Legehar gives 12.5643 m/s, 0.014 % under the thesis's 12.5661 m/s;
    g = 9.81 (Table 3.1) gives 12.5522 m/s (0.11 % under). See ``tests/physics/test_traction.py``.

    Parameters
    ----------
    gradient_deg : float
        Rail gradient within +/-10. [degree]
    vehicle : Vehicle
    v_max : float
        Upper end of the search. [m/s]

    Returns
    -------
    float
        Balancing speed. [m/s]

    Raises
    ------
    ValueError
        If even the standstill tractive effort cannot overcome the resistances.
    """
    grad = float(check_gradient(gradient_deg))
    r_g = grade_resistance(grad, vehicle)

    def surplus(v):
        return float(tractive_effort(v, grad, vehicle) - running_resistance(v, vehicle) - r_g)

    if surplus(0.0) <= 0:
        raise ValueError(
            f"the vehicle cannot start on gradient_deg={grad:g}: tractive effort at standstill "
            f"{float(tractive_effort(0.0, grad, vehicle)):.0f} N does not exceed the resistance"
        )
    if surplus(v_max) > 0:
        return float("inf")
    return float(brentq(surplus, 1e-6, v_max, xtol=1e-10, rtol=1e-12))
