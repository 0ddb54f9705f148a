"""The DC load flow (aalrt.supply.loadflow) against an independently written solver, under both
conductor models; the two-track model by hand; track inference; the settings that cannot give
an accurate result; the AALRT network file; the exchange model's receptivity.

The independent solver (``_independent_step``) shares no code with the package: per step it
builds the explicit graph (one chain per track, substations on track 0 joined to a tap on track
1 by the model's cross-bond R_MIN), writes every device law as it is specified in the module
docstring (diode with its G_OFF leakage, constant power above U_min1 and constant resistance
below, curtailment: held at U_max1 injecting at most q / U_max1) and solves the whole
system on dense matrices: Newton for each set of modes (diodes on or off, trains curtailing or
not), then the most violated mode flipped, one at a time, until none is violated.
"""

import warnings

import numpy as np
import pytest
import yaml

from aalrt import supply as S
from aalrt.io.line import Line
from aalrt.supply.loadflow import G_OFF, R_MIN, LoadFlowWarning, infer_track
from aalrt.supply.network import REFERENCE_HEADWAYS_S

P = 300e3  # W, a train's regenerative peak order of magnitude


def _net(positions=(0.0, 2000.0), length=2000.0, **kw):
    subs = tuple(S.Substation(f"SS{i}", x) for i, x in enumerate(positions))
    return S.Network(subs, length, **kw)


# ------------------------------------------------------------------ independent solver
def _independent_step(p, x, trk, net):
    """Node voltages of one step on the explicit graph (module docstring).

    Returns (train voltages (S,), substation output currents (n_sub,)).
    """
    vmax, vmin = net.max_voltage, net.min_voltage
    r = net.ohm_per_m
    subs = net.substations
    two = net.conductors == "two-track"
    n_sub, S_ = len(subs), len(p)
    # nodes: substations 0..n_sub-1, trains n_sub.., taps on track 1 after them
    n_nodes = n_sub + S_ + (n_sub if two else 0)
    # (position, rank, node): where nodes coincide the model puts the substation (or its tap)
    # first, then the trains in slot order, each joined to the next by R_MIN
    chains = {0: [(s.position_m, 0, k) for k, s in enumerate(subs)], 1: []}
    if two:
        chains[1] = [(s.position_m, 0, n_sub + S_ + k) for k, s in enumerate(subs)]
    for j in range(S_):
        chains[int(trk[j]) if two else 0].append((x[j], 1, n_sub + j))
    L = np.zeros((n_nodes, n_nodes))

    def branch(i, j, g):
        L[i, i] += g
        L[j, j] += g
        L[i, j] -= g
        L[j, i] -= g

    for c in chains.values():
        c.sort()
        for (xa, _, a), (xb, _, b) in zip(c[:-1], c[1:], strict=True):
            branch(a, b, 1.0 / max(r * (xb - xa), R_MIN))
    if two:
        for k in range(n_sub):
            branch(k, n_sub + S_ + k, 1.0 / R_MIN)
    E = np.array([s.no_load_voltage for s in subs])
    Rs = np.array([s.internal_resistance for s in subs])
    tn = n_sub + np.arange(S_)  # train nodes

    def solve_modes(on, curt):
        """Newton on the smooth system of one set of modes; curtailing nodes held at vmax."""
        V = np.full(n_nodes, E.mean())
        V[tn[curt]] = vmax
        free = np.ones(n_nodes, bool)
        free[tn[curt]] = False
        for _ in range(100):
            inj = np.zeros(n_nodes)
            dinj = np.zeros(n_nodes)
            vs = V[:n_sub]
            gs = np.where(on, 1 / Rs, G_OFF)
            inj[:n_sub], dinj[:n_sub] = gs * (E - vs), -gs
            v = V[tn]
            hi = v >= vmin
            draw = p > 0
            with np.errstate(divide="ignore", invalid="ignore"):
                i_t = np.where(draw, np.where(hi, -p / v, -p * v / vmin**2), -p / v)
                d_t = np.where(draw, np.where(hi, p / v**2, -p / vmin**2), p / v**2)
            i_t = np.where(p == 0, 0.0, i_t)
            d_t = np.where(p == 0, 0.0, d_t)
            inj[tn], dinj[tn] = i_t, d_t
            f = L @ V - inj
            Jm = L - np.diag(dinj)
            dV = np.zeros(n_nodes)
            dV[free] = np.linalg.solve(Jm[np.ix_(free, free)], -f[free])
            V = V + dV
            if np.abs(dV).max() < 1e-12 * vmax:
                break
        inj_net = L @ V  # what each node injects into the line
        return V, inj_net

    on = np.ones(n_sub, bool)
    curt = np.zeros(S_, bool)
    seen = set()
    for _ in range(200):
        V, inj = solve_modes(on, curt)
        # violations of each mode (a positive number: how far out)
        viol = {}
        vs = V[:n_sub]
        for k in range(n_sub):
            if on[k] and vs[k] > E[k] * (1 + 1e-9):
                viol[("s", k)] = vs[k] - E[k]
            if not on[k] and vs[k] < E[k] * (1 - 1e-9):
                viol[("s", k)] = E[k] - vs[k]
        for j in range(S_):
            if p[j] < 0 and not curt[j] and V[tn[j]] > vmax * (1 + 1e-12):
                viol[("t", j)] = V[tn[j]] - vmax
            if curt[j] and inj[tn[j]] * vmax > -p[j] * (1 + 1e-9):
                viol[("t", j)] = (inj[tn[j]] * vmax + p[j]) / vmax
        if not viol:
            break
        key = (tuple(on), tuple(curt))
        assert key not in seen, "independent solver cycles"
        seen.add(key)
        kind, k = max(viol, key=viol.get)
        if kind == "s":
            on[k] = not on[k]
        else:
            curt[k] = not curt[k]
    else:
        raise RuntimeError("independent solver: modes did not settle")
    vs = V[:n_sub]
    return V[tn], np.where(on, 1 / Rs, G_OFF) * (E - vs)


