"""General loading directions: the stress-scaling map f1 = M f0, rotating axes, cycles."""

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from forcenet.errors import DegenerateDataError
from forcenet.growth.tensor import map_forces, stress_map, tensor_growth, tensor_growth_path
from forcenet.growth.twostate import deviatoric_growth, hydrostatic_growth
from forcenet.io.synthetic import make_packing, scaled_sequence
from sims.protocols import cycle_path, rotation_path


def _rot(deg):
    t = math.radians(deg)
    return np.array([[math.cos(t), -math.sin(t)], [math.sin(t), math.cos(t)]])


@pytest.fixture(scope="module")
def aniso():
    return make_packing(200, seed=4).with_(stress=np.diag([900.0, 1100.0]))


@pytest.mark.parametrize("deg", [5.0, 30.0, -20.0])
def test_rotated_frame_affine_sequence_gives_slope_one(aniso, deg):
    R = _rot(deg)
    cur = map_forces(aniso, R @ aniso.stress @ R.T)
    r = tensor_growth(aniso, cur)
    assert_allclose(r.pooled.slope, 1.0, rtol=0, atol=1e-9)
    assert_allclose([f.slope for f in r.fits], [1.0, 1.0], rtol=0, atol=1e-9)
    assert_allclose(r.rotation_deg, deg, rtol=0, atol=1e-6)
    assert abs(r.dp_over_p) < 1e-12  # principal values fixed: p unchanged
    # the mean-stress frame sits half way: principal axes rotated by deg / 2
    assert_allclose(r.angles_deg[0], deg / 2, rtol=0, atol=1e-6)


def test_wrong_response_is_rejected(aniso):
    """Forces that do not follow the map (here: left unchanged while the axes rotate,
    plus a small isotropic scaling) must give a slope far from 1."""
    R = _rot(20.0)
    s1 = R @ aniso.stress @ R.T
    wrong = map_forces(aniso, 1.01 * aniso.stress).with_(stress=s1)
    r = tensor_growth(aniso, wrong)
    lo, hi = r.pooled.ci_dyadic or r.pooled.ci
    assert not lo <= 1.0 <= hi


def test_stress_map_reproduces_the_new_stress(aniso):
    R = _rot(12.0)
    s1 = R @ np.diag([800.0, 1300.0]) @ R.T
    M = stress_map(aniso.stress, s1)
    assert_allclose(M @ aniso.stress, s1, rtol=1e-12, atol=0)


def test_hydrostatic_unloading_is_eq4(aniso):
    """dp < 0: the map is (p1/p0) I, and Eq. 4 holds with slope 1 on unloading too."""
    s = make_packing(200, seed=5)
    a, b = scaled_sequence(s, [1000.0, 900.0])
    r = tensor_growth(a, b)
    assert_allclose(r.pooled.slope, 1.0, rtol=0, atol=1e-9)
    assert_allclose(r.dp_over_p, -0.1, rtol=1e-9, atol=0)
    assert_allclose(r.map, 0.9 * np.eye(2), rtol=0, atol=1e-12)
    h = hydrostatic_growth(a, b)
    assert_allclose(h.fit.slope, 1.0, rtol=0, atol=1e-9)


def test_coaxial_increment_agrees_with_eq6(aniso):
    a, b = scaled_sequence(aniso, [(900.0, 1100.0), (890.0, 1110.0)])
    t = tensor_growth(a, b)
    d = deviatoric_growth(a, b)
    assert_allclose(
        [f.slope for f in t.fits], [x.fit.slope for x in d.directions], rtol=0, atol=1e-9
    )


def test_noisy_forces_interval_covers_one():
    """Multiplicative noise per contact: the pooled clustered CI covers 1 in ~95% of
    seeded trials (rotation by 10 degrees)."""
    rng = np.random.default_rng(0)
    base = make_packing(150, seed=1).with_(stress=np.diag([900.0, 1100.0]))
    R = _rot(10.0)
    exact = map_forces(base, R @ base.stress @ R.T)
    c = exact.contacts
    hits, trials = 0, 200
    for _ in range(trials):
        g = 1.0 + 0.02 * rng.standard_normal(len(c.fn))
        noisy = exact.with_(contacts=type(c)(**{**c.__dict__, "fn": c.fn * g, "ft": c.ft * g}))
        r = tensor_growth(base, noisy)
        lo, hi = r.pooled.ci_dyadic or r.pooled.ci
        hits += lo <= 1.0 <= hi
    assert 0.90 <= hits / trials <= 0.99


