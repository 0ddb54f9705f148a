"""Hostile input to the readers (issue 19, part 4): each case was accepted, or refused with a
raw error, before; now each is refused with a message naming the file and the key, field,
row or entry, or (the last cases) read as the file means.

One test per case. The vehicle cases edit ``data/vehicle/aalrt.yaml``, the TTOBench cases
the small files of ``tests/data/``; every file is written to ``tmp_path``.
"""

import copy
import json
import re
from pathlib import Path

import numpy as np
import pytest

import aalrt
from aalrt.io import read_journey, read_track, read_train
from aalrt.io.line import MAX_ROWS
from aalrt.io.vehicle import data_dir

DATA = Path(__file__).parents[1] / "data"
YAML = (data_dir() / "vehicle" / "aalrt.yaml").read_text()
TRACK = json.loads((DATA / "tto_km_ms.json").read_text())
TRAIN = json.loads((DATA / "tto_train.json").read_text())
JOURNEY = json.loads((DATA / "tto_km_ms_Journey_01.json").read_text())


# --------------------------------------------------------------------------- helpers
def _yaml(tmp_path, text, name="veh.yaml"):
    p = tmp_path / name
    p.write_text(text)
    return p


def _set(key, value, text=YAML):
    """``text`` with the line of ``key`` (top level or indented) set to ``value``."""
    out, n = re.subn(rf"^(\s*){re.escape(key)}:[^\n#]*", rf"\g<1>{key}: {value} ", text,
                     count=1, flags=re.M)
    assert n == 1, key
    return out


def _vehicle_error(tmp_path, text, match):
    p = _yaml(tmp_path, text)
    with pytest.raises(ValueError, match=match) as err:
        aalrt.Vehicle.from_file(p)
    assert "veh.yaml" in str(err.value)
    return str(err.value)


def _json(tmp_path, raw, name):
    p = tmp_path / f"{name}.json"
    p.write_text(json.dumps(raw))
    return p


def _csv(tmp_path, text):
    p = tmp_path / "line.csv"
    p.write_text(text)
    return p


def _line_error(tmp_path, text, match):
    with pytest.raises(ValueError, match=match) as err:
        aalrt.Line.from_file(_csv(tmp_path, text))
    assert "line.csv" in str(err.value)


HEADER = "station,distance_m,gradient_deg,speed_limit_kmh\n"


# ------------------------------------------------------------------ the YAML vehicle
def test_yaml_unchanged_file_reads_as_before(tmp_path):
    assert aalrt.Vehicle.from_file(_yaml(tmp_path, YAML)) == aalrt.Vehicle.aalrt()


def test_yaml_transfer_efficiency_7(tmp_path):  # was accepted: +89 % energy
    _vehicle_error(tmp_path, _set("transfer_efficiency", 7),
                   r"key 'transfer_efficiency': 7 is outside .* in \(0, 1\]")


#: Values outside their physical range, one case each: (id, key, value, error pattern).
#: rotary_mass_coefficient: k_m multiplies the mass (M_ef = k_m M), so 0.1 would make the
#: train 10x lighter to move.
OUT_OF_RANGE = [
    ("zero_motors", "n_motors", 0,
     r"key 'n_motors': 0 .* an integer in \[1,"),
    ("negative_motors", "n_motors", -4,
     r"key 'n_motors': -4 is outside"),
    ("fractional_motors", "n_motors", 2.5,
     r"key 'n_motors': 2.5 is not a whole"),
    ("zero_powered_bogies", "powered_bogies", 0,
     r"key 'powered_bogies': 0 is outside"),
    ("negative_unpowered_bogies", "unpowered_bogies", -1,
     r"key 'unpowered_bogies': -1 is outside"),
    ("zero_axles_per_bogie", "axles_per_bogie", 0,
     r"key 'axles_per_bogie': 0 is outside"),
    ("zero_drag_coefficient", "drag_coefficient_cd", 0,
     r"key 'drag_coefficient_cd': 0 is outside .* \(0, 1\]"),
    ("negative_davis_b", "B_N_per_m_s", -0.5,
     r"key 'thesis_davis.B_N_per_m_s': -0.5 is outside"),
    ("zero_voltage", "supply_voltage_v", 0,
     r"key 'supply_voltage_v': 0 is outside"),
    ("negative_emergency_decel", "emergency_decel_m_s2", -2,
     r"key 'emergency_decel_m_s2': -2 is outside"),
    ("emergency_below_service_braking", "emergency_decel_m_s2", 0.5,
     r"key 'emergency_decel_m_s2': 0.5 m/s\^2 is below 'decel_limit_m_s2'"),
    ("rotary_mass_coefficient_below_one", "rotary_mass_coefficient", 0.1,
     r"key 'rotary_mass_coefficient': 0.1 is outside .*\[1, 1.5\].*>= 1"),
]


