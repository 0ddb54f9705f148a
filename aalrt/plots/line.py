"""Figures over a whole line: braking energy per run, whole trips, the gradient profile and the
energy-time trade-off.
"""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np

from .base import METHOD_NAMES, _ax, tidy_ticks


def plot_line_energy(summary, ax=None):
    """Regenerated energy per run of the line under each method (bar chart, 990 px wide).

    ``summary`` has columns ``run``, ``method`` and ``energy_MJ`` (as
    :func:`aalrt.analysis.tables.line_summary`). The legend sits above the bars.
    """
    runs = summary["run"].drop_duplicates().tolist()
    ax = _ax(ax, figsize=(max(7.0, 0.26 * len(runs)), 4.2))
    x = np.arange(len(runs))
    methods = summary["method"].drop_duplicates().tolist()
    width = 0.8 / len(methods)
    for i, m in enumerate(methods):
        e = summary[summary.method == m].set_index("run").loc[runs, "energy_MJ"]
        ax.bar(x + i * width, e, width, label=METHOD_NAMES.get(m, m))
    ax.set_xticks(x + 0.4 - width / 2, runs, rotation=90, fontsize=7.5)
    ax.set_xlim(-0.5, len(runs) - 0.5 + 0.8)
    ax.grid(axis="x", visible=False)
    ax.set(ylabel="regenerated energy E [MJ]",
           title=f"Regenerated energy per run ({len(runs)} runs)")
    ax.legend(loc="lower right", bbox_to_anchor=(1.0, 1.0), ncol=len(methods), frameon=False)
    return ax


def plot_trip_energy(totals, ax=None, ylim=None, title=None, baseline: str = "cbr"):
    """Regenerated energy per end-to-end trip, by direction and method, for a slider.

    Each bar carries its value [MJ] and each non-baseline bar its gain over ``baseline``
    [%]; pass a fixed ``ylim`` [MJ] so a move of the slider changes the bars, not the axis.

    Parameters
    ----------
    totals : DataFrame
        Columns ``direction``, ``method``, ``energy_MJ`` (as
        :func:`aalrt.analysis.tables.braking_totals`).
    """
    ax = _ax(ax, figsize=(7.0, 3.8))
    wide = totals.pivot(index="direction", columns="method", values="energy_MJ")
    methods = list(wide.columns)
    if baseline in methods:
        methods.remove(baseline)
        methods.insert(0, baseline)
    x = np.arange(len(wide.index))
    width = 0.8 / len(methods)
    for i, m in enumerate(methods):
        bars = ax.bar(x + (i - (len(methods) - 1) / 2) * width, wide[m], width,
                      label=METHOD_NAMES.get(m, m))
        for b, (d, e) in zip(bars, wide[m].items(), strict=True):
            text = f"{e:.1f} MJ"
            if m != baseline and baseline in wide:
                text += f"\n{100 * (e / wide.loc[d, baseline] - 1):+.1f} %"
            ax.annotate(text, (b.get_x() + b.get_width() / 2, e), xytext=(0, 2),
                        textcoords="offset points", ha="center", va="bottom", fontsize=8)
    ax.set_xticks(x, [f"{d} trip" for d in wide.index])
    ax.grid(axis="x", visible=False)
    if ylim is not None:
        ax.set_ylim(*ylim)
    else:
        ax.set_ylim(0, 1.2 * np.nanmax(wide.to_numpy()))
    ax.set(ylabel="regenerated energy per trip E [MJ]", title=title)
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), frameon=False)
    return ax


def plot_gradient_profile(line, axes=None):
    """The line's profile: height relative to the first station and gradient of each run,
    against position, with the station names (Table A.1).

    Returns
    -------
    (Axes, Axes)
        Height [m] and gradient [‰] panels, 558 px tall together.
    """
    t = line.table
    length = t["distance_m"].to_numpy(dtype=float)
    grad = t["gradient_deg"].to_numpy(dtype=float)
    pos = np.r_[0.0, np.cumsum(length)]
    height = np.r_[0.0, np.cumsum(length * np.sin(np.radians(grad)))]
    if axes is None:
        fig, axes = plt.subplots(2, 1, figsize=(10.0, 6.2), sharex=True,
                                 height_ratios=(1.2, 1.0))
    ax_h, ax_g = axes
    ax_h.plot(pos / 1e3, height, "-o", ms=3, color="tab:brown")
    ax_h.fill_between(pos / 1e3, height, height.min() - 2, color="tab:brown", alpha=0.15)
    ax_h.set(ylabel="height z [m]",
             title=f"Gradient profile of {line.name} (Table A.1), forward direction")
    permil = 1e3 * np.tan(np.radians(grad))
    colors = np.where(permil > 1, "tab:red", np.where(permil < -1, "tab:blue", "0.6"))
    ax_g.bar(pos[:-1] / 1e3, permil, width=length / 1e3, align="edge", color=colors,
             edgecolor="white", linewidth=0.5)
    ax_g.axhline(0, color="k", lw=0.6)
    for x0, w, g, d in zip(pos[:-1] / 1e3, length / 1e3, permil, grad, strict=True):
        if abs(g) > 1:
            ax_g.annotate(f"{d:+.2f}°", (x0 + w / 2, g), xytext=(0, 3 if g > 0 else -3),
                          textcoords="offset points", ha="center",
                          va="bottom" if g > 0 else "top", fontsize=7.5)
    ax_g.set(ylabel="gradient [‰], + uphill", xlabel="station (at the start of its run)")
    ax_g.set_ylim(1.3 * min(permil.min(), -5), 1.3 * max(permil.max(), 5))
    names = list(t["station"]) + ["(open end)"]
    ax_g.set_xticks(pos / 1e3, names, rotation=90, fontsize=7.5)
    ax_g.tick_params(axis="x", labelbottom=True)
    ax_h.tick_params(axis="x", labelbottom=False)
    sec = ax_h.secondary_xaxis("top")
    sec.set_xlabel("position from the first station [km]", fontsize=8)
    sec.tick_params(labelsize=8)
    for ax in axes:
        ax.grid(axis="x", alpha=0.2)
    ax_g.figure.tight_layout()
    return axes


def plot_pareto(front, ax=None, points: dict | None = None, title=None):
    """Energy–time Pareto front (``front`` with columns ``time_s`` and ``energy_MJ``) with
    optional labelled points ``{label: (time_s, energy_MJ)}``; at most five ticks per axis,
    plain numbers, so narrow ranges stay readable."""
    ax = _ax(ax)
    ax.plot(front["time_s"], front["energy_MJ"], "-", lw=1.5, label="Pareto front")
    ax.plot(front["time_s"], front["energy_MJ"], "o", ms=3, color="tab:blue")
    markers = iter(["s", "*", "D", "^", "v"])
    for label, (t, e) in (points or {}).items():
        ax.plot(t, e, next(markers), ms=8, label=label)
    ax.set(xlabel="braking time t [s]", ylabel="regenerated energy E [MJ]", title=title)
    tidy_ticks(ax, nbins=4)
    ax.legend(loc="lower right")
    return ax
