"""Energy-optimal driving of a whole run with regeneration: exact dynamic programming over
position, running-time targets through a Lagrange multiplier on time.

The problem
-----------
Drive one run of length L from standstill to standstill (or from ``v_start`` to ``v_end``,
each the nearest speed of the grid) in a running time T, minimising

    J = E_supply - E_used,   E_supply = W_traction / eta_t,
    E_used = E_aux,served + receptivity * (E_el - E_aux,served),

where W_traction is the traction work at the wheels, eta_t the vehicle's
``transfer_efficiency`` (eq. 2.41: the wheels get eta_t of the supply's power), E_el the
electrical energy the traction chain delivers while braking
(:func:`aalrt.physics.blending.regen_power` of the vehicle's ``regen_model``), of which the
auxiliary load takes its share first (:func:`aalrt.physics.blending.split_regen`): that share
saves supply energy
whatever the line's receptivity, the surplus goes to the line, where the fraction
``receptivity`` is used. The auxiliaries' own draw P_aux T depends on the running time only,
so at a given T it is a constant: it is left out of J (and of ``net_energy_J``) and reported
beside it (``aux_energy_J``). At ``receptivity=1`` J is the net energy of
:class:`aalrt.driving.run.RunResult` (traction supply minus all regenerated energy).

The method
----------
A distance grid s_i = i ds (i = 0..N, ds = L/N) and a speed grid v_j = j dv (j = 0..J,
v_J <= the line speed). A transition (an *edge*) from node (i, j) to node (i + k, j + d)
covers k ds at constant acceleration a = (v_b^2 - v_a^2) / (2 k ds); it implies the wheel
force F = M_ef a + R_b(v_mean) + R_g + R_c (running, grade and curve resistance, the track
ones averaged over the edge). F > 0 is traction, allowed up to the tractive effort at v_mean
(power and adhesion, :func:`aalrt.physics.traction.tractive_effort`) with a <= ``accel_limit``;
F < 0 is braking, allowed up to the deceleration limit, met by the electric brake up to
:func:`aalrt.physics.blending.electric_brake_limit` (electric first; all of it under
``"wang_rakha"``), the rest by friction; F = 0 within the grid's force resolution is
coasting, a = 0 is speed holding. The track (``segment.gradient_at``, ``radius_at`` with
:func:`aalrt.physics.resistance.curve_resistance`, ``speed_limit_at``; the run's constant
gradient and limit without a profile) is cut into sections of constant track at every breakpoint
(gradient, curvature piece -- a clothoid in pieces of at most 50 m at their mean curve
force, the deviation from it carried exactly as a potential in the speed coordinate
z = v^2 + 2 psi(s) / M_ef --, tunnel, speed limit: :mod:`aalrt.driving.track`); the distance
grid is uniform within each section with a node on every breakpoint, and no edge leaves
its section, so every edge is costed on the track as it is along it (a wheel force that
changes sign at a crest falls on two edges, traction and braking each at its own
efficiency). Tunnel resistance
(:func:`aalrt.physics.resistance.tunnel_resistance`) is part of the running resistance inside a
tunnel. A run of consecutive pieces each shorter than :data:`MERGE_STEPS` distance steps (a
profile sampled every metre) is joined into one section of at least that length, costed by
the DP on its pieces' mean track force (full traction planned on the largest, the electric
brake on the smallest, every sub-step feasible on every piece); the result then reports its
path costed on the pieces as they are, and the DP's own sum in
``options["dp_net_energy_J"]`` (``options["merged_sections"]`` counts such sections).

Each edge is costed on a speed lattice (:class:`_Lattice`: the speed grid's step cut into
parts of at most :data:`DV_FINE`, 0.01 m/s): sub-steps are bounded by lattice speeds (every
lattice interval; forces, limits and powers at each sub-step's mean speed, looked up once
per lattice speed), and the limit curves are built from lattice pieces of constant rate that
stay within the limits all along each piece, summed once, so that a curve from v_a to v_b
costs a difference of two cumulative sums. Every result carries the path re-costed by a fine
integration (:meth:`DrivingResult.recost`, 0.1 m, the track looked up at each step) beside
its reported energy (``summary()["recost_diff_pct"]``): within 0.05 % of the traction
energy on constant, stepped, sampled and smooth profiles (``tests/driving/test_driving_exact.py``,
``tests/driving/test_driving_recost.py``). The DP is the exact optimum over all trajectories made
of such edges (``tests/driving/test_driving.py`` checks it against brute force).

Why edges of several steps: with ds = 1 m and dv = 0.05 m/s, one speed step per distance step
at 19 m/s is an acceleration of v dv / ds = 0.97 m/s^2; coasting (0.02-0.03 m/s^2) and the
power-limited traction at top speed (0.28 m/s^2) are not on such a grid. A DP restricted to
one-step edges would fake coasting with speed holding (traction) and brake notches, and could
not accelerate past about 11 m/s. The edge set of speed level j therefore holds (a) every
speed change within reach over one distance step, (b) the natural coast (no force) over
d = 1..20 speed steps, the spans rounded up and down, so that coasting needs at most a
1/k-th of the running resistance from the brakes or the motors, (c) for speed changes of d
steps (a geometric set of d), the span of each limit curve rounded up -- full traction along
the tractive-effort curve, braking at the deceleration limit, the electric brake at its limit
(slowing, or gaining speed under it on a descent) -- so that the hold in the edge's limit
realisation is under one distance step (edges (b) and (c) up to :data:`LONG_SPAN` x
``max_span`` steps, so that a long coast or a long arc under a limit takes few edges, each
ending on grid speeds), and (d) one speed step over k = 2..``max_span``
distance steps (every k up to 12, then about 20 % apart; two speed steps over k = 3, 5), the
slow rates.

Each edge has three realisations, four below receptivity 1 (:data:`REALISATIONS`), and the DP
takes the best under the current multiplier: constant acceleration; the limit rate -- full
traction along the tractive-effort curve up to v_b and then holding v_b, or holding v_a and then
braking at the deceleration limit down to v_b (the Pontryagin arcs, so the minimum running time
is flat-out driving to within a fraction of a speed step); and the electric brake at its limit,
no friction (the arc the regeneration models favour: without it the DP mixes friction notches
with partial braking, 1-3 % dearer); and, at receptivity below 1, the electric brake at the
auxiliaries' power, P_el = P_aux (regenerated power up to the auxiliaries' draw is worth its
full value, beyond it only the receptivity: the cost's kink, which the optimum follows down a
descent; without it the DP was about 10 % of the traction energy dearer than the converged NLP
on the 2.767 degree descent at receptivity 0, on every grid). Forces, limits and powers are
evaluated on every lattice sub-step, and traction within the tractive effort is checked at both
ends of each sub-step too, so a long edge never exceeds the power limits at its fast end.

Running time: the Lagrangian J + lam T is minimised by one DP pass per multiplier lam; the
first multiplier comes from the same search on a grid 4x coarser in distance and speed
(:class:`_CoarseGuess`, 16x fewer nodes), then the bracket is closed by regula falsi in log(lam)
and by the hull (secant) method on the lower convex hull of (T, J) -- the multiplier analogue
of bisection. The hull's vertices alone would leave the path up to seconds short of the
target where the front is nearly straight (under physical blending it is, at the electric
brake's power limit), so every pass keeps its value function and its policy's time-to-go,
and :meth:`_Graph.deviations` searches the paths one edge away from the pass's optimum (the
base path up to a node, another edge, then the policy): the cheapest with time <= T, which
meets T to within ``time_tol_s`` (0.02 s) in nearly all runs. Weak duality bounds how much
better the true optimum at T could be: ``duality_gap_bound_J`` = J(path) - max over the
evaluated lam of [L(lam) - lam T] >= 0; the search stops when it is below ``gap_tol`` (0.005 %,
:data:`~aalrt.driving.search.GAP_TOL`)
of the larger of |J| and the kinetic energy at the top speed. Arriving early is feasible
(the train waits), so a path under T is a valid answer at T, and the bound covers the rest.
``time_penalty=mu`` minimises J + mu T directly (one point of the front per mu).

What is left out: the jerk limit. Carrying it would make the acceleration part of the state
(one more grid dimension, 20-50x the work). Its cost is small: each change of regime
(traction -> coast -> brake) takes |delta a| / J, about 0.5 s at J = 2 m/s^3, during which the
train runs at an intermediate rate; over the four switches of a run that is about 1-2 s of
blended driving and well under 1 % of the energy. The baseline CBR of the thesis brakes with
an instant onset too.
"""

