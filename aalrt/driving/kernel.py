"""Optional compiled inner loops of the optimal-driving DP (:class:`aalrt.driving.graph._Graph`).

The backward pass of :meth:`aalrt.driving.graph._Graph.solve` (and its policy's time-to-go) visits
every edge of every node: in numpy that is a few array operations per distance stage, whose
per-call overhead and temporaries dominate on long runs. Where numba is installed (the
``fast`` extra: ``pip install aalrt[fast]``) the same loops run compiled here, with each
pass's choice of every edge's best realisation (:func:`_best_mode`), the
constant-acceleration cost tables (:func:`_mode0_table`, split over :data:`THREADS` threads)
and the limit-curve ones (:func:`_limit_table`).
They do the same arithmetic in the same order -- one addition per edge, the first minimum on
ties, as ``numpy.argmin`` -- so the compiled and the numpy pass return the same value function
and policy bit for bit (``tests/driving/test_dp_kernel.py`` checks it where numba is
present).

The compiled path is used when numba imports and the environment variable ``AALRT_NUMBA`` is
not ``"0"`` (``AALRT_NUMBA=0`` forces the pure-numpy path, which stays the tested default
where numba is missing). The first call compiles (a few seconds; cached on disk after).
"""

from __future__ import annotations

import importlib.util
import os

import numpy as np

AVAILABLE = importlib.util.find_spec("numba") is not None
"""True where numba is installed (imported only when the compiled path is first used, so
that ``import aalrt`` does not pay for it). [-]"""

_JIT = {}  # the compiled kernels, made on first use; {"failed": exc} where numba is broken


def _load():
    """The compiled kernels (numba imported and the functions wrapped on first use), or
    None where numba cannot be imported."""
    if not _JIT:
        try:
            import numba
        except Exception as exc:  # installed but broken: the numpy path
            _JIT["failed"] = exc
            return None
        g = globals()
        # the helpers the kernels call must be numba functions when the kernels compile
        g["_pairwise"] = numba.njit(cache=True)(_pairwise_py)
        g["_segment_sum"] = numba.njit(cache=True)(_segment_sum_py)
        g["_rest"] = numba.njit(cache=True)(_rest_py)
        g["_hold"] = numba.njit(cache=True)(_hold_py)
        _JIT.update(backward=numba.njit(cache=True, nogil=True)(_backward),
                    limit_table=numba.njit(cache=True, nogil=True)(_limit_table),
                    best_mode=numba.njit(cache=True, nogil=True)(_best_mode),
                    time_to_go=numba.njit(cache=True, nogil=True)(_time_to_go),
                    mode0_table=numba.njit(cache=True, nogil=True)(_mode0_table))
    return None if "failed" in _JIT else _JIT


def enabled() -> bool:
    """Whether the DP uses the compiled loops: numba importable and ``AALRT_NUMBA`` != "0"."""
    return (AVAILABLE and os.environ.get("AALRT_NUMBA", "1").strip() != "0"
            and _load() is not None)


def backward(*args):
    """:func:`_backward`, compiled."""
    return _load()["backward"](*args)


def best_mode(*args):
    """:func:`_best_mode`, compiled."""
    return _load()["best_mode"](*args)


def time_to_go(*args):
    """:func:`_time_to_go`, compiled."""
    return _load()["time_to_go"](*args)


def limit_table(*args):
    """:func:`_limit_table`, compiled."""
    return _load()["limit_table"](*args)


THREADS = max(1, min(len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity")
                      else (os.cpu_count() or 1), 4))
"""Threads over which :func:`mode0_table` splits a large table (the kernel releases the GIL:
``nogil``); the cores this process may use, at most 4. ``AALRT_THREADS`` overrides it (1: one
thread). [-]"""

SPLIT_MIN = 20_000
"""Fewest sub-steps per thread for which :func:`mode0_table` splits a table (below it the
threads' start-up costs more than they save). [-]"""

_POOL = {}  # the thread pool of mode0_table, made on first use


def _threads() -> int:
    try:
        return max(1, int(os.environ.get("AALRT_THREADS", THREADS)))
    except ValueError:
        raise ValueError(f"AALRT_THREADS must be an integer >= 1, got "
                         f"{os.environ['AALRT_THREADS']!r}") from None


