"""DC load flow of the line at every time step, vectorised over time.

The network at one instant is a chain of nodes sorted by position: the substations (and any
inverter and store, each its own node at its substation's position) and the trains, joined
by the loop resistance (catenary + rail) of the route between neighbours,
R = (r_catenary + r_rail) dx (a floor of :data:`R_MIN` where nodes coincide). Under the
conductor model ``"single"`` that chain is the only conductor. Under ``"two-track"`` (the AALRT
default, :mod:`aalrt.supply.network`) there are two chains, one per track, through the same
sorted positions: a train is a node of its own track's chain (the other chain passes it by),
substations, inverters and stores are nodes of track 0's chain, and at every substation the
two chains are joined through :data:`R_MIN` (the cross-bond). Which track a train runs on
comes from ``load_flow(track=...)``, else ``trains.track`` where that exists, else its direction
of motion (:func:`infer_track`). Devices:

substation (diode rectifier)
    no-load voltage E_0 behind R_s, conducting only forwards: I = max((E_0 - V) / R_s, 0)
    (a blocking one leaks :data:`G_OFF`, which keeps the nodal matrix regular).
inverter (reversible substation)
    returns current max((V - V_on) / R_inv, 0) to the grid.
train drawing power p > 0
    constant power, current p / V; below EN 50163's lowest permanent voltage (500 V for
    750 V systems) a constant resistance U_min^2 / p instead (it draws p (V / U_min)^2 < p,
    as a train reducing its tractive effort would), and the step is flagged.
train offering regeneration q > 0
    injects q / V while its pantograph stays at or below U_max1 (900 V); where it would rise
    above, the train curtails: its node is held at U_max1 and it injects only what the
    network takes (the rest is burned in its brake resistors).
wayside store
    voltage-controlled (:class:`aalrt.supply.network.Store`): holds its node at the charge
    voltage while taking up to its power, or at the discharge voltage while giving up to it.
    Its state of charge is tracked in a second pass: the store's wanted power is clipped, in
    time order, to what its energy allows, then the load flow is re-solved with each store a
    constant-power node at its clipped power (so the energy stays within [0, E] exactly).

Each step is the nodal equation G V = J: tridiagonal for one chain, block tridiagonal with
2 x 2 blocks for two (the pair of nodes of both tracks at each sorted position), symmetric and
positive definite once clamped nodes are eliminated. ``method="thomas"`` (default) solves all
steps at once by block elimination along the chain, vectorised over the steps;
``method="banded"`` assembles the stacked system for LAPACK (scipy.linalg.solve_banded) and
``method="sparse"`` for SuperLU (scipy.sparse); all three give the same voltages (a test
checks them against each other). Constant-power devices make it non-linear: each is
linearised at the previous voltage V0 as its Newton (Norton) equivalent
I = 2 s / V0 - s V / V0^2 (a source's conductance positive, a load's negative); a step where a
load's negative conductance would make the matrix indefinite falls back to the fixed point
I = p / V0 for its loads. The diodes, curtailment and store modes are an active set,
vectorised over all steps (each step leaves the iteration once its modes are settled and no
voltage moves by more than ``tol``). The modes change only once the voltages have settled under
the present ones, one group per iteration (rectifiers and inverters, then one train, then the
stores); a step whose every voltage-setting device is off is put back on a reference
(rectifiers on, or the largest regenerating train curtailing). The steps are split into
chunks solved on ``workers`` threads (numpy releases the GIL in the array operations).

Energy balance at every step (to round-off, by Tellegen's theorem on the solved network):
substation output + regeneration injected + store discharge
= traction draw + line losses + store charge + energy returned by inverters.

Accuracy: ``tol`` must be > 0 and ``max_iter`` >= 1; a result with steps whose modes did not
settle, or whose trains exchange a power other than the one they asked for beyond
:data:`MISMATCH_RTOL`, carries a :class:`LoadFlowWarning` naming the setting and how much
energy the unsettled steps hold (``LoadFlowResult.warnings``, and ``warnings.warn``).
"""

from __future__ import annotations

import os
import warnings as _warnings
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from scipy.linalg import solve_banded

from .network import Network
from .timetable import TrainPowers

R_MIN = 1e-7
"""Resistance between coincident nodes (two trains at one point, a train at a substation) and
of the cross-bond joining the two tracks at a substation. [ohm]"""

SETTLE_V, SETTLE_ITER = 0.5, 6
"""Modes switch once no voltage moves more than SETTLE_V [V], or after SETTLE_ITER iterations."""

G_OFF = 1e-6
"""Leakage conductance of a blocking rectifier (keeps the nodal matrix regular). [S]"""

DIODE_BAND = 1e-9
"""Dead band of the diodes' (and inverters') switching, a share of E_0 (0.8 uV at 825 V: a
conducting diode stays on up to E_0 (1 + DIODE_BAND), a blocking one turns on below
E_0 (1 - DIODE_BAND)). [-]"""

ROUNDOFF_V = 1e-4
"""A step whose voltages move by less than this and no longer contract has settled at round-off,
whatever a finer ``tol`` asks. [V]"""

MISMATCH_RTOL = 1e-6
"""A warning is given where the trains' exchanged power differs from what they asked for (not
counting curtailment and the low-voltage limit) by more than this share of the demand. [-]"""

CHUNK_STEPS = 16384
"""Largest number of steps solved together in one chunk (one thread each). [-]"""

LINEAR_BLOCK = 2048
"""Steps per linear solve within a chunk: the elimination sweeps row by row along the chain,
and with more steps its rows (one per node and array) spill out of the caches. [-]"""

METHODS = ("thomas", "banded", "sparse")

# device kinds
_SUB, _INV, _STORE, _TRAIN = 0, 1, 2, 3


class LoadFlowWarning(UserWarning):
    """A load-flow result computed outside the range where it is accurate."""


