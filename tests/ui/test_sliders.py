"""What a person sees in JupyterLab: every notebook with sliders, in a real browser.

For each committed notebook whose code uses sliders (``aalrt.workbook.widgets`` / ipywidgets), on a
copy
in a temporary folder (the committed files are never saved over):

1. open it in JupyterLab 4 (127.0.0.1, token) in headless Chromium (Debian's ``chromium``) on a
   1366 x 768 laptop-sized viewport, and check that the unexecuted notebook shows no raw
   ``interactive(children=...`` text (the explorers' fallback is a figure and a placeholder);
2. Run All Cells, wait for the kernel, and fail on any error output or "Error displaying widget";
3. for every slider of every explorer: drag its handle with the mouse, then move it one step with
   the keyboard (arrow key on the focused handle); each move must change the explorer's figure
   within :data:`MOVE_BOUND_S` seconds and leave no error.

Screenshots of each stage go to ``results/ui/``. Run with ``make uitest`` (``pytest tests/ui
--ui``). Environment: ``AALRT_CHROMIUM`` (browser, default ``/usr/bin/chromium``),
``AALRT_UI_MOVE_S`` (bound per move, default 45 s), ``AALRT_UI_RUN_S`` (bound for Run All per
notebook, default 900 s: notebook 10 runs the day's answer, several minutes).
"""

from __future__ import annotations

import json
import os
import re
import shutil
import socket
import subprocess
import sys
import time
import urllib.request
import uuid
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
NOTEBOOKS = ROOT / "notebooks"
SHOTS = ROOT / "results" / "ui"
CHROMIUM = os.environ.get("AALRT_CHROMIUM", "/usr/bin/chromium")
#: Bound on one slider move, from release to the new figure. [s] The issue measured 0.3-1.1 s
#: in 01-03; the 07 load slider's first move to a new load re-solves 42 runs with CBR and the
#: 101-level DP, measured at 14-18 s on an idle 2-core machine (2026-12-18, old and new code
#: alike: `aalrt.analysis.tables.line_summary(..., methods=("cbr-ramp", "dp"), dp_levels=101)`), so
#: 45 s leaves room for a loaded CI machine while still catching a hung or broken callback.
MOVE_BOUND_S = float(os.environ.get("AALRT_UI_MOVE_S", "45"))
#: Bound on a notebook's Run All. [s] Notebook 10 (the day's answer and its receptivity fixed
#: point) measured 390 s with the compiled DP (2026-12-19, idle 2-core machine); under nbval it
#: took 4 min 49 s compiled and 9 min 30 s on the numpy path CI runs, so its Run All there may
#: take about 800 s: 1800 s still catches a hang.
RUN_BOUND_S = float(os.environ.get("AALRT_UI_RUN_S", "1800"))
FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync"]
SLIDER_CODE = re.compile(r"\b(explore|slider)\(|import ipywidgets|\binteract(ive)?\(")


