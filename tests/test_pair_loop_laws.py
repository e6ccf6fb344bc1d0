"""The DEM pair loop, written once and compiled for each contact law, and the leapfrog
update, one body in a serial and a threaded form: both laws' time-step kernels give
bitwise the forces of the per-pair kernel, and both forms of the update the same state."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("numba")

from sims.base import Equilibrium, StressTarget  # noqa: E402
from sims.dem import kernels as K  # noqa: E402
from sims.dem.engine import DEMEngine, DEMParams, make_gas  # noqa: E402
from sims.grading import radii_uniform_by_mass  # noqa: E402

LAWS = {
    "linear": DEMParams(),
    "hertz_mindlin": DEMParams(contact_law="hertz_mindlin", E=1e9, poisson=0.3, mu=0.5),
}


@pytest.fixture(scope="module", params=sorted(LAWS))
def packing(request):
    r = radii_uniform_by_mass(40, rng=3)
    pos, box = make_gas(r, 0.45, rng=3)
    eng = DEMEngine(pos, r, box, LAWS[request.param])
    eng.set_target(StressTarget.hydrostatic(500.0))
    eng.relax(Equilibrium(unbalanced_ratio=1e-3, stress_tolerance=1e-2))
    return eng


def _moving(packing, zeta):
    eng = DEMEngine.from_state_dict(packing.state_dict())
    if zeta:
        eng.set_params(viscous=zeta)
    eng.vel[:] = np.random.default_rng(1).normal(0.0, 1e-3, eng.vel.shape)
    eng.omega[:] = np.random.default_rng(2).normal(0.0, 1.0, eng.omega.shape)
    eng.L[:] = [[1e-3, 2e-4], [0.0, -5e-4]]
    return eng


@pytest.mark.parametrize("zeta", [0.0, 0.3])
def test_time_step_pair_kernel_follows_the_law_bitwise(packing, zeta):
    # pair_step (both forms) under the law of prm[P_LAW] gives bitwise the forces,
    # tangential histories and partial sums of the per-pair kernel pair_forces
    eng = _moving(packing, zeta)
    spring_ref, force_ref, torque_ref = eng._evaluate()
    part_ref = eng._part8.copy()
    ps = np.zeros((eng.n, K.N_PS))
    K._run_steps._pack_state(eng.pos, eng.vel, eng.omega, eng.radii, eng.inv_m, eng.inv_i, ps)
    for step in (K._pair_loop._pair_step_serial, K.pair_step):
        cb = np.full_like(eng._cb, np.nan)
        spring = eng.spring.copy()
        part = np.zeros_like(part_ref)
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
        assert np.array_equal(part, part_ref)
    assert np.count_nonzero(spring_ref) > 0 and np.abs(force_ref).max() > 0


def test_serial_and_threaded_leapfrog_write_the_same_state(packing):
    # one body, two compiled forms: both must write the packed state, the arrays and
    # the chunk maxima (a threaded form that loses its writes leaves them untouched)
    eng = _moving(packing, 0.0)
    _, force, torque = eng._evaluate()
    results = []
    for integrate in (K._integration._step_integrate_serial, K.step_integrate):
        ps = np.zeros((eng.n, K.N_PS))
        K._run_steps._pack_state(eng.pos, eng.vel, eng.omega, eng.radii, eng.inv_m, eng.inv_i, ps)
        pos, vel, omega = eng.pos.copy(), eng.vel.copy(), eng.omega.copy()
        part = np.full((K.NCHUNK, 2), -1.0)
        integrate(
            K.Leapfrog(
                ps, pos, vel, omega, force, torque, eng._rptr, eng._cb, eng.wf, eng.pos0,
                np.eye(2), eng.L, part, eng.fire[K.F_DT], 0.7, 0.0, 0.0, 0.0, False, False,
                True,
            )
        )  # fmt: skip
        assert not np.array_equal(pos, eng.pos) and not np.array_equal(vel, eng.vel)
        assert np.array_equal(ps[:, K._layout.PS_X : K._layout.PS_Y + 1], pos)
        assert (part >= 0.0).all()
        results.append((ps, pos, vel, omega, part))
    for a, b in zip(*results, strict=True):
        assert np.array_equal(a, b)
