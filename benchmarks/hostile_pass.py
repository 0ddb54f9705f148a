"""The hostile pass of issue 19, re-run: a catalogue of bad inputs, each tried in-process.

Regenerates the cases of issue 19 parts 4-6 and the bad inputs of
``tests/workbook/test_bad_input.py``, ``tests/io/test_readers_hostile.py`` and
``tests/workbook/test_batch_robust.py`` that run in-process, systematically: every
vehicle-YAML key (nested ones included) x {missing, negative, zero, string, huge}; every
line-CSV column x bad values; every TTOBench train field x the same five; TTOBench tracks
and journeys; timetable CSVs; the supply and optimal-driving settings of part 5; the batch's
command line (``aalrt.workbook.batch.main`` with ``run_batch`` replaced by a stub, so
nothing is executed) and ``run_batch``'s arguments (its job runner replaced by a stub). The
kill / Ctrl-C / concurrency cases of parts 1-3 need processes and are not run here:
``tests/workbook/test_batch_robust.py`` and ``tests/workbook/test_batch.py`` hold them.

Each case runs under a time limit (SIGALRM; ``--limit``, 60 s by default, 180 s for the
optimal-driving and load-flow cases) and gets one class:

``clear``
    refused with an exception (or the command line's usage error) whose message names the
    value, key, field, option or file (the case lists what a clear message must name);
``raw``
    refused with an internal exception type (KeyError, AttributeError, a YAML, JSON,
    pandas or SciPy error...), internal text (``np.int64(``, ``f(a) and f(b)``, ...), or a
    message naming none of what the case lists;
``warning``
    accepted with a warning;
``silent``
    accepted without a word;
``timeout``
    still running at the time limit (a hang);

and, for the valid inputs mixed in as controls (a terminus row with an empty distance, a
train without pneumatic brake, ...), ``valid-accepted`` or ``valid-refused``.

Writes ``results/hostile_pass.csv`` (one row per case: group, case, source, expected,
class, seconds, the exception type and the first line of its message or warning) and
prints the counts by class. ``python benchmarks/hostile_pass.py [--limit S] [--only GROUP]``.
"""

from __future__ import annotations

import argparse
import contextlib
import copy
import dataclasses
import io
import json
import math
import signal
import sys
import tempfile
import time
import warnings
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
import yaml  # noqa: E402

import aalrt  # noqa: E402
from aalrt.workbook import batch  # noqa: E402

TESTS = ROOT / "tests" / "data"
DATA = ROOT / "data"
RESULTS = ROOT / "results"
BAD_CLASSES = ("clear", "raw", "warning", "silent", "timeout")
#: Exception types that are never a clear refusal, whatever their message says.
RAW_TYPES = (KeyError, AttributeError, IndexError, ZeroDivisionError, NameError,
             UnboundLocalError, AssertionError, RecursionError, UnicodeDecodeError,
             json.JSONDecodeError, yaml.YAMLError, pd.errors.ParserError,
             pd.errors.EmptyDataError, OverflowError, np.linalg.LinAlgError)
#: Text of an internal error, never of a message written for the user.
RAW_MARKERS = ("np.int64(", "np.float64(", "f(a) and f(b)", "can't multiply", "unsupported operand",
               "object has no attribute", "NoneType", "invalid literal for", "Traceback",
               "got ''", "list index out of range", "could not convert",
               "not subscriptable", "has no len()", "ScannerError")
#: Internal names only the command line must not show (the API names its own function).
CLI_MARKERS = ("run_batch", "None")


class _Timeout(BaseException):
    pass


class _Reached(Exception):
    """The stub of the batch's runner was reached: every check passed."""


# ------------------------------------------------------------------ cases
class Case:
    def __init__(self, group, name, fn, names=(), expect="refuse", source="", limit=None):
        self.group, self.name, self.fn = group, name, fn
        self.names = tuple(str(n) for n in names)
        self.expect, self.source, self.limit = expect, source, limit


CASES: list[Case] = []


def case(group, name, fn, names=(), expect="refuse", source="", limit=None):
    CASES.append(Case(group, name, fn, names, expect, source, limit))


TMP = Path(tempfile.mkdtemp(prefix="aalrt-hostile-"))
_counter = [0]


def tmpfile(suffix: str, content: str | bytes, name: str | None = None) -> Path:
    """A new file; ``name`` (a TTOBench file must be named after its id) in a folder of its
    own."""
    _counter[0] += 1
    if name:
        folder = TMP / f"d{_counter[0]:04d}"
        folder.mkdir()
        p = folder / f"{name}{suffix}"
    else:
        p = TMP / f"f{_counter[0]:04d}{suffix}"
    p.write_bytes(content if isinstance(content, bytes) else content.encode())
    return p


# ------------------------------------------------------------------ 4. vehicle YAML
BASE_YAML = yaml.safe_load((DATA / "vehicle" / "aalrt.yaml").read_text())
YAML_OPTIONAL = {"name", "accel_limit_m_s2", "thesis_davis", "assumed_geometry",
                 "assumed_blending"}
YAML_ZERO_OK = {"unpowered_bogies", "rated_passenger_load_kg",
                "assumed_geometry.inter_vehicle_gap_m", "assumed_geometry.n_pantographs",
                "assumed_blending.noload_loss_kw", "assumed_blending.aux_power_kw",
                "assumed_blending.fade_zero_below_kmh"}


def yaml_case(mutate, name, names, expect="refuse", source="issue 19 part 4",
              text: str | bytes | None = None):
    def fn():
        if text is None:
            raw = copy.deepcopy(BASE_YAML)
            mutate(raw)
            path = tmpfile(".yaml", yaml.safe_dump(raw, sort_keys=False))
        else:
            path = tmpfile(".yaml", text)
        aalrt.Vehicle.from_file(path)
    case("vehicle yaml", name, fn, names, expect, source)