def slider_notebooks() -> list[Path]:
    """Committed notebooks whose code cells build sliders."""
    found = []
    for path in sorted(NOTEBOOKS.glob("[0-9][0-9]_*.ipynb")):
        cells = json.loads(path.read_text(encoding="utf-8"))["cells"]
        code = "\n".join("".join(c["source"]) for c in cells if c["cell_type"] == "code")
        if SLIDER_CODE.search(code):
            found.append(path)
    return found


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def lab(tmp_path_factory):
    """A JupyterLab server on a temporary copy of the notebooks; yields (base url, token)."""
    work = tmp_path_factory.mktemp("lab")
    for p in slider_notebooks():
        shutil.copy(p, work / p.name)
    port, token = _free_port(), uuid.uuid4().hex
    env = {k: v for k, v in os.environ.items() if k != "MPLBACKEND"}  # kernels draw inline
    env.update(JUPYTER_CONFIG_DIR=str(work / ".config"), JUPYTER_RUNTIME_DIR=str(work / ".runtime"))
    # no "Would you like to get notified about Jupyter news?" toast over the notebook
    settings = work / ".settings" / "@jupyterlab" / "apputils-extension"
    settings.mkdir(parents=True)
    (settings / "notification.jupyterlab-settings").write_text(
        json.dumps({"fetchNews": "false", "checkForUpdates": False}))
    cmd = [str(Path(sys.executable).parent / "jupyter"), "lab", "--no-browser",
           "--ip=127.0.0.1", f"--port={port}", f"--IdentityProvider.token={token}",
           f"--ServerApp.root_dir={work}", f"--LabApp.workspaces_dir={work / '.ws'}",
           "--LabServerApp.user_settings_dir=" + str(work / ".settings"),
           "--ServerApp.open_browser=False", "--LabApp.news_url=None"]
    if os.geteuid() == 0:
        cmd.append("--allow-root")
    log = open(work / "lab.log", "w")  # noqa: SIM115 (closed below)
    proc = subprocess.Popen(cmd, cwd=work, env=env, stdout=log, stderr=subprocess.STDOUT)
    base = f"http://127.0.0.1:{port}"
    deadline = time.monotonic() + 90
    while True:
        try:
            urllib.request.urlopen(f"{base}/api/status?token={token}", timeout=2)
            break
        except OSError:
            if proc.poll() is not None or time.monotonic() > deadline:
                proc.kill()
                pytest.fail("JupyterLab did not start:\n" + (work / "lab.log").read_text()[-3000:])
            time.sleep(0.5)
    yield base, token, work
    proc.terminate()
    try:
        proc.wait(timeout=20)
    except subprocess.TimeoutExpired:
        proc.kill()
    log.close()


@pytest.fixture(scope="module")
def browser(tmp_path_factory):
    try:  # asked for with --ui: a missing playwright is a failure, not a skip
        from playwright import sync_api
    except ImportError:
        pytest.fail("playwright is not installed: pip install playwright (the dev extra)")
    if not Path(CHROMIUM).exists():
        pytest.fail(f"no browser at {CHROMIUM}: install Debian's chromium "
                    "(apt-get install chromium) or set AALRT_CHROMIUM")
    profile = tmp_path_factory.mktemp("chromium-profile")
    with sync_api.sync_playwright() as pw:
        ctx = pw.chromium.launch_persistent_context(
            str(profile), executable_path=CHROMIUM, headless=True, args=FLAGS,
            viewport={"width": 1366, "height": 768})
        yield ctx
        ctx.close()


def _shot(page, name: str) -> None:
    SHOTS.mkdir(parents=True, exist_ok=True)
    page.screenshot(path=str(SHOTS / f"{name}.png"))


def _errors(page) -> list[str]:
    """Error outputs (tracebacks) and widgets that failed to display, as text."""
    texts = page.eval_on_selector_all(
        ".jp-OutputArea-output[data-mime-type='application/vnd.jupyter.stderr']",
        "els => els.map(e => e.innerText)")
    bad = [t[:400] for t in texts if re.search(r"Traceback|Error|Exception", t)]
    body = page.inner_text("body")
    if "Error displaying widget" in body:
        bad.append("Error displaying widget")
    return bad


def _run_all(page) -> None:
    page.click(".lm-MenuBar-itemLabel:text-is('Run')")
    page.click(".lm-Menu-itemLabel:text-is('Run All Cells')")


def _kernels(lab) -> list[dict]:
    """The server's kernels (REST API ``/api/kernels``)."""
    base, token, _ = lab
    with urllib.request.urlopen(f"{base}/api/kernels?token={token}", timeout=10) as r:
        return json.load(r)


def _kernels_idle(lab) -> bool:
    """Whether every kernel of the server reports ``execution_state`` idle."""
    kernels = _kernels(lab)
    return bool(kernels) and all(k.get("execution_state") == "idle" for k in kernels)


