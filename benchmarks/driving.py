"""Speed of the optimal-driving DP (aalrt.driving) against the issue's targets.

Writes results/bench_driving.csv, one row per measurement:

* ``one_pass``: one DP pass (one multiplier) on Ayat-2 -> Ayat-1 at ds = 1 m, dv = 0.05 m/s;
* ``one_run``: ``optimal_run`` at a running-time target on the same run and grid
  (target: <= 0.5 s);
* ``whole_line``: every run of the line in both directions (44) x 5 running times
  (1, 1.03, 1.05, 1.10, 1.20 x the CBR run's time) with ``optimal_runs`` in a pool of 2
  processes (target: <= 60 s on 2 cores); ``grid`` names the grid;
* ``casadi``: CasADi + IPOPT (``optimal_run_nlp``, 200 intervals, from its own start and from
  the DP's profile, the better kept) on three runs (level, climb, descent) at the DP's running
  time: its solve time and net energy beside the DP's time and net energy.

Times are wall-clock on a shared machine; ``load`` records the 1-minute load average.

Usage: ``.venv/bin/python benchmarks/driving.py [--quick]`` (``--quick``: 4 m / 0.2 m/s grid
for the whole line).
"""

from __future__ import annotations

import argparse
import os
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import pandas as pd

import aalrt
from aalrt.driving import optimal_run, optimal_runs
from aalrt.run import simulate_run

FACTORS = (1.0, 1.03, 1.05, 1.10, 1.20)
RESULTS = Path(__file__).resolve().parent.parent / "results"


def _line_job_safe(args):
    idx, ds, dv = args
    vehicle, line = aalrt.Vehicle.aalrt(), aalrt.Line.aalrt()
    seg = line.runs()[idx]
    t0 = time.perf_counter()
    t_cbr = simulate_run(vehicle, seg, "cbr").time_s
    res = optimal_runs(vehicle, seg, [f * t_cbr for f in FACTORS], ds=ds, dv=dv,
                       at_least_minimum=True)
    return time.perf_counter() - t0, [r.net_energy_J for r in res]


def main(quick: bool = False) -> pd.DataFrame:
    RESULTS.mkdir(exist_ok=True)
    vehicle, line = aalrt.Vehicle.aalrt(), aalrt.Line.aalrt()
    seg = line.segment("Ayat-2", "Ayat-1")
    rows = []
    load = os.getloadavg()[0]

    from aalrt.driving import _graph
    g = _graph(vehicle, seg, 1.0, 1.0, 0.05, 48, None)
    t0 = time.perf_counter()
    g.solve(3e5)
    rows.append(dict(case="one_pass", run=seg.label, grid="1 m / 0.05 m/s",
                     seconds=time.perf_counter() - t0, target_s=None, load=load))

    t_cbr = simulate_run(vehicle, seg, "cbr").time_s
    times = []
    for _ in range(3):
        t0 = time.perf_counter()
        r = optimal_run(vehicle, seg, running_time_s=1.05 * t_cbr)
        times.append(time.perf_counter() - t0)
    rows.append(dict(case="one_run", run=seg.label, grid="1 m / 0.05 m/s",
                     seconds=sorted(times)[1], target_s=0.5, load=load,
                     passes=r.options["passes"], net_MJ=r.net_energy_J / 1e6))

    ds, dv = (4.0, 0.2) if quick else (1.0, 0.05)
    jobs = [(i, ds, dv) for i in range(len(line.runs()))]
    t0 = time.perf_counter()
    with ProcessPoolExecutor(max_workers=2) as pool:
        out = list(pool.map(_line_job_safe, jobs))
    rows.append(dict(case="whole_line", run=f"{len(jobs)} runs x {len(FACTORS)} times",
                     grid=f"{ds:g} m / {dv:g} m/s", seconds=time.perf_counter() - t0,
                     target_s=60.0, load=os.getloadavg()[0],
                     cpu_seconds=sum(o[0] for o in out)))

    try:
        from aalrt.driving import optimal_run_nlp
    except ImportError:  # pragma: no cover
        optimal_run_nlp = None
    if optimal_run_nlp is not None:
        try:
            import casadi  # noqa: F401
        except ImportError:
            optimal_run_nlp = None
    if optimal_run_nlp is not None:
        for a, b, T in [("Ayat-2", "Ayat-1", 85.0), ("Meskel square-1", "Legehar", 95.0),
                        ("Legehar", "Meskel square-1", 70.0)]:
            s = line.segment(a, b)
            t0 = time.perf_counter()
            d = optimal_run(vehicle, s, running_time_s=T)
            t_dp = time.perf_counter() - t0
            best, t_nlp = None, 0.0
            for init in (None, d):  # both starts, as tests/test_driving.py; the better kept
                t0 = time.perf_counter()
                try:
                    n = optimal_run_nlp(vehicle, s, d.time_s, initial=init, smoothing_W=100.0)
                except RuntimeError:
                    n = None
                t_nlp += time.perf_counter() - t0
                if n is not None and (best is None or n["net_energy_J"] < best["net_energy_J"]):
                    best = n
            rows.append(dict(case="casadi", run=s.label, grid="200 intervals, 2 starts",
                             seconds=t_nlp, dp_seconds=t_dp,
                             net_MJ=best["net_energy_J"] / 1e6 if best else None,
                             dp_net_MJ=d.net_energy_J / 1e6, load=os.getloadavg()[0]))
    df = pd.DataFrame(rows)
    df.to_csv(RESULTS / "bench_driving.csv", index=False)
    print(df.to_string(index=False))
    return df


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    main(ap.parse_args().quick)
