"""Tests of forcenet.core.snapshot: Snapshot validation, from_arrays, Love-Weber stress."""

import dataclasses

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose

from forcenet.core.box import Box
from forcenet.core.contacts import ContactSet
from forcenet.core.snapshot import Snapshot, coordination_number, love_weber_stress, porosity
from forcenet.errors import InputError, ShapeError
from forcenet.io.synthetic import make_packing


def two_discs(**kw):
    return Snapshot.from_arrays(
        box=(4.0, 4.0),
        positions=[[0.0, 0.0], [1.9, 0.0]],
        radii=[1.0, 1.0],
        pairs=[(0, 1)],
        fn=[0.5],
        **kw,
    )


# -- Love-Weber ---------------------------------------------------------------------------
def test_love_weber_by_hand():
    # branch (L, 0); force by i on j = (fn, ft): sigma_xx = fn L / A, sigma_yx = ft L / A
    c = ContactSet(i=[0], j=[1], fn=[3.0], ft=[0.5], branch=[[2.0, 0.0]])
    s = love_weber_stress(Box(4.0, 2.0), c)
    assert_allclose(s, [[3.0 * 2 / 8, 0.0], [0.5 * 2 / 8, 0.0]], rtol=1e-15, atol=0)
    # compression positive: a repulsive contact gives a positive pressure
    assert np.trace(s) > 0


def test_love_weber_is_frame_invariant():
    """Rotating every branch and force by R rotates the tensor: R sigma R^T."""
    snap = make_packing(120, seed=5)
    c = snap.contacts
    a = 0.7
    rot = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
    rc = ContactSet(**{**c.arrays(), "normal": c.normal @ rot.T, "branch": c.branch @ rot.T})
    assert_allclose(
        love_weber_stress(snap.box, rc), rot @ snap.stress @ rot.T, rtol=1e-10, atol=1e-9
    )


@settings(max_examples=50, deadline=None)
@given(st.floats(0.1, 10.0))
def test_stress_scales_with_forces(factor):
    snap = make_packing(60, seed=1)
    c = snap.contacts
    scaled = ContactSet(**{**c.arrays(), "fn": c.fn * factor, "ft": c.ft * factor})
    assert_allclose(love_weber_stress(snap.box, scaled), factor * snap.stress, rtol=1e-12, atol=0)


def test_default_stress_is_love_weber_and_pressure():
    s = two_discs()
    assert_allclose(s.stress, [[0.5 * 1.9 / 16, 0.0], [0.0, 0.0]], rtol=1e-15, atol=0)
    assert_allclose(s.pressure, 0.5 * 0.5 * 1.9 / 16, rtol=1e-15, atol=0)
    assert_allclose(s.deviator_ratio, 1.0, rtol=1e-12, atol=0)
    w, v = s.principal_stresses()
    assert_allclose(w, [0.0, 0.5 * 1.9 / 16], rtol=1e-12, atol=1e-15)


# -- from_arrays ----------------------------------------------------------------------------
def test_from_arrays_geometry():
    s = two_discs(ft=[0.1])
    c = s.contacts
    assert_allclose(c.branch, [[1.9, 0.0]], rtol=0, atol=0)
    assert_allclose(c.overlap, [0.1], rtol=0, atol=1e-15)
    assert_allclose(c.point, [[0.95, 0.0]], rtol=0, atol=1e-15)
    assert c.ft.tolist() == [0.1]


def test_from_arrays_across_the_boundary():
    s = Snapshot.from_arrays(
        box=(4.0, 4.0),
        positions=[[-1.9, 0.0], [1.9, 0.0]],
        radii=[0.25, 0.25],
        pairs=[(0, 1)],
        fn=[1.0],
    )
    c = s.contacts
    assert c.image.tolist() == [[-1, 0]]
    assert_allclose(c.branch, [[-0.2, 0.0]], rtol=0, atol=1e-15)
    assert_allclose(
        c.branch[0], s.positions[1] + s.box.shift(c.image[0]) - s.positions[0], rtol=0, atol=1e-15
    )
    assert_allclose(c.normal, [[-1.0, 0.0]], rtol=0, atol=1e-15)
    assert_allclose(c.overlap, [0.3], rtol=0, atol=1e-15)


