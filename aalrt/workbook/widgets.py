"""Sliders for the notebooks (ipywidgets), kept out of the cells.

:func:`explore` wraps a plotting function ``fn(**values)`` in an :class:`Explorer` (an
``ipywidgets.interactive``) whose sliders update on release (``continuous_update=False``), so
each move re-runs ``fn`` once. One cell shows one figure per state:

* in a live JupyterLab the cell is the slider box with the figure of the current values;
* where no live widget can be shown (a notebook opened before it is run, which JupyterLab does
  not trust with widgets; GitHub; nbval and papermill, which have no front end) the same cell
  shows the figure of the default values, drawn once when the cell ran, and a plain-text line
  saying how to get the sliders, instead of the raw ``interactive(children=...)`` repr.

So a notebook needs no separate "static default figure" cell before its explorer.

Sliders are 640 px wide (a track of about 400 px: a step of the default gradient slider is
about 3 px, of the load slider 1.3 px), their labels 150 px (so stacked sliders line up) and
their readouts formatted for people (``15,240`` kg, ``2.77`` deg). Choose a default value on
the slider's grid (min + k step) where you can: a value off the grid is shown exactly but
snaps to the grid at the first move.
"""

from __future__ import annotations

import functools
import os

SLIDER_WIDTH = "640px"
LABEL_WIDTH = "150px"

SLIDERS = {  # name: (min, max, step, default, label, readout format (d3-format))
    "gradient_deg": (-3.0, 3.0, 0.05, 0.0, "gradient θ [°]", ".2f"),
    "passenger_load_kg": (0.0, 19020.0, 60.0, 15240.0, "passengers [kg]", ",.0f"),
}

PLACEHOLDER = ("[sliders: {names}. They appear when the notebook runs (Run > Run All Cells); "
               "the figure shows the default values.]")


def slider(name: str, lo: float | None = None, hi: float | None = None,
           step: float | None = None, value: float | None = None,
           label: str | None = None, readout_format: str | None = None):
    """A FloatSlider for ``name``, with the defaults of :data:`SLIDERS` where not given.

    Parameters
    ----------
    name : str
        Keyword of the plotting function the slider drives; names in :data:`SLIDERS` get their
        range, step, default, label and readout format from there.
    lo, hi, step, value : float, optional
        Range, step and initial value, in the units of the keyword.
    label : str, optional
        Text left of the slider (symbol and unit, e.g. ``"gradient θ [°]"``).
    readout_format : str, optional
        d3-format of the number right of the slider (``",.0f"`` -> ``15,240``).
    """
    import ipywidgets as w

    d_lo, d_hi, d_step, d_val, d_label, d_fmt = SLIDERS.get(
        name, (0.0, 1.0, 0.01, 0.0, name, ".2f"))
    lo = d_lo if lo is None else lo
    hi = d_hi if hi is None else hi
    value = d_val if value is None else value
    if not lo < hi:
        raise ValueError(f"slider {name!r}: lo = {lo} must be below hi = {hi}")
    if not lo <= value <= hi:
        raise ValueError(f"slider {name!r}: value {value} is outside [{lo}, {hi}]")
    return w.FloatSlider(min=lo, max=hi, step=d_step if step is None else step, value=value,
                         description=d_label if label is None else label,
                         readout_format=d_fmt if readout_format is None else readout_format,
                         continuous_update=False,
                         layout=w.Layout(width=SLIDER_WIDTH),
                         style={"description_width": LABEL_WIDTH})


@functools.cache
def explorer_class():
    """The :class:`Explorer` class (built on first use, so importing aalrt needs no ipywidgets)."""
    import ipywidgets as w
    from IPython.display import display
    from IPython.utils.capture import capture_output
    from ipywidgets.widgets.interaction import show_inline_matplotlib_plots

    class Explorer(w.interactive):
        """``ipywidgets.interactive`` with one figure per state (see
        :mod:`aalrt.workbook.widgets`)."""

        def __init__(self, fn, **controls):
            self._fallback = None
            super().__init__(self._capture_first(fn), **controls)

        def _capture_first(self, fn):
            """Wrap ``fn`` so that its first call (the default state) is also kept as the
            fallback bundle of the cell."""
            state = {"first": True}

            def wrapped(**values):
                if not state["first"]:
                    return fn(**values)
                state["first"] = False
                with capture_output() as cap:
                    result = fn(**values)
                    show_inline_matplotlib_plots()
                self._fallback = cap
                # replay into the widget's output area: the live widget shows the same figure
                if cap.stdout:
                    print(cap.stdout, end="")
                for out in cap.outputs:
                    display(out)
                return result

            return wrapped

        def _repr_mimebundle_(self, **kwargs):
            data = super()._repr_mimebundle_(**kwargs)
            names = ", ".join(c.description for c in self.kwargs_widgets)
            data["text/plain"] = PLACEHOLDER.format(names=names)
            metadata = {}
            cap = self._fallback
            for out in (cap.outputs if cap is not None else []):
                if "image/png" in out.data:
                    data["image/png"] = out.data["image/png"]
                    if out.metadata and "image/png" in out.metadata:
                        metadata["image/png"] = out.metadata["image/png"]
                    break
            return data, metadata

    return Explorer


def explore(fn, **sliders):
    """Interactive explorer of ``fn``; each keyword is a slider name or a FloatSlider.

    ``explore(f, gradient_deg=None)`` uses the default gradient slider;
    ``explore(f, gradient_deg=slider("gradient_deg", -5, 5))`` a custom one. Display the
    result as the last expression of a cell marked ``# NBVAL_IGNORE_OUTPUT`` (the widget's
    model id changes on every run); do not draw the default figure in a cell before it.

    Returns
    -------
    Explorer
        An ``ipywidgets.interactive`` whose text/plain and image/png fallbacks are a placeholder
        and the figure of the default values.
    """
    if not sliders:
        raise TypeError("explore() needs at least one slider keyword, e.g. gradient_deg=None")
    controls = {k: (v if v is not None else slider(k)) for k, v in sliders.items()}
    if os.environ.get(STATIC_ENV) == "1":
        return _static(fn, controls)
    return explorer_class()(fn, **controls)


#: Environment variable that makes :func:`explore` draw the default figure once, with no
#: widget (set by :mod:`aalrt.workbook.batch` for the kernels it starts).
STATIC_ENV = "AALRT_STATIC_EXPLORERS"


def _static(fn, controls):
    """The explorer without a widget: ``fn`` at the sliders' values, once, and the placeholder.

    For kernels with no front end that are not tested as such: the batch's papermill runs,
    where an ipywidgets ``interactive`` with its Output widget sends comm messages that
    nothing reads, and where ipykernel 7 under nbclient was seen to leave the cell's reply
    unread (the batch then waited on an idle kernel: issue 19). The saved notebook shows
    the same figure of the default values as the widget's fallback.
    """
    from IPython.display import display
    from ipywidgets.widgets.interaction import show_inline_matplotlib_plots

    fn(**{k: c.value for k, c in controls.items()})
    show_inline_matplotlib_plots()
    names = ", ".join(c.description for c in controls.values())
    display({"text/plain": PLACEHOLDER.format(names=names)}, raw=True)
