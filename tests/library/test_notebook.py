"""examples/library.ipynb runs headless (nbclient, a fresh python3 kernel) and
shows the Fig. 2 image and the particles as PNG pictures."""

from __future__ import annotations

import base64
import struct

import nbformat
from nbclient import NotebookClient

from tests.e2e.conftest import ROOT


def test_the_example_notebook_runs():
    path = ROOT / "examples" / "library.ipynb"
    nb = nbformat.read(path, as_version=4)
    NotebookClient(nb, timeout=600, kernel_name="python3",
                   resources={"metadata": {"path": str(path.parent)}}).execute()
    pngs = [base64.b64decode(o["data"]["image/png"]) for c in nb.cells if c.cell_type == "code"
            for o in c.get("outputs", []) if "image/png" in o.get("data", {})]
    assert len(pngs) == 2
    assert struct.unpack(">II", pngs[0][16:24]) == (96, 96)          # Fig. 2's 96x96 image
    text = "".join(o.get("text", "") for c in nb.cells for o in c.get("outputs", []))
    assert "vec3 camEye: Camera look-from point" in text and "9216 rays" in text
    assert "mean distance to the sphere" in text and "==== Stabilizing" in text