def test_from_arrays_pair_order_does_not_matter():
    """Listing (j, i) with the force of j on i gives the same snapshot as (i, j)."""
    base = make_packing(50, seed=3)
    c = base.contacts
    kw = dict(box=base.box, positions=base.positions, radii=base.radii)
    a = Snapshot.from_arrays(pairs=np.stack([c.i, c.j], 1), fn=c.fn, ft=c.ft, **kw)
    b = Snapshot.from_arrays(pairs=np.stack([c.j, c.i], 1), fn=c.fn, ft=c.ft, **kw)
    for name in ("i", "j", "fn", "ft", "image"):
        assert np.array_equal(getattr(a.contacts, name), getattr(b.contacts, name)), name
    for name in ("normal", "branch", "point", "overlap"):
        assert_allclose(getattr(a.contacts, name), getattr(b.contacts, name), rtol=0, atol=1e-15)
    assert_allclose(a.stress, b.stress, rtol=1e-12, atol=1e-12)
    assert_allclose(a.stress, base.stress, rtol=1e-12, atol=1e-9)


def test_from_arrays_tilted_box_tuple():
    s = Snapshot.from_arrays(
        box=(4.0, 2.0, 0.25), positions=[[0, 0], [1, 0]], radii=[0.6, 0.6], pairs=[(0, 1)], fn=[1.0]
    )
    assert s.box == Box(4.0, 2.0, 0.25)


# -- the frozen container ---------------------------------------------------------------------
def test_snapshot_is_frozen_and_copies_inputs():
    pos = np.array([[0.0, 0.0], [1.9, 0.0]])
    meta = {"engine": "x"}
    s = Snapshot.from_arrays(
        box=(4.0, 4.0),
        positions=pos,
        radii=[1.0, 1.0],
        pairs=[(0, 1)],
        fn=[0.5],
        metadata=meta,
        extra={"w": np.arange(3.0)},
    )
    pos[0, 0] = 7.0
    meta["engine"] = "changed"
    assert s.positions[0, 0] == 0.0 and s.metadata["engine"] == "x"
    with pytest.raises(dataclasses.FrozenInstanceError):
        s.step = 3
    for arr in (s.positions, s.radii, s.velocities, s.omega, s.stress, s.extra["w"]):
        assert not arr.flags.writeable
    with pytest.raises(TypeError):
        s.metadata["engine"] = "y"
    t = s.with_(step=5)
    assert t.step == 5 and s.step == 0
    assert s.velocities.tolist() == [[0.0, 0.0], [0.0, 0.0]] and s.omega.tolist() == [0, 0]
    assert "N=2, contacts=1" in s.summary()


def test_porosity_and_coordination():
    assert_allclose(porosity(Box(2.0, 2.0), [0.5]), 1 - np.pi * 0.25 / 4, rtol=1e-15, atol=0)
    # a triangle 0-1-2 plus a rattler 3 hanging on one contact
    c = ContactSet(i=[0, 0, 1, 2], j=[1, 2, 2, 3], fn=[1.0] * 4, branch=[[1.0, 0.0]] * 4)
    assert coordination_number(c, 4) == 2.0
    assert coordination_number(c, 4, exclude_rattlers=True) == 2.0  # 3 contacts / 3 discs
    assert coordination_number(ContactSet.empty(), 3, exclude_rattlers=True) == 0.0
    with pytest.raises(InputError, match="n_particles must be > 0, got 0"):
        coordination_number(c, 0)


# -- bad inputs -----------------------------------------------------------------------------
GOOD = dict(
    box=Box(4.0, 4.0),
    positions=[[0.0, 0.0], [1.9, 0.0]],
    radii=[1.0, 1.0],
    contacts=ContactSet(i=[0], j=[1], fn=[0.5], branch=[[1.9, 0.0]]),
)


