"""Cross-code reference: forcenet's DEM and forcenet.stiffness against YADE.

The packing and its increment come from YADE itself (tests/reference/yade/hydrostatic,
README there): 300 discs, linear Cundall-Strack law (FrictMat + FrictPhys), p = 1000 N/m
to equilibrium (YADE unbalancedForce 1.8e-7), then p -> 1010 N/m quasi-statically
(maxStrainRate 0.002 1/s) to equilibrium (3.3e-7). forcenet starts from YADE's exported
start state and must reproduce YADE's contact force increments contact by contact.

Tolerance, on the mean |d fn| of YADE's increment (about 1 % of the mean force):
rms 1 %, max 5 %. Measured: forcenet.stiffness rms 0.28 % / max 2.6 %, forcenet DEM
rms 0.31 % / max 3.0 %. The floor comes from the start state, not from the law:
YADE's exporter prints 6 digits, so the imported contact normals are 5e-5 rad off and
the imported state is unbalanced at 1.4e-5 of the mean force (YADE's own 1.8e-7 is
negligible beside it); on an increment of 1 % of the forces that is 1.4e-3 per contact
before the packing's soft modes amplify it (relaxing the imported state by 8.7e-5 of
the mean force moves the predicted increments by 4e-4 rms). YADE's
``avoidGranularRatcheting`` lever (r instead of r - overlap/2 in the shear increment)
differs by overlap/2r ~ 1e-3. The bands are about 3x the measured values and still
fail for a wrong law (kt/kn = 0.5 below) or for YADE's fast-servo increment
(maxStrainRate 2 1/s: 12 % rms, rate-dependent sliding in YADE's transient).
"""

import json
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose

from forcenet.io.yade import read_yade
from forcenet.stiffness import incremental_response
from sims.base import Equilibrium, StressTarget
from sims.dem.engine import DEMEngine
from sims.dem.restart import contact_keys

REF = Path(__file__).parent / "reference" / "yade" / "hydrostatic"
LAW = {"E": 1e9, "kt_ratio": 1.0, "mu": 0.5}
RMS_TOL, MAX_TOL = 1e-2, 5e-2


def state(name):
    return read_yade(
        REF / f"{name}-spheres-00000000.vtk",
        REF / f"{name}-intrs-00000000.vtk",
        REF / f"{name}-periCell-00000001.vtk",
        friction=0.5,
        params=LAW,
    )


@pytest.fixture(scope="module")
def yade():
    return state("start"), state("end")


def increments(a, b):
    """(YADE dfn, YADE dft) on the contacts of a that persist in b, and their keys."""
    ka, kb = contact_keys(a.contacts.i, a.contacts.j), contact_keys(b.contacts.i, b.contacts.j)
    keys, x, y = np.intersect1d(ka, kb, return_indices=True)
    return keys, x, b.contacts.fn[y] - a.contacts.fn[x], b.contacts.ft[y] - a.contacts.ft[x]


def misfit(pred, ref):
    scale = np.mean(np.abs(ref))
    return np.sqrt(np.mean((pred - ref) ** 2)) / scale, np.max(np.abs(pred - ref)) / scale


def test_yade_law_is_forcenets_at_full_precision():
    """YADE's own numbers (17 digits): fn = kn pen with kn = E 2 r1 r2/(r1+r2), ks = kn."""
    bodies = np.loadtxt(REF / "start-bodies-full.txt")
    intrs = np.loadtxt(REF / "start-intrs-full.txt")
    r = bodies[:, 4]
    i, j = intrs[:, 0].astype(int), intrs[:, 1].astype(int)
    kn = 1e9 * 2 * r[i] * r[j] / (r[i] + r[j])
    assert_allclose(intrs[:, 9], kn, rtol=1e-13, atol=0)
    assert_allclose(intrs[:, 10], kn, rtol=1e-13, atol=0)
    assert_allclose(np.hypot(intrs[:, 4], intrs[:, 5]), kn * intrs[:, 8], rtol=1e-12, atol=0)
    assert np.all(np.hypot(intrs[:, 6], intrs[:, 7]) <= 0.5 * kn * intrs[:, 8] * (1 + 1e-12))


def test_stiffness_reproduces_yade_increment(yade):
    a, b = yade
    ds = b.stress - a.stress
    r = incremental_response(a, (ds[0, 0], ds[1, 1], None))  # shear strain held, as YADE
    keys, x, dfn, dft = increments(a, b)
    assert len(keys) == len(a.contacts) == 450  # no contact made or lost
    rms, mx = misfit(r.dfn[x], dfn)
    assert rms < RMS_TOL and mx < MAX_TOL, (rms, mx)
    rms_t, mx_t = misfit(r.dft[x], dft)
    assert rms_t * np.mean(np.abs(dft)) < RMS_TOL * np.mean(np.abs(dfn))
    # the cell strain YADE needed for the same stress increment
    h0 = np.array(json.loads((REF / "start-yade.json").read_text())["hSize"])
    h1 = np.array(json.loads((REF / "end-yade.json").read_text())["hSize"])
    assert_allclose(np.diag(r.strain), np.diag(h1)[:2] / np.diag(h0)[:2] - 1, rtol=1e-2, atol=0)