@pytest.mark.parametrize("key, value, match", [r[1:] for r in OUT_OF_RANGE],
                         ids=[r[0] for r in OUT_OF_RANGE])
def test_yaml_value_out_of_range(tmp_path, key, value, match):
    _vehicle_error(tmp_path, _set(key, value), match)


def test_yaml_line_speed_7000_kmh(tmp_path):
    _vehicle_error(tmp_path, _set("line_speed_kmh", 7000),
                   r"key 'line_speed_kmh': 7000 is outside .*\(0, 600\] \[km/h\].*574.8")


def test_yaml_misspelt_key(tmp_path):  # was a raw KeyError
    msg = _vehicle_error(tmp_path, YAML.replace("tare_mass_kg:", "tare_mass_t:"),
                         r"unknown key 'tare_mass_t'; did you mean 'tare_mass_kg'\? Known keys")
    assert "n_motors" in msg and "line_speed_kmh" in msg  # lists the known keys


def test_yaml_unknown_extra_key(tmp_path):  # was silently ignored
    _vehicle_error(tmp_path, YAML + "colour: red\n", r"unknown key 'colour'. Known keys: name")


def test_yaml_unknown_nested_key(tmp_path):
    _vehicle_error(tmp_path, YAML.replace("  aux_power_kw:", "  aux_power_kW:"),
                   r"unknown key 'assumed_blending.aux_power_kW'; did you mean 'aux_power_kw'")


def test_yaml_missing_key(tmp_path):  # was a raw KeyError
    _vehicle_error(tmp_path, re.sub(r"^n_motors:.*\n", "", YAML, flags=re.M),
                   r"missing key 'n_motors' \(an integer in \[1, 1000\]")


def test_yaml_duplicate_key(tmp_path):  # PyYAML keeps the last one silently
    _vehicle_error(tmp_path, YAML + "n_motors: 8\n",
                   r"not valid YAML at line \d+, column 1: key 'n_motors' is given twice")


def test_yaml_empty_file(tmp_path):  # was an AttributeError
    _vehicle_error(tmp_path, "# nothing\n", r"must be a mapping .* got an empty file")


def test_yaml_list(tmp_path):  # was an AttributeError
    _vehicle_error(tmp_path, "- 1\n- 2\n", r"must be a mapping .* got a list")


def test_yaml_bad_syntax(tmp_path):  # was a raw yaml.scanner.ScannerError
    _vehicle_error(tmp_path, YAML.replace("n_motors: 4", "n_motors: [4"),
                   r"not valid YAML at line \d+, column \d+")


def test_yaml_quoted_number(tmp_path):  # was "can't multiply sequence by non-int"
    _vehicle_error(tmp_path, _set("line_speed_kmh", '"70"'),
                   r"key 'line_speed_kmh': '70' is a string; expected a number in \(0, 600\] "
                   r"\[km/h\] \(write the number without quotes or units\)")


def test_yaml_number_with_unit(tmp_path):
    _vehicle_error(tmp_path, _set("motor_power_kw", "130 kW"),
                   r"key 'motor_power_kw': '130 kW' is a string")


def test_yaml_boolean_for_a_count(tmp_path):
    _vehicle_error(tmp_path, _set("n_motors", "yes"), r"key 'n_motors': True is a bool")


def test_yaml_missing_file(tmp_path):
    with pytest.raises(FileNotFoundError, match=r"nope.yaml: no such vehicle file"):
        aalrt.Vehicle.from_file(tmp_path / "nope.yaml")


def test_yaml_not_utf8(tmp_path):
    p = tmp_path / "veh.yaml"
    p.write_bytes(b"name: \xff\xfe\n")
    with pytest.raises(ValueError, match=r"veh.yaml: not a UTF-8 text file \(byte 6"):
        aalrt.Vehicle.from_file(p)


def test_vehicle_fields_checked_without_a_file():
    with pytest.raises(ValueError, match=r"transfer_efficiency must lie in \(0, 1\]"):
        aalrt.Vehicle.aalrt(transfer_efficiency=7)
    with pytest.raises(ValueError, match="rotary_mass_coefficient must be >= 1"):
        aalrt.Vehicle.aalrt(rotary_mass_coefficient=0.1)
    with pytest.raises(ValueError, match="n_motors must be an integer >= 1, got 0"):
        aalrt.Vehicle.aalrt(n_motors=0)
    assert aalrt.Vehicle.aalrt(friction_force_N=0.0).friction_force_N == 0.0  # no friction
    with pytest.raises(ValueError, match="friction_force_N must be >= 0"):
        aalrt.Vehicle.aalrt(friction_force_N=-1.0)