def _compare(tp, net, track=None):
    lf = S.load_flow(tp, net, tol=1e-9, track=track)
    assert lf.converged.all() and not lf.warnings
    trk = lf.track
    worst_v, worst_i, worst_floating = 0.0, 0.0, 0.0
    for k in range(tp.n_steps):
        act = tp.active[k]
        v, isub = _independent_step(tp.power_W[k, act], tp.position_m[k, act], trk[k, act], net)
        dv = np.max(np.abs(v / lf.train_voltage[k, act] - 1), initial=0)
        i_lf = lf.substation_W[k] / lf.substation_voltage[k]
        if (isub > 1e-3).any():
            worst_v = max(worst_v, dv)
            worst_i = max(worst_i, np.max(np.abs(isub - i_lf)))
        else:  # every rectifier blocks: only the 1 uS leakages tie the line down
            worst_floating = max(worst_floating, dv)
    # where every rectifier blocks the nodal matrix is ill-conditioned (shunts of 1e-6 S
    # against links of 1e7 S): the three linear solvers of the package differ by ~1e-8 there
    assert worst_floating < 1e-7
    return lf, worst_v, worst_i


@pytest.mark.parametrize("conductors", ["single", "two-track"])
def test_load_flow_equals_an_independent_solver(conductors):
    """Random trains (drawing, regenerating beyond what the line takes, on either track) on a
    three-substation line: every pantograph voltage equal to 1e-8 relative, every substation
    current to 1e-3 A (1e-8 x 825 V / R_s = 4e-4 A is what a 1e-8 voltage error moves); at steps
    where every rectifier blocks, to 1e-7 (``_compare``)."""
    rng = np.random.default_rng(11)
    T, n = 120, 6
    p = rng.uniform(-1.5 * P, 1.5 * P, (T, n))
    p[rng.uniform(size=(T, n)) < 0.1] = 0.0
    x = rng.uniform(0, 4000, (T, n))
    net = _net((0.0, 1500.0, 4000.0), 4000.0, catenary_ohm_per_km=0.06, rail_ohm_per_km=0.0175,
               conductors=conductors)
    trk = rng.integers(0, 2, (T, n))
    lf, dv, di = _compare(S.TrainPowers.from_arrays(p, x), net, track=trk)
    assert dv < 1e-8 and di < 1e-3
    led = lf.ledger()
    assert led["regen_wasted_J"] > 0.01 * led["regen_offered_J"]  # curtailment is exercised
    assert lf.curtailed.any() and (lf.substation_W < 1).any()  # and blocking diodes