def _variants(value):
    v = float(value)
    return {"missing": None, "negative": -abs(v) if v else -1.0, "zero": 0,
            "string": "abc", "huge": 1e12}


def _yaml_key_cases():
    for key, value in BASE_YAML.items():
        if isinstance(value, dict):
            for sub, subval in value.items():
                full = f"{key}.{sub}"
                for kind, bad in _variants(subval).items():
                    def mutate(raw, key=key, sub=sub, kind=kind, bad=bad):
                        if kind == "missing":
                            del raw[key][sub]
                        else:
                            raw[key][sub] = bad
                    ok = ((kind == "missing" and key == "assumed_geometry")
                          or (kind == "zero" and full in YAML_ZERO_OK))
                    yaml_case(mutate, f"{full}: {kind}", (sub,),
                              "accept" if ok else "refuse")
            for kind in ("missing", "string", "list"):
                def mutate(raw, key=key, kind=kind):
                    if kind == "missing":
                        del raw[key]
                    else:
                        raw[key] = "abc" if kind == "string" else [1, 2]
                yaml_case(mutate, f"{key}: {kind} mapping", (key,),
                          "accept" if kind == "missing" else "refuse")
            continue
        if key == "name":
            for kind, bad in (("missing", None), ("number", 123), ("empty", "")):
                def mutate(raw, kind=kind, bad=bad):
                    if kind == "missing":
                        del raw["name"]
                    else:
                        raw["name"] = bad
                yaml_case(mutate, f"name: {kind}", ("name",),
                          "accept" if kind == "missing" else "refuse")
            continue
        for kind, bad in _variants(value).items():
            def mutate(raw, key=key, kind=kind, bad=bad):
                if kind == "missing":
                    del raw[key]
                else:
                    raw[key] = bad
            ok = ((kind == "missing" and key in YAML_OPTIONAL)
                  or (kind == "zero" and key in YAML_ZERO_OK))
            yaml_case(mutate, f"{key}: {kind}", (key,), "accept" if ok else "refuse")


def _yaml_issue_cases():
    def setter(**kw):
        return lambda raw: raw.update(kw)
    yaml_case(setter(transfer_efficiency=7), "transfer_efficiency: 7 (+89 % energy)",
              ("transfer_efficiency",))
    yaml_case(setter(rotary_mass_coefficient=0.1), "rotary_mass_coefficient: 0.1",
              ("rotary_mass_coefficient",))
    yaml_case(setter(line_speed_kmh=7000), "line_speed_kmh: 7000", ("line_speed_kmh",))
    yaml_case(setter(line_speed_kmh="70"), "line_speed_kmh: '70' (quoted)", ("line_speed_kmh",))
    yaml_case(setter(line_speed_kmh="70 km/h"), "line_speed_kmh: 70 km/h", ("line_speed_kmh",))
    yaml_case(setter(n_motors=True), "n_motors: true", ("n_motors",))
    yaml_case(setter(n_motors=4.5), "n_motors: 4.5", ("n_motors",))
    yaml_case(setter(n_motors=None), "n_motors: (empty)", ("n_motors",))
    yaml_case(setter(tare_mass_kg=float("nan")), "tare_mass_kg: .nan", ("tare_mass_kg",))
    yaml_case(setter(tare_mass_kg=float("inf")), "tare_mass_kg: .inf", ("tare_mass_kg",))
    yaml_case(setter(overload_passenger_load_kg=1000), "overload below rated",
              ("overload_passenger_load_kg",))
    yaml_case(setter(emergency_decel_m_s2=0.5), "emergency below service decel",
              ("emergency_decel_m_s2",))

    def misspelt(raw):
        raw["tare_mass_t"] = raw.pop("tare_mass_kg")
    yaml_case(misspelt, "misspelt key tare_mass_t", ("tare_mass_t",))
    yaml_case(setter(colour="red"), "unknown extra key", ("colour",))
    yaml_case(lambda raw: raw["thesis_davis"].update(D=1.0), "unknown nested key",
              ("thesis_davis.D",))
    text = (DATA / "vehicle" / "aalrt.yaml").read_text()
    yaml_case(None, "empty file", ("empty",), text="")
    yaml_case(None, "a YAML list", ("mapping",), text="- 1\n- 2\n")
    yaml_case(None, "bad syntax", ("line",), text="tare_mass_kg: [44000\n")
    yaml_case(None, "duplicate key", ("given twice",), text=text + "n_motors: 4\n")
    yaml_case(None, "not UTF-8", ("UTF-8",), text=b"name: \xff\xfe\n")
    yaml_case(None, "binary file", ("UTF-8",), text=bytes(range(256)))
    case("vehicle yaml", "missing file", lambda: aalrt.Vehicle.from_file(TMP / "nope.yaml"),
         ("nope.yaml",), source="issue 19 part 4")
    case("vehicle yaml", "unknown suffix", lambda: aalrt.Vehicle.from_file(
        tmpfile(".txt", text)), (".txt",), source="issue 19 part 4")
    yaml_case(lambda raw: None, "the AALRT file unchanged", (), "accept")


