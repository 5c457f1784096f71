"""A small structured C AST and its indentation-aware printer.

Statements are `Line` (one C statement or declaration, without the trailing
`;` handling being implicit: the text is emitted as given), `Block`, `IfStmt`
and `ForStmt`; `Func` is a whole function definition.  Printing is
deterministic, so the same LowIR always yields the same C text.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True, slots=True)
class Line:
    text: str


@dataclass(frozen=True, slots=True)
class Block:
    stmts: tuple[CStmt, ...]


@dataclass(frozen=True, slots=True)
class IfStmt:
    cond: str
    then: Block
    other: Block | None


@dataclass(frozen=True, slots=True)
class ForStmt:
    head: str
    body: Block


@dataclass(frozen=True, slots=True)
class Func:
    signature: str
    body: Block


CStmt = Line | Block | IfStmt | ForStmt


def print_stmt(s: CStmt, indent: int, out: list[str]) -> None:
    pad = "    " * indent
    match s:
        case Line(text=t):
            out.append(pad + t)
        case Block(stmts=ss):
            out.append(pad + "{")
            for x in ss:
                print_stmt(x, indent + 1, out)
            out.append(pad + "}")
        case IfStmt(cond=c, then=t, other=o):
            out.append(f"{pad}if ({c}) {{")
            for x in t.stmts:
                print_stmt(x, indent + 1, out)
            if o is not None and o.stmts:
                out.append(pad + "} else {")
                for x in o.stmts:
                    print_stmt(x, indent + 1, out)
            out.append(pad + "}")
        case ForStmt(head=h, body=b):
            out.append(f"{pad}for ({h}) {{")
            for x in b.stmts:
                print_stmt(x, indent + 1, out)
            out.append(pad + "}")


def print_func(f: Func) -> str:
    out = [f.signature, "{"]
    for s in f.body.stmts:
        print_stmt(s, 1, out)
    out.append("}")
    return "\n".join(out)