def mode0_table(*args):
    """:func:`_mode0_table`, compiled, its edges split over threads (:func:`_split_edges`)."""
    return _split_edges(_load()["mode0_table"], *args)


def _split_edges(fn, pa, pb, lo, i_lo, n_sub, B, w, L, a_e, *rest):
    """``fn`` (:func:`_mode0_table`) with its edges split over :data:`THREADS` threads in
    chunks of about equal numbers of sub-steps, each chunk writing its part of the outputs
    (every edge is costed on its own: the tables are the same bit for bit however they are
    split)."""
    cost_out, t_out = rest[-2], rest[-1]
    k = min(_threads(), int(n_sub.sum()) // SPLIT_MIN) if n_sub.size else 1
    if k <= 1:
        return fn(pa, pb, lo, i_lo, n_sub, B, w, L, a_e, *rest)
    from concurrent.futures import ThreadPoolExecutor

    pool = _POOL.get(k)
    if pool is None:
        pool = _POOL[k] = ThreadPoolExecutor(max_workers=k, thread_name_prefix="aalrt-dp")
    cum = np.cumsum(n_sub)
    cuts = np.r_[0, np.searchsorted(cum, cum[-1] * np.arange(1, k) / k), pa.size]
    jobs = [pool.submit(fn, *(x[a:b] for x in (pa, pb, lo, i_lo, n_sub)), B, w,
                        *(x[a:b] for x in (L, a_e)), *rest[:-2], cost_out[a:b], t_out[a:b])
            for a, b in zip(cuts[:-1], cuts[1:], strict=True) if b > a]
    for job in jobs:
        job.result()


def _backward(V, W, offset, counts, K, rows, rem, kmax, node_ok, masked, N, J, choice,
              lo, hi):
    """The backward pass: for i = N-1 .. 0 and every speed level j in the window
    lo[i] <= j <= hi[i], the edge e minimising W[rows[i], j, e] + V[i J + offset[j, e]] over
    the row's ``counts[j]`` edges (edges with K[j, e] > rem[i], leaving the section,
    excluded); V and ``choice`` filled in place (V inf, choice 0 outside the window)."""
    inf = float("inf")
    for i in range(N - 1, -1, -1):
        base = i * J
        r = rows[i]
        ri = rem[i]
        for j in range(lo[i]):
            V[base + j] = inf
        for j in range(hi[i] + 1, J):
            V[base + j] = inf
        for j in range(lo[i], hi[i] + 1):
            n = counts[j]
            if n == 0:
                V[base + j] = inf
                choice[i, j] = 0
                continue
            best = W[r, j, 0] + V[base + offset[j, 0]]
            if K[j, 0] > ri:
                best = inf
            arg = 0
            if ri >= kmax:  # no edge leaves the section here
                for e in range(1, n):
                    c = W[r, j, e] + V[base + offset[j, e]]
                    if c < best:
                        best = c
                        arg = e
            else:
                for e in range(1, n):
                    if K[j, e] <= ri:
                        c = W[r, j, e] + V[base + offset[j, e]]
                        if c < best:
                            best = c
                            arg = e
            V[base + j] = best
            choice[i, j] = arg
        if masked[i]:
            for j in range(J):
                if not node_ok[i, j]:
                    V[base + j] = inf


def _best_mode(C, T, lam, w_energy, keep, W_out, f_out, T_out):
    """Each edge's best realisation at the multiplier lam: over the realisations m of the
    cost and time tables C[m, j, e], T[m, j, e], the first minimum of w_energy C + lam T
    (w_energy C where lam is 0), as ``numpy.argmin`` over m; fills W_out (the minimum), f_out
    (its m) and, with ``keep``, T_out (its time)."""
    M, J, E = C.shape
    for j in range(J):
        for e in range(E):
            if lam != 0.0:
                best = w_energy * C[0, j, e] + lam * T[0, j, e]
            else:
                best = w_energy * C[0, j, e]
            arg = 0
            for m in range(1, M):
                if lam != 0.0:
                    x = w_energy * C[m, j, e] + lam * T[m, j, e]
                else:
                    x = w_energy * C[m, j, e]
                if x < best:
                    best = x
                    arg = m
            W_out[j, e] = best
            f_out[j, e] = arg
            if keep:
                T_out[j, e] = T[arg, j, e]


def _time_to_go(tpol, T, K, D, rows, choice, N, J, lo, hi):
    """The policy's time-to-go: tpol[i J + j] = T[rows[i], j, e] + tpol[next node], for the
    levels lo[i] <= j <= hi[i] of the pass's window (the others left as they are)."""
    for i in range(N - 1, -1, -1):
        r = rows[i]
        for j in range(lo[i], hi[i] + 1):
            e = choice[i, j]
            nxt = (i + K[j, e]) * J + j + D[j, e]
            tpol[i * J + j] = T[r, j, e] + tpol[nxt]


# ------------------------------------------------- the constant-acceleration tables
MODEL_CODES = {"physical": 0, "constant": 1}
"""Regeneration models whose constant-acceleration tables are compiled (the others use
``exp``, whose last bit may differ between numpy and LLVM: they stay on the numpy path)."""


def _pairwise(a, lo, n):
    """numpy's pairwise summation of a[lo:lo + n] (``numpy.add.reduce`` on a contiguous
    float64 array), operation for operation, so the sum is the same to the last bit."""
    if n < 8:
        res = 0.0
        for i in range(n):
            res += a[lo + i]
        return res
    if n <= 128:
        r0, r1, r2, r3 = a[lo], a[lo + 1], a[lo + 2], a[lo + 3]
        r4, r5, r6, r7 = a[lo + 4], a[lo + 5], a[lo + 6], a[lo + 7]
        i = 8
        while i < n - (n % 8):
            r0 += a[lo + i]
            r1 += a[lo + i + 1]
            r2 += a[lo + i + 2]
            r3 += a[lo + i + 3]
            r4 += a[lo + i + 4]
            r5 += a[lo + i + 5]
            r6 += a[lo + i + 6]
            r7 += a[lo + i + 7]
            i += 8
        res = ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))
        while i < n:
            res += a[lo + i]
            i += 1
        return res
    n2 = n // 2
    n2 -= n2 % 8
    return _pairwise(a, lo, n2) + _pairwise(a, lo + n2, n - n2)


