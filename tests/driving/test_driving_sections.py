"""The DP's grid on profiles sampled every metre, and its full-traction edges on mixed track
(issue 18: the DP sat 4.1-4.5 % of the traction supply energy above the converged NLP on the
climb-level-descent profile of ``test_driving_recost.py``, not shrinking with the grid)."""

from __future__ import annotations

import numpy as np
import test_driving_recost as _P  # its profiles (tests/driving is on sys.path)

import aalrt
from aalrt.driving.graph import _Graph


def _section_bounds(g):
    return g.s[np.flatnonzero(np.diff(g.section)) + 1]


def test_constant_stretches_of_a_sampled_profile_are_one_section_each():
    # 1 m sections: each constant stretch (the level 850-1350 m: 500 equal pieces) was cut
    # into merged sections MERGE_STEPS steps long, along which no edge could coast
    g = _Graph(aalrt.Vehicle.aalrt(regen_model="constant"), _P.climb_level_descent_segment(),
               2.0, 0.1, 1.0, 48)
    b = _section_bounds(g)
    for lo, hi in ((0.0, 200.0), (350.0, 700.0), (850.0, 1350.0), (1500.0, 1850.0),
                   (2000.0, 2400.0)):
        inside = b[(b > lo + 1e-6) & (b < hi - 1e-6)]
        assert inside.size == 0, f"section bounds inside the constant stretch {lo}-{hi} m: {inside}"
    assert not g.merged[g.section[np.searchsorted(g.s, 1000.0) - 1]]


def test_full_traction_on_the_level_of_a_run_with_a_descent_has_no_holds():
    # the same shape with constant pieces (no merging): full traction on the level was
    # planned only on the descent's curve (the most favourable track force), so the start
    # accelerated with holds (10.6 % of its first 200 m at 4 m / 0.2 m/s) and the run cost
    # 12.645 MJ against 12.464 MJ with edges on every track force's curve
    grad = np.array([[0, 0], [275, 20], [775, 0], [1425, -20], [1925, 0]], dtype=float)
    seg = _P._segment("steps", 2400.0, np.c_[grad[:, 0], _P._deg(grad[:, 1])])
    veh = aalrt.Vehicle.aalrt(regen_model="constant")
    res = aalrt.optimal_run(veh, seg, running_time_s=162.0, receptivity=1.0, ds=4.0, dv=0.2)
    st = res.steps
    first = st.s_start < 200.0
    held = float((st.s_end - st.s_start)[first & (st.regime == "hold")].sum())
    assert held < 0.02 * 200.0, f"{held:.1f} m of the first 200 m held under full traction"
