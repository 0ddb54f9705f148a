"""Vehicle and Line: data loading, the public API, and errors on bad input."""

import warnings

import numpy as np
import pytest

import aalrt


def test_vehicle_defaults_from_yaml():
    veh = aalrt.Vehicle.aalrt()
    assert veh.mass_kg == 59240
    assert aalrt.Vehicle.aalrt(passenger_load_kg=0).mass_kg == 44000
    assert veh.max_power_W == 520e3
    assert veh.n_axles == 6
    assert veh.line_speed == pytest.approx(70 / 3.6)
    assert veh.jerk_limit == 2.0 and veh.decel_limit == 1.0


@pytest.mark.parametrize("field, value", [("passenger_load_kg", -1.0),
                                          ("tare_mass_kg", np.nan),
                                          ("passenger_load_kg", np.nan)])
def test_bad_masses_rejected(field, value):
    with pytest.raises(ValueError, match=field):
        aalrt.Vehicle.aalrt(**{field: value})


def test_overload_warns():
    with pytest.warns(UserWarning, match="overload"):
        aalrt.Vehicle.aalrt(passenger_load_kg=20000)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        aalrt.Vehicle.aalrt(passenger_load_kg=19020)


def test_line_table_a1():
    line = aalrt.Line.aalrt()
    assert len(line.stations) == 22  # Table A.1 has 22 rows, the last Tor-hailoch
    assert line.stations[-1] == "Tor-hailoch"
    last = line.segment("Coca cola", "Tor Hailoch")
    assert (last.length_m, last.gradient_deg) == (1150, 0.00998) and not last.is_open_end
    tail = line.segment("Tor-hailoch", None)  # its 1260 m: the track beyond the terminus
    assert tail.is_open_end and (tail.length_m, tail.gradient_deg) == (1260, 0.00504)
    named = [s for s in line.runs() if not s.is_open_end and s.direction == "forward"]
    assert len(named) == 21  # an end-to-end trip has 21 runs
    seg = line.segment("Meskel square-1", "Legehar")
    assert (seg.length_m, seg.gradient_deg) == (850, 2.767)
    assert seg.from_station == "Meskel square-1" and seg.to_station == "Legehar"
    assert line.segment("Meskel square-1", "Leghar") == seg  # Table A.1's spelling, an alias
    back = line.segment("LEGHAR", "meskel Square-1")
    assert back.gradient_deg == -2.767 and back.direction == "reverse"


@pytest.mark.parametrize("a, b, length, grad", [
    ("Ayat-2", "Ayat-1", 1101, 0.00905),
    ("Mazoria", "Chemical Co.", 920, 0.491),
    ("Chemical Corporation", "Mazoria/Traffic police HQ", 920, -0.491),
    ("Meskel S-1", "Leghar", 850, 2.767),
])
def test_spellings_from_the_text(a, b, length, grad):
    seg = aalrt.Line.aalrt().segment(a, b)
    assert (seg.length_m, seg.gradient_deg) == (length, grad)


def test_open_end_is_kept_without_a_name():
    line = aalrt.Line.aalrt()
    seg = line.segment("Tor-hailoch", None)
    assert seg.to_station is None and seg.is_open_end and seg.length_m == 1260
    assert line.segment(None, "Tor-hailoch").gradient_deg == -0.00504
    with pytest.raises(ValueError, match="open end"):
        line.segment("Lideta", None)


def test_segments_both_directions():
    df = aalrt.Line.aalrt().segments()
    assert len(df) == 44
    assert df["open_end"].sum() == 2
    fwd = df[df.direction == "forward"].set_index("index")
    rev = df[df.direction == "reverse"].set_index("index")
    np.testing.assert_allclose(fwd["gradient_deg"], -rev.loc[fwd.index, "gradient_deg"])


def test_unknown_station_lists_valid_names_and_closest():
    with pytest.raises(ValueError, match=r"Closest match: 'Meskel square-1'.*Valid names: Ayat-2"):
        aalrt.Line.aalrt().segment("Meskel squre-1", "Leghar")


def test_non_neighbours_rejected():
    with pytest.raises(ValueError, match="not neighbouring"):
        aalrt.Line.aalrt().segment("Ayat-2", "Lideta")


