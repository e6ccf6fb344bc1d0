"""forcenet.stiffness with the Hertz-Mindlin contact law: analytic lattice, the exact
Jacobian (finite differences) and agreement with DEM increments."""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from forcenet.core.contacts import ContactSet
from forcenet.core.snapshot import love_weber_stress
from forcenet.errors import InputError
from forcenet.io.synthetic import make_packing
from forcenet.stiffness import (
    ContactLaw,
    assemble_stiffness,
    compare_with_increment,
    contact_law,
    hexagonal_lattice,
    incremental_response,
)

R = 1e-3
E, NU, MU = 7e10, 0.25, 0.5
ESTAR = E / (2 * (1 - NU**2))
GSTAR = E / (2 * (1 + NU)) / (2 * (2 - NU))
HM_PARAMS = {"E": E, "mu": MU, "contact_law": "hertz_mindlin", "poisson": NU}
S3 = math.sqrt(3.0)


def _hm_hexagonal(p, nx=6, ny=6):
    """Hexagonal lattice of equal Hertz discs at pressure p (exact spacing)."""
    # fn = p d / sqrt(3), d = 2 R - ov, fn = 4/3 E* sqrt(R/2) ov^(3/2): fixed point in ov
    ov = 1e-6 * R
    for _ in range(200):
        fn = p * (2 * R - ov) / S3
        ov = (3 * fn / (4 * ESTAR * math.sqrt(R / 2))) ** (2 / 3)
    # the linear lattice with kn = fn / ov has the same geometry and forces
    s = hexagonal_lattice(nx, ny, radius=R, pressure=p, E=fn / ov / R)
    assert_allclose(s.contacts.fn, fn, rtol=1e-12, atol=0)
    return s.with_(metadata={**s.metadata, "params": dict(HM_PARAMS)})


def test_law_from_metadata_and_formulas():
    s = _hm_hexagonal(500.0)
    law = contact_law(s)
    assert law.hertz and law.poisson == NU and law.E == E
    c = s.contacts
    a = np.sqrt(R / 2 * c.overlap)
    assert_allclose(law.normal_force(R, R, c.overlap), c.fn, rtol=1e-9, atol=0)
    assert_allclose(law.normal_stiffness(R, R, c.overlap), 2 * ESTAR * a, rtol=1e-14, atol=0)
    assert_allclose(law.tangential_stiffness(R, R, c.overlap), 8 * GSTAR * a, rtol=1e-14, atol=0)
    # tangent = d fn / d overlap (central difference)
    ov, h = c.overlap[0], 1e-4 * c.overlap[0]
    fd = (law.normal_force(R, R, ov + h) - law.normal_force(R, R, ov - h)) / (2 * h)
    assert_allclose(law.normal_stiffness(R, R, ov), fd, rtol=1e-7, atol=0)
    assert law.to_dict()["model"] == "hertz_mindlin"
    assert "model" not in ContactLaw(E=1e9).to_dict()  # linear output unchanged
    with pytest.raises(InputError, match="overlap"):
        law.kn(R, R)
    with pytest.raises(InputError, match="contact law"):
        ContactLaw(E=1e9, model="hertz")
    # other codes' linear laws reuse the name poisson: ignored without a Hertz law
    lin = contact_law(s.with_(metadata={"params": {"E": 1e9, "poisson": 0.9}}))
    assert not lin.hertz


@pytest.mark.parametrize("p", [200.0, 5e4])
def test_hexagonal_hydrostatic_exact(p):
    # p = sqrt(3) fn / d and d = 2 R - ov: dfn = dp d / (sqrt(3) (1 + p / (sqrt(3) kn)))
    # exactly, with kn the tangent stiffness 2 E* sqrt(R* ov) (3/2 fn / ov)
    s = _hm_hexagonal(p)
    c = s.contacts
    d = 2 * R - c.overlap[0]
    kn = 1.5 * c.fn[0] / c.overlap[0]
    dp = 1e-2 * p
    r = incremental_response(s, [dp, dp])
    want = dp * d / (S3 * (1 + p / (S3 * kn)))
    assert_allclose(r.dfn, want, rtol=1e-10, atol=0)
    assert_allclose(r.dft, 0.0, rtol=0, atol=1e-10 * want)  # round-off of the solve
    assert r.n_sliding == 0 and r.n_rattlers == 0
    # Hertz is stiffer than the secant: the linear law with kn = fn / ov would give
    # a larger strain for the same dp
    lin = incremental_response(
        s.with_(metadata={"params": {"E": c.fn[0] / c.overlap[0] / R}}), [dp, dp]
    )
    assert np.abs(r.strain).max() < np.abs(lin.strain).max()


