"""The example notebook (examples/foamgrowth.ipynb) runs from top to bottom."""

import nbformat
import pytest
from conftest import ROOT

nbclient = pytest.importorskip("nbclient")


def test_the_example_notebook_runs(tmp_path):
    nb = nbformat.read(ROOT / "examples" / "foamgrowth.ipynb", as_version=4)
    client = nbclient.NotebookClient(nb, timeout=300, kernel_name="python3", resources={"metadata": {"path": str(tmp_path)}})
    client.execute()
    outputs = [o for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", [])]
    assert not [o for o in outputs if o.get("output_type") == "error"]
    # Every plot was drawn, and the field frame was read.
    images = [o for o in outputs if "image/png" in o.get("data", {})]
    assert len(images) == 3
    text = "".join(o.get("text", "") for o in outputs if o.get("output_type") == "stream")
    assert "completed" in text and "fields.pvd" in text and "points" in text
