"""The line: stations, runs and their track profiles (thesis Table A.1 and any other line).

A :class:`Line` is an ordered table of stations; :meth:`Line.segment` gives the
:class:`Segment` (one run, one direction) between two neighbours. A segment carries its
track as functions of the position ``s`` along the run *in its direction of travel*
(0 at the departure platform, ``length_m`` at the stop):

``segment.gradient_at(s)`` [degree, positive uphill], ``segment.speed_limit_at(s)`` [m/s],
``segment.radius_at(s)`` [m, ``inf`` on straight track], ``segment.in_tunnel_at(s)`` [bool],
all vectorised over numpy arrays of ``s`` in [0, length_m]. A run read from the CSV of
Table A.1 is the *constant* case (one gradient, one optional speed limit, straight, no
tunnel), so every thesis number is unchanged. A run read from a track file has a
:class:`Profile`; its ``gradient_deg`` and ``speed_limit`` are then summaries only (the
length-weighted mean gradient, atan of the mean slope, and the lowest limit on the run),
and the physics (:func:`aalrt.driving.run.simulate_run`,
:meth:`aalrt.BrakingProblem.from_segment`) uses the profile where the train is.

File formats (:meth:`Line.from_file` dispatches on the suffix):

CSV (``.csv``, :meth:`Line.from_csv`, ``data/lines/aalrt_ayat_torhailoch.csv``)
    Comment lines start with ``#``. Columns ``station``, ``distance_m`` and
    ``gradient_deg``; optional ``aliases`` (';'-separated other spellings) and
    ``speed_limit_kmh``. Row i is the run from station i to station i+1 in file order, its
    gradient positive uphill in that direction. A last row whose ``distance_m`` and
    ``gradient_deg`` are blank is the *terminus*: the line ends there. A last row with a
    distance (as in Table A.1) is kept as an *open end* (``to_station is None``) rather than
    given an invented name. Station names and aliases must be unique (spacing, case and
    ``-_.`` ignored) and none may be ``(open end)``; every column is given once; distances
    from 10 m to 2,000 km; gradients within +/-10 degrees; speed limits from 5 to 600 km/h
    (blank: the vehicle's line speed); at most 10,000 rows (:data:`MAX_ROWS`).
TTOBench JSON (``.json``, :meth:`Line.from_ttobench`, ``data/lines/example_ttobench.json``)
    The track format of the TTOBench library, read in full and validated by
    :func:`aalrt.io.ttobench.read_track` (every declared unit honoured; gradients,
    speed limits, curvatures including clothoids, and tunnels kept as profiles). Station
    names: from a ``Stops: A; B; C`` line in ``metadata.description`` (TTOBench has no
    field for them), otherwise ``stop 1``, ``stop 2``, ... The last stop closes the line
    (no open end).

Speed limits apply at the train's position (a point-mass model: the train's length is not
added to a lower limit it enters or leaves).
"""

from __future__ import annotations

import difflib
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from .._validation import MAX_GRADIENT_DEG, decode_text
from .vehicle import data_dir

OPEN_END = "(open end)"
"""Label of the open end after a line's last row (reserved: no station may be named so)."""
MIN_RUN_M = 10.0
"""Shortest run between stations a line file may give (a 1 m run is a unit slip). [m]"""
MAX_RUN_M = 2.0e6
"""Longest run (2,000 km; the longest non-stop passenger runs are about 1,300 km). [m]"""
MIN_LIMIT_KMH = 5.0
"""Lowest speed limit a line file may give (5 km/h, walking pace of shunting). [km/h]"""
MAX_LIMIT_KMH = 600.0
"""Highest speed limit (the wheel-on-rail record is 574.8 km/h). [km/h]"""
MAX_ROWS = 10_000
"""Most station rows a line CSV may hold (a real line has a few hundred stations at most;
measured: 10,000 rows read in 0.13 s and their runs built in 0.10 s, a 2,000,000-row file refused
in 1.4-3.1 s on two shared cores)."""


