"""Memory budget of a tetrahedral band, estimated before anything is allocated.

:func:`meshing.tet_band` holds the sampled grid (one float64 per grid vertex plus masks and
labels) and then the band with its level-set mesh. Peak memory, measured with ``tracemalloc``
on the torus and the wireframe at resolutions 64, 128 and 256 (1.2e5 to 1.7e7 grid vertices,
3.6e4 to 1.3e6 band tets), fits

    peak = 18.0 B x grid vertices + 985 B x band tets

to within 0.1 % (1964 B per tet before the level-set mesh's ``B_F`` was made lazy);
:data:`GRID_BYTES` and :data:`TET_BYTES` round that up by about 10 %. The number of band
tets is extrapolated from a coarse probe band: it grows as ``resolution^2`` for a band of
crossing tets (or rings of tets, whose width scales with the cube size) and as
``resolution^3`` for a ``width`` given in units of phi (a band of fixed thickness).
"""

from __future__ import annotations

import os
import re

__all__ = ["GRID_BYTES", "TET_BYTES", "MemoryBudgetError", "available_memory",
           "format_bytes", "parse_size"]

GRID_BYTES = 20.0
TET_BYTES = 1100.0


class MemoryBudgetError(ValueError):
    """A requested size whose estimated memory exceeds the budget (a user error: smaller
    input or a larger budget fixes it)."""


def available_memory() -> int:
    """Bytes the process may still allocate: ``MemAvailable`` of ``/proc/meminfo`` (Linux),
    else the physical memory from ``os.sysconf``."""
    try:
        with open("/proc/meminfo") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    try:
        return int(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES"))
    except (ValueError, OSError, AttributeError):   # pragma: no cover - non-POSIX
        return 2 ** 63 - 1


_UNITS = {"": 1, "B": 1, "K": 2 ** 10, "M": 2 ** 20, "G": 2 ** 30, "T": 2 ** 40}


def parse_size(text) -> int:
    """Bytes from ``"8G"``, ``"500M"``, ``"1.5GiB"``, ``"123456"`` (binary units).

    Raises
    ------
    ValueError
        Not a positive size.
    """
    if isinstance(text, (int, float)) and not isinstance(text, bool):
        value, unit = float(text), ""
    else:
        m = re.fullmatch(r"\s*([0-9]*\.?[0-9]+(?:[eE][+-]?[0-9]+)?)\s*([KMGT]?)(?:i?B)?\s*",
                         str(text), flags=re.IGNORECASE)
        if not m:
            raise ValueError(f"memory size must look like 8G, 500M or 1e9, got {text!r}")
        value, unit = float(m.group(1)), m.group(2).upper()
    size = value * _UNITS[unit]
    if not size > 0 or size != size or size == float("inf"):
        raise ValueError(f"memory size must be positive and finite, got {text!r}")
    return int(size)


def format_bytes(n: float) -> str:
    """``n`` bytes in GiB or MiB with three digits."""
    return f"{n / 2 ** 30:.3g} GiB" if n >= 2 ** 30 else f"{n / 2 ** 20:.3g} MiB"
