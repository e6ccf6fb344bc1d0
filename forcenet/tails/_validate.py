"""Input checks shared by :mod:`forcenet.tails`: family names, positive data, tail
thresholds. Private: the public names are re-exported by :mod:`forcenet.tails`.
"""

from __future__ import annotations

import math

import numpy as np

from forcenet.errors import DegenerateDataError, InputError, ShapeError

FAMILIES: tuple[str, ...] = (
    "exponential",
    "power_law",
    "truncated_power_law",
    "lognormal",
    "stretched_exponential",
    "gaussian",
)
MIN_TAIL = 10  # fewest points above xmin any fit accepts


def _as_positive(x, name: str = "x") -> np.ndarray:
    """Sorted float64 copy of ``x``; raises on empty, non-finite or non-positive data."""
    try:
        a = np.array(x, dtype=np.float64, copy=True).ravel()
    except (TypeError, ValueError) as exc:
        raise ShapeError(f"{name} cannot be converted to float64: {exc}") from None
    if a.size == 0:
        raise DegenerateDataError(f"{name} is empty; expected at least {MIN_TAIL} values")
    bad = ~np.isfinite(a)
    if bad.any():
        raise ShapeError(
            f"{name} contains {int(bad.sum())} non-finite value(s); expected finite numbers"
        )
    if (a <= 0).any():
        raise InputError(
            f"{name} contains {int((a <= 0).sum())} non-positive value(s) (min {a.min():g}); "
            "tail fits need strictly positive data (drop zero forces first)"
        )
    a.sort()
    a.setflags(write=False)
    return a


def _check_family(family: str) -> str:
    if family not in FAMILIES:
        raise InputError(f"family must be one of {', '.join(FAMILIES)}; got {family!r}")
    return family


def _tail_of(xs: np.ndarray, xmin: float, min_tail: int) -> np.ndarray:
    """Data ``>= xmin`` of the sorted ``xs``, with the threshold checks."""
    xmin = float(xmin)
    if not math.isfinite(xmin) or xmin <= 0:
        raise InputError(f"xmin must be a positive finite number, got {xmin!r}")
    if xmin > xs[-1]:
        raise InputError(
            f"xmin = {xmin:g} is above the largest value {xs[-1]:g}; expected a threshold "
            f"inside the data range [{xs[0]:g}, {xs[-1]:g}]"
        )
    tail = xs[np.searchsorted(xs, xmin, side="left") :]
    if tail.size < min_tail:
        raise DegenerateDataError(
            f"only {tail.size} value(s) >= xmin = {xmin:g}; expected at least {min_tail}"
        )
    if tail[0] == tail[-1]:
        raise DegenerateDataError(f"all {tail.size} values >= xmin = {xmin:g} are equal")
    return tail


def _ro(a) -> np.ndarray:
    a = np.array(a, dtype=np.float64, copy=True)
    a.setflags(write=False)
    return a


def _check_n_boot(n_boot, name: str) -> None:
    if isinstance(n_boot, bool) or not isinstance(n_boot, int | np.integer) or n_boot < 0:
        raise InputError(f"{name} must be an integer >= 0 (bootstrap replicates), got {n_boot!r}")
