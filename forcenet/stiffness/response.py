"""The incremental response: sliding/opening iterations, result, predicted snapshot."""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace

import numpy as np

from forcenet._results import Result
from forcenet.core.box import Box
from forcenet.core.contacts import ContactSet
from forcenet.core.snapshot import Snapshot, love_weber_stress
from forcenet.errors import DegenerateDataError
from forcenet.stiffness.assemble import StiffnessMatrix, assemble_stiffness
from forcenet.stiffness.law import ContactLaw
from forcenet.stiffness.solve import count_floppy, parse_dsigma, particle_order, solve_sliding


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
    kn = law.normal_stiffness(ri, rj, c.overlap)  # tangent: Hertz depends on the overlap
    kt = law.tangential_stiffness(ri, rj, c.overlap)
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
class IncrementalResponse(Result):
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
        Floppy modes: singular values of the solved matrix below ``1e3`` times its
        regularisation (zero-energy mechanisms such as chains of two-contact discs,
        see :func:`~forcenet.stiffness.solve.count_floppy`); their amplitude is fixed
        by a vanishing regularisation.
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

        Returns
        -------
        (2, 2) ndarray of float64, N/m
            The stress increment (an opened contact contributes its ``df``, which is
            minus its reference force).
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
        """A short text summary: increment, strain, contact states, solver figures.

        Returns
        -------
        str
            One line of human-readable text.
        """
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
        """The result's scalars and tensors as a JSON-ready dict.

        Per-contact and per-disc arrays are left out (only ``mean_dfn`` and
        ``max_abs_rotation`` summarise them); non-finite tensor entries become None.

        Returns
        -------
        dict
            Plain Python types only, as written to JSON files.
        """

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
    """The reference snapshot moved by the increment, and its number of opened contacts."""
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
    # The spring carries the elastic tangential displacement, ft = -kt * spring
    # (Hertz-Mindlin: the DEM engine's history is the tangential force itself).
    with np.errstate(divide="ignore", invalid="ignore"):
        spring = np.where(kt > 0, c.spring - inc["dft"] / kt, c.spring)
    if sm.law.hertz:
        spring = c.spring + inc["dft"]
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


def _state_changes(sm, inc, at_limit, sign, offset, opened, bearing0, unilateral):
    """Contacts whose sliding, sticking or open state the solution ``inc`` contradicts.

    Returns ``(unload, load, new_sign, new_offset, new_open)``.
    """
    c = sm.snapshot.contacts
    law = sm.law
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
    if not law.has_tangential:
        unload[:] = False
        load[:] = False
    new_open = opened.copy()
    if unilateral:
        # Contacts that would go into tension open; opened ones that close again
        # (positive overlap after the increment) are put back.
        new_open |= sm.active_contact & (c.fn + inc["dfn"] < 0)
        new_open &= ~(opened & (c.overlap - inc["gn"] > 0))
        new_open &= bearing0
    return unload, load, new_sign, new_offset, new_open


@dataclass(frozen=True, eq=False)
class _ConsistentSolution:
    """Outcome of the sliding/opening iterations: the last matrix, its solution, counts."""

    sm: StiffnessMatrix
    inc: dict
    ds: list
    residual: float
    n_floppy: int | None
    at_limit: np.ndarray
    opened: np.ndarray
    slip_iterations: int
    converged: bool
    n_inconsistent: int
    assembly_seconds: float
    solve_seconds: float


def _slip_iterations(
    snapshot, sm, ds, *, geometric, min_contacts, unilateral, method, order, max_iterations, tm
) -> _ConsistentSolution:
    """Solve, correct the contact states the solution contradicts, re-assemble, repeat."""
    c = snapshot.contacts
    law = sm.law
    opened = np.zeros(len(c), bool)
    bearing0 = sm.active_contact.copy()
    assembly = sm.assembly_seconds
    at_limit = sm.sliding.copy()
    sign = sm._blocks["sign"].copy()
    offset = np.zeros(len(c))
    flips = np.zeros(len(c), np.int64)
    solve_s = 0.0
    it = 0
    converged = True
    n_inconsistent = 0
    while True:
        it += 1
        q, ds, dt, rel, n_floppy = solve_sliding(
            sm, ds, method=method, order=order, floppy=False, timings=tm
        )
        tm["factorisations"] += method == "lu"
        solve_s += dt
        t1 = time.perf_counter()
        inc = _contact_increments(sm, q)
        unload, load, new_sign, new_offset, new_open = _state_changes(
            sm, inc, at_limit, sign, offset, opened, bearing0, unilateral
        )
        want = unload | load | (new_open != opened)
        tm["increments"] = tm.get("increments", 0.0) + time.perf_counter() - t1
        if not want.any():
            break
        # Anti-cycling: a contact that has already changed state twice keeps its state.
        frozen = want & (flips >= 2)
        if it >= max_iterations or not (want & ~frozen).any():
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
    return _ConsistentSolution(
        sm=sm,
        inc=inc,
        ds=ds,
        residual=rel,
        n_floppy=n_floppy,
        at_limit=at_limit,
        opened=opened,
        slip_iterations=it,
        converged=converged,
        n_inconsistent=n_inconsistent,
        assembly_seconds=assembly,
        solve_seconds=solve_s,
    )


