"""Array validation shared by the containers (converts once, copies, freezes)."""

from __future__ import annotations

import numpy as np

from forcenet.errors import ShapeError


def array(value, name: str, shape: tuple, dtype=np.float64, finite: bool = True) -> np.ndarray:
    """Return a read-only copy of ``value`` as ``dtype`` with the given shape.

    ``shape`` entries may be ``None`` (any length). Raises ShapeError naming ``name``.
    """
    try:
        a = np.array(value, dtype=dtype, copy=True)
    except (TypeError, ValueError) as exc:
        raise ShapeError(f"{name} cannot be converted to {np.dtype(dtype).name}: {exc}") from None
    if a.ndim != len(shape) or any(s is not None and s != n for s, n in zip(shape, a.shape)):
        want = "(" + ", ".join("*" if s is None else str(s) for s in shape) + ")"
        raise ShapeError(f"{name} must have shape {want}, got {a.shape}")
    if finite and a.dtype.kind == "f" and not np.all(np.isfinite(a)):
        bad = int(np.count_nonzero(~np.isfinite(a)))
        raise ShapeError(f"{name} contains {bad} non-finite value(s); expected finite numbers")
    a.setflags(write=False)
    return a