def _wait_idle(page, lab, timeout_s: float) -> None:
    """Wait until no cell shows the busy prompt [*] and the kernel has been idle for 3 s.

    Both checks are needed: JupyterLab does not lay out cells off screen (content-visibility),
    so a busy prompt far below the explorer is missed by ``innerText`` (this let the sliders of
    notebook 09 be moved while its section 8 was still running, CI of 2026-12-20); the prompts
    are read with ``textContent``, and the server's own kernel state is polled besides.
    """
    t0 = time.monotonic()
    page.wait_for_timeout(1000)
    page.wait_for_function(
        """() => {
            const prompts = [...document.querySelectorAll('.jp-InputArea-prompt')];
            return prompts.length > 0 && !prompts.some(p => p.textContent.includes('*'));
        }""", timeout=timeout_s * 1000)
    idle_since = None
    while True:
        now = time.monotonic()
        if _kernels_idle(lab):
            idle_since = idle_since if idle_since is not None else now
            if now - idle_since >= 3.0:
                return
        else:
            idle_since = None
        if now - t0 > timeout_s:
            pytest.fail(f"the kernel was still busy after {timeout_s:g} s")
        time.sleep(0.25)


def _figure_src(explorer) -> str:
    return explorer.evaluate(
        "e => { const i = e.querySelector('.widget-output img, .jp-OutputArea-output img');"
        " return i ? i.src : ''; }")


def _wait_new_figure(page, explorer, old: str, bound_s: float) -> float:
    """Seconds until the explorer shows a figure other than ``old``; fails past ``bound_s``."""
    t0 = time.monotonic()
    try:
        page.wait_for_function(
            """([e, old]) => {
                const i = e.querySelector('.widget-output img, .jp-OutputArea-output img');
                return i && i.src && i.src !== old && i.complete;
            }""", arg=[explorer, old], timeout=bound_s * 1000, polling=50)
    except Exception as exc:  # playwright TimeoutError
        raise AssertionError(f"figure did not change within {bound_s:g} s") from exc
    return time.monotonic() - t0


def _steady_boxes(page, slider, handle, tries: int = 20):
    """The slider's track and handle boxes once two readings 250 ms apart agree (scrolled
    into view first)."""
    last = None
    for _ in range(tries):
        slider.scroll_into_view_if_needed()
        boxes = (slider.locator(".noUi-target, .slider").first.bounding_box(),
                 handle.bounding_box())
        if boxes == last and None not in boxes:
            return boxes
        last = boxes
        page.wait_for_timeout(250)
    return last


def _readout(slider) -> str:
    return slider.evaluate(
        "s => { const r = s.querySelector('.widget-readout');"
        " return r ? (r.value !== undefined && r.value !== '' ? r.value : r.innerText) : ''; }")


@pytest.mark.parametrize("notebook", slider_notebooks(), ids=lambda p: p.stem)
def test_notebook_sliders(lab, browser, notebook):
    page = browser.new_page()  # a fresh tab per notebook, closed without "unsaved changes"
    page.set_default_timeout(60_000)
    try:
        _check_notebook(page, lab, notebook)
    finally:
        _shutdown_kernels(lab)
        page.close(run_before_unload=False)


def _shutdown_kernels(lab) -> None:
    """Stop the server's kernels (REST API), so the next notebook gets the CPU."""
    base, token, _ = lab
    for k in _kernels(lab):
        req = urllib.request.Request(f"{base}/api/kernels/{k['id']}?token={token}",
                                     method="DELETE")
        urllib.request.urlopen(req, timeout=30).close()


