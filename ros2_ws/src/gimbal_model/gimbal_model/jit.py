"""The per-step kernels: one source, run interpreted or compiled with numba.

``jitable`` (``numba.extending.register_jitable``) leaves a function a normal Python function and
lets ``numba.njit`` code call it, so the offline compiled closed loop
(:mod:`gimbal_loop.compiled_loop`) and the nodes run exactly the same functions. A kernel
therefore sticks to what both run: scalars, ``math``, float64 arrays, no formatted exceptions
(validation with messages stays in the Python wrappers).

:func:`kernel` gives the form the callers use: the compiled dispatcher (default) or the plain
function (``GIMBAL_KERNELS=interpreted``). Compiled code is cached on disk in
:func:`kernel_cache_dir`, keyed by a hash of every source file of the packages that hold
kernels: numba's own cache check looks only at the decorated function's file, so an edited
kernel in another module would otherwise be served stale. A package says that it holds kernels
by installing the ament index resource ``gimbal_kernels`` (its ``setup.py``), so this module
names no package above it; without an ament index (sources run in place) nothing is cached. The
first call of a kernel in a fresh cache compiles it (seconds);
``python -m gimbal_loop.warm_kernels`` (run by the bootstrap) fills the cache.
"""
from __future__ import annotations

import hashlib
import importlib.util
import os

import numba
from numba import njit
from numba.extending import register_jitable

from .checks import require_one_of

jitable = register_jitable

#: The ament index resource type of the packages whose sources hold kernels.
KERNEL_RESOURCE_TYPE = 'gimbal_kernels'
KERNEL_MODES = ('compiled', 'interpreted')

_cache_dir = None
_compiled = {}


def kernel_mode() -> str:
    """``GIMBAL_KERNELS``: ``compiled`` (default) or ``interpreted``."""
    mode = os.environ.get('GIMBAL_KERNELS', 'compiled')
    require_one_of('GIMBAL_KERNELS', mode, KERNEL_MODES, ValueError)
    return mode


def kernel_packages() -> tuple[str, ...]:
    """The packages that registered :data:`KERNEL_RESOURCE_TYPE` in the ament index (sorted);
    empty without an ament index."""
    try:
        from ament_index_python.packages import get_resources
        return tuple(sorted(get_resources(KERNEL_RESOURCE_TYPE)))
    except Exception:  # noqa: BLE001 - no ament index (AMENT_PREFIX_PATH unset)
        return ()


def kernel_cache_dir() -> str | None:
    """``$GIMBAL_NUMBA_CACHE`` (default ``~/.cache/gimbal_servo/numba``) / hash of the sources of
    :func:`kernel_packages`; ``None`` (no cache) when no package registered."""
    global _cache_dir
    if _cache_dir is None:
        packages = kernel_packages()
        if not packages:
            _cache_dir = ''
            return None
        digest = hashlib.sha256(numba.__version__.encode())
        for pkg in packages:
            spec = importlib.util.find_spec(pkg)
            if spec is None or not spec.submodule_search_locations:
                continue
            for root in spec.submodule_search_locations:
                for dirpath, dirnames, filenames in sorted(os.walk(root)):
                    dirnames.sort()
                    for name in sorted(filenames):
                        if name.endswith('.py'):
                            with open(os.path.join(dirpath, name), 'rb') as f:
                                digest.update(name.encode() + f.read())
        base = os.environ.get('GIMBAL_NUMBA_CACHE') or os.path.join(
            os.path.expanduser('~'), '.cache', 'gimbal_servo', 'numba')
        _cache_dir = os.path.join(base, digest.hexdigest()[:16])
    return _cache_dir or None


def compiled(fn):
    """``numba.njit(cache=True)`` of ``fn`` with the cache in :func:`kernel_cache_dir`.

    One dispatcher per function (compiles lazily, per argument-type signature).
    """
    dispatcher = _compiled.get(fn)
    if dispatcher is None and kernel_cache_dir() is None:
        dispatcher = _compiled[fn] = njit(cache=False)(fn)  # sources in place: never stale
    if dispatcher is None:
        previous = numba.config.CACHE_DIR
        numba.config.CACHE_DIR = kernel_cache_dir()
        try:
            dispatcher = _compiled[fn] = njit(cache=True)(fn)
        finally:
            numba.config.CACHE_DIR = previous
    return dispatcher


def kernel(fn):
    """The form of kernel ``fn`` to call: :func:`compiled` or ``fn`` itself
    (:func:`kernel_mode`)."""
    return compiled(fn) if kernel_mode() == 'compiled' else fn


def fixed_type_kernel(fn, *example_args):
    """Kernel ``fn`` for a call site that builds every argument itself, with the types of
    ``example_args`` (the same dtype, dimensions and layout of each array, the same scalar
    kinds, the same named-tuple types) on every call: compiled, the entry point of that one
    signature, found (or compiled, or loaded from the cache) here, not on every call; otherwise
    ``fn`` itself.

    The dispatcher of :func:`kernel` works out the type of every argument on every call, and a
    named tuple of some thirty arrays (a plant's or an IMU's settings and state) costs it about
    5 us; the entry point only unboxes them. It does not check them either: an argument of
    another type is read as the signature's type, so only call sites that convert their
    arguments (``np.array(x, dtype=float)``, ``float(t)``) may use this.
    """
    dispatcher = kernel(fn)
    if dispatcher is fn:
        return fn
    return dispatcher.compile(tuple(numba.typeof(a) for a in example_args))


__all__ = ['jitable', 'compiled', 'kernel', 'fixed_type_kernel', 'kernel_mode',
           'kernel_cache_dir', 'kernel_packages']