@pytest.mark.parametrize(
    "change, exc, match",
    [
        ({"radii": [1.0, 0.0]}, InputError, r"radii must be > 0 m, got min 0\.0"),
        (
            {"positions": [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]]},
            ShapeError,
            r"positions must have shape \(\*, 2\), got \(2, 3\)",
        ),
        (
            {"positions": [[np.nan, 0.0], [1.0, 0.0]]},
            ShapeError,
            r"positions contains 1 non-finite value\(s\)",
        ),
        ({"positions": np.zeros((0, 2)), "radii": []}, ShapeError, "at least one particle, got 0"),
        ({"radii": [1.0]}, ShapeError, r"radii must have shape \(2\), got \(1,\)"),
        ({"box": (4.0, 4.0)}, InputError, "box must be a forcenet.Box, got tuple"),
        ({"contacts": [(0, 1)]}, InputError, "contacts must be a forcenet.ContactSet, got list"),
        (
            {"contacts": ContactSet(i=[0], j=[5], fn=[1.0], branch=[[1.0, 0.0]])},
            InputError,
            "contact id 5 out of range for 2 particles",
        ),
        ({"step": -1}, InputError, "step must be >= 0 and time finite, got -1"),
        ({"time": "noon"}, InputError, "step must be an int and time a float"),
        ({"stress": [1.0, 2.0]}, ShapeError, r"stress must have shape \(2, 2\), got \(2,\)"),
        ({"velocities": [[0.0, 0.0]]}, ShapeError, r"velocities must have shape \(2, 2\)"),
        (
            {"extra": {"not valid": [1]}},
            InputError,
            "extra keys must be identifiers, got 'not valid'",
        ),
    ],
)
def test_bad_snapshot(change, exc, match):
    with pytest.raises(exc, match=match):
        Snapshot(**{**GOOD, **change})


@pytest.mark.parametrize(
    "change, match",
    [
        ({"pairs": [(0, 0)], "fn": [1.0]}, "a contact pairs a particle with itself"),
        ({"pairs": [(0, 2)], "fn": [1.0]}, r"pair ids must lie in \[0, 2\), got range \[0, 2\]"),
        ({"box": (1.0,)}, r"box must be a Box, \(Lx, Ly\) or \(Lx, Ly, xy\)"),
        ({"fn": [1.0, 2.0]}, r"fn must have shape \(1\), got \(2,\)"),
        ({"positions": [[0.0, 0.0], [0.0, 0.0]]}, "two contacting particles share the same"),
        ({"pairs": [(0, 1, 1)]}, r"pairs must have shape \(\*, 2\), got \(1, 3\)"),
        ({"pairs": [(0, 1.5)]}, r"pairs must hold integer ids, got 1\.5"),
        ({"radii": [0.0, 0.0]}, r"radii must be > 0 m, got min 0\.0"),
    ],
)
def test_bad_from_arrays(change, match):
    kw = dict(
        box=(4.0, 4.0),
        positions=[[0.0, 0.0], [1.9, 0.0]],
        radii=[1.0, 1.0],
        pairs=[(0, 1)],
        fn=[0.5],
    )
    with pytest.raises(InputError, match=match):
        Snapshot.from_arrays(**{**kw, **change})


def test_repr_is_a_summary_not_the_arrays():
    """A notebook cell showing a 5000-disc Snapshot prints one line (the dataclass repr
    was tens of thousands of characters); Jupyter's HTML view is a small table."""
    from forcenet.io.synthetic import make_packing

    snap = make_packing(n=5000, seed=1)
    assert len(repr(snap)) < 300 and repr(snap) == snap.summary()
    assert len(repr(snap.contacts)) < 120 and "contacts" in repr(snap.contacts)
    html = snap._repr_html_()
    assert html.startswith("<table>") and "N/m" in html and len(html) < 2000


def test_star_import_keeps_the_builtin_open():
    ns: dict = {}
    exec("from forcenet import *", ns)
    assert "open" not in ns and "Snapshot" in ns
    import forcenet

    assert callable(forcenet.open)
