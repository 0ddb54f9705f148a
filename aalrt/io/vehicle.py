"""The vehicle: a thin, immutable holder of the AALRT parameters (thesis Tables 3.1, 3.3, 3.4).

No physics lives here beyond unit conversion and the masses; the forces are functions in
:mod:`aalrt.physics.resistance`, :mod:`aalrt.physics.adhesion` and
:mod:`aalrt.physics.traction` that take a ``Vehicle``.
"""

from __future__ import annotations

import dataclasses
import difflib
import math
import os
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import yaml

from .._validation import check_choice, check_int, check_nonnegative, decode_text

KMH = 1 / 3.6  # one km/h in m/s

DAVIS_MODELS = ("thesis", "area")
ADHESION_MODELS = ("sncf", "curtius_kniffler", "jnr")
REGEN_MODELS = ("physical", "thesis", "wang_rakha", "constant")
"""Regeneration (brake-blending) models, see :mod:`aalrt.physics.blending`."""


def data_dir() -> Path:
    """Folder holding the workbook's data files (``$AALRT_DATA`` overrides it)."""
    env = os.environ.get("AALRT_DATA")
    return Path(env) if env else Path(__file__).resolve().parents[2] / "data"


# ------------------------------------------------------------------- vehicle YAML schema
@dataclass(frozen=True)
class KeyRange:
    """What a vehicle-file key must hold: a number in [lo, hi] (an open end if told).

    Attributes
    ----------
    unit : str
        Unit of the value as written in the file.
    lo, hi : float
        Bounds of the allowed range.
    lo_open, hi_open : bool
        Whether the bound itself is excluded.
    integer : bool
        A count (``4``; ``4.0`` is accepted, ``4.5`` not).
    required : bool
        Whether the key must be present.
    why : str
        Where the range comes from.
    """

    unit: str
    lo: float
    hi: float
    lo_open: bool = False
    hi_open: bool = False
    integer: bool = False
    required: bool = True
    why: str = ""

    def describe(self) -> str:
        left = "(" if self.lo_open else "["
        right = ")" if self.hi_open else "]"
        kind = "an integer" if self.integer else "a number"
        unit = f" [{self.unit}]" if self.unit else ""
        return f"{kind} in {left}{self.lo:g}, {self.hi:g}{right}{unit}"


_ACCEL = "half of g: no adhesion railway accelerates or brakes harder"
YAML_KEYS: dict = {
    "name": KeyRange("", 0, 0, required=False, why="display name (a string)"),
    "tare_mass_kg": KeyRange("kg", 1e3, 1e7, why="1 t (a draisine) to 10,000 t (a long "
                             "freight train)"),
    "rated_passenger_load_kg": KeyRange("kg", 0, 1e7),
    "overload_passenger_load_kg": KeyRange("kg", 0, 1e7, why=">= the rated load"),
    "g_m_s2": KeyRange("m/s^2", 9.7, 9.9, why="Earth's surface gravity, 9.78 (equator) to "
                       "9.83 (poles)"),
    "powered_bogies": KeyRange("-", 1, 200, integer=True, why="a vehicle needs traction"),
    "unpowered_bogies": KeyRange("-", 0, 200, integer=True),
    "axles_per_bogie": KeyRange("-", 1, 4, integer=True),
    "drag_coefficient_cd": KeyRange("-", 0, 1, lo_open=True, why="C_d of eq. 2.16 (AREA: "
                                    "0.07 conventional equipment, 0.16 trailers on flat "
                                    "cars)"),
    "n_motors": KeyRange("-", 1, 1000, integer=True, why="a vehicle needs traction"),
    "motor_power_kw": KeyRange("kW", 0, 2e4, lo_open=True),
    "transfer_efficiency": KeyRange("-", 0, 1, lo_open=True, why="an efficiency (eta of "
                                    "eq. 2.41)"),
    "rotary_mass_coefficient": KeyRange("-", 1, 1.5, why="k_m = M_ef / M of eq. 2.69: "
                                        "rotating parts add inertia, so >= 1 (1.04-1.15 for "
                                        "passenger stock)"),
    "decel_limit_m_s2": KeyRange("m/s^2", 0, 5, lo_open=True, why=_ACCEL),
    "emergency_decel_m_s2": KeyRange("m/s^2", 0, 5, lo_open=True, why=_ACCEL + "; >= "
                                     "decel_limit_m_s2"),
    "jerk_limit_m_s3": KeyRange("m/s^3", 0, 10, lo_open=True),
    "line_speed_kmh": KeyRange("km/h", 0, 600, lo_open=True, why="the wheel-on-rail record "
                               "is 574.8 km/h (TGV, 2007)"),
    "regen_alpha_m_s2": KeyRange("m/s^2", 0, 10, lo_open=True),
    "supply_voltage_v": KeyRange("V", 0, 5e4, lo_open=True, why="DC 600-3000 V, AC 15-25 kV"),
    "accel_limit_m_s2": KeyRange("m/s^2", 0, 5, lo_open=True, required=False, why=_ACCEL),
    "thesis_davis": KeyRange("", 0, 0, required=False, why="a mapping, see YAML_NESTED"),
    "assumed_geometry": KeyRange("", 0, 0, required=False, why="a mapping, see YAML_NESTED"),
    "assumed_blending": KeyRange("", 0, 0, required=False, why="a mapping, see YAML_NESTED"),
}
"""Top-level keys of a vehicle YAML file (:meth:`Vehicle.from_yaml`) and their ranges."""

