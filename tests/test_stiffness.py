"""Tests of forcenet.stiffness: the exact incremental response of a packing."""

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from forcenet.core.contacts import ContactSet
from forcenet.core.snapshot import love_weber_stress
from forcenet.errors import DegenerateDataError, InputError
from forcenet.io.synthetic import make_packing
from forcenet.stiffness import (
    ContactLaw,
    assemble_stiffness,
    compare_with_increment,
    contact_law,
    hexagonal_lattice,
    incremental_response,
    square_lattice,
)

R = 1e-3
E = 1e9
KN = E * R  # kn of two equal discs of radius R
S3 = math.sqrt(3.0)


# --------------------------------------------------------------------------------------
# analytic lattices
# --------------------------------------------------------------------------------------
@pytest.mark.parametrize("p", [200.0, 5e4])
def test_hexagonal_hydrostatic_exact(p):
    # p = sqrt(3) fn / d (Love-Weber, 3 contacts of length d per disc of area sqrt(3)/2 d^2)
    # and d = 2r - fn/kn, so dfn = dp d / (sqrt(3) (1 + p / (sqrt(3) kn))) exactly.
    s = hexagonal_lattice(6, 6, radius=R, pressure=p, E=E)
    d = 2 * R - s.contacts.overlap[0]
    dp = 1e-2 * p
    r = incremental_response(s, [dp, dp], E=E)
    want = dp * d / (S3 * (1 + p / (S3 * KN)))
    assert_allclose(r.dfn, want, rtol=1e-10, atol=0)
    assert_allclose(r.dft, 0.0, rtol=0, atol=1e-12 * want)
    assert_allclose(r.strain, -want / KN / d * np.eye(2), rtol=1e-9, atol=1e-15 * want / KN / d)
    assert r.n_sliding == 0 and r.n_rattlers == 0
    # Without the pre-stress terms, the first-order value dp d / sqrt(3).
    r0 = incremental_response(s, [dp, dp], E=E, geometric=False)
    assert_allclose(r0.dfn, dp * d / S3, rtol=1e-10, atol=0)


def _hex_affine_reference(s, ds, kt_ratio, geometric=True):
    """Independent 3-contact unit-cell solution of the hexagonal lattice (affine)."""
    d = 2 * R - s.contacts.overlap[0]
    fn0 = s.contacts.fn[0]
    kn, kt = KN, kt_ratio * KN
    a = R - 0.5 * s.contacts.overlap[0]
    area = S3 / 2 * d * d
    sig0 = s.stress
    ang = np.array([0.0, np.pi / 3, 2 * np.pi / 3])
    n = np.stack([np.cos(ang), np.sin(ang)], 1)
    t = np.stack([-n[:, 1], n[:, 0]], 1)
    l0 = d * n

    def response(e):
        Em = np.array([[e[0], e[2]], [0.0, e[1]]])
        dl = l0 @ Em.T
        gt = np.einsum("ca,ca->c", t, dl)
        theta = gt.sum() / (3 * 2 * a)  # torque balance: sum of the 3 ft's vanishes
        dfn = -kn * np.einsum("ca,ca->c", n, dl)
        dft = -kt * (gt - 2 * a * theta)
        df = dfn[:, None] * n + dft[:, None] * t
        if geometric:
            df = df + (fn0 / d) * gt[:, None] * t
        q = np.einsum("ca,cb->ab", df, l0)
        if geometric:
            q = q + np.einsum("ca,cb->ab", fn0 * n, dl) - area * np.trace(Em) * sig0
        return np.array([q[0, 0], q[1, 1], q[0, 1]]) / area, dfn, dft, theta

    J = np.stack([response(np.eye(3)[k])[0] for k in range(3)], axis=1)
    e = np.linalg.solve(J, ds)
    _, dfn, dft, theta = response(e)
    return e, dfn, dft, n, theta


@pytest.mark.parametrize("geometric", [True, False])
@pytest.mark.parametrize("ds", [(1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.3, -0.7, 0.4)])
def test_hexagonal_uniaxial_and_shear(ds, geometric):
    p = 2e4  # large pressure so the geometric terms are visible (p / kn ~ 2e-2)
    s = hexagonal_lattice(6, 6, radius=R, pressure=p, E=E, kt_ratio=0.7, mu=10.0)
    r = incremental_response(s, ds, geometric=geometric)
    e, dfn, dft, nref, theta = _hex_affine_reference(s, np.array(ds), 0.7, geometric)
    assert_allclose([r.strain[0, 0], r.strain[1, 1], r.strain[0, 1]], e, rtol=1e-8, atol=1e-20)
    # Map each contact to its lattice direction (n or -n).
    dots = np.abs(s.contacts.normal @ nref.T)
    k = np.argmax(dots, axis=1)
    assert_allclose(r.dfn, dfn[k], rtol=1e-8, atol=1e-12)
    # Swapping i and j flips n and t and the force by i on j: fn and ft keep their values.
    assert_allclose(r.dft, dft[k], rtol=1e-8, atol=1e-12)
    # All discs rotate alike; translations are affine (no fluctuation).
    emax = np.abs(e).max()
    assert_allclose(r.fluctuations, 0.0, rtol=0, atol=1e-12 * emax * R)
    assert_allclose(r.rotations, theta, rtol=0, atol=1e-9 * emax)