def _vehicle_field_cases():
    veh = aalrt.Vehicle.aalrt()
    for field, bad in (("n_motors", 0), ("n_motors", np.int64(0)), ("powered_bogies", 0),
                       ("drag_coefficient", 0.0), ("supply_voltage", -750.0),
                       ("emergency_decel", 0.0), ("transfer_efficiency", 7.0),
                       ("rotary_mass_coefficient", 0.1), ("passenger_load_kg", "15240"),
                       ("friction_force_N", -1.0), ("accel_limit", 0.0),
                       ("regen_fade_speeds", (1.0, 2.0)), ("davis", (1.0, -2.0, 3.0))):
        case("vehicle fields", f"{field}={bad!r}",
             lambda field=field, bad=bad: dataclasses.replace(veh, **{field: bad}),
             (field if field != "davis" else "davis B",), source="issue 19 part 4, 6")
    case("vehicle fields", "passenger_load_kg=1e6 (beyond overload)",
         lambda: aalrt.Vehicle.aalrt(passenger_load_kg=1e6), ("overload",),
         source="tests/workbook/test_bad_input.py")


# ------------------------------------------------------------------ 4. line CSV
LINE_CSV = (DATA / "lines" / "aalrt_ayat_torhailoch.csv").read_text()


def _csv_frame():
    lines = LINE_CSV.splitlines()
    body = [ln for ln in lines if not ln.startswith("#")]
    return body


def line_case(name, body_lines, names, expect="refuse", source="issue 19 part 4"):
    text = "\n".join(body_lines) + "\n"
    case("line csv", name, lambda: aalrt.Line.from_file(tmpfile(".csv", text)).runs(),
         names, expect, source)


def _line_cases():
    body = _csv_frame()
    header = body[0].split(",")
    row = 3  # a middle row (CMC-2)

    def with_cell(col, value, r=row, add_col=False):
        out = [ln.split(",") for ln in body]
        if add_col:
            out[0].append(col)
            for cells in out[1:]:
                cells.append("")
        j = out[0].index(col)
        out[r][j] = value
        return [",".join(c) for c in out]

    values = {
        "station": [("empty", "", False), ("(open end)", "(open end)", False),
                    ("duplicate of another", "Ayat-2", False)],
        "distance_m": [("empty (middle row)", "", False), ("negative", "-758", False),
                       ("zero", "0", False), ("string", "abc", False), ("huge", "1e12", False),
                       ("nan", "nan", False), ("1 m", "1", False),
                       ("10,000 km", "1e7", False), ("inf", "inf", False)],
        "gradient_deg": [("empty", "", False), ("steep -45", "-45", False),
                         ("zero", "0", True), ("downhill -1", "-1", True),
                         ("string", "abc", False), ("huge", "1e12", False),
                         ("nan", "nan", False), ("inf", "inf", False)],
        "speed_limit_kmh": [("0.5 km/h", "0.5", False), ("zero", "0", False),
                            ("negative", "-40", False), ("string", "abc", False),
                            ("huge 7000", "7000", False), ("nan", "nan", False),
                            ("empty (no limit)", "", True), ("50", "50", True)],
    }
    for col, vals in values.items():
        for label, v, ok in vals:
            names = (col, "CMC-2", "row", "line 4")
            line_case(f"{col}: {label}", with_cell(col, v, add_col=col not in header), names,
                      "accept" if ok else "refuse")
    # file-level
    end = with_cell("distance_m", "", r=len(body) - 1)
    line_case("terminus row with an empty distance only", end, ("distance_m", "row 22"))
    end = [ln.split(",") for ln in end]
    end[-1][header.index("gradient_deg")] = ""
    line_case("terminus row with empty distance and gradient ends the line",
              [",".join(c) for c in end], (), "accept")
    dup = [body[0] + ",distance_m"] + [ln + ",5" for ln in body[1:]]
    line_case("duplicate column", dup, ("distance_m",))
    line_case("missing column distance_m",
              [",".join(c for i, c in enumerate(ln.split(",")) if i != 2) for ln in body],
              ("distance_m",))
    line_case("missing column station",
              [",".join(c for i, c in enumerate(ln.split(",")) if i != 1) for ln in body],
              ("station",))
    line_case("header only", body[:1], ("row",))
    # one row: its distance is the run beyond it, an open end (the documented format)
    line_case("one station and its open end", body[:2], (), "accept")
    line_case("empty file", [""], ("empty",))
    case("line csv", "binary file", lambda: aalrt.Line.from_file(
        tmpfile(".csv", bytes(range(256)) * 4)), ("UTF-8",), source="issue 19 part 4")
    case("line csv", "not UTF-8", lambda: aalrt.Line.from_file(
        tmpfile(".csv", LINE_CSV.encode().replace(b"Ayat-2", b"Ayat\xff2"))), ("UTF-8",),
         source="issue 19 part 4")

    def two_million():
        path = TMP / "two_million.csv"
        with open(path, "w") as f:
            f.write("station,distance_m,gradient_deg\n")
            f.writelines(f"S{i},500,0\n" for i in range(2_000_000))
        return aalrt.Line.from_file(path)
    case("line csv", "2 M rows", two_million, ("rows", "10,000"), source="issue 19 part 4")
    case("line csv", "missing file", lambda: aalrt.Line.from_file(TMP / "nope.csv"),
         ("nope.csv",), source="issue 19 part 4")
    line_case("Table A.1 unchanged", body, (), "accept")


# ------------------------------------------------------------------ 4. TTOBench train
BASE_TRAIN = json.loads((TESTS / "tto_train.json").read_text())
TRAIN_ZERO_OK = {"max pn braking force", "rho", "rolling resistance r1"}
TRAIN_MISSING_OK = {"max pn braking force", "max acceleration", "max deceleration",
                    "length", "num coaches", "num seats", "tunnel resistance",
                    "rho"}  # the efficiencies: both or neither


def train_case(name, mutate, names, expect="refuse", source="issue 19 part 4", text=None):
    def fn():
        if text is None:
            raw = copy.deepcopy(BASE_TRAIN)
            mutate(raw)
            path = tmpfile(".json", json.dumps(raw), "tto_train")
        else:
            path = tmpfile(".json", text, "tto_train")
        aalrt.Vehicle.from_ttobench(path)
    case("ttobench train", name, fn, names, expect, source)


