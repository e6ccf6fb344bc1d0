"""Variance pieces shared by the growth regressions (a module of shared helpers).

- ``_floor``: a standard error no smaller than the estimate's rounding error;
- ``_dyadic_variance``: the particle-clustered (dyadic) variance of a sum of per-contact
  scores, used by :func:`forcenet.growth.regression.fit_proportional` and the
  errors-in-variables fits of :mod:`forcenet.growth.errors_in_variables`.
"""

from __future__ import annotations

import numpy as np


def _floor(se, estimate) -> float:
    """A standard error no smaller than the rounding error of the estimate itself, so
    exact data (zero residuals) give a vanishing interval that still holds the truth."""
    return max(float(se), 64 * np.finfo(float).eps * abs(float(estimate)))


def _dyadic_variance(sc, pairs) -> tuple[float, int]:
    """Dyadic-robust variance ``sum_{c, d sharing >= 1 particle} s_c s_d`` of a sum of
    scores, and the number of distinct particles.

    ``sum_p S_p^2`` counts a pair of points once per particle they share, so the
    points with the same particle pair ``{i, j}`` (``i != j``) are counted twice;
    ``sum_{pairs} T_ij^2`` removes the excess. A point whose two ids are equal enters
    its particle once. With one point per pair the excess is ``sum_c s_c^2`` and is
    computed as such, so that case is the plain ``sum_p S_p^2 - sum_c s_c^2``.
    """
    n = sc.size
    ids, inv = np.unique(pairs, return_inverse=True)
    inv = inv.reshape(n, 2)
    two = inv[:, 0] != inv[:, 1]
    S = np.bincount(inv[:, 0], sc, ids.size) + np.bincount(inv[two, 1], sc[two], ids.size)
    key = np.sort(inv[two], axis=1)
    _, grp = np.unique(key[:, 0] * ids.size + key[:, 1], return_inverse=True)
    if grp.size == n and grp.max(initial=-1) == n - 1:
        excess = float(sc @ sc)
    else:
        T = np.bincount(grp.ravel(), sc[two])
        excess = float(T @ T)
    return float(S @ S) - excess, int(ids.size)
