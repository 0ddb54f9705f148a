"""Wheel-rail adhesion: coefficient models and the adhesive force (sections 2.1.7, 3.1).

Each coefficient model takes the speed in m/s (the printed formulas use km/h) and
returns a dimensionless coefficient. Their standstill values are the dry-rail sanity
check: SNCF 0.24, Curtius-Kniffler 0.33, JNR 0.16 (all inside the usual 0.16-0.33).

Corrections to the printed formulas
-----------------------------------
* Curtius-Kniffler (eq. 2.38) is printed "mu_a in percent". Read as percent it would be
  0.0033 at standstill, far below any rail; the published model is the fraction
  7.5/(V+44) + 0.16 = 0.33 at standstill, which is what we implement.
* JNR (eq. 2.40) is printed 136/(85+V), i.e. 1.6 at standstill -- impossible for a
  coefficient of adhesion. The published Shinkansen formula is 13.6/(85+V)
  (0.16 at standstill); we implement that.
"""

from __future__ import annotations

import numpy as np

from .._validation import check_gradient, check_nonnegative
from ..io.vehicle import Vehicle


def sncf_adhesion(speed):
    """SNCF adhesion coefficient mu = 0.24 (8 + 0.1 V)/(8 + 0.2 V), V in km/h, eq. 2.39/3.1.

    Parameters
    ----------
    speed : numeric
        Train speed, >= 0. [m/s]

    Returns
    -------
    numeric
        Adhesion coefficient (0.24 at standstill, tends to 0.12). [-]
    """
    v_kmh = 3.6 * check_nonnegative("speed", speed)
    return 0.24 * (8 + 0.1 * v_kmh) / (8 + 0.2 * v_kmh)


def curtius_kniffler(speed):
    """Curtius-Kniffler adhesion coefficient mu = 7.5/(V + 44) + 0.16, V in km/h, eq. 2.38.

    Implemented as a fraction, not the "percent" the thesis prints (see module notes).

    Parameters
    ----------
    speed : numeric
        Train speed, >= 0. [m/s]

    Returns
    -------
    numeric
        Adhesion coefficient (0.330 at standstill). [-]
    """
    v_kmh = 3.6 * check_nonnegative("speed", speed)
    return 7.5 / (v_kmh + 44) + 0.16


def jnr_adhesion(speed):
    """JNR (Shinkansen) adhesion coefficient mu = 13.6/(85 + V), V in km/h, eq. 2.40 corrected.

    The thesis prints 136/(85 + V); see the module notes.

    Parameters
    ----------
    speed : numeric
        Train speed, >= 0. [m/s]

    Returns
    -------
    numeric
        Adhesion coefficient (0.160 at standstill). [-]
    """
    v_kmh = 3.6 * check_nonnegative("speed", speed)
    return 13.6 / (85 + v_kmh)


ADHESION_COEFFICIENTS = {
    "sncf": sncf_adhesion,
    "curtius_kniffler": curtius_kniffler,
    "jnr": jnr_adhesion,
}


def adhesion_force(speed, gradient_deg, vehicle: Vehicle):
    """Adhesive force F_a = mu(v) M g cos(alpha), eqs. 2.33 and 3.3.

    Parameters
    ----------
    speed : numeric
        Train speed, >= 0. [m/s]
    gradient_deg : numeric
        Rail gradient within +/-10. [degree]
    vehicle : Vehicle
        Supplies mass, g and ``adhesion_model`` (SNCF by default).

    Returns
    -------
    numeric
        Maximum force the wheels can transmit; 139,474.656 N x (8 + 0.36 v)/(8 + 0.72 v)
        x cos(alpha) at rated load with SNCF adhesion (eq. 3.3). [N]
    """
    mu = ADHESION_COEFFICIENTS[vehicle.adhesion_model](speed)
    alpha = np.radians(check_gradient(gradient_deg))
    return mu * vehicle.mass_kg * vehicle.g * np.cos(alpha)