YAML_NESTED: dict = {
    "thesis_davis": {
        "A_N": KeyRange("N", 0, 1e6, lo_open=True),
        "B_N_per_m_s": KeyRange("N/(m/s)", 0, 1e5, lo_open=True),
        "C_N_per_m2_s2": KeyRange("N/(m/s)^2", 0, 1e4, lo_open=True),
    },
    "assumed_geometry": {  # every key optional
        "length_m": KeyRange("m", 0, 3000, lo_open=True),
        "frontal_area_m2": KeyRange("m^2", 0, 20, lo_open=True),
        "perimeter_m": KeyRange("m", 0, 30, lo_open=True),
        "inter_vehicle_gap_m": KeyRange("m", 0, 10),
        "n_pantographs": KeyRange("-", 0, 20, integer=True),
        "n_cars": KeyRange("-", 1, 200, integer=True),
    },
    "assumed_blending": {
        "chain_efficiency": KeyRange("-", 0, 1, lo_open=True, why="an efficiency"),
        "noload_loss_kw": KeyRange("kW", 0, 1e4),
        "fade_full_above_kmh": KeyRange("km/h", 0, 50),
        "fade_zero_below_kmh": KeyRange("km/h", 0, 50),
        "aux_power_kw": KeyRange("kW", 0, 1e4),
    },
}
"""Keys of the nested mappings of a vehicle YAML file and their ranges."""


class _UniqueKeyLoader(yaml.SafeLoader):
    """A safe YAML loader that refuses a key given twice (PyYAML keeps the last silently)."""


def _construct_mapping(loader, node, deep=False):
    seen = {}
    for key_node, _ in node.value:
        key = loader.construct_object(key_node, deep=deep)
        if key in seen:
            raise yaml.constructor.ConstructorError(
                None, None, f"key {key!r} is given twice (lines {seen[key] + 1} and "
                f"{key_node.start_mark.line + 1})", key_node.start_mark)
        seen[key] = key_node.start_mark.line
    return yaml.SafeLoader.construct_mapping(loader, node, deep)


_UniqueKeyLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG,
                                 _construct_mapping)


