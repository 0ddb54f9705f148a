"""Station-to-station runs: accelerate, cruise, brake to stop at the next platform.

The thesis only brakes from top speed. :func:`simulate_run` drives a whole run over a
segment from standstill to standstill:

1. **Acceleration** at the tractive-effort limit (power and adhesion, eq. 2.42), capped by
   the vehicle's acceleration limit ``vehicle.accel_limit`` (the thesis gives none: the
   AALRT file assumes 1.0 m/s^2, the same as the normal braking limit, typical of light
   rail, which quotes 1.0-1.3 m/s^2; a TTOBench train's "max acceleration"). Integrated in
   small speed steps with the forces at each step's mean speed.
2. **Cruise** at the peak speed: min(line speed, the segment's speed limit, the speed where
   the net acceleration on the climb falls to ``min_accel``), traction equal to the
   resistance. Downhill, where the resistance is negative, the electric brake holds the speed
   (friction beyond its limit) and regenerates as the vehicle's ``regen_model`` says
   (:func:`aalrt.physics.blending.regen_power` at zero deceleration): under the physical and
   constant models it recovers the descent's energy at the chain's efficiency; under the
   thesis's and Wang-Rakha's eta(0) = 0 it recovers nothing.
3. **Braking** with the chosen method (``"cbr"``, ``"dp"``, ``"iabc"``...) over the distance
   left, so the train stops at the platform. Where the run is too short to reach the peak
   speed and still brake at full rate, the peak is lowered (bisection) to the highest
   speed that fits.

Brakes that cannot give the full rate: a vehicle whose friction brake is limited
(``friction_force_N``; 0 for a TTOBench train without a pneumatic brake) brakes at most
with the electric brake's limit plus that force (:class:`aalrt.BrakingProblem`, "brake
capacity"). The braking then starts *earlier*: "full rate" above is the capacity where it
is below ``decel_limit``, the peak is lowered to fit that longer braking, the thesis's CBR
brakes at min(its rate, the capacity) in each step (``braking.options["capacity_steps"]``
counts the steps held at the capacity), and on a profiled run the approach brakes for
lower limits at the capacity too. A descent the brakes cannot hold the train on (at the
speed it cruises) is a ValueError naming the speed, the gradient and the forces. With
``friction_force_N=None`` (the AALRT vehicle) nothing of this applies.

Energy from the supply: the tractive effort eta P / v (eq. 2.41) means the wheels receive
the fraction eta = 0.7 of the electrical power, so the supply delivers the traction work
divided by eta. Net energy = supply energy - regenerated energy (all regenerated energy
assumed used: a receptive line or storage). The auxiliary load (``vehicle.aux_power_W``,
assumed 40 kW) is reported separately as ``aux_energy_J`` = P_aux x running time and is not
in the net energy, so runs of different running times compare on traction and regeneration
alone; add it for the energy a whole service draws.

The mechanical ledger of a run balances: traction work = work against running
resistance + work against grade + electric braking work + friction braking work +
holding-brake work (kinetic energy is zero at both ends).

Runs with a track profile (a TTOBench line; :attr:`aalrt.Segment.profile`)
--------------------------------------------------------------------------
A Table A.1 run is the constant case above, unchanged. A run whose gradient, speed limit,
curves and tunnels vary along it is driven in two parts that divide the work:

* **The approach** (departure to the start of the final braking) in the *position domain*
  on a grid of about 1 m: the fastest run the limits allow
  (:func:`aalrt.driving.envelope.speed_envelope`, the
  envelope :func:`aalrt.driving.flat_out` drives too) --
  traction at the tractive-effort and acceleration limits (holding its speed where the net
  acceleration on a climb falls below ``min_accel``, as in the constant case), cruising at
  the speed limit where the train is, braking at the service rate (``decel_limit``/1.02)
  ahead of every lower limit, with the gradient, curve resistance
  (:func:`aalrt.physics.resistance.curve_resistance`) and tunnel resistance of each metre. The
  brake force needed there (for lower limits or holding speed downhill) is split by the
  vehicle's blending model (:mod:`aalrt.physics.blending`) and its regenerated energy counted.
* **The final braking** (the approach to the stop, where the thesis's model applies) with
  the thesis's *speed-step* model (:class:`aalrt.BrakingProblem`, section 2.2), solved by
  the chosen method on the track *where the braking happens*: each speed step gets the
  gradient (plus the equivalent gradient of the curve resistance) and tunnel share of the
  stretch it covers, re-taken from the solution until the track the solver used and the
  track under its braking agree (:func:`aalrt.solve`, Notes: a fixed point of at most
  :data:`aalrt.braking.solvers.ZONE_MAX_ITER` solves, a warning if it does not settle), starting
  at the speed the approach reaches there -- set by the speed limit where braking begins,
  not by the lowest limit of the run. The solver may start braking earlier within the
  final cruise at that speed (``max_distance_m``), as in the constant case.

This is a simulator with the thesis's optimal *final braking*, not an optimum over the
whole run: the position-domain optimum of the whole run (where to coast, where to brake
for a lower limit, the time-energy trade-off) is :func:`aalrt.driving.optimal_run`'s job.
The speed-step model's decisions are decelerations, not positions, so the track under each
step is a fixed point rather than part of the optimisation: the result is the optimum of
the problem on the track where it brakes (for the DP, to its tolerance), which need not be
the optimum over every placement of the braking; that one is the position-domain model's.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pandas as pd
from scipy.optimize import brentq

from ..braking.problem import (
    BRAKE_MARGIN,
    BrakingProblem,
    BrakingResult,
)
from ..braking.solvers import solve
from ..io.line import Segment
from ..io.vehicle import Vehicle
from ..physics.blending import electric_brake_limit, regen_power
from ..physics.resistance import (
    davis_coefficients,
    grade_resistance,
    running_resistance,
)
from ..physics.traction import balancing_speed, tractive_effort
from .envelope import _accel_limit, speed_envelope

ACCEL_LIMIT = 1.0  # m/s^2, the AALRT vehicle's assumed limit (not in the thesis); see
# Vehicle.accel_limit, which every function here uses unless given accel_limit=
def acceleration_phase(vehicle: Vehicle, gradient_deg: float, v_peak: float,
                       accel_limit: float | None = None, dv: float = 0.05) -> pd.DataFrame:
    """Steps of the acceleration from rest to ``v_peak`` at the traction limit, capped by
    ``accel_limit`` (``vehicle.accel_limit`` by default). [m/s^2]

    Returns
    -------
    pandas.DataFrame
        One row per speed step: v_start, v_end, ds [m], dt [s], accel [m/s^2],
        traction_force [N], running_force [N], grade_force [N].
    """
    accel_limit = _accel_limit(vehicle, accel_limit)
    n = max(int(np.ceil(v_peak / dv)), 1)
    v = np.linspace(0.0, v_peak, n + 1)
    v_mean = 0.5 * (v[:-1] + v[1:])
    m = vehicle.effective_mass_kg
    r_b = running_resistance(v_mean, vehicle)
    r_g = float(grade_resistance(gradient_deg, vehicle))
    f = np.minimum(tractive_effort(v_mean, gradient_deg, vehicle), m * accel_limit + r_b + r_g)
    a = (f - r_b - r_g) / m
    if np.any(a <= 0):
        k = int(np.flatnonzero(a <= 0)[0])
        raise ValueError(f"the vehicle cannot accelerate past {v[k]:.2f} m/s on "
                         f"{gradient_deg:g} deg (v_peak={v_peak:.2f} m/s is too high)")
    return pd.DataFrame({"v_start": v[:-1], "v_end": v[1:], "ds": (v[1:]**2 - v[:-1]**2) / (2 * a),
                         "dt": (v[1:] - v[:-1]) / a, "accel": a, "traction_force": f,
                         "running_force": r_b, "grade_force": r_g})


def peak_speed(vehicle: Vehicle, segment: Segment, min_accel: float = 0.05) -> float:
    """Highest cruising speed of a run before the distance is considered. [m/s]

    min(line speed, speed limit, speed where the net acceleration drops to ``min_accel``
    on the run's gradient -- the balancing speed itself is approached only asymptotically).
    """
    cap = vehicle.line_speed if segment.speed_limit is None else min(vehicle.line_speed,
                                                                      segment.speed_limit)
    v_bal = balancing_speed(segment.gradient_deg, vehicle)
    if v_bal >= cap:
        return cap
    m = vehicle.effective_mass_kg
    r_g = float(grade_resistance(segment.gradient_deg, vehicle))

    def net(v):
        return float(tractive_effort(v, segment.gradient_deg, vehicle)
                     - running_resistance(v, vehicle) - r_g) / m - min_accel

    return float(brentq(net, 1e-6, v_bal)) if net(1e-6) > 0 else 0.0


@dataclass
class RunResult:
    """One station-to-station run.

    Attributes
    ----------
    segment : Segment
    v_peak : float
        Cruising (or highest) speed. [m/s]
    time_s : float
        Running time, standstill to standstill. [s]
    traction_energy_J, regen_energy_J, net_energy_J : float
        Energy drawn from the supply for traction (traction work / eta), regenerated
        (braking plus the holding brake on a descent), and their difference. [J]
    holding_regen_J, aux_energy_J : float
        Regenerated by the holding brake while cruising downhill; auxiliary energy
        P_aux x running time (not in ``net_energy_J``). [J]
    accel, braking : pandas.DataFrame, BrakingResult
        For a run with a track profile, ``accel`` is the whole approach before the final
        braking on a position grid (columns also ``s``, ``phase``, ``curve_force``,
        ``electric_force``, ``friction_force``, ``regen_J``; ``running_force`` includes
        the tunnel resistance).
    cruise_m : float
        Distance at constant speed (0 for a profiled run: its cruise is in ``accel``). [m]
    zone : dict or None
        Profiled runs: the stretch the final braking covers (``braking.problem.zone``:
        ``v0``, ``start_m``, ``zone_m`` = the braking distance, its length-weighted
        ``track_gradient_deg``, ``curve_force_N``, equivalent ``gradient_deg`` and
        ``tunnel_fraction``); ``None`` in the constant case. The fixed point's
        diagnostics are in ``braking.options["zone"]``.
    profile : pandas.DataFrame
        Speed and power against distance for the whole run.
    """

    segment: Segment
    vehicle: Vehicle
    v_peak: float
    accel: pd.DataFrame
    cruise_m: float
    braking: BrakingResult
    method: str
    zone: dict | None = None
    time_s: float = field(init=False)
    traction_energy_J: float = field(init=False)
    regen_energy_J: float = field(init=False)
    net_energy_J: float = field(init=False)

    def __post_init__(self):
        r_cruise = self._cruise_resistance()
        t_cruise = self.cruise_m / self.v_peak if self.v_peak > 0 else 0.0
        self.time_s = float(self.accel.dt.sum() + t_cruise + self.braking.time_s)
        work = float((self.accel.traction_force * self.accel.ds).sum())
        work += max(r_cruise, 0.0) * self.cruise_m
        self.traction_work_J = work
        self.traction_energy_J = work / self.vehicle.transfer_efficiency
        self.holding_regen_J = self._holding_power() * t_cruise
        self.regen_energy_J = self.braking.energy_J + self.holding_regen_J
        if "regen_J" in self.accel:  # a profiled run regenerates also before its final braking
            self.regen_energy_J += float(self.accel.regen_J.sum())
        self.net_energy_J = self.traction_energy_J - self.regen_energy_J
        self.aux_energy_J = self.vehicle.aux_power_W * self.time_s

    def _holding_force(self) -> tuple[float, float]:
        """(electric, friction) force of the holding brake on a downhill cruise. [N]"""
        need = max(-self._cruise_resistance(), 0.0)
        if need == 0 or self.v_peak <= 0:
            return 0.0, need
        limit = float(electric_brake_limit(self.v_peak, self.segment.gradient_deg, self.vehicle))
        return min(need, limit), need - min(need, limit)

    def _holding_power(self) -> float:
        f_e, f_f = self._holding_force()
        return float(regen_power(f_e, f_e + f_f, self.v_peak, 0.0, self.vehicle))

    def _cruise_resistance(self) -> float:
        return float(running_resistance(self.v_peak, self.vehicle)
                     + grade_resistance(self.segment.gradient_deg, self.vehicle))

    def ledger(self) -> pd.Series:
        """Mechanical energy ledger of the run. [J]; traction = sum of the rest."""
        r_run_cruise = float(running_resistance(self.v_peak, self.vehicle))
        b = self.braking.ledger()
        acc = self.accel
        if "regen_J" in acc:  # profiled run: the approach carries its own brake forces
            return pd.Series({
                "traction_work_J": self.traction_work_J,
                "running_work_J": float((acc.running_force * acc.ds).sum()) + b.running_work_J,
                "grade_work_J": float((acc.grade_force * acc.ds).sum()) + b.grade_work_J,
                "electric_brake_work_J": float((acc.electric_force * acc.ds).sum())
                + b.electric_work_J,
                "friction_brake_work_J": float((acc.friction_force * acc.ds).sum())
                + b.friction_work_J,
                "curve_work_J": float((acc.curve_force * acc.ds).sum()),
            })
        return pd.Series({
            "traction_work_J": self.traction_work_J,
            "running_work_J": float((acc.running_force * acc.ds).sum())
            + r_run_cruise * self.cruise_m + b.running_work_J,
            "grade_work_J": float((acc.grade_force * acc.ds).sum())
            + float(grade_resistance(self.segment.gradient_deg, self.vehicle)) * self.cruise_m
            + b.grade_work_J,
            "electric_brake_work_J": b.electric_work_J
            + self._holding_force()[0] * self.cruise_m,
            "friction_brake_work_J": b.friction_work_J
            + self._holding_force()[1] * self.cruise_m,
        })

    @property
    def distance_m(self) -> float:
        return float(self.accel.ds.sum() + self.cruise_m + self.braking.distance_m)

    @property
    def profile(self) -> pd.DataFrame:
        acc, br = self.accel, self.braking.profile
        s_acc = acc.ds.cumsum().to_numpy()
        if "regen_J" in acc:  # profiled run: the approach on its position grid
            s0, t0 = (s_acc[-1] if len(s_acc) else 0.0), float(acc.dt.sum())
            v_m = 0.5 * (acc.v_start + acc.v_end)
            return pd.concat([
                pd.DataFrame({"phase": acc.phase, "s": s_acc, "v": acc.v_end,
                              "t": acc.dt.cumsum(),
                              "supply_power_W": acc.traction_force * v_m
                              / self.vehicle.transfer_efficiency,
                              "regen_power_W": acc.regen_J / acc.dt}),
                pd.DataFrame({"phase": "brake", "s": s0 + br.s.to_numpy(), "v": br.v_end,
                              "t": t0 + br.t.to_numpy(), "supply_power_W": 0.0,
                              "regen_power_W": br.regen_power.to_numpy()})],
                ignore_index=True)
        rows = [pd.DataFrame({"phase": "accelerate", "s": s_acc, "v": acc.v_end,
                              "t": acc.dt.cumsum(),
                              "supply_power_W": acc.traction_force * 0.5 * (acc.v_start + acc.v_end)
                              / self.vehicle.transfer_efficiency, "regen_power_W": 0.0})]
        s0, t0 = (s_acc[-1] if len(s_acc) else 0.0), float(acc.dt.sum())
        if self.cruise_m > 0:
            p = max(self._cruise_resistance(), 0.0) * self.v_peak / self.vehicle.transfer_efficiency
            rows.append(pd.DataFrame({"phase": "cruise", "s": [s0, s0 + self.cruise_m],
                                      "v": self.v_peak, "t": [t0, t0 + self.cruise_m / self.v_peak],
                                      "supply_power_W": p,
                                      "regen_power_W": self._holding_power()}))
            s0, t0 = s0 + self.cruise_m, t0 + self.cruise_m / self.v_peak
        rows.append(pd.DataFrame({"phase": "brake", "s": s0 + br.s.to_numpy(), "v": br.v_end,
                                  "t": t0 + br.t.to_numpy(), "supply_power_W": 0.0,
                                  "regen_power_W": br.regen_power.to_numpy()}))
        return pd.concat(rows, ignore_index=True)

    def summary(self) -> dict:
        return dict(run=self.segment.label, direction=self.segment.direction,
                    gradient_deg=self.segment.gradient_deg, length_m=self.segment.length_m,
                    braking=self.method, v_peak_m_s=self.v_peak, time_s=self.time_s,
                    braking_time_s=self.braking.time_s, cruise_m=self.cruise_m,
                    traction_MJ=self.traction_energy_J / 1e6, regen_MJ=self.regen_energy_J / 1e6,
                    net_MJ=self.net_energy_J / 1e6, aux_MJ=self.aux_energy_J / 1e6,
                    regen_model=self.vehicle.regen_model)


def simulate_run(vehicle: Vehicle, segment: Segment, braking: str = "cbr",
                 accel_limit: float | None = None, accounting: str = "force-balance",
                 n_steps: int = 100, min_accel: float = 0.05, **solve_options) -> RunResult:
    """Drive one run from standstill to standstill (module docstring).

    Parameters
    ----------
    vehicle : Vehicle
    segment : Segment
        The run; its length is the distance to cover. [m]
    braking : str
        Braking method for :func:`aalrt.solve` (``"cbr"``, ``"dp"``, ``"iabc"``...).
    accel_limit : float, optional
        Acceleration limit; the vehicle's ``accel_limit`` by default (the AALRT's assumed
        1.0 m/s^2, the thesis giving none; a TTOBench train's "max acceleration"). [m/s^2]
    accounting : {"force-balance", "thesis"}
    n_steps : int
        Speed steps of the braking problem.
    min_accel : float
        Net acceleration below which a climb is considered at its top speed. [m/s^2]
    **solve_options
        Passed to :func:`aalrt.solve` (e.g. ``seed``, ``levels``).

    Returns
    -------
    RunResult

    Notes
    -----
    A segment with a track profile is driven as the module docstring's second section
    says (position-domain approach, speed-step final braking on the braking zone's
    gradient from the speed the limit there allows); ``min_accel`` applies wherever the
    approach climbs.
    """
    accel_limit = _accel_limit(vehicle, accel_limit)
    if segment.profile is not None:
        return _simulate_profiled(vehicle, segment, braking, accel_limit, accounting, n_steps,
                                  min_accel, **solve_options)
    length = segment.length_m

    def plan(v):
        acc = acceleration_phase(vehicle, segment.gradient_deg, v, accel_limit)
        return acc, length - float(acc.ds.sum())

    def fits(v):  # room left to brake at full rate (2 % margin for the jerk-limited onset)
        _, left = plan(v)
        return left - BRAKE_MARGIN * _shortest_braking_m(vehicle, segment.gradient_deg, v,
                                                         n_steps, accounting)

    v_peak = peak_speed(vehicle, segment, min_accel)
    _check_holding(vehicle, segment.gradient_deg, v_peak, segment.label)
    if fits(v_peak) < 0:
        v_low = 0.5
        if fits(v_low) < 0:
            raise ValueError(
                f"{segment.label}: the run of {length:g} m is too short for this vehicle to "
                f"reach even {v_low:g} m/s and stop again (accelerating at up to "
                f"{accel_limit:g} m/s^2, braking at up to {vehicle.decel_limit:g} m/s^2)")
        v_peak = brentq(fits, v_low, v_peak, xtol=1e-4)
    acc, left = plan(v_peak)
    problem = BrakingProblem(vehicle, segment.gradient_deg, v0=v_peak, n_steps=n_steps,
                             accounting=accounting, max_distance_m=left)
    _check_holding(vehicle, segment.gradient_deg, v_peak, segment.label)
    result = _solve_braking(problem, braking, solve_options)
    cruise = max(left - result.distance_m, 0.0)
    return RunResult(segment, vehicle, v_peak, acc, cruise, result, braking)


def _shortest_braking_m(vehicle: Vehicle, gradient_deg: float, v0: float, n_steps: int,
                        accounting: str) -> float:
    """Shortest braking distance from ``v0``: v0^2 / (2 a_max), or, for a vehicle whose
    friction brake is limited, the distance at the brakes' capacity in each speed step
    (:class:`aalrt.BrakingProblem`, "brake capacity"). [m]"""
    if vehicle.friction_force_N is None:
        return v0**2 / (2 * vehicle.decel_limit)
    p = BrakingProblem(vehicle, gradient_deg, v0=v0, n_steps=n_steps, accounting=accounting,
                       jerk_limit=None)
    return float(p.distance(p.a_upper).sum())


def _solve_braking(problem: BrakingProblem, braking: str, solve_options: dict):
    """:func:`aalrt.solve`, then :func:`_at_capacity` (CBR at the brakes' capacity)."""
    return _at_capacity(solve(problem, braking, **solve_options), braking, solve_options)


def _at_capacity(result, braking: str, solve_options: dict, max_iter: int = 8):
    """The best result of ``solve``; the thesis's CBR (a constant rate) on a vehicle whose
    brakes cannot give that rate in some steps brakes at their capacity there instead (it
    brakes earlier), counted in ``options["capacity_steps"]``. On a profiled run the
    longer braking lies on other track: the track is re-taken under it until the step
    distances agree to 1 mm (at most ``max_iter`` times)."""
    if hasattr(result, "results"):
        result = result.best
    problem = result.problem
    if problem.brake_capacity is None or not result.method.startswith("cbr"):
        return result

    def capped(res):
        p = res.problem
        over = res.decel > p.a_upper
        if not over.any():
            return res
        return BrakingResult(p, np.minimum(res.decel, p.a_upper), res.method,
                             dict(res.options, capacity_steps=int(over.sum())))

    out = capped(result)
    seg = getattr(problem, "segment", None)
    if out is result or seg is None or seg.profile is None:
        return out
    for _ in range(max_iter):
        p = problem.on_track(out.profile.ds.to_numpy())
        p.zone_from_solution = False  # solved on this track as it is
        raw = solve(p, braking, **solve_options)
        new = capped(raw.best if hasattr(raw, "results") else raw)
        done = np.allclose(new.profile.ds.to_numpy(), out.profile.ds.to_numpy(), rtol=0,
                           atol=1e-3)
        out = new
        if done:
            break
    return out


def _check_holding(vehicle: Vehicle, gradient_deg: float, v: float, where: str,
                   resistance_N: float | None = None) -> None:
    """A ValueError when the brakes cannot hold ``v`` on the descent (a vehicle whose
    friction brake is limited: electric limit + ``friction_force_N`` below the force the
    descent needs)."""
    if vehicle.friction_force_N is None or v <= 0:
        return
    r = (float(running_resistance(v, vehicle) + grade_resistance(gradient_deg, vehicle))
         if resistance_N is None else float(resistance_N))
    need = -r
    f_e = float(electric_brake_limit(v, gradient_deg, vehicle))
    if need > (f_e + vehicle.friction_force_N) * (1 + 1e-9) + 1e-6:
        raise ValueError(
            f"{where}: holding {v:.2f} m/s ({v * 3.6:.1f} km/h) on {gradient_deg:+.3f} deg "
            f"needs {need:.0f} N of braking, but the brakes give at most "
            f"{f_e + vehicle.friction_force_N:.0f} N (electric {f_e:.0f} N + friction_force_N "
            f"{vehicle.friction_force_N:g} N): the vehicle cannot run this descent at this "
            f"speed")


def _cells(vehicle: Vehicle, env: pd.DataFrame, i0: int, extra_m: float) -> pd.DataFrame:
    """Force and energy of the approach's cells 0..i0-1 plus ``extra_m`` of cruise. [SI]"""
    s, v = env.s.to_numpy(), env.v.to_numpy()
    h = s[1] - s[0]
    vs, ve, ds = v[:i0], v[1:i0 + 1], np.full(i0, h)
    idx = np.arange(i0)
    if extra_m > 1e-9:
        vs, ve = np.r_[vs, v[i0]], np.r_[ve, v[i0]]
        ds = np.r_[ds, extra_m]
        idx = np.r_[idx, min(i0, len(s) - 2)]
    grad = env.gradient_deg.to_numpy()[idx]
    rg = env.grade_force.to_numpy()[idx]
    rc = env.curve_force.to_numpy()[idx]
    c = env.c_davis.to_numpy()[idx]
    A, B, _ = davis_coefficients(vehicle)
    a = (ve**2 - vs**2) / (2 * ds)
    vm = 0.5 * (vs + ve)
    dt = ds / np.where(vm > 0, vm, np.inf)
    r_run = A + B * vm + c * vm**2
    need = vehicle.effective_mass_kg * a + r_run + rg + rc
    traction = np.maximum(need, 0.0)
    brake = np.maximum(-need, 0.0)
    f_e = np.minimum(brake, np.asarray(electric_brake_limit(vm, grad, vehicle), dtype=float))
    if vehicle.friction_force_N is not None:  # holding or braking beyond what the brakes give
        over = np.flatnonzero(brake - f_e > vehicle.friction_force_N * (1 + 1e-6) + 1.0)
        if over.size:
            k = int(over[0])
            raise ValueError(
                f"at s = {env.s.to_numpy()[idx[k]]:.0f} m ({grad[k]:+.3f} deg, "
                f"{vm[k] * 3.6:.1f} km/h) the approach needs {brake[k]:.0f} N of braking, "
                f"but the brakes give at most {f_e[k] + vehicle.friction_force_N:.0f} N "
                f"(electric {f_e[k]:.0f} N + friction_force_N {vehicle.friction_force_N:g} "
                f"N): the vehicle cannot run this descent at the speed limit")
    p = np.asarray(regen_power(f_e, brake, vm, np.maximum(-a, 0.0), vehicle), dtype=float)
    phase = np.where(a > 1e-9, "accelerate", np.where(a < -1e-9, "brake", "cruise"))
    return pd.DataFrame({"s": np.cumsum(ds) - ds, "v_start": vs, "v_end": ve, "ds": ds,
                         "dt": dt, "accel": a, "traction_force": traction,
                         "running_force": r_run, "grade_force": rg, "curve_force": rc,
                         "electric_force": f_e, "friction_force": brake - f_e,
                         "regen_J": p * dt, "phase": phase})


def _simulate_profiled(vehicle: Vehicle, segment: Segment, braking: str, accel_limit: float,
                       accounting: str, n_steps: int, min_accel: float,
                       **solve_options) -> RunResult:
    """simulate_run for a segment with a track profile (module docstring, second part)."""
    L = segment.length_m
    env = speed_envelope(vehicle, segment, accel_limit, min_accel=min_accel)
    s, v = env.s.to_numpy(), env.v.to_numpy()
    n = len(v) - 1
    i_b = n
    while i_b > 0 and v[i_b - 1] > v[i_b] + 1e-9:  # the final monotone braking into the stop
        i_b -= 1
    v0 = float(v[i_b])
    i_c = i_b
    while i_c > 0 and abs(v[i_c - 1] - v0) <= 1e-9:  # the cruise at v0 before it
        i_c -= 1
    if v0 <= 0:
        raise ValueError(f"{segment.label}: the approach never leaves standstill")
    problem = BrakingProblem.from_segment(vehicle, segment, v0=v0, n_steps=n_steps,
                                          accounting=accounting, max_distance_m=L - s[i_c])
    # the zone's fixed point (solve, Notes); CBR at the brakes' capacity where it is lower
    result = _solve_braking(problem, braking, solve_options)
    s0 = L - result.distance_m
    h = s[1] - s[0]
    i0 = int(np.clip(np.floor((s0 + 1e-6) / h), i_c, i_b))
    acc = _cells(vehicle, env, i0, max(s0 - s[i0], 0.0))
    info = dict(result.problem.zone)
    return RunResult(segment, vehicle, float(v[: i0 + 1].max()), acc, 0.0, result, braking,
                     zone=info)
