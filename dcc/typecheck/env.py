"""Scopes, bindings and the context the checker carries through a program."""

from __future__ import annotations

from dataclasses import dataclass, field

from dcc.diagnostics import Span
from dcc.types import Type


@dataclass(frozen=True, slots=True)
class ErrTy:
    """The type of an expression that already produced a diagnostic (never escapes)."""

    def __str__(self) -> str:
        return "<error>"


ERR = ErrTy()


@dataclass(frozen=True, slots=True)
class Binding:
    kind: str  # input global state param local func strand iter
    ty: Type | ErrTy
    span: Span
    const: bool = False


@dataclass
class FuncInfo:
    params: tuple[Type, ...]
    ret: Type | ErrTy


@dataclass
class StrandInfo:
    name: str
    params: tuple[Type, ...]
    state: dict[str, Type | ErrTy] = field(default_factory=dict)


@dataclass
class Ctx:
    """Where the checker is: 'global' (top-level initialisers), 'function', 'state'
    (state initialisers), 'method', 'block' (global block) or 'initially'."""

    where: str = "global"
    method: str = ""         # strand method name, or global block kind
    func: str = ""
    ret: Type | ErrTy | None = None   # declared return type; None while inferring
    returns: list = field(default_factory=list)  # return types seen while inferring
    loops: int = 0


class Scopes:
    """A stack of name -> Binding dictionaries, innermost last."""

    def __init__(self) -> None:
        self.stack: list[dict[str, Binding]] = [{}]

    def push(self) -> None:
        self.stack.append({})

    def pop(self) -> None:
        self.stack.pop()

    def lookup(self, name: str) -> Binding | None:
        for d in reversed(self.stack):
            b = d.get(name)
            if b is not None:
                return b
        return None

    def local(self, name: str) -> Binding | None:
        return self.stack[-1].get(name)

    def add(self, name: str, b: Binding) -> None:
        self.stack[-1][name] = b
