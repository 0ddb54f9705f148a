"""The batch job never reports a wrong number (issue 10): cache keys, atomic results,
merged summaries, the lock, interrupts, exit status, duplicates, CLI errors.

Most tests replace papermill's ``execute_notebook`` by :func:`fake_execute`, which does what
the run notebook does (solve the run with the package, write the CSV it is told to) without
starting a kernel, so the batch's own logic is tested in seconds. ``test_real_notebook_*``
run the real notebook through papermill once.
"""

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import nbformat
import pandas as pd
import papermill
import pytest

import aalrt
from aalrt.workbook import batch

AYAT = dict(from_station="Ayat-2", to_station="Ayat-1")
BACK = dict(from_station="Ayat-1", to_station="Ayat-2")
CMC = dict(from_station="Ayat-1", to_station="CMC-2")
FAST = dict(methods="cbr,dp", seeds=1, n_steps=20)


class Fake:
    """Stand-in for papermill.execute_notebook: what the run notebook computes, no kernel."""

    def __init__(self, fail=(), interrupt=(), ctrl_c=(), check=None):
        self.calls, self.fail, self.interrupt, self.check = [], set(fail), set(interrupt), check
        self.ctrl_c = set(ctrl_c)

    def __call__(self, input_path, output_path, parameters=None, **kw):
        p = parameters
        self.calls.append(dict(p))
        if self.check:
            self.check(input_path, output_path, p)
        if p["from_station"] in self.interrupt:  # Ctrl-C inside the worker
            raise KeyboardInterrupt
        if p["from_station"] in self.ctrl_c:  # Ctrl-C at the terminal: SIGINT to the batch
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(1.0)
        Path(output_path).write_text(Path(input_path).read_text())  # a notebook was written
        if p["from_station"] in self.fail:
            raise RuntimeError(f"boom in {p['from_station']}")
        veh = batch.load_vehicle(p["vehicle_file"], p["passenger_load_kg"], p["regen_model"])
        seg = batch.load_line(p["line_file"]).segment(p["from_station"], p["to_station"])
        # the notebook's table, cheaper: no IABC (slow), at most 20 steps, a 41-level DP
        methods = [m for m in p["methods"].split(",") if m != "iabc"] or ["cbr"]
        table, _ = aalrt.analysis.tables.solve_run(veh, seg, methods, seeds=p["seeds"],
                                          accounting=p["accounting"],
                                          n_steps=min(p["n_steps"], 20), dp_levels=41)
        table.to_csv(p["output_csv"], index=False)


@pytest.fixture
def fake(monkeypatch):
    monkeypatch.setattr(batch, "ProcessPoolExecutor", ThreadPoolExecutor)  # the CLI's pool
    # Ctrl-C raises KeyboardInterrupt even where pytest runs as a background job (which starts
    # with SIGINT ignored)
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)

    def install(**kw):
        f = Fake(**kw)
        monkeypatch.setattr(papermill, "execute_notebook", f)
        return f
    yield install
    signal.signal(signal.SIGINT, previous)


def run(runs, out, **kw):
    kw = dict(FAST, **kw)
    with ThreadPoolExecutor(kw.pop("workers", 1)) as ex:
        return batch.run_batch(runs, out_dir=out, executor=ex, whole_line=False,
                               progress=False, **kw)


def how(summary):
    """What this batch did with each run: its records' statuses ("ok": computed now,
    "skipped (up to date)": the result on disk was kept). summary.csv's own status column
    says "ok" for both, and ``computed`` says when."""
    return {r["status"] for r in summary.attrs["records"]}


def statuses(summary):
    return dict(zip(summary.from_station + "->" + summary.to_station, summary.status,
                    strict=True))


