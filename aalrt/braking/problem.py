"""The discrete braking model of thesis section 2.2 and its energy ledger.

A braking run from ``v0`` to standstill is cut into ``n_steps`` equal speed steps
(eq. 2.45). Within step k the deceleration a_k is constant, so the step's distance and
time follow from it (eqs. 2.48-2.49):

    ds_k = (v_k^2 - v_{k+1}^2) / (2 a_k),     dt_k = (v_k - v_{k+1}) / a_k.

The decision is a_k (equivalently ds_k). Its bounds:

* deceleration limit a_k <= a_max (eqs. 2.51-2.52);
* coasting bound (eq. 2.54). The thesis writes ds_k <= |0.5 M (v_k^2 - v_{k+1}^2) / R|,
  i.e. a_k >= |R|/M. The absolute value is wrong downhill: there R < 0 accelerates the
  train, so *any* positive deceleration needs brake force and none is "slower than
  coasting". The physical bound (default, ``coasting="physical"``) is a_k >= R/M_ef where
  R > 0 (uphill the train cannot decelerate less than it does coasting, without traction)
  and a_k >= ``min_decel`` otherwise. ``coasting="thesis"`` keeps eq. 2.54 as printed;
* jerk limit (eqs. 2.55-2.64). The thesis solves only a_k^2 - a_k a_{k-1} - J dv <= 0,
  i.e. the upper side a_k - a_{k-1} <= J dt_k, and its "lower root" (eq. 2.61) is negative,
  so it never bounds a decrease of deceleration. We impose the two-sided limit
  |a_k - a_{k-1}| <= J dt_k with dt_k = dv_k / a_k. The run starts from a_0 = the coasting
  deceleration at v0 (traction off, brakes not yet applied; ``a0`` changes it), so the jerk
  limit governs the brake application, not the traction cut-off;
* total distance sum(ds_k) <= ``max_distance_m`` when given;
* brake capacity, for a vehicle whose friction brake is limited (``friction_force_N``, e.g.
  a TTOBench train's "max pn braking force"; 0: no friction brake): the brakes supply
  F_b = M_ef a_k - R, at most the electric brake's limit min(F_max, F_br) plus
  ``friction_force_N`` at the step's mean speed, so a_k <= (min(F_max, F_br) + F_fric,max
  + R) / M_ef. Where that is below a_max the train brakes at what its brakes give, so
  it brakes *earlier* (a longer braking): that is what a train with weaker brakes does,
  and every solver sees it as the step's upper bound. A braking that cannot fit
  ``max_distance_m`` even at capacity, or a step where the brakes cannot even give the
  smallest deceleration (a descent the train cannot stop on), is an
  :class:`InfeasibleBrakingError` naming the step, its speeds and the forces; a profile
  that asks more of the brakes (the thesis's CBR at a_max, given to :func:`aalrt.solve`
  directly) lists each such step in ``BrakingResult.violations`` (``feasible`` False).
  The
  capacity bounds the total braking force, whatever the accounting (under
  ``accounting="thesis"`` the ledger's split of it is the thesis's). With
  ``friction_force_N=None`` (the AALRT vehicle, and any vehicle whose friction brake is
  not limiting) there is no such bound.

Energy of a step: two named accountings and four regeneration models
--------------------------------------------------------------------
With v_bar the step's mean speed, R = R_b(v_bar) + R_g, F_max the electric brake's limit
(:func:`aalrt.physics.blending.electric_brake_limit`: eq. 2.43, with the fade-out under the physical
model), F_br = M_ef a_max (eq. 2.71), the step's energy is E_k = P_el dt_k, with P_el from
:func:`aalrt.physics.blending.regen_power` for the vehicle's ``regen_model`` (``"physical"`` by
default; ``"thesis"`` is eta(a_k) F_eb v_bar, i.e. E_k = eta(a_k) F_eb ds_k of eq. 2.78). The
electric force F_eb comes from the accounting:

``accounting="thesis"``
    F_eb = min(M_ef a, F_max, F_br) - max(0, R), floored at 0 (eqs. 2.67-2.74 as the
    thesis's constant-rate figures are computed). It reproduces Table 4.4 and the CBR
    columns of Tables 4.1-4.3 (``tests/braking/test_thesis_tables.py``). It subtracts the
    resistances from the power-limited electric force, as if they consumed motor power,
    and ignores gravity's help downhill (so every downhill run gives the same 3.107 MJ).
    Only meaningful with ``regen_model="thesis"`` or ``"constant"``.
``accounting="force-balance"`` (default)
    The brakes supply what the resistances do not: F_b = M_ef a - R. The electric brake
    takes F_eb = clip(F_b, 0, min(F_max, F_br)) and the friction brake the rest.
    This is the physically consistent ledger. Under ``regen_model="wang_rakha"`` there is
    no split: F_eb = max(F_b, 0) is all the braking force at the wheels, and eta is the
    recovered fraction of it.

On a run with a track profile the steps need not share one gradient: each can carry the
track under it (:func:`step_track`, :meth:`BrakingProblem.on_track`), and
:func:`aalrt.solve` puts it where the solution's braking actually is (a fixed point; the
braking zone's section of its Notes).

Every step's ledger balances exactly:
    KE released = work against grade + work against running resistance
                  + electric braking work + friction braking work,
and electric braking work = regenerated energy + conversion loss.
"""

