"""Resistances to motion: running (Davis and its variants), grade and curve.

Thesis sections 2.1.1-2.1.6 and 3.2-3.3. All functions take SI inputs (speed in m/s,
mass in kg) and return newtons unless the docstring says otherwise; the printed formulas'
own units (km/h, tonnes, kN) are converted inside.

Discrepancy in the thesis (eq. 2.16 vs eq. 3.7)
------------------------------------------------
Evaluating the AREA modified Davis formula (eq. 2.16) at the rated AALRT mass
(59.24 t, 6 axles, C_d = 0.07) gives

    A = 4.4482 M (0.6 + 20/w_p)        = 691.89 N
    B = 4.4482 M 0.01/1.61             = 1.6367 N per km/h
    C = 4.4482 C_d / 1.61**2           = 0.12012 N per (km/h)^2

whereas eq. 3.7 prints B = 0.16364 N per km/h: ten times smaller (and eq. 3.8's
0.58910 N/(m/s) is that slip times 3.6). A and C agree (C to 0.02 %). The thesis's
tables were computed with the printed coefficients, so ``davis="thesis"`` (the default)
keeps them; ``davis="area"`` uses eq. 2.16 as written. The B term is small either way
(at 70 km/h it is 11.5 N against 115 N), which is why the tables barely notice it.

Note also that eq. 2.16 is the AREA formula in lbf per *short* ton with speeds in mph;
the thesis feeds it metric tonnes, a 10 % shift of A and B that we keep, as the thesis did.
"""

from __future__ import annotations

import numpy as np

from .._validation import ROECKL_MIN_RADIUS_M, check_gradient, check_nonnegative
from ..io.vehicle import KMH, Vehicle

LBF = 4.4482  # newtons per pound-force, as used in eq. 2.16
MPH_KMH = 1.61  # km/h per mph, as used in eq. 2.16


# ----------------------------------------------------------------- Davis family
def davis(speed, a: float, b: float, c: float):
    """Davis running resistance R_b = A + B v + C v^2, eq. 2.4.

    Parameters
    ----------
    speed : numeric
        Train speed, >= 0. [m/s]
    a, b, c : float
        Davis coefficients. [N], [N/(m/s)], [N/(m/s)^2]

    Returns
    -------
    numeric
        Running resistance. [N]
    """
    v = check_nonnegative("speed", speed)
    return a + b * v + c * v * v


def area_davis_coefficients(mass_kg: float, n_axles: int, drag_coefficient: float = 0.07):
    """Davis coefficients of the AREA modified Davis equation, eq. 2.16, in SI units.

    ``R = 4.4482 M (0.6 + 20/w_p + 0.01 V/1.61 + C_d (V/1.61)^2/(w_p n))`` with M in
    tonnes, w_p = M/n the tonnes per axle and V in km/h, as the thesis writes it.

    Parameters
    ----------
    mass_kg : float
        Vehicle mass including passengers. [kg]
    n_axles : int
        Number of axles n_p. [-]
    drag_coefficient : float
        Head/tail aerodynamic coefficient C_d (0.07 in the thesis). [-]

    Returns
    -------
    tuple of float
        (A [N], B [N/(m/s)], C [N/(m/s)^2]). At the rated AALRT mass:
        (691.89, 5.892, 1.5567) -- see the module docstring for the thesis's B.
    """
    m_t = float(check_nonnegative("mass_kg", mass_kg, allow_zero=False)) / 1000
    n = int(check_nonnegative("n_axles", n_axles, allow_zero=False))
    w_p = m_t / n
    a = LBF * m_t * (0.6 + 20 / w_p)
    b_kmh = LBF * m_t * 0.01 / MPH_KMH
    c_kmh = LBF * m_t * drag_coefficient / (MPH_KMH**2 * w_p * n)
    return a, b_kmh / KMH, c_kmh / KMH**2