# ------------------------------------------------------------------ 1. killed batch
def test_old_metadata_is_removed_before_a_run_and_results_are_written_aside(tmp_path, fake):
    """Case 1: a --load 0 batch killed while its CSV had been rewritten kept the old
    metadata, and the next batch skipped the run with load-0 numbers."""
    fake()
    run([AYAT], tmp_path)
    meta = tmp_path / "runs" / "Ayat-2__Ayat-1.json"
    csv = tmp_path / "runs" / "Ayat-2__Ayat-1.csv"
    assert meta.is_file()
    good = pd.read_csv(csv)

    def check(_, output_path, p):  # what a kill at any moment of the notebook would leave
        assert not meta.exists(), "old metadata still present while the run executes"
        assert Path(p["output_csv"]) != csv and Path(output_path).name.startswith(".")
    fake(check=check)
    run([AYAT], tmp_path, passenger_load_kg=0.0)
    # a run killed after writing its results but before its metadata: re-run, not skipped
    meta.unlink()
    again = run([AYAT], tmp_path)
    assert how(again) == {"ok"}
    # results rewritten behind the metadata's back (a half-done run of another batch)
    zero = pd.read_csv(csv)
    assert zero.kinetic_energy_MJ.iloc[0] == pytest.approx(good.kinetic_energy_MJ.iloc[0])
    zero.assign(kinetic_energy_MJ=8.318).to_csv(csv, index=False)
    redo = run([AYAT], tmp_path)
    assert how(redo) == {"ok"}
    assert redo.kinetic_energy_MJ.iloc[0] == pytest.approx(good.kinetic_energy_MJ.iloc[0])
    assert how(run([AYAT], tmp_path)) == {"skipped (up to date)"}


def test_is_up_to_date_checks_every_parameter(tmp_path, fake):
    fake()
    run([AYAT], tmp_path)
    job = batch._jobs([AYAT], FAST)[0]
    assert batch.is_up_to_date(job, tmp_path / "runs")
    for change in (dict(passenger_load_kg=0.0), dict(seeds=2), dict(n_steps=21),
                   dict(methods="cbr"), dict(accounting="thesis", regen_model="thesis"),
                   dict(regen_model="constant")):
        assert not batch.is_up_to_date(dict(job, **change), tmp_path / "runs"), change
    assert not batch.is_up_to_date(job, tmp_path / "runs", stamp="another-code-version")


def test_thesis_ledger_needs_the_thesis_model_named():
    with pytest.raises(ValueError, match="accounting 'thesis' .* needs regen model 'thesis'"):
        batch._jobs([AYAT], dict(FAST, accounting="thesis"))
    with pytest.raises(ValueError, match="regen_model must be"):
        batch._jobs([AYAT], dict(FAST, regen_model="ideal"))
    job = batch._jobs([AYAT], dict(FAST, accounting="thesis", regen_model="thesis"))[0]
    assert batch.load_vehicle(job["vehicle_file"], 0.0, job["regen_model"]).regen_model == "thesis"


# ------------------------------------------------------------------ 2. edited notebook
def test_an_edited_notebook_invalidates_its_results(tmp_path, fake, monkeypatch):
    nb_copy = tmp_path / "04.ipynb"
    shutil.copy(batch.RUN_NOTEBOOK, nb_copy)
    monkeypatch.setattr(batch, "RUN_NOTEBOOK", nb_copy)
    fake()
    out = tmp_path / "out"
    run([AYAT], out)
    original = nb_copy.read_text()
    nb = nbformat.read(nb_copy, as_version=4)
    nb.cells[3].source = nb.cells[3].source.replace("seeds=seeds", "seeds=seeds, dp_levels=5")
    nbformat.write(nb, nb_copy)
    assert how(run([AYAT], out)) == {"ok"}  # edited: re-run
    nb_copy.write_text(original)
    assert how(run([AYAT], out)) == {"ok"}  # restored: re-run again, not "up to date"
    assert how(run([AYAT], out)) == {"skipped (up to date)"}
    # outputs do not count: re-executing the notebook in place keeps results valid
    nb = nbformat.read(nb_copy, as_version=4)
    nb.cells[3].outputs = []
    nbformat.write(nb, nb_copy)
    assert how(run([AYAT], out)) == {"skipped (up to date)"}