def test_reader_errors_name_file_row_and_column(tmp_path):
    p = tmp_path / "bad.csv"
    p.write_text("station,distance_m\nA,100\n")
    with pytest.raises(ValueError, match=r"bad.csv: missing column.*gradient_deg"):
        aalrt.Line.from_csv(p)
    p.write_text("station,distance_m,gradient_deg\nA,100,0.1\nB,x,0.2\n")
    with pytest.raises(ValueError, match=r"bad.csv: row 2, column 'distance_m': 'x'"):
        aalrt.Line.from_csv(p)
    p.write_text("station,distance_m,gradient_deg\nA,-100,0.1\n")
    with pytest.raises(ValueError, match=r"row 1, column 'distance_m'"):
        aalrt.Line.from_csv(p)


def test_physics_summary_runs():
    from aalrt.__main__ import physics_summary
    df = physics_summary()
    assert len(df) == 44
    row = df[df.run == "Meskel square-1 -> Legehar"].iloc[0]
    assert row.v0_m_s == pytest.approx(12.5522, abs=1e-4)


# ------------------------------------------------------------ TTOBench-style JSON
# (the format's rules and units are tested in tests/io/test_ttobench.py)
def _track(tmp_path, **fields):
    import json
    base = {"metadata": {"id": "track", "library version": "TTOBench v1.5"},
            "stops": {"unit": "m", "values": [0.0, 500.0, 1200.0]},
            "gradients": {"units": {"position": "m", "slope": "permil"},
                          "values": [[0.0, 10.0], [300.0, -20.0]]},
            "speed limits": {"units": {"position": "m", "velocity": "km/h"},
                             "values": [[0.0, 60], [800.0, 40]]}}
    base.update(fields)
    p = tmp_path / "track.json"
    p.write_text(json.dumps(base))
    return p


def test_ttobench_example_reads_and_solves():
    from aalrt.io.vehicle import data_dir
    line = aalrt.Line.from_ttobench(data_dir() / "lines" / "example_ttobench.json")
    assert line.stations == ["Hill Foot", "Market", "Ridge"]
    runs = line.segments()
    assert len(runs) == 4 and not runs.open_end.any()
    seg = line.segment("Hill Foot", "Market")
    # 400 m at 5 permil and 420 m at 25 permil: mean 15.24 permil (a summary only)
    mean_permil = (400 * 5 + 420 * 25) / 820
    assert seg.gradient_deg == pytest.approx(np.degrees(np.arctan(mean_permil / 1e3)))
    assert seg.speed_limit == pytest.approx(60 / 3.6)  # the lowest limit on the run
    # braking into Market: 70 km/h from 600 m on, the last stretch at 25 permil
    p = aalrt.BrakingProblem.from_segment(aalrt.Vehicle.aalrt(), seg)
    assert p.v0 == pytest.approx(70 / 3.6, abs=0.01)
    assert p.gradient_deg == pytest.approx(np.degrees(np.arctan(0.025)))
    with pytest.raises(ValueError, match="no open end"):
        line.segment("Ridge", None)
    with pytest.raises(ValueError, match="not neighbouring"):
        line.segment("Hill Foot", "Ridge")


def test_ttobench_weighted_gradient_and_min_limit(tmp_path):
    line = aalrt.Line.from_ttobench(_track(tmp_path))
    first, second = line.segment("stop 1", "stop 2"), line.segment("stop 2", "stop 3")
    assert first.gradient_deg == pytest.approx(np.degrees(np.arctan((300 * 10 - 200 * 20) / 500e3)))
    assert second.gradient_deg == pytest.approx(np.degrees(np.arctan(-0.020)))
    assert (first.speed_limit, second.speed_limit) == (pytest.approx(60 / 3.6),
                                                       pytest.approx(40 / 3.6))


@pytest.mark.parametrize("fields, match", [
    (dict(stops=None), r"track.json: 'track' is missing required field\(s\) 'stops'"),
    (dict(stops={"unit": "m", "values": [0.0, 500.0, 400.0]}),
     r"'stops', entry 2: 400.0 is not after entry 1"),
    (dict(stops={"unit": "m", "values": [10.0, 500.0]}), r"'stops', entry 0: the first stop"),
    (dict(gradients={"units": {"position": "m", "slope": "permil"},
                     "values": [[0.0, "steep"]]}), r"'gradients', entry 0, slope = \"steep\""),
    (dict(gradients={"units": {"position": "m", "slope": "permil"},
                     "values": [[0.0, 1.0], [0.0, 2.0]]}),
     r"'gradients', entry 1: position 0.0 is not after"),
    (dict(stops={"unit": "m", "values": [0.0, 500.0], "names": ["a"]}),
     r"unknown field\(s\) 'names'.*metadata.description as 'Stops: A; B; C'"),
])
def test_ttobench_malformed_files(tmp_path, fields, match):
    p = _track(tmp_path, **{k: v for k, v in fields.items() if v is not None})
    if fields.get("stops", 1) is None:
        import json
        raw = json.loads(p.read_text())
        del raw["stops"]
        p.write_text(json.dumps(raw))
    with pytest.raises(ValueError, match=match):
        aalrt.Line.from_ttobench(p)


