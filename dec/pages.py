r"""Small memory pages for the large arrays of a decomposition (Linux).

NumPy asks the kernel for transparent huge pages (``madvise(MADV_HUGEPAGE)``) on every array
of 4 MB or more. Where the kernel then compacts memory to find them on the first touch
(``/sys/kernel/mm/transparent_hugepage/defrag`` = ``madvise``, Debian's default), a fresh
array of a few hundred MB can take longer to fault in than to compute: on this machine the
operators of a 1e6-face mesh (about 0.5 GB of new arrays) took 1.53-1.58 s with the advice
and 0.74-0.79 s without it, and the first field 8.7-10.3 s against 7.7-8.0 s
(``docs/performance.md``).

:func:`small_pages` turns NumPy's advice off while a decomposition builds or runs and
restores it afterwards (NumPy's flag is process-wide, so another thread allocating at the
same time gets small pages too: a matter of speed only, never of results). It does nothing
when ``NUMPY_MADVISE_HUGEPAGE`` is set (the user's choice wins) or on a NumPy without the
switch.
"""

from __future__ import annotations

import os
from contextlib import contextmanager

import numpy as np

from dec._scoped import CountedSetting

__all__ = ["small_pages"]


def _setter():
    core = getattr(np, "_core", None) or getattr(np, "core", None)
    return getattr(getattr(core, "multiarray", None), "_set_madvise_hugepage", None)


def _advice_off():
    return (_setter()(False),)                 # a token: the advice before (a bool)


def _advice_back(token) -> None:
    _setter()(bool(token[0]))


_setting = CountedSetting(_advice_off, _advice_back)


@contextmanager
def small_pages():
    """NumPy's huge-page advice off inside the block (nested and concurrent uses are
    counted: the advice is restored when the last one ends; :class:`dec._scoped.CountedSetting`)."""
    if _setter() is None or "NUMPY_MADVISE_HUGEPAGE" in os.environ:
        yield
        return
    with _setting.scope():
        yield