def test_a_wrong_law_fails_the_same_comparison(yade):
    """The tolerance is tight enough to reject kt/kn = 0.5 instead of YADE's 1."""
    a, b = yade
    ds = b.stress - a.stress
    _, x, dfn, _ = increments(a, b)
    # contact_law prefers stored params: pass a snapshot without them
    bare = a.with_(metadata={"engine": "yade"})
    r = incremental_response(bare, (ds[0, 0], ds[1, 1], None), E=1e9, kt_ratio=0.5, mu=0.5)
    rms, _ = misfit(r.dfn[x], dfn)
    assert rms > 5 * RMS_TOL


def test_dem_from_yade_state_reproduces_yade_increment(yade):
    a, b = yade
    eng = DEMEngine.from_snapshot(a)
    crit = Equilibrium(unbalanced_ratio=1e-6, stress_tolerance=1e-5, max_steps=500_000)
    eng.set_target(StressTarget(a.stress[0, 0], a.stress[1, 1], None))
    eng.relax(crit)
    s0 = eng.snapshot()
    eng.set_target(StressTarget(b.stress[0, 0], b.stress[1, 1], None))
    eng.relax(crit)
    s1 = eng.snapshot()
    keys, x, dfn, dft = increments(a, b)
    k0, k1 = contact_keys(s0.contacts.i, s0.contacts.j), contact_keys(s1.contacts.i, s1.contacts.j)
    assert np.array_equal(np.sort(k0), keys) and np.array_equal(np.sort(k1), keys)
    o0, o1 = np.argsort(k0), np.argsort(k1)
    mine = s1.contacts.fn[o1] - s0.contacts.fn[o0]
    order = np.argsort(keys)
    rms, mx = misfit(mine, dfn[order])
    assert rms < RMS_TOL and mx < MAX_TOL, (rms, mx)
    mine_t = s1.contacts.ft[o1] - s0.contacts.ft[o0]
    rms_t, _ = misfit(mine_t, dft[order])
    assert rms_t * np.mean(np.abs(dft)) < RMS_TOL * np.mean(np.abs(dfn))


# -- forcenet's isobaric increment, redone by YADE on the same packing ---------------------
# YADE was given frame 10 of another realization of data/quick-isobaric.gsd (git blob
# 65aabb6d, a packing the shipped file no longer holds), so the state YADE started from
# is stored with its output, as start.gsd
# (that frame, bitwise, written by forcenet.io.gsd; tests/reference/yade/README.md).
QI = Path(__file__).parent / "reference" / "yade" / "quick-isobaric"


@pytest.fixture(scope="module")
def quick_isobaric():
    """(start, forcenet's DEM increment with the shear strain held, YADE's end state)."""
    import forcenet

    with forcenet.open(QI / "start.gsd") as t:
        a = t[0]
    # start.gsd is the state YADE loaded: its stress, contacts and unbalanced force are
    # what YADE's run recorded (end-yade.json, "loaded") at full precision
    info = json.loads((QI / "end-yade.json").read_text())
    st = a.stress
    assert [st[0, 0], st[1, 1], 0.5 * (st[0, 1] + st[1, 0])] == info["loaded"]["forcenet_stress"]
    assert len(a.contacts) == info["loaded"]["contacts_in_state"] == 1968
    assert a.diagnostics["unbalanced_ratio"] == 4.569436763519511e-06
    y = read_yade(
        QI / "end-spheres-00000000.vtk.gz",
        QI / "end-intrs-00000000.vtk.gz",
        QI / "end-periCell-00000001.vtk",
    ).with_(radii=a.radii)  # the same discs (the file's radii carry 6 digits)
    eng = DEMEngine.from_snapshot(a, refine=False)
    eng.set_target(StressTarget(y.stress[0, 0], y.stress[1, 1], None))
    eng.relax(Equilibrium(unbalanced_ratio=1e-6, stress_tolerance=1e-5, max_steps=1_000_000))
    return a, eng.snapshot(), y


