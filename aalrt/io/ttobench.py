"""The TTOBench JSON formats: tracks, trains and journeys, read in full and validated.

TTOBench (D. Kouzoupis, I. Pendharkar, F. Corman, "TTOBench -- an open-source library for
train trajectory optimization", Operations Research Forum 4, 67, 2023; repository
``nuorail/ttobench``, BSD 2-Clause) documents its formats in the READMEs of its ``tracks/``,
``trains/`` and ``journeys/`` folders and checks them with ``utils/validate_*.py``. The readers
here enforce the same rules and convert every declared unit to SI; each error names the file,
the field, the entry and what is allowed.

Tracks (:func:`read_track`)
    Required ``metadata`` (``id``: letters, digits, underscores, equal to the file name;
    ``library version``), ``stops`` (``unit`` m or km; positions, the first 0, strictly
    increasing, the last the track length) and ``speed limits`` (``units`` position m/km,
    velocity km/h or m/s; [position, limit] pairs). Optional ``altitude``, ``gradients``
    (slope in permil; level track when omitted), ``curvatures`` ([position, radius at start,
    radius at end], radii in m or km, ``"infinity"`` for straight track, the sign giving the
    direction of the turn, a clothoid where the two differ: curvature linear in position),
    ``tunnels`` ([position, length, cross section m^2]) and ``ETCS braking data`` (read
    and ignored). Every profile's first position is 0, positions strictly increase and the
    last lies before the track's end. Values must be finite; speed limits > 0; slopes within
    the CSV reader's +/-10 degrees (176.3 permil); curve radii above 30 m (:data:`MIN_RADIUS_M`,
    where the curve resistance of Roeckl's eq. 2.18 becomes infinite); tunnels not
    overlapping.
Station names
    TTOBench has no field for them (``stops`` holds only ``unit`` and ``values``). aalrt
    reads them, when present, from the *metadata description*: a line of the form
    ``Stops: Hill Foot; Market; Ridge`` (``;``-separated, one name per stop, at the end of
    the description or on a line of its own), which leaves the file valid TTOBench.
    Otherwise the stops are named ``stop 1``, ``stop 2``, ... ; ``names=`` overrides both.
Trains (:func:`read_train`)
    Required ``metadata``, ``mass`` (kg, t), ``max speed`` (m/s, km/h), ``max traction
    power`` and ``max reg braking power`` (W, kW, MW), ``max traction force`` and ``max reg
    braking force`` (N, kN), ``rolling resistance r0`` (N, kN), ``r1`` (N/(m/s), kN/(m/s),
    kN/(km/h)) and ``r2`` (N/(m/s)^2, kN/(m/s)^2, kN/(km/h)^2); optional ``rho`` (- or %),
    ``max pn braking force``, ``max acceleration``, ``max deceleration`` (m/s^2), both or
    neither of ``efficiency traction`` and ``efficiency reg brake`` (- up to 1, % up to 100),
    ``tunnel resistance`` ([cross section m^2, coefficient] pairs, coefficient in
    N/(m/s)^2, kg/m or kN/(km/h)^2), ``num seats``, ``num coaches``, ``length``, ``ETCS
    braking data``. Values must also be plausible (:data:`TRAIN_RANGES`).
Journeys (:func:`read_journey`)
    ``metadata`` with ``associated track`` (the journey ``id`` starts with it and ``_``) and
    ``timing points``: [position, earliest time, latest time, lowest speed, highest speed],
    ``null`` for "not set". At least two points, positions non-decreasing, equal positions
    only for an intermediate arrival/departure pair of stopping points (both speeds 0); the
    first and last points at standstill; lower bounds not above upper bounds; times never
    going backwards (the given lower times, and the given upper times, non-decreasing along
    the journey, and no upper time before an earlier point's lower time).

``strict=False`` relaxes only the checks that do not change what the file means: unknown
fields, unknown metadata keys, and the id/file-name match.

Which solver reads which field
------------------------------
Checked against the code. ``dp``: :func:`aalrt.optimal_run` (and ``optimal_runs``,
``minimum_running_time``, ``optimal_front``, and the off-grid :func:`aalrt.driving.flat_out`);
``nlp``: the check :func:`aalrt.driving.optimal_run_nlp`; ``brk``: the braking solvers
(:class:`aalrt.BrakingProblem` / :func:`aalrt.solve`, on the braking zone of
:func:`aalrt.braking.braking_zone`); ``sim``: :func:`aalrt.driving.run.simulate_run` (its approach,
then ``brk`` for the final braking). Every field not listed is validated and ignored.

Track (through :meth:`aalrt.Line.from_ttobench`; one :class:`aalrt.Segment` per pair of
neighbouring stops, with its :class:`aalrt.io.line.Profile`):

=====================  =================================================================
field                  read by
=====================  =================================================================
stops                  all: the runs (``nlp`` only their length)
speed limits           ``dp``, ``sim`` (at every position); ``brk`` (the braking start speed
                       fits the limits of the zone); ``nlp`` only a run with one limit
gradients              ``dp``, ``sim`` (piece by piece), ``brk`` (per braking step on the
                       zone); ``nlp`` only a run of one gradient
curvatures             ``dp``, ``sim`` (curve resistance, a clothoid in pieces), ``brk`` (the
                       zone's curve force as an equivalent gradient); ``nlp``: none allowed
tunnels (position,     ``dp``, ``sim``, ``brk`` (the tunnel share of each step or zone,
length)                times the vehicle's ``tunnel_factor``); ``nlp``: none allowed
tunnels (cross         ignored: the train's ``tunnel_factor`` is fixed when it is read
section)               (:meth:`aalrt.Vehicle.from_ttobench`, ``tunnel_cross_section_m2``)
metadata.description   the stop names only (``Stops: ...``)
metadata (other),      ignored (``id`` names the line)
altitude, ETCS data
=====================  =================================================================

``nlp`` refuses a run whose profile has more than one gradient or speed limit, a curve or a
tunnel (ValueError) rather than costing its mean gradient.

Train (through :func:`train_vehicle_kwargs` / :meth:`aalrt.Vehicle.from_ttobench`):

=============================  ============================  ==============================
field                          Vehicle field                 read by
=============================  ============================  ==============================
mass, rho                      ``tare_mass_kg``,             all
                               ``rotary_mass_coefficient``
max speed                      ``line_speed``                all
rolling resistance r0, r1, r2  ``davis``                     all
max deceleration               ``decel_limit``               all
efficiency reg brake           ``regen_constant``            all (``regen_model``
                                                             ``"constant"``)
max reg braking power, force   ``regen_power_W``,            all (the electric brake's
                               ``regen_force_N``             limit)
max traction power, force      ``traction_power_W``,         ``dp``, ``sim``, ``nlp``;
                               ``traction_force_N``          ``brk`` only for its default
                                                             start speed (the balancing
                                                             speed, when no ``v0`` is given)
max acceleration               ``accel_limit``               ``dp``, ``sim``, ``nlp``
efficiency traction            ``transfer_efficiency``       ``dp``, ``sim``, ``nlp`` (supply
                                                             energy = wheel work / it)
max pn braking force           ``friction_force_N``          ``dp``, ``sim``, ``brk``,
                                                             ``nlp``; 0: no friction brake,
                                                             omitted: unlimited
tunnel resistance              ``tunnel_factor``             ``dp``, ``sim``, ``brk`` (in
                                                             tunnels only; ``nlp`` has none)
length, num coaches, num       ``geometry``                  none
seats; ETCS braking data
=============================  ============================  ==============================

Journey (:func:`read_journey`): no solver reads a journey. :meth:`Journey.sections` turns its
timing points into runs between stops with running-time windows (``running_time_min_s``,
``running_time_max_s``) for the user to pass to ``dp`` (``running_time_s``); the speed and
time constraints of intermediate timing points that are not stops are validated and
ignored (every section is driven from standstill to standstill unless the caller gives
``v_start`` / ``v_end``).
"""

