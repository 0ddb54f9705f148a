"""The clothoid case of issue 18: the DP's own costing against its path re-costed every 0.1 m.

Inside a clothoid the DP takes the curve force at its mean over pieces of up to
``aalrt.driving.track.CLOTHOID_PIECE_M`` (50 m). This drives both runs between Market and
Ridge of ``data/lines/example_ttobench.json`` (AALRT vehicle, physical blending, receptivity
1, 1 m / 0.05 m/s, 80 s) with that piece length and shorter ones, and writes
``results/bench_clothoid.csv``: per piece length and run the DP's net energy, the re-costed
net, their gap in % of the traction energy (``recost_diff_pct``, > 0: the DP reports less than
the path costs), the merged sections and the solve time. Usage:
``.venv/bin/python benchmarks/clothoid.py [piece_m ...]`` (default 50 16 10 8).
"""

from __future__ import annotations

import sys
import time
import warnings
from pathlib import Path

import pandas as pd

import aalrt
import aalrt.driving.track as track

OUT = Path(__file__).resolve().parents[1] / "results" / "bench_clothoid.csv"


def main(pieces=(50.0, 16.0, 10.0, 8.0)) -> pd.DataFrame:
    veh = aalrt.Vehicle.aalrt()
    line = aalrt.Line.from_file(aalrt.io.vehicle.data_dir() / "lines" / "example_ttobench.json")
    default, rows = track.CLOTHOID_PIECE_M, []
    try:
        for piece in pieces:
            track.CLOTHOID_PIECE_M = float(piece)
            for a, b in (("Market", "Ridge"), ("Ridge", "Market")):
                t0 = time.perf_counter()
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")   # the CostingWarning is the point here
                    res = aalrt.optimal_run(veh, line.segment(a, b), running_time_s=80.0)
                s = res.summary()
                rows.append(dict(piece_m=float(piece), run=s["run"], net_MJ=s["net_MJ"],
                                 recost_net_MJ=s["recost_net_MJ"],
                                 recost_diff_pct=s["recost_diff_pct"],
                                 merged_sections=s["merged_sections"], time_s=s["time_s"],
                                 solve_s=time.perf_counter() - t0))
    finally:
        track.CLOTHOID_PIECE_M = default
    df = pd.DataFrame(rows)
    OUT.parent.mkdir(exist_ok=True)
    df.to_csv(OUT, index=False)
    return df


if __name__ == "__main__":
    args = [float(x) for x in sys.argv[1:]]
    with pd.option_context("display.width", 160):
        print(main(*([args] if args else [])).to_string(index=False))