def test_load_flow_equals_an_independent_solver_on_an_aalrt_hour():
    """The real case: the first hour of a 6-min CBR day on the AALRT network (nine substations,
    two tracks, each train's track from its direction of motion), every 4th step."""
    import aalrt

    prof = S.LineProfiles.from_line(aalrt.Vehicle.aalrt(), driving="cbr")
    tt = S.Timetable.regular(prof, 360.0, 30.0, 3600.0)
    tp = S.train_powers(tt, dt=1.0)
    sub = S.TrainPowers(tp.t0, tp.dt, tp.power_W[::4], tp.traction_W[::4], tp.regen_W[::4],
                        tp.aux_W[::4], tp.position_m[::4], tp.active[::4], tp.slot_of_train)
    net = S.Network.aalrt(prof.length_m)
    assert net.conductors == "two-track"
    lf, dv, di = _compare(sub, net, track=infer_track(tp)[::4])
    assert dv < 1e-8 and di < 1e-3
    assert lf.ledger()["regen_offered_J"] > 0 and (lf.track == 1).any()


def test_three_linear_solvers_agree_under_both_models():
    rng = np.random.default_rng(3)
    T, n = 60, 5
    tp = S.TrainPowers.from_arrays(rng.uniform(-P, P, (T, n)), rng.uniform(0, 3000, (T, n)))
    trk = rng.integers(0, 2, (T, n))
    for cond in ("single", "two-track"):
        net = _net((0.0, 1200.0, 3000.0), 3000.0, conductors=cond).reversible(at=["SS2"])
        a, b, c = (S.load_flow(tp, net, method=m, track=trk, tol=1e-8)
                   for m in ("thomas", "banded", "sparse"))
        # LAPACK/SuperLU pivot differently from the block elimination: round-off ~1e-9 V
        np.testing.assert_allclose(a.train_voltage, b.train_voltage, rtol=1e-9)
        np.testing.assert_allclose(a.train_voltage, c.train_voltage, rtol=1e-9)


# ---------------------------------------------------------------- two-track by hand
def test_two_trains_on_different_tracks_exchange_through_the_substation():
    """One substation at 0 m, a train regenerating q on track 0 and one drawing p = q on track 1,
    both at L. Single conductor: one node, they exchange without loss. Two tracks: the current
    runs back along track 0 to the substation and out along track 1 (each a loop of r L): the
    node voltages of the load flow must satisfy, by hand, each train's power V I = q, KCL at the
    substation, and losses R (I_0^2 + I_1^2)."""
    L, q = 2000.0, 200e3
    tp = S.TrainPowers.from_arrays(np.array([[-q, q]]), np.array([[L, L]]))
    single = S.load_flow(tp, S.Network((S.Substation("SS", 0.0),), L, 0.06, 0.0175))
    assert single.loss_W[0] < 1e-6 * q and single.substation_W[0, 0] < 1e-6 * q
    two = S.load_flow(tp, S.Network((S.Substation("SS", 0.0),), L, 0.06, 0.0175,
                                    conductors="two-track"), track=np.array([[0, 1]]), tol=1e-10)
    R = 0.0775e-3 * L  # one track's loop
    v0, v1 = two.train_voltage[0]
    vs = two.substation_voltage[0, 0]
    i0 = (v0 - vs) / R  # from the regenerating train to the substation
    i1 = (vs - v1) / (R + R_MIN)  # from the substation through the cross-bond to train 1
    i_sub = (825.0 - vs) / 0.02 if vs < 825 else G_OFF * (825.0 - vs)
    # rel 1e-8: currents from voltage differences over R = 0.155 ohm, the voltages good to
    # ~1e-7 V (round-off next to the 1e7 S cross-bond)
    assert i0 + i_sub == pytest.approx(i1, rel=1e-8)  # KCL at the substation
    assert v0 * i0 == pytest.approx(q, rel=1e-8) and v1 * i1 == pytest.approx(q, rel=1e-8)
    assert two.loss_W[0] == pytest.approx(R * i0**2 + (R + R_MIN) * i1**2, rel=1e-8)
    assert two.loss_W[0] > 1e3  # what the single conductor misses entirely


