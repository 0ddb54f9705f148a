"""The 750 V DC network: substations, conductors, wayside stores and inverting substations.

Thin holders of parameters (the physics is in :mod:`aalrt.supply.loadflow`), read from
``data/power/aalrt_substations.yaml``, where every value is ASSUMED with its reasoning: the
thesis gives only the nominal 750 V. Voltage limits are those of EN 50163 for 750 V DC
systems: U_max1 = 900 V (highest permanent voltage, regeneration is curtailed above it) and
U_min1 = 500 V (lowest permanent voltage, traction is flagged below it).

Positions are chainages along the forward direction of the line (Ayat-2 = 0 m). [m]

Two conductor models (``Network.conductors``):

``"two-track"`` (the AALRT file's default)
    each track's catenary and its rails form one loop of resistance (r_catenary + r_rail) per
    metre *of that track*; the two tracks are joined (cross-bonded, positive and return) only at
    the substations. A train on one track then reaches the other track's copper only through a
    substation.
``"single"``
    one equivalent conductor for both tracks, paralleled everywhere (resistances per metre of
    route, both tracks together). It underestimates line losses against the two-track model
    (:mod:`aalrt.supply.loadflow`) and is kept as an option.

Reference headways of the East-West line (:data:`REFERENCE_HEADWAYS_S`, also in the data file):
3 min planned (ERC's next step), 6 min design at opening (ERC), 20-25 min in 2024 service
(13-17 of the 41 cars in use).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml

from ..io.vehicle import data_dir

EN50163_750V = {"U_min1": 500.0, "U_n": 750.0, "U_max1": 900.0}
"""EN 50163 permanent voltage limits for 750 V DC traction systems. [V]"""

CONDUCTOR_MODELS = ("two-track", "single")
"""The conductor models a :class:`Network` can use (module docstring)."""

REFERENCE_HEADWAYS_S = {"planned": 180.0, "design": 360.0, "service_2024": (1200.0, 1500.0)}
"""Reference headways of the AALRT East-West line: 3 min planned by ERC, 6 min design at
opening (ERC), 20-25 min in 2024 service (13-17 of 41 cars in use). [s]"""

_FILE_KEYS = ("name", "nominal_voltage_v", "max_voltage_v", "min_voltage_v", "conductors",
              "substation_defaults", "substations", "storage_defaults", "reversible_defaults",
              "reference_headways_s")
_SUBSTATION_KEYS = ("name", "position_m", "no_load_voltage_v", "internal_resistance_ohm",
                    "rating_kw")


def _positive(name: str, value, allow_zero: bool = False) -> float:
    v = float(value)
    if not np.isfinite(v) or v < 0 or (v == 0 and not allow_zero):
        allowed = ">= 0" if allow_zero else "> 0"
        raise ValueError(f"{name} must be finite and {allowed}, got {value!r}")
    return v


@dataclass(frozen=True)
class Substation:
    """A diode-rectifier substation: no-load voltage behind an internal resistance.

    Parameters
    ----------
    name : str
    position_m : float
        Chainage along the line. [m]
    no_load_voltage : float
        Open-circuit voltage E_0. [V]
    internal_resistance : float
        R_s; the output current is max((E_0 - V) / R_s, 0) (the diode). [ohm]
    rating_W : float
        Rating, reported only. [W]
    """

    name: str
    position_m: float
    no_load_voltage: float = 825.0
    internal_resistance: float = 0.02
    rating_W: float = 2.5e6

    def __post_init__(self):
        # finite here; whether it lies on the line, [0, length_m], the Network checks
        if not np.isfinite(float(self.position_m)):
            raise ValueError(f"substation {self.name!r} position_m must be a finite chainage "
                             f"[m], got {self.position_m!r}")
        _positive(f"substation {self.name!r} no_load_voltage", self.no_load_voltage)
        _positive(f"substation {self.name!r} internal_resistance", self.internal_resistance)
        _positive(f"substation {self.name!r} rating_W", self.rating_W)


@dataclass(frozen=True)
class Store:
    """A wayside energy store at a substation (supercapacitor or battery with its converter).

    Voltage-controlled, as wayside stores are: it charges while its node is above
    ``charge_voltage`` (holding the node there), discharges while the node is below
    ``discharge_voltage``, each at most ``power_W``, within its energy. The round-trip
    efficiency is split evenly, sqrt(eta) each way.

    Parameters
    ----------
    substation : str
        Name of the substation it stands at.
    energy_J : float
        Usable energy. [J]
    power_W : float
        Charge and discharge power limit. [W]
    round_trip_efficiency : float
        In (0, 1]. [-]
    charge_voltage, discharge_voltage : float
        Thresholds, discharge below charge. [V]
    initial_soc : float
        State of charge at the start of the day, fraction of ``energy_J``. [-]
    """

    substation: str
    energy_J: float
    power_W: float = 1e6
    round_trip_efficiency: float = 0.9
    charge_voltage: float = 850.0
    discharge_voltage: float = 815.0
    initial_soc: float = 0.5

    def __post_init__(self):
        _positive(f"store at {self.substation!r} energy_J", self.energy_J, allow_zero=True)
        _positive(f"store at {self.substation!r} power_W", self.power_W, allow_zero=True)
        eta = float(self.round_trip_efficiency)
        if not 0 < eta <= 1:
            raise ValueError(f"store at {self.substation!r}: round_trip_efficiency must lie in "
                             f"(0, 1], got {self.round_trip_efficiency!r}")
        if not self.discharge_voltage < self.charge_voltage:
            raise ValueError(f"store at {self.substation!r}: discharge_voltage "
                             f"{self.discharge_voltage!r} V must be below charge_voltage "
                             f"{self.charge_voltage!r} V")
        if not 0 <= self.initial_soc <= 1:
            raise ValueError(f"store at {self.substation!r}: initial_soc must lie in [0, 1], "
                             f"got {self.initial_soc!r}")


@dataclass(frozen=True)
class Inverter:
    """An inverting (reversible) substation: returns energy to the grid above ``on_voltage``.

    Keep ``on_voltage`` apart from a store's ``charge_voltage`` (860 V and 850 V by default):
    two devices holding the same voltage side by side share the surplus arbitrarily.

    The current returned is max((V - V_on) / R, 0). No power limit is applied. [V], [ohm]
    """

    substation: str
    on_voltage: float = 860.0
    internal_resistance: float = 0.02

    def __post_init__(self):
        _positive(f"inverter at {self.substation!r} on_voltage", self.on_voltage)
        _positive(f"inverter at {self.substation!r} internal_resistance",
                  self.internal_resistance)


@dataclass(frozen=True)
class Network:
    """The line's DC network.

    Parameters
    ----------
    substations : tuple of Substation
    length_m : float
        Length of the electrified line; substations must lie within [0, length_m]. [m]
    catenary_ohm_per_km, rail_ohm_per_km : float
        Resistances of the overhead line and of the return rails per km: of *each track* under
        ``conductors="two-track"``, of the route (both tracks together) under ``"single"``.
        Zero makes a lossless line. [ohm/km]
    max_voltage, min_voltage : float
        EN 50163 permanent limits (900 V and 500 V for 750 V systems). [V]
    stores, inverters : tuple
        Wayside stores and inverting substations (empty by default).
    conductors : {"single", "two-track"}
        The conductor model (module docstring). A network built in code defaults to
        ``"single"``, the meaning its resistances always had; the AALRT file
        (:meth:`aalrt`) defaults to ``"two-track"``.
    """

    substations: tuple
    length_m: float
    catenary_ohm_per_km: float = 0.03
    rail_ohm_per_km: float = 0.01
    max_voltage: float = EN50163_750V["U_max1"]
    min_voltage: float = EN50163_750V["U_min1"]
    nominal_voltage: float = EN50163_750V["U_n"]
    stores: tuple = ()
    inverters: tuple = ()
    name: str = "network"
    source: str | None = field(default=None, compare=False)
    conductors: str = "single"

    def __post_init__(self):
        object.__setattr__(self, "substations", tuple(self.substations))
        object.__setattr__(self, "stores", tuple(self.stores))
        object.__setattr__(self, "inverters", tuple(self.inverters))
        _positive("length_m", self.length_m)
        _positive("catenary_ohm_per_km", self.catenary_ohm_per_km, allow_zero=True)
        _positive("rail_ohm_per_km", self.rail_ohm_per_km, allow_zero=True)
        if not self.substations:
            raise ValueError("a Network needs at least one substation")
        if self.conductors not in CONDUCTOR_MODELS:
            raise ValueError(f"conductors must be one of {CONDUCTOR_MODELS}, got "
                             f"{self.conductors!r}")
        names = [s.name for s in self.substations]
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            raise ValueError(f"substation names must be unique, {dup} appear more than once")
        for s in self.substations:
            if not 0 <= s.position_m <= self.length_m:
                raise ValueError(f"substation {s.name!r} at {s.position_m:g} m lies outside the "
                                 f"line [0, {self.length_m:g}] m (chainages from the first "
                                 f"terminus; a substation must stand on the line it feeds)")
            if s.no_load_voltage >= self.max_voltage:
                raise ValueError(f"substation {s.name!r}: no_load_voltage {s.no_load_voltage:g} V "
                                 f"must be below max_voltage {self.max_voltage:g} V")
        if not 0 < self.min_voltage < self.nominal_voltage < self.max_voltage:
            raise ValueError(f"need 0 < min_voltage < nominal_voltage < max_voltage, got "
                             f"{self.min_voltage!r}, {self.nominal_voltage!r}, "
                             f"{self.max_voltage!r} V")
        for dev in (*self.stores, *self.inverters):
            if dev.substation not in names:
                raise ValueError(f"{type(dev).__name__.lower()} at unknown substation "
                                 f"{dev.substation!r}; substations are {names}")
        for st in self.stores:
            if st.charge_voltage >= self.max_voltage:
                raise ValueError(f"store at {st.substation!r}: charge_voltage "
                                 f"{st.charge_voltage:g} V must be below max_voltage "
                                 f"{self.max_voltage:g} V")
        for inv in self.inverters:
            if inv.on_voltage >= self.max_voltage:
                raise ValueError(f"inverter at {inv.substation!r}: on_voltage "
                                 f"{inv.on_voltage:g} V must be below max_voltage "
                                 f"{self.max_voltage:g} V")

    # ----------------------------------------------------------------- build
    @classmethod
    def from_yaml(cls, path: str | Path, length_m: float | None = None,
                  conductors: str | None = None) -> Network:
        """Read a network file (format of ``data/power/aalrt_substations.yaml``).

        Parameters
        ----------
        path : str or Path
        length_m : float, optional
            Length of the line; default the last substation's position. A substation beyond
            it, or before 0 m, is an error naming the substation and the file. [m]
        conductors : {"two-track", "single"}, optional
            Conductor model; default the file's ``conductors.model`` (``"single"`` for a file
            with one pair of resistances, the older format).
        """
        path = Path(path)
        try:
            raw = yaml.safe_load(path.read_text())
        except yaml.YAMLError as err:
            raise ValueError(f"{path}: not valid YAML: {err}") from None
        if not isinstance(raw, dict):
            raise ValueError(f"{path}: a network file is a mapping of {list(_FILE_KEYS)}, got "
                             f"{type(raw).__name__}")
        unknown = sorted(set(raw) - set(_FILE_KEYS))
        if unknown:
            raise ValueError(f"{path}: unknown key(s) {unknown}; known keys are "
                             f"{list(_FILE_KEYS)}")
        if "substations" not in raw or not isinstance(raw["substations"], list):
            raise ValueError(f"{path}: missing field 'substations' (a list of "
                             f"{{name, position_m}})")
        d = raw.get("substation_defaults") or {}
        model, cat, rail = cls._conductors_of(path, raw.get("conductors") or {}, conductors)
        subs = []
        for i, s in enumerate(raw["substations"]):
            if not isinstance(s, dict):
                raise ValueError(f"{path}: substations[{i}] = {s!r} must be a mapping with "
                                 f"'name' and 'position_m'")
            bad = sorted(set(s) - set(_SUBSTATION_KEYS))
            if bad:
                raise ValueError(f"{path}: substations[{i}] ({s.get('name')!r}): unknown key(s) "
                                 f"{bad}; known keys are {list(_SUBSTATION_KEYS)}")
            try:
                subs.append(Substation(
                    str(s["name"]), float(s["position_m"]),
                    float(s.get("no_load_voltage_v", d.get("no_load_voltage_v", 825))),
                    float(s.get("internal_resistance_ohm",
                                d.get("internal_resistance_ohm", 0.02))),
                    1e3 * float(s.get("rating_kw", d.get("rating_kw", 2500)))))
            except KeyError as err:
                raise ValueError(f"{path}: substations[{i}] = {s!r}: missing field {err}") \
                    from None
            except (TypeError, ValueError) as err:
                raise ValueError(f"{path}: substations[{i}] = {s!r}: {err}") from None
        if not subs:
            raise ValueError(f"{path}: 'substations' is empty; a network needs at least one")
        length = length_m if length_m is not None else max(s.position_m for s in subs)
        try:
            return cls(tuple(subs), float(length), cat, rail,
                       float(raw.get("max_voltage_v", EN50163_750V["U_max1"])),
                       float(raw.get("min_voltage_v", EN50163_750V["U_min1"])),
                       float(raw.get("nominal_voltage_v", EN50163_750V["U_n"])),
                       name=str(raw.get("name", path.stem)), source=str(path),
                       conductors=model)
        except (TypeError, ValueError) as err:
            raise ValueError(f"{path}: {err}") from None

    @staticmethod
    def _conductors_of(path, cond: dict, conductors: str | None):
        """(model, catenary, rail) [ohm/km] from a file's ``conductors`` block."""
        if not isinstance(cond, dict):
            raise ValueError(f"{path}: 'conductors' must be a mapping, got {cond!r}")
        if "model" not in cond:  # the older format: one pair, the equivalent conductor
            unknown = sorted(set(cond) - {"catenary_ohm_per_km", "rail_ohm_per_km"})
            if unknown:
                raise ValueError(f"{path}: conductors: unknown key(s) {unknown}")
            if conductors not in (None, "single"):
                raise ValueError(f"{path}: conductors={conductors!r} asked for, but the file "
                                 f"gives only the equivalent single conductor")
            return ("single", float(cond.get("catenary_ohm_per_km", 0.03)),
                    float(cond.get("rail_ohm_per_km", 0.01)))
        unknown = sorted(set(cond) - {"model", "per_track", "equivalent"})
        if unknown:
            raise ValueError(f"{path}: conductors: unknown key(s) {unknown}; known keys are "
                             f"['model', 'per_track', 'equivalent']")
        model = cond["model"] if conductors is None else conductors
        if model not in CONDUCTOR_MODELS:
            raise ValueError(f"{path}: conductors model must be one of {CONDUCTOR_MODELS}, got "
                             f"{model!r}")
        block = "per_track" if model == "two-track" else "equivalent"
        vals = cond.get(block)
        if not isinstance(vals, dict):
            raise ValueError(f"{path}: conductors: missing block {block!r} for the "
                             f"{model!r} model")
        try:
            return model, float(vals["catenary_ohm_per_km"]), float(vals["rail_ohm_per_km"])
        except KeyError as err:
            raise ValueError(f"{path}: conductors.{block}: missing field {err}") from None
        except (TypeError, ValueError) as err:
            raise ValueError(f"{path}: conductors.{block}: {err}") from None

    @classmethod
    def aalrt(cls, length_m: float | None = None, conductors: str | None = None) -> Network:
        """The assumed AALRT network, ``data/power/aalrt_substations.yaml``.

        Nine substations, each track's catenary modelled (``conductors="two-track"``, the
        default); ``conductors="single"`` gives the equivalent single conductor instead.
        """
        return cls.from_yaml(data_dir() / "power" / "aalrt_substations.yaml", length_m,
                             conductors)

    def defaults(self) -> dict:
        """The ``storage_defaults`` and ``reversible_defaults`` of the source file (SI)."""
        raw = yaml.safe_load(Path(self.source).read_text()) if self.source else {}
        s = raw.get("storage_defaults", {})
        r = raw.get("reversible_defaults", {})
        return {"store": dict(energy_J=3.6e6 * s.get("energy_kwh", 10),
                              power_W=1e3 * s.get("power_kw", 1000),
                              round_trip_efficiency=s.get("round_trip_efficiency", 0.9),
                              charge_voltage=s.get("charge_voltage_v", 850),
                              discharge_voltage=s.get("discharge_voltage_v", 815)),
                "inverter": dict(on_voltage=r.get("on_voltage_v", 860),
                                 internal_resistance=r.get("internal_resistance_ohm", 0.02))}

    # --------------------------------------------------------------- options
    def with_storage(self, energy_J: float | None = None, at=None, **options) -> Network:
        """A copy with a store of ``energy_J`` at each substation named in ``at`` (all if None).

        Other :class:`Store` parameters default to the file's ``storage_defaults``.
        """
        kw = self.defaults()["store"] if self.source else {}
        kw.update(options)
        if energy_J is not None:
            kw["energy_J"] = energy_J
        names = [s.name for s in self.substations] if at is None else list(at)
        return dataclasses.replace(self, stores=tuple(Store(n, **kw) for n in names))

    def reversible(self, at=None, **options) -> Network:
        """A copy with an inverter at each substation named in ``at`` (all if None)."""
        kw = self.defaults()["inverter"] if self.source else {}
        kw.update(options)
        names = [s.name for s in self.substations] if at is None else list(at)
        return dataclasses.replace(self, inverters=tuple(Inverter(n, **kw) for n in names))

    def lossless(self) -> Network:
        """A copy with zero conductor resistance (every point of the line one node)."""
        return dataclasses.replace(self, catenary_ohm_per_km=0.0, rail_ohm_per_km=0.0)

    # ------------------------------------------------------------ quantities
    @property
    def ohm_per_m(self) -> float:
        """Loop resistance (catenary + rail) per metre: of one track under ``"two-track"``,
        of the route under ``"single"``. [ohm/m]"""
        return (self.catenary_ohm_per_km + self.rail_ohm_per_km) / 1e3

    @property
    def positions(self) -> np.ndarray:
        """Substation chainages. [m]"""
        return np.array([s.position_m for s in self.substations])

    def substation_index(self, name: str) -> int:
        for i, s in enumerate(self.substations):
            if s.name == name:
                return i
        raise ValueError(f"unknown substation {name!r}; substations are "
                         f"{[s.name for s in self.substations]}")
