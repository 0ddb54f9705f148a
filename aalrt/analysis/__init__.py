"""Analyses over many runs: whole-line tables (:mod:`~aalrt.analysis.tables`), the energy-time
trade-off (:mod:`~aalrt.analysis.tradeoff`), optimal driving against the thesis's driving
(:mod:`~aalrt.analysis.comparison`) and the sensitivity of the line's energy
(:mod:`~aalrt.analysis.sensitivity`).
"""

from . import comparison, sensitivity, tables, tradeoff

__all__ = [
    "comparison",
    "sensitivity",
    "tables",
    "tradeoff",
]
