"""The workbook around the package: the papermill batch of every run
(:mod:`~aalrt.workbook.batch`), executing and stamping the notebooks
(:mod:`~aalrt.workbook.notebooks`) and the sliders (:mod:`~aalrt.workbook.widgets`).

The modules are not imported here: two of them are programs (``python -m aalrt.workbook.batch``,
``python -m aalrt.workbook.notebooks``), which must not be imported before they run.
``from aalrt.workbook import batch`` imports one.
"""

__all__ = [
    "batch",
    "notebooks",
    "widgets",
]
