"""Speed and memory of the optimal-driving DP (aalrt.driving) against issue 18's targets.

Writes results/bench_driving.csv, one row per measurement, each with the issue's target
beside it (``target_s``, ``target_GB``) and whether it was met:

* ``aalrt_run_0.1pct``: ``optimal_run`` on Ayat-2 -> Ayat-1 (Table A.1, level, 85 s,
  receptivity 1) under the constant regeneration model at 2 m / 0.1 m/s, the coarsest grid
  ``benchmarks/accuracy.py`` finds within 0.1 % of the converged NLP there (+0.08 %; +0.06 %
  at receptivity 0). Target: <= 0.1 s at a grid within 0.1 % of the converged optimum (the
  median of three solves).
* ``aalrt_run``: the same run under physical regeneration (the default) at the default grid
  1 m / 0.05 m/s, and at 0.5 m / 0.025 m/s for the grid's convergence (``conv_pct``: net
  energy change 1 m -> 0.5 m, % of the 1 m value); no target (no converged NLP under
  physical blending to say which grid is within 0.1 %).
* ``one_pass``: one DP pass (one multiplier) of the same run and grid, the graph built.
* ``market_ridge``: Market -> Ridge of ``data/lines/example_ttobench.json`` (930 m, a
  profile with a curve, a tunnel and a limit), 80 s, 1 m / 0.05 m/s. Target: <= 1 s.
* ``intercity``: ``../shared/ttobench/tracks/00_var_gradient_minusplus_6.json`` (48.5 km)
  with ``CH_Stadler_KISS_SBB``, 1.1 x its flat-out time, at the grid ``--intercity-grid``
  (the 1 m grid would need about 38 M nodes). Target: <= 2 s and <= 2 GB (within 0.1 % of
  the converged NLP: not measured here, see ``benchmarks/accuracy.py``).
* ``stgallen``: every section of ``CH_StGallen_Wil_Journey_01`` on its track and train at
  its maximum running time, at the grid ``--intercity-grid``. Target: <= 10 s in all.
* ``graph_s``, ``coarse_graph_s``, ``search_s``, ``result_s`` (the AALRT runs at 1 m and
  coarser, Market -> Ridge): where a solve's time goes, its steps timed one by one after
  the timed solves (``_stages``; ``stages_net_MJ`` its energy, equal to ``net_MJ``).
* ``casadi`` (``--nlp``): CasADi + IPOPT (``optimal_run_nlp``, 400 intervals, the better of
  two starts) on the level run at the DP's running time, beside the DP.

The TTOBench cases are skipped, with a note in the row, when ``../shared/ttobench`` is
missing. Every case runs in its own process (``peak_rss_MB``: that process's peak resident
memory, the interpreter and libraries included); a case that exceeds ``--limit`` seconds is
stopped and recorded as such. Times are wall-clock on a shared machine; ``load`` is the
1-minute load average when the case started; ``--repeat N`` runs every case N times (each
in a fresh process) and keeps the fastest, ``runs`` says how many.

``kernel``: ``numpy`` (the pure-numpy DP, ``AALRT_NUMBA=0``) or ``numba`` (the compiled
inner loops of :mod:`aalrt.driving.kernel`, where numba is installed); ``--kernel both`` (the
default where numba is installed) measures every case under each. Each process first runs a
small untimed solve (a 4 m / 0.2 m/s grid of the level run), so that the times exclude
numba's loading of its compiled kernels (about 1-1.5 s once per process: ``warm_s``, the
untimed solve's own time, shows it).

Usage: ``.venv/bin/python benchmarks/driving.py [--quick] [--nlp] [--limit S]
[--intercity-grid DS,DV] [--kernel numpy|numba|both] [--repeat N]`` (``--quick``: no 0.5 m
solve, no whole-line case).
"""

from __future__ import annotations

import argparse
import math
import multiprocessing as mp
import os
import resource
import time
import warnings
from pathlib import Path

import pandas as pd

ROOT = Path(__file__).resolve().parent.parent
RESULTS = ROOT / "results"
TTO = ROOT.parent / "shared" / "ttobench"


