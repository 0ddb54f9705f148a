"""The TTOBench formats (aalrt.io.ttobench): units honoured, every documented rule enforced,
a train file becomes the vehicle it describes, journeys become running-time targets.

The project's own small files in tests/data/ carry the tests; the real TTOBench files in
../shared/ttobench/ are read too when present (skipped otherwise).
"""

import copy
import json
from pathlib import Path

import numpy as np
import pytest

import aalrt
from aalrt.io import read_journey, read_track, read_train
from aalrt.io.vehicle import data_dir
from aalrt.physics.resistance import running_resistance
from aalrt.physics.traction import max_regen_force, tractive_effort

DATA = Path(__file__).parents[1] / "data"
SHARED = Path(__file__).resolve().parents[3] / "shared" / "ttobench"
TRACK = json.loads((DATA / "tto_km_ms.json").read_text())
TRAIN = json.loads((DATA / "tto_train.json").read_text())
JOURNEY = json.loads((DATA / "tto_km_ms_Journey_01.json").read_text())


def _write(tmp_path, raw, name=None):
    """Write ``raw`` (dict, or text/bytes as is) to tmp_path/<id>.json."""
    name = name or (raw["metadata"]["id"] if isinstance(raw, dict) and "metadata" in raw
                    else "tto_km_ms")
    p = tmp_path / f"{name}.json"
    if isinstance(raw, bytes):
        p.write_bytes(raw)
    else:
        p.write_text(raw if isinstance(raw, str) else json.dumps(raw))
    return p


def _edit(base, path, value):
    """A deep copy of ``base`` with the item at ``path`` (tuple of keys) set or deleted."""
    out = copy.deepcopy(base)
    node = out
    for k in path[:-1]:
        node = node[k]
    if value is _DELETE:
        del node[path[-1]]
    else:
        node[path[-1]] = value
    return out


_DELETE = object()


# ----------------------------------------------------------------------------- tracks
def test_track_units_are_honoured():
    """km positions and m/s speeds: the test track is 4 km, not 4 m; 12.5 m/s, not km/h."""
    t = read_track(DATA / "tto_km_ms.json")
    np.testing.assert_allclose(t.stops_m, [0.0, 2631.0, 4000.0])
    np.testing.assert_allclose(t.speed_limits, [[0, 12.5], [300, 25], [2400, 20], [3000, 15]])
    np.testing.assert_allclose(t.gradients, [[0, -9.7], [2331, 11.5], [2700, 0.0]])
    np.testing.assert_allclose(t.curvatures[1:4], [[1000, np.inf, 400], [1100, 400, 400],
                                                   [1300, -500, -500]])
    np.testing.assert_allclose(t.tunnels, [[2900, 600, 40]])
    assert t.altitude_m == pytest.approx(2300) and t.names == ["West", "Middle", "East"]
    line = aalrt.Line.from_file(DATA / "tto_km_ms.json")
    assert [s.length_m for s in line.runs()[:2]] == [pytest.approx(2631), pytest.approx(1369)]
    seg = line.segment("West", "Middle")
    assert seg.speed_limit_at(100.0) == pytest.approx(12.5)
    assert seg.speed_limit_at(1000.0) == pytest.approx(25.0)


def test_shipped_example_is_valid_ttobench():
    """The example passes the TTOBench rules (strict mode): id = file name, no extra keys."""
    path = data_dir() / "lines" / "example_ttobench.json"
    raw = json.loads(path.read_text())
    assert raw["metadata"]["id"] == path.stem
    assert set(raw["stops"]) == {"unit", "values"}
    t = read_track(path, strict=True)
    assert t.names == ["Hill Foot", "Market", "Ridge"]


def test_stop_names_choice():
    """Names from the description's 'Stops:' line, names= overrides, else 'stop i'."""
    assert read_track(DATA / "tto_km_ms.json", names=["a", "b", "c"]).names == ["a", "b", "c"]
    raw = _edit(TRACK, ("metadata", "description"), "no names here")
    assert aalrt.Line.from_ttobench(_write_tmp(raw)).stations == ["stop 1", "stop 2", "stop 3"]


def _write_tmp(raw, name=None):
    import tempfile
    d = Path(tempfile.mkdtemp())
    return _write(d, raw, name)


