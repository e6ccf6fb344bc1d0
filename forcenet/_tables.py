"""Tables and notebook display shared by the objects a user looks at (private helpers).

- ``pandas()``: import pandas for a ``to_dataframe()`` method, or fail with one line
  naming the package to install (pandas is not a core dependency);
- ``flatten``: a ``to_dict()`` as one flat row (nested keys joined by ``.``, two-number
  intervals as ``_lo`` / ``_hi``, other short lists as ``.0``, ``.1``, ...);
- ``split_xy``: (M, 2) arrays as ``name_x`` / ``name_y`` columns;
- ``state_row``: the scalar state of one Snapshot (a row of a trajectory's table);
- ``SummaryDisplay``: a short ``__repr__`` and a ``_repr_html_`` from ``summary()``.
"""

from __future__ import annotations

import html
import math

import numpy as np


def pandas(what: str = "to_dataframe()"):
    """The pandas module, or ImportError with the command that installs it."""
    try:
        import pandas
    except ImportError:
        raise ImportError(
            f"{what} needs pandas: pip install pandas (or pip install 'forcenet[notebook]')"
        ) from None
    return pandas


def split_xy(columns: dict, name: str, a) -> None:
    """Add ``a`` to ``columns``: one column for a 1D array, ``name_x``/``name_y`` for (M, 2)."""
    a = np.asarray(a)
    if a.ndim == 2 and a.shape[1] == 2:
        columns[f"{name}_x"] = a[:, 0]
        columns[f"{name}_y"] = a[:, 1]
    else:
        columns[name] = a


#: Columns of :func:`state_row`, in order.
STATE_COLUMNS = (
    "frame", "step", "time", "stage", "pressure", "sigma_xx", "sigma_yy", "sigma_xy",
    "q_over_p", "porosity", "n_particles", "n_contacts", "z", "z_no_rattlers",
    "sliding_fraction", "unbalanced_ratio", "stress_error",
)  # fmt: skip


def state_row(frame: int, snap) -> dict:
    """The scalar state of ``snap`` (frame ``frame`` of a trajectory), keys STATE_COLUMNS."""
    s = snap.stress
    m = len(snap.contacts)
    diag = snap.diagnostics
    return {
        "frame": frame,
        "step": snap.step,
        "time": snap.time,
        "stage": snap.metadata.get("stage"),
        "pressure": snap.pressure,
        "sigma_xx": float(s[0, 0]),
        "sigma_yy": float(s[1, 1]),
        "sigma_xy": float(s[0, 1]),
        "q_over_p": snap.deviator_ratio if snap.pressure > 0 else float("nan"),
        "porosity": snap.porosity,
        "n_particles": snap.n_particles,
        "n_contacts": m,
        "z": snap.coordination(),
        "z_no_rattlers": snap.coordination(exclude_rattlers=True),
        "sliding_fraction": float(snap.contacts.sliding.mean()) if m else float("nan"),
        "unbalanced_ratio": float(diag.get("unbalanced_ratio", float("nan"))),
        "stress_error": float(diag.get("stress_error", float("nan"))),
    }


def _is_number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) or v is None


def flatten(d, prefix: str = "") -> dict:
    """A nested ``to_dict()`` as one flat dict of scalars.

    Examples
    --------
    >>> flatten({"fit": {"slope": 1.0, "ci": [0.9, 1.1]}, "ab": [1, 2, 3]})
    {'fit.slope': 1.0, 'fit.ci_lo': 0.9, 'fit.ci_hi': 1.1, 'ab.0': 1, 'ab.1': 2, 'ab.2': 3}
    """
    out = {}
    for k, v in d.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict):
            out.update(flatten(v, key + "."))
        elif isinstance(v, (list, tuple)):
            if len(v) == 2 and all(_is_number(x) for x in v) and str(k).endswith("ci"):
                out[key + "_lo"], out[key + "_hi"] = v
            else:
                for n, x in enumerate(v):
                    if isinstance(x, dict):
                        out.update(flatten(x, f"{key}.{n}."))
                    elif isinstance(x, (list, tuple)):
                        out.update(flatten({str(n): x}, key + "."))
                    else:
                        out[f"{key}.{n}"] = x
        elif isinstance(v, float) and not math.isfinite(v):
            out[key] = float("nan")
        else:
            out[key] = v
    return out


class SummaryDisplay:
    """A one-line ``__repr__`` and an HTML ``<pre>`` of ``summary()`` for notebooks.

    A dataclass subclass with a ``summary()`` keeps these (``__init_subclass__`` puts
    ``__repr__`` in the class's own namespace, which ``@dataclass`` does not replace)
    unless the class defines its own ``__repr__``; one without ``summary()`` keeps the
    dataclass repr and shows it in the HTML.
    """

    _REPR_WIDTH = 240

    def __init_subclass__(cls, **kw):
        super().__init_subclass__(**kw)
        if "__repr__" not in cls.__dict__ and callable(getattr(cls, "summary", None)):
            cls.__repr__ = SummaryDisplay.__repr__

    def __repr__(self) -> str:
        text = self.summary()
        first = text.strip().splitlines()[0] if text.strip() else ""
        more = len(text.strip().splitlines()) - 1
        verdict = getattr(self, "verdict", None)
        if isinstance(verdict, str) and verdict and verdict not in first:
            first += f"; {verdict}"
        if len(first) > self._REPR_WIDTH:
            first = first[: self._REPR_WIDTH - 3] + "..."
        tail = f"; {more} more lines in .summary()" if more > 0 else ""
        return f"<{type(self).__name__}: {first}{tail}>"

    def _repr_html_(self) -> str:
        summary = getattr(self, "summary", None)
        text = summary() if callable(summary) else repr(self)
        return (
            f"<div><strong>{html.escape(type(self).__name__)}</strong>"
            f"<pre>{html.escape(text)}</pre></div>"
        )
