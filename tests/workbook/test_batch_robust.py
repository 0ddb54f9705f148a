"""Issue 19, parts 1-3 and 6: the batch never hangs, an orphaned worker never puts another
configuration's numbers in summary.csv, Ctrl-C keeps every complete result, and the
command line survives the shell.

The fake notebook of ``test_batch`` is reused; the timeout test runs a real (tiny)
notebook through papermill and a kernel.
"""

import json
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import nbformat
import numpy as np
import pandas as pd
import pytest
from nbformat.v4 import new_code_cell, new_notebook
from test_batch import AYAT, BACK, FAST, fake, run  # noqa: F401 - fixture

from aalrt.workbook import batch

CMC = dict(from_station="CMC-2", to_station="CMC-1")


# ------------------------------------------------------------------ 1. no hang
def test_a_cell_that_runs_too_long_fails_its_run_naming_the_cell(tmp_path, monkeypatch):
    """A cell sleeping 120 s under a 4 s cell timeout: the run is reported failed within
    seconds, naming the cell, its kernel is shut down and the lock released."""
    nb = new_notebook(cells=[new_code_cell("output_csv = ''", metadata={"tags": ["parameters"]}),
                             new_code_cell("import time"),
                             new_code_cell("time.sleep(120)  # hangs"),
                             new_code_cell("open(output_csv, 'w').write('x')")])
    nb.metadata.kernelspec = {"name": batch.KERNEL, "display_name": "aalrt",
                              "language": "python"}
    path = tmp_path / "sleepy.ipynb"
    nbformat.write(nb, path)
    monkeypatch.setattr(batch, "RUN_NOTEBOOK", path)
    out = tmp_path / "out"
    t = time.perf_counter()
    with ThreadPoolExecutor(1) as ex:
        s = batch.run_batch([AYAT], out_dir=out, executor=ex, whole_line=False,
                            progress=False, cell_timeout_s=4, **FAST)
    elapsed = time.perf_counter() - t
    assert elapsed < 60, elapsed  # 4 s of cell, kernel start and shutdown; not 120 s
    assert list(s.status) == ["failed"]
    err = s.error.iloc[0]
    assert "cell 4 of 5 ('time.sleep(120)  # hangs')" in err  # papermill adds a cell
    assert "ran longer than the 4 s cell timeout" in err and "kernel shut down" in err
    assert not (out / batch.LOCK_NAME).exists()
    assert not (out / "runs" / "Ayat-2__Ayat-1.json").exists()
    saved = nbformat.read(out / "runs" / "Ayat-2__Ayat-1.ipynb", as_version=4)
    assert saved.cells[3].metadata.papermill.status == "failed"  # the notebook shows where


def test_bad_cell_timeout_is_refused(tmp_path, capsys):
    with pytest.raises(ValueError, match="cell_timeout_s must be a positive number of "
                                         "seconds, got 0"):
        batch.run_batch([AYAT], out_dir=tmp_path, cell_timeout_s=0)
    with pytest.raises(SystemExit):
        batch.main(["--timeout", "-1"])
    assert "--timeout must be a positive number of seconds, got -1" in capsys.readouterr().err


def test_polls_of_the_kernel_are_bounded():
    """The cause of the hang: one unbounded poll of the shell socket whose wake-up is lost.
    Every poll of the batch's notebook client lasts at most POLL_SLICE_S."""
    import asyncio
    from queue import Empty

    from aalrt.workbook.notebooks import POLL_SLICE_S, _bounded

    seen = []

    async def get_msg(timeout=None):
        seen.append(timeout)
        if len(seen) < 3:
            raise Empty
        return {"msg": len(seen)}

    assert asyncio.run(_bounded(get_msg)(timeout=None)) == {"msg": 3}
    assert seen == [POLL_SLICE_S] * 3  # never None (forever)
    seen.clear()
    with pytest.raises(Empty):
        asyncio.run(_bounded(lambda timeout: _empty(seen, timeout))(timeout=0.05))
    assert all(t <= 0.05 for t in seen)


async def _empty(seen, timeout):
    import asyncio
    from queue import Empty

    seen.append(timeout)
    await asyncio.sleep(timeout)
    raise Empty