from __future__ import annotations

import dataclasses
from typing import TYPE_CHECKING

import numpy as np
import pandas as pd

from .._validation import check_choice, check_gradient, check_int, check_nonnegative
from ..io.vehicle import REGEN_MODELS, Vehicle
from ..physics.blending import electric_brake_limit, regen_power
from ..physics.resistance import (
    curve_resistance,
    davis_coefficients,
    grade_resistance,
    running_resistance,
    tunnel_resistance,
)
from ..physics.traction import balancing_speed

if TYPE_CHECKING:
    from ..io.line import Segment


ACCOUNTINGS = ("force-balance", "thesis")


COASTING = ("physical", "thesis")


_FROM_VEHICLE = object()


BRAKE_MARGIN = 1.02  # full-rate braking distance x 1.02: room for the jerk-limited onset


LEDGER_COLUMNS = ["ke_released_J", "grade_work_J", "running_work_J", "electric_work_J",
                  "friction_work_J", "regen_energy_J", "conversion_loss_J"]


def _per_step(x, steps, ndim):
    """x[steps], shaped to broadcast along the first axis of an ndim-dimensional array."""
    y = x[steps]
    return y if np.ndim(y) == 0 else y.reshape(y.shape + (1,) * max(ndim - 1, 0))


class InfeasibleBrakingError(ValueError):
    """The braking problem has no feasible profile; the message names the step and bounds."""


# ------------------------------------------------- the braking zone of a profiled run
def _zone_curve_force(vehicle: Vehicle, segment: Segment, a: float, b: float) -> float:
    """Mean curve resistance on [a, b] of the run (0 on straight track). [N]"""
    if segment.profile is None or b <= a:
        return 0.0
    n = max(int(np.ceil(b - a)), 1)
    x = a + (np.arange(n) + 0.5) * (b - a) / n
    return float(np.mean(curve_resistance(segment.radius_at(x), vehicle)))


def _braking_start_speed(vehicle: Vehicle, segment: Segment, decel: float) -> float:
    """Highest v0 whose full-rate braking zone starts where the limit allows v0. [m/s]

    v0 is consistent when v0 <= the speed limit at the zone's start L - 1.02 v0^2/(2 a)
    and the full-rate braking curve from there stays under every lower limit nearer the
    stop. Scanned on a 0.01 m/s grid from the line speed down, and at each limit.
    """
    L = segment.length_m
    a = decel / BRAKE_MARGIN
    v = np.arange(vehicle.line_speed, 0.0, -0.01)
    if segment.profile is not None:  # the limits themselves are candidates too
        lims = segment.profile.speed_limit[:, 1]
        v = np.unique(np.r_[v, lims[lims < vehicle.line_speed]])[::-1]
    d = np.minimum(v**2 / (2 * a), L)
    s0 = L - d
    ok = v <= np.asarray(segment.speed_limit_at(s0), dtype=float) + 1e-9
    prof = segment.profile
    if prof is not None:
        starts, lims = prof.speed_limit[:, 0], prof.speed_limit[:, 1]
        for x, lim in zip(starts, lims, strict=True):
            inside = x > s0  # a limit section that begins inside the zone
            v_at = np.sqrt(np.maximum(v**2 - 2 * a * (x - s0), 0.0))
            ok &= ~inside | (v_at <= lim + 1e-9)
    if not ok.any():
        raise ValueError(f"no braking start speed fits the speed limits of {segment.label}")
    return float(v[np.flatnonzero(ok)[0]])


def braking_zone(vehicle: Vehicle, segment: Segment, v0: float | None = None,
                 zone_m: float | None = None, decel_limit: float | None = None) -> dict:
    """Where a run's final braking happens and the constant track the speed-step model sees.

    The thesis's braking model (section 2.2) has one gradient. On a run with a profile it
    gets the *braking zone's*: the last ``zone_m`` metres before the stop (by default the
    full-rate distance 1.02 v0^2 / (2 a_max)). In the constant case (no profile) the zone's
    gradient is the run's, so every thesis number is unchanged.

    Parameters
    ----------
    vehicle : Vehicle
    segment : Segment
    v0 : float, optional
        Braking start speed; by default the highest speed consistent with the speed limit
        where braking starts and with every lower limit nearer the stop (a
        fixed point, since the zone's length depends on v0), capped by the line speed and
        the balancing speed on the zone's gradient. [m/s]
    zone_m : float, optional
        Length of the zone (e.g. the distance a solver's braking actually used). [m]
    decel_limit : float, optional
        Deceleration limit; the vehicle's by default. [m/s^2]

    Returns
    -------
    dict
        ``v0`` [m/s]; ``start_m``, ``zone_m`` [m]; ``track_gradient_deg``, the zone's
        length-weighted mean gradient [degree]; ``curve_force_N``, its mean curve resistance
        (:func:`aalrt.physics.resistance.curve_resistance`) [N]; ``gradient_deg``, the equivalent
        gradient with M g sin(theta) = M g sin(theta_track) + R_c, for the problem [degree];
        ``tunnel_fraction`` [-]; ``vehicle``, the vehicle with its Davis C raised by the
        tunnel share of the zone (``tunnel_factor``; the vehicle itself without tunnels).
    """
    a_max = vehicle.decel_limit if decel_limit is None else float(decel_limit)
    L = segment.length_m
    if v0 is None:
        if segment.profile is None:
            v0 = vehicle.line_speed if segment.speed_limit is None else min(
                vehicle.line_speed, segment.speed_limit)
        else:
            v0 = _braking_start_speed(vehicle, segment, a_max)
        for _ in range(5):  # the balancing speed on the zone's own gradient
            d = min(BRAKE_MARGIN * v0**2 / (2 * a_max), L)
            v_bal = balancing_speed(segment.mean_gradient_deg(L - d, L), vehicle)
            if v_bal >= v0:
                break
            v0 = v_bal
    d = min(BRAKE_MARGIN * v0**2 / (2 * a_max), L) if zone_m is None else min(float(zone_m), L)
    s0 = L - d
    grad = segment.mean_gradient_deg(s0, L)
    rc = _zone_curve_force(vehicle, segment, s0, L)
    sin_eq = np.sin(np.radians(grad)) + rc / (vehicle.mass_kg * vehicle.g)
    grad_eq = float(np.degrees(np.arcsin(sin_eq))) if rc else float(grad)
    frac = segment.profile.tunnel_fraction(s0, L) if segment.profile is not None else 0.0
    veh = vehicle
    if frac > 0 and vehicle.tunnel_factor != 1.0:
        A, B, C = davis_coefficients(vehicle)
        veh = dataclasses.replace(vehicle, davis=(A, B, C * (1 + frac * (vehicle.tunnel_factor
                                                                      - 1))), davis_scale=1.0)
    return dict(v0=float(v0), start_m=float(s0), zone_m=float(d), track_gradient_deg=grad,
                curve_force_N=rc, gradient_deg=grad_eq, tunnel_fraction=frac, vehicle=veh)


