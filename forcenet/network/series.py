"""Mesoscale network measures along a loading path, and their force-shuffled null.

For every frame of a trajectory (prepare / per-frame / conclude, as in
:mod:`forcenet.network.dynamics`): geographical communities
(:mod:`~forcenet.network.communities`), 3-/4-cycles and faces
(:mod:`~forcenet.network.cycles`), rigid clusters (:mod:`~forcenet.network.rigidity`)
and force persistence (:mod:`~forcenet.network.homology`), with the bottleneck and
Wasserstein distances between the diagrams of consecutive frames, beside the Gini
coefficient and CV of the contact forces (the heterogeneity the paper's positive
feedback predicts to grow).

Force-shuffled null
    The same contact graph with the forces permuted among its contacts (seeded
    ``rng``): what the force-dependent measures (modularity, force shares,
    persistence) give when the forces carry no spatial structure. Graph-only
    measures (cycle counts, faces, rigidity) are unchanged by the shuffle.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from forcenet._results import Result
from forcenet.core.snapshot import Snapshot
from forcenet.errors import DegenerateDataError, InputError
from forcenet.network.communities import find_communities
from forcenet.network.comparison import coefficient_of_variation, gini
from forcenet.network.cycles import cycle_counts, face_cycles
from forcenet.network.graph import EdgeArrays, edge_arrays
from forcenet.network.homology import diagram_distance, force_persistence
from forcenet.network.rigidity import rigid_clusters

__all__ = [
    "MESOSCALE_KEYS",
    "mesoscale_measures",
    "shuffled_measures",
    "NetworkSeries",
    "network_series",
]

MESOSCALE_KEYS = (
    "pressure",
    "n_contacts",
    "gini",
    "cv",
    "modularity",
    "n_communities_large",
    "fraction_in_large",
    "chain",
    "gap",
    "n_triangles",
    "triangle_force_share",
    "n_squares",
    "square_force_share",
    "mean_face_length",
    "largest_rigid_fraction",
    "n_floppy",
    "n_gear",
    "total_persistence0",
    "total_persistence1",
)


def mesoscale_measures(snapshot: Snapshot, *, gamma: float = 1.0, rng=None) -> dict:
    """Every mesoscale measure of one snapshot as a flat dict (keys ``MESOSCALE_KEYS``).

    Parameters
    ----------
    snapshot : Snapshot
    gamma : float
        Resolution of the geographical communities, > 0.
    rng : int, numpy.random.Generator or None
        Seeds the community optimiser.

    Returns
    -------
    dict
        Also holds the persistence diagrams under ``"_diagrams"`` (not JSON).

    Raises
    ------
    DegenerateDataError
        A snapshot without contacts.
    """
    if not isinstance(snapshot, Snapshot):
        raise InputError(f"expected a Snapshot, got {type(snapshot).__name__}")
    if len(snapshot.contacts) == 0:
        raise DegenerateDataError("network measures need a snapshot with contacts, got 0")
    f = snapshot.contacts.magnitude("total")
    com = find_communities(snapshot, gamma=gamma, rng=rng)
    st = com.stats()
    cyc = cycle_counts(snapshot)
    faces = face_cycles(snapshot)
    rig = rigid_clusters(snapshot)
    ph = force_persistence(snapshot)
    return {
        "pressure": float(snapshot.pressure),
        "n_contacts": int(len(f)),
        "gini": gini(f),
        "cv": coefficient_of_variation(f),
        "modularity": com.quality,
        "n_communities_large": st["n_large"],
        "fraction_in_large": st["fraction_in_large"],
        "chain": st["mean_chain"],
        "gap": st["mean_gap"],
        "n_triangles": cyc.n_triangles,
        "triangle_force_share": cyc.triangle_force_share,
        "n_squares": cyc.n_squares,
        "square_force_share": cyc.square_force_share,
        "mean_face_length": float(faces.lengths.mean()),
        "largest_rigid_fraction": rig.largest_fraction,
        "n_floppy": rig.n_floppy,
        "n_gear": rig.n_gear,
        "total_persistence0": ph.total_persistence(0),
        "total_persistence1": ph.total_persistence(1),
        "_diagrams": ph,
    }


def shuffled_measures(snapshot: Snapshot, *, gamma: float = 1.0, n_shuffles: int = 1, rng=None):
    """Force-dependent measures of force-shuffled copies of a snapshot's network.

    Parameters
    ----------
    snapshot : Snapshot
    gamma : float
        Resolution of the geographical communities, > 0.
    n_shuffles : int
        Shuffled copies averaged.
    rng : int, numpy.random.Generator or None
        Seeds the permutations and the optimiser.

    Returns
    -------
    dict
        ``modularity``, ``fraction_in_large``, ``triangle_force_share``,
        ``square_force_share``, ``total_persistence0``, ``total_persistence1``: mean
        over the ``n_shuffles`` copies.

    Raises
    ------
    DegenerateDataError
        If the data cannot support the computation (too few points, no variation, a zero
        denominator); the message says which.
    """
    rng = np.random.default_rng(rng)
    e = edge_arrays(snapshot, "total")
    if e.n_edges == 0:
        raise DegenerateDataError("network measures need a snapshot with contacts, got 0")
    acc: dict = {}
    for _ in range(max(int(n_shuffles), 1)):
        sh = EdgeArrays(e.n, e.i, e.j, rng.permutation(e.w))
        com = find_communities(sh, gamma=gamma, rng=rng)
        cyc = cycle_counts(sh)
        ph = force_persistence(sh)
        vals = {
            "modularity": com.quality,
            "fraction_in_large": com.stats()["fraction_in_large"],
            "triangle_force_share": cyc.triangle_force_share,
            "square_force_share": cyc.square_force_share,
            "total_persistence0": ph.total_persistence(0),
            "total_persistence1": ph.total_persistence(1),
        }
        for k, v in vals.items():
            acc.setdefault(k, []).append(v)
    return {k: float(np.mean(v)) for k, v in acc.items()}


@dataclass(frozen=True, eq=False)
class NetworkSeries(Result):
    """Mesoscale measures over the frames of a trajectory.

    Attributes
    ----------
    frames : (T,) ndarray of int64
    values : dict of str to (T,) ndarray of float64
        One series per key of ``MESOSCALE_KEYS``.
    bottleneck1, wasserstein1 : (T - 1,) ndarray of float64
        Distances between the beta_1 diagrams of consecutive frames (units of <f>);
        ``wasserstein1`` is NaN unless asked for (``wasserstein=True``).
    bottleneck0 : (T - 1,) ndarray of float64
    shuffled : dict of str to (T,) ndarray of float64 or None
        The same force-dependent measures on force-shuffled networks.
    gamma : float
    """

    frames: np.ndarray
    values: dict
    bottleneck0: np.ndarray
    bottleneck1: np.ndarray
    wasserstein1: np.ndarray
    shuffled: dict | None
    gamma: float

    def summary(self) -> str:
        """A short text summary (the numbers, the interval, the verdict).

        Returns
        -------
        str
            Human-readable text, one line or a few.
        """
        v = self.values
        lines = [f"network series over {self.frames.size} frames (gamma = {self.gamma:g}):"]
        for k in (
            "pressure",
            "gini",
            "modularity",
            "triangle_force_share",
            "largest_rigid_fraction",
            "total_persistence1",
        ):
            a = v[k]
            lines.append(f"  {k}: {a[0]:.4g} -> {a[-1]:.4g}")
        if self.bottleneck1.size:
            lines.append(
                f"  beta_1 bottleneck per increment: median {np.median(self.bottleneck1):.4g}"
            )
        if self.shuffled:
            lines.append(
                f"  shuffled null: modularity {self.shuffled['modularity'][-1]:.4g}, "
                f"total persistence 1 {self.shuffled['total_persistence1'][-1]:.4g} (last frame)"
            )
        return "\n".join(lines)

    def to_dict(self) -> dict:
        """The result as a JSON-ready dict (nested results as dicts, arrays as lists).

        Returns
        -------
        dict
            Plain Python types only, as written to JSON files.
        """
        clean = lambda a: [None if not np.isfinite(x) else float(x) for x in a]  # noqa: E731
        return {
            "gamma": self.gamma,
            "frames": self.frames.tolist(),
            "values": {k: clean(a) for k, a in self.values.items()},
            "bottleneck0": clean(self.bottleneck0),
            "bottleneck1": clean(self.bottleneck1),
            "wasserstein1": clean(self.wasserstein1),
            "shuffled": None
            if self.shuffled is None
            else {k: clean(a) for k, a in self.shuffled.items()},
        }


def network_series(
    trajectory: Sequence,
    *,
    frames=None,
    gamma: float = 1.0,
    n_shuffles: int = 0,
    wasserstein: bool = False,
    rng=None,
    progress: bool = False,
) -> NetworkSeries:
    """Every mesoscale measure at every frame (see the module docstring).

    Parameters
    ----------
    trajectory : sequence of Snapshot
        A lazy trajectory from :func:`forcenet.open` or a list.
    frames : sequence of int, optional
        Frames to analyse (default all).
    gamma : float
        Resolution of the geographical communities, > 0.
    n_shuffles : int
        Force-shuffled copies per frame for the null (0: none).
    wasserstein : bool
        Also the Wasserstein-1 distance between consecutive beta_1 diagrams (Hera;
        about 7 s per pair at N = 5000 on the paper preset, against 0.1 s for the
        bottleneck distance).
    rng : int, numpy.random.Generator or None
    progress : bool
        Show a tqdm bar.

    Returns
    -------
    NetworkSeries

    Raises
    ------
    InputError
        Frames of different systems (particle count or radii differ).
    """
    rng = np.random.default_rng(rng)
    idx = np.arange(len(trajectory)) if frames is None else np.asarray(frames, np.int64)
    if idx.size == 0:
        raise InputError("network_series needs at least one frame")
    it = idx
    if progress:
        from tqdm import tqdm

        it = tqdm(idx, desc="network series", unit="frame")
    rows, sh_rows, dg = [], [], []
    ref = None
    for k in it:
        s = trajectory[int(k)]
        if ref is None:
            ref = s
        elif s.n_particles != ref.n_particles or not np.array_equal(s.radii, ref.radii):
            raise InputError(
                f"frame {int(k)} is another system ({s.n_particles} particles or other "
                f"radii); expected the {ref.n_particles} particles of frame {int(idx[0])}"
            )
        m = mesoscale_measures(s, gamma=gamma, rng=rng)
        dg.append(m.pop("_diagrams"))
        rows.append(m)
        if n_shuffles:
            sh_rows.append(shuffled_measures(s, gamma=gamma, n_shuffles=n_shuffles, rng=rng))
    values = {
        k: np.array([np.nan if r[k] is None else r[k] for r in rows], float) for k in MESOSCALE_KEYS
    }
    pairs = list(zip(dg[:-1], dg[1:]))
    b0 = np.array([diagram_distance(a, b, dim=0) for a, b in pairs])
    b1 = np.array([diagram_distance(a, b, dim=1) for a, b in pairs])
    w1 = np.array(
        [
            diagram_distance(a, b, dim=1, metric="wasserstein1") if wasserstein else np.nan
            for a, b in pairs
        ]
    )
    shuffled = {k: np.array([r[k] for r in sh_rows]) for k in sh_rows[0]} if sh_rows else None
    return NetworkSeries(idx, values, b0, b1, w1, shuffled, float(gamma))
