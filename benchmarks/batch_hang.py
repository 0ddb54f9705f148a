"""Repeated single-run batch: the hang of issue 19 part 1 is gone.

Runs ``python -m aalrt.workbook.batch --seeds 1 --run Ayat-2:Ayat-1 --force`` (the run notebook,
then ``07_whole_line`` with its slider cell, where the batch used to hang) ``N`` times into
a scratch folder, each under a wall-clock limit, and writes one row per run (seconds, exit
status, hung or not) to ``results/bench_batch_hang.csv``.

    python benchmarks/batch_hang.py [N] [LIMIT_S]     # default 10 runs, 900 s each

A run that exceeds the limit is counted as hung and its process group killed. Not a unit
test: it takes minutes.
"""

import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pandas as pd

ROOT = Path(__file__).resolve().parent.parent


def main(n: int = 10, limit_s: float = 900.0) -> pd.DataFrame:
    rows = []
    with tempfile.TemporaryDirectory(prefix="aalrt-hang-") as out:
        cmd = [sys.executable, "-m", "aalrt.workbook.batch", "--seeds", "1", "--run",
               "Ayat-2:Ayat-1", "--force", "--workers", "1", "--out", out]
        for i in range(n):
            t = time.perf_counter()
            proc = subprocess.Popen(cmd, cwd=ROOT, start_new_session=True,
                                    stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
            try:
                log, _ = proc.communicate(timeout=limit_s)
                hung = False
            except subprocess.TimeoutExpired:
                os.killpg(proc.pid, signal.SIGKILL)
                log, _ = proc.communicate()
                hung = True
            dt = time.perf_counter() - t
            if hung or proc.returncode != 0:  # keep the evidence: what the batch printed
                (ROOT / "results").mkdir(exist_ok=True)
                (ROOT / "results" / f"bench_batch_hang_run{i}.log").write_text(log or "")
            quiet = "without encryption" not in log and "KeyboardInterrupt" not in log
            rows.append(dict(run=i, seconds=round(dt, 1), exit_code=proc.returncode,
                             hung=hung, quiet=quiet))
            print(f"run {i}: {dt:.0f} s, exit {proc.returncode}, "
                  f"{'HUNG' if hung else 'finished'}, {'quiet' if quiet else 'noisy'}",
                  flush=True)
    df = pd.DataFrame(rows)
    (ROOT / "results").mkdir(exist_ok=True)
    df.to_csv(ROOT / "results" / "bench_batch_hang.csv", index=False)
    print(f"{len(df)} runs in {df.seconds.sum():.0f} s (median {df.seconds.median():.0f} s), "
          f"{int(df.hung.sum())} hung, {int((df.exit_code != 0).sum())} non-zero exits, "
          f"{int((~df.quiet).sum())} with kernel warnings")
    return df


if __name__ == "__main__":
    main(*(int(sys.argv[1]),) if len(sys.argv) > 1 else (),
         **({"limit_s": float(sys.argv[2])} if len(sys.argv) > 2 else {}))