# --------------------------------------------------------------------- TTOBench trains
def _train(tmp_path, field, value, unit=None):
    raw = copy.deepcopy(TRAIN)
    raw[field]["value"] = value
    if unit:
        raw[field]["unit"] = unit
    return _json(tmp_path, raw, "tto_train")


def test_train_of_150_kg(tmp_path):  # was accepted
    with pytest.raises(ValueError, match=r"tto_train.json: field 'mass': 150 kg is not a "
                                         r"plausible value; aalrt accepts 1 t to 10,000 t"):
        read_train(_train(tmp_path, "mass", 150, "kg"))


def test_train_accelerating_at_50(tmp_path):  # was accepted
    with pytest.raises(ValueError, match=r"tto_train.json: field 'max acceleration': 50 m/s\^2 "
                                         r"is not a plausible value; aalrt accepts up to 5 m/s\^2"):
        aalrt.Vehicle.from_file(_train(tmp_path, "max acceleration", 50))


def test_train_at_7000_kmh(tmp_path):
    with pytest.raises(ValueError, match=r"field 'max speed': 7000 km/h is not a plausible value; "
                                         r"aalrt accepts up to 600 km/h"):
        read_train(_train(tmp_path, "max speed", 7000))


def test_train_without_pneumatic_brake(tmp_path):  # 0 was read as "no limit"
    veh = aalrt.Vehicle.from_file(_train(tmp_path, "max pn braking force", 0.0))
    assert veh.friction_force_N == 0.0
    # the optimal-driving edge cost refuses any friction force: braking at 1.1 m/s^2 from
    # 20 m/s over 10 m needs more than the 180 kN electric limit at the power limit
    from aalrt.driving import edge_energy
    e0 = edge_energy(veh, 20.0, 19.45, 10.0, 0.0, 0.0, 1.0)
    e1 = edge_energy(aalrt.Vehicle.from_file(DATA / "tto_train.json"), 20.0, 19.45, 10.0,
                     0.0, 0.0, 1.0)
    assert e1["friction_force"].max() > 0 and bool(np.all(e1["ok"]))
    assert not bool(np.all(e0["ok"]))


def test_train_without_the_pneumatic_field_is_unlimited(tmp_path):
    raw = copy.deepcopy(TRAIN)
    del raw["max pn braking force"]
    assert aalrt.Vehicle.from_file(_json(tmp_path, raw, "tto_train")).friction_force_N is None


# ------------------------------------------------------------------------ line CSV
def test_csv_run_of_1_m(tmp_path):  # was accepted
    _line_error(tmp_path, HEADER + "A,1,0,\nB,\t,,\n",
                r"row 1, column 'distance_m': '1' m is not a plausible run .* 10 m to 2,000 km")


def test_csv_run_of_10000_km(tmp_path):  # was accepted
    _line_error(tmp_path, HEADER + "A,1e7,0,\nB,,,\n",
                r"row 1, column 'distance_m': '1e7' m is not a plausible run")


def test_csv_limit_of_half_a_kmh(tmp_path):  # was accepted
    _line_error(tmp_path, HEADER + "A,500,0,0.5\nB,,,\n",
                r"row 1, column 'speed_limit_kmh': '0.5' km/h is not a plausible speed limit; "
                r"aalrt accepts 5 to 600 km/h")


def test_csv_station_named_open_end(tmp_path):  # was accepted, then confused with the open end
    _line_error(tmp_path, HEADER + "A,500,0,\n(open end),,,\n",
                r"row 2: the name '\(open end\)' is reserved for the open end")


def test_csv_duplicate_column(tmp_path):  # pandas renamed the second 'distance_m.1' silently
    _line_error(tmp_path, "station,distance_m,gradient_deg,distance_m\nA,500,0,900\nB,,,\n",
                r"column 'distance_m' appears twice \(columns 2 and 4 of the header\)")


def test_csv_terminus_row_ends_the_line(tmp_path):  # was a "not a number" error
    line = aalrt.Line.from_file(_csv(tmp_path, HEADER + "A,500,0.1,\nB,700,-0.2,60\nC,,,\n"))
    assert line.closed and line.stations == ["A", "B", "C"]
    runs = line.runs()
    assert [r.label for r in runs] == ["A -> B", "B -> C", "C -> B", "B -> A"]
    assert not any(r.is_open_end for r in runs)
    assert line.segment("B", "C").speed_limit == pytest.approx(60 / 3.6)
    with pytest.raises(ValueError, match="ends at 'C': it has no open end"):
        line.segment("C", None)