def _load_vehicle_yaml(path: Path) -> dict:
    """The top-level mapping of a vehicle YAML file; errors name the file."""
    try:
        raw_bytes = path.read_bytes()
    except FileNotFoundError:
        raise FileNotFoundError(f"{path}: no such vehicle file") from None
    text = decode_text(path, raw_bytes, "a vehicle file is YAML text")
    try:
        raw = yaml.load(text, Loader=_UniqueKeyLoader)  # noqa: S506 (a SafeLoader subclass)
    except yaml.YAMLError as err:
        mark = getattr(err, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        problem = getattr(err, "problem", None) or str(err)
        raise ValueError(f"{path}: not valid YAML{where}: {problem}") from None
    if not isinstance(raw, dict):
        got = "an empty file" if raw is None else f"a {type(raw).__name__} {raw!r:.60}"
        raise ValueError(f"{path}: a vehicle file must be a mapping of 'key: value' lines "
                         f"(as data/vehicle/aalrt.yaml), got {got}")
    return raw


class _YamlChecker:
    """Checks of one vehicle file's keys and values; every message names file and key."""

    def __init__(self, path):
        self.path = path

    def keys(self, block: str, obj, specs: dict, all_required: bool | None = None):
        where = f"key {block!r}: " if block else ""
        if not isinstance(obj, dict):
            raise ValueError(f"{self.path}: {where}must be a mapping with keys "
                             f"{', '.join(specs)}, got {obj!r:.60}")
        known = list(specs)
        for k in obj:
            if k not in specs:
                close = difflib.get_close_matches(str(k), known, n=1, cutoff=0.6)
                hint = f"; did you mean {close[0]!r}?" if close else "."
                full = f"{block}.{k}" if block else str(k)
                raise ValueError(f"{self.path}: unknown key {full!r}{hint} Known keys"
                                 f"{' of ' + repr(block) if block else ''}: "
                                 f"{', '.join(known)}")
        for k, spec in specs.items():
            needed = spec.required if all_required is None else all_required
            if needed and k not in obj:
                full = f"{block}.{k}" if block else k
                raise ValueError(f"{self.path}: missing key {full!r} ({spec.describe()}"
                                 f"{'; ' + spec.why if spec.why else ''})")

    def value(self, key: str, x, spec: KeyRange):
        if not spec.unit and spec.lo == spec.hi == 0:  # a nested mapping, checked apart
            return x
        what = f"{self.path}: key {key!r}: {x!r}"
        if isinstance(x, bool) or not isinstance(x, (int, float)):
            kind = "a string" if isinstance(x, str) else (
                "empty" if x is None else f"a {type(x).__name__}")
            raise ValueError(f"{what} is {kind}; expected {spec.describe()}"
                             + (" (write the number without quotes or units)"
                                if isinstance(x, str) else ""))
        v = float(x)
        if not math.isfinite(v):
            raise ValueError(f"{what} must be finite; expected {spec.describe()}")
        if spec.integer:
            if v != int(v):
                raise ValueError(f"{what} is not a whole number; expected {spec.describe()}")
            v = int(v)
        low = v <= spec.lo if spec.lo_open else v < spec.lo
        high = v >= spec.hi if spec.hi_open else v > spec.hi
        if low or high:
            raise ValueError(f"{what} is outside the allowed range: expected "
                             f"{spec.describe()}{' (' + spec.why + ')' if spec.why else ''}")
        return v


@dataclass(frozen=True)
class Vehicle:
    """Parameters of one light-rail vehicle, in SI units.

    Build the AALRT vehicle with :meth:`Vehicle.aalrt`; change a parameter with
    :func:`dataclasses.replace` or :meth:`with_load`. Every mass-dependent force
    (grade, adhesion, braking-force limit, kinetic energy, AREA Davis coefficients)
    is computed from :attr:`mass_kg`, so a new passenger load propagates everywhere.

    Parameters
    ----------
    tare_mass_kg : float
        Empty vehicle mass, Table 3.1. [kg]
    passenger_load_kg : float
        Passenger mass on board. [kg]
    rated_passenger_load_kg, overload_passenger_load_kg : float
        Rated and overload passenger capacity, Table 3.1; a load above the overload
        capacity warns. [kg]
    g : float
        Gravitational acceleration. [m/s^2]
    powered_bogies, unpowered_bogies, axles_per_bogie : int
        Running gear, Table 3.3.
    drag_coefficient : float
        Head/tail drag coefficient C_d of eq. 2.16. [-]
    n_motors, motor_power_W : int, float
        Traction motors, eq. 3.9. [-], [W]
    transfer_efficiency : float
        Energy transfer efficiency eta of eq. 2.41. [-]
    rotary_mass_coefficient : float
        k_m of eq. 2.69. [-]
    decel_limit, emergency_decel : float
        Normal and emergency braking deceleration limits, section 3.5. [m/s^2]
    jerk_limit : float
        Jerk limit, appendix A.1. [m/s^3]
    line_speed : float
        Line speed, eq. 4.1. [m/s]
    regen_alpha : float
        Wang-Rakha parameter alpha_re of eq. 2.79. [m/s^2]
    supply_voltage : float
        Catenary voltage. [V]
    davis : {"thesis", "area"} or tuple of 3 floats
        Running-resistance coefficients: ``"thesis"`` (eq. 3.8, default),
        ``"area"`` (eq. 2.16 recomputed from mass, axles and C_d), or explicit
        ``(A [N], B [N/(m/s)], C [N/(m/s)^2])``. See
        :func:`aalrt.physics.resistance.davis_coefficients`.
    adhesion_model : {"sncf", "curtius_kniffler", "jnr"}
        Adhesion coefficient, eq. 2.39 (default), 2.38 or 2.40.
    regen_model : {"physical", "thesis", "wang_rakha", "constant"}
        How braking force is split between the electric and friction brakes and what
        fraction of the electric brake's work reaches the DC link (:mod:`aalrt.physics.blending`):
        ``"physical"`` (default) electric brake first, friction only beyond its limits,
        traction-chain efficiency with no-load losses; ``"thesis"`` the thesis's
        application of eq. 2.79 (eta of the *total* deceleration on the electric force,
        needed to reproduce its tables); ``"wang_rakha"`` eq. 2.79 as its authors use it
        (a recovered fraction of all the braking energy at the wheels); ``"constant"``
        electric brake first with a constant ``regen_constant`` (the TTOBench model).
    regen_constant : float
        Efficiency used when ``regen_model="constant"``. [-]
    regen_chain_efficiency : float
        Physical model: efficiency of the traction chain (motor, gearbox, inverter) in
        braking at rated power, assumed 0.85 (see ``data/vehicle/aalrt.yaml``). [-]
    regen_noload_loss_W : float
        Physical model: losses of the chain while the electric brake is on, independent of
        power (magnetising, switching, cooling), assumed 10 kW. [W]
    regen_fade_speeds : tuple of 2 floats
        Physical model: the electric brake gives full force above the first speed and none
        below the second, linearly in between (assumed 8 and 3 km/h). [m/s]
    aux_power_W : float
        Auxiliary load (HVAC, lighting, compressor, control), served first from
        regeneration while braking; assumed 40 kW. [W]
    accel_limit : float
        Acceleration limit; the thesis gives none, assumed 1.0 m/s^2 (as its normal
        braking limit). Read by :func:`aalrt.driving.run.simulate_run` and
        :func:`aalrt.optimal_run`. [m/s^2]
    traction_power_W, traction_force_N : float or None
        Wheel-power and force limits of traction; ``None`` means the thesis's eta P_max
        (eq. 2.41) and the adhesion limit (eq. 2.33). [W], [N]
    regen_power_W, regen_force_N : float or None
        Wheel-power and force limits of the electric brake; ``None`` means the thesis's
        eq. 2.43 (equal to the tractive-effort limits). [W], [N]
    friction_force_N : float or None
        Largest friction (pneumatic) braking force; ``None``: not limiting; 0: the vehicle
        has no friction brake (all braking is electric). :class:`aalrt.BrakingProblem`
        (the brakes' capacity bounds each speed step), :func:`aalrt.driving.run.simulate_run` and
        :func:`aalrt.optimal_run` (its edge costing, :func:`aalrt.driving.edge_energy`)
        honour it. [N]
    tunnel_factor : float
        Factor on the aerodynamic (C) Davis term inside tunnels (1: no tunnel effect). [-]
    davis_scale : float
        Factor on all three Davis coefficients, for sensitivity studies (the thesis puts
        their uncertainty at about 20 %). [-]
    thesis_davis : tuple of 3 floats
        The printed eq. 3.8 coefficients at rated load. [N, N/(m/s), N/(m/s)^2]
    geometry : dict
        Assumed geometry for the indicative formulas of section 2.1.3 (not in the thesis).
    """

    tare_mass_kg: float = 44000.0
    passenger_load_kg: float = 15240.0
    rated_passenger_load_kg: float = 15240.0
    overload_passenger_load_kg: float = 19020.0
    g: float = 9.81
    powered_bogies: int = 2
    unpowered_bogies: int = 1
    axles_per_bogie: int = 2
    drag_coefficient: float = 0.07
    n_motors: int = 4
    motor_power_W: float = 130e3
    transfer_efficiency: float = 0.7
    rotary_mass_coefficient: float = 1.0
    decel_limit: float = 1.0
    emergency_decel: float = 2.0
    jerk_limit: float = 2.0
    line_speed: float = 70 * KMH
    regen_alpha: float = 0.65
    supply_voltage: float = 750.0
    davis: str | tuple = "thesis"
    adhesion_model: str = "sncf"
    regen_model: str = "physical"
    regen_constant: float = 0.7
    regen_chain_efficiency: float = 0.85
    regen_noload_loss_W: float = 10e3
    regen_fade_speeds: tuple = (8 * KMH, 3 * KMH)
    aux_power_W: float = 40e3
    accel_limit: float = 1.0
    traction_power_W: float | None = None
    traction_force_N: float | None = None
    regen_power_W: float | None = None
    regen_force_N: float | None = None
    friction_force_N: float | None = None
    tunnel_factor: float = 1.0
    davis_scale: float = 1.0
    thesis_davis: tuple = (691.891, 0.58910, 1.556599)
    name: str = "AALRT LRV"
    geometry: dict = field(default_factory=dict, compare=False, repr=False)

    def __post_init__(self):
        for name in ("tare_mass_kg", "passenger_load_kg", "g", "motor_power_W",
                     "decel_limit", "line_speed", "regen_alpha"):
            check_nonnegative(name, getattr(self, name), allow_zero=name == "passenger_load_kg")
        check_nonnegative("jerk_limit", self.jerk_limit, allow_zero=False)
        for name in ("transfer_efficiency", "rotary_mass_coefficient", "regen_constant",
                     "davis_scale"):
            check_nonnegative(name, getattr(self, name), allow_zero=False)
        if isinstance(self.davis, str):
            check_choice("davis", self.davis, DAVIS_MODELS)
        elif len(self.davis) != 3:
            raise ValueError(f"davis must be 'thesis', 'area' or (A, B, C), got {self.davis!r}")
        check_choice("adhesion_model", self.adhesion_model, ADHESION_MODELS)
        check_choice("regen_model", self.regen_model, REGEN_MODELS)
        for name in ("regen_noload_loss_W", "aux_power_W"):
            check_nonnegative(name, getattr(self, name))
        check_nonnegative("accel_limit", self.accel_limit, allow_zero=False)
        check_nonnegative("tunnel_factor", self.tunnel_factor, allow_zero=False)
        for name in ("regen_chain_efficiency", "regen_constant", "transfer_efficiency"):
            eff = float(getattr(self, name))
            if not 0 < eff <= 1:
                raise ValueError(f"{name} must lie in (0, 1] (an efficiency), got {eff:g}")
        if not float(self.rotary_mass_coefficient) >= 1:
            raise ValueError(f"rotary_mass_coefficient must be >= 1 (k_m = M_ef / M of "
                             f"eq. 2.69: rotating parts add inertia), got "
                             f"{self.rotary_mass_coefficient!r}")
        check_int("n_motors", self.n_motors, minimum=1)
        check_int("powered_bogies", self.powered_bogies, minimum=1)
        check_int("unpowered_bogies", self.unpowered_bogies, minimum=0)
        check_int("axles_per_bogie", self.axles_per_bogie, minimum=1)
        for name in ("drag_coefficient", "supply_voltage", "emergency_decel"):
            check_nonnegative(name, getattr(self, name), allow_zero=False)
        if not isinstance(self.davis, str):
            for label, c in zip(("A", "B", "C"), self.davis, strict=True):
                check_nonnegative(f"davis {label}", c)
        for name in ("traction_power_W", "traction_force_N", "regen_power_W",
                     "regen_force_N"):
            if getattr(self, name) is not None:
                check_nonnegative(name, getattr(self, name), allow_zero=False)
        if self.friction_force_N is not None:  # 0: the vehicle has no friction brake
            check_nonnegative("friction_force_N", self.friction_force_N)
        fade = tuple(float(x) for x in self.regen_fade_speeds)
        if len(fade) != 2 or not fade[0] >= fade[1] >= 0:
            raise ValueError("regen_fade_speeds must be (full_force_above, zero_below) with "
                             f"full_force_above >= zero_below >= 0 [m/s], got "
                             f"{self.regen_fade_speeds!r}")
        if self.passenger_load_kg > self.overload_passenger_load_kg:
            warnings.warn(
                f"passenger_load_kg={self.passenger_load_kg:g} exceeds the overload capacity "
                f"{self.overload_passenger_load_kg:g} kg (Table 3.1)",
                UserWarning,
                stacklevel=3,
            )

    # ------------------------------------------------------------------ build
    @classmethod
    def from_yaml(cls, path: str | Path, **overrides) -> Vehicle:
        """Read a vehicle file in the format of ``data/vehicle/aalrt.yaml``.

        Every key is checked before a :class:`Vehicle` is built: the required keys, the
        optional ones and the range each value must lie in are listed in
        :data:`YAML_KEYS` (and the nested ``thesis_davis``, ``assumed_geometry`` and
        ``assumed_blending`` mappings in :data:`YAML_NESTED`). The ranges are physical
        where physics sets one (an efficiency in (0, 1], a mass factor k_m >= 1) and
        otherwise the span of real rail vehicles, wide enough for any of them (a line speed
        up to 600 km/h, the wheel-on-rail record being 574.8 km/h; accelerations and
        decelerations up to 5 m/s^2, half of g).

        Parameters
        ----------
        path : path-like
        **overrides
            :class:`Vehicle` fields that replace the file's (not checked against the file's
            ranges, only by :class:`Vehicle` itself).

        Raises
        ------
        FileNotFoundError
            No such file.
        ValueError
            Naming the file and the key: a file that is not UTF-8 text, not valid YAML or
            not a mapping (empty, a list); a duplicate, unknown (listing the known keys and
            the closest one) or missing key; a value that is not a number (a string, a
            boolean, a list), not an integer where a count is expected, or outside its range.
        """
        path = Path(path)
        raw = _load_vehicle_yaml(path)
        num = _YamlChecker(path)
        num.keys("", raw, YAML_KEYS)
        v = {key: num.value(key, raw[key], spec) for key, spec in YAML_KEYS.items()
             if key in raw and key != "name"}
        name = raw.get("name", "vehicle")
        if not isinstance(name, str) or not name.strip():
            raise ValueError(f"{path}: key 'name': {name!r} must be a non-empty string")
        nested = {}
        for block, specs in YAML_NESTED.items():
            if block in raw:
                obj = raw[block]
                required = block != "assumed_geometry"
                num.keys(block, obj, specs, all_required=required)
                nested[block] = {k: num.value(f"{block}.{k}", obj[k], spec)
                                 for k, spec in specs.items() if k in obj}
        if v["overload_passenger_load_kg"] < v["rated_passenger_load_kg"]:
            raise ValueError(f"{path}: key 'overload_passenger_load_kg': "
                             f"{raw['overload_passenger_load_kg']!r} kg is below "
                             f"'rated_passenger_load_kg' ({raw['rated_passenger_load_kg']!r} "
                             f"kg); the overload capacity must be >= the rated one")
        if v["emergency_decel_m_s2"] < v["decel_limit_m_s2"]:
            raise ValueError(f"{path}: key 'emergency_decel_m_s2': "
                             f"{raw['emergency_decel_m_s2']!r} m/s^2 is below "
                             f"'decel_limit_m_s2' ({raw['decel_limit_m_s2']!r} m/s^2); "
                             f"emergency braking must be at least the service rate")
        kwargs = dict(
            name=name,
            tare_mass_kg=v["tare_mass_kg"],
            passenger_load_kg=v["rated_passenger_load_kg"],
            rated_passenger_load_kg=v["rated_passenger_load_kg"],
            overload_passenger_load_kg=v["overload_passenger_load_kg"],
            g=v["g_m_s2"],
            powered_bogies=v["powered_bogies"],
            unpowered_bogies=v["unpowered_bogies"],
            axles_per_bogie=v["axles_per_bogie"],
            drag_coefficient=v["drag_coefficient_cd"],
            n_motors=v["n_motors"],
            motor_power_W=v["motor_power_kw"] * 1e3,
            transfer_efficiency=v["transfer_efficiency"],
            rotary_mass_coefficient=v["rotary_mass_coefficient"],
            decel_limit=v["decel_limit_m_s2"],
            emergency_decel=v["emergency_decel_m_s2"],
            jerk_limit=v["jerk_limit_m_s3"],
            line_speed=v["line_speed_kmh"] * KMH,
            regen_alpha=v["regen_alpha_m_s2"],
            supply_voltage=v["supply_voltage_v"],
            geometry=dict(nested.get("assumed_geometry", {})),
        )
        blend = nested.get("assumed_blending")
        if blend:
            if blend["fade_full_above_kmh"] < blend["fade_zero_below_kmh"]:
                raise ValueError(f"{path}: key 'assumed_blending.fade_full_above_kmh': "
                                 f"{blend['fade_full_above_kmh']:g} km/h is below "
                                 f"'fade_zero_below_kmh' ({blend['fade_zero_below_kmh']:g} "
                                 f"km/h); the electric brake fades out as the train slows")
            kwargs.update(
                regen_chain_efficiency=blend["chain_efficiency"],
                regen_noload_loss_W=blend["noload_loss_kw"] * 1e3,
                regen_fade_speeds=(blend["fade_full_above_kmh"] * KMH,
                                   blend["fade_zero_below_kmh"] * KMH),
                aux_power_W=blend["aux_power_kw"] * 1e3,
            )
        if "accel_limit_m_s2" in v:
            kwargs["accel_limit"] = v["accel_limit_m_s2"]
        td = nested.get("thesis_davis")
        if td:
            kwargs["thesis_davis"] = (td["A_N"], td["B_N_per_m_s"], td["C_N_per_m2_s2"])
        kwargs.update(overrides)
        return cls(**kwargs)

    @classmethod
    def from_ttobench(cls, path: str | Path, tunnel_cross_section_m2: float | None = None,
                      strict: bool = True, **overrides) -> Vehicle:
        """Build the vehicle a TTOBench train file describes (:mod:`aalrt.io.ttobench`).

        Every field is validated by :func:`aalrt.io.ttobench.read_train` (units, signs and
        the plausible ranges of :data:`aalrt.io.ttobench.TRAIN_RANGES`: 1 t to 10,000 t,
        up to 600 km/h, accelerations up to 5 m/s^2, ...). How the fields map, and which
        solver reads each (``sim``: :func:`aalrt.driving.run.simulate_run`, the speed-step model;
        ``brk``: :class:`aalrt.BrakingProblem` and :func:`aalrt.solve`, the braking phase
        ``sim`` uses; ``dp``: :func:`aalrt.optimal_run`; ``nlp``:
        :func:`aalrt.driving.optimal_run_nlp`):

        ====================================  =========================  ==================
        TTOBench field                        Vehicle field              read by
        ====================================  =========================  ==================
        mass                                  ``tare_mass_kg`` (no       all
                                              passenger load)
        rho                                   ``rotary_mass_coefficient``  all
                                              = 1 + rho
        max traction power / force            ``traction_power_W`` /     sim, dp, nlp (brk:
                                              ``traction_force_N``       default v0 only)
        max reg braking power / force         ``regen_power_W`` /        brk, sim, dp, nlp
                                              ``regen_force_N``
        max pn braking force                  ``friction_force_N``       brk, sim, dp, nlp
        max acceleration                      ``accel_limit``            sim, dp, nlp
        max deceleration                      ``decel_limit``            all
        max speed                             ``line_speed``             all
        rolling resistance r0, r1, r2         ``davis`` (A, B, C)        all
        efficiency traction                   ``transfer_efficiency``    sim, dp, nlp
        efficiency reg brake                  ``regen_constant``         all
                                              (``regen_model=
                                              "constant"``)
        tunnel resistance                     ``tunnel_factor``          sim, brk (zone), dp
        length, num coaches, num seats        ``geometry``               none
        ====================================  =========================  ==================

        ``max pn braking force``: a value (0 included) limits the friction brake, 0 meaning
        the train has *none* (every newton of braking must be electric); an omitted field
        leaves it unlimited (``None``). ``brk`` and ``sim`` bound each step's braking by
        the electric brake's limit plus it (the train brakes earlier where that is below
        ``decel_limit``), ``dp`` checks it on every edge, ``nlp`` bounds its friction force
        by it. ``brk`` reads the traction limits only for its default start speed (the
        balancing speed, where no ``v0`` is given). The track's fields and which solver
        reads each: :mod:`aalrt.io.ttobench`.
        When ``max acceleration`` / ``max deceleration`` are omitted they
        are the force limits: max traction force / M_ef and (max reg + pn braking force) /
        M_ef. The efficiencies are both 1 when the file gives none; there is no auxiliary
        load (``aux_power_W`` = 0); ``tunnel_factor`` = 1 + c_t / r2 at
        ``tunnel_cross_section_m2`` (interpolated; the smallest listed cross section by
        default). The jerk limit (read by ``brk`` and ``sim``) and the adhesion model stay
        the AALRT's; ``emergency_decel`` is max(2 m/s^2, ``decel_limit``) and, like
        ``supply_voltage``, read by no solver.
        """
        from .ttobench import train_vehicle_kwargs

        kwargs = train_vehicle_kwargs(path, tunnel_cross_section_m2, strict=strict)
        kwargs.update(overrides)
        return cls(**kwargs)

    @classmethod
    def from_file(cls, path: str | Path, **overrides) -> Vehicle:
        """Read a vehicle file, choosing the reader from the suffix.

        ``.yaml``/``.yml``: :meth:`from_yaml` (the format of ``data/vehicle/aalrt.yaml``);
        ``.json``: :meth:`from_ttobench` (a TTOBench train).
        """
        path = Path(path)
        suffix = path.suffix.lower()
        if suffix in (".yaml", ".yml"):
            return cls.from_yaml(path, **overrides)
        if suffix == ".json":
            return cls.from_ttobench(path, **overrides)
        raise ValueError(f"{path}: unknown vehicle-file suffix {path.suffix!r}; aalrt reads "
                         f"'.yaml'/'.yml' (the format of data/vehicle/) and '.json' (a "
                         f"TTOBench train)")

    @classmethod
    def aalrt(cls, passenger_load_kg: float | None = None, **overrides) -> Vehicle:
        """The AALRT vehicle of the thesis, at rated load unless told otherwise.

        Parameters
        ----------
        passenger_load_kg : float, optional
            Passenger mass; ``None`` means the rated load of Table 3.1 (15,240 kg). [kg]
        **overrides
            Any other :class:`Vehicle` field, e.g. ``g=9.8`` or ``davis="area"``.
        """
        if passenger_load_kg is not None:
            overrides["passenger_load_kg"] = passenger_load_kg
        return cls.from_yaml(data_dir() / "vehicle" / "aalrt.yaml", **overrides)

    def with_load(self, passenger_load_kg: float) -> Vehicle:
        """The same vehicle carrying ``passenger_load_kg`` of passengers. [kg]"""
        return dataclasses.replace(self, passenger_load_kg=passenger_load_kg)

    # ------------------------------------------------------------- derived
    @property
    def mass_kg(self) -> float:
        """Total mass M = tare + passengers. [kg]"""
        return float(self.tare_mass_kg + self.passenger_load_kg)

    @property
    def rated_mass_kg(self) -> float:
        """Mass at rated passenger load (59,240 kg for the AALRT). [kg]"""
        return float(self.tare_mass_kg + self.rated_passenger_load_kg)

    @property
    def effective_mass_kg(self) -> float:
        """Effective mass M_ef = k_m M including rotating parts, eq. 2.69. [kg]"""
        return self.rotary_mass_coefficient * self.mass_kg

    @property
    def n_axles(self) -> int:
        """Number of axles (6 for the AALRT). [-]"""
        return (self.powered_bogies + self.unpowered_bogies) * self.axles_per_bogie

    @property
    def axle_load_t(self) -> float:
        """Mass per axle w_p, eq. 3.6 (9.8733 t at rated load). [t]"""
        return self.mass_kg / self.n_axles / 1000

    @property
    def max_power_W(self) -> float:
        """Total motor power P_max, eq. 3.9 (520 kW). [W]"""
        return float(self.n_motors * self.motor_power_W)

    @property
    def kinetic_energy_at_line_speed_J(self) -> float:
        """Kinetic energy at line speed, eq. 4.1 (11.1989 MJ at rated load). [J]"""
        return 0.5 * self.effective_mass_kg * self.line_speed**2
