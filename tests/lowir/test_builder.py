"""LowBuilder: value numbering over nested scopes and the identities it folds."""

from dcc import ir
from dcc.lowir.builder import LowBuilder
from dcc.types import INT, REAL


def make():
    return LowBuilder([0])


def test_equal_operations_are_computed_once():
    b = make()
    x, y = b.temp(REAL), b.temp(REAL)
    s1 = b.add(x, y)
    s2 = b.add(y, x)  # commutative: same value number
    assert s1 is s2
    assert sum(isinstance(s, ir.Let) and s.op == "radd" for s in b.stmts) == 1
    assert b.sub(x, y) is not b.sub(y, x)


def test_nested_scope_reuses_outer_values_but_not_siblings():
    b = make()
    x = b.temp(REAL)
    outer = b.mul(x, x)
    t, o = b.nested(), b.nested()
    assert t.mul(x, x) is outer
    inner = t.add(x, outer)
    assert o.add(x, outer) is not inner
    assert not t.stmts[:0] and len(o.stmts) == 1


def test_structural_identities_fold():
    b = make()
    x = b.temp(REAL)
    one, zero = b.real(1.0), b.real(0.0)
    assert b.mul(x, one) is x and b.mul(one, x) is x
    assert b.add(x, zero) is x
    assert b.mul(x, zero) is zero
    i = b.temp(INT)
    assert b.iadd(i, b.int(0)) is i
    assert b.consts[b.iadd(b.int(2), b.int(3))] == 5


def test_real_constants_are_not_folded():
    b = make()
    c = b.add(b.real(0.1), b.real(0.2))
    assert c not in b.consts  # computed by C at run time, in the program's precision
