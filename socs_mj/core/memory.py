"""Handing freed memory back to the system between episodes.

Every episode builds and frees a MuJoCo model, its data arena and the controller's
grids. glibc keeps freed pages for reuse, so without this a long sweep in one process
shows a footprint that keeps creeping up (about 90 MB over 100 episodes on
paper_fig8) although nothing is alive; trimming holds it flat.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import functools


@functools.cache
def _libc():
    """The C library if it is glibc (it alone has malloc_trim), else None."""
    name = ctypes.util.find_library("c")
    try:
        libc = ctypes.CDLL(name) if name else None
    except OSError:
        return None
    return libc if libc is not None and hasattr(libc, "malloc_trim") else None


def return_freed_memory() -> None:
    """Give the pages of freed allocations back to the system (a no-op off glibc)."""
    libc = _libc()
    if libc is not None:
        libc.malloc_trim(0)
