"""Exact incremental response of a static packing: the contact stiffness matrix.

For a packing in static equilibrium under a stress-controlled periodic cell, the
change of every contact force under a small macroscopic stress increment (without
contact changes) is the solution of one sparse linear system. This module assembles
that system and solves it.

Degrees of freedom
    For every non-rattler disc k the fluctuating translation ``u_k`` (m) and the
    rotation ``theta_k`` (rad); for the cell the displacement gradient ``E`` (upper
    triangular, the HOOMD convention of :class:`forcenet.box.Box`: the cell matrix
    becomes ``(I + E) h``), components ``E_xx, E_yy, E_xy``. The branch vector of
    contact c changes by ``dl = u_j - u_i + E l`` and the physical displacement of a
    centre is ``dx_k = E x_k + u_k``.

Contact law (the paper's, and the DEM engine's)
    ``fn = kn * overlap``, ``kn = E_Y * 2 r_i r_j / (r_i + r_j)``, tangential spring
    ``dft = -kt * ds`` with the relative tangential displacement
    ``ds = t . dl - (a_i dtheta_i + a_j dtheta_j)`` (``a`` the lever arms),
    ``kt = ratio * kn``, Coulomb limit ``|ft| <= mu fn``. The tangential force is a
    scalar along ``t = (-n_y, n_x)`` and turns with the normal.

Equations
    Force and torque balance of every active disc, and the stress-control condition
    of the cell ``sum_c f_c (x) l_c = A (sigma_0 + d sigma)`` on the controlled
    components (xx, yy and the xy entry ``sum f_x l_y``, the one conjugate to
    ``E_xy``), linearised exactly. The linearisation contains the material part
    ``B^T D B`` (symmetric, positive semi-definite) and the geometric (pre-stress)
    part: rotation of the normal and of the tangential force with the branch vector
    (``fn dn + ft dt``), the change of the lever arms, the ``f (x) dl`` term of the
    Love-Weber sum and the change of the cell area (Cauchy stress control).

Sliding contacts
    Contacts at the Coulomb limit lose their tangential spring and keep the force on
    the cone, ``dft = s mu dfn`` (``s = sign ft``). After the solve a sliding contact
    is checked for consistency: its plastic slip must oppose its tangential force;
    if it does not, the contact unloads elastically (sticks) and the system is solved
    again, until the sliding set is stable.

Examples
--------
>>> from forcenet.stiffness import hexagonal_lattice, incremental_response
>>> s = hexagonal_lattice(4, 4, radius=1e-3, pressure=200.0, E=1e9)
>>> r = incremental_response(s, [2.0, 2.0], E=1e9, kt_ratio=1.0, mu=0.5)
>>> d = 2e-3 - s.contacts.overlap[0]
>>> bool(np.allclose(r.dfn, 2.0 * d / np.sqrt(3) / (1 + 200.0 / (np.sqrt(3) * 1e9 * 1e-3)),
...                  rtol=1e-9, atol=0))
True
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from forcenet.box import Box
from forcenet.contacts import ContactSet, prune_rattlers
from forcenet.errors import DegenerateDataError, InputError
from forcenet.snapshot import Snapshot, love_weber_stress

__all__ = [
    "ContactLaw",
    "contact_law",
    "StiffnessMatrix",
    "assemble_stiffness",
    "IncrementalResponse",
    "incremental_response",
    "IncrementComparison",
    "compare_with_increment",
    "find_rattlers",
    "square_lattice",
    "hexagonal_lattice",
]

_CELL = ("xx", "yy", "xy")
# Keys under which engines store the contact-law parameters in metadata["params"].
_E_KEYS = ("E", "youngs_modulus", "young")
_RATIO_KEYS = ("kt_ratio", "kt_kn", "kt_over_kn", "stiffness_ratio")
_MU_KEYS = ("mu", "friction")


# ---------------------------------------------------------------------------------
# contact law
# ---------------------------------------------------------------------------------
@dataclass(frozen=True)
class ContactLaw:
    """Linear spring-friction contact law of the paper.

    Parameters
    ----------
    E : float, Pa (N/m^2)
        Stiffness parameter: ``kn = E * 2 r_i r_j / (r_i + r_j)`` (N/m).
    kt_ratio : float, dimensionless
        ``kt = kt_ratio * kn``, >= 0.
    mu : float, dimensionless
        Coulomb friction coefficient, >= 0.
    lever : {"contact", "radius"}
        Lever arm of the tangential force about a centre: the distance to the contact
        point ``r - overlap / 2`` (default; the DEM engine's and YADE's choice, which
        keeps the Love-Weber stress symmetric at equilibrium) or the radius ``r``.
    """

    E: float
    kt_ratio: float = 1.0
    mu: float = 0.5
    lever: str = "contact"

    def __post_init__(self):
        for name in ("E", "kt_ratio", "mu"):
            v = getattr(self, name)
            try:
                fv = float(v)
            except (TypeError, ValueError):
                raise InputError(f"contact law {name} must be a number, got {v!r}") from None
            object.__setattr__(self, name, fv)
        if not (math.isfinite(self.E) and self.E > 0):
            raise InputError(f"contact law E must be > 0 Pa, got {self.E!r}")
        if not (math.isfinite(self.kt_ratio) and self.kt_ratio >= 0):
            raise InputError(f"kt_ratio must be >= 0, got {self.kt_ratio!r}")
        if not (math.isfinite(self.mu) and self.mu >= 0):
            raise InputError(f"mu must be >= 0, got {self.mu!r}")
        if self.lever not in ("radius", "contact"):
            raise InputError(f"lever must be 'radius' or 'contact', got {self.lever!r}")

    def kn(self, ri, rj) -> np.ndarray:
        """Normal stiffness (N/m) of contacts between radii ``ri`` and ``rj`` (m)."""
        ri = np.asarray(ri, dtype=np.float64)
        rj = np.asarray(rj, dtype=np.float64)
        return self.E * 2.0 * ri * rj / (ri + rj)

    def to_dict(self) -> dict:
        return {"E": self.E, "kt_ratio": self.kt_ratio, "mu": self.mu, "lever": self.lever}


def _first(params, keys):
    for k in keys:
        if k in params and params[k] is not None:
            return params[k]
    return None


def contact_law(
    snapshot: Snapshot | None = None, *, E=None, kt_ratio=None, mu=None, lever=None
) -> ContactLaw:
    """The contact law of a snapshot: its ``metadata["params"]``, else the arguments.

    Values stored in the snapshot take precedence; an argument fills in what is
    missing. Raises InputError when E is found nowhere.
    """
    params = {}
    if snapshot is not None:
        params = dict(snapshot.metadata.get("params", {}) or {})
    vals = {
        "E": _first(params, _E_KEYS),
        "kt_ratio": _first(params, _RATIO_KEYS),
        "mu": _first(params, _MU_KEYS),
        "lever": params.get("lever"),
    }
    for name, arg in (("E", E), ("kt_ratio", kt_ratio), ("mu", mu), ("lever", lever)):
        if vals[name] is None:
            vals[name] = arg
    if vals["E"] is None:
        raise InputError(
            "no contact stiffness: snapshot.metadata['params'] has no 'E' and no E= was given"
        )
    defaults = {"kt_ratio": 1.0, "mu": 0.5, "lever": "contact"}
    return ContactLaw(
        **{k: (defaults[k] if v is None and k in defaults else v) for k, v in vals.items()}
    )


# ---------------------------------------------------------------------------------
# rattlers
# ---------------------------------------------------------------------------------
def find_rattlers(contacts: ContactSet, n_particles: int, min_contacts: int = 2):
    """Iteratively remove discs with fewer than ``min_contacts`` force-bearing contacts.

    Returns
    -------
    rattler : (N,) ndarray of bool
    active_contact : (M,) ndarray of bool
        Contacts with ``fn > 0`` between two non-rattlers.
    """
    return prune_rattlers(contacts.i, contacts.j, n_particles, min_contacts, keep=contacts.fn > 0)


# ---------------------------------------------------------------------------------
# assembly
# ---------------------------------------------------------------------------------
def _local_blocks(snapshot, law, active, slide, sign, geometric, rs, L):
    """Per-contact 9x9 tangent blocks (scaled), for the active contacts.

    Local order of unknowns and equations: (u_ix, u_iy, th_i, u_jx, u_jy, th_j,
    E_xx, E_yy, E_xy). Returns K_loc of shape (m, 9, 9) with K = -dQ/dq.
    """
    c = snapshot.contacts
    i, j = c.i[active], c.j[active]
    n, br = c.normal[active], c.branch[active]
    t = np.stack([-n[:, 1], n[:, 0]], axis=1)
    fn, ft = c.fn[active], c.ft[active]
    ov = c.overlap[active]
    ri, rj = snapshot.radii[i], snapshot.radii[j]
    kn = law.kn(ri, rj)
    kt = law.kt_ratio * kn
    if law.lever == "contact":
        ai, aj = ri - 0.5 * ov, rj - 0.5 * ov
    else:
        ai, aj = ri, rj
    m = i.size
    lx, ly = br[:, 0], br[:, 1]
    dist = np.linalg.norm(br, axis=1)

    # dl = L v, rows x and y of the branch-vector change.
    Lm = np.zeros((m, 2, 9))
    Lm[:, 0, 0] = -1.0
    Lm[:, 1, 1] = -1.0
    Lm[:, 0, 3] = 1.0
    Lm[:, 1, 4] = 1.0
    Lm[:, 0, 6] = lx
    Lm[:, 0, 8] = ly
    Lm[:, 1, 7] = ly
    gn = np.einsum("ma,mav->mv", n, Lm)  # normal approach  n . dl
    gt = np.einsum("ma,mav->mv", t, Lm)  # tangential       t . dl
    slip = gt.copy()
    slip[:, 2] -= ai
    slip[:, 5] -= aj

    dfn = -kn[:, None] * gn
    dft = np.where(slide[:, None], (sign * law.mu)[:, None] * dfn, -kt[:, None] * slip)
    df = n[:, :, None] * dfn[:, None, :] + t[:, :, None] * dft[:, None, :]
    dtau_i = -ai[:, None] * dft
    dtau_j = -aj[:, None] * dft
    f = fn[:, None] * n + ft[:, None] * t
    if geometric:
        # dn = t (t.dl)/|l|, dt = -n (t.dl)/|l|: the force turns with the branch.
        w = (fn[:, None] * t - ft[:, None] * n) / dist[:, None]
        df = df + w[:, :, None] * gt[:, None, :]
        if law.lever == "contact":
            # a = r - overlap/2 grows by (n . dl)/2.
            dtau_i = dtau_i - 0.5 * ft[:, None] * gn
            dtau_j = dtau_j - 0.5 * ft[:, None] * gn
    q_xx = df[:, 0] * lx[:, None]
    q_yy = df[:, 1] * ly[:, None]
    q_xy = df[:, 0] * ly[:, None]
    if geometric:
        q_xx = q_xx + f[:, 0:1] * Lm[:, 0]
        q_yy = q_yy + f[:, 1:2] * Lm[:, 1]
        q_xy = q_xy + f[:, 0:1] * Lm[:, 1]
    J = np.stack(
        [-df[:, 0], -df[:, 1], dtau_i, df[:, 0], df[:, 1], dtau_j, q_xx, q_yy, q_xy], axis=1
    )
    sc = np.array([1.0, 1.0, 1.0 / rs, 1.0, 1.0, 1.0 / rs, 1.0 / L, 1.0 / L, 1.0 / L])
    K = -J * sc[None, :, None] * sc[None, None, :]
    return K, i, j


def _scatter_blocks(Kl, ci, cj, nd):
    """Sum per-contact 9x9 blocks into (kpp sparse, kpc (nd, 3), kcp (3, nd), kcc (3, 3))."""
    gd = np.stack([3 * ci, 3 * ci + 1, 3 * ci + 2, 3 * cj, 3 * cj + 1, 3 * cj + 2], axis=1)
    rows = np.broadcast_to(gd[:, :, None], (gd.shape[0], 6, 6)).ravel()
    cols = np.broadcast_to(gd[:, None, :], (gd.shape[0], 6, 6)).ravel()
    kpp = sp.coo_matrix((Kl[:, :6, :6].ravel(), (rows, cols)), shape=(nd, nd)).tocsr()
    kpc = np.stack(
        [np.bincount(gd.ravel(), Kl[:, :6, 6 + k].ravel(), nd) for k in range(3)], axis=1
    )
    kcp = np.stack(
        [np.bincount(gd.ravel(), Kl[:, 6 + k, :6].ravel(), nd) for k in range(3)], axis=0
    )
    return kpp, kpc, kcp, Kl[:, 6:, 6:].sum(axis=0)


@dataclass(frozen=True, eq=False)
class StiffnessMatrix:
    """The assembled tangent stiffness of a packing (all discs, all cell strains).

    The unknowns are scaled to metres: ``(u_x, u_y, r_s theta)`` per disc, then
    ``sqrt(A) (E_xx, E_yy, E_xy)``; the equations to newtons likewise. ``K @ q``
    is minus the change of the generalised out-of-balance force; ``K`` restricted to
    :attr:`free` is what :meth:`solve` factorises.

    Attributes
    ----------
    K : scipy.sparse.csr_matrix, (3N + 3, 3N + 3), N/m
    snapshot : Snapshot
    law : ContactLaw
    geometric : bool
        Whether the pre-stress (geometric) terms are included.
    rattler : (N,) ndarray of bool
    active_contact : (M,) ndarray of bool
    sliding : (M,) ndarray of bool
        Contacts treated as sliding (on the cone) in this matrix.
    spin_free : (N,) ndarray of bool
        Active discs whose rotation meets no tangential spring (dropped unknown).
    released : (M,) ndarray of bool
        Load-bearing reference contacts that open in the increment; their force is
        a load on the rest of the network.
    rot_scale, cell_scale : float, m
        ``r_s`` (mean radius) and ``sqrt(A)``.
    sigma0 : (2, 2) ndarray, N/m
        Love-Weber stress of the reference contacts.
    assembly_seconds : float, s
    """

    K: Any
    snapshot: Snapshot
    law: ContactLaw
    geometric: bool
    rattler: np.ndarray
    active_contact: np.ndarray
    sliding: np.ndarray
    spin_free: np.ndarray
    released: np.ndarray
    rot_scale: float
    cell_scale: float
    sigma0: np.ndarray
    assembly_seconds: float
    _blocks: dict = field(default_factory=dict, repr=False)

    @property
    def n_particles(self) -> int:
        return self.snapshot.n_particles

    def particle_dofs(self) -> np.ndarray:
        """Indices of the free particle unknowns (one translation pinned)."""
        n = self.n_particles
        act = np.flatnonzero(~self.rattler)
        if act.size == 0:
            raise DegenerateDataError("every disc is a rattler; nothing carries load")
        keep = np.zeros(3 * n, bool)
        keep[3 * act] = True
        keep[3 * act + 1] = True
        keep[3 * act + 2] = ~self.spin_free[act]
        # Pin the translation of one disc: removes the global translation mode.
        keep[3 * act[0]] = False
        keep[3 * act[0] + 1] = False
        return np.flatnonzero(keep)

    def is_symmetric(self, rtol: float = 1e-10) -> bool:
        """Whether K equals its transpose to ``rtol`` of its largest entry."""
        d = abs(self.K - self.K.T)
        big = abs(self.K).max()
        return bool(d.max() <= rtol * big) if d.nnz else True

    def solve(self, dsigma, *, method: str = "lu", cg_rtol: float = 1e-12, ordering: str = "auto"):
        """Raw scaled solution ``(q, dsigma, seconds, residual, n_floppy)`` for the
        current sliding set; :func:`incremental_response` is the user-facing solver."""
        order = particle_order(self, ordering) if method == "lu" else None
        return _solve(self, dsigma, method=method, cg_rtol=cg_rtol, order=order)


def assemble_stiffness(
    snapshot: Snapshot,
    *,
    law: ContactLaw | None = None,
    E=None,
    kt_ratio=None,
    mu=None,
    lever=None,
    geometric: bool = True,
    sliding=None,
    slide_sign=None,
    slide_offset=None,
    open_contacts=None,
    min_contacts: int | None = None,
    slide_tol: float = 1e-6,
    _base: StiffnessMatrix | None = None,
) -> StiffnessMatrix:
    """Assemble the tangent stiffness matrix of a periodic packing.

    Parameters
    ----------
    snapshot : Snapshot
        A static packing in a fully periodic cell.
    law : ContactLaw, optional
        Contact law; default from ``snapshot.metadata["params"]`` and the arguments
        ``E`` (Pa), ``kt_ratio``, ``mu``, ``lever`` (see :func:`contact_law`).
    geometric : bool
        Include the pre-stress (geometric) terms. Default True.
    sliding : (M,) array_like of bool, optional
        Contacts to treat as sliding. Default: ``contacts.sliding`` or
        ``|ft| >= mu fn (1 - slide_tol)``.
    min_contacts : int, optional
        Rattler threshold: discs with fewer force-bearing contacts are removed
        iteratively. Default 2 with friction, 3 without.
    slide_sign : (M,) array_like of float, optional
        Direction ``s = +-1`` of the tangential force of the sliding contacts
        (default ``sign ft``).
    slide_offset : (M,) array_like of float, N, optional
        For contacts that reach the cone during a finite increment: the jump
        ``s mu fn - ft`` that puts the reference force on the cone; applied as a load.
    open_contacts : (M,) array_like of bool, optional
        Contacts that open during the increment: no stiffness, and their reference
        force is released onto the network (a load on the remaining contacts), as
        are the contacts of discs that become rattlers because of them.
    slide_tol : float
        Relative tolerance of the Coulomb-limit test.

    Returns
    -------
    StiffnessMatrix
    """
    t0 = time.perf_counter()
    if not isinstance(snapshot, Snapshot):
        raise InputError(f"snapshot must be a forcenet Snapshot, got {type(snapshot).__name__}")
    box = snapshot.box
    if not all(box.periodic):
        raise InputError(
            f"the stiffness matrix needs a fully periodic cell, got periodic={box.periodic}"
        )
    law = (
        law
        if law is not None
        else contact_law(snapshot, E=E, kt_ratio=kt_ratio, mu=mu, lever=lever)
    )
    c = snapshot.contacts
    m_all = len(c)
    n = snapshot.n_particles
    frictional = law.kt_ratio > 0 and law.mu > 0
    if min_contacts is None:
        min_contacts = 2 if frictional else 3
    rattler0, active0 = find_rattlers(c, n, int(min_contacts))
    if open_contacts is None:
        rattler, active = rattler0, active0
        released = np.zeros(m_all, bool)
    else:
        opened = np.array(open_contacts, dtype=bool)
        if opened.shape != (m_all,):
            raise InputError(f"open_contacts must have shape ({m_all},), got {opened.shape}")
        reduced = c.select(~opened) if opened.any() else c
        keep = np.flatnonzero(~opened)
        rattler, act_r = find_rattlers(reduced, n, int(min_contacts))
        active = np.zeros(m_all, bool)
        active[keep[act_r]] = True
        # Forces that were carried in the reference state and no longer are.
        released = active0 & ~active
    if sliding is None:
        slide = np.asarray(c.sliding, bool) | (np.abs(c.ft) >= law.mu * c.fn * (1 - slide_tol))
    else:
        slide = np.array(sliding, dtype=bool)
        if slide.shape != (m_all,):
            raise InputError(f"sliding must have shape ({m_all},), got {slide.shape}")
    if not frictional:
        slide = np.zeros(m_all, bool) if law.kt_ratio == 0 else np.ones(m_all, bool)
    sign_all = np.where(c.ft >= 0, 1.0, -1.0)
    if slide_sign is not None:
        sign_all = np.where(slide, np.sign(np.asarray(slide_sign, dtype=float)), sign_all)
    offset = np.zeros(m_all) if slide_offset is None else np.array(slide_offset, dtype=float)
    if offset.shape != (m_all,):
        raise InputError(f"slide_offset must have shape ({m_all},), got {offset.shape}")
    if law.mu == 0:
        slide = np.ones(m_all, bool)
    rs = float(np.mean(snapshot.radii))
    L = math.sqrt(box.area)
    sig0 = love_weber_stress(box, c)

    a = np.flatnonzero(active)
    # Rotations with no tangential spring at all are not unknowns.
    stick = a[~slide[a]] if law.kt_ratio > 0 else a[:0]
    has_spring = np.zeros(n, bool)
    has_spring[c.i[stick]] = True
    has_spring[c.j[stick]] = True
    spin_free = ~rattler & ~has_spring

    base = _base
    if base is not None and not (
        base.snapshot is snapshot
        and base.law == law
        and base.geometric == bool(geometric)
        and np.array_equal(base.active_contact, active)
        and np.array_equal(base.released, released)
    ):
        base = None
    if base is None:
        Kl, ci, cj = _local_blocks(snapshot, law, a, slide[a], sign_all[a], geometric, rs, L)
        kpp, kpc, kcp, kcc = _scatter_blocks(Kl, ci, cj, 3 * n)
        if geometric:
            # Cauchy stress control: d(A sigma0) = A sigma0 (E_xx + E_yy); scaled by 1/A.
            s0 = np.array([sig0[0, 0], sig0[1, 1], sig0[0, 1]])
            kcc[:, 0] += s0
            kcc[:, 1] += s0
    else:
        # Same contacts as ``base``, other sliding states: add the change of the
        # blocks of the contacts whose state changed (a few percent of them).
        bb = base._blocks
        old_slide, old_sign = base.sliding, bb["sign"]
        new_slide = slide & active
        k = np.flatnonzero(
            active & ((new_slide != old_slide) | (new_slide & (sign_all != old_sign)))
        )
        kpp, kpc, kcp, kcc = bb["kpp"], bb["kpc"], bb["kcp"], bb["kcc"]
        if k.size:
            Kn, ci, cj = _local_blocks(snapshot, law, k, slide[k], sign_all[k], geometric, rs, L)
            Ko, _, _ = _local_blocks(snapshot, law, k, old_slide[k], old_sign[k], geometric, rs, L)
            dpp, dpc, dcp, dcc = _scatter_blocks(Kn - Ko, ci, cj, 3 * n)
            kpp, kpc, kcp, kcc = kpp + dpp, kpc + dpc, kcp + dcp, kcc + dcc
    K = sp.bmat([[kpp, sp.csr_matrix(kpc)], [sp.csr_matrix(kcp), sp.csr_matrix(kcc)]], format="csr")
    return StiffnessMatrix(
        K=K,
        snapshot=snapshot,
        law=law,
        geometric=bool(geometric),
        rattler=rattler,
        active_contact=active,
        sliding=slide & active,
        spin_free=spin_free,
        released=released,
        rot_scale=rs,
        cell_scale=L,
        sigma0=sig0,
        assembly_seconds=time.perf_counter() - t0,
        _blocks={
            "kpp": kpp,
            "kpc": kpc,
            "kcp": kcp,
            "kcc": kcc,
            "sign": sign_all,
            "offset": np.where(slide & active, offset, 0.0),
        },
    )


# ---------------------------------------------------------------------------------
# solution
# ---------------------------------------------------------------------------------
def _parse_dsigma(dsigma):
    """(dxx, dyy, dxy) with None for strain-controlled components."""
    if isinstance(dsigma, np.ndarray) and dsigma.shape == (2, 2):
        d = dsigma
        if not np.isclose(d[0, 1], d[1, 0], rtol=1e-12, atol=1e-300) and not (
            np.isnan(d[0, 1]) and np.isnan(d[1, 0])
        ):
            raise InputError(f"dsigma must be symmetric, got xy={d[0, 1]!r}, yx={d[1, 0]!r}")
        vals = [d[0, 0], d[1, 1], d[0, 1]]
    else:
        try:
            vals = list(dsigma)
        except TypeError:
            raise InputError(
                f"dsigma must be (dsxx, dsyy[, dsxy]) or a (2, 2) array in N/m, got {dsigma!r}"
            ) from None
        if len(vals) == 2:
            vals.append(0.0)
        if len(vals) != 3:
            raise InputError(f"dsigma needs 2 or 3 components (N/m), got {len(vals)}")
    out = []
    for name, v in zip(_CELL, vals):
        if v is None or (isinstance(v, float) and math.isnan(v)):
            out.append(None)
            continue
        try:
            fv = float(v)
        except (TypeError, ValueError):
            raise InputError(f"dsigma_{name} must be a number in N/m or None, got {v!r}") from None
        if not math.isfinite(fv):
            raise InputError(f"dsigma_{name} must be finite, got {v!r}")
        out.append(fv)
    if all(v is None for v in out):
        raise InputError("dsigma has no stress-controlled component; nothing drives the cell")
    return out


_PIVOT_TOL = 1e-11
_ORDERINGS = ("auto", "metis", "geometric", "mmd")


def _geometric_dissection(x, i, j, leaf: int = 16) -> np.ndarray:
    """Nested-dissection order of points ``x`` (N, 2) joined by edges ``(i, j)``.

    Every piece (an axis-aligned rectangle of the wrapped cell, the whole torus at
    first) is halved at the median of its longer side; the separator is the smaller of
    the two sets of endpoints of the edges cut between the halves, wrap edges
    included, so the periodic cell needs no special case. Pieces of at most ``leaf``
    points are not split. Returns the post order (halves before their separator).
    """
    n = x.shape[0]
    part = np.zeros(n, np.int64)
    alive = np.ones(n, bool)
    path = np.zeros(n, np.int64)  # base-3 digits: 0/1 half, 2 separator
    plen = np.zeros(n, np.int64)
    is_sep = np.zeros(n, bool)
    level = 0
    while alive.any() and level < 38:  # 3**39 < 2**63
        idx = np.flatnonzero(alive)
        _, inv, cnt = np.unique(part[idx], return_inverse=True, return_counts=True)
        k = cnt.size
        small = cnt[inv] <= leaf
        lo = np.full((k, 2), np.inf)
        hi = np.full((k, 2), -np.inf)
        np.minimum.at(lo, inv, x[idx])
        np.maximum.at(hi, inv, x[idx])
        axis = (hi[:, 1] - lo[:, 1] > hi[:, 0] - lo[:, 0]).astype(np.int64)
        coord = x[idx, axis[inv]]
        order = np.lexsort((coord, inv))
        start = np.concatenate([[0], np.cumsum(cnt)[:-1]])
        rank = np.empty(idx.size, np.int64)
        rank[order] = np.arange(idx.size) - start[inv[order]]
        side = np.full(n, -1, np.int64)
        side[idx] = rank >= cnt[inv] // 2
        grp = np.full(n, -1, np.int64)
        grp[idx] = inv
        big = np.zeros(n, bool)
        big[idx[~small]] = True
        cut = big[i] & big[j] & (part[i] == part[j]) & (side[i] != side[j])
        ci, cj = i[cut], j[cut]
        on0 = side[ci] == 0
        m0 = np.zeros(n, bool)
        m1 = np.zeros(n, bool)
        m0[np.where(on0, ci, cj)] = True
        m1[np.where(on0, cj, ci)] = True
        n0 = np.bincount(grp[m0], minlength=k)
        n1 = np.bincount(grp[m1], minlength=k)
        sep = np.where((n1 < n0)[np.maximum(grp, 0)], m1, m0) & (grp >= 0)
        alive[idx[small]] = False
        is_sep[sep] = True
        alive[sep] = False
        go = idx[~small & ~sep[idx]]
        path[go] = path[go] * 3 + side[go]
        plen[go] += 1
        part[go] = part[go] * 2 + side[go]
        level += 1
    scale = 3 ** (int(plen.max()) + 1 - plen)
    key = path * scale + np.where(is_sep, scale - 1, 0)
    return np.lexsort((x[:, 1], x[:, 0], key))


def _metis_dissection(n, i, j):
    """METIS nested-dissection order of the graph, or None without pymetis."""
    try:
        import pymetis
    except ImportError:
        return None
    g = sp.coo_matrix((np.ones(i.size), (i, j)), shape=(n, n))
    g = (g + g.T).tocsr()
    g.setdiag(0)
    g.eliminate_zeros()
    g.sort_indices()
    adj = pymetis.CSRAdjacency(g.indptr.astype(np.int32), g.indices.astype(np.int32))
    perm, _ = pymetis.nested_dissection(adj)
    return np.asarray(perm, dtype=np.int64)


def particle_order(sm: StiffnessMatrix, ordering: str = "auto") -> np.ndarray | None:
    """Fill-reducing elimination order of the discs of ``sm``, a permutation of 0..N-1.

    Nested dissection of the graph of load-bearing contacts: by METIS (``"metis"``,
    needs the ``pymetis`` package) or geometrically on the disc positions
    (``"geometric"``, separators of O(sqrt N) discs in a 2D packing); ``"auto"``
    takes METIS when it is installed. The three unknowns of a disc stay together and
    the cell strains are eliminated last (Schur complement). ``"mmd"`` returns None:
    SuperLU's own minimum-degree ordering, computed anew for every factorisation.
    """
    if ordering not in _ORDERINGS:
        raise InputError(f"ordering must be one of {', '.join(_ORDERINGS)}; got {ordering!r}")
    if ordering == "mmd":
        return None
    s = sm.snapshot
    c = s.contacts
    act = sm.active_contact
    i, j = c.i[act], c.j[act]
    if ordering in ("auto", "metis"):
        perm = _metis_dissection(s.n_particles, i, j)
        if perm is not None:
            return perm
        if ordering == "metis":
            raise InputError("ordering='metis' needs the pymetis package (pip install pymetis)")
    x = s.box.fractional(s.positions) * np.array([s.box.Lx, s.box.Ly])
    return _geometric_dissection(x, i, j)


class _Factor:
    """Sparse LU of a (permuted) matrix; ``solve`` works in the original numbering."""

    def __init__(self, a, perm):
        self.perm = perm
        if perm is None:
            self.lu = spla.splu(
                a.tocsc(),
                permc_spec="MMD_AT_PLUS_A",
                options={"SymmetricMode": True},
                diag_pivot_thresh=0.1,
            )
        else:
            # A small threshold keeps the diagonal pivots of the nested-dissection order
            # (at 0.1 unbalanced packings take row interchanges that ruin its fill:
            # 10x the factorisation time at N = 1e5); refinement against the exact
            # matrix keeps the residual at round-off.
            self.lu = spla.splu(
                a[perm][:, perm].tocsc(),
                permc_spec="NATURAL",
                options={"SymmetricMode": True},
                diag_pivot_thresh=1e-3,
            )

    def solve(self, b):
        if self.perm is None:
            return self.lu.solve(b)
        x = np.empty_like(b)
        x[self.perm] = self.lu.solve(np.ascontiguousarray(b[self.perm]))
        return x

    def pivots(self) -> np.ndarray:
        """Absolute pivots (the diagonal of U; costs a copy of the factor)."""
        return np.abs(self.lu.U.diagonal())


def _factorize(kpp, perm=None):
    try:
        return _Factor(kpp, perm)
    except RuntimeError:  # exactly singular
        return None


def _dof_perm(pd, order):
    """Permutation of the free unknowns ``pd`` that follows the disc order."""
    if order is None:
        return None
    rank = np.empty(order.size, np.int64)
    rank[order] = np.arange(order.size)
    return np.lexsort((pd % 3, rank[pd // 3]))


def _solve_linear(kpp, rhs, method, cg_rtol, info=None, perm=None, n_border=0):
    if method == "lu":
        # A vanishing diagonal regularisation fixes the amplitude of zero-energy
        # mechanisms (chains of two-contact discs, gear-like counter-rotations), which
        # carry no force; iterative refinement against the exact matrix removes it from
        # every other direction. The last ``n_border`` unknowns (cell strains) are not
        # regularised.
        nn = kpp.shape[0] - n_border
        eps = _PIVOT_TOL * 0.1 * float(np.abs(kpp.diagonal()[:nn]).max())
        reg = np.zeros(kpp.shape[0])
        reg[:nn] = eps
        lu = _factorize(kpp + sp.diags(reg, format="csr"), perm)
        if lu is None:
            raise DegenerateDataError(
                "the stiffness matrix is singular: the packing is not a rigid network "
                "(unjammed cluster, or discs held only by sliding contacts)"
            )
        t = time.perf_counter()
        x = lu.solve(rhs)
        for _ in range(3):
            dx = lu.solve(rhs - kpp @ x)
            x = x + dx
            # At round-off (the first step removes the regularisation, ~1e-8 of x; the
            # next ones change x by ~1e-14): further steps would only add noise.
            if np.all(np.abs(dx).max(axis=0) <= 1e-13 * np.abs(x).max(axis=0)):
                break
        if info is not None:
            info["factor"] = lu
            info["eps"] = eps
            info["solve_seconds"] = time.perf_counter() - t
        return x
    if method == "cg":
        d = kpp.diagonal()
        if np.any(d <= 0):
            raise DegenerateDataError("cg needs a positive diagonal; use method='lu'")
        prec = spla.LinearOperator(kpp.shape, matvec=lambda x: x / d, dtype=float)
        out = np.empty_like(rhs)
        for k in range(rhs.shape[1]):
            x, info = spla.cg(
                kpp, rhs[:, k], rtol=cg_rtol, atol=0.0, M=prec, maxiter=20 * kpp.shape[0]
            )
            if info != 0:
                raise DegenerateDataError(f"cg did not converge (info={info}); use method='lu'")
            out[:, k] = x
        return out
    raise InputError(f"method must be 'lu' or 'cg', got {method!r}")


def _generalised_force(sm: StiffnessMatrix, idx, f, ft) -> np.ndarray:
    """Scaled generalised force (discs, cell) of forces ``f`` by i on j at contacts idx.

    ``ft`` is the tangential component (its torque about both centres).
    """
    s = sm.snapshot
    n = s.n_particles
    out = np.zeros(3 * n + 3)
    if idx.size == 0:
        return out
    c = s.contacts
    i, j = c.i[idx], c.j[idx]
    br = c.branch[idx]
    ri, rj = s.radii[i], s.radii[j]
    ov = c.overlap[idx]
    if sm.law.lever == "contact":
        ai, aj = ri - 0.5 * ov, rj - 0.5 * ov
    else:
        ai, aj = ri, rj
    for a in range(2):
        np.add.at(out, 3 * j + a, f[:, a])
        np.add.at(out, 3 * i + a, -f[:, a])
    np.add.at(out, 3 * i + 2, -ai * ft / sm.rot_scale)
    np.add.at(out, 3 * j + 2, -aj * ft / sm.rot_scale)
    L = sm.cell_scale
    out[3 * n] = np.sum(f[:, 0] * br[:, 0]) / L
    out[3 * n + 1] = np.sum(f[:, 1] * br[:, 1]) / L
    out[3 * n + 2] = np.sum(f[:, 0] * br[:, 1]) / L
    return out


def _released_load(sm: StiffnessMatrix) -> np.ndarray:
    """Constant part of the force change, as a scaled generalised force.

    Released (opening) contacts lose their reference force; contacts that reach the
    cone within the increment jump by ``offset * t`` onto it. ``K q = -(0, A dsigma)
    - load``.
    """
    c = sm.snapshot.contacts
    rel = np.flatnonzero(sm.released)
    out = _generalised_force(sm, rel, c.forces()[rel], c.ft[rel])
    off = sm._blocks["offset"]
    k = np.flatnonzero(off != 0)
    if k.size:
        out -= _generalised_force(sm, k, off[k, None] * c.tangent[k], off[k])
    return out


def _solve(
    sm: StiffnessMatrix,
    dsigma,
    method="lu",
    cg_rtol=1e-12,
    *,
    order=None,
    floppy: bool = True,
    timings: dict | None = None,
):
    """One linear solve with the sliding set of ``sm``; returns raw unknowns.

    ``order`` is a disc elimination order (:func:`particle_order`; None: SuperLU's
    minimum degree). With ``floppy=False`` the count of floppy modes is not taken
    from the factor (it costs a copy of U) and is returned as None, with the factor
    in ``timings["factor"]``. ``timings`` (a dict) receives the seconds of the steps.
    """
    ds = _parse_dsigma(dsigma)
    ctrl = np.array([v is not None for v in ds])
    if method == "cg" and not sm.is_symmetric():
        raise InputError(
            "method='cg' needs a symmetric matrix (geometric=False and no sliding contacts); "
            "use method='lu'"
        )
    t0 = time.perf_counter()
    b = sm._blocks
    pd = sm.particle_dofs()
    kpp = b["kpp"][pd][:, pd]
    cidx = np.flatnonzero(ctrl)
    kpc = b["kpc"][pd][:, cidx]
    kcp = b["kcp"][cidx][:, pd]
    kcc = b["kcc"][np.ix_(cidx, cidx)]
    L = sm.cell_scale
    # K q = -(0, A dsigma) in scaled units: cell equations are divided by L = sqrt(A).
    rhs_c = -np.array([ds[k] for k in cidx]) * sm.snapshot.box.area / L
    load = _released_load(sm)
    rhs_c = rhs_c - load[3 * sm.n_particles + cidx]
    rhs_p = -load[pd]
    t1 = time.perf_counter()
    info = {}
    perm = _dof_perm(pd, order) if method == "lu" else None
    if perm is not None:
        # The cell strains as the last unknowns of the same sparse LU (their dense rows
        # and columns add ~5% fill): one right-hand side per triangular solve instead
        # of the four of the Schur complement below.
        nc = cidx.size
        kfull = sp.bmat(
            [[kpp, sp.csr_matrix(kpc)], [sp.csr_matrix(kcp), sp.csr_matrix(kcc)]], format="csr"
        )
        x = _solve_linear(
            kfull,
            np.concatenate([rhs_p, rhs_c]),
            method,
            cg_rtol,
            info,
            np.concatenate([perm, pd.size + np.arange(nc)]),
            n_border=nc,
        )
        t2 = time.perf_counter()
        qp, e = x[: pd.size], x[pd.size :]
    else:
        X = _solve_linear(
            kpp, np.concatenate([kpc, rhs_p[:, None]], axis=1), method, cg_rtol, info, perm
        )
        t2 = time.perf_counter()
        X, x0 = X[:, :-1], X[:, -1]
        S = kcc - kcp @ X
        try:
            e = np.linalg.solve(S, rhs_c - kcp @ x0)
        except np.linalg.LinAlgError:
            raise DegenerateDataError("the cell stiffness (Schur complement) is singular") from None
        qp = x0 - X @ e
    solve_s = time.perf_counter() - t1
    q = np.zeros(3 * sm.n_particles + 3)
    q[pd] = qp
    q[3 * sm.n_particles + cidx] = e
    # Residual of the whole reduced system [[kpp, kpc], [kcp, kcc]] (the rows and
    # columns ``pd`` and the controlled cell strains of K).
    res = np.concatenate([kpp @ qp + kpc @ e - rhs_p, kcp @ qp + kcc @ e - rhs_c])
    rhs_norm = math.hypot(np.linalg.norm(rhs_p), np.linalg.norm(rhs_c))
    rel = float(np.linalg.norm(res) / max(rhs_norm, 1e-300))
    n_floppy = 0
    if "factor" in info:
        n_floppy = _count_floppy(info) if floppy else None
    if timings is not None:
        tri = info.get("solve_seconds", t2 - t1)
        timings["setup"] = timings.get("setup", 0.0) + (t1 - t0)
        timings["factorisation"] = timings.get("factorisation", 0.0) + (t2 - t1 - tri)
        timings["triangular_solves"] = timings.get("triangular_solves", 0.0) + tri
        timings["schur_and_residual"] = timings.get("schur_and_residual", 0.0) + (
            time.perf_counter() - t2
        )
        timings["factor"] = info.get("factor")
        timings["eps"] = info.get("eps")
    return q, ds, solve_s, rel, n_floppy


def _count_floppy(info) -> int:
    """Pivots at the level of the regularisation: the zero-energy mechanisms."""
    return int(np.sum(info["factor"].pivots() < 1e3 * info["eps"]))


def _contact_increments(sm: StiffnessMatrix, q):
    """Physical unknowns and per-contact increments from the scaled solution q."""
    s = sm.snapshot
    n = s.n_particles
    c = s.contacts
    law = sm.law
    rs, L = sm.rot_scale, sm.cell_scale
    u = q[: 3 * n].reshape(n, 3)
    fluct = u[:, :2].copy()
    theta = u[:, 2] / rs
    Exx, Eyy, Exy = q[3 * n :] / L
    Emat = np.array([[Exx, Exy], [0.0, Eyy]])
    act = np.flatnonzero(~sm.rattler)
    fluct[act] -= fluct[act].mean(axis=0)  # the global translation is arbitrary
    disp = s.positions @ Emat.T + fluct
    dl = fluct[c.j] - fluct[c.i] + c.branch @ Emat.T
    n_, t_ = c.normal, c.tangent
    gn = np.einsum("ma,ma->m", n_, dl)
    gt = np.einsum("ma,ma->m", t_, dl)
    ri, rj = s.radii[c.i], s.radii[c.j]
    if law.lever == "contact":
        ai, aj = ri - 0.5 * c.overlap, rj - 0.5 * c.overlap
    else:
        ai, aj = ri, rj
    slip = gt - ai * theta[c.i] - aj * theta[c.j]
    kn = law.kn(ri, rj)
    kt = law.kt_ratio * kn
    sign = sm._blocks["sign"]
    act_c = sm.active_contact
    dfn = np.where(act_c, -kn * gn, 0.0)
    dft = np.where(sm.sliding, sign * law.mu * dfn + sm._blocks["offset"], -kt * slip)
    dft = np.where(act_c, dft, 0.0)
    dist = np.linalg.norm(c.branch, axis=1)
    df = dfn[:, None] * n_ + dft[:, None] * t_
    if sm.geometric:
        w = (c.fn[:, None] * t_ - c.ft[:, None] * n_) / dist[:, None]
        df = df + np.where(act_c, gt, 0.0)[:, None] * w
    rel = sm.released
    dfn = np.where(rel, -c.fn, dfn)
    dft = np.where(rel, -c.ft, dft)
    df = np.where(rel[:, None], -c.forces(), df)
    return dict(
        E=Emat,
        fluct=fluct,
        disp=disp,
        theta=theta,
        dl=dl,
        gn=gn,
        gt=gt,
        slip=slip,
        dfn=dfn,
        dft=dft,
        df=df,
        kt=kt,
    )


@dataclass(frozen=True, eq=False)
class IncrementalResponse:
    """Linear response of a static packing to a macroscopic stress increment.

    Attributes
    ----------
    dsigma : (2, 2) ndarray of float64, N/m
        Applied stress increment (NaN on strain-controlled components).
    strain : (2, 2) ndarray of float64, dimensionless
        Displacement gradient of the cell (upper triangular).
    displacements : (N, 2) ndarray of float64, m
        Increment of the disc centres, ``E x + u`` (rattlers move affinely).
    fluctuations : (N, 2) ndarray of float64, m
        Non-affine part ``u`` (zero mean over the active discs).
    rotations : (N,) ndarray of float64, rad
    dfn, dft : (M,) ndarray of float64, N
        Change of the normal force and of the signed tangential force (0 for contacts
        of rattlers).
    df : (M, 2) ndarray of float64, N
        Change of the force vector by i on j (including the turn of the frame).
    dmagnitude : (M,) ndarray of float64, N
        Change of ``|f|`` to first order, ``(fn dfn + ft dft) / |f|``.
    sliding : (M,) ndarray of bool
        Contacts that slide in the final, consistent solution.
    n_sliding, n_at_limit, n_stuck, n_new_sliding : int
        Sliding contacts; contacts at the Coulomb limit before the increment; of those
        the ones that unload elastically (stick); contacts inside the cone that this
        finite increment pushes onto it (they slide from there, ``ft' = s mu fn'``).
    rattler : (N,) ndarray of bool
    n_rattlers, n_spin_free, n_dofs : int
    n_floppy : int
        Near-zero pivots of the particle block (zero-energy mechanisms such as chains
        of two-contact discs); their amplitude is fixed by a vanishing regularisation.
    opened : (M,) ndarray of bool
        Load-bearing contacts that open in this finite increment (see ``unilateral``);
        their increment is minus their reference force.
    n_opening : int
        Number of opened contacts (absent from :attr:`predicted`).
    slip_iterations : int
    converged : bool
        Whether the sliding and opening sets reached a consistent state within
        ``max_slip_iterations`` (False: the increment is too large for a linear answer,
        or a few contacts cycle between states).
    n_inconsistent : int
        Contacts whose state is still inconsistent at the end (0 when converged);
        a contact that changed state twice is frozen to stop cycles.
    residual : float
        Relative residual of the linear system.
    assembly_seconds, solve_seconds : float, s
    geometric : bool
    law : ContactLaw
    branch_change : (M, 2) ndarray of float64, m
        Change of every branch vector, ``u_j - u_i + E l``.
    reference : Snapshot
        The snapshot the response was computed for.
    predicted : Snapshot
        The reference snapshot moved by the increment: forces, geometry, box and
        stress updated (``stress = reference stress + dsigma``).
    """

    dsigma: np.ndarray
    strain: np.ndarray
    displacements: np.ndarray
    fluctuations: np.ndarray
    rotations: np.ndarray
    dfn: np.ndarray
    dft: np.ndarray
    df: np.ndarray
    dmagnitude: np.ndarray
    sliding: np.ndarray
    n_sliding: int
    n_at_limit: int
    n_stuck: int
    n_new_sliding: int
    rattler: np.ndarray
    n_rattlers: int
    n_spin_free: int
    n_dofs: int
    n_floppy: int
    opened: np.ndarray
    n_opening: int
    slip_iterations: int
    converged: bool
    n_inconsistent: int
    residual: float
    assembly_seconds: float
    solve_seconds: float
    geometric: bool
    law: ContactLaw
    branch_change: np.ndarray = field(repr=False)
    reference: Snapshot = field(repr=False)
    predicted: Snapshot = field(repr=False)

    def stress_increment(self) -> np.ndarray:
        """Linearised Love-Weber stress increment of the solution, (2, 2) N/m.

        ``(1/A) sum_c (df (x) l + f (x) dl) - tr(E) sigma0`` over the load-bearing
        contacts (``f (x) dl`` and the area term only with geometric terms); equals
        :attr:`dsigma` on the controlled components to solver precision.
        """
        ref = self.reference
        c = ref.contacts
        kept = ~(self.rattler[c.i] | self.rattler[c.j]) & (c.fn > 0) & ~self.opened
        act = kept | self.opened
        s = np.einsum("ma,mb->ab", self.df[act], c.branch[act])
        if self.geometric:
            s = s + np.einsum("ma,mb->ab", c.forces()[kept], self.branch_change[kept])
            s = s - ref.box.area * np.trace(self.strain) * love_weber_stress(ref.box, c)
        return s / ref.box.area

    def summary(self) -> str:
        d = self.dsigma
        e = self.strain
        return (
            f"incremental response ({'with' if self.geometric else 'without'} geometric terms):"
            f" dsigma = ({d[0, 0]:.4g}, {d[1, 1]:.4g}, {d[0, 1]:.4g}) N/m -> strain "
            f"(E_xx, E_yy, E_xy) = ({e[0, 0]:.4g}, {e[1, 1]:.4g}, {e[0, 1]:.4g}); "
            f"{self.dfn.size} contacts, {self.n_sliding} sliding ({self.n_at_limit} at the "
            f"Coulomb limit, {self.n_stuck} of them stick, {self.n_new_sliding} reach it), "
            f"{self.n_rattlers} rattlers, "
            f"{self.n_opening} opening, {self.n_floppy} floppy; {self.n_dofs} unknowns, "
            f"residual {self.residual:.2e}, "
            f"{self.slip_iterations} slip iteration(s)"
            f"{'' if self.converged else f' (NOT converged: {self.n_inconsistent} inconsistent)'}"
            "; "
            f"assembly {self.assembly_seconds:.3f} s, "
            f"solve {self.solve_seconds:.3f} s"
        )

    def to_dict(self) -> dict:
        def fl(a):
            return [[None if not np.isfinite(x) else float(x) for x in row] for row in a]

        return {
            "dsigma": fl(self.dsigma),
            "strain": fl(self.strain),
            "n_contacts": int(self.dfn.size),
            "n_sliding": self.n_sliding,
            "n_at_limit": self.n_at_limit,
            "n_stuck": self.n_stuck,
            "n_new_sliding": self.n_new_sliding,
            "n_rattlers": self.n_rattlers,
            "n_spin_free": self.n_spin_free,
            "n_dofs": self.n_dofs,
            "n_floppy": self.n_floppy,
            "n_opening": self.n_opening,
            "slip_iterations": self.slip_iterations,
            "converged": self.converged,
            "n_inconsistent": self.n_inconsistent,
            "residual": self.residual,
            "assembly_seconds": self.assembly_seconds,
            "solve_seconds": self.solve_seconds,
            "geometric": self.geometric,
            "law": self.law.to_dict(),
            "mean_dfn": float(np.mean(self.dfn)) if self.dfn.size else 0.0,
            "max_abs_rotation": float(np.max(np.abs(self.rotations))),
        }


def _predicted_snapshot(
    ref: Snapshot,
    sm: StiffnessMatrix,
    inc: dict,
    dsig_lw: np.ndarray,
    sliding: np.ndarray,
    ctrl,
    ds,
) -> tuple[Snapshot, int]:
    c = ref.contacts
    box = ref.box
    E = inc["E"]
    h = (np.eye(2) + E) @ box.matrix
    new_box = Box.from_matrix(h, box.periodic)
    pos = ref.positions + inc["disp"]
    branch = c.branch + inc["dl"]
    normal = branch / np.linalg.norm(branch, axis=1)[:, None]
    fn = c.fn + inc["dfn"]
    ft = c.ft + inc["dft"]
    opening = (fn <= 0) & (c.fn > 0) | sm.released
    ri = ref.radii[c.i]
    rsum = ri + ref.radii[c.j]
    point = pos[c.i] + branch * (ri / rsum)[:, None]
    kt = inc["kt"]
    # The spring carries the elastic tangential displacement, ft = -kt * spring.
    with np.errstate(divide="ignore", invalid="ignore"):
        spring = np.where(kt > 0, c.spring - inc["dft"] / kt, c.spring)
    keep = ~opening & (fn >= 0)
    contacts = ContactSet(
        i=c.i,
        j=c.j,
        fn=np.maximum(fn, 0.0),
        ft=ft,
        normal=normal,
        branch=branch,
        image=c.image,
        point=point,
        overlap=c.overlap - inc["gn"],
        sliding=sliding,
        spring=spring,
    ).select(keep)
    target = None
    if ref.target_stress is not None:
        target = np.array(ref.target_stress, dtype=float)
        for k, (a, b) in enumerate(((0, 0), (1, 1), (0, 1))):
            if ctrl[k]:
                target[a, b] += ds[k]
                if a != b:
                    target[b, a] += ds[k]
    meta = dict(ref.metadata)
    meta["predicted_by"] = "forcenet.stiffness.incremental_response"
    meta["predicted_from_step"] = int(ref.step)
    snap = Snapshot(
        box=new_box,
        positions=pos,
        radii=ref.radii,
        contacts=contacts,
        step=ref.step,
        time=ref.time,
        stress=ref.stress + dsig_lw,
        target_stress=target,
        diagnostics={"predicted": True, "n_opening": int(opening.sum())},
        metadata=meta,
        extra=dict(ref.extra),
    )
    return snap, int(opening.sum())


def incremental_response(
    snapshot: Snapshot,
    dsigma,
    *,
    law: ContactLaw | None = None,
    E=None,
    kt_ratio=None,
    mu=None,
    lever=None,
    geometric: bool = True,
    sliding=None,
    min_contacts: int | None = None,
    slide_tol: float = 1e-6,
    unilateral: bool = True,
    method: str = "lu",
    max_slip_iterations: int = 20,
    ordering: str = "auto",
    timings: dict | None = None,
) -> IncrementalResponse:
    """Exact linear response of a static packing to a stress increment.

    Parameters
    ----------
    snapshot : Snapshot
        Static packing in a fully periodic, stress-controlled cell.
    dsigma : sequence or (2, 2) ndarray, N/m
        ``(d sigma_xx, d sigma_yy)`` or ``(d sigma_xx, d sigma_yy, d sigma_xy)``
        (compression positive); ``None`` (or NaN) marks a strain-controlled component
        (its strain is held at 0). ``d sigma_xy`` defaults to 0 (shear stress held).
    law, E, kt_ratio, mu, lever
        Contact law, see :func:`contact_law`. Values stored in
        ``snapshot.metadata["params"]`` take precedence.
    geometric : bool
        Include the pre-stress (geometric) terms.
    sliding : (M,) array_like of bool, optional
        Contacts at the Coulomb limit (default: detected, see
        :func:`assemble_stiffness`). Their consistency is enforced iteratively.
    min_contacts : int, optional
        Rattler threshold (default 2 with friction, 3 without).
    unilateral : bool
        Open the contacts whose normal force would turn negative within this
        (finite) increment and release their force onto the network, iteratively.
        This matters only for contacts with nearly zero force; it makes the response
        piecewise linear in ``dsigma``. Default True.
    method : {"lu", "cg"}
        Sparse LU (default; any matrix) or Jacobi-preconditioned conjugate gradients
        (symmetric matrices only: ``geometric=False`` and no sliding).
    max_slip_iterations : int
        Cap on the sliding/opening consistency iterations.
    ordering : {"auto", "metis", "geometric", "mmd"}
        Fill-reducing order of the sparse LU (see :func:`particle_order`), computed
        once and kept for every sliding/opening iteration. ``"mmd"``: SuperLU's
        minimum degree, recomputed for every factorisation (the slower original path).
    timings : dict, optional
        Filled with the seconds spent in each step (``assembly``, ``ordering``,
        ``setup``, ``factorisation``, ``triangular_solves``, ``schur_and_residual``,
        ``increments``, ``floppy_count``, ``predicted``, ``total``) and the number of
        factorisations.

    Returns
    -------
    IncrementalResponse

    Raises
    ------
    InputError
        Bad increment, non-periodic cell, unknown contact law.
    DegenerateDataError
        The packing has a floppy mode (singular matrix).

    Examples
    --------
    >>> s = square_lattice(4, 4, radius=1e-3, sigma=(100.0, 100.0), E=1e9)
    >>> r = incremental_response(s, [1.0, 0.0], E=1e9)
    >>> horiz = np.abs(s.contacts.normal[:, 0]) > 0.5
    >>> # only the loaded axis changes, up to the pre-stress coupling (order p / kn)
    >>> bool(np.all(r.dfn[horiz] > 0)), bool(np.abs(r.dfn[~horiz]).max() < 1e-3 * r.dfn.max())
    (True, True)
    """
    t0 = time.perf_counter()
    ds = _parse_dsigma(dsigma)
    ctrl = [v is not None for v in ds]
    sm = assemble_stiffness(
        snapshot,
        law=law,
        E=E,
        kt_ratio=kt_ratio,
        mu=mu,
        lever=lever,
        geometric=geometric,
        sliding=sliding,
        min_contacts=min_contacts,
        slide_tol=slide_tol,
    )
    c = snapshot.contacts
    opened = np.zeros(len(c), bool)
    bearing0 = sm.active_contact.copy()
    law = sm.law
    assembly = sm.assembly_seconds
    at_limit = sm.sliding.copy()
    sign = sm._blocks["sign"].copy()
    offset = np.zeros(len(c))
    flips = np.zeros(len(c), np.int64)
    solve_s = 0.0
    it = 0
    converged = True
    n_inconsistent = 0
    tm = {} if timings is None else timings
    tm.clear()
    tm["assembly"] = sm.assembly_seconds
    t1 = time.perf_counter()
    order = particle_order(sm, ordering) if method == "lu" else None
    tm["ordering"] = time.perf_counter() - t1
    tm["factorisations"] = 0
    while True:
        it += 1
        q, ds, dt, rel, n_floppy = _solve(
            sm, ds, method=method, order=order, floppy=False, timings=tm
        )
        tm["factorisations"] += method == "lu"
        solve_s += dt
        t1 = time.perf_counter()
        inc = _contact_increments(sm, q)
        kt = inc["kt"]
        scale = max(float(np.max(np.abs(inc["slip"]))), 1e-300) * 1e-9
        with np.errstate(divide="ignore", invalid="ignore"):
            plastic = inc["slip"] + inc["dft"] / kt
        # A sliding contact whose slip does not oppose its force unloads (sticks).
        unload = sm.sliding & (sign * plastic > scale)
        # A sticking contact at the limit whose elastic increment leaves the cone slides.
        trial = sign * inc["dft"] - law.mu * inc["dfn"]
        fscale = max(float(np.max(np.abs(inc["dfn"]))), 1e-300) * 1e-9
        stick = ~sm.sliding & sm.active_contact
        load = at_limit & stick & (trial > fscale)
        # Inside the cone but pushed through it by this finite increment: slides too,
        # from the point where it meets the cone (force jump s mu fn - ft onto it).
        ft1, fn1 = c.ft + inc["dft"], c.fn + inc["dfn"]
        cross = ~at_limit & stick & (np.abs(ft1) > law.mu * fn1 + fscale) & (fn1 > 0)
        load |= cross
        new_sign = np.where(cross, np.sign(ft1), sign)
        new_offset = np.where(cross, new_sign * law.mu * c.fn - c.ft, offset)
        if law.kt_ratio == 0:
            unload[:] = False
            load[:] = False
        new_open = opened.copy()
        if unilateral:
            # Contacts that would go into tension open; opened ones that close again
            # (positive overlap after the increment) are put back.
            new_open |= sm.active_contact & (c.fn + inc["dfn"] < 0)
            new_open &= ~(opened & (c.overlap - inc["gn"] > 0))
            new_open &= bearing0
        want = unload | load | (new_open != opened)
        tm["increments"] = tm.get("increments", 0.0) + time.perf_counter() - t1
        if not want.any():
            break
        # Anti-cycling: a contact that has already changed state twice keeps its state.
        frozen = want & (flips >= 2)
        if it >= max_slip_iterations or not (want & ~frozen).any():
            converged = False
            n_inconsistent = int(want.sum())
            break
        unload &= ~frozen
        load &= ~frozen
        new_open = np.where(frozen, opened, new_open)
        flips += want & ~frozen
        new = (sm.sliding & ~unload) | load
        sign = new_sign
        offset = np.where(new & ~at_limit, new_offset, 0.0)
        opened = new_open
        t1 = time.perf_counter()
        sm = assemble_stiffness(
            snapshot,
            law=law,
            geometric=geometric,
            sliding=new,
            slide_sign=sign,
            slide_offset=offset,
            open_contacts=opened if opened.any() else None,
            min_contacts=min_contacts,
            _base=sm,
        )
        assembly += time.perf_counter() - t1
    tm["assembly"] = assembly
    factor = tm.pop("factor", None)
    eps = tm.pop("eps", None)
    t1 = time.perf_counter()
    if n_floppy is None:
        n_floppy = _count_floppy({"factor": factor, "eps": eps})
    tm["floppy_count"] = time.perf_counter() - t1
    t1 = time.perf_counter()
    if not np.all(np.isfinite(inc["E"])) or np.abs(inc["E"]).max() > 0.1:
        raise DegenerateDataError(
            f"the increment collapses the packing: linearised cell strain "
            f"{np.abs(inc['E']).max():.3g} after {int(opened.sum())} contacts opened; "
            "expected a small increment (this one is beyond the packing's stability)"
        )
    mag = np.hypot(c.fn, c.ft)
    with np.errstate(divide="ignore", invalid="ignore"):
        dmag = np.where(mag > 0, (c.fn * inc["dfn"] + c.ft * inc["dft"]) / mag, inc["dfn"])
    dsig = np.array([[ds[0], ds[2]], [ds[2], ds[1]]], dtype=float)
    dsig = np.where(np.array([[ctrl[0], ctrl[2]], [ctrl[2], ctrl[1]]]), dsig, np.nan)
    n_dofs = int(sm.particle_dofs().size + sum(ctrl))
    partial = IncrementalResponse(
        dsigma=dsig,
        strain=inc["E"],
        displacements=inc["disp"],
        fluctuations=inc["fluct"],
        rotations=inc["theta"],
        dfn=inc["dfn"],
        dft=inc["dft"],
        df=inc["df"],
        dmagnitude=dmag,
        sliding=sm.sliding.copy(),
        n_sliding=int(sm.sliding.sum()),
        n_at_limit=int(at_limit.sum()),
        n_stuck=int((at_limit & ~sm.sliding).sum()),
        n_new_sliding=int((sm.sliding & ~at_limit).sum()),
        rattler=sm.rattler,
        n_rattlers=int(sm.rattler.sum()),
        n_spin_free=int(sm.spin_free.sum()),
        n_dofs=n_dofs,
        n_floppy=n_floppy,
        opened=sm.released.copy(),
        n_opening=int(sm.released.sum()),
        slip_iterations=it,
        converged=converged,
        n_inconsistent=n_inconsistent,
        residual=rel,
        assembly_seconds=assembly,
        solve_seconds=solve_s,
        geometric=bool(geometric),
        law=law,
        branch_change=inc["dl"],
        reference=snapshot,
        predicted=snapshot,
    )
    dsig_lw = partial.stress_increment()
    pred, n_open = _predicted_snapshot(snapshot, sm, inc, dsig_lw, sm.sliding, ctrl, ds)
    tm["predicted"] = time.perf_counter() - t1
    tm["total"] = time.perf_counter() - t0
    return _replace(partial, predicted=pred, n_opening=max(n_open, partial.n_opening))


def _replace(obj, **changes):
    from dataclasses import replace

    return replace(obj, **changes)


# ---------------------------------------------------------------------------------
# comparison with a simulated increment
# ---------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class IncrementComparison:
    """Simulated (DEM) versus predicted (linear) force increments of one step.

    Over the persisting contacts between load-bearing discs: the simulated increment
    ``df_sim`` regressed on the predicted one ``df_pred``, and a decomposition of the
    paper's Fig. 2 scatter (the deviation of ``df`` from ``f dp/p``, Eq. 4) into its
    elastic part (what the linear response predicts) and the rest (rearrangements:
    sliding, contact changes, non-linearity, dynamic noise).

    Attributes
    ----------
    which : str
        ``"total"`` (|f|), ``"normal"`` (fn), ``"x"`` or ``"y"`` (principal components).
    n : int
        Persisting load-bearing contacts compared.
    n_elastic : int
        Of those, contacts that neither slide nor sit at the Coulomb limit.
    slope, slope_ci : float, (float, float)
        Through-origin slope of df_sim on df_pred with its 95% CI (1 = agreement).
    slope_with_intercept, intercept : float, float (N)
    r2 : float
        Squared correlation of df_sim and df_pred.
    rel_error_max, rel_error_rms : float
        ``max |df_sim - df_pred| / max |df_sim|`` and the same with root mean squares,
        over the elastic (non-sliding) contacts.
    elastic_share : float
        ``1 - sum (d_sim - d_pred)^2 / sum d_sim^2`` with ``d = df - f dp/p``: share of
        the Fig. 2 scatter that the elastic response explains (can be < 0 when the
        prediction is worse than Eq. 4 itself).
    rearrangement_share : float
        ``1 - elastic_share``.
    scatter_sim, scatter_pred, scatter_residual : float, N
        Root mean squares of ``d_sim``, ``d_pred`` and ``df_sim - df_pred``.
    p, dp : float, N/m
        Reference pressure and measured increment.
    rate : float, dimensionless
        The preferential-growth rate of the reference line ``df = rate * f``: ``dp/p``
        (Eq. 4) or ``d sigma_i / sigma_i`` (Eq. 6).
    n_lost, n_new : int
        Contact changes between the two states (not in the regression).
    response : IncrementalResponse
    f, df_sim, df_pred : (n,) ndarray of float64, N
    elastic : (n,) ndarray of bool
    """

    which: str
    n: int
    n_elastic: int
    slope: float
    slope_ci: tuple
    slope_with_intercept: float
    intercept: float
    r2: float
    rel_error_max: float
    rel_error_rms: float
    elastic_share: float
    rearrangement_share: float
    scatter_sim: float
    scatter_pred: float
    scatter_residual: float
    p: float
    dp: float
    rate: float
    dsigma: np.ndarray
    n_lost: int
    n_new: int
    response: IncrementalResponse = field(repr=False)
    f: np.ndarray = field(repr=False)
    df_sim: np.ndarray = field(repr=False)
    df_pred: np.ndarray = field(repr=False)
    elastic: np.ndarray = field(repr=False)

    def summary(self) -> str:
        lo, hi = self.slope_ci
        return (
            f"DEM vs linear response ({self.which} force), {self.n} persisting contacts "
            f"({self.n_elastic} elastic, {self.n_lost} lost, {self.n_new} new), "
            f"p = {self.p:.6g} N/m, dp = {self.dp:.4g} N/m:\n"
            f"  df_sim = {self.slope:.4f} [{lo:.4f}, {hi:.4f}] x df_pred (through origin), "
            f"R^2 = {self.r2:.4f}; with intercept slope {self.slope_with_intercept:.4f}, "
            f"intercept {self.intercept:.3g} N\n"
            f"  elastic contacts: max rel. error {self.rel_error_max:.2e}, rms rel. error "
            f"{self.rel_error_rms:.2e}\n"
            f"  Fig. 2 scatter about df = f dp/p: rms {self.scatter_sim:.3g} N; linear "
            f"response alone {self.scatter_pred:.3g} N; unexplained {self.scatter_residual:.3g}"
            f" N -> elastic share {100 * self.elastic_share:.1f}%, rearrangement "
            f"{100 * self.rearrangement_share:.1f}%"
        )

    def to_dict(self) -> dict:
        return {
            "which": self.which,
            "n": self.n,
            "n_elastic": self.n_elastic,
            "slope": self.slope,
            "slope_ci": list(self.slope_ci),
            "slope_with_intercept": self.slope_with_intercept,
            "intercept": self.intercept,
            "r2": self.r2,
            "rel_error_max": self.rel_error_max,
            "rel_error_rms": self.rel_error_rms,
            "elastic_share": self.elastic_share,
            "rearrangement_share": self.rearrangement_share,
            "scatter_sim": self.scatter_sim,
            "scatter_pred": self.scatter_pred,
            "scatter_residual": self.scatter_residual,
            "p": self.p,
            "dp": self.dp,
            "rate": self.rate,
            "dsigma": [[float(x) for x in row] for row in self.dsigma],
            "n_lost": self.n_lost,
            "n_new": self.n_new,
            "response": self.response.to_dict(),
        }


def compare_with_increment(
    ref: Snapshot,
    later: Snapshot,
    *,
    which: str = "total",
    response: IncrementalResponse | None = None,
    **kwargs,
) -> IncrementComparison:
    """Compare a simulated increment ``ref -> later`` with the linear prediction.

    The stress increment is the measured one, ``later.stress - ref.stress``
    (xx, yy and xy all stress-controlled). Contacts are matched with
    :func:`forcenet.matching.match_contacts`.

    Parameters
    ----------
    ref, later : Snapshot
        Two equilibrium states of one packing.
    which : {"total", "normal", "x", "y"}
        Force measure: ``|f|``, ``fn``, or the component ``|f . e|`` along the principal
        stress direction nearest to x or y (then the reference line is Eq. 6,
        ``df_i = f_i d sigma_i / sigma_i``, instead of Eq. 4).
    response : IncrementalResponse, optional
        A precomputed prediction for ``ref``; default computed here with ``kwargs``
        (passed to :func:`incremental_response`).

    Returns
    -------
    IncrementComparison
    """
    from forcenet.matching import match_contacts

    if which not in ("total", "normal", "x", "y"):
        raise InputError(f"which must be 'total', 'normal', 'x' or 'y', got {which!r}")
    ds = np.asarray(later.stress, float) - np.asarray(ref.stress, float)
    dsv = (ds[0, 0], ds[1, 1], 0.5 * (ds[0, 1] + ds[1, 0]))
    if response is None:
        response = incremental_response(ref, dsv, **kwargs)
    elif response.reference is not ref and not (
        response.reference.step == ref.step
        and response.reference.n_particles == ref.n_particles
        and np.array_equal(response.reference.positions, ref.positions)
        and len(response.reference.contacts) == len(ref.contacts)
    ):
        raise InputError("response was computed for another reference snapshot")
    m = match_contacts(ref, later)
    ir, il = m.ref_index, m.cur_index
    cr, cl = ref.contacts, later.contacts
    keep = ~(response.rattler[cr.i[ir]] | response.rattler[cr.j[ir]]) & (cr.fn[ir] > 0)
    ir, il = ir[keep], il[keep]
    if ir.size < 3:
        raise DegenerateDataError(
            f"only {ir.size} persisting load-bearing contacts; need >= 3 to compare"
        )
    if which == "total":
        f0 = np.hypot(cr.fn[ir], cr.ft[ir])
        df_sim = np.hypot(cl.fn[il], cl.ft[il]) - f0
        # |f| of the predicted force minus |f| of the reference (exact for weak contacts,
        # where the first-order dmagnitude is not).
        df_pred = np.hypot(cr.fn[ir] + response.dfn[ir], cr.ft[ir] + response.dft[ir]) - f0
    elif which == "normal":
        f0 = cr.fn[ir]
        df_sim = cl.fn[il] - f0
        df_pred = response.dfn[ir]
    else:
        # Eq. 6: |f . e_i| along the principal direction of the reference stress closest
        # to the x (or y) axis.
        w, vec = np.linalg.eigh(0.5 * (ref.stress + ref.stress.T))
        k = int(np.argmax(np.abs(vec[0 if which == "x" else 1])))
        e = vec[:, k]
        fr = cr.forces()[ir]
        f0 = np.abs(fr @ e)
        df_sim = np.abs(cl.forces()[il] @ e) - f0
        df_pred = np.abs((fr + response.df[ir]) @ e) - f0
    at_limit = np.asarray(cr.sliding, bool) | (
        np.abs(cr.ft) >= response.law.mu * cr.fn * (1 - 1e-6)
    )
    elastic = ~(response.sliding[ir] | at_limit[ir] | np.asarray(cl.sliding, bool)[il])
    n = ir.size
    sxx = float(df_pred @ df_pred)
    if sxx == 0:
        raise DegenerateDataError("the predicted increments are all zero (dsigma = 0?)")
    slope = float(df_pred @ df_sim / sxx)
    res = df_sim - slope * df_pred
    se = math.sqrt(float(res @ res) / max(n - 1, 1) / sxx)
    from scipy import stats

    tq = float(stats.t.ppf(0.975, max(n - 1, 1)))
    A = np.stack([df_pred, np.ones(n)], axis=1)
    (b1, b0), *_ = np.linalg.lstsq(A, df_sim, rcond=None)
    r = np.corrcoef(df_pred, df_sim)[0, 1] if np.std(df_sim) > 0 else 0.0
    de = df_sim[elastic] - df_pred[elastic]
    if elastic.any() and np.any(df_sim[elastic] != 0):
        rel_max = float(np.max(np.abs(de)) / np.max(np.abs(df_sim[elastic])))
        rel_rms = float(np.linalg.norm(de) / np.linalg.norm(df_sim[elastic]))
    else:
        rel_max = rel_rms = float("nan")
    p, dp = ref.pressure, later.pressure - ref.pressure
    if which in ("x", "y"):
        # Eq. 6 of the paper: df_i/f_i = dsigma_i/sigma_i (the Fig. 4 scatter).
        rate = float(e @ ds @ e) / float(e @ ref.stress @ e)
    else:
        # Eq. 4 of the paper: df/f = dp/p; d = deviation from it (the Fig. 2 scatter).
        rate = dp / p
    x = f0 * rate
    d_sim, d_pred = df_sim - x, df_pred - x
    ss = float(d_sim @ d_sim)
    share = 1.0 - float((d_sim - d_pred) @ (d_sim - d_pred)) / ss if ss > 0 else float("nan")
    return IncrementComparison(
        which=which,
        n=int(n),
        n_elastic=int(elastic.sum()),
        slope=slope,
        slope_ci=(slope - tq * se, slope + tq * se),
        slope_with_intercept=float(b1),
        intercept=float(b0),
        r2=float(r * r),
        rel_error_max=rel_max,
        rel_error_rms=rel_rms,
        elastic_share=share,
        rearrangement_share=1.0 - share,
        scatter_sim=math.sqrt(ss / n),
        scatter_pred=math.sqrt(float(d_pred @ d_pred) / n),
        scatter_residual=math.sqrt(float((df_sim - df_pred) @ (df_sim - df_pred)) / n),
        p=float(p),
        rate=float(rate),
        dp=float(dp),
        dsigma=ds,
        n_lost=int(m.lost.size),
        n_new=int(m.new.size),
        response=response,
        f=f0,
        df_sim=df_sim,
        df_pred=df_pred,
        elastic=elastic,
    )


# ---------------------------------------------------------------------------------
# analytic test systems
# ---------------------------------------------------------------------------------
def _lattice_snapshot(pos, radius, box, pairs, fn, E, kt_ratio, mu):
    n = pos.shape[0]
    params = {"E": float(E), "kt_ratio": float(kt_ratio), "mu": float(mu)}
    s = Snapshot.from_arrays(
        box=box,
        positions=pos,
        radii=np.full(n, radius),
        pairs=pairs,
        fn=fn,
        metadata={"engine": "lattice", "params": params},
    )
    return s


def square_lattice(
    nx: int,
    ny: int,
    *,
    radius: float = 1e-3,
    sigma=(100.0, 100.0),
    E: float = 1e9,
    kt_ratio: float = 1.0,
    mu: float = 0.5,
) -> Snapshot:
    """Square lattice of equal discs in equilibrium under ``(sigma_xx, sigma_yy)``.

    Horizontal contacts carry ``fn_x = sigma_xx d_y``, vertical ones
    ``fn_y = sigma_yy d_x``, with spacings ``d = 2 r - fn / kn`` and ``kn = E r``
    (solved exactly). ``nx, ny >= 3``.
    """
    nx, ny = int(nx), int(ny)
    if nx < 3 or ny < 3:
        raise InputError(f"square_lattice needs nx, ny >= 3, got {nx}, {ny}")
    sxx, syy = (float(v) for v in sigma)
    kn = E * radius
    # d_x = 2r - sxx d_y / kn, d_y = 2r - syy d_x / kn.
    M = np.array([[1.0, sxx / kn], [syy / kn, 1.0]])
    dx, dy = np.linalg.solve(M, [2 * radius, 2 * radius])
    ix, iy = np.meshgrid(np.arange(nx), np.arange(ny), indexing="ij")
    idx = ix * ny + iy
    box = Box(nx * dx, ny * dy)
    pos = np.stack([(ix.ravel() + 0.5) * dx, (iy.ravel() + 0.5) * dy], axis=1)
    pos = box.wrap(pos - [nx * dx / 2, ny * dy / 2])
    right = np.stack([idx.ravel(), np.roll(idx, -1, axis=0).ravel()], axis=1)
    up = np.stack([idx.ravel(), np.roll(idx, -1, axis=1).ravel()], axis=1)
    pairs = np.concatenate([right, up])
    fn = np.concatenate([np.full(len(right), sxx * dy), np.full(len(up), syy * dx)])
    return _lattice_snapshot(pos, radius, box, pairs, fn, E, kt_ratio, mu)


def hexagonal_lattice(
    nx: int,
    ny: int,
    *,
    radius: float = 1e-3,
    pressure: float = 100.0,
    E: float = 1e9,
    kt_ratio: float = 1.0,
    mu: float = 0.5,
) -> Snapshot:
    """Hexagonal (triangular) lattice of equal discs in equilibrium under pressure p.

    Every contact carries ``fn = p d / sqrt(3)`` with ``d = 2 r / (1 + p / (sqrt(3)
    kn))`` the exact spacing, ``kn = E r``. ``nx >= 3`` columns, ``ny >= 4`` rows
    (even).
    """
    nx, ny = int(nx), int(ny)
    if nx < 3 or ny < 4 or ny % 2:
        raise InputError(f"hexagonal_lattice needs nx >= 3 and even ny >= 4, got {nx}, {ny}")
    kn = E * radius
    s3 = math.sqrt(3.0)
    d = 2 * radius / (1 + pressure / (s3 * kn))
    fn = pressure * d / s3
    h = d * s3 / 2
    ix, iy = np.meshgrid(np.arange(nx), np.arange(ny), indexing="ij")
    idx = ix * ny + iy
    box = Box(nx * d, ny * h)
    x = (ix + 0.5 * (iy % 2)) * d
    y = iy * h
    pos = box.wrap(np.stack([x.ravel(), y.ravel()], axis=1) - [nx * d / 2, ny * h / 2])
    right = np.stack([idx.ravel(), np.roll(idx, -1, axis=0).ravel()], axis=1)
    # Up-left and up-right neighbours depend on the row parity.
    up = np.roll(idx, -1, axis=1)
    even = iy % 2 == 0
    ul = np.where(even, np.roll(up, 1, axis=0), up)
    ur = np.where(even, up, np.roll(up, -1, axis=0))
    pairs = np.concatenate(
        [
            right,
            np.stack([idx.ravel(), ul.ravel()], axis=1),
            np.stack([idx.ravel(), ur.ravel()], axis=1),
        ]
    )
    return _lattice_snapshot(pos, radius, box, pairs, np.full(len(pairs), fn), E, kt_ratio, mu)