from __future__ import annotations

import json
import math
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from .._validation import MAX_GRADIENT_DEG, ROECKL_MIN_RADIUS_M, decode_text

MIN_RADIUS_M = ROECKL_MIN_RADIUS_M["standard"]
MAX_SPEED_LIMIT = 600 / 3.6
"""Highest speed limit a track may give (the vehicle files' line-speed range). [m/s]"""
"""Smallest curve radius a track may have: where the curve resistance aalrt uses (Roeckl's
eq. 2.18, standard gauge) becomes infinite (:data:`aalrt.physics.resistance.ROECKL_MIN_RADIUS_M`).
[m]"""

KMH = 1 / 3.6
MAX_SLOPE_PERMIL = 1000 * math.tan(math.radians(MAX_GRADIENT_DEG))  # 176.33 permil

_LENGTH = {"m": 1.0, "km": 1000.0}
_SPEED = {"m/s": 1.0, "km/h": KMH}
_ID = re.compile(r"^[A-Za-z0-9_]+$")
_NAMES = re.compile(r"\bStops:[^\S\n]*(?P<names>[^\n]+?)[^\S\n]*\.?[^\S\n]*$", re.M)

TRACK_REQUIRED = ("metadata", "stops", "speed limits")
TRACK_OPTIONAL = ("altitude", "gradients", "curvatures", "tunnels", "ETCS braking data")
META_REQUIRED = ("id", "library version")
META_OPTIONAL = ("description", "created by", "license")
JOURNEY_META_REQUIRED = ("id", "associated track", "library version")


# ------------------------------------------------------------------ common helpers
def load_json(path: str | Path, what: str = "file") -> dict:
    """Read a JSON object from ``path``; errors name the file and what is wrong."""
    path = Path(path)
    try:
        raw = path.read_bytes()
    except FileNotFoundError:
        raise FileNotFoundError(f"{path}: no such {what}") from None
    if not raw.strip():
        raise ValueError(f"{path}: the file is empty; a TTOBench {what} is a JSON object")
    text = decode_text(path, raw, f"a TTOBench {what} is JSON text")
    try:
        data = json.loads(text)
    except json.JSONDecodeError as err:
        raise ValueError(f"{path}: not valid JSON ({err.msg} at line {err.lineno}, column "
                         f"{err.colno})") from None
    if not isinstance(data, dict):
        raise ValueError(f"{path}: the top level must be a JSON object {{...}} with the "
                         f"{what}'s fields, got {_jtype(data)} {_short(data)}")
    return data


def _jtype(x) -> str:
    if x is None:
        return "null"
    if isinstance(x, bool):
        return "a boolean"
    if isinstance(x, (int, float)):
        return "a number"
    if isinstance(x, str):
        return "a string"
    if isinstance(x, list):
        return "a list"
    return "an object"


def _short(x) -> str:
    s = json.dumps(x) if not isinstance(x, float) or math.isfinite(x) else repr(x)
    return s if len(s) <= 60 else s[:57] + "..."


def _is_number(x) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool)


