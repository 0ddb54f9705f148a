"""How sure are the conclusions? Tornado chart and Monte Carlo over uncertain inputs.

The outcome of one parameter set is evaluated on the thesis's six runs driven as whole
standstill-to-standstill runs (:func:`aalrt.driving.run.simulate_run`, force-balance ledger): the
total net supply energy with optimal braking (DP, 101 levels) and with the jerk-feasible
constant-rate baseline (``"cbr-ramp"`` at the deceleration limit,
:func:`aalrt.braking.solvers.solve_cbr`), and the saving of the optimum in %. Whole runs, not the
braking alone, because under a constant-efficiency model an optimiser given a descent's whole
spacing regenerates its potential energy, which CBR's baseline recovers too -- with the holding
brake while it cruises down -- and a braking-only comparison would credit that to the optimum.

Uncertain inputs and their ranges (``RANGES``), all under the package's default physical
blending model unless the row says otherwise: the Davis coefficients +/-20 % (the thesis's own
estimate of their uncertainty, section 3.3), the passenger load from tare to overload
(Table 3.1), the deceleration limit 0.8-1.2 m/s^2 and the jerk limit 1-3 m/s^3 (around the
thesis's 1 and 2); the physical model's assumed parameters (chain efficiency 0.80-0.90,
no-load loss 5-20 kW, full electric force down to 5-12 km/h); and the Wang-Rakha parameter
0.5-0.8 m/s^2 (calibrated on US transit data, not on the AALRT), which only acts under the
thesis's and Wang-Rakha's models and so is varied under the thesis's (``regen_alpha@thesis``).

The model form itself is a factor too (``MODEL_FORMS``): :func:`model_forms` evaluates the
nominal parameters under each regeneration model of :mod:`aalrt.physics.blending`.
"""

from __future__ import annotations

import dataclasses
import multiprocessing
from concurrent.futures import Executor, ProcessPoolExecutor

import numpy as np
import pandas as pd

from ..driving.run import simulate_run
from ..io.line import Line
from ..io.vehicle import Vehicle

RANGES = {  # name: (low, nominal, high)
    "davis_scale": (0.8, 1.0, 1.2),
    "passenger_load_kg": (0.0, 15240.0, 19020.0),
    "decel_limit": (0.8, 1.0, 1.2),
    "jerk_limit": (1.0, 2.0, 3.0),
    "regen_chain_efficiency": (0.80, 0.85, 0.90),
    "regen_noload_loss_W": (5e3, 10e3, 20e3),
    "fade_full_above_kmh": (5.0, 8.0, 12.0),
    "regen_alpha@thesis": (0.5, 0.65, 0.8),
}
MODEL_FORMS = ("physical", "constant", "wang_rakha", "thesis")
"""The regeneration models compared by :func:`model_forms` (:mod:`aalrt.physics.blending`)."""
THESIS_RUNS = [("Ayat-2", "Ayat-1"), ("Ayat-1", "Ayat-2"), ("Mazoria", "Chemical Co."),
               ("Chemical Co.", "Mazoria"), ("Meskel square-1", "Legehar"),
               ("Legehar", "Meskel square-1")]


def evaluate(params: dict | None = None, runs=THESIS_RUNS, levels: int = 101,
             regen_model: str = "physical") -> dict:
    """Outcome of one parameter set (names of :data:`RANGES`; missing ones nominal).

    ``regen_alpha@thesis`` is the Wang-Rakha alpha evaluated under the thesis's model: a set
    that differs from nominal in it is evaluated with ``regen_model="thesis"``.

    Returns
    -------
    dict
        The parameters, ``regen_model``, ``optimal_MJ`` and ``cbr_MJ`` (net supply energy of
        the six runs with optimal braking and with the jerk-feasible baseline ``"cbr-ramp"``),
        ``saving_MJ`` and ``saving_pct`` (of the baseline's net energy).
    """
    params = dict(params or {})
    unknown = set(params) - set(RANGES)
    if unknown:
        raise ValueError(f"unknown parameter(s) {sorted(unknown)}; allowed: {sorted(RANGES)}")
    if regen_model not in MODEL_FORMS:
        raise ValueError(f"regen_model must be one of {list(MODEL_FORMS)}, got {regen_model!r}")
    p = {k: v[1] for k, v in RANGES.items()} | params
    if "regen_alpha@thesis" in params and params["regen_alpha@thesis"] != RANGES[
            "regen_alpha@thesis"][1]:
        regen_model = "thesis"
    base = Vehicle.aalrt()
    veh = dataclasses.replace(
        base, davis_scale=p["davis_scale"], regen_alpha=p["regen_alpha@thesis"],
        passenger_load_kg=p["passenger_load_kg"], decel_limit=p["decel_limit"],
        jerk_limit=p["jerk_limit"], regen_chain_efficiency=p["regen_chain_efficiency"],
        regen_noload_loss_W=p["regen_noload_loss_W"], regen_model=regen_model,
        regen_fade_speeds=(p["fade_full_above_kmh"] / 3.6, base.regen_fade_speeds[1]))
    line = Line.aalrt()
    opt = cbr = 0.0
    for a, b in runs:
        seg = line.segment(a, b)
        opt += simulate_run(veh, seg, "dp", levels=levels).net_energy_J
        cbr += simulate_run(veh, seg, "cbr-ramp").net_energy_J
    return dict(p, regen_model=regen_model, optimal_MJ=opt / 1e6, cbr_MJ=cbr / 1e6,
                saving_MJ=(cbr - opt) / 1e6, saving_pct=100 * (1 - opt / cbr))