def test_hexagonal_uniaxial_first_order_formula():
    # Without pre-stress: 2D isotropic lattice, d(sxx+syy)/2 = -sqrt(3) kn e and
    # d(sxx-syy) = -sqrt(3) (kn + kt) g for strain diag(e + g, e - g);
    # dfn = -kn d (e + g cos 2phi), dft = kt d g sin 2phi.
    kr = 0.5
    s = hexagonal_lattice(6, 6, radius=R, pressure=100.0, E=E, kt_ratio=kr, mu=10.0)
    dsx = 3.0
    r = incremental_response(s, [dsx, 0.0], geometric=False)
    d = 2 * R - s.contacts.overlap[0]
    e = -(dsx / 2) / (S3 * KN)
    g = -dsx / (S3 * KN * (1 + kr))
    phi = np.arctan2(s.contacts.normal[:, 1], s.contacts.normal[:, 0])
    assert_allclose(r.dfn, -KN * d * (e + g * np.cos(2 * phi)), rtol=1e-9, atol=1e-15)
    assert_allclose(r.dft, kr * KN * d * g * np.sin(2 * phi), rtol=1e-9, atol=1e-12)
    assert_allclose(r.strain, np.diag([e + g, e - g]), rtol=1e-9, atol=1e-12 * abs(e))


@pytest.mark.parametrize("sig", [(200.0, 200.0), (3e4, 1e4)])
def test_square_lattice_exact(sig):
    # fn_x = sxx d_y and fn_y = syy d_x with d = 2r - fn/kn: a 2x2 linear system.
    sxx, syy = sig
    s = square_lattice(5, 4, radius=R, sigma=sig, E=E)
    horiz = np.abs(s.contacts.normal[:, 0]) > 0.5
    dx = 2 * R - s.contacts.overlap[horiz][0]
    dy = 2 * R - s.contacts.overlap[~horiz][0]
    for ds in ([1.0, 0.0], [0.0, 2.0], [1.0, 1.0]):
        r = incremental_response(s, ds)
        # dfx = dsxx dy - sxx dfy / kn ; dfy = dsyy dx - syy dfx / kn
        M = np.array([[1.0, sxx / KN], [syy / KN, 1.0]])
        dfx, dfy = np.linalg.solve(M, [ds[0] * dy, ds[1] * dx])
        assert_allclose(r.dfn[horiz], dfx, rtol=1e-10, atol=1e-14)
        assert_allclose(r.dfn[~horiz], dfy, rtol=1e-10, atol=1e-14)
        assert_allclose(r.dft, 0.0, rtol=0, atol=1e-14)
        # Uniaxial: to first order only the loaded axis changes.
        r0 = incremental_response(s, ds, geometric=False)
        assert_allclose(r0.dfn[horiz], ds[0] * dy, rtol=1e-10, atol=1e-14)
        assert_allclose(r0.dfn[~horiz], ds[1] * dx, rtol=1e-10, atol=1e-14)


def test_square_lattice_shear_uses_tangential_springs():
    # A square lattice resists shear only through kt; dsxy makes ft, not fn, change.
    s = square_lattice(4, 4, radius=R, sigma=(100.0, 100.0), E=E, kt_ratio=0.8, mu=10.0)
    r = incremental_response(s, [0.0, 0.0, 1.0], geometric=False)
    horiz = np.abs(s.contacts.normal[:, 0]) > 0.5
    dx = 2 * R - s.contacts.overlap[horiz][0]
    # Per disc (area dx dy): sxy = f_x l_y / A of the vertical contact = -ft_v / dx
    # (t = (-1, 0) there), and by torque balance ft_h = -ft_v: |dft| = dx on all.
    assert_allclose(r.dfn, 0.0, rtol=0, atol=1e-12)
    assert_allclose(np.abs(r.dft), dx, rtol=1e-8, atol=0)
    assert_allclose(r.stress_increment(), [[0, 1.0], [1.0, 0]], rtol=0, atol=1e-9)


