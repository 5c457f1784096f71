"""LowBuilder: value numbering over nested scopes and the identities it folds."""

from dcc import ir
from dcc.lowir.builder import LowBuilder
from dcc.types import BOOL, INT, REAL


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


def test_sqrt_compared_with_zero_compares_its_argument():
    """sqrt(x) ⋈ 0 is folded to x ⋈ 0 (<= becoming ==); the identities hold for every
    IEEE value, checked against numpy on the values where they could fail."""
    import numpy as np
    b = make()
    x = b.temp(REAL)
    r, zero = b.op(REAL, "rsqrt", (x,)), b.real(0.0)
    ops = {"req": np.equal, "rne": np.not_equal, "rgt": np.greater, "rge": np.greater_equal,
           "rle": np.less_equal, "rlt": np.less}
    vals = np.array([-np.inf, -1.0, -5e-324, -0.0, 0.0, 5e-324, 1e-300, 2.0, np.inf, np.nan])
    with np.errstate(invalid="ignore"):
        sq = np.sqrt(vals)
        for op, fn in ops.items():
            t = b.op(BOOL, op, (r, zero))
            let = next(s for s in reversed(b.stmts) if isinstance(s, ir.Let) and s.dst is t)
            if op == "rlt":       # sqrt(x) < 0 is never x < 0 (a negative x): left alone
                assert let.args == (r, zero)
                continue
            assert let.args == (x, zero)
            folded = {"req": np.equal, "rne": np.not_equal, "rgt": np.greater, "rge": np.greater_equal,
                      "rle": np.equal}[let.op]
            np.testing.assert_array_equal(folded(vals, 0.0), fn(sq, 0.0), err_msg=op)
        for op, fn in (("rlt", np.less), ("rle", np.less_equal)):      # 0 < sqrt(x), 0 <= sqrt(x)
            t = b.op(BOOL, op, (zero, r))
            let = next(s for s in reversed(b.stmts) if isinstance(s, ir.Let) and s.dst is t)
            assert let.args == (zero, x)
            np.testing.assert_array_equal(fn(0.0, vals), fn(0.0, sq), err_msg=op)
