"""The banded search of issue 18 (``optimal_runs(..., band=True)``, the default) against the
whole grid (``band=False``) on every run of Table A.1, both directions.

The AALRT vehicle (physical regeneration, receptivity ``--receptivity``, default 1) on each
run of ``Line.aalrt().runs()`` at the running times
``aalrt.analysis.comparison.line_comparison`` uses: 1, 1.03, 1.05 and 1.10 x the
thesis-style run's time (flat-out, cruise, CBR; at least the grid's minimum), at the grid
``--grid`` (default 1 m / 0.05 m/s). Writes ``results/bench_band.csv``: per run and
factor both net energies, their difference (``diff_J``, banded - whole grid), both running
times, duality-gap bounds and pass counts, whether the banded result came from banded passes
(``banded``; False: the search fell back to the whole grid) and each run's solve times (all
four targets). Usage: ``.venv/bin/python benchmarks/band.py [--grid DS,DV]
[--receptivity R] [--gap-tol X]`` (``AALRT_NUMBA=0``: the numpy path; ``--gap-tol``: the
time search's tolerance instead of ``aalrt.driving.search.GAP_TOL``).
"""

from __future__ import annotations

import argparse
import time
import warnings
from pathlib import Path

import pandas as pd

OUT = Path(__file__).resolve().parents[1] / "results" / "bench_band.csv"
FACTORS = (1.0, 1.03, 1.05, 1.10)


def main(ds=1.0, dv=0.05, receptivity=1.0, gap_tol=None) -> pd.DataFrame:
    import aalrt
    from aalrt.driving import optimal_runs
    from aalrt.driving.run import simulate_run
    from aalrt.driving.search import GAP_TOL

    veh, rows = aalrt.Vehicle.aalrt(), []
    optimal_runs(veh, aalrt.Line.aalrt().runs()[0], [85.0], ds=4.0, dv=0.2)  # warm
    for seg in aalrt.Line.aalrt().runs():
        base = simulate_run(veh, seg, "cbr").time_s
        targets = [f * base for f in FACTORS]
        out = {}
        for band in (False, True):
            t0 = time.perf_counter()
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")  # early-arrival notes: the same either way
                res = optimal_runs(veh, seg, targets, receptivity, at_least_minimum=True,
                                   ds=ds, dv=dv, band=band,
                                   gap_tol=GAP_TOL if gap_tol is None else gap_tol)
            out[band] = (time.perf_counter() - t0, res)
        for f, a, b in zip(FACTORS, out[False][1], out[True][1], strict=True):
            rows.append(dict(run=seg.label, direction=seg.direction, factor=f,
                             target_s=a.options["target_time_s"], full_net_J=a.net_energy_J,
                             band_net_J=b.net_energy_J,
                             diff_J=b.net_energy_J - a.net_energy_J, full_time_s=a.time_s,
                             band_time_s=b.time_s, full_passes=a.options["passes"],
                             band_passes=b.options["passes"],
                             full_gap_J=a.options["duality_gap_bound_J"],
                             band_gap_J=b.options["duality_gap_bound_J"],
                             banded=b.options.get("banded"), full_solve_s=out[False][0],
                             band_solve_s=out[True][0]))
        print(rows[-1]["run"], rows[-1]["direction"], [round(r["diff_J"], 3) for r in rows[-4:]],
              f"{out[False][0]:.2f} s -> {out[True][0]:.2f} s", flush=True)
    df = pd.DataFrame(rows)
    OUT.parent.mkdir(exist_ok=True)
    df.to_csv(OUT, index=False)
    per_run = df.drop_duplicates("run")
    print(f"{len(df)} results on {df.run.nunique()} runs: {(df.diff_J.abs() > 1).sum()} differ "
          f"by more than 1 J (max |diff| {df.diff_J.abs().max():.3g} J), "
          f"{(df.band_time_s != df.full_time_s).sum()} in running time, "
          f"{(df.band_gap_J - df.full_gap_J).abs().gt(1).sum()} in their duality-gap bound by "
          f"more than 1 J; "
          f"{(~df.banded.astype(bool)).sum()} fell back to the whole grid; solve time in all "
          f"{per_run.full_solve_s.sum():.1f} s -> {per_run.band_solve_s.sum():.1f} s")
    return df


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--grid", default="1,0.05")
    ap.add_argument("--receptivity", type=float, default=1.0)
    ap.add_argument("--gap-tol", type=float, default=None,
                    help="the time search's gap_tol (default aalrt.driving.search.GAP_TOL)")
    a = ap.parse_args()
    main(*(float(x) for x in a.grid.split(",")), a.receptivity, a.gap_tol)
