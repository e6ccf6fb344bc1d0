"""Helpers shared by the growth modules (a module of shared pieces, hence the underscore).

- ``_Result``: ``to_dict()`` of the frozen result dataclasses (raw arrays only on
  request), with ``_jsonable`` and the ``_data`` field marker; ``to_dataframe()``; a
  one-line ``repr`` and a notebook display from ``summary()``;
- formatting (``_ci_text``, ``_pct``) and validation (``_check_alpha``: a confidence
  level, ``_check_which``: the force measure);
- the principal frame of a 2D stress (:func:`principal_frame`, public, re-exported by
  :mod:`forcenet.growth`) and its option parsing (``_frame_for``, ``_angle_label``);
- ``_pairs``: particle ids of selected contacts for the dyadic intervals.

Nothing here imports another growth module, so :mod:`forcenet.growth.regression`,
:mod:`forcenet.growth.twostate` and :mod:`forcenet.growth.path` all import downward.
"""

from __future__ import annotations

import math
from dataclasses import field, fields

import numpy as np

from forcenet._json import jsonable
from forcenet._results import Result
from forcenet._tables import flatten
from forcenet._tables import pandas as _pandas
from forcenet.core.snapshot import Snapshot
from forcenet.errors import InputError

__all__ = ["principal_frame"]


# ---------------------------------------------------------------------------------------
# JSON helpers shared by the result objects
def _jsonable(v, include_data: bool = False):
    return jsonable(v, include_data=include_data)


def _data(**kw):
    """A dataclass field holding raw per-contact arrays (left out of to_dict)."""
    return field(repr=False, metadata={"data": True}, **kw)


class _Result(Result):
    """to_dict() and to_dataframe() for frozen result dataclasses; raw arrays only on
    request; a one-line repr and a notebook display from summary()."""

    def to_dict(self, include_data: bool = False) -> dict:
        """The result as a JSON-ready dict (nested results as dicts, arrays as lists).

        Parameters
        ----------
        include_data : bool, default False
            Also include the raw per-contact arrays (large).

        Returns
        -------
        dict
            Plain Python types only, as written to JSON files.
        """
        out = {}
        for f in fields(self):
            if f.metadata.get("data") and not include_data:
                continue
            out[f.name] = _jsonable(getattr(self, f.name), include_data)
        return out

    def to_dataframe(self, rows: str | None = None):
        """The result as a pandas DataFrame (needs pandas).

        Parameters
        ----------
        rows : str, optional
            None (default): one row, :meth:`to_dict` flattened (nested keys joined by
            ``.``, intervals as ``ci_lo`` / ``ci_hi``, other lists as ``.0``, ``.1``,
            ...). The name of a field holding a sequence of results (``"points"`` or
            ``"states"`` of a path, ``"directions"`` of Eq. 6, ``"fits"``): one row per
            element, each flattened the same way.

        Returns
        -------
        pandas.DataFrame
            Plain columns of numbers and strings.

        Raises
        ------
        InputError
            If ``rows`` is not a field holding a sequence of results.
        ImportError
            If pandas is not installed.
        """
        pd = _pandas()
        if rows is None:
            return pd.DataFrame([flatten(self.to_dict())])
        names = [
            f.name
            for f in fields(self)
            if isinstance(getattr(self, f.name), (list, tuple))
            and getattr(self, f.name)
            and all(hasattr(x, "to_dict") for x in getattr(self, f.name))
        ]
        if rows not in names:
            raise InputError(
                f"rows must be None or a field of {type(self).__name__} holding results "
                f"({', '.join(names) or 'none here'}), got {rows!r}"
            )
        return pd.DataFrame([flatten(_jsonable(x)) for x in getattr(self, rows)])


def _ci_text(ci, digits=4) -> str:
    return f"[{ci[0]:.{digits}g}, {ci[1]:.{digits}g}]"


def _pct(alpha: float) -> str:
    return f"{100 * (1 - alpha):g}%"


def _check_alpha(alpha) -> float:
    a = float(alpha)
    if not 0.0 < a < 1.0:
        raise InputError(f"alpha must lie in (0, 1), got {alpha!r}")
    return a