def _rss_mb():
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def _stages(veh, seg, T, ds, dv, repeat=3):
    """Where one ``optimal_run``'s time goes: its steps, as ``optimal_run`` takes them (with
    its defaults), each timed (the median of ``repeat``): ``graph_s`` the grid's graph and
    cost tables, ``coarse_graph_s`` the coarse guess's, ``search_s`` the running-time search
    (its coarse and fine passes), ``result_s`` the path costed along the track and re-costed every
    0.1 m. [s]"""
    import inspect

    import numpy as np

    from aalrt.driving import search as S
    from aalrt.driving.graph import _graph

    o = {k: p.default for k, p in inspect.signature(S.optimal_run).parameters.items()}
    runs = []
    for _ in range(repeat):
        t = [time.perf_counter()]
        r = S._check_inputs(veh, seg, 1.0, ds, dv, T, None)
        g = _graph(veh, seg, r, ds, dv, o["max_span"], None, 0.0, 0.0)
        t.append(time.perf_counter())
        guess = S._CoarseGuess.make(g, o["max_span"], o["lam_guess"])
        t.append(time.perf_counter())
        path, info = S._meet_true(S._TimeSearch(g, o["lam_guess"], guess, band=o["band"]), T,
                                  o["time_tol_s"], o["gap_tol"], o["max_passes"])
        t.append(time.perf_counter())
        res = S._result(g, path, "optimal", r, dict(info))
        res.recost()
        t.append(time.perf_counter())
        runs.append(np.diff(t))
    med = np.median(runs, axis=0)
    return dict(graph_s=med[0], coarse_graph_s=med[1], search_s=med[2], result_s=med[3],
                stages_net_MJ=res.net_energy_J / 1e6)