def area_davis(speed, mass_kg: float, n_axles: int, drag_coefficient: float = 0.07):
    """AREA modified Davis running resistance, eq. 2.16. [N]

    Parameters are those of :func:`area_davis_coefficients`; ``speed`` in [m/s].
    """
    return davis(speed, *area_davis_coefficients(mass_kg, n_axles, drag_coefficient))


def thesis_davis_coefficients(vehicle: Vehicle):
    """The thesis's printed Davis coefficients (eq. 3.8), scaled to the vehicle's mass.

    At the rated mass these are exactly eq. 3.8: A = 691.891 N, B = 0.58910 N/(m/s),
    C = 1.556599 N/(m/s)^2 (B carries the thesis's factor-10 slip, see module docstring).
    At another load, A and B follow the mass dependence of eq. 2.16
    (A proportional to 0.6 M + 20 n, B to M) and C, which eq. 2.16 makes mass-free,
    stays as printed.

    Returns
    -------
    tuple of float
        (A [N], B [N/(m/s)], C [N/(m/s)^2])
    """
    a0, b0, c0 = vehicle.thesis_davis
    m, m_rated, n = vehicle.mass_kg / 1000, vehicle.rated_mass_kg / 1000, vehicle.n_axles
    return a0 * (0.6 * m + 20 * n) / (0.6 * m_rated + 20 * n), b0 * m / m_rated, c0


def davis_coefficients(vehicle: Vehicle):
    """Davis coefficients the vehicle uses, chosen by ``vehicle.davis``.

    ``"thesis"`` -> :func:`thesis_davis_coefficients`; ``"area"`` ->
    :func:`area_davis_coefficients` at the vehicle's mass; a 3-tuple is used as given.
    All three are multiplied by ``vehicle.davis_scale`` (1 by default).

    Returns
    -------
    tuple of float
        (A [N], B [N/(m/s)], C [N/(m/s)^2])
    """
    if vehicle.davis == "thesis":
        coeffs = thesis_davis_coefficients(vehicle)
    elif vehicle.davis == "area":
        coeffs = area_davis_coefficients(vehicle.mass_kg, vehicle.n_axles,
                                         vehicle.drag_coefficient)
    else:
        coeffs = vehicle.davis
    return tuple(vehicle.davis_scale * float(x) for x in coeffs)


def running_resistance(speed, vehicle: Vehicle):
    """Running (basic) resistance R_b of the vehicle at ``speed``, eqs. 2.4 and 3.8.

    Parameters
    ----------
    speed : numeric
        Train speed, >= 0. [m/s]
    vehicle : Vehicle
        Supplies the Davis coefficients (``vehicle.davis``) and the mass.

    Returns
    -------
    numeric
        Running resistance, eq. 3.8 by default (691.891 N at standstill). [N]
    """
    return davis(speed, *davis_coefficients(vehicle))


# ------------------------------------------------ other national formulas (2.1.3)
def sncf_locomotive(speed, mass_t: float, n_axles: int):
    """SNCF running resistance of a diesel or electric locomotive, eq. 2.11, as printed.

    ``R = 0.0065 L + 0.13 n + 0.0036 v + 0.003888 v^2`` in kN with L in tonnes and v in
    m/s. Indicative: the printed speed terms are not cross-checked against the SNCF source.

    Parameters
    ----------
    speed : numeric
        Speed. [m/s]
    mass_t : float
        Locomotive mass L. [t]
    n_axles : int
        Number of axles n. [-]

    Returns
    -------
    numeric
        Running resistance. [N]
    """
    v = check_nonnegative("speed", speed)
    return 1e3 * (0.0065 * mass_t + 0.13 * n_axles + 0.0036 * v + 0.003888 * v * v)


