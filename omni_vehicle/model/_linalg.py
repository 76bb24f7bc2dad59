"""Small dense solves for the compiled kernels (3 x 3, explicit, no allocation)."""

from __future__ import annotations

from ._jit import ijit


@ijit
def solve3(a00, a01, a02, a10, a11, a12, a20, a21, a22, b0, b1, b2):
    """Solve the 3 x 3 system ``A x = b`` by Gaussian elimination with partial pivoting.

    Returns ``(x0, x1, x2, ok)``; ``ok`` is False for a (numerically) singular matrix.
    """
    # Pivot column 0.
    m0 = abs(a00)
    m1 = abs(a10)
    m2 = abs(a20)
    if m1 > m0 and m1 >= m2:
        a00, a01, a02, b0, a10, a11, a12, b1 = a10, a11, a12, b1, a00, a01, a02, b0
    elif m2 > m0 and m2 > m1:
        a00, a01, a02, b0, a20, a21, a22, b2 = a20, a21, a22, b2, a00, a01, a02, b0
    scale = max(abs(a00), abs(a01), abs(a02), abs(a11), abs(a22), 1e-300)
    if abs(a00) <= 1e-14 * scale:
        return 0.0, 0.0, 0.0, False
    f1 = a10 / a00
    f2 = a20 / a00
    a11 -= f1 * a01
    a12 -= f1 * a02
    b1 -= f1 * b0
    a21 -= f2 * a01
    a22 -= f2 * a02
    b2 -= f2 * b0
    if abs(a21) > abs(a11):
        a11, a12, b1, a21, a22, b2 = a21, a22, b2, a11, a12, b1
    if abs(a11) <= 1e-14 * scale:
        return 0.0, 0.0, 0.0, False
    f = a21 / a11
    a22 -= f * a12
    b2 -= f * b1
    if abs(a22) <= 1e-14 * scale:
        return 0.0, 0.0, 0.0, False
    x2 = b2 / a22
    x1 = (b1 - a12 * x2) / a11
    x0 = (b0 - a01 * x1 - a02 * x2) / a00
    return x0, x1, x2, True