# --------------------------------------------------------------------------------------
# the matrix itself
# --------------------------------------------------------------------------------------
def _physical(sm):
    n = sm.n_particles
    sc = np.ones(3 * n + 3)
    sc[2 : 3 * n : 3] = 1.0 / sm.rot_scale
    sc[3 * n :] = 1.0 / sm.cell_scale
    return sm.K.toarray() / sc[:, None] / sc[None, :]


def _residual(s, law, v, sliding, active):
    """Generalised out-of-balance force Q(v) of the nonlinear contact model (numpy)."""
    n = s.n_particles
    c = s.contacts
    u = v[: 3 * n].reshape(n, 3)
    Em = np.array([[v[3 * n], v[3 * n + 2]], [0.0, v[3 * n + 1]]])
    a = np.flatnonzero(active)
    i, j = c.i[a], c.j[a]
    l0 = c.branch[a]
    t0 = c.tangent[a]
    br = l0 @ (np.eye(2) + Em).T + u[j, :2] - u[i, :2]
    dist = np.linalg.norm(br, axis=1)
    nn = br / dist[:, None]
    tt = np.stack([-nn[:, 1], nn[:, 0]], 1)
    ri, rj = s.radii[i], s.radii[j]
    kn = law.kn(ri, rj)
    ov = ri + rj - dist
    ov0 = c.overlap[a]
    fn = c.fn[a] + kn * (ov - ov0)  # the snapshot's force plus the spring increment
    ai0, aj0 = ri - 0.5 * ov0, rj - 0.5 * ov0
    slip = np.einsum("ma,ma->m", t0, br - l0) - ai0 * u[i, 2] - aj0 * u[j, 2]
    sign = np.where(c.ft[a] >= 0, 1.0, -1.0)
    ft = np.where(sliding[a], sign * law.mu * fn, c.ft[a] - law.kt_ratio * kn * slip)
    f = fn[:, None] * nn + ft[:, None] * tt
    ai, aj = ri - 0.5 * ov, rj - 0.5 * ov
    Q = np.zeros(3 * n + 3)
    for k in range(2):
        np.add.at(Q, 3 * j + k, f[:, k])
        np.add.at(Q, 3 * i + k, -f[:, k])
    np.add.at(Q, 3 * i + 2, -ai * ft)
    np.add.at(Q, 3 * j + 2, -aj * ft)
    area = s.box.area * np.linalg.det(np.eye(2) + Em)
    sig0 = love_weber_stress(s.box, c)
    q = np.einsum("ma,mb->ab", f, br) - area * sig0
    Q[3 * n :] = [q[0, 0], q[1, 1], q[0, 1]]
    return Q


@pytest.mark.parametrize("with_sliding", [False, True])
def test_matrix_is_the_exact_jacobian(with_sliding):
    # A disordered packing (not in equilibrium: every term of the linearisation counts),
    # some contacts put on the Coulomb cone.
    s = make_packing(40, seed=7, pressure=2e4, dispersity=0.2, jitter=0.08)
    c = s.contacts
    law = ContactLaw(E=float(s.metadata["params"]["stiffness"]) / R, kt_ratio=0.8, mu=0.5)
    ft = np.array(c.ft)
    slide = np.zeros(len(c), bool)
    if with_sliding:
        slide[::4] = True
        ft[slide] = 0.5 * c.fn[slide] * np.where(np.arange(len(c))[slide] % 8 == 0, 1, -1)
    s = s.with_(contacts=ContactSet(**{**c.arrays(), "ft": ft, "sliding": slide}))
    sm = assemble_stiffness(s, law=law)
    assert_allclose(sm.sliding, slide & sm.active_contact, rtol=0, atol=0)
    K = _physical(sm)
    n = s.n_particles
    scale = np.ones(3 * n + 3)
    scale[: 3 * n].reshape(n, 3)[:, :2] = 1e-10  # m
    scale[2 : 3 * n : 3] = 1e-7  # rad
    scale[3 * n :] = 1e-8  # strain
    Jfd = np.empty_like(K)
    for k in range(3 * n + 3):
        dv = np.zeros(3 * n + 3)
        dv[k] = scale[k]
        Jfd[:, k] = (
            _residual(s, law, dv, slide, sm.active_contact)
            - _residual(s, law, -dv, slide, sm.active_contact)
        ) / (2 * scale[k])
    # K = -dQ/dq (rows of rattlers are empty in both).
    assert_allclose(K, -Jfd, rtol=0, atol=1e-6 * np.abs(K).max())
    assert np.abs(K + Jfd).max() < 1e-6 * np.abs(K).max()


