import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

from forcenet.errors import DegenerateDataError, InputError
from forcenet.io.synthetic import make_packing, make_scaled_trajectory
from forcenet.network import dynamics


def compression_path(n=300, seed=5, frames=6):
    """Same packing compressed further and further: contacts are born, none die."""
    cs = np.linspace(0.0, 0.06, frames + 1)[1:]
    return [
        make_packing(n, seed=seed, compression=c, pressure=1000.0 * (1 + 10 * c)).with_(
            step=k, time=float(k)
        )
        for k, c in enumerate(cs)
    ]


def pair_set(s):
    return set(zip(s.contacts.i.tolist(), s.contacts.j.tolist()))


@pytest.fixture(scope="module")
def path():
    return compression_path()


def test_births_match_brute_force_pair_sets(path):
    net = dynamics.DynamicNetwork(path)
    assert net.n_frames == len(path)
    for t, ev in enumerate(net.events):
        a, b = path[t], path[t + 1]
        born = {(int(a_), int(b_)) for a_, b_ in zip(b.contacts.i[ev.born], b.contacts.j[ev.born])}
        died = {(int(x), int(y)) for x, y in zip(a.contacts.i[ev.died], a.contacts.j[ev.died])}
        assert born == pair_set(b) - pair_set(a)
        assert died == pair_set(a) - pair_set(b)
        assert ev.ref_index.size == len(pair_set(a) & pair_set(b))
    assert sum(e.born.size for e in net.events) > 0
    # reversed path: births become deaths
    rev = dynamics.DynamicNetwork(path[::-1])
    assert [e.died.size for e in rev.events] == [e.born.size for e in net.events][::-1]


def test_rewrapping_is_not_a_contact_change():
    s = make_packing(200, seed=3)
    # translate everything by a third of the cell and wrap: many particles cross the
    # boundary, their stored images change, the contacts are physically the same
    shift = np.array([s.box.Lx / 3, s.box.Ly / 5])
    moved = s.with_(positions=s.box.wrap(s.positions + shift))
    from forcenet.core.snapshot import Snapshot

    c = s.contacts
    t = Snapshot.from_arrays(
        box=s.box,
        positions=moved.positions,
        radii=s.radii,
        pairs=np.stack([c.i, c.j], 1),
        fn=c.fn,
        ft=c.ft,
    )
    assert np.any(t.contacts.image != c.image)
    net = dynamics.DynamicNetwork([s, t])
    assert net.events[0].born.size == 0 and net.events[0].died.size == 0


def test_degree_and_strength_series(path):
    net = dynamics.DynamicNetwork(path)
    K = net.degree_series()
    S = net.strength_series()
    for t, s in enumerate(path):
        assert_array_equal(K[t], s.contacts.degree(s.n_particles))
        assert_allclose(S[t], s.contacts.strength(s.n_particles), rtol=1e-12, atol=0)
    B = net.birth_counts()
    # no deaths on this path: degree increments are exactly the births
    assert_array_equal(np.diff(K, axis=0), B)
    assert not net.death_counts().any()
    assert_array_equal(dynamics.degree_series(path), K)
    assert_allclose(
        dynamics.strength_series(path, "normal")[0],
        path[0].contacts.strength(path[0].n_particles, "normal"),
        rtol=1e-12,
        atol=0,
    )


def _blinking():
    """Contact 0 vanishes in frame 1 and comes back in frame 2; 10% of all contacts
    are lost for good at frame 1 and another 10% at frame 2."""
    s = make_packing(200, seed=8)
    m = len(s.contacts)
    keep1 = np.ones(m, bool)
    keep1[0] = False
    keep1[1 : 1 + m // 10] = False
    keep2 = keep1.copy()
    keep2[0] = True
    keep2[1 + m // 10 : 1 + 2 * (m // 10)] = False
    frames = [
        s,
        s.with_(contacts=s.contacts.select(keep1)),
        s.with_(contacts=s.contacts.select(keep2)),
    ]
    return frames, m


def test_lifetimes_and_reborn_contacts():
    frames, m = _blinking()
    net = dynamics.DynamicNetwork(frames)
    lt = net.lifetimes()
    # contact 0: one track in frame 0, a new track in frame 2
    assert net.n_tracks == m + 1
    assert net.track[2][0] == m
    assert lt.duration[0] == 1 and lt.duration[m] == 1
    assert lt.right_censored[m] and not lt.left_censored[m]
    assert np.count_nonzero(lt.left_censored & lt.right_censored) == m - 1 - 2 * (m // 10)
    d, S = lt.survival()
    assert d.tolist() == [1] and S.tolist() == [1.0]  # the only born track is censored
    with pytest.raises(DegenerateDataError):
        dynamics.DynamicNetwork(
            make_scaled_trajectory([1.0, 2.0], n=50, seed=1)
        ).lifetimes().survival()


def test_persistence_curves():
    frames, m = _blinking()
    net = dynamics.DynamicNetwork(frames)
    pc = net.persistence(ref_frame=0)
    lost1 = 1 + m // 10
    lost2 = lost1 + m // 10
    assert_allclose(pc.fraction, [1.0, (m - lost1) / m, (m - lost2) / m], rtol=1e-12, atol=0)
    assert_allclose(pc.load, [f.pressure for f in frames], rtol=1e-12, atol=0)
    avg = dynamics.persistence_curve(frames)
    assert avg.fraction[0] == 1.0
    assert avg.lag.tolist() == [0, 1, 2]
    assert avg.fraction[2] == pc.fraction[2]
    assert "persistence" in avg.summary() and avg.to_dict()["ref"] is None


def test_persistent_values_follow_the_scaling():
    traj = make_scaled_trajectory([100.0, 150.0, 300.0], n=100, seed=4)
    net = dynamics.DynamicNetwork(traj)
    vals, tracks = net.persistent_values()
    assert vals.shape == (3, len(traj[0].contacts))
    assert_allclose(vals[2] / vals[0], 3.0, rtol=1e-12, atol=0)
    assert_allclose(net.pressure, [100.0, 150.0, 300.0], rtol=1e-12, atol=0)


def test_works_on_a_lazy_iterable(path):
    net = dynamics.DynamicNetwork(iter(path))
    assert net.n_frames == len(path)
    assert net.to_dict()["n_born"] == [e.born.size for e in net.events]
    assert "dynamic network" in net.summary()


def test_bad_input():
    s = make_packing(50, seed=1)
    with pytest.raises(DegenerateDataError, match="at least two frames"):
        dynamics.DynamicNetwork([s])
    with pytest.raises(InputError, match="single Snapshot"):
        dynamics.DynamicNetwork(s)
    with pytest.raises(InputError, match="frame 1"):
        dynamics.DynamicNetwork([s, "not a snapshot"])
    with pytest.raises(InputError, match="which"):
        dynamics.DynamicNetwork([s, s], which="shear")
    with pytest.raises(InputError):  # different systems
        dynamics.DynamicNetwork([s, make_packing(60, seed=1)])
    net = dynamics.DynamicNetwork([s, s])
    with pytest.raises(InputError, match="ref"):
        net.persistence(ref_frame=5)
