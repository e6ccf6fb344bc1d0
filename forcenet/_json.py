"""The one JSON conversion of forcenet: results, numpy values, paths and metadata.

:func:`jsonable` turns anything forcenet writes (result objects with ``to_dict``,
dataclasses, mappings, numpy arrays and scalars, sets, paths) into plain Python types;
:func:`dumps` writes it; :func:`default` is the same conversion as a ``default=`` hook of
:func:`json.dumps` for callers that keep their own ``json.dumps`` call.

Non-finite floats become ``None`` (``nonfinite="null"``, the default: strict JSON) or
stay as they are (``"keep"``, for metadata written with ``allow_nan=True``).
"""

from __future__ import annotations

import dataclasses
import json
import math
from collections.abc import Mapping
from pathlib import PurePath

import numpy as np

__all__ = ["default", "dumps", "jsonable"]


def jsonable(obj, *, nonfinite: str = "null", include_data: bool = False):
    """``obj`` as plain Python types (dict, list, str, int, float, bool, None).

    Parameters
    ----------
    obj : object
        A result (anything with ``to_dict()``), dataclass, mapping, sequence, numpy
        array or scalar, set, path, or a plain value.
    nonfinite : {"null", "keep"}
        Non-finite floats as None (strict JSON) or kept.
    include_data : bool
        Passed to ``to_dict(include_data=...)`` where a result takes it (raw arrays).

    Returns
    -------
    object
        Plain Python types only.

    Raises
    ------
    TypeError
        An object of a type none of the rules covers.
    ValueError
        ``nonfinite`` is neither "null" nor "keep".
    """
    if nonfinite not in ("null", "keep"):
        raise ValueError(f"nonfinite must be 'null' or 'keep', got {nonfinite!r}")

    def conv(v):
        if v is None or isinstance(v, (bool, str, int)):
            return v
        if isinstance(v, float):
            return None if nonfinite == "null" and not math.isfinite(v) else v
        if hasattr(v, "to_dict") and callable(v.to_dict) and not isinstance(v, type):
            try:
                return conv(v.to_dict(include_data=include_data))
            except TypeError:
                return conv(v.to_dict())
        if isinstance(v, np.ndarray):
            return conv(v.tolist())
        if isinstance(v, np.generic):
            return conv(v.item())
        if isinstance(v, Mapping):
            return {str(k): conv(x) for k, x in v.items()}
        if dataclasses.is_dataclass(v) and not isinstance(v, type):
            return {f.name: conv(getattr(v, f.name)) for f in dataclasses.fields(v)}
        if isinstance(v, (list, tuple)):
            return [conv(x) for x in v]
        if isinstance(v, (set, frozenset)):
            return sorted(conv(x) for x in v)
        if isinstance(v, PurePath):
            return str(v)
        raise TypeError(f"{type(v).__name__} is not JSON-serialisable")

    return conv(obj)


def default(obj):
    """``default=`` hook of :func:`json.dumps`: the conversion of :func:`jsonable`.

    Non-finite floats inside converted objects are kept (``json.dumps`` decides with
    its ``allow_nan``).

    Parameters
    ----------
    obj : object
        An object ``json`` cannot write itself.

    Returns
    -------
    object
        Plain Python types.
    """
    return jsonable(obj, nonfinite="keep")


def dumps(obj, *, nonfinite: str = "null", **kwargs) -> str:
    """``json.dumps(jsonable(obj))``: strict JSON unless ``nonfinite="keep"``.

    Parameters
    ----------
    obj : object
        See :func:`jsonable`.
    nonfinite : {"null", "keep"}
        See :func:`jsonable`; with "keep", NaN is written as ``NaN`` (not strict JSON).
    **kwargs
        Passed to :func:`json.dumps` (``indent``, ``sort_keys``, ...).

    Returns
    -------
    str
        The JSON text.
    """
    kwargs.setdefault("allow_nan", nonfinite == "keep")
    return json.dumps(jsonable(obj, nonfinite=nonfinite), **kwargs)