TRACK_RULES = [
    # (path to edit, new value, expected message)
    (("stops",), _DELETE, r"'track' is missing required field\(s\) 'stops'"),
    (("speed limits",), _DELETE, r"missing required field\(s\) 'speed limits'"),
    (("metadata",), _DELETE, r"missing required field\(s\) 'metadata'"),
    (("metadata", "library version"), _DELETE, r"'metadata' is missing .*'library version'"),
    (("metadata", "id"), "other_name", r"metadata.id 'other_name' differs from the file name"),
    (("metadata", "id"), "bad id!", r"metadata.id = \"bad id!\" must be a string of letters"),
    (("metadata", "author"), "x", r"'metadata' has unknown field\(s\) 'author'"),
    (("elevation",), 3, r"'track' has unknown field\(s\) 'elevation'"),
    (("stops", "names"), ["a", "b", "c"], r"'stops' has unknown .*'Stops: A; B; C'"),
    (("stops",), [0, 1, 2], r"field 'stops' must be an object .*got a list"),
    (("stops", "unit"), "mi", r"field 'stops', unit of 'unit': 'mi' is not allowed.*'m', 'km'"),
    (("stops", "values"), [0], r"'stops': 'values' must list at least two"),
    (("stops", "values"), [0.1, 2.631, 4.0],
     r"'stops', entry 0: the first stop must be at position 0, got 0.1"),
    (("stops", "values"), [0, 2.631, 2.631], r"'stops', entry 2: 2.631 is not after entry 1"),
    (("stops", "values"), [0, float("nan"), 4], r"'stops', entry 1 = nan must be a finite"),
    (("stops", "values"), [0, "2.6", 4], r"'stops', entry 1 = \"2.6\" is not a number"),
    (("speed limits", "units", "velocity"), "mph",
     r"'speed limits', unit of 'velocity': 'mph' is not allowed; TTOBench allows 'm/s', 'km/h'"),
    (("speed limits", "units", "position"), "ft", r"'speed limits', unit of 'position': 'ft'"),
    (("speed limits", "units"), {"position": "km"},
     r"'speed limits' must declare units.'velocity'"),
    (("speed limits", "values", 0, 0), 0.1,
     r"'speed limits', entry 0: the first position must be 0"),
    (("speed limits", "values", 2, 0), 0.2, r"'speed limits', entry 2: position 0.2 is not after"),
    (("speed limits", "values", 3, 0), 4.0,
     r"'speed limits', entry 3: the last position 4000 m must be before the track's end"),
    (("speed limits", "values", 1, 1), 0, r"'speed limits', entry 1, speed limit = 0 must be > 0"),
    (("speed limits", "values", 1, 1), -5, r"speed limit = -5 must be > 0"),
    (("speed limits", "values", 1, 1), float("inf"), r"speed limit = inf must be a finite"),
    (("speed limits", "values", 1), [0.3], r"'speed limits', entry 1: \[0.3\] must be a list of 2"),
    (("gradients", "units", "slope"), "percent", r"'gradients', unit of 'slope': 'percent'"),
    (("gradients", "values", 1, 1), float("inf"), r"'gradients', entry 1, slope = inf must be"),
    (("gradients", "values", 1, 0), float("nan"), r"'gradients', entry 1, position = nan must"),
    (("gradients", "values", 1, 1), 180.0, r"slope 180 permil is beyond \+/-176.3 permil"),
    (("gradients", "values", 2, 0), 4.0, r"'gradients', entry 2: the last position 4000 m"),
    (("curvatures", "values", 2, 1), 0, r"'curvatures', entry 2, radius at start is 0"),
    (("curvatures", "values", 2, 1), "straight",
     r"'curvatures', entry 2, radius at start = 'straight' is not a number or 'infinity'"),
    (("curvatures", "values", 2), [1.1, 0.4], r"'curvatures', entry 2: .* must be a list of 3"),
    (("curvatures", "values", 4, 0), 4.0, r"'curvatures', entry 4: the last position 4000 m"),
    (("curvatures", "values", 0, 0), 0.5, r"'curvatures', entry 0: the first position must be 0"),
    (("tunnels", "values", 0, 1), 1.2, r"'tunnels', entry 0: the tunnel ends at 4100 m, beyond"),
    (("tunnels", "values", 0, 1), -0.1, r"'tunnels', entry 0, length = -0.1 must be >= 0"),
    (("metadata", "description"), "Stops: West; East",
     r"'Stops: ...' gives 2 stop names for 3 stops"),
    (("metadata", "description"), "Stops: West; West; East", r"'West' is given twice"),
]


