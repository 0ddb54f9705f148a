"""Figures and sliders a person reads: sizes, limits, annotations and the explorer's fallback."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
import pytest  # noqa: E402

import aalrt  # noqa: E402
from aalrt import plots  # noqa: E402
from aalrt.workbook import widgets


@pytest.fixture(autouse=True)
def _style():
    plots.set_style()
    yield
    plt.close("all")


@pytest.fixture(scope="module")
def level_results():
    p = aalrt.BrakingProblem(aalrt.Vehicle.aalrt(), 0.0)  # N = 100: CBR jerk 5 m/s³ at t = 0
    return {"CBR": aalrt.solve(p, "cbr"), "DP optimum": aalrt.solve(p, "dp", levels=101)}


def _height_px(fig):
    return fig.get_figheight() * fig.dpi


def test_profiles_grid_fits_a_laptop_and_flags_jerk_spikes(level_results):
    axes = plots.plot_profiles(level_results, jerk_limit=2.0, title="level track")
    assert len(axes) == 5
    fig = axes[0].figure
    assert _height_px(fig) <= plots.MAX_HEIGHT_PX          # was 990 px as a 5-panel tower
    assert fig.get_figwidth() > fig.get_figheight()        # a grid, not a tower
    assert axes[3].get_ylim() == pytest.approx((-3.2, 3.2))  # ±1.6 J: the t = 0 spike clipped
    cbr_jerk = level_results["CBR"].profile.jerk.abs().max()
    assert cbr_jerk > 3.2                                  # CBR's first step breaks the limit ...
    texts = " ".join(t.get_text() for t in axes[3].texts)
    assert "off scale" in texts and "CBR" in texts and "limit ±2 m/s³" in texts  # ... and says so
    dashed = [ln for ln in axes[3].lines if ln.get_linestyle() == "--"]
    assert sorted(ln.get_ydata()[0] for ln in dashed) == [-2.0, 2.0]


def test_profiles_reject_wrong_axes(level_results):
    _, axes = plt.subplots(1, 2)
    with pytest.raises(ValueError, match="5 axes, got 2"):
        plots.plot_profiles(level_results, axes=axes)


def test_tractive_effort_downhill_draws_the_resistance():
    veh = aalrt.Vehicle.aalrt()
    ax = plots.plot_tractive_effort(veh, -2.247)
    resist = (aalrt.running_resistance(plots.speed_axis(), veh)
              + aalrt.grade_resistance(-2.247, veh)) / 1e3
    assert resist.max() < 0                          # all of it below zero ...
    assert ax.get_ylim()[0] < resist.min()           # ... and inside the axes
    assert any("η" in t.get_text() or r"\eta" in t.get_text()
               for t in ax.get_legend().get_texts())


def test_tractive_effort_fixed_limits_and_balancing_mark():
    veh = aalrt.Vehicle.aalrt()
    ax = plots.plot_tractive_effort(veh, 2.767, ylim=(-40, 170), balancing=True)
    assert ax.get_ylim() == (-40, 170)
    v_bal = aalrt.balancing_speed(2.767, veh) * 3.6
    marks = [ln for ln in ax.lines if ln.get_linestyle() == ":"]
    assert len(marks) == 1 and marks[0].get_xdata()[0] == pytest.approx(v_bal)
    assert f"{v_bal:.1f} km/h" in " ".join(t.get_text() for t in ax.get_legend().get_texts())


def test_resistance_fixed_axis_reference_and_end_values():
    veh = aalrt.Vehicle.aalrt()
    ax = plots.plot_resistance({"empty": veh.with_load(0)}, ylim=(0, 1.5),
                               reference={"rated": veh})
    assert ax.get_ylim() == (0, 1.5)
    r_end = float(aalrt.running_resistance(plots.speed_axis()[-1], veh.with_load(0))) / 1e3
    assert [t.get_text() for t in ax.texts] == [f"{r_end:.2f} kN"]
    assert [ln.get_linestyle() for ln in ax.lines] == ["--", "-"]


def test_many_curves_put_the_legend_outside():
    v = plots.speed_axis()
    ax = plots.plot_curves({f"c{i}": v * i for i in range(6)}, v=v)
    bbox = ax.get_legend().get_bbox_to_anchor().transformed(ax.transAxes.inverted())
    assert bbox.x0 > 1.0                             # right of the data
    with pytest.raises(ValueError, match="legend='left'"):
        plots.plot_curves({"a": v}, v=v, legend="left")


def test_trip_energy_annotates_values_and_gains():
    totals = pd.DataFrame({"direction": ["forward", "forward", "reverse", "reverse"],
                           "method": ["cbr", "dp", "cbr", "dp"],
                           "energy_MJ": [60.0, 66.0, 50.0, 52.5]})
    ax = plots.plot_trip_energy(totals, ylim=(0, 100))
    texts = [t.get_text() for t in ax.texts]
    assert "60.0 MJ" in texts and "66.0 MJ\n+10.0 %" in texts and "52.5 MJ\n+5.0 %" in texts
    assert ax.get_ylim() == (0, 100)


def test_line_energy_labels_readable():
    summary = pd.DataFrame({"run": [f"run {i}" for i in range(42)] * 2,
                            "method": ["cbr"] * 42 + ["dp"] * 42,
                            "energy_MJ": np.linspace(1, 3, 84)})
    ax = plots.plot_line_energy(summary)
    assert min(t.get_fontsize() for t in ax.get_xticklabels()) >= 7.5   # was 6 pt
    legend_box = ax.get_legend().get_bbox_to_anchor().transformed(ax.transAxes.inverted())
    assert legend_box.y0 >= 1.0                      # above the bars, not over the last ones
    assert [t.get_text() for t in ax.get_legend().get_texts()] == ["CBR (constant rate)",
                                                                  "DP optimum"]


def test_tidy_ticks_on_a_narrow_range():
    _, ax = plt.subplots()
    ax.plot([12.552, 12.556], [1.0, 1.1])
    plots.tidy_ticks(ax, nbins=4)
    ax.figure.canvas.draw()
    labels = [t.get_text() for t in ax.get_xticklabels() if t.get_text()]
    assert 2 <= len(labels) <= 5
    assert all(float(s.replace("−", "-")) > 12 for s in labels)   # full values, no offset
    assert ax.xaxis.get_offset_text().get_text() == ""


def test_gradient_profile_heights_and_station_names():
    line = aalrt.Line.aalrt()
    ax_h, ax_g = plots.plot_gradient_profile(line)
    t = line.table
    z = np.cumsum(t.distance_m * np.sin(np.radians(t.gradient_deg)))
    assert ax_h.lines[0].get_ydata()[-1] == pytest.approx(z.iloc[-1])
    names = [lab.get_text() for lab in ax_g.get_xticklabels()]
    assert names[:len(t)] == list(t.station) and "Meskel square-1" in names
    assert _height_px(ax_h.figure) <= plots.MAX_HEIGHT_PX


def test_check_figure_size():
    fig = plt.figure(figsize=(7, 11), dpi=plots.DPI)
    with pytest.raises(ValueError, match="990 px tall"):
        plots.check_figure_size(fig)


def test_sliders_are_wide_aligned_and_formatted():
    pytest.importorskip("ipywidgets")
    s = widgets.slider("passenger_load_kg")
    assert s.readout_format == ",.0f"                # 15,240 not 15240.00
    assert s.layout.width == widgets.SLIDER_WIDTH and s.style.description_width == "150px"
    track_px = int(widgets.SLIDER_WIDTH[:-2]) - 150 - 90      # label and readout
    assert (s.max - s.min) / track_px < s.step       # one pixel is finer than one step
    g = widgets.slider("gradient_deg", -3, 5, value=2.767)
    assert (g.max - g.min) / track_px < g.step and g.value == 2.767
    with pytest.raises(ValueError, match="value 6 is outside"):
        widgets.slider("gradient_deg", -3, 5, value=6)
    with pytest.raises(TypeError, match="at least one slider"):
        widgets.explore(lambda: None)


def test_explorer_fallback_in_a_kernel(tmp_path):
    """Executed like the committed notebooks: the cell's bundle holds the widget, the figure of
    the default values and a placeholder text instead of ``interactive(children=...``."""
    nbformat = pytest.importorskip("nbformat")
    nbclient = pytest.importorskip("nbclient")
    nb = nbformat.v4.new_notebook()
    nb.cells = [nbformat.v4.new_code_cell(
        "import matplotlib.pyplot as plt\nfrom aalrt import plots\n"
        "from aalrt.workbook import widgets\nplots.set_style()\n"
        "def f(gradient_deg):\n    plt.plot([0, 1], [0, gradient_deg])\n    plt.show()\n"
        "widgets.explore(f, gradient_deg=None)")]
    client = nbclient.NotebookClient(nb, timeout=120, kernel_name="python3")
    client.execute()
    (out,) = nb.cells[0].outputs
    data = out["data"]
    assert "application/vnd.jupyter.widget-view+json" in data
    assert data["text/plain"].startswith("[sliders: gradient θ [°]")
    assert "interactive(children" not in data["text/plain"]
    assert len(data["image/png"]) > 1000
    w, h = out["metadata"]["image/png"]["width"], out["metadata"]["image/png"]["height"]
    assert h <= plots.MAX_HEIGHT_PX and w > h        # retina PNG shown at its CSS size
    state = nb.metadata["widgets"]["application/vnd.jupyter.widget-state+json"]["state"]
    outputs = [m["state"]["outputs"] for m in state.values() if m["model_name"] == "OutputModel"]
    assert len(outputs) == 1 and len(outputs[0]) == 1     # the figure drawn once, not twice
    assert outputs[0][0]["data"]["image/png"] == data["image/png"]


def test_published_against_recomputed_labels_outliers():
    ax = plots.plot_published([1.0, 2.0, 3.0], [1.01, 2.5, 3.0], labels=["a", "b", "c"])
    assert [t.get_text() for t in ax.texts] == ["b"]          # only the 25 % outlier
    with pytest.raises(ValueError, match="published has 2 values, recomputed 3"):
        plots.plot_published([1, 2], [1, 2, 3])


def test_static_explorer_draws_the_default_figure_once(monkeypatch):
    """In the batch's kernels (AALRT_STATIC_EXPLORERS=1) an explorer is no widget: fn runs
    once at the sliders' values and nothing is returned to display as a widget."""
    calls = []
    monkeypatch.setenv(widgets.STATIC_ENV, "1")
    out = widgets.explore(lambda gradient_deg, x: calls.append((gradient_deg, x)),
                          gradient_deg=None, x=widgets.slider("x", 0, 2, 0.5, 1.5))
    assert out is None and calls == [(0.0, 1.5)]
    monkeypatch.delenv(widgets.STATIC_ENV)
    live = widgets.explore(lambda gradient_deg: calls.append(gradient_deg), gradient_deg=None)
    assert live is not None and calls[-1] == 0.0   # a live explorer again


def test_the_batch_starts_its_kernels_with_static_explorers(monkeypatch, tmp_path):
    """The batch's kernel (and only it) has AALRT_STATIC_EXPLORERS=1: a real papermill run
    through the batch's engine prints it; this process's environment is left alone."""
    import os

    nbformat = pytest.importorskip("nbformat")
    from aalrt.workbook import batch

    monkeypatch.delenv(widgets.STATIC_ENV, raising=False)
    nb = nbformat.v4.new_notebook()
    nb.cells = [nbformat.v4.new_code_cell(
        f"import os\nprint(os.environ.get({widgets.STATIC_ENV!r}))")]
    nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3",
                                 "language": "python"}
    src, dst = tmp_path / "a.ipynb", tmp_path / "b.ipynb"
    nbformat.write(nb, src)
    batch._execute_notebook(src, dst, {}, "python3", 120.0)
    out = nbformat.read(dst, as_version=4).cells[-1].outputs
    assert "".join(o.get("text", "") for o in out).strip() == "1"
    assert widgets.STATIC_ENV not in os.environ


def test_the_batch_polls_its_kernel_in_bounded_slices(monkeypatch, tmp_path):
    """papermill starts the kernel client through nbclient's sync wrapper; the bounded polls
    of aalrt.workbook.notebooks must be installed on that path too (they were not before
    2026-12-19)."""
    nbformat = pytest.importorskip("nbformat")
    from aalrt.workbook import batch
    from aalrt.workbook import notebooks as N

    wrapped = []
    real = N._bounded

    def counting(get_msg):
        wrapped.append(get_msg)
        return real(get_msg)

    monkeypatch.setattr(N, "_bounded", counting)
    nb = nbformat.v4.new_notebook()
    nb.cells = [nbformat.v4.new_code_cell("1 + 1")]
    nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3",
                                 "language": "python"}
    src, dst = tmp_path / "a.ipynb", tmp_path / "b.ipynb"
    nbformat.write(nb, src)
    batch._execute_notebook(src, dst, {}, "python3", 120.0)
    assert len(wrapped) == 2          # the shell and the IOPub channel