def _check_keys(path, where, obj, required, optional, strict, hint=""):
    if not isinstance(obj, dict):
        raise ValueError(f"{path}: field {where!r} must be a JSON object with "
                         f"{', '.join(map(repr, required))}, got {_jtype(obj)} {_short(obj)}")
    missing = [k for k in required if k not in obj]
    if missing:
        raise ValueError(f"{path}: {where!r} is missing required field(s) "
                         f"{', '.join(map(repr, missing))}; found {sorted(obj)}")
    if strict:
        unknown = sorted(set(obj) - set(required) - set(optional))
        if unknown:
            allowed = ", ".join(map(repr, (*required, *optional)))
            raise ValueError(f"{path}: {where!r} has unknown field(s) "
                             f"{', '.join(map(repr, unknown))}; TTOBench allows {allowed}"
                             f"{hint} (strict=False ignores unknown fields)")


def _unit(path, where, units: dict, key: str, table: dict) -> float:
    """Factor to SI of the unit ``units[key]``; names the field when unknown."""
    if not isinstance(units, dict) or key not in units:
        raise ValueError(f"{path}: field {where!r} must declare units.{key!r} "
                         f"(one of {', '.join(map(repr, table))})")
    u = units[key]
    if u not in table:
        raise ValueError(f"{path}: field {where!r}, unit of {key!r}: {u!r} is not allowed; "
                         f"TTOBench allows {', '.join(map(repr, table))}")
    return table[u]


def _number(path, where, x, *, positive=False, nonnegative=False, allow_inf=False) -> float:
    if isinstance(x, str) and allow_inf:
        try:
            v = float(x)
        except ValueError:
            v = None
        if v is None or not math.isinf(v):
            raise ValueError(f"{path}: {where} = {x!r} is not a number or 'infinity'")
        return v
    if not _is_number(x):
        raise ValueError(f"{path}: {where} = {_short(x)} is not a number")
    v = float(x)
    if math.isnan(v) or (math.isinf(v) and not allow_inf):
        raise ValueError(f"{path}: {where} = {v!r} must be a finite number")
    if positive and not v > 0:
        raise ValueError(f"{path}: {where} = {v:g} must be > 0")
    if nonnegative and v < 0:
        raise ValueError(f"{path}: {where} = {v:g} must be >= 0")
    return v


def _metadata(path, raw, required, strict, what) -> dict:
    meta = raw["metadata"]
    _check_keys(path, "metadata", meta, required, META_OPTIONAL, strict)
    ident = meta["id"]
    if not isinstance(ident, str) or not _ID.match(ident):
        raise ValueError(f"{path}: metadata.id = {_short(ident)} must be a string of letters, "
                         f"digits and underscores")
    if strict and ident != Path(path).stem:
        raise ValueError(f"{path}: metadata.id {ident!r} differs from the file name "
                         f"{Path(path).stem!r}; TTOBench requires them equal (rename the "
                         f"file or the id, or read with strict=False)")
    return meta


def _profile(path, raw, key, width, length_m, pos_factor, value_checks, strict):
    """Rows of a TTOBench profile field as floats, positions in m, checked."""
    obj = raw[key]
    _check_keys(path, key, obj, ("units", "values"), (), strict)
    values = obj["values"]
    if not isinstance(values, list) or not values:
        raise ValueError(f"{path}: field {key!r}: 'values' must be a non-empty list of "
                         f"{width}-element lists, got {_short(values)}")
    rows = []
    for i, entry in enumerate(values):
        if not isinstance(entry, list) or len(entry) != width:
            raise ValueError(f"{path}: field {key!r}, entry {i}: {_short(entry)} must be a "
                             f"list of {width} values")
        pos = _number(path, f"field {key!r}, entry {i}, position", entry[0],
                      nonnegative=True) * pos_factor
        row = [pos]
        for j, check in enumerate(value_checks, start=1):
            row.append(check(f"field {key!r}, entry {i}", entry[j]))
        if i == 0 and pos != 0:
            raise ValueError(f"{path}: field {key!r}, entry 0: the first position must be 0, "
                             f"got {entry[0]!r}")
        if i > 0 and pos <= rows[-1][0]:
            raise ValueError(f"{path}: field {key!r}, entry {i}: position {entry[0]!r} is not "
                             f"after the previous one ({values[i - 1][0]!r}); positions must "
                             f"strictly increase")
        rows.append(row)
    if len(rows) > 1 and rows[-1][0] >= length_m:
        raise ValueError(f"{path}: field {key!r}, entry {len(rows) - 1}: the last position "
                         f"{rows[-1][0]:g} m must be before the track's end ({length_m:g} m)")
    return np.asarray(rows, dtype=float)


# --------------------------------------------------------------------------- tracks
@dataclass(frozen=True)
class Track:
    """A TTOBench track in SI units, positions from the first stop. [m]

    Attributes
    ----------
    id : str
    path : str
    stops_m : numpy.ndarray
        Stop positions; the last is the track length. [m]
    names : list of str
        One name per stop (see the module docstring).
    gradients : numpy.ndarray, shape (n, 2)
        [start position m, slope permil]; ``[[0, 0]]`` for level track.
    speed_limits : numpy.ndarray, shape (n, 2)
        [start position m, limit m/s].
    curvatures : numpy.ndarray, shape (n, 3)
        [start position m, radius at start m, radius at end m]; ``inf`` straight;
        ``[[0, inf, inf]]`` when the file has none.
    tunnels : numpy.ndarray, shape (n, 3)
        [start m, length m, cross section m^2]; empty when none.
    altitude_m : float or None
    metadata : dict
    """

    id: str
    path: str
    stops_m: np.ndarray
    names: list
    gradients: np.ndarray
    speed_limits: np.ndarray
    curvatures: np.ndarray
    tunnels: np.ndarray
    altitude_m: float | None = None
    metadata: dict = field(default_factory=dict)

    @property
    def length_m(self) -> float:
        return float(self.stops_m[-1])


