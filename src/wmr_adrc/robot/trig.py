"""cos and sin of a heading at once, inlined into the compiled loops: :func:`cos_sin`.

Every compiled sample of the closed loop needs ``cos theta, sin theta`` of the heading
(the plant's first RK4 stage (24), the decoupling (14)-(17) of the law). numba lowers
``np.cos``/``np.sin`` of one angle to a call of libm's ``sincos``: about 20 ns, not
inlined, and every live floating-point register spilled around it (the x86-64 calling
convention saves none of them). :func:`cos_sin` is the classic fdlibm algorithm, inlined:
one Cody-Waite reduction by pi/2 (the three-part pi/2 of fdlibm's ``__ieee754_rem_pio2``,
valid here for ``|x| < 1e5``; beyond, and for NaN and inf, libm is called) and fdlibm's
minimax polynomials ``__kernel_sin`` and ``__kernel_cos`` on ``[-pi/4, pi/4]`` (both
with the reduction's tail), error below one ulp, as fdlibm's. Against glibc's correctly
rounded results it agrees bit for bit in about 96 % of angles and never differs by more
than one ulp (``tests/test_trig.py``); it is odd and even exactly, and exact at 0 and for
tiny angles.

The one rule: every compiled path that turns a heading into ``(cos, sin)`` for the
plant or a controller (the simulator kernel, ``controller_step``, the real-time API's
sample, the physics loop) calls this function, so they agree bit for bit.

Coefficients and reduction constants from FreeBSD msun (``k_sin.c``, ``k_cos.c``,
``e_rem_pio2.c``): "Copyright (C) 1993 by Sun Microsystems, Inc. All rights reserved.
Developed at SunSoft, a Sun Microsystems, Inc. business. Permission to use, copy,
modify, and distribute this software is freely granted, provided that this notice is
preserved."
"""

from __future__ import annotations

import numpy as np

from wmr_adrc.jit import njit

# __kernel_sin: sin(x) ~ x + S1 x^3 + ... + S6 x^13 on [-pi/4, pi/4]
_S1 = -1.66666666666666324348e-01
_S2 = 8.33333333332248946124e-03
_S3 = -1.98412698298579493134e-04
_S4 = 2.75573137070700676789e-06
_S5 = -2.50507602534068634195e-08
_S6 = 1.58969099521155010221e-10
# __kernel_cos: cos(x) ~ 1 - x^2/2 + C1 x^4 + ... + C6 x^14
_C1 = 4.16666666666666019037e-02
_C2 = -1.38888888888741095749e-03
_C3 = 2.48015872894767294178e-05
_C4 = -2.75573143513906633035e-07
_C5 = 2.08757232129817482790e-09
_C6 = -1.13596475577881948265e-11
# __ieee754_rem_pio2: 2/pi and pi/2 in parts (pio2_1 has 33 bits, so n pio2_1 is exact for |n| < 2^20)
_INVPIO2 = 6.36619772367581382433e-01
_PIO2_1 = 1.57079632673412561417e00
_PIO2_1T = 6.07710050650619224932e-11
_PIO2_2 = 6.07710050630396597660e-11
_PIO2_2T = 2.02226624879595063154e-21
_PIO2_3 = 2.02226624871116645580e-21
_PIO2_3T = 8.47842766036889956997e-32

#: |x| up to which :func:`cos_sin` reduces by itself (beyond: libm).
COS_SIN_MAX = 1.0e5
#: |x| below which sin x = x and cos x = 1 to the last bit (2^-27, as fdlibm).
_TINY = 7.450580596923828e-09


# The two polynomials are compiled once and called (LLVM inlines them, the same machine
# code); numba's IR inlining re-typed them at every cos_sin site of every kernel (issue 21).
@njit(cache=True, error_model="numpy")
def _kernel_sin(x: float, y: float) -> float:
    """fdlibm ``__kernel_sin(x, y, 1)``: sin(x + y), |x| <= pi/4, y the tail of x."""
    z = x * x
    w = z * z
    r = _S2 + z * (_S3 + z * _S4) + z * w * (_S5 + z * _S6)
    v = z * x
    return x - ((z * (0.5 * y - v * r) - y) - v * _S1)


@njit(cache=True, error_model="numpy")
def _kernel_cos(x: float, y: float) -> float:
    """fdlibm (FreeBSD) ``__kernel_cos(x, y)``: cos(x + y), |x| <= pi/4, y the tail of x."""
    z = x * x
    w = z * z
    r = z * (_C1 + z * (_C2 + z * _C3)) + w * w * (_C4 + z * (_C5 + z * _C6))
    hz = 0.5 * z
    w = 1.0 - hz
    return w + (((1.0 - w) - hz) + (z * r - x * y))


@njit(cache=True, inline="always")
def cos_sin(x: float) -> tuple[float, float]:
    """``(cos x, sin x)``, within one ulp (see the module docstring), in one inlined pass."""
    ax = abs(x)
    if ax < _TINY:  # also keeps the sign of -0.0 in sin
        return 1.0, x
    if not ax < COS_SIN_MAX:  # large, inf or NaN: libm
        return np.cos(x), np.sin(x)
    # x = n pi/2 + (y0 + y1), |y0| <= pi/4 (fdlibm's medium-size reduction)
    fn = np.rint(x * _INVPIO2)
    r = x - fn * _PIO2_1
    w = fn * _PIO2_1T
    y0 = r - w  # first round: pi/2 to 85 bits
    if abs(y0) < ax * 1.52587890625e-05:  # lost more than 16 bits to cancellation: 2nd round (118 bits)
        t = r
        w = fn * _PIO2_2
        r = t - w
        w = fn * _PIO2_2T - ((t - r) - w)
        y0 = r - w  # second round
        if abs(y0) < ax * 1.7763568394002505e-15:  # more than 49 bits: 3rd round (151 bits)
            t = r
            w = fn * _PIO2_3
            r = t - w
            w = fn * _PIO2_3T - ((t - r) - w)
            y0 = r - w  # third round
    y1 = (r - y0) - w
    s = _kernel_sin(y0, y1)
    c = _kernel_cos(y0, y1)
    q = int(fn) & 3
    if q == 0:
        return c, s
    if q == 1:
        return -s, c
    if q == 2:
        return -c, -s
    return s, -c


__all__ = ["COS_SIN_MAX", "cos_sin"]
