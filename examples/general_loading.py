"""General loading directions over an ensemble of seeds: principal axes rotating at fixed
p and q, and a closed hydrostatic load-unload cycle, analysed with the stress-scaling map
f1 = M f0.

Runs, for every seed, the presets ``quick-rotation`` (the quick-isobaric sample ramped to
q/p = 0.1, then its principal axes rotated by 90 degrees in 5-degree steps) and
``quick-cycle`` (the quick-isobaric sample taken 1 -> 1.1 -> 1 kN/m in 5 + 5 hydrostatic
steps), then :func:`forcenet.growth.tensor_growth_path` over every consecutive pair: the
growth profile along the path, Eq. 4 on loading and on unloading (dp < 0), and Eq. 6 in
the principal frame that rotates with the stress. Across seeds:

- per pair, the slopes are pooled with :func:`forcenet.pooling.pool` (random effects,
  HKSJ interval on k - 1 degrees of freedom; each member's standard error from its
  contact-clustered 95% CI);
- per seed, the mean slope of the rotation pairs, of the loading pairs and of the
  unloading pairs of the cycle are pooled the same way (their standard error from the
  per-pair CIs, pairs taken as independent), and the unloading - loading difference
  is given with a t interval over the seeds.

Usage::

    python examples/general_loading.py --out runs/general-loading --seeds 1 2 3 4 [--n 1000]

Writes ``seed<S>/rotation.gsd``, ``seed<S>/cycle.gsd``, ``general_loading.json`` (every
pair of every seed, the per-pair pooled slopes, the summary rows) and
``general_loading.png`` into ``--out``; reruns reuse finished trajectories (a run killed
midway resumes from its checkpoint).
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import numpy as np
from scipy import stats

PRESETS = (("rotation", "quick-rotation"), ("cycle", "quick-cycle"))


def _simulate(preset: str, out: Path, seed: int, n: int | None) -> Path:
    """Run ``preset`` for ``seed`` into ``out`` unless a finished run is there."""
    from sims.presets import run_preset

    out.mkdir(parents=True, exist_ok=True)
    traj = out / f"{preset.removeprefix('quick-')}.gsd"
    done = out / f".{traj.name}.done"
    if not done.exists():
        run_preset(preset, seed=seed, out=traj, n=n, resume=True, progress=True)
        done.write_text("done\n")
    return traj


def _tested(res) -> list:
    """The pairs of a path result that carry a slope, ramp pairs excluded."""
    return [p for p in res.points if p.slope is not None and p.stage != "isobaric-ramp"]


def _se(point) -> float:
    from forcenet.pooling import se_from_ci

    return se_from_ci(point.ci)


def _pool_pairs(per_seed: dict, seeds: list[int]) -> list[dict]:
    """Per pair index: the slopes of all seeds pooled (random effects)."""
    from forcenet.pooling import pool

    counts = {len(_tested(per_seed[s])) for s in seeds}
    if len(counts) != 1:
        raise SystemExit(f"the seeds tested different numbers of pairs: {sorted(counts)}")
    rows = []
    for k in range(counts.pop()):
        pts = [_tested(per_seed[s])[k] for s in seeds]
        r = pool(
            [p.slope for p in pts],
            [_se(p) for p in pts],
            names=[f"seed{s}" for s in seeds],
            name=f"pair{k}",
            prediction=1.0,
        )
        rows.append(
            {
                "pair": k,
                "stage": pts[0].stage,
                "rotation_deg": float(np.mean([p.rotation_deg for p in pts])),
                "p_after": float(np.mean([p.p * (1 + p.dp_over_p) for p in pts])),
                "dp_over_p": float(np.mean([p.dp_over_p for p in pts])),
                "estimate": r.estimate,
                "ci": list(r.ci),
                "i2": r.i2,
                "k": r.k,
                "axis_slopes_mean": [float(np.mean([p.slopes[a] for p in pts])) for a in (0, 1)],
                "seed_slopes": [p.slope for p in pts],
            }
        )
    return rows


def _seed_mean(points) -> tuple[float, float]:
    """Mean slope of a group of pairs and its standard error (pairs independent)."""
    ses = np.array([_se(p) for p in points])
    return float(np.mean([p.slope for p in points])), float(math.sqrt(np.sum(ses**2)) / len(ses))


def _groups(name: str, res) -> dict:
    """The pair groups summarised per seed: all rotation pairs; cycle loading/unloading."""
    pts = _tested(res)
    if name == "rotation":
        return {"rotation": pts}
    return {
        "cycle loading (dp > 0)": [p for p in pts if p.dp_over_p > 0],
        "cycle unloading (dp < 0)": [p for p in pts if p.dp_over_p < 0],
    }


def _summary(per_seed: dict, seeds: list[int]) -> list[dict]:
    """Group means pooled over seeds, and the unloading - loading difference."""
    from forcenet.pooling import pool

    rows, means = [], {}
    for name in per_seed:
        for group in _groups(name, per_seed[name][seeds[0]]):
            ms = [_seed_mean(_groups(name, per_seed[name][s])[group]) for s in seeds]
            means[group] = np.array([m for m, _ in ms])
            r = pool([m for m, _ in ms], [s for _, s in ms], name=group, prediction=1.0)
            rows.append(
                {
                    "group": group,
                    "estimate": r.estimate,
                    "ci": list(r.ci),
                    "k": r.k,
                    "i2": r.i2,
                    "seed_means": [m for m, _ in ms],
                }
            )
    if "cycle loading (dp > 0)" in means:
        d = means["cycle unloading (dp < 0)"] - means["cycle loading (dp > 0)"]
        rows.append(_t_row("cycle unloading - loading", d))
        # The null a hysteresis claim must beat: the slope is a property of the reference
        # state and rises with its p. An unloading pair takes the higher-p state of its
        # interval as reference, a loading pair the lower one, so a p-dependent slope
        # alone separates them by (dslope/dp) x step. Per seed: the loading slopes'
        # straight line in p_ref, evaluated at each unloading pair's p_ref; the mean
        # residual of the unloading pairs is the part no p-dependence explains.
        beyond, gradient = [], []
        for sd in seeds:
            grp = _groups("cycle", per_seed["cycle"][sd])
            load, unload = grp["cycle loading (dp > 0)"], grp["cycle unloading (dp < 0)"]
            b1, b0 = np.polyfit([p.p for p in load], [p.slope for p in load], 1)  # p: reference p
            gradient.append(b1 * 1000.0)  # per kN/m
            beyond.append(float(np.mean([p.slope - (b0 + b1 * p.p) for p in unload])))
        rows.append(_t_row("cycle loading slope gradient in p_ref (per kN/m)", np.array(gradient)))
        rows.append(
            _t_row("cycle unloading - loading beyond a p-dependent slope", np.array(beyond))
        )
    return rows


def _t_row(group: str, d: np.ndarray) -> dict:
    """Mean over seeds with its t interval (k - 1 dof)."""
    half = stats.t.ppf(0.975, len(d) - 1) * d.std(ddof=1) / math.sqrt(len(d))
    return {
        "group": group,
        "estimate": float(d.mean()),
        "ci": [float(d.mean() - half), float(d.mean() + half)],
        "k": len(d),
        "i2": None,
        "seed_means": d.tolist(),
    }


def _figure(pairs: dict, path: Path) -> None:
    """Per-pair pooled slope with its CI band and the seeds' slopes, one panel per path."""
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(8.0, 3.2), constrained_layout=True)
    for ax, (name, rows) in zip(axes, pairs.items()):
        xs = np.arange(len(rows))
        est = np.array([r["estimate"] for r in rows])
        lo, hi = (np.array([r["ci"][j] for r in rows]) for j in (0, 1))
        for j in range(len(rows[0]["seed_slopes"])):
            ax.plot(
                xs,
                [r["seed_slopes"][j] for r in rows],
                ".",
                color="0.6",
                ms=3,
                label="one seed" if j == 0 else None,
            )
        ax.fill_between(xs, lo, hi, alpha=0.3, label="pooled 95% CI")
        ax.plot(xs, est, "o-", ms=3, label="pooled over seeds")
        ax.axhline(1.0, color="k", ls="--", lw=0.8)
        ax.set_xticks(xs)
        if name == "rotation":
            ax.set_xticklabels([f"{5 * (k + 1)}" for k in xs], fontsize=6)
            ax.set_xlabel("principal axes rotated to (deg)")
        else:
            ax.set_xticklabels([f"{r['p_after']:.0f}" for r in rows], fontsize=6, rotation=45)
            ax.set_xlabel("p after the increment (N/m); load then unload")
        ax.set_ylabel("slope of df on (M - I) f")
        ax.set_title(f"{name} ({rows[0]['k']} seeds)", fontsize=9)
        ax.legend(fontsize=6)
    fig.savefig(path, dpi=160)
    plt.close(fig)