# ------------------------------------------------------------------ 2. orphaned workers
def test_a_worker_whose_batch_lost_the_lock_writes_nothing(tmp_path, fake):  # noqa: F811
    """kill -9 of a batch, then a new batch takes the lock over: the old batch's worker
    finishes later and must not overwrite the new batch's results."""
    fake()
    good = run([AYAT], tmp_path)
    csv, meta = tmp_path / "runs" / "Ayat-2__Ayat-1.csv", tmp_path / "runs" / "Ayat-2__Ayat-1.json"
    before = csv.read_bytes(), meta.read_bytes()

    def takeover(*_):  # mid-run, another batch takes the lock (the first one was killed)
        (tmp_path / batch.LOCK_NAME).write_text(json.dumps(dict(pid=1, host="x", token="new")))
        csv.write_bytes(before[0])  # and writes its own results
        meta.write_bytes(before[1])
    fake(check=takeover)
    with ThreadPoolExecutor(1) as ex:
        lock = (str(tmp_path / batch.LOCK_NAME), "old")
        (tmp_path / batch.LOCK_NAME).write_text(json.dumps(dict(token="old")))
        job = batch._jobs([AYAT], dict(FAST, passenger_load_kg=0.0))[0]
        rec = ex.submit(batch._execute_one, job, str(tmp_path / "runs"),
                        batch.source_hash(), batch.notebook_hash(), True, batch.KERNEL,
                        60.0, lock).result()
    assert rec["status"] == "failed" and "no longer holds the lock" in rec["error"]
    assert (csv.read_bytes(), meta.read_bytes()) == before  # untouched
    assert not [p for p in (tmp_path / "runs").iterdir() if p.name.startswith(".")]
    assert good.energy_MJ.gt(0).all()


class Overwriting(ThreadPoolExecutor):
    """A pool where, after each run, an orphan of a killed load-0 batch overwrites the run's
    CSV and metadata with its own (consistent, but other parameters)."""

    def __init__(self, orphan_csv, orphan_meta):
        super().__init__(1)
        self.orphan = orphan_csv, orphan_meta

    def submit(self, fn, *args, **kw):
        def job():
            rec = fn(*args, **kw)
            Path(rec["csv"]).write_bytes(self.orphan[0])
            Path(rec["csv"]).with_suffix(".json").write_bytes(self.orphan[1])
            return rec
        return super().submit(job)


def test_summary_takes_only_results_of_the_parameters_asked_for(tmp_path, fake):  # noqa: F811
    fake()
    run([AYAT], tmp_path, passenger_load_kg=0.0)
    runs = tmp_path / "runs"
    orphan = ((runs / "Ayat-2__Ayat-1.csv").read_bytes(),
              (runs / "Ayat-2__Ayat-1.json").read_bytes())
    zero = pd.read_csv(runs / "Ayat-2__Ayat-1.csv")
    with Overwriting(*orphan) as ex:
        s = batch.run_batch([AYAT], out_dir=tmp_path, executor=ex, whole_line=False,
                            progress=False, force=True, **FAST)
    assert list(s.status) == ["failed"]
    assert "not those of the parameters asked for" in s.error.iloc[0]
    on_disk = pd.read_csv(tmp_path / "summary.csv")
    assert "energy_MJ" not in on_disk or on_disk.energy_MJ.isna().all()
    assert set(on_disk.passenger_load_kg) == {15240.0}  # the load asked for, no numbers
    assert zero.energy_MJ.notna().all()


# ------------------------------------------------------------------ 3. Ctrl-C
def test_ctrl_c_leaves_complete_results_exactly_as_they_were(tmp_path, fake):  # noqa: F811
    fake()
    run([AYAT, BACK], tmp_path)
    runs = tmp_path / "runs"
    files = {p.name: p.read_bytes() for p in runs.iterdir()}
    rows = pd.read_csv(tmp_path / "summary.csv")
    f = fake(ctrl_c={"CMC-2"})
    with pytest.raises(KeyboardInterrupt):
        run([CMC, AYAT, BACK], tmp_path, force=True)
    assert len(f.calls) == 1  # AYAT and BACK never started
    for name, data in files.items():
        assert (runs / name).read_bytes() == data, name
    after = pd.read_csv(tmp_path / "summary.csv")
    kept = after[after.from_station.isin(["Ayat-2", "Ayat-1"])].reset_index(drop=True)
    pd.testing.assert_frame_equal(kept[rows.columns], rows)
    assert not (runs / batch.CANCEL_NAME).exists()
    assert not (tmp_path / batch.LOCK_NAME).exists()


