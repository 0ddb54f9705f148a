"""Figures of optimal driving (notebook 09): regime chart, fronts, where the saving comes from.

Each function draws on a given or new axes and returns it (all importable from :mod:`aalrt.plots`).
"""

from __future__ import annotations

import numpy as np

from ..driving.result import REGIMES
from .base import _ax

REGIME_COLORS = {"traction": "#d62728", "hold": "#7f7f7f", "coast": "#2ca02c",
                 "electric": "#1f77b4", "friction": "#ff7f0e"}
REGIME_LABELS = {"traction": "traction", "hold": "speed holding", "coast": "coasting",
                 "electric": "electric braking", "friction": "electric + friction braking"}


def regime_chart(result, ax=None, baseline=None, title: str | None = None):
    """Speed against distance coloured by regime; ``baseline`` (a RunResult) in grey.

    Parameters
    ----------
    result : aalrt.driving.DrivingResult
    baseline : aalrt.driving.run.RunResult or DrivingResult, optional
        Drawn as a thin dashed grey line (e.g. thesis-style CBR driving).
    """
    ax = _ax(ax, (9, 4), constrained_layout=True)
    st = result.steps
    if baseline is not None:
        prof = baseline.profile
        ax.plot(prof.s, 3.6 * prof.v, color="0.45", lw=1.2, ls="--",
                label=f"{getattr(baseline, 'method', 'baseline')} "
                      f"({baseline.time_s:.1f} s, {baseline.net_energy_J / 1e6:.2f} MJ)")
    seen = set()
    for reg in REGIMES:
        part = st[st.regime == reg]
        if part.empty:
            continue
        segs = np.stack([np.c_[part.s_start, 3.6 * part.v_start],
                         np.c_[part.s_end, 3.6 * part.v_end]], axis=1)
        from matplotlib.collections import LineCollection

        ax.add_collection(LineCollection(segs, colors=REGIME_COLORS[reg], linewidths=3.0))
        if reg not in seen:
            ax.plot([], [], color=REGIME_COLORS[reg], lw=3, label=REGIME_LABELS[reg])
            seen.add(reg)
    ax.set_xlim(0, result.segment.length_m)
    ax.set_ylim(0, 3.6 * max(st.v_end.max(), st.v_start.max()) * 1.12)
    ax.set_xlabel("distance s [m]")
    ax.set_ylabel("speed v [km/h]")
    ax.set_title(title or f"Optimal driving, {result.segment.label}: {result.time_s:.1f} s, "
                 f"{result.net_energy_J / 1e6:.2f} MJ net")
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, frameon=False)
    return ax


def front_plot(fronts: dict, ax=None, points: dict | None = None):
    """Net energy against running time: one line per front, optional labelled points.

    Parameters
    ----------
    fronts : dict of label -> DataFrame with ``time_s`` and ``net_MJ``
    points : dict of label -> (time_s, net_MJ), optional
    """
    ax = _ax(ax, (8, 4.2), constrained_layout=True)
    for label, df in fronts.items():
        ax.plot(df.time_s, df.net_MJ, marker="o", ms=3, label=label)
    markers = iter("s^Dvx*")
    for label, (t, e) in (points or {}).items():
        ax.plot([t], [e], ls="none", marker=next(markers), ms=8, color="k", mfc="none",
                label=label)
    ax.set_xlabel("running time T [s]")
    ax.set_ylabel("net energy E_net [MJ]")
    ax.grid(alpha=0.3)
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, frameon=False)
    return ax


def saving_bars(table, ax=None):
    """Traction, regenerated and net energy per driving strategy (grouped bars).

    ``table`` has one row per strategy, columns ``label``, ``traction_MJ``, ``regen_MJ`` and
    ``net_MJ``.
    """
    ax = _ax(ax, (8, 4), constrained_layout=True)
    x = np.arange(len(table))
    w = 0.27
    ax.bar(x - w, table.traction_MJ, w, label="traction supply E_trac", color="#d62728")
    ax.bar(x, table.regen_MJ, w, label="regenerated E_reg", color="#1f77b4")
    ax.bar(x + w, table.net_MJ, w, label="net E_net", color="0.3")
    ax.set_xticks(x)
    ax.set_xticklabels(table.label, rotation=0, fontsize=8)
    ax.set_ylabel("energy [MJ]")
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, frameon=False)
    ax.grid(axis="y", alpha=0.3)
    return ax


def distances_plot(table, x: str, ax=None, xlabel: str | None = None):
    """Coasting and braking distance against a column ``x`` of ``table``. [m]"""
    ax = _ax(ax, (7, 3.8), constrained_layout=True)
    ax.plot(table[x], table.coasting_m, marker="o", color=REGIME_COLORS["coast"],
            label="coasting distance")
    ax.plot(table[x], table.braking_m, marker="s", color=REGIME_COLORS["electric"],
            label="braking distance")
    ax.set_xlabel(xlabel or x)
    ax.set_ylabel("distance [m]")
    ax.grid(alpha=0.3)
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, frameon=False)
    return ax


__all__ = ["REGIME_COLORS", "distances_plot", "front_plot", "regime_chart", "saving_bars"]
