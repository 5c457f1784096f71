"""The structured three-address IR shared by HighIR, MidIR and LowIR.

A body is a tuple of statements.  Values are single-assignment temporaries
(`Temp`) defined by `Let` (one pure operation) or by an `If`'s phis; source
variables that are reassigned live in mutable `Slot`s (strand state, globals,
inputs, locals) read with `GetSlot` and written with `SetSlot`.  Control flow is
structured: `If` (with phis joining the two branches), `Loop` (an int range),
and `Exit` (stabilize / die / continue, leaving the current method).  Each IR
stage differs only in its op table (name -> OpInfo), which drives the checker
and the printer.

Everything is a frozen dataclass with tuple fields, so equal computations are
equal values: value numbering is a dictionary look-up on (op, args, attrs).
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import dataclass, field, replace


@dataclass(frozen=True, slots=True)
class Temp:
    id: int
    ty: object

    def __hash__(self) -> int:          # ids are unique within a module: cheap keys
        return self.id

    def __str__(self) -> str:
        return f"t{self.id}"


@dataclass(frozen=True, slots=True)
class Slot:
    """A mutable variable: kind is 'input', 'global', 'state' or 'local'."""

    kind: str
    name: str
    ty: object

    def __str__(self) -> str:
        return f"{self.kind}.{self.name}"


@dataclass(frozen=True, slots=True)
class Let:
    dst: Temp
    op: str
    args: tuple[Temp, ...]
    attrs: tuple[tuple[str, object], ...] = ()

    def attr(self, key: str, default: object = None) -> object:
        for k, v in self.attrs:
            if k == key:
                return v
        return default


@dataclass(frozen=True, slots=True)
class GetSlot:
    dst: Temp
    slot: Slot


@dataclass(frozen=True, slots=True)
class SetSlot:
    slot: Slot
    value: Temp


@dataclass(frozen=True, slots=True)
class Phi:
    dst: Temp
    then: Temp
    other: Temp


@dataclass(frozen=True, slots=True)
class If:
    """`exports` (LowIR) lists temps defined in a branch that are known to have
    been computed on every path that continues after the If (the other branch
    always exits), so later code may reuse them.  `imports` lists temps defined
    earlier in another If's branch that is known to have run whenever a branch
    of this one runs (its condition implies it), so the branches may use them."""

    cond: Temp
    then: tuple[Stmt, ...]
    other: tuple[Stmt, ...]
    phis: tuple[Phi, ...] = ()
    exports: tuple[Temp, ...] = ()
    imports: tuple[Temp, ...] = ()


@dataclass(frozen=True, slots=True)
class Loop:
    """for var in lo..hi (inclusive) do body."""

    var: Temp
    lo: Temp
    hi: Temp
    body: tuple[Stmt, ...]


@dataclass(frozen=True, slots=True)
class StrandLoop:
    """for each strand `var` of a set, run body.

    source 'sphere': the caller's neighbours, args (centre, radius): every other
    alive strand whose `pos` (as of the previous superstep) is at squared
    distance strictly below radius², in ascending strand order.  Sources
    'all', 'active', 'stable' (global update block): the strands of that set,
    in strand order; args ().  `var` has the strand type; `strand_field`
    reads its state."""

    var: Temp
    source: str
    args: tuple[Temp, ...]
    body: tuple[Stmt, ...]


@dataclass(frozen=True, slots=True)
class New:
    """new S(args): a strand that joins the set after this superstep."""

    args: tuple[Temp, ...]


@dataclass(frozen=True, slots=True)
class Action:
    """'stabilize_all' / 'die_all': `stabilize;` / `die;` in the global update block
    applied at once to every active strand."""

    kind: str


@dataclass(frozen=True, slots=True)
class Exit:
    """'stabilize', 'die' or 'continue' — leaves the current method."""

    kind: str


@dataclass(frozen=True, slots=True)
class Return:
    """Ends a value-returning body (iteration bounds, strand arguments)."""

    values: tuple[Temp, ...]


@dataclass(frozen=True, slots=True)
class Print:
    args: tuple[Temp, ...]


Stmt = Let | GetSlot | SetSlot | If | Loop | StrandLoop | Exit | Return | Print | New | Action
Body = tuple[Stmt, ...]


@dataclass(frozen=True, slots=True)
class Func:
    name: str
    params: tuple[Temp, ...]
    body: Body


@dataclass(frozen=True, slots=True)
class InputInfo:
    slot: Slot
    desc: str
    has_default: bool
    type_text: str


@dataclass(frozen=True, slots=True)
class StateInfo:
    slot: Slot
    output: bool


@dataclass(frozen=True)
class Module:
    """A whole program at one IR stage.

    funcs: 'input_defaults' (sets defaulted inputs), 'global_init',
    'grid' (Return of lo, hi per iterator), 'strand_init' (params: the iterator
    values), 'update', 'stabilize' (may be empty), 'global_update' and 'global_start' (optional).
    """

    stage: str
    name: str
    strand: str
    inputs: tuple[InputInfo, ...]
    globals: tuple[Slot, ...]
    state: tuple[StateInfo, ...]
    funcs: tuple[Func, ...]
    kind: str = "array"  # 'array' (grid of strands) or 'collection'
    iter_names: tuple[str, ...] = ()
    next_temp: int = 0
    info: dict = field(default_factory=dict, compare=False)

    def func(self, name: str) -> Func | None:
        return next((f for f in self.funcs if f.name == name), None)

    def with_funcs(self, funcs: tuple[Func, ...], stage: str, next_temp: int) -> Module:
        return replace(self, funcs=funcs, stage=stage, next_temp=next_temp)


# ---------------------------------------------------------------- traversal


def walk(body: Body) -> Iterator[Stmt]:
    """Every statement of a body, nested ones included, in program order."""
    for s in body:
        yield s
        match s:
            case If(then=t, other=o):
                yield from walk(t)
                yield from walk(o)
            case Loop(body=b) | StrandLoop(body=b):
                yield from walk(b)


def uses(s: Stmt) -> tuple[Temp, ...]:
    """Temps a statement reads directly (not those of nested bodies)."""
    match s:
        case Let(args=a):
            return a
        case SetSlot(value=v):
            return (v,)
        case If(cond=c, phis=ps):
            return (c,) + tuple(t for p in ps for t in (p.then, p.other))
        case Loop(lo=lo, hi=hi):
            return (lo, hi)
        case StrandLoop(args=a) | New(args=a):
            return a
        case Return(values=v) | Print(args=v):
            return v
        case _:
            return ()


def always_exits(body: Body, kinds: tuple[str, ...] | None = None) -> bool:
    """True when every path through body ends in an Exit or Return (with `kinds`:
    in an Exit of one of those kinds)."""
    for s in body:
        match s:
            case Exit(kind=k):
                return kinds is None or k in kinds
            case Return():
                return kinds is None
            case If(then=t, other=o) if always_exits(t, kinds) and always_exits(o, kinds):
                return True
    return False


def map_bodies(body: Body, fn: Callable[[Body], Body]) -> Body:
    """Apply fn bottom-up to body and every nested body."""
    out = []
    for s in body:
        match s:
            case If():
                s = replace(s, then=map_bodies(s.then, fn), other=map_bodies(s.other, fn))
            case Loop() | StrandLoop():
                s = replace(s, body=map_bodies(s.body, fn))
        out.append(s)
    return fn(tuple(out))


# ---------------------------------------------------------------- building


class Builder:
    """Accumulates statements; `nested()` opens a child body for If/Loop branches."""

    def __init__(self, counter: list[int]):
        self.counter = counter
        self.stmts: list[Stmt] = []

    def temp(self, ty: object) -> Temp:
        self.counter[0] += 1
        return Temp(self.counter[0], ty)

    def let(self, ty: object, op: str, args: tuple[Temp, ...] = (), attrs: tuple = ()) -> Temp:
        t = self.temp(ty)
        self.stmts.append(Let(t, op, tuple(args), tuple(attrs)))
        return t

    def emit(self, s: Stmt) -> None:
        self.stmts.append(s)

    def nested(self) -> Builder:
        return Builder(self.counter)

    def body(self) -> Body:
        return tuple(self.stmts)


# ---------------------------------------------------------------- dead code


def eliminate_dead_code(body: Body, live_out: frozenset[Temp] = frozenset(),
                        pure: Callable[[Let], bool] = lambda s: True) -> Body:
    """Remove Lets, GetSlots and phis whose results are never used (backwards liveness)."""
    new, _ = _dce(body, set(live_out), pure)
    return new


def _dce(body: Body, live: set[Temp], pure: Callable[[Let], bool]) -> tuple[Body, set[Temp]]:
    out: list[Stmt] = []
    for s in reversed(body):
        match s:
            case Let(dst=d) | GetSlot(dst=d) if d not in live and (not isinstance(s, Let) or pure(s)):
                continue
            case If():
                phis = tuple(p for p in s.phis if p.dst in live)
                need_then = {p.then for p in phis} | live
                need_other = {p.other for p in phis} | live
                then, lt = _dce(s.then, need_then, pure)
                other, lo = _dce(s.other, need_other, pure)
                if not then and not other and not phis:
                    continue
                exports = tuple(t for t in s.exports if t in live)
                imports = tuple(t for t in s.imports if t in lt or t in lo)
                s = replace(s, then=then, other=other, phis=phis, exports=exports, imports=imports)
                live |= lt | lo
            case Loop() | StrandLoop():
                # loop bodies may read values defined by later iterations' slots only,
                # so a fixpoint over temps is not needed: temps are block-local.
                b, lb = _dce(s.body, set(live), pure)
                s = replace(s, body=b)
                live |= lb
        live.update(uses(s))
        out.append(s)
    out.reverse()
    return tuple(out), live