def test_two_track_energy_balance_and_its_losses_exceed_the_equivalent():
    """Per-track 0.0775 ohm/km against the equivalent 0.04 ohm/km (the file's values): on random
    trains the two-track line loses more, and its balance closes at every step."""
    rng = np.random.default_rng(5)
    T, n = 300, 8
    tp = S.TrainPowers.from_arrays(rng.uniform(-P, 1.5 * P, (T, n)),
                                   rng.uniform(0, 4000, (T, n)))
    subs = (0.0, 2000.0, 4000.0)
    two = S.load_flow(tp, _net(subs, 4000.0, catenary_ohm_per_km=0.06, rail_ohm_per_km=0.0175,
                               conductors="two-track"), track=rng.integers(0, 2, (T, n)))
    one = S.load_flow(tp, _net(subs, 4000.0, catenary_ohm_per_km=0.03, rail_ohm_per_km=0.01))
    np.testing.assert_array_less(np.abs(two.balance_W()), 1e-6 * np.abs(tp.power_W).sum(1))
    assert two.ledger()["line_loss_J"] > 1.2 * one.ledger()["line_loss_J"]


# ------------------------------------------------------------------- track inference
def _exact_track(tt, tp):
    """The track of every slot from the timetable (forward 0, reverse 1), as train_powers
    lays the trips into slots."""
    prof = tt.profiles
    out = np.zeros(tp.power_W.shape, np.int8)
    for trip in tt.trips():
        d = trip["direction"]
        runs = prof.runs[d][trip["first"]:trip["first"] + len(trip["departure"])]
        start = float(trip["departure"][0])
        end = float(trip["departure"][-1] + runs[-1].duration)
        j0 = max(int(np.floor((start - tp.t0) / tp.dt)), 0)
        j1 = min(int(np.ceil((end - tp.t0) / tp.dt)), tp.n_steps)
        out[j0:j1, tp.slot_of_train[trip["train"]]] = 0 if d == "forward" else 1
    return out


def _profiles(aux=5e3):
    runs = {d: [S.RunTrace.synthetic(f"{d}{k}", [P, 20e3, -P], [20, 20, 20], 1000.0)
                for k in range(2)] for d in ("forward", "reverse")}
    return S.LineProfiles.synthetic(["A", "B", "C"], [0, 1000, 2000], runs["forward"],
                                    runs["reverse"], aux)


@pytest.mark.parametrize("headway, offset", [(120.0, 40.0), (150.0, None), (300.0, 0.0)])
def test_track_from_motion_equals_the_timetables(headway, offset):
    tt = S.Timetable.regular(_profiles(), headway_s=headway, dwell_s=15, span_s=1800,
                             offset_s=offset)
    tp = S.train_powers(tt, dt=1.0)
    exact = _exact_track(tt, tp)
    assert (exact == 1).any() and (exact == 0).any()
    np.testing.assert_array_equal(np.where(tp.active, infer_track(tp), 0),
                                  np.where(tp.active, exact, 0))


def test_static_synthetic_trains_are_on_track_zero():
    tp = S.TrainPowers.from_arrays(np.full((4, 2), P), np.array([[100.0, 900.0]]))
    assert (infer_track(tp) == 0).all()


