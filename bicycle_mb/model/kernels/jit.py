"""How the kernels are compiled: numba's ``njit`` with its on-disk cache, kept fresh across files.

numba invalidates a cached function when its own source file changes, but not when a kernel it
calls in another file does, nor when a constant it read at compile time changes (the kernels read
the coordinate layout of :mod:`bicycle_mb.model.conventions` and the contact rows of
:mod:`bicycle_mb.model.contact`).  The kernels are split over several files, so :func:`refresh_cache`
keeps a digest of all those sources beside numba's in-tree cache and removes every cached kernel of
this folder when the digest changes: an edit of any of them recompiles them all, never a stale mix.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

from numba import njit

__all__ = ["kernel", "refresh_cache", "SOURCES", "CACHE_FOLDER"]

_HERE = Path(__file__).resolve().parent
#: The files whose content the compiled kernels depend on.
SOURCES: tuple[Path, ...] = (*sorted(_HERE.glob("*.py")), _HERE.parent / "conventions.py",
                             _HERE.parent / "contact.py")
#: numba's in-tree cache folder for this package's kernels.
CACHE_FOLDER = _HERE / "__pycache__"
_DIGEST_FILE = "kernel-sources.sha256"


def _digest() -> str:
    h = hashlib.sha256()
    for path in SOURCES:
        h.update(path.name.encode())
        h.update(path.read_bytes())
    return h.hexdigest()


def refresh_cache() -> bool:
    """Remove numba's cached kernels in :data:`CACHE_FOLDER` if any of :data:`SOURCES` changed since
    they were cached.  Returns True if it removed them.  Where the folder cannot be written (a
    read-only install, whose sources do not change), it does nothing."""
    digest = _digest()
    stamp = CACHE_FOLDER / _DIGEST_FILE
    try:
        if stamp.read_text() == digest:
            return False
    except OSError:
        pass
    try:
        CACHE_FOLDER.mkdir(exist_ok=True)
        for cached in CACHE_FOLDER.iterdir():
            if cached.suffix in (".nbi", ".nbc"):
                cached.unlink(missing_ok=True)
        partial = CACHE_FOLDER / f".{_DIGEST_FILE}.{os.getpid()}"
        partial.write_text(digest)
        os.replace(partial, stamp)
    except OSError:
        return False
    return True


def kernel(function):
    """Compile ``function`` with numba, cached on disk (next to this file, or in the user's cache
    folder where the package folder is read-only); where no cache folder is writable at all, it is
    compiled anew in each process instead of failing."""
    try:
        return njit(cache=True)(function)
    except RuntimeError:  # numba: "cannot cache function ...: no locator available"
        return njit(cache=False)(function)


refresh_cache()
