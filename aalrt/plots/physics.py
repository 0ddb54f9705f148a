"""Figures of the vehicle's physics: running resistance, adhesion, tractive and braking effort.
"""

from __future__ import annotations

import numpy as np

from ..physics.adhesion import ADHESION_COEFFICIENTS
from ..physics.resistance import grade_resistance, running_resistance
from ..physics.traction import max_braking_force, power_limited_effort, tractive_effort
from .base import ADHESION_NAMES, KMH, _ax, _label_ends, legend_outside, speed_axis


def plot_resistance(vehicles: dict, ax=None, v=None, ylim=None, reference: dict | None = None,
                    annotate: bool = True):
    """Running resistance against speed for labelled vehicles (Fig. 3.2).

    Parameters
    ----------
    vehicles : dict
        ``{label: Vehicle}``.
    ax : matplotlib Axes, optional
    v : array, optional
        Speeds. [m/s]
    ylim : (float, float), optional
        Fixed y-limits [kN]; a slider's figure passes the range of the slider's extremes so a
        move changes the curves, not the axis.
    reference : dict, optional
        ``{label: Vehicle}`` drawn as thin grey dashed curves (e.g. the default load), so the
        change is visible against it.
    annotate : bool, default True
        Write each curve's value at the highest speed beside its end. [kN]
    """
    ax = _ax(ax)
    v = speed_axis() if v is None else v
    for label, veh in (reference or {}).items():
        ax.plot(v * KMH, running_resistance(v, veh) / 1e3, color="0.55", ls="--", lw=1,
                label=label)
    ys, colors = {}, {}
    for label, veh in vehicles.items():
        ys[label] = running_resistance(v, veh) / 1e3
        colors[label] = ax.plot(v * KMH, ys[label], label=label)[0].get_color()
    if annotate:
        _label_ends(ax, v * KMH, ys, "{:.2f} kN", colors)
    ax.set(xlabel="speed v [km/h]", ylabel="running resistance $R_b$ [kN]",
           title="Running resistance $R_b(v)$")
    if ylim is not None:
        ax.set_ylim(*ylim)
    ax.legend(loc="upper left")
    return ax


def plot_curves(curves: dict, ax=None, v=None, ylabel="force [kN]", scale=1e-3, title=None,
                ylim=None, legend: str = "auto", xlabel="speed v [km/h]"):
    """Generic curves ``{label: values}`` against speed in km/h.

    ``legend`` is ``"inside"`` (best place in the axes), ``"outside"`` (right of the axes) or
    ``"auto"`` (outside from five curves on, where an inside legend would cover data).
    """
    ax = _ax(ax)
    v = speed_axis() if v is None else v
    for label, y in curves.items():
        ax.plot(v * KMH, np.asarray(y) * scale, label=label)
    ax.set(xlabel=xlabel, ylabel=ylabel, title=title)
    if ylim is not None:
        ax.set_ylim(*ylim)
    if legend == "outside" or (legend == "auto" and len(curves) >= 5):
        legend_outside(ax)
    elif legend in ("inside", "auto"):
        ax.legend(loc="best")
    else:
        raise ValueError(f"legend={legend!r}; use 'inside', 'outside' or 'auto'")
    return ax


def plot_adhesion_coefficients(ax=None, v=None):
    """Adhesion coefficient models against speed (section 2.1.7, Fig. 3.1)."""
    v = speed_axis(120 / 3.6) if v is None else v
    curves = {ADHESION_NAMES.get(name, name): f(v) for name, f in ADHESION_COEFFICIENTS.items()}
    ax = plot_curves(curves, ax, v, ylabel="adhesion coefficient μ [–]", scale=1.0,
                     title="Adhesion coefficient models", legend="inside")
    ax.set_ylim(0, None)
    return ax


def _deg(gradient_deg: float) -> str:
    kind = "uphill" if gradient_deg > 0 else "downhill" if gradient_deg < 0 else "level"
    return f"{gradient_deg:+.2f}° ({kind})" if gradient_deg else "level track"


def plot_tractive_effort(vehicle, gradient_deg: float = 0.0, ax=None, v=None, ylim=None,
                         balancing: bool = False):
    """Tractive effort with its power and adhesion limits (Fig. 3.3).

    The y-axis reaches below zero when the running + grade resistance does (downhill), so that
    curve is always drawn. ``ylim`` fixes the limits [kN] (for sliders); ``balancing`` marks the
    balancing speed, where tractive effort equals resistance, if it is below the axis's top
    speed.
    """
    from ..physics.adhesion import adhesion_force
    from ..physics.traction import balancing_speed

    v = speed_axis() if v is None else v
    vv = np.maximum(v, 0.5)
    resist = running_resistance(v, vehicle) + grade_resistance(gradient_deg, vehicle)
    curves = {r"power limit $\eta P/v$": power_limited_effort(vv, vehicle.max_power_W,
                                                              vehicle.transfer_efficiency),
              "adhesion limit μ(v) M g cos θ": adhesion_force(v, gradient_deg, vehicle),
              "tractive effort (the lower)": tractive_effort(v, gradient_deg, vehicle),
              "running + grade resistance $R_b + R_g$": resist}
    ax = plot_curves(curves, ax, v, ylabel="force F [kN]", legend="inside",
                     title=f"Tractive effort on {_deg(gradient_deg)}, "
                           f"{vehicle.mass_kg:,.0f} kg")
    ax.axhline(0, color="k", lw=0.6)
    if ylim is None:
        top = 1.1 * np.max(curves["adhesion limit μ(v) M g cos θ"]) / 1e3
        ylim = (min(0.0, 1.15 * np.min(resist) / 1e3), top)
    ax.set_ylim(*ylim)
    if balancing:
        v_bal = balancing_speed(gradient_deg, vehicle)
        if np.isfinite(v_bal) and v_bal < v[-1]:
            ax.axvline(v_bal * KMH, color="k", ls=":", lw=1.2,
                       label=f"balancing speed {v_bal * KMH:.1f} km/h")
        ax.legend(loc="upper right")
    return ax


def plot_operating_range(vehicle, gradient_deg: float = 0.0, ax=None, v=None):
    """Regenerative braking operating range (Fig. 3.4): the shaded electric-brake region."""
    ax = _ax(ax)
    v = speed_axis() if v is None else v
    f_max = tractive_effort(v, gradient_deg, vehicle)
    f_br = max_braking_force(vehicle)
    ax.fill_between(v * KMH, 0, np.minimum(f_max, f_br) / 1e3, color="tab:green", alpha=0.3,
                    label=r"regenerable: min($F_{eb,max}$, $F_{br,max}$)")
    ax.plot(v * KMH, f_max / 1e3, color="tab:green",
            label=r"max electric braking force $F_{eb,max}$")
    ax.axhline(f_br / 1e3, color="tab:red", label=r"$F_{br,max} = M a_{max}$")
    ax.set(xlabel="speed v [km/h]", ylabel="braking force [kN]", ylim=(0, 1.5 * f_br / 1e3),
           title="Regenerative braking operating range")
    ax.legend(loc="upper right")
    return ax
