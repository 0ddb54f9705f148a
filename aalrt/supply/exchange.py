"""The energy-exchange model of timetable papers, beside the load flow.

Timetable-optimisation papers (e.g. Das Gupta, Tobin and Pavel, Transportation Research
Part B 93, 2016; Yang et al.'s overlap-time models) skip the electrical network: regeneration
offered by braking trains is used by trains drawing power *in the same section at the same
moment*, with a transmission efficiency eta_tr, and the rest is lost. In each step and
section s:

    used_s = min(eta_tr Q_s, D_s),  Q_s = sum of offered regeneration, D_s = sum of demand,

the braking trains give used_s / eta_tr, the substations supply D_s - used_s. The
receptivity is the share of the offered regeneration *delivered* to other trains,
sum(used) / sum(Q): it never rises as eta_tr falls (used is non-decreasing in eta_tr), so a
lossier exchange never looks better. The share *taken* from the braking trains,
sum(used / eta_tr) / sum(Q), includes the transmission loss and does rise as eta_tr falls where
the demand limits the exchange; it is reported as ``receptivity_injected``, never as the
headline. Sections are
the stretches between neighbouring substations (``sections="substations"``) or the whole line
(``sections="line"``, the model's limit for a lossless, fully connected line: with zero
conductor resistance it agrees with :func:`aalrt.supply.load_flow`). No voltages, no
curtailment rule, no losses other than eta_tr; stores and inverters are not modelled.
"""

from __future__ import annotations

import numpy as np

from .network import Network
from .timetable import TrainPowers


def section_index(position_m, network: Network, sections: str = "substations") -> np.ndarray:
    """Section of each position: between neighbouring substations, or 0 for the whole line."""
    x = np.asarray(position_m, dtype=float)
    if sections == "line":
        return np.zeros(x.shape, int)
    if sections != "substations":
        raise ValueError(f"sections must be 'substations' or 'line', got {sections!r}")
    edges = np.sort(network.positions)[1:-1]
    return np.searchsorted(edges, x, side="right")


def energy_exchange(trains: TrainPowers, network: Network, efficiency: float = 0.9,
                    sections: str = "substations") -> dict:
    """Energy totals of the exchange model over the grid of ``trains`` (module docstring).

    Parameters
    ----------
    trains : TrainPowers
    network : Network
        Only the substation positions are used (the sections).
    efficiency : float
        Transmission efficiency eta_tr in (0, 1]. [-]
    sections : {"substations", "line"}

    Returns
    -------
    dict
        Same keys as :meth:`aalrt.supply.LoadFlowResult.ledger` where they apply
        (``regen_offered_J``, ``regen_injected_J`` = taken from the braking trains,
        ``regen_absorbed_by_trains_J`` = delivered, ``regen_wasted_J``, ``substation_J``,
        ``line_loss_J`` = the transmission loss), plus ``used_W`` per step, and two shares of
        the offered regeneration: ``receptivity`` (= ``receptivity_effective``, delivered to
        other trains; monotone in ``efficiency``) and ``receptivity_injected`` (taken from the
        braking trains, transmission loss included; not monotone, not for ranking). [J], [-]
    """
    eta = float(efficiency)
    if not 0 < eta <= 1:
        raise ValueError(f"efficiency must lie in (0, 1], got {efficiency!r}")
    p = np.asarray(trains.power_W, dtype=float)
    sec = section_index(trains.position_m, network, sections)
    n_sec = int(sec.max()) + 1 if sec.size else 1
    T = p.shape[0]
    key = (np.arange(T)[:, None] * n_sec + sec).ravel()
    Q = np.bincount(key, np.maximum(-p, 0).ravel(), T * n_sec).reshape(T, n_sec)
    D = np.bincount(key, np.maximum(p, 0).ravel(), T * n_sec).reshape(T, n_sec)
    used = np.minimum(eta * Q, D)
    dt = trains.dt
    offered = Q.sum() * dt
    taken = used.sum() / eta * dt
    delivered = used.sum() * dt
    return dict(
        traction_J=trains.traction_W.sum() * dt, aux_J=trains.aux_W.sum() * dt,
        regen_generated_J=trains.regen_W.sum() * dt, regen_offered_J=offered,
        regen_injected_J=taken, regen_absorbed_by_trains_J=delivered,
        regen_wasted_J=offered - taken, substation_J=(D - used).sum() * dt,
        line_loss_J=taken - delivered, demand_J=D.sum() * dt,
        receptivity=delivered / offered if offered > 0 else np.nan,
        receptivity_effective=delivered / offered if offered > 0 else np.nan,
        receptivity_injected=taken / offered if offered > 0 else np.nan, used_W=used.sum(1))
