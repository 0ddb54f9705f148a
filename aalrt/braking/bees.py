"""Artificial Bee Colony optimisers (thesis section 2.3, Table 1.1, Algorithms 1-2).

:func:`abc` is Karaboga's original ABC, :func:`iabc` the thesis's improved variant. Both
are general box-constrained optimisers over a *batch* objective ``f(X) -> values`` with
``X`` of shape (population, dimensions), and take an explicit
:class:`numpy.random.Generator`. They minimise by default (``sense="min"``, the thesis's
eq. 2.80); the braking application maximises (``sense="max"``, which minimises -f).

Phases are vectorised over the colony: the employed bees of one cycle all perturb the
population as it stood at the start of the phase (synchronous update), and the onlookers
of one cycle likewise; several onlookers on one source are resolved by taking the best
candidate, with one failed trial counted per unsuccessful onlooker. No Python loop runs
per bee; the only loops are over cycles (and over blocks of onlooker draws).

Decisions where the thesis is silent or wrong
---------------------------------------------
* eq. 2.84 prints ``x_lb + rand (x_lb - x_ub)``, which lands *below* the lower bound;
  the intended ``x_lb + rand (x_ub - x_lb)`` (eq. 2.88) is implemented.
* Onlooker selection follows Karaboga's reference code: onlookers scan the sources
  cyclically and follow source i when a threshold drawn per visit is below P_i (eq. 2.87).
  ABC draws the threshold from U(0, 1) (eq. 2.99), IABC from U(0, max P_i) (eq. 2.102).
* Fitness (eq. 2.85) is 1/(1 + f) for f >= 0 and 1 + |f| below zero, so the roulette
  stays positive for negative objective values.
* Scouts (Table 1.1: one): each cycle at most ``n_scouts`` sources are re-initialised,
  the most-tried first, and only sources whose trial count exceeds ``limit``.
* The limit defaults to eq. 1.1, 0.6 x dimensions x sources (15 for one variable and 25
  sources, Table 1.1).
* IABC onlooker search (eq. 2.93, whose printed brackets do not close) is read as
  ``v_j = w x_best,j + c1 phi (x_best,j - x_i,j) + c2 psi (x_subbest,j - x_i,j)`` on one
  random dimension j, phi, psi ~ U(-1, 1), with w growing linearly from ``w_min`` to
  ``w_max`` (eq. 2.94). The thesis states none of w_min, w_max, c1, c2. Because w scales
  the *position* of the best source, w well below 1 throws candidates towards the origin
  of the coordinates; we default to w from 0.8 to 1.0, c1 = 1, c2 = 0.5.
* IABC chaotic search (eqs. 2.95-2.98): logistic map from a random ch_0 per dimension,
  K = 1 candidate per cycle (section 1.4: "the maximum iteration of chaotic search is set
  to one"), shrink factor lambda = (T - t + 1)/T; it replaces the best source if better.
* IABC initialisation (Algorithm 1): sinusoidal chaotic map (eq. 2.90) iterated
  ``chaos_init_iter`` = 300 times from random ch_0, its opposite points
  ``lb + ub - x``, and the best SN of the 2 SN points.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .._validation import check_int, check_nonnegative, check_number, check_seeds


@dataclass
class OptimResult:
    """Outcome of a bee-colony run.

    Attributes
    ----------
    x : numpy.ndarray
        Best solution found.
    value : float
        Objective at ``x`` (in the caller's sense, not negated).
    n_evals : int
        Objective evaluations used (rows passed to ``f``).
    history : numpy.ndarray
        Best objective value after initialisation and after each cycle.
    n_iter : int
        Cycles run.
    info : dict
        Algorithm name and the parameters used.
    """

    x: np.ndarray
    value: float
    n_evals: int
    history: np.ndarray
    n_iter: int
    info: dict = field(default_factory=dict)


def fitness(cost):
    """ABC fitness of costs (to be minimised), eq. 2.85: 1/(1+f) if f >= 0, else 1 + |f|."""
    cost = np.asarray(cost, dtype=float)
    return np.where(cost >= 0, 1.0 / (1.0 + np.abs(cost)), 1.0 + np.abs(cost))


class _Colonies:
    """B independent colonies of S sources each, run in lockstep on flat (B*S, D) arrays.

    One colony is the case B = 1. The objective receives candidate rows and the index of
    the problem (colony) each row belongs to: ``f(X, owner) -> values``. Every colony draws
    from the same generator, so a run is reproducible for a given seed and batch.
    """

    def __init__(self, f, lower, upper, rng, sense, n_sources, max_evals):
        lb = np.atleast_2d(np.asarray(lower, dtype=float))
        ub = np.atleast_2d(np.asarray(upper, dtype=float))
        if lb.shape != ub.shape:
            raise ValueError(f"lower and upper must have one shape, got {lb.shape} and {ub.shape}")
        if np.any(~np.isfinite(lb)) or np.any(~np.isfinite(ub)):
            raise ValueError("lower and upper must be finite")
        if np.any(lb > ub):
            b, j = np.argwhere(lb > ub)[0]
            raise ValueError(f"lower[{j}]={lb[b, j]:g} exceeds upper[{j}]={ub[b, j]:g}")
        if not isinstance(rng, np.random.Generator):
            raise TypeError("rng must be a numpy.random.Generator, e.g. np.random.default_rng(0)")
        if sense not in ("min", "max"):
            raise ValueError(f"sense must be 'min' or 'max', got {sense!r}")
        if n_sources < 2:
            raise ValueError(f"n_employed must be >= 2 (eq. 2.86 needs k != i), got {n_sources}")
        self.f, self.rng = f, rng
        self.sign = 1.0 if sense == "min" else -1.0
        self.B, self.D = lb.shape
        self.S = n_sources
        self.lb, self.ub = lb, ub
        self.owner = np.repeat(np.arange(self.B), self.S)  # colony of each source row
        self.n_evals = 0  # per colony (the largest, where scouts differ)
        self.evals = np.zeros(self.B, dtype=int)
        self.max_evals = max_evals
        self.best_cost = np.full(self.B, np.inf)
        self.best_x = np.zeros((self.B, self.D))

    def cost(self, x, owner):
        c = self.sign * np.asarray(self.f(x, owner), dtype=float).reshape(x.shape[0])
        c[np.isnan(c)] = np.inf
        self.evals += np.bincount(owner, minlength=self.B)
        self.n_evals = int(self.evals.max())
        # best per colony among these rows
        order = np.lexsort((c, owner))
        first = np.r_[True, owner[order][1:] != owner[order][:-1]]
        rows = order[first]
        b = owner[rows]
        better = c[rows] < self.best_cost[b]
        self.best_cost[b[better]] = c[rows[better]]
        self.best_x[b[better]] = x[rows[better]]
        return c

    def budget_left(self):
        return np.inf if self.max_evals is None else self.max_evals - self.n_evals

    def random_points(self, owner):
        lb, ub = self.lb[owner], self.ub[owner]
        return lb + self.rng.random(lb.shape) * (ub - lb)  # eq. 2.88

    def draws(self, n):
        """Per-bee random numbers: dimension j, a uniform u in [0, 1), phi in [-1, 1)."""
        r = self.rng.random((3, n))
        return (r[0] * self.D).astype(int), r[1], 2.0 * r[2] - 1.0

    def neighbour(self, x, idx):
        """Candidates of eq. 2.86 for source rows ``idx``: one dimension moved against k != i."""
        j, u, phi = self.draws(idx.size)
        owner = self.owner[idx]
        local = idx - owner * self.S
        k = owner * self.S + (local + 1 + (u * (self.S - 1)).astype(int)) % self.S
        v = x[idx]
        rows = np.arange(idx.size)
        xi = v[rows, j]
        v[rows, j] = np.clip(xi + phi * (xi - x[k, j]), self.lb[owner, j], self.ub[owner, j])
        return v

    def greedy(self, x, cost, trials, idx, cand, unique=False):
        """Greedy selection of candidates ``cand`` made for source rows ``idx`` (may repeat).

        With repeats, the best candidate per source competes with the source, and every
        unsuccessful onlooker counts one trial.
        """
        c_new = self.cost(cand, self.owner[idx])
        if unique:  # one candidate per source (employed phase)
            better = c_new < cost[idx]
            won = idx[better]
            x[won], cost[won] = cand[better], c_new[better]
            trials[idx] += 1
            trials[won] = 0
            return
        order = np.lexsort((c_new, idx))  # by source, best candidate first
        idx_s = idx[order]
        first = np.r_[True, idx_s[1:] != idx_s[:-1]]
        src, best_pos = idx_s[first], order[first]
        better = c_new[best_pos] < cost[src]
        won, pos = src[better], best_pos[better]
        x[won], cost[won] = cand[pos], c_new[pos]
        np.add.at(trials, idx, 1)
        trials[won] = 0

    def choose_onlookers(self, prob, n_on, threshold_max):
        """Source rows picked by ``n_on`` onlookers per colony scanning cyclically.

        Karaboga's scheme: at scan position m an onlooker looks at source m mod S and
        follows it when a threshold drawn from U(0, threshold_max) is below its
        probability. ``prob`` has shape (B, S), ``threshold_max`` (B,).
        """
        S = self.S
        rate = np.min(prob.mean(axis=1) / threshold_max)
        block = int(1.5 * n_on / max(rate, 1e-6)) // S * S + S
        chosen = np.zeros((self.B, 0), dtype=int)
        count = np.zeros(self.B, dtype=int)
        while count.min() < n_on:
            src = np.arange(block) % S
            accept = self.rng.random((self.B, block)) * threshold_max[:, None] < prob[:, src]
            take = accept & (np.cumsum(accept, axis=1) + count[:, None] <= n_on)
            pos = np.where(take, src, -1)
            chosen = np.concatenate([chosen, pos], axis=1)
            count += take.sum(axis=1)
        keep = chosen >= 0  # exactly n_on per row
        local = chosen[keep].reshape(self.B, n_on)
        return (local + (np.arange(self.B) * S)[:, None]).ravel()

    def scouts(self, x, cost, trials, limit, n_scouts):
        t2 = trials.reshape(self.B, self.S)
        if n_scouts <= 0 or t2.max() <= limit:
            return
        order = np.argsort(-t2, axis=1, kind="stable")[:, :n_scouts]  # most-tried first
        tried = np.take_along_axis(t2, order, axis=1)
        rows = (order + (np.arange(self.B) * self.S)[:, None])[tried > limit]
        if rows.size:
            x[rows] = self.random_points(self.owner[rows])
            cost[rows] = self.cost(x[rows], self.owner[rows])
            trials[rows] = 0


def _run_colonies(algorithm, f, lower, upper, rng, *, n_employed=25, n_onlookers=25,
                  n_scouts=1, limit=None, max_iter=100, max_evals=None, sense="min",
                  w_min=0.8, w_max=1.0, c1=1.0, c2=0.5, chaos_length=1, chaos_init_iter=300):
    """Run ABC or IABC on B independent problems at once; returns per-colony arrays."""
    n_employed = check_int("n_employed", n_employed, minimum=2)
    n_onlookers = check_int("n_onlookers", n_onlookers, minimum=0)
    n_scouts = check_int("n_scouts", n_scouts, minimum=0)
    limit = None if limit is None else check_int("limit", limit, minimum=0)
    max_iter = check_int("max_iter", max_iter, minimum=1)
    max_evals = None if max_evals is None else check_int("max_evals", max_evals, minimum=1)
    chaos_length = check_int("chaos_length", chaos_length, minimum=0)
    chaos_init_iter = check_int("chaos_init_iter", chaos_init_iter, minimum=0)
    for name, value in (("w_min", w_min), ("w_max", w_max), ("c1", c1), ("c2", c2)):
        if not np.isfinite(check_number(name, value)):
            raise ValueError(f"{name} must be finite, got {value!r}")
    if w_min > w_max:
        raise ValueError(f"w_min={w_min!r} exceeds w_max={w_max!r}")
    col = _Colonies(f, lower, upper, rng, sense, n_employed, max_evals)
    B, S, D = col.B, col.S, col.D
    limit = round(0.6 * D * S) if limit is None else limit
    owner = col.owner
    if algorithm == "abc":
        x = col.random_points(owner)
        cost = col.cost(x, owner)
    else:  # Algorithm 1: chaotic (sinusoidal map, eq. 2.90) + opposition-based points
        ch = rng.random((B * S, D))
        for _ in range(chaos_init_iter):
            ch = np.sin(np.pi * ch)
        x1 = col.lb[owner] + ch * (col.ub[owner] - col.lb[owner])
        x2 = col.lb[owner] + col.ub[owner] - x1
        both = np.concatenate([x1, x2])
        c = col.cost(both, np.concatenate([owner, owner]))
        pair = np.stack([c[: B * S].reshape(B, S), c[B * S:].reshape(B, S)], axis=1)
        pts = np.stack([x1.reshape(B, S, D), x2.reshape(B, S, D)], axis=1)
        flat_c = pair.reshape(B, 2 * S)
        keep = np.argsort(flat_c, axis=1, kind="stable")[:, :S]
        cost = np.take_along_axis(flat_c, keep, axis=1).ravel()
        x = np.take_along_axis(pts.reshape(B, 2 * S, D), keep[:, :, None], axis=1).reshape(-1, D)
    trials = np.zeros(B * S, dtype=int)
    everyone = np.arange(B * S)
    history = [col.best_cost.copy()]
    t = 0
    for t in range(1, max_iter + 1):
        if col.budget_left() < S:
            t -= 1
            break
        col.greedy(x, cost, trials, everyone, col.neighbour(x, everyone), unique=True)
        n_on = int(min(n_onlookers, col.budget_left()))
        if n_on > 0:
            fit = fitness(cost).reshape(B, S)
            prob = fit / fit.sum(axis=1, keepdims=True)  # eq. 2.87
            if algorithm == "abc":  # P_min ~ U(0, 1), eq. 2.99
                idx = col.choose_onlookers(prob, n_on, np.ones(B))
                cand = col.neighbour(x, idx)
            else:  # P_min ~ U(0, max P_i), eq. 2.102; search of eq. 2.93
                idx = col.choose_onlookers(prob, n_on, prob.max(axis=1))
                c2d = cost.reshape(B, S)
                top2 = np.argsort(c2d, axis=1, kind="stable")[:, :2]
                rows0 = np.arange(B) * S
                best, sub = x[rows0 + top2[:, 0]], x[rows0 + top2[:, 1]]
                w = w_min + (w_max - w_min) * t / max_iter  # eq. 2.94
                j, u, phi = col.draws(idx.size)
                psi = 2.0 * u - 1.0
                b = owner[idx]
                cand = x[idx]
                rows = np.arange(idx.size)
                xi, bj, sj = cand[rows, j], best[b, j], sub[b, j]
                vj = w * bj + c1 * phi * (bj - xi) + c2 * psi * (sj - xi)
                cand[rows, j] = np.clip(vj, col.lb[b, j], col.ub[b, j])
            col.greedy(x, cost, trials, idx, cand)
        col.scouts(x, cost, trials, limit, n_scouts)
        if algorithm == "iabc" and col.budget_left() >= chaos_length > 0:
            # chaotic search on the best source, eqs. 2.95-2.98
            c2d = cost.reshape(B, S)
            ib = np.arange(B) * S + np.argmin(c2d, axis=1)
            lam = (max_iter - t + 1) / max_iter
            ch = rng.random((B, D))
            cands = np.empty((chaos_length, B, D))
            for i in range(chaos_length):
                ch = 4.0 * ch * (1.0 - ch)
                cands[i] = (1 - lam) * x[ib] + lam * (col.lb + ch * (col.ub - col.lb))
            cands = cands.reshape(-1, D)
            cown = np.tile(np.arange(B), chaos_length)
            cc = col.cost(cands, cown).reshape(chaos_length, B)
            i_best = np.argmin(cc, axis=0)
            c_best = cc[i_best, np.arange(B)]
            better = c_best < cost[ib]
            x[ib[better]] = cands.reshape(chaos_length, B, D)[i_best, np.arange(B)][better]
            cost[ib[better]] = c_best[better]
        history.append(col.best_cost.copy())
    info = {"algorithm": algorithm, "limit": limit}
    if algorithm == "iabc":
        info.update(w_min=w_min, w_max=w_max, c1=c1, c2=c2, chaos_length=chaos_length)
    return (col.best_x, col.sign * col.best_cost, col.evals, col.sign * np.array(history).T,
            t, info)


def _single(algorithm, f, lower, upper, rng, **options):
    lb, ub = np.asarray(lower, dtype=float), np.asarray(upper, dtype=float)
    if lb.ndim != 1 or ub.ndim != 1:
        raise ValueError(f"lower and upper must be 1-D, got shapes {lb.shape} and {ub.shape}")
    x, val, evals, hist, t, info = _run_colonies(algorithm, lambda X, owner: f(X),
                                                 lb[None], ub[None], rng, **options)
    return OptimResult(x[0], float(val[0]), int(evals[0]), hist[0], t, info)


def abc(f, lower, upper, rng: np.random.Generator, *, n_employed: int = 25,
        n_onlookers: int = 25, n_scouts: int = 1, limit: int | None = None,
        max_iter: int = 100, max_evals: int | None = None, sense: str = "min") -> OptimResult:
    """Original Artificial Bee Colony (Karaboga), thesis section 2.3.1.

    Parameters
    ----------
    f : callable
        Batch objective: ``f(X)`` with X of shape (n, dim) returns n values.
    lower, upper : array_like
        Box bounds, one entry per dimension.
    rng : numpy.random.Generator
        Source of randomness; the same seed gives a bit-identical run.
    n_employed, n_onlookers, n_scouts : int
        Colony (Table 1.1: 25, 25, 1). The number of food sources equals n_employed.
    limit : int, optional
        Abandonment limit; eq. 1.1 (0.6 x dim x sources) by default.
    max_iter : int
        Cycles (Table 1.1: 100).
    max_evals : int, optional
        Stop before exceeding this many objective evaluations.
    sense : {"min", "max"}

    Returns
    -------
    OptimResult
    """
    return _single("abc", f, lower, upper, rng, n_employed=n_employed,
                   n_onlookers=n_onlookers, n_scouts=n_scouts, limit=limit,
                   max_iter=max_iter, max_evals=max_evals, sense=sense)


def iabc(f, lower, upper, rng: np.random.Generator, *, n_employed: int = 25,
         n_onlookers: int = 25, n_scouts: int = 1, limit: int | None = None,
         max_iter: int = 100, max_evals: int | None = None, sense: str = "min",
         w_min: float = 0.8, w_max: float = 1.0, c1: float = 1.0, c2: float = 0.5,
         chaos_length: int = 1, chaos_init_iter: int = 300) -> OptimResult:
    """The thesis's Improved Artificial Bee Colony (section 2.3.3, Algorithm 2).

    Differs from :func:`abc` in the chaotic + opposition-based initialisation
    (Algorithm 1), onlooker thresholds drawn from U(0, max P_i) (eq. 2.102), the onlooker
    search around the best and sub-best sources with growing inertia weight (eqs.
    2.93-2.94) and a chaotic search on the best source each cycle (eqs. 2.95-2.98). The
    defaults of the parameters the thesis leaves unstated are explained in the module
    docstring.

    Parameters
    ----------
    f, lower, upper, rng, n_employed, n_onlookers, n_scouts, limit, max_iter, max_evals, sense
        As for :func:`abc`.
    w_min, w_max : float
        Inertia weight range of eq. 2.94. [-]
    c1, c2 : float
        Weights of the best and sub-best terms of eq. 2.93. [-]
    chaos_length : int
        Chaotic candidates K per cycle (eq. 2.97; 1 as in section 1.4). [-]
    chaos_init_iter : int
        Iterations of the sinusoidal map in Algorithm 1. [-]

    Returns
    -------
    OptimResult
    """
    return _single("iabc", f, lower, upper, rng, n_employed=n_employed,
                   n_onlookers=n_onlookers, n_scouts=n_scouts, limit=limit,
                   max_iter=max_iter, max_evals=max_evals, sense=sense, w_min=w_min,
                   w_max=w_max, c1=c1, c2=c2, chaos_length=chaos_length,
                   chaos_init_iter=chaos_init_iter)


# ------------------------------------------------------------ applied to braking
ALGORITHMS = {"abc": abc, "iabc": iabc}
_ABC_OPTIONS = {"n_employed", "n_onlookers", "n_scouts", "limit", "max_iter", "max_evals"}
_BEE_OPTIONS = {"abc": _ABC_OPTIONS,
                "iabc": _ABC_OPTIONS | {"w_min", "w_max", "c1", "c2", "chaos_length",
                                        "chaos_init_iter"}}


def _ramp_reserve(problem, k_next, a_start, suffix):
    """Shortest distance of steps ``k_next``... after deceleration ``a_start``. [m]

    The fastest feasible continuation: each step at the highest deceleration the jerk limit
    allows after the previous one (the jerk-limited ramp towards a_max; the upper bound of
    :meth:`BrakingProblem.jerk_bounds`, written out for scalars on this hot path); once a step
    reaches a_max the rest are at a_max, ``suffix[j]`` = their distances from step j on.
    """
    a, total, c = float(a_start), 0.0, problem.jerk_limit
    for j in range(k_next, problem.n_steps):
        a_max = problem.a_upper[j]
        if a >= a_max:
            return total + suffix[j]
        a = min(a_max, 0.5 * (a + math.sqrt(a * a + 4 * c * problem.dv[j])))
        total += problem.dv2[j] / (2 * a)
    return total


def _step_bounds(problem, k, a_prev, used, suffix):
    """Distance bounds of step k given the previous deceleration and the distance used.

    Under a distance limit the upper bound keeps room for the rest of the run: at least the
    steps at a_max (``suffix[k + 1]``), and, where the jerk limit slows the ramp towards a_max
    after a gentle step, the jerk-limited ramp from that step's deceleration
    (:func:`_ramp_reserve`, by bisection on ds_k), so every later step stays feasible.
    """
    lo, hi = problem.jerk_bounds(k, a_prev)
    ds_lo, ds_hi = problem.dv2[k] / (2 * hi), problem.dv2[k] / (2 * lo)
    if problem.max_distance_m is not None:
        limit = problem.max_distance_m - used
        tol = 1e-9 * (1.0 + problem.max_distance_m)  # round-off of the distance sums
        cap = limit - suffix[k + 1]
        ds_hi = min(ds_hi, ds_lo if ds_lo - tol <= cap < ds_lo else cap)
        if problem.jerk_limit is not None and k + 1 < problem.n_steps and ds_hi >= ds_lo:

            def slack(ds):
                return limit - ds - _ramp_reserve(problem, k + 1, problem.dv2[k] / (2 * ds),
                                                  suffix)
            if slack(ds_hi) < 0:
                if slack(ds_lo) < -tol:
                    return ds_lo, ds_lo - 1.0  # empty: reported by the caller
                a_, b_ = ds_lo, ds_hi  # largest ds with slack >= 0 (ds_lo if only within tol)
                for _ in range(60):
                    mid = 0.5 * (a_ + b_)
                    a_, b_ = (mid, b_) if slack(mid) >= 0 else (a_, mid)
                ds_hi = a_
    return ds_lo, ds_hi


def _sequential(problem, algorithm, rng, options):
    """Thesis formulation: one decision variable (ds_k) per colony run, step after step.

    Step k's bounds depend on step k-1's deceleration (jerk) and on the distance used so
    far (distance limit). Scheduling: all steps are first solved at once as independent
    colonies over their *own* bounds (deceleration and coasting only); then, walking the
    steps in order, a step whose actual bounds differ from those (the jerk or distance limit
    binds) is solved again, alone, over its actual bounds. Every step thus gets one full
    colony run over exactly the bounds the sequential procedure gives it.
    """
    from .problem import InfeasibleBrakingError

    n = problem.n_steps

    def colony(steps, lo, hi):
        def f(x, owner):
            st = steps[owner]
            return problem.step_energy(problem.dv2[st] / (2 * x[:, 0]), steps=st)
        return _run_colonies(algorithm, f, np.asarray(lo)[:, None], np.asarray(hi)[:, None],
                             rng, sense="max", **options)

    all_steps = np.arange(n)
    own_lo, own_hi = problem.distance_bounds()
    x, _, evals, hist, _, _ = colony(all_steps, own_lo, own_hi)
    ds = x[:, 0].copy()
    history = hist.sum(axis=0)
    n_evals = int(evals.sum())
    ds_min_all = problem.distance(problem.a_upper)  # suffix[j]: steps j.. at a_max
    suffix = np.concatenate([np.cumsum(ds_min_all[::-1])[::-1], [0.0]])
    a_prev, used, resolved = problem.a0, 0.0, []
    for k in range(n):
        ds_lo, ds_hi = _step_bounds(problem, k, a_prev, used, suffix)
        if ds_hi < ds_lo - 1e-9 * (1 + used):  # beyond round-off of the distance sums
            raise InfeasibleBrakingError(
                f"step {k + 1} ({problem.v_start[k]:.3f} -> {problem.v_end[k]:.3f} m/s): after "
                f"{a_prev:.4f} m/s^2 and {used:.1f} m the jerk and distance limits leave "
                f"[{ds_lo:.3f}, {ds_hi:.3f}] m")
        if not (np.isclose(ds_lo, own_lo[k], rtol=1e-12, atol=0)
                and np.isclose(ds_hi, own_hi[k], rtol=1e-12, atol=0)):
            hi_k = max(ds_lo, min(ds_hi, own_hi[k]))
            xk, _, ek, hk, _, _ = colony(np.array([k]), [ds_lo], [hi_k])
            history += hk[0] - hist[k]
            n_evals += int(ek[0])
            ds[k] = xk[0, 0]
            resolved.append(k + 1)
        used += ds[k]
        a_prev = problem.dv2[k] / (2 * ds[k])
    return problem.decel(ds), history, n_evals, resolved


def _repair(problem, decel):
    """Project each row of decelerations onto the step and jerk bounds, first step first."""
    a = np.clip(decel, problem.a_lower, problem.a_upper)
    if problem.jerk_limit is None:
        return a
    prev = np.full(a.shape[0], problem.a0)
    for k in range(problem.n_steps):
        lo, hi = problem.jerk_bounds(k, prev)
        a[:, k] = np.clip(a[:, k], lo, hi)
        prev = a[:, k]
    return a


def joint_objective(problem, penalty_J_per_m: float = 1e5):
    """Batch objective of the joint formulation: step distances (P, n) -> energies (P,). [J]

    A candidate is repaired (:func:`_repair`) before it is scored, and a braking distance
    over ``problem.max_distance_m`` costs ``penalty_J_per_m`` joules per metre. Any
    optimiser can maximise it over ``problem.distance_bounds()``.
    """
    def f(x):
        a = _repair(problem, problem.decel(np.atleast_2d(x)))
        e = np.sum(problem.step_energy(a.T), axis=0)
        if problem.max_distance_m is not None:
            excess = np.maximum(problem.distance(a).sum(axis=1) - problem.max_distance_m, 0)
            e = e - penalty_J_per_m * excess
        return e
    return f


def joint_profile(problem, distances):
    """Decelerations of the repaired joint-mode candidate ``distances``. [m/s^2]"""
    return _repair(problem, problem.decel(np.atleast_2d(distances)))[0]


def _joint(problem, algorithm, rng, options, penalty_J_per_m):
    """All step distances in one vector; jerk by repair, distance limit by penalty."""
    ds_lo, ds_hi = problem.distance_bounds()
    res = ALGORITHMS[algorithm](joint_objective(problem, penalty_J_per_m), ds_lo, ds_hi, rng,
                                sense="max", **options)
    return joint_profile(problem, res.x), res.history, res.n_evals


def solve_bees(problem, algorithm: str = "iabc", seed=0, mode: str = "sequential",
               seeds=None, penalty_J_per_m: float = 1e5, **options):
    """Solve a braking problem with ABC or IABC.

    Parameters
    ----------
    problem : BrakingProblem
    algorithm : {"iabc", "abc"}
    seed : int or numpy.random.Generator
        Seed of ``numpy.random.default_rng``; the same seed gives a bit-identical result.
    mode : {"sequential", "joint"}
        ``"sequential"`` (thesis, eqs. 1.1-1.2: one variable per colony run) optimises the
        speed steps one after another, each step's bounds following from the previous
        step's deceleration through the jerk limit (the upper branch of the jerk interval,
        see :meth:`BrakingProblem.jerk_bounds`) and from the distance the later steps
        still need at full deceleration (so a distance limit is always met).
        ``"joint"`` optimises all step distances as one vector; a candidate is repaired
        by projecting each step, first to last, onto its deceleration and jerk bounds, and
        a distance beyond the limit costs ``penalty_J_per_m`` joules per metre.
    seeds : iterable of int, optional
        Run once per seed (e.g. ``range(5)``, as the thesis did) and return a
        :class:`SeedStudy` instead of one result.
    **options
        Passed to :func:`abc` / :func:`iabc` (``max_iter``, ``n_employed``, ``limit``...).

    Returns
    -------
    BrakingResult or SeedStudy
    """
    from .problem import BrakingProblem, BrakingResult

    if not isinstance(problem, BrakingProblem):
        raise TypeError(f"problem must be an aalrt.BrakingProblem, got {type(problem).__name__}")
    if not isinstance(algorithm, str) or algorithm not in ALGORITHMS:
        raise ValueError(f"algorithm must be one of {sorted(ALGORITHMS)}, got {algorithm!r}")
    if mode not in ("sequential", "joint"):
        raise ValueError(f"mode must be 'sequential' or 'joint', got {mode!r}")
    unknown = set(options) - _BEE_OPTIONS[algorithm]
    if unknown:
        raise TypeError(f"unknown option(s) {sorted(unknown)} for {algorithm}; allowed: "
                        f"{sorted(_BEE_OPTIONS[algorithm])}")
    penalty = float(check_nonnegative("penalty_J_per_m", penalty_J_per_m))
    if seeds is not None:
        seeds = check_seeds(seeds)
        return SeedStudy([solve_bees(problem, algorithm, s, mode, None, penalty, **options)
                          for s in seeds], seeds)
    if not isinstance(seed, np.random.Generator):
        seed = check_int("seed", seed, minimum=0)
    penalty_J_per_m = penalty
    rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
    extra = {}
    if mode == "sequential":
        decel, history, n_evals, resolved = _sequential(problem, algorithm, rng, options)
        extra["steps_resolved"] = resolved
    else:
        decel, history, n_evals = _joint(problem, algorithm, rng, options, penalty_J_per_m)
    opts = dict(options, algorithm=algorithm, seed=seed, mode=mode, n_evals=n_evals, **extra)
    return BrakingResult(problem, decel, algorithm, opts, history=history)


class SeedStudy:
    """Results of one problem solved with several seeds (the thesis ran five).

    Attributes
    ----------
    results : list of BrakingResult
    seeds : list
    energies_J : numpy.ndarray
    mean_J, worst_J, best_J, spread_J : float
        Mean, lowest, highest and max - min of the regenerated energy. [J]
    """

    def __init__(self, results, seeds):
        self.results = results
        self.seeds = seeds
        self.energies_J = np.array([r.energy_J for r in results])
        self.mean_J = float(self.energies_J.mean())
        self.worst_J = float(self.energies_J.min())
        self.best_J = float(self.energies_J.max())
        self.spread_J = self.best_J - self.worst_J

    @property
    def best(self):
        """The result with the highest energy."""
        return self.results[int(np.argmax(self.energies_J))]

    def __repr__(self) -> str:
        return (f"SeedStudy({len(self.results)} seeds: mean {self.mean_J / 1e6:.4f} MJ, "
                f"worst {self.worst_J / 1e6:.4f}, spread {self.spread_J / 1e3:.3f} kJ)")