def sncf_emu(speed, mass_t: float, axle_load_t: float, frontal_area_m2: float,
             length_m: float, perimeter_m: float = 10.0, n_pantographs: int = 1):
    """SNCF running resistance of an electric multiple unit, eqs. 2.12-2.13, as printed.

    ``R = (0.013 sqrt(10/m) + 0.00036 v) P + 0.1296 C v^2`` with
    ``C = 0.0035 S + 0.0041 p L/100 + 0.002 N``, read as kN with v in m/s, P in tonnes.
    Indicative for the AALRT: its frontal area, length and perimeter are assumed
    (``Vehicle.geometry``), not given by the thesis.

    Parameters
    ----------
    speed : numeric
        Speed. [m/s]
    mass_t : float
        Total EMU mass P. [t]
    axle_load_t : float
        Mass per axle m. [t]
    frontal_area_m2 : float
        Front cross-section S. [m^2]
    length_m : float
        Train length L. [m]
    perimeter_m : float
        Partial perimeter p down to the rail, "usually 10 m". [m]
    n_pantographs : int
        Raised pantographs N. [-]

    Returns
    -------
    numeric
        Running resistance. [N]
    """
    v = check_nonnegative("speed", speed)
    c = 0.0035 * frontal_area_m2 + 0.0041 * perimeter_m * length_m / 100 + 0.002 * n_pantographs
    return 1e3 * ((0.013 * np.sqrt(10 / axle_load_t) + 0.00036 * v) * mass_t + 0.1296 * c * v * v)


def strahl(speed, mass_kg: float, m: float = 40.0, c0: float = 2.0):
    """Strahl running resistance for freight and mixed trains, eq. 2.14.

    ``r = 0.01 (c0 + (0.007 + 1/m)(3.6 v/10)^2)`` N/kg, c0 in 1.5-2.5.

    Parameters
    ----------
    speed : numeric
        Speed. [m/s]
    mass_kg : float
        Train mass. [kg]
    m : float
        Vehicle-type constant: 40 four-axle coaches, 30 two/three-axle, 25 loaded express
        parcel wagons, 10 empty freight wagons. [-]
    c0 : float
        Rolling term, 1.5 to 2.5. [daN/t]

    Returns
    -------
    numeric
        Running resistance. [N]
    """
    v = check_nonnegative("speed", speed)
    return 0.01 * (c0 + (0.007 + 1 / m) * (3.6 * v / 10) ** 2) * mass_kg


def sauthoff(speed, mass_kg: float, n_coaches: int, area_m2: float = 1.45,
             b: float = 0.0025, headwind_kmh: float = 15.0):
    """Sauthoff running resistance for intercity passenger trains, eq. 2.15.

    ``r = 1.9 + b V + 0.0048 (n + 2.7) A (V + v_w)^2 / Q`` in daN/t with V = 3.6 v km/h
    and Q the mass in tonnes. The thesis prints ``3.66 b v``; we read it as b V with
    V in km/h (3.6 v), the published Sauthoff form.

    Parameters
    ----------
    speed : numeric
        Speed. [m/s]
    mass_kg : float
        Train mass Q. [kg]
    n_coaches : int
        Number of coaches n. [-]
    area_m2 : float
        Equivalent area A: 1.45 high-speed lines, 1.55 other lines, 1.15 two/three-axle
        carriages. [m^2]
    b : float
        0.0025 four-axle, 0.004 three-axle, 0.007 two-axle vehicles. [daN/t per km/h]
    headwind_kmh : float
        Head wind v_w. [km/h]

    Returns
    -------
    numeric
        Running resistance. [N]
    """
    v = check_nonnegative("speed", speed)
    q_t = mass_kg / 1000
    aero = 0.0048 * (n_coaches + 2.7) * area_m2 * (3.6 * v + headwind_kmh) ** 2 / q_t
    r = 1.9 + b * 3.6 * v + aero
    return 10.0 * r * q_t  # daN/t * t -> daN -> N


