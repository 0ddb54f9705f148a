"""What an optimal-driving solve returns: :class:`DrivingResult` (the path, its regimes, its energy
ledger and its independent re-costing).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from ..io.line import Segment
from ..io.vehicle import Vehicle
from .track import fine_recost

REGIMES = ("traction", "hold", "coast", "electric", "friction")
"""Regime of a step: traction, speed holding (a = 0, by traction or brake), coasting (no force
within the grid's force resolution), electric braking (electric brake only), friction braking
(electric brake at its limit and friction for the rest)."""


# --------------------------------------------------------------------- result
@dataclass
class DrivingResult:
    """One driven run (optimal or flat-out), compatible with :class:`aalrt.driving.run.RunResult`.

    Attributes
    ----------
    segment, vehicle
    method : str
        ``"optimal"`` or ``"flat-out"``.
    time_s : float
        Running time, from ``v_start`` to ``v_end`` (standstill to standstill by default). [s]
    traction_energy_J : float
        Supply energy for traction, traction work / eta_t. [J]
    regen_energy_J : float
        Electrical energy regenerated to the DC link (before the auxiliaries' share). [J]
    regen_used_J : float
        Of it, what saves supply energy: the auxiliaries' share + receptivity x the rest. [J]
    net_energy_J : float
        traction_energy_J - regen_used_J: the objective. [J] With non-zero boundary speeds
        it is the energy of the run alone: the kinetic energy the train enters with and
        leaves with is not in it (:meth:`ledger`'s ``kinetic_change_J`` and
        ``summary()["kinetic_change_MJ"]`` carry it).
    aux_energy_J : float
        The auxiliaries' draw P_aux T over the run (not in the objective; constant at given T).
        [J]
    receptivity : float
    steps : pandas.DataFrame
        One row per edge: s_start, s_end, v_start, v_end, t_end, regime, forces and energies.
    options : dict
        Grid, multiplier and diagnostics: ``ds_m``, ``dv_m_s``, ``lagrange_multiplier``
        [J/s], ``duality_gap_bound_J``, ``target_time_s``, ``min_time_s`` (the grid's
        minimum running time where the search needed it, else None), ``passes``.
    """

    segment: Segment
    vehicle: Vehicle
    method: str
    steps: pd.DataFrame
    receptivity: float = 1.0
    options: dict = field(default_factory=dict)

    def __post_init__(self):
        st = self.steps
        self.time_s = float(st.dt.sum())
        self.traction_work_J = float(st.traction_work_J.sum())
        self.traction_energy_J = self.traction_work_J / self.vehicle.transfer_efficiency
        self.regen_energy_J = float(st.regen_J.sum())
        self.regen_used_J = float(st.used_J.sum())
        self.aux_from_regen_J = float(st.aux_served_J.sum())
        self.net_energy_J = self.traction_energy_J - self.regen_used_J
        self.aux_energy_J = self.vehicle.aux_power_W * self.time_s
        self.v_peak = float(st.v_end.max()) if len(st) else 0.0
        self.cruise_m = self.distance_in("hold")
        self.coasting_m = self.distance_in("coast")
        self.braking_m = self.distance_in("electric") + self.distance_in("friction")

    # --------------------------------------------------------------- views
    def distance_in(self, regime: str) -> float:
        """Distance driven in ``regime`` (one of :data:`REGIMES`). [m]"""
        st = self.steps
        return float((st.s_end - st.s_start)[st.regime == regime].sum())

    @property
    def distance_m(self) -> float:
        return float(self.steps.s_end.iloc[-1] - self.steps.s_start.iloc[0])

    @property
    def braking_time_s(self) -> float:
        st = self.steps
        return float(st.dt[st.regime.isin(["electric", "friction"])].sum())

    @property
    def profile(self) -> pd.DataFrame:
        """Speed, time and power against distance (as
        :attr:`aalrt.driving.run.RunResult.profile`)."""
        st = self.steps
        head = pd.DataFrame({"phase": [st.regime.iloc[0]], "regime": [st.regime.iloc[0]],
                             "s": [0.0], "v": [float(st.v_start.iloc[0])], "t": [0.0],
                             "supply_power_W": [0.0], "regen_power_W": [0.0]})
        body = pd.DataFrame({"phase": st.regime, "regime": st.regime, "s": st.s_end,
                             "v": st.v_end, "t": st.t_end,
                             "supply_power_W": st.traction_work_J
                             / self.vehicle.transfer_efficiency / st.dt,
                             "regen_power_W": st.regen_J / st.dt})
        return pd.concat([head, body], ignore_index=True)

    def ledger(self) -> pd.Series:
        """Mechanical energy ledger. [J]; traction work = the sum of the other rows, which
        include ``kinetic_change_J`` = M_ef (v_end^2 - v_start^2) / 2, the kinetic energy the
        run leaves the train with minus what it started with (0 from standstill to
        standstill; negative when it ends slower than it started); electric work = regen +
        conversion loss."""
        st = self.steps
        return pd.Series({
            "traction_work_J": self.traction_work_J,
            "running_work_J": float(st.running_work_J.sum()),
            "grade_work_J": float(st.track_work_J.sum()),
            "electric_brake_work_J": float(st.electric_work_J.sum()),
            "friction_brake_work_J": float(st.friction_work_J.sum()),
            "holding_brake_work_J": 0.0,
            "kinetic_change_J": self.kinetic_change_J,
        })

    @property
    def v_start(self) -> float:
        """Speed at the run's start. [m/s]"""
        return float(self.steps.v_start.iloc[0])

    @property
    def v_end(self) -> float:
        """Speed at the run's end. [m/s]"""
        return float(self.steps.v_end.iloc[-1])

    @property
    def kinetic_change_J(self) -> float:
        """M_ef (v_end^2 - v_start^2) / 2: kinetic energy gained over the run. [J]"""
        return 0.5 * self.vehicle.effective_mass_kg * (self.v_end ** 2 - self.v_start ** 2)

    def ledger_residual_J(self) -> float:
        """traction work - (running + grade + electric + friction work + kinetic energy
        change), from the rows of :meth:`ledger`. [J]; zero to round-off."""
        led = self.ledger()
        return float(led.traction_work_J - led.drop("traction_work_J").sum())

    def recost(self, step_m: float = 0.1) -> dict:
        """The path re-costed by a fine integration of its motion, the track looked up every
        ``step_m`` (:func:`aalrt.driving.track.fine_recost`): the check of the DP's own
        costing. Cached for the default step. Returns net, traction and regenerated energy
        [J] and time [s]."""
        if step_m == 0.1 and getattr(self, "_recost", None) is not None:
            return self._recost
        out = fine_recost(self, step_m)
        if step_m == 0.1:
            self._recost = out
        return out

    @property
    def recost_net_energy_J(self) -> float:
        """Net energy of the path re-costed every 0.1 m (:meth:`recost`). [J]"""
        return self.recost()["net_energy_J"]

    def summary(self) -> dict:
        """One row: the run, the driving, its energies [MJ], and the check of its costing:
        ``recost_net_MJ`` (the path re-costed every 0.1 m) and ``recost_diff_pct`` (re-costed
        minus ``net_MJ``, % of the traction supply energy); ``dp_net_MJ``, the sum the DP
        minimised over its edge tables (equal to ``net_MJ`` but where runs of short track
        pieces were merged, ``merged_sections`` > 0: there the DP costs its mean track and
        the result reports the path costed on the pieces); ``time_short_s`` (target minus
        time where a target was given: > 0 early, < 0 late); ``v_start_m_s``,
        ``v_end_m_s`` and ``kinetic_change_MJ`` (M_ef (v_end^2 - v_start^2) / 2), which
        telescopes to the whole trip's when consecutive runs' rows are summed
        (:func:`aalrt.analysis.tradeoff.sum_trips`)."""
        seg = self.segment
        rc = self.recost()
        dp_net = self.options.get("dp_net_energy_J", self.net_energy_J)
        scale = max(abs(self.traction_energy_J), 1.0)
        return dict(run=seg.label, direction=seg.direction, gradient_deg=seg.gradient_deg,
                    length_m=seg.length_m, braking=self.method, v_peak_m_s=self.v_peak,
                    time_s=self.time_s, braking_time_s=self.braking_time_s,
                    cruise_m=self.cruise_m, coasting_m=self.coasting_m,
                    braking_m=self.braking_m, traction_MJ=self.traction_energy_J / 1e6,
                    regen_MJ=self.regen_energy_J / 1e6, used_MJ=self.regen_used_J / 1e6,
                    net_MJ=self.net_energy_J / 1e6, receptivity=self.receptivity,
                    regen_model=self.vehicle.regen_model,
                    gap_bound_kJ=self.options.get("duality_gap_bound_J", 0.0) / 1e3,
                    dp_net_MJ=dp_net / 1e6, recost_net_MJ=rc["net_energy_J"] / 1e6,
                    recost_diff_pct=100 * (rc["net_energy_J"] - self.net_energy_J) / scale,
                    merged_sections=self.options.get("merged_sections", 0),
                    time_short_s=self.options.get("time_short_s"),
                    v_start_m_s=self.v_start, v_end_m_s=self.v_end,
                    kinetic_change_MJ=self.kinetic_change_J / 1e6)

    def __repr__(self) -> str:
        return (f"DrivingResult({self.method!r}, {self.segment.label}, time={self.time_s:.1f} s, "
                f"traction={self.traction_energy_J / 1e6:.3f} MJ, "
                f"regen={self.regen_energy_J / 1e6:.3f} MJ, net={self.net_energy_J / 1e6:.3f} MJ)")


def _steps_frame(vehicle, e, s_a, s_b, v_a, v_b, ds_res, dv_res, edge_len=None):
    """Table of a trajectory's edges with regimes (see :data:`REGIMES`); ``edge_len``: the
    length of the DP edge each row belongs to (a limit curve is many rows)."""
    m = vehicle.effective_mass_kg
    d = s_b - s_a
    # force resolution: one speed step over the edge's length
    f_res = m * np.maximum(0.5 * (v_a + v_b), dv_res) * dv_res / (
        d if edge_len is None else edge_len)
    force = e["force"]
    regime = np.where(force > 0, "traction", "electric").astype(object)
    regime[(e["friction_force"] > 1e-6 * m)] = "friction"
    coast = (np.abs(force) <= f_res) & (v_a != v_b)
    regime[coast & (e["friction_force"] <= 1e-6 * m)] = "coast"
    regime[v_a == v_b] = "hold"
    return pd.DataFrame({
        "s_start": s_a, "s_end": s_b, "v_start": v_a, "v_end": v_b, "dt": e["dt"],
        "t_end": np.cumsum(e["dt"]), "accel": e["accel"], "regime": regime,
        "force_N": force, "electric_force_N": e["electric_force"],
        "friction_force_N": e["friction_force"], "traction_work_J": e["traction_work"],
        "running_work_J": e["running_work"], "track_work_J": e["track_work"],
        "electric_work_J": e["electric_work"], "friction_work_J": e["friction_work"],
        "regen_J": e["regen"], "aux_served_J": e["aux_served"], "used_J": e["used"],
    })