def _key(name: str) -> str:
    """Normalised station name: case-folded, punctuation and spacing ignored."""
    return re.sub(r"[\s\-_.]+", "", str(name).casefold())


# --------------------------------------------------------------------------- profile
def _ends(starts: np.ndarray, length: float) -> np.ndarray:
    return np.r_[starts[1:], length]


def _refuse_first(path, bad_mask, column: str, cells, what: str) -> None:
    """Raise ValueError naming the first row where ``bad_mask`` holds: file, row (1-based, as
    a spreadsheet counts data rows), column, the cell as written, and ``what`` is allowed."""
    bad = np.flatnonzero(bad_mask)
    if bad.size:
        i = int(bad[0])
        raise ValueError(f"{path}: row {i + 1}, column '{column}': {cells.iloc[i]!r} {what}")


@dataclass(frozen=True, eq=False)
class Profile:
    """Track properties of one run against the position s along it, in its direction.

    Every array's first column is the start of a section [m], 0 for the first; a section
    runs to the next start (the last to ``length_m``). Lookups are right-continuous: at a
    section boundary the new section's value applies.

    Attributes
    ----------
    length_m : float
        Length of the run. [m]
    gradient : numpy.ndarray, shape (n, 2)
        [start, gradient], positive uphill in the direction of travel. [m], [degree]
    speed_limit : numpy.ndarray, shape (n, 2)
        [start, limit]; ``inf`` where none applies. [m], [m/s]
    curvature : numpy.ndarray, shape (n, 3)
        [start, curvature at start, curvature at end]: signed 1/radius (positive to the
        right), linear in between on a clothoid, 0 on straight track. [m], [1/m], [1/m]
    tunnels : numpy.ndarray, shape (n, 3)
        [start, end, cross section] of each tunnel. [m], [m], [m^2]
    """

    length_m: float
    gradient: np.ndarray
    speed_limit: np.ndarray
    curvature: np.ndarray
    tunnels: np.ndarray

    # ------------------------------------------------------------------ build
    @classmethod
    def constant(cls, length_m: float, gradient_deg: float,
                 speed_limit: float | None = None) -> Profile:
        """The profile of a Table A.1 run: one gradient, one limit, straight, no tunnel."""
        lim = np.inf if speed_limit is None else float(speed_limit)
        return cls(float(length_m), np.array([[0.0, float(gradient_deg)]]),
                   np.array([[0.0, lim]]), np.array([[0.0, 0.0, 0.0]]), np.zeros((0, 3)))

    @classmethod
    def from_track(cls, track, a: float, b: float) -> Profile:
        """The run from position ``a`` to ``b`` of a :class:`aalrt.io.ttobench.Track`. [m]"""
        grad = np.c_[track.gradients[:, 0], np.degrees(np.arctan(track.gradients[:, 1] / 1e3))]
        lim = track.speed_limits
        c = track.curvatures
        with np.errstate(divide="ignore"):
            curv = np.c_[c[:, 0], 1.0 / c[:, 1], 1.0 / c[:, 2]]  # 1/inf = 0
        tun = np.c_[track.tunnels[:, 0], track.tunnels[:, 0] + track.tunnels[:, 1],
                    track.tunnels[:, 2]] if track.tunnels.size else np.zeros((0, 3))
        full = cls(track.length_m, grad, lim, curv, tun)
        return full.slice(a, b)

    def slice(self, a: float, b: float) -> Profile:
        """The part between positions ``a`` < ``b``, shifted to start at 0. [m]"""
        def cut(arr):
            starts, ends = arr[:, 0], _ends(arr[:, 0], self.length_m)
            keep = (starts < b) & (ends > a)
            out = arr[keep].copy()
            out[:, 0] = np.maximum(out[:, 0], a) - a
            return out

        curv = self.curvature
        starts, ends = curv[:, 0], _ends(curv[:, 0], self.length_m)
        keep = np.flatnonzero((starts < b) & (ends > a))
        rows = []
        for k in keep:
            lo, hi = max(starts[k], a), min(ends[k], b)
            rows.append([lo - a, self._curv_in(k, lo), self._curv_in(k, hi)])
        tun = self.tunnels
        if tun.size:
            lo, hi = np.maximum(tun[:, 0], a), np.minimum(tun[:, 1], b)
            ok = hi > lo
            tun = np.c_[lo[ok] - a, hi[ok] - a, tun[ok, 2]]
        return Profile(float(b - a), cut(self.gradient), cut(self.speed_limit),
                       np.asarray(rows, dtype=float).reshape(-1, 3), tun.reshape(-1, 3))

    def reversed(self) -> Profile:
        """The same track driven the other way: s -> L - s, gradients and turns flipped."""
        L = self.length_m

        def flip(arr, values):
            ends = _ends(arr[:, 0], L)
            return np.c_[(L - ends)[::-1], values[::-1]]

        grad = flip(self.gradient, -self.gradient[:, 1])
        lim = flip(self.speed_limit, self.speed_limit[:, 1])
        curv = flip(self.curvature, np.c_[-self.curvature[:, 2], -self.curvature[:, 1]])
        tun = self.tunnels
        tun = (np.c_[L - tun[::-1, 1], L - tun[::-1, 0], tun[::-1, 2]] if tun.size
               else np.zeros((0, 3)))
        return Profile(L, grad, lim, curv, tun)

    # ---------------------------------------------------------------- lookups
    def _section(self, arr, s):
        return np.clip(np.searchsorted(arr[:, 0], s, side="right") - 1, 0, len(arr) - 1)

    def _curv_in(self, k, s):
        c = self.curvature
        x0, x1 = c[k, 0], _ends(c[:, 0], self.length_m)[k]
        span = np.where(x1 > x0, x1 - x0, 1.0)
        t = np.clip((np.asarray(s, dtype=float) - x0) / span, 0.0, 1.0)
        return c[k, 1] + (c[k, 2] - c[k, 1]) * t

    def gradient_at(self, s):
        return self.gradient[self._section(self.gradient, s), 1]

    def speed_limit_at(self, s):
        return self.speed_limit[self._section(self.speed_limit, s), 1]

    def curvature_at(self, s):
        k = self._section(self.curvature, s)
        return self._curv_in(k, s)

    def in_tunnel_at(self, s):
        s = np.asarray(s, dtype=float)
        if not self.tunnels.size:
            return np.zeros(s.shape, dtype=bool)
        t = self.tunnels
        return ((s[..., None] >= t[:, 0]) & (s[..., None] < t[:, 1])).any(axis=-1)

    def mean_gradient_deg(self, a: float = 0.0, b: float | None = None) -> float:
        """Length-weighted mean gradient on [a, b]: atan of the mean slope. [degree]"""
        b = self.length_m if b is None else b
        if b <= a:
            return float(self.gradient_at(min(max(a, 0.0), self.length_m)))
        starts, ends = self.gradient[:, 0], _ends(self.gradient[:, 0], self.length_m)
        w = np.clip(np.minimum(ends, b) - np.maximum(starts, a), 0.0, None)
        slope = np.tan(np.radians(self.gradient[:, 1]))
        return float(np.degrees(np.arctan((w * slope).sum() / (b - a))))

    def min_speed_limit(self, a: float = 0.0, b: float | None = None) -> float:
        """Lowest speed limit on [a, b) (``inf`` if none applies). [m/s]"""
        b = self.length_m if b is None else b
        starts, ends = self.speed_limit[:, 0], _ends(self.speed_limit[:, 0], self.length_m)
        on = (starts < max(b, a + 1e-9)) & (ends > a)
        return float(self.speed_limit[on, 1].min())

    def tunnel_fraction(self, a: float = 0.0, b: float | None = None) -> float:
        """Share of [a, b] inside tunnels. [-]"""
        b = self.length_m if b is None else b
        if not self.tunnels.size or b <= a:
            return 0.0
        t = self.tunnels
        inside = np.clip(np.minimum(t[:, 1], b) - np.maximum(t[:, 0], a), 0.0, None).sum()
        return float(inside / (b - a))


