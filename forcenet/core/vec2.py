"""2D vector arithmetic that gives the same bits on every CPU.

numpy chooses its loops by CPU when it is imported, and some of them round
differently on AVX-512, AVX2 and baseline machines: the transcendental ufuncs
(``hypot``, ``power``, ``exp``, ...), BLAS (``dot``, ``@``, ``np.linalg``) and the
SIMD sum-of-products kernels of ``einsum``. The functions here use only
correctly rounded element-wise operations (``+ - * /``, ``sqrt``) and numpy's
pairwise ``sum``, whose order does not depend on the SIMD width, so the state of a
simulation and everything it writes to a file is the same on every machine. The
rule for which layer may use what is in ``docs/architecture.md``.

All functions take ``(M, 2)`` arrays of float64 (rows are vectors).
"""

from __future__ import annotations

import numpy as np

__all__ = ["norm", "hypot", "row_dot", "outer_sum", "transform"]


def hypot(x, y) -> np.ndarray:
    """``sqrt(x^2 + y^2)`` element-wise (no overflow guard: values are physical sizes).

    Parameters
    ----------
    x, y : array_like
        Components (broadcast together).

    Returns
    -------
    numpy.ndarray
        The lengths, float64.

    Examples
    --------
    >>> hypot(np.array([3.0]), np.array([4.0])).tolist()
    [5.0]
    """
    x = np.asarray(x, np.float64)
    y = np.asarray(y, np.float64)
    return np.sqrt(x * x + y * y)


def norm(v) -> np.ndarray:
    """Length of each row of an ``(M, 2)`` array.

    Parameters
    ----------
    v : (M, 2) array_like
        Vectors, one per row.

    Returns
    -------
    (M,) numpy.ndarray
        Their lengths.

    Examples
    --------
    >>> norm(np.array([[3.0, 4.0], [0.0, 2.0]])).tolist()
    [5.0, 2.0]
    """
    v = np.asarray(v, np.float64)
    return hypot(v[:, 0], v[:, 1])


def row_dot(a, b) -> np.ndarray:
    """Row-wise dot product ``a[c, 0] b[c, 0] + a[c, 1] b[c, 1]``.

    Parameters
    ----------
    a, b : (M, 2) array_like
        Vectors, one per row.

    Returns
    -------
    (M,) numpy.ndarray
        One dot product per row.

    Examples
    --------
    >>> row_dot(np.array([[1.0, 2.0]]), np.array([[3.0, 4.0]])).tolist()
    [11.0]
    """
    a = np.asarray(a, np.float64)
    b = np.asarray(b, np.float64)
    return a[:, 0] * b[:, 0] + a[:, 1] * b[:, 1]


def outer_sum(a, b) -> np.ndarray:
    """``sum_c a[c, k] b[c, l]`` as a ``(2, 2)`` array (e.g. the Love-Weber sum).

    Each entry is numpy's pairwise ``sum`` of the element-wise products, whose order
    of additions does not depend on the CPU (``einsum`` and ``a.T @ b`` do).

    Parameters
    ----------
    a, b : (M, 2) array_like
        Vectors, one per row (e.g. branch vectors and contact forces).

    Returns
    -------
    (2, 2) numpy.ndarray
        The sum of outer products (zeros for M = 0).

    Examples
    --------
    >>> outer_sum(np.array([[1.0, 0.0], [0.0, 2.0]]), np.array([[2.0, 0.0], [0.0, 1.0]])).tolist()
    [[2.0, 0.0], [0.0, 2.0]]
    """
    a = np.asarray(a, np.float64)
    b = np.asarray(b, np.float64)
    out = np.empty((2, 2))
    for k in range(2):
        for m in range(2):
            out[k, m] = np.sum(a[:, k] * b[:, m]) if len(a) else 0.0
    return out


def transform(m, v) -> np.ndarray:
    """Each row of ``v`` mapped by the 2x2 matrix ``m``: ``v @ m.T``, written out.

    Parameters
    ----------
    m : (2, 2) array_like
        The matrix.
    v : (M, 2) array_like
        Vectors, one per row.

    Returns
    -------
    (M, 2) numpy.ndarray
        ``m @ v[c]`` for every row ``c``.

    Examples
    --------
    >>> transform(np.array([[0.0, -1.0], [1.0, 0.0]]), np.array([[1.0, 0.0]])).tolist()
    [[0.0, 1.0]]
    """
    m = np.asarray(m, np.float64)
    v = np.asarray(v, np.float64)
    out = np.empty((len(v), 2))
    out[:, 0] = m[0, 0] * v[:, 0] + m[0, 1] * v[:, 1]
    out[:, 1] = m[1, 0] * v[:, 0] + m[1, 1] * v[:, 1]
    return out
