"""Renders docs/appC-gradient.png, the readable form of ∇P that `dcc --print-ir latex`
prints for the paper's Appendix C program, with pdflatex and pdftoppm (Debian:
texlive-latex-base, poppler-utils).  (The Hessian's form is one line too wide for
a picture; `dcc --print-ir unicode programs/paper/appC_hessian.diderot` shows it.)

    python3 docs/make_appC_figure.py
"""

from __future__ import annotations

import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from dcc.data.png import write_png  # noqa: E402


def readable(prog: str) -> str:
    out = subprocess.run([sys.executable, "-m", "dcc", str(ROOT / "programs/paper" / prog), "--print-ir", "latex"],
                         capture_output=True, text=True, check=True, cwd=ROOT).stdout
    line = next(ln for ln in out.splitlines() if "t_{" in ln and "\\bullet" in ln)
    return line.split(" = ", 1)[1].rsplit(" \\]", 1)[0]


def render(lhs: str, tex: str, png: Path) -> None:
    with tempfile.TemporaryDirectory() as td:
        doc = Path(td) / "eq.tex"
        doc.write_text("\\documentclass{article}\\usepackage{amsmath,amssymb}\\usepackage[paperwidth=40cm,"
                       "paperheight=12cm,margin=0.5cm]{geometry}\\pagestyle{empty}\\begin{document}\n"
                       f"\\[ {lhs} = {tex} \\]\n\\end{{document}}\n")
        subprocess.run(["pdflatex", "-interaction=nonstopmode", "-halt-on-error", doc.name], cwd=td,
                       check=True, capture_output=True)
        subprocess.run(["pdftoppm", "-r", "130", "-gray", "-singlefile", "eq.pdf", "eq"], cwd=td, check=True)
        raw = (Path(td) / "eq.pgm").read_bytes()
        parts = raw.split(maxsplit=4)
        w, h = int(parts[1]), int(parts[2])
        img = np.frombuffer(parts[4][-w * h:], dtype=np.uint8).reshape(h, w)
        ys, xs = np.nonzero(img < 250)
        crop = img[max(ys.min() - 8, 0):ys.max() + 9, max(xs.min() - 8, 0):xs.max() + 9]
        write_png(png, np.repeat(crop[..., None], 3, axis=2))


if __name__ == "__main__":
    render("\\nabla P", readable("appC.diderot"), ROOT / "docs" / "appC-gradient.png")
    print("wrote docs/appC-gradient.png")