def _hm_packing(seed=7):
    s = make_packing(40, seed=seed, pressure=2e4, dispersity=0.2, jitter=0.08)
    c = s.contacts
    law = ContactLaw(E=E, mu=MU, model="hertz_mindlin", poisson=NU)
    ri, rj = s.radii[c.i], s.radii[c.j]
    fn = law.normal_force(ri, rj, c.overlap)
    ft = 0.5 * MU * fn * np.random.default_rng(seed).uniform(-1, 1, len(c))
    s = s.with_(
        contacts=ContactSet(**{**c.arrays(), "fn": fn, "ft": ft}),
        metadata={"params": dict(HM_PARAMS)},
    )
    return s, law


def _residual(s, law, v, sliding, active):
    """Out-of-balance force Q(v) of the nonlinear Hertz-Mindlin model (numpy)."""
    n = s.n_particles
    c = s.contacts
    u = v[: 3 * n].reshape(n, 3)
    Em = np.array([[v[3 * n], v[3 * n + 2]], [0.0, v[3 * n + 1]]])
    a = np.flatnonzero(active)
    i, j = c.i[a], c.j[a]
    l0, t0 = c.branch[a], c.tangent[a]
    br = l0 @ (np.eye(2) + Em).T + u[j, :2] - u[i, :2]
    dist = np.linalg.norm(br, axis=1)
    nn = br / dist[:, None]
    tt = np.stack([-nn[:, 1], nn[:, 0]], 1)
    ri, rj = s.radii[i], s.radii[j]
    ov, ov0 = ri + rj - dist, c.overlap[a]
    fn = c.fn[a] + law.normal_force(ri, rj, ov) - law.normal_force(ri, rj, ov0)
    ai0, aj0 = ri - 0.5 * ov0, rj - 0.5 * ov0
    slip = np.einsum("ma,ma->m", t0, br - l0) - ai0 * u[i, 2] - aj0 * u[j, 2]
    sign = np.where(c.ft[a] >= 0, 1.0, -1.0)
    # Mindlin, incremental: dft = -kt(ov) d(slip), kt at the current overlap
    kt = law.tangential_stiffness(ri, rj, ov)
    ft = np.where(sliding[a], sign * law.mu * fn, c.ft[a] - kt * slip)
    f = fn[:, None] * nn + ft[:, None] * tt
    ai, aj = ri - 0.5 * ov, rj - 0.5 * ov
    Q = np.zeros(3 * n + 3)
    for k in range(2):
        np.add.at(Q, 3 * j + k, f[:, k])
        np.add.at(Q, 3 * i + k, -f[:, k])
    np.add.at(Q, 3 * i + 2, -ai * ft)
    np.add.at(Q, 3 * j + 2, -aj * ft)
    area = s.box.area * np.linalg.det(np.eye(2) + Em)
    q = np.einsum("ma,mb->ab", f, br) - area * love_weber_stress(s.box, c)
    Q[3 * n :] = [q[0, 0], q[1, 1], q[0, 1]]
    return Q


