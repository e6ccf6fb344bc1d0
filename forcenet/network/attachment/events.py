"""Attachment events: which nodes the ends of new contacts (or new edges) land on.

An *attachment event* is one end of a new edge landing on a node that was present
before. Events that share the same state of the network - the new contacts between
two frames of a trajectory, or the edges of one arriving node in a growing graph -
form a *group*; within a group the nodes at risk and their current degree ``k`` (or
strength ``s``) are fixed. :class:`AttachmentData` stores exactly the sufficient
statistics (per group and value: how many nodes were at risk, how many events chose
one of them); :class:`AttachmentRecorder` accumulates them group by group (the models
of :mod:`forcenet.network.models` record their growth with it) and
:func:`attachment_data` reads them off a trajectory or a growth history.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from forcenet._results import Result
from forcenet.core.snapshot import Snapshot
from forcenet.errors import DegenerateDataError, InputError
from forcenet.network.dynamics import DynamicNetwork, dynamic_network

__all__ = ["AttachmentData", "AttachmentRecorder", "attachment_data"]

_BY = ("degree", "strength")


def _check_by(by) -> str:
    """``by`` if it is ``"degree"`` or ``"strength"``, else an InputError."""
    if by not in _BY:
        raise InputError(f"by must be 'degree' or 'strength', got {by!r}")
    return by


@dataclass(frozen=True, eq=False)
class AttachmentData(Result):
    """Sufficient statistics of attachment events, one row per (group, value).

    Attributes
    ----------
    group : (R,) ndarray of int64
        Group of each row, non-decreasing, ``0..n_groups-1``.
    value : (R,) ndarray of float64
        Degree (or strength, N) shared by the nodes of the row.
    at_risk : (R,) ndarray of float64
        Number of nodes with this value present in the group.
    chosen : (R,) ndarray of float64
        Number of events of the group that landed on one of them.
    by : {"degree", "strength"}
    n_groups : int
    source : str
        Where the data came from (for summaries).
    """

    group: np.ndarray
    value: np.ndarray
    at_risk: np.ndarray
    chosen: np.ndarray
    by: str
    n_groups: int
    source: str = ""

    @property
    def n_events(self) -> int:
        """Total number of attachment events (sum of ``chosen``), rounded to int."""
        return int(round(float(self.chosen.sum())))

    @classmethod
    def from_groups(cls, groups, *, by: str = "degree", source: str = "") -> AttachmentData:
        """Build from per-group node arrays.

        Parameters
        ----------
        groups : iterable of (values, chosen)
            For each group: the value (degree or strength) of every node at risk,
            and how many events chose each of those nodes (same length).
        by : {"degree", "strength"}
        source : str

        Examples
        --------
        >>> d = AttachmentData.from_groups([([1, 1, 2], [0, 1, 1])])
        >>> d.value.tolist(), d.at_risk.tolist(), d.chosen.tolist()
        ([1.0, 2.0], [2.0, 1.0], [1.0, 1.0])
        """
        rec = AttachmentRecorder(by, source)
        for values, chosen in groups:
            rec.add_nodes(values, chosen)
        return rec.finish()

    def summary(self) -> str:
        """A short text summary (the numbers, the interval, the verdict).

        Returns
        -------
        str
            Human-readable text, one line or a few.
        """
        span = (
            f"values {self.value.min():.4g}..{self.value.max():.4g}"
            if self.value.size
            else "no candidate rows"
        )
        return (
            f"attachment data ({self.by}{', ' + self.source if self.source else ''}): "
            f"{self.n_events} events in {self.n_groups} groups, {span}"
        )

    def to_dict(self) -> dict:
        """The result as a JSON-ready dict (nested results as dicts, arrays as lists).

        Returns
        -------
        dict
            Plain Python types only, as written to JSON files.
        """
        return {
            "by": self.by,
            "n_groups": self.n_groups,
            "n_events": self.n_events,
            "n_rows": int(self.value.size),
            "source": self.source,
        }


class AttachmentRecorder:
    """Accumulates groups of an AttachmentData (used by models and trajectories).

    Parameters
    ----------
    by : {"degree", "strength"}
        What the recorded values are.
    source : str, optional
        Where the data come from (for summaries).

    Raises
    ------
    InputError
        If ``by`` is not ``"degree"`` or ``"strength"``.
    """

    def __init__(self, by: str, source: str = ""):
        self.by = _check_by(by)
        self.source = source
        self.rows: list[tuple] = []
        self.g = 0

    def add_nodes(self, values, chosen) -> None:
        """Add one group given per-node values and event counts.

        A group without nodes or without events only advances the group counter.

        Parameters
        ----------
        values : (n,) array_like of float
            Degree (or strength, N) of each node at risk, ``>= 0``.
        chosen : (n,) array_like of float
            Number of events of the group that landed on each node, ``>= 0``.

        Raises
        ------
        InputError
            If the lengths differ, a value is negative or not finite, or a count is
            negative.
        """
        v = np.asarray(values, dtype=np.float64).ravel()
        c = np.asarray(chosen, dtype=np.float64).ravel()
        if v.shape != c.shape:
            raise InputError(
                f"values and chosen must have the same length, got {v.size} and {c.size}"
            )
        if v.size and (np.any(v < 0) or not np.all(np.isfinite(v))):
            raise InputError(f"attachment values must be finite and >= 0, got min {v.min()!r}")
        if c.size and np.any(c < 0):
            raise InputError("chosen counts must be >= 0")
        if v.size == 0 or c.sum() == 0:
            self.g += 1
            return
        u, inv = np.unique(v, return_inverse=True)
        self.add_hist(
            u,
            np.bincount(inv, minlength=u.size).astype(float),
            np.bincount(inv, c, minlength=u.size),
        )

    def add_hist(self, values, at_risk, chosen) -> None:
        """Add one group given per-value counts (values unique).

        Rows with no node at risk are dropped; a group without events only advances
        the group counter.

        Parameters
        ----------
        values : (u,) array_like of float
            Distinct degrees (or strengths, N) present in the group.
        at_risk : (u,) ndarray of float
            Number of nodes with each value.
        chosen : (u,) array_like of float
            Number of events that landed on a node with each value.
        """
        if np.sum(chosen) > 0:
            keep = at_risk > 0
            self.rows.append(
                (
                    np.full(int(keep.sum()), self.g, np.int64),
                    np.asarray(values, float)[keep],
                    np.asarray(at_risk, float)[keep],
                    np.asarray(chosen, float)[keep],
                )
            )
        self.g += 1

    def finish(self) -> AttachmentData:
        """The recorded groups as read-only AttachmentData.

        Returns
        -------
        AttachmentData
            One row per (group, value) with events; ``n_groups`` counts every group.
        """
        if self.rows:
            g, v, n, c = (np.concatenate(x) for x in zip(*self.rows))
        else:
            g = np.zeros(0, np.int64)
            v = n = c = np.zeros(0)
        for a in (g, v, n, c):
            a.setflags(write=False)
        return AttachmentData(
            group=g, value=v, at_risk=n, chosen=c, by=self.by, n_groups=self.g, source=self.source
        )


def attachment_data(obj, by: str = "degree", *, which: str = "total") -> AttachmentData:
    """Attachment events of a trajectory or a model growth history.

    Parameters
    ----------
    obj : sequence of Snapshot, DynamicNetwork, GrowthHistory or AttachmentData
        For a trajectory, each pair of consecutive frames is one group: every
        particle is at risk with its degree (or strength) in the earlier frame, and
        each end of a contact born between the frames is one event.
    by : {"degree", "strength"}
    which : {"total", "normal"}
        Force magnitude for strengths (trajectories only).

    Returns
    -------
    AttachmentData

    Raises
    ------
    DegenerateDataError
        A single frame (two are needed) or a model that records no strengths.

    Examples
    --------
    >>> from forcenet.network.models import barabasi_albert
    >>> d = attachment_data(barabasi_albert(200, 2, rng=1))
    >>> d.n_events, d.n_groups
    (394, 394)
    """
    by = _check_by(by)
    if isinstance(obj, AttachmentData):
        if obj.by != by:
            raise InputError(f"these attachment data are by {obj.by!r}, asked for {by!r}")
        return obj
    hist_data = getattr(obj, "attachment", None)
    if callable(hist_data) and not isinstance(obj, DynamicNetwork):
        return hist_data(by)
    if isinstance(obj, Snapshot):
        raise DegenerateDataError(
            "attachment needs a trajectory of at least two frames, got a single Snapshot"
        )
    net = dynamic_network(obj, which=which)
    series = net.degree_series() if by == "degree" else net.strength_series()
    births = net.birth_counts()
    rec = AttachmentRecorder(by, f"trajectory, {net.n_frames} frames")
    for t in range(net.n_frames - 1):
        rec.add_nodes(series[t], births[t])
    return rec.finish()