# --------------------------------------------------------------------------- segment
@dataclass(frozen=True)
class Segment:
    """One run between neighbouring stations, in one direction.

    Attributes
    ----------
    from_station, to_station : str or None
        Station names; ``to_station`` (forward) or ``from_station`` (reverse) is ``None``
        for the open end of Table A.1.
    length_m : float
        Inter-station distance. [m]
    gradient_deg : float
        Gradient in the direction of travel, positive uphill; for a run with a
        :attr:`profile`, the length-weighted mean (a summary, not the model). [degree]
    index : int
        Row of the line file (0-based) the run comes from.
    direction : {"forward", "reverse"}
        Forward is file order (Ayat-2 towards Tor Hailoch).
    speed_limit : float or None
        Speed limit of the run, if the line file gives one (column ``speed_limit_kmh``);
        ``None`` means the vehicle's line speed applies; for a run with a :attr:`profile`,
        the lowest limit on the run (a summary). [m/s]
    profile : Profile or None
        The track along the run in its direction of travel; ``None`` for the constant
        case (a Table A.1 row). Use the lookups below rather than reading it directly.
    """

    from_station: str | None
    to_station: str | None
    length_m: float
    gradient_deg: float
    index: int
    direction: str
    speed_limit: float | None = None
    profile: Profile | None = field(default=None, compare=False, repr=False)

    @property
    def is_open_end(self) -> bool:
        return self.from_station is None or self.to_station is None

    @property
    def label(self) -> str:
        return f"{self.from_station or OPEN_END} -> {self.to_station or OPEN_END}"

    @property
    def has_profile(self) -> bool:
        """True when the run has a track profile (not the constant case)."""
        return self.profile is not None

    def reversed(self) -> Segment:
        """The same run driven the other way (gradient sign flipped, profile mirrored)."""
        return Segment(self.to_station, self.from_station, self.length_m, -self.gradient_deg,
                       self.index, "reverse" if self.direction == "forward" else "forward",
                       self.speed_limit,
                       None if self.profile is None else self.profile.reversed())

    # ---------------------------------------------------------------- lookups
    def _positions(self, s):
        arr = np.asarray(s, dtype=float)
        tol = 1e-9 * max(self.length_m, 1.0)
        if np.any(~np.isfinite(arr)) or np.any(arr < -tol) or np.any(arr > self.length_m + tol):
            bad = arr[~(np.isfinite(arr) & (arr >= -tol) & (arr <= self.length_m + tol))]
            raise ValueError(f"position s = {float(bad.ravel()[0]):g} m is outside the run "
                             f"{self.label} (0 to {self.length_m:g} m)")
        return np.clip(arr, 0.0, self.length_m)

    @staticmethod
    def _out(x, like):
        x = np.asarray(x)
        return x if np.ndim(like) else x.item()

    def gradient_at(self, s):
        """Gradient at positions ``s`` along the run, positive uphill. [degree]

        Parameters
        ----------
        s : numeric
            Distance from the departure platform in the direction of travel, in
            [0, length_m]. [m]
        """
        x = self._positions(s)
        out = (np.full(x.shape, float(self.gradient_deg)) if self.profile is None
               else self.profile.gradient_at(x))
        return self._out(out, s)

    def speed_limit_at(self, s, vehicle=None):
        """Speed limit at positions ``s`` along the run. [m/s]

        Where the line gives no limit: the vehicle's ``line_speed`` if ``vehicle`` is
        given, otherwise ``inf``.
        """
        x = self._positions(s)
        if self.profile is None:
            out = np.full(x.shape, np.inf if self.speed_limit is None else self.speed_limit)
        else:
            out = np.asarray(self.profile.speed_limit_at(x), dtype=float)
        if vehicle is not None:
            out = np.where(np.isinf(out), vehicle.line_speed, out)
        return self._out(out, s)

    def radius_at(self, s):
        """Curve radius at positions ``s`` (magnitude; ``inf`` on straight track). [m]"""
        x = self._positions(s)
        if self.profile is None:
            return self._out(np.full(x.shape, np.inf), s)
        k = np.abs(np.asarray(self.profile.curvature_at(x), dtype=float))
        with np.errstate(divide="ignore"):
            return self._out(np.where(k > 0, 1.0 / np.where(k > 0, k, 1.0), np.inf), s)

    def in_tunnel_at(self, s):
        """Whether positions ``s`` lie in a tunnel. [bool]"""
        x = self._positions(s)
        out = (np.zeros(x.shape, dtype=bool) if self.profile is None
               else self.profile.in_tunnel_at(x))
        return self._out(out, s)

    def mean_gradient_deg(self, a: float = 0.0, b: float | None = None) -> float:
        """Length-weighted mean gradient on [a, b] (the whole run by default). [degree]"""
        if self.profile is None:
            return float(self.gradient_deg)
        b = self.length_m if b is None else b
        return self.profile.mean_gradient_deg(float(self._positions(a)),
                                              float(self._positions(b)))

    def min_speed_limit(self, a: float = 0.0, b: float | None = None) -> float:
        """Lowest speed limit on [a, b) (``inf`` where none applies). [m/s]"""
        if self.profile is None:
            return np.inf if self.speed_limit is None else float(self.speed_limit)
        b = self.length_m if b is None else b
        return self.profile.min_speed_limit(float(self._positions(a)),
                                            float(self._positions(b)))


