"""Pressure-controlled flat walls (periodic-x / walls-y cells) in the DEM engine."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

pytest.importorskip("numba")

from forcenet.errors import InputError  # noqa: E402
from sims.base import Equilibrium, StressTarget  # noqa: E402
from sims.dem.engine import DEMEngine, DEMParams, make_gas  # noqa: E402
from sims.grading import radii_uniform_by_mass  # noqa: E402


def _walled(wall_mu, n=150, seed=4):
    r = radii_uniform_by_mass(n, rng=seed)
    pos, box = make_gas(r, 0.45, rng=seed, periodic=(True, False))
    return DEMEngine(pos, r, box, DEMParams(wall_mu=wall_mu))


@pytest.fixture(scope="module")
def frictional():
    eng = _walled(0.3)
    eng.set_target(StressTarget(500.0, 400.0, None))
    # stress within 5e-5 of the mean target (450 N/m), so that each component is
    # within 1e-4 of its own target (the default 1e-4 of the mean allows 1.1e-4 on 400)
    eng.relax(Equilibrium(stress_tolerance=5e-5))
    return eng, eng.snapshot()


def test_wall_pressure_equals_target(frictional):
    eng, s = frictional
    assert s.box.periodic == (True, False)
    wfn = s.extra["wall_fn"]
    # the two y-walls each carry sigma_yy * Lx (static equilibrium of the sample)
    assert_allclose(wfn[:, 2].sum() / s.box.Lx, 400.0, rtol=3e-4, atol=0)
    assert_allclose(wfn[:, 3].sum() / s.box.Lx, 400.0, rtol=3e-4, atol=0)
    # Love-Weber including the wall contacts equals the targets
    assert_allclose([s.stress[0, 0], s.stress[1, 1]], [500.0, 400.0], rtol=1e-4, atol=0)
    assert s.diagnostics["unbalanced_ratio"] <= 1e-5
    assert s.diagnostics["wall_contacts"] > 0
    # no disc crosses a wall by more than a small overlap
    lo = (s.positions[:, 1] - s.radii).min()
    hi = (s.positions[:, 1] + s.radii).max()
    assert lo > -s.box.Ly / 2 - 1e-2 * s.radii.min()
    assert hi < s.box.Ly / 2 + 1e-2 * s.radii.min()


def test_wall_coulomb_limit(frictional):
    _, s = frictional
    fn, ft = s.extra["wall_fn"], s.extra["wall_ft"]
    on = fn > 0
    assert np.all(np.abs(ft[on]) <= 0.3 * fn[on] * (1 + 1e-12))
    assert np.abs(ft[on]).max() > 0  # the walls are frictional
    assert np.all(fn[:, :2] == 0)  # x is periodic: no x-walls


def test_frictionless_walls_carry_no_shear():
    eng = _walled(0.0, n=80, seed=2)
    eng.set_target(StressTarget(300.0, 300.0, None))
    eng.relax(Equilibrium(unbalanced_ratio=1e-3, stress_tolerance=1e-2))
    s = eng.snapshot()
    assert np.all(s.extra["wall_ft"] == 0)
    assert s.extra["wall_fn"].max() > 0


def test_walled_cell_rejects_shear_target():
    eng = _walled(0.0, n=40, seed=1)
    with pytest.raises(InputError, match="sheared"):
        eng.set_target(StressTarget(300.0, 300.0, 10.0))
