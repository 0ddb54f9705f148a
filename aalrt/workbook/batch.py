"""Whole-line batch job: ``04_optimise_run`` for every run, then ``07_whole_line``.

``python -m aalrt.workbook.batch`` (``make run``) executes the parameterised notebook
``notebooks/04_optimise_run.ipynb`` with papermill once per run of the line, both
directions, into ``results/runs/<from>__<to>.ipynb`` (each writes a CSV beside it), merges
the runs into ``results/summary.csv`` and executes ``notebooks/07_whole_line.ipynb`` on it
into ``results/07_whole_line.ipynb``. ``--line FILE [--vehicle FILE]`` runs another line
(a line CSV or a TTOBench JSON track; a vehicle YAML or TTOBench train) into
``results/<line id>/``, so AALRT's results are never overwritten.

Never a wrong number
--------------------
* **Cache key.** A run is skipped as up to date only if its metadata file matches every
  parameter of the run, a hash of the run notebook, :func:`aalrt.workbook.notebooks.source_hash`
  (the package and ``data/``) and hashes of the line and vehicle files, *and* the SHA-256 of
  the CSV and notebook it describes. ``force=True`` re-runs anyway.
* **Atomic results.** A run first removes its old metadata, then writes its notebook and
  CSV under temporary names, moves them into place when the notebook has finished, and
  writes the metadata last. A run killed at any point leaves no metadata, so it is re-run.
* **summary.csv is merged** per run: a subset replaces its own rows and keeps the others.
  Each row carries the run's parameters as columns (:data:`PARAM_COLUMNS`), in a stable
  order (line order, both directions), so mixed configurations are visible.
* **Merge checks.** ``summary.csv`` takes a run's numbers only if the run's metadata is the
  cache key of the parameters asked for and the CSV is the one it describes; otherwise the
  run is reported failed. A result kept because it was up to date reads ``ok`` there like
  one computed now; the ``computed`` column says when each result was computed (the
  printed status line says how many were kept).
* **Lock.** One batch at a time per results folder (``<out>/.batch.lock``); a second one
  stops with :class:`BatchLocked`, naming the process that holds it. A lock left by a dead
  process on this machine is taken over. The lock carries a token that a worker checks
  before every write, and pool workers die with their batch (Linux), so the orphans of a
  killed batch never overwrite the results of the next one. A results folder belongs to
  one line file and one vehicle file (``inputs.json``): another file of the same name is
  refused.
* **No hang.** Every notebook runs through :func:`aalrt.workbook.notebooks.bounded_poll_client`
  (the lost-reply hang of nbclient with ipywidgets under ipykernel 7) with a cell timeout
  (:data:`CELL_TIMEOUT_S`, ``--timeout``): a cell that runs longer is stopped, the run
  reported failed naming the cell, and its kernel shut down.
* **Interrupts.** Ctrl-C cancels the runs not yet started, stops running notebooks before
  their next cell, keeps every complete result as it was (a run that never started keeps
  its files and rows), marks stopped runs ``interrupted`` in ``summary.csv`` and raises
  :class:`KeyboardInterrupt`; the command line exits with status 130. ``runs/.cancel``
  is removed before the batch ends.
* **Exit status.** The command line exits 1 with a one-line summary when any run failed.
* **Duplicates** (the same run under two spellings) run once.

Runs go through any :class:`concurrent.futures.Executor`: a process pool sized to the machine
by default; pass your own to scale out, e.g.
``run_batch(executor=dask.distributed.Client().get_executor())``.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import math
import os
import re
import secrets
import socket
import sys
import time
import traceback
from concurrent.futures import Executor, ProcessPoolExecutor, as_completed
from pathlib import Path

import pandas as pd

from ..analysis.tables import CONFIG_COLUMNS
from ..braking.problem import ACCOUNTINGS
from ..io.line import OPEN_END, Line
from ..io.vehicle import REGEN_MODELS, Vehicle
from .notebooks import KERNEL, NOTEBOOKS, ROOT, source_hash

RUN_NOTEBOOK = NOTEBOOKS / "04_optimise_run.ipynb"
LINE_NOTEBOOK = NOTEBOOKS / "07_whole_line.ipynb"
DEFAULTS = dict(passenger_load_kg=15240.0, accounting="force-balance", regen_model="", seeds=5,
                n_steps=100, methods="cbr,cbr-ramp,dp,iabc", line_file="", vehicle_file="")
#: Parameter columns of summary.csv, in this order, after run/from/to/direction/status.
#: The same list as :data:`aalrt.analysis.tables.CONFIG_COLUMNS`: a trip total needs them all to
#: agree.
PARAM_COLUMNS = CONFIG_COLUMNS
METHODS = ("cbr", "cbr-ramp", "dp", "iabc", "abc")
LOCK_NAME = ".batch.lock"
CANCEL_NAME = ".cancel"  # in the runs folder while an interrupted batch winds down
MAX_N_STEPS = 10_000
#: Longest time one cell of a notebook the batch executes may run [s]; a cell that runs
#: longer is stopped, its run reported failed naming the cell, its kernel shut down.
CELL_TIMEOUT_S = 1800.0
ENGINE = "aalrt"  # papermill engine of the batch (see _papermill_engine)
#: Result columns renamed in summary.csv so that their names carry their units.
UNIT_NAMES = {"max_decel": "max_decel_mps2", "max_jerk": "max_jerk_mps3"}


class BatchLocked(RuntimeError):
    """Another batch is writing into the same results folder."""


class NotebookTimeout(RuntimeError):
    """A cell of a notebook ran longer than the batch's cell timeout."""


class NotebookCancelled(RuntimeError):
    """The batch was interrupted (``runs/.cancel``) while this notebook ran."""


