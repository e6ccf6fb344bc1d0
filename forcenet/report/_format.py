"""Number handling every part of a report shares (a shared module, hence the underscore).

Each float of a report is rounded once to :data:`SIG_DIGITS` significant digits
(``_num``, ``_clean``) and printed with exactly those digits (:func:`fmt`, ``_fmt_ci``),
so the numbers in ``report.md`` equal those in ``report.json`` (pressures and stresses,
stored in N/m, are shown in :data:`PRESSURE_UNIT` by :func:`_kn`, the same digits). The
verdict marks (:func:`_agreement`, :func:`_mark`) and section ids (:func:`_slug`) are
shared by the two renderers too.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np

__all__ = ["SIG_DIGITS", "fmt", "fmt_ci", "round_sig"]

#: Significant digits kept for every float of a report (JSON and Markdown alike).
SIG_DIGITS = 4


def round_sig(x):
    """Round a number to SIG_DIGITS significant digits (None/NaN -> None).

    Parameters
    ----------
    x : number, bool, None or other
        The value; booleans and integers are returned as they are, other non-numbers
        unchanged.

    Returns
    -------
    float, int, bool or None
        The rounded value.
    """
    if x is None:
        return None
    if isinstance(x, (bool, np.bool_)):
        return bool(x)
    if isinstance(x, (int, np.integer)):
        return int(x)
    try:
        v = float(x)
    except (TypeError, ValueError):
        return x
    if not math.isfinite(v):
        return None
    return float(f"{v:.{SIG_DIGITS}g}")


def _clean(obj):
    """JSON-ready copy of ``obj`` with every float rounded by :func:`_num`."""
    if isinstance(obj, Mapping):
        return {str(k): _clean(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_clean(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return [_clean(v) for v in obj.tolist()]
    if isinstance(obj, (str, type(None))):
        return obj
    if isinstance(obj, (bool, np.bool_, int, np.integer, float, np.floating)):
        return _num(obj)
    return str(obj)


def fmt(x) -> str:
    """Format a report number exactly as stored (``"n/a"`` for None).

    Parameters
    ----------
    x : float, int, bool, str or None
        A number as stored in a report (already rounded).

    Returns
    -------
    str
        Its text, with the report's significant digits.

    Examples
    --------
    >>> fmt(_num(0.123456)), fmt(None), fmt(12)
    ('0.1235', 'n/a', '12')
    """
    if x is None:
        return "n/a"
    if isinstance(x, bool):
        return "yes" if x else "no"
    if isinstance(x, int):
        return str(x)
    if isinstance(x, float):
        return f"{x:.{SIG_DIGITS}g}"
    return str(x)


def fmt_ci(ci) -> str:
    """An interval as ``[lo, hi]`` with :func:`fmt`, or ``n/a``.

    Parameters
    ----------
    ci : (float, float) or None
        The interval (either bound None: no interval).

    Returns
    -------
    str
        The text.
    """
    if not ci or ci[0] is None or ci[1] is None:
        return "n/a"
    return f"[{fmt(ci[0])}, {fmt(ci[1])}]"


_num = round_sig  # the report package's short names
_fmt_ci = fmt_ci


# ---------------------------------------------------------------------------------------
# units and verdict marks shared by the renderers
# ---------------------------------------------------------------------------------------
#: The pressure unit of every table, caption and figure of a rendered report (the
#: paper's); report.json keeps SI values (N/m).
PRESSURE_UNIT = "kN/m"


def _kn(x):
    """A stored pressure (N/m, already rounded) in kN/m, same significant digits."""
    if x is None or isinstance(x, bool) or not isinstance(x, (int, float)):
        return x
    return _num(x / 1e3)


def _agreement(ci, prediction) -> str:
    """``"consistent"`` when the 95% CI holds the prediction, ``"differs"`` when it
    excludes it, ``"not_tested"`` without an interval or a prediction."""
    if ci is None or prediction is None or _num(ci[0]) is None or _num(ci[1]) is None:
        return "not_tested"
    return "consistent" if ci[0] <= prediction <= ci[1] else "differs"


#: Mark and words of each agreement, as the renderers show them.
AGREEMENT_LABELS = {
    "consistent": ("\u2713", "consistent"),
    "differs": ("\u2717", "differs"),
    "not_tested": ("\u2013", "not tested"),
}


def _mark(agreement: str | None) -> str:
    """``"<mark> <words>"`` of an agreement (``"- not tested"`` for None)."""
    sym, words = AGREEMENT_LABELS.get(agreement or "not_tested", AGREEMENT_LABELS["not_tested"])
    return f"{sym} {words}"


def _slug(text: str) -> str:
    """An HTML id fragment from ``text``: lower case letters, digits and dashes."""
    import re

    s = re.sub(r"[^a-z0-9]+", "-", str(text).lower()).strip("-")
    return s or "x"
