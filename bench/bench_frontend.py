"""Front-end speed on the paper's longest program, Appendix B (printed, never asserted).

    python3 bench/bench_frontend.py
"""

from __future__ import annotations

import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from dcc.parser import parse
from dcc.typecheck import check_file


def main() -> None:
    path = ROOT / "programs/paper/appB.diderot"
    text = path.read_text(encoding="utf-8")
    parse(text, str(path))  # builds or loads the LALR table once
    parses, checks = [], []
    for _ in range(7):
        t0 = time.perf_counter()
        parse(text, str(path))
        t1 = time.perf_counter()
        check_file(path)
        t2 = time.perf_counter()
        parses.append(t1 - t0)
        checks.append(t2 - t1)
    print(f"Appendix B ({len(text.splitlines())} lines): parse {statistics.median(parses) * 1e3:.1f} ms, "
          f"parse + type-check {statistics.median(checks) * 1e3:.1f} ms (medians of 7)")


if __name__ == "__main__":
    main()