def armstrong_swift_coefficients(trailer_mass_t: float, power_mass_t: float,
                                 n_trailer: int, n_power: int, power_total_kw: float,
                                 frontal_area_m2: float, perimeter_m: float, length_m: float,
                                 gap_m: float, n_bogies: int, n_pantographs: int,
                                 cx: float = 0.8, cx_bogie: float = 0.1):
    """Davis coefficients of Armstrong and Swift for British EMUs, eqs. 2.8-2.10.

    With masses in tonnes, as printed:
    ``A = 6.4 M_tc + 8.0 M_pc``; ``B = 0.18 M + N_tc + 0.005 N_pc P_total``;
    ``C = 0.6125 C_x S + 0.00197 d L + 0.0021 d I_g (N_tc + N_pc - 1) + 0.2061 C_x^B N_B
    + 0.2566 N_p``. The thesis gives no speed unit. We read A in N, B in N per km/h, and
    C in N/(m/s)^2 -- its leading 0.6125 is rho/2 of air in SI units, so the aerodynamic
    term only makes sense with v in m/s (read per (km/h)^2 it would give 26 kN at
    70 km/h). The drag coefficients C_x and C_x^B are not given by the thesis (defaults
    here are assumptions); results for the AALRT are indicative.

    Returns
    -------
    tuple of float
        (A [N], B [N/(m/s)], C [N/(m/s)^2])
    """
    m = trailer_mass_t + power_mass_t
    a = 6.4 * trailer_mass_t + 8.0 * power_mass_t
    b_kmh = 0.18 * m + 1.0 * n_trailer + 0.005 * n_power * power_total_kw
    c_si = (0.6125 * cx * frontal_area_m2 + 0.00197 * perimeter_m * length_m
             + 0.0021 * perimeter_m * gap_m * (n_trailer + n_power - 1)
             + 0.2061 * cx_bogie * n_bogies + 0.2566 * n_pantographs)
    return a, b_kmh / KMH, c_si


# ---------------------------------------------------------------- grade, curve
def grade_resistance(gradient_deg, vehicle: Vehicle):
    """Grade resistance R_g = M g sin(alpha), eq. 2.26 (eq. 3.5 at rated load).

    The thesis's eq. 2.26 text says M is the *tare* mass, but eq. 3.4 and every table
    use the total mass with passengers; so do we.

    Parameters
    ----------
    gradient_deg : numeric
        Rail gradient, positive uphill in the direction of travel, within +/-10. [degree]
    vehicle : Vehicle
        Supplies the mass and g.

    Returns
    -------
    numeric
        Grade resistance, positive uphill (opposes motion), negative downhill. [N]
    """
    alpha = np.radians(check_gradient(gradient_deg))
    return vehicle.mass_kg * vehicle.g * np.sin(alpha)



_ROECKL = {  # gauge: (numerator [N/kg m], offset [m]) of eqs. 2.19-2.22
    "metre": (3.92, 20.0),
    "900mm": (3.726, 17.0),
    "750mm": (3.432, 10.0),
    "600mm": (1.961, 5.0),
}


def roeckl(radius_m, mass_kg: float, gauge: str = "standard"):
    """Roeckl curve resistance, eqs. 2.18-2.22 (off in the thesis's braking model).

    Standard gauge (eq. 2.18): 6.3/(r-55) for r > 300 m, 5.19/(r-35) for
    250 < r <= 300 m, 4.91/(r-30) for r <= 250 m, times the mass in kg.

    Parameters
    ----------
    radius_m : numeric
        Curve radius; must exceed :data:`ROECKL_MIN_RADIUS_M` of the gauge (30 m standard
        gauge). [m]
    mass_kg : float
        Train mass. [kg]
    gauge : {"standard", "metre", "900mm", "750mm", "600mm"}

    Returns
    -------
    numeric
        Curve resistance. [N]
    """
    r = check_nonnegative("radius_m", radius_m, allow_zero=False)
    if gauge == "standard":
        num = np.where(r > 300, 6.3, np.where(r > 250, 5.19, 4.91))
        off = np.where(r > 300, 55.0, np.where(r > 250, 35.0, 30.0))
    elif gauge in _ROECKL:
        num, off = _ROECKL[gauge]
    else:
        raise ValueError(f"gauge must be one of {['standard', *_ROECKL]}, got {gauge!r}")
    bad = np.asarray(r <= off)
    if np.any(bad):
        worst = float(np.asarray(r)[bad].min())
        raise ValueError(f"radius_m must exceed {ROECKL_MIN_RADIUS_M[gauge]:g} m for "
                         f"Roeckl's formula ({gauge} gauge: the offset of its tightest band, "
                         f"where the resistance becomes infinite), got {worst:g} m")
    return num / (r - off) * mass_kg


