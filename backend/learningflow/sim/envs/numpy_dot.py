"""The bits of numpy's 2-vector `np.dot` on this machine, reproduced in compiled code.

highway-env computes lane coordinates and closing speeds with `np.dot` of 2-vectors, which BLAS evaluates per
CPU: plain `x0*y0 + x1*y1` on some (measured on an Intel AVX-512 machine), `fma(x1, y1, x0*y0)` on others
(OpenBLAS's kernel on AMD EPYC). `DOT_ORDER` is found once at import by comparing numpy with both forms, and the
kernels' `dot2` follows it; when numpy matches neither, the batch is off and vehicles act through the stock
per-vehicle code (`DOT_ORDER` None).
"""

from __future__ import annotations

from fractions import Fraction

import numpy as np
from llvmlite import ir
from numba import njit, types
from numba.extending import intrinsic


@intrinsic
def fma(typingctx, a, b, c):
    """a * b + c rounded once (LLVM's fma intrinsic; numba has no math.fma on Python 3.11)."""

    def codegen(context, builder, signature, args):
        double = ir.DoubleType()
        fn = builder.module.declare_intrinsic("llvm.fma", [double], ir.FunctionType(double, [double] * 3))
        return builder.call(fn, args)

    return types.float64(types.float64, types.float64, types.float64), codegen


def _numpy_dot_order() -> str | None:
    """'plain' or 'fused' as numpy's np.dot of 2-vectors computes on this machine, None for anything else."""
    rng = np.random.default_rng(0)
    x, y = rng.uniform(-300, 300, (256, 2)), rng.uniform(-1, 1, (256, 2))
    dots = [float(np.dot(a, b)) for a, b in zip(x, y, strict=True)]
    plain = [a[0] * b[0] + a[1] * b[1] for a, b in zip(x, y, strict=True)]
    # fma(x1, y1, round(x0 y0)), computed exactly with fractions and rounded once
    fused = [float(Fraction(a[1]) * Fraction(b[1]) + Fraction(a[0] * b[0])) for a, b in zip(x, y, strict=True)]
    return "plain" if dots == plain else "fused" if dots == fused else None


DOT_ORDER = _numpy_dot_order()
_FUSED = DOT_ORDER == "fused"  # a compile-time constant of the kernels below


@njit(cache=True, error_model="numpy", nogil=True)
def dot2(x0, x1, y0, y1):
    """numpy's `np.dot((x0, x1), (y0, y1))`, bit for bit on this machine."""
    if _FUSED:
        return fma(x1, y1, x0 * y0)
    return x0 * y0 + x1 * y1