def _check_not_collapsed(inc: dict, opened: np.ndarray) -> None:
    """Raise DegenerateDataError if the linearised cell strain is not small."""
    if not np.all(np.isfinite(inc["E"])) or np.abs(inc["E"]).max() > 0.1:
        raise DegenerateDataError(
            f"the increment collapses the packing: linearised cell strain "
            f"{np.abs(inc['E']).max():.3g} after {int(opened.sum())} contacts opened; "
            "expected a small increment (this one is beyond the packing's stability)"
        )


def _response_of(
    snapshot: Snapshot, sol: _ConsistentSolution, ctrl, geometric, n_floppy
) -> IncrementalResponse:
    """The result of the consistent solution (``predicted`` still the reference)."""
    c = snapshot.contacts
    sm, inc, ds, at_limit = sol.sm, sol.inc, sol.ds, sol.at_limit
    mag = np.hypot(c.fn, c.ft)
    with np.errstate(divide="ignore", invalid="ignore"):
        dmag = np.where(mag > 0, (c.fn * inc["dfn"] + c.ft * inc["dft"]) / mag, inc["dfn"])
    dsig = np.array([[ds[0], ds[2]], [ds[2], ds[1]]], dtype=float)
    dsig = np.where(np.array([[ctrl[0], ctrl[2]], [ctrl[2], ctrl[1]]]), dsig, np.nan)
    n_dofs = int(sm.particle_dofs().size + sum(ctrl))
    return IncrementalResponse(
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
        slip_iterations=sol.slip_iterations,
        converged=sol.converged,
        n_inconsistent=sol.n_inconsistent,
        residual=sol.residual,
        assembly_seconds=sol.assembly_seconds,
        solve_seconds=sol.solve_seconds,
        geometric=bool(geometric),
        law=sm.law,
        branch_change=inc["dl"],
        reference=snapshot,
        predicted=snapshot,
    )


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
    slide_tol : float
        Relative tolerance of the Coulomb-limit test ``|ft| >= mu fn (1 - slide_tol)``
        (see :func:`assemble_stiffness`).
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
    >>> from forcenet.stiffness import square_lattice
    >>> s = square_lattice(4, 4, radius=1e-3, sigma=(100.0, 100.0), E=1e9)
    >>> r = incremental_response(s, [1.0, 0.0], E=1e9)
    >>> horiz = np.abs(s.contacts.normal[:, 0]) > 0.5
    >>> # only the loaded axis changes, up to the pre-stress coupling (order p / kn)
    >>> bool(np.all(r.dfn[horiz] > 0)), bool(np.abs(r.dfn[~horiz]).max() < 1e-3 * r.dfn.max())
    (True, True)
    """
    t0 = time.perf_counter()
    ds = parse_dsigma(dsigma)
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
    tm = {} if timings is None else timings
    tm.clear()
    tm["assembly"] = sm.assembly_seconds
    t1 = time.perf_counter()
    order = particle_order(sm, ordering) if method == "lu" else None
    tm["ordering"] = time.perf_counter() - t1
    tm["factorisations"] = 0
    sol = _slip_iterations(
        snapshot,
        sm,
        ds,
        geometric=geometric,
        min_contacts=min_contacts,
        unilateral=unilateral,
        method=method,
        order=order,
        max_iterations=max_slip_iterations,
        tm=tm,
    )
    tm["assembly"] = sol.assembly_seconds
    factor = tm.pop("factor", None)
    eps = tm.pop("eps", None)
    t1 = time.perf_counter()
    n_floppy = sol.n_floppy
    if n_floppy is None:
        n_floppy = count_floppy({"factor": factor, "eps": eps})
    tm["floppy_count"] = time.perf_counter() - t1
    t1 = time.perf_counter()
    _check_not_collapsed(sol.inc, sol.opened)
    partial = _response_of(snapshot, sol, ctrl, geometric, n_floppy)
    dsig_lw = partial.stress_increment()
    sm = sol.sm
    pred, n_open = _predicted_snapshot(snapshot, sm, sol.inc, dsig_lw, sm.sliding, ctrl, sol.ds)
    tm["predicted"] = time.perf_counter() - t1
    tm["total"] = time.perf_counter() - t0
    return replace(partial, predicted=pred, n_opening=max(n_open, partial.n_opening))
