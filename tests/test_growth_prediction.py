"""Eq. 4 / Eq. 6 slopes predicted by the linear response integrated along a path.

Analytic: a square lattice pre-stressed to sigma = (a, c) carries f = a d and c d on its
two contact families (d the diameter) and a hydrostatic increment dp adds dp d to both
(first order in p / kn; E = 1e12 makes the rest ~1e-6), so after a hydrostatic
compression by D the Eq. 4 slope is ``(a' + c')^2 / (2 (a'^2 + c'^2))`` with
``a' = a + D``, ``c' = c + D`` - the mechanism of the docs in closed form: the slope of
the starting forces, diluted by the proportional response accumulated along the path.
Against the DEM: a small hydrostatic and a small deviatoric increment of a FIRE-relaxed
N = 100 packing (every contact strictly inside the cone) agree with the prediction to
first order, in one step and in sub-steps.
"""

from pathlib import Path

import numpy as np
import pytest

from forcenet.errors import DegenerateDataError, InputError
from forcenet.growth import deviatoric_growth, hydrostatic_growth
from forcenet.stiffness import (
    hexagonal_lattice,
    integrate_response,
    mobilisation,
    predict_growth,
    square_lattice,
)

R = 1e-3


def _lattice(a=100.0, c=300.0):
    return square_lattice(4, 4, radius=R, sigma=(a, c), E=1e12)


@pytest.mark.parametrize("D", [0.0, 100.0, 900.0, 4900.0])
def test_square_lattice_eq4_slope_after_compression(D):
    a, c = 100.0 + D, 300.0 + D
    g = predict_growth(_lattice(), [(a, c), (a + 5.0, c + 5.0)], eq4=(1, 2))
    want = (a + c) ** 2 / (2 * (a * a + c * c))
    assert g.slopes["eq4"]["slope"] == pytest.approx(want, rel=2e-5, abs=0)
    # the path reached its waypoints (the linearised stress of the predicted states)
    for k, (sx, sy) in enumerate([(100.0, 300.0), (a, c), (a + 5.0, c + 5.0)]):
        s = g.path.states[k].stress
        assert s[0, 0] == pytest.approx(sx, rel=1e-9) and s[1, 1] == pytest.approx(sy, rel=1e-9)
    # sub-steps of at most 5% of the current p, geometrically spaced along the compression
    if D > 0:
        n = np.log((a + c) / 400.0) / np.log(1.05)
        assert int(np.ceil(n)) <= g.path.n_steps[0] <= int(np.ceil(n)) + 2
    assert g.path.n_not_converged == 0 and g.path.n_opened == 0


def test_square_lattice_eq6_slopes_are_one():
    # each family carries one principal stress and responds to it alone
    g = predict_growth(_lattice(), [(100.0, 300.0), (90.0, 310.0)], eq6=(1, 2))
    assert g.slopes["eq6_x"]["slope"] == pytest.approx(1.0, abs=1e-5)
    assert g.slopes["eq6_y"]["slope"] == pytest.approx(1.0, abs=1e-5)
    assert g.eq4 is None and "eq6_x" in g.summary()


def test_slopes_are_the_growth_regressions_of_the_predicted_states():
    g = predict_growth(
        _lattice(), [(150.0, 350.0), (160.0, 360.0), (150.0, 370.0)], eq4=(1, 2), eq6=(2, 3)
    )
    st = g.path.states
    assert g.slopes["eq4"]["slope"] == hydrostatic_growth(st[1], st[2]).fit.slope
    d = deviatoric_growth(st[2], st[3])
    assert g.slopes["eq6_y"]["slope"] == d.directions[1].fit.slope
    assert g.to_dict()["slopes"]["eq4"]["ci"][0] < g.slopes["eq4"]["slope"]


def test_params_override_changes_the_law():
    # a softer tangential spring changes nothing on a lattice under hydrostatic load but
    # the override must reach the response (its law)
    s = _lattice()
    r = integrate_response(s, [(110.0, 310.0)], params={"kt_ratio": 0.01})
    assert r.states[-1].metadata["params"]["kt_ratio"] == 0.01
    assert s.metadata["params"]["kt_ratio"] == 1.0


@pytest.mark.parametrize(
    "kw, match",
    [
        ({"path": []}, "at least one waypoint"),
        ({"path": [(1.0, 2.0, 3.0, 4.0)]}, "waypoint 1"),
        ({"path": [(110.0, 310.0)], "rel_step": 0.0}, "rel_step"),
        ({"path": [(110.0, 310.0)], "rel_step": 2.0}, "rel_step"),
    ],
)
def test_integrate_response_rejects(kw, match):
    with pytest.raises(InputError, match=match):
        integrate_response(_lattice(), **kw)


def test_substep_cap():
    with pytest.raises(DegenerateDataError, match="within 3 sub-steps"):
        integrate_response(_lattice(), [(1000.0, 1200.0)], max_substeps=3)


@pytest.mark.parametrize(
    "kw, match",
    [
        ({}, "eq4"),
        ({"eq4": (0, 2)}, "expected 0 <= ref < cur <= 1"),
        ({"eq6": (1, 0)}, "eq6"),
        ({"eq4": "ab"}, "pair of waypoint indices"),
    ],
)
def test_predict_growth_rejects(kw, match):
    with pytest.raises(InputError, match=match):
        predict_growth(_lattice(), [(110.0, 310.0)], **kw)


