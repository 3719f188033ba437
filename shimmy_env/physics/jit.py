"""Shared numba settings of the physics kernels, and the compiled-entry-point helper.

``JIT`` are the options of every physics kernel: ``fastmath={"contract"}`` (multiply-adds
may be fused, nothing else is reassociated: the results do not depend on the compiler's
other fast-math choices), an on-disk cache, no GIL, numpy's error model (a division by
zero gives inf/nan, which the bounds checks catch) and no bounds checking.
"""

from __future__ import annotations

from typing import Any

import numba as nb
from numba import types as nbtypes
from numba.extending import intrinsic

__all__ = ["JIT", "entry_point"]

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
