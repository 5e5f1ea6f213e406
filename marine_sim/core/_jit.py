"""Optional numba JIT for the hot-path kernels, with a clean pure-Python fallback.

Kernels are written in the numba nopython subset (float64 arrays, floats, ints; no Python
objects) so one implementation serves both paths. Set ``MARINE_SIM_NO_JIT=1`` to force the
fallback (used by tests to check both paths agree).
"""
from __future__ import annotations

import os

JIT_ENABLED = False
if os.environ.get("MARINE_SIM_NO_JIT", "") not in ("1", "true", "yes"):
    try:  # numba is an optional accelerator, never a requirement
        import numba as _numba

        JIT_ENABLED = True
    except ImportError:  # pragma: no cover - exercised where numba is absent
        _numba = None


def jit(func=None, *, parallel: bool = False, inline: bool = False):
    """``numba.njit(cache=True)`` when numba is available, else identity.

    ``inline=True`` inlines a small kernel into its compiled callers at the numba IR level.
    """

    def wrap(f):
        if not JIT_ENABLED:
            return f
        return _numba.njit(cache=True, parallel=parallel,
                           inline="always" if inline else "never")(f)

    return wrap(func) if func is not None else wrap


# numba recognises its own prange object inside compiled functions; plain range otherwise.
prange = _numba.prange if JIT_ENABLED else range