def test_mobilisation_of_lattices():
    m = mobilisation(hexagonal_lattice(4, 4, radius=R, pressure=200.0, E=1e9))
    assert m.z == pytest.approx(6.0) and m.force_cv == pytest.approx(0.0, abs=1e-12)
    assert m.at_limit == 0.0 and m.mean_ft_over_fn == 0.0
    m0 = mobilisation(_lattice(), mu=0.0)
    assert m0.z == pytest.approx(4.0) and np.isnan(m0.at_limit) and np.isnan(m0.mobilised[0])
    # two families 100 d and 300 d: CV = std / mean = 100 / 200
    assert mobilisation(_lattice()).force_cv == pytest.approx(0.5, rel=1e-6)
    with pytest.raises(InputError, match="quantiles"):
        mobilisation(_lattice(), quantiles=(0.5, 1.5))


# --------------------------------------------------------------------------------------
# against DEM increments
# --------------------------------------------------------------------------------------
DATA = Path(__file__).resolve().parents[1] / "data"


def test_shipped_dem_steps_are_predicted():
    # the Fig. 2 step p = 0.2 -> 0.21 kN/m and the Eq. 6 increment of the shipped runs:
    # both linear elastic (docs/stiffness.md), so the predicted slopes are the DEM's
    import forcenet

    with forcenet.open(DATA / "quick-hydrostatic.gsd") as t:
        a, b = t[2], t[3]
    g = predict_growth(a, [b], eq4=(0, 1))
    dem = hydrostatic_growth(a, b).fit
    assert g.slopes["eq4"]["slope"] == pytest.approx(dem.slope, abs=1e-3)
    assert abs(dem.slope - 1) > 3e-3  # not trivially 1
    with forcenet.open(DATA / "quick-isobaric.gsd") as t:
        a, b = t[10], t[11]
    g = predict_growth(a, [b], eq6=(0, 1))
    dem = deviatoric_growth(a, b)
    for axis, d in zip("xy", dem.directions):
        assert g.slopes[f"eq6_{axis}"]["slope"] == pytest.approx(d.fit.slope, abs=2e-3)
        assert abs(d.fit.slope - 1) > 0.1  # reading 1: far from proportional


# a small increment of a FIRE-relaxed packing (slow: a DEM relaxation to 1e-9)
def _dem_pair(increment, seed=5, n=100, p=200.0, tol=1e-9, mu_after=0.55):
    """FIRE-relaxed DEM packing at p and its state after a relative stress step."""
    pytest.importorskip("numba")
    from sims.base import Equilibrium, StressTarget
    from sims.dem.engine import DEMEngine, DEMParams, make_gas

    rng = np.random.default_rng(seed)
    radii = rng.uniform(0.75e-3, 1.2e-3, n)
    pos, box = make_gas(radii, 0.5, rng=seed + 1)
    eng = DEMEngine(pos, radii, box, DEMParams(relax_method="fire"))
    eng.set_target(StressTarget.hydrostatic(p))
    eng.relax(Equilibrium(unbalanced_ratio=1e-4, stress_tolerance=1e-3, max_steps=3_000_000))
    tight = Equilibrium(unbalanced_ratio=tol, stress_tolerance=tol, max_steps=3_000_000)
    eng.relax(tight)
    eng.set_params(mu=mu_after)  # every contact strictly inside the cone
    ref = eng.snapshot()
    eng.set_target(StressTarget(p * (1 + increment[0]), p * (1 + increment[1]), 0.0))
    eng.relax(tight)
    return ref, eng.snapshot()


@pytest.fixture(scope="module")
def dem_hydro():  # a DEM relaxation to 1e-9: ~10 s alone, minutes on a loaded machine
    return _dem_pair((1e-3, 1e-3))


@pytest.mark.slow
def test_mobilisation_counts_the_coulomb_limit(dem_hydro):
    ref, _ = dem_hydro
    m = mobilisation(ref)
    assert m.at_limit == 0.0 and m.mu == pytest.approx(0.55)
    c = ref.contacts
    from forcenet.core import prune_rattlers

    _, active = prune_rattlers(c.i, c.j, ref.n_particles, 2, keep=c.fn > 0)
    ratio = np.abs(c.ft[active]) / c.fn[active]
    # with mu = 0.5 (the friction the packing was relaxed with) the contacts that slid
    # into equilibrium sit on the cone
    on_cone = ratio >= 0.5 * (1 - 1e-6)
    assert 0 < on_cone.sum() < active.sum()
    m1 = mobilisation(ref, mu=0.5)
    assert m1.at_limit == pytest.approx(on_cone.mean())
    assert m1.mobilised[-1] <= 1.0 + 1e-9 and m1.n_contacts == active.sum()
    assert m1.mean_mobilised == pytest.approx(float(np.mean(ratio / 0.5)))


@pytest.mark.slow
@pytest.mark.parametrize("rel_step", [1.0, 2.5e-4])
def test_dem_hydrostatic_slope_to_first_order(dem_hydro, rel_step):
    ref, later = dem_hydro
    dem = hydrostatic_growth(ref, later).fit.slope
    g = predict_growth(ref, [later], eq4=(0, 1), rel_step=rel_step)
    if rel_step == 1.0:
        assert g.path.n_solves == 1
    else:
        assert 4 <= g.path.n_solves <= 5, g.path.summary()
    # relative increment 1e-3: the DEM and the linear response agree to ~1e-3 of df
    assert g.slopes["eq4"]["slope"] == pytest.approx(dem, abs=2e-3)
    assert abs(dem - 1) > 1e-2  # a disordered packing: the slope is not trivially 1


@pytest.mark.slow
def test_dem_deviatoric_slopes_to_first_order():
    ref, later = _dem_pair((-1e-3, 1e-3))
    dem = deviatoric_growth(ref, later, frame="axes")
    g = predict_growth(ref, [later], eq6=(0, 1))
    pred = deviatoric_growth(g.path.states[0], g.path.states[1], frame="axes")
    for k in range(2):
        assert pred.directions[k].fit.slope == pytest.approx(dem.directions[k].fit.slope, abs=5e-3)