def main(argv=None) -> int:
    from forcenet import growth
    from forcenet import open as fopen

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", required=True)
    ap.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3, 4])
    ap.add_argument("--n", type=int, default=None)
    a = ap.parse_args(argv)
    if len(set(a.seeds)) < 2:
        ap.error(f"--seeds needs at least two different seeds to pool, got {a.seeds}")
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    per_seed = {name: {} for name, _ in PRESETS}
    doc = {"seeds": a.seeds, "n": a.n, "per_seed": {}}
    for s in a.seeds:
        for name, preset in PRESETS:
            traj = _simulate(preset, out / f"seed{s}", s, a.n)
            with fopen(traj) as t:
                frames = list(t)
            res = growth.tensor_growth_path(frames, start=0)
            per_seed[name][s] = res
            doc["per_seed"][f"{name}/seed{s}"] = res.to_dict()
    pairs = {name: _pool_pairs(per_seed[name], a.seeds) for name in per_seed}
    doc["pooled_pairs"] = pairs
    doc["summary"] = _summary(per_seed, a.seeds)
    for r in doc["summary"]:
        lo, hi = r["ci"]
        print(f"{r['group']:28s} {r['estimate']:.3f} [{lo:.3f}, {hi:.3f}]  (k = {r['k']})")
    (out / "general_loading.json").write_text(json.dumps(doc, indent=2) + "\n")
    _figure(pairs, out / "general_loading.png")
    print(f"wrote {out / 'general_loading.json'} and {out / 'general_loading.png'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
