"""Contact arrays of one state.

A :class:`ContactSet` stores M contacts as parallel arrays (``i < j``). The force
exerted *by* particle ``i`` *on* particle ``j`` is ``f = fn * n + ft * t`` with
``n`` the unit normal from ``i`` to ``j`` and ``t = (-n_y, n_x)``; ``i`` receives
``-f`` (Newton's third law). ``fn >= 0`` is repulsive. The branch vector points from
the centre of ``i`` to the centre of the periodic image ``image`` of ``j``.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

from forcenet import _tables, _validate
from forcenet.core import vec2
from forcenet.errors import InputError, ShapeError

__all__ = ["ContactSet", "prune_rattlers"]


@dataclass(frozen=True, eq=False)
class ContactSet:
    """Arrays describing M contacts.

    Parameters
    ----------
    i, j : (M,) ndarray of int64
        Particle ids, ``0 <= i < j``.
    fn : (M,) ndarray of float64, N
        Normal force magnitude, ``>= 0``.
    ft : (M,) ndarray of float64, N, optional
        Signed tangential force along ``t = (-n_y, n_x)``. Default 0.
    normal : (M, 2) ndarray of float64, optional
        Unit normal from i to j. Default: the branch direction.
    branch : (M, 2) ndarray of float64, m, optional
        Centre-to-centre vector from i to the image of j. Required unless
        ``normal`` is given (then zeros).
    image : (M, 2) ndarray of int64, optional
        Periodic image of j used by the contact. Default 0.
    point : (M, 2) ndarray of float64, m, optional
        Contact point. Default NaN-free zeros when unknown.
    overlap : (M,) ndarray of float64, m, optional
        ``r_i + r_j - |branch|``. Default 0.
    sliding : (M,) ndarray of bool, optional
        Whether the contact is at the Coulomb limit. Default False.
    spring : (M,) ndarray of float64, m, optional
        Tangential spring elongation (contact history, for exact resume). Default 0.

    Examples
    --------
    >>> c = ContactSet(i=[0], j=[1], fn=[2.0], branch=[[1.0, 0.0]])
    >>> c.forces().tolist()
    [[2.0, 0.0]]
    >>> c.degree(3).tolist()
    [1, 1, 0]
    """

    i: np.ndarray
    j: np.ndarray
    fn: np.ndarray
    ft: np.ndarray | None = None
    normal: np.ndarray | None = None
    branch: np.ndarray | None = None
    image: np.ndarray | None = None
    point: np.ndarray | None = None
    overlap: np.ndarray | None = None
    sliding: np.ndarray | None = None
    spring: np.ndarray | None = None

    def __repr__(self) -> str:
        # counts and force scale, not every array (notebooks print the repr)
        n = len(self)
        if n == 0:
            return "ContactSet(0 contacts)"
        mag = self.magnitude()
        return (
            f"ContactSet({n} contacts, mean |f| {float(mag.mean()):.4g} N, "
            f"max {float(mag.max()):.4g} N)"
        )

    def __post_init__(self):
        set_ = lambda k, v: object.__setattr__(self, k, v)  # noqa: E731
        i = _validate.array(self.i, "contacts.i", (None,), np.int64)
        m = i.shape[0]
        j = _validate.array(self.j, "contacts.j", (m,), np.int64)
        fn = _validate.array(self.fn, "contacts.fn", (m,))
        if m and np.any(i < 0):
            raise InputError(f"contacts.i must be >= 0, got min {i.min()}")
        if m and np.any(i >= j):
            k = int(np.argmax(i >= j))
            raise InputError(f"contacts must have i < j, got i={i[k]}, j={j[k]} at contact {k}")
        if m and np.any(fn < 0):
            k = int(np.argmin(fn))
            raise InputError(f"contacts.fn must be >= 0 N, got {float(fn[k])!r} at contact {k}")
        set_("i", i)
        set_("j", j)
        set_("fn", fn)
        zeros = np.zeros(m)
        set_("ft", _validate.array(zeros if self.ft is None else self.ft, "contacts.ft", (m,)))
        if self.branch is None and self.normal is None:
            raise InputError("ContactSet needs a branch vector or a normal for every contact")
        branch = np.zeros((m, 2)) if self.branch is None else self.branch
        set_("branch", _validate.array(branch, "contacts.branch", (m, 2)))
        if self.normal is None:
            length = vec2.norm(self.branch)
            if m and np.any(length <= 0):
                raise InputError("contacts.branch has zero length; cannot derive a normal")
            normal = self.branch / length[:, None] if m else np.zeros((0, 2))
        else:
            normal = self.normal
        normal = _validate.array(normal, "contacts.normal", (m, 2))
        if m and not np.allclose(vec2.norm(normal), 1.0, rtol=0, atol=1e-6):
            raise InputError("contacts.normal must hold unit vectors (|n| = 1 within 1e-6)")
        set_("normal", normal)
        img = np.zeros((m, 2), np.int64) if self.image is None else self.image
        set_("image", _validate.array(img, "contacts.image", (m, 2), np.int64))
        pt = np.zeros((m, 2)) if self.point is None else self.point
        set_("point", _validate.array(pt, "contacts.point", (m, 2)))
        ov = zeros if self.overlap is None else self.overlap
        set_("overlap", _validate.array(ov, "contacts.overlap", (m,)))
        sl = np.zeros(m, bool) if self.sliding is None else self.sliding
        set_("sliding", _validate.array(sl, "contacts.sliding", (m,), bool))
        sp = zeros if self.spring is None else self.spring
        set_("spring", _validate.array(sp, "contacts.spring", (m,)))

    # -- basics ------------------------------------------------------------------------
    def __len__(self) -> int:
        return int(self.i.shape[0])

    @classmethod
    def empty(cls) -> ContactSet:
        """A ContactSet with no contacts.

        Returns
        -------
        ContactSet
            Zero contacts, every field of length 0.
        """
        return cls(
            i=np.zeros(0, np.int64),
            j=np.zeros(0, np.int64),
            fn=np.zeros(0),
            branch=np.zeros((0, 2)),
        )

    def arrays(self) -> dict[str, np.ndarray]:
        """All fields as a dict of arrays (read-only views).

        Returns
        -------
        dict of str to ndarray
            Field name -> read-only array.
        """
        return {f.name: getattr(self, f.name) for f in fields(self)}

    def to_dataframe(self):
        """One row per contact, as a pandas DataFrame (needs pandas).

        Columns: ``i``, ``j``, ``fn`` (N), ``ft`` (N), ``f`` (``|f|``, N), then each
        (M, 2) field as two columns ``normal_x``, ``normal_y``, ``branch_x``,
        ``branch_y`` (m), ``image_x``, ``image_y``, ``point_x``, ``point_y`` (m), and
        ``overlap`` (m), ``sliding``, ``spring`` (m).

        Returns
        -------
        pandas.DataFrame
            M rows, in the order of the arrays.

        Raises
        ------
        ImportError
            If pandas is not installed.

        Examples
        --------
        >>> c = ContactSet(i=[0], j=[1], fn=[2.0], branch=[[1.0, 0.0]])
        >>> c.to_dataframe()[["i", "j", "fn", "f", "normal_x", "branch_y"]].values.tolist()
        [[0.0, 1.0, 2.0, 2.0, 1.0, 0.0]]
        """
        pd = _tables.pandas("ContactSet.to_dataframe()")
        cols: dict = {"i": self.i, "j": self.j, "fn": self.fn, "ft": self.ft}
        cols["f"] = self.magnitude()
        for name in ("normal", "branch", "image", "point", "overlap", "sliding", "spring"):
            _tables.split_xy(cols, name, getattr(self, name))
        return pd.DataFrame(cols)

    def select(self, mask) -> ContactSet:
        """A new ContactSet with the contacts where ``mask`` (bool or indices) holds.

        Parameters
        ----------
        mask : (M,) array_like of bool, or array_like of int
            Contacts to keep.

        Returns
        -------
        ContactSet
            The selected contacts.
        """
        return ContactSet(**{k: v[mask] for k, v in self.arrays().items()})

    def check_ids(self, n_particles: int) -> None:
        """Raise InputError if any id is >= ``n_particles``.

        Parameters
        ----------
        n_particles : int
            Number of particles of the state.

        Raises
        ------
        InputError
            If a contact refers to a particle id >= ``n_particles``.
        """
        if len(self) and int(self.j.max()) >= n_particles:
            raise InputError(
                f"contact id {int(self.j.max())} out of range for {n_particles} particles"
            )

    # -- derived quantities ---------------------------------------------------------------
    @property
    def tangent(self) -> np.ndarray:
        """(M, 2) unit tangents ``t = (-n_y, n_x)``."""
        return np.stack([-self.normal[:, 1], self.normal[:, 0]], axis=1)

    def forces(self) -> np.ndarray:
        """(M, 2) ndarray of float64, N: force by i on j, ``fn n + ft t``.

        Returns
        -------
        (M, 2) ndarray of float64, N
            Contact force vectors, by i on j.
        """
        return self.fn[:, None] * self.normal + self.ft[:, None] * self.tangent

    def magnitude(self, which: str = "total") -> np.ndarray:
        """(M,) force magnitude in N: ``"total"`` (|f|) or ``"normal"`` (fn).

        Parameters
        ----------
        which : {'total', 'normal'}
            ``|f|`` or the normal force ``fn``.

        Returns
        -------
        (M,) ndarray of float64, N
            Force magnitudes.

        Raises
        ------
        InputError
            If ``which`` is neither choice.
        """
        if which == "normal":
            return self.fn.copy()
        if which == "total":
            return vec2.hypot(self.fn, self.ft)
        raise InputError(f"which must be 'total' or 'normal', got {which!r}")

    def components(self, frame=None) -> np.ndarray:
        """(M, 2) force components in N along the columns of ``frame``.

        Parameters
        ----------
        frame : (2, 2) array_like, optional
            Orthonormal basis vectors as columns (e.g. stress eigenvectors).
            Default: the identity (x, y components).

        Returns
        -------
        (M, 2) ndarray of float64, N
            Force components along the two basis vectors.

        Raises
        ------
        ShapeError
            If ``frame`` is not (2, 2).
        """
        f = self.forces()
        if frame is None:
            return f
        e = np.asarray(frame, dtype=np.float64)
        if e.shape != (2, 2):
            raise ShapeError(f"frame must have shape (2, 2), got {e.shape}")
        return vec2.transform(e.T, f)  # f @ e, without BLAS

    def degree(self, n_particles: int) -> np.ndarray:
        """(N,) number of contacts of each particle.

        Parameters
        ----------
        n_particles : int
            Number of particles of the state.

        Returns
        -------
        (N,) ndarray of int64
            Contacts per particle.
        """
        self.check_ids(n_particles)
        return np.bincount(self.i, minlength=n_particles) + np.bincount(
            self.j, minlength=n_particles
        )

    def strength(self, n_particles: int, which: str = "total") -> np.ndarray:
        """(N,) ndarray, N: sum of contact force magnitudes on each particle.

        Parameters
        ----------
        n_particles : int
            Number of particles of the state.
        which : {'total', 'normal'}
            Force measure summed: ``|f|`` or ``fn``.

        Returns
        -------
        (N,) ndarray of float64, N
            Strength of each particle.
        """
        self.check_ids(n_particles)
        w = self.magnitude(which)
        return np.bincount(self.i, w, n_particles) + np.bincount(self.j, w, n_particles)

    def net_force(self, n_particles: int) -> np.ndarray:
        """(N, 2) ndarray, N: sum of contact forces acting on each particle.

        Parameters
        ----------
        n_particles : int
            Number of particles of the state.

        Returns
        -------
        (N, 2) ndarray of float64, N
            Net contact force on each particle.
        """
        self.check_ids(n_particles)
        f = self.forces()
        out = np.zeros((n_particles, 2))
        np.add.at(out, self.j, f)
        np.add.at(out, self.i, -f)
        return out


def prune_rattlers(i, j, n_particles: int, min_contacts: int, keep=None):
    """Remove particles with fewer than ``min_contacts`` contacts, iteratively.

    Removing a rattler removes its contacts, which may turn a neighbour into one, so
    the test repeats until nothing changes.

    Parameters
    ----------
    i, j : (M,) ndarray of int
        Particle ids of each contact.
    n_particles : int
    min_contacts : int
    keep : (M,) ndarray of bool, optional
        Contacts to count at all (e.g. ``fn > 0``); default every contact.

    Returns
    -------
    rattler : (N,) ndarray of bool
    kept : (M,) ndarray of bool
        Contacts in ``keep`` between two non-rattlers.

    Examples
    --------
    >>> r, k = prune_rattlers(np.array([0, 1, 0, 2]), np.array([1, 2, 2, 3]), 4, 2)
    >>> r.tolist(), k.tolist()
    ([False, False, False, True], [True, True, True, False])
    """
    keep_c = np.ones(len(i), bool) if keep is None else np.array(keep, dtype=bool)
    keep_p = np.ones(n_particles, bool)
    while True:
        deg = np.bincount(i[keep_c], minlength=n_particles) + np.bincount(
            j[keep_c], minlength=n_particles
        )
        new = keep_p & (deg >= min_contacts)
        if np.array_equal(new, keep_p):
            return ~keep_p, keep_c
        keep_p = new
        keep_c &= keep_p[i] & keep_p[j]