from . import edge, envelope, graph, kernel, nlp, result, run, search, track
from .edge import N_LOW, N_SUB, V_LOW, edge_energy
from .envelope import GRID_M, flat_out, speed_envelope
from .graph import DV_FINE, DV_SUB, DV_SUB_HIGH, LONG_SPAN, MERGE_STEPS, REALISATIONS
from .nlp import optimal_run_nlp
from .result import REGIMES, DrivingResult
from .run import (
    ACCEL_LIMIT,
    RunResult,
    acceleration_phase,
    peak_speed,
    simulate_run,
)
from .search import (
    COSTING_TOL,
    LAM_MAX,
    LATE_TOL,
    CostingWarning,
    minimum_running_time,
    optimal_front,
    optimal_run,
    optimal_runs,
)

__all__ = [
    "ACCEL_LIMIT",
    "COSTING_TOL",
    "CostingWarning",
    "DV_FINE",
    "LONG_SPAN",
    "DV_SUB",
    "DV_SUB_HIGH",
    "DrivingResult",
    "GRID_M",
    "LAM_MAX",
    "LATE_TOL",
    "MERGE_STEPS",
    "N_LOW",
    "N_SUB",
    "REALISATIONS",
    "REGIMES",
    "RunResult",
    "V_LOW",
    "acceleration_phase",
    "edge",
    "edge_energy",
    "envelope",
    "flat_out",
    "graph",
    "kernel",
    "minimum_running_time",
    "nlp",
    "optimal_front",
    "optimal_run",
    "optimal_run_nlp",
    "optimal_runs",
    "peak_speed",
    "result",
    "run",
    "search",
    "simulate_run",
    "speed_envelope",
    "track",
]