def step_track(vehicle: Vehicle, segment: Segment, distances) -> dict:
    """The track under each speed step of a braking that ends at the stop.

    Step k of a braking with step distances ds (first step first) covers
    [L - sum_{j>=k} ds_j, L - sum_{j>k} ds_j] of the run of length L. Over that interval
    this gives its length-weighted mean gradient, its mean curve resistance
    (:func:`aalrt.physics.resistance.curve_resistance`) and its tunnel share, and the equivalent
    gradient with M g sin(theta) = M g sin(theta_track) + R_c that the speed-step model uses.
    Work against grade over a step is then exact, wherever the step lies.

    Parameters
    ----------
    vehicle : Vehicle
    segment : Segment
        A run with a track profile (:attr:`aalrt.Segment.profile`).
    distances : array_like
        Step distances ds_k, >= 0, summing to at most the run's length. [m]

    Returns
    -------
    dict
        Per-step arrays ``start_m``, ``end_m`` [m]; ``track_gradient_deg``,
        ``gradient_deg`` [degree]; ``curve_force_N`` [N]; ``tunnel_fraction`` [-].
    """
    ds = np.asarray(distances, dtype=float)
    if ds.ndim != 1 or not np.all(np.isfinite(ds)) or np.any(ds < 0):
        raise ValueError(f"distances must be a 1-D array of finite step distances >= 0 [m], "
                         f"got {distances!r:.80}")
    L = segment.length_m
    to_stop = np.cumsum(ds[::-1])[::-1]  # from each step's start to the stop
    if to_stop.size and to_stop[0] > L * (1 + 1e-9) + 1e-9:
        raise ValueError(f"the braking's {to_stop[0]:.1f} m exceed the run {segment.label} "
                         f"({L:g} m)")
    start = np.clip(L - to_stop, 0.0, L)
    end = np.clip(np.r_[start[1:], L], 0.0, L)
    grad = np.array([segment.mean_gradient_deg(a, b) for a, b in zip(start, end, strict=True)])
    rc = np.array([_zone_curve_force(vehicle, segment, a, b)
                   for a, b in zip(start, end, strict=True)])
    prof = segment.profile
    frac = (np.zeros_like(grad) if prof is None else
            np.array([prof.tunnel_fraction(a, b) for a, b in zip(start, end, strict=True)]))
    sin_eq = np.sin(np.radians(grad)) + rc / (vehicle.mass_kg * vehicle.g)
    grad_eq = np.where(rc != 0, np.degrees(np.arcsin(np.clip(sin_eq, -1, 1))), grad)
    return dict(start_m=start, end_m=end, track_gradient_deg=grad, curve_force_N=rc,
                gradient_deg=grad_eq, tunnel_fraction=frac)


