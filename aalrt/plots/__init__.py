"""Every figure of the workbook, one module per layer it draws: the house style
(:mod:`~aalrt.plots.base`), the physics (:mod:`~aalrt.plots.physics`), braking solutions
(:mod:`~aalrt.plots.braking`), whole lines (:mod:`~aalrt.plots.line`,
:mod:`~aalrt.plots.profile`), optimal driving (:mod:`~aalrt.plots.driving`) and the supply
(:mod:`~aalrt.plots.supply`). Every public figure function is importable from
:mod:`aalrt.plots`.
"""

from . import base, braking, driving, line, physics, profile, supply
from .base import (
    ADHESION_NAMES,
    DPI,
    KMH,
    MAX_HEIGHT_PX,
    METHOD_NAMES,
    check_figure_size,
    legend_outside,
    set_style,
    speed_axis,
    tidy_ticks,
)
from .braking import plot_convergence, plot_profiles, plot_published
from .driving import REGIME_COLORS, distances_plot, front_plot, regime_chart, saving_bars
from .line import plot_gradient_profile, plot_line_energy, plot_pareto, plot_trip_energy
from .physics import (
    plot_adhesion_coefficients,
    plot_curves,
    plot_operating_range,
    plot_resistance,
    plot_tractive_effort,
)
from .profile import plot_track_profile, plot_where_braking_happens, stop_positions, track_arrays
from .supply import (
    plot_ledger,
    plot_offset_sweep,
    plot_receptivity,
    plot_space_time,
    plot_storage_curve,
    plot_timetables,
)

__all__ = [
    "ADHESION_NAMES",
    "DPI",
    "KMH",
    "MAX_HEIGHT_PX",
    "METHOD_NAMES",
    "REGIME_COLORS",
    "base",
    "braking",
    "check_figure_size",
    "distances_plot",
    "driving",
    "front_plot",
    "legend_outside",
    "line",
    "physics",
    "plot_adhesion_coefficients",
    "plot_convergence",
    "plot_curves",
    "plot_gradient_profile",
    "plot_ledger",
    "plot_line_energy",
    "plot_offset_sweep",
    "plot_operating_range",
    "plot_pareto",
    "plot_profiles",
    "plot_published",
    "plot_receptivity",
    "plot_resistance",
    "plot_space_time",
    "plot_storage_curve",
    "plot_timetables",
    "plot_track_profile",
    "plot_tractive_effort",
    "plot_trip_energy",
    "plot_where_braking_happens",
    "profile",
    "regime_chart",
    "saving_bars",
    "set_style",
    "speed_axis",
    "stop_positions",
    "supply",
    "tidy_ticks",
    "track_arrays",
]