def _aalrt_run(ds, dv, model=None):
    import aalrt
    from aalrt.driving import optimal_run

    veh = aalrt.Vehicle.aalrt() if model is None else aalrt.Vehicle.aalrt(regen_model=model)
    seg = aalrt.Line.aalrt().segment("Ayat-2", "Ayat-1")
    optimal_run(veh, seg, running_time_s=85.0, ds=4.0, dv=0.2)  # warm the imports
    times = []
    for _ in range(3 if ds >= 1.0 else 1):
        t0 = time.perf_counter()
        r = optimal_run(veh, seg, running_time_s=85.0, ds=ds, dv=dv)
        times.append(time.perf_counter() - t0)
    s = r.summary()
    return dict(seconds=sorted(times)[len(times) // 2], net_MJ=r.net_energy_J / 1e6,
                time_s=r.time_s, passes=r.options["passes"],
                recost_diff_pct=s["recost_diff_pct"],
                **(_stages(veh, seg, 85.0, ds, dv) if ds >= 1.0 else {}))


def _one_pass():
    import aalrt
    from aalrt.driving.graph import _graph

    veh, seg = aalrt.Vehicle.aalrt(), aalrt.Line.aalrt().segment("Ayat-2", "Ayat-1")
    t0 = time.perf_counter()
    g = _graph(veh, seg, 1.0, 1.0, 0.05, 48, None)
    t_graph = time.perf_counter() - t0
    t0 = time.perf_counter()
    g.solve(3e5)
    return dict(seconds=time.perf_counter() - t0, graph_s=t_graph,
                note=f"N={g.N} stages, J={g.J} speeds, E={g.E} edges per speed")


def _market_ridge():
    import aalrt
    from aalrt.driving import optimal_run
    from aalrt.io.vehicle import data_dir

    line = aalrt.Line.from_file(data_dir() / "lines" / "example_ttobench.json")
    seg, veh = line.segment("Market", "Ridge"), aalrt.Vehicle.aalrt()
    t0 = time.perf_counter()
    r = optimal_run(veh, seg, running_time_s=80.0)
    s = r.summary()
    out = dict(seconds=time.perf_counter() - t0, net_MJ=r.net_energy_J / 1e6, time_s=r.time_s,
               passes=r.options["passes"], recost_diff_pct=s["recost_diff_pct"],
               note=f"merged_sections={s['merged_sections']}")
    return dict(out, **_stages(veh, seg, 80.0, 1.0, 0.05))


def _tto_segment(track_file, a, b, name):
    import math

    from aalrt.io import read_track
    from aalrt.io.line import Profile, Segment

    prof = Profile.from_track(read_track(track_file), a, b)
    low = prof.min_speed_limit()
    return Segment(name, "end", float(b - a), prof.mean_gradient_deg(), 0, "forward",
                   None if math.isinf(low) else low, prof)


def _intercity(ds, dv):
    import aalrt
    from aalrt.driving import flat_out, optimal_run

    veh = aalrt.Vehicle.from_file(TTO / "trains" / "CH_Stadler_KISS_SBB.json")
    seg = aalrt.Line.from_file(TTO / "tracks" / "00_var_gradient_minusplus_6.json").runs()[0]
    T = 1.1 * flat_out(veh, seg, ds=1.0).time_s
    t0 = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        r = optimal_run(veh, seg, running_time_s=T, ds=ds, dv=dv)
    s = r.summary()
    return dict(seconds=time.perf_counter() - t0, net_MJ=r.net_energy_J / 1e6, time_s=r.time_s,
                passes=r.options["passes"], recost_diff_pct=s["recost_diff_pct"],
                note=f"{seg.length_m / 1e3:.1f} km, target {T:.1f} s (1.1 x flat-out), "
                     f"merged_sections={s['merged_sections']}")


def _stgallen(ds, dv):
    import aalrt
    from aalrt.driving import optimal_run
    from aalrt.io import read_journey

    veh = aalrt.Vehicle.from_file(TTO / "trains" / "CH_Stadler_KISS_SBB.json")
    j = read_journey(TTO / "journeys" / "CH_StGallen_Wil_Journey_01.json",
                     tracks_dir=TTO / "tracks")
    t0 = time.perf_counter()
    nets, notes = [], []
    for k, row in j.sections().reset_index(drop=True).iterrows():
        seg = _tto_segment(TTO / "tracks" / "CH_StGallen_Wil.json", row.from_m, row.to_m,
                           f"section {k + 1}")
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            r = optimal_run(veh, seg, running_time_s=float(row.running_time_max_s), ds=ds,
                            dv=dv)
        nets.append(r.net_energy_J / 1e6)
        notes.append(f"{seg.length_m / 1e3:.1f} km in {r.time_s:.1f} s "
                     f"(max {row.running_time_max_s:g} s)")
    return dict(seconds=time.perf_counter() - t0, net_MJ=sum(nets), note="; ".join(notes))


def _nlp():
    import aalrt
    from aalrt.driving import optimal_run, optimal_run_nlp

    veh = aalrt.Vehicle.aalrt(regen_model="constant")
    seg = aalrt.Line.aalrt().segment("Ayat-2", "Ayat-1")
    t0 = time.perf_counter()
    d = optimal_run(veh, seg, running_time_s=85.0)
    t_dp = time.perf_counter() - t0
    best, t0 = None, time.perf_counter()
    for init in (None, d):
        try:
            n = optimal_run_nlp(veh, seg, d.time_s, n_intervals=400, smoothing_W=100.0,
                                initial=init)
        except RuntimeError:
            continue
        if best is None or n["net_energy_J"] < best["net_energy_J"]:
            best = n
    return dict(seconds=time.perf_counter() - t0, dp_seconds=t_dp,
                net_MJ=best["net_energy_J"] / 1e6 if best else None,
                dp_net_MJ=d.net_energy_J / 1e6,
                note="constant regeneration model, 400 intervals, 2 starts")


def _warm():
    """An untimed small solve: imports, and numba's compiled kernels loaded. [s]"""
    import aalrt
    from aalrt.driving import optimal_run

    t0 = time.perf_counter()
    veh, seg = aalrt.Vehicle.aalrt(), aalrt.Line.aalrt().segment("Ayat-2", "Ayat-1")
    optimal_run(veh, seg, running_time_s=85.0, ds=4.0, dv=0.2)
    return time.perf_counter() - t0


def _child(fn, args, q, kernel):
    os.environ["AALRT_NUMBA"] = "1" if kernel == "numba" else "0"
    try:
        warm = _warm()
        out = fn(*args)
        out["warm_s"] = warm
    except Exception as exc:  # recorded, not raised: the other cases still run
        out = dict(note=f"failed: {type(exc).__name__}: {exc}")
    out["peak_rss_MB"] = _rss_mb()
    q.put(out)


def _run(fn, args, limit, kernel, repeat=1):
    best = None
    for _ in range(repeat):
        out = _run_once(fn, args, limit, kernel)
        if best is None or ("seconds" in out and out["seconds"] < best.get("seconds", math.inf)):
            best = out
    best["runs"] = repeat
    return best


def _run_once(fn, args, limit, kernel):
    ctx = mp.get_context("spawn")
    q = ctx.Queue()
    p = ctx.Process(target=_child, args=(fn, args, q, kernel))
    load = os.getloadavg()[0]
    p.start()
    try:
        out = q.get(timeout=limit)
    except Exception:
        out = dict(note=f"stopped after {limit:g} s")
    p.join(5)
    if p.is_alive():
        p.kill()
        p.join()
    out["load"] = load
    return out


def main(quick=False, nlp=False, limit=600.0, grid=(20.0, 0.25), kernel=None, repeat=1):
    from aalrt.driving import kernel as _dp_kernel

    RESULTS.mkdir(exist_ok=True)
    rows = []
    if kernel is None:
        kernel = "both" if _dp_kernel.AVAILABLE else "numpy"
    if kernel != "numpy" and not _dp_kernel.AVAILABLE:
        raise SystemExit(f"--kernel {kernel}: numba is not installed (pip install "
                         f"aalrt[fast]); allowed without it: numpy")
    kernels = ["numpy", "numba"] if kernel == "both" else [kernel]

    def add(case, run, grid_name, fn, args, target_s=None, target_gb=None):
        for kern in kernels:
            out = _run(fn, args, limit, kern, repeat)
            row = dict(case=case, run=run, grid=grid_name, kernel=kern, target_s=target_s,
                       target_GB=target_gb)
            row.update(out)
            if "seconds" in out and target_s is not None:
                row["met"] = bool(out["seconds"] <= target_s and (
                    target_gb is None or out["peak_rss_MB"] / 1024 <= target_gb))
            rows.append(row)
            print({k: v for k, v in row.items() if v is not None}, flush=True)

    # issue 18's target: at a grid within 0.1 % of the converged NLP -- 2 m / 0.1 m/s under the
    # constant model (benchmarks/accuracy.py, level case: +0.08 % at receptivity 1, +0.06 % at
    # 0); under physical blending there is no converged NLP to say which grid is
    add("aalrt_run_0.1pct", "Ayat-2 -> Ayat-1, 85 s, constant model", "2 m / 0.1 m/s",
        _aalrt_run, (2.0, 0.1, "constant"), 0.1)
    add("aalrt_run", "Ayat-2 -> Ayat-1, 85 s", "1 m / 0.05 m/s", _aalrt_run, (1.0, 0.05))
    if not quick:
        add("aalrt_run", "Ayat-2 -> Ayat-1, 85 s", "0.5 m / 0.025 m/s", _aalrt_run,
            (0.5, 0.025))
        n = len(kernels)
        for a, b in zip(rows[-2 * n:-n], rows[-n:], strict=True):
            if "net_MJ" in a and "net_MJ" in b:
                a["conv_pct"] = 100 * (b["net_MJ"] - a["net_MJ"]) / a["net_MJ"]
    add("one_pass", "Ayat-2 -> Ayat-1", "1 m / 0.05 m/s", _one_pass, ())
    add("market_ridge", "Market -> Ridge, 80 s", "1 m / 0.05 m/s", _market_ridge, (), 1.0)
    gname = f"{grid[0]:g} m / {grid[1]:g} m/s"
    if (TTO / "tracks" / "00_var_gradient_minusplus_6.json").exists():
        add("intercity", "00_var_gradient_minusplus_6, KISS", gname, _intercity, grid, 2.0, 2.0)
    else:
        rows.append(dict(case="intercity", target_s=2.0, target_GB=2.0,
                         note=f"skipped: {TTO} not found"))
    if (TTO / "journeys" / "CH_StGallen_Wil_Journey_01.json").exists():
        add("stgallen", "CH_StGallen_Wil journey 01, every section", gname, _stgallen, grid,
            10.0)
    else:
        rows.append(dict(case="stgallen", target_s=10.0, note=f"skipped: {TTO} not found"))
    if nlp:
        add("casadi", "Ayat-2 -> Ayat-1, 85 s", "400 intervals", _nlp, ())
    df = pd.DataFrame(rows)
    df.to_csv(RESULTS / "bench_driving.csv", index=False)
    print(df.to_string(index=False))
    return df


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--nlp", action="store_true")
    ap.add_argument("--limit", type=float, default=600.0)
    ap.add_argument("--intercity-grid", default="20,0.25")
    ap.add_argument("--kernel", choices=("numpy", "numba", "both"), default=None)
    ap.add_argument("--repeat", type=int, default=1)
    a = ap.parse_args()
    main(a.quick, a.nlp, a.limit, tuple(float(x) for x in a.intercity_grid.split(",")),
         a.kernel, max(a.repeat, 1))