def _train_cases():
    for key, obj in BASE_TRAIN.items():
        if key in ("metadata", "tunnel resistance"):
            continue
        for kind, bad in _variants(obj["value"]).items():
            def mutate(raw, key=key, kind=kind, bad=bad):
                if kind == "missing":
                    del raw[key]
                else:
                    raw[key]["value"] = bad
            ok = ((kind == "missing" and key in TRAIN_MISSING_OK)
                  or (kind == "zero" and key in TRAIN_ZERO_OK))
            train_case(f"{key}: {kind}", mutate, (key,), "accept" if ok else "refuse")
    train_case("mass: unit 'furlong'", lambda raw: raw["mass"].update(unit="furlong"),
               ("mass", "furlong"))
    train_case("a 150 kg train", lambda raw: raw["mass"].update(unit="kg", value=150), ("mass",))
    train_case("accelerating at 50 m/s^2", lambda raw: raw["max acceleration"].update(
        value=50), ("max acceleration",))
    train_case("7000 km/h", lambda raw: raw["max speed"].update(value=7000), ("max speed",))
    train_case("efficiency 120 %", lambda raw: raw["efficiency traction"].update(
        unit="%", value=120), ("efficiency traction",))
    train_case("only one efficiency", lambda raw: raw.pop("efficiency reg brake"),
               ("efficiency",))
    train_case("unknown field", lambda raw: raw.update(colour={"unit": "-", "value": 1}),
               ("colour",))
    train_case("value a list", lambda raw: raw["mass"].update(value=[1, 2]), ("mass",))
    train_case("tunnel resistance negative", lambda raw: raw["tunnel resistance"].update(
        values=[[24, -15.0]]), ("tunnel resistance",))
    train_case("no metadata", lambda raw: raw.pop("metadata"), ("metadata",))
    train_case("empty file", None, ("empty", "JSON"), text="")
    train_case("not JSON", None, ("JSON",), text="mass: 3\n")
    train_case("a JSON list", None, ("object", "mapping"), text="[1, 2]")
    train_case("the test train unchanged", lambda raw: None, (), "accept")
    train_case("pneumatic brake 0 (none)", lambda raw: raw["max pn braking force"].update(
        value=0), (), "accept")


# ------------------------------------------------------------------ 4. TTOBench track
BASE_TRACK = json.loads((DATA / "lines" / "example_ttobench.json").read_text())


def track_case(name, mutate, names, expect="refuse", text=None):
    def fn():
        if text is None:
            raw = copy.deepcopy(BASE_TRACK)
            mutate(raw)
            path = tmpfile(".json", json.dumps(raw), "example_ttobench")
        else:
            path = tmpfile(".json", text, "example_ttobench")
        aalrt.Line.from_file(path).runs()
    case("ttobench track", name, fn, names, expect, "issue 19 part 4")


def _track_cases():
    def curve(r):
        return lambda raw: raw["curvatures"].update(values=[[0.0, "infinity", "infinity"],
                                                            [950.0, r, r],
                                                            [1300.0, "infinity", "infinity"]])
    for r in (20.0, 30.0):  # Roeckl's formula (eq. 2.18) is infinite at 30 m
        track_case(f"curve radius {r:g} m", curve(r), ("radius", "950"))
    track_case("curve radius 31 m", curve(31.0), (), "accept")
    track_case("curve radius 54 m", curve(54.0), (), "accept")
    track_case("overlapping tunnels", lambda raw: raw["tunnels"].update(
        values=[[1000.0, 250.0, 40.0], [1100.0, 300.0, 40.0]]), ("tunnel",))
    track_case("tunnel beyond the line", lambda raw: raw["tunnels"].update(
        values=[[1700.0, 250.0, 40.0]]), ("tunnel",))
    track_case("negative tunnel length", lambda raw: raw["tunnels"].update(
        values=[[1000.0, -250.0, 40.0]]), ("tunnel",))
    track_case("stops not increasing", lambda raw: raw["stops"].update(
        values=[0.0, 1750.0, 820.0]), ("stops",))
    track_case("one stop", lambda raw: raw["stops"].update(values=[0.0]), ("stops",))
    track_case("stop negative", lambda raw: raw["stops"].update(values=[-5.0, 820.0, 1750.0]),
               ("stops",))
    track_case("speed limit 0", lambda raw: raw["speed limits"].update(
        values=[[0.0, 0], [600.0, 70]]), ("speed limit",))
    track_case("speed limit string", lambda raw: raw["speed limits"].update(
        values=[[0.0, "fast"], [600.0, 70]]), ("speed limit",))
    track_case("speed limit 7000 km/h", lambda raw: raw["speed limits"].update(
        values=[[0.0, 7000], [600.0, 70]]), ("speed limit",))
    track_case("gradient 500 permil", lambda raw: raw["gradients"].update(
        values=[[0.0, 500.0]]), ("gradient",))
    track_case("gradient positions not increasing", lambda raw: raw["gradients"].update(
        values=[[0.0, 5.0], [900.0, 25.0], [400.0, -10.0]]), ("gradient",))
    track_case("unknown unit", lambda raw: raw["gradients"]["units"].update(slope="degrees"),
               ("slope", "degrees"))
    track_case("unknown key", lambda raw: raw.update(signals=[]), ("signals",))
    track_case("missing stops", lambda raw: raw.pop("stops"), ("stops",))
    track_case("altitude a string", lambda raw: raw["altitude"].update(value="high"),
               ("altitude",))
    track_case("empty file", None, ("empty", "JSON"), text="")
    track_case("not JSON", None, ("JSON",), text="{stops: 1")
    track_case("the example unchanged", lambda raw: None, (), "accept")