def test_the_cancel_file_never_outlives_a_batch_that_fails(tmp_path, fake, monkeypatch):  # noqa: F811
    fake()

    def broken(*a, **k):
        (tmp_path / "runs" / batch.CANCEL_NAME).touch()
        raise OSError(28, "No space left on device")
    monkeypatch.setattr(batch, "merge_summary", broken)
    with pytest.raises(OSError):
        run([AYAT], tmp_path)
    assert not (tmp_path / "runs" / batch.CANCEL_NAME).exists()
    assert not (tmp_path / batch.LOCK_NAME).exists()


# ------------------------------------------------------------------ 6. the command line
@pytest.mark.parametrize("words", [["Ayat-2:Ayat-1"], ["Ayat-2", "Ayat-1"],
                                   ["Ayat-2->Ayat-1"], ["Ayat 2:Ayat 1"]])
def test_run_separators_that_survive_the_shell(words, tmp_path, fake, capsys):  # noqa: F811
    f = fake()
    assert batch.main(["--run", *words, "--out", str(tmp_path), "--workers", "1",
                       "--no-whole-line", "--seeds", "1"]) == 0
    assert [(c["from_station"], c["to_station"]) for c in f.calls] == [("Ayat-2", "Ayat-1")]


def test_help_names_the_separator(capsys):
    with pytest.raises(SystemExit):
        batch.main(["--help"])
    out = " ".join(capsys.readouterr().out.split())
    assert "FROM:TO" in out and "two words" in out


def test_up_to_date_rows_say_when_they_were_computed(tmp_path, fake):  # noqa: F811
    fake()
    first = run([AYAT], tmp_path)
    again = run([AYAT], tmp_path)
    assert {r["status"] for r in again.attrs["records"]} == {"skipped (up to date)"}
    assert set(again.status) == {"ok"}  # the row describes the result, not this batch
    assert first.computed.iloc[0] and (again.computed == first.computed.iloc[0]).all()
    on_disk = pd.read_csv(tmp_path / "summary.csv")
    assert set(on_disk.status) == {"ok"} and set(on_disk.computed) == {first.computed.iloc[0]}
    assert again.attrs["status"].startswith("0 runs ok, 1 up to date")


def test_summary_columns_carry_units(tmp_path, fake):  # noqa: F811
    fake()
    s = run([AYAT], tmp_path)
    assert {"max_decel_mps2", "max_jerk_mps3"} <= set(s.columns)
    assert not {"max_decel", "max_jerk"} & set(s.columns)


def test_two_line_files_of_the_same_name_do_not_share_results(tmp_path, fake, monkeypatch):  # noqa: F811
    fake()
    monkeypatch.setattr(batch, "ROOT", tmp_path)
    src = Path(batch.__file__).parents[2] / "data" / "lines" / "example_ttobench.json"
    a, b = (tmp_path / d / "example_ttobench.json" for d in "ab")
    for p in (a, b):
        p.parent.mkdir()
        p.write_bytes(src.read_bytes())
    first = batch.load_line(a).runs()[0]
    one = [dict(from_station=first.from_station, to_station=first.to_station)]
    with ThreadPoolExecutor(1) as ex:
        ok = batch.run_batch(one, executor=ex, whole_line=False, progress=False,
                             line_file=str(a), **FAST)
        assert set(ok.status) == {"ok"}
        with pytest.raises(ValueError, match=r"holds the results of line .*a/example_ttobench"
                                             r".json.*pass --out another folder"):
            batch.run_batch(one, executor=ex, whole_line=False, progress=False,
                            line_file=str(b), **FAST)
    on_disk = pd.read_csv(tmp_path / "results" / "example_ttobench" / "summary.csv")
    assert set(on_disk.line_file) == {str(a.resolve())}


@pytest.mark.parametrize("argv,message", [
    (["--run", ":"], "names no station"),
    (["--accounting", "thesis"], "needs regen model 'thesis' (or 'constant'), not the "
                                 "vehicle's own model; pass --regen-model thesis"),
])
def test_messages_name_what_the_user_wrote(argv, message, tmp_path, fake, capsys):  # noqa: F811
    fake()
    try:
        code = batch.main(argv + ["--out", str(tmp_path), "--no-whole-line"])
    except SystemExit as exc:
        code = exc.code
    err = capsys.readouterr().err
    assert code == 2 and message in err, err
    assert "run_batch" not in err and "None" not in err and "got ''" not in err


