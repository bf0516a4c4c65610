"""Safe output files: written under a temporary name in the target directory, then renamed.

A reader never sees a half-written output, a crash leaves the old file intact, and because
:func:`os.replace` renames over the directory entry, an output path that is a symbolic link is
replaced by the new file instead of writing through the link to its target (which may be an
input, or lie outside the output directory).
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path


def _umask() -> int:
    """The process's umask, read without changing it where Linux shows it (setting it to read
    it, the portable way, leaves a window in which another thread creates files with umask
    0)."""
    try:
        with open("/proc/self/status") as fh:
            for line in fh:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError):
        pass
    mask = os.umask(0o077)               # the fallback window is restrictive, not open
    os.umask(mask)
    return mask


@contextmanager
def atomic_output(path) -> Iterator[Path]:
    """Yield a temporary path next to ``path`` (same suffix, so writers that pick a format
    from the extension still work); on a clean exit rename it to ``path``, otherwise remove it.

    Raises
    ------
    IsADirectoryError
        ``path`` is an existing directory.
    """
    path = Path(path)
    if path.is_dir() and not path.is_symlink():
        raise IsADirectoryError(f"{path} is a directory, not an output file")
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=path.suffix or ".tmp",
                               dir=path.parent if str(path.parent) else ".")
    os.close(fd)
    tmp = Path(tmp)
    try:
        yield tmp
        # mkstemp makes the file 0600; give it the mode a plain open() would (umask)
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()
