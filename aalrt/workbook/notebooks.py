"""Execute the notebook series in place, stamped with the code they were run against.

``python -m aalrt.workbook.notebooks`` (``make notebooks``) re-executes ``notebooks/NN_*.ipynb``
with the ``aalrt`` kernel and records :func:`source_hash` in each notebook's metadata;
``tests/workbook/test_notebooks.py`` fails when the package or its data changed since.
"""

from __future__ import annotations

import functools
import hashlib
import os
import sys
from pathlib import Path

from ..io.vehicle import data_dir

ROOT = Path(__file__).resolve().parents[2]
NOTEBOOKS = ROOT / "notebooks"
KERNEL = "aalrt"


def source_hash() -> str:
    """SHA-256 (16 hex digits) over the package's Python files, subpackages included, and the
    data files: their paths relative to the package or ``data/`` and their contents.

    Caches and editor files (``__pycache__``, names starting with ``.``) are left out, so only
    what a result can depend on changes the hash.
    """
    h = hashlib.sha256()
    pkg = Path(__file__).resolve().parents[1]
    data = data_dir()

    def wanted(p: Path, root: Path) -> bool:
        rel = p.relative_to(root).parts
        return p.is_file() and not any(part.startswith(".") or part == "__pycache__"
                                       for part in rel)

    files = ([("aalrt", p, pkg) for p in sorted(pkg.rglob("*.py")) if wanted(p, pkg)]
             + [("data", p, data) for p in sorted(data.rglob("*")) if wanted(p, data)])
    for tag, p, root in files:
        h.update(f"{tag}/{p.relative_to(root).as_posix()}\0".encode())
        h.update(p.read_bytes())
        h.update(b"\0")
    return h.hexdigest()[:16]


#: Longest wait of one zmq poll of the kernel's shell and IOPub channels [s] (see
#: :func:`bounded_poll_client`).
POLL_SLICE_S = 1.0


def _bounded(get_msg):
    """``channel.get_msg`` that never waits on one unbounded poll: it polls in slices of
    :data:`POLL_SLICE_S` until its own timeout (none: forever)."""
    import time
    from queue import Empty

    async def get(timeout=None):
        deadline = None if timeout is None else time.monotonic() + timeout
        while True:
            left = POLL_SLICE_S if deadline is None else min(POLL_SLICE_S,
                                                            deadline - time.monotonic())
            try:
                return await get_msg(timeout=max(left, 0.0))
            except Empty:
                if deadline is not None and time.monotonic() >= deadline:
                    raise
    return get


@functools.cache
def bounded_poll_client(base=None):
    """A subclass of nbclient's ``NotebookClient`` (or of ``base``) that cannot hang on a
    lost wake-up of the kernel's reply, and shuts an idle kernel down without a SIGINT.

    The hang (issue 19): nbclient waits for a cell's ``execute_reply`` with one unbounded
    ``zmq.asyncio`` poll of the shell socket. While it waits, its mimic of the front end's
    Output widget (which ``ipywidgets.interactive``, hence :func:`aalrt.workbook.widgets.explore`,
    uses) sends ``comm_msg`` updates on that same socket. With ipykernel 7 (whose shell
    channel runs in its own thread, so the reply comes back at a different moment) the
    wake-up of the poll is sometimes lost: the kernel is idle, the reply sits in the socket
    and the poll never returns. Seen in 2 of 30 and 6 of 38 papermill executions of a
    notebook with one explorer cell; a poll bounded to a few seconds finds the reply at
    its next slice. Here every poll of the shell and IOPub channels lasts at most
    :data:`POLL_SLICE_S`, then polls again, so a lost wake-up costs at most that. Until
    2026-12-19 the batch's papermill path never installed it (papermill starts the client
    through nbclient's sync wrapper, bound to nbclient's own coroutine), and one batch in 10
    still waited on an idle kernel that had run the explorer cell; the wrapper is rebound
    below, the batch's kernels also draw explorers without a widget
    (:data:`aalrt.workbook.widgets.STATIC_ENV`), and every cell has a timeout.

    The quiet shutdown: jupyter_client 8.10 interrupts a kernel before asking it to shut
    down, and ipykernel logs "KeyboardInterrupt caught in kernel" on every successful
    execution. A notebook that finished is shut down by a shutdown request alone.
    """
    from jupyter_client.manager import AsyncKernelManager
    from jupyter_core.utils import run_sync
    from nbclient import NotebookClient

    base = base or NotebookClient

    class QuietKernelManager(AsyncKernelManager):
        finished = False  # set once every cell ran: the kernel is idle

        async def _async_interrupt_kernel(self):
            if self.shutting_down and self.finished:
                return
            await super()._async_interrupt_kernel()

    class BoundedPollClient(base):
        def create_kernel_manager(self):
            self.kernel_manager_class = QuietKernelManager
            km = super().create_kernel_manager()
            if os.name == "posix":  # unix sockets: no "running over TCP without encryption"
                import tempfile

                self._ipc_dir = tempfile.mkdtemp(prefix="aalrt-kernel-")
                km.transport = "ipc"
                km.ip = os.path.join(self._ipc_dir, "k")
            return km

        async def async_start_new_kernel_client(self):
            kc = await super().async_start_new_kernel_client()
            for channel in (kc.shell_channel, kc.iopub_channel):
                channel.get_msg = _bounded(channel.get_msg)
            return kc

        # nbclient binds its sync wrappers to its own coroutines (start_new_kernel_client =
        # run_sync(async_start_new_kernel_client) in the class body), and papermill's
        # execute() goes through them: rebind, or the override above never runs there
        start_new_kernel_client = run_sync(async_start_new_kernel_client)

        async def _async_cleanup_kernel(self):
            try:
                await super()._async_cleanup_kernel()
            finally:
                d = getattr(self, "_ipc_dir", None)
                if d:
                    import shutil

                    shutil.rmtree(d, ignore_errors=True)

        def set_widgets_metadata(self):
            # called by nbclient and papermill once every cell ran, with the kernel idle
            super().set_widgets_metadata()
            if isinstance(self.km, QuietKernelManager):
                self.km.finished = True

    return BoundedPollClient


def notebook_paths() -> list[Path]:
    return sorted(NOTEBOOKS.glob("[0-9][0-9]_*.ipynb"))


def execute(paths=None, timeout: int = 600) -> None:
    """Run each notebook top to bottom in place and stamp it with :func:`source_hash`."""
    import nbformat
    from nbclient import NotebookClient

    stamp = source_hash()
    for path in paths or notebook_paths():
        path = Path(path)
        nb = nbformat.read(path, as_version=4)
        # store_widget_state: the sliders' state (and the figure in their output) is saved in
        # the notebook, so a trusted notebook shows them before it is run (aalrt.workbook.widgets)
        client = bounded_poll_client(NotebookClient)(
            nb, timeout=timeout, kernel_name=KERNEL, store_widget_state=True,
            resources={"metadata": {"path": str(path.parent)}})
        client.execute()
        nb.metadata.setdefault("aalrt", {})["source_hash"] = stamp
        nbformat.write(nb, path)
        print(f"executed {path.name}")


if __name__ == "__main__":
    execute(sys.argv[1:] or None)