# ------------------------------------------------------------------ 4. journey
BASE_JOURNEY = json.loads((TESTS / "tto_km_ms_Journey_01.json").read_text())


def journey_case(name, mutate, names, expect="refuse"):
    def fn():
        raw = copy.deepcopy(BASE_JOURNEY)
        mutate(raw)
        path = tmpfile(".json", json.dumps(raw), "tto_km_ms_Journey_01")
        aalrt.io.read_journey(path, tracks_dir=TESTS)
    case("journey", name, fn, names, expect, "issue 19 part 4")


def _journey_cases():
    def values(rows):
        return lambda raw: raw["timing points"].update(values=rows)
    v = BASE_JOURNEY["timing points"]["values"]
    journey_case("times going backwards", values([v[0], v[1], [2.631, 400, 420, 0, 0],
                                                  v[3], v[4]]), ("time",))
    journey_case("negative time", values([[0, -10, 0, 0, 0]] + v[1:]), ("time",))
    journey_case("lower above upper time", values(v[:2] + [[2.631, 230, 210, 0, 0]] + v[3:]),
                 ("time",))
    journey_case("position beyond the track", values(v[:4] + [[40.0, 330, 360, 0, 0]]),
                 ("position", "40000 m"))
    journey_case("positions going backwards", values([v[0], [2.0, None, 100, 36, None],
                                                      [1.0, 190, 210, 0, 0]] + v[3:]),
                 ("position",))
    journey_case("negative speed", values(v[:1] + [[1.2, None, 100, -36, None]] + v[2:]),
                 ("speed",))
    journey_case("string time", values(v[:2] + [[2.631, "late", 210, 0, 0]] + v[3:]),
                 ("time", "late"))
    journey_case("no timing points", values([]), ("timing points",))
    journey_case("unknown associated track", lambda raw: raw["metadata"].update(
        **{"associated track": "nowhere"}), ("nowhere",))
    journey_case("unknown unit", lambda raw: raw["timing points"]["units"].update(
        position="mile"), ("mile",))
    journey_case("the test journey unchanged", lambda raw: None, (), "accept")


# ------------------------------------------------------------------ 4. timetable CSV
_PROFILES = []


def _profiles():
    if not _PROFILES:
        from aalrt import supply as S
        _PROFILES.append(S.LineProfiles.from_line(aalrt.Vehicle.aalrt(), driving="cbr"))
    return _PROFILES[0]


def timetable_case(name, text, names, expect="refuse"):
    def fn():
        from aalrt import supply as S
        S.Timetable.from_csv(tmpfile(".csv", text), _profiles())
    case("timetable csv", name, fn, names, expect, "issue 19 part 4", limit=120)


def _timetable_cases():
    good = "train,station,arrival,departure\nT1,Ayat-2,,06:00\nT1,Ayat-1,06:02:10,06:02:40\n" \
           "T1,CMC-2,06:04:00,\n"
    timetable_case("00:99:10", good.replace("06:02:10", "00:99:10"), ("00:99:10",))
    timetable_case("arrival 1e9 s", good.replace("06:04:00", "1e9"), ("1e9", "arrival"))
    timetable_case("negative time", good.replace("06:02:10", "-5"), ("-5", "arrival"))
    timetable_case("time a word", good.replace("06:02:10", "soon"), ("soon",))
    timetable_case("departure before arrival", good.replace("06:02:40", "06:01:00"),
                   ("departure", "row"))
    timetable_case("unknown station", good.replace("CMC-2", "Nowhere"), ("Nowhere",))
    timetable_case("missing column", good.replace("departure", "leave"), ("departure",))
    timetable_case("one stop train", "train,station,arrival,departure\nT1,Ayat-2,,06:00\n",
                   ("T1",))
    timetable_case("empty file", "", ("empty",))
    case("timetable csv", "binary file", lambda: __import__("aalrt.supply", fromlist=["x"])
         .Timetable.from_csv(tmpfile(".csv", bytes(range(256)) * 8), _profiles()),
         ("CSV", "readable"), source="issue 19 part 4", limit=120)
    timetable_case("a good timetable", good, (), "accept")


# ------------------------------------------------------------------ 5. settings
def _setting_cases():
    from aalrt import supply as S

    def tt():
        return S.Timetable.regular(_profiles(), headway_s=600, dwell_s=30, span_s=3600)

    for dt, expect in ((60, "refuse"), (1e5, "refuse"), (0, "refuse"), (-1, "refuse"),
                       (float("nan"), "refuse"), (1.0, "accept")):
        case("supply settings", f"train_powers(dt={dt:g})",
             lambda dt=dt: S.train_powers(tt(), dt=dt), ("dt",), expect, "issue 19 part 5",
             limit=180)

    def lf(**kw):
        p = _profiles()
        return S.load_flow(S.train_powers(tt(), dt=1.0), S.Network.aalrt(p.length_m), **kw)

    for kw in (dict(max_iter=0), dict(max_iter=1), dict(tol=0), dict(tol=-1),
               dict(tol=float("nan"))):
        name = ", ".join(f"{k}={v:g}" for k, v in kw.items())
        case("supply settings", f"load_flow({name})", lambda kw=kw: lf(**kw), tuple(kw),
             "refuse", "issue 19 part 5", limit=180)
    seg = aalrt.Line.aalrt().segment("Ayat-2", "Ayat-1")
    veh = aalrt.Vehicle.aalrt()
    for t in (600.0, 1e6, 79.6, 10.0, -1.0, float("nan"), "600"):
        case("optimal driving", f"optimal_run(running_time_s={t!r})",
             lambda t=t: aalrt.optimal_run(veh, seg, running_time_s=t),
             ("running_time_s", "running time"), "refuse", "issue 19 part 5", limit=180)


