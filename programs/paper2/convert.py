"""Rewrite a Diderot 1.0 program in the 2.0 syntax, token for token.

    python3 programs/paper2/convert.py programs/paper/*.diderot -o programs/paper2
    python3 programs/paper2/convert.py --check ...     # exit 1 if a file is out of date

The edits are placed by the spans of dcc's surface AST, so comments, layout and
everything else stay as written:

    #version 2.0                      added as the first line (or replaces a #version line)
    initially [ S(i) | ... ];         create_array { S(i) | ... }
    initially { S(i) | ... };         create_collection { S(i) | ... }
    global { ... }                    update { ... }
    T{n}  T{}                         T[n]  T[]
    s{i}                              s[i]
    image("f")  load("f")             load_image("f")  load_sequence("f")

Both versions must give the same typed AST up to spans (tests/frontend/test_paper2.py)
and bitwise the same outputs (tests/e2e/test_paper2.py).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from dcc import ast as A
from dcc.parser import parse

Edit = tuple[int, int, str]  # [start, end) character offsets, replacement


def _offsets(text: str) -> list[int]:
    """Offset of the first character of each line (index 0 is line 1)."""
    starts = [0]
    for i, c in enumerate(text):
        if c == "\n":
            starts.append(i + 1)
    return starts


def _walk(node: object):
    stack = [node]
    while stack:
        n = stack.pop()
        yield n
        for name in getattr(n, "__slots__", ()):
            v = getattr(n, name)
            for k in (v if isinstance(v, tuple) else (v,)):
                if type(k).__module__ == "dcc.ast":
                    stack.append(k)


def _edits(text: str, prog: A.Program) -> list[Edit]:
    lines = _offsets(text)

    def off(line: int, col: int) -> int:
        return lines[line - 1] + col - 1

    def start(n) -> int:
        return off(n.span.line, n.span.col)

    def end(n) -> int:
        return off(n.span.end_line, n.span.end_col)

    def brace_pair(lo: int, hi: int) -> list[Edit]:
        """`{ ... }` spanning text[lo:hi] (with blanks around) as `[ ... ]` (none if
        it is `[ ... ]` already)."""
        if not text[lo:hi].lstrip().startswith("{"):
            return []
        o = text.index("{", lo)
        c = text.rindex("}", lo, hi)
        return [(o, o + 1, "["), (c, c + 1, "]")]

    out: list[Edit] = []
    for n in _walk(prog):
        match n:
            case A.Initially(kind=kind):
                s, e = start(n), end(n)
                kw = "create_array" if kind == "array" else "create_collection"
                bracket = "[" if kind == "array" else "{"
                o = text.index(bracket, s)
                close = text.rindex("]" if kind == "array" else "}", s, e)
                out += [(s, o + 1, kw + " {"), (close, e, "}")]
            case A.GlobalBlock(kind="update") if text.startswith("global", start(n)):
                out.append((start(n), start(n) + len("global"), "update"))
            case A.TypeExpr(seq=seq, elem=elem) if seq is not None:
                out += brace_pair(end(elem), end(n))
            case A.SeqIndex(seq=seq):
                out += brace_pair(end(seq), end(n))
            case A.LoadImage():
                s = start(n)
                if text.startswith("image", s):
                    out.append((s, s + len("image"), "load_image"))
                elif text.startswith("load", s) and not text.startswith("load_", s):
                    out.append((s, s + len("load"), "load_sequence"))
    return out


def to_v2(text: str, path: str = "<input>") -> str:
    """`text` (a 1.0 program) in the 2.0 syntax."""
    prog = parse(text, path)
    edits = sorted(_edits(text, prog), reverse=True)
    for (s, e, rep), nxt in zip(edits, edits[1:] + [(-1, -1, "")]):
        assert nxt[1] <= s, f"overlapping edits at offset {s}"
        text = text[:s] + rep + text[e:]
    if text.startswith("#version"):
        return "#version 2.0" + text[text.index("\n"):]
    return "#version 2.0\n" + text


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("files", nargs="+", type=Path)
    ap.add_argument("-o", "--outdir", type=Path, default=Path(__file__).parent)
    ap.add_argument("--check", action="store_true", help="only check the outputs are up to date")
    args = ap.parse_args(argv)
    stale = 0
    for f in args.files:
        new = to_v2(f.read_text(encoding="utf-8"), str(f))
        dst = args.outdir / f.name
        if args.check:
            if not dst.exists() or dst.read_text(encoding="utf-8") != new:
                print(f"{dst}: out of date", file=sys.stderr)
                stale += 1
        else:
            dst.write_text(new, encoding="utf-8")
    return 1 if stale else 0


if __name__ == "__main__":
    sys.exit(main())
