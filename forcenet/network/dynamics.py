"""A trajectory as a dynamic network: contact births, deaths, lifetimes, persistence.

Contacts are followed from frame to frame with :func:`forcenet.core.matching.match_contacts`
(identity = particle pair + periodic image, made robust to re-wrapping by branch
continuity). Every contact gets a *track id*; a contact that breaks and later
re-forms starts a new track, so a track is a contiguous run of frames.

:class:`DynamicNetwork` reads the trajectory once (two frames in memory at a time)
and keeps only per-frame contact arrays, so it works on lazy trajectories from
:func:`forcenet.open` and on plain lists of Snapshots alike.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from forcenet._deprecate import renamed_parameter
from forcenet._results import Result
from forcenet.core.matching import match_contacts
from forcenet.core.snapshot import Snapshot
from forcenet.errors import DegenerateDataError, InputError

__all__ = [
    "DynamicNetwork",
    "ContactEvents",
    "ContactLifetimes",
    "PersistenceCurve",
    "dynamic_network",
    "persistence_curve",
    "degree_series",
    "strength_series",
]


@dataclass(frozen=True, eq=False)
class ContactEvents(Result):
    """Contact changes between frame ``t`` and frame ``t + 1``.

    Attributes
    ----------
    t : int
        Index of the earlier frame.
    born : (B,) ndarray of int64
        Indices (into frame ``t + 1``'s contacts) of new contacts.
    died : (D,) ndarray of int64
        Indices (into frame ``t``'s contacts) of contacts that are gone.
    ref_index, cur_index : (P,) ndarray of int64
        Persisting contacts, frame ``t`` index and frame ``t + 1`` index.
    """

    t: int
    born: np.ndarray
    died: np.ndarray
    ref_index: np.ndarray
    cur_index: np.ndarray

    def summary(self) -> str:
        """A short text summary (the numbers, the interval, the verdict).

        Returns
        -------
        str
            Human-readable text, one line or a few.
        """
        return (
            f"frames {self.t}->{self.t + 1}: {self.born.size} born, {self.died.size} died, "
            f"{self.ref_index.size} persisting"
        )

    def to_dict(self) -> dict:
        """The result as a JSON-ready dict (nested results as dicts, arrays as lists).

        Returns
        -------
        dict
            Plain Python types only, as written to JSON files.
        """
        return {
            "t": self.t,
            "n_born": int(self.born.size),
            "n_died": int(self.died.size),
            "n_persisting": int(self.ref_index.size),
        }


@dataclass(frozen=True, eq=False)
class ContactLifetimes(Result):
    """Lifetimes of all contact tracks of a trajectory, in frames.

    Attributes
    ----------
    duration : (C,) ndarray of int64
        Number of frames each track is present (>= 1).
    first, last : (C,) ndarray of int64
        First and last frame of each track.
    left_censored, right_censored : (C,) ndarray of bool
        Present in the first / last frame (true lifetime may be longer).
    n_frames : int
    """

    duration: np.ndarray
    first: np.ndarray
    last: np.ndarray
    left_censored: np.ndarray
    right_censored: np.ndarray
    n_frames: int

    def survival(self) -> tuple[np.ndarray, np.ndarray]:
        """Kaplan-Meier survival ``S(d) = P(lifetime > d)`` of tracks born after frame 0.

        Right-censored tracks (still alive at the end) count as censored; tracks
        present in frame 0 are left out (their birth is unknown).

        Returns
        -------
        d : (K,) ndarray of int64
            Durations in frames ``1..max``.
        S : (K,) ndarray of float64

        Raises
        ------
        DegenerateDataError
            If the data cannot support the computation (too few points, no variation, a
            zero denominator); the message says which.
        """
        ok = ~self.left_censored
        dur, cens = self.duration[ok], self.right_censored[ok]
        if dur.size == 0:
            raise DegenerateDataError("no contact was born during the trajectory")
        d = np.arange(1, int(dur.max()) + 1)
        events = np.bincount(dur[~cens], minlength=d.size + 1)[1:]
        ended = np.bincount(dur, minlength=d.size + 1)[1:]
        at_risk = ended[::-1].cumsum()[::-1]
        with np.errstate(invalid="ignore", divide="ignore"):
            h = np.where(at_risk > 0, events / at_risk, 0.0)
        return d, np.cumprod(1.0 - h)

    def summary(self) -> str:
        """A short text summary (the numbers, the interval, the verdict).

        Returns
        -------
        str
            Human-readable text, one line or a few.
        """
        full = ~(self.left_censored | self.right_censored)
        comp = (
            f"mean complete lifetime {self.duration[full].mean():.3g} frames"
            if np.any(full)
            else "no track both born and ended inside the trajectory"
        )
        throughout = int(np.count_nonzero(self.left_censored & self.right_censored))
        return (
            f"contact lifetimes: {self.duration.size} tracks over {self.n_frames} frames, "
            f"{throughout} present throughout, {comp}"
        )

    def to_dict(self) -> dict:
        """The result as a JSON-ready dict (nested results as dicts, arrays as lists).

        Returns
        -------
        dict
            Plain Python types only, as written to JSON files.
        """
        return {
            "n_tracks": int(self.duration.size),
            "n_frames": self.n_frames,
            "n_throughout": int(np.count_nonzero(self.left_censored & self.right_censored)),
            "duration_hist": np.bincount(self.duration).tolist(),
        }


@dataclass(frozen=True, eq=False)
class PersistenceCurve(Result):
    """Share of contacts still present after a lag.

    Attributes
    ----------
    lag : (L,) ndarray of int64
        Lag in frames (0..).
    fraction : (L,) ndarray of float64
        ``|contacts(t0) persisting to t0 + lag| / |contacts(t0)|``, averaged over
        the reference frames ``t0`` (or for one given reference).
    load : (L,) ndarray of float64, N/m
        Pressure at ``t0 + lag`` when one reference is given, else NaN.
    ref : int or None
    """

    lag: np.ndarray
    fraction: np.ndarray
    load: np.ndarray
    ref: int | None

    def summary(self) -> str:
        """A short text summary (the numbers, the interval, the verdict).

        Returns
        -------
        str
            Human-readable text, one line or a few.
        """
        return (
            f"persistence: {self.fraction[-1]:.3f} of contacts survive {int(self.lag[-1])} "
            f"frames" + ("" if self.ref is None else f" from frame {self.ref}")
        )

    def to_dict(self) -> dict:
        """The result as a JSON-ready dict (nested results as dicts, arrays as lists).

        Returns
        -------
        dict
            Plain Python types only, as written to JSON files.
        """
        return {
            "lag": self.lag.tolist(),
            "fraction": self.fraction.tolist(),
            "load": [None if not np.isfinite(x) else float(x) for x in self.load],
            "ref": self.ref,
        }


class DynamicNetwork(Result):
    """Contact network of a trajectory, followed frame to frame.

    Parameters
    ----------
    trajectory : sequence of Snapshot
        At least two frames of one system (same particles).
    which : {"total", "normal"}
        Force magnitude used as the edge weight.

    Attributes
    ----------
    n_frames, n_particles : int
    i, j, track, weight : list of (M_t,) ndarray
        Per frame: contact end points, track ids and weights (N).
    pressure, time : (T,) ndarray of float64
        Per-frame pressure (N/m) and time (s).
    events : list of ContactEvents
        ``events[t]`` between frames t and t + 1.

    Examples
    --------
    >>> from forcenet.core.snapshot import Snapshot
    >>> pos = [[0, 0], [1.9, 0], [0, 1.9]]
    >>> a = Snapshot.from_arrays(box=(9.0, 9.0), positions=pos, radii=[1, 1, 1],
    ...                          pairs=[(0, 1)], fn=[1.0])
    >>> b = Snapshot.from_arrays(box=(9.0, 9.0), positions=pos, radii=[1, 1, 1],
    ...                          pairs=[(0, 1), (0, 2)], fn=[1.1, 0.2])
    >>> net = DynamicNetwork([a, b])
    >>> net.events[0].born.tolist(), net.track[1].tolist()
    ([1], [0, 1])
    >>> net.birth_counts()[0].tolist()
    [1, 0, 1]
    """

    def __init__(self, trajectory: Sequence, *, which: str = "total"):
        if isinstance(trajectory, Snapshot):
            raise InputError(
                "expected a trajectory (a sequence of at least two Snapshots), "
                "got a single Snapshot"
            )
        if which not in ("total", "normal"):
            raise InputError(f"which must be 'total' or 'normal', got {which!r}")
        self.which = which
        self.i, self.j, self.track, self.weight = [], [], [], []
        self.events: list[ContactEvents] = []
        pressure, time = [], []
        prev = None
        next_id = 0
        for t, s in enumerate(trajectory):
            if not isinstance(s, Snapshot):
                raise InputError(f"frame {t} is a {type(s).__name__}, expected a Snapshot")
            c = s.contacts
            if prev is None:
                tr = np.arange(len(c), dtype=np.int64)
                next_id = len(c)
                self.n_particles = s.n_particles
            else:
                m = match_contacts(prev, s)
                tr = np.empty(len(c), np.int64)
                tr[m.cur_index] = self.track[-1][m.ref_index]
                tr[m.new] = np.arange(next_id, next_id + m.new.size)
                next_id += m.new.size
                self.events.append(ContactEvents(t - 1, m.new, m.lost, m.ref_index, m.cur_index))
            self.i.append(c.i)
            self.j.append(c.j)
            self.track.append(tr)
            self.weight.append(c.magnitude(which))
            pressure.append(s.pressure)
            time.append(s.time)
            prev = s
        self.n_frames = len(self.i)
        if self.n_frames < 2:
            raise DegenerateDataError(
                f"a dynamic network needs at least two frames, got {self.n_frames}"
            )
        self.n_tracks = next_id
        self.pressure = np.array(pressure)
        self.time = np.array(time)

    # -- per-particle series ----------------------------------------------------------
    def degree_series(self) -> np.ndarray:
        """(T, N) ndarray of int64: degree of every particle in every frame.

        Returns
        -------
        (T, N) ndarray of int64
            ``[t, p]`` is the number of contacts of particle ``p`` in frame ``t``.
        """
        n = self.n_particles
        return np.stack(
            [
                np.bincount(i, minlength=n) + np.bincount(j, minlength=n)
                for i, j in zip(self.i, self.j)
            ]
        )

    def strength_series(self) -> np.ndarray:
        """(T, N) ndarray of float64, N: strength of every particle in every frame.

        Returns
        -------
        (T, N) ndarray of float64, N
            ``[t, p]`` is the sum of the contact weights (forces) of particle ``p`` in
            frame ``t``.
        """
        n = self.n_particles
        return np.stack(
            [
                np.bincount(i, w, n) + np.bincount(j, w, n)
                for i, j, w in zip(self.i, self.j, self.weight)
            ]
        )

    def birth_counts(self) -> np.ndarray:
        """(T-1, N) ndarray of int64: new contacts of each particle between t and t+1.

        Returns
        -------
        (T-1, N) ndarray of int64
            ``[t, p]`` is the number of contacts of particle ``p`` born between frames
            ``t`` and ``t + 1``.
        """
        n = self.n_particles
        out = np.zeros((self.n_frames - 1, n), np.int64)
        for t, ev in enumerate(self.events):
            b = ev.born
            out[t] = np.bincount(self.i[t + 1][b], minlength=n) + np.bincount(
                self.j[t + 1][b], minlength=n
            )
        return out

    def death_counts(self) -> np.ndarray:
        """(T-1, N) ndarray of int64: contacts each particle lost between t and t+1.

        Returns
        -------
        (T-1, N) ndarray of int64
            ``[t, p]`` is the number of contacts of particle ``p`` in frame ``t`` that
            are gone in frame ``t + 1``.
        """
        n = self.n_particles
        out = np.zeros((self.n_frames - 1, n), np.int64)
        for t, ev in enumerate(self.events):
            d = ev.died
            out[t] = np.bincount(self.i[t][d], minlength=n) + np.bincount(self.j[t][d], minlength=n)
        return out

    # -- contact tracks --------------------------------------------------------------
    def lifetimes(self) -> ContactLifetimes:
        """Lifetimes of every contact track (see :class:`ContactLifetimes`).

        Returns
        -------
        ContactLifetimes
            First and last frame and duration (frames) of each track, with its
            censoring at the ends of the trajectory.
        """
        first = np.full(self.n_tracks, -1, np.int64)
        last = np.full(self.n_tracks, -1, np.int64)
        for t, tr in enumerate(self.track):
            new = first[tr] < 0
            first[tr[new]] = t
            last[tr] = t
        T = self.n_frames
        return ContactLifetimes(
            duration=last - first + 1,
            first=first,
            last=last,
            left_censored=first == 0,
            right_censored=last == T - 1,
            n_frames=T,
        )

    @renamed_parameter("ref", "ref_frame")
    def persistence(self, ref_frame: int | None = None) -> PersistenceCurve:
        """Share of contacts persisting after a lag.

        Parameters
        ----------
        ref_frame : int, optional
            Reference frame index; by default the curve is averaged over all reference
            frames with at least one contact (lag up to T - 1 - t0 for each).

        Returns
        -------
        PersistenceCurve
            Share of the reference contacts whose track lasts at least each lag
            (frames); ``load`` holds the pressures from ``ref_frame`` on (NaN when averaged).

        Raises
        ------
        DegenerateDataError
            If the data cannot support the computation (too few points, no variation, a
            zero denominator); the message says which.
        InputError
            If an argument has the wrong type or value (the message names it and what
            was expected).
        """
        T = self.n_frames
        lt = self.lifetimes()
        if ref_frame is not None:
            ref = int(ref_frame)
            if not 0 <= ref < T:
                raise InputError(f"ref_frame must lie in [0, {T}), got {ref}")
            tr = self.track[ref]
            if tr.size == 0:
                raise DegenerateDataError(f"frame {ref} has no contacts")
            lag = np.arange(T - ref)
            frac = np.array([np.count_nonzero(lt.last[tr] >= ref + g) / tr.size for g in lag])
            return PersistenceCurve(lag=lag, fraction=frac, load=self.pressure[ref:], ref=ref)
        lag = np.arange(T)
        num = np.zeros(T)
        cnt = np.zeros(T)
        for t0, tr in enumerate(self.track):
            if tr.size == 0:
                continue
            g = np.arange(T - t0)
            surv = np.array([np.count_nonzero(lt.last[tr] >= t0 + x) for x in g]) / tr.size
            num[g] += surv
            cnt[g] += 1
        ok = cnt > 0
        if not np.any(ok):
            raise DegenerateDataError("no frame has contacts")
        return PersistenceCurve(
            lag=lag[ok], fraction=num[ok] / cnt[ok], load=np.full(int(ok.sum()), np.nan), ref=None
        )

    def persistent_values(self) -> tuple[np.ndarray, np.ndarray]:
        """Weights of the contacts present in every frame.

        Returns
        -------
        values : (T, P) ndarray of float64, N
            ``values[t, c]`` is the force magnitude of persisting contact c at frame t.
        track : (P,) ndarray of int64
            Their track ids.
        """
        common = self.track[0]
        for tr in self.track[1:]:
            common = np.intersect1d(common, tr)
        out = np.empty((self.n_frames, common.size))
        for t, (tr, w) in enumerate(zip(self.track, self.weight)):
            pos = np.searchsorted(tr, common) if np.all(np.diff(tr) > 0) else None
            if pos is None:
                order = np.argsort(tr)
                pos = order[np.searchsorted(tr[order], common)]
            out[t] = w[pos]
        return out, common

    def summary(self) -> str:
        """A short text summary (the numbers, the interval, the verdict).

        Returns
        -------
        str
            Human-readable text, one line or a few.
        """
        born = sum(e.born.size for e in self.events)
        died = sum(e.died.size for e in self.events)
        return (
            f"dynamic network: {self.n_frames} frames, {self.n_particles} particles, "
            f"{self.n_tracks} contact tracks, {born} births, {died} deaths"
        )

    def to_dict(self) -> dict:
        """The result as a JSON-ready dict (nested results as dicts, arrays as lists).

        Returns
        -------
        dict
            Plain Python types only, as written to JSON files.
        """
        return {
            "n_frames": self.n_frames,
            "n_particles": self.n_particles,
            "n_tracks": self.n_tracks,
            "n_contacts": [int(x.size) for x in self.i],
            "n_born": [int(e.born.size) for e in self.events],
            "n_died": [int(e.died.size) for e in self.events],
            "pressure": self.pressure.tolist(),
        }


def dynamic_network(trajectory, *, which: str = "total") -> DynamicNetwork:
    """Build (or pass through) a :class:`DynamicNetwork`.

    Parameters
    ----------
    trajectory : sequence of Snapshot or DynamicNetwork
        Frames of one packing (>= 2), or a network built from them.
    which : {'total', 'normal'}
        Contact weight: ``|f|`` or ``fn`` (N).

    Returns
    -------
    DynamicNetwork
        The contacts tracked from frame to frame (``trajectory`` itself if it already is
        one).
    """
    if isinstance(trajectory, DynamicNetwork):
        return trajectory
    return DynamicNetwork(trajectory, which=which)


@renamed_parameter("ref", "ref_frame")
def persistence_curve(trajectory, ref_frame: int | None = None) -> PersistenceCurve:
    """Share of contacts persisting after a lag (see :meth:`DynamicNetwork.persistence`).

    Parameters
    ----------
    trajectory : sequence of Snapshot or DynamicNetwork
        Frames of one packing (>= 2), or a network built from them.
    ref_frame : int, optional
        Reference frame index; every frame as reference (averaged) when None.

    Returns
    -------
    PersistenceCurve
        Share of contacts still present after each lag.
    """
    return dynamic_network(trajectory).persistence(ref_frame)


def degree_series(trajectory) -> np.ndarray:
    """(T, N) degree of every particle in every frame.

    Parameters
    ----------
    trajectory : sequence of Snapshot or DynamicNetwork
        Frames of one packing (>= 2), or a network built from them.

    Returns
    -------
    (T, N) ndarray of int64
        Degrees per frame.
    """
    return dynamic_network(trajectory).degree_series()


def strength_series(trajectory, which: str = "total") -> np.ndarray:
    """(T, N) strength (N) of every particle in every frame.

    Parameters
    ----------
    trajectory : sequence of Snapshot or DynamicNetwork
        Frames of one packing (>= 2), or a network built from them.
    which : {'total', 'normal'}
        Force measure summed: ``|f|`` or ``fn``.

    Returns
    -------
    (T, N) ndarray of float64, N
        Strengths per frame.
    """
    return dynamic_network(trajectory, which=which).strength_series()
