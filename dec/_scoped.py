"""A process-wide setting changed for the blocks that ask for it, counted.

:mod:`dec.pages` (NumPy's huge-page advice) and :mod:`dec.threads` (the BLAS threads of the
solves) each change something every thread of the process sees. Nested and concurrent blocks
share one change: the first to enter applies it, the last to leave undoes it, on an exception
too. A child forked while a block of another thread was inside starts with no block inside
and the setting undone (its own blocks count from zero: otherwise they would never reach zero
again, and the setting would never be undone there).
"""

from __future__ import annotations

import os
import threading
from collections.abc import Callable
from contextlib import contextmanager
from typing import Any

__all__ = ["CountedSetting"]


class CountedSetting:
    """``apply()`` (returns a token, or None for "nothing changed") on the first entry,
    ``undo(token)`` on the last exit; :meth:`scope` is the context manager."""

    def __init__(self, apply: Callable[[], Any], undo: Callable[[Any], None]) -> None:
        self._apply, self._undo = apply, undo
        self._lock = threading.Lock()
        self._depth = 0
        self._token = None
        if hasattr(os, "register_at_fork"):
            os.register_at_fork(after_in_child=self._reset_in_child)

    @contextmanager
    def scope(self):
        with self._lock:
            if self._depth == 0:
                self._token = self._apply()
            self._depth += 1
        try:
            yield
        finally:
            with self._lock:
                self._depth -= 1
                if self._depth == 0:
                    token, self._token = self._token, None
                    if token is not None:
                        self._undo(token)

    def _reset_in_child(self) -> None:
        self._lock = threading.Lock()         # a parent thread may have held it at the fork
        self._depth = 0
        token, self._token = self._token, None
        if token is not None:
            try:
                self._undo(token)
            except Exception:                                 # pragma: no cover
                pass                          # a child that cannot undo keeps the setting
