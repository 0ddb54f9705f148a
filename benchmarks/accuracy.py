"""Accuracy of the optimal-driving DP against a converged independent NLP (issue 18, part 4).

Writes ``results/bench_accuracy.csv``: for every case (run, regeneration model, receptivity)
one row per solve:

* ``solver = "nlp"``: :func:`aalrt.driving.optimal_run_nlp` (CasADi + IPOPT) at the case's
  target running time, refined by doubling ``n_intervals`` until its net energy moves by
  less than 0.01 % of its traction supply energy (``--nlp-tol``), one row per refinement.
  The first level is solved from two starts, the NLP's own guess and the DP's profile (the
  finest DP grid's), the better kept, as ``tests/driving/test_driving.py`` does; each
  further level starts from the level before (its node speeds interpolated). ``converged``
  says whether the last change was below the tolerance; ``seconds`` is that level's solve
  time, ``cum_seconds`` the time of the whole refinement up to it.
* ``solver = "dp"``: :func:`aalrt.optimal_run` at each grid of the case (``ds_m``,
  ``dv_m_s``), with ``seconds`` its wall time.

Every solve's trajectory is re-costed by the independent fine integrator of
``tests/driving/_recost.py`` (0.1 m steps, the track where the train is; imported here by
path, it is a test oracle, not part of the package): ``own_net_MJ`` is what the solver
reports, ``recost_net_MJ`` what its path costs. The NLP's own energy and its re-costing
converge to the same limit at different rates (the re-costing of an interval, force
constant over it while the resistance varies with speed and the track with position,
charges the small traction/brake alternation inside coasting intervals; the NLP's own
costing evaluates the limits at mean speeds): the refinement stops when *both* move by less
than the tolerance (``move_pct``, ``recost_move_pct``), or when the NLP's time budget
(``--nlp-budget``) or ``--max-intervals`` is spent (``converged`` False). The reference is
the NLP's re-costed net energy at its finest level: the cost of a real trajectory (up to
``trac_over_effort_pct``, its largest traction-force excursion over the tractive effort
between nodes), so a positive error is a margin by which the DP is certainly above the
optimum. For the DP rows, in % of the NLP's traction supply energy (the issue's scale):
``err_pct`` = DP re-costed - NLP re-costed; ``err_vs_own_pct`` = DP re-costed - NLP own;
``err_own_pct`` = DP own - NLP own; ``within_0.1`` says whether |err_pct| <= 0.1. For
every row ``self_pct`` = (re-costed - own) / own traction supply energy x 100: how far a
solver's own accounting is from what its path costs.

Cases (``CASES``; the running time in brackets): Table A.1's level run Ayat-2 -> Ayat-1
(85 s), the 2.767 degree climb Meskel square-1 -> Legehar (95 s) and the descent back
(70 s), the 2.4 km climb-level-descent profile of ``tests/driving/test_driving_recost.py``
(162 s; the AALRT vehicle), Market -> Ridge of ``data/lines/example_ttobench.json`` (80 s),
and, where ``../shared/ttobench`` exists, the 48.5 km run
``tracks/00_var_gradient_minusplus_6.json`` with ``trains/CH_Stadler_KISS_SBB.json`` at 1.1 x
its flat-out time (``benchmarks/driving.py::_intercity``; the train file gives the
``"constant"`` model, ``"physical"`` is the same train with ``dataclasses.replace``). Each
under the ``"constant"`` and ``"physical"`` models at receptivity 1 and 0.

Usage: ``.venv/bin/python benchmarks/accuracy.py [--quick] [--cases level,climb,...]
[--models physical,constant] [--receptivities 1,0] [--max-intervals N] [--nlp-budget S]
[--out NAME] [--grids DS,DV;DS,DV...] [--dp-only]`` (``--quick``: the two coarsest DP grids
only; ``--dp-only``: the DP rows alone, without the NLP or the errors against it;
``--out``: another file name in ``results/``, e.g. for a partial run; ``--grids``: these DP
grids instead of each case's own, e.g. ``"0.5,0.025;0.25,0.0125"`` for a finer one). The
CSV is rewritten after every case, so an interrupted run keeps what it measured. Times are
wall-clock on a shared machine (``load``: the 1-minute load average when the case started).
"""

from __future__ import annotations

import argparse
import dataclasses
import importlib.util
import math
import os
import sys
import time
import warnings
from pathlib import Path

import pandas as pd

ROOT = Path(__file__).resolve().parent.parent
RESULTS = ROOT / "results"
TTO = ROOT.parent / "shared" / "ttobench"
AALRT_GRIDS = [(4.0, 0.2), (2.0, 0.1), (1.0, 0.05), (0.5, 0.025)]
INTERCITY_GRIDS = [(40.0, 0.5), (20.0, 0.25), (10.0, 0.125)]
SMOOTHING_W = 100.0


def _load(name, path):
    spec = importlib.util.spec_from_file_location(name, path)
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod  # dataclasses need the module registered
    spec.loader.exec_module(mod)
    return mod


def _oracle():
    return _load("_aalrt_recost_oracle", ROOT / "tests" / "driving" / "_recost.py")