def read_track(path: str | Path, names=None, strict: bool = True) -> Track:
    """Read and validate a TTOBench track file (rules in the module docstring).

    Parameters
    ----------
    path : path-like
    names : sequence of str, optional
        Stop names, overriding those of the description.
    strict : bool
        Also reject unknown fields and an id that differs from the file name.

    Raises
    ------
    ValueError
        Naming the file, the field, the entry and what is allowed.
    """
    path = Path(path)
    raw = load_json(path, "track")
    hint = ("; stop names go in metadata.description as 'Stops: A; B; C'"
            if isinstance(raw.get("stops"), dict) and "names" in raw["stops"] else "")
    _check_keys(path, "track", raw, TRACK_REQUIRED, TRACK_OPTIONAL, strict)
    meta = _metadata(path, raw, META_REQUIRED, strict, "track")

    stops = raw["stops"]
    if isinstance(stops, list):
        raise ValueError(f"{path}: field 'stops' must be an object {{\"unit\": \"m\", "
                         f"\"values\": [...]}}, got a list")
    _check_keys(path, "stops", stops, ("unit", "values"), (), strict, hint)
    f = _unit(path, "stops", {"unit": stops["unit"]}, "unit", _LENGTH)
    vals = stops["values"]
    if not isinstance(vals, list) or len(vals) < 2:
        raise ValueError(f"{path}: field 'stops': 'values' must list at least two stop "
                         f"positions, got {_short(vals)}")
    s = np.array([_number(path, f"field 'stops', entry {i}", v, nonnegative=True) * f
                  for i, v in enumerate(vals)])
    if s[0] != 0:
        raise ValueError(f"{path}: field 'stops', entry 0: the first stop must be at "
                         f"position 0, got {vals[0]!r}")
    bad = np.flatnonzero(np.diff(s) <= 0)
    if bad.size:
        i = int(bad[0]) + 1
        raise ValueError(f"{path}: field 'stops', entry {i}: {vals[i]!r} is not after entry "
                         f"{i - 1} ({vals[i - 1]!r}); stop positions must strictly increase "
                         f"(run length {s[i] - s[i - 1]:g} m must be > 0)")
    length = float(s[-1])

    def limit(where, x):
        v = _number(path, where + ", speed limit", x, positive=True) * fv
        if v > MAX_SPEED_LIMIT:
            raise ValueError(f"{path}: {where}, speed limit {x!r} is not a plausible speed "
                             f"limit; aalrt accepts up to {MAX_SPEED_LIMIT / KMH:g} km/h (the "
                             f"wheel-on-rail record is 574.8 km/h)")
        return v

    sl = raw["speed limits"]
    _check_keys(path, "speed limits", sl, ("units", "values"), (), strict)
    fp = _unit(path, "speed limits", sl["units"], "position", _LENGTH)
    fv = _unit(path, "speed limits", sl["units"], "velocity", _SPEED)
    limits = _profile(path, raw, "speed limits", 2, length, fp, [limit], strict)

    def slope(where, x):
        v = _number(path, where + ", slope", x)
        if abs(v) > MAX_SLOPE_PERMIL:
            raise ValueError(f"{path}: {where}, slope {v:g} permil is beyond "
                             f"+/-{MAX_SLOPE_PERMIL:.1f} permil (+/-{MAX_GRADIENT_DEG:g} "
                             f"degrees, the limit of an adhesion railway in aalrt)")
        return v

    if "gradients" in raw:
        g = raw["gradients"]
        _check_keys(path, "gradients", g, ("units", "values"), (), strict)
        fp = _unit(path, "gradients", g["units"], "position", _LENGTH)
        _unit(path, "gradients", g["units"], "slope", {"permil": 1.0})
        grads = _profile(path, raw, "gradients", 2, length, fp, [slope], strict)
    else:
        grads = np.array([[0.0, 0.0]])

    if "curvatures" in raw:
        c = raw["curvatures"]
        _check_keys(path, "curvatures", c, ("units", "values"), (), strict)
        fp = _unit(path, "curvatures", c["units"], "position", _LENGTH)
        f0 = _unit(path, "curvatures", c["units"], "radius at start", _LENGTH)
        f1 = _unit(path, "curvatures", c["units"], "radius at end", _LENGTH)

        def radius(factor, label):
            def check(where, x):
                r = _number(path, f"{where}, {label}", x, allow_inf=True)
                if r == 0:
                    raise ValueError(f"{path}: {where}, {label} is 0; a radius must be "
                                     f"nonzero ('infinity' for straight track)")
                if abs(r * factor) <= MIN_RADIUS_M:
                    raise ValueError(f"{path}: {where}, {label}: {x!r} "
                                     f"({abs(r * factor):g} m) is at or below "
                                     f"{MIN_RADIUS_M:g} m, the smallest radius the curve "
                                     f"resistance (Roeckl, eq. 2.18, standard gauge) holds "
                                     f"for; aalrt cannot model this curve")
                return r * factor
            return check

        curves = _profile(path, raw, "curvatures", 3, length, fp,
                          [radius(f0, "radius at start"), radius(f1, "radius at end")], strict)
    else:
        curves = np.array([[0.0, np.inf, np.inf]])

    tunnels = np.zeros((0, 3))
    if "tunnels" in raw:
        t = raw["tunnels"]
        _check_keys(path, "tunnels", t, ("units", "values"), (), strict)
        fp = _unit(path, "tunnels", t["units"], "position", _LENGTH)
        fl = _unit(path, "tunnels", t["units"], "length", _LENGTH)
        _unit(path, "tunnels", t["units"], "cross section", {"m^2": 1.0})
        if not isinstance(t["values"], list):
            raise ValueError(f"{path}: field 'tunnels': 'values' must be a list of "
                             f"[position, length, cross section], got {_short(t['values'])}")
        rows = []
        for i, entry in enumerate(t["values"]):
            where = f"field 'tunnels', entry {i}"
            if not isinstance(entry, list) or len(entry) != 3:
                raise ValueError(f"{path}: {where}: {_short(entry)} must be a list "
                                 f"[position, length, cross section]")
            pos = _number(path, where + ", position", entry[0], nonnegative=True) * fp
            ln = _number(path, where + ", length", entry[1], nonnegative=True) * fl
            cs = _number(path, where + ", cross section", entry[2], nonnegative=True)
            if pos + ln > length:
                raise ValueError(f"{path}: {where}: the tunnel ends at {pos + ln:g} m, beyond "
                                 f"the track's end ({length:g} m)")
            if rows and pos <= rows[-1][0]:
                raise ValueError(f"{path}: {where}: position {entry[0]!r} is not after the "
                                 f"previous tunnel's; positions must strictly increase")
            if rows and pos < rows[-1][0] + rows[-1][1]:
                raise ValueError(f"{path}: {where}: the tunnel starts at {pos:g} m, inside "
                                 f"the previous one ({rows[-1][0]:g} to "
                                 f"{rows[-1][0] + rows[-1][1]:g} m); tunnels must not "
                                 f"overlap")
            rows.append((pos, ln, cs))
        tunnels = np.asarray(rows, dtype=float).reshape(-1, 3)

    altitude = None
    if "altitude" in raw:
        a = raw["altitude"]
        _check_keys(path, "altitude", a, ("unit", "value"), (), strict)
        altitude = _number(path, "field 'altitude', value", a["value"]) * _unit(
            path, "altitude", {"unit": a["unit"]}, "unit", _LENGTH)

    stop_names = _stop_names(path, meta, s.size, names)
    return Track(meta["id"], str(path), s, stop_names, grads, limits, curves, tunnels,
                 altitude, dict(meta))