def test_material_part_symmetric_psd_and_rigid_modes():
    s = make_packing(60, seed=3, pressure=1e3)
    sm = assemble_stiffness(s, E=1e9, geometric=False)
    K = sm.K.toarray()
    assert sm.is_symmetric(1e-12)
    w = np.linalg.eigvalsh(0.5 * (K + K.T))
    assert w.min() > -1e-9 * w.max()
    # Global translations of the discs cost nothing (with or without pre-stress).
    n = s.n_particles
    for geometric in (False, True):
        Kg = assemble_stiffness(s, E=1e9, geometric=geometric).K
        for a in range(2):
            v = np.zeros(3 * n + 3)
            v[a : 3 * n : 3] = 1.0
            assert np.abs(Kg @ v).max() < 1e-9 * abs(Kg).max()
    # A uniform spin of all discs does cost energy (tangential springs).
    v = np.zeros(3 * n + 3)
    v[2 : 3 * n : 3] = 1.0
    assert v @ (K @ v) > 0.1 * w.max()


def test_full_matrix_symmetric_psd_on_hydrostatic_lattice():
    # ft = 0 and hydrostatic equilibrium: the geometric part is symmetric too.
    s = hexagonal_lattice(5, 6, radius=R, pressure=3e3, E=E)
    sm = assemble_stiffness(s)
    assert sm.is_symmetric(1e-10)
    K = sm.K.toarray()
    w = np.linalg.eigvalsh(0.5 * (K + K.T))
    assert w.min() > -1e-10 * w.max()
    # exactly two zero modes (translations): next eigenvalue well above round-off
    assert np.sum(np.abs(w) < 1e-9 * w.max()) == 2


# --------------------------------------------------------------------------------------
# solution properties
# --------------------------------------------------------------------------------------
def _dem_states(n, seed, p=200.0, increment=None, tol=1e-9, mu_after=None, premise=None):
    """A DEM packing in tight static equilibrium at p, and optionally a later state.

    ``increment`` = (dsxx, dsyy) relative to p applied as one stress step and relaxed
    again to the same tolerance. ``mu_after`` raises the friction of the static
    reference state (then no contact sits at the Coulomb limit). ``premise``, a
    predicate of the reference state: when it is false the increment is not run
    (``(ref, None)`` is returned).
    """
    pytest.importorskip("numba")
    from sims.base import Equilibrium, StressTarget
    from sims.dem.engine import DEMEngine, DEMParams, make_gas

    rng = np.random.default_rng(seed)
    radii = rng.uniform(0.75e-3, 1.2e-3, n)
    pos, box = make_gas(radii, 0.5, rng=seed + 1)
    # FIRE: the Cundall local damping leaves force-free discs drifting (it damps in
    # proportion to the force), which the force-ratio criterion does not see.
    eng = DEMEngine(pos, radii, box, DEMParams(relax_method="fire"))
    eng.set_target(StressTarget.hydrostatic(p))
    eng.relax(Equilibrium(unbalanced_ratio=1e-4, stress_tolerance=1e-3, max_steps=3_000_000))
    tight = Equilibrium(unbalanced_ratio=tol, stress_tolerance=tol, max_steps=3_000_000)
    eng.relax(tight)
    if mu_after is not None:
        # Raised on the static state: every contact is then strictly inside the cone.
        eng.set_params(mu=mu_after)
    ref = eng.snapshot()
    if increment is None or (premise is not None and not premise(ref)):
        return ref, None
    eng.set_target(StressTarget(p * (1 + increment[0]), p * (1 + increment[1]), 0.0))
    eng.relax(tight)
    return ref, eng.snapshot()


@pytest.fixture(scope="module")
def disordered():
    return _dem_states(100, seed=1)[0]


def test_dem_fixture_is_static(disordered):
    s = disordered
    f = s.contacts.net_force(s.n_particles)
    assert np.abs(f).mean() < 1e-8 * s.contacts.fn.mean()


def test_love_weber_of_increment_equals_dsigma(disordered):
    s = disordered
    ds = (3.0, -1.0, 0.5)
    r = incremental_response(s, ds)
    assert r.residual < 1e-10
    want = np.array([[ds[0], ds[2]], [ds[2], ds[1]]])
    assert_allclose(r.stress_increment(), want, rtol=0, atol=1e-9 * np.abs(want).max())
    # The predicted snapshot's stress and target move by dsigma.
    assert_allclose(r.predicted.stress - s.stress, want, rtol=0, atol=1e-9)
    # Net forces of the predicted state balance to first order: the imbalance is of
    # second order in dsigma (10x smaller increment -> ~100x smaller imbalance).
    imb = []
    for f in (1.0, 0.1):
        rf = incremental_response(s, tuple(f * x for x in ds))
        imb.append(np.abs(rf.predicted.contacts.net_force(s.n_particles)[~rf.rattler]).max())
    assert 40 < imb[0] / imb[1] < 250
    assert imb[0] < 1e-3 * np.abs(r.dfn).max()


