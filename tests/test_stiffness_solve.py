"""Tests of the sparse solver behind forcenet.stiffness: orderings, refactorisation, timings.

The physics of the incremental response is tested in tests/test_stiffness.py; here the
fill-reducing orderings and the incremental re-assembly of the sliding iterations must
reproduce the original path (SuperLU's minimum degree, fresh assembly) to round-off.
"""

from pathlib import Path

import numpy as np
import pytest
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from numpy.testing import assert_allclose

import forcenet
from forcenet.errors import InputError
from forcenet.io.synthetic import make_packing
from forcenet.stiffness import (
    assemble_stiffness,
    hexagonal_lattice,
    incremental_response,
    particle_order,
)
from forcenet.stiffness.solve import _geometric_dissection

DATA = Path(__file__).resolve().parents[1] / "data" / "quick-hydrostatic.gsd"
ORDERINGS = ["geometric", "mmd"]
try:
    import pymetis  # noqa: F401

    ORDERINGS.append("metis")
except ImportError:
    pass


@pytest.fixture(scope="module")
def random_packing():
    s = make_packing(600, seed=2, pressure=200.0, dispersity=0.2, jitter=0.02, friction=0.5)
    return s.with_(metadata={**s.metadata, "params": {"E": 1e9, "kt_ratio": 1.0, "mu": 0.5}})


def _rel(a, b):
    return float(np.abs(a - b).max() / np.abs(b).max())


@pytest.mark.parametrize("ordering", ORDERINGS)
def test_orderings_give_the_same_solution(random_packing, ordering):
    s = random_packing
    # Some contacts on the cone, so the matrix is not symmetric.
    sliding = np.zeros(len(s.contacts), bool)
    sliding[::7] = True
    kw = dict(sliding=sliding, unilateral=False, max_slip_iterations=1)
    ref = incremental_response(s, (1.0, 2.0, 0.5), ordering="mmd", **kw)
    r = incremental_response(s, (1.0, 2.0, 0.5), ordering=ordering, **kw)
    assert r.residual < 1e-12 and ref.residual < 1e-12
    for name in ("dfn", "dft", "displacements", "rotations", "strain"):
        assert _rel(getattr(r, name), getattr(ref, name)) < 1e-10, name


def test_particle_order_is_a_permutation_and_rejects_bad_names(random_packing):
    sm = assemble_stiffness(random_packing)
    for ordering in ORDERINGS:
        p = particle_order(sm, ordering)
        if ordering == "mmd":
            assert p is None
        else:
            assert np.array_equal(np.sort(p), np.arange(random_packing.n_particles))
    with pytest.raises(InputError, match="ordering must be one of"):
        particle_order(sm, "amd")
    with pytest.raises(InputError, match="ordering must be one of"):
        incremental_response(random_packing, (1.0, 1.0), ordering="natural")


def _fill(order, g):
    """nnz of the LU factors of a diagonally dominant matrix with graph g in this order."""
    n = g.shape[0]
    a = (g + sp.identity(n) * (g.sum(axis=1).max() + 1.0)).tocsr()
    lu = spla.splu(
        a[order][:, order].tocsc(),
        permc_spec="NATURAL",
        options={"SymmetricMode": True},
        diag_pivot_thresh=0.0,
    )
    return lu.L.nnz + lu.U.nnz


def _lattice_fill(k):
    s = hexagonal_lattice(k, k)
    c = s.contacts
    n = s.n_particles
    g = sp.coo_matrix((np.ones(len(c)), (c.i, c.j)), shape=(n, n))
    g = (g + g.T).tocsr()
    x = s.box.fractional(s.positions) * [s.box.Lx, s.box.Ly]
    order = _geometric_dissection(x, c.i, c.j)
    assert np.array_equal(np.sort(order), np.arange(n))
    natural = np.lexsort((x[:, 0], x[:, 1]))  # row by row
    return _fill(order, g), _fill(natural, g)


def test_geometric_dissection_reduces_fill_on_a_periodic_lattice():
    # k x k periodic triangular lattice (a torus): the row-by-row order fills a band of
    # two rows, O(n^1.5); nested dissection O(n log n). Measured: 27294 / 54140 at
    # k = 24, 143294 / 437756 at k = 48.
    nd24, nat24 = _lattice_fill(24)
    nd48, nat48 = _lattice_fill(48)
    assert nd48 < 0.5 * nat48
    assert nd48 / nd24 < 6.5 < nat48 / nat24  # 4 (n) x 1.2 (log n) vs 8 (n^1.5)