def _stop_names(path, meta, n, names) -> list:
    source = "names="
    if names is None:
        desc = meta.get("description")
        m = _NAMES.search(desc) if isinstance(desc, str) else None
        if m is None:
            return [f"stop {i + 1}" for i in range(n)]
        names = [x.strip() for x in m.group("names").split(";")]
        source = "metadata.description 'Stops: ...'"
    names = [str(x).strip() for x in names]
    if len(names) != n:
        raise ValueError(f"{path}: {source} gives {len(names)} stop names for {n} stops")
    for i, x in enumerate(names):
        if not x:
            raise ValueError(f"{path}: {source}: stop name {i + 1} is blank")
    seen = {}
    for i, x in enumerate(names):
        k = x.casefold()
        if k in seen:
            raise ValueError(f"{path}: {source}: stop name {x!r} is given twice (stops "
                             f"{seen[k] + 1} and {i + 1}); names must be unique")
        seen[k] = i
    return names


# --------------------------------------------------------------------------- trains
TRAIN_REQUIRED = ("metadata", "mass", "max speed", "max traction power",
                  "max reg braking power", "max traction force", "max reg braking force",
                  "rolling resistance r0", "rolling resistance r1", "rolling resistance r2")
TRAIN_OPTIONAL = ("rho", "num seats", "num coaches", "length", "max pn braking force",
                  "max acceleration", "max deceleration", "efficiency traction",
                  "efficiency reg brake", "tunnel resistance", "ETCS braking data")
_POWER = {"W": 1.0, "kW": 1e3, "MW": 1e6}
_FORCE = {"N": 1.0, "kN": 1e3}
_TRAIN_UNITS = {
    "mass": {"kg": 1.0, "t": 1e3},
    "rho": {"-": 1.0, "%": 0.01},
    "max speed": _SPEED,
    "max traction power": _POWER,
    "max reg braking power": _POWER,
    "max traction force": _FORCE,
    "max reg braking force": _FORCE,
    "max pn braking force": _FORCE,
    "max acceleration": {"m/s^2": 1.0},
    "max deceleration": {"m/s^2": 1.0},
    "rolling resistance r0": _FORCE,
    "rolling resistance r1": {"N/(m/s)": 1.0, "kN/(m/s)": 1e3, "kN/(km/h)": 3.6e3},
    "rolling resistance r2": {"N/(m/s)^2": 1.0, "kN/(m/s)^2": 1e3, "kN/(km/h)^2": 1e3 * 3.6**2},
    "efficiency traction": {"-": 1.0, "%": 0.01},
    "efficiency reg brake": {"-": 1.0, "%": 0.01},
    "length": _LENGTH,
    "num seats": {"-": 1.0},
    "num coaches": {"-": 1.0},
}
_MAY_BE_ZERO = ("rho", "max pn braking force", "rolling resistance r1")
_HALF_G = "half of g: no adhesion railway accelerates or brakes harder"
TRAIN_RANGES = {  # field: (lowest, highest [SI], the range in words) beyond the sign checks
    "mass": (1e3, 1e7, "1 t to 10,000 t"),
    "rho": (0.0, 0.5, "0 to 0.5 (rho = M_ef / M - 1: rotating parts add 4-15 % on passenger "
                      "stock)"),
    "max speed": (0.0, 600 * KMH, "up to 600 km/h (the wheel-on-rail record is 574.8 km/h)"),
    "max acceleration": (0.0, 5.0, "up to 5 m/s^2 (" + _HALF_G + ")"),
    "max deceleration": (0.0, 5.0, "up to 5 m/s^2 (" + _HALF_G + ")"),
    "max traction power": (0.0, 1e8, "up to 100 MW"),
    "max reg braking power": (0.0, 1e8, "up to 100 MW"),
    "max traction force": (0.0, 1e7, "up to 10 MN"),
    "max reg braking force": (0.0, 1e7, "up to 10 MN"),
    "max pn braking force": (0.0, 1e7, "up to 10 MN"),
    "length": (0.0, 3000.0, "up to 3 km"),
    "rolling resistance r0": (0.0, 1e6, "up to 1 MN (100 N/t on a 10,000 t train)"),
    "rolling resistance r1": (0.0, 1e5, "up to 100 kN/(m/s)"),
    "rolling resistance r2": (0.0, 1e4, "up to 10 kN/(m/s)^2 (a high-speed train's is "
                                        "about 10 N/(m/s)^2 per 100 m of its length)"),
    "num coaches": (1.0, 200.0, "1 to 200"),
    "num seats": (0.0, 1e5, "up to 100,000"),
}
"""Plausible range of each train field in SI units (:func:`read_train` refuses the rest)."""
_TUNNEL_COEF = {"N/(m/s)^2": 1.0, "kg/m": 1.0, "kN/(km/h)^2": 1e3 * 3.6**2}