def _check_notebook(page, lab, notebook) -> None:
    base, token, _ = lab
    name = notebook.stem
    page.goto(f"{base}/lab/tree/{notebook.name}?token={token}&reset")
    page.wait_for_selector(".jp-Notebook .jp-Cell", timeout=90_000)
    page.wait_for_timeout(2000)
    _shot(page, f"{name}_0_opened")
    # textContent, not innerText: cells off screen are not laid out (content-visibility)
    raw = page.locator(".jp-Notebook").text_content()
    assert "interactive(children=" not in raw, (
        f"{name}: the unexecuted notebook shows the raw widget repr; execute it with "
        "aalrt.workbook.widgets.explore (python -m aalrt.workbook.notebooks) so the cell keeps "
        "a figure")
    # what the unexecuted explorer cell shows (its fallback figure and placeholder)
    last = page.locator(".jp-CodeCell", has_text="widgets.explore").last
    if last.count():
        for _ in range(3):  # images above load lazily and move the cell: scroll again
            last.evaluate("e => e.scrollIntoView({block: 'start'})")
            page.wait_for_timeout(700)
        _shot(page, f"{name}_0_opened_explorer")

    t0 = time.monotonic()
    _run_all(page)
    _wait_idle(page, lab, RUN_BOUND_S)
    page.wait_for_selector(".widget-interact .widget-slider", timeout=30_000)
    run_s = time.monotonic() - t0
    errors = _errors(page)
    assert not errors, f"{name}: errors after Run All: {errors}"

    explorers = page.locator(".widget-interact")
    n = explorers.count()
    assert n > 0, f"{name}: no slider explorer rendered"
    moves = []
    for i in range(n):
        explorer = explorers.nth(i)
        explorer.evaluate("e => e.scrollIntoView({block: 'start'})")
        page.wait_for_function(
            "e => { const i = e.querySelector('.widget-output img, .jp-OutputArea-output img');"
            " return i && i.src; }", arg=explorer.element_handle(), timeout=30_000)
        _shot(page, f"{name}_1_explorer{i}_ran")
        sliders = explorer.locator(".widget-slider")
        for k in range(sliders.count()):
            s = sliders.nth(k)
            label = s.locator(".widget-label").inner_text().strip() or f"slider{k}"
            tag = re.sub(r"[^A-Za-z0-9]+", "_", label).strip("_")
            handle = s.locator(".noUi-handle").first
            eh = explorer.element_handle()

            # by drag: from the handle 50 px towards the middle of the track, once the slider
            # stands still on screen (images above it load lazily and move it: a drag aimed at
            # where it was a moment ago misses it; CI of 2026-12-20 and a local run after it)
            before, old = _readout(s), _figure_src(explorer)
            for _attempt in range(4):
                track, hb = _steady_boxes(page, s, handle)
                x0, y0 = hb["x"] + hb["width"] / 2, hb["y"] + hb["height"] / 2
                dx = 50 if x0 < track["x"] + track["width"] / 2 else -50
                page.mouse.move(x0, y0)
                page.mouse.down()
                for step in range(1, 6):
                    page.mouse.move(x0 + dx * step / 5, y0)
                page.mouse.up()
                page.wait_for_timeout(300)
                if _readout(s) != before:
                    break
            dt = _wait_new_figure(page, eh, old, MOVE_BOUND_S)
            after = _readout(s)
            assert after != before, f"{name} {label}: drag did not move the slider ({before})"
            moves.append((f"{label} drag {before} -> {after}", dt))
            _shot(page, f"{name}_2_explorer{i}_{tag}_drag")
            assert not _errors(page), f"{name} {label}: error after drag: {_errors(page)}"

            # by keyboard: one step with the arrow key on the focused handle
            before, old = after, _figure_src(explorer)
            handle.focus()
            page.keyboard.press("ArrowLeft" if dx > 0 else "ArrowRight")
            dt = _wait_new_figure(page, eh, old, MOVE_BOUND_S)
            after = _readout(s)
            assert after != before, f"{name} {label}: key did not move the slider ({before})"
            moves.append((f"{label} key {before} -> {after}", dt))
            _shot(page, f"{name}_3_explorer{i}_{tag}_key")
            assert not _errors(page), f"{name} {label}: error after key: {_errors(page)}"
    report = "; ".join(f"{m}: {dt:.2f} s" for m, dt in moves)
    print(f"\n{name}: Run All {run_s:.0f} s; {report}")