# ------------------------------------------------------------------ executing notebooks
def _papermill_engine() -> str:
    """Register (once per process) and name the papermill engine of the batch: papermill's
    nbclient engine with :func:`aalrt.workbook.notebooks.bounded_poll_client` (no lost-reply hang,
    quiet kernels) that names the cell that timed out and stops at ``runs/.cancel``."""
    import papermill.engines as pe

    if ENGINE in pe.papermill_engines._engines:
        return ENGINE
    from jupyter_core.utils import run_sync
    from nbclient.exceptions import CellTimeoutError
    from papermill.clientwrap import PapermillNotebookClient
    from papermill.utils import merge_kwargs, remove_args

    from .notebooks import bounded_poll_client

    base = bounded_poll_client(PapermillNotebookClient)

    class Client(base):
        cancel_path = None
        cell_timeout = None

        async def async_start_new_kernel(self, **kwargs):
            # the batch's kernel draws each explorer's default figure once instead of a live
            # widget, whose messages nothing reads in a batch
            # (aalrt.workbook.widgets.STATIC_ENV); set in the kernel's own environment, never in
            # this process's
            from .widgets import STATIC_ENV

            kwargs["env"] = {**os.environ, **kwargs.get("env", {}), STATIC_ENV: "1"}
            return await super().async_start_new_kernel(**kwargs)

        # papermill's execute() calls nbclient's sync wrapper, bound to nbclient's coroutine
        start_new_kernel = run_sync(async_start_new_kernel)

        def papermill_execute_cells(self):
            cells = self.nb.cells
            for index, cell in enumerate(cells):
                if self.cancel_path and os.path.exists(self.cancel_path):
                    raise NotebookCancelled(f"interrupted before cell {index + 1} of "
                                            f"{len(cells)} (Ctrl-C)")
                try:
                    self.nb_man.cell_start(cell, index)
                    self.execute_cell(cell, index)
                except CellTimeoutError:
                    self.nb_man.cell_exception(cell, cell_index=index)
                    first = next((ln for ln in cell.source.splitlines()
                                  if ln.strip() and not ln.startswith("#")), "")
                    raise NotebookTimeout(
                        f"cell {index + 1} of {len(cells)} ({first.strip()[:60]!r}) ran "
                        f"longer than the {self.cell_timeout:g} s cell timeout; it was "
                        f"stopped and its kernel shut down") from None
                except Exception as ex:
                    from nbclient.exceptions import CellExecutionError

                    if isinstance(ex, CellExecutionError):
                        self.nb_man.cell_exception(cell, cell_index=index, exception=ex)
                        break
                    raise
                finally:
                    self.nb_man.cell_complete(cell, cell_index=index)

    class Engine(pe.NBClientEngine):
        @classmethod
        def execute_managed_notebook(cls, nb_man, kernel_name, log_output=False,
                                     stdout_file=None, stderr_file=None, start_timeout=60,
                                     execution_timeout=None, cancel_path=None, **kwargs):
            kwargs = remove_args(["input_path", "timeout", "startup_timeout"], **kwargs)
            final = merge_kwargs(kwargs, timeout=execution_timeout,
                                 startup_timeout=start_timeout, kernel_name=kernel_name,
                                 log=pe.logger, log_output=log_output,
                                 stdout_file=stdout_file, stderr_file=stderr_file)
            client = Client(nb_man, **final)
            client.cancel_path, client.cell_timeout = cancel_path, execution_timeout
            return client.execute()

    pe.papermill_engines.register(ENGINE, Engine)
    return ENGINE


def _execute_notebook(src: Path, dst: Path, parameters: dict, kernel: str,
                      timeout_s: float, cancel_path: Path | None = None,
                      progress: bool = False) -> None:
    """papermill ``src`` -> ``dst`` with the batch's engine and a cell timeout [s];
    ``progress`` shows papermill's bar over the cells (the whole-line notebook, which runs
    alone for minutes)."""
    import papermill as pm

    pm.execute_notebook(str(src), str(dst), kernel_name=kernel, parameters=parameters,
                        progress_bar=progress, cwd=str(NOTEBOOKS),
                        engine_name=_papermill_engine(),
                        execution_timeout=timeout_s,
                        cancel_path=str(cancel_path) if cancel_path else None)


# ------------------------------------------------------------------ files and hashes
def _slug(name: str | None) -> str:
    return re.sub(r"[^A-Za-z0-9]+", "-", name or "open-end").strip("-")


def _sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def notebook_hash(path: Path | None = None) -> str:
    """SHA-256 (16 hex digits) of a notebook's cell types and sources (outputs ignored, so
    re-executing it in place does not invalidate results; editing a cell does). The run
    notebook by default."""
    import nbformat

    nb = nbformat.read(path or RUN_NOTEBOOK, as_version=4)
    h = hashlib.sha256()
    for cell in nb.cells:
        h.update(cell.cell_type.encode())
        h.update(b"\0")
        h.update(cell.source.encode())
        h.update(b"\0")
    return h.hexdigest()[:16]


_FILE_HASHES: dict[tuple, str] = {}


def _file_hash(path: str) -> str:
    """First 16 hex digits of the file's SHA-256, computed once per file version (path,
    size and modification time) in each process."""
    if not path:
        return ""
    st = Path(path).stat()
    key = (str(Path(path).resolve()), st.st_size, st.st_mtime_ns)
    if key not in _FILE_HASHES:
        _FILE_HASHES[key] = _sha256(Path(path))[:16]
    return _FILE_HASHES[key]


def _write_atomic(path: Path, text: str) -> None:
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    tmp.write_text(text)
    os.replace(tmp, path)


def _unlink(path: Path) -> None:
    """Remove a file; never raises (a read-only folder must not crash the error handler)."""
    try:
        path.unlink(missing_ok=True)
    except OSError:
        pass


# ------------------------------------------------------------------ line and vehicle
def load_line(path: str | Path | None = None) -> Line:
    """The line of ``path`` (``.csv`` or TTOBench ``.json``), AALRT's for an empty path."""
    if not path:
        return Line.aalrt()
    return Line.from_file(Path(path))


def load_vehicle(path: str | Path | None = None, passenger_load_kg: float | None = None,
                 regen_model: str = "") -> Vehicle:
    """The vehicle of ``path`` (``.yaml`` or TTOBench ``.json``), AALRT's for an empty path;
    ``regen_model`` (non-empty) replaces its regeneration model (:mod:`aalrt.physics.blending`)."""
    overrides = {} if passenger_load_kg is None else {"passenger_load_kg": passenger_load_kg}
    if regen_model:
        overrides["regen_model"] = regen_model
    if not path:
        return Vehicle.aalrt(**overrides)
    return Vehicle.from_file(path, **overrides)


def line_id(line_file: str | Path | None) -> str:
    """Folder name of a line's results: ``""`` for AALRT, else the file's stem, slugged."""
    if not line_file:
        return ""
    return re.sub(r"[^A-Za-z0-9_-]+", "-", Path(line_file).stem).strip("-") or "line"