# ------------------------------------------------------------------ 3./4. subsets, configs
def test_a_subset_updates_its_rows_and_keeps_the_others(tmp_path, fake):
    fake()
    run([AYAT, BACK, CMC], tmp_path)
    first = pd.read_csv(tmp_path / "summary.csv")
    sub = run([dict(from_station="Ayat 1", to_station="Ayat 2")], tmp_path,
              passenger_load_kg=0.0)
    on_disk = pd.read_csv(tmp_path / "summary.csv")
    assert len(on_disk) == len(first) == len(sub) == 6
    loads = on_disk.groupby(["from_station", "to_station"]).passenger_load_kg.unique()
    assert list(loads[("Ayat-1", "Ayat-2")]) == [0.0]
    assert list(loads[("Ayat-2", "Ayat-1")]) == [15240.0]
    # stable order: line order (forward runs first), the parameters before the results
    assert list(on_disk.run.drop_duplicates()) == ["Ayat-2 -> Ayat-1", "Ayat-1 -> CMC-2",
                                                   "Ayat-1 -> Ayat-2"]
    cols = list(on_disk.columns)
    assert cols[:7] == ["run", "from_station", "to_station", "direction", "status", "computed",
                        "error"]
    assert cols[7:7 + len(batch.PARAM_COLUMNS)] == batch.PARAM_COLUMNS
    assert cols.index("passenger_load_kg") < cols.index("energy_MJ")
    # the untouched run keeps its numbers exactly
    pd.testing.assert_frame_equal(on_disk[on_disk.from_station == "Ayat-2"].reset_index(drop=True),
                                  first[first.from_station == "Ayat-2"].reset_index(drop=True))


def test_mixed_configurations_give_no_trip_total(tmp_path, fake):
    """Case 4: rows at 15,240 kg and at 0 kg never add up into one trip total."""
    fake()
    line = aalrt.Line.aalrt()
    forward = [dict(from_station=s.from_station, to_station=s.to_station)
               for s in line.runs() if s.direction == "forward" and not s.is_open_end]
    run(forward, tmp_path, methods="cbr", n_steps=10, workers=2)
    run([AYAT], tmp_path, methods="cbr", n_steps=10, passenger_load_kg=0.0)
    summary = pd.read_csv(tmp_path / "summary.csv")
    totals, coverage = aalrt.analysis.tables.complete_braking_totals(summary, line)
    fwd = coverage.set_index(["direction", "method"]).loc[("forward", "cbr")]
    assert fwd.complete and not fwd.consistent and not fwd.usable
    assert "passenger_load_kg: 0.0, 15240.0" in fwd.missing
    rev = coverage.set_index(["direction", "method"]).loc[("reverse", "cbr")]
    assert rev.runs_present == 0 and "21 of 21 runs missing" in rev.missing
    assert totals.empty
    # back to one configuration: the forward trip total exists and sums 21 runs
    run([AYAT], tmp_path, methods="cbr", n_steps=10)
    summary = pd.read_csv(tmp_path / "summary.csv")
    totals, _ = aalrt.analysis.tables.complete_braking_totals(summary, line)
    assert list(totals.runs) == [21] and list(totals.direction) == ["forward"]


def test_concurrent_batches_are_refused_with_a_clear_message(tmp_path, fake):
    fake()
    with batch._Lock(tmp_path):
        with pytest.raises(batch.BatchLocked, match=rf"another batch \(pid {os.getpid()} "):
            run([AYAT], tmp_path)
    assert not (tmp_path / batch.LOCK_NAME).exists()
    # a lock left by a process that died is taken over
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    (tmp_path / batch.LOCK_NAME).write_text(json.dumps(
        dict(pid=dead.pid, host=__import__("socket").gethostname(), started="then")))
    assert how(run([AYAT], tmp_path)) == {"ok"}