def read_train(path: str | Path, strict: bool = True) -> dict:
    """Read and validate a TTOBench train file; every value converted to SI.

    Returns
    -------
    dict
        Keys: ``id``, ``metadata``, and for each field present its SI value under the
        field's name (``"mass"`` [kg], ``"rho"`` [-], ``"max speed"`` [m/s], powers [W],
        forces [N], accelerations [m/s^2], ``r0`` [N], ``r1`` [N/(m/s)], ``r2``
        [N/(m/s)^2], efficiencies [-]) and ``"tunnel resistance"`` as an array of
        [cross section m^2, coefficient N/(m/s)^2] rows.

    Raises
    ------
    ValueError
        A missing required field, an unknown unit, a value that is not a finite number,
        not > 0 (>= 0 for rho, r1 and the pneumatic force), outside its plausible range
        (:data:`TRAIN_RANGES`: a mass of 1 t to 10,000 t, up to 600 km/h, accelerations
        and decelerations up to 5 m/s^2, ...), an efficiency above 1, or only one of the two
        efficiencies; each names the file and the field.
    """
    path = Path(path)
    raw = load_json(path, "train")
    _check_keys(path, "train", raw, TRAIN_REQUIRED, TRAIN_OPTIONAL, strict)
    meta = _metadata(path, raw, META_REQUIRED, strict, "train")
    out: dict = {"id": meta["id"], "metadata": dict(meta)}
    for key, table in _TRAIN_UNITS.items():
        if key not in raw:
            continue
        obj = raw[key]
        _check_keys(path, key, obj, ("unit", "value"), (), strict)
        factor = _unit(path, key, {"unit": obj["unit"]}, "unit", table)
        zero_ok = key in _MAY_BE_ZERO
        v = _number(path, f"field {key!r}, value", obj["value"], positive=not zero_ok,
                    nonnegative=zero_ok)
        if key.startswith("efficiency") and v * factor > 1:
            raise ValueError(f"{path}: field {key!r}: {obj['value']!r} {obj['unit']} is "
                             f"above 100 %")
        out[key] = v / 100 if obj["unit"] == "%" else v * factor  # 70 % -> 0.7 exactly
        if key in TRAIN_RANGES:
            lo, hi, allowed = TRAIN_RANGES[key]
            if not lo <= out[key] <= hi:
                raise ValueError(f"{path}: field {key!r}: {obj['value']!r} {obj['unit']} is "
                                 f"not a plausible value; aalrt accepts {allowed}")
    if ("efficiency traction" in out) != ("efficiency reg brake" in out):
        have = "efficiency traction" if "efficiency traction" in out else "efficiency reg brake"
        raise ValueError(f"{path}: only {have!r} is given; TTOBench needs both "
                         f"'efficiency traction' and 'efficiency reg brake', or neither")
    if "tunnel resistance" in raw:
        t = raw["tunnel resistance"]
        _check_keys(path, "tunnel resistance", t, ("units", "values"), (), strict)
        _unit(path, "tunnel resistance", t["units"], "cross section", {"m^2": 1.0})
        fc = _unit(path, "tunnel resistance", t["units"], "coefficient", _TUNNEL_COEF)
        if not isinstance(t["values"], list):
            raise ValueError(f"{path}: field 'tunnel resistance': 'values' must be a list of "
                             f"[cross section, coefficient], got {_short(t['values'])}")
        rows = []
        for i, entry in enumerate(t["values"]):
            where = f"field 'tunnel resistance', entry {i}"
            if not isinstance(entry, list) or len(entry) != 2:
                raise ValueError(f"{path}: {where}: {_short(entry)} must be a list "
                                 f"[cross section, coefficient]")
            rows.append((_number(path, where + ", cross section", entry[0], positive=True),
                         _number(path, where + ", coefficient", entry[1],
                                 nonnegative=True) * fc))
        if not rows:
            raise ValueError(f"{path}: field 'tunnel resistance' has no values")
        out["tunnel resistance"] = np.asarray(sorted(rows), dtype=float)
    return out


