"""Sparse solution: fill-reducing orderings, LU with refinement, load vectors."""

from __future__ import annotations

import math
import time
from typing import Any, NamedTuple

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from forcenet.errors import DegenerateDataError, InputError
from forcenet.stiffness.law import CELL_COMPONENTS


# ---------------------------------------------------------------------------------
# solution
# ---------------------------------------------------------------------------------
def parse_dsigma(dsigma):
    """(dxx, dyy, dxy) with None for strain-controlled components.

    Parameters
    ----------
    dsigma : sequence of 2 or 3 float or None, or (2, 2) ndarray of float64, N/m
        ``(d sigma_xx, d sigma_yy[, d sigma_xy])`` (``d sigma_xy`` defaults to 0) or a
        symmetric tensor; None or NaN marks a strain-controlled component.

    Returns
    -------
    list of 3 (float or None), N/m
        The xx, yy, xy increments, None where strain-controlled.

    Raises
    ------
    InputError
        ``dsigma`` is not a sequence or (2, 2) array, a (2, 2) array is not
        symmetric, it has other than 2 or 3 components, a component is not a number,
        or infinite, or every component is strain-controlled.
    """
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
    for name, v in zip(CELL_COMPONENTS, vals):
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


def particle_order(sm, ordering: str = "auto") -> np.ndarray | None:
    """Fill-reducing elimination order of the discs of ``sm``, a permutation of 0..N-1.

    Nested dissection of the graph of load-bearing contacts: by METIS (``"metis"``,
    needs the ``pymetis`` package) or geometrically on the disc positions
    (``"geometric"``, separators of O(sqrt N) discs in a 2D packing); ``"auto"``
    takes METIS when it is installed. The three unknowns of a disc stay together and
    the cell strains are eliminated last (Schur complement). ``"mmd"`` returns None:
    SuperLU's own minimum-degree ordering, computed anew for every factorisation.

    Parameters
    ----------
    sm : StiffnessMatrix
        The assembled matrix (its snapshot and active contacts are used).
    ordering : {"auto", "metis", "geometric", "mmd"}
        The ordering method.

    Returns
    -------
    (N,) ndarray of int64 or None
        Disc indices in elimination order; None for ``"mmd"``.

    Raises
    ------
    InputError
        ``ordering`` is not one of the four names, or ``"metis"`` is asked for
        without the ``pymetis`` package.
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
    """Sparse LU of a (permuted) matrix; ``solve`` works in the original numbering.

    ``exact`` is the matrix whose floppy modes :func:`count_floppy` counts and
    ``shift`` the diagonal regularisation (``a = exact + diag(shift)``); a bare
    factor has ``exact = a`` and no shift, :func:`_solve_lu` sets both.
    """

    def __init__(self, a, perm):
        self.perm = perm
        self.exact = a
        self.shift = None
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
        """Solve ``a x = b`` (``b`` a vector or columns) in the original numbering."""
        if self.perm is None:
            return self.lu.solve(b)
        x = np.empty_like(b)
        x[self.perm] = self.lu.solve(np.ascontiguousarray(b[self.perm]))
        return x

    def pivots(self) -> np.ndarray:
        """Absolute pivots (the diagonal of U; costs a copy of the factor)."""
        return np.abs(self.lu.U.diagonal())


def _factorize(kpp, perm=None):
    """The LU factor of ``kpp`` (in the order ``perm``), or None if exactly singular."""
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


def _solve_lu(kpp, rhs, info=None, perm=None, n_border=0):
    """Regularised sparse LU of ``kpp`` with iterative refinement against the exact matrix."""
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
    lu.exact, lu.shift = kpp, reg  # for count_floppy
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


def _solve_cg(kpp, rhs, cg_rtol):
    """Jacobi-preconditioned conjugate gradients, one right-hand side (column) at a time."""
    d = kpp.diagonal()
    if np.any(d <= 0):
        raise DegenerateDataError("cg needs a positive diagonal; use method='lu'")
    prec = spla.LinearOperator(kpp.shape, matvec=lambda x: x / d, dtype=float)
    out = np.empty_like(rhs)
    for k in range(rhs.shape[1]):
        x, info = spla.cg(kpp, rhs[:, k], rtol=cg_rtol, atol=0.0, M=prec, maxiter=20 * kpp.shape[0])
        if info != 0:
            raise DegenerateDataError(f"cg did not converge (info={info}); use method='lu'")
        out[:, k] = x
    return out


def _solve_linear(kpp, rhs, method, cg_rtol, info=None, perm=None, n_border=0):
    """Solve ``kpp x = rhs`` with the chosen method (``"lu"`` or ``"cg"``)."""
    if method == "lu":
        return _solve_lu(kpp, rhs, info, perm, n_border)
    if method == "cg":
        return _solve_cg(kpp, rhs, cg_rtol)
    raise InputError(f"method must be 'lu' or 'cg', got {method!r}")


def _generalised_force(sm, idx, f, ft) -> np.ndarray:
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


def _released_load(sm) -> np.ndarray:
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


class _ReducedSystem(NamedTuple):
    """The linear system restricted to the free particle unknowns and controlled strains."""

    pd: np.ndarray  # free particle unknowns (indices into the 3N of K)
    cidx: np.ndarray  # controlled cell components (0 xx, 1 yy, 2 xy)
    kpp: Any
    kpc: np.ndarray
    kcp: np.ndarray
    kcc: np.ndarray
    rhs_p: np.ndarray
    rhs_c: np.ndarray


def _reduced_system(sm, ds, ctrl) -> _ReducedSystem:
    """The blocks of ``K`` and the load vector for the free unknowns of ``sm``."""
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
    return _ReducedSystem(pd, cidx, kpp, kpc, kcp, kcc, rhs_p, rhs_c)


def _solve_bordered(r: _ReducedSystem, method, cg_rtol, info, perm):
    """One sparse LU of the whole system, cell strains last; ``(qp, e, t_factored)``."""
    # The cell strains as the last unknowns of the same sparse LU (their dense rows
    # and columns add ~5% fill): one right-hand side per triangular solve instead
    # of the four of the Schur complement below.
    nc = r.cidx.size
    kfull = sp.bmat(
        [[r.kpp, sp.csr_matrix(r.kpc)], [sp.csr_matrix(r.kcp), sp.csr_matrix(r.kcc)]],
        format="csr",
    )
    x = _solve_linear(
        kfull,
        np.concatenate([r.rhs_p, r.rhs_c]),
        method,
        cg_rtol,
        info,
        np.concatenate([perm, r.pd.size + np.arange(nc)]),
        n_border=nc,
    )
    t2 = time.perf_counter()
    return x[: r.pd.size], x[r.pd.size :], t2


def _solve_schur(r: _ReducedSystem, method, cg_rtol, info):
    """Particle block solved first, cell strains from the Schur complement; ``(qp, e, t)``."""
    X = _solve_linear(
        r.kpp, np.concatenate([r.kpc, r.rhs_p[:, None]], axis=1), method, cg_rtol, info, None
    )
    t2 = time.perf_counter()
    X, x0 = X[:, :-1], X[:, -1]
    S = r.kcc - r.kcp @ X
    try:
        e = np.linalg.solve(S, r.rhs_c - r.kcp @ x0)
    except np.linalg.LinAlgError:
        raise DegenerateDataError("the cell stiffness (Schur complement) is singular") from None
    qp = x0 - X @ e
    return qp, e, t2


def _relative_residual(r: _ReducedSystem, qp, e) -> float:
    """Relative residual of the reduced system ``[[kpp, kpc], [kcp, kcc]]`` at ``(qp, e)``."""
    res = np.concatenate([r.kpp @ qp + r.kpc @ e - r.rhs_p, r.kcp @ qp + r.kcc @ e - r.rhs_c])
    rhs_norm = math.hypot(np.linalg.norm(r.rhs_p), np.linalg.norm(r.rhs_c))
    return float(np.linalg.norm(res) / max(rhs_norm, 1e-300))


def _add_timings(timings, info, t0, t1, t2):
    """Add the seconds of the steps of one solve to ``timings`` (and its factor, eps)."""
    tri = info.get("solve_seconds", t2 - t1)
    timings["setup"] = timings.get("setup", 0.0) + (t1 - t0)
    timings["factorisation"] = timings.get("factorisation", 0.0) + (t2 - t1 - tri)
    timings["triangular_solves"] = timings.get("triangular_solves", 0.0) + tri
    timings["schur_and_residual"] = timings.get("schur_and_residual", 0.0) + (
        time.perf_counter() - t2
    )
    timings["factor"] = info.get("factor")
    timings["eps"] = info.get("eps")


def solve_sliding(
    sm,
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
    minimum degree). With ``floppy=False`` the floppy modes are not counted (a
    copy of U and a few block solves with the factor) and None is returned, with
    the factor in ``timings["factor"]``. ``timings`` (a dict) receives the seconds
    of the steps.

    Parameters
    ----------
    sm : StiffnessMatrix
        The assembled matrix with its sliding set.
    dsigma : sequence or (2, 2) ndarray, N/m
        Stress increment, as for :func:`parse_dsigma`.
    method : {"lu", "cg"}
        Sparse LU with iterative refinement, or Jacobi-preconditioned conjugate
        gradients (symmetric matrices only).
    cg_rtol : float
        Relative tolerance of conjugate gradients.
    order : (N,) ndarray of int, optional
        Disc elimination order for the LU.
    floppy : bool
        Count the floppy modes from the LU factor.
    timings : dict, optional
        Receives ``setup``, ``factorisation``, ``triangular_solves``,
        ``schur_and_residual`` (s, added to existing values), ``factor`` and ``eps``.

    Returns
    -------
    q : (3N + 3,) ndarray of float64, m
        Scaled unknowns: ``(u_x, u_y, r_s theta)`` per disc, then ``sqrt(A) E`` of the
        controlled cell strains (0 for pinned and strain-controlled unknowns).
    dsigma : list of 3 (float or None), N/m
        The parsed increment.
    solve_seconds : float, s
        Time of the linear solve.
    residual : float
        Relative residual of the reduced system.
    n_floppy : int or None
        Floppy modes, see :func:`count_floppy` (0 for ``"cg"`` or without a
        factor; None with ``floppy=False``).

    Raises
    ------
    InputError
        A bad ``dsigma`` (see :func:`parse_dsigma`), ``method="cg"`` on a
        non-symmetric matrix, or an unknown ``method``.
    DegenerateDataError
        The matrix (or the Schur complement of the cell strains) is singular, every
        disc is a rattler, or conjugate gradients fail (non-positive diagonal, no
        convergence).
    """
    ds = parse_dsigma(dsigma)
    ctrl = np.array([v is not None for v in ds])
    if method == "cg" and not sm.is_symmetric():
        raise InputError(
            "method='cg' needs a symmetric matrix (geometric=False and no sliding contacts); "
            "use method='lu'"
        )
    t0 = time.perf_counter()
    r = _reduced_system(sm, ds, ctrl)
    t1 = time.perf_counter()
    info = {}
    perm = _dof_perm(r.pd, order) if method == "lu" else None
    if perm is not None:
        qp, e, t2 = _solve_bordered(r, method, cg_rtol, info, perm)
    else:
        qp, e, t2 = _solve_schur(r, method, cg_rtol, info)
    solve_s = time.perf_counter() - t1
    q = np.zeros(3 * sm.n_particles + 3)
    q[r.pd] = qp
    q[3 * sm.n_particles + r.cidx] = e
    rel = _relative_residual(r, qp, e)
    n_floppy = 0
    if "factor" in info:
        n_floppy = count_floppy(info) if floppy else None
    if timings is not None:
        _add_timings(timings, info, t0, t1, t2)
    return q, ds, solve_s, rel, n_floppy