def profillidis(radius_m, mass_kg: float, k: float = 750.0):
    """Profillidis curve resistance R_c = 0.01 K/r kN/t (g = 10 m/s^2), eq. 2.23.

    Parameters
    ----------
    radius_m : numeric
        Curve radius. [m]
    mass_kg : float
        Train mass. [kg]
    k : float
        Design constant K, 500 to 1200 (750 by default, mid-range). [m]

    Returns
    -------
    numeric
        Curve resistance. [N]
    """
    r = check_nonnegative("radius_m", radius_m, allow_zero=False)
    return 0.01 * k / r * mass_kg  # kN/t == N/kg


def curve_resistance(radius_m, vehicle: Vehicle, gauge: str = "standard"):
    """Curve resistance of the vehicle from a radius profile: Roeckl, eq. 2.18 (2.19-2.22).

    Roeckl's formula is the one of section 2.1.3 that fits a track file: it needs only the
    radius (which TTOBench tracks and :meth:`aalrt.Segment.radius_at` give) and the mass,
    for the gauge of the line (standard 1435 mm for AALRT, the Beijing and the Swiss
    TTOBench lines), whereas Profillidis's eq. 2.23 needs a train-design constant K
    (500-1200) no file gives, and eq. 2.24 the degree of curve of an unstated chord. The
    thesis neglects curves in its braking model (section 1.4); so does every Table A.1 run
    (straight track, ``radius = inf``).

    Parameters
    ----------
    radius_m : numeric
        Curve radius; its sign (the direction of the turn) is ignored; ``inf`` on straight
        track gives 0. Finite radii must exceed :data:`ROECKL_MIN_RADIUS_M` (30 m standard gauge).
        [m]
    vehicle : Vehicle
        Supplies the mass M (total, with passengers).
    gauge : {"standard", "metre", "900mm", "750mm", "600mm"}

    Returns
    -------
    numeric
        Curve resistance, >= 0. [N]
    """
    r = np.abs(np.asarray(radius_m, dtype=float))
    if np.any(np.isnan(r)) or np.any(r == 0):
        raise ValueError(f"radius_m must be a nonzero radius (inf for straight track), "
                         f"got {radius_m!r}")
    curved = np.isfinite(r)
    out = np.zeros(r.shape)
    if curved.any():
        out[curved] = roeckl(r[curved], vehicle.mass_kg, gauge)
    return out if out.ndim else float(out)


def tunnel_resistance(speed, vehicle: Vehicle, in_tunnel=True):
    """Extra aerodynamic resistance inside a tunnel: (k_t - 1) C v^2.

    Section 2.1.1 notes that the Davis equation holds in open air and needs a correction in
    tunnels, where the aerodynamic term is much larger; the thesis gives no value. aalrt
    multiplies the C term by ``vehicle.tunnel_factor`` k_t (1 for the AALRT: no tunnels on
    Table A.1), which :meth:`aalrt.Vehicle.from_ttobench` sets from a train file's additive
    tunnel coefficient c_t as k_t = 1 + c_t / r2, so the extra force is c_t v^2.

    Parameters
    ----------
    speed : numeric
        Train speed, >= 0. [m/s]
    vehicle : Vehicle
    in_tunnel : bool or array of bool
        Whether the train is in a tunnel (e.g. :meth:`aalrt.Segment.in_tunnel_at`).

    Returns
    -------
    numeric
        Additional resistance, 0 outside tunnels. [N]
    """
    v = check_nonnegative("speed", speed)
    c = davis_coefficients(vehicle)[2]
    out = (vehicle.tunnel_factor - 1.0) * c * v * v * np.asarray(in_tunnel, dtype=float)
    return out if np.ndim(out) else float(out)