def train_vehicle_kwargs(path: str | Path, tunnel_cross_section_m2: float | None = None,
                         strict: bool = True) -> dict:
    """:class:`aalrt.Vehicle` fields for a TTOBench train (see :meth:`Vehicle.from_ttobench`)."""
    t = read_train(path, strict=strict)
    mass = t["mass"]
    rho = t.get("rho", 0.0)
    m_ef = mass * (1 + rho)
    eta_t = t.get("efficiency traction", 1.0)
    eta_r = t.get("efficiency reg brake", 1.0)
    pn = t.get("max pn braking force", 0.0)
    decel = t.get("max deceleration", (t["max reg braking force"] + pn) / m_ef)
    accel = t.get("max acceleration", t["max traction force"] / m_ef)
    r2 = t["rolling resistance r2"]
    tunnel_factor = 1.0
    if "tunnel resistance" in t:
        table = t["tunnel resistance"]
        if tunnel_cross_section_m2 is None:
            coef = float(table[0, 1])  # the smallest cross section: the largest resistance
        else:
            coef = float(np.interp(tunnel_cross_section_m2, table[:, 0], table[:, 1]))
        if coef > 0 and r2 <= 0:
            raise ValueError(f"{path}: a tunnel coefficient {coef:g} N/(m/s)^2 with "
                             f"'rolling resistance r2' = 0: aalrt models tunnels as a factor "
                             f"on the r2 term and cannot represent it")
        tunnel_factor = 1.0 + coef / r2 if r2 > 0 else 1.0
    kwargs = dict(
        name=t["id"],
        tare_mass_kg=mass,
        passenger_load_kg=0.0,
        rated_passenger_load_kg=0.0,
        overload_passenger_load_kg=math.inf,
        rotary_mass_coefficient=1.0 + rho,
        n_motors=1,
        motor_power_W=t["max traction power"] / eta_t,
        transfer_efficiency=eta_t,
        traction_power_W=t["max traction power"],
        traction_force_N=t["max traction force"],
        regen_power_W=t["max reg braking power"],
        regen_force_N=t["max reg braking force"],
        friction_force_N=t.get("max pn braking force"),  # 0: no friction brake
        accel_limit=accel,
        decel_limit=decel,
        emergency_decel=max(2.0, decel),
        line_speed=t["max speed"],
        davis=(t["rolling resistance r0"], t["rolling resistance r1"], r2),
        regen_model="constant",
        regen_constant=eta_r,
        regen_noload_loss_W=0.0,
        aux_power_W=0.0,
        tunnel_factor=tunnel_factor,
        geometry={k: v for k, v in (("length_m", t.get("length")),
                                    ("n_cars", t.get("num coaches")),
                                    ("n_seats", t.get("num seats"))) if v is not None},
    )
    return kwargs


# ------------------------------------------------------------------------- journeys
@dataclass(frozen=True)
class Journey:
    """A TTOBench journey: timing points on a track, in SI units.

    Attributes
    ----------
    id, track_id : str
    timing_points : pandas.DataFrame
        Columns ``position_m``, ``t_min_s``, ``t_max_s`` (time since departure),
        ``v_min_m_s``, ``v_max_m_s``; NaN where the file has ``null`` (not set).
    """

    id: str
    track_id: str
    path: str
    timing_points: pd.DataFrame

    def sections(self) -> pd.DataFrame:
        """The journey cut at its stops: one row per run between standstills.

        Columns: ``from_m``, ``to_m`` [m]; ``depart_min_s``/``depart_max_s`` and
        ``arrive_min_s``/``arrive_max_s``, the time windows at both ends (NaN: not set) [s];
        ``running_time_min_s`` = earliest arrival - latest departure and
        ``running_time_max_s`` = latest arrival - earliest departure, the running-time
        targets of the run (NaN where a window is not set) [s]; ``dwell_min_s``, the
        shortest stop after the run (earliest next departure - latest arrival; NaN after
        the last run) [s]; ``via``, the number of intermediate timing points inside the run.
        """
        tp = self.timing_points
        pos = tp.position_m.to_numpy()
        starts, ends = [0], []
        for i in range(1, len(tp)):
            if pos[i] == pos[i - 1]:
                ends.append(i - 1)
                starts.append(i)
        ends.append(len(tp) - 1)
        rows = []
        for k, (a, b) in enumerate(zip(starts, ends, strict=True)):
            dep, arr = tp.iloc[a], tp.iloc[b]
            nxt = tp.iloc[starts[k + 1]] if k + 1 < len(starts) else None
            rows.append(dict(
                from_m=dep.position_m, to_m=arr.position_m,
                depart_min_s=dep.t_min_s, depart_max_s=dep.t_max_s,
                arrive_min_s=arr.t_min_s, arrive_max_s=arr.t_max_s,
                running_time_min_s=max(arr.t_min_s - dep.t_max_s, 0.0)
                if not (np.isnan(arr.t_min_s) or np.isnan(dep.t_max_s)) else np.nan,
                running_time_max_s=arr.t_max_s - dep.t_min_s,
                dwell_min_s=(nxt.t_min_s - arr.t_max_s) if nxt is not None else np.nan,
                via=b - a - 1))
        return pd.DataFrame(rows)


