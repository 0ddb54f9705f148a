"""Figures of braking solutions: speed, deceleration and jerk profiles, optimiser convergence, the
thesis's published values against the recomputed ones.
"""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np

from .base import KMH, _ax


def _off_scale(ax, x, y, lim, color):
    """Draw points beyond ±lim as triangles on the edge and say their value."""
    notes = []
    for sign, marker in ((1, "^"), (-1, "v")):
        mask = sign * y > lim
        if mask.any():
            ax.plot(x[mask], np.full(mask.sum(), sign * lim * 0.97), marker, color=color,
                    ms=6, clip_on=False)
            k = np.argmax(np.abs(np.where(mask, y, 0)))
            notes.append(f"{y[k]:+.1f} m/s³ (t = {x[k]:.1f} s)")
    return notes


def plot_profiles(results: dict, axes=None, jerk_limit: float | None = None, title=None):
    """Fig. 4.1-4.8 layout for labelled results, as a 3 x 2 grid 594 px tall: regenerated
    power, speed, deceleration and jerk against time, speed against distance, and a legend
    panel with each result's energy.

    Parameters
    ----------
    results : dict
        ``{label: BrakingResult}``.
    axes : sequence of 5 Axes, optional
        Where to draw (power, speed, deceleration, jerk, speed-distance).
    jerk_limit : float, optional
        Jerk limit J to draw as ±J lines on the jerk panel [m/s³]; by default the results'
        ``problem.jerk_limit`` when they share one. The jerk axis spans ±1.6 J (without any
        limit, ±1.1 max |jerk|); spikes beyond it are drawn as triangles on the edge and
        listed, so one step at t = 0 no longer flattens the panel and a violation of the limit
        is flagged.
    title : str, optional
        Figure title (what is compared).

    Returns
    -------
    numpy array of 5 Axes
        Power, speed, deceleration, jerk, speed against distance (as before).
    """
    legend_ax = None
    if axes is None:
        fig, grid = plt.subplots(3, 2, figsize=(10.0, 6.6))
        grid = grid.ravel()
        axes, legend_ax = grid[:5], grid[5]
        legend_ax.axis("off")
    axes = np.asarray(axes)
    if len(axes) != 5:
        raise ValueError(f"plot_profiles needs 5 axes, got {len(axes)}")
    jerks, colors = {}, {}
    for label, r in results.items():
        p = r.profile
        t_mid = (p["t"] - p["dt"] / 2).to_numpy()
        line = axes[0].step(p["t"], p["regen_power"] / 1e3, where="pre", label=label)[0]
        colors[label] = line.get_color()
        axes[1].plot(np.r_[0, p["t"]], np.r_[p["v_start"].iloc[0], p["v_end"]] * KMH,
                     color=colors[label])
        axes[2].step(p["t"], p["decel"], where="pre", color=colors[label])
        axes[3].plot(t_mid, p["jerk"], ".", ms=3, color=colors[label])
        jerks[label] = (t_mid, p["jerk"].to_numpy())
        axes[4].plot(np.r_[0, p["s"]], np.r_[p["v_start"].iloc[0], p["v_end"]] * KMH,
                     color=colors[label])
    labels = ["regenerated power P [kW]", "speed v [km/h]", "deceleration a [m/s²]",
              "jerk j [m/s³]"]
    for ax, lab in zip(axes[:4], labels, strict=True):
        ax.set(xlabel="time t [s]", ylabel=lab)
    axes[4].set(xlabel="distance s [m]", ylabel="speed v [km/h]")
    all_j = np.concatenate([j for _, j in jerks.values()]) if jerks else np.zeros(1)
    if jerk_limit is None:  # the problems' own limit, if they share one
        limits = {getattr(getattr(r, "problem", None), "jerk_limit", None)
                  for r in results.values()}
        jerk_limit = limits.pop() if len(limits) == 1 else None
    if jerk_limit is not None:
        lim = 1.6 * jerk_limit
        for sign in (1, -1):
            axes[3].axhline(sign * jerk_limit, color="tab:red", ls="--", lw=1)
        axes[3].text(0.99, 0.97, f"limit ±{jerk_limit:g} m/s³", color="tab:red", fontsize=8,
                     ha="right", va="top", transform=axes[3].transAxes)
    else:
        lim = max(1.1 * np.max(np.abs(all_j)), 0.05)
    notes = []
    for label, (t, j) in jerks.items():
        notes += [f"{label}: {n}" for n in _off_scale(axes[3], t, j, lim, colors[label])]
    axes[3].set_ylim(-lim, lim)
    if notes:  # one short line per result and sign, inside the panel
        axes[3].text(0.01, 0.03, "off scale:\n" + "\n".join(notes[:4]), fontsize=7,
                     transform=axes[3].transAxes, va="bottom",
                     bbox={"facecolor": "white", "alpha": 0.8, "edgecolor": "none", "pad": 1})
    handles = [plt.Line2D([], [], color=colors[k],
                          label=f"{k}: {r.energy_J / 1e6:.3f} MJ in {r.time_s:.1f} s")
               for k, r in results.items()]
    if legend_ax is not None:
        legend_ax.legend(handles=handles, loc="center", title="regenerated energy, braking time",
                         fontsize=9, title_fontsize=9)
    else:
        axes[0].legend(handles=handles, loc="best")
    fig = axes[0].figure
    if title:
        fig.suptitle(title, fontsize=11)
    fig.tight_layout()
    return axes