# ------------------------------------------------------------------ 6. command line
def _cli_cases():
    bad_line = tmpfile(".csv", "station,distance_m,gradient_deg\nA,abc,0\nB,,0\n")
    bad_yaml = tmpfile(".yaml", "tare_mass_kg: [\n")
    a_dir = TMP / "a_dir.csv"
    a_dir.mkdir(exist_ok=True)
    a_file = tmpfile(".txt", "x")
    argvs = [
        (["--run", "Nowhere:Ayat-1"], ("Nowhere",)),
        (["--run", "Ayat-2-"], ("Ayat-2-",)),  # what the shell leaves of Ayat-2->Ayat-1
        (["--run", "Ayat-2:"], ("Ayat-2",)),
        (["--run", ":Ayat-1"], ("Ayat-1",)),
        (["--run", "Ayat-2:Ayat-2"], ("Ayat-2",)),
        (["--run", "Ayat-2:CMC-1"], ("Ayat-2", "CMC-1")),
        (["--run", "a", "b", "c"], ("--run",)),
        (["--run", ""], ("--run",)),
        (["--run", ":"], ("--run",)),
        (["--run", "::"], ("--run", ":")),
        (["--seeds", "0"], ("--seeds",)),
        (["--seeds", "-3"], ("--seeds",)),
        (["--seeds", "1.5"], ("--seeds",)),
        (["--seeds", "x"], ("--seeds",)),
        (["--load", "nan"], ("--load",)),
        (["--load", "inf"], ("--load",)),
        (["--load", "-1"], ("--load",)),
        (["--load", "1e9"], ("--load",)),
        (["--load", "abc"], ("--load",)),
        (["--workers", "0"], ("--workers",)),
        (["--workers", "-1"], ("--workers",)),
        (["--workers", "1.5"], ("--workers",)),
        (["--timeout", "0"], ("--timeout",)),
        (["--timeout", "inf"], ("--timeout",)),
        (["--timeout", "abc"], ("--timeout",)),
        (["--line", str(TMP / "nope.csv")], ("nope.csv",)),
        (["--line", str(a_dir)], ("a_dir",)),
        (["--line", str(a_file)], (a_file.name, ".txt")),
        (["--line", str(bad_line)], (bad_line.name,)),
        (["--line", ""], ("--line",)),
        (["--vehicle", str(bad_yaml)], (bad_yaml.name,)),
        (["--vehicle", str(a_file)], (a_file.name,)),
        (["--vehicle", ""], ("--vehicle",)),
        (["--out", str(a_file)], ("--out",)),
        (["--out", ""], ("--out",)),
        (["--accounting", "x"], ("--accounting",)),
        (["--accounting", "thesis"], ("regen", "thesis")),
        (["--accounting", "thesis", "--regen-model", "wang_rakha"], ("regen", "thesis")),
        (["--regen-model", "x"], ("--regen-model",)),
        (["--bogus"], ("--bogus",)),
    ]
    for argv, names in argvs:
        case("command line", " ".join(repr(a) if a == "" or " " in a else a for a in argv),
             lambda argv=argv: _main(argv), names, source="issue 19 part 6")
    for argv in (["--run", "Ayat-2:Ayat-1"], ["--run", "Ayat-2", "Ayat-1"],
                 ["--run", "Ayat-2->Ayat-1"], ["--run", "Tor-hailoch:"]):
        case("command line", " ".join(argv) + " (valid)", lambda argv=argv: _main(argv), (),
             "accept", "issue 19 part 6")


def _main(argv):
    real = batch._run_jobs  # every check of main and run_batch runs; no notebook does

    def stub(*a, **k):
        raise _Reached
    batch._run_jobs = stub
    try:
        _counter[0] += 1
        out = str(TMP / f"out{_counter[0]:04d}")  # a results folder of its own
        code = batch.main(argv + ["--no-whole-line", "--out", out]
                          if "--out" not in argv else argv + ["--no-whole-line"])
    finally:
        batch._run_jobs = real
    if code:
        raise SystemExit(code)


def _run_batch_cases():
    AY = dict(from_station="Ayat-2", to_station="Ayat-1")
    calls = [
        ("seeds=0", dict(seeds=0), ("seeds",)),
        ("seeds=1.5", dict(seeds=1.5), ("seeds",)),
        ("seeds='5'", dict(seeds="5"), ("seeds",)),
        ("n_steps=0", dict(n_steps=0), ("n_steps",)),
        ("n_steps=1e6", dict(n_steps=1_000_000), ("n_steps",)),
        ("methods='foo'", dict(methods="foo"), ("methods",)),
        ("methods=''", dict(methods=""), ("methods",)),
        ("methods=3", dict(methods=3), ("methods",)),
        ("accounting='x'", dict(accounting="x"), ("accounting",)),
        ("regen_model='x'", dict(regen_model="x"), ("regen_model",)),
        ("passenger_load_kg=-1", dict(passenger_load_kg=-1), ("passenger_load_kg",)),
        ("passenger_load_kg='abc'", dict(passenger_load_kg="abc"), ("passenger_load_kg",)),
        ("passenger_load_kg=nan", dict(passenger_load_kg=float("nan")), ("passenger_load_kg",)),
        ("passenger_load_kg=1e9", dict(passenger_load_kg=1e9), ("passenger_load_kg",)),
        ("unknown keyword", dict(colour="red"), ("colour",)),
        ("line_file missing", dict(line_file=str(TMP / "nope.csv")), ("nope.csv",)),
        ("vehicle_file missing", dict(vehicle_file=str(TMP / "nope.yaml")), ("nope.yaml",)),
    ]
    for name, kw, names in calls:
        case("run_batch", name, lambda kw=kw: _run_batch([AY], **kw), names,
             source="issue 19 part 6; tests/workbook/test_batch.py")
    for name, runs, names in (("runs=[]", [], ("runs",)), ("runs='Ayat'", "Ayat", ("runs",)),
                              ("runs=[{}]", [{}], ("runs[0]",)),
                              ("runs with an unknown station",
                               [dict(from_station="X", to_station="Ayat-1")], ("X",)),
                              ("runs with an unknown parameter", [dict(AY, speed=3)],
                               ("speed",)),
                              ("the same run twice, different loads",
                               [AY, dict(AY, passenger_load_kg=0.0)], ("twice",))):
        case("run_batch", name, lambda runs=runs: _run_batch(runs), names,
             source="issue 19 part 6; tests/workbook/test_batch.py")
    case("run_batch", "cell_timeout_s=0", lambda: _run_batch([AY], cell_timeout_s=0),
         ("cell_timeout_s",), source="tests/workbook/test_batch_robust.py")
    case("run_batch", "executor='pool'", lambda: _run_batch([AY], executor="pool"),
         ("executor",), source="tests/workbook/test_batch.py")
    case("run_batch", "out_dir a file", lambda: _run_batch([AY], out_dir=str(
        tmpfile(".txt", "x"))), ("out_dir",), source="tests/workbook/test_batch.py")
    case("run_batch", "NumPy numbers (valid)", lambda: _run_batch(
        [AY], passenger_load_kg=np.int64(0), seeds=np.int64(1)), (), "accept",
         "issue 19 part 6")