def test_csv_non_numeric_gradient(tmp_path):
    p = tmp_path / "line.csv"
    p.write_text("station,distance_m,gradient_deg\nA,100,0.1\nB,200,flat\n")
    with pytest.raises(ValueError, match=r"line.csv: row 2, column 'gradient_deg': 'flat'"):
        aalrt.Line.from_csv(p)


# ------------------------------------------------ bad line files (issue 10, "Line files")
HEADER = "station,distance_m,gradient_deg,aliases,speed_limit_kmh\n"


@pytest.mark.parametrize("body, match", [
    ("A,100,0.1,,\nB,200,0.2,,\na ,300,0.3,,\n",
     r"row 3 \('a'\): station name is already used by row 1 \('A'\)"),
    ("A,100,0.1,,\nB,200,0.2,a,\n", r"row 2 \('B'\): name 'a' is already used by row 1"),
    ("A,100,0.1,X,\nB,200,0.2,x,\n", r"row 2 \('B'\): name 'x' is already used by row 1"),
    ("", r"has a header but no rows"),
    ("A,inf,0.1,,\n", r"row 1, column 'distance_m': 'inf' must be a finite distance > 0 m"),
    ("A,100,0.1,,\nB,-inf,0.2,,\n", r"row 2, column 'distance_m': '-inf' must be a finite"),
    ("A,100,0.1,,fast\n", r"row 1, column 'speed_limit_kmh': 'fast' must be a finite speed > 0"),
    ("A,100,0.1,,-20\n", r"row 1, column 'speed_limit_kmh': '-20' must be a finite speed"),
    ("A,100,0.1,,0\n", r"row 1, column 'speed_limit_kmh': '0' must be"),
    ("A,100,0.1,,inf\n", r"row 1, column 'speed_limit_kmh': 'inf' must be"),
    ("A,100,0.1,,\n ,200,0.2,,\n", r"row 2, column 'station': the station name is blank"),
    ("A,100,0.1,,\nB,200,nan,,\n", r"row 2, column 'gradient_deg': 'nan' is not a number"),
    ("A,100,12,,\n", r"row 1, column 'gradient_deg': '12' is beyond \+/-10 degrees"),
])
def test_csv_bad_input_named(tmp_path, body, match):
    p = tmp_path / "line.csv"
    p.write_text(HEADER + body)
    with pytest.raises(ValueError, match=match) as err:
        aalrt.Line.from_csv(p)
    assert "line.csv" in str(err.value)


@pytest.mark.parametrize("content, match", [
    (b"", r"line.csv: the file is empty"),
    (b"# only a comment\n\n", r"line.csv: the file is empty"),
    (b"\x89PNG\r\n\x1a\n\xff\xfe\x00garbage", r"line.csv: not a UTF-8 text file \(byte \d+"),
    (b"station,distance_m\x00,gradient_deg\n", r"line.csv: contains NUL bytes"),
    (b"station,distance_m,gradient_deg\nA,1,2\nB,1,2,3,4\n",
     r"line.csv: not a valid CSV table \(Error tokenizing data.*line 3"),
])
def test_csv_empty_or_binary(tmp_path, content, match):
    p = tmp_path / "line.csv"
    p.write_bytes(content)
    with pytest.raises(ValueError, match=match):
        aalrt.Line.from_file(p)


def test_csv_speed_limit_column_read(tmp_path):
    p = tmp_path / "line.csv"
    p.write_text(HEADER + "A,100,0.1,,50\nB,200,0.2,,\n")
    line = aalrt.Line.from_csv(p)
    assert line.segment("A", "B").speed_limit == pytest.approx(50 / 3.6)
    assert line.segment("B", None).speed_limit is None


def test_every_station_has_one_display_name_and_keeps_its_aliases():
    line = aalrt.Line.aalrt()
    assert "Legehar" in line.stations and "Leghar" not in line.stations  # README's spelling
    for alias in ("Leghar", "Legehar", "LEGHAR"):
        assert line.stations[line.station_index(alias)] == "Legehar"
