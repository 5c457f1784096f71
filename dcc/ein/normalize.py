"""EIN normalisation: named rewrite rules run to a fixpoint (reference section 1.7).

`normalize(ein)` expects a well-formed Ein (no variable bound twice on a path;
`substitute` builds such terms) and returns an equal-valued Ein in normal form.
Each round rewrites innermost-first: a node's children are normalised, then the
rules registered for its class (`rulebook.RULES`, from rules_algebra, rules_sums,
derivative, rules_probe) are tried in order; when one fires, its result is
normalised again. Rounds repeat until the term is unchanged (`==`), at most
`max_rounds` (50) times. Rule hits are counted in `stats` under the rule's
name, with "rounds" (and "round-cap" if the cap was reached).

Normal-form guarantee (the compiler relies on it; `normal_form_violations`
checks it):

1. No Apply remains, except Apply(dx, Field(p, α)) on a field parameter that was
   never substituted. When all fields are substituted there is no Apply.
2. No Field or Lift remains under a Probe, and every Probe is exactly
   Probe(Conv(img, α, krn, dx), pos) (or Probe(Field..)/Probe(Apply(dx, Field..))
   for an unsubstituted field parameter); derivatives sit in Conv's dx.
3. Σ is pushed inward as far as it goes: every Sum has one binder that occurs in
   its body, whose body is not an Add or Neg, and whose product factors all
   mention the binder; δ bound by a Σ is reduced away.
4. No Sub; Add and Prod are flat, free of neutral elements, with at most one
   constant; Neg is never nested in Neg, Prod or Div.

Normalisation is idempotent (normalize(normalize(e)) == normalize(e)) and value
preserving wherever the input is finite (rules like x/x = 1, 0·x = 0 and
sqrt(e)² = e assume the values are defined).
"""

from __future__ import annotations

import sys
from collections import Counter
from dataclasses import replace

from . import derivative, rules_algebra, rules_probe, rules_sums  # noqa: F401  (register rules)
from .rulebook import RULES
from .terms import Add, Apply, Conv, Div, Ein, Field, Neg, Probe, Prod, Sub, Sum, Term
from .traverse import map_children, mentions, walk

MAX_ROUNDS = 50
MAX_STEPS = 10_000  # rule firings at one node before we call it a rule cycle


class _Rewriter:
    """Innermost rewriting with a memo from term to normal form."""

    def __init__(self, stats: Counter, memo: dict[Term, Term] | None = None) -> None:
        self.stats = stats
        self.memo: dict[Term, Term] = {} if memo is None else memo

    def run(self, t: Term) -> Term:
        done = self.memo.get(t)
        if done is not None:
            return done
        cur = map_children(t, self.run)
        for _ in range(MAX_STEPS):
            nxt = self._fire(cur)
            if nxt is None:
                break
            cur = map_children(nxt, self.run) if nxt not in self.memo else self.memo[nxt]
        else:
            raise RuntimeError(f"normalize: no fixpoint at {type(cur).__name__} (rule cycle)")
        self.memo[t] = cur
        self.memo[cur] = cur
        return cur

    def _fire(self, t: Term) -> Term | None:
        """The result of the first applicable rule, or None."""
        for name, fn in RULES.get(type(t), ()):
            out = fn(t)
            if out is not None and out != t:
                self.stats[name] += 1
                return out
        return None


def normalize_term(t: Term, stats: Counter | None = None, max_rounds: int = MAX_ROUNDS,
                   memo: dict[Term, Term] | None = None) -> Term:
    """The normal form of a body term (see the module docstring).  `memo` (term ->
    normal form) may be shared by the normalisations of one program: a normal form
    depends on the term only."""
    stats = Counter() if stats is None else stats
    rewriter = _Rewriter(stats, memo)
    old_limit = sys.getrecursionlimit()
    sys.setrecursionlimit(max(old_limit, 20_000))
    try:
        for _ in range(max_rounds):
            new = rewriter.run(t)
            stats["rounds"] += 1
            if new == t:
                return new
            t = new
        stats["round-cap"] += 1
        return t
    finally:
        sys.setrecursionlimit(old_limit)


def normalize(ein: Ein, stats: Counter | None = None, memo: dict[Term, Term] | None = None) -> Ein:
    """ein with its body in normal form; rule hits are added to stats."""
    body = normalize_term(ein.body, stats, memo=memo)
    return ein if body is ein.body else replace(ein, body=body)


def normalize_with_stats(ein: Ein) -> tuple[Ein, Counter]:
    """(normalize(ein), rule-hit counts)."""
    stats: Counter = Counter()
    return normalize(ein, stats), stats


def normal_form_violations(t: Term | Ein) -> list[str]:
    """Breaches of the normal-form guarantee, as messages (empty when normal)."""
    body = t.body if isinstance(t, Ein) else t
    out: list[str] = []
    for x in walk(body):
        match x:
            case Apply(_, e) if not isinstance(e, Field):
                out.append(f"Apply of {type(e).__name__}")
            case Probe(e, _) if not _probe_leaf(e):
                out.append(f"Probe of {type(e).__name__}")
            case Sum(binds, e) if len(binds) != 1 or not mentions(e, binds[0][0]):
                out.append("Sum with unused or multiple binders")
            case Sum(binds, Add() | Neg()):
                out.append("Sum not pushed into an Add/Neg")
            case Sum(binds, Prod(ts)) if any(not mentions(f, binds[0][0]) for f in ts):
                out.append("Sum not pushed into a product")
            case Sub():
                out.append("Sub")
            case Neg(Neg()) | Div(Neg(), _) | Div(_, Neg()):
                out.append(f"Neg nested in {type(x).__name__}")
            case Prod(ts) if any(isinstance(f, Neg) for f in ts):
                out.append("Neg nested in Prod")
            case Add(ts) | Prod(ts) if len(ts) < 2 or any(type(c) is type(x) for c in ts):
                out.append(f"{type(x).__name__} not flat")
    return out


def _probe_leaf(e: Term) -> bool:
    return isinstance(e, (Conv, Field)) or (isinstance(e, Apply) and isinstance(e.e, Field))