def test_response_is_linear_and_strain_control(disordered):
    s = disordered
    # superposition holds for the linear (sticking, bilateral) response: the sliding set
    # fixed to none and no slip iterations. With the consistency iterations 9 and 3
    # contacts of this packing slide and the response is not linear; the premise is
    # checked, so the assertion cannot silently not run
    stick = dict(unilateral=False, sliding=np.zeros(len(s.contacts), bool), max_slip_iterations=0)
    r1 = incremental_response(s, (1.0, 0.0, 0.0), **stick)
    r2 = incremental_response(s, (0.0, 1.0, 0.0), **stick)
    r12 = incremental_response(s, (2.0, -3.0, 0.0), **stick)
    assert r1.n_sliding == r2.n_sliding == r12.n_sliding == 0
    assert_allclose(r12.dfn, 2 * r1.dfn - 3 * r2.dfn, rtol=0, atol=1e-9 * np.abs(r12.dfn).max())
    # Strain-controlled xy: E_xy stays 0, sigma_xy changes freely.
    rs = incremental_response(s, (1.0, 1.0, None))
    assert rs.strain[0, 1] == 0.0
    assert np.isnan(rs.dsigma[0, 1])
    si = rs.stress_increment()
    assert_allclose([si[0, 0], si[1, 1]], [1.0, 1.0], rtol=0, atol=1e-9)


def _sheared_hex(mu=0.3):
    """Hexagonal lattice with tangential forces (tau, -tau, 0) on its three directions.

    Torques balance (the three ft's of a disc sum to zero, each direction appearing
    twice), forces balance by inversion symmetry; tau = mu fn puts the first two
    directions on the Coulomb cone.
    """
    s = hexagonal_lattice(6, 6, radius=R, pressure=1e3, E=E, kt_ratio=1.0, mu=mu)
    c = s.contacts
    ang = np.degrees(np.arctan2(c.normal[:, 1], c.normal[:, 0])) % 180.0
    cls = np.rint(ang / 60.0).astype(int) % 3
    tau = mu * c.fn[0]
    ft = np.choose(cls, [tau, -tau, 0.0])
    s = s.with_(contacts=ContactSet(**{**c.arrays(), "ft": ft}), stress=None)
    return s, cls


def test_sheared_lattice_is_static():
    s, _ = _sheared_hex()
    c = s.contacts
    assert np.abs(c.net_force(s.n_particles)).max() < 1e-12 * c.fn.max()
    ov = c.overlap
    a = R - 0.5 * ov
    torque = np.zeros(s.n_particles)
    np.add.at(torque, c.i, -a * c.ft)
    np.add.at(torque, c.j, -a * c.ft)
    assert np.abs(torque).max() < 1e-12 * c.fn.max() * R


def test_sliding_contacts_consistent():
    s, cls = _sheared_hex(mu=0.3)
    c = s.contacts
    on_cone = cls < 2
    # Unloading (dp < 0): fn drops and the contacts slide on the cone, dft = s mu dfn.
    r = incremental_response(s, (-5.0, -5.0, 0.0))
    assert r.n_at_limit == on_cone.sum()
    assert np.array_equal(r.sliding, on_cone)
    assert r.n_stuck == 0
    sgn = np.sign(c.ft[on_cone])
    assert_allclose(r.dft[on_cone], 0.3 * sgn * r.dfn[on_cone], rtol=1e-12, atol=0)
    assert np.all(r.dfn[on_cone] < 0)
    # The contacts off the cone stay strictly inside it after the increment.
    off = ~on_cone
    assert np.all(np.abs(c.ft[off] + r.dft[off]) < 0.3 * (c.fn[off] + r.dfn[off]))
    # Loading (dp > 0) moves the cone away: every contact sticks, and the answer is
    # the purely elastic one.
    r2 = incremental_response(s, (5.0, 5.0, 0.0))
    assert r2.n_sliding == 0 and r2.n_stuck == on_cone.sum()
    el = incremental_response(
        s, (5.0, 5.0, 0.0), sliding=np.zeros(len(c), bool), max_slip_iterations=1
    )
    assert_allclose(r2.dfn, el.dfn, rtol=1e-12, atol=0)
    assert_allclose(r2.dft, el.dft, rtol=1e-10, atol=1e-15)
    # Both stay on the right side of the cone.
    new_ft, new_fn = c.ft + r2.dft, c.fn + r2.dfn
    assert np.all(np.abs(new_ft) <= 0.3 * new_fn * (1 + 1e-12))
    # Sliding couples the isotropic unloading to shear: the cell shears by far more than
    # in the elastic answer, while the volume change (normal springs) is the same.
    el_u = incremental_response(
        s, (-5.0, -5.0, 0.0), sliding=np.zeros(len(c), bool), max_slip_iterations=1
    )  # elastic: no consistency pass
    assert abs(r.strain[0, 1]) > 100 * abs(el_u.strain[0, 1])
    assert_allclose(np.trace(r.strain), np.trace(el_u.strain), rtol=1e-6, atol=0)


