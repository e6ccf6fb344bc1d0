"""One state of a granular packing: particles, cell, contacts and stresses.

:class:`Snapshot` is the object every analysis in forcenet consumes. It is frozen
and validated once, at construction. Engines produce it, :mod:`forcenet.io.gsd` writes
and reads it, importers build it from other codes' output with
:meth:`Snapshot.from_arrays`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from types import MappingProxyType
from typing import Any

import numpy as np

from forcenet import _tables, _validate
from forcenet.core import vec2
from forcenet.core.box import Box
from forcenet.core.contacts import ContactSet, prune_rattlers
from forcenet.errors import InputError, ShapeError

__all__ = [
    "Snapshot",
    "check_cell_holds",
    "love_weber_stress",
    "porosity",
    "coordination_number",
]


def check_cell_holds(box: Box, positions, radii) -> None:
    """Refuse a cell smaller than the particles it is meant to hold.

    Positions may be unwrapped by less than half a cell, so the particles' extent may
    reach 1.5 cells; beyond that the box is not theirs.

    Parameters
    ----------
    box : Box
        The periodic cell (m).
    positions : (N, 2) ndarray of float64, m
        Particle centres.
    radii : (N,) ndarray of float64, m
        Particle radii.

    Raises
    ------
    InputError
        The particles' extent exceeds 1.5 times the cell; the message gives the porosity
        the box would mean.
    """
    pos, rad = np.asarray(positions, float), np.asarray(radii, float)
    if not len(pos):
        return
    span = pos.max(axis=0) - pos.min(axis=0) + 2.0 * float(rad.max())
    if np.any(span > 1.5 * np.array([box.Lx, box.Ly])):
        phi = 1.0 - float(np.pi * np.sum(rad * rad)) / box.area
        raise InputError(
            f"box {box.Lx:.6g} x {box.Ly:.6g} m is smaller than the particles' extent "
            f"{span[0]:.6g} x {span[1]:.6g} m (porosity would be {phi:.5g}); expected "
            "the cell that holds them"
        )


def love_weber_stress(box: Box, contacts: ContactSet) -> np.ndarray:
    """Love-Weber average stress of a contact set.

    ``sigma_ab = (1/A) sum_c f_a l_b`` with ``f`` the force by i on j and ``l`` the
    branch vector from i to j, so compression is positive.

    Parameters
    ----------
    box : Box
        The cell; its area A (m^2) normalises the sum.
    contacts : ContactSet

    Returns
    -------
    (2, 2) ndarray of float64, N/m

    Examples
    --------
    >>> from forcenet.core.box import Box
    >>> c = ContactSet(i=[0], j=[1], fn=[1.0], branch=[[2.0, 0.0]])
    >>> love_weber_stress(Box(4.0, 1.0), c).tolist()
    [[0.5, 0.0], [0.0, 0.0]]
    """
    f = contacts.forces()
    return vec2.outer_sum(f, contacts.branch) / box.area


def porosity(box: Box, radii) -> float:
    """2D porosity ``1 - sum(pi r^2) / A`` (dimensionless).

    Parameters
    ----------
    box : Box
        The cell; ``A`` is its area, m^2.
    radii : (N,) array_like of float, m
        Disc radii.

    Returns
    -------
    float
        The porosity, dimensionless (overlaps are not corrected for).
    """
    r = np.asarray(radii, dtype=np.float64)
    return float(1.0 - np.pi * np.sum(r * r) / box.area)


def coordination_number(
    contacts: ContactSet, n_particles: int, *, exclude_rattlers=False, min_contacts: int = 2
) -> float:
    """Mean number of contacts per particle, ``2 M / N``.

    With ``exclude_rattlers``, particles with fewer than ``min_contacts`` contacts
    are removed iteratively (with their contacts) before counting.

    Parameters
    ----------
    contacts : ContactSet
        The contacts (``M`` of them).
    n_particles : int
        Number of particles ``N``, ``> 0``.
    exclude_rattlers : bool, optional
        Remove rattlers (and their contacts) first; default False.
    min_contacts : int, optional
        A particle with fewer contacts than this is a rattler; default 2.

    Returns
    -------
    float
        Contacts per particle, dimensionless; 0.0 when every particle is a rattler.

    Raises
    ------
    InputError
        If ``n_particles <= 0``.
    """
    if n_particles <= 0:
        raise InputError(f"n_particles must be > 0, got {n_particles}")
    if not exclude_rattlers:
        return 2.0 * len(contacts) / n_particles
    rattler, keep_c = prune_rattlers(contacts.i, contacts.j, n_particles, min_contacts)
    keep_p = ~rattler
    n = int(keep_p.sum())
    return 2.0 * int(keep_c.sum()) / n if n else 0.0


def _freeze(d: Mapping | None) -> Mapping:
    return MappingProxyType(dict(d or {}))


@dataclass(frozen=True, eq=False)
class Snapshot:
    """A static (or instantaneous) state of N discs and their contacts.

    Parameters
    ----------
    box : Box
    positions : (N, 2) ndarray of float64, m
    radii : (N,) ndarray of float64, m, all > 0
    contacts : ContactSet
    step : int
        Engine time step counter.
    time : float, s
    velocities : (N, 2) ndarray of float64, m/s, optional (default 0)
    omega : (N,) ndarray of float64, rad/s, optional (default 0)
    stress : (2, 2) ndarray of float64, N/m, optional
        Measured stress, compression positive. Default: Love-Weber from contacts.
    target_stress : (2, 2) ndarray of float64, N/m, optional
        Stress the engine was asked to reach (NaN entries for strain-controlled ones).
    diagnostics : mapping, optional
        Equilibrium diagnostics, e.g. ``unbalanced_ratio``, ``stress_error``, ``steps``.
    metadata : mapping, optional
        Free metadata (engine, parameters, seed, ...); JSON-serialisable.
    extra : mapping of str to ndarray, optional
        Engine-specific arrays (e.g. wall contact forces), stored verbatim.

    Examples
    --------
    >>> s = Snapshot.from_arrays(box=(4.0, 4.0), positions=[[0, 0], [1.9, 0]],
    ...                          radii=[1, 1], pairs=[(0, 1)], fn=[0.5])
    >>> s.n_particles, len(s.contacts)
    (2, 1)
    >>> round(s.pressure, 5)
    0.02969
    """

    box: Box
    positions: np.ndarray
    radii: np.ndarray
    contacts: ContactSet
    step: int = 0
    time: float = 0.0
    velocities: np.ndarray | None = None
    omega: np.ndarray | None = None
    stress: np.ndarray | None = None
    target_stress: np.ndarray | None = None
    diagnostics: Mapping[str, Any] = field(default_factory=dict)
    metadata: Mapping[str, Any] = field(default_factory=dict)
    extra: Mapping[str, np.ndarray] = field(default_factory=dict)

    def __post_init__(self):
        set_ = lambda k, v: object.__setattr__(self, k, v)  # noqa: E731
        if not isinstance(self.box, Box):
            raise InputError(f"box must be a forcenet.Box, got {type(self.box).__name__}")
        if not isinstance(self.contacts, ContactSet):
            raise InputError(
                f"contacts must be a forcenet.ContactSet, got {type(self.contacts).__name__}"
            )
        pos = _validate.array(self.positions, "positions", (None, 2))
        n = pos.shape[0]
        if n < 1:
            raise ShapeError("positions must hold at least one particle, got 0")
        radii = _validate.array(self.radii, "radii", (n,))
        if np.any(radii <= 0):
            raise InputError(f"radii must be > 0 m, got min {float(radii.min())!r}")
        self.contacts.check_ids(n)
        set_("positions", pos)
        set_("radii", radii)
        v = np.zeros((n, 2)) if self.velocities is None else self.velocities
        set_("velocities", _validate.array(v, "velocities", (n, 2)))
        w = np.zeros(n) if self.omega is None else self.omega
        set_("omega", _validate.array(w, "omega", (n,)))
        stress = love_weber_stress(self.box, self.contacts) if self.stress is None else self.stress
        set_("stress", _validate.array(stress, "stress", (2, 2)))
        if self.target_stress is not None:
            set_(
                "target_stress",
                _validate.array(self.target_stress, "target_stress", (2, 2), finite=False),
            )
        try:
            step = int(self.step)
            time = float(self.time)
        except (TypeError, ValueError):
            raise InputError(
                f"step must be an int and time a float, got {self.step!r}, {self.time!r}"
            ) from None
        if step < 0 or not math.isfinite(time):
            raise InputError(f"step must be >= 0 and time finite, got {step}, {time}")
        set_("step", step)
        set_("time", time)
        set_("diagnostics", _freeze(self.diagnostics))
        set_("metadata", _freeze(self.metadata))
        extra = {}
        for k, a in dict(self.extra or {}).items():
            if not isinstance(k, str) or not k.isidentifier():
                raise InputError(f"extra keys must be identifiers, got {k!r}")
            arr = np.array(a, copy=True)
            arr.setflags(write=False)
            extra[k] = arr
        set_("extra", MappingProxyType(extra))

    # -- construction from raw arrays -------------------------------------------------
    @classmethod
    def from_arrays(
        cls, *, box, positions, radii, pairs, fn, ft=None, normal=None, image=None, **kwargs
    ) -> Snapshot:
        """Build a Snapshot from plain arrays, as produced by other DEM codes.

        Parameters
        ----------
        box : Box or (Lx, Ly) or (Lx, Ly, xy)
            The cell, m. A tuple means a fully periodic cell.
        positions : (N, 2) array_like, m
        radii : (N,) array_like, m
        pairs : (M, 2) array_like of int
            Particle ids of each contact, in any order (swapped to ``i < j``, with the
            force direction flipped accordingly).
        fn : (M,) array_like, N
            Normal force magnitudes, ``>= 0``.
        ft : (M,) array_like, N, optional
            Signed tangential force for the pair *as given*.
        normal : (M, 2) array_like, optional
            Unit normal from ``pairs[:, 0]`` to ``pairs[:, 1]``; default from positions
            with the minimum image.
        image : (M, 2) array_like of int, optional
            Periodic image of the second particle; default from the minimum image.
        **kwargs
            Passed on to :class:`Snapshot` (step, time, stress, metadata, ...).

        Returns
        -------
        Snapshot
            The packing, with contacts stored as ``i < j``.

        Raises
        ------
        InputError
            If ``box`` is not a Box or a 2- or 3-tuple, a radius is ``<= 0``, the particles'
            extent exceeds 1.5 box lengths, a pair id is not an integer or lies
            outside ``[0, N)``, a contact pairs a particle with itself, two contacting
            particles share a position, or the same contact (same image) is listed twice.
        ShapeError
            If an array has the wrong shape or holds non-finite values.
        """
        if not isinstance(box, Box):
            b = tuple(np.asarray(box, dtype=float).ravel())
            if len(b) not in (2, 3):
                raise InputError(f"box must be a Box, (Lx, Ly) or (Lx, Ly, xy), got {box!r}")
            box = Box(*b)
        pos = _validate.array(positions, "positions", (None, 2))
        n = pos.shape[0]
        rad = _validate.array(radii, "radii", (n,))
        if np.any(rad <= 0):
            raise InputError(f"radii must be > 0 m, got min {float(rad.min())!r}")
        check_cell_holds(box, pos, rad)
        if len(pairs):
            pf = _validate.array(pairs, "pairs", (None, 2))
            if np.any(pf != np.round(pf)):
                bad = float(pf[pf != np.round(pf)][0])
                raise InputError(f"pairs must hold integer ids, got {bad!r}")
            p = pf.astype(np.int64)
        else:
            p = np.zeros((0, 2), np.int64)
        m = p.shape[0]
        fn = _validate.array(fn, "fn", (m,))
        ft = np.zeros(m) if ft is None else np.array(_validate.array(ft, "ft", (m,)))
        if m and (p.min() < 0 or p.max() >= n):
            raise InputError(f"pair ids must lie in [0, {n}), got range [{p.min()}, {p.max()}]")
        if m and np.any(p[:, 0] == p[:, 1]):
            raise InputError("a contact pairs a particle with itself")
        a, b = p[:, 0], p[:, 1]
        raw = pos[b] - pos[a]
        if image is None:
            img = -box.image_of(raw)
        else:
            img = np.array(_validate.array(image, "image", (m, 2), np.int64))
        branch = raw + box.shift(img)
        if normal is None:
            length = vec2.norm(branch)
            if m and np.any(length == 0):
                raise InputError("two contacting particles share the same position")
            nrm = branch / length[:, None] if m else np.zeros((0, 2))
        else:
            nrm = np.array(_validate.array(normal, "normal", (m, 2)))
        swap = a > b
        i = np.where(swap, b, a)
        j = np.where(swap, a, b)
        branch[swap] *= -1
        nrm[swap] *= -1
        img[swap] *= -1
        if m:  # the same pair through the same image twice is one contact listed twice
            key = np.column_stack([i, j, img])
            uniq, first, counts = np.unique(key, axis=0, return_index=True, return_counts=True)
            if np.any(counts > 1):
                k = int(np.flatnonzero(counts > 1)[0])
                a0, b0 = int(uniq[k][0]), int(uniq[k][1])
                raise InputError(
                    f"pairs lists the contact ({a0}, {b0}) {int(counts[k])} times (same image); "
                    "expected each contact once"
                )
        # Swapping i and j flips n and t; the force by i on j is minus the force by
        # j on i, so fn and the signed ft keep their values.
        rsum = rad[i] + rad[j]
        overlap = rsum - vec2.norm(branch)
        point = pos[i] + branch * (rad[i] / rsum)[:, None] if m else np.zeros((0, 2))
        c = ContactSet(
            i=i,
            j=j,
            fn=fn,
            ft=ft,
            normal=nrm,
            branch=branch,
            image=img,
            point=point,
            overlap=overlap,
        )
        return cls(box=box, positions=pos, radii=rad, contacts=c, **kwargs)

    # -- derived ------------------------------------------------------------------------
    @property
    def n_particles(self) -> int:
        """Number of particles ``N``."""
        return int(self.positions.shape[0])

    @property
    def pressure(self) -> float:
        """Mean stress ``p = (sigma_xx + sigma_yy) / 2``, N/m (2D)."""
        return float(0.5 * np.trace(self.stress))

    @property
    def deviator_ratio(self) -> float:
        """``q/p = (sigma_1 - sigma_2) / (sigma_1 + sigma_2)`` from the principal stresses."""
        w = np.linalg.eigvalsh(0.5 * (self.stress + self.stress.T))
        return float((w[1] - w[0]) / (w[1] + w[0]))

    def principal_stresses(self) -> tuple[np.ndarray, np.ndarray]:
        """Eigenvalues (ascending, N/m) and eigenvectors (columns) of the measured stress.

        Returns
        -------
        values : (2,) ndarray of float64, N/m
            Principal stresses, ascending (compression positive).
        vectors : (2, 2) ndarray of float64
            Unit eigenvectors as columns, ``vectors[:, k]`` for ``values[k]``.
        """
        return np.linalg.eigh(0.5 * (self.stress + self.stress.T))

    @property
    def porosity(self) -> float:
        """2D porosity of the packing, dimensionless (see :func:`porosity`)."""
        return porosity(self.box, self.radii)

    def coordination(self, exclude_rattlers: bool = False) -> float:
        """Mean number of contacts per particle (see :func:`coordination_number`).

        Parameters
        ----------
        exclude_rattlers : bool, optional
            Remove particles with fewer than 2 contacts, iteratively, first; default False.

        Returns
        -------
        float
            Contacts per particle, dimensionless.
        """
        return coordination_number(
            self.contacts, self.n_particles, exclude_rattlers=exclude_rattlers
        )

    def with_(self, **changes) -> Snapshot:
        """A copy with some fields replaced (validated again).

        Parameters
        ----------
        **changes
            Field names and their new values (e.g. ``stress=...``, ``step=...``).

        Returns
        -------
        Snapshot
            The new snapshot; this one is unchanged.
        """
        return replace(self, **changes)

    def to_dataframe(self, what: str = "particles"):
        """The particles or the contacts of this state as a pandas DataFrame (needs pandas).

        Parameters
        ----------
        what : {"particles", "contacts"}
            ``"particles"`` (default): one row per disc, columns ``id``, ``x``, ``y``
            (m), ``radius`` (m), ``vx``, ``vy`` (m/s), ``omega`` (rad/s), ``degree``
            (contacts of the disc), ``strength`` (sum of its contact force magnitudes,
            N). ``"contacts"``: one row per contact, as
            :meth:`ContactSet.to_dataframe`.

        Returns
        -------
        pandas.DataFrame
            Its ``attrs`` hold ``step``, ``time`` (s), ``pressure`` (N/m) and
            ``porosity`` of the state.

        Raises
        ------
        InputError
            If ``what`` is neither choice.
        ImportError
            If pandas is not installed.

        Examples
        --------
        >>> s = Snapshot.from_arrays(box=(4.0, 4.0), positions=[[0, 0], [1.9, 0]],
        ...                          radii=[1, 1], pairs=[(0, 1)], fn=[0.5])
        >>> s.to_dataframe()[["id", "x", "radius", "degree"]].values.tolist()
        [[0.0, 0.0, 1.0, 1.0], [1.0, 1.9, 1.0, 1.0]]
        >>> len(s.to_dataframe("contacts"))
        1
        """
        if what == "contacts":
            df = self.contacts.to_dataframe()
        elif what == "particles":
            pd = _tables.pandas("Snapshot.to_dataframe()")
            n = self.n_particles
            df = pd.DataFrame(
                {
                    "id": np.arange(n),
                    "x": self.positions[:, 0],
                    "y": self.positions[:, 1],
                    "radius": self.radii,
                    "vx": self.velocities[:, 0],
                    "vy": self.velocities[:, 1],
                    "omega": self.omega,
                    "degree": self.contacts.degree(n),
                    "strength": self.contacts.strength(n),
                }
            )
        else:
            raise InputError(f"what must be 'particles' or 'contacts', got {what!r}")
        df.attrs.update(
            step=self.step, time=self.time, pressure=self.pressure, porosity=self.porosity
        )
        return df

    def __repr__(self) -> str:
        # the summary, not every array (a dataclass repr of a 5000-disc packing is
        # tens of thousands of characters in a notebook cell)
        return self.summary()

    def _repr_html_(self) -> str:
        """A small HTML table for notebooks (Jupyter calls this to show a Snapshot)."""
        from html import escape

        s = self.stress
        rows = [
            ("particles", f"{self.n_particles}"),
            ("contacts", f"{len(self.contacts)}"),
            ("step", f"{self.step}"),
            ("pressure", f"{self.pressure:.6g} N/m"),
            ("stress xx, yy, xy", f"{s[0, 0]:.6g}, {s[1, 1]:.6g}, {s[0, 1]:.6g} N/m"),
            ("porosity", f"{self.porosity:.4f}"),
            ("cell", f"{self.box.Lx:.6g} x {self.box.Ly:.6g} m (tilt {self.box.xy:.3g} m)"),
        ]
        body = "".join(f"<tr><th>{escape(k)}</th><td>{escape(v)}</td></tr>" for k, v in rows)
        return f"<table><caption>forcenet Snapshot</caption>{body}</table>"

    def summary(self) -> str:
        """A short text summary (the numbers, the interval, the verdict).

        Returns
        -------
        str
            Human-readable text, one line or a few.
        """
        s = self.stress
        return (
            f"Snapshot(step={self.step}, N={self.n_particles}, contacts={len(self.contacts)}, "
            f"p={self.pressure:.6g} N/m, sigma_xx={s[0, 0]:.6g}, sigma_yy={s[1, 1]:.6g}, "
            f"sigma_xy={s[0, 1]:.6g}, porosity={self.porosity:.4f})"
        )
