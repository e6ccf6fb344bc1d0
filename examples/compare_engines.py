"""Compare the two engines on the same protocol: periodic elastic DEM vs rigid pymunk.

Both engines run the ``quick-hydrostatic`` preset protocol (sims.presets / sims.protocols:
random gas -> packing prepared at 10 N/m with the preset's preparation friction ->
hydrostatic states, by default 200 and 210 N/m, each at static equilibrium with the
same written criterion). From the last two states (the paper's Fig. 2 increment,
p = 200 N/m, dp = 10 N/m) it reports, per engine: porosity, coordination number (all
discs and without rattlers), the normalised force distribution (coefficient of
variation, share above the mean, share above twice the mean, exponential tail rate
above the mean), sliding contacts, the Eq. 4 growth slope of df against f dp/p
through the origin with its 95% HC3 interval and R^2, and wall-specific numbers for
pymunk (sigma_xy / p from the walls, the force-indeterminacy diagnostic, and the
growth test repeated on forces re-solved from cold impulses for both states).

    python examples/compare_engines.py --n 1000 --out runs/compare
    python examples/compare_engines.py --n 200 --out /tmp/cmp --pressures 10 200 210

Writes ``<out>/dem.gsd``, ``<out>/pymunk.gsd``, ``<out>/compare.json``,
``<out>/compare.md`` (the table quoted in the README) and ``<out>/compare.png``.
With ``--reuse`` existing trajectories are analysed without re-running.
"""

from __future__ import annotations

import argparse
import json
import math
import time
from pathlib import Path

import numpy as np

import forcenet
from forcenet.growth import hydrostatic_growth


def run_engine(engine: str, args, out: Path) -> tuple[Path, float]:
    """Run the protocol on one engine into ``out/<engine>.gsd``; (path, seconds)."""
    from sims.presets import run_preset

    path = out / f"{engine}.gsd"
    if args.reuse and path.exists():
        return path, float("nan")
    t0 = time.perf_counter()
    run_preset(
        "quick-hydrostatic",
        seed=args.seed,
        out=path,
        n=args.n,
        threads=args.threads,
        overrides={"engine": engine, "pressures": json.dumps(args.pressures)},
        progress=not args.no_progress,
    )
    return path, time.perf_counter() - t0


def force_stats(snap) -> dict:
    """Statistics of the disc-disc force magnitudes normalised by their mean."""
    f = snap.contacts.magnitude("total")
    f = f[f > 0]
    x = f / f.mean()
    above = x[x > 1.0]
    return {
        "contacts": int(f.size),
        "cv": float(x.std()),
        "share_above_mean": float(np.mean(x > 1.0)),
        "share_above_2mean": float(np.mean(x > 2.0)),
        "max_over_mean": float(x.max()),
        # MLE of beta in P(x > 1 + u) ~ exp(-beta u): an exponential tail above the mean
        "tail_rate_above_mean": float(1.0 / np.mean(above - 1.0)) if above.size else math.nan,
    }


def growth_stats(ref, cur) -> dict:
    r = hydrostatic_growth(ref, cur)
    return {
        "p_ref": r.p_ref,
        "dp_over_p": r.dp / r.p_ref,
        "n_persisting": r.n,
        "persisting_fraction": r.match["persisting_fraction_ref"],
        "slope": r.fit.slope,
        "ci": [float(r.fit.ci[0]), float(r.fit.ci[1])],
        "r2": r.fit.r2,
        "verdict": r.verdict,
        "_result": r,
    }


def state_stats(ref, cur) -> dict:
    d = ref.diagnostics
    out = {
        "engine": ref.metadata.get("engine"),
        "n": ref.n_particles,
        "pressure": ref.pressure,
        "porosity": ref.porosity,
        "z": ref.coordination(),
        "z_no_rattlers": ref.coordination(exclude_rattlers=True),
        "rattler_share": float(np.mean(ref.contacts.degree(ref.n_particles) < 2)),
        "sliding_share": float(np.mean(ref.contacts.sliding)) if len(ref.contacts) else 0.0,
        "sigma_xy_over_p": float(ref.stress[0, 1] / ref.pressure),
        "unbalanced_ratio": d.get("unbalanced_ratio"),
        "forces": force_stats(ref),
        "growth": growth_stats(ref, cur),
    }
    if "indeterminacy_r_cold" in d:
        out["indeterminacy"] = {
            k.removeprefix("indeterminacy_"): d[k] for k in d if k.startswith("indeterminacy_")
        }
    return out


def cold_growth(ref, cur) -> dict:
    """Eq. 4 on the pymunk states with both force sets re-solved from cold impulses."""
    from sims.pymunk_engine import PymunkEngine

    cold = [PymunkEngine.from_snapshot(s).resolve() for s in (ref, cur)]
    g = growth_stats(*cold)
    g["forces"] = force_stats(cold[0])
    return g


def _fmt_ci(g):
    return f"{g['slope']:.3f} [{g['ci'][0]:.3f}, {g['ci'][1]:.3f}]"