def _aalrt_case(a, b, T):
    def make(model):
        import aalrt

        return aalrt.Vehicle.aalrt(regen_model=model), aalrt.Line.aalrt().segment(a, b), T
    return make


def _cld(model):
    import aalrt

    sys.path.insert(0, str(ROOT / "tests" / "driving"))
    try:
        trc = _load("_aalrt_test_driving_recost", ROOT / "tests" / "driving"
                    / "test_driving_recost.py")
    finally:
        sys.path.pop(0)
    seg = trc.climb_level_descent_segment()
    assert trc.vehicle_for("climb-level-descent", model) == aalrt.Vehicle.aalrt(
        regen_model=model)
    return aalrt.Vehicle.aalrt(regen_model=model), seg, trc.TIMES["climb-level-descent"]


def _market_ridge(model):
    import aalrt
    from aalrt.io.vehicle import data_dir

    line = aalrt.Line.from_file(data_dir() / "lines" / "example_ttobench.json")
    return aalrt.Vehicle.aalrt(regen_model=model), line.segment("Market", "Ridge"), 80.0


def _intercity(model):
    import aalrt
    from aalrt.driving import flat_out

    veh = aalrt.Vehicle.from_file(TTO / "trains" / "CH_Stadler_KISS_SBB.json")
    veh = dataclasses.replace(veh, regen_model=model)
    seg = aalrt.Line.from_file(TTO / "tracks" / "00_var_gradient_minusplus_6.json").runs()[0]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        T = 1.1 * flat_out(veh, seg, ds=1.0).time_s
    return veh, seg, T


# name: (builder(model) -> (vehicle, segment, running time), DP grids, first NLP level)
CASES = {
    "level": (_aalrt_case("Ayat-2", "Ayat-1", 85.0), AALRT_GRIDS, 200),
    "climb": (_aalrt_case("Meskel square-1", "Legehar", 95.0), AALRT_GRIDS, 200),
    "descent": (_aalrt_case("Legehar", "Meskel square-1", 70.0), AALRT_GRIDS, 200),
    "climb-level-descent": (_cld, AALRT_GRIDS, 400),
    "market-ridge": (_market_ridge, AALRT_GRIDS, 200),
    "intercity": (_intercity, INTERCITY_GRIDS, 800),
}


def _nlp_converge(veh, seg, T, r, dp, n0, tol, max_n, oracle, budget):
    """Doubling refinement; returns the rows of every level."""
    from aalrt.driving import optimal_run_nlp

    rows, prev, prev_rc, n, cum = [], None, None, n0, 0.0
    while n <= max_n and cum < budget:
        starts = (None, dp) if prev is None else (prev,)
        best, secs = None, 0.0
        for init in starts:
            t0 = time.perf_counter()
            try:
                x = optimal_run_nlp(veh, seg, T, receptivity=r, n_intervals=n,
                                    smoothing_W=SMOOTHING_W, initial=init)
            except RuntimeError:
                secs += time.perf_counter() - t0
                continue
            secs += time.perf_counter() - t0
            if x["status"] == "Solve_Succeeded" and (
                    best is None or x["net_energy_J"] < best["net_energy_J"]):
                best = x
        cum += secs
        if best is None:
            rows.append(dict(solver="nlp", n_intervals=n, seconds=secs, cum_seconds=cum,
                             note="IPOPT failed from every start"))
            break
        rc = oracle.recost(veh, seg, best, r)
        move = (None if prev is None else
                100 * (best["net_energy_J"] - prev["net_energy_J"])
                / best["traction_energy_J"])
        rc_move = (None if prev is None else
                   100 * (rc.net_J - prev_rc) / best["traction_energy_J"])
        rows.append(dict(
            solver="nlp", n_intervals=best["n_intervals"], seconds=secs, cum_seconds=cum,
            own_net_MJ=best["net_energy_J"] / 1e6, recost_net_MJ=rc.net_J / 1e6,
            traction_MJ=best["traction_energy_J"] / 1e6,
            recost_traction_MJ=rc.traction_supply_J / 1e6,
            self_pct=100 * (rc.net_J - best["net_energy_J"]) / best["traction_energy_J"],
            move_pct=move, recost_move_pct=rc_move, time_s=best["time_s"],
            trac_over_effort_pct=100 * rc.limits["traction_over_effort"],
            converged=move is not None and max(abs(move), abs(rc_move)) < tol))
        prev, prev_rc = best, rc.net_J
        if rows[-1]["converged"]:
            break
        n *= 2
    return rows


