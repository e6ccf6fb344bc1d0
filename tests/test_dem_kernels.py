"""The numba DEM kernels against analytic contacts and the pure-numpy reference."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

pytest.importorskip("numba")

from forcenet.core.box import Box  # noqa: E402
from sims.base import Equilibrium, StressTarget  # noqa: E402
from sims.dem import kernels as K  # noqa: E402
from sims.dem.engine import DEMEngine, DEMParams, make_gas  # noqa: E402
from sims.dem.reference import ReferenceDEM  # noqa: E402
from sims.grading import radii_uniform_by_mass  # noqa: E402

E = 1e9


def _pair_call(pos, vel, omega, radii, spring, dt, mu=0.5, ktr=1.0, L=None):
    prm = np.zeros(K.N_PRM)
    prm[K.P_E], prm[K.P_KTR], prm[K.P_MU] = E, ktr, mu
    h = np.array([[1.0, 0.0], [0.0, 1.0]])
    L = np.zeros((2, 2)) if L is None else L
    pi, pj = np.array([0]), np.array([1])
    img = np.zeros((1, 2), np.int64)
    out = [np.zeros(1) for _ in range(6)]
    sp_out = np.zeros(1)
    part = np.zeros((K.NCHUNK, 8))
    K.pair_forces(
        K.PairForces(
            np.array(pos, float),
            np.array(vel, float),
            np.array(omega, float),
            np.array(radii, float),
            np.ones(1),
            h,
            L,
            pi,
            pj,
            img,
            np.array([spring], float),
            sp_out,
            prm,
            *out,
            part,
            dt,
        )
    )
    return out, sp_out[0], part


def test_two_disc_normal_force():
    r1, r2, ov = 1e-3, 0.8e-3, 2e-7
    out, _, part = _pair_call(
        [[0, 0], [r1 + r2 - ov, 0]], np.zeros((2, 2)), [0, 0], [r1, r2], 0.0, 1e-7
    )
    kn = E * 2 * r1 * r2 / (r1 + r2)
    assert_allclose(out[0][0], kn * ov, rtol=1e-8, atol=0)
    assert_allclose(out[2][0], kn * ov, rtol=1e-8, atol=0)  # along +x, on j
    assert out[1][0] == 0.0
    assert part[:, 7].sum() == 1.0


def test_tangential_spring_and_coulomb_threshold():
    r, ov, dt = 1e-3, 1e-7, 1e-7
    kn = E * r
    pos = [[0, 0], [2 * r - ov, 0]]
    mu = 0.5
    # j moves along +t = +y: the spring stretches, the force on j opposes the motion
    for u, expect_slide in [(1e-3, False), (1.0, True)]:
        vel = np.array([[0.0, 0.0], [0.0, u]])
        out, s, _ = _pair_call(pos, vel, [0, 0], [r, r], 0.0, dt, mu=mu)
        if not expect_slide:
            assert_allclose(s, u * dt, rtol=1e-12, atol=0)
            assert_allclose(out[1][0], -kn * u * dt, rtol=1e-12, atol=0)
        else:
            assert_allclose(out[1][0], -mu * kn * ov, rtol=1e-8, atol=0)
            assert_allclose(s, mu * ov, rtol=1e-8, atol=0)
        assert abs(out[1][0]) <= mu * out[0][0] * (1 + 1e-12)
    # rotation of i (counter-clockwise) moves its contact point along +t
    out, s, _ = _pair_call(pos, np.zeros((2, 2)), [1.0, 0.0], [r, r], 0.0, dt)
    assert_allclose(s, -1.0 * (r - ov / 2) * dt, rtol=1e-12, atol=0)
    # torques: both discs receive -a * ft
    assert_allclose(out[4][0], -(r - ov / 2) * out[1][0], rtol=1e-12, atol=0)


def test_two_disc_collision_energy():
    """Elastic collision without damping: peak overlap v0 sqrt(m_eff/kn), restitution 1."""
    r = 1e-3
    p = DEMParams(damping=0.0, relax_method="cundall", dt_safety=0.05)
    eng = DEMEngine([[-1.0005e-3, 0.0], [1.0005e-3, 0.0]], [r, r], Box(0.02, 0.02), p)
    v0 = 0.05
    eng.vel[0, 0], eng.vel[1, 0] = v0 / 2, -v0 / 2
    eng.set_target(StressTarget(None, None, None))
    ovmax = 0.0
    for _ in range(600):
        eng.run(1)
        ovmax = max(ovmax, eng.stats[K.S_OVMAX] * r)
    m = eng.mass[0]
    kn = E * r
    assert_allclose(ovmax, v0 * np.sqrt(0.5 * m / kn), rtol=2e-3, atol=0)
    # leapfrog entry/exit error is O(dt): restitution 1 within 1e-3
    assert_allclose(eng.vel[1, 0] - eng.vel[0, 0], v0, rtol=1e-3, atol=0)
    assert_allclose(np.abs(eng.vel[:, 1]).max(), 0.0, rtol=0, atol=1e-12)


def _small_packing(n=40, seed=3, p=500.0):
    r = radii_uniform_by_mass(n, rng=seed)
    pos, box = make_gas(r, 0.45, rng=seed)
    eng = DEMEngine(pos, r, box, DEMParams())
    eng.set_target(StressTarget.hydrostatic(p))
    eng.relax(Equilibrium(unbalanced_ratio=1e-3, stress_tolerance=1e-2))
    return eng


@pytest.fixture(scope="module")
def packing():
    return _small_packing()


@pytest.mark.parametrize("damping", [0.0, 0.7])
def test_kernel_matches_numpy_reference(packing, damping):
    eng = DEMEngine.from_state_dict(packing.state_dict())
    eng.set_params(damping=damping)
    p = eng.params
    # a stress-controlled step change: the servo, contacts and springs all move
    eng.set_target(StressTarget(800.0, 600.0, 20.0))
    ref = ReferenceDEM(
        eng.pos,
        eng.radii,
        eng.mass,
        1 / eng.inv_i,
        eng.h,
        E=p.E,
        kt_ratio=p.kt_ratio,
        mu=p.mu,
        damping=p.damping,
        dt=eng.dt0,
        mode=(1, 1, 1),
        target=(800.0, 600.0, 20.0),
        beta=p.servo_gain,
        maxstrain=p.max_strain_step,
    )
    ref.v[:] = eng.vel
    ref.w[:] = eng.omega
    ref.L[:] = eng.L
    for i, j, s in zip(eng.pi, eng.pj, eng.spring):
        if s != 0.0:
            ref.spring[(int(i), int(j))] = float(s)
    # the reference numbers particles as the engine did at the start; the engine
    # may renumber them internally at a pair-list build: compare in the caller's order
    ref_label = eng.label.copy()
    nsteps = 300
    eng.run(nsteps)
    for _ in range(nsteps):
        ref.step()
    box = eng.box

    def caller(a):
        out = np.empty_like(a)
        out[ref_label] = a
        return out

    dx = box.min_image(eng._to_caller(eng.pos) - caller(ref.x))
    scale = eng.radii.min()
    assert np.abs(dx).max() / scale < 1e-9
    assert_allclose(eng.h, ref.h, rtol=1e-9, atol=0)
    # Cundall damping switches on sign(F v): a rounding-level difference in a force
    # near v = 0 flips a sign, so velocities agree less tightly with damping on
    vtol = 1e-9 if damping == 0 else 1e-5
    v, w = eng._to_caller(eng.vel), eng._to_caller(eng.omega)
    assert_allclose(v, caller(ref.v), rtol=0, atol=vtol * np.abs(ref.v).max())
    assert_allclose(w, caller(ref.w), rtol=0, atol=vtol * np.abs(ref.w).max())
    # the step was large enough to matter
    assert np.abs(ref.v).max() > 0


def test_newton_third_law_and_coulomb(packing):
    eng = packing
    s = eng.snapshot()
    c = s.contacts
    _, force, _ = eng._evaluate()
    force = eng._to_caller(force)  # the engine's internal particle order -> the caller's
    assert_allclose(c.net_force(s.n_particles), force, rtol=0, atol=1e-12 * np.abs(c.fn).max())
    assert_allclose(force.sum(axis=0), 0.0, rtol=0, atol=1e-12 * c.fn.sum())
    assert np.all(np.abs(c.ft) <= eng.params.mu * c.fn * (1 + 1e-12) + 1e-300)
    # branch = r_j + shift(image) - r_i with the wrapped positions
    b = s.positions[c.j] + s.box.shift(c.image) - s.positions[c.i]
    assert_allclose(b, c.branch, rtol=0, atol=1e-12)


def test_translation_invariance_under_periodic_shift(packing):
    a = DEMEngine.from_state_dict(packing.state_dict())
    b = DEMEngine.from_state_dict(packing.state_dict())
    shift = np.array([0.37, -0.61]) * a.box.Lx
    b.pos[:] = b.box.wrap(b.pos + shift)
    b._rebuild()
    for e in (a, b):
        e.set_target(StressTarget(600.0, 400.0, 0.0))
        e.run(300)
    # compare in the caller's particle order (each engine sorts its particles by
    # position internally, so the two runs number them differently)
    d = a.box.min_image(b._to_caller(b.pos) - a._to_caller(a.pos) - shift)
    # the affine field of the deforming cell carries the shift along (x -> (I + L dt) x):
    # the two runs may differ by a uniform translation only
    d -= d.mean(axis=0)
    assert np.abs(d).max() / a.radii.min() < 1e-9
    sa, sb = a.snapshot(), b.snapshot()
    assert_allclose(sa.stress, sb.stress, rtol=0, atol=1e-8 * sa.pressure)


def test_build_pairs_tilted_cell_matches_brute_force():
    rng = np.random.default_rng(0)
    n = 300
    h = np.array([[0.05, 0.012], [0.0, 0.04]])
    s = rng.uniform(-0.5, 0.5, (n, 2))
    pos = s @ h.T
    radii = rng.uniform(0.75e-3, 1.2e-3, n)
    skin = 1e-4
    cap = 20000
    oi, oj, oimg = np.empty(cap, np.int64), np.empty(cap, np.int64), np.empty((cap, 2), np.int64)
    per = np.array([1, 1], np.int64)
    K.wrap_positions(pos, h, per)
    m = K.build_pairs(pos, radii, h, per, skin, oi, oj, oimg)
    box = Box(h[0, 0], h[1, 1], h[0, 1] / h[1, 1])
    ii, jj = np.triu_indices(n, 1)
    d = box.min_image(pos[jj] - pos[ii])
    close = np.linalg.norm(d, axis=1) < radii[ii] + radii[jj] + skin
    want = set(zip(ii[close].tolist(), jj[close].tolist()))
    got = set(zip(oi[:m].tolist(), oj[:m].tolist()))
    assert got == want and len(want) > 50
    # images reproduce the minimum-image branch vectors
    br = pos[oj[:m]] + box.shift(oimg[:m]) - pos[oi[:m]]
    assert_allclose(br, box.min_image(pos[oj[:m]] - pos[oi[:m]]), rtol=0, atol=1e-15)


def test_stale_kernel_cache_is_dropped_when_any_source_changes(tmp_path):
    # numba validates a cached kernel against its own file only; the loader drops the
    # whole package's cache when any of its sources changed
    from sims.dem._kernel_loader import _drop_stale_cache

    pkg = tmp_path / "kernels"
    (pkg / "__pycache__").mkdir(parents=True)
    (pkg / "_a.py").write_text("x = 1\n")
    (pkg / "_b.py").write_text("y = 2\n")
    cached = [pkg / "__pycache__" / n for n in ("_a.run-1.py311.nbi", "_a.run-1.py311.1.nbc")]
    for f in cached:
        f.write_bytes(b"old machine code")
    assert _drop_stale_cache(pkg)  # no stamp yet: cache of unknown origin dropped
    assert not any(f.exists() for f in cached)
    for f in cached:
        f.write_bytes(b"new machine code")
    assert not _drop_stale_cache(pkg)  # sources unchanged: cache kept
    assert all(f.exists() for f in cached)
    (pkg / "_b.py").write_text("y = 3\n")  # a callee's module changed, not _a.py
    assert _drop_stale_cache(pkg)
    assert not any(f.exists() for f in cached)


@pytest.mark.parametrize("zeta", [0.0, 0.3])
def test_time_step_pair_kernel_is_bitwise_the_per_pair_kernel(packing, zeta):
    # the blocked, branch-free kernel of the time step (pair_step: gather, law, rows) must
    # give bitwise the forces, springs and stress sums of the plain per-pair loop of the
    # diagnostics (pair_forces + gather): same operations in the same order
    eng = DEMEngine.from_state_dict(packing.state_dict())
    if zeta:
        eng.set_params(viscous=zeta)
    eng.vel[:] = np.random.default_rng(1).normal(0.0, 1e-3, eng.vel.shape)
    eng.omega[:] = np.random.default_rng(2).normal(0.0, 1.0, eng.omega.shape)
    eng.L[:] = [[1e-3, 2e-4], [0.0, -5e-4]]
    spring_ref, force_ref, torque_ref = eng._evaluate()
    part_ref = eng._part8.copy()
    ps = np.zeros((eng.n, K.N_PS))
    K._run_steps._pack_state(eng.pos, eng.vel, eng.omega, eng.radii, eng.inv_m, eng.inv_i, ps)
    spring = eng.spring.copy()
    part = np.zeros_like(part_ref)
    for serial in (True, False):
        cb = np.full_like(eng._cb, np.nan)
        spring[:] = eng.spring
        step = K._pair_loop._pair_step_serial if serial else K.pair_step
        step(
            K.PairStep(
                ps, eng.mass, eng.h, eng.L, eng._pk, eng._pb, spring, eng.prm, cb, part,
                eng._wbuf, eng.fire[K.F_DT], True,
            )
        )  # fmt: skip
        force = np.empty_like(force_ref)
        torque = np.empty_like(torque_ref)
        K.gather_rows(eng._rptr, cb, np.zeros((eng.n, 3)), force, torque)
        assert np.array_equal(force, force_ref) and np.array_equal(torque, torque_ref)
        assert np.array_equal(spring, spring_ref)
        # stress and affine-stiffness sums, max overlap, contact count (chunk by chunk)
        assert np.array_equal(part, part_ref)
    assert np.count_nonzero(spring_ref) > 0 and np.abs(force_ref).max() > 0