class BrakingProblem:
    """One braking run from ``v0`` to standstill, on one gradient or one per speed step.

    Parameters
    ----------
    vehicle : Vehicle
    gradient_deg : float or array_like
        Gradient in the direction of travel, positive uphill: one for the run (the
        thesis's set-up) or one per speed step (the track under each step,
        :meth:`on_track`; ``gradient_deg`` is then their mean). [degree]
    v0 : float, optional
        Speed at which braking starts; ``None`` means min(line speed, balancing speed). [m/s]
    n_steps : int
        Number of equal speed steps N-1 of eq. 2.45 (100 by default). [-]
    accounting : {"force-balance", "thesis"}
        Energy ledger, see the module docstring. Reproducing the thesis's tables needs
        ``"thesis"`` explicitly.
    jerk_limit : float or None
        Jerk limit J; the vehicle's (2 m/s^3) by default, ``None`` switches the jerk
        coupling off. [m/s^3]
    decel_limit : float, optional
        Deceleration limit a_max; the vehicle's (1 m/s^2) by default. [m/s^2]
    max_distance_m : float, optional
        Upper bound on the braking distance. [m]
    coasting : {"physical", "thesis"}
        Coasting bound, see the module docstring.
    a0 : float, optional
        Deceleration before the first step, for the jerk limit; ``None`` means the coasting
        deceleration max(R(v0), 0)/M_ef. [m/s^2]
    min_decel : float
        Smallest deceleration considered where coasting gives no bound (downhill), so
        every step ends in finite distance. [m/s^2]
    regen_model : {"physical", "thesis", "wang_rakha", "constant"}, optional
        Regeneration model (:mod:`aalrt.physics.blending`); the vehicle's (``"physical"`` for
        :meth:`Vehicle.aalrt`) by default. ``accounting="thesis"`` needs ``"thesis"`` or
        ``"constant"``.
    tunnel_fraction : float or array_like
        Share of the braking (or of each speed step) inside a tunnel, which adds
        :func:`aalrt.physics.resistance.tunnel_resistance` times it to the running resistance. [-]

    Raises
    ------
    InfeasibleBrakingError
        When a step's lower deceleration bound exceeds its upper bound.
    """

    def __init__(self, vehicle: Vehicle, gradient_deg: float, v0: float | None = None,
                 n_steps: int = 100, accounting: str = "force-balance",
                 jerk_limit=_FROM_VEHICLE, decel_limit: float | None = None,
                 max_distance_m: float | None = None, coasting: str = "physical",
                 a0: float | None = None, min_decel: float = 0.01,
                 regen_model: str | None = None, tunnel_fraction=0.0):
        if not isinstance(vehicle, Vehicle):
            raise TypeError(f"vehicle must be an aalrt.Vehicle, got {type(vehicle).__name__}")
        model = check_choice("regen_model", regen_model or vehicle.regen_model, REGEN_MODELS)
        if accounting == "thesis" and model not in ("thesis", "constant"):
            raise ValueError(
                f"accounting='thesis' is the thesis's ledger and goes with regen_model='thesis' "
                f"(or 'constant'), got regen_model={model!r}; use "
                f"Vehicle.aalrt(regen_model='thesis') or pass regen_model='thesis'")
        if model != vehicle.regen_model:
            vehicle = dataclasses.replace(vehicle, regen_model=model)
        self.vehicle = vehicle
        self.accounting = check_choice("accounting", accounting, ACCOUNTINGS)
        self.coasting = check_choice("coasting", coasting, COASTING)
        self.n_steps = check_int("n_steps", n_steps, minimum=1)
        grad = np.asarray(check_gradient(gradient_deg), dtype=float)
        frac = np.asarray(tunnel_fraction, dtype=float)
        for name, x in (("gradient_deg", grad), ("tunnel_fraction", frac)):
            if x.ndim and x.shape != (self.n_steps,):
                raise ValueError(f"{name} must be one number or one per speed step "
                                 f"(n_steps={self.n_steps}), got shape {x.shape}")
        if not np.all(np.isfinite(frac)) or np.any((frac < 0) | (frac > 1)):
            raise ValueError(f"tunnel_fraction must lie in [0, 1], got {tunnel_fraction!r:.80}")
        #: The track of each speed step: one gradient (the thesis's set-up) or one per step,
        #: the track under the step (:func:`step_track`). [degree], [-]
        self.step_gradient_deg = np.broadcast_to(grad, (self.n_steps,)).copy()
        self.step_tunnel_fraction = np.broadcast_to(frac, (self.n_steps,)).copy()
        self.gradient_deg = float(grad) if grad.ndim == 0 else float(np.mean(grad))
        self.jerk_limit = vehicle.jerk_limit if jerk_limit is _FROM_VEHICLE else jerk_limit
        if self.jerk_limit is not None:
            self.jerk_limit = float(check_nonnegative("jerk_limit", self.jerk_limit,
                                                      allow_zero=False))
        self.decel_limit = float(check_nonnegative(
            "decel_limit", vehicle.decel_limit if decel_limit is None else decel_limit,
            allow_zero=False))
        self.min_decel = float(check_nonnegative("min_decel", min_decel, allow_zero=False))
        self.max_distance_m = (None if max_distance_m is None else
                               float(check_nonnegative("max_distance_m", max_distance_m,
                                                       allow_zero=False)))
        if v0 is None:
            v0 = min(vehicle.line_speed, balancing_speed(self.gradient_deg, vehicle))
        self.v0 = float(check_nonnegative("v0", v0, allow_zero=False))

        m = vehicle.effective_mass_kg
        self.mass_ef = m
        v = np.linspace(self.v0, 0.0, self.n_steps + 1)  # eq. 2.45
        self.speeds = v
        self.v_start, self.v_end = v[:-1], v[1:]
        self.dv = self.v_start - self.v_end
        self.dv2 = self.v_start**2 - self.v_end**2
        self.v_mean = 0.5 * (self.v_start + self.v_end)
        g_model = self.gradient_deg if grad.ndim == 0 else self.step_gradient_deg
        self.grade_force = (float(grade_resistance(g_model, vehicle)) if grad.ndim == 0 else
                            np.asarray(grade_resistance(g_model, vehicle), dtype=float))
        self.running_force = running_resistance(self.v_mean, vehicle)
        if np.any(frac > 0):
            self.running_force = self.running_force + self.step_tunnel_fraction * np.asarray(
                tunnel_resistance(self.v_mean, vehicle, True), dtype=float)
        self.resistance = self.running_force + self.grade_force
        self.f_max = electric_brake_limit(self.v_mean, g_model, vehicle)
        self.f_br = m * self.decel_limit  # eq. 2.71
        if self.coasting == "thesis":
            lower = np.abs(self.resistance) / m  # eq. 2.54 as printed
        else:
            lower = np.maximum(self.resistance / m, 0.0)
        self.a_lower = np.maximum(lower, self.min_decel)
        self.a_upper = np.full(self.n_steps, self.decel_limit)
        #: Largest friction braking force [N] (``vehicle.friction_force_N``; ``None``: not
        #: limiting) and, when it is set, the largest total braking force of each step, the
        #: electric brake's limit plus it [N] (module docstring, "brake capacity").
        self.friction_limit_N = (None if vehicle.friction_force_N is None
                                 else float(vehicle.friction_force_N))
        self.brake_capacity = None
        if self.friction_limit_N is not None:
            self.brake_capacity = (np.minimum(np.asarray(self.f_max, dtype=float), self.f_br)
                                   + self.friction_limit_N)
            self.a_upper = np.minimum(self.a_upper,
                                      (self.brake_capacity + self.resistance) / m)
        r0 = (float(running_resistance(self.v0, vehicle)) + float(np.ravel(self.grade_force)[0])
              + float(self.step_tunnel_fraction[0] * tunnel_resistance(self.v0, vehicle, True)))
        self.a0 = max(r0, 0.0) / m if a0 is None else float(check_nonnegative("a0", a0))
        self._options = dict(v0=self.v0, n_steps=self.n_steps, accounting=self.accounting,
                             jerk_limit=self.jerk_limit, decel_limit=self.decel_limit,
                             max_distance_m=self.max_distance_m, coasting=self.coasting,
                             a0=a0, min_decel=self.min_decel, regen_model=self.regen_model)
        self._base_vehicle = vehicle  # the vehicle before a zone's tunnel share (from_segment)
        #: True for a problem :meth:`from_segment` set up on a profiled run without a given
        #: ``zone_m``: :func:`aalrt.solve` then takes the track from the solution's braking
        #: until the two agree (:func:`aalrt.braking.solvers.solve`, "The braking zone").
        self.zone_from_solution = False
        #: Per-step track (:func:`step_track`) when the steps have one each, else ``None``.
        self.track = None
        bad = np.flatnonzero(self.a_lower > self.a_upper)
        if bad.size and self.brake_capacity is not None \
                and self.a_upper[bad[0]] < self.decel_limit:
            k = int(bad[0])
            f_e = float(np.minimum(np.ravel(self.f_max)[k], self.f_br))
            raise InfeasibleBrakingError(
                f"step {k + 1} of {self.n_steps} ({self.v_start[k]:.3f} -> {self.v_end[k]:.3f} "
                f"m/s): the brakes give at most {self.brake_capacity[k]:.0f} N (electric "
                f"{f_e:.0f} N + friction_force_N {self.friction_limit_N:g} N) against "
                f"R = {self.resistance[k]:.0f} N on {self.step_gradient_deg[k]:g} deg, i.e. "
                f"a deceleration of at most {self.a_upper[k]:.4f} m/s^2, below the smallest "
                f"one considered ({self.a_lower[k]:.4f} m/s^2): the train cannot stop here")
        if bad.size:
            k = int(bad[0])
            raise InfeasibleBrakingError(
                f"step {k + 1} of {self.n_steps} ({self.v_start[k]:.3f} -> {self.v_end[k]:.3f} "
                f"m/s): coasting alone decelerates at {self.a_lower[k]:.4f} m/s^2 "
                f"(R = {self.resistance[k]:.0f} N on {self.step_gradient_deg[k]:g} deg), above the "
                f"deceleration limit {self.decel_limit:g} m/s^2"
            )

    def on_track(self, distances) -> BrakingProblem:
        """This problem with each speed step on the track where it lies.

        For a problem set up on a run with a track profile (:meth:`from_segment`): the
        braking with step distances ``distances`` ends at the stop, so step k lies on
        [L - sum_{j>=k} ds_j, L - sum_{j>k} ds_j]; each step gets that interval's gradient,
        curve resistance and tunnel share (:func:`step_track`). Every other setting (v0,
        steps, limits, accounting, regeneration model) is kept. ``zone`` describes the
        whole stretch (``start_m`` = L - sum ds, ``zone_m`` = sum ds, its length-weighted
        ``track_gradient_deg``, ``curve_force_N``, equivalent ``gradient_deg`` and
        ``tunnel_fraction``), and ``gradient_deg`` is that equivalent mean.

        Parameters
        ----------
        distances : array_like
            One step distance per speed step, e.g. ``result.profile.ds``. [m]

        Returns
        -------
        BrakingProblem
        """
        seg = getattr(self, "segment", None)
        if seg is None or getattr(seg, "profile", None) is None:
            raise ValueError("on_track needs a problem set up on a run with a track profile "
                             "(BrakingProblem.from_segment on a profiled Segment)")
        ds = np.asarray(distances, dtype=float)
        if ds.shape != (self.n_steps,):
            raise ValueError(f"distances must hold one step distance per speed step "
                             f"(n_steps={self.n_steps}), got shape {ds.shape}")
        veh = self._base_vehicle
        track = step_track(veh, seg, ds)
        p = BrakingProblem(veh, track["gradient_deg"], tunnel_fraction=track["tunnel_fraction"],
                           **self._options)
        L, d = seg.length_m, float(ds.sum())
        w = ds / d if d > 0 else np.full(ds.shape, 1 / ds.size)
        rc = float(np.sum(w * track["curve_force_N"]))
        grad = seg.mean_gradient_deg(L - d, L)
        sin_eq = np.sin(np.radians(grad)) + rc / (veh.mass_kg * veh.g)
        p.zone = dict(v0=p.v0, start_m=L - d, zone_m=d, track_gradient_deg=grad,
                      curve_force_N=rc,
                      gradient_deg=float(np.degrees(np.arcsin(sin_eq))) if rc else float(grad),
                      tunnel_fraction=float(np.sum(w * track["tunnel_fraction"])))
        p.gradient_deg = p.zone["gradient_deg"]
        p.segment, p.track, p.zone_from_solution = seg, track, self.zone_from_solution
        return p

    @property
    def regen_model(self) -> str:
        """The problem's regeneration model (its vehicle's, :mod:`aalrt.physics.blending`)."""
        return self.vehicle.regen_model

    @classmethod
    def from_segment(cls, vehicle: Vehicle, segment, **kwargs) -> BrakingProblem:
        """Problem for a line segment: the braking into its stop, its length as the distance limit.

        Constant case (a Table A.1 row, no track profile): the segment's gradient; braking
        starts at min(line speed, the segment's speed limit, balancing speed) unless ``v0``
        is given -- the thesis's set-up, unchanged.

        A segment with a track profile (:attr:`aalrt.Segment.profile`): the problem sees
        the track *where the braking happens* (:func:`braking_zone`): the last
        ``zone_m`` metres before the stop (keyword; by default the full-rate braking
        distance 1.02 v0^2 / (2 a_max)), with their length-weighted mean gradient plus the
        equivalent gradient of their curve resistance, and a Davis C raised by their tunnel
        share; ``v0`` (unless given) is the speed the limit allows where that braking
        starts, consistent with every lower limit nearer the stop and the balancing speed
        -- not the run's lowest limit. The zone found is kept as ``problem.zone``.

        Without ``zone_m`` this full-rate zone is only the starting point: a solver's
        optimum usually brakes over another stretch, so :func:`aalrt.solve` re-takes the
        track of every speed step where the solution puts it (:meth:`on_track`) until the
        two agree, and returns the result on that track (``zone_from_solution`` is then
        ``True``). With ``zone_m`` given the problem is solved on that zone as it is.

        How the work is divided: this speed-step model (section 2.2) optimises the
        deceleration profile of one braking from v0 to the stop on a constant track; the
        track's variation along the run, the approach to the braking zone and the
        position-dependent optimum of the whole run (coasting, braking for lower limits,
        running time) belong to the position-domain models, :func:`aalrt.driving.run.simulate_run`
        (which passes the zone its solver actually used) and :func:`aalrt.driving.optimal_run`.
        """
        kwargs.setdefault("max_distance_m", segment.length_m)
        zone_m = kwargs.pop("zone_m", None)
        if getattr(segment, "profile", None) is not None:
            zone = braking_zone(vehicle, segment, v0=kwargs.get("v0"), zone_m=zone_m,
                                decel_limit=kwargs.get("decel_limit"))
            kwargs["v0"] = zone["v0"]
            problem = cls(zone.pop("vehicle"), zone["gradient_deg"], **kwargs)
            problem.segment, problem.zone = segment, zone
            problem._base_vehicle = (vehicle if problem.regen_model == vehicle.regen_model else
                                     dataclasses.replace(vehicle,
                                                         regen_model=problem.regen_model))
            problem.zone_from_solution = zone_m is None
            return problem
        if kwargs.get("v0") is None and getattr(segment, "speed_limit", None) is not None:
            kwargs["v0"] = min(vehicle.line_speed, segment.speed_limit,
                               balancing_speed(segment.gradient_deg, vehicle))
        problem = cls(vehicle, segment.gradient_deg, **kwargs)
        problem.segment = segment
        return problem

    # -------------------------------------------------------------- kinematics
    @property
    def kinetic_energy_J(self) -> float:
        """Kinetic energy at v0, 0.5 M_ef v0^2 (eq. 4.1). [J]"""
        return 0.5 * self.mass_ef * self.v0**2

    def distance(self, decel):
        """Step distances ds_k for decelerations ``decel`` (eq. 2.48). [m]"""
        return self.dv2 / (2 * np.asarray(decel, dtype=float))

    def decel(self, distance):
        """Step decelerations for step distances ``distance`` (eq. 2.48). [m/s^2]"""
        return self.dv2 / (2 * np.asarray(distance, dtype=float))

    def distance_bounds(self):
        """(ds_min, ds_max) per step from the deceleration and coasting bounds. [m]"""
        return self.distance(self.a_upper), self.distance(self.a_lower)

    def jerk_bounds(self, k: int, a_prev: float):
        """Deceleration interval of step k allowed by the jerk limit after ``a_prev``.

        Solves |a - a_prev| <= J dv_k / a for a > 0: a_prev - J dv/a <= a <= a_prev + J dv/a,
        i.e. (a_prev + sqrt(a_prev^2 + 4 J dv))/2 from above and
        (a_prev + sqrt(a_prev^2 - 4 J dv))/2 from below when the root is real (otherwise
        no lower bound), intersected with the step's own bounds. [m/s^2]

        Strictly, the lower side also admits the branch a <= (a_prev - sqrt(...))/2: a
        deceleration so small that the step lasts long enough for the drop to respect J.
        That near-coasting branch is never useful for regeneration and is left out here
        (the DP, which checks every pair of levels, does include it).

        ``a_prev`` may be an array (one previous deceleration per candidate); the bounds are
        then arrays too.
        """
        lo, hi = self.a_lower[k], self.a_upper[k]
        if self.jerk_limit is None:
            return lo, hi
        a_prev = np.asarray(a_prev, dtype=float)  # a scalar, or one value per candidate
        c = self.jerk_limit * self.dv[k]
        hi = np.minimum(hi, 0.5 * (a_prev + np.sqrt(a_prev**2 + 4 * c)))
        disc = a_prev**2 - 4 * c
        lo = np.where(disc >= 0, np.maximum(lo, 0.5 * (a_prev + np.sqrt(np.maximum(disc, 0)))),
                      lo)
        return (float(lo), float(hi)) if a_prev.ndim == 0 else (lo, hi)

    # ------------------------------------------------------------------ energy
    def electric_force(self, decel, steps=slice(None)):
        """Electric braking force F_eb of the chosen accounting (module docstring). [N]

        The first axis of ``decel`` runs over the selected ``steps`` (shape (n,) for a
        profile, (n, L) for L candidates per step); with an integer ``steps`` any shape
        holds candidates for that one step.
        """
        a = np.asarray(decel, dtype=float)
        if isinstance(steps, (int, np.integer)):
            r, f_max = self.resistance[steps], self.f_max[steps]
        else:
            r, f_max = _per_step(self.resistance, steps, a.ndim), _per_step(self.f_max, steps,
                                                                             a.ndim)
        m = self.mass_ef
        if self.accounting == "thesis":
            f = np.minimum(np.minimum(m * a, f_max), self.f_br) - np.maximum(r, 0.0)
            return np.maximum(f, 0.0)
        if self.regen_model == "wang_rakha":  # no split: eta is a fraction of all of it
            return np.maximum(m * a - r, 0.0)
        return np.clip(m * a - r, 0.0, np.minimum(f_max, self.f_br))

    def _steps(self, x, steps, ndim):
        return x[steps] if isinstance(steps, (int, np.integer)) else _per_step(x, steps, ndim)

    def step_energy(self, decel, steps=slice(None)):
        """Regenerated energy E_k = P_el dt_k of each step (eq. 2.78 under the thesis's model). [J]

        P_el is :func:`aalrt.physics.blending.regen_power` of the problem's ``regen_model`` at the
        step's mean speed, dt_k = dv_k / a_k.
        """
        a = np.asarray(decel, dtype=float)
        v, dv = self._steps(self.v_mean, steps, a.ndim), self._steps(self.dv, steps, a.ndim)
        f_b = self.mass_ef * a - self._steps(self.resistance, steps, a.ndim)
        p = regen_power(self.electric_force(a, steps), f_b, v, a, self.vehicle)
        return p * dv / a

    def energy(self, decel) -> float:
        """Total regenerated energy of a full profile of decelerations. [J]"""
        return float(np.sum(self.step_energy(decel)))

    def profile(self, decel) -> pd.DataFrame:
        """Per-step table of a profile: kinematics, forces, power and the energy ledger."""
        a = np.asarray(decel, dtype=float).reshape(self.n_steps)
        ds, dt = self.distance(a), self.dv / a
        a_prev = np.concatenate([[self.a0], a[:-1]])
        f_eb = self.electric_force(a)
        f_fric = self.mass_ef * a - self.resistance - f_eb
        e_eb = f_eb * ds
        e_regen = self.step_energy(a)
        eta = np.divide(e_regen, e_eb, out=np.zeros_like(e_eb), where=e_eb > 0)
        df = pd.DataFrame({
            "v_start": self.v_start, "v_end": self.v_end,
            "s": np.cumsum(ds), "t": np.cumsum(dt), "ds": ds, "dt": dt,
            "decel": a, "jerk": (a - a_prev) / dt,
            "regen_force": f_eb, "regen_power": e_regen / dt,
            "efficiency": eta, "friction_force": f_fric,
            "ke_released_J": 0.5 * self.mass_ef * self.dv2,
            "grade_work_J": self.grade_force * ds,
            "running_work_J": self.running_force * ds,
            "electric_work_J": e_eb,
            "friction_work_J": f_fric * ds,
            "regen_energy_J": e_regen,
            "conversion_loss_J": e_eb - e_regen,
        })
        df.index = pd.RangeIndex(1, self.n_steps + 1, name="step")
        return df

    def check_profile(self, decel, rtol: float = 1e-9) -> list[str]:
        """Constraint violations of a profile, as readable strings (empty when feasible)."""
        a = np.asarray(decel, dtype=float)
        out = []
        tol = rtol * self.decel_limit
        for k in np.flatnonzero(a > self.a_upper + tol):
            if self.brake_capacity is not None and self.a_upper[k] < self.decel_limit:
                out.append(f"step {k + 1} ({self.v_start[k]:.2f} -> {self.v_end[k]:.2f} m/s): "
                           f"decel {a[k]:.4f} > {self.a_upper[k]:.4f} m/s^2, what the brakes "
                           f"give (electric limit + friction_force_N "
                           f"{self.friction_limit_N:g} N = {self.brake_capacity[k]:.0f} N)")
                continue
            out.append(f"step {k + 1}: decel {a[k]:.4f} > limit {self.a_upper[k]:.4f} m/s^2")
        for k in np.flatnonzero(a < self.a_lower - tol):
            out.append(f"step {k + 1}: decel {a[k]:.4f} < coasting bound {self.a_lower[k]:.4f}")
        if self.jerk_limit is not None:
            a_prev = np.concatenate([[self.a0], a[:-1]])
            jerk = np.abs(a - a_prev) * a / self.dv
            for k in np.flatnonzero(jerk > self.jerk_limit * (1 + rtol) + tol):
                out.append(f"step {k + 1}: |jerk| {jerk[k]:.3f} > {self.jerk_limit:g} m/s^3")
        if self.max_distance_m is not None:
            d = float(np.sum(self.distance(a)))
            if d > self.max_distance_m * (1 + rtol):
                out.append(f"distance {d:.1f} m > max_distance_m {self.max_distance_m:g} m")
        return out

    def __repr__(self) -> str:
        return (f"BrakingProblem(gradient_deg={self.gradient_deg:g}, v0={self.v0:.4f}, "
                f"n_steps={self.n_steps}, accounting={self.accounting!r}, "
                f"regen_model={self.regen_model!r}, "
                f"jerk_limit={self.jerk_limit}, max_distance_m={self.max_distance_m})")