# ------------------------------------------------------------------ 5. interrupt
def test_ctrl_c_cancels_pending_runs_and_marks_them(tmp_path, fake):
    f = fake(ctrl_c={"Ayat-1"})
    runs = [AYAT, BACK, dict(from_station="CMC-2", to_station="CMC-1"),
            dict(from_station="CMC-2", to_station="Ayat-1")]
    t = time.perf_counter()
    with pytest.raises(KeyboardInterrupt):
        run(runs, tmp_path)
    assert time.perf_counter() - t < 30  # promptly
    summary = pd.read_csv(tmp_path / "summary.csv", keep_default_na=False)
    st = statuses(summary.drop_duplicates(["from_station", "to_station"]))
    assert st["Ayat-2->Ayat-1"] == "ok"
    # running when Ctrl-C came, it had no cell left to stop at: its result is complete
    assert st["Ayat-1->Ayat-2"] == "ok"
    assert st["CMC-2->CMC-1"] == st["CMC-2->Ayat-1"] == "interrupted"
    assert len(f.calls) == 2  # the runs after the interrupted one never started
    err = summary.set_index("from_station").error
    assert "cancelled before it started" in err["CMC-2"].iloc[0]
    assert not (tmp_path / batch.LOCK_NAME).exists()
    assert not (tmp_path / "runs" / batch.CANCEL_NAME).exists()
    # the next batch re-runs them
    fake()
    assert statuses(run(runs, tmp_path))["CMC-2->Ayat-1"] == "ok"


def test_cli_ctrl_c_exits_130(tmp_path, fake, capsys):
    fake(interrupt={"Ayat-2"})
    assert batch.main(["--run", "Ayat-2->Ayat-1", "--out", str(tmp_path), "--workers", "1",
                       "--no-whole-line", "--seeds", "1"]) == 130
    assert "INTERRUPTED: 0 runs ok, 0 up to date, 0 failed, 1 interrupted" in \
        capsys.readouterr().err


# ------------------------------------------------------------------ 6. read-only files
def test_a_read_only_run_notebook_does_not_crash_the_error_handler(tmp_path, fake,
                                                                    monkeypatch):
    """Case 6 (simulated: the tests run as root, for whom chmod does not bite)."""
    fake(fail={"Ayat-1"})
    real_replace = os.replace

    def replace(src, dst):
        if Path(dst).name == "Ayat-1__Ayat-2.ipynb":
            raise PermissionError(13, "Permission denied", str(dst))
        return real_replace(src, dst)
    monkeypatch.setattr(batch.os, "replace", replace)
    real_unlink = Path.unlink

    def unlink(self, missing_ok=False):
        if self.name == "CMC-2__CMC-1.json":
            raise PermissionError(13, "Permission denied", str(self))
        return real_unlink(self, missing_ok=missing_ok)
    monkeypatch.setattr(Path, "unlink", unlink)
    cmc = dict(from_station="CMC-2", to_station="CMC-1")
    summary = run([AYAT, BACK, cmc], tmp_path)
    st = statuses(summary)
    assert st == {"Ayat-2->Ayat-1": "ok", "Ayat-1->Ayat-2": "failed", "CMC-2->CMC-1": "failed"}
    err = summary.set_index("from_station").error
    assert "boom in Ayat-1" in err["Ayat-1"] and "could not be saved" in err["Ayat-1"]
    # old metadata that cannot be removed: the run does not start (it could go stale)
    assert "Permission denied" in err["CMC-2"] and "CMC-2__CMC-1.json" in err["CMC-2"]


def test_an_existing_read_only_notebook_is_replaced(tmp_path, fake):
    fake()
    run([AYAT], tmp_path)
    nb = tmp_path / "runs" / "Ayat-2__Ayat-1.ipynb"
    nb.chmod(0o444)
    assert how(run([AYAT], tmp_path, passenger_load_kg=0.0)) == {"ok"}


# ------------------------------------------------------------------ 7. exit status
def test_a_failed_run_gives_a_non_zero_exit_and_one_line(tmp_path, fake, capsys):
    fake(fail={"Ayat-1"})
    code = batch.main(["--run", "Ayat-2->Ayat-1", "--run", "Ayat-1->Ayat-2", "--out",
                       str(tmp_path), "--workers", "1", "--no-whole-line", "--seeds", "1"])
    out = capsys.readouterr().out
    assert code == 1
    assert "1 runs ok, 0 up to date, 1 failed, 0 interrupted" in out
    assert "WITH ERRORS" in out
    fake()
    assert batch.main(["--run", "Ayat-1->Ayat-2", "--out", str(tmp_path), "--workers", "1",
                       "--no-whole-line", "--seeds", "1"]) == 0