# ------------------------------------------------------------------------------ line
class Line:
    """A line as an ordered table of stations (thin holder; see :meth:`segment`)."""

    def __init__(self, table: pd.DataFrame, name: str = "line", source: str | None = None,
                 closed: bool = False, profiles: list | None = None):
        self.name = name
        self.source = source
        self.closed = closed  # True: the last row is a terminus, not an open-end run
        self.table = table.reset_index(drop=True)
        self.profiles = profiles  # one Profile per forward run (row), or None
        self.track = None  # the aalrt.io.ttobench.Track a TTOBench line was read from
        self._lookup: dict[str, int] = {}
        where = source or name
        stations = [str(x) for x in self.table["station"]]
        aliases = (list(self.table["aliases"]) if "aliases" in self.table
                   else [""] * len(stations))
        reserved = _key(OPEN_END)
        for i, (station, alias) in enumerate(zip(stations, aliases, strict=True)):
            names = [station, *station.split("/")]
            names += [a for a in str(alias or "").split(";") if a.strip()]
            for n in names:
                k = _key(n)
                if not k:
                    continue
                if k == reserved:
                    raise ValueError(
                        f"{where}: row {i + 1}: the name {n.strip()!r} is reserved for the "
                        f"open end after a line's last row; give the station its own name")
                j = self._lookup.setdefault(k, i)
                if j != i:
                    what = "station name" if k == _key(station) else f"name {n.strip()!r}"
                    raise ValueError(
                        f"{where}: row {i + 1} ({station!r}): {what} is already used "
                        f"by row {j + 1} ({stations[j]!r}); station names "
                        f"and aliases must be unique (case, spacing and '-_.' ignored)")

    # ----------------------------------------------------------------- build
    @classmethod
    def from_file(cls, path: str | Path, name: str | None = None, **options) -> Line:
        """Read a line file, choosing the reader from the suffix.

        ``.csv``: :meth:`from_csv`; ``.json``: :meth:`from_ttobench` (``options`` such as
        ``names=`` or ``strict=`` go to it).

        Raises
        ------
        ValueError
            For another suffix, naming it and the allowed ones.
        """
        path = Path(path)
        suffix = path.suffix.lower()
        if suffix == ".csv":
            if options:
                raise TypeError(f"Line.from_csv takes no options {sorted(options)}")
            return cls.from_csv(path, name=name)
        if suffix == ".json":
            return cls.from_ttobench(path, name=name, **options)
        raise ValueError(f"{path}: unknown line-file suffix {path.suffix!r}; aalrt reads "
                         f"'.csv' (the format of data/lines/) and '.json' (a TTOBench track)")

    @classmethod
    def from_csv(cls, path: str | Path, name: str | None = None) -> Line:
        """Read a line file (format in the module docstring); errors name file, row and column.

        A last row whose ``distance_m`` and ``gradient_deg`` are blank is the terminus: the
        line ends there (no open-end run). A last row with a distance (as in Table A.1) is
        kept as an open end.

        Raises
        ------
        ValueError
            An empty, header-only or binary file; more than :data:`MAX_ROWS` rows; a missing
            or duplicated column; a blank station name or one named ``(open end)``; a value
            that is not a number, a distance outside [:data:`MIN_RUN_M`,
            :data:`MAX_RUN_M`], a gradient beyond +/-10 degrees, a speed limit outside
            [:data:`MIN_LIMIT_KMH`, :data:`MAX_LIMIT_KMH`] km/h; a blank distance anywhere
            but on the last row; duplicate station names or aliases.
        """
        import csv
        import io

        path = Path(path)
        raw = path.read_bytes()
        text = decode_text(path, raw, "a line file is CSV text", encoding="utf-8-sig")
        if "\x00" in text:
            raise ValueError(f"{path}: contains NUL bytes; a line file is CSV text, not binary")
        body = [ln for ln in text.splitlines() if ln.strip() and not ln.lstrip().startswith("#")]
        if not body:
            raise ValueError(f"{path}: the file is empty (no header, no rows); expected "
                             f"columns station, distance_m, gradient_deg")
        if len(body) - 1 > MAX_ROWS:
            raise ValueError(f"{path}: {len(body) - 1:,} rows; a line file holds one row per "
                             f"station and aalrt reads at most {MAX_ROWS:,} (the largest "
                             f"lines have a few hundred stations)")
        header = [h.strip() for h in next(csv.reader([body[0]], skipinitialspace=True))]
        seen: dict = {}
        for j, h in enumerate(header):
            if h in seen:
                raise ValueError(f"{path}: column {h!r} appears twice (columns {seen[h] + 1} "
                                 f"and {j + 1} of the header); each column must be given "
                                 f"once")
            seen[h] = j
        try:
            table = pd.read_csv(io.StringIO(text), comment="#", skipinitialspace=True)
            cells = pd.read_csv(io.StringIO(text), comment="#", skipinitialspace=True,
                                dtype=str, keep_default_na=False)  # as written, for messages
        except pd.errors.ParserError as err:
            raise ValueError(f"{path}: not a valid CSV table ({err})") from None
        missing = {"station", "distance_m", "gradient_deg"} - set(table.columns)
        if missing:
            raise ValueError(f"{path}: missing column(s) {sorted(missing)}; "
                             f"found {list(table.columns)}")
        if table.empty:
            raise ValueError(f"{path}: has a header but no rows; a line needs at least one "
                             f"station row")
        st = cells["station"].str.strip()
        blank = np.flatnonzero((st == "").to_numpy())
        if blank.size:
            raise ValueError(f"{path}: row {blank[0] + 1}, column 'station': the station name "
                             f"is blank")
        table["station"] = cells["station"]
        if "aliases" in table:
            table["aliases"] = cells["aliases"]
        n = len(table)
        dist_text = cells["distance_m"].str.strip()
        grad_text = cells["gradient_deg"].str.strip()
        closed = n >= 2 and dist_text.iloc[-1] == "" and grad_text.iloc[-1] == ""
        if n == 1 and dist_text.iloc[0] == "" and grad_text.iloc[0] == "":
            raise ValueError(f"{path}: the only row is a terminus (blank distance_m and "
                             f"gradient_deg); a line needs at least one run")
        rows = slice(0, n - 1 if closed else n)
        for col, text_col in (("distance_m", dist_text), ("gradient_deg", grad_text)):
            part = text_col.iloc[rows]
            num = pd.to_numeric(part.where(part != "", None), errors="coerce")
            bad = np.flatnonzero(num.isna().to_numpy())
            if bad.size:
                i = int(bad[0])
                hint = ""
                if part.iloc[i] == "" and i == n - 1:
                    hint = ("; a terminus row (the line ends there) leaves both "
                            "distance_m and gradient_deg blank")
                elif part.iloc[i] == "":
                    hint = "; only the last row (a terminus) may leave it blank"
                raise ValueError(f"{path}: row {i + 1}, column {col!r}: "
                                 f"{cells[col].iloc[i]!r} is not a number{hint}")
            table[col] = np.r_[num.to_numpy(dtype=float), [np.nan] * (n - len(num))]
        d = table["distance_m"].to_numpy()[rows]
        _refuse_first(path, ~(np.isfinite(d) & (d > 0)), "distance_m", cells["distance_m"],
                      "must be a finite distance > 0 m")
        _refuse_first(path, (d < MIN_RUN_M) | (d > MAX_RUN_M), "distance_m",
                      cells["distance_m"],
                      f"m is not a plausible run between stations; aalrt accepts {MIN_RUN_M:g} m "
                      f"to {MAX_RUN_M / 1e3:,.0f} km (distances are in metres)")
        g = table["gradient_deg"].to_numpy()[rows]
        _refuse_first(path, ~(np.abs(g) <= MAX_GRADIENT_DEG), "gradient_deg",
                      cells["gradient_deg"], f"is beyond +/-{MAX_GRADIENT_DEG:g} degrees")
        if "speed_limit_kmh" in table:
            text_col = cells["speed_limit_kmh"].str.strip()
            num = pd.to_numeric(text_col.where(text_col != "", None), errors="coerce")
            given = (text_col != "").to_numpy()
            vals = num.to_numpy(dtype=float)
            _refuse_first(path, given & ~(np.isfinite(vals) & (vals > 0)), "speed_limit_kmh",
                          text_col, "must be a finite speed > 0 km/h (or blank for the "
                          "vehicle's line speed)")
            _refuse_first(path, given & ((vals < MIN_LIMIT_KMH) | (vals > MAX_LIMIT_KMH)),
                          "speed_limit_kmh", text_col,
                          f"km/h is not a plausible speed limit; aalrt accepts {MIN_LIMIT_KMH:g} "
                          f"to {MAX_LIMIT_KMH:g} km/h (or blank for the vehicle's line speed)")
            if closed and given[-1]:
                raise ValueError(f"{path}: row {n}, column 'speed_limit_kmh': the terminus "
                                 f"row (blank distance) has no run, so no speed limit; leave "
                                 f"it blank")
            table["speed_limit_kmh"] = vals
        table["station"] = st
        if "aliases" in table:
            table["aliases"] = table["aliases"].fillna("")
        return cls(table, name=name or path.stem, source=str(path), closed=closed)

    @classmethod
    def from_ttobench(cls, path: str | Path, name: str | None = None, names=None,
                      strict: bool = True) -> Line:
        """Read a TTOBench track (:func:`aalrt.io.ttobench.read_track`) with its profiles.

        Parameters
        ----------
        path : path-like
        name : str, optional
            Line name; the track's ``metadata.id`` by default.
        names : sequence of str, optional
            Stop names (else from ``metadata.description``, else ``stop 1``, ...).
        strict : bool
            Also reject unknown fields and an id that differs from the file name.

        Raises
        ------
        ValueError
            Naming the file, the field and the entry for a malformed track.
        """
        from .ttobench import read_track

        track = read_track(path, names=names, strict=strict)
        stops = track.stops_m
        rows, profiles = [], []
        for i in range(stops.size - 1):
            prof = Profile.from_track(track, stops[i], stops[i + 1])
            lim = prof.min_speed_limit()
            rows.append(dict(station=track.names[i], distance_m=float(stops[i + 1] - stops[i]),
                             gradient_deg=prof.mean_gradient_deg(),
                             speed_limit_kmh=lim * 3.6))
            profiles.append(prof)
        rows.append(dict(station=track.names[-1], distance_m=np.nan, gradient_deg=np.nan,
                         speed_limit_kmh=np.nan))
        line = cls(pd.DataFrame(rows), name=name or track.id, source=str(path), closed=True,
                   profiles=profiles)
        line.track = track
        return line

    @classmethod
    def aalrt(cls) -> Line:
        """The AALRT East-West line from Ayat-2, Table A.1 (22 rows)."""
        return cls.from_csv(data_dir() / "lines" / "aalrt_ayat_torhailoch.csv", name="AALRT")

    # ---------------------------------------------------------------- lookup
    @property
    def stations(self) -> list[str]:
        """Station names in file order."""
        return list(self.table["station"])

    def station_index(self, name: str) -> int:
        """Row of station ``name`` (any accepted spelling, case-insensitive).

        Raises
        ------
        ValueError
            For an unknown name, listing the valid names and the closest match.
        """
        try:
            return self._lookup[_key(name)]
        except KeyError:
            close = difflib.get_close_matches(_key(name), list(self._lookup), n=1, cutoff=0.5)
            hint = f" Closest match: {self.stations[self._lookup[close[0]]]!r}." if close else ""
            from .._validation import show

            raise ValueError(f"unknown station {show(name)} on line {self.name}.{hint} "
                             f"Valid names: {', '.join(self.stations)}") from None

    def segment(self, from_station: str, to_station: str | None) -> Segment:
        """The run between two neighbouring stations; the order of names gives the direction.

        ``to_station=None`` (or ``from_station=None``) names the open end after the last row.

        Raises
        ------
        ValueError
            For unknown stations, or stations that are not neighbours.
        """
        if from_station is None and to_station is None:
            raise ValueError("from_station and to_station cannot both be None")
        last = len(self.table) - 1
        if (to_station is None or from_station is None) and self.closed:
            raise ValueError(f"line {self.name} ends at {self.stations[-1]!r}: it has no open end")
        if to_station is None or from_station is None:
            name = from_station if to_station is None else to_station
            i = self.station_index(name)
            if i != last:
                raise ValueError(f"only the last station {self.stations[last]!r} has an open end "
                                 f"run in {self.name}; got {name!r}")
            seg = self._forward(last)
            return seg if to_station is None else seg.reversed()
        i, j = self.station_index(from_station), self.station_index(to_station)
        if j == i + 1 and not (self.closed and i == last):
            return self._forward(i)
        if i == j + 1:
            return self._forward(j).reversed()
        if i == j:
            raise ValueError(f"from_station and to_station both name {self.stations[i]!r}: a "
                             f"run goes from one station to a neighbouring one")
        raise ValueError(
            f"{self.stations[i]!r} and {self.stations[j]!r} are not neighbouring stations "
            f"(rows {i + 1} and {j + 1}); aalrt models one inter-station run at a time"
        )

    def _columns(self):
        t = self.table
        lim = (t["speed_limit_kmh"].to_numpy(dtype=float) if "speed_limit_kmh" in t
               else np.full(len(t), np.nan))
        return (list(t["station"]), t["distance_m"].to_numpy(dtype=float),
                t["gradient_deg"].to_numpy(dtype=float), lim)

    def _forward(self, i: int, columns=None) -> Segment:
        stations, dist, grad, lim = self._columns() if columns is None else columns
        to = stations[i + 1] if i + 1 < len(stations) else None
        limit = None if np.isnan(lim[i]) else float(lim[i]) / 3.6
        prof = self.profiles[i] if self.profiles is not None else None
        return Segment(stations[i], to, float(dist[i]), float(grad[i]), i, "forward", limit,
                       prof)

    def runs(self) -> list[Segment]:
        """Every run, forward (file order) then reverse (back towards the first station)."""
        n = len(self.table) - (1 if self.closed else 0)
        cols = self._columns()
        fwd = [self._forward(i, cols) for i in range(n)]
        return fwd + [s.reversed() for s in reversed(fwd)]

    def segments(self) -> pd.DataFrame:
        """Every run in both directions as a table (one row per :class:`Segment`)."""
        rows = [dict(from_station=s.from_station, to_station=s.to_station, length_m=s.length_m,
                     gradient_deg=s.gradient_deg, direction=s.direction, index=s.index,
                     open_end=s.is_open_end, label=s.label) for s in self.runs()]
        return pd.DataFrame(rows)

    def __repr__(self) -> str:
        return f"Line({self.name!r}, {len(self.table)} stations)"