def _segment_sum(a, lo, n):
    """``numpy.add.reduceat``'s sum of one segment: its first element plus the pairwise sum
    of the rest."""
    if n <= 1:
        return a[lo]
    return a[lo] + _pairwise(a, lo + 1, n - 1)


def _mode0_table(pa, pb, lo, i_lo, n_sub, B, w, L, a_e,
                 Rn, FTn, FEn, Rc, FTc, FEc, m, tf, tf_t, accel_limit, decel_limit,
                 has_friction, friction, eta_t, aux_power, receptivity, model, eta_r, p0,
                 c_const, wang_rakha, approx, tf_e, cost_out, t_out):
    """Realisation 0 (constant acceleration) of every edge pa -> pb (lattice indices) over
    L: :meth:`aalrt.driving.graph._Lattice.geometry` and ``_mode0_fast`` sub-step by sub-step, the
    same operations in the same order (the sums as ``numpy.add.reduceat``). Per edge: ``lo``
    the lower lattice index, ``i_lo`` the first bound of ``B`` strictly above it, ``n_sub``
    its sub-steps. ``approx`` (a merged section): every sub-step also within the limits
    under the track forces ``tf_t`` (traction) and ``tf_e`` (braking), as
    ``_Lattice._limits_ok``. Fills ``cost_out`` and ``t_out`` (inf where infeasible)."""
    inf = float("inf")
    tol = 1e-9
    up = 1.0 + tol
    n_c = Rc.size
    n_b = B.size
    n_max = 1
    for e in range(pa.size):
        n_max = max(n_max, n_sub[e])
    cbuf = np.empty(n_max)
    tbuf = np.empty(n_max)
    for e in range(pa.size):
        n = n_sub[e]
        le = L[e]
        a = a_e[e]
        p_a, p_b, e_lo = pa[e], pb[e], lo[e]
        e_hi = max(p_a, p_b)
        hold = p_a == p_b
        down = p_b < p_a
        va, vb = w[p_a], w[p_b]
        den = vb * vb - va * va
        # an infeasible edge costs inf whatever its sub-steps: the deceleration checked
        # first, and the sub-steps left at the first infeasible one
        ok = -a <= decel_limit + tol
        for q in range(n if ok else 0):
            b0 = e_lo if q == 0 else B[min(i_lo[e] + q - 1, n_b - 1)]
            b1 = e_hi if q == n - 1 else B[min(i_lo[e] + q, n_b - 1)]
            if down:
                uq, xq = w[b1], w[b0]
            else:
                uq, xq = w[b0], w[b1]
            frac = 1.0 if hold else (xq * xq - uq * uq) / den
            at_node = hold or (b1 - b0) % 2 == 0
            dd = le if hold else le * frac
            vsum = uq + xq
            dt = 2 * dd / vsum if vsum > 0 else inf
            if at_node:
                k = (b0 + b1) // 2
                f_t, f_lim = FTn[k], FEn[k]
            else:
                k = min((b0 + b1 - 1) // 2, n_c - 1)
                f_t, f_lim = FTc[k], FEc[k]
            r_b = 0.5 * (Rn[b0] + Rn[b1])  # the distance mean (graph._Lattice.mode0)
            force = m * a + r_b + tf
            trac = max(force, 0.0)
            brake = max(-force, 0.0)
            fin = dt < inf
            okq = (trac <= f_t * up + tol) and fin and not (force > 0 and a > accel_limit + tol)
            f_e = brake if wang_rakha else min(brake, f_lim)
            if has_friction:
                okq = okq and (brake - f_e <= friction * up)
            f = m * a + Rn[b0] + tf_t
            okq = okq and ((f <= FTn[b0] * up + tol) or (f <= 0))
            f = m * a + Rn[b1] + tf_t
            okq = okq and ((f <= FTn[b1] * up + tol) or (f <= 0))
            if approx and dd > 0:
                a_s = (xq * xq - uq * uq) / (2 * dd)
                f = m * a_s + r_b + tf_t
                okq = okq and (max(f, 0.0) <= f_t * up + tol) and not (
                    f > 0 and a_s > accel_limit + tol)
                if has_friction:
                    b_s = max(-(m * a_s + r_b + tf_e), 0.0)
                    fe_s = b_s if wang_rakha else min(b_s, f_lim)
                    okq = okq and (b_s - fe_s <= friction * up)
            # the energies with the force's sign change inside the sub-step
            # (aalrt.driving.edge.sign_split)
            spread = abs(Rn[b1] - Rn[b0])
            f_hi = force + 0.5 * spread
            f_lo = force - 0.5 * spread
            share = 1.0
            if f_lo < 0 and f_hi > 0:
                trac = f_hi * f_hi / (2 * spread)
                brake = -0.5 * f_lo
                share = -f_lo / spread
                f_e = brake if wang_rakha else min(brake, f_lim)
            if brake > 0 and not wang_rakha:  # the braking force's crossing of the
                # electric brake's limit (aalrt.driving.edge.limit_split)
                spread_e = abs(Rn[b1] - Rn[b0] + (FEn[b1] - FEn[b0]))
                excess = brake - f_lim
                x_hi = excess + 0.5 * spread_e
                x_lo = excess - 0.5 * spread_e
                if x_lo < 0 and x_hi > 0:
                    f_e = max(brake - x_hi * x_hi / (2 * spread_e), 0.0)
            vm = 0.5 * vsum
            if model == 0:
                p_el = max(eta_r * f_e * vm - (p0 if f_e * vm > 0 else 0.0), 0.0)
            else:
                p_el = c_const * f_e * vm
            aux = min(p_el, aux_power)
            used = aux + receptivity * (p_el - aux)
            cbuf[q] = trac * dd / eta_t - (used * (dt * share) if fin else 0.0)
            tbuf[q] = dt
            if not okq:
                ok = False
                break
        if ok:
            cost_out[e] = _segment_sum(cbuf, 0, n)
            t_out[e] = _segment_sum(tbuf, 0, n)
        else:
            cost_out[e] = inf
            t_out[e] = inf


# ------------------------------------------------------ the limit-curve tables
def _rest(length, dist):
    """``_Lattice._rest`` of one edge: the hold's length L - dist (0 where under 1e-9 L, or
    where dist is not finite)."""
    r = length - (dist if np.isfinite(dist) else 0.0)
    return r if r > 1e-9 * length else 0.0


def _hold(h_work, h_used, h_dt, h_ok, eta_t, p, r):
    """``_Lattice._hold_cost`` of one edge: (cost, time, ok) of holding lattice speed p
    over r metres (zero length: free)."""
    if r > 0:
        return (h_work[p] / eta_t - h_used[p]) * r, h_dt[p] * r, h_ok[p]
    return 0.0, 0.0, True


def _limit_table(pa, pb, L, tr_d, tr_b, tr_c, tr_t, de_d, de_b, de_c, de_t, n_el,
                 el_d, el_c, el_t, el_dn, el_up, ax_d, ax_c, ax_t, ax_dn, ax_up,
                 h_work, h_used, h_dt, h_ok, eta_t, cost_out, t_out):
    """Realisations 1, 2 and 3 of every edge pa -> pb (lattice indices) over L, as
    ``_Lattice.limit_modes`` element by element, the same operations in the same order.
    Row 0 of ``cost_out`` / ``t_out``: full traction then a hold, or a hold then the
    deceleration limit (the curves ``tr_*``, ``de_*``: cumulative distance, bad-piece
    count, cost, time). Rows 1 and, where ``n_el`` is 2, 2: the electric brake's limit
    (``el_*``) and the auxiliaries' power (``ax_*``; cumulative distance, cost, time and
    the bad-piece counts slowing and gaining), a hold before when slowing, after when
    gaining. The hold at lattice speed p costs (h_work[p] / eta_t - h_used[p]) per metre.
    inf where infeasible."""
    inf = float("inf")
    for e in range(pa.size):
        p_a, p_b, le = pa[e], pb[e], L[e]
        up, dn = p_b > p_a, p_b < p_a
        tol = le * (1 + 1e-12)
        hp = p_b if up else p_a  # the lattice speed held
        d_up = tr_d[p_b] - tr_d[p_a]
        d_dn = de_d[p_a] - de_d[p_b]
        ok = ((up and tr_b[p_b] == tr_b[p_a] and d_up <= tol)
              or (dn and de_b[p_a] == de_b[p_b] and d_dn <= tol))
        hc, ht, hok = _hold(h_work, h_used, h_dt, h_ok, eta_t, hp,
                            _rest(le, d_up if up else d_dn))
        if up:
            c, t = tr_c[p_b] - tr_c[p_a] + hc, tr_t[p_b] - tr_t[p_a] + ht
        else:
            c, t = de_c[p_a] - de_c[p_b] + hc, de_t[p_a] - de_t[p_b] + ht
        ok = ok and hok
        cost_out[0, e] = c if ok else inf
        t_out[0, e] = t if ok else inf
        lo, hi = min(p_a, p_b), max(p_a, p_b)
        for q in range(n_el):
            cd, cc, ct, bdn, bup = ((el_d, el_c, el_t, el_dn, el_up) if q == 0
                                    else (ax_d, ax_c, ax_t, ax_dn, ax_up))
            d_e = cd[hi] - cd[lo]
            ok = ((dn and bdn[hi] == bdn[lo]) or (up and bup[hi] == bup[lo])) and d_e <= tol
            hc, ht, hok = _hold(h_work, h_used, h_dt, h_ok, eta_t, hp, _rest(le, d_e))
            ok = ok and hok
            cost_out[q + 1, e] = cc[hi] - cc[lo] + hc if ok else inf
            t_out[q + 1, e] = ct[hi] - ct[lo] + ht if ok else inf


_pairwise_py, _segment_sum_py, _rest_py, _hold_py = _pairwise, _segment_sum, _rest, _hold