# ------------------------------------------------------------------ 8. duplicates
def test_the_same_run_named_twice_runs_once(tmp_path, fake):
    f = fake()
    summary = run([AYAT, dict(from_station="Ayat 2", to_station="Ayat 1"),
                   dict(from_station="ayat-2", to_station="AYAT-1")], tmp_path)
    assert len(f.calls) == 1 and len(summary) == 2  # cbr and dp rows of one run
    with pytest.raises(ValueError, match="given twice with different parameters"):
        batch.run_batch([AYAT, dict(from_station="Ayat 2", to_station="Ayat 1", seeds=3)],
                        out_dir=tmp_path, whole_line=False)


# ------------------------------------------------------------------ bad input
def test_run_batch_rejects_bad_arguments(tmp_path):
    with pytest.raises(TypeError, match=r"unknown parameter\(s\) \['pasenger_load_kg'\]"):
        batch.run_batch([AYAT], out_dir=tmp_path, pasenger_load_kg=0)
    with pytest.raises(ValueError, match="runs is empty"):
        batch.run_batch([], out_dir=tmp_path)
    with pytest.raises(TypeError, match=r"runs\[0\]: unknown parameter\(s\) \['load'\]"):
        batch.run_batch([dict(AYAT, load=3)], out_dir=tmp_path)
    with pytest.raises(ValueError, match="passenger_load_kg must be a finite load >= 0"):
        batch.run_batch([AYAT], out_dir=tmp_path, passenger_load_kg=float("nan"))
    with pytest.raises(TypeError, match="passenger_load_kg must be a number"):
        batch.run_batch([AYAT], out_dir=tmp_path, passenger_load_kg="15240")
    with pytest.raises(ValueError, match="exceeds the vehicle's overload capacity 19020 kg"):
        batch.run_batch([AYAT], out_dir=tmp_path, passenger_load_kg=1e6)
    with pytest.raises(ValueError, match=r"seeds \(IABC seeds per run\) must be an integer >= 1"):
        batch.run_batch([AYAT], out_dir=tmp_path, seeds=0)
    with pytest.raises(TypeError, match="n_steps must be an integer, got True"):
        batch.run_batch([AYAT], out_dir=tmp_path, n_steps=True)
    with pytest.raises(ValueError, match="methods must be a comma-separated list"):
        batch.run_batch([AYAT], out_dir=tmp_path, methods="cbr,pso")
    with pytest.raises(ValueError, match="unknown station 'Nowhere'"):
        batch.run_batch([dict(from_station="Nowhere", to_station="Ayat-1")], out_dir=tmp_path)
    a_file = tmp_path / "file.txt"
    a_file.write_text("x")
    with pytest.raises(NotADirectoryError, match="is a file"):
        batch.run_batch([AYAT], out_dir=a_file)


@pytest.mark.parametrize("argv,message", [
    (["--run", "Nowhere->Ayat-1"], "unknown station 'Nowhere'"),
    (["--run", "Ayat-2 Ayat-1"], "write it as FROM:TO or as two words FROM TO"),
    (["--run", "Ayat-2", "CMC-1", "CMC-2"], "write it as FROM:TO"),
    (["--workers", "0"], "--workers must be >= 1, got 0"),
    (["--workers", "-2"], "--workers must be >= 1, got -2"),
    (["--seeds", "0"], "--seeds must be >= 1"),
    (["--load", "nan"], "--load must be a finite passenger load"),
    (["--load", "-5"], "--load must be a finite passenger load"),
    (["--load", "50000"], "exceeds the vehicle's overload capacity"),
    (["--line", "no/such/file.csv"], "--line 'no/such/file.csv' is not a file"),
])
def test_cli_errors_without_traceback(argv, message, capsys):
    with pytest.raises(SystemExit) as exc:
        batch.main(argv)
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err


def test_cli_out_that_is_a_file(tmp_path, capsys):
    f = tmp_path / "results"
    f.write_text("")
    with pytest.raises(SystemExit) as exc:
        batch.main(["--out", str(f)])
    assert exc.value.code == 2 and "is a file, not a folder" in capsys.readouterr().err