def results_id(line_file: str | Path | None, vehicle_file: str | Path | None = None) -> str:
    """Results subfolder of a configuration: ``""`` for AALRT's line and vehicle,
    ``<line id>`` for another line, ``<line id or aalrt>__<vehicle id>`` for another vehicle."""
    name = line_id(line_file)
    if vehicle_file:
        name = f"{name or 'aalrt'}__{line_id(vehicle_file)}"
    return name


def line_runs(line: Line | None = None) -> list[dict]:
    """Parameters of every run of the line, both directions (open end included)."""
    line = line or Line.aalrt()
    return [dict(from_station=s.from_station, to_station=s.to_station) for s in line.runs()]


def _run_name(params: dict) -> str:
    return f"{_slug(params['from_station'])}__{_slug(params['to_station'])}"


# ------------------------------------------------------------------ parameters
def _check_params(p: dict, where: str) -> dict:
    """Validate one run's parameters; returns them normalised (types the notebook expects)."""
    import numpy as np

    from .._validation import check_int, show

    p = dict(p)
    load = p["passenger_load_kg"]
    if isinstance(load, (bool, np.bool_)) or not isinstance(load, (int, float, np.number)):
        raise TypeError(f"{where}: passenger_load_kg must be a number [kg], got {show(load)}")
    load = float(load)
    if not math.isfinite(load) or load < 0:
        raise ValueError(f"{where}: passenger_load_kg must be a finite load >= 0 kg, "
                         f"got {show(load)}")
    p["passenger_load_kg"] = load
    if p["accounting"] not in ACCOUNTINGS:
        raise ValueError(f"{where}: accounting must be one of {list(ACCOUNTINGS)}, "
                         f"got {p['accounting']!r}")
    if p["regen_model"] not in ("", *REGEN_MODELS):
        raise ValueError(f"{where}: regen_model must be '' (the vehicle's own) or one of "
                         f"{list(REGEN_MODELS)}, got {p['regen_model']!r}")
    if p["accounting"] == "thesis" and p["regen_model"] not in ("thesis", "constant"):
        asked = f"{p['regen_model']!r}" if p["regen_model"] else "the vehicle's own model"
        raise ValueError(f"{where}: accounting 'thesis' is the thesis's ledger and needs "
                         f"regen model 'thesis' (or 'constant'), not {asked}; "
                         f"pass --regen-model thesis")
    p["seeds"] = check_int(f"{where}: seeds (IABC seeds per run)", p["seeds"], minimum=1)
    p["n_steps"] = check_int(f"{where}: n_steps", p["n_steps"], minimum=1)
    if p["n_steps"] > MAX_N_STEPS:
        raise ValueError(f"{where}: n_steps must be at most {MAX_N_STEPS}, got {p['n_steps']}")
    methods = p["methods"]
    if isinstance(methods, (list, tuple)):
        methods = ",".join(methods)
    if not isinstance(methods, str):
        raise TypeError(f"{where}: methods must be a comma-separated string such as "
                        f"'cbr,dp,iabc', got {methods!r}")
    names = [m.strip() for m in methods.split(",") if m.strip()]
    bad = [m for m in names if m not in METHODS]
    if not names:
        raise ValueError(f"{where}: methods names no method; give a comma-separated list of "
                         f"{list(METHODS)}, e.g. 'cbr,dp,iabc'")
    if bad:
        raise ValueError(f"{where}: methods must be a comma-separated list of "
                         f"{list(METHODS)}, got {methods!r}")
    p["methods"] = ",".join(names)
    for key in ("line_file", "vehicle_file"):
        value = p[key] or ""
        if value and not Path(value).is_file():
            raise ValueError(f"{where}: {key} {value!r} is not a file")
        p[key] = str(Path(value).resolve()) if value else ""
    return p


def _jobs(runs, params: dict) -> list[dict]:
    """One validated parameter dict per distinct run (canonical station names)."""
    return _plan(runs, params)[2]


def _plan(runs, params: dict) -> tuple[dict, Line, list[dict]]:
    """The batch's validated parameters, its line (read once) and its jobs (:func:`_jobs`)."""
    if runs is not None and not isinstance(runs, (list, tuple)):
        raise TypeError(f"runs must be a list of dicts with from_station and to_station, "
                        f"got {type(runs).__name__}")
    if runs is not None and len(runs) == 0:
        raise ValueError("runs is empty: pass runs=None for every run of the line, or at "
                         "least one dict(from_station=..., to_station=...)")
    base = _check_params(dict(DEFAULTS, **params), "run_batch")
    line = load_line(base["line_file"])
    capacity = {}

    def check_load(job, where):
        if job["vehicle_file"] not in capacity:
            capacity[job["vehicle_file"]] = load_vehicle(job["vehicle_file"]) \
                .overload_passenger_load_kg
        cap = capacity[job["vehicle_file"]]
        if job["passenger_load_kg"] > cap:
            raise ValueError(f"{where}: passenger_load_kg={job['passenger_load_kg']:g} kg "
                             f"exceeds the vehicle's overload capacity {cap:g} kg")

    check_load(base, "run_batch")
    jobs, seen = [], {}
    for i, r in enumerate(runs if runs is not None else line_runs(line)):
        if not isinstance(r, dict) or "from_station" not in r or "to_station" not in r:
            raise TypeError(f"runs[{i}] must be a dict with from_station and to_station, "
                            f"got {r!r}")
        unknown = set(r) - set(DEFAULTS) - {"from_station", "to_station"}
        if unknown:
            raise TypeError(f"runs[{i}]: unknown parameter(s) {sorted(unknown)}; allowed: "
                            f"from_station, to_station, {', '.join(DEFAULTS)}")
        job = _check_params(dict(base, **r), f"runs[{i}]")
        check_load(job, f"runs[{i}]")
        run_line = line if job["line_file"] == base["line_file"] else load_line(job["line_file"])
        seg = run_line.segment(r["from_station"], r["to_station"])  # validates the names
        job.update(from_station=seg.from_station, to_station=seg.to_station)
        key = (job["line_file"], seg.from_station, seg.to_station)
        if key in seen:
            if seen[key] != job:
                raise ValueError(f"runs[{i}]: the run {seg.label} is given twice with "
                                 f"different parameters")
            continue  # the same run under another spelling: run it once
        seen[key] = job
        jobs.append(job)
    return base, line, jobs


