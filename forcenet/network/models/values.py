"""A fixed set of items followed over a loading parameter: what growth slopes and
heterogeneity are measured on (:mod:`forcenet.network.comparison`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from forcenet._results import Result
from forcenet.errors import DegenerateDataError, InputError

__all__ = ["ValueSeries"]


@dataclass(frozen=True, eq=False)
class ValueSeries(Result):
    """Values of a fixed set of K items at T stages of a loading (or growth).

    Attributes
    ----------
    values : (T, K) ndarray of float64
        ``values[t, c]``: value of item c at stage t (a force in N, a degree, a
        weight, a number of balls...).
    load : (T,) ndarray of float64
        Loading parameter at each stage (pressure in N/m for trajectories; the
        total of the values, or the number of edges, for models).
    name, load_name : str
        What the values and the load are.
    """

    values: np.ndarray
    load: np.ndarray
    name: str = "value"
    load_name: str = "load"

    def __post_init__(self):
        v = np.array(self.values, dtype=np.float64)
        p = np.array(self.load, dtype=np.float64).ravel()
        if v.ndim != 2 or v.shape[0] != p.size:
            raise InputError(
                f"values must have shape (T, K) with T = len(load) = {p.size}, got {v.shape}"
            )
        if v.shape[0] < 2:
            raise DegenerateDataError(f"a value series needs at least two stages, got {v.shape[0]}")
        if not (np.all(np.isfinite(v)) and np.all(np.isfinite(p))):
            raise InputError("values and load must be finite")
        for a in (v, p):
            a.setflags(write=False)
        object.__setattr__(self, "values", v)
        object.__setattr__(self, "load", p)

    @property
    def n_stages(self) -> int:
        """Number of stages ``T``."""
        return int(self.values.shape[0])

    @property
    def n_items(self) -> int:
        """Number of items ``K``."""
        return int(self.values.shape[1])

    def increments(self) -> tuple[np.ndarray, np.ndarray]:
        """Pooled ``(x, y) = (f dp / p, df)`` over consecutive stages (Eq. 4 axes).

        Stages with ``p = 0`` are skipped.

        Returns
        -------
        x : ndarray of float64
            ``f dp / p`` of every item and consecutive pair of stages (units of the
            values).
        y : ndarray of float64
            The matching increments ``df``.
        """
        f = self.values[:-1]
        df = np.diff(self.values, axis=0)
        p = self.load[:-1]
        dp = np.diff(self.load)
        ok = p != 0
        x = f[ok] * (dp[ok] / p[ok])[:, None]
        return x.ravel(), df[ok].ravel()

    @classmethod
    def from_trajectory(cls, trajectory, *, which: str = "total") -> ValueSeries:
        """Forces (N) of the contacts present in every frame, against the pressure.

        Parameters
        ----------
        trajectory : sequence of Snapshot
            At least two frames of one packing.
        which : {"total", "normal"}
            Force magnitude, N.

        Returns
        -------
        ValueSeries
            Forces of the persisting contacts (frames x contacts) against the pressure,
            N/m.

        Raises
        ------
        DegenerateDataError
            If the data cannot support the computation (too few points, no variation, a
            zero denominator); the message says which.
        """
        from forcenet.network.dynamics import dynamic_network

        net = dynamic_network(trajectory, which=which)
        vals, _ = net.persistent_values()
        if vals.shape[1] == 0:
            raise DegenerateDataError("no contact persists through the whole trajectory")
        return cls(vals, net.pressure, name=f"|f| ({which}), N", load_name="p, N/m")

    def summary(self) -> str:
        """A short text summary (the numbers, the interval, the verdict).

        Returns
        -------
        str
            Human-readable text, one line or a few.
        """
        return (
            f"value series '{self.name}': {self.n_items} items over {self.n_stages} "
            f"stages, {self.load_name} {self.load[0]:.4g} -> {self.load[-1]:.4g}"
        )

    def to_dict(self) -> dict:
        """The result as a JSON-ready dict (nested results as dicts, arrays as lists).

        Returns
        -------
        dict
            Plain Python types only, as written to JSON files.
        """
        return {
            "name": self.name,
            "load_name": self.load_name,
            "n_items": self.n_items,
            "n_stages": self.n_stages,
            "load": self.load.tolist(),
        }