@dataclass
class LoadFlowResult:
    """Voltages and powers of every device at every step (W, positive as named).

    Attributes
    ----------
    dt : float
        Step. [s]
    train_voltage : (T, S) array
        Pantograph voltage (NaN for idle slots). [V]
    train_power_W : (T, S) array
        Power actually exchanged: positive drawn, negative injected (after curtailment). [W]
    requested_W : (T, S) array
        Pantograph power the trains asked for (``TrainPowers.power_W``). [W]
    substation_W : (T, n_sub) array
        Output at each substation's terminals (>= 0). [W]
    substation_voltage : (T, n_sub) array
        [V]
    inverter_W : (T, n_inv) array
        Power returned to the grid by each inverter (>= 0). [W]
    store_W : (T, n_store) array
        Power into each store from the line (positive charging, negative discharging). [W]
    store_energy_J : (T + 1, n_store) array
        Energy held by each store at the step edges. [J]
    loss_W : (T,) array
        Conductor (catenary + rail) losses. [W]
    low_voltage : (T, S) bool array
        Drawing trains below the minimum permanent voltage.
    converged : (T,) bool array
    iterations : int
    curtailed : (T, S) bool array
        Regenerating trains held at U_max1 (curtailing).
    track : (T, S) int array
        Track of each slot (0 or 1) the two-track model used (zeros under ``"single"``).
    warnings : tuple of str
        The :class:`LoadFlowWarning` messages of this result (empty when it is accurate).
    """

    dt: float
    network: Network
    trains: TrainPowers
    train_voltage: np.ndarray
    train_power_W: np.ndarray
    requested_W: np.ndarray
    substation_W: np.ndarray
    substation_voltage: np.ndarray
    inverter_W: np.ndarray
    store_W: np.ndarray
    store_energy_J: np.ndarray
    loss_W: np.ndarray
    low_voltage: np.ndarray
    converged: np.ndarray
    iterations: int
    curtailed: np.ndarray | None = None
    track: np.ndarray | None = None
    warnings: tuple = field(default=())

    def balance_W(self) -> np.ndarray:
        """Residual of the energy balance at each step (module docstring); ~0. [W]"""
        p = self.train_power_W
        supply = self.substation_W.sum(1) + np.maximum(-p, 0).sum(1) \
            + np.maximum(-self.store_W, 0).sum(1)
        use = np.maximum(p, 0).sum(1) + self.loss_W + np.maximum(self.store_W, 0).sum(1) \
            + self.inverter_W.sum(1)
        return supply - use

    def mismatch_W(self) -> np.ndarray:
        """|exchanged - requested| power of the trains that are neither curtailing nor below
        U_min1, summed per step: the linearisation error left by the iteration; ~0. [W]"""
        free = self.trains.active & ~self.low_voltage
        if self.curtailed is not None:
            free &= ~self.curtailed
        return np.where(free, np.abs(self.train_power_W - self.requested_W), 0.0).sum(1)

    def ledger(self) -> dict:
        """Energy totals over the grid. [J] (``receptivity`` and fractions are [-]).

        ``receptivity`` (= ``receptivity_injected``) is the share of the offered regeneration
        injected into the line, line losses it causes included.
        """
        dt, tr, p = self.dt, self.trains, self.train_power_W
        offered = np.maximum(-self.requested_W, 0).sum() * dt
        injected = np.maximum(-p, 0).sum() * dt
        generated = tr.regen_W.sum() * dt
        stored = np.maximum(self.store_W, 0).sum() * dt
        discharged = np.maximum(-self.store_W, 0).sum() * dt
        returned = self.inverter_W.sum() * dt
        demand = np.maximum(self.requested_W, 0).sum() * dt
        drawn = np.maximum(p, 0).sum() * dt
        out = dict(
            traction_J=tr.traction_W.sum() * dt, aux_J=tr.aux_W.sum() * dt,
            regen_generated_J=generated, regen_self_used_J=generated - offered,
            regen_offered_J=offered, regen_injected_J=injected,
            regen_absorbed_by_trains_J=injected - stored - returned,
            regen_stored_J=stored, regen_returned_J=returned,
            regen_wasted_J=offered - injected,
            store_discharged_J=discharged,
            store_loss_J=stored - discharged - float(np.sum(self.store_energy_J[-1]
                                                            - self.store_energy_J[0])),
            substation_J=self.substation_W.sum() * dt, line_loss_J=self.loss_W.sum() * dt,
            demand_J=demand, drawn_J=drawn, shortfall_J=demand - drawn,
            low_voltage_s=float(self.low_voltage.sum() * dt),
            min_voltage_V=float(np.nanmin(self.train_voltage)) if np.isfinite(
                self.train_voltage).any() else np.nan,
            max_voltage_V=float(np.nanmax(self.train_voltage)) if np.isfinite(
                self.train_voltage).any() else np.nan,
            balance_residual_J=float(np.abs(self.balance_W()).sum() * dt),
            power_mismatch_J=float(self.mismatch_W().sum() * dt),
            unconverged_steps=int((~self.converged).sum()),
        )
        out["receptivity"] = injected / offered if offered > 0 else np.nan
        out["receptivity_injected"] = out["receptivity"]
        out["regen_used_fraction"] = (generated - out["regen_wasted_J"]) / generated \
            if generated > 0 else np.nan
        return out


