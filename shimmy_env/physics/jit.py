"""Shared numba settings of the physics kernels, and the compiled-entry-point helper.

``JIT`` are the options of every physics kernel: ``fastmath={"contract"}`` (multiply-adds
may be fused, nothing else is reassociated: the results do not depend on the compiler's
other fast-math choices), an on-disk cache, no GIL, numpy's error model (a division by
zero gives inf/nan, which the bounds checks catch) and no bounds checking.

On-disk cache and the split into modules: numba invalidates a cached kernel when *its
own* source file changes, not when a function it inlines from another file does, so an
edit of :mod:`.newmark` would leave the kernels of :mod:`.drivers` stale.  The physics
therefore registers a cache locator whose source stamp covers every kernel source of
the package (``_KERNEL_SOURCES``, paths relative to this directory; a kernel in a subpackage
such as :mod:`.lco` is stamped the same way): any edit of them recompiles every physics
kernel.  (It
uses numba's cache-locator hook, ``numba.core.caching``; if that changes, the physics
falls back to numba's own locators, i.e. per-file invalidation.)
"""

from __future__ import annotations

import hashlib
import os
from typing import Any

import numba as nb
from numba import types as nbtypes
from numba.extending import intrinsic

__all__ = ["JIT", "entry_point"]

#: Source files of the physics whose functions the cached kernels compile (and inline), relative
#: to this directory (the limit-cycle code, ``lco/``, is numpy / scipy: no kernel, nothing inlined).
_KERNEL_SOURCES = ("jit.py", "layout.py", "model.py", "newmark.py", "drivers.py")
_HERE = os.path.dirname(os.path.abspath(__file__))


def _kernel_sources_stamp() -> bytes:
    """sha256 over the kernel sources' contents (the physics kernels' cache stamp)."""
    h = hashlib.sha256()
    for name in _KERNEL_SOURCES:
        with open(os.path.join(_HERE, name), "rb") as f:
            h.update(f.read())
    return h.digest()


def _install_cache_locators() -> bool:
    """Put the physics' cache locators first in numba's list; False if numba lacks the hook."""
    try:
        from numba.core import caching
    except ImportError:  # pragma: no cover
        return False
    names = ("UserProvidedCacheLocator", "InTreeCacheLocator", "UserWideCacheLocator")  # numba's order
    bases = [getattr(caching, n, None) for n in names]
    impl = getattr(caching, "CacheImpl", None)
    if impl is None or not isinstance(getattr(impl, "_locator_classes", None), list) or None in bases:
        return False  # pragma: no cover - numba's internals changed

    def make(base: Any) -> Any:
        class _PhysicsLocator(base):  # type: ignore[misc, valid-type]
            """numba's locator for the physics' files, stamped with all kernel sources."""

            def get_source_stamp(self) -> Any:
                return (super().get_source_stamp(), _kernel_sources_stamp())

            @classmethod
            def from_function(cls, py_func: Any, py_file: str) -> Any:
                if os.path.commonpath([_HERE, os.path.abspath(py_file)]) != _HERE:
                    return None  # not a physics file (the physics' subpackages included)
                return super().from_function(py_func, py_file)

        _PhysicsLocator.__name__ = _PhysicsLocator.__qualname__ = "Physics" + base.__name__
        return _PhysicsLocator

    mine = [make(b) for b in bases]
    impl._locator_classes[:0] = [c for c in mine
                                 if c.__name__ not in {k.__name__ for k in impl._locator_classes}]
    return True


_install_cache_locators()

#: numba options of every physics kernel.
JIT: dict[str, Any] = {"fastmath": {"contract"}, "cache": True, "nogil": True, "error_model": "numpy",
                       "boundscheck": False}

#: LLVM function attribute that lets the block driver's loops use 512-bit vectors.
_WIDE_VECTORS_ATTR = '"prefer-vector-width"="512"'


@intrinsic
def _prefer_wide_vectors(typingctx):  # type: ignore[no-untyped-def]
    """Mark the enclosing compiled function ``"prefer-vector-width"="512"``.

    LLVM's x86 cost model defaults to 256-bit vectors even on AVX-512 CPUs (a tuning
    choice against the clock drop of older Xeons); the block driver's substep loop is
    pure double-precision arithmetic on L1-resident rows, which runs markedly faster 8 wide
    than 4 wide on this project's benchmark machine.  This is what clang's
    ``-mprefer-vector-width=512`` does, per function, so the rest of a program's numba code
    keeps numba's defaults.  On CPUs without AVX-512 the attribute has no effect, and if
    llvmlite stops accepting it the call is a no-op (results are the same either way:
    only the vector width of independent per-element lanes changes).  Private to the
    physics.
    """
    sig = nbtypes.void()

    def codegen(context, builder, signature, args):  # type: ignore[no-untyped-def]
        try:  # llvmlite's FunctionAttributes accepts only enum attributes through .add()
            set.add(builder.function.attributes, _WIDE_VECTORS_ATTR)
        except Exception:  # noqa: BLE001 - an optimisation hint only  # pragma: no cover
            pass
        return context.get_dummy_value()

    return sig, codegen


@intrinsic
def _never_inline(typingctx):  # type: ignore[no-untyped-def]
    """Mark the enclosing compiled function ``noinline`` (LLVM function attribute).

    For a kernel that must be one piece of machine code for all its callers: LLVM would
    otherwise inline it into each caller and optimise each copy in its own context (the
    block driver's pass, :func:`shimmy_env.physics.drivers._block_pass`, which the window
    loop and the failure replay both call).  Private to the physics.
    """
    sig = nbtypes.void()

    def codegen(context, builder, signature, args):  # type: ignore[no-untyped-def]
        builder.function.attributes.add("noinline")
        return context.get_dummy_value()

    return sig, codegen


def entry_point(kernel: Any, args: tuple[Any, ...]) -> Any:
    """The compiled entry point of a numba dispatcher for the types of ``args``.

    Calling it skips the dispatcher's per-call type resolution; the caller must always
    pass arguments of exactly these types.  Falls back to the dispatcher itself.

    Parameters
    ----------
    kernel : numba dispatcher
        An ``@njit`` function.
    args : tuple
        Example arguments; their numba types select (and compile) the overload.

    Returns
    -------
    callable
        The overload's entry point, or ``kernel`` if numba's internals changed.
    """
    try:
        sig = tuple(nb.typeof(a) for a in args)
        kernel.compile(sig)
        return kernel.overloads[sig].entry_point
    except Exception:  # pragma: no cover - numba internals changed: use the dispatcher
        return kernel