@pytest.mark.parametrize("with_sliding", [False, True])
def test_matrix_is_the_exact_jacobian(with_sliding):
    # as the linear law's test (tests/test_stiffness.py): same scales and tolerance
    s, law = _hm_packing()
    c = s.contacts
    slide = np.zeros(len(c), bool)
    ft = np.array(c.ft)
    if with_sliding:
        slide[::4] = True
        ft[slide] = MU * c.fn[slide] * np.where(np.arange(len(c))[slide] % 8 == 0, 1, -1)
    s = s.with_(contacts=ContactSet(**{**c.arrays(), "ft": ft, "sliding": slide}))
    sm = assemble_stiffness(s)
    assert sm.law.hertz
    n = s.n_particles
    sc = np.ones(3 * n + 3)
    sc[2 : 3 * n : 3] = 1.0 / sm.rot_scale
    sc[3 * n :] = 1.0 / sm.cell_scale
    K = sm.K.toarray() / sc[:, None] / sc[None, :]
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
    assert np.abs(K + Jfd).max() < 1e-6 * np.abs(K).max()
    # the linear law's matrix is not this one (the test can tell the laws apart)
    lin = ContactLaw(E=float(np.mean(1.5 * c.fn / c.overlap / R)), mu=MU)
    Klin = assemble_stiffness(s, law=lin).K.toarray() / sc[:, None] / sc[None, :]
    assert np.abs(Klin + Jfd).max() > 1e-2 * np.abs(K).max()


# --------------------------------------------------------------------------------------
# against DEM increments (as tests/test_stiffness.py does for the linear law)
# --------------------------------------------------------------------------------------
def _dem_states(n, seed, p=200.0, increment=None, tol=1e-9, mu_after=None):
    pytest.importorskip("numba")
    from sims.base import Equilibrium, StressTarget
    from sims.dem.engine import DEMEngine, DEMParams, make_gas

    rng = np.random.default_rng(seed)
    radii = rng.uniform(0.75e-3, 1.2e-3, n)
    pos, box = make_gas(radii, 0.5, rng=seed + 1)
    params = DEMParams(relax_method="fire", contact_law="hertz_mindlin", E=E, poisson=NU)
    eng = DEMEngine(pos, radii, box, params)
    eng.set_target(StressTarget.hydrostatic(p))
    eng.relax(Equilibrium(unbalanced_ratio=1e-4, stress_tolerance=1e-3, max_steps=3_000_000))
    tight = Equilibrium(unbalanced_ratio=tol, stress_tolerance=tol, max_steps=3_000_000)
    eng.relax(tight)
    if mu_after is not None:
        eng.set_params(mu=mu_after)
    ref = eng.snapshot()
    if increment is None:
        return ref, None
    eng.set_target(StressTarget(p * (1 + increment[0]), p * (1 + increment[1]), 0.0))
    eng.relax(tight)
    return ref, eng.snapshot()


def _clean_reference(ref, response):
    c = ref.contacts
    load_bearing = ~(response.rattler[c.i] | response.rattler[c.j]) & (c.fn > 0)
    weak = load_bearing & (c.fn < 1e-6 * c.fn.mean())
    return response.n_at_limit == 0 and not weak.any()


# The comparison's premise (as tests/test_stiffness.py states it for the linear law): a
# clean reference (no contact at the Coulomb limit, no weak load-bearing contact) and an
# increment that makes no contact, a change of the network that no linear response at
# the reference foresees (seed 1 hydrostatic on the CPU-independent engine: 4 contacts
# made, max rel. error 4.5e-3). The packings are chaotic functions of the seed and of
# the engine's round-off, so the premise is searched for over these seeds and asserted.
SEEDS = (5, 1, 2, 3, 4, 6, 7, 8)


def _premise(ref, cmp):
    return _clean_reference(ref, cmp.response) and cmp.n_new == 0


def _qualifying_states(increment, seeds=SEEDS):
    """(seed, ref, later) of the first seed whose DEM increment meets the premise."""
    tried = []
    for seed in seeds:
        ref, later = _dem_states(100, seed=seed, increment=increment, mu_after=0.55)
        cmp = compare_with_increment(ref, later, which="normal")
        if _premise(ref, cmp):
            return seed, ref, later
        clean = _clean_reference(ref, cmp.response)
        tried.append(f"seed {seed}: clean reference {clean}, {cmp.n_new} contacts made")
    pytest.fail(f"no seed meets the premise for the increment {increment}: " + "; ".join(tried))


@pytest.fixture(scope="module")
def dem_hydrostatic():
    return _qualifying_states((1e-3, 1e-3))[1:]