@pytest.mark.parametrize("path, value, match", TRACK_RULES,
                         ids=[f"{'.'.join(map(str, p))}" for p, _, _ in TRACK_RULES])
def test_track_rule_rejected(tmp_path, path, value, match):
    p = _write(tmp_path, _edit(TRACK, path, value), name="tto_km_ms")
    with pytest.raises(ValueError, match=match) as err:
        aalrt.Line.from_file(p)
    assert str(p) in str(err.value)  # every message names the file


@pytest.mark.parametrize("content, match", [
    ("null", r"top level must be a JSON object .* got null"),
    ("42", r"top level must be a JSON object .* got a number 42"),
    ("[1, 2]", r"got a list"),
    ("", r"the file is empty"),
    (b"\x89PNG\r\n\x1a\n\x00\x00\xff\xfe", r"not a UTF-8 text file \(byte \d+"),
    ("{\"stops\": ", r"not valid JSON \(Expecting value at line 1, column 11\)"),
])
def test_track_file_not_an_object(tmp_path, content, match):
    p = _write(tmp_path, content, name="tto_km_ms")
    with pytest.raises(ValueError, match=match):
        aalrt.Line.from_ttobench(p)


def test_strict_false_relaxes_only_the_formal_rules(tmp_path):
    raw = _edit(_edit(TRACK, ("metadata", "id"), "renamed"), ("extra",), {"a": 1})
    p = _write(tmp_path, raw, name="tto_km_ms")
    with pytest.raises(ValueError, match="unknown field"):
        read_track(p)
    assert read_track(p, strict=False).length_m == pytest.approx(4000)
    bad = _edit(raw, ("stops", "values"), [0, 3, 2])
    with pytest.raises(ValueError, match="not after entry 1"):  # meaning-changing: always
        read_track(_write(tmp_path, bad, name="tto_km_ms"), strict=False)


def test_line_from_file_suffixes(tmp_path):
    assert aalrt.Line.from_file(data_dir() / "lines" / "aalrt_ayat_torhailoch.csv").stations[0] \
        == "Ayat-2"
    with pytest.raises(ValueError, match=r"unknown line-file suffix '.xlsx'.*'.csv'.*'.json'"):
        aalrt.Line.from_file(tmp_path / "line.xlsx")


# ----------------------------------------------------------------------------- trains
def test_train_file_becomes_the_vehicle_it_describes():
    veh = aalrt.Vehicle.from_ttobench(DATA / "tto_train.json")
    r1 = 0.018 * 1e3 * 3.6  # kN/(km/h) -> N/(m/s)
    r2 = 0.00081 * 1e3 * 3.6**2  # kN/(km/h)^2 -> N/(m/s)^2
    assert veh.name == "tto_train" and veh.mass_kg == 150e3
    assert veh.rotary_mass_coefficient == pytest.approx(1.08)
    assert (veh.traction_power_W, veh.regen_power_W) == (2.4e6, 3.0e6)
    assert (veh.traction_force_N, veh.regen_force_N, veh.friction_force_N) == (210e3, 180e3, 300e3)
    assert (veh.accel_limit, veh.decel_limit) == (1.2, 1.1)
    assert veh.line_speed == pytest.approx(100 / 3.6)
    np.testing.assert_allclose(veh.davis, (2500.0, r1, r2))
    assert veh.transfer_efficiency == 0.85
    assert (veh.regen_model, veh.regen_constant) == ("constant", 0.75)
    assert veh.aux_power_W == 0
    # default: the smallest cross section's (largest) coefficient, 15 kg/m = 15 N/(m/s)^2
    assert veh.tunnel_factor == pytest.approx(1 + 15 / r2)
    assert aalrt.Vehicle.from_ttobench(DATA / "tto_train.json", tunnel_cross_section_m2=32
                                       ).tunnel_factor == pytest.approx(1 + 11 / r2)
    # ... and it behaves as described: forces at 10 and 25 m/s on level track
    assert tractive_effort(10.0, 0.0, veh) == pytest.approx(210e3)  # force-limited
    assert tractive_effort(20.0, 0.0, veh) == pytest.approx(2.4e6 / 20)  # power-limited
    assert max_regen_force(25.0, 0.0, veh) == pytest.approx(3.0e6 / 25)
    assert running_resistance(10.0, veh) == pytest.approx(2500 + 10 * r1 + 100 * r2)
    p = aalrt.BrakingProblem(veh, 0.0, v0=20.0)
    assert p.kinetic_energy_J == pytest.approx(0.5 * 150e3 * 1.08 * 400)