def _run_batch(runs, out_dir=None, **kw):
    real = batch._run_jobs

    def stub(*a, **k):
        raise _Reached
    batch._run_jobs = stub
    try:
        _counter[0] += 1
        batch.run_batch(runs, out_dir=out_dir or TMP / f"out{_counter[0]:04d}", whole_line=False,
                        progress=False, **kw)
    finally:
        batch._run_jobs = real


# ------------------------------------------------------------------ solver options
def _solver_cases():
    from aalrt.braking import bees as optimise
    veh = aalrt.Vehicle.aalrt()
    p = aalrt.BrakingProblem(veh, 0.0, n_steps=20)
    seg = aalrt.Line.aalrt().segment("Ayat-2", "Ayat-1")
    src = "tests/workbook/test_bad_input.py"
    S = "solver options"
    case(S, "cbr decel=nan", lambda: aalrt.solve(p, "cbr", decel=float("nan")), ("decel",),
         source=src)
    for v in (-1.0, float("nan"), "1"):
        case(S, f"dp time_penalty={v!r}", lambda v=v: aalrt.solve(p, "dp", time_penalty=v),
             ("time_penalty",), source=src)
    for v in (10.5, True, "401", 1):
        case(S, f"dp levels={v!r}", lambda v=v: aalrt.solve(p, "dp", levels=v), ("levels",),
             source=src)
    case(S, "dp of 2,000,000 steps (gigabytes)", lambda: aalrt.solve(
        aalrt.BrakingProblem(veh, 0.0, n_steps=2_000_000), "dp"), ("n_steps", "GiB"),
         source=src)
    case(S, "solve('Ayat-2 -> Ayat-1')", lambda: aalrt.solve("Ayat-2 -> Ayat-1", "dp"),
         ("problem",), source=src)
    case(S, "solve(segment)", lambda: aalrt.solve(seg, "iabc"), ("problem",), source=src)
    case(S, "unknown method", lambda: aalrt.solve(p, "pso"), ("pso",), source=src)
    for seeds in ([], 5, "01", [0, -1], [0, 1.5], [True]):
        case(S, f"iabc seeds={seeds!r}", lambda seeds=seeds: aalrt.solve(
            p, "iabc", seeds=seeds, max_iter=2), ("seeds",), source=src)
    for seed in (-1, 1.5, "0"):
        case(S, f"iabc seed={seed!r}", lambda seed=seed: aalrt.solve(
            p, "iabc", seed=seed, max_iter=2), ("seed",), source=src)
    for opt, v in (("max_iter", 2.5), ("max_iter", 0), ("max_evals", 0), ("n_employed", 1),
                   ("n_onlookers", -1), ("limit", 1.5), ("w_min", float("nan")),
                   ("w_max", float("inf")), ("c1", "1"), ("w_min", 1.5), ("swarm", 3)):
        case(S, f"iabc {opt}={v!r}", lambda opt=opt, v=v: aalrt.solve(
            p, "iabc", **{"max_iter": 2, opt: v}), (opt,), source=src)
    case(S, "solve_bees algorithm='pso'", lambda: optimise.solve_bees(p, algorithm="pso"),
         ("algorithm",), source=src)
    case(S, "penalty_J_per_m=-1", lambda: optimise.solve_bees(
        p, mode="joint", penalty_J_per_m=-1.0, max_iter=2), ("penalty_J_per_m",), source=src)
    for v in (True, 10.5, 0):
        case(S, f"solve_run n_steps={v!r}", lambda v=v: aalrt.analysis.tables.solve_run(
            veh, seg, ["cbr"], n_steps=v), ("n_steps",), source=src)
    for kw in (dict(seeds=0), dict(methods=["cbr", "pso"]), dict(methods=[]),
               dict(dp_levels=1)):
        case(S, f"solve_run {kw}", lambda kw=kw: aalrt.analysis.tables.solve_run(veh, seg, **{
            "methods": ["cbr"], **kw}), tuple(kw), source=src)
    for kw, names in ((dict(gradient_deg=45.0), ("gradient_deg",)),
                      (dict(gradient_deg=float("nan")), ("gradient_deg",)),
                      (dict(v0=-3.0), ("v0",)), (dict(n_steps=0), ("n_steps",)),
                      (dict(max_distance_m=0.0), ("max_distance_m",)),
                      (dict(accounting="x"), ("accounting",)),
                      (dict(jerk_limit=-1.0), ("jerk_limit",))):
        case(S, f"BrakingProblem {kw}", lambda kw=kw: aalrt.BrakingProblem(
            veh, **{"gradient_deg": 0.0, **kw}), names, source="issue 19 part 6")
    weak = aalrt.Vehicle.aalrt(regen_model="constant", regen_power_W=200e3,
                               friction_force_N=0.0)
    case(S, "BrakingProblem: no friction brake on a -2.8 deg descent, 5 kN electric",
         lambda: aalrt.BrakingProblem(dataclasses.replace(weak, regen_force_N=5e3), -2.767),
         ("step", "friction_force_N"), source="friction cap")
    def cbr_beyond():  # what a user sees of it: feasible is False, violations say why
        r = aalrt.solve(aalrt.BrakingProblem(weak, 0.0, n_steps=20), "cbr")
        if not r.feasible:
            warnings.warn("; ".join(r.violations[:2]), stacklevel=2)
    case(S, "CBR beyond a train's brakes (result.violations)", cbr_beyond, ("brakes",),
         source="friction cap")
    from aalrt.driving.run import simulate_run
    case(S, "simulate_run: a run too short for the vehicle", lambda: simulate_run(
        dataclasses.replace(veh, accel_limit=0.002), dataclasses.replace(seg, length_m=50.0)),
         ("50 m", "too short"), source="issue 19 part 6 (scipy f(a) and f(b))")