def _verdict(ci, slope, prediction, alpha, what="slope") -> str:
    pc = _pct(alpha)
    if ci[0] <= prediction <= ci[1]:
        return f"consistent with {what} {prediction:g} at {pc} (HC3 CI {_ci_text(ci)})"
    return (
        f"{what} {prediction:g} rejected at {pc}: estimate {slope:.4g}, "
        f"HC3 CI {_ci_text(ci)} excludes it"
    )


# ---------------------------------------------------------------------------------------
# Shared by the two-state tests and the trajectory analyses
_WHICH = ("total", "normal")


def _check_which(which) -> str:
    if which not in _WHICH:
        raise InputError(f"which must be 'total' or 'normal', got {which!r}")
    return which


def _pairs(snapshot: Snapshot, index) -> np.ndarray:
    """(n, 2) particle ids of the selected contacts, for the dyadic intervals."""
    c = snapshot.contacts
    return np.column_stack([c.i[index], c.j[index]])


def principal_frame(stress, increment=None, *, rtol: float = 1e-6):
    """Principal directions of a 2D stress, ordered (most x-like, most y-like).

    Parameters
    ----------
    stress : (2, 2) array_like, N/m
    increment : (2, 2) array_like, N/m, optional
        Used for the frame when ``stress`` is isotropic within ``rtol`` (its
        eigenvectors are then arbitrary); if both are isotropic, x and y are used.
    rtol : float

    Returns
    -------
    frame : (2, 2) ndarray
        Orthonormal columns ``e_1, e_2``.
    source : str
        ``"stress"``, ``"increment"`` or ``"axes"``.

    Raises
    ------
    InputError
        If an argument has the wrong type or value (the message names it and what was
        expected).

    Examples
    --------
    >>> e, src = principal_frame([[1.0, 0.0], [0.0, 2.0]])
    >>> e.tolist(), src
    ([[1.0, 0.0], [0.0, 1.0]], 'stress')
    """
    s = np.asarray(stress, dtype=np.float64)
    if s.shape != (2, 2) or not np.all(np.isfinite(s)):
        raise InputError(f"stress must be a finite (2, 2) array, got shape {s.shape}")

    def frame_of(t):
        t = 0.5 * (t + t.T)
        w, v = np.linalg.eigh(t)
        scale = max(abs(w).max(), 1e-300)
        if w[1] - w[0] <= rtol * scale:
            return None
        if abs(v[0, 0]) < abs(v[0, 1]):
            v = v[:, ::-1]
        for k in range(2):
            if v[np.argmax(np.abs(v[:, k])), k] < 0:
                v[:, k] *= -1
        return v

    e = frame_of(s)
    if e is not None:
        return e, "stress"
    if increment is not None:
        e = frame_of(np.asarray(increment, dtype=np.float64))
        if e is not None:
            return e, "increment"
    return np.eye(2), "axes"


def _angle_label(v, k):
    # an axis, not a vector: fold into (-45, 135] so x-like axes read ~0 and y-like ~90
    ang = math.degrees(math.atan2(v[1], v[0])) % 180.0
    if ang > 135.0:
        ang -= 180.0
    if abs(ang) <= 10:
        return "x", ang
    if abs(ang - 90) <= 10:
        return "y", ang
    return f"e{k + 1}", ang


def _frame_for(frame, s0, ds):
    """Principal frame (columns) and a description, for Eq. 6 (see deviatoric_growth)."""
    names = {"stress": "reference stress", "increment": "stress increment"}
    if isinstance(frame, str):
        if frame == "mean":
            e, src = principal_frame(s0 + 0.5 * ds, ds)
            return e, {"stress": "mean stress of the two states"}.get(src, names.get(src, src))
        if frame == "stress":
            e, src = principal_frame(s0, ds)
            return e, names.get(src, src)
        if frame == "increment":
            e, src = principal_frame(ds, s0)
            return e, {"stress": "stress increment", "increment": "reference stress"}.get(src, src)
        if frame == "axes":
            return np.eye(2), "x-y axes"
        raise InputError(
            f"frame must be 'mean', 'stress', 'increment', 'axes' or a (2, 2) array, got {frame!r}"
        )
    e = np.asarray(frame, dtype=np.float64)
    if e.shape != (2, 2) or not np.allclose(e.T @ e, np.eye(2), rtol=0, atol=1e-9):
        raise InputError("frame must have orthonormal columns, shape (2, 2)")
    return e, "given frame"
