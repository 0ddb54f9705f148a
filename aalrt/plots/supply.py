"""Figures of the supply studies: one function per figure, cells stay short.

Power in kW, energy in kWh, time in minutes or hours, position in km on the axes (SI inside).
Every function takes an optional ``ax`` and returns the axes it drew on.
"""

from __future__ import annotations

import numpy as np

from ..supply.timetable import Timetable, TrainPowers
from .base import _ax

_FIGSIZE = (7.5, 4.0)


def plot_receptivity(scan, ax=None, by="driving", ylim=(0, None), y="receptivity_effective"):
    """Receptivity against headway, one line per ``by``; with several rows per headway (an
    offset sweep) the median line and the min-max band over the offsets.

    ``y`` names the receptivity: ``"receptivity_effective"`` (substation energy saved over the
    offered regeneration, the default) or ``"receptivity_injected"`` (injected over offered).
    """
    ax = _ax(ax, _FIGSIZE)
    what = {"receptivity_effective": "effective: substation energy saved / offered",
            "receptivity_injected": "injected / offered",
            "receptivity": "injected / offered"}.get(y, y)
    for i, (label, g) in enumerate(scan.groupby(by, sort=False)):
        b = g.groupby("headway_s")[y].agg(["min", "median", "max", "size"]).sort_index()
        h = b.index.to_numpy() / 60
        if (b["size"] > 1).any():
            ax.fill_between(h, b["min"], b["max"], color=f"C{i}", alpha=0.25, lw=0)
            ax.plot(h, b["median"], "o-", color=f"C{i}",
                    label=f"{label} (median, band: min-max over offsets)")
        else:
            ax.plot(h, b["median"], "o-", color=f"C{i}", label=str(label))
    ax.set(xlabel="headway [min]", ylabel=f"receptivity, {what} [-]", ylim=ylim,
           title="Regeneration the line takes, against headway")
    ax.legend(loc="center left", bbox_to_anchor=(1.01, 0.5))
    return ax


def plot_offset_sweep(sweeps: dict, ax=None):
    """Both receptivities against the offset between the directions, per headway [min]
    (``{headway_min: offset_band_sweep DataFrame}``): effective solid, injected dashed."""
    ax = _ax(ax, _FIGSIZE)
    for i, (hmin, df) in enumerate(sweeps.items()):
        x = df.offset_s / df.headway_s
        ax.plot(x, df.receptivity_effective, "-", color=f"C{i}", lw=1.2,
                label=f"{hmin:g} min, effective")
        ax.plot(x, df.receptivity_injected, "--", color=f"C{i}", lw=0.8,
                label=f"{hmin:g} min, injected")
    ax.set(xlabel="offset of the reverse direction [share of the headway]",
           ylabel="receptivity [-]", title="Receptivity against the free phase (steady period)")
    ax.legend(loc="center left", bbox_to_anchor=(1.01, 0.5))
    return ax


def plot_space_time(trains: TrainPowers, values, ax=None, t_window=None, label="power [kW]",
                    scale=1e-3, cmap="coolwarm", vlim=None):
    """Position x time chart of the trains, coloured by ``values`` (T, S) (power, voltage).

    ``t_window`` = (start, end) [s] limits the chart; idle slots are not drawn.
    """
    ax = _ax(ax, (7.5, 4.5))
    t = trains.time_s + 0.5 * trains.dt
    keep = np.ones(t.size, bool) if t_window is None else (t >= t_window[0]) & (t < t_window[1])
    act = trains.active[keep]
    tt = np.broadcast_to(t[keep, None], act.shape)[act]
    xx = trains.position_m[keep][act]
    vv = np.asarray(values)[keep][act] * scale
    if vlim is None:
        m = np.nanmax(np.abs(vv)) if vv.size else 1.0
        vlim = (-m, m)
    sc = ax.scatter(tt / 60, xx / 1e3, c=vv, s=2, cmap=cmap, vmin=vlim[0], vmax=vlim[1],
                    rasterized=True)
    ax.figure.colorbar(sc, ax=ax, label=label, pad=0.02)
    ax.set(xlabel="time [min]", ylabel="position from Ayat-2 [km]")
    return ax


def plot_timetables(timetables: dict, ax=None, t_window=None):
    """Train graphs (position against time) of labelled timetables, over ``t_window`` [s]."""
    ax = _ax(ax, (7.5, 4.5))
    styles = ["-", "--", ":"]
    for i, (label, tt) in enumerate(timetables.items()):
        _train_graph(tt, ax, styles[i % 3], f"C{i}", label, t_window)
    ax.set(xlabel="time [min]", ylabel="position from Ayat-2 [km]")
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0))
    return ax


def _train_graph(tt: Timetable, ax, ls, color, label, t_window):
    prof = tt.profiles
    lookup = {s: i for i, s in enumerate(prof.stations)}
    first = True
    for _train, g in tt.table.groupby("train", sort=False):
        x = prof.chainage[[lookup[s] for s in g.station]]
        arr = g.arrival.to_numpy()
        dep = g.departure.to_numpy()
        t = np.column_stack([arr, dep]).ravel()
        xs = np.repeat(x, 2)
        ok = np.isfinite(t)
        t, xs = t[ok], xs[ok]
        if t_window is not None and (t.max() < t_window[0] or t.min() > t_window[1]):
            continue
        ax.plot(t / 60, xs / 1e3, ls=ls, color=color, lw=1, label=label if first else None)
        first = False
    if t_window is not None:
        ax.set_xlim(t_window[0] / 60, t_window[1] / 60)


def plot_storage_curve(df, ax=None):
    """Regeneration the line takes, and what the stores hold, against store size."""
    ax = _ax(ax, _FIGSIZE)
    e = df.store_energy_kWh
    ax.plot(e, df.regen_injected_kWh, "o-", label="regeneration taken by the line")
    ax.plot(e, df.regen_stored_kWh, "s--", label="of which into the stores")
    ax.set(xlabel="store size at each substation [kWh]", ylabel="energy over the span [kWh]",
           title="Regeneration taken against store size")
    ax.legend(loc="center left", bbox_to_anchor=(1.01, 0.5))
    return ax


def plot_ledger(rows: dict, ax=None, share: bool = False):
    """Where the regeneration goes (offered = trains + stores + grid + wasted), per label.

    In kWh, or with ``share=True`` in per cent of each row's offered regeneration (fixed
    0-100 % axis, for sliders).
    """
    ax = _ax(ax, _FIGSIZE)
    parts = [("regen_absorbed_by_trains_kWh", "taken by trains (incl. line loss)"),
             ("regen_stored_kWh", "into stores"), ("regen_returned_kWh", "returned to grid"),
             ("regen_wasted_kWh", "wasted (curtailed)")]
    labels = list(rows)
    bottom = np.zeros(len(labels))
    for key, name in parts:
        v = np.array([rows[k].get(key, 0.0) for k in labels])
        if share:
            v = 100 * v / np.array([rows[k]["regen_offered_kWh"] for k in labels])
        ax.barh(labels, v, left=bottom, label=name)
        bottom += v
    ax.set(xlabel="share of the regeneration offered to the line [%]" if share
           else "regeneration offered to the line [kWh]", title="Where the regeneration goes")
    if share:
        ax.set_xlim(0, 100)
    ax.invert_yaxis()
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0))
    return ax
