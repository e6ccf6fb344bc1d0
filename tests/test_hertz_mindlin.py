"""The Hertz-Mindlin contact law of the DEM engine: analytic two-disc cases, invariants,
the numpy reference kernel, time-step control and checkpoints."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

pytest.importorskip("numba")

from forcenet.core.box import Box  # noqa: E402
from forcenet.errors import InputError  # noqa: E402
from sims.base import Equilibrium, StressTarget  # noqa: E402
from sims.dem import kernels as K  # noqa: E402
from sims.dem.engine import DEMEngine, DEMParams, make_gas  # noqa: E402
from sims.dem.reference import ReferenceDEM  # noqa: E402
from sims.grading import radii_uniform_by_mass  # noqa: E402

E, NU, MU = 1e9, 0.3, 0.5
# effective moduli of two identical spheres (Johnson, Contact Mechanics, 1985, ch. 4 and 7;
# LAMMPS mix_stiffnessE/G): 1/E* = 2 (1 - nu^2) / E, 1/G* = 2 (2 - nu) / G, G = E / (2 (1 + nu))
ESTAR = E / (2 * (1 - NU**2))
GSTAR = E / (2 * (1 + NU)) / (2 * (2 - NU))
HM = DEMParams(contact_law="hertz_mindlin", E=E, poisson=NU, mu=MU)


def _hertz_fn(r1, r2, ov):
    return 4.0 / 3.0 * ESTAR * np.sqrt(r1 * r2 / (r1 + r2)) * ov**1.5


def _pair_call(pos, vel, omega, radii, ft0, dt, mu=MU):
    prm = np.zeros(K.N_PRM)
    prm[K.P_MU] = mu
    prm[K.P_LAW] = K.LAW_HERTZ_MINDLIN
    prm[K.P_ESTAR], prm[K.P_GSTAR] = ESTAR, GSTAR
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
            np.eye(2),
            np.zeros((2, 2)),
            np.array([0]),
            np.array([1]),
            np.zeros((1, 2), np.int64),
            np.array([ft0], float),
            sp_out,
            prm,
            *out,
            part,
            dt,
        )
    )
    return out, sp_out[0], part


@pytest.mark.parametrize("ov", [1e-8, 3e-7, 1e-5])
def test_hertz_force_overlap_law(ov):
    r1, r2 = 1e-3, 0.8e-3
    out, ft, part = _pair_call(
        [[0, 0], [r1 + r2 - ov, 0]], np.zeros((2, 2)), [0, 0], [r1, r2], 0.0, 1e-7
    )
    assert_allclose(out[0][0], _hertz_fn(r1, r2, ov), rtol=1e-8, atol=0)
    assert_allclose(out[2][0], out[0][0], rtol=1e-14, atol=0)  # along +x, on j
    assert out[1][0] == 0.0 and ft == 0.0
    # the affine-stiffness partial carries the tangent stiffness 2 E* a (a = sqrt(R* ov))
    a = np.sqrt(r1 * r2 / (r1 + r2) * ov)
    assert_allclose(part[:, 3].sum(), 2 * ESTAR * a * (r1 + r2 - ov) ** 2, rtol=1e-10, atol=0)


def test_mindlin_tangential_stiffness_incremental_and_cone():
    r, ov, dt = 1e-3, 2e-6, 1e-7
    pos = [[0, 0], [2 * r - ov, 0]]
    kt = 8 * GSTAR * np.sqrt(r / 2 * ov)
    fn = _hertz_fn(r, r, ov)
    ft0 = 0.1 * MU * fn  # an existing tangential force inside the cone
    # j moves along +t = +y: the force on j changes by -kt u dt from its previous value
    u = 1e-3
    out, s, _ = _pair_call(pos, [[0, 0], [0, u]], [0, 0], [r, r], ft0, dt)
    assert_allclose(out[1][0], ft0 - kt * u * dt, rtol=1e-12, atol=0)
    assert s == out[1][0]  # the history is the force itself
    # Mindlin: kt / kn_tangent = 4 G* / E* = 2 (1 - nu) / (2 - nu) for identical spheres
    kn = 2 * ESTAR * np.sqrt(r / 2 * ov)
    assert_allclose(kt / kn, 2 * (1 - NU) / (2 - NU), rtol=1e-14, atol=0)
    # a large slip: on the Coulomb cone, both ways
    for sgn in (1.0, -1.0):
        out, s, _ = _pair_call(pos, [[0, 0], [0, sgn * 10.0]], [0, 0], [r, r], ft0, dt)
        assert_allclose(out[1][0], -sgn * MU * fn, rtol=1e-12, atol=0)
        assert s == out[1][0]
    # rotation of i (counter-clockwise) moves its contact point along +t; torques -a ft
    out, s, _ = _pair_call(pos, np.zeros((2, 2)), [1.0, 0.0], [r, r], 0.0, dt)
    assert_allclose(s, kt * (r - ov / 2) * dt, rtol=1e-12, atol=0)
    assert_allclose(out[4][0], -(r - ov / 2) * out[1][0], rtol=1e-12, atol=0)
    assert_allclose(out[5][0], out[4][0], rtol=1e-14, atol=0)


def test_mindlin_stiffness_grows_with_overlap():
    # the same tangential displacement costs more force at a larger overlap: kt ~ ov^(1/2)
    r, dt, u = 1e-3, 1e-7, 1e-3
    fts = []
    for ov in (1e-6, 4e-6):
        out, _, _ = _pair_call([[0, 0], [2 * r - ov, 0]], [[0, 0], [0, u]], [0, 0], [r, r], 0, dt)
        fts.append(out[1][0])
    assert_allclose(fts[1] / fts[0], 2.0, rtol=1e-12, atol=0)


def test_collision_conserves_energy_and_peak_overlap():
    """Head-on Hertz collision without damping: restitution 1 (energy to 1e-6, with the
    time step re-chosen twice during the collision) and the analytic peak overlap
    (15 m* v^2 / (16 E* sqrt(R*)))^(2/5) (Hertz impact, Johnson 1985, ch. 11)."""
    r = 1e-3
    p = HM.replace(damping=0.0, dt_safety=0.005)
    eng = DEMEngine([[-1.0005e-3, 0.0], [1.0005e-3, 0.0]], [r, r], Box(0.02, 0.02), p)
    v0 = 0.05
    eng.vel[0, 0], eng.vel[1, 0] = v0 / 2, -v0 / 2
    eng.set_target(StressTarget(None, None, None))
    ke0 = 0.5 * np.sum(eng.mass[:, None] * eng.vel**2)
    ovmax, steps = 0.0, 0
    while steps < 20_000:
        eng.run(1)
        steps += 1
        ovmax = max(ovmax, eng.stats[K.S_OVMAX] * r)
        if ovmax > 0 and eng.vel[1, 0] - eng.vel[0, 0] > 0 and eng.stats[K.S_NCONTACT] == 0:
            break
    eng.run(10)  # well apart: free flight
    assert eng.stats[K.S_NCONTACT] == 0 and steps < 20_000
    ke1 = 0.5 * np.sum(eng.mass[:, None] * eng.vel**2)
    assert abs(ke1 - ke0) < 1e-6 * ke0, (ke1 - ke0) / ke0
    m = eng.mass[0] / 2
    want = (15 * m * v0**2 / (16 * ESTAR * np.sqrt(r / 2))) ** 0.4
    assert_allclose(ovmax, want, rtol=2e-3, atol=0)
    # the time step was re-chosen as the overlap grew (it starts at the 1e-3 floor)
    assert eng.ov_dt >= ovmax / r and eng.dt0 < eng._hertz_dt(eng.mass, eng.radii, r, 1e-3)
    assert np.abs(eng.vel[:, 1]).max() == 0.0


def _small_packing(n=40, seed=3, p=500.0):
    r = radii_uniform_by_mass(n, rng=seed)
    pos, box = make_gas(r, 0.45, rng=seed)
    eng = DEMEngine(pos, r, box, HM)
    eng.set_target(StressTarget.hydrostatic(p))
    eng.relax(Equilibrium(unbalanced_ratio=1e-3, stress_tolerance=1e-2))
    return eng


@pytest.fixture(scope="module")
def packing():
    return _small_packing()


def test_packing_newton_third_law_and_coulomb(packing):
    eng = packing
    s = eng.snapshot()
    c = s.contacts
    assert len(c) > 40 and s.metadata["params"]["contact_law"] == "hertz_mindlin"
    _, force, _ = eng._evaluate()
    force = eng._to_caller(force)
    assert_allclose(c.net_force(s.n_particles), force, rtol=0, atol=1e-12 * np.abs(c.fn).max())
    assert_allclose(force.sum(axis=0), 0.0, rtol=0, atol=1e-12 * c.fn.sum())
    assert np.all(np.abs(c.ft) <= MU * c.fn * (1 + 1e-12) + 1e-300)
    assert np.any(np.abs(c.ft) > 0.1 * MU * c.fn)  # friction is at work
    # every normal force is Hertz's of its overlap (static state: no viscous part)
    ri, rj = s.radii[c.i], s.radii[c.j]
    assert_allclose(c.fn, _hertz_fn(ri, rj, c.overlap), rtol=1e-9, atol=0)
    # the history is the tangential force itself: at rest, the force is the history
    # (capped by the cone of the current overlap)
    still = DEMEngine.from_state_dict(eng.state_dict())
    still.vel[:], still.omega[:], still.L[:] = 0.0, 0.0, 0.0
    cs = still.snapshot().contacts
    assert_allclose(cs.ft, np.clip(cs.spring, -MU * cs.fn, MU * cs.fn), rtol=1e-15, atol=0)
    assert np.abs(cs.ft).max() > 0


@pytest.mark.parametrize("damping", [0.0, 0.7])
def test_kernel_matches_numpy_reference(packing, damping):
    # as tests/test_dem_kernels.py for the linear law, same tolerances
    eng = DEMEngine.from_state_dict(packing.state_dict())
    eng.set_params(damping=damping)
    p = eng.params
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
        contact_law="hertz_mindlin",
        poisson=p.poisson,
    )
    ref.v[:] = eng.vel
    ref.w[:] = eng.omega
    ref.L[:] = eng.L
    for i, j, s in zip(eng.pi, eng.pj, eng.spring):
        if s != 0.0:
            ref.spring[(int(i), int(j))] = float(s)
    ref_label = eng.label.copy()
    dt0 = eng.dt0
    nsteps = 300
    eng.run(nsteps)
    assert eng.dt0 == dt0  # no re-timing within the comparison (fixed dt in the reference)
    for _ in range(nsteps):
        ref.step()

    def caller(a):
        out = np.empty_like(a)
        out[ref_label] = a
        return out

    dx = eng.box.min_image(eng._to_caller(eng.pos) - caller(ref.x))
    assert np.abs(dx).max() / eng.radii.min() < 1e-9
    assert_allclose(eng.h, ref.h, rtol=1e-9, atol=0)
    vtol = 1e-9 if damping == 0 else 1e-5
    v, w = eng._to_caller(eng.vel), eng._to_caller(eng.omega)
    assert_allclose(v, caller(ref.v), rtol=0, atol=vtol * np.abs(ref.v).max())
    assert_allclose(w, caller(ref.w), rtol=0, atol=vtol * np.abs(ref.w).max())
    assert np.abs(ref.v).max() > 0


def test_time_step_follows_the_stiffest_contact(packing):
    eng = DEMEngine.from_state_dict(packing.state_dict())
    dt_before, ov_before = eng.dt0, eng.ov_dt
    assert eng.ov_dt >= eng.stats[K.S_OVMAX]
    # a fourfold pressure: overlaps grow by 4^(2/3), the step shrinks as kn^(-1/2)
    eng.set_target(StressTarget.hydrostatic(2000.0))
    eng.relax(Equilibrium(unbalanced_ratio=1e-3, stress_tolerance=1e-2))
    assert eng.ov_dt > ov_before and eng.dt0 < dt_before
    # the current step is safe for every contact: dt_safety sqrt(m / kn) with the
    # tangent stiffness of the largest overlap
    s = eng.snapshot()
    c = s.contacts
    kn = (
        2 * ESTAR * np.sqrt(s.radii[c.i] * s.radii[c.j] / (s.radii[c.i] + s.radii[c.j]) * c.overlap)
    )
    m = eng._to_caller(eng.mass)
    mmin = np.minimum(m[c.i], m[c.j])
    assert eng.dt0 <= np.min(eng.params.dt_safety * np.sqrt(mmin / kn))


def test_checkpoint_resumes_bitwise(packing):
    a = DEMEngine.from_state_dict(packing.state_dict())
    a.set_target(StressTarget(900.0, 700.0, 0.0))
    a.run(150)
    b = DEMEngine.from_state_dict(a.state_dict())
    assert b.ov_dt == a.ov_dt and b.dt0 == a.dt0
    a.run(400)
    b.run(400)
    for name in ("pos", "vel", "omega", "spring", "h"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name


def test_params_validation_and_linear_metadata_unchanged():
    with pytest.raises(InputError, match="contact_law"):
        DEMParams(contact_law="hertz")
    with pytest.raises(InputError, match="poisson"):
        DEMParams(contact_law="hertz_mindlin", poisson=0.5)
    d = DEMParams().to_dict()
    assert "contact_law" not in d and "poisson" not in d
    assert DEMParams(**d) == DEMParams()
    assert HM.to_dict()["contact_law"] == "hertz_mindlin"
    with pytest.raises(InputError, match="periodic"):
        DEMEngine([[0, 0], [3e-3, 0]], [1e-3, 1e-3], Box(0.02, 0.02, 0.0, (True, False)), HM)
    eng = DEMEngine([[0, 0], [3e-3, 0]], [1e-3, 1e-3], Box(0.02, 0.02), HM)
    with pytest.raises(InputError, match="cannot change"):
        eng.set_params(contact_law="linear")


def test_presets_and_study_factor_accept_the_contact_law():
    from forcenet.workflows.study.spec import parse_study
    from sims.presets import get_preset, make_engine

    # forcenet simulate --set contact_law=hertz_mindlin --set E=8.9e10 --set poisson=0.3
    over = {"contact_law": "hertz_mindlin", "E": "8.9e10", "poisson": "0.3"}
    cfg = get_preset("quick-hydrostatic", n=20, overrides=over)
    eng = make_engine(cfg, 1)
    assert eng.params.contact_law == "hertz_mindlin" and eng.params.E == 8.9e10
    assert eng.prm[K.P_LAW] == K.LAW_HERTZ_MINDLIN
    with pytest.raises(InputError, match="contact_law"):
        get_preset("quick-hydrostatic", overrides={"contact_law": "hertz"})
    # a study factor over DEMParams keys
    spec = parse_study(
        'name = "law"\npreset = "quick-isobaric"\nseeds = [1, 2]\n'
        '[[factor]]\nname = "contact_law"\nlevels = ["linear", "hertz_mindlin"]\n'
    )
    laws = [m.overrides["contact_law"] for m in spec.members()]
    assert sorted(set(laws)) == ["hertz_mindlin", "linear"] and len(laws) == 4
    with pytest.raises(InputError, match="contact_law"):
        parse_study(
            'name = "law"\npreset = "quick-isobaric"\nseeds = [1]\n'
            '[[factor]]\nname = "contact_law"\nlevels = ["hertz"]\n'
        )


def test_from_snapshot_restores_a_hertz_mindlin_state(packing):
    # continuing a Hertz-Mindlin frame (forcenet simulate --from): the centre correction
    # targets the Hertz overlap of each fn and the history is the tangential force
    s = packing.snapshot()
    for refine in (False, True):
        eng = DEMEngine.from_snapshot(s, refine=refine)
        assert eng.params.contact_law == "hertz_mindlin"
        c2 = eng.snapshot().contacts
        scale = np.abs(s.contacts.fn).max()
        assert_allclose(c2.fn, s.contacts.fn, rtol=0, atol=1e-6 * scale)
        assert_allclose(c2.ft, s.contacts.ft, rtol=0, atol=1e-3 * scale)
    # the refined centres move by far less than an overlap (the linear law's target
    # fn / kn would move them by 15 median overlaps on this packing)
    assert eng.import_info["max_shift_over_overlap"] < 1e-3