# ------------------------------------------------------------------ one run
def _cache_key(params: dict, stamp: str, nb_hash: str) -> dict:
    return dict(params, source_hash=stamp, notebook_hash=nb_hash,
                line_file_hash=_file_hash(params["line_file"]),
                vehicle_file_hash=_file_hash(params["vehicle_file"]))


def is_up_to_date(params: dict, run_dir: str | Path, stamp: str | None = None,
                  nb_hash: str | None = None, key: dict | None = None) -> bool:
    """Whether the run's results in ``run_dir`` were computed with exactly these inputs
    (``key``: the run's cache key when the caller has it, :func:`_cache_key`)."""
    run_dir = Path(run_dir)
    name = _run_name(params)
    nb_out, csv_out, meta = (run_dir / f"{name}.ipynb", run_dir / f"{name}.csv",
                             run_dir / f"{name}.json")
    if not (meta.is_file() and csv_out.is_file() and nb_out.is_file()):
        return False
    try:
        saved = json.loads(meta.read_text())
    except (OSError, ValueError):
        return False
    if key is None:
        key = _cache_key(params, stamp or source_hash(), nb_hash or notebook_hash())
    return (saved.get("key") == key and saved.get("csv_sha256") == _sha256(csv_out)
            and saved.get("notebook_sha256") == _sha256(nb_out))


def _error_line(err: BaseException) -> str:
    import papermill as pm

    if isinstance(err, (NotebookTimeout, NotebookCancelled)):
        return str(err)
    if isinstance(err, pm.PapermillExecutionError):
        msg = f"{err.ename}: {err.evalue}".strip()
        return msg.splitlines()[0] if msg else type(err).__name__
    return traceback.format_exception_only(type(err), err)[-1].strip()


def _execute_one(params: dict, out_dir: str, stamp: str, nb_hash: str, force: bool,
                 kernel: str = KERNEL, timeout_s: float = CELL_TIMEOUT_S,
                 lock: tuple[str, str] | None = None) -> dict:
    """Run the notebook for one run; never raises (errors come back in the record).

    ``lock`` is ``(lock file, token)`` of the batch that queued the run: every write of
    results first checks that this batch still holds the lock, so a worker that outlived
    its batch (killed with ``kill -9``) never overwrites the results of the next one.
    """
    out_dir = Path(out_dir)
    name = _run_name(params)
    nb_out, csv_out, meta = (out_dir / f"{name}.ipynb", out_dir / f"{name}.csv",
                             out_dir / f"{name}.json")
    key = _cache_key(params, stamp, nb_hash)
    record = dict(params, from_station=params["from_station"] or OPEN_END,
                  to_station=params["to_station"] or OPEN_END, notebook=str(nb_out),
                  csv=str(csv_out), source_hash=stamp, notebook_hash=nb_hash, key=key,
                  started=False, computed="")

    def still_ours():
        if lock is not None and not _holds_lock(*lock):
            raise _LockLost("the batch that started this run no longer holds the lock of "
                            f"{out_dir.parent} (it was killed or interrupted): results "
                            "discarded")

    if (out_dir / CANCEL_NAME).exists():  # Ctrl-C reached the batch after this was queued
        return dict(record, status="interrupted", error="cancelled before it started (Ctrl-C)",
                    seconds=0.0)
    if not force and is_up_to_date(params, out_dir, stamp, nb_hash, key=key):
        return dict(record, status="skipped (up to date)", error="", seconds=0.0,
                    computed=_computed(meta))
    t = time.perf_counter()
    tag = f"{os.getpid()}-{time.monotonic_ns()}"
    nb_tmp = out_dir / f".{name}.partial-{tag}.ipynb"
    csv_tmp = out_dir / f".{name}.partial-{tag}.csv"
    status, error, lost = "failed", "", False
    record["started"] = True
    try:
        still_ours()
        meta.unlink(missing_ok=True)  # from here on the old results are not up to date
        _execute_notebook(RUN_NOTEBOOK, nb_tmp, dict(params, output_csv=str(csv_tmp)), kernel,
                          timeout_s, out_dir / CANCEL_NAME)
        if not csv_tmp.is_file():
            raise RuntimeError(f"the run notebook wrote no CSV ({csv_tmp.name})")
        still_ours()
        os.replace(csv_tmp, csv_out)
        os.replace(nb_tmp, nb_out)
        still_ours()
        computed = time.strftime("%Y-%m-%d %H:%M:%S")
        _write_atomic(meta, json.dumps(dict(key=key, csv_sha256=_sha256(csv_out),
                                            notebook_sha256=_sha256(nb_out),
                                            computed=computed), indent=1))
        record["computed"] = computed
        status = "ok"
    except (KeyboardInterrupt, NotebookCancelled) as err:
        status = "interrupted"
        error = str(err) if isinstance(err, NotebookCancelled) else "interrupted (Ctrl-C)"
        try:  # the other workers must not start queued runs
            (out_dir / CANCEL_NAME).touch()
        except OSError:
            pass
    except _LockLost as err:
        error, lost = str(err), True
    except Exception as err:  # report and let the other runs finish
        try:
            error = _error_line(err)
            if (out_dir / CANCEL_NAME).exists() and "KeyboardInterrupt" in error:
                status, error = "interrupted", "interrupted (Ctrl-C)"
        except Exception:  # the handler itself must not fail
            error = type(err).__name__
    finally:
        if status != "ok":
            _unlink(csv_tmp)
            if lost:  # the files belong to another batch now: touch nothing
                _unlink(nb_tmp)
            else:
                _unlink(meta)
                try:  # keep the notebook the failed run left, for its traceback
                    if nb_tmp.exists():
                        os.replace(nb_tmp, nb_out)
                except OSError as err:
                    error += (f" (its notebook could not be saved as {nb_out.name}: "
                              f"{err.strerror})")
                    record["notebook"] = str(nb_tmp) if nb_tmp.exists() else ""
    return dict(record, status=status, error=error, seconds=time.perf_counter() - t)


def _computed(meta: Path) -> str:
    """When the result described by ``meta`` was computed (``""`` if unknown)."""
    try:
        return str(json.loads(meta.read_text()).get("computed", ""))
    except (OSError, ValueError, AttributeError):
        return ""


class _LockLost(RuntimeError):
    pass


