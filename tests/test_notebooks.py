"""The example notebooks run, top to bottom, and are stored as their script writes them.

Each notebook of ``examples/notebooks/`` is executed in a fresh kernel (nbclient,
ipykernel: both in the ``test`` extra) from its own folder, as a user opening it would;
a cell that raises fails the test. The stored files must be exactly what
``examples/notebooks/make_notebooks.py`` writes (valid nbformat, no outputs).
"""

from __future__ import annotations

import importlib.util
import os
import sys
from pathlib import Path

import nbclient  # in the test extra: a venv without it fails here rather than skipping
import nbformat
import pytest

ROOT = Path(__file__).resolve().parents[1]
NB_DIR = ROOT / "examples" / "notebooks"


def _script():
    spec = importlib.util.spec_from_file_location("make_notebooks", NB_DIR / "make_notebooks.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


SCRIPT = _script()
NAMES = sorted(SCRIPT.NOTEBOOKS)


def test_the_folder_holds_exactly_the_scripted_notebooks():
    assert sorted(p.name for p in NB_DIR.glob("*.ipynb")) == NAMES
    assert len(NAMES) >= 3


@pytest.mark.parametrize("name", NAMES)
def test_stored_notebook_is_what_the_script_writes(name):
    stored = (NB_DIR / name).read_text()
    assert stored == SCRIPT.text(name), f"re-run {NB_DIR / 'make_notebooks.py'}"
    nb = nbformat.reads(stored, as_version=4)
    nbformat.validate(nb)
    for cell in nb.cells:
        if cell.cell_type == "code":
            assert cell.outputs == [] and cell.execution_count is None


def _execute(nb):
    env_mpl = os.environ.get("MPLBACKEND")
    os.environ.pop("MPLBACKEND", None)  # let %matplotlib inline choose the backend
    try:
        client = nbclient.NotebookClient(
            nb,
            timeout=120,
            kernel_name="python3",
            resources={"metadata": {"path": str(NB_DIR)}},
        )
        client.execute()
    finally:
        if env_mpl is not None:
            os.environ["MPLBACKEND"] = env_mpl
    return nb


@pytest.mark.parametrize("name", NAMES)
def test_notebook_runs(name):
    nb = _execute(nbformat.read(NB_DIR / name, as_version=4))
    outputs = [o for c in nb.cells if c.cell_type == "code" for o in c.outputs]
    assert not [o for o in outputs if o.output_type == "error"]
    # every notebook ends in a figure, and its tables display as HTML
    assert any("image/png" in o.get("data", {}) for o in outputs), "no figure was drawn"
    assert any("text/html" in o.get("data", {}) for o in outputs), "no table was displayed"


def test_a_failing_cell_fails_the_run():
    """The check above can fail: a notebook whose cell raises is reported."""
    nb = SCRIPT.build(NAMES[0])
    nb.cells.insert(1, nbformat.v4.new_code_cell("raise RuntimeError('planted')"))
    with pytest.raises(nbclient.exceptions.CellExecutionError, match="planted"):
        _execute(nb)


def test_the_kernel_is_this_interpreter():
    """The notebooks run on the interpreter of the suite (the project's venv)."""
    nb = nbformat.v4.new_notebook(
        cells=[nbformat.v4.new_code_cell("import sys; print(sys.executable)")]
    )
    out = _execute(nb).cells[0].outputs[0]["text"].strip()
    assert Path(out).resolve() == Path(sys.executable).resolve()
