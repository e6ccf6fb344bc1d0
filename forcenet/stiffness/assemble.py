"""Assembly of the sparse tangent stiffness matrix of a periodic packing."""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import scipy.sparse as sp

from forcenet.core.contacts import prune_rattlers
from forcenet.core.snapshot import Snapshot, love_weber_stress
from forcenet.errors import DegenerateDataError, InputError
from forcenet.stiffness.law import ContactLaw, contact_law
from forcenet.stiffness.solve import particle_order, solve_sliding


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
    kn = law.normal_stiffness(ri, rj, ov)  # tangent: Hertz depends on the overlap
    kt = law.tangential_stiffness(ri, rj, ov)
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
    _blocks : dict
        Internal: the unassembled blocks (particle-particle sparse, particle-cell,
        cell-particle, cell-cell), the sliding signs and the slide offsets, reused by
        the solver and by re-assembly with other sliding states.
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
        """Number of discs N of the snapshot (rattlers included)."""
        return self.snapshot.n_particles

    def particle_dofs(self) -> np.ndarray:
        """Indices of the free particle unknowns (one translation pinned).

        The translations of every non-rattler and the rotations of those that are not
        :attr:`spin_free`, minus the two translations of the first non-rattler (which
        removes the global translation mode).

        Returns
        -------
        (n_free,) ndarray of int64
            Sorted indices into the ``3 N`` particle unknowns ``(u_x, u_y, r_s theta)``.

        Raises
        ------
        DegenerateDataError
            Every disc is a rattler.
        """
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
        """Whether K equals its transpose to ``rtol`` of its largest entry.

        Parameters
        ----------
        rtol : float
            Tolerance relative to ``max |K_ij|``.

        Returns
        -------
        bool
            True if ``max |K - K^T| <= rtol max |K|`` (also when ``K - K^T`` has no
            stored entries).
        """
        d = abs(self.K - self.K.T)
        big = abs(self.K).max()
        return bool(d.max() <= rtol * big) if d.nnz else True

    def solve(self, dsigma, *, method: str = "lu", cg_rtol: float = 1e-12, ordering: str = "auto"):
        """Raw scaled solution ``(q, dsigma, seconds, residual, n_floppy)`` for the
        current sliding set; :func:`incremental_response` is the user-facing solver.

        Parameters
        ----------
        dsigma : sequence or (2, 2) ndarray, N/m
            Stress increment, as for :func:`~forcenet.stiffness.solve.parse_dsigma`.
        method : {"lu", "cg"}
            Sparse LU, or conjugate gradients (symmetric matrices only).
        cg_rtol : float
            Relative tolerance of conjugate gradients.
        ordering : {"auto", "metis", "geometric", "mmd"}
            Fill-reducing order of the LU (see
            :func:`~forcenet.stiffness.solve.particle_order`); ignored for ``"cg"``.

        Returns
        -------
        tuple
            As :func:`~forcenet.stiffness.solve.solve_sliding`: the scaled unknowns
            ``q`` ((3N + 3,) ndarray, m), the parsed ``dsigma`` (list of 3 float or
            None, N/m), the solve time (s), the relative residual and the number of
            floppy modes.
        """
        order = particle_order(self, ordering) if method == "lu" else None
        return solve_sliding(self, dsigma, method=method, cg_rtol=cg_rtol, order=order)


def _load_bearing_contacts(c, n, min_contacts, open_contacts):
    """Rattlers, active contacts and released contacts ``(rattler, active, released)``."""
    m_all = len(c)
    rattler0, active0 = prune_rattlers(c.i, c.j, n, int(min_contacts), keep=c.fn > 0)
    if open_contacts is None:
        return rattler0, active0, np.zeros(m_all, bool)
    opened = np.array(open_contacts, dtype=bool)
    if opened.shape != (m_all,):
        raise InputError(f"open_contacts must have shape ({m_all},), got {opened.shape}")
    reduced = c.select(~opened) if opened.any() else c
    keep = np.flatnonzero(~opened)
    rattler, act_r = prune_rattlers(reduced.i, reduced.j, n, int(min_contacts), keep=reduced.fn > 0)
    active = np.zeros(m_all, bool)
    active[keep[act_r]] = True
    # Forces that were carried in the reference state and no longer are.
    released = active0 & ~active
    return rattler, active, released


def _sliding_state(c, law, frictional, sliding, slide_sign, slide_offset, slide_tol):
    """Sliding set, sliding directions and slide offsets ``(slide, sign, offset)``."""
    m_all = len(c)
    if sliding is None:
        slide = np.asarray(c.sliding, bool) | (np.abs(c.ft) >= law.mu * c.fn * (1 - slide_tol))
    else:
        slide = np.array(sliding, dtype=bool)
        if slide.shape != (m_all,):
            raise InputError(f"sliding must have shape ({m_all},), got {slide.shape}")
    if not frictional:
        slide = np.zeros(m_all, bool) if not law.has_tangential else np.ones(m_all, bool)
    sign_all = np.where(c.ft >= 0, 1.0, -1.0)
    if slide_sign is not None:
        sign_all = np.where(slide, np.sign(np.asarray(slide_sign, dtype=float)), sign_all)
    offset = np.zeros(m_all) if slide_offset is None else np.array(slide_offset, dtype=float)
    if offset.shape != (m_all,):
        raise InputError(f"slide_offset must have shape ({m_all},), got {offset.shape}")
    if law.mu == 0:
        slide = np.ones(m_all, bool)
    return slide, sign_all, offset