def test_dem_hydrostatic_increment_agrees(dem_hydrostatic):
    # the linear law's bounds (tests/test_stiffness.py::test_dem_hydrostatic_increment_agrees);
    # measured on the qualifying seeds among 1-12: max rel. error 5.7e-5 to 1.8e-4
    ref, later = dem_hydrostatic
    assert ref.metadata["params"]["contact_law"] == "hertz_mindlin"
    for which in ("normal", "total"):
        cmp = compare_with_increment(ref, later, which=which)
        assert cmp.response.law.hertz
        assert _premise(ref, cmp)
        assert cmp.n_elastic > 100
        assert cmp.rel_error_max < 1e-3, cmp.summary()
        assert abs(cmp.slope - 1) < 1e-3 and cmp.r2 > 0.99999
        assert cmp.elastic_share > 0.999
    # the linear law's matrix (secant kn = fn / overlap per contact would be the best
    # linear guess; one E for all contacts here) does not reproduce the Hertz increment
    lin = ref.with_(metadata={**ref.metadata, "params": {"E": E * 1e-2, "mu": 0.55}})
    bad = compare_with_increment(lin, later.with_(metadata=lin.metadata), which="normal")
    assert bad.rel_error_max > 10 * cmp.rel_error_max


# Along a deviatoric step the residual of the linear prediction is Hertz's second-order
# term, whose size depends on the packing: at steps of 1e-3, 4 of the 8 qualifying
# deviatoric cases among seeds 1-12 are above the linear law's 1e-3 (2.7e-4 to 3.5e-3),
# so a fixed bound at one step is a property of one packing. What holds for every
# qualifying case is that the residual is second order: halving the step halves the
# relative error (measured ratio 1.98-2.08 over the 14 qualifying cases of seeds 1-12,
# hydrostatic and deviatoric); a wrong law leaves a first-order error (ratio ~1).
def _second_order(seed, increment, ref, cmp):
    """Ratio of the relative errors at ``increment`` and at half of it."""
    ref2, half = _dem_states(
        100, seed=seed, increment=(increment[0] / 2, increment[1] / 2), mu_after=0.55
    )
    assert np.array_equal(ref2.positions, ref.positions)  # the same reference
    return cmp.rel_error_max / compare_with_increment(ref2, half, which="normal").rel_error_max


def test_dem_deviatoric_increment_agrees():
    inc = (-1e-3, 1e-3)
    seed, ref, later = _qualifying_states(inc)
    cmp = compare_with_increment(ref, later, which="normal")
    assert _premise(ref, cmp)
    assert cmp.rel_error_max < 1e-2, cmp.summary()  # measured 2.7e-4 to 3.5e-3
    ratio = _second_order(seed, inc, ref, cmp)
    assert 1.8 < ratio < 2.2, (seed, ratio, cmp.summary())


@pytest.mark.slow
def test_dem_agreement_over_seeds():
    # as tests/test_stiffness.py::test_dem_agreement_over_seeds for the linear law: the
    # bounds apply to the cases that meet the premise, and must have been applied to some.
    # Measured over seeds 1-12 (CPU-independent engine, steps of 1e-3): 14 of the 24 cases
    # meet it (5 of the 12 of seeds 1-6; fewer than 3 of 12 has a probability of ~0.4 % at
    # that rate); the others reach 2.2e-2 (seed 11 deviatoric, weak contacts).
    errors, qualifying = [], 0
    for seed in range(1, 7):
        for inc in ((1e-3, 1e-3), (-1e-3, 1e-3)):
            ref, later = _dem_states(100, seed=seed, increment=inc, mu_after=0.55)
            cmp = compare_with_increment(ref, later, which="normal")
            errors.append(cmp.rel_error_max)
            if not _premise(ref, cmp):
                continue
            qualifying += 1
            if inc[0] > 0:  # hydrostatic: the linear law's bound
                assert cmp.rel_error_max < 1e-3, (seed, inc, cmp.summary())
            ratio = _second_order(seed, inc, ref, cmp)
            assert 1.8 < ratio < 2.2, (seed, inc, ratio, cmp.summary())
    errors = np.array(errors)
    assert qualifying >= 3, f"only {qualifying} of 12 cases meet the premise"
    assert errors.max() < 0.1, errors