def _state_with_tension(seeds=range(1, 17), unloadings=(-8.0, -6.0, -4.0, -2.0)):
    """The first DEM state (and unloading along x) whose linear response puts contacts
    in tension and whose unilateral response converges without collapsing.

    The packings are chaotic functions of the seed, so the premise is searched for and
    asserted, not assumed. The friction of the static state is raised (``mu_after``)
    so that no contact starts at the Coulomb limit: this test is about opening, and
    the sliding consistency iteration (tested above) then interferes less. Measured
    on the realizations of the CPU-independent state path: the linear response puts
    contacts in tension and the unilateral one converges for seeds 1, 11 and 14 of
    1-16 (at mu_after = 0.55, 1-4 % unloading); without mu_after for 3 of seeds 1-24
    (14, 20, 22), the others not converging (often cycling between opening and
    closing a weak contact of a two-contact disc) or collapsing.
    """
    for seed in seeds:
        s = _dem_states(100, seed=seed, mu_after=0.55)[0]
        for dsxx in unloadings:
            ds = (dsxx, 0.0, 0.0)
            r_lin = incremental_response(s, ds, unilateral=False)
            if not (r_lin.converged and (s.contacts.fn + r_lin.dfn < 0).any()):
                continue
            try:
                r = incremental_response(s, ds, unilateral=True)
            except DegenerateDataError:
                continue
            if r.converged:
                return s, ds, r, r_lin
    pytest.fail(
        f"no DEM state among seeds {list(seeds)} (mu_after 0.55) has contacts in tension "
        f"under an unloading {unloadings} with a converged unilateral response"
    )


def test_unilateral_opening():
    # a state in which a one-to-few-percent unloading along x puts weak contacts in
    # tension (asserted below); many DEM states have none, or contacts at 1e-12 of the
    # mean force
    s, ds, r, r_lin = _state_with_tension()
    c = s.contacts
    tension = c.fn + r_lin.dfn < 0
    assert tension.any() and not r_lin.opened.any()  # clipped only in .predicted
    assert r.n_opening > 0
    assert_allclose(r.dfn[r.opened], -c.fn[r.opened], rtol=0, atol=0)
    assert np.all(c.fn[~r.opened] + r.dfn[~r.opened] >= 0)
    assert len(r.predicted.contacts) == len(c) - r.n_opening
    # The released force goes to the rest of the network: stress still matches.
    assert_allclose(r.stress_increment()[0, 0], ds[0], rtol=1e-9, atol=0)


def test_unilateral_collapse_is_reported(disordered):
    s = disordered
    # A large unloading has no consistent answer within 2 iterations: reported.
    bad = incremental_response(s, (-14.0, 0.0, 0.0), max_slip_iterations=2)
    assert not bad.converged and "NOT converged" in bad.summary()
    # Followed to the end, the opening cascade of a large enough unloading makes the
    # network collapse: an error, not a result. Where the cascade starts depends on the
    # realization (p = 200 N/m here), so the unloading is raised until it does; it must
    # by the time sigma_xx is down to a fifth of p.
    for dsxx in (-14.0, -20.0, -30.0, -50.0, -80.0, -120.0, -160.0):
        try:
            incremental_response(s, (dsxx, 0.0, 0.0))
        except DegenerateDataError as err:
            assert "collapses" in str(err)
            break
    else:
        pytest.fail("an unloading of 80% along x did not collapse the packing")


def test_summary_and_to_dict(disordered):
    import json

    r = incremental_response(disordered, (1.0, 1.0))
    d = r.to_dict()
    json.dumps(d)
    assert d["n_contacts"] == len(disordered.contacts)
    assert "sliding" in r.summary()


def test_contact_law_from_metadata():
    s = hexagonal_lattice(4, 4, radius=R, pressure=100.0, E=2e9, kt_ratio=0.5, mu=0.3)
    law = contact_law(s, E=1.0)
    assert (law.E, law.kt_ratio, law.mu, law.lever) == (2e9, 0.5, 0.3, "contact")
    with pytest.raises(InputError, match="E"):
        contact_law(make_packing(10, seed=1).with_(metadata={}))