# ------------------------------------------------------------------------- settings
def _day():
    rng = np.random.default_rng(2)
    return S.TrainPowers.from_arrays(rng.uniform(-P, P, (200, 5)), rng.uniform(0, 2000, (200, 5)))


@pytest.mark.parametrize("kw, match", [
    (dict(max_iter=0), r"max_iter must be an integer >= 1, got 0"),
    (dict(max_iter=2.5), r"max_iter must be an integer >= 1, got 2.5"),
    (dict(tol=0), r"tol must be finite and > 0 \[V\], got 0: .*no step ever converges"),
    (dict(tol=-1e-3), r"tol must be finite and > 0"),
    (dict(tol=float("nan")), r"tol must be finite and > 0"),
    (dict(method="lu"), r"method must be one of \('thomas', 'banded', 'sparse'\), got 'lu'"),
    (dict(workers=0), r"workers must be an integer >= 1, got 0"),
])
def test_settings_that_cannot_give_a_result_are_refused(kw, match):
    with pytest.raises(ValueError, match=match):
        S.load_flow(_day(), _net(), **kw)


def test_one_iteration_is_flagged_with_what_it_misstates():
    """max_iter=1 used to report receptivity 0.9999, flagged only in a ledger field: now a
    warning names max_iter and the share of the regeneration in the unsettled steps."""
    tp = _day()
    ok = S.load_flow(tp, _net())
    assert not ok.warnings
    with pytest.warns(LoadFlowWarning, match=r"load_flow\(max_iter=1, .*steps did not settle"):
        one = S.load_flow(tp, _net(), max_iter=1)
    assert one.warnings and "raise max_iter" in one.warnings[0]
    assert one.ledger()["unconverged_steps"] > 0
    # the warning is not a formality: the one-iteration receptivity is far off
    assert abs(one.ledger()["receptivity"] - ok.ledger()["receptivity"]) > 0.05


def test_a_loose_tolerance_is_flagged_by_the_power_mismatch():
    """tol = 50 V lets steps stop after one move below 50 V: the trains then exchange powers
    other than they asked for, which the warning names (with tol)."""
    tp = _day()
    with pytest.warns(LoadFlowWarning, match=r"load_flow\(tol=50\).*lower tol"):
        loose = S.load_flow(tp, _net(), tol=50.0)
    ok = S.load_flow(tp, _net())
    assert ok.ledger()["power_mismatch_J"] < 1e-9 * ok.ledger()["demand_J"]
    assert loose.ledger()["power_mismatch_J"] > 1e-6 * ok.ledger()["demand_J"]


def test_bad_track_is_refused():
    tp = _day()
    net = _net(conductors="two-track")
    with pytest.raises(ValueError, match=r"track must be 0 or 1 at every step, got \[2\]"):
        S.load_flow(tp, net, track=np.full(tp.power_W.shape, 2))
    with pytest.raises(ValueError, match=r"track must have the shape"):
        S.load_flow(tp, net, track=np.zeros((3, 3)))


# ------------------------------------------------------------------- the network file
def test_aalrt_network_file_loads_with_assumed_values():
    net = S.Network.aalrt(16222.0)
    assert len(net.substations) == 9 and net.max_voltage == 900 and net.min_voltage == 500
    assert net.conductors == "two-track"
    assert net.ohm_per_m == pytest.approx((0.06 + 0.0175) * 1e-3)  # one track's loop
    old = S.Network.aalrt(16222.0, conductors="single")
    assert old.conductors == "single" and old.ohm_per_m == pytest.approx(0.04e-3)
    assert net.positions.min() == 0 and net.positions.max() == 16222.0
    gaps = np.diff(np.sort(net.positions))
    assert 1700 < gaps.min() and gaps.max() < 2500  # ~2 km apart


def test_every_substation_sits_at_the_station_it_names():
    """The file's positions are the chainages of the named stations (Table A.1 summed); the
    file of issue 13 had three names one station off."""
    line = Line.aalrt()
    chain = dict(zip(line.stations, np.r_[0.0, np.cumsum(line.table.distance_m)[:-1]],
                     strict=False))
    for s in S.Network.aalrt().substations:
        assert s.name in chain, s.name
        assert s.position_m == pytest.approx(chain[s.name]), s.name


