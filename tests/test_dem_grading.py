"""Radii uniform by mass (the paper's grading), r^2 and r^3 weightings."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

from forcenet.errors import InputError
from sims.grading import radii_uniform_by_mass


@pytest.mark.parametrize("weighting, k", [("r2", 2), ("r3", 3)])
def test_mass_distribution_is_uniform(weighting, k):
    rmin, rmax = 0.75e-3, 1.2e-3
    r = radii_uniform_by_mass(200_000, rmin, rmax, weighting=weighting, rng=3)
    assert r.min() >= rmin and r.max() <= rmax
    m = r**k
    edges = np.linspace(rmin, rmax, 6)
    frac = np.histogram(r, edges, weights=m)[0] / m.sum()
    assert_allclose(frac, 0.2, rtol=0, atol=0.005)


def test_r3_has_more_small_particles_than_r2():
    a = radii_uniform_by_mass(50_000, weighting="r2", rng=1)
    b = radii_uniform_by_mass(50_000, weighting="r3", rng=1)
    assert np.median(b) < np.median(a)


def test_seeded_and_validated():
    assert np.array_equal(radii_uniform_by_mass(10, rng=5), radii_uniform_by_mass(10, rng=5))
    for bad in [dict(n=0), dict(rmin=0.0), dict(rmin=2e-3, rmax=1e-3), dict(weighting="r4")]:
        kw = {"n": 10, **bad}
        with pytest.raises(InputError):
            radii_uniform_by_mass(**kw)
