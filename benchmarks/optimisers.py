"""Bee colonies against the exact optimum and other optimisers on the thesis's six runs.

Writes ``results/bench_optimisers.csv`` and ``results/bench_optimisers_convergence.png``.

* Sequential mode (the thesis's formulation), Table 1.1 settings: aalrt IABC and ABC, one
  seed each, against DP (N = 100, 401 levels).
* Joint mode (all 100 step distances in one vector, the objective of
  :func:`aalrt.braking.bees.joint_objective`) at one equal budget of ``BUDGET`` evaluations:
  aalrt IABC and ABC, ``scipy.optimize.differential_evolution`` and, when installed
  (``pip install -e .[bench]``), mealpy's ``OriginalABC`` and NiaPy's ABC.

Targets (issue 4): one sequential IABC solve under 1 s; aalrt's IABC at least 10x the
evaluations per second of mealpy's ABC and at least its solution quality.
"""

from __future__ import annotations

import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
from scipy.optimize import differential_evolution  # noqa: E402

import aalrt  # noqa: E402
from aalrt.braking.bees import abc, iabc, joint_objective, joint_profile  # noqa: E402

BUDGET = 20_000
SEED = 0
RESULTS = Path(__file__).resolve().parent.parent / "results"


class Recorder:
    """Wraps a batch objective; counts evaluations and keeps the best-so-far trace."""

    def __init__(self, f):
        self.f, self.n, self.trace = f, 0, []
        self.best = -np.inf

    def batch(self, x):
        e = self.f(x)
        for v in np.atleast_1d(e):
            self.n += 1
            self.best = max(self.best, float(v))
            self.trace.append(self.best)
        return e

    def scalar(self, x):
        return float(self.batch(np.asarray(x)[None])[0])


def run_aalrt(algo, problem, f, lo, hi):
    r = algo(f.batch, lo, hi, np.random.default_rng(SEED), sense="max", max_evals=BUDGET,
             max_iter=10**6)
    return problem.energy(joint_profile(problem, r.x))


def run_de(problem, f, lo, hi):
    # population 1 x dim = 100, so BUDGET / 100 - 1 generations
    r = differential_evolution(lambda x: -f.batch(x.T), list(zip(lo, hi, strict=True)),
                               popsize=1, maxiter=BUDGET // lo.size - 1, seed=SEED, tol=0,
                               polish=False, vectorized=True, updating="deferred",
                               init="random")
    return problem.energy(joint_profile(problem, r.x))


def run_mealpy(problem, f, lo, hi):
    from mealpy import FloatVar
    from mealpy.swarm_based import ABC

    # mealpy caps n_limits at 1000 (eq. 1.1 gives 1500 for 100 variables)
    model = ABC.OriginalABC(epoch=100000, pop_size=50, n_limits=min(1000, round(15 * lo.size)))
    prob = {"obj_func": f.scalar, "bounds": FloatVar(lb=lo, ub=hi), "minmax": "max",
            "log_to": None}
    g = model.solve(prob, seed=SEED, termination={"max_fe": BUDGET})
    return problem.energy(joint_profile(problem, g.solution))


def run_niapy(problem, f, lo, hi):
    from niapy.algorithms.basic import ArtificialBeeColonyAlgorithm
    from niapy.problems import Problem
    from niapy.task import Task

    class Braking(Problem):
        def __init__(self):
            super().__init__(dimension=lo.size, lower=lo, upper=hi)

        def _evaluate(self, x):
            return -f.scalar(x)

    algo = ArtificialBeeColonyAlgorithm(population_size=50, limit=round(15 * lo.size),
                                        seed=SEED)
    x, _ = algo.run(Task(problem=Braking(), max_evals=BUDGET))
    return problem.energy(joint_profile(problem, x))


JOINT = {"aalrt IABC (joint)": lambda p, f, lo, hi: run_aalrt(iabc, p, f, lo, hi),
         "aalrt ABC (joint)": lambda p, f, lo, hi: run_aalrt(abc, p, f, lo, hi),
         "scipy differential_evolution": run_de,
         "mealpy OriginalABC": run_mealpy,
         "NiaPy ABC": run_niapy}


def main() -> pd.DataFrame:
    runs = aalrt.thesis_results().query("table < 4.4")
    rows, traces = [], {}
    for _, run in runs.iterrows():
        label = f"{run.from_station} -> {run.to_station}"
        problem = aalrt.thesis_problem(run.from_station, run.to_station,
                                       accounting="force-balance")
        t = time.perf_counter()
        dp = aalrt.solve(problem, "dp")
        rows.append(dict(run=label, method="DP", mode="exact", energy_MJ=dp.energy_J / 1e6,
                         evals=np.nan, wall_s=time.perf_counter() - t))
        for method in ("iabc", "abc"):
            t = time.perf_counter()
            r = aalrt.solve(problem, method, seed=SEED)
            rows.append(dict(run=label, method=f"aalrt {method.upper()}", mode="sequential",
                             energy_MJ=r.energy_J / 1e6, evals=r.options["n_evals"],
                             wall_s=time.perf_counter() - t))
        lo, hi = problem.distance_bounds()
        for name, fn in JOINT.items():
            f = Recorder(joint_objective(problem))
            t = time.perf_counter()
            try:
                energy = fn(problem, f, lo, hi)
            except ImportError as err:
                print(f"skipped {name}: {err}")
                continue
            except Exception as err:  # one library's failure must not lose the others
                print(f"FAILED {name} on {label}: {type(err).__name__}: {err}")
                continue
            rows.append(dict(run=label, method=name, mode=f"joint, {BUDGET} evals",
                             energy_MJ=energy / 1e6, evals=f.n, wall_s=time.perf_counter() - t))
            if name not in traces:
                traces[name] = np.array(f.trace) / 1e6
        print(f"done {label}")
    df = pd.DataFrame(rows)
    dp = df[df.method == "DP"].set_index("run").energy_MJ
    df["pct_of_dp"] = 100 * df.energy_MJ / df.run.map(dp)
    df["evals_per_s"] = df.evals / df.wall_s
    df["numpy_version"] = np.__version__  # mealpy pins numpy <= 1.26 (see Makefile: .venv-bench)
    RESULTS.mkdir(exist_ok=True)
    df.to_csv(RESULTS / "bench_optimisers.csv", index=False)

    fig, ax = plt.subplots(figsize=(7, 4))
    first = runs.iloc[0]
    for name, tr in traces.items():
        ax.plot(np.arange(1, tr.size + 1), tr, label=name)
    ax.axhline(dp.iloc[0], color="k", ls="--", lw=1, label="DP optimum")
    ax.set(xlabel="objective evaluations", ylabel="best regenerated energy [MJ]",
           title=f"Joint mode, {first.from_station} -> {first.to_station} (force-balance)",
           ylim=(0.5 * dp.iloc[0], 1.02 * dp.iloc[0]))
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(RESULTS / "bench_optimisers_convergence.png", dpi=120)

    summary = df.groupby("method").agg(pct_of_dp_mean=("pct_of_dp", "mean"),
                                       pct_of_dp_min=("pct_of_dp", "min"),
                                       wall_s_mean=("wall_s", "mean"),
                                       evals_per_s=("evals_per_s", "median"))
    with pd.option_context("display.width", 140, "display.float_format", "{:.4g}".format):
        print(summary)
    print(f"wrote {RESULTS / 'bench_optimisers.csv'}")
    return df


if __name__ == "__main__":
    main()