# ------------------------------------------------------------------ running
def classify(c: Case, exc, caught, stderr: str):
    if exc == "timeout":
        return "timeout", "", ""
    if exc is None or isinstance(exc, _Reached):
        relevant = [w for w in caught if not issubclass(
            w.category, (DeprecationWarning, PendingDeprecationWarning, ResourceWarning))]
        msg = str(relevant[0].message).splitlines()[0] if relevant else ""
        kind = relevant[0].category.__name__ if relevant else ""
        if c.expect == "accept":
            return "valid-accepted", kind, msg
        return ("warning" if relevant else "silent"), kind, msg
    if isinstance(exc, SystemExit):
        lines = [ln for ln in stderr.strip().splitlines() if ln.strip()]
        msg, kind = (lines[-1] if lines else f"exit {exc.code}"), "SystemExit"
    else:
        text = str(exc) if str(exc) else type(exc).__name__
        msg, kind = (text.strip().splitlines() or [""])[0], type(exc).__name__
        full = text
    if c.expect == "accept":
        return "valid-refused", kind, msg
    full = msg if isinstance(exc, SystemExit) else full
    markers = RAW_MARKERS + (CLI_MARKERS if c.group == "command line" else ())
    if isinstance(exc, RAW_TYPES) or any(m in full for m in markers):
        return "raw", kind, msg
    if c.names and not any(n.lower() in full.lower() for n in c.names):
        return "raw", kind, msg
    return "clear", kind, msg


def _alarm(signum, frame):
    raise _Timeout


def run_case(c: Case, limit: float):
    err = io.StringIO()
    exc = None
    t = time.perf_counter()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        signal.signal(signal.SIGALRM, _alarm)
        signal.setitimer(signal.ITIMER_REAL, c.limit or limit)
        try:
            with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
                c.fn()
        except _Timeout:
            exc = "timeout"
        except (Exception, SystemExit) as e:  # noqa: BLE001 - classifying is the point
            exc = e
        finally:
            signal.setitimer(signal.ITIMER_REAL, 0)
    seconds = time.perf_counter() - t
    cls, kind, msg = classify(c, exc, caught, err.getvalue())
    return dict(group=c.group, case=c.name, source=c.source, expected=c.expect, **{
        "class": cls}, seconds=round(seconds, 3), exception=kind, message=msg[:300])


def build():
    _yaml_key_cases()
    _yaml_issue_cases()
    _vehicle_field_cases()
    _line_cases()
    _train_cases()
    _track_cases()
    _journey_cases()
    _timetable_cases()
    _setting_cases()
    _cli_cases()
    _run_batch_cases()
    _solver_cases()


def main(argv=None) -> pd.DataFrame:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--limit", type=float, default=60.0, help="time limit per case [s]")
    ap.add_argument("--only", default=None, help="run only this group")
    ap.add_argument("--out", default=str(RESULTS / "hostile_pass.csv"))
    args = ap.parse_args(argv)
    if not (math.isfinite(args.limit) and args.limit > 0):
        ap.error(f"--limit must be a positive number of seconds, got {args.limit:g}")
    build()
    cases = [c for c in CASES if args.only in (None, c.group)]
    rows = []
    for i, c in enumerate(cases, 1):
        row = run_case(c, args.limit)
        rows.append(row)
        note = row["class"] in ("raw", "silent", "warning", "valid-refused")
        print(f"[{i:3d}/{len(cases)}] {row['class']:14s} {c.group}: {c.name}"
              f"{'  -- ' + row['message'][:110] if note else ''}", flush=True)
    df = pd.DataFrame(rows)
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    df.to_csv(args.out, index=False)
    bad = df[df.expected != "accept"]
    print(f"\n{len(bad)} bad inputs by class (and {len(df) - len(bad)} valid controls):")
    for cls in BAD_CLASSES:
        print(f"  {cls:8s} {int((bad['class'] == cls).sum()):4d}")
    print("by group:")
    print(pd.crosstab(df.group, df["class"]).to_string())
    print(f"wrote {args.out}")
    return df


if __name__ == "__main__":
    main()