def test_yade_evaluates_forcenets_state_to_the_same_forces():
    """YADE, given forcenet's frame (centres, radii, cell, ft), computes the same stress
    and the same unbalanced force: same law, same conventions (ft sign, lever arms)."""
    info = json.loads((QI / "end-yade.json").read_text())["loaded"]
    assert info["interactions"] == info["contacts_in_state"] == 1968 and info["not_in_state"] == 0
    sxx, syy, sxy = info["forcenet_stress"]
    ys = np.array(info["yade_stress_loaded"])
    assert_allclose(np.diag(ys), [sxx, syy], rtol=1e-12, atol=0)
    assert_allclose(0.5 * (ys[0, 1] + ys[1, 0]), sxy, rtol=0, atol=1e-9 * sxx)
    assert_allclose(info["unbalanced_loaded"], 4.569436763519511e-06, rtol=1e-6, atol=0)


def test_quick_isobaric_eq6_slopes_match_yade(quick_isobaric):
    """Eq. 6 slopes of forcenet's increment from YADE's start state (q/p = 0.1, d sigma_y
    = -d sigma_x = 10 N/m to the normal stresses YADE reached, shear strain held as in
    YADE) against YADE's: x 0.7424 vs 0.7428, y 0.8306 vs 0.8310 (HC3 95 % CI
    half-width 0.035-0.04; forcenet's shipped frame 11 of the earlier file, with sigma_xy
    held instead, gave 0.7426, 0.8319). Tolerance 5e-3, an eighth of the CI; the two
    boundary conditions differ by about 1e-3, and this comparison uses YADE's. YADE also
    rejects the paper's slope 1."""
    from forcenet.growth.twostate import deviatoric_growth

    a, f, y = quick_isobaric
    mine, theirs = deviatoric_growth(a, f), deviatoric_growth(a, y)
    for d, e in zip(mine.directions, theirs.directions):
        assert d.label == e.label
        assert abs(d.fit.slope - e.fit.slope) < 5e-3, (d.label, d.fit.slope, e.fit.slope)
        assert e.fit.ci[1] < 1.0 and max(d.fit.ci[0], e.fit.ci[0]) < min(d.fit.ci[1], e.fit.ci[1])


def test_dem_redoes_yades_isobaric_increment_contact_by_contact(quick_isobaric):
    """forcenet's DEM from YADE's start state, shear strain held as in YADE: d fn per
    contact within rms 1 % / max 5 % of the mean |d fn| (measured 0.55 % / 2.9 %)."""
    a, f, y = quick_isobaric
    ka, kf, ky = (contact_keys(s.contacts.i, s.contacts.j) for s in (a, f, y))
    com = np.intersect1d(np.intersect1d(ka, kf), ky)
    assert len(com) >= 0.99 * len(ka)

    def on_common(s, k, arr):
        o = np.argsort(k)
        return arr[o][np.searchsorted(k[o], com)]

    base = on_common(a, ka, a.contacts.fn)
    dy = on_common(y, ky, y.contacts.fn) - base
    rms, mx = misfit(on_common(f, kf, f.contacts.fn) - base, dy)
    assert rms < RMS_TOL and mx < MAX_TOL, (rms, mx)
    # the shear stress that the held shear strain produced, in both codes
    assert_allclose(f.stress[0, 1], y.stress[0, 1], rtol=0.05, atol=0)


# -- the paper's isobaric increment on a YADE packing, continued by forcenet ------------------
ISO = Path(__file__).parent / "reference" / "yade" / "isobaric"


def iso_state(name):
    return read_yade(
        ISO / f"{name}-spheres-00000000.vtk.gz",
        ISO / f"{name}-intrs-00000000.vtk.gz",
        ISO / f"{name}-periCell-00000001.vtk",
        friction=0.5,
        params=LAW,
    )


def test_isobaric_increment_eq6_slopes_agree_with_yade():
    """1000 YADE discs at q/p = 0.1 (p = 1000 N/m); YADE's own increment d sigma_y =
    -d sigma_x = 10 N/m against forcenet's continuation of the imported start state
    along the same path (sims.continuation, what `forcenet simulate --from FILE --path
    isobaric:10` runs): the Eq. 6 slopes of the two codes' increments must have
    overlapping 95 % CIs; measured in docs/validation.md."""
    from forcenet.growth.twostate import deviatoric_growth
    from sims.continuation import continue_packing

    start, end = iso_state("start"), iso_state("end")
    yade = deviatoric_growth(start, end.with_(radii=start.radii))
    crit = Equilibrium(unbalanced_ratio=1e-5, stress_tolerance=1e-4, max_steps=2_000_000)
    f0, f1 = continue_packing(start, "isobaric:10", criterion=crit)
    assert [f0.metadata["stage"], f1.metadata["stage"]] == ["start", "isobaric-increment"]
    mine = deviatoric_growth(f0, f1)
    for d, e in zip(mine.directions, yade.directions):
        assert d.label == e.label
        assert max(d.fit.ci[0], e.fit.ci[0]) < min(d.fit.ci[1], e.fit.ci[1]), (
            d.label,
            d.fit.slope,
            d.fit.ci,
            e.fit.slope,
            e.fit.ci,
        )