def model_forms(models=MODEL_FORMS, **kwargs) -> pd.DataFrame:
    """The nominal parameters under each regeneration model: the model form as a factor.

    Returns
    -------
    pandas.DataFrame
        One row per model: ``optimal_MJ``, ``cbr_MJ``, ``saving_MJ``, ``saving_pct``.
    """
    rows = [evaluate(regen_model=m, **kwargs) for m in models]
    return pd.DataFrame(rows)[["regen_model", "optimal_MJ", "cbr_MJ", "saving_MJ", "saving_pct"]]


def tornado(ranges: dict | None = None, **kwargs) -> pd.DataFrame:
    """One-at-a-time sensitivity: each parameter at its low and high value.

    Returns
    -------
    pandas.DataFrame
        One row per parameter: low/high values, the outcomes there and the model they were
        evaluated under (``regen_model``), with that model's nominal outcome for reference,
        sorted by the swing of the saving (smallest first, as a tornado chart is drawn
        bottom-up).
    """
    ranges = ranges or RANGES
    nominals = {}
    rows = []
    for name, (lo, _, hi) in ranges.items():
        e_lo, e_hi = evaluate({name: lo}, **kwargs), evaluate({name: hi}, **kwargs)
        model = e_lo["regen_model"]  # the row's own model: its nominal is the reference
        if model not in nominals:
            nominals[model] = evaluate(regen_model=model, **kwargs)
        nominal = nominals[model]
        rows.append(dict(parameter=name, low=lo, high=hi, regen_model=model,
                         optimal_low_MJ=e_lo["optimal_MJ"], optimal_high_MJ=e_hi["optimal_MJ"],
                         saving_low_pct=e_lo["saving_pct"], saving_high_pct=e_hi["saving_pct"],
                         nominal_optimal_MJ=nominal["optimal_MJ"],
                         nominal_saving_pct=nominal["saving_pct"]))
    df = pd.DataFrame(rows)
    df["swing_pct"] = (df.saving_high_pct - df.saving_low_pct).abs()
    return df.sort_values("swing_pct").reset_index(drop=True)


def sample(n: int, rng: np.random.Generator, ranges: dict | None = None) -> list[dict]:
    """``n`` parameter sets drawn uniformly within the ranges (the physical model's by default:
    every range of :data:`RANGES` but ``regen_alpha@thesis``)."""
    ranges = ranges or {k: v for k, v in RANGES.items() if k != "regen_alpha@thesis"}
    return [{k: float(rng.uniform(lo, hi)) for k, (lo, _, hi) in ranges.items()}
            for _ in range(n)]


def monte_carlo(n: int = 100, seed: int = 0, executor: Executor | None = None,
                ranges: dict | None = None) -> pd.DataFrame:
    """Uniform Monte Carlo over the uncertain inputs, run through ``executor``.

    The executor is any :class:`concurrent.futures.Executor`, as in :mod:`aalrt.workbook.batch`:
    a process pool sized to the machine by default, or e.g. a dask client's executor.

    Returns
    -------
    pandas.DataFrame
        One row per sample: the parameters and the outcomes of :func:`evaluate`.
    """
    samples = sample(n, np.random.default_rng(seed), ranges)
    own = executor is None
    # spawned workers (not forked): safe inside a Jupyter kernel (see driving.line_comparison)
    executor = executor or ProcessPoolExecutor(mp_context=multiprocessing.get_context("spawn"))
    try:
        rows = list(executor.map(evaluate, samples))
    finally:
        if own:
            executor.shutdown()
    return pd.DataFrame(rows)