def _spin_free_discs(c, n, law, rattler, active, slide):
    """Active discs whose rotation meets no tangential spring at all (not an unknown)."""
    a = np.flatnonzero(active)
    stick = a[~slide[a]] if law.has_tangential else a[:0]
    has_spring = np.zeros(n, bool)
    has_spring[c.i[stick]] = True
    has_spring[c.j[stick]] = True
    return ~rattler & ~has_spring


def _same_contacts(base, snapshot, law, geometric, active, released) -> bool:
    """Whether ``base`` differs from the matrix to assemble at most in its sliding states."""
    return (
        base.snapshot is snapshot
        and base.law == law
        and base.geometric == bool(geometric)
        and np.array_equal(base.active_contact, active)
        and np.array_equal(base.released, released)
    )


def _full_blocks(snapshot, law, active, slide, sign_all, geometric, rs, L, sig0):
    """The four blocks ``(kpp, kpc, kcp, kcc)`` summed over every active contact."""
    n = snapshot.n_particles
    a = np.flatnonzero(active)
    Kl, ci, cj = _local_blocks(snapshot, law, a, slide[a], sign_all[a], geometric, rs, L)
    kpp, kpc, kcp, kcc = _scatter_blocks(Kl, ci, cj, 3 * n)
    if geometric:
        # Cauchy stress control: d(A sigma0) = A sigma0 (E_xx + E_yy); scaled by 1/A.
        s0 = np.array([sig0[0, 0], sig0[1, 1], sig0[0, 1]])
        kcc[:, 0] += s0
        kcc[:, 1] += s0
    return kpp, kpc, kcp, kcc


def _updated_blocks(base, snapshot, law, active, slide, sign_all, geometric, rs, L):
    """The blocks of ``base`` plus the change of the contacts whose sliding state changed."""
    # Same contacts as ``base``, other sliding states: add the change of the
    # blocks of the contacts whose state changed (a few percent of them).
    n = snapshot.n_particles
    bb = base._blocks
    old_slide, old_sign = base.sliding, bb["sign"]
    new_slide = slide & active
    k = np.flatnonzero(active & ((new_slide != old_slide) | (new_slide & (sign_all != old_sign))))
    kpp, kpc, kcp, kcc = bb["kpp"], bb["kpc"], bb["kcp"], bb["kcc"]
    if k.size:
        Kn, ci, cj = _local_blocks(snapshot, law, k, slide[k], sign_all[k], geometric, rs, L)
        Ko, _, _ = _local_blocks(snapshot, law, k, old_slide[k], old_sign[k], geometric, rs, L)
        dpp, dpc, dcp, dcc = _scatter_blocks(Kn - Ko, ci, cj, 3 * n)
        kpp, kpc, kcp, kcc = kpp + dpp, kpc + dpc, kcp + dcp, kcc + dcc
    return kpp, kpc, kcp, kcc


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
    E : float, optional, Pa
        Contact stiffness parameter if neither ``law`` nor the snapshot gives one.
    kt_ratio : float, optional, dimensionless
        ``kt / kn`` of the linear law, when ``law`` is not given.
    mu : float, optional, dimensionless
        Friction coefficient, when ``law`` is not given.
    lever : {"contact", "radius"}, optional
        Lever arm of the tangential force, when ``law`` is not given.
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
    _base : StiffnessMatrix, optional
        Internal: a matrix of the same snapshot, law, geometric flag, active and
        released contacts; only the blocks of contacts whose sliding state changed
        are recomputed. Ignored when any of these differ.

    Returns
    -------
    StiffnessMatrix

    Raises
    ------
    InputError
        ``snapshot`` is not a :class:`Snapshot`, its cell is not fully periodic,
        ``open_contacts``, ``sliding`` or ``slide_offset`` does not have shape
        ``(M,)``, or the contact law cannot be built (see :func:`contact_law`).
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
    n = snapshot.n_particles
    frictional = law.has_tangential and law.mu > 0
    if min_contacts is None:
        min_contacts = 2 if frictional else 3
    rattler, active, released = _load_bearing_contacts(c, n, min_contacts, open_contacts)
    slide, sign_all, offset = _sliding_state(
        c, law, frictional, sliding, slide_sign, slide_offset, slide_tol
    )
    rs = float(np.mean(snapshot.radii))
    L = math.sqrt(box.area)
    sig0 = love_weber_stress(box, c)
    spin_free = _spin_free_discs(c, n, law, rattler, active, slide)
    if _base is not None and _same_contacts(_base, snapshot, law, geometric, active, released):
        blocks = _updated_blocks(_base, snapshot, law, active, slide, sign_all, geometric, rs, L)
    else:
        blocks = _full_blocks(snapshot, law, active, slide, sign_all, geometric, rs, L, sig0)
    kpp, kpc, kcp, kcc = blocks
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