def test_cli_when_locked(tmp_path, fake, capsys):
    fake()
    with batch._Lock(tmp_path):
        assert batch.main(["--run", "Ayat-2->Ayat-1", "--out", str(tmp_path),
                           "--no-whole-line"]) == 2
    err = capsys.readouterr().err
    assert "another batch" in err and "Traceback" not in err


# ------------------------------------------------------------------ other lines
def test_another_line_goes_to_its_own_folder(fake, monkeypatch, tmp_path):
    fake()
    monkeypatch.setattr(batch, "ROOT", tmp_path)
    ex = batch.ROOT.parent  # noqa: F841 - ROOT only decides the default folder
    line_file = str(Path(aalrt.__file__).parent.parent / "data" / "lines"
                    / "example_ttobench.json")
    with ThreadPoolExecutor(2) as pool:
        summary = batch.run_batch(None, executor=pool, whole_line=False, progress=False,
                                  line_file=line_file, **FAST)
    line = batch.load_line(line_file)
    assert len(summary.drop_duplicates("run")) == len(line.runs()) == 4
    assert (tmp_path / "results" / "example_ttobench" / "summary.csv").is_file()
    assert set(summary.line_file) == {str(Path(line_file).resolve())}
    assert set(summary.status) == {"ok"}


# ------------------------------------------------------------------ the real notebooks
def _notebook_cells(path, first, last):
    nb = nbformat.read(path, as_version=4)
    return [c.source for c in nb.cells[first:last + 1] if c.cell_type == "code"]


@pytest.mark.parametrize("case", ["only failed", "only open end", "missing methods",
                                  "duplicate spellings"])
def test_whole_line_notebook_on_subsets(case, tmp_path, capsys):
    """Case 8: notebook 07's cells on a subset say what is missing instead of raising."""
    line = aalrt.Line.aalrt()
    veh = aalrt.Vehicle.aalrt()
    if case == "only failed":
        summary = pd.DataFrame([dict(run="Ayat-2 -> Ayat-1", from_station="Ayat-2",
                                     to_station="Ayat-1", status="failed", error="boom",
                                     notebook="x.ipynb")])
    else:
        segs = {"only open end": [line.runs()[21], line.runs()[-1]],
                "missing methods": [line.segment("Ayat-2", "Ayat-1")],
                "duplicate spellings": [line.segment("Ayat-2", "Ayat-1")]}[case]
        methods = ["dp"] if case == "missing methods" else ["cbr", "dp"]
        tables = [aalrt.analysis.tables.solve_run(veh, s, methods, n_steps=10, dp_levels=21)[0]
                  for s in segs]
        summary = pd.concat(tables, ignore_index=True).assign(status="ok")
        if case == "duplicate spellings":
            summary = pd.concat([summary, summary.assign(from_station="Ayat 2",
                                                         to_station="Ayat 1")])
    csv = tmp_path / "summary.csv"
    summary.to_csv(csv, index=False)
    ns = dict(summary_csv=str(csv), output_dir=str(tmp_path), line_file="", vehicle_file="",
              display=print)
    for src in _notebook_cells(batch.LINE_NOTEBOOK, 2, 6):
        exec(compile(src, "07_whole_line", "exec"), ns)
    out = capsys.readouterr().out
    assert "no forward trip total" in out or case == "only failed"
    totals = pd.read_csv(tmp_path / "braking_totals.csv")
    assert totals.empty  # nothing complete: nothing summed, nothing stale left behind
    if case == "duplicate spellings":
        assert ns["summary"].run.nunique() == 1 and len(ns["summary"]) == 2
    if case == "only failed":
        assert "1 runs of the batch have no results" in out


