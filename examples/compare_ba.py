"""Contact network vs Barabasi-Albert and nonlinear preferential attachment.

Reads a trajectory (default ``data/quick-hydrostatic.gsd``), follows its contacts
from frame to frame, fits the attachment kernel ``A(k) ~ k^alpha`` of the contacts
born, and does the same on a Barabasi-Albert graph and on nonlinear-PA graphs
(``alpha = 0.5, 1.5``) with the same number of nodes and edges. Writes

- ``compare_ba.png``: degree distributions, attachment kernels, exponents with
  95% intervals, and the force network of the last frame;
- ``compare_ba.json`` and ``compare_ba.md``: the numbers.

Usage::

    python examples/compare_ba.py [TRAJ.gsd] --out DIR [--short] [--synthetic]

``--synthetic`` uses a seeded synthetic loading path from :mod:`forcenet.io.synthetic`
instead of a file (a packing compressed step by step, so contacts are born).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time

import numpy as np

DEFAULT = os.path.join(os.path.dirname(__file__), "..", "data", "quick-hydrostatic.gsd")


def synthetic_path(n: int, frames: int, seed: int = 5):
    """A jittered lattice packing compressed further at every frame (births, no deaths)."""
    from forcenet.io.synthetic import make_packing

    cs = np.linspace(0.0, 0.06, frames + 1)[1:]
    return [
        make_packing(n, seed=seed, compression=c, pressure=1000.0 * (1 + 10 * c)).with_(
            step=k, time=float(k)
        )
        for k, c in enumerate(cs)
    ]


def _num(v):
    return float(v) if np.isfinite(v) else None


def _f2(v):
    return "-" if v is None else f"{v:.2f}"


def load(args):
    import forcenet

    if args.synthetic:
        n = 600 if args.short else 2000
        return synthetic_path(n, 5 if args.short else 10), "synthetic compression path"
    if not os.path.exists(args.traj):
        sys.exit(f"compare_ba: {args.traj} not found; pass a trajectory or --synthetic")
    with forcenet.open(args.traj) as t:
        n = len(t)
        k = min(n, args.frames if not args.short else min(args.frames, 5))
        idx = np.unique(np.linspace(0, n - 1, k).round().astype(int))
        return [t[int(i)] for i in idx], os.path.basename(args.traj)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("traj", nargs="?", default=DEFAULT, help="trajectory file (.gsd)")
    ap.add_argument("--out", default="out-compare-ba", help="output directory")
    ap.add_argument("--short", action="store_true", help="small, fast settings (tests)")
    ap.add_argument("--synthetic", action="store_true", help="use synthetic data, no file")
    ap.add_argument("--frames", type=int, default=12, help="frames used (evenly spaced)")
    ap.add_argument("--seed", type=int, default=20261213, help="seed of the models")
    args = ap.parse_args(argv)

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from forcenet import plot
    from forcenet.network import attachment, distributions, models
    from forcenet.network.dynamics import DynamicNetwork

    t0 = time.time()
    os.makedirs(args.out, exist_ok=True)
    frames, label = load(args)
    net = DynamicNetwork(frames)
    last = frames[-1]
    N = last.n_particles
    z = 2 * len(last.contacts) / N
    m = max(1, int(round(z / 2)))
    n_model = max(N, 2000) if args.short else max(N, 5000)
    rng = np.random.default_rng(args.seed)
    s1, s2, s3 = rng.spawn(3)
    systems = {
        "contact network": net,
        f"BA (n={n_model}, m={m})": models.barabasi_albert(n_model, m, rng=s1),
        f"nonlinear PA alpha=0.5 (m={m})": models.nonlinear_preferential_attachment(n_model, m, 0.5, rng=s2),
        f"nonlinear PA alpha=1.5 (m={m})": models.nonlinear_preferential_attachment(n_model, m, 1.5, rng=s3),
    }
    truth = {"contact network": None}
    truth.update({k: v for k, v in zip(list(systems)[1:], (1.0, 0.5, 1.5))})
    rows, fits, ests, dists = [], {}, {}, {}
    for name, obj in systems.items():
        data = attachment.attachment_data(obj)
        try:
            fit = attachment.fit_kernel(data)
        except Exception as exc:  # noqa: BLE001 - reported, not fatal
            rows.append({"system": name, "error": str(exc)})
            continue
        fits[name] = fit
        ests[name] = attachment.newman_kernel(data)
        g = last if name == "contact network" else obj.graph()
        dists[name] = distributions.degree_distribution(g)
        rows.append(
            {
                "system": name,
                "alpha": fit.exponent,
                "ci": list(fit.ci),
                "se": fit.se,
                "true_alpha": truth[name],
                "covers_truth": None if truth[name] is None else fit.covers(truth[name]),
                "jnb_alpha": _num(attachment.jnb_kernel(data).exponent),
                "newman_alpha": _num(ests[name].exponent),
                "n_events": fit.n_events,
                "mean_degree": dists[name].mean,
                "k_max": int(dists[name].k[-1]),
            }
        )

    fig, ax = plt.subplots(2, 2, figsize=(8.4, 7.4), constrained_layout=True)
    plot.degree_distributions(dists, ax=ax[0, 0])
    ax[0, 0].legend(fontsize=6, frameon=False, loc="upper right")
    ax[0, 0].set_title("(a) degree distributions", fontsize=9)
    for k, (name, est) in enumerate(ests.items()):
        plot.attachment_kernel(est, fits[name], ax=ax[0, 1], label=name, color=f"C{k}")
    ax[0, 1].set_title("(b) attachment kernels: Newman points, ML lines", fontsize=9)
    ax[0, 1].set_ylabel("A(k), relative (arbitrary offset per system)")
    ax[0, 1].legend(fontsize=5, frameon=False, loc="lower right")
    names = list(fits)
    a = np.array([fits[n].exponent for n in names])
    ci = np.array([fits[n].ci for n in names])
    y = np.arange(len(names))
    ax[1, 0].errorbar(a, y, xerr=[a - ci[:, 0], ci[:, 1] - a], fmt="o", capsize=3)
    for k, n in enumerate(names):
        if truth[n] is not None:
            ax[1, 0].plot(truth[n], k, "x", color="C3", ms=7)
    ax[1, 0].set_yticks(y)
    ax[1, 0].set_yticklabels(names, fontsize=7)
    ax[1, 0].invert_yaxis()
    ax[1, 0].axvline(0, color="0.7", lw=0.8, ls=":")
    ax[1, 0].set_xlabel(r"ML exponent $\alpha$ of $A(k) \sim k^\alpha$ (95% profile CI; x: truth)")
    ax[1, 0].set_title("(c) attachment exponents", fontsize=9)
    plot.force_network(last, ax=ax[1, 1], particles=N <= 3000)
    ax[1, 1].set_title("(d) force network, last frame", fontsize=9)
    png = plot.save(fig, os.path.join(args.out, "compare_ba.png"))

    out = {
        "data": label,
        "n_frames": net.n_frames,
        "n_particles": N,
        "mean_degree": z,
        "rows": rows,
        "seconds": round(time.time() - t0, 2),
    }
    with open(os.path.join(args.out, "compare_ba.json"), "w") as fh:
        json.dump(out, fh, indent=1)
    md = [
        "| system | alpha | 95% CI | truth | JNB | Newman | events |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        if "error" in r:
            md.append(f"| {r['system']} | - | {r['error']} | | | | |")
            continue
        md.append(
            f"| {r['system']} | {r['alpha']:.3f} | [{r['ci'][0]:.3f}, {r['ci'][1]:.3f}] | "
            f"{'-' if r['true_alpha'] is None else r['true_alpha']} | "
            f"{_f2(r['jnb_alpha'])} | {_f2(r['newman_alpha'])} | {r['n_events']} |"
        )
    with open(os.path.join(args.out, "compare_ba.md"), "w") as fh:
        fh.write("\n".join(md) + "\n")
    print("\n".join(md))
    print(f"wrote {png} in {time.time() - t0:.1f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