def _init_worker() -> None:
    """Pool worker set-up: Ctrl-C is the batch's to handle (no tracebacks from workers),
    and on Linux a worker dies with the batch that started it."""
    import signal
    import threading

    if threading.current_thread() is not threading.main_thread():
        return  # a thread pool (tests): nothing to set up
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if sys.platform.startswith("linux"):
        try:
            import ctypes

            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG: killed when the parent dies
            if os.getppid() == 1:  # the parent died before prctl
                os._exit(1)
        except (OSError, AttributeError):
            pass


# ------------------------------------------------------------------ lock
def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


class _Lock:
    """``<out>/.batch.lock``, created exclusively; stale locks of dead local processes are
    taken over."""

    def __init__(self, out_dir: Path):
        self.path = out_dir / LOCK_NAME
        self.held = False
        self.token = secrets.token_hex(16)

    def __enter__(self):
        info = dict(pid=os.getpid(), host=socket.gethostname(),
                    started=time.strftime("%Y-%m-%d %H:%M:%S"), token=self.token)
        for _ in range(2):
            try:
                fd = os.open(self.path, os.O_CREAT | os.O_EXCL | os.O_WRONLY)
            except FileExistsError:
                try:
                    other = json.loads(self.path.read_text())
                except (OSError, ValueError):
                    other = {}
                if (other.get("host") == info["host"] and isinstance(other.get("pid"), int)
                        and not _pid_alive(other["pid"])):
                    _unlink(self.path)  # left by a batch that died
                    continue
                raise BatchLocked(
                    f"another batch (pid {other.get('pid', '?')} on {other.get('host', '?')}, "
                    f"started {other.get('started', '?')}) is writing into {self.path.parent}; "
                    f"wait for it to finish or use another --out folder (if no batch is "
                    f"running, delete {self.path})") from None
            with os.fdopen(fd, "w") as f:
                json.dump(info, f)
            self.held = True
            return self
        raise BatchLocked(f"could not take the lock {self.path}")

    def __exit__(self, *exc):
        if self.held:
            if _holds_lock(self.path, self.token):  # never remove another batch's lock
                _unlink(self.path)
            self.held = False


def _holds_lock(path: str | Path, token: str) -> bool:
    """Whether the lock file ``path`` is (still) the one written with ``token``."""
    try:
        return json.loads(Path(path).read_text()).get("token") == token
    except (OSError, ValueError, AttributeError):
        return False


# ------------------------------------------------------------------ summary
def _kernel() -> str:
    """The ``aalrt`` kernel when it runs this very interpreter, otherwise this environment's
    own kernel (``python3`` of ipykernel), e.g. in a conda environment made from
    environment.yml: the runs then use the packages of the environment the batch runs in."""
    try:
        from jupyter_client.kernelspec import KernelSpecManager

        manager = KernelSpecManager()
        specs = manager.find_kernel_specs()
        if KERNEL in specs:
            argv0 = manager.get_kernel_spec(KERNEL).argv[0]
            if os.path.abspath(argv0) == os.path.abspath(sys.executable):
                return KERNEL
        return "python3" if "python3" in specs else KERNEL
    except Exception:  # no jupyter_client: let papermill report it
        return KERNEL


def _records_frame(records: list[dict], line: Line | None = None) -> pd.DataFrame:
    """The rows of ``records``: each run's CSV (all methods), or one row for a run that did
    not finish, every row with its parameters and status."""
    frames = []
    directions = {(s.from_station or OPEN_END, s.to_station or OPEN_END): s.direction
                  for s in line.runs()} if line is not None else {}
    for rec in records:
        params = {k: rec.get(k, "") for k in PARAM_COLUMNS}
        # a result kept because it was up to date is as good as one computed now: its row
        # says "ok" and ``computed`` says when (the batch's status line counts the skips)
        status = "ok" if rec["status"] == "skipped (up to date)" else rec["status"]
        meta = dict(status=status, error=rec.get("error", ""),
                    computed=rec.get("computed", ""), notebook=rec.get("notebook", ""))
        if rec["status"] in ("ok", "skipped (up to date)") and Path(rec["csv"]).is_file():
            df = pd.read_csv(rec["csv"]).rename(columns=UNIT_NAMES)
            for k, v in {**params, **meta}.items():
                if k == "regen_model" and k in df:  # keep the model the run used, not ""
                    continue
                df[k] = v
        else:
            df = pd.DataFrame([dict(run=f"{rec['from_station']} -> {rec['to_station']}",
                                    from_station=rec["from_station"],
                                    to_station=rec["to_station"],
                                    direction=directions.get((rec["from_station"],
                                                              rec["to_station"]), ""),
                                    **params, **meta)])
        frames.append(df)
    return pd.concat(frames, ignore_index=True) if frames else pd.DataFrame()


def _ordered(summary: pd.DataFrame, line: Line) -> pd.DataFrame:
    """Rows in line order (forward runs, then reverse, as :meth:`Line.runs`), columns in a
    stable order: identity, status, parameters, results, notebook."""
    if summary.empty:
        return summary
    order = {(s.from_station or OPEN_END, s.to_station or OPEN_END): i
             for i, s in enumerate(line.runs())}
    pos = [order.get((a, b), len(order)) for a, b in zip(summary.from_station,
                                                         summary.to_station, strict=True)]
    summary = (summary.assign(_pos=pos).sort_values("_pos", kind="stable")
               .drop(columns="_pos").reset_index(drop=True))
    from ..analysis.tables import RESULT_COLUMNS

    first = ["run", "from_station", "to_station", "direction", "status", "computed", "error",
             *PARAM_COLUMNS]
    rest = [UNIT_NAMES.get(c, c) for c in RESULT_COLUMNS if c not in first]
    cols = [c for c in first + rest if c in summary.columns]
    extra = sorted(c for c in summary.columns if c not in cols and c != "notebook")
    return summary.reindex(columns=cols + extra + ["notebook"])


def merge_summary(path: str | Path, records: list[dict], line: Line) -> pd.DataFrame:
    """Merge ``records`` into the summary at ``path``: their rows replace the rows of the
    same runs, the other rows are kept; written atomically in a stable order."""
    path = Path(path)
    new = _records_frame(records, line)
    old = pd.DataFrame()
    if path.is_file():
        try:
            old = pd.read_csv(path, keep_default_na=False, na_values=[""]) \
                .rename(columns=UNIT_NAMES)
        except (pd.errors.EmptyDataError, pd.errors.ParserError):
            old = pd.DataFrame()
    if not old.empty and {"from_station", "to_station"} <= set(old.columns) and not new.empty:
        done = set(zip(new.from_station, new.to_station, strict=True))
        keep = [(a, b) not in done for a, b in zip(old.from_station, old.to_station,
                                                   strict=True)]
        old = old[keep]
    merged = pd.concat([f for f in (old, new) if not f.empty], ignore_index=True) \
        if not (old.empty and new.empty) else new
    merged = _ordered(merged, line)
    _write_atomic(path, merged.to_csv(index=False))
    return merged


