"""Compiling deeply nested programs: a thread with a large stack and a raised,
safe recursion limit.

The phases walk expressions recursively, a few Python frames per level of
nesting, so a 3000-term sum (a left-nested tree of 3000 additions) needs some
10^4 frames.  `call_deep` runs a compilation on a thread whose C stack
(STACK_BYTES) holds RECURSION_LIMIT frames with room to spare (measured: 10^5
frames of the deepest phase use well under 256 MiB), so the limit, not the C
stack, is what a pathological program meets; the parser rejects nesting deeper
than dcc.parser.MAX_NESTING levels with a diagnostic long before that.
"""

from __future__ import annotations

import sys
import threading
from collections.abc import Callable
from typing import TypeVar

T = TypeVar("T")

RECURSION_LIMIT = 100_000
STACK_BYTES = 512 << 20      # reserved address space; only the pages used are committed

_lock = threading.Lock()
_active = 0
_saved_limit = 0
_local = threading.local()


def call_deep(fn: Callable[..., T], *args) -> T:
    """fn(*args) on a deep-stack thread (directly when already on one); its
    exception, if any, is re-raised here."""
    if getattr(_local, "deep", False):
        return fn(*args)
    result: list = []
    failure: list[BaseException] = []

    def body() -> None:
        _local.deep = True
        try:
            result.append(fn(*args))
        except BaseException as e:  # noqa: BLE001 - re-raised on the caller's thread
            failure.append(e)

    _enter()
    try:
        with _lock:
            old = threading.stack_size(STACK_BYTES)
            try:
                t = threading.Thread(target=body, name="dcc-compile", daemon=True)
                t.start()
            finally:
                threading.stack_size(old)
        t.join()
    finally:
        _leave()
    if failure:
        raise failure[0]
    return result[0]


def _enter() -> None:
    global _active, _saved_limit
    with _lock:
        if _active == 0:
            _saved_limit = sys.getrecursionlimit()
            sys.setrecursionlimit(max(_saved_limit, RECURSION_LIMIT))
        _active += 1


def _leave() -> None:
    global _active
    with _lock:
        _active -= 1
        if _active == 0:
            sys.setrecursionlimit(_saved_limit)
