"""The manual's notebook tutorial runs as a user runs it: in a Jupyter kernel, in an empty folder.

nbclient (the library behind ``jupyter nbconvert --execute``) starts the installed ``python3``
kernel (ipykernel) and runs every cell in order; any cell that raises fails the test with its
traceback.  The notebook is kept in the repository without outputs, so what a reader sees when
running it is what CI has just run.
"""
from pathlib import Path

import nbformat
import pytest
from nbclient import NotebookClient

DOCS = Path(__file__).resolve().parent.parent / "docs"
NOTEBOOKS = sorted(DOCS.rglob("*.ipynb"))
FIRST_SOLVE = DOCS / "tutorials" / "first-solve.ipynb"


def test_notebooks_are_kept_without_outputs():
    assert FIRST_SOLVE in NOTEBOOKS
    for path in NOTEBOOKS:
        notebook = nbformat.read(path, as_version=4)
        nbformat.validate(notebook)
        ran = [k for k, cell in enumerate(notebook.cells)
               if cell.cell_type == "code" and (cell.outputs or cell.execution_count is not None)]
        assert not ran, f"{path.relative_to(DOCS)}: cells {ran} keep outputs (clear them before committing)"


@pytest.mark.slow
def test_the_first_solve_notebook_runs_in_a_kernel(tmp_path):
    notebook = nbformat.read(FIRST_SOLVE, as_version=4)
    NotebookClient(notebook, timeout=300, kernel_name="python3",
                   resources={"metadata": {"path": str(tmp_path)}}).execute()
    outputs = [output for cell in notebook.cells if cell.cell_type == "code" for output in cell.outputs]
    assert not [o for o in outputs if o.output_type == "error"]
    assert any("image/png" in o.get("data", {}) for o in outputs), "the figure was not drawn"
    last = [cell for cell in notebook.cells if cell.cell_type == "code"][-1]
    assert last.outputs[-1]["data"]["text/plain"] == "True"  # the reloaded result is the solved one
    assert (tmp_path / "runs" / "first" / "result.json").is_file()