def collect(records: list[dict]) -> pd.DataFrame:
    """Join the per-run CSVs of ``records`` into one table (no merging with a file)."""
    return _records_frame(records)


def _status_line(records: list[dict], whole_line: str = "") -> str:
    n = {s: sum(r["status"] == s for r in records)
         for s in ("ok", "skipped (up to date)", "failed", "interrupted")}
    text = (f"{n['ok']} runs ok, {n['skipped (up to date)']} up to date, {n['failed']} failed, "
            f"{n['interrupted']} interrupted")
    return text + (f"; whole line: {whole_line}" if whole_line else "")


# ------------------------------------------------------------------ the batch
def run_batch(runs: list[dict] | None = None, out_dir: str | Path | None = None,
              executor: Executor | None = None, force: bool = False, whole_line: bool = True,
              progress: bool = True, cell_timeout_s: float = CELL_TIMEOUT_S,
              **params) -> pd.DataFrame:
    """Execute the run notebook for each run and merge ``summary.csv``.

    Parameters
    ----------
    runs : list of dict, optional
        Each with ``from_station`` and ``to_station`` (``None`` for the open end) and any
        parameter of :data:`DEFAULTS` to override; every run of the line by default. Runs
        naming the same stations (any accepted spelling) run once.
    out_dir : path, optional
        Results folder: ``results/`` for AALRT, ``results/<line id>/`` with a ``line_file``,
        ``results/<line id or aalrt>__<vehicle id>/`` with a ``vehicle_file``
        (:func:`results_id`). Runs go to ``out_dir/runs``.
    executor : concurrent.futures.Executor, optional
        Where runs execute; a process pool with one worker per core by default.
    force : bool
        Re-run runs whose outputs are up to date.
    whole_line : bool
        Execute ``07_whole_line`` on the summary afterwards.
    cell_timeout_s : float
        Longest time one cell of a notebook may run [s]: a cell that runs longer is
        stopped, the run (or the whole-line notebook) reported failed naming the cell, and
        its kernel shut down. :data:`CELL_TIMEOUT_S` by default.
    **params
        Defaults for every run, the keys of :data:`DEFAULTS` only (``passenger_load_kg``,
        ``accounting``, ``seeds``, ``n_steps``, ``methods``, ``line_file``,
        ``vehicle_file``); any other keyword is a TypeError.

    Returns
    -------
    pandas.DataFrame
        The merged summary: one row per run and method, one row per run that failed or was
        interrupted; ``df.attrs["records"]`` holds this batch's run records and
        ``df.attrs["status"]`` its one-line summary.

    Raises
    ------
    BatchLocked
        When another batch writes into ``out_dir``.
    KeyboardInterrupt
        After Ctrl-C, once pending runs are cancelled and ``summary.csv`` is written.
    """
    unknown = set(params) - set(DEFAULTS)
    if unknown:
        raise TypeError(f"run_batch got unknown parameter(s) {sorted(unknown)}; allowed: "
                        f"{', '.join(DEFAULTS)} (and runs, out_dir, executor, force, "
                        f"whole_line, progress, cell_timeout_s)")
    if executor is not None and not isinstance(executor, Executor):
        raise TypeError(f"executor must be a concurrent.futures.Executor, got "
                        f"{type(executor).__name__}")
    base, line, jobs = _plan(runs, params)
    if out_dir is None:
        out_dir = ROOT / "results" / results_id(base["line_file"], base["vehicle_file"])
    out_dir = Path(out_dir)
    if out_dir.exists() and not out_dir.is_dir():
        raise NotADirectoryError(f"out_dir {str(out_dir)!r} is a file, not a folder")
    run_dir = out_dir / "runs"
    run_dir.mkdir(parents=True, exist_ok=True)
    stamp, nb_hash, kernel = source_hash(), notebook_hash(), _kernel()
    records: list[dict] = []
    timeout_s = _check_timeout(cell_timeout_s)
    lock = _Lock(out_dir)
    with lock:
        _claim(out_dir, base)
        cancel = run_dir / CANCEL_NAME
        _unlink(cancel)
        try:
            records, interrupted = _run_jobs(jobs, run_dir, executor, force, progress,
                                             stamp, nb_hash, kernel, timeout_s,
                                             (str(lock.path), lock.token))
            records = [_verified(r) for r in records]
            summary_path = out_dir / "summary.csv"
            summary = merge_summary(summary_path, records, line)
        finally:
            _unlink(cancel)  # never outlives the batch
        status = _status_line(records)
        if interrupted:
            print(f"INTERRUPTED: {status}; wrote {summary_path}", file=sys.stderr)
            raise KeyboardInterrupt
        whole = ""
        if whole_line:
            if progress:
                print(f"whole line: executing {LINE_NOTEBOOK.name} on {summary_path} ...",
                      flush=True)
            whole = _execute_line_notebook(out_dir, summary_path, base, kernel, timeout_s,
                                           progress=progress)
        status = _status_line(records, whole)
        print(f"{status}; wrote {summary_path}")
    summary.attrs["records"] = records
    summary.attrs["status"] = status
    return summary


CLAIM_NAME = "inputs.json"  # the line and vehicle files whose results a folder holds


def _claim(out_dir: Path, base: dict) -> None:
    """A results folder holds the results of one line file and one vehicle file: two files
    of the same name in different folders (``a/line.csv``, ``b/line.csv``) would share
    ``results/line/`` and overwrite each other's runs, so the second is refused."""
    path = out_dir / CLAIM_NAME
    mine = dict(line_file=base["line_file"], vehicle_file=base["vehicle_file"])
    try:
        other = json.loads(path.read_text())
    except (OSError, ValueError):
        other = None
    if isinstance(other, dict) and {k: other.get(k, "") for k in mine} != mine:
        def name(d):
            return (f"line {d.get('line_file') or 'AALRT'}, vehicle "
                    f"{d.get('vehicle_file') or 'AALRT'}")
        raise ValueError(f"{out_dir} holds the results of {name(other)}, not of {name(mine)} "
                         f"(files of the same name in different folders?); pass --out "
                         f"another folder, or delete {path} if those results may go")
    if other != mine:
        _write_atomic(path, json.dumps(mine, indent=1))


