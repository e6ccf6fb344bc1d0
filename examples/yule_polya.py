"""Force growth vs Yule, Polya and force-urn heterogeneity.

Reads a trajectory (default ``data/quick-hydrostatic.gsd``) and compares how the
heterogeneity of the persisting contact forces (Gini and CV of ``f / <f>``)
evolves over the loading with three "rich get richer" processes matched to it
(:func:`forcenet.network.comparison.compare`): a Yule-Simon process, a Polya urn whose colours
start with the contacts' initial forces, and the force urn (exact preferential
sharing, Eq. 2, and with matched noise). It also checks the two classical
processes against their scipy distributions (``yulesimon``, ``betabinom``).
Writes ``yule_polya.png``, ``yule_polya.json`` and ``yule_polya.md``.

Usage::

    python examples/yule_polya.py [TRAJ.gsd] --out DIR [--short] [--synthetic]
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time

import numpy as np

DEFAULT = os.path.join(os.path.dirname(__file__), "..", "data", "quick-hydrostatic.gsd")


def load(args):
    import forcenet
    from forcenet.io.synthetic import make_scaled_trajectory

    if args.synthetic:
        # exact Eq. 5 growth with 5% multiplicative noise per frame
        p = np.linspace(1000.0, 3000.0, 6 if args.short else 15)
        return make_scaled_trajectory(
            p, n=600 if args.short else 2000, noise=0.05, seed=7
        ), "synthetic scaled path (noise 0.05)"
    if not os.path.exists(args.traj):
        sys.exit(f"yule_polya: {args.traj} not found; pass a trajectory or --synthetic")
    with forcenet.open(args.traj) as t:
        n = len(t)
        k = min(n, args.frames if not args.short else min(args.frames, 6))
        idx = np.unique(np.linspace(0, n - 1, k).round().astype(int))
        return [t[int(i)] for i in idx], os.path.basename(args.traj)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("traj", nargs="?", default=DEFAULT, help="trajectory file (.gsd)")
    ap.add_argument("--out", default="out-yule-polya", help="output directory")
    ap.add_argument("--short", action="store_true", help="small, fast settings (tests)")
    ap.add_argument("--synthetic", action="store_true", help="use synthetic data, no file")
    ap.add_argument("--frames", type=int, default=15, help="frames used (evenly spaced)")
    ap.add_argument("--seed", type=int, default=20261213, help="seed of the models")
    args = ap.parse_args(argv)

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from scipy import stats

    from forcenet import plot
    from forcenet.network import comparison as compare
    from forcenet.network import models

    t0 = time.time()
    os.makedirs(args.out, exist_ok=True)
    frames, label = load(args)
    rng = np.random.default_rng(args.seed)
    s_cmp, s_yule, s_polya = rng.spawn(3)
    table = compare.compare_with_models(
        frames, models=("yule", "polya", "force-urn", "force-urn-noisy"), rng=s_cmp
    )

    # classical processes against scipy, over seeded runs
    n_runs = 5 if args.short else 20
    yule_runs = [
        models.yule_process(20000 if args.short else 50000, 0.5, rng=s)
        for s in s_yule.spawn(n_runs)
    ]
    polya_runs = [
        models.polya_urn(50, (1.0, 2.0), n_urns=1000 if args.short else 3000, rng=s)
        for s in s_polya.spawn(n_runs)
    ]
    yule_p = [r.gof().p_value for r in yule_runs]
    polya_p = [r.gof().p_value for r in polya_runs]

    fig, ax = plt.subplots(2, 2, figsize=(8.4, 7.0), constrained_layout=True)
    plot.heterogeneity_curves(table.curves, ax=ax[0, 0], stat="gini")
    ax[0, 0].set_title("(a) heterogeneity over the loading", fontsize=9)
    plot.heterogeneity_curves(table.curves, ax=ax[0, 1], stat="cv")
    ax[0, 1].set_title("(b) coefficient of variation", fontsize=9)
    ax[0, 1].get_legend().remove()
    y = yule_runs[0]
    k = np.arange(1, 60)
    emp = np.bincount(y.sizes, minlength=k.max() + 1)[k] / y.sizes.size
    ax[1, 0].loglog(k[emp > 0], emp[emp > 0], "o", ms=3, label=f"Yule-Simon, {y.n_steps} steps")
    ax[1, 0].loglog(k, y.reference().pmf(k), "-", lw=1, label=rf"scipy yulesimon($\rho$={y.rho:g})")
    ax[1, 0].set_xlabel("genus size k")
    ax[1, 0].set_ylabel("share of genera")
    ax[1, 0].set_title(
        f"(c) Yule vs scipy: GoF p = {yule_p[0]:.2f}; "
        f"{sum(p < 0.01 for p in yule_p)}/{n_runs} rejected at 1%",
        fontsize=8,
    )
    ax[1, 0].legend(fontsize=6, frameon=False)
    u = polya_runs[0]
    x = np.arange(u.n_draws + 1)
    ax[1, 1].hist(
        u.draws[:, 0],
        bins=np.arange(-0.5, u.n_draws + 1.5),
        density=True,
        color="0.75",
        label=f"Polya urn, {u.draws.shape[0]} urns",
    )
    ax[1, 1].plot(
        x, u.reference().pmf(x), "-", color="C3", label=f"scipy betabinom({u.n_draws}, 1, 2)"
    )
    ax[1, 1].plot(
        x, stats.beta(1, 2).pdf(x / u.n_draws) / u.n_draws, ":", color="k", label="Beta(1, 2) limit"
    )
    ax[1, 1].set_xlabel("draws of colour 1")
    ax[1, 1].set_title(
        f"(d) Polya vs scipy: GoF p = {polya_p[0]:.2f}; "
        f"{sum(p < 0.01 for p in polya_p)}/{n_runs} rejected at 1%",
        fontsize=8,
    )
    ax[1, 1].legend(fontsize=6, frameon=False)
    png = plot.save(fig, os.path.join(args.out, "yule_polya.png"))

    out = {
        "data": label,
        "table": table.to_dict()["rows"],
        "yule_gof_p": yule_p,
        "polya_gof_p": polya_p,
        "yule_rejected_1pct": int(sum(p < 0.01 for p in yule_p)),
        "polya_rejected_1pct": int(sum(p < 0.01 for p in polya_p)),
        "seconds": round(time.time() - t0, 2),
    }
    with open(os.path.join(args.out, "yule_polya.json"), "w") as fh:
        json.dump(out, fh, indent=1)
    md = table.to_markdown()
    with open(os.path.join(args.out, "yule_polya.md"), "w") as fh:
        fh.write(md + "\n")
    print(md)
    print(
        f"Yule GoF rejected at 1%: {out['yule_rejected_1pct']}/{n_runs}; "
        f"Polya: {out['polya_rejected_1pct']}/{n_runs}"
    )
    print(f"wrote {png} in {time.time() - t0:.1f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
