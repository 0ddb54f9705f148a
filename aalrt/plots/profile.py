"""Figures of a line's track profile and of where its trains brake (notebook 11), with the
conventions and helpers of :mod:`aalrt.plots`."""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np

from .base import KMH, legend_outside


def _forward_runs(line):
    return [s for s in line.runs() if s.direction == "forward" and not s.is_open_end]


def stop_positions(line) -> np.ndarray:
    """Position of each station along the line from the first. [m]"""
    return np.r_[0.0, np.cumsum([s.length_m for s in _forward_runs(line)])]


def track_arrays(line, step_m: float = 1.0) -> dict:
    """The forward track as arrays against position x from the first station.

    Returns
    -------
    dict
        ``x`` [m], ``gradient_permil`` [permil], ``speed_limit_kmh`` [km/h, inf: none],
        ``radius_m`` [m, inf straight], ``in_tunnel`` [bool].
    """
    xs, g, lim, r, tun = [], [], [], [], []
    for off, seg in zip(stop_positions(line), _forward_runs(line), strict=False):
        n = max(int(np.ceil(seg.length_m / step_m)), 2)
        s = np.linspace(0.0, seg.length_m, n + 1)[:-1]
        xs.append(off + s)
        g.append(1e3 * np.tan(np.radians(seg.gradient_at(s))))
        lim.append(np.asarray(seg.speed_limit_at(s), dtype=float) * KMH)
        r.append(seg.radius_at(s))
        tun.append(seg.in_tunnel_at(s))
    return dict(x=np.concatenate(xs), gradient_permil=np.concatenate(g),
                speed_limit_kmh=np.concatenate(lim), radius_m=np.concatenate(r),
                in_tunnel=np.concatenate(tun))


def _stations(ax, line, labels=True):
    pos = stop_positions(line) / 1e3
    for p in pos:
        ax.axvline(p, color="0.55", lw=0.6, ls=":", zorder=0)
    if labels:
        sec = ax.secondary_xaxis("top")
        sec.set_xticks(pos, line.stations[: len(pos)], rotation=45, ha="left", fontsize=7)
        sec.tick_params(length=0)


def plot_track_profile(line, vehicle=None, axes=None):
    """Gradient and speed limit of the whole line against position, stations marked.

    Curves (shaded, with their tightest radius named) and tunnels (hatched) are drawn on
    the gradient panel where the track has them.

    Returns
    -------
    (Axes, Axes)
        Gradient [permil] and speed-limit [km/h] panels, about 520 px tall together.
    """
    t = track_arrays(line)
    if axes is None:
        fig, axes = plt.subplots(2, 1, figsize=(10.0, 5.2), sharex=True,
                                 height_ratios=(1.0, 1.0))
    ax_g, ax_v = axes
    x = t["x"] / 1e3
    ax_g.fill_between(x, t["gradient_permil"], step="post", color="tab:brown", alpha=0.35, lw=0)
    ax_g.step(x, t["gradient_permil"], where="post", color="tab:brown", lw=1.0,
              label="gradient (+ uphill in the forward direction)")
    curved = np.isfinite(t["radius_m"])
    if curved.any():
        lo, hi = ax_g.get_ylim()
        ax_g.fill_between(x, lo, hi, where=curved, color="tab:purple", alpha=0.12, lw=0,
                          label=f"curves (tightest radius {np.min(t['radius_m']):.0f} m)")
        ax_g.set_ylim(lo, hi)
    if t["in_tunnel"].any():
        lo, hi = ax_g.get_ylim()
        ax_g.fill_between(x, lo, hi, where=t["in_tunnel"], facecolor="none", hatch="///",
                          edgecolor="0.4", lw=0, label="tunnel")
        ax_g.set_ylim(lo, hi)
    ax_g.axhline(0, color="0.3", lw=0.6)
    ax_g.set(ylabel="gradient [‰]", title=f"Track profile of {line.name}, forward direction")
    legend_outside(ax_g)
    lim = np.where(np.isfinite(t["speed_limit_kmh"]), t["speed_limit_kmh"], np.nan)
    ax_v.step(x, lim, where="post", color="tab:red", lw=1.2, label="speed limit")
    if vehicle is not None:
        ax_v.axhline(vehicle.line_speed * KMH, color="k", ls="--", lw=0.9,
                     label=f"{vehicle.name}: max speed {vehicle.line_speed * KMH:.0f} km/h")
    ax_v.set(xlabel="position x [km]", ylabel="speed limit [km/h]", ylim=(0, None))
    legend_outside(ax_v)
    _stations(ax_g, line)
    _stations(ax_v, line, labels=False)
    ax_g.figure.tight_layout()
    return ax_g, ax_v


def plot_where_braking_happens(line, runs, axes=None):
    """Speed along the line of every run, both directions, coloured by what the train does.

    Parameters
    ----------
    line : Line
    runs : iterable of aalrt.driving.run.RunResult
        Runs of ``line`` (any subset, either direction).

    Returns
    -------
    (Axes, Axes)
        Forward and reverse panels against the same position x from the first station
        [km], speed [km/h]; the final braking (the thesis's speed-step model) in blue,
        braking for a lower limit or holding speed downhill in orange, the speed limit as
        a grey step. About 560 px tall.
    """
    if axes is None:
        fig, axes = plt.subplots(2, 1, figsize=(10.0, 5.6), sharex=True, sharey=True)
    stops = stop_positions(line)
    t = track_arrays(line)
    lim = np.where(np.isfinite(t["speed_limit_kmh"]), t["speed_limit_kmh"], np.nan)
    colours = {"accelerate": "tab:green", "cruise": "0.45", "brake": "tab:orange"}
    for ax, direction in zip(axes, ("forward", "reverse"), strict=True):
        ax.step(t["x"] / 1e3, lim, where="post", color="0.7", lw=1.0, label="speed limit")
        for r in runs:
            seg = r.segment
            if seg.direction != direction:
                continue
            prof = r.profile
            s = prof.s.to_numpy()
            x = stops[seg.index] + s if direction == "forward" else stops[seg.index + 1] - s
            final = np.arange(len(prof)) >= len(prof) - len(r.braking.profile)
            for phase, c in colours.items():
                m = (prof.phase.to_numpy() == phase) & ~final
                ax.plot(np.where(m, x, np.nan) / 1e3, prof.v * KMH, color=c, lw=1.2)
            ax.plot(np.where(final, x, np.nan) / 1e3, prof.v * KMH, color="tab:blue", lw=2.0)
        ax.set(ylabel="speed v [km/h]", ylim=(0, None),
               title=f"{direction} runs ({'→' if direction == 'forward' else '←'})")
        _stations(ax, line, labels=direction == "forward")
    handles = [plt.Line2D([], [], color=c, lw=1.5, label=k) for k, c in
               [("accelerate", "tab:green"), ("cruise", "0.45"),
                ("brake for a lower limit / hold downhill", "tab:orange"),
                ("final braking (speed-step model)", "tab:blue"), ("speed limit", "0.7")]]
    legend_outside(axes[0], handles=handles)
    axes[1].set(xlabel="position x [km]")
    axes[0].figure.tight_layout()
    return axes
