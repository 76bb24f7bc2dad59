"""Numba settings shared by every compiled kernel of the model.

The batch simulator parallelises with plain threads over GIL-free (``nogil``) calls rather than
``parallel=True``: the same speed here, no parallel-backend compile (~8 s) and no thread-pool
spinning that slows other processes on a shared machine.

``cache=True`` keeps the machine code on disk (``__pycache__``) so only the first import on a
machine pays the compile; ``fastmath=False`` keeps results bit-for-bit reproducible (no
reassociation), which the fast-versus-dense and determinism tests rely on.
"""

from __future__ import annotations

from numba import njit

#: Decorator for serial kernels.
jit = njit(cache=True, fastmath=False, nogil=True, error_model="numpy")

__all__ = ["ijit", "jit"]

#: Decorator for small hot helpers: inlined at numba-IR level into their callers, which removes
#: the per-call reference counting of array arguments (~30 ns per array on this machine).
ijit = njit(cache=True, fastmath=False, nogil=True, error_model="numpy", inline="always")