def test_real_notebook_end_to_end(tmp_path):
    """One run through papermill and a kernel: the batch as `make run` uses it."""
    with ThreadPoolExecutor(1) as ex:
        s = batch.run_batch([AYAT], out_dir=tmp_path, executor=ex, whole_line=False,
                            progress=False, methods="cbr,dp", seeds=1, n_steps=30)
    assert set(s.status) == {"ok"} and set(s.method) == {"cbr", "dp"}
    assert s.energy_MJ.gt(0).all()
    meta = json.loads((tmp_path / "runs" / "Ayat-2__Ayat-1.json").read_text())
    assert meta["key"]["source_hash"] == aalrt.workbook.notebooks.source_hash()
    assert meta["key"]["notebook_hash"] == batch.notebook_hash()
    assert not [p for p in (tmp_path / "runs").iterdir() if p.name.startswith(".")]


def test_real_batch_killed_then_rerun(tmp_path):
    """Case 1 for real: kill -9 a --load 0 batch mid-notebook, the next default batch
    re-runs the run instead of reporting the load-0 numbers."""
    cmd = [sys.executable, "-m", "aalrt.workbook.batch", "--run", "Ayat-2->Ayat-1", "--out",
           str(tmp_path), "--workers", "1", "--no-whole-line", "--seeds", "1"]
    with ThreadPoolExecutor(1) as ex:
        before = batch.run_batch([AYAT], out_dir=tmp_path, executor=ex, whole_line=False,
                                 progress=False, seeds=1)
    assert set(before.status) == {"ok"}
    proc = subprocess.Popen(cmd + ["--load", "0", "--force"], start_new_session=True,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    runs = tmp_path / "runs"
    deadline = time.time() + 120
    while time.time() < deadline and not any(p.name.startswith(".") for p in runs.iterdir()):
        time.sleep(0.1)
    assert not (runs / "Ayat-2__Ayat-1.json").exists()  # old metadata gone before it ran
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    assert (tmp_path / batch.LOCK_NAME).exists()  # left by the killed batch: taken over
    with ThreadPoolExecutor(1) as ex:
        after = batch.run_batch([AYAT], out_dir=tmp_path, executor=ex, whole_line=False,
                                progress=False, seeds=1)
    assert how(after) == {"ok"}  # re-run, not "skipped (up to date)"
    assert after.attrs["status"].startswith("1 runs ok, 0 up to date")
    pd.testing.assert_series_equal(after.energy_MJ, before.energy_MJ)


def test_kernel_is_this_environment_s_own(monkeypatch):
    assert batch._kernel() in (batch.KERNEL, "python3")
    monkeypatch.setattr(batch.sys, "executable", "/some/conda/env/bin/python")
    assert batch._kernel() == "python3"  # the aalrt kernel belongs to another environment


def test_notebooks_take_every_batch_parameter():
    """Every parameter of the cache key reaches the run notebook's parameters cell, and the
    whole-line notebook takes the line and vehicle files."""
    for path, names in ((batch.RUN_NOTEBOOK, [*batch.DEFAULTS, "from_station", "to_station",
                                              "output_csv"]),
                        (batch.LINE_NOTEBOOK, ["summary_csv", "output_dir", "line_file",
                                               "vehicle_file"])):
        nb = nbformat.read(path, as_version=4)
        cell = next(c for c in nb.cells if "parameters" in c.metadata.get("tags", []))
        defined = {line.split("=")[0].strip() for line in cell.source.splitlines()
                   if "=" in line and not line.startswith("#")}
        assert set(names) <= defined, set(names) - defined


def test_results_folders_of_other_configurations():
    assert batch.results_id("", "") == ""
    assert batch.results_id("data/lines/example_ttobench.json") == "example_ttobench"
    assert batch.results_id("", "my train.yaml") == "aalrt__my-train"
    assert batch.results_id("x/line.csv", "t.json") == "line__t"


def test_an_input_file_is_hashed_once_per_version(tmp_path, monkeypatch):
    """The cache key of every run hashes the line and vehicle files: once per file version
    (issue 21: the batch hashed them twice per run), again after the file changes."""
    f = tmp_path / "line.csv"
    f.write_text("a")
    calls = []
    real = batch._sha256
    monkeypatch.setattr(batch, "_sha256", lambda p: calls.append(p) or real(p))
    h1 = batch._file_hash(str(f))
    assert batch._file_hash(str(f)) == h1 and len(calls) == 1
    f.write_text("bb")
    assert batch._file_hash(str(f)) != h1 and len(calls) == 2
