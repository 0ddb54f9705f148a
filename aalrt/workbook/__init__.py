"""The workbook around the package: the papermill batch of every run
(:mod:`~aalrt.workbook.batch`), executing and stamping the notebooks
(:mod:`~aalrt.workbook.notebooks`) and the sliders (:mod:`~aalrt.workbook.widgets`).
"""

from . import batch, notebooks, widgets

__all__ = [
    "batch",
    "notebooks",
    "widgets",
]
