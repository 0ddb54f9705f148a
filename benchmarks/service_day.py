"""Time the whole answer table of issue 20 part 6 on the AALRT (run by ``make bench``).

Writes ``results/bench_service_day.csv``: one row per stage -- the CBR and DP-braking traces,
optimal driving of all 42 runs at +3 / +5 % (fronts, slack allocated and uniform) through a
process pool, and :func:`aalrt.supply.answer.answer_table` (3 headways x 12 offsets, six
driving rows, the timetable search from each of the 12 offsets, stores and the
reversible-substation trial) -- with its wall time. Target (issue 20): the whole table, offsets
included, <= 10 min on 2 cores.

    python benchmarks/service_day.py [DS_M DV_M_S]     # driving grid, default 2 m / 0.1 m/s
"""

from __future__ import annotations

import multiprocessing
import os
import platform
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import pandas as pd

import aalrt
from aalrt import supply as S
from aalrt.supply.answer import answer_table, trip_driving

OUT = Path(__file__).resolve().parent.parent / "results" / "bench_service_day.csv"
TARGET_S = 600.0
HEADWAYS_S = (180.0, 360.0, 1200.0)


def main(ds: float = 2.0, dv: float = 0.1, workers: int = 2) -> pd.DataFrame:
    rows = []

    def stage(name, fn):
        t = time.perf_counter()
        out = fn()
        rows.append(dict(stage=name, wall_s=round(time.perf_counter() - t, 2)))
        print(f"{name}: {rows[-1]['wall_s']:.1f} s", flush=True)
        return out

    t_all = time.perf_counter()
    veh = aalrt.Vehicle.aalrt()
    cbr = stage("CBR traces (42 runs)", lambda: S.LineProfiles.from_line(veh, driving="cbr"))
    dp = stage("DP-braking traces (42 runs)", lambda: S.LineProfiles.from_line(veh,
                                                                                driving="dp"))
    with ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("spawn")) as ex:
        prof, _ = stage(f"optimal driving +3/+5 %, uniform and allocated ({ds:g} m, "
                        f"{dv:g} m/s, {workers} processes)",
                        lambda: trip_driving(veh, supplements=(0.03, 0.05), executor=ex,
                                             ds=ds, dv=dv))
        levers = {"CBR": cbr, "optimal braking (DP)": dp, **prof}
        net = S.Network.aalrt(cbr.length_m)
        stage("answer table (3 headways x 12 offsets, all levers, timetable searched from 12 "
              "starts)",
              lambda: answer_table(levers, net, HEADWAYS_S, best="optimal +5 % allocated",
                                   timetable=dict(moves=("offset", "shift"), max_evals=120),
                                   executor=ex))
    total = time.perf_counter() - t_all
    rows.append(dict(stage="total", wall_s=round(total, 2)))
    df = pd.DataFrame(rows).assign(target_total_s=TARGET_S, meets_target=total <= TARGET_S,
                                   cpus=os.cpu_count(), python=platform.python_version())
    OUT.parent.mkdir(exist_ok=True)
    df.to_csv(OUT, index=False)
    print(df.to_string(index=False))
    print(f"written to {OUT}")
    return df


if __name__ == "__main__":
    args = [float(a) for a in sys.argv[1:3]]
    main(*args)
