"""The committed notebooks: executed against the current code (the batch job: test_batch.py)."""

import nbformat
import pytest

from aalrt.workbook import batch
from aalrt.workbook.notebooks import notebook_paths, source_hash


@pytest.mark.parametrize("path", notebook_paths(), ids=lambda p: p.name)
def test_committed_notebook_is_fresh(path):
    """Fails when aalrt or data/ changed after the notebook was last executed:
    run `make notebooks` and commit the result."""
    nb = nbformat.read(path, as_version=4)
    assert nb.metadata.get("aalrt", {}).get("source_hash") == source_hash(), (
        f"{path.name} is stale: re-run `make notebooks`")
    assert nb.metadata["kernelspec"]["name"] == "aalrt"
    code = [c for c in nb.cells if c.cell_type == "code"]
    assert all(c.execution_count for c in code), f"{path.name} has unexecuted cells"
    assert nb.cells[0].cell_type == "markdown" and "**Covers**" in nb.cells[0].source


def test_run_notebook_has_a_literal_parameters_cell():
    nb = nbformat.read(batch.RUN_NOTEBOOK, as_version=4)
    params = [c for c in nb.cells if "parameters" in c.metadata.get("tags", [])]
    assert len(params) == 1
    assert "aalrt" not in params[0].source  # literals only, nothing derived
