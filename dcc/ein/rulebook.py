"""Rewrite rules as data: a table from term class to named rules.

A rule is a function from a term of its class to a rewritten term, or None when
it does not apply. Rules are registered with `@rule(Cls, ...)` in the rule
modules (algebra, sums, derivative, probe) and tried in registration order by
`normalize`. A rule's function name is its name in the hit statistics.
"""

from __future__ import annotations

from collections.abc import Callable

from .terms import Term

Rule = Callable[[Term], Term | None]

RULES: dict[type, list[tuple[str, Rule]]] = {}


def rule(*classes: type) -> Callable[[Rule], Rule]:
    """Register the decorated function as a rule for terms of the given classes."""

    def register(fn: Rule) -> Rule:
        for cls in classes:
            RULES.setdefault(cls, []).append((fn.__name__, fn))
        return fn

    return register