def test_train_without_optional_limits_uses_its_forces(tmp_path):
    raw = _edit(_edit(TRAIN, ("max acceleration",), _DELETE), ("max deceleration",), _DELETE)
    raw = _edit(_edit(raw, ("efficiency traction",), _DELETE), ("efficiency reg brake",), _DELETE)
    veh = aalrt.Vehicle.from_ttobench(_write(tmp_path, raw))
    m_ef = 150e3 * 1.08
    assert veh.accel_limit == pytest.approx(210e3 / m_ef)
    assert veh.decel_limit == pytest.approx((180e3 + 300e3) / m_ef)
    assert veh.transfer_efficiency == 1.0 and veh.regen_constant == 1.0


TRAIN_REQUIRED = ["mass", "max speed", "max traction power", "max reg braking power",
                  "max traction force", "max reg braking force", "rolling resistance r0",
                  "rolling resistance r1", "rolling resistance r2", "metadata"]


@pytest.mark.parametrize("field", TRAIN_REQUIRED)
def test_train_missing_required_field(tmp_path, field):
    p = _write(tmp_path, _edit(TRAIN, (field,), _DELETE), name="tto_train")
    with pytest.raises(ValueError, match=rf"tto_train.json: 'train' is missing .*'{field}'"):
        aalrt.Vehicle.from_ttobench(p)


@pytest.mark.parametrize("path, value, match", [
    (("mass", "unit"), "lb", r"field 'mass', unit of 'unit': 'lb' is not allowed.*'kg', 't'"),
    (("rolling resistance r2", "unit"), "N/(km/h)^2", r"'rolling resistance r2', unit"),
    (("mass", "value"), 0, r"field 'mass', value = 0 must be > 0"),
    (("mass", "value"), "heavy", r"field 'mass', value = \"heavy\" is not a number"),
    (("max speed", "value"), float("nan"), r"'max speed', value = nan must be a finite"),
    (("rho", "value"), -1, r"'rho', value = -1 must be >= 0"),
    (("efficiency traction", "value"), 120, r"'efficiency traction': 120 % is above 100 %"),
    (("efficiency reg brake",), _DELETE, r"only 'efficiency traction' is given"),
    (("mass",), 150000, r"field 'mass' must be a JSON object"),
    (("tunnel resistance", "units", "coefficient"), "N", r"'tunnel resistance', unit of"),
    (("max jerk",), {"unit": "m/s^3", "value": 1}, r"unknown field\(s\) 'max jerk'"),
])
def test_train_bad_values(tmp_path, path, value, match):
    p = _write(tmp_path, _edit(TRAIN, path, value), name="tto_train")
    with pytest.raises(ValueError, match=match):
        aalrt.Vehicle.from_ttobench(p)


def test_vehicle_from_file_suffixes(tmp_path):
    assert aalrt.Vehicle.from_file(data_dir() / "vehicle" / "aalrt.yaml") == aalrt.Vehicle.aalrt()
    assert aalrt.Vehicle.from_file(DATA / "tto_train.json").name == "tto_train"
    with pytest.raises(ValueError, match=r"unknown vehicle-file suffix '.txt'"):
        aalrt.Vehicle.from_file(tmp_path / "train.txt")


def test_read_train_si_values():
    t = read_train(DATA / "tto_train.json")
    assert t["max traction power"] == 2.4e6 and t["mass"] == 150e3
    np.testing.assert_allclose(t["tunnel resistance"], [[24, 15.0], [40, 7.0]])