@pytest.mark.parametrize("bad", [(1.0,), (np.inf, 1.0), (None, None, None), "abc"])
def test_bad_dsigma(bad):
    s = hexagonal_lattice(4, 4, radius=R, pressure=100.0, E=E)
    with pytest.raises(InputError):
        incremental_response(s, bad)


def test_walls_rejected():
    s = hexagonal_lattice(4, 4, radius=R, pressure=100.0, E=E)
    from forcenet.core.box import Box

    with pytest.raises(InputError, match="periodic"):
        incremental_response(
            s.with_(box=Box(s.box.Lx, s.box.Ly, periodic=(True, False))), (1.0, 1.0)
        )


def test_cg_matches_lu():
    s = make_packing(80, seed=2, pressure=1e3)
    a = incremental_response(s, (1.0, 2.0), E=1e9, geometric=False, method="lu", unilateral=False)
    b = incremental_response(s, (1.0, 2.0), E=1e9, geometric=False, method="cg", unilateral=False)
    assert_allclose(b.dfn, a.dfn, rtol=0, atol=1e-7 * np.abs(a.dfn).max())
    with pytest.raises(InputError, match="symmetric"):
        incremental_response(s, (1.0, 2.0), E=1e9, method="cg")


# --------------------------------------------------------------------------------------
# against a finite-difference DEM increment
# --------------------------------------------------------------------------------------
# The DEM reaches a new equilibrium along a dynamic path (servoed cell, damped
# relaxation). A contact on the Coulomb cone, or one whose normal force is ~0 (its cone
# has no room), can slide transiently on the way and then stick, which no quasi-static
# (linear) answer reproduces. The comparison is therefore made on states where neither
# happens: friction raised by 10% on the static reference, and a seed whose reference
# has no weak load-bearing contact (checked). Whether a seed gives such a clean
# reference is a property of its realization, so the slow tests search a bounded set
# of seeds for it. Measured on the realizations of the regenerated data (N = 100,
# seeds 1-12): seeds 5 and 7-11 are clean, their 12 increments agree to < 1e-4 but
# one (seed 11 deviatoric, 1.6e-4); of the others (contacts at the limit after the
# friction rise, or fn < 1e-6 of the mean) seed 6 deviatoric is off by 0.17 and the
# response of seed 3 deviatoric opens 38 contacts and collapses. With contacts on the
# cone: 1e-5 to 5e-2 (README).
def _clean_reference(ref, response):
    c = ref.contacts
    load_bearing = ~(response.rattler[c.i] | response.rattler[c.j]) & (c.fn > 0)
    weak = load_bearing & (c.fn < 1e-6 * c.fn.mean())
    return response.n_at_limit == 0 and not weak.any()


def _clean_state(ref):
    """:func:`_clean_reference` from the reference alone (its matrix, no response)."""
    sm = assemble_stiffness(ref)
    c = ref.contacts
    load_bearing = ~(sm.rattler[c.i] | sm.rattler[c.j]) & (c.fn > 0)
    weak = load_bearing & (c.fn < 1e-6 * c.fn.mean())
    return not sm.sliding.any() and not weak.any()


@pytest.fixture(scope="module")
def dem_hydrostatic():
    # a seed whose reference state has no contact at the Coulomb limit and none with
    # fn < 1e-6 of the mean (_clean_reference); asserted below
    return _dem_states(100, seed=5, increment=(1e-3, 1e-3), mu_after=0.55)


def test_dem_hydrostatic_increment_agrees(dem_hydrostatic):
    ref, later = dem_hydrostatic
    for which in ("normal", "total"):
        cmp = compare_with_increment(ref, later, which=which)
        assert _clean_reference(ref, cmp.response), "seed no longer gives a clean state"
        assert cmp.n_elastic > 100
        assert cmp.rel_error_max < 1e-3, cmp.summary()
        assert abs(cmp.slope - 1) < 1e-3 and cmp.r2 > 0.99999
        assert cmp.elastic_share > 0.999
    # Without the pre-stress terms the agreement is markedly worse.
    plain = compare_with_increment(ref, later, which="normal", geometric=False)
    assert plain.rel_error_max > 10 * cmp.rel_error_max


def test_dem_deviatoric_increment_agrees():
    ref, later = _dem_states(100, seed=5, increment=(-1e-3, 1e-3), mu_after=0.55)
    cmp = compare_with_increment(ref, later, which="normal")
    assert _clean_reference(ref, cmp.response)
    assert cmp.rel_error_max < 1e-3, cmp.summary()
    d = cmp.to_dict()
    assert d["n"] == cmp.n and "slope" in cmp.summary()