def run_case(name, model, r, quick, tol, max_n, oracle, budget, grids_override=None,
             dp_only=False):
    from aalrt.driving import optimal_run

    build, grids, n0 = CASES[name]
    veh, seg, T = build(model)
    grids = grids_override or (grids[:2] if quick else grids)
    dps = []
    for ds, dv in grids:
        t0 = time.perf_counter()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            res = optimal_run(veh, seg, running_time_s=T, receptivity=r, ds=ds, dv=dv)
        secs = time.perf_counter() - t0
        rc = oracle.recost(veh, seg, res, r)
        dps.append((res, dict(
            solver="dp", ds_m=ds, dv_m_s=dv, seconds=secs,
            own_net_MJ=res.net_energy_J / 1e6, recost_net_MJ=rc.net_J / 1e6,
            traction_MJ=res.traction_energy_J / 1e6,
            recost_traction_MJ=rc.traction_supply_J / 1e6,
            self_pct=100 * (rc.net_J - res.net_energy_J) / res.traction_energy_J,
            time_s=res.time_s, trac_over_effort_pct=100 * rc.limits["traction_over_effort"])))
        print(f"  dp {ds:g} m / {dv:g} m/s: {res.net_energy_J / 1e6:.5f} MJ "
              f"(re-costed {rc.net_J / 1e6:.5f}) in {secs:.2f} s", flush=True)
    nlp = [] if dp_only else _nlp_converge(veh, seg, T, r, dps[-1][0], n0, tol, max_n, oracle,
                                           budget)
    for row in nlp:
        print(f"  nlp {row['n_intervals']}: {row.get('own_net_MJ', math.nan):.5f} MJ "
              f"(re-costed {row.get('recost_net_MJ', math.nan):.5f}) in "
              f"{row['seconds']:.2f} s", flush=True)
    solved = [row for row in nlp if "own_net_MJ" in row]
    ref = solved[-1] if solved else None  # the finest level IPOPT solved
    rows = []
    for _, row in dps:
        if ref is not None:
            scale = ref["traction_MJ"]
            row["err_pct"] = 100 * (row["recost_net_MJ"] - ref["recost_net_MJ"]) / scale
            row["err_vs_own_pct"] = 100 * (row["recost_net_MJ"] - ref["own_net_MJ"]) / scale
            row["err_own_pct"] = 100 * (row["own_net_MJ"] - ref["own_net_MJ"]) / scale
            row["within_0.1"] = abs(row["err_pct"]) <= 0.1
        rows.append(row)
    rows += nlp
    base = dict(case=name, run=seg.label, model=model, receptivity=r, target_s=T,
                load=os.getloadavg()[0])
    return [{**base, **row} for row in rows]


def main(cases, models, receptivities, quick=False, tol=0.01, max_n=12800, budget=600.0,
         out="bench_accuracy.csv", grids=None, dp_only=False):
    RESULTS.mkdir(exist_ok=True)
    oracle = _oracle()
    rows = []
    for name in cases:
        if name == "intercity" and not (TTO / "tracks"
                                        / "00_var_gradient_minusplus_6.json").exists():
            rows.append(dict(case=name, note=f"skipped: {TTO} not found"))
            continue
        for model in models:
            for r in receptivities:
                print(f"{name} {model} r={r:g}", flush=True)
                rows += run_case(name, model, r, quick, tol, max_n, oracle, budget, grids,
                                 dp_only)
                pd.DataFrame(rows).to_csv(RESULTS / out, index=False)
    df = pd.DataFrame(rows)
    df.to_csv(RESULTS / out, index=False)
    cols = [c for c in ("case", "model", "receptivity", "solver", "ds_m", "dv_m_s",
                        "n_intervals", "own_net_MJ", "recost_net_MJ", "err_pct",
                        "err_vs_own_pct", "self_pct", "seconds", "converged") if c in df]
    with pd.option_context("display.width", 250, "display.max_rows", 1000):
        print(df[cols].to_string(index=False, float_format=lambda x: f"{x:.5g}"))
    return df


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--cases", default=",".join(CASES))
    ap.add_argument("--models", default="constant,physical")
    ap.add_argument("--receptivities", default="1,0")
    ap.add_argument("--nlp-tol", type=float, default=0.01, help="[%% of traction energy]")
    ap.add_argument("--max-intervals", type=int, default=12800)
    ap.add_argument("--nlp-budget", type=float, default=600.0,
                    help="no further doubling once the NLP took this long [s]")
    ap.add_argument("--out", default="bench_accuracy.csv", help="file name in results/")
    ap.add_argument("--dp-only", action="store_true",
                    help="the DP rows alone, no NLP (to compare the DP of two versions)")
    ap.add_argument("--grids", default=None,
                    help="DP grids 'ds,dv;ds,dv;...' [m, m/s] instead of each case's own")
    a = ap.parse_args()
    try:
        grids = ([tuple(float(x) for x in g.split(",")) for g in a.grids.split(";")]
                 if a.grids else None)
        if grids and any(len(g) != 2 or not (g[0] > 0 and g[1] > 0) for g in grids):
            raise ValueError
    except ValueError:
        raise SystemExit(f"--grids: {a.grids!r} is not 'ds,dv;ds,dv;...' with ds, dv > 0 "
                         f"[m, m/s]") from None
    bad = [c for c in a.cases.split(",") if c not in CASES]
    if bad:
        raise SystemExit(f"--cases: unknown {bad}; allowed: {', '.join(CASES)}")
    main(a.cases.split(","), a.models.split(","),
         [float(x) for x in a.receptivities.split(",")], a.quick, a.nlp_tol, a.max_intervals,
         a.nlp_budget, a.out, grids, a.dp_only)
