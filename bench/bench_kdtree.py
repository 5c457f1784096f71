"""k-d tree sphere queries against brute force at 10^5 points (printed, never asserted).

Builds runtime/tests/test_kdtree.c with the runtime sources (float and double) and
runs its timing mode: build time, time per query with the tree and by brute force.

    python3 bench/bench_kdtree.py
"""

from __future__ import annotations

import subprocess
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    srcs = sorted(str(p) for p in (ROOT / "runtime/src").glob("*.c"))
    with tempfile.TemporaryDirectory() as td:
        for name, flags in (("float", []), ("double", ["-DDCC_DOUBLE"])):
            exe = Path(td) / f"kd-{name}"
            subprocess.run(["cc", "-O3", "-std=c11", "-pthread", "-I", str(ROOT / "runtime/include"), *flags,
                            str(ROOT / "runtime/tests/test_kdtree.c"), *srcs, "-lz", "-lm", "-o", str(exe)],
                           check=True)
            out = subprocess.run([str(exe), "timing"], check=True, capture_output=True, text=True).stdout
            print(f"[{name}] {out.strip()}")


if __name__ == "__main__":
    main()