# Floppy count (see count_floppy): candidate pivots below _FLOPPY_CANDIDATE * eps,
# modes below _FLOPPY_TOL * eps (singular values), at most _FLOPPY_MAX_ITER steps.
_FLOPPY_CANDIDATE = 1e6
_FLOPPY_TOL = 1e3
_FLOPPY_MAX_ITER = 8
_FLOPPY_DENSE = 200  # below this many unknowns: dense SVD


def _floppy_subspace(factor, k, d, b, tol, rng):
    """``(m, s, steps)``: modes below ``tol`` among ``b`` of block inverse iteration.

    Subspace iteration with ``T = (K + diag(shift))^-1 diag(d)``: a null vector of
    ``K`` is a fixed point of ``T``, every other direction shrinks by about
    ``shift / lambda`` per step (``lambda`` the generalised eigenvalue of the
    pencil ``(K, diag(d))``). Returns the number ``m`` of singular values of
    ``K V`` below ``tol``, those singular values ``s`` (ascending) and the number
    of steps.
    """
    n = k.shape[0]
    v, _ = np.linalg.qr(rng.standard_normal((n, b)))
    prev = None
    for it in range(_FLOPPY_MAX_ITER):
        w = factor.solve(np.ascontiguousarray(v * d[:, None]))
        v, _ = np.linalg.qr(w)
        s = np.sort(np.linalg.svd(k @ v, compute_uv=False))
        if it >= 1:
            # settled: every value at round-off (1e3 below tol), or 1e3 above tol,
            # or above tol and no longer falling (a Ritz value of a stiff direction)
            null = s < 1e-3 * tol
            stiff = (s >= 1e3 * tol) | ((s > tol) & (s >= 0.5 * prev))
            if np.all(null | stiff):
                break
        prev = s
    return int(np.sum(s < tol)), s, it + 1