def test_incremental_assembly_equals_fresh_assembly(random_packing):
    s = random_packing
    m = len(s.contacts)
    base = assemble_stiffness(s, sliding=np.zeros(m, bool))
    new = np.zeros(m, bool)
    new[::5] = True
    sign = np.where(np.arange(m) % 2 == 0, 1.0, -1.0)
    fresh = assemble_stiffness(s, sliding=new, slide_sign=sign)
    upd = assemble_stiffness(s, sliding=new, slide_sign=sign, _base=base)
    big = abs(fresh.K).max()
    assert abs(upd.K - fresh.K).max() <= 1e-13 * big
    assert np.array_equal(upd.spin_free, fresh.spin_free)
    assert np.array_equal(upd.sliding, fresh.sliding)
    assert not fresh.is_symmetric() and not np.array_equal(upd.sliding, base.sliding)
    # A base with other contacts (an opened one) is not reused: same as fresh.
    opened = np.zeros(m, bool)
    opened[3] = True
    fresh_o = assemble_stiffness(s, sliding=new, slide_sign=sign, open_contacts=opened)
    upd_o = assemble_stiffness(s, sliding=new, slide_sign=sign, open_contacts=opened, _base=base)
    assert abs(upd_o.K - fresh_o.K).max() == 0.0


def test_slip_iterations_reproduce_the_original_path():
    # The shipped DEM equilibrium: contacts slide, others reach the cone within the
    # increment, so the response takes several factorisations (and the incremental
    # re-assembly); the original path (minimum degree, fresh assembly) is "mmd".
    s = forcenet.open(DATA)[2]
    tm = {}
    r = incremental_response(s, (1.0, 1.0, 0.0), timings=tm)
    ref = incremental_response(s, (1.0, 1.0, 0.0), ordering="mmd")
    assert r.slip_iterations >= 2 and r.converged
    assert tm["factorisations"] == r.slip_iterations
    assert np.array_equal(r.sliding, ref.sliding)
    assert (r.n_floppy, r.n_opening, r.n_rattlers) == (ref.n_floppy, ref.n_opening, ref.n_rattlers)
    for name in ("dfn", "dft", "displacements", "rotations", "strain"):
        assert _rel(getattr(r, name), getattr(ref, name)) < 1e-10, name
    assert r.residual < 1e-12
    steps = ("assembly", "ordering", "factorisation", "triangular_solves", "increments")
    assert all(tm[k] >= 0 for k in steps)
    assert tm["total"] >= tm["factorisation"] + tm["triangular_solves"]
    assert_allclose(r.stress_increment()[0, 0], 1.0, rtol=1e-9, atol=0)


def test_without_pymetis_auto_falls_back_to_geometric(random_packing, monkeypatch):
    import sys

    sm = assemble_stiffness(random_packing)
    monkeypatch.setitem(sys.modules, "pymetis", None)  # import pymetis -> ImportError
    assert np.array_equal(particle_order(sm, "auto"), particle_order(sm, "geometric"))
    with pytest.raises(InputError, match="needs the pymetis package"):
        particle_order(sm, "metis")


@pytest.mark.parametrize("m", [4, 5, 12, 13, 16])
@pytest.mark.parametrize("ordering", ORDERINGS)
def test_floppy_modes_of_a_square_lattice_of_springs(m, ordering, monkeypatch):
    # Periodic m x m square lattice, no pre-stress, shear strain held (E_xx and E_yy
    # stretch bonds). Central springs only (frictionless: the spins are not
    # unknowns): every row of discs slides rigidly along x and every column along y
    # at zero energy, 2m mechanisms minus the 2 translations of the pinned disc.
    # With tangential springs one mechanism is left iff m is even (the periodic
    # lattice is then bipartite): neighbours counter-rotating like gears, no slip.
    # m = 4, 5 are counted densely (< 200 unknowns), the others by block inverse
    # iteration.
    from forcenet.stiffness import square_lattice

    def count(mu):
        s = square_lattice(m, m, radius=1e-3, sigma=(100.0, 100.0), E=1e9, mu=mu)
        return incremental_response(s, (1.0, 1.0, None), geometric=False, ordering=ordering)

    r = count(0.0)
    assert r.n_dofs == 2 * m * m  # 2 m^2 - 2 translations + 2 strains
    assert r.n_floppy == 2 * m - 2
    assert count(0.5).n_floppy == (1 if m % 2 == 0 else 0)
    if m == 16:
        # the pivots only size the search: without candidates the block doubles
        import forcenet.stiffness.solve as solve

        monkeypatch.setattr(solve, "_FLOPPY_CANDIDATE", 0.0)
        assert count(0.0).n_floppy == 2 * m - 2
