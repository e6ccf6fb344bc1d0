"""Ensemble report: the pooled tests of :mod:`forcenet.pooling` as Markdown, JSON and
forest plots.
"""

from __future__ import annotations

import json

from forcenet import plot
from forcenet._safeio import atomic_open, atomic_path, make_dirs

__all__ = ["pooled_markdown", "write_pooled"]


def pooled_markdown(pooled, *, title: str = "Ensemble: pooled tests") -> str:
    """Markdown table (and per-test member rows) of a list of PooledResult.

    Parameters
    ----------
    pooled : sequence of forcenet.pooling.PooledResult
        Of :func:`forcenet.pooling.pool_tests`.
    title : str
        Heading of the page.

    Returns
    -------
    str
        Markdown.
    """
    lines = [
        f"# {title}",
        "",
        "Random-effects pooling of each test over the ensemble members "
        "(tau^2 by Paule-Mandel, HKSJ t interval on k - 1 degrees of freedom).",
        "",
        "| test | k | pooled estimate | 95% CI | prediction | tau^2 | I^2 | Q p-value | verdict |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for r in pooled:
        pred = "-" if r.prediction is None else f"{r.prediction:g}"
        d = _digits(r)
        lines.append(
            f"| {r.name} | {r.k} | {r.estimate:.{d}g} | [{r.ci[0]:.{d}g}, {r.ci[1]:.{d}g}] "
            f"| {pred} | {r.tau2:.3g} | {100 * r.i2:.0f}% | {r.q_pvalue:.3g} "
            f"| {_verdict(r, d)} |"
        )
    for r in pooled:
        lines += [
            "",
            f"## {r.name}",
            "",
            f"![forest plot](forest_{r.name}.png)",
            "",
            "| member | estimate | SE | weight |",
            "|---|---|---|---|",
        ]
        lines += [
            f"| {m['name']} | {m['estimate']:.4g} | {m['se']:.3g} | {m['weight']:.3f} |"
            for m in r.members
        ]
    return "\n".join(lines) + "\n"


def _digits(r, least: int = 4, most: int = 12) -> int:
    """Significant digits that show what the verdict says: the CI's bounds apart from
    each other and from the estimate, and, for a CI that excludes the prediction, both
    bounds on the same side of it as printed (no "1 [1, 1] differs from 1")."""

    def shown(x, d):
        return float(f"{x:.{d}g}")

    lo, hi, est, pred = r.ci[0], r.ci[1], r.estimate, r.prediction
    for d in range(least, most + 1):
        a, b, e = shown(lo, d), shown(hi, d), shown(est, d)
        if lo != hi and a == b:
            continue
        if (lo != est and a == e) or (hi != est and b == e):
            continue
        if pred is not None and not (lo <= pred <= hi) and a <= pred <= b:
            continue
        return d
    return most


def _verdict(r, d: int) -> str:
    """The pooled verdict with its interval printed to ``d`` significant digits."""
    if r.prediction is None or r.ci[0] <= r.prediction <= r.ci[1]:
        return r.verdict
    return (
        f"differs from {r.prediction:g} at {100 * (1 - r.alpha):.0f}% "
        f"(CI [{r.ci[0]:.{d}g}, {r.ci[1]:.{d}g}])"
    )


def write_pooled(pooled, out_dir, *, figures: bool = True) -> dict:
    """Write ``ensemble.md``, ``ensemble.json`` and ``forest_<test>.png`` into ``out_dir``.

    Files are written under temporary names and renamed, so a crash leaves no
    half-written report. Returns ``{"markdown": path, "json": path, "figures": [...]}``.

    Parameters
    ----------
    pooled : sequence of forcenet.pooling.PooledResult
        Of :func:`forcenet.pooling.pool_tests`.
    out_dir : str or os.PathLike
        Output directory (created if missing).
    figures : bool
        Also draw a forest plot per test.

    Returns
    -------
    dict
        ``{'markdown': path, 'json': path, 'figures': [paths]}``.
    """
    out = make_dirs(out_dir)
    figs = []
    if figures:
        for r in pooled:
            p = out / f"forest_{r.name}.png"
            with atomic_path(p) as tmp:  # a fresh temporary name, never through a link
                plot.save(plot.forest(r), tmp)
            figs.append(str(p))
    doc = {"schema": "forcenet-ensemble/1", "pooled": [r.to_dict() for r in pooled]}
    for name, text in (
        ("ensemble.json", json.dumps(doc, indent=2)),
        ("ensemble.md", pooled_markdown(pooled)),
    ):
        with atomic_open(out / name) as fh:
            fh.write(text)
    return {
        "markdown": str(out / "ensemble.md"),
        "json": str(out / "ensemble.json"),
        "figures": figs,
    }