def test_reference_headways_agree_with_the_file():
    raw = yaml.safe_load((S.Network.aalrt().source and open(S.Network.aalrt().source)).read())
    ref = raw["reference_headways_s"]
    assert ref["planned"] == REFERENCE_HEADWAYS_S["planned"] == 180
    assert ref["design"] == REFERENCE_HEADWAYS_S["design"] == 360
    assert tuple(ref["service_2024"]) == REFERENCE_HEADWAYS_S["service_2024"] == (1200, 1500)


def _write(tmp_path, edit):
    raw = yaml.safe_load(open(S.Network.aalrt().source).read())
    edit(raw)
    path = tmp_path / "net.yaml"
    path.write_text(yaml.safe_dump(raw))
    return path


@pytest.mark.parametrize("edit, match", [
    (lambda r: r["substations"].append({"name": "Depot", "position_m": -300}),
     r"net.yaml: substation 'Depot' at -300 m lies outside the line \[0, 16222\] m"),
    (lambda r: r["substations"].append({"name": "Nowhere", "position_m": float("nan")}),
     r"net.yaml: substations\[9\] .*'Nowhere'.*position_m must be a finite chainage"),
    (lambda r: r["substations"].append({"name": "Far", "position_m": 20000}),
     r"net.yaml: substation 'Far' at 20000 m lies outside the line \[0, 16222\] m"),
    (lambda r: r["substations"].append({"name": "CMC-2", "position_m": 2000}),
     r"net.yaml: substation names must be unique, \['CMC-2'\]"),
    (lambda r: r["substations"][1].update(positon_m=5), r"substations\[1\] \('CMC-2'\): unknown "
     r"key\(s\) \['positon_m'\]"),
    (lambda r: r["substations"][1].pop("position_m"), r"substations\[1\].*missing field "
     r"'position_m'"),
    (lambda r: r["substations"][1].update(position_m="far"), r"substations\[1\]"),
    (lambda r: r.update(substation=[]), r"unknown key\(s\) \['substation'\]"),
    (lambda r: r["conductors"].update(model="three-rail"), r"conductors model must be one of"),
    (lambda r: r["conductors"]["per_track"].pop("rail_ohm_per_km"),
     r"conductors.per_track: missing field 'rail_ohm_per_km'"),
    (lambda r: r["conductors"]["per_track"].update(catenary_ohm_per_km=-1),
     r"catenary_ohm_per_km must be finite and >= 0"),
])
def test_bad_network_files_name_the_file_and_the_entry(tmp_path, edit, match):
    path = _write(tmp_path, edit)
    with pytest.raises(ValueError, match=match):
        S.Network.from_yaml(path, 16222.0 if "Far" in match else None)


def test_unknown_conductor_model_in_code_is_refused():
    with pytest.raises(ValueError, match=r"conductors must be one of \('two-track', 'single'\)"):
        _net(conductors="double")


# -------------------------------------------------------------------- the exchange model
def test_exchange_receptivity_never_rises_as_the_efficiency_falls():
    """Demand-limited steps made the old definition (taken = used / eta) rise as eta fell
    (51.4 % at 0.9 against 50.3 % at 1.0 on the AALRT day). The receptivity is now the share
    delivered, non-decreasing in eta; the share taken is kept, named, and still shows the
    old non-monotone behaviour on these data."""
    rng = np.random.default_rng(4)
    T, n = 500, 6
    p = rng.uniform(-P, 0.6 * P, (T, n))  # mostly demand-limited
    tp = S.TrainPowers.from_arrays(p, rng.uniform(0, 2000, (T, n)))
    net = _net((0.0, 1000.0, 2000.0))
    etas = np.linspace(0.5, 1.0, 11)
    rec = [S.energy_exchange(tp, net, eta)["receptivity"] for eta in etas]
    taken = [S.energy_exchange(tp, net, eta)["receptivity_injected"] for eta in etas]
    assert np.all(np.diff(rec) >= -1e-15)
    assert np.diff(rec).max() > 0.005  # it does depend on eta
    assert taken[0] > taken[-1]  # the old definition rewards losses here
    ex = S.energy_exchange(tp, net, 0.9)
    assert ex["receptivity"] == ex["receptivity_effective"] == pytest.approx(
        ex["regen_absorbed_by_trains_J"] / ex["regen_offered_J"])
    assert ex["receptivity_injected"] == pytest.approx(
        ex["regen_injected_J"] / ex["regen_offered_J"])