def test_growth_profile_over_a_full_cycle_and_rotation():
    s = make_packing(150, seed=3)
    frames = scaled_sequence(s, [1000.0, 1050.0, 1100.0, 1050.0, 1000.0])
    aniso = frames[-1].with_(stress=np.diag([900.0, 1100.0]))
    frames.append(map_forces(frames[-1], aniso.stress))
    for deg in (10.0, 20.0, 30.0):
        R = _rot(deg)
        frames.append(map_forces(frames[-1], R @ aniso.stress @ R.T))
    res = tensor_growth_path(frames)
    assert res.n_tested == len(frames) - 1 == res.n_consistent
    signs = [math.copysign(1, q.dp_over_p) for q in res.points[:4]]
    assert signs == [1, 1, -1, -1]
    assert_allclose([q.rotation_deg for q in res.points[-3:]], [10.0, 10.0, 10.0], atol=1e-6)
    assert_allclose([q.slope for q in res.points], 1.0, rtol=0, atol=1e-9)


def test_no_stress_change_is_degenerate():
    s = make_packing(60, seed=1)
    with pytest.raises(DegenerateDataError, match="same stress"):
        tensor_growth(s, s)


def test_rotation_path_keeps_principal_values_and_rotates_axes():
    path = rotation_path(1000.0, 0.1, [0.0, 15.0, 45.0, 90.0])
    for s, deg in zip(path, [0.0, 15.0, 45.0, 90.0]):
        t = s.target
        sig = np.array([[t.sxx, t.sxy], [t.sxy, t.syy]])
        w, v = np.linalg.eigh(sig)
        assert_allclose(w, [900.0, 1100.0], rtol=1e-12, atol=0)
        # major axis at deg from the y axis
        ang = math.degrees(math.atan2(v[1, 1], v[0, 1])) % 180.0
        assert_allclose(
            min(abs(ang - (90.0 + deg) % 180.0), 180 - abs(ang - (90.0 + deg) % 180.0)),
            0.0,
            atol=1e-9,
        )
        assert s.stage == "rotate"


def test_cycle_path_is_closed_and_unloads():
    path = cycle_path(1000.0, 1100.0, 5)
    p = [s.target.sxx for s in path]
    assert p[-1] == 1000.0 and max(p) == 1100.0 and len(p) == 10
    unload = [s for s in path if s.stage == "cycle-unload"]
    assert len(unload) == 5
    assert all(b < a for a, b in zip(p[4:-1], p[5:]))


def test_pooled_dyadic_se_counts_the_two_components_of_a_contact_once():
    """The pooled fit stacks both components of each contact with the same particle
    pair: its dyadic variance is the sum of s_a s_b over the point pairs sharing at
    least one particle, each pair once (brute force)."""
    rng = np.random.default_rng(2)
    base = make_packing(150, seed=1).with_(stress=np.diag([900.0, 1100.0]))
    R = _rot(10.0)
    exact = map_forces(base, R @ base.stress @ R.T)
    c = exact.contacts
    g = 1.0 + 0.02 * rng.standard_normal(len(c.fn))
    noisy = exact.with_(contacts=type(c)(**{**c.__dict__, "fn": c.fn * g, "ft": c.ft * g}))
    r = tensor_growth(base, noisy)
    f0, f1 = base.contacts.forces(), noisy.contacts.forces()
    from forcenet.growth._common import principal_frame
    from forcenet.growth.tensor import stress_map

    M = stress_map(base.stress, noisy.stress)
    e, _ = principal_frame(0.5 * (base.stress + noisy.stress), noisy.stress - base.stress)
    x = (f0 @ (M - np.eye(2)).T @ e).T.ravel()
    y = ((f1 - f0) @ e).T.ravel()
    assert_allclose(r.pooled.slope, (x @ y) / (x @ x), rtol=1e-12)
    sxx = x @ x
    sc = x * (y - (x @ y) / sxx * x) / (1 - x * x / sxx) / sxx
    P = np.vstack([np.column_stack([c.i, c.j])] * 2)
    share = np.zeros((x.size, x.size), dtype=bool)
    for u in range(2):
        for v in range(2):
            share |= P[:, None, u] == P[None, :, v]
    assert_allclose(r.pooled.se_dyadic, np.sqrt(max(sc @ share @ sc, sc @ sc)), rtol=1e-10)