def table(res: dict) -> str:
    """The comparison as a Markdown table."""
    rows = [
        ("N", lambda s: f"{s['n']}"),
        ("porosity", lambda s: f"{s['porosity']:.4f}"),
        ("z (all discs)", lambda s: f"{s['z']:.3f}"),
        ("z (no rattlers)", lambda s: f"{s['z_no_rattlers']:.3f}"),
        ("rattlers (< 2 contacts)", lambda s: f"{100 * s['rattler_share']:.1f}%"),
        ("sliding contacts", lambda s: f"{100 * s['sliding_share']:.2f}%"),
        ("sigma_xy / p", lambda s: f"{s['sigma_xy_over_p']:.2g}"),
        ("force CV (std/mean)", lambda s: f"{s['forces']['cv']:.3f}"),
        ("share f > <f>", lambda s: f"{100 * s['forces']['share_above_mean']:.1f}%"),
        ("share f > 2<f>", lambda s: f"{100 * s['forces']['share_above_2mean']:.1f}%"),
        ("exp. tail rate above <f>", lambda s: f"{s['forces']['tail_rate_above_mean']:.2f}"),
        ("persisting contacts", lambda s: f"{100 * s['growth']['persisting_fraction']:.1f}%"),
        ("Eq. 4 slope [95% HC3 CI]", lambda s: _fmt_ci(s["growth"])),
        ("Eq. 4 R^2", lambda s: f"{s['growth']['r2']:.3f}"),
    ]
    names = list(res["engines"])
    head = "| quantity | " + " | ".join(names) + " |"
    sep = "|---|" + "---|" * len(names)
    lines = [head, sep]
    for label, fn in rows:
        lines.append(f"| {label} | " + " | ".join(fn(res["engines"][e]) for e in names) + " |")
    pm = res["engines"].get("pymunk")
    if pm is not None and "cold" in pm:
        c = pm["cold"]
        lines.append("")
        ind = pm.get("indeterminacy", {})
        lines.append(
            f"pymunk force indeterminacy at p = {pm['pressure']:.0f} N/m: r(warm, cold) = "
            f"{ind.get('r_cold', float('nan')):.3f}, solver noise / force spread = "
            f"{ind.get('noise', float('nan')):.3f} (vs dp/p = "
            f"{pm['growth']['dp_over_p']:.3f}); Eq. 4 with both states re-solved from cold: "
            f"slope {_fmt_ci(c)}, R^2 = {c['r2']:.3f}."
        )
    return "\n".join(lines)


def figure(res: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from forcenet.plot import growth_scatter, save

    panels = []
    for e, s in res["engines"].items():
        panels.append((f"{e}", s["growth"]["_result"]))
        if "cold" in s:
            panels.append((f"{e}, re-solved from cold", s["cold"]["_result"]))
    fig, axes = plt.subplots(1, len(panels), figsize=(3.6 * len(panels), 3.4), squeeze=False)
    for ax, (title, r) in zip(axes[0], panels):
        growth_scatter(r, ax=ax)
        ax.set_title(f"{title}\nslope {r.fit.slope:.3f}, R$^2$ {r.fit.r2:.2f}", fontsize=9)
    fig.tight_layout()
    save(fig, path)
    plt.close(fig)


def _public(d):
    if isinstance(d, dict):
        return {k: _public(v) for k, v in d.items() if not k.startswith("_")}
    return d


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=1000)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument(
        "--pressures",
        type=float,
        nargs="+",
        default=[10.0, 200.0, 210.0],
        help="hydrostatic states in N/m (first = preparation pressure)",
    )
    ap.add_argument("--engines", nargs="+", default=["dem", "pymunk"], choices=["dem", "pymunk"])
    ap.add_argument("--threads", type=int, default=1, help="numba threads for the DEM")
    ap.add_argument("--out", default="runs/compare")
    ap.add_argument("--reuse", action="store_true", help="analyse existing trajectories")
    ap.add_argument("--no-progress", action="store_true")
    args = ap.parse_args(argv)
    if len(args.pressures) < 3:
        ap.error("--pressures needs the preparation pressure and at least two states")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    res = {
        "protocol": "quick-hydrostatic",
        "seed": args.seed,
        "pressures": args.pressures,
        "engines": {},
    }
    for e in args.engines:
        path, secs = run_engine(e, args, out)
        with forcenet.open(path) as tr:
            ref, cur = tr[len(tr) - 2], tr[len(tr) - 1]
        st = state_stats(ref, cur)
        st["seconds"] = secs
        st["trajectory"] = str(path)
        if e == "pymunk":
            st["cold"] = cold_growth(ref, cur)
        res["engines"][e] = st
        print(
            f"{e}: {secs:.1f} s, porosity {st['porosity']:.4f}, z {st['z']:.3f}, "
            f"Eq. 4 slope {_fmt_ci(st['growth'])}, R^2 {st['growth']['r2']:.3f}",
            flush=True,
        )
    md = table(res)
    print(md)
    (out / "compare.md").write_text(md + "\n")
    figure(res, out / "compare.png")
    with open(out / "compare.json", "w") as fh:
        json.dump(_public(res), fh, indent=2, default=float)
    print(f"wrote {out / 'compare.json'}, {out / 'compare.md'}, {out / 'compare.png'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
