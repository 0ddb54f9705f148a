"""Time a full AALRT service day through the DC load flow (issues 13 and 20).

Writes ``results/bench_supply.csv``: one row per stage (run traces, timetable, train powers,
load flow, exchange model, a headway scan through a process pool, and the 18-h load flow alone
at the 6-min design and the 3-min planned headway) with its wall time, its target where the
issues set one, and the day's key numbers. Targets: a full service day -- both directions, 18 h,
6-min headway, 1 s steps -- in <= 30 s on 2 cores (traces + timetable + powers + load flow;
issue 13); an 18-h load flow <= 2 s (issue 20). The network is the AALRT default
(``Network.aalrt``: nine substations at stations, two-track conductors cross-bonded at the
substations); CBR driving, 30 s dwells, reverse offset half a headway. The headway scan's days
(2-20 min, 18 h, with both receptivities) go to ``results/bench_supply_days.csv``. Each
load-flow row is the best of ``REPEATS`` runs, single-threaded and with the default threads
(``workers``), beside the machine's 1-min load average when it started (it may be shared).
"""

from __future__ import annotations

import os
import platform
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np
import pandas as pd

import aalrt
from aalrt import supply as S
from aalrt.supply.service import KWH, headway_scan

OUT = Path(__file__).resolve().parent.parent / "results" / "bench_supply.csv"
DAYS = OUT.with_name("bench_supply_days.csv")  # the scan's days: energies, both receptivities
HEADWAY_S, SPAN_S, DT_S, DWELL_S = 360.0, 18 * 3600.0, 1.0, 30.0
DAY_TARGET_S = 30.0  # issue 13: traces + timetable + powers + load flow of the 6-min day
LOADFLOW_TARGET_S = 2.0  # issue 20: an 18-h load flow
REPEATS = 2


def _best(fn, repeats=REPEATS):
    best, out = np.inf, None
    for _ in range(repeats):
        t = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t)
    return best, out


def main() -> pd.DataFrame:
    rows = []

    def stage(name, fn, target=np.nan):
        t = time.perf_counter()
        out = fn()
        rows.append(dict(stage=name, wall_s=time.perf_counter() - t, target_s=target))
        return out

    t_all = time.perf_counter()
    prof = stage("run traces (42 CBR runs)", lambda: S.LineProfiles.from_line(
        aalrt.Vehicle.aalrt(), driving="cbr"))
    net = S.Network.aalrt(prof.length_m)
    tt = stage("regular timetable", lambda: S.Timetable.regular(prof, HEADWAY_S, DWELL_S, SPAN_S))
    tp = stage("train powers", lambda: S.train_powers(tt, dt=DT_S))
    lf = stage("load flow", lambda: S.load_flow(tp, net))
    day = time.perf_counter() - t_all
    led = lf.ledger()
    ex = stage("exchange model", lambda: S.energy_exchange(tp, net))
    for h, w in ((360.0, 1), (360.0, None), (180.0, 1), (180.0, None)):
        tt_h = S.Timetable.regular(prof, h, DWELL_S, SPAN_S)
        tp_h = S.train_powers(tt_h, dt=DT_S)
        load0 = os.getloadavg()[0]
        wall, lf_h = _best(lambda tp_h=tp_h, w=w: S.load_flow(tp_h, net, workers=w))
        led_h = lf_h.ledger()
        threads = "1 thread" if w == 1 else f"default threads ({os.cpu_count()} cores)"
        rows.append(dict(stage=f"load flow alone, 18 h, {h / 60:g}-min headway, {threads} "
                               f"(best of {REPEATS})",
                         wall_s=wall, target_s=LOADFLOW_TARGET_S, load_average_1min=load0,
                         lf_steps=tp_h.n_steps,
                         lf_slots=tp_h.power_W.shape[1], lf_iterations=lf_h.iterations,
                         lf_unconverged_steps=led_h["unconverged_steps"],
                         lf_substation_kWh=led_h["substation_J"] / KWH,
                         lf_line_loss_kWh=led_h["line_loss_J"] / KWH,
                         lf_receptivity_injected=led_h["receptivity"]))
    workers = min(2, os.cpu_count() or 1)
    with ProcessPoolExecutor(workers) as pool:
        scan = stage(f"headway scan 2-20 min, 7 days and their no-regeneration twins "
                     f"({workers} processes)",
                     lambda: headway_scan(prof, net, [120, 180, 240, 360, 600, 900, 1200],
                                          executor=pool, span_s=SPAN_S))
    df = pd.DataFrame(rows)
    df["network"] = f"{net.name}: {len(net.substations)} substations, {net.conductors}"
    df["steps"] = tp.n_steps
    df["slots"] = tp.power_W.shape[1]
    df["trains"] = tt.n_trains
    df["day_wall_s"] = day
    df["day_target_s"] = DAY_TARGET_S
    df["receptivity_loadflow"] = led["receptivity"]
    df["receptivity_exchange"] = ex["receptivity"]
    df["substation_kWh"] = led["substation_J"] / KWH
    df["iterations"] = lf.iterations
    df["unconverged_steps"] = led["unconverged_steps"]
    df["receptivity_at_2min"] = scan.receptivity.iloc[0]
    df["receptivity_at_20min"] = scan.receptivity.iloc[-1]
    df["machine"] = (f"{platform.machine()} {os.cpu_count()} cores, "
                     f"Python {platform.python_version()}")
    OUT.parent.mkdir(exist_ok=True)
    df.to_csv(OUT, index=False)
    keep = ["headway_s", "span_s", "offset_s", "driving", "substation_kWh", "line_loss_kWh",
            "regen_offered_kWh", "regen_injected_kWh", "regen_wasted_kWh", "substation_saved_kWh",
            "receptivity_injected", "receptivity_effective", "unconverged_steps"]
    scan[keep].assign(network=df["network"].iloc[0], dwell_s=DWELL_S).to_csv(DAYS, index=False)
    return df


if __name__ == "__main__":
    out = main()
    print(out[["stage", "wall_s", "target_s"]].to_string(index=False))
    day = out.day_wall_s.iloc[0]
    print(f"service day (18 h, both directions, 6-min headway, 1 s steps): {day:.1f} s "
          f"(target <= {DAY_TARGET_S:g} s) -> {OUT}")
    print(f"receptivity (injected) {out.receptivity_loadflow.iloc[0]:.3f} (load flow), "
          f"{out.receptivity_exchange.iloc[0]:.3f} (exchange, sections between substations)")
