"""The figures' house style and the helpers every figure uses (units on axes, sizes, legends).
"""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.ticker import MaxNLocator, ScalarFormatter

KMH = 3.6  # m/s -> km/h


DPI = 90  # notebook figure resolution [dots per inch]; images are saved at twice this


MAX_HEIGHT_PX = 700  # tallest figure that fits a 768 px laptop screen with the browser around it


#: Display names of solution methods and models, for legends.
METHOD_NAMES = {"cbr": "CBR (constant rate)", "cbr-ramp": "CBR, jerk-limited onset",
                "dp": "DP optimum", "iabc": "IABC",
                "abc": "ABC", "de": "differential evolution"}


ADHESION_NAMES = {"sncf": "SNCF (eq. 2.39)", "curtius_kniffler": "Curtius–Kniffler (eq. 2.38)",
                  "jnr": "JNR (eq. 2.40)"}


def set_style(hidpi: bool = True) -> None:
    """Fix matplotlib style and numpy/pandas print options so outputs are stable.

    Parameters
    ----------
    hidpi : bool, default True
        In IPython, emit inline figures as "retina" PNGs (twice the pixels, shown at the same
        size), so they are sharp on HiDPI screens.
    """
    import pandas as pd

    plt.rcParams.update({
        "figure.figsize": (7.0, 4.0), "figure.dpi": DPI,
        "axes.grid": True, "grid.alpha": 0.3, "axes.spines.top": False,
        "axes.spines.right": False, "legend.fontsize": 8, "font.size": 10,
        "axes.titlesize": 10.5, "legend.framealpha": 0.85, "axes.formatter.useoffset": False,
        "axes.formatter.limits": (-4, 5), "svg.hashsalt": "aalrt",
    })
    np.set_printoptions(precision=4, suppress=True)
    pd.set_option("display.precision", 4)
    pd.set_option("display.width", 120)
    if hidpi:
        try:
            from IPython import get_ipython
            from matplotlib_inline.backend_inline import set_matplotlib_formats
        except ImportError:  # plain Python: nothing to configure
            return
        if get_ipython() is not None:
            set_matplotlib_formats("retina")


def _ax(ax, figsize=None, **subplots_kw):
    """``ax``, or the axes of a new figure of ``figsize`` (``subplots_kw`` to plt.subplots)."""
    return ax if ax is not None else plt.subplots(figsize=figsize, **subplots_kw)[1]


def check_figure_size(fig, max_height_px: float = MAX_HEIGHT_PX) -> None:
    """Raise ValueError if ``fig`` is taller than ``max_height_px`` at :data:`DPI`."""
    h = fig.get_figheight() * DPI
    if h > max_height_px:
        raise ValueError(f"figure is {h:.0f} px tall at {DPI} dpi; at most {max_height_px} px "
                         "fits a laptop screen (use a grid of panels or several figures)")


def legend_outside(ax, **kwargs):
    """Legend to the right of the axes, outside the data."""
    return ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0, **kwargs)


def tidy_ticks(ax, nbins: int = 5) -> None:
    """At most ``nbins`` ticks per axis and plain numbers (no offset), so tick labels never run
    together even on a narrow range (e.g. 12.552 to 12.556 s)."""
    for axis in (ax.xaxis, ax.yaxis):
        axis.set_major_locator(MaxNLocator(nbins=nbins, min_n_ticks=2))
        fmt = ScalarFormatter(useOffset=False)
        fmt.set_scientific(False)
        axis.set_major_formatter(fmt)


def speed_axis(v_max: float = 70 / 3.6, n: int = 200) -> np.ndarray:
    """Speeds from 0 to ``v_max`` for plotting. [m/s]"""
    return np.linspace(0.0, v_max, n)


def _label_ends(ax, x, ys: dict, fmt: str, color_of: dict) -> None:
    """Write each curve's last value beside its end (right of the axes)."""
    for label, y in ys.items():
        ax.annotate(fmt.format(y[-1]), (x[-1], y[-1]), xytext=(4, 0), textcoords="offset points",
                    va="center", fontsize=8, color=color_of[label], annotation_clip=False)