class BrakingResult:
    """A solved braking run: the profile, its energy and its constraint check.

    Attributes
    ----------
    problem : BrakingProblem
    decel : numpy.ndarray
        Deceleration of each step. [m/s^2]
    energy_J : float
        Regenerated energy. [J]
    energy_pct_of_ke : float
        Regenerated energy as a percentage of the kinetic energy at v0 (what the
        thesis's Tables 4.1-4.3 head "Improvement [%]" and Table 4.4 "RGBE (%)"). [%]
    time_s, distance_m : float
        Braking time (eq. 2.50) and distance (eq. 2.66). [s], [m]
    avg_power_W : float
        energy_J / time_s. The thesis's "Avg RGBP" columns are about half of this
        (Table 4.4 prints 25.093 kW uphill where 0.6115 MJ over 12.6 s is 48.9 kW, and
        82.007 kW downhill against 160 kW); its definition is not given. [W]
    max_jerk, max_decel : float
        Largest |jerk| (the first step counted from ``problem.a0``) and deceleration.
        [m/s^3], [m/s^2]
    profile : pandas.DataFrame
        One row per step, see :meth:`BrakingProblem.profile`.
    method, accounting : str
    options : dict
        Solver options and diagnostics.
    history : numpy.ndarray or None
        Best objective per iteration for the bee colonies, ``None`` otherwise. [J]
    violations : list of str
        Constraints the profile breaks (CBR may break the jerk limit at brake onset).
    """

    def __init__(self, problem: BrakingProblem, decel, method: str, options: dict | None = None,
                 history=None):
        self.problem = problem
        self.decel = np.asarray(decel, dtype=float)
        self.profile = problem.profile(self.decel)
        self.method = method
        self.accounting = problem.accounting
        self.options = dict(options or {})
        self.history = history
        p = self.profile
        self.energy_J = float(p["regen_energy_J"].sum())
        self.energy_pct_of_ke = 100 * self.energy_J / problem.kinetic_energy_J
        self.time_s = float(p["dt"].sum())
        self.distance_m = float(p["ds"].sum())
        self.avg_power_W = self.energy_J / self.time_s
        self.max_jerk = float(np.abs(p["jerk"]).max())
        self.max_decel = float(p["decel"].max())
        self.violations = problem.check_profile(self.decel)

    @property
    def feasible(self) -> bool:
        return not self.violations

    def ledger(self) -> pd.Series:
        """Whole-run energy ledger (sums of the per-step ledger columns). [J]"""
        return self.profile[LEDGER_COLUMNS].sum()

    def summary(self) -> dict:
        """Headline numbers as a flat dict (one table row)."""
        return dict(method=self.method, accounting=self.accounting,
                    regen_model=self.problem.regen_model,
                    gradient_deg=self.problem.gradient_deg, v0_m_s=self.problem.v0,
                    kinetic_energy_MJ=self.problem.kinetic_energy_J / 1e6,
                    energy_MJ=self.energy_J / 1e6, energy_pct_of_ke=self.energy_pct_of_ke,
                    time_s=self.time_s, distance_m=self.distance_m,
                    avg_power_kW=self.avg_power_W / 1e3, max_decel=self.max_decel,
                    max_jerk=self.max_jerk, feasible=self.feasible)

    def __repr__(self) -> str:
        return (f"BrakingResult(method={self.method!r}, accounting={self.accounting!r}, "
                f"energy={self.energy_J / 1e6:.4f} MJ ({self.energy_pct_of_ke:.2f} % of KE), "
                f"time={self.time_s:.1f} s, distance={self.distance_m:.1f} m)")
