"""One decorator for the per-step kernels: plain Python when called from Python, compiled inline
when called from a numba-compiled loop.

``numba.extending.register_jitable`` leaves the function a normal Python function (the nodes
call it interpreted and compile nothing at start-up) and lets ``numba.njit`` code call it, so the
offline compiled closed loop (:mod:`gimbal_analysis.compiled_loop`) runs exactly these functions.
A kernel therefore sticks to what both run: scalars, ``math``, float64 arrays, no formatted
exceptions (validation with messages stays in the Python wrappers).
"""
from __future__ import annotations

from numba.extending import register_jitable

jitable = register_jitable

__all__ = ['jitable']
