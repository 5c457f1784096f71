"""Token mutations of the paper's programs, and the check that dcc survives them.

A mutant is a program of programs/paper, paper2 or v2 with 1-3 tokens deleted,
swapped, duplicated or replaced (by a token of any of these programs or of a list
of operators and keywords).  `check_mutant` runs the front end in process; a mutant
that type-checks may also be compiled through every phase, gcc included.  The only
acceptable outcomes are success or user diagnostics that render (file:line:col,
the source line, a caret); an internal error (PhaseFailure), any other Python
exception, or a C compiler warning or error (an internal error of phase `build`)
is a finding.
"""

from __future__ import annotations

import random
import re
import traceback
from functools import cache
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
TOKEN = re.compile(r"\s+|//[^\n]*|\"[^\"]*\"|[A-Za-z_][A-Za-z_0-9']*|\d+\.\d+|\d+|\S")
EXTRA = ["+", "-", "*", "/", "%", "•", "⊗", "×", ":", "∇", "∇⊗", "∇•", "∇×", "⊛", "1", "0", "0.5", "-1",
         "2147483647", "1e30", "x", "(", ")", "[", "]", "{", "}", ";", ",", "|", "F", "pos", "if", "else",
         "sphere", "new", "die", "stabilize", "continue", "P", "sum", "in", "..", "real", "int", "vec3",
         "tensor[3,3]", "field#2(3)[]", "image(3)[]", "identity[3]", "inside", "normalize", "evecs", "evals",
         "inv", "det", "trace", "π", "∞", "nan", "true", "!", "&&", "||", "==", "<", "^", "?", "output",
         "input", "strand", "update", "initially", "global", "function", "return", "foreach", "bool", "#"]


@cache
def sources() -> dict[str, str]:
    paths = sorted((ROOT / "programs").glob("paper*/*.diderot")) + sorted((ROOT / "programs/v2").glob("*.diderot"))
    return {str(p.relative_to(ROOT)): p.read_text() for p in paths}


@cache
def vocabulary() -> tuple[str, ...]:
    toks = {t for text in sources().values() for t in TOKEN.findall(text) if not t.isspace()}
    return tuple(sorted(toks)) + tuple(EXTRA)


def mutant(rng: random.Random) -> tuple[str, str]:
    """(source name, mutated text)."""
    names = sorted(sources())
    name = rng.choice(names)
    toks = TOKEN.findall(sources()[name])
    vocab = vocabulary()
    for _ in range(rng.randint(1, 3)):
        i, j = rng.randrange(len(toks)), rng.randrange(len(toks))
        apply_mutation(toks, rng.choice(KINDS), i, j, rng.choice(vocab))
    return name, "".join(toks)


KINDS = ("delete", "swap", "dup", "replace")


def apply_mutation(toks: list[str], kind: str, i: int, j: int, token: str) -> None:
    """Mutate toks in place: delete token i, swap i and j, insert a copy of j at i,
    or replace i by token."""
    if kind == "delete":
        del toks[i]
    elif kind == "swap":
        toks[i], toks[j] = toks[j], toks[i]
    elif kind == "dup":
        toks.insert(i, toks[j])
    else:
        toks[i] = token


def check_mutant(text: str, path: Path, build: bool) -> tuple[str, str | None]:
    """('rejected' | 'checked' | 'built', None) or (outcome, finding)."""
    from dcc.diagnostics import CompileError, Source, UsageError, render
    from dcc.driver import PhaseFailure, compile_program
    from dcc.options import Options
    path.write_text(text)
    try:
        compile_program(Options(source=str(path), check_only=True))
        if build:
            compile_program(Options(source=str(path), output=str(path.with_suffix("")), use_cache=False))
        return ("built" if build else "checked"), None
    except CompileError as e:
        try:
            src = Source(str(path), text)
            for d in e.diags:
                line = render(src, d)
                if not line.startswith(f"{path}:") or ": error: " not in line:
                    return "rejected", f"malformed diagnostic: {line!r}"
        except Exception:  # noqa: BLE001
            return "rejected", "diagnostic rendering failed: " + traceback.format_exc(limit=3)
        return "rejected", None
    except UsageError as e:
        return "rejected", f"usage error for a program: {e}"
    except PhaseFailure as f:
        return "internal", f"internal error in phase {f.phase}: {type(f.err).__name__}: {str(f.err)[:600]}"
    except Exception:  # noqa: BLE001 - a raw traceback is a finding
        return "traceback", traceback.format_exc(limit=6)
