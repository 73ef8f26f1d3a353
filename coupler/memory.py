"""The C library's allocator set to keep freed memory for the next window's arrays.

A coupling window works on whole-plate arrays (100 800 particles x 3 = 2.4 MB each on the
thesis's lattice) that numpy allocates and frees many times over. glibc serves blocks of that
size with ``mmap`` and gives them back with ``munmap`` on free (its threshold only adapts to
the first sizes it sees), so each new temporary is fresh pages that fault in one by one: on
this project's 2-core virtual machines ``np.abs(a - b)`` of two such arrays took 5.4 ms that
way, 0.8-1.0 ms from memory kept by the allocator. :func:`keep_freed_memory` raises glibc's
mmap threshold to its maximum (32 MiB) and its trim threshold to 256 MiB, the same as
``MALLOC_MMAP_THRESHOLD_=33554432 MALLOC_TRIM_THRESHOLD_=268435456`` in the environment: blocks
below 32 MiB come from the heap, and up to 256 MiB of freed heap stays with the process.
The coupler and the solid process call it at start; elsewhere (another C library) it does
nothing.
"""

from __future__ import annotations

import ctypes

__all__ = ["MMAP_THRESHOLD", "TRIM_THRESHOLD", "keep_freed_memory"]

MMAP_THRESHOLD = 32 << 20
"""Blocks at least this large [bytes] still come from ``mmap`` (glibc's largest setting)."""
TRIM_THRESHOLD = 256 << 20
"""Freed memory at the top of the heap kept before it is given back [bytes]."""

_M_TRIM_THRESHOLD = -1  # glibc's malloc.h
_M_MMAP_THRESHOLD = -3


def keep_freed_memory() -> bool:
    """Set the allocator's thresholds (see the module doc); True where glibc took them."""
    try:
        libc = ctypes.CDLL(None)
        mallopt = libc.mallopt
    except (OSError, AttributeError):
        return False
    mallopt.argtypes = [ctypes.c_int, ctypes.c_int]
    mallopt.restype = ctypes.c_int
    return bool(mallopt(_M_MMAP_THRESHOLD, MMAP_THRESHOLD)) and \
        bool(mallopt(_M_TRIM_THRESHOLD, TRIM_THRESHOLD))
