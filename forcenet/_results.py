"""The base of forcenet's result objects (private: subclass it, never instantiate it).

Every analysis returns a frozen dataclass deriving from :class:`Result`, which gives the
same surface everywhere: ``summary()`` (text, written by each class), ``to_dict()``
(JSON-ready; a class may write its own), ``to_json()`` (through the one JSON conversion
of :mod:`forcenet._json`), ``to_dataframe()`` (one flattened row; needs pandas), a short
``repr`` and a notebook display (``_repr_html_``) from ``summary()``.
"""

from __future__ import annotations

import dataclasses

from forcenet import _json
from forcenet._tables import SummaryDisplay, flatten
from forcenet._tables import pandas as _pandas

__all__ = ["Result"]


class Result(SummaryDisplay):
    """Mixin of the result dataclasses: to_dict, to_json, to_dataframe, repr, notebook view."""

    def to_dict(self) -> dict:
        """The result as a JSON-ready dict (nested results as dicts, arrays as lists).

        Returns
        -------
        dict
            Plain Python types only, as written to JSON files.

        Raises
        ------
        TypeError
            A subclass that is not a dataclass and writes no ``to_dict`` of its own.
        """
        if not dataclasses.is_dataclass(self):
            raise TypeError(f"{type(self).__name__} must define to_dict()")
        return _json.jsonable({f.name: getattr(self, f.name) for f in dataclasses.fields(self)})

    def to_json(self, path=None, *, indent: int = 2) -> str:
        """The result as JSON text (strict: non-finite numbers as null); optionally saved.

        Parameters
        ----------
        path : str or Path, optional
            Also write the text there, atomically (never a half-written file).
        indent : int
            Indentation of the JSON text.

        Returns
        -------
        str
            The JSON text.
        """
        text = _json.dumps(self.to_dict(), indent=indent) + "\n"
        if path is not None:
            from forcenet._safeio import atomic_open

            with atomic_open(path) as fh:
                fh.write(text)
        return text

    def to_dataframe(self):
        """The result as a one-row pandas DataFrame (:meth:`to_dict` flattened; needs pandas).

        Returns
        -------
        pandas.DataFrame
            Nested keys joined by ``.``, intervals as ``ci_lo`` / ``ci_hi``.
        """
        return _pandas().DataFrame([flatten(self.to_dict())])
