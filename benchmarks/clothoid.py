"""The clothoid case of issue 18: the DP's own costing against its path re-costed every 0.1 m.

Inside a clothoid the curve force varies along the track. The DP cuts a clothoid into pieces
of up to ``aalrt.driving.track.CLOTHOID_PIECE_M`` (50 m) and costs each piece's edges at the
piece's mean curve force. Two costings are compared (``scheme``):

* ``mean`` (``track.CLOTHOID_BEND = False``, the costing before): the edges' v^2 linear in s
  at the mean force; a coast across a piece then needs traction at one end and braking at the
  other, which the mean does not see, so the DP reports less than its path costs;
* ``bent`` (the default): the DP's speeds inside a clothoid piece are sqrt(z), z = v^2 + 2 psi(s)
  / M_ef, psi the potential of the curve force's deviation from the piece's mean
  (:mod:`aalrt.driving.track`): exact for the wheel force, so the tables at the mean cost the
  path as it is.

Every run of ``data/lines/example_ttobench.json`` (AALRT vehicle, physical blending, 1 m /
0.05 m/s; running times: 80 s between Market and Ridge both ways, as issue 18's case, 75 s
Hill Foot -> Market and 73 s back, about 1.1 x flat-out) at receptivity 1 and 0, under each
kernel (``numpy``: ``AALRT_NUMBA=0``; ``numba``: compiled, where installed). Writes
``results/bench_clothoid.csv``: per scheme, kernel, run and receptivity the result's net
energy (``net_MJ``), the DP's own sum of its edge tables (``dp_net_MJ``), the path re-costed
every 0.1 m (``recost_net_MJ``), the gaps in % of the traction energy (``recost_diff_pct``:
re-cost - result; ``dp_diff_pct``: re-cost - DP's own sum; > 0: the DP reports less than
the path costs), the CostingWarning, the running time and ``solve_s``, the wall-clock time
of ``optimal_run`` (best of ``--repeat``, default 2; a shared machine: ``load`` is the
1-minute load average). Each kernel runs in its own process after an untimed small solve
(numba's loading of its kernels excluded). Usage: ``.venv/bin/python benchmarks/clothoid.py
[--kernel numpy|numba|both] [--repeat N]``.
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
import os
import time
import warnings
from pathlib import Path

import pandas as pd

OUT = Path(__file__).resolve().parents[1] / "results" / "bench_clothoid.csv"

RUNS = (("Hill Foot", "Market", 75.0), ("Market", "Ridge", 80.0), ("Ridge", "Market", 80.0),
        ("Market", "Hill Foot", 73.0))


def _child(kernel, repeat, q):
    os.environ["AALRT_NUMBA"] = "1" if kernel == "numba" else "0"
    import aalrt
    import aalrt.driving.track as track
    from aalrt.driving.search import CostingWarning

    veh = aalrt.Vehicle.aalrt()
    line = aalrt.Line.from_file(aalrt.io.vehicle.data_dir() / "lines" / "example_ttobench.json")
    aalrt.optimal_run(veh, aalrt.Line.aalrt().segment("Ayat-2", "Ayat-1"), 85.0, ds=4.0, dv=0.2)
    rows, default = [], track.CLOTHOID_BEND
    try:
        for scheme in ("mean", "bent"):
            track.CLOTHOID_BEND = scheme == "bent"
            for a, b, T in RUNS:
                for rec in (1.0, 0.0):
                    best = None
                    for _ in range(repeat):
                        load = os.getloadavg()[0]
                        with warnings.catch_warnings(record=True) as caught:
                            warnings.simplefilter("always")
                            t0 = time.perf_counter()
                            res = aalrt.optimal_run(veh, line.segment(a, b), T, receptivity=rec)
                            dt = time.perf_counter() - t0
                        if best is None or dt < best[0]:
                            best = (dt, res, caught, load)
                    dt, res, caught, load = best
                    s = res.summary()
                    tr = max(abs(s["traction_MJ"]), 1e-6)
                    rows.append(dict(
                        scheme=scheme, kernel=kernel, run=s["run"], receptivity=rec,
                        target_s=T, net_MJ=s["net_MJ"], dp_net_MJ=s["dp_net_MJ"],
                        recost_net_MJ=s["recost_net_MJ"], traction_MJ=s["traction_MJ"],
                        recost_diff_pct=s["recost_diff_pct"],
                        dp_diff_pct=100 * (s["recost_net_MJ"] - s["dp_net_MJ"]) / tr,
                        costing_warning=any(issubclass(w.category, CostingWarning)
                                            for w in caught),
                        time_s=s["time_s"], solve_s=dt, runs=repeat, load=load))
    finally:
        track.CLOTHOID_BEND = default
    q.put(rows)


def main(kernel=None, repeat=2) -> pd.DataFrame:
    from aalrt.driving import kernel as _dp_kernel

    if kernel is None:
        kernel = "both" if _dp_kernel.AVAILABLE else "numpy"
    if kernel != "numpy" and not _dp_kernel.AVAILABLE:
        raise SystemExit(f"--kernel {kernel}: numba is not installed; allowed without it: numpy")
    rows = []
    for kern in (["numpy", "numba"] if kernel == "both" else [kernel]):
        ctx = mp.get_context("spawn")
        q = ctx.Queue()
        p = ctx.Process(target=_child, args=(kern, repeat, q))
        p.start()
        rows += q.get()
        p.join()
    df = pd.DataFrame(rows)
    OUT.parent.mkdir(exist_ok=True)
    df.to_csv(OUT, index=False)
    return df


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--kernel", choices=("numpy", "numba", "both"), default=None)
    ap.add_argument("--repeat", type=int, default=2)
    a = ap.parse_args()
    with pd.option_context("display.width", 250, "display.max_columns", 30):
        print(main(a.kernel, max(a.repeat, 1)).to_string(index=False,
                                                         float_format=lambda x: f"{x:.5g}"))