@pytest.mark.slow
def test_dem_agreement_over_seeds(seeds=range(1, 17), wanted=6):
    # the first `wanted` seeds with a clean reference (the premise, searched for);
    # every increment of them must agree
    errors, used = [], []
    for seed in seeds:
        for inc in ((1e-3, 1e-3), (-1e-3, 1e-3)):
            ref, later = _dem_states(
                100, seed=seed, increment=inc, mu_after=0.55, premise=_clean_state
            )
            if later is None:
                break
            cmp = compare_with_increment(ref, later, which="normal")
            assert _clean_reference(ref, cmp.response), seed
            errors.append(cmp.rel_error_max)
            assert cmp.rel_error_max < 1e-3, (seed, inc, cmp.summary())
        else:
            used.append(seed)
        if len(used) == wanted:
            break
    else:
        pytest.fail(
            f"only seeds {used} of {list(seeds)} give a clean reference state "
            f"(no contact at the Coulomb limit, none with fn < 1e-6 of the mean); "
            f"{wanted} needed"
        )
    assert len(errors) == 2 * wanted and max(errors) < 1e-3, errors


@pytest.mark.slow
def test_dem_larger_packing_agrees(seeds=range(11, 19)):
    # N = 400 at tol 1e-10: the first seed with a clean reference (the premise,
    # searched for; measured: 12 is, 11 and 13-16 have contacts at the limit or weak)
    for seed in seeds:
        ref, later = _dem_states(
            400,
            seed=seed,
            increment=(5e-4, 5e-4),
            tol=1e-10,
            mu_after=0.55,
            premise=_clean_state,
        )
        if later is not None:
            break
    else:
        pytest.fail(
            f"no seed of {list(seeds)} gives a clean N = 400 reference state (no contact "
            "at the Coulomb limit, none with fn < 1e-6 of the mean)"
        )
    cmp = compare_with_increment(ref, later, which="normal")
    assert (
        np.median(np.abs(cmp.df_sim - cmp.df_pred)[cmp.elastic]) < 1e-4 * np.abs(cmp.df_sim).max()
    )
    assert _clean_reference(ref, cmp.response), seed
    assert cmp.rel_error_max < 1e-3, (seed, cmp.summary())


def test_compare_rejects_foreign_response(dem_hydrostatic):
    ref, later = dem_hydrostatic
    r = incremental_response(later, (1.0, 1.0))
    with pytest.raises(InputError, match="another reference"):
        compare_with_increment(ref, later, response=r)


def test_contacts_reaching_the_cone_within_the_increment():
    # Directions 1 and 2 carry |ft| = 0.29 fn < mu fn = 0.3 fn: inside the cone. A large
    # enough unloading lowers fn until they meet it; from there they slide, and the
    # final force sits exactly on the cone.
    s, cls = _sheared_hex(mu=0.29)
    s = s.with_(metadata={**s.metadata, "params": {"E": E, "kt_ratio": 1.0, "mu": 0.3}})
    c = s.contacts
    small = incremental_response(s, (-1.0, -1.0, 0.0))
    assert small.n_at_limit == 0 and small.n_sliding == 0
    big = incremental_response(s, (-100.0, -100.0, 0.0))
    assert big.converged and big.n_new_sliding == np.sum(cls < 2)
    on = big.sliding
    assert_allclose(
        np.abs(c.ft[on] + big.dft[on]), 0.3 * (c.fn[on] + big.dfn[on]), rtol=1e-10, atol=0
    )
    # The purely elastic answer would have left the cone.
    el = incremental_response(s, (-100.0, -100.0, 0.0), max_slip_iterations=1)
    assert np.all(np.abs(c.ft[on] + el.dft[on]) > 0.3 * (c.fn[on] + el.dfn[on]))


def test_fig2_increment_of_shipped_trajectory_is_elastic():
    # The shipped quick-hydrostatic run, frames 2 -> 3: the paper's Fig. 2 increment
    # (p = 0.2 -> 0.21 kN/m, N = 1000). Its scatter about df = f dp/p is the elastic
    # response of the network (measured: share 0.9999, R^2 0.99999).
    import forcenet

    path = __import__("pathlib").Path(__file__).parents[1] / "data" / "quick-hydrostatic.gsd"
    if not path.exists():
        pytest.skip("data/quick-hydrostatic.gsd not present")
    t = forcenet.open(path)
    cmp = compare_with_increment(t[2], t[3], which="total")
    assert cmp.n > 1500
    assert cmp.r2 > 0.999 and abs(cmp.slope - 1) < 0.01
    assert cmp.elastic_share > 0.99
    assert cmp.rel_error_rms < 5e-3