def test_csv_blank_distance_before_the_last_row(tmp_path):
    _line_error(tmp_path, HEADER + "A,,0.1,\nB,700,-0.2,\nC,,,\n",
                r"row 1, column 'distance_m': '' is not a number; only the last row")


def test_csv_too_many_rows_refused_before_parsing(tmp_path):  # 2 M rows took minutes
    rows = "".join(f"S{i},500,0,\n" for i in range(MAX_ROWS + 1))
    _line_error(tmp_path, HEADER + rows, rf"{MAX_ROWS + 1:,} rows; .* at most {MAX_ROWS:,}")


def test_csv_table_a1_is_read_exactly_as_before():
    line = aalrt.Line.aalrt()
    assert len(line.table) == 22 and not line.closed
    assert line.segment("Tor-hailoch", None).length_m == 1260  # the open end is kept
    assert len(line.runs()) == 44


# ------------------------------------------------------------------ TTOBench tracks
def test_track_curve_tighter_than_roeckl(tmp_path):  # was refused only later, with an array
    raw = copy.deepcopy(TRACK)
    raw["curvatures"]["values"][2] = [1.1, 0.025, 0.4]
    with pytest.raises(ValueError, match=r"tto_km_ms.json: field 'curvatures', entry 2, radius "
                                         r"at start: 0.025 \(25 m\) is at or below 30 m"):
        read_track(_json(tmp_path, raw, "tto_km_ms"))


def test_track_overlapping_tunnels(tmp_path):  # was accepted
    raw = copy.deepcopy(TRACK)
    raw["tunnels"]["values"].append([3.0, 0.2, 40.0])
    with pytest.raises(ValueError, match=r"tto_km_ms.json: field 'tunnels', entry 1: the tunnel "
                                         r"starts at 3000 m, inside the previous one \(2900 to "
                                         r"3500 m\)"):
        read_track(_json(tmp_path, raw, "tto_km_ms"))


# ----------------------------------------------------------------- TTOBench journeys
def test_journey_times_going_backwards(tmp_path):  # gave a running-time target of -220 s
    raw = copy.deepcopy(JOURNEY)
    raw["timing points"]["values"][2] = [2.631, 10, 20, 0, 0]
    with pytest.raises(ValueError, match=r"Journey_01.json: field 'timing points', entry 2: "
                                         r"upper time constraint 20 s is before that of entry 1 "
                                         r"\(100 s\)"):
        read_journey(_json(tmp_path, raw, "tto_km_ms_Journey_01"))


def test_journey_arrival_before_an_earlier_earliest_time(tmp_path):
    raw = copy.deepcopy(JOURNEY)
    raw["timing points"]["values"][1] = [1.2, 150, None, 36, None]  # not before 150 s at 1.2 km
    raw["timing points"]["values"][2] = [2.631, None, 150, 0, 0]  # ... yet at 2.631 km by 150 s
    with pytest.raises(ValueError, match=r"entry 2: upper time constraint 150 s is not after the "
                                         r"lower one of entry 1 \(150 s\)"):
        read_journey(_json(tmp_path, raw, "tto_km_ms_Journey_01"))


# ------------------------------------------------------------------ the re-run hostile pass
@pytest.mark.parametrize("field,value,unit", [("rolling resistance r0", 1e12, "kN"),
                                              ("rolling resistance r1", 1e12, "kN/(km/h)"),
                                              ("rolling resistance r2", 1e12, "kN/(km/h)^2"),
                                              ("num coaches", 1e12, "-"),
                                              ("num seats", 1e12, "-")])
def test_train_resistance_and_size_out_of_range(tmp_path, field, value, unit):  # were accepted
    raw = copy.deepcopy(TRAIN)
    raw[field] = {"unit": unit, "value": value}
    path = tmp_path / "tto_train.json"
    path.write_text(json.dumps(raw))
    with pytest.raises(ValueError, match=rf"tto_train.json: field '{re.escape(field)}': .* is "
                                         rf"not a plausible value; aalrt accepts"):
        read_train(path)


def test_track_speed_limit_of_7000_kmh(tmp_path):  # was accepted
    raw = copy.deepcopy(TRACK)
    raw["speed limits"]["values"][0][1] = 7000
    path = tmp_path / "tto_km_ms.json"
    path.write_text(json.dumps(raw))
    with pytest.raises(ValueError, match=r"tto_km_ms.json: .*speed limit 7000 is not a "
                                         r"plausible speed limit; aalrt accepts up to 600 km/h"):
        aalrt.Line.from_file(path)
