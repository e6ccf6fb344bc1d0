"""Mesoscale network measures along loading paths, against the force-shuffled null and
a generative model: the numbers and figures of docs/network-mesoscale.md.

    python examples/network_mesoscale.py --out DIR --trajectory data/quick-isobaric.gsd \
        --trajectory data/quick-hydrostatic.gsd [--shuffles 3] [--seed 0]

Writes DIR/network_mesoscale.json and, per trajectory, DIR/<stem>_{series,communities,
rigid,persistence}.png.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

import forcenet
from forcenet.network.communities import find_communities
from forcenet.network.comparison import gini
from forcenet.network.cycles import cycle_counts
from forcenet.network.graph import EdgeArrays, edge_arrays
from forcenet.network.homology import force_persistence
from forcenet.network.models import weighted_growth
from forcenet.network.rigidity import rigid_clusters
from forcenet.network.series import network_series
from forcenet.plot import mesoscale, save


def model_rows(n: int, shuffles: int, seed: int) -> dict:
    """The force-dependent measures on a BBV weighted-growth graph and its shuffles."""
    rng = np.random.default_rng(seed)
    e = edge_arrays(weighted_growth(n, 2, 1.0, rng=rng).graph())

    def measures(x):
        c = find_communities(x, rng=rng)
        cc = cycle_counts(x)
        ph = force_persistence(x)
        return {
            "gini": gini(x.w),
            "modularity": c.quality,
            "fraction_in_large": c.stats()["fraction_in_large"],
            "triangle_force_share": cc.triangle_force_share,
            "total_persistence0": ph.total_persistence(0),
            "total_persistence1": ph.total_persistence(1),
        }

    sh = [measures(EdgeArrays(e.n, e.i, e.j, rng.permutation(e.w))) for _ in range(shuffles)]
    return {
        "model": f"weighted growth (BBV), n={n}, m=2, delta=1",
        "network": measures(e),
        "shuffled": {k: float(np.mean([r[k] for r in sh])) for k in sh[0]},
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", required=True)
    ap.add_argument("--trajectory", action="append", required=True)
    ap.add_argument("--shuffles", type=int, default=3)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument(
        "--rigid-sliding",
        metavar="PNG",
        help="only draw the rigid clusters of frame 3 of the first trajectory with 70%% of "
        "its contacts forced to slide (np.random.default_rng(5)) into PNG, and stop",
    )
    a = ap.parse_args()
    if a.rigid_sliding:
        with forcenet.open(a.trajectory[0]) as tr:
            s = tr[3]
        sliding = np.random.default_rng(5).random(len(s.contacts)) < 0.7
        rc = rigid_clusters(s, sliding=sliding)
        save(mesoscale.rigid_cluster_picture(s, rc), a.rigid_sliding)
        print(rc.summary())
        return
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    res = {"trajectories": {}}
    for path in a.trajectory:
        stem = Path(path).stem
        with forcenet.open(path) as tr:
            frames = [tr[k] for k in range(len(tr))]
        ser = network_series(frames, n_shuffles=a.shuffles, rng=a.seed, progress=True)
        res["trajectories"][stem] = ser.to_dict()
        save(mesoscale.network_series(ser), out / f"{stem}_series.png")
        s = frames[-1]
        save(
            mesoscale.community_picture(s, find_communities(s, rng=a.seed)),
            out / f"{stem}_communities.png",
        )
        save(mesoscale.rigid_cluster_picture(s, rigid_clusters(s)), out / f"{stem}_rigid.png")
        save(mesoscale.persistence_diagram(force_persistence(s)), out / f"{stem}_persistence.png")
        print(ser.summary())
        n = s.n_particles
    res["model"] = model_rows(n, a.shuffles, a.seed)
    (out / "network_mesoscale.json").write_text(json.dumps(res, indent=2, allow_nan=False))
    print(json.dumps(res["model"], indent=2))


if __name__ == "__main__":
    main()
