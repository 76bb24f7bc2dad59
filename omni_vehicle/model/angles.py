"""The one angle wrap of the model: angles to (-pi, pi].

Steering angles beta are kept in (-pi, pi] (``SimState.beta``, the plant's ``joint_states``);
:func:`wrap` is the rule, compiled so that the integrator's kernels inline it, and
:func:`wrap_angle` applies it to arrays from Python. An angle already in (-pi, pi] is returned
unchanged, bit for bit; -pi maps to pi (the interval is open at -pi), and so do all odd
multiples of pi.
"""

from __future__ import annotations

import math

import numpy as np

from ._jit import ijit, jit


@ijit
def wrap(a):
    """``a`` wrapped to (-pi, pi], rad (compiled scalar; ``a`` itself if already inside)."""
    if -math.pi < a <= math.pi:
        return a
    a -= 2.0 * math.pi * math.floor((a + math.pi) / (2.0 * math.pi))  # now in [-pi, pi)
    if a <= -math.pi:
        a += 2.0 * math.pi
    return a


@jit
def _wrap_kernel(a, out):
    for k in range(a.shape[0]):
        out[k] = wrap(a[k])


def wrap_angle(angle) -> np.ndarray:
    """Angles wrapped to (-pi, pi] (:func:`wrap`, element-wise).

    Parameters
    ----------
    angle : array_like, any shape
        Angles, rad (finite).

    Returns
    -------
    ndarray, same shape, float64
        ``angle + 2 pi k`` in (-pi, pi]; entries already inside are returned unchanged.
    """
    a = np.asarray(angle, dtype=np.float64)
    flat = np.ascontiguousarray(a.reshape(-1))
    out = np.empty_like(flat)
    _wrap_kernel(flat, out)
    return out.reshape(a.shape)