def infer_track(trains: TrainPowers) -> np.ndarray:
    """Track of every slot at every step from its direction of motion (0 forward, 1 reverse).

    A step takes the sign of the larger of the two position changes beside it (to the step
    before and after, within the slot's active steps; a change faster than 50 m/s is a new
    trip, not motion); a step with no motion on either side (a dwell) takes the direction of
    the nearest moving step of the same slot, the earlier one first. A slot that never moves
    (synthetic trains, :meth:`TrainPowers.from_arrays`) is on track 0. Exact where each trip
    moves monotonically, as timetabled trips do; pass ``load_flow(track=...)`` to set it.

    Returns
    -------
    (T, S) int8 array
    """
    x = np.asarray(trains.position_m, dtype=float)
    act = np.asarray(trains.active, dtype=bool)
    T, S = x.shape
    if T < 2:
        return np.zeros((T, S), np.int8)
    dx = np.diff(x, axis=0)
    ok = act[:-1] & act[1:] & (np.abs(dx) > 1e-9) & (np.abs(dx) < 50.0 * trains.dt)
    mag = np.where(ok, np.abs(dx), 0.0)
    sgn = np.where(ok, np.sign(dx), 0.0)
    before = np.vstack([np.zeros((1, S)), mag])  # change from the step before
    after = np.vstack([mag, np.zeros((1, S))])  # change to the step after
    s_b = np.vstack([np.zeros((1, S)), sgn])
    s_a = np.vstack([sgn, np.zeros((1, S))])
    d = np.where(after >= before, s_a, s_b)
    d = np.where((before == 0) & (after == 0), 0.0, d)
    # fill the steps without motion: forward from the last moving step, then backward
    idx = np.where(d != 0, np.arange(T)[:, None], -1)
    np.maximum.accumulate(idx, axis=0, out=idx)
    fwd = np.where(idx >= 0, np.take_along_axis(d, np.maximum(idx, 0), 0), 0.0)
    idx = np.where(d != 0, np.arange(T)[:, None], T)
    idx = np.minimum.accumulate(idx[::-1], axis=0)[::-1]
    bwd = np.where(idx < T, np.take_along_axis(d, np.minimum(idx, T - 1), 0), 0.0)
    d = np.where(fwd != 0, fwd, bwd)
    return (d < 0).astype(np.int8)