def _descendants(pid: int) -> set[int]:
    kids = {}
    for p in Path("/proc").iterdir():
        if p.name.isdigit():
            try:
                ppid = int((p / "stat").read_text().rsplit(")", 1)[1].split()[1])
            except (OSError, IndexError, ValueError):
                continue
            kids.setdefault(ppid, set()).add(int(p.name))
    out, todo = set(), [pid]
    while todo:
        for k in kids.get(todo.pop(), ()):
            out.add(k)
            todo.append(k)
    return out


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="needs Linux /proc")
def test_workers_and_kernels_die_with_a_killed_batch(tmp_path):
    """Part 2 for real: kill -9 the batch process alone (not its group) mid-notebook: its
    pool worker and the worker's kernel die too, and write nothing afterwards."""
    import os
    import signal
    import subprocess
    import sys

    cmd = [sys.executable, "-m", "aalrt.workbook.batch", "--run", "Ayat-2:Ayat-1", "--out",
           str(tmp_path), "--workers", "1", "--no-whole-line", "--seeds", "1", "--load", "0"]
    proc = subprocess.Popen(cmd, start_new_session=True, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    runs = tmp_path / "runs"
    deadline = time.time() + 180
    while time.time() < deadline and not (runs.is_dir() and any(
            p.name.startswith(".") and p.suffix == ".ipynb" for p in runs.iterdir())):
        time.sleep(0.2)
    time.sleep(2)  # the kernel is up and executing
    family = _descendants(proc.pid)
    assert family, "no worker found"
    os.kill(proc.pid, signal.SIGKILL)  # the batch alone, as `kill -9 <pid>` does
    proc.wait()
    deadline = time.time() + 30
    while time.time() < deadline and any(Path(f"/proc/{p}").exists() for p in family):
        time.sleep(0.2)
    alive = [p for p in family if Path(f"/proc/{p}").exists()
             and "zombie" not in Path(f"/proc/{p}/status").read_text().lower()]
    try:
        assert not alive, f"orphans still running: {alive}"
    finally:
        for p in alive:
            try:
                os.kill(p, signal.SIGKILL)
            except ProcessLookupError:
                pass
    time.sleep(3)
    assert not (runs / "Ayat-2__Ayat-1.json").exists()  # nothing written after the kill


def test_real_ctrl_c_exits_130_without_tracebacks(tmp_path):
    """Part 3 for real: Ctrl-C at the terminal (SIGINT to the whole process group: batch,
    pool worker, kernel) mid-notebook: exit 130, no raw zmq or worker tracebacks, no
    .cancel left, and the run is marked interrupted."""
    import os
    import signal
    import subprocess
    import sys

    cmd = [sys.executable, "-m", "aalrt.workbook.batch", "--run", "Ayat-2:Ayat-1", "--out",
           str(tmp_path), "--workers", "1", "--no-whole-line", "--seeds", "1"]
    # a shell's background job starts with SIGINT ignored, and a child inherits that: give the
    # batch the default disposition, as a terminal's foreground process has
    proc = subprocess.Popen(cmd, start_new_session=True, stdout=subprocess.PIPE,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
                            stderr=subprocess.PIPE, text=True)
    runs = tmp_path / "runs"
    deadline = time.time() + 180
    while time.time() < deadline and not (runs.is_dir() and any(
            p.name.startswith(".") and p.suffix == ".ipynb" for p in runs.iterdir())):
        time.sleep(0.2)
    time.sleep(3)
    os.killpg(proc.pid, signal.SIGINT)
    out, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, (out, err)
    assert "Traceback" not in err and "zmq" not in err, err
    assert "INTERRUPTED: 0 runs ok, 0 up to date, 0 failed, 1 interrupted" in err
    assert not (runs / batch.CANCEL_NAME).exists()
    assert not (tmp_path / batch.LOCK_NAME).exists()


def test_make_notebooks_client_runs_an_explorer_cell(tmp_path):
    """aalrt.workbook.notebooks.execute (make notebooks) uses the bounded-poll client too."""
    from aalrt.workbook import notebooks

    nb = new_notebook(cells=[
        new_code_cell("import matplotlib.pyplot as plt\nfrom aalrt.workbook import widgets"),
        new_code_cell("def show(passenger_load_kg):\n    plt.plot([0, passenger_load_kg])\n"
                      "    plt.show()"),
        new_code_cell("widgets.explore(show, passenger_load_kg=None)"),
    ])
    path = tmp_path / "explorer.ipynb"
    nbformat.write(nb, path)
    notebooks.execute([path], timeout=120)
    done = nbformat.read(path, as_version=4)
    assert "image/png" in done.cells[2].outputs[0].data
    assert done.metadata.aalrt.source_hash == notebooks.source_hash()


# ------------------------------------------------------------------ 6. what a user trips over
def test_numpy_numbers_read_as_plain_numbers_in_messages():
    """Messages showed ``np.int64(1)`` for a NumPy number; they show the number."""
    import numpy as np

    from aalrt._validation import check_int, check_nonnegative, show

    with pytest.raises(ValueError, match=r"n_motors must be an integer >= 1, got 0$"):
        check_int("n_motors", np.int64(0), minimum=1)
    with pytest.raises(ValueError, match=r"decel_limit must be > 0, got -1.5$"):
        check_nonnegative("decel_limit", np.float64(-1.5), allow_zero=False)
    with pytest.raises(ValueError, match=r"got \[1.0, -2.0\]$"):
        check_nonnegative("x", np.array([1.0, -2.0]))
    assert show(np.int64(1)) == "1" and show("a") == "'a'"


def test_run_batch_takes_numpy_numbers_and_names_bad_ones(tmp_path):
    job = batch._jobs([AYAT], dict(FAST, passenger_load_kg=np.int64(0), seeds=np.int64(2)))[0]
    assert job["passenger_load_kg"] == 0.0 and job["seeds"] == 2
    with pytest.raises(ValueError, match=r"passenger_load_kg must be a finite load >= 0 kg, "
                                         r"got nan$"):
        batch._jobs([AYAT], dict(FAST, passenger_load_kg=np.float64("nan")))


@pytest.mark.parametrize("opt", ["--line", "--vehicle", "--out"])
def test_an_empty_file_name_is_refused_not_read_as_the_default(opt, tmp_path, fake, capsys):  # noqa: F811
    """``--line ""`` (a make variable left unset) ran the whole AALRT batch."""
    f = fake()
    with pytest.raises(SystemExit) as exc:
        batch.main([opt, "", "--no-whole-line"])
    assert exc.value.code == 2 and not f.calls
    assert f"{opt} was given an empty name" in capsys.readouterr().err


def test_a_run_from_a_station_to_itself_says_so():
    line = batch.load_line("")
    with pytest.raises(ValueError, match="both name 'Ayat-2': a run goes from one station to "
                                         "a neighbouring one"):
        line.segment("Ayat-2", "ayat 2")


def test_the_whole_line_notebook_shows_its_progress(tmp_path, monkeypatch):
    """No progress was shown while 07_whole_line ran (minutes): papermill's cell bar is on
    for it (and only for it: the runs have their own bar)."""
    import papermill

    seen = []

    def record(src, dst, progress_bar=None, **kw):
        seen.append((Path(src).name, progress_bar))
        Path(dst).write_text("{}")
    monkeypatch.setattr(papermill, "execute_notebook", record)
    base = dict(line_file="", vehicle_file="")
    assert batch._execute_line_notebook(tmp_path, tmp_path / "s.csv", base, batch.KERNEL,
                                        progress=True) == "ok"
    assert seen == [("07_whole_line.ipynb", True)]


def test_a_real_run_is_quiet(tmp_path, monkeypatch, capfd):
    """A successful batch printed 45 "Kernel is running over TCP without encryption"
    warnings and "KeyboardInterrupt caught in kernel": a real kernel, a two-cell notebook,
    nothing of that on the terminal (file descriptors captured, the kernel's included)."""
    nb = new_notebook(cells=[new_code_cell("output_csv = ''", metadata={"tags": ["parameters"]}),
                             new_code_cell("open(output_csv, 'w').write('run,from_station,"
                                           "to_station,method,energy_MJ\\nAyat-2 -> Ayat-1,"
                                           "Ayat-2,Ayat-1,cbr,1.0\\n')")])
    nb.metadata.kernelspec = {"name": batch.KERNEL, "display_name": "aalrt",
                              "language": "python"}
    path = tmp_path / "tiny.ipynb"
    nbformat.write(nb, path)
    monkeypatch.setattr(batch, "RUN_NOTEBOOK", path)
    with ThreadPoolExecutor(1) as ex:
        s = batch.run_batch([AYAT], out_dir=tmp_path / "out", executor=ex, whole_line=False,
                            progress=False, **FAST)
    assert list(s.status) == ["ok"], s.error.tolist()
    out, err = capfd.readouterr()
    for noise in ("without encryption", "KeyboardInterrupt", "Traceback"):
        assert noise not in out + err, (out, err)


def test_empty_methods_say_so_not_got_empty_quotes():
    with pytest.raises(ValueError, match=r"methods names no method; give a comma-separated "
                                         r"list of \['cbr'"):
        batch._jobs([AYAT], dict(FAST, methods=" , "))