def plot_convergence(histories: dict, ax=None, reference=None, evaluations_per_cycle=None):
    """Best energy per cycle of bee-colony runs, with an optional optimum line. [MJ]

    ``evaluations_per_cycle`` (a number, or ``{label: number}``) puts objective evaluations on
    the x-axis instead of cycles, as an equal-budget comparison of algorithms needs.
    """
    ax = _ax(ax)
    for label, h in histories.items():
        x = np.arange(len(h), dtype=float)
        if evaluations_per_cycle is not None:
            per = (evaluations_per_cycle.get(label) if isinstance(evaluations_per_cycle, dict)
                   else evaluations_per_cycle)
            x = x * per
        ax.plot(x, np.asarray(h) / 1e6, label=label)
    if reference is not None:
        ax.axhline(reference / 1e6, color="k", ls="--", lw=1, label="DP optimum")
    ax.set(xlabel="cycle" if evaluations_per_cycle is None else "objective evaluations",
           ylabel="regenerated energy E [MJ]", title="Convergence")
    ax.legend(loc="lower right")
    return ax


def plot_published(published, recomputed, labels=None, ax=None, unit: str = "MJ",
                   title: str = "Published against recomputed"):
    """Scatter of the thesis's published values against the recomputed ones, with the 1:1 line
    and a ±5 % band; points outside the band are labelled (e.g. Tables 4.1–4.4).

    Parameters
    ----------
    published, recomputed : array-like
        Same length, same unit (``unit``, for the axis labels).
    labels : sequence of str, optional
        One per point, written beside the points outside the ±5 % band.
    """
    x = np.asarray(published, dtype=float)
    y = np.asarray(recomputed, dtype=float)
    if x.shape != y.shape:
        raise ValueError(f"published has {x.size} values, recomputed {y.size}: need the same")
    ax = _ax(ax, figsize=(5.5, 5.0))
    hi = 1.08 * np.nanmax(np.r_[x, y])
    line = np.array([0.0, hi])
    ax.fill_between(line, 0.95 * line, 1.05 * line, color="0.85", label="±5 %")
    ax.plot(line, line, color="k", lw=0.8, label="recomputed = published")
    ax.plot(x, y, "o", ms=5, label="runs")
    if labels is not None:
        for xi, yi, lab in zip(x, y, labels, strict=True):
            if abs(yi / xi - 1) > 0.05:
                ax.annotate(lab, (xi, yi), xytext=(4, 2), textcoords="offset points", fontsize=7)
    ax.set(xlim=(0, hi), ylim=(0, hi), xlabel=f"published [{unit}]",
           ylabel=f"recomputed [{unit}]", title=title, aspect="equal")
    ax.legend(loc="upper left")
    return ax