def load_flow(trains: TrainPowers, network: Network, tol: float = 1e-4, max_iter: int = 100,
              method: str = "thomas", track=None, workers: int | None = None) -> LoadFlowResult:
    """Solve the DC network at every step of ``trains`` (module docstring).

    Parameters
    ----------
    trains : TrainPowers
        Pantograph powers and positions (:func:`aalrt.supply.train_powers`).
    network : Network
    tol : float
        Largest voltage change between iterations at convergence (> 0). [V]
    max_iter : int
        Iterations at most (>= 1).
    method : {"thomas", "banded", "sparse"}
        Linear solver (module docstring); the same voltages from each.
    track : (T, S) array of {0, 1}, optional
        Track of every slot at every step under the two-track model (0: the forward track).
        Default ``trains.track`` if it exists, else :func:`infer_track`.
    workers : int, optional
        Threads over chunks of steps (default: the machine's cores, at most 2 per 16,384
        steps).

    Returns
    -------
    LoadFlowResult
        ``converged`` marks the steps whose modes settled within ``max_iter``; a step can
        instead cycle (two or three trains regenerating side by side, trading curtailment
        between them). Its energy balance still holds (every device's power is computed from
        the last solve), but the split between the cycling trains is that of the last
        iteration; ``ledger()["unconverged_steps"]`` counts them and a
        :class:`LoadFlowWarning` says how much energy they hold.

    Raises
    ------
    ValueError
        A setting that cannot give a result (``tol`` <= 0, ``max_iter`` < 1, an unknown
        method), a train off the line, a track other than 0 or 1.
    """
    if method not in METHODS:
        raise ValueError(f"method must be one of {METHODS}, got {method!r}")
    try:
        tol_f = float(tol)
    except (TypeError, ValueError):
        raise ValueError(f"tol must be a voltage > 0 [V], got {tol!r}") from None
    if not np.isfinite(tol_f) or tol_f <= 0:
        raise ValueError(f"tol must be finite and > 0 [V], got {tol!r}: it is the largest voltage "
                         f"change at convergence, and with tol <= 0 no step ever converges")
    if isinstance(max_iter, bool) or not isinstance(max_iter, int | np.integer) or max_iter < 1:
        raise ValueError(f"max_iter must be an integer >= 1, got {max_iter!r}: the diodes and "
                         f"curtailment settle only by iterating (a few iterations per step)")
    if workers is not None and (isinstance(workers, bool) or not isinstance(
            workers, int | np.integer) or workers < 1):
        raise ValueError(f"workers must be an integer >= 1, got {workers!r}")
    x = np.asarray(trains.position_m, dtype=float)
    if np.any(~np.isfinite(x)) or np.any(x < -1e-6) or np.any(x > network.length_m + 1e-6):
        bad = x[~((x >= -1e-6) & (x <= network.length_m + 1e-6))]
        raise ValueError(f"train positions must lie on the line [0, {network.length_m:g}] m, "
                         f"got {float(bad.flat[0])!r}")
    two = network.conductors == "two-track"
    if two:
        trk = track if track is not None else getattr(trains, "track", None)
        trk = infer_track(trains) if trk is None else np.asarray(trk)
        if trk.shape != np.shape(trains.power_W):
            raise ValueError(f"track must have the shape of trains.power_W "
                             f"{np.shape(trains.power_W)}, got {trk.shape}")
        if not np.isin(trk, (0, 1)).all():
            raise ValueError(f"track must be 0 or 1 at every step, got "
                             f"{sorted(set(np.unique(trk).tolist()) - {0, 1})[:3]}")
        trk = trk.astype(np.int8)
    else:
        trk = np.zeros(np.shape(trains.power_W), np.int8)
    net = _Nodes(network, trains, trk if two else None)
    T = trains.n_steps
    if T == 0:
        raise ValueError("trains has no time steps: nothing to solve")
    workers = (os.cpu_count() or 1) if workers is None else int(workers)
    workers = max(1, min(workers, T // 2048))  # small problems: one thread
    n_chunks = workers * int(np.ceil(T / (CHUNK_STEPS * workers)))
    chunks = [c for c in np.array_split(np.arange(T), n_chunks) if c.size]
    opts = (tol_f, int(max_iter), method)

    def run(store_clip):
        def one(rows):
            return net.solve(rows, None if store_clip is None else store_clip[rows], *opts)
        if len(chunks) == 1 or workers == 1:
            parts = [one(c) for c in chunks]
        else:
            with ThreadPoolExecutor(min(workers, len(chunks))) as pool:
                parts = list(pool.map(one, chunks))
        return _merge(parts, chunks, T, net.N, len(trains.power_W[0]) if T else 0)

    out = run(None)
    if network.stores:
        wanted = -out["dev_power"][:, net.kind == _STORE]  # into the store, W
        clipped = _clip_to_energy(wanted, network.stores, trains.dt)
        out = run(clipped)
        actual = -out["dev_power"][:, net.kind == _STORE]
        energy = _energy_of(actual, network.stores, trains.dt)
    else:
        energy = np.zeros((T + 1, 0))
    res = net.result(out, energy, trk)
    res.warnings = _accuracy_warnings(res, out, tol_f, int(max_iter))
    for w in res.warnings:
        _warnings.warn(w, LoadFlowWarning, stacklevel=2)
    return res


def _merge(parts, chunks, T, N, S):
    out = dict(V=np.empty((T, N)), dev_power=np.empty((T, N)), loss=np.empty(T),
               converged=np.empty(T, bool), curtail=np.empty((T, S), bool),
               last_dv=np.empty(T))
    for part, rows in zip(parts, chunks, strict=True):
        for k in out:
            out[k][rows] = part[k]
    out["iterations"] = max(p["iterations"] for p in parts)
    return out


def _accuracy_warnings(res: LoadFlowResult, out, tol, max_iter) -> tuple:
    """Messages for a result outside the range where it is accurate (module docstring)."""
    msgs = []
    dt = res.dt
    bad = ~res.converged
    offer = np.maximum(-res.requested_W, 0).sum(1)
    demand = np.maximum(res.requested_W, 0).sum(1)
    if bad.any():
        tot_o, tot_d = offer.sum(), demand.sum()
        share_o = offer[bad].sum() / tot_o if tot_o > 0 else 0.0
        share_d = demand[bad].sum() / tot_d if tot_d > 0 else 0.0
        msgs.append(
            f"load_flow(max_iter={max_iter}, tol={tol:g}): {int(bad.sum()):,} of "
            f"{len(bad):,} steps did not settle (largest voltage change in their last "
            f"iteration {float(np.max(out['last_dv'][bad])):.3g} V); they hold "
            f"{100 * share_o:.3g} % of the offered regeneration and {100 * share_d:.3g} % of "
            f"the demand, which their totals (receptivity, substation energy) may misstate; "
            f"raise max_iter (steps that cycle between curtailing trains do not settle at any "
            f"max_iter)")
    mism = res.mismatch_W()[res.converged].sum() * dt
    tot_d = demand.sum() * dt
    if tot_d > 0 and mism > MISMATCH_RTOL * tot_d:
        msgs.append(
            f"load_flow(tol={tol:g}): the settled steps' trains exchange "
            f"{mism / 3.6e6:.3g} kWh ({mism / tot_d:.2g} of the demand) other than what they "
            f"asked for, beyond {MISMATCH_RTOL:g}: lower tol")
    return tuple(msgs)


def _energy_of(power, stores, dt):
    """Energy held by each store at the step edges, from its power (positive charging). [J]"""
    r = np.sqrt([s.round_trip_efficiency for s in stores])
    e0 = np.array([s.initial_soc * s.energy_J for s in stores])
    de = np.where(power > 0, power * r, power / r) * dt
    return np.vstack([e0, e0 + np.cumsum(de, axis=0)])


def _clip_to_energy(wanted, stores, dt):
    """Clip each store's wanted power (positive charging) to what its energy allows."""
    T = wanted.shape[0]
    p = wanted.copy()
    for k, st in enumerate(stores):
        e_max, r = st.energy_J, np.sqrt(st.round_trip_efficiency)
        e = st.initial_soc * e_max
        col = p[:, k]
        for i in range(T):
            w = col[i]
            if w > 0:
                w = min(w, (e_max - e) / (r * dt))
                e += w * r * dt
            elif w < 0:
                w = max(w, -e * r / dt)
                e += w / r * dt
            col[i] = w
    return p


# ------------------------------------------------------------------ linear algebra
def _thomas1(d, e, r):
    """Solve the symmetric tridiagonal systems (diag d, off-diagonal -e) along axis 0.

    d, r : (N, n); e : (N-1, n). Returns x (N, n) and the smallest pivot of each system.
    """
    N = d.shape[0]
    w = np.empty_like(d)
    y = np.empty_like(r)
    m = np.empty_like(d[0])
    w[0], y[0] = d[0], r[0]
    for i in range(1, N):
        np.divide(e[i - 1], w[i - 1], out=m)
        np.multiply(m, e[i - 1], out=w[i])
        np.subtract(d[i], w[i], out=w[i])
        np.multiply(m, y[i - 1], out=y[i])
        y[i] += r[i]
    x = np.empty_like(r)
    np.divide(y[-1], w[-1], out=x[-1])
    for i in range(N - 2, -1, -1):
        np.multiply(e[i], x[i + 1], out=x[i])
        x[i] += y[i]
        x[i] /= w[i]
    return x, w.min(0)


def _thomas2(dA, dB, beta, eA, eB, rA, rB):
    """Solve two chains joined by bonds, block tridiagonal with 2 x 2 blocks, along axis 0.

    Node pair i: (a_i, b_i); diagonal block [[beta_i + dA_i, -beta_i], [-beta_i, beta_i + dB_i]]
    (dA, dB: every conductance at the node but the bond), coupling -diag(eA_i, eB_i) to pair
    i + 1. The pivot blocks are kept in the form [[beta + a, -beta + c], [-beta + c, beta + b]],
    whose determinant beta (a + b + 2c) + ab - c^2 has no cancellation however stiff the bond.
    Returns a, b (N, n) and the smallest pivot (determinant) of each system.
    """
    N, n = dA.shape
    m11, m12, m22 = np.empty_like(dA), np.empty_like(dA), np.empty_like(dA)
    yA, yB = np.empty_like(rA), np.empty_like(rB)
    a, b, c = dA[0].copy(), dB[0].copy(), np.zeros(n)
    yA[0], yB[0] = rA[0], rB[0]
    det, t, u = np.empty(n), np.empty(n), np.empty(n)
    piv = np.full(n, np.inf)
    for i in range(N):
        bt = beta[i]
        np.add(a, b, out=det)
        det += c
        det += c
        det *= bt
        np.multiply(a, b, out=t)
        det += t
        np.multiply(c, c, out=t)
        det -= t
        np.minimum(piv, det, out=piv)
        np.divide(1.0, det, out=det)
        np.add(bt, b, out=m11[i])
        m11[i] *= det
        np.subtract(bt, c, out=m12[i])
        m12[i] *= det
        np.add(bt, a, out=m22[i])
        m22[i] *= det
        if i + 1 < N:
            ea, eb = eA[i], eB[i]
            np.multiply(m11[i], yA[i], out=t)  # t = (M y)_a
            np.multiply(m12[i], yB[i], out=u)
            t += u
            np.multiply(m12[i], yA[i], out=u)  # u = (M y)_b
            np.multiply(m22[i], yB[i], out=det)
            u += det
            np.multiply(ea, t, out=yA[i + 1])
            yA[i + 1] += rA[i + 1]
            np.multiply(eb, u, out=yB[i + 1])
            yB[i + 1] += rB[i + 1]
            np.multiply(ea, ea, out=t)
            t *= m11[i]
            np.subtract(dA[i + 1], t, out=a)
            np.multiply(eb, eb, out=t)
            t *= m22[i]
            np.subtract(dB[i + 1], t, out=b)
            np.multiply(ea, eb, out=c)
            c *= m12[i]
            np.negative(c, out=c)
    xa, xb = np.empty_like(rA), np.empty_like(rB)
    ua, ub = yA[-1], yB[-1]
    for i in range(N - 1, -1, -1):
        if i < N - 1:
            np.multiply(eA[i], xa[i + 1], out=t)
            np.add(yA[i], t, out=t)
            np.multiply(eB[i], xb[i + 1], out=u)
            np.add(yB[i], u, out=u)
            ua, ub = t, u
        np.multiply(m11[i], ua, out=xa[i])
        np.multiply(m12[i], ub, out=det)
        xa[i] += det
        np.multiply(m12[i], ua, out=xb[i])
        np.multiply(m22[i], ub, out=det)
        xb[i] += det
    return xa, xb, piv


def _solve_stacked(method, diag, offs, rhs):
    """The same systems, stacked and solved by LAPACK ("banded") or SuperLU ("sparse").

    diag, rhs : (K, n) with K unknowns per step (interleaved a_0, b_0, a_1, ...); offs: dict
    {offset: (K, n) array of A[k, k + offset] (symmetric)}. Returns x (K, n).
    """
    K, n = diag.shape
    tot = K * n
    dflat = diag.T.ravel()
    bands = {}
    for o, v in offs.items():
        u = v.T.ravel().copy()  # A[k, k+o] for k in the stacked order
        u[np.arange(tot) % K >= K - o] = 0.0  # no coupling across steps
        bands[o] = u
    b = rhs.T.ravel()
    width = max(offs) if offs else 0
    if method == "banded":
        ab = np.zeros((2 * width + 1, tot))
        ab[width] = dflat
        for o, u in bands.items():
            ab[width - o, o:] = -u[:-o]  # upper: A[k, k+o]
            ab[width + o, :-o] = -u[:-o]  # lower: A[k+o, k]
        x = solve_banded((width, width), ab, b, check_finite=False)
    else:
        diags = [dflat]
        pos = [0]
        for o, u in bands.items():
            diags += [-u[:-o], -u[:-o]]
            pos += [o, -o]
        A = sp.diags(diags, pos, shape=(tot, tot), format="csc")
        x = spla.splu(A, permc_spec="NATURAL").solve(b)
    return x.reshape(n, K).T


class _Nodes:
    """Node bookkeeping for one load flow: devices in a fixed order, sorted per step."""

    def __init__(self, network: Network, trains: TrainPowers, track):
        self.network, self.trains = network, trains
        subs = network.substations
        pos = network.positions
        kind, dev_pos = [], []
        for i, _s in enumerate(subs):
            kind.append(_SUB), dev_pos.append(pos[i])
        for inv in network.inverters:
            kind.append(_INV), dev_pos.append(pos[network.substation_index(inv.substation)])
        for st in network.stores:
            kind.append(_STORE), dev_pos.append(pos[network.substation_index(st.substation)])
        n_fixed = len(kind)
        S = trains.power_W.shape[1]
        kind += [_TRAIN] * S
        self.kind = np.array(kind)
        self.n_fixed = n_fixed
        T = trains.n_steps
        X = np.empty((T, n_fixed + S))
        X[:, :n_fixed] = np.array(dev_pos)
        # an idle slot carries no current: sorted past the end of the line, it hangs off the
        # chain instead of sitting in series (at its nominal 0 m, ten idle slots would put
        # 10 R_MIN between the first substation and every train beyond it)
        X[:, n_fixed:] = np.where(trains.active, trains.position_m, network.length_m + 1.0)
        self.perm = np.argsort(X, axis=1, kind="stable")
        xs = np.take_along_axis(X, self.perm, axis=1)
        rdx = np.ascontiguousarray((network.ohm_per_m * np.diff(xs, axis=1)).T)  # (N-1, T)
        self.T, self.N = T, n_fixed + S
        self.two = track is not None
        if not self.two:
            self.g = 1.0 / np.maximum(rdx, R_MIN)  # between sorted neighbours
            return
        on_b = np.zeros((T, self.N), bool)
        on_b[:, n_fixed:] = track == 1
        self.on_b = np.ascontiguousarray(np.take_along_axis(on_b, self.perm, 1).T)
        is_sub = np.ascontiguousarray((self.perm < len(subs)).T)
        self.bond = is_sub / R_MIN  # (N, T)
        self.gA = self._chain_conductance(rdx, ~self.on_b)
        self.gB = self._chain_conductance(rdx, self.on_b | is_sub)

    @staticmethod
    def _chain_conductance(rdx, real):
        """Conductances of one track's chain through every sorted slot, given which slots are
        its own nodes (``real``; the others are pass-through points of the other track's
        trains). Between two neighbouring nodes of the chain the links in series add up to
        max(r gap, R_MIN) exactly: the R_MIN floor of each pass-through link (where another
        track's train coincides with a node) is scaled away instead of adding up."""
        rho = np.maximum(rdx, R_MIN)
        seg = np.cumsum(real, axis=0)[:-1]  # link k lies after the seg-th node of the chain
        n = rdx.shape[1]
        key = (seg + (real.shape[0] + 1) * np.arange(n)).ravel()
        size = (real.shape[0] + 1) * n
        s_rdx = np.bincount(key, rdx.ravel(), size)
        s_rho = np.bincount(key, rho.ravel(), size)
        scale = np.maximum(s_rdx, R_MIN)[key] / s_rho[key]
        return 1.0 / (rho.ravel() * scale).reshape(rdx.shape)

    # -------------------------------------------------------------- solving
    def _solve_linear(self, rows, G, J, clamp, Vc, method):
        """Solve the nodal equations with clamped nodes V = Vc for the steps ``rows``.

        Arrays are (len(rows), N) in device order; returns the devices' node voltages, the
        current each node injects into the line, the line losses of each step, and the
        smallest pivot of each step (<= 0: the matrix was not positive definite). Solved
        :data:`LINEAR_BLOCK` steps at a time, so that the elimination's rows stay in cache.
        """
        n = len(rows)
        if n <= LINEAR_BLOCK:
            return self._solve_block(rows, G, J, clamp, Vc, method)
        V, inj = np.empty((n, self.N)), np.empty((n, self.N))
        loss, piv = np.empty(n), np.empty(n)
        for b in range(0, n, LINEAR_BLOCK):
            sl = slice(b, b + LINEAR_BLOCK)
            V[sl], inj[sl], loss[sl], piv[sl] = self._solve_block(
                rows[sl], G[sl], J[sl], clamp[sl], Vc[sl], method)
        return V, inj, loss, piv

    def _solve_block(self, rows, G, J, clamp, Vc, method):
        """:meth:`_solve_linear` for one block of steps."""
        n, N = len(rows), self.N
        flat = (self.perm[rows] + N * np.arange(n)[:, None]).T  # (N, n) into (n, N)
        Gs, Js = G.ravel()[flat], J.ravel()[flat]
        Cs, Vcs = clamp.ravel()[flat], Vc.ravel()[flat]
        if self.two:
            on_b = self.on_b[:, rows]
            beta = self.bond[:, rows]
            gA, gB = self.gA[:, rows], self.gB[:, rows]
            chains = [(~on_b, Cs & ~on_b, gA), (on_b, Cs & on_b, gB)]
        else:
            gA = self.g[:, rows]
            chains = [(np.ones((N, n), bool), Cs, gA)]
        parts = []
        for here, C, g in chains:
            gl = np.zeros((N, n))
            gr = np.zeros((N, n))
            gl[1:], gr[:-1] = g, g
            d = np.where(C, 1.0, np.where(here, Gs, 0.0) + gl + gr)
            vc = np.where(C, Vcs, 0.0)
            r = np.where(C, vc, np.where(here, Js, 0.0))
            r[1:] += np.where(C[:-1] & ~C[1:], g * vc[:-1], 0.0)
            r[:-1] += np.where(C[1:] & ~C[:-1], g * vc[1:], 0.0)
            e = np.where(C[:-1] | C[1:], 0.0, g)
            parts.append((d, e, r))
        if method == "thomas":
            if self.two:
                (dA, eA, rA), (dB, eB, rB) = parts
                va, vb, piv = _thomas2(dA, dB, beta, eA, eB, rA, rB)
            else:
                va, piv = _thomas1(*parts[0])
        else:
            if self.two:
                (dA, eA, rA), (dB, eB, rB) = parts
                K = 2 * N
                diag = np.empty((K, n))
                rhs = np.empty((K, n))
                diag[0::2], diag[1::2] = dA + beta, dB + beta
                rhs[0::2], rhs[1::2] = rA, rB
                o1 = np.zeros((K, n))
                o1[0::2] = beta  # A[a_i, b_i] = -beta
                o2 = np.zeros((K, n))
                o2[0:-2:2], o2[1:-2:2] = eA, eB
                x = _solve_stacked(method, diag, {1: o1, 2: o2}, rhs)
                va, vb = x[0::2], x[1::2]
            else:
                d, e, r = parts[0]
                o1 = np.zeros((N, n))
                o1[:-1] = e
                va = _solve_stacked(method, d, {1: o1}, r)
            piv = np.ones(n)
        dva = va[:-1] - va[1:]
        inj_a = np.zeros((N, n))
        inj_a[:-1] += gA * dva
        inj_a[1:] -= gA * dva
        loss = (gA * dva**2).sum(0)
        if self.two:
            dvb = vb[:-1] - vb[1:]
            inj_b = np.zeros((N, n))
            inj_b[:-1] += gB * dvb
            inj_b[1:] -= gB * dvb
            loss += (gB * dvb**2).sum(0) + (beta * (va - vb) ** 2).sum(0)
            vs = np.where(on_b, vb, va)
            inj_s = np.where(on_b, inj_b, inj_a)
        else:
            vs, inj_s = va, inj_a
        V = np.empty((n, N))
        inj = np.empty((n, N))
        V.ravel()[flat] = vs
        inj.ravel()[flat] = inj_s
        return V, inj, loss, piv

    def solve(self, rows_all, store_clip, tol, max_iter, method):
        """Iterate the steps ``rows_all`` (global step indices) to convergence."""
        net, tr = self.network, self.trains
        T, N, kind = len(rows_all), self.N, self.kind
        vmax, vmin = net.max_voltage, net.min_voltage
        E = np.array([s.no_load_voltage for s in net.substations])
        Rs = np.array([s.internal_resistance for s in net.substations])
        inv_v = np.array([i.on_voltage for i in net.inverters])
        inv_r = np.array([i.internal_resistance for i in net.inverters])
        st_ch = np.array([s.charge_voltage for s in net.stores])
        st_dis = np.array([s.discharge_voltage for s in net.stores])
        st_p = np.array([s.power_W for s in net.stores])
        ch_lim = dis_lim = st_p[None, :]  # stores' power ratings
        m_sub, m_inv = kind == _SUB, kind == _INV
        m_st, m_tr = kind == _STORE, kind == _TRAIN
        p = np.asarray(tr.power_W, dtype=float)[rows_all]
        offer_all = np.maximum(-p, 0.0)
        demand_all = np.maximum(p, 0.0)
        V = np.full((T, N), float(np.mean(E)))
        sub_on = np.ones((T, m_sub.sum()), bool)
        inv_on = np.zeros((T, m_inv.sum()), bool)
        curtail = np.zeros(p.shape, bool)  # every regenerating train starts free
        # store modes: 0 idle, 1 charge-clamp, 2 charge at P_max, 3 discharge-clamp, 4 discharge
        st_mode = np.zeros((T, m_st.sum()), np.int8)
        fixed_point = np.zeros(T, bool)  # loads by fixed point (Newton made G indefinite)
        dev_I = np.zeros((T, N))
        loss = np.zeros(T)
        last_dv = np.full(T, np.inf)
        converged = np.zeros(T, bool)
        since = np.zeros(T, int)
        it = 0
        while it < max_iter and not converged.all():
            it += 1
            loc = np.flatnonzero(~converged)  # positions within this chunk
            steady = since[loc] >= 2  # no mode changed in the last two iterations
            rows = rows_all[loc]
            n = len(loc)
            Vr = V[loc]
            offer, demand = offer_all[loc], demand_all[loc]
            G = np.zeros((n, N))
            J = np.zeros((n, N))
            clamp = np.zeros((n, N), bool)
            Vc = np.zeros((n, N))
            on = sub_on[loc]
            # a conducting diode: E behind R_s; a blocking one leaks G_OFF (keeps G regular)
            G[:, m_sub] = np.where(on, 1 / Rs, G_OFF)
            J[:, m_sub] = np.where(on, E / Rs, G_OFF * E)
            if inv_on.size:
                ion = inv_on[loc]
                G[:, m_inv] = np.where(ion, 1 / inv_r, 0.0)
                J[:, m_inv] = np.where(ion, inv_v / inv_r, 0.0)
            # constant power s (injected, W) linearised at V0 (Newton): I = 2 s/V0 - s V/V0^2
            # (below U_min a drawing train is a constant resistance U_min^2 / p instead)
            limited = (demand > 0) & (Vr[:, m_tr] < vmin)
            Vr = np.clip(Vr, vmin, vmax)
            Vt = Vr[:, m_tr]
            s_tr = offer - demand
            newton = (s_tr > 0) | ~fixed_point[loc][:, None]
            G[:, m_tr] = np.where(limited, demand / vmin**2, np.where(newton, s_tr / Vt**2, 0.0))
            J[:, m_tr] = np.where(limited, 0.0, np.where(newton, 2 * s_tr / Vt, s_tr / Vt))
            clamp[:, m_tr] = curtail[loc]
            Vc[:, m_tr] = vmax
            if m_st.any():
                Vst = Vr[:, m_st]
                if store_clip is None:  # voltage-controlled
                    mode = st_mode[loc]
                    clamp[:, m_st] = (mode == 1) | (mode == 3)
                    Vc[:, m_st] = np.where(mode == 1, st_ch, st_dis)
                    s_st = np.where(mode == 2, -ch_lim, np.where(mode == 4, dis_lim, 0.0))
                else:  # second pass: the power its energy allows, held constant
                    s_st = -store_clip[loc]
                nst = (s_st > 0) | ~fixed_point[loc][:, None]
                G[:, m_st] = np.where(nst, s_st / Vst**2, 0.0)
                J[:, m_st] = np.where(nst, 2 * s_st / Vst, s_st / Vst)
            V_new, inj_line, loss_r, piv = self._solve_linear(rows, G, J, clamp, Vc, method)
            bad = ~(piv > 0) | ~np.isfinite(V_new).all(1)
            if bad.any():  # a load's Newton conductance made the matrix indefinite
                fixed_point[loc[bad]] = True
                b = np.flatnonzero(bad)
                G2, J2 = G[b], J[b]
                fp = ~limited[b] & (s_tr[b] < 0)
                G2[:, m_tr] = np.where(fp, 0.0, G2[:, m_tr])
                J2[:, m_tr] = np.where(fp, s_tr[b] / Vt[b], J2[:, m_tr])
                if m_st.any():
                    fs = s_st[b] < 0
                    G2[:, m_st] = np.where(fs, 0.0, G2[:, m_st])
                    J2[:, m_st] = np.where(fs, s_st[b] / Vst[b], J2[:, m_st])
                G[b], J[b] = G2, J2
                V2, i2, l2, _ = self._solve_linear(rows[b], G2, J2, clamp[b], Vc[b], method)
                V_new[b], inj_line[b], loss_r[b] = V2, i2, l2
            I_new = np.where(clamp, inj_line, J - G * V_new)
            # the active sets change only once the voltages have settled under the present
            # modes (or after SETTLE_ITER tries): switching on half-converged currents cycles
            dv = np.abs(V_new - V[loc]).max(1)
            apply = (dv < SETTLE_V) | (since[loc] >= SETTLE_ITER)
            a2 = apply[:, None]
            changed = np.zeros(n, bool)
            # a dead band of DIODE_BAND x E around V = E: at a step with no load every node
            # sits at E to round-off, and V < E alone would flip the diodes forever
            new_on = np.where(on, V_new[:, m_sub] <= E * (1 + DIODE_BAND),
                              V_new[:, m_sub] < E * (1 - DIODE_BAND))
            changed |= (new_on != on).any(1)
            sub_on[loc] = np.where(a2, new_on, on)
            if inv_on.size:
                ion = inv_on[loc]
                new_inv = np.where(ion, V_new[:, m_inv] >= inv_v * (1 - DIODE_BAND),
                                   V_new[:, m_inv] > inv_v * (1 + DIODE_BAND))
                changed |= (new_inv != ion).any(1)
                inv_on[loc] = np.where(a2, new_inv, ion)
            # priority: diodes first, then trains, then stores (one group per iteration)
            a2 = (apply & ~changed)[:, None]
            cur = curtail[loc]
            taken = I_new[:, m_tr] * vmax  # power a clamped train injects
            # a clamped train stays clamped while it injects at most its offer, plus what the
            # blocking diodes' leakage (G_OFF, a regularisation, < 1 W) absorbs at this solve:
            # where the line takes the offer but for a fraction of a watt, the leakage alone
            # would otherwise release the train, and the step then cycled between released
            # (nothing fixes the voltage) and clamped again
            leak = np.where(~on, np.maximum(G_OFF * (V_new[:, m_sub] - E) * V_new[:, m_sub], 0.0),
                            0.0).sum(1)
            new_curt = np.where(cur, taken <= offer * (1 + 1e-9) + leak[:, None],
                                (V_new[:, m_tr] > vmax) & (offer > 0))
            # one train per step and iteration changes: curtail first (the free train highest
            # above U_max1), else release (the curtailing train asked for most beyond its
            # offer); simultaneous swaps between neighbouring regenerating trains cycle
            up = new_curt & ~cur
            down = cur & ~new_curt
            score_up = np.where(up, V_new[:, m_tr] - vmax, -np.inf)
            score_dn = np.where(down, (taken - offer) / np.maximum(offer, 1.0), -np.inf)
            pick_up = np.argmax(score_up, axis=1)
            pick_dn = np.argmax(score_dn, axis=1)
            one = cur.copy()
            r_up = np.flatnonzero(up.any(1))
            r_dn = np.flatnonzero(~up.any(1) & down.any(1))
            one[r_up, pick_up[r_up]] = True
            one[r_dn, pick_dn[r_dn]] = False
            new_curt = one
            changed |= (new_curt != cur).any(1)
            curtail[loc] = np.where(a2, new_curt, cur)
            a2 = (apply & ~changed)[:, None]
            if m_st.any() and store_clip is None:
                mode = st_mode[loc]
                Vst = V_new[:, m_st]
                Ist = I_new[:, m_st]
                absorbed, supplied = -Ist * st_ch, Ist * st_dis
                cl, dl = ch_lim, dis_lim
                new = mode.copy()
                new[(mode == 0) & (Vst > st_ch)] = 1
                new[(mode == 0) & (Vst < st_dis)] = 3
                new[(mode == 1) & (absorbed < 0)] = 0
                new[(mode == 1) & (absorbed > cl * (1 + 1e-9) + 1.0)] = 2
                new[(mode == 2) & (Vst < st_ch)] = 1
                new[(mode == 3) & (supplied < 0)] = 0
                new[(mode == 3) & (supplied > dl * (1 + 1e-9) + 1.0)] = 4
                new[(mode == 4) & (Vst > st_dis)] = 3
                changed |= (new != mode).any(1)
                st_mode[loc] = np.where(a2, new, mode)
            since[loc] = np.where(apply & changed, 0, since[loc] + 1)
            # a step whose every voltage-setting device is off floats (only the diodes' leakage
            # fixes its voltage): switch the rectifiers on if the trains draw more than they
            # offer (with the losses and the stores' constant powers), else hold the largest
            # regenerating train at U_max1
            fixed = sub_on[loc].any(1) | curtail[loc].any(1)
            if inv_on.size:
                fixed |= inv_on[loc].any(1)
            if m_st.any() and store_clip is None:
                fixed |= np.isin(st_mode[loc], (1, 3)).any(1)
            floating = np.flatnonzero(~fixed)
            if floating.size:
                # surplus after the line losses of the last solve (a balance without them
                # would clamp a train where the rectifiers must conduct), the stores' constant
                # powers included (a store charging at its clipped power is a load: without
                # it a train was clamped, then released for injecting more than it offers)
                net_inj = (offer - demand)[floating].sum(1) - loss_r[floating]
                if m_st.any():
                    net_inj = net_inj + s_st[floating].sum(1)
                surplus = net_inj > 0
                fr = loc[floating]
                sub_on[fr[~surplus]] = True
                big = np.argmax(offer[floating[surplus]], axis=1)
                curtail[fr[surplus], big] = True
                changed[floating] = True
            # settled: below tol, or stagnating at round-off (a tol finer than the round-off of
            # the voltages, ~1e-5 V where every rectifier blocks, is never reached)
            stalled = steady & (dv < ROUNDOFF_V) & (dv >= 0.5 * last_dv[loc])
            V[loc], dev_I[loc], loss[loc], last_dv[loc] = V_new, I_new, loss_r, dv
            converged[loc] = (~changed) & ((dv < tol) | stalled)
        return dict(V=V, dev_power=V * dev_I, loss=loss, converged=converged, iterations=it,
                    curtail=curtail, last_dv=last_dv)

    def result(self, out, store_energy, track) -> LoadFlowResult:
        tr, kind, net = self.trains, self.kind, self.network
        V, P = out["V"], out["dev_power"]
        m_tr = kind == _TRAIN
        vt = np.where(tr.active, V[:, m_tr], np.nan)
        p_train = -P[:, m_tr]  # drawn positive
        store_W = -P[:, kind == _STORE]
        low = (tr.power_W > 0) & tr.active & (V[:, m_tr] < net.min_voltage)
        return LoadFlowResult(
            dt=tr.dt, network=net, trains=tr, train_voltage=vt, train_power_W=p_train,
            requested_W=np.asarray(tr.power_W, float), substation_W=P[:, kind == _SUB],
            substation_voltage=V[:, kind == _SUB], inverter_W=-P[:, kind == _INV],
            store_W=store_W, store_energy_J=store_energy, loss_W=out["loss"], low_voltage=low,
            converged=out["converged"], iterations=out["iterations"],
            curtailed=out["curtail"] & (tr.power_W < 0), track=track)