def _check_timeout(value) -> float:
    import numpy as np

    from .._validation import show

    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.number)) \
            or not math.isfinite(value) or value <= 0:
        raise ValueError(f"cell_timeout_s must be a positive number of seconds, got "
                         f"{show(value)}")
    return float(value)


def _run_jobs(jobs, run_dir, executor, force, progress, stamp, nb_hash, kernel, timeout_s,
              lock) -> tuple[list[dict], bool]:
    """Execute ``jobs``; returns their records and whether Ctrl-C interrupted the batch.

    On Ctrl-C: queued runs are cancelled, running ones stop before their next cell
    (``runs/.cancel``) and are waited for up to a minute; a run that never started gets no
    record (its files and summary rows stay exactly as they were) unless it had no rows.
    """
    from tqdm.auto import tqdm

    own = executor is None
    if own:
        executor = ProcessPoolExecutor(max_workers=min(os.cpu_count() or 1, len(jobs)),
                                       initializer=_init_worker)
    futures, records, interrupted = {}, [], False
    try:
        for j in jobs:
            futures[executor.submit(_execute_one, j, str(run_dir), stamp, nb_hash, force,
                                    kernel, timeout_s, lock)] = j
        bar = tqdm(total=len(futures), desc="runs", disable=not progress)
        for fut in as_completed(futures):
            rec = fut.result()
            records.append(rec)
            bar.update()
            if rec["status"] == "failed":
                tqdm.write(f"FAILED {rec['from_station']} -> {rec['to_station']}: "
                           f"{rec['error']} (notebook: {rec['notebook']})")
            elif rec["status"] == "interrupted":
                raise KeyboardInterrupt
        bar.close()
    except KeyboardInterrupt:
        interrupted = True
        try:  # runs already handed to a worker see this and stop
            (run_dir / CANCEL_NAME).touch()
        except OSError:
            pass
        for fut in futures:
            fut.cancel()
        done = {id(r) for r in records}
        import concurrent.futures as cf

        try:  # let the running notebooks stop at their next cell and clean up
            cf.wait([f for f in futures if not f.cancelled()], timeout=60)
        except KeyboardInterrupt:  # a second Ctrl-C: stop waiting
            pass
        finished = {(r["from_station"], r["to_station"]) for r in records}
        for fut, j in futures.items():
            key = (j["from_station"] or OPEN_END, j["to_station"] or OPEN_END)
            if key in finished:
                continue
            rec = None
            if fut.done() and not fut.cancelled():
                try:
                    rec = fut.result()
                except BaseException:  # noqa: B036 - an interrupted worker
                    rec = None
            if rec is not None and id(rec) not in done and rec.get("started", True):
                records.append(rec)
                continue
            if rec is None and (fut.running() or (fut.done() and not fut.cancelled())):
                rec = _interrupted_record(j, run_dir, stamp, nb_hash,
                                          "interrupted before it finished (Ctrl-C)")
                records.append(rec)
                continue
            # never started: leave its files and rows as they are, unless it has no rows
            if not _has_rows(run_dir.parent / "summary.csv", key):
                records.append(_interrupted_record(j, run_dir, stamp, nb_hash,
                                                   "cancelled before it started (Ctrl-C)"))
    finally:
        if own:
            executor.shutdown(wait=not interrupted, cancel_futures=True)
    return records, interrupted


def _interrupted_record(job, run_dir, stamp, nb_hash, why) -> dict:
    name = _run_name(job)
    return dict(job, from_station=job["from_station"] or OPEN_END,
                to_station=job["to_station"] or OPEN_END, status="interrupted", error=why,
                notebook=str(run_dir / f"{name}.ipynb"), csv=str(run_dir / f"{name}.csv"),
                source_hash=stamp, notebook_hash=nb_hash, seconds=0.0, started=False,
                computed="")


def _has_rows(summary_path: Path, key: tuple[str, str]) -> bool:
    try:
        old = pd.read_csv(summary_path, usecols=["from_station", "to_station"],
                          keep_default_na=False)
    except (OSError, ValueError, pd.errors.EmptyDataError, pd.errors.ParserError):
        return False
    return bool(((old.from_station == key[0]) & (old.to_station == key[1])).any())


def _verified(rec: dict) -> dict:
    """``rec``, or a failed record when the results on disk are not those of its parameters
    (metadata key or CSV hash differ: another batch wrote them): summary.csv only takes a
    result whose metadata matches the parameters it was asked for."""
    if rec["status"] not in ("ok", "skipped (up to date)") or "key" not in rec:
        return rec
    csv, meta = Path(rec["csv"]), Path(rec["csv"]).with_suffix(".json")
    try:
        saved = json.loads(meta.read_text())
        good = saved.get("key") == rec["key"] and saved.get("csv_sha256") == _sha256(csv)
    except (OSError, ValueError, AttributeError):
        good = False
    if good:
        return rec
    return dict(rec, status="failed",
                error=f"the results in {csv.name} are not those of the parameters asked for "
                      f"(another batch wrote them); run again")


def _execute_line_notebook(out_dir: Path, summary_path: Path, base: dict, kernel: str,
                           timeout_s: float = CELL_TIMEOUT_S, progress: bool = False) -> str:
    """Execute ``07_whole_line`` on the summary into ``out_dir``; returns "ok" or the error."""
    final = out_dir / "07_whole_line.ipynb"
    tmp = out_dir / f".07_whole_line.partial-{os.getpid()}.ipynb"
    try:
        _execute_notebook(LINE_NOTEBOOK, tmp, dict(summary_csv=str(summary_path),
                                                   output_dir=str(out_dir),
                                                   line_file=base["line_file"],
                                                   vehicle_file=base["vehicle_file"]),
                          kernel, timeout_s, progress=progress)
        os.replace(tmp, final)
        return "ok"
    except Exception as err:
        try:
            if tmp.exists():
                os.replace(tmp, final)
        except OSError:
            pass
        return f"failed ({_error_line(err)}; notebook: {final})"


def exit_code(summary: pd.DataFrame) -> int:
    """0 when every run of the batch (and the whole-line notebook) succeeded, else 1."""
    records = summary.attrs.get("records", [])
    bad = any(r["status"] in ("failed", "interrupted") for r in records)
    return 1 if bad or "whole line: failed" in summary.attrs.get("status", "") else 0