def count_floppy(info) -> int:
    """Number of floppy modes (zero-energy mechanisms): the nullity of the matrix.

    The count does not depend on the elimination order of the factor, and the
    matrix need not be symmetric (sliding contacts). Counting small LU pivots
    does depend on the order: a null vector with a small component on its pivot
    column gives a pivot far above the regularisation ``eps`` (measured on frame 3
    of ``data/quick-isobaric.gsd`` with half its contacts sliding, 25 mechanisms:
    under METIS 24 pivots at 1-113 ``eps`` and the 25th at 8.8e3 ``eps``; under
    minimum degree all 25 below 50 ``eps``). The pivots only size the search:

    1. ``c`` candidates: pivots below ``1e6 eps`` (``eps`` is ``1e-12`` of the
       largest diagonal entry; generous: the largest pivot of a mechanism
       measured is ``8.8e3 eps``). Not relative to the largest pivot, which
       carries the growth of the threshold pivoting (``3.7e14 eps`` measured).
    2. Block inverse iteration with ``b = c + max(4, c / 4)`` random (fixed
       seed) vectors on ``T = (K + eps D)^-1 D`` (``D`` the regularised unknowns,
       the factor at hand): null vectors of ``K`` are fixed points of ``T``, every
       direction of stiffness ``lambda`` shrinks by ``eps / lambda`` per step; 2
       to 8 steps, until every singular value below is settled: below ``eps``
       (round-off), above ``1e6 eps``, or above ``1e3 eps`` and no longer falling
       (by half a step).
    3. The floppy modes are the singular values of ``K V`` (``V`` the orthonormal
       block) below ``1e3 eps`` (the old pivot threshold, now on singular values).
       As ``sigma_i(K V) >= sigma_i(K)``, a direction stiffer than that is never
       counted, whatever the convergence. Modes that soft are also the ones the
       solve cannot resolve (its 3 refinement steps shrink their regularisation
       error by only ``eps / lambda`` each). Gap criterion, measured by dense SVD
       on the packing above (2851 unknowns): mechanisms at ``<= 3e-4 eps``
       (round-off, ``2e-16`` of the largest singular value; ``<= 0.06 eps`` from
       the block), the next singular value at ``8e5 eps`` with radius lever arms;
       with contact lever arms 22 mechanisms, then 3 soft gear modes at ``6e3``,
       ``3.5e4`` and ``3.5e5 eps`` (not counted).
    4. If fewer than 2 vectors of the block are stiff, the block may be too
       small: it is doubled and step 2 repeated (so a mechanism with no small
       pivot is still found).

    Below 200 unknowns the singular values of the dense matrix are counted
    instead. Cost: ``b`` triangular solves (one multi-column solve), a sparse
    product and ``O(n b^2)`` orthogonalisation per step, beside the copy of U for
    the pivots; no dense factorisation of ``K``.

    Parameters
    ----------
    info : dict
        Filled by the LU solve: ``"factor"`` (the factor, with its exact matrix
        and regularisation) and ``"eps"`` (the diagonal regularisation, N/m).
        Receives ``"floppy_singular_values"`` (ascending singular values of
        ``K V``, N/m; all of ``K`` when dense) and ``"floppy_steps"`` (block
        inverse-iteration steps).

    Returns
    -------
    int
        Number of singular values of the stiffness matrix below ``1e3 * eps``.
    """
    factor, eps = info["factor"], float(info["eps"])
    k = sp.csr_matrix(factor.exact)
    n = k.shape[0]
    tol = _FLOPPY_TOL * eps
    if n <= _FLOPPY_DENSE:
        s = np.sort(np.linalg.svd(k.toarray(), compute_uv=False))
        info["floppy_singular_values"], info["floppy_steps"] = s, 0
        return int(np.sum(s < tol))
    d = np.ones(n) if factor.shift is None else np.asarray(factor.shift) / eps
    piv = factor.pivots()
    c = int(np.sum(piv < _FLOPPY_CANDIDATE * eps))
    b = min(n, c + max(4, c // 4))
    rng = np.random.default_rng(0)
    steps = 0
    while True:
        m, s, it = _floppy_subspace(factor, k, d, b, tol, rng)
        steps += it
        if b - m >= 2 or b >= n:
            info["floppy_singular_values"] = s
            info["floppy_steps"] = steps
            return m
        b = min(n, 2 * b)
