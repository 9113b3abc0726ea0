"""notebooks/analysis.ipynb runs top to bottom, and its jupytext text pair says the same."""

from pathlib import Path

import jupytext
import nbformat
from nbclient import NotebookClient

NOTEBOOKS = Path(__file__).resolve().parents[1] / "notebooks"


def test_the_text_pair_and_the_notebook_agree():
    text = jupytext.read(NOTEBOOKS / "analysis.py")
    notebook = nbformat.read(NOTEBOOKS / "analysis.ipynb", as_version=4)
    assert [(c.cell_type, c.source) for c in text.cells] == [(c.cell_type, c.source) for c in notebook.cells]


def test_the_notebook_runs_top_to_bottom(tmp_path):
    notebook = nbformat.read(NOTEBOOKS / "analysis.ipynb", as_version=4)
    NotebookClient(notebook, timeout=300, kernel_name="python3", resources={"metadata": {"path": str(tmp_path)}}).execute()
    outputs = [o for cell in notebook.cells if cell.cell_type == "code" for o in cell.get("outputs", [])]
    assert not [o for o in outputs if o.output_type == "error"]
    text = "".join(o.get("text", "") for o in outputs if o.output_type == "stream")
    assert "SIMULATED responses" in text and "anthropomorphism: F(4, 455)" in text
    figure_cell = next(c for c in notebook.cells if c.cell_type == "code" and "figure6(" in c.source)
    # the returned Figure itself is shown inline: no file written and read back
    assert any("image/png" in o.get("data", {}) for o in figure_cell.outputs)
    assert not list(tmp_path.glob("*.png"))