def test_load_flow_ledger_names_its_receptivity():
    lf = S.load_flow(_day(), _net())
    led = lf.ledger()
    assert led["receptivity"] == led["receptivity_injected"]
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        S.load_flow(_day(), _net())  # an accurate result warns of nothing


def test_store_step_the_line_takes_but_for_the_leakage_settles():
    """The first 400 s of a 10-min CBR day with 5 kWh stores (AALRT network): at step 166 one
    train offers 44.86 kW and the stores, at the powers their energy allows (second pass), take
    all of it but 0.24 W after the line losses, while the nine blocking diodes' leakage (G_OFF)
    absorbs 0.61 W at 900 V. Held at U_max1 the train had to inject 0.37 W more than it offers
    and was released; released, nothing fixed the voltage and it was held again: the step never
    settled (a LoadFlowWarning in notebook 10's store study). A clamped train may now feed the
    leakage beyond its offer: the step settles, and the excess is at most that leakage."""
    import aalrt

    prof = S.LineProfiles.from_line(aalrt.Vehicle.aalrt(), driving="cbr")
    tt = S.Timetable.regular(prof, 600.0, 30.0, 1800.0)
    tp = S.train_powers(tt, dt=1.0, t_end=400.0)
    net = S.Network.aalrt(prof.length_m).with_storage(5 * 3.6e6)
    with warnings.catch_warnings():
        warnings.simplefilter("error", LoadFlowWarning)
        lf = S.load_flow(tp, net)
    assert lf.converged.all()
    excess = np.where(lf.curtailed, -lf.train_power_W - np.maximum(-lf.requested_W, 0), 0.0)
    leak_at_umax = len(net.substations) * G_OFF * (net.max_voltage - 825.0) * net.max_voltage
    assert excess.max() <= leak_at_umax
    assert lf.curtailed[166].any()  # the step of the old cycle is exercised
    np.testing.assert_array_less(np.abs(lf.balance_W()), 1e-6 * np.abs(tp.power_W).sum(1) + 1e-6)


def test_blocked_linear_solves_equal_one_solve(monkeypatch):
    """The linear solves run LINEAR_BLOCK steps at a time (for the caches): every step's
    elimination is independent of the others', so blocks of 7 steps give the very voltages
    of one solve over all steps (elementwise operations, bit for bit), under both models."""
    from aalrt.supply import loadflow

    rng = np.random.default_rng(4)
    T, n = 100, 6
    tp = S.TrainPowers.from_arrays(rng.uniform(-1.5 * P, 1.5 * P, (T, n)),
                                   rng.uniform(0, 4000, (T, n)))
    trk = rng.integers(0, 2, (T, n))
    for cond in ("single", "two-track"):
        net = _net((0.0, 1500.0, 4000.0), 4000.0, conductors=cond).with_storage(
            3.6e6, at=["SS1"])
        one = S.load_flow(tp, net, track=trk)
        monkeypatch.setattr(loadflow, "LINEAR_BLOCK", 7)
        blocked = S.load_flow(tp, net, track=trk)
        monkeypatch.undo()
        np.testing.assert_array_equal(one.train_voltage, blocked.train_voltage)
        np.testing.assert_array_equal(one.store_W, blocked.store_W)
        assert one.curtailed.any() and one.ledger()["regen_stored_J"] > 0