def read_journey(path: str | Path, tracks_dir: str | Path | None = None,
                 strict: bool = True) -> Journey:
    """Read and validate a TTOBench journey file (rules in the module docstring).

    Parameters
    ----------
    path : path-like
    tracks_dir : path-like, optional
        Folder of the associated track; when given, the arrival must lie on that track.
    strict : bool
    """
    path = Path(path)
    raw = load_json(path, "journey")
    _check_keys(path, "journey", raw, ("metadata", "timing points"), (), strict)
    meta = _metadata(path, raw, JOURNEY_META_REQUIRED, strict, "journey")
    track_id = meta["associated track"]
    if not isinstance(track_id, str) or not meta["id"].startswith(track_id + "_"):
        raise ValueError(f"{path}: metadata.id {meta['id']!r} must start with the associated "
                         f"track {track_id!r} followed by '_'")
    tp = raw["timing points"]
    _check_keys(path, "timing points", tp, ("units", "values"), (), strict)
    names = ("position", "lower time constraint", "upper time constraint",
             "lower speed constraint", "upper speed constraint")
    units = tp["units"]
    fp = _unit(path, "timing points", units, "position", _LENGTH)
    for key in names[1:3]:
        _unit(path, "timing points", units, key, {"s": 1.0})
    fv0 = _unit(path, "timing points", units, names[3], _SPEED)
    fv1 = _unit(path, "timing points", units, names[4], _SPEED)
    values = tp["values"]
    if not isinstance(values, list) or len(values) < 2:
        raise ValueError(f"{path}: field 'timing points' needs at least two entries "
                         f"(departure and arrival), got {_short(values)}")
    rows = []
    for i, e in enumerate(values):
        where = f"field 'timing points', entry {i}"
        if not isinstance(e, list) or len(e) != 5:
            raise ValueError(f"{path}: {where}: {_short(e)} must be a list of 5 values "
                             f"[{', '.join(names)}]")
        pos = _number(path, where + ", position", e[0], nonnegative=True) * fp
        rest = []
        for name, x, f in zip(names[1:], e[1:], (1.0, 1.0, fv0, fv1), strict=True):
            rest.append(np.nan if x is None else
                        _number(path, f"{where}, {name}", x, nonnegative=True) * f)
        t0, t1, v0, v1 = rest
        if t0 > t1:
            raise ValueError(f"{path}: {where}: lower time constraint {e[1]!r} is above the "
                             f"upper one {e[2]!r}")
        if v0 > v1:
            raise ValueError(f"{path}: {where}: lower speed constraint {e[3]!r} is above the "
                             f"upper one {e[4]!r}")
        rows.append([pos, t0, t1, v0, v1])
    arr = np.asarray(rows)

    def stopping(k):
        return arr[k, 3] == 0 and arr[k, 4] == 0

    n = len(rows)
    for k in (0, n - 1):
        if not stopping(k):
            raise ValueError(f"{path}: field 'timing points', entry {k}: the "
                             f"{'first' if k == 0 else 'last'} timing point must have both "
                             f"speed constraints 0 (standstill)")
    for i in range(1, n):
        where = f"{path}: field 'timing points', entry {i}"
        if arr[i, 0] < arr[i - 1, 0]:
            raise ValueError(f"{where}: position {values[i][0]!r} is before the previous one "
                             f"({values[i - 1][0]!r}); positions must not decrease")
        if arr[i, 0] == arr[i - 1, 0]:
            if i == 1 or i == n - 1:
                raise ValueError(f"{where}: equal positions are allowed only for an "
                                 f"intermediate arrival/departure pair")
            if not (stopping(i) and stopping(i - 1)):
                raise ValueError(f"{where}: equal positions are allowed only for two "
                                 f"stopping points (both speed constraints 0)")
            if i > 1 and arr[i, 0] == arr[i - 2, 0]:
                raise ValueError(f"{where}: more than two timing points at one position")
    for col, label in ((1, "lower"), (2, "upper")):
        given = np.flatnonzero(~np.isnan(arr[:, col]))
        back = np.flatnonzero(np.diff(arr[given, col]) < 0)
        if back.size:
            i, j = int(given[back[0] + 1]), int(given[back[0]])
            raise ValueError(f"{path}: field 'timing points', entry {i}: {label} time "
                             f"constraint {values[i][col]!r} s is before that of entry {j} "
                             f"({values[j][col]!r} s); times must not go backwards along "
                             f"the journey")
    for i in range(1, n):
        earlier = arr[:i, 1][~np.isnan(arr[:i, 1])]
        if np.isnan(arr[i, 2]) or not earlier.size:
            continue
        j = int(np.flatnonzero(arr[:i, 1] == earlier.max())[0])
        moved = arr[i, 0] > arr[j, 0]
        if arr[i, 2] < arr[j, 1] or (moved and arr[i, 2] == arr[j, 1]):
            rel = "not after" if moved else "before"
            raise ValueError(f"{path}: field 'timing points', entry {i}: upper time "
                             f"constraint {values[i][2]!r} s is {rel} the lower one of "
                             f"entry {j} ({values[j][1]!r} s); the train "
                             f"cannot reach position {values[i][0]!r} that early")
    for i in range(1, n - 1):
        if stopping(i) and arr[i, 0] != arr[i - 1, 0] and arr[i, 0] != arr[i + 1, 0]:
            raise ValueError(f"{path}: field 'timing points', entry {i}: an intermediate "
                             f"stopping point must be half of an arrival/departure pair "
                             f"(two entries at one position)")
    if tracks_dir is not None:
        track = read_track(Path(tracks_dir) / f"{track_id}.json", strict=strict)
        if arr[-1, 0] > track.length_m:
            raise ValueError(f"{path}: the arrival at {arr[-1, 0]:g} m is beyond the end of "
                             f"track {track_id!r} ({track.length_m:g} m)")
    df = pd.DataFrame(arr, columns=["position_m", "t_min_s", "t_max_s", "v_min_m_s",
                                    "v_max_m_s"])
    return Journey(meta["id"], track_id, str(path), df)
