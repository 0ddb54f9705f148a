"""Time CBR and the exact DP optimum on every run of the line, both directions.

Writes ``results/bench_braking.csv``: one row per run, method and accounting, with the
energy found and the wall time of the solve (best of ``REPEAT``). Targets (issue 3): one DP
solve (N = 100 steps, >= 400 deceleration levels, jerk on) under 0.5 s, all runs under 15 s.
``dp`` is the refined DP (exact to ``aalrt.braking.solvers.DP_RTOL``, issue 10), ``dp-grid`` the
401-level grid alone (``refine=False``), to show what the refinement costs and gains; the
runs whose station spacing limits the braking distance cost most (a multiplier search per
refinement pass). The thesis's accounting goes with its regeneration model.
"""

from __future__ import annotations

import platform
import time
from pathlib import Path

import numpy as np
import pandas as pd

import aalrt

REPEAT = 3
N_STEPS, LEVELS = 100, 401
OUT = Path(__file__).resolve().parent.parent / "results" / "bench_braking.csv"


def timed(fn, repeat=REPEAT):
    best, out = float("inf"), None
    for _ in range(repeat):
        t = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t)
    return out, best


def main() -> pd.DataFrame:
    line = aalrt.Line.aalrt()
    rows = []
    for accounting in ("force-balance", "thesis"):
        vehicle = aalrt.Vehicle.aalrt(**({"regen_model": "thesis"} if accounting == "thesis"
                                         else {}))
        for seg in line.runs():
            problem = aalrt.BrakingProblem.from_segment(vehicle, seg, n_steps=N_STEPS,
                                                        accounting=accounting)
            for method, name, opts in (("cbr", "cbr", {}), ("dp", "dp", {"levels": LEVELS}),
                                       ("dp", "dp-grid", {"levels": LEVELS, "refine": False})):
                res, wall = timed(lambda m=method, o=opts, p=problem: aalrt.solve(p, m, **o))
                rows.append(dict(run=seg.label, open_end=seg.is_open_end,
                                 gradient_deg=seg.gradient_deg, accounting=accounting,
                                 method=name, v0_m_s=problem.v0, energy_MJ=res.energy_J / 1e6,
                                 braking_time_s=res.time_s, distance_m=res.distance_m,
                                 feasible=res.feasible, wall_s=wall,
                                 distance_limited=bool(res.options.get("lagrange_multiplier"))))
    df = pd.DataFrame(rows)
    OUT.parent.mkdir(parents=True, exist_ok=True)
    df.to_csv(OUT, index=False)
    print(f"{platform.processor() or platform.machine()}: {len(df) // 6} runs x 2 accountings")
    for name in ("dp-grid", "dp"):
        dp = df[df.method == name]
        print(f"{name} (N={N_STEPS}, {LEVELS} levels, jerk on): median "
              f"{dp.wall_s.median() * 1e3:.0f} ms, max {dp.wall_s.max():.3f} s, distance-limited "
              f"runs median {dp[dp.distance_limited].wall_s.median():.3f} s, all runs of one "
              f"accounting {dp.groupby('accounting').wall_s.sum().max():.2f} s")
    gain = (df[df.method == "dp"].energy_MJ.to_numpy()
            / df[df.method == "dp-grid"].energy_MJ.to_numpy() - 1)
    print(f"refinement gain over the grid: median {100 * np.median(gain):.4f} %, "
          f"max {100 * gain.max():.3f} %")
    print(f"CBR: max {df[df.method == 'cbr'].wall_s.max() * 1e3:.1f} ms")
    print(f"wrote {OUT}")
    return df


if __name__ == "__main__":
    main()