# --------------------------------------------------------------------------- journeys
def test_journey_to_running_time_targets():
    j = read_journey(DATA / "tto_km_ms_Journey_01.json", tracks_dir=DATA)
    assert j.track_id == "tto_km_ms"
    np.testing.assert_allclose(j.timing_points.position_m, [0, 1200, 2631, 2631, 4000])
    assert j.timing_points.v_min_m_s[1] == pytest.approx(10.0)  # 36 km/h
    assert np.isnan(j.timing_points.t_min_s[1]) and np.isnan(j.timing_points.v_max_m_s[1])
    sec = j.sections()
    assert len(sec) == 2 and list(sec.via) == [1, 0]
    np.testing.assert_allclose(sec[["from_m", "to_m"]], [[0, 2631], [2631, 4000]])
    np.testing.assert_allclose(sec.running_time_min_s, [190, 330 - 240])
    np.testing.assert_allclose(sec.running_time_max_s, [210, 360 - 230])
    assert sec.dwell_min_s[0] == 230 - 210 and np.isnan(sec.dwell_min_s[1])


@pytest.mark.parametrize("path, value, match", [
    (("timing points", "values", 0, 4), 5, r"entry 0: the first timing point must have both"),
    (("timing points", "values", 4, 4), None, r"entry 4: the last timing point"),
    (("timing points", "values", 1, 0), 3.0, r"entry 2: position 2.631 is before the previous"),
    (("timing points", "values", 1, 2), -1, r"entry 1, upper time constraint = -1 must be >= 0"),
    (("timing points", "values", 2, 1), 220, r"entry 2: lower time constraint 220 is above"),
    (("timing points", "values", 1, 4), 20, r"entry 1: lower speed constraint 36 is above"),
    (("timing points", "values", 3, 4), 10, r"entry 3: equal positions are allowed only for two"),
    (("timing points", "values", 1), [1.2, 0, 100], r"entry 1: .* must be a list of 5"),
    (("timing points", "values"), [[0, 0, 0, 0, 0]], r"needs at least two entries"),
    (("timing points", "units", "position"), "mi", r"'timing points', unit of 'position'"),
    (("metadata", "associated track"), "other", r"must start with the associated track 'other'"),
])
def test_journey_rule_rejected(tmp_path, path, value, match):
    p = _write(tmp_path, _edit(JOURNEY, path, value))
    with pytest.raises(ValueError, match=match):
        read_journey(p)


def test_journey_arrival_beyond_track(tmp_path):
    raw = _edit(JOURNEY, ("timing points", "values", 4, 0), 5.0)
    with pytest.raises(ValueError, match=r"arrival at 5000 m is beyond the end of track"):
        read_journey(_write(tmp_path, raw), tracks_dir=DATA)


# ------------------------------------------------- the real TTOBench files, when present
needs_shared = pytest.mark.skipif(not SHARED.is_dir(), reason="../shared/ttobench not present")


@needs_shared
def test_real_beijing_line_and_train():
    line = aalrt.Line.from_file(SHARED / "tracks" / "CN_Songjiazhuang_Yizhuang.json")
    assert len(line.stations) == 14 and len(line.runs()) == 26
    seg = line.segment("stop 1", "stop 2")
    assert seg.length_m == 2631.0  # metres as declared (the 2.631 m bug)
    assert seg.speed_limit_at(2000.0) * 3.6 == pytest.approx(84)
    veh = aalrt.Vehicle.from_file(SHARED / "trains" / "CN_Beijing_Subway.json")
    assert veh.decel_limit == pytest.approx(260 / 278)  # no max deceleration: its forces
    assert veh.friction_force_N == 0.0  # "max pn braking force" 0: no friction brake
    assert veh.davis[2] == pytest.approx(0.0022294 * 1e3 * 3.6**2)


@needs_shared
def test_real_swiss_track_and_journey():
    t = read_track(SHARED / "tracks" / "CH_StGallen_Wil.json")
    radii = np.abs(t.curvatures[:, 1:])
    assert np.nanmin(radii) == pytest.approx(340, abs=1)
    j = read_journey(SHARED / "journeys" / "CH_StGallen_Wil_Journey_01.json",
                     tracks_dir=SHARED / "tracks")
    sec = j.sections()
    np.testing.assert_allclose(sec[["from_m", "to_m"]], [[0, 15000], [15000, 29556.1]])
    assert sec.dwell_min_s[0] == 800 - 680
    v = aalrt.Vehicle.from_file(SHARED / "trains" / "CH_Stadler_KISS_SBB.json")
    assert v.rotary_mass_coefficient == pytest.approx(1.1) and v.decel_limit == 1.1
