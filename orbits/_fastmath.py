"""Branch-free scalar math for numba kernels that LLVM can vectorise (SIMD).

numba lowers ``math.sin``/``math.cos``/``np.cbrt`` to calls into libm, which stop LLVM
from vectorising a loop. The functions here are plain arithmetic with selects, so a
``prange`` loop that uses them compiles to AVX2/AVX-512 code. They are tested against
numpy in ``tests/test_orbits_fastmath.py`` (``sincos`` within 1 ulp on [-2pi, 2pi], or
1e-25 absolute next to the zeros of sin and cos,
``cbrt`` within 1e-15 relative on [1e-55, 1e55]).

All functions are ``numba.njit(inline="always")`` scalar helpers: float64 in, float64 out.
"""

from __future__ import annotations

import math

import numba

_JIT = dict(inline="always", error_model="numpy", fastmath=False)

# pi/2 split so that k * PIO2_HI is exact for |k| < 2**20 (fdlibm's pio2_1, pio2_1t).
PIO2_HI = 1.57079632673412561417e00
PIO2_LO = 6.07710050650619224932e-11
TWO_OVER_PI = 6.36619772367581382433e-01

# 2 pi split the same way (4 * pio2_1, 4 * pio2_1t), for reducing angles to [-pi, pi).
TWO_PI_HI = 4.0 * PIO2_HI
TWO_PI_LO = 4.0 * PIO2_LO
INV_TWO_PI = 0.5 / math.pi

# fdlibm __kernel_sin / __kernel_cos minimax coefficients on [-pi/4, pi/4].
_S1 = -1.66666666666666324348e-01
_S2 = 8.33333333332248946124e-03
_S3 = -1.98412698298579493134e-04
_S4 = 2.75573137070700676789e-06
_S5 = -2.50507602534068634195e-08
_S6 = 1.58969099521155010221e-10
_C1 = 4.16666666666666019037e-02
_C2 = -1.38888888888741095749e-03
_C3 = 2.48015872894767294178e-05
_C4 = -2.75573143513906633035e-07
_C5 = 2.08757232129817482790e-09
_C6 = -1.13596475577881948265e-11


@numba.njit(**_JIT)
def sincos(x):
    """(sin x, cos x) for |x| <= ~2pi, within 1 ulp or 1e-25 absolute (next to the zeros,
    where pi/2 is known to 86 bits only); accuracy degrades slowly for larger |x|.

    Reduction x = k pi/2 + y with |y| <= pi/4 (Cody-Waite, two-part pi/2), fdlibm
    kernels on y, then the quadrant is chosen with selects (no branches).
    """
    k = math.floor(x * TWO_OVER_PI + 0.5)
    y = (x - k * PIO2_HI) - k * PIO2_LO
    z = y * y
    sy = y + z * y * (_S1 + z * (_S2 + z * (_S3 + z * (_S4 + z * (_S5 + z * _S6)))))
    rc = z * (_C1 + z * (_C2 + z * (_C3 + z * (_C4 + z * (_C5 + z * _C6)))))
    hz = 0.5 * z
    w = 1.0 - hz
    cy = w + (((1.0 - w) - hz) + z * rc)
    # quadrant q = k mod 4 in {0, 1, 2, 3}
    q = k - 4.0 * math.floor(k * 0.25)
    odd = (q == 1.0) | (q == 3.0)
    s = cy if odd else sy
    c = sy if odd else cy
    s = -s if q >= 2.0 else s
    c = -c if (q == 1.0) | (q == 2.0) else c
    return s, c


@numba.njit(**_JIT)
def cbrt(x):
    """Cube root of x > 0, within 1e-15 relative for 2**-192 <= x < 2**192.

    Exact power-of-8 scaling by selects to [1, 8), a quadratic seed (5 % error) and
    three Halley steps (cubic convergence). Outside the range the result is only
    approximate; callers that need it exact must check (the Kepler kernel checks its
    residual, so it does not).
    """
    sc = 1.0
    if x < 2.0**-96:
        x *= 2.0**96
        sc *= 2.0**-32
    if x < 2.0**-48:
        x *= 2.0**48
        sc *= 2.0**-16
    if x < 2.0**-24:
        x *= 2.0**24
        sc *= 2.0**-8
    if x < 2.0**-12:
        x *= 2.0**12
        sc *= 2.0**-4
    if x < 2.0**-6:
        x *= 2.0**6
        sc *= 2.0**-2
    if x < 2.0**-3:
        x *= 2.0**3
        sc *= 0.5
    if x < 1.0:
        x *= 8.0
        sc *= 0.5
    if x >= 2.0**96:
        x *= 2.0**-96
        sc *= 2.0**32
    if x >= 2.0**48:
        x *= 2.0**-48
        sc *= 2.0**16
    if x >= 2.0**24:
        x *= 2.0**-24
        sc *= 2.0**8
    if x >= 2.0**12:
        x *= 2.0**-12
        sc *= 2.0**4
    if x >= 2.0**6:
        x *= 2.0**-6
        sc *= 2.0**2
    if x >= 8.0:
        x *= 0.125
        sc *= 2.0
    y = 0.82069691 + x * (0.23747383 - 0.01159721 * x)
    for _ in range(3):
        y3 = y * y * y
        y = y * (y3 + 2.0 * x) / (2.0 * y3 + x)
    return y * sc


_X3 = 1.0 / 6.0
_X5 = 1.0 / 120.0
_X7 = 1.0 / 5040.0
_X9 = 1.0 / 362880.0
_X11 = 1.0 / 39916800.0
_X13 = 1.0 / 6227020800.0


@numba.njit(**_JIT)
def x_minus_sin(x):
    """x - sin(x) without cancellation for |x| < 0.25 (Taylor series to x**13).

    Relative error about 1e-16 on |x| < 0.25 (first neglected term 3e-19 relative);
    do not use for larger |x|.
    """
    z = x * x
    return x * z * (_X3 - z * (_X5 - z * (_X7 - z * (_X9 - z * (_X11 - z * _X13)))))


@numba.njit(**_JIT)
def reduce_angle(x):
    """(x reduced to about [-pi, pi), k) with x = reduced + 2 pi k; k a float integer."""
    k = math.floor(x * INV_TWO_PI + 0.5)
    return (x - k * TWO_PI_HI) - k * TWO_PI_LO, k