# ------------------------------------------------------------------ command line
def _parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="python -m aalrt.workbook.batch",
                                 description=__doc__.split("\n")[0])
    ap.add_argument("--run", action="append", nargs="+", metavar="FROM:TO",
                    help="a run to execute (repeatable): 'FROM:TO', or FROM TO as two words, "
                         "or 'FROM->TO' in quotes (unquoted, the shell takes '>' for a "
                         "redirection); an empty side is the open end; every run of the "
                         "line by default")
    ap.add_argument("--line", default=None, metavar="FILE",
                    help="line file (.csv or TTOBench .json); AALRT by default")
    ap.add_argument("--vehicle", default=None, metavar="FILE",
                    help="vehicle file (.yaml or TTOBench .json); AALRT's by default")
    ap.add_argument("--force", action="store_true", help="re-run up-to-date runs")
    ap.add_argument("--workers", type=int, default=None, help="process pool size (>= 1)")
    ap.add_argument("--out", default=None,
                    help="results folder (results/; results/<line id>/ with --line, "
                         "results/<line id or aalrt>__<vehicle id>/ with --vehicle)")
    ap.add_argument("--accounting", default=DEFAULTS["accounting"], choices=list(ACCOUNTINGS))
    ap.add_argument("--regen-model", default=DEFAULTS["regen_model"],
                    choices=["", *REGEN_MODELS],
                    help="regeneration model (aalrt.physics.blending); the vehicle's own by "
                         "default (physical blending for the AALRT vehicle)")
    ap.add_argument("--load", type=float, default=DEFAULTS["passenger_load_kg"],
                    help="passenger load [kg]")
    ap.add_argument("--seeds", type=int, default=DEFAULTS["seeds"],
                    help="IABC seeds per run (>= 1)")
    ap.add_argument("--no-whole-line", action="store_true",
                    help="skip the whole-line notebook 07")
    ap.add_argument("--timeout", type=float, default=CELL_TIMEOUT_S, metavar="SECONDS",
                    help=f"longest time one notebook cell may run (default "
                         f"{CELL_TIMEOUT_S:g} s); a cell that runs longer is stopped and "
                         f"its run reported failed")
    return ap


def _run_spec(words: list[str]) -> tuple[str, str] | None:
    """``FROM:TO``, ``FROM->TO`` or ``FROM TO`` -> (from, to); None if not one of these."""
    if len(words) == 2:
        return words[0], words[1]
    if len(words) != 1:
        return None
    spec = words[0]
    for sep in ("->", ":"):
        a, found, b = spec.partition(sep)
        if found:
            return a, b
    return None


def main(argv=None) -> int:
    """Command line; returns the exit status (0 ok, 1 a run failed, 2 usage, 130 Ctrl-C)."""
    ap = _parser()
    args = ap.parse_args(argv)
    if args.workers is not None and args.workers <= 0:
        ap.error(f"--workers must be >= 1, got {args.workers}")
    if args.seeds <= 0:
        ap.error(f"--seeds must be >= 1 (IABC seeds per run), got {args.seeds}")
    if not (math.isfinite(args.timeout) and args.timeout > 0):
        ap.error(f"--timeout must be a positive number of seconds, got {args.timeout:g}")
    if not (math.isfinite(args.load) and args.load >= 0):
        ap.error(f"--load must be a finite passenger load >= 0 kg, got {args.load:g}")
    for opt, value in (("--line", args.line), ("--vehicle", args.vehicle), ("--out", args.out)):
        if value is not None and not value.strip():  # e.g. --line "$LINE" with LINE unset
            ap.error(f"{opt} was given an empty name; name a file (or leave {opt} out for "
                     f"the default)")
    for opt, value in (("--line", args.line), ("--vehicle", args.vehicle)):
        if value and not Path(value).is_file():
            ap.error(f"{opt} {value!r} is not a file")
    if args.out and Path(args.out).exists() and not Path(args.out).is_dir():
        ap.error(f"--out {args.out!r} is a file, not a folder")
    try:
        line = load_line(args.line)
        vehicle = load_vehicle(args.vehicle)
    except (ValueError, TypeError, OSError) as err:
        ap.error(str(err))
    if args.load > vehicle.overload_passenger_load_kg:
        ap.error(f"--load {args.load:g} kg exceeds the vehicle's overload capacity "
                 f"{vehicle.overload_passenger_load_kg:g} kg")
    runs = None
    if args.run:
        runs = []
        for words in args.run:
            spec = " ".join(words)
            parsed = _run_spec(words)
            if parsed is None:
                ap.error(f"--run {spec}: write it as FROM:TO or as two words FROM TO, e.g. "
                         f"--run Ayat-2:Ayat-1 (an empty side is the open end)")
            a, b = parsed
            if not (a.strip() or b.strip()):
                ap.error(f"--run {spec}: names no station; write FROM:TO (one side may be "
                         f"empty: the open end)")
            try:
                seg = line.segment(a.strip() or None, b.strip() or None)
            except ValueError as err:
                ap.error(f"--run {spec!r}: {err}")
            runs.append(dict(from_station=seg.from_station, to_station=seg.to_station))
    executor = ProcessPoolExecutor(max_workers=args.workers, initializer=_init_worker) \
        if args.workers else None
    t = time.perf_counter()
    try:
        summary = run_batch(runs, out_dir=args.out, executor=executor, force=args.force,
                            whole_line=not args.no_whole_line, accounting=args.accounting,
                            regen_model=args.regen_model,
                            passenger_load_kg=args.load, seeds=args.seeds,
                            line_file=args.line or "", vehicle_file=args.vehicle or "",
                            cell_timeout_s=args.timeout)
    except KeyboardInterrupt:
        return 130
    except (BatchLocked, ValueError, TypeError, OSError) as err:
        print(f"{ap.prog}: error: {str(err).removeprefix('run_batch: ')}", file=sys.stderr)
        return 2
    finally:
        if executor is not None:
            executor.shutdown(wait=False, cancel_futures=True)
    code = exit_code(summary)
    print(f"batch finished in {time.perf_counter() - t:.0f} s" +
          ("" if code == 0 else f" WITH ERRORS: {summary.attrs['status']}"))
    return code


if __name__ == "__main__":
    sys.exit(main())
