"""All of forcenet's figures: ``f(result, ax=None) -> Axes``.

Plotting never computes statistics: it draws result objects made by the analysis
modules. matplotlib is imported lazily so that ``import forcenet`` stays light.
"""

from __future__ import annotations


def _axes(ax=None, figsize=(3.4, 3.0)):
    """Return ``ax`` or a new single-column-width Axes."""
    import matplotlib.pyplot as plt

    if ax is None:
        _, ax = plt.subplots(figsize=figsize, constrained_layout=True)
    return ax


def save(fig_or_ax, path, dpi: int = 200) -> str:
    """Save the figure holding ``fig_or_ax`` to ``path`` and close it; returns the path."""
    import matplotlib.pyplot as plt

    fig = getattr(fig_or_ax, "figure", fig_or_ax)
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return str(path)


# === growth ===


def _subsample(n, max_points, seed=0):
    import numpy as np

    if n <= max_points:
        return np.arange(n)
    return np.sort(np.random.default_rng(seed).choice(n, max_points, replace=False))


def _one_to_one(ax, lo, hi, label="prediction (slope 1)"):
    ax.plot([lo, hi], [lo, hi], color="k", lw=1.0, zorder=4, label=label)


def _growth_panel(ax, x, y, bins, fit, *, xscale=1.0, max_points=20000, ms=2.0):
    """Scatter of y vs x (both divided by xscale), 1-to-1 line, binned means, fit."""
    import numpy as np

    idx = _subsample(x.size, max_points)
    xs, ys = x[idx] / xscale, y[idx] / xscale
    ax.scatter(
        xs,
        ys,
        s=ms,
        color="0.55",
        alpha=0.35,
        lw=0,
        rasterized=True,
        label=f"persisting contacts (n = {fit.n})",
    )
    lim = (
        np.percentile(np.r_[xs, ys], [0.2, 99.8])
        if xs.size > 50
        else (min(xs.min(), ys.min()), max(xs.max(), ys.max()))
    )
    lo, hi = float(min(lim[0], 0.0)), float(max(lim[1], 0.0))
    pad = 0.04 * (hi - lo)
    lo, hi = lo - pad, hi + pad
    _one_to_one(ax, lo, hi)
    ax.plot(
        [lo, hi],
        [fit.slope * lo, fit.slope * hi],
        color="tab:blue",
        ls="--",
        lw=1.0,
        zorder=4,
        label=f"fit: {fit.slope:.3f} $\\pm$ {fit.halfwidth:.3f} (95% HC3)",
    )
    ax.errorbar(
        bins.x_mean / xscale,
        bins.y_mean / xscale,
        yerr=1.96 * bins.y_se / xscale,
        fmt="s",
        ms=4,
        color="tab:red",
        mec="darkred",
        ecolor="darkred",
        elinewidth=0.9,
        capsize=2,
        zorder=5,
        label="binned means $\\pm$ 1.96 SE",
    )
    ax.set_xlim(lo, hi)
    ax.set_ylim(lo, hi)
    ax.set_aspect("equal", adjustable="box")
    ax.axhline(0, color="0.8", lw=0.5, zorder=0)
    ax.axvline(0, color="0.8", lw=0.5, zorder=0)
    ax.tick_params(labelsize=7)
    return ax


def growth_scatter(result, ax=None, *, max_points: int = 20000):
    """Fig. 2 of the paper: ``df`` vs ``f dp/p`` for a
    :class:`forcenet.growth.GrowthResult`, with the 1-to-1 line of Eq. 4, the
    through-origin fit and the binned means (log-spaced bins of f, 95% error bars)."""
    ax = _axes(ax, figsize=(3.4, 3.4))
    _growth_panel(ax, result.x, result.df, result.bins, result.fit, max_points=max_points)
    q = r"s\,dp/p" if result.level == "particle" else r"f\,dp/p"
    d = "ds" if result.level == "particle" else "df"
    ax.set_xlabel(f"${q}$ (N)", fontsize=8)
    ax.set_ylabel(f"${d}$ (N)", fontsize=8)
    ax.set_title(
        f"p = {result.p_ref / 1e3:.4g} kN/m, dp = {result.dp / 1e3:.3g} kN/m, "
        f"$R^2$ = {result.fit.r2:.3f}",
        fontsize=8,
    )
    ax.legend(fontsize=6, loc="upper left", frameon=False, markerscale=2)
    return ax


def collapse_cloud(result, ax=None, *, inset: bool = True, max_points: int = 30000):
    """Fig. 3 of the paper: ``f/f0`` vs ``p/p0`` of a
    :class:`forcenet.growth.CollapseResult` (cloud of persisting contacts, per-state
    means with 95% error bars, the 1-to-1 line of Eq. 5) and an inset of the
    selected contacts' ``f`` against ``p``."""
    import numpy as np

    ax = _axes(ax, figsize=(3.4, 3.2))
    idx = _subsample(result.p_ratio.size, max_points)
    ax.scatter(
        result.p_ratio[idx],
        result.f_ratio[idx],
        s=1.5,
        color="0.55",
        alpha=0.3,
        lw=0,
        rasterized=True,
        label="persisting contacts",
    )
    pr = np.array([s.p_ratio for s in result.states] + [1.0])
    fm = np.array([s.f_ratio_mean for s in result.states] + [1.0])
    fe = np.array([s.f_ratio_se for s in result.states] + [0.0])
    o = np.argsort(pr)
    lo, hi = min(pr.min(), 1.0), pr.max()
    ax.plot([lo, hi], [lo, hi], color="k", lw=1.0, zorder=4, label="Eq. 5 (1-to-1)")
    ax.errorbar(
        pr[o],
        fm[o],
        yerr=1.96 * fe[o],
        fmt="s",
        ms=3.5,
        color="tab:red",
        mec="darkred",
        ecolor="darkred",
        elinewidth=0.9,
        capsize=2,
        zorder=5,
        label="mean $\\pm$ 1.96 SE",
    )
    top = np.percentile(result.f_ratio, 99.5)
    ax.set_ylim(0, max(top, hi) * 1.05)
    ax.set_xlim(0, hi * 1.03)
    ax.set_xlabel(r"$p/p_0$", fontsize=8)
    ax.set_ylabel(r"$f/f_0$", fontsize=8)
    ax.tick_params(labelsize=7)
    pmin = 100 * result.persisting_fraction_min
    kept = "all contacts persist" if pmin == 100 else rf"persisting $\geq$ {pmin:.4g}% of contacts"
    ax.set_title(f"$p_0$ = {result.p0 / 1e3:.3g} kN/m; {kept}", fontsize=8)
    ax.legend(fontsize=6, loc="lower right", frameon=False, markerscale=2)
    if inset and result.tracked_f.size:
        ins = ax.inset_axes([0.13, 0.58, 0.36, 0.36])
        p = result.tracked_p / 1e3
        o = np.argsort(p)
        for k in range(result.tracked_f.shape[0]):
            line = ins.plot(p[o], result.tracked_f[k, o], "o", ms=1.8)[0]
            ins.plot(
                p[o],
                result.tracked_f0[k] * result.tracked_p[o] / result.p0,
                "-",
                lw=0.7,
                color=line.get_color(),
            )
        ins.set_xlabel("p (kN/m)", fontsize=6, labelpad=1)
        ins.set_ylabel("f (N)", fontsize=6, labelpad=1)
        ins.tick_params(labelsize=5, length=2, pad=1)
        ins.set_xlim(0, p.max() * 1.05)
        ins.set_ylim(0, None)
    return ax


def deviatoric_panels(result, ax=None, *, max_points: int = 20000):
    """Fig. 4 of the paper: for a :class:`forcenet.growth.DeviatoricResult`, one panel
    per principal direction, ``df_i`` vs ``f_i d sigma_i / sigma_i``, both divided by
    ``|d sigma_i|`` (so the decreasing direction lies in the third quadrant).

    ``ax`` may be a pair of Axes; returns the array of the two Axes.
    """
    import matplotlib.pyplot as plt
    import numpy as np

    if ax is None:
        _, ax = plt.subplots(2, 1, figsize=(3.4, 6.2), constrained_layout=True)
    axes = np.atleast_1d(ax)
    for a, d in zip(axes, result.directions):
        _growth_panel(a, d.x, d.df, d.bins, d.fit, xscale=abs(d.dsigma), max_points=max_points)
        sub = d.label if d.label in ("x", "y") else d.label[1:]
        a.set_xlabel(
            f"$f_{sub}\\, d\\sigma_{sub}/(\\sigma_{sub} |d\\sigma_{sub}|)$ (m)", fontsize=8
        )
        a.set_ylabel(f"$df_{sub} / |d\\sigma_{sub}|$ (m)", fontsize=8)
        a.set_title(
            f"{d.label}: $\\sigma$ = {d.sigma / 1e3:.4g} kN/m, $d\\sigma$ = "
            f"{d.dsigma / 1e3:+.3g} kN/m, angle {d.angle_deg:.0f}$^\\circ$",
            fontsize=7.5,
        )
        a.legend(fontsize=6, loc="upper left", frameon=False, markerscale=2)
    return axes


def growth_path_profile(result, ax=None, *, against: str = "auto"):
    """Growth along a path (:class:`forcenet.growth.GrowthPathResult`): slopes with
    95% HC3 intervals for each consecutive pair against p or q/p (top), and the
    shares of sliding contacts and of contact changes (bottom).

    ``against``: ``"p"``, ``"q/p"`` or ``"auto"`` (p for a hydrostatic path, q/p
    for a deviatoric one). ``ax`` may be a pair of Axes; returns both.
    """
    import matplotlib.pyplot as plt
    import numpy as np

    if ax is None:
        _, ax = plt.subplots(
            2,
            1,
            figsize=(3.4, 4.2),
            sharex=True,
            constrained_layout=True,
            gridspec_kw={"height_ratios": [2, 1]},
        )
    top, bot = np.atleast_1d(ax)
    if against == "auto":
        against = "p" if result.kind == "hydrostatic" else "q/p"
    if against not in ("p", "q/p"):
        from forcenet.errors import InputError

        raise InputError(f"against must be 'p', 'q/p' or 'auto', got {against!r}")
    pts = result.points
    xv = np.array([p.p_mid / 1e3 if against == "p" else p.q_over_p_mid for p in pts])
    series = [("Eq. 4 (df/f = dp/p)", [p.eq4 for p in pts], "o", "k")]
    for k, col in zip(range(2), ("tab:blue", "tab:orange")):
        lab = pts[0].eq6[k][0] if pts else f"e{k + 1}"
        series.append((f"Eq. 6, {lab}", [p.eq6[k][2] for p in pts], "s^"[k], col))
    span = (xv.max() - xv.min()) if xv.size > 1 else 1.0
    for n, (label, fits, mk, col) in enumerate(series):
        m = np.array([f is not None for f in fits])
        if not m.any():
            continue
        s = np.array([f.slope for f in fits if f is not None])
        lo = np.array([f.ci[0] for f in fits if f is not None])
        hi = np.array([f.ci[1] for f in fits if f is not None])
        off = (n - 1) * 0.006 * span
        top.errorbar(
            xv[m] + off,
            s,
            yerr=[s - lo, hi - s],
            fmt=mk,
            ms=3.5,
            color=col,
            elinewidth=0.8,
            capsize=1.5,
            label=label,
        )
    top.axhline(1.0, color="k", lw=0.8, ls="--")
    top.set_ylabel("slope (95% HC3 CI)", fontsize=8)
    top.legend(fontsize=6, frameon=False, loc="best")
    top.tick_params(labelsize=7)
    bot.plot(
        xv,
        [100 * p.sliding_share for p in pts],
        "o-",
        ms=3,
        color="tab:red",
        label="sliding (persisting)",
    )
    bot.plot(
        xv,
        [100 * p.change_share for p in pts],
        "s--",
        ms=3,
        color="tab:green",
        label="contact changes",
    )
    shares = [100 * max(p.sliding_share, p.change_share) for p in pts]
    bot.set_ylim(0, max(5.0, 1.15 * max(shares, default=0.0)))
    bot.set_ylabel("share (%)", fontsize=8)
    bot.set_xlabel("p (kN/m)" if against == "p" else "q/p", fontsize=8)
    bot.legend(fontsize=6, frameon=False, loc="best")
    bot.tick_params(labelsize=7)
    return np.array([top, bot])


def elastic_response(comparison, ax=None, *, max_points: int = 20000):
    """The Fig. 2 scatter split into elastic response and rearrangement.

    For a :class:`forcenet.stiffness.IncrementComparison`: the deviation of the DEM
    increment from the preferential-growth line, ``df_sim - rate f``, against the
    deviation the exact linear (elastic) response predicts, ``df_pred - rate f``.
    Points on the 1-to-1 line are scatter that is purely elastic.
    """
    import numpy as np

    ax = _axes(ax, figsize=(3.4, 3.4))
    c = comparison
    x = c.df_pred - c.rate * c.f
    y = c.df_sim - c.rate * c.f
    idx = _subsample(x.size, max_points)
    el = c.elastic[idx]
    ax.scatter(
        x[idx][el],
        y[idx][el],
        s=2.0,
        color="0.45",
        alpha=0.5,
        lw=0,
        rasterized=True,
        label=f"elastic contacts (n = {int(c.elastic.sum())})",
    )
    if (~el).any():
        ax.scatter(
            x[idx][~el],
            y[idx][~el],
            s=5.0,
            color="tab:red",
            alpha=0.8,
            lw=0,
            marker="^",
            label=f"sliding or at the limit (n = {int((~c.elastic).sum())})",
        )
    both = np.r_[x, y]
    lim = np.percentile(both, [0.2, 99.8]) if both.size > 100 else (both.min(), both.max())
    lo, hi = float(lim[0]), float(lim[1])
    pad = 0.05 * (hi - lo) if hi > lo else 1.0
    lo, hi = lo - pad, hi + pad
    _one_to_one(ax, lo, hi, label="scatter purely elastic")
    ax.set_xlim(lo, hi)
    ax.set_ylim(lo, hi)
    ax.set_aspect("equal", adjustable="box")
    ax.axhline(0, color="0.8", lw=0.5, zorder=0)
    ax.axvline(0, color="0.8", lw=0.5, zorder=0)
    hyd = c.which in ("total", "normal")
    sym = "f\\,dp/p" if hyd else "f_i\\,d\\sigma_i/\\sigma_i"
    ax.set_xlabel(f"linear response: ${'df' if hyd else 'df_i'}^{{pred}} - {sym}$ (N)", fontsize=8)
    ax.set_ylabel(f"DEM: ${'df' if hyd else 'df_i'}^{{sim}} - {sym}$ (N)", fontsize=8)
    head = (
        f"p = {c.p / 1e3:.4g} kN/m, dp = {c.dp / 1e3:.3g} kN/m"
        if hyd
        else f"{c.which} component, $d\\sigma_i/\\sigma_i$ = {c.rate:.3g}"
    )
    ax.set_title(
        f"{head}\nelastic share of the scatter {100 * c.elastic_share:.1f}%, $R^2$ = {c.r2:.4f}",
        fontsize=8,
    )
    ax.legend(fontsize=6, loc="upper left", frameon=False, markerscale=2)
    ax.tick_params(labelsize=7)
    return ax


# === tails ===

_TAIL_STYLE = {
    "exponential": ("C3", "-"),
    "power_law": ("C0", "--"),
    "truncated_power_law": ("C2", "-."),
    "lognormal": ("C4", ":"),
    "stretched_exponential": ("C1", (0, (5, 1, 1, 1))),
    "gaussian": ("C5", (0, (1, 1))),
}
_TAIL_LABEL = {
    "exponential": "exponential",
    "power_law": "power law",
    "truncated_power_law": "truncated power law",
    "lognormal": "lognormal",
    "stretched_exponential": "stretched exp.",
    "gaussian": "Gaussian tail",
}


def _tail_xlabel(result):
    return r"$f/\langle f\rangle$" if result.normalised else "f"


def tails_ccdf(result, ax=None, *, scale: str = "loglog", families=None):
    """Empirical CCDF ``P(F >= f)`` with every fitted family overlaid above xmin.

    ``result`` is a :class:`forcenet.tails.TailAnalysis`; ``scale`` is ``"loglog"``
    (power laws are straight) or ``"semilogy"`` (exponentials are straight). The fits
    are conditional on ``f >= xmin`` and drawn scaled by the tail fraction so that
    they continue the empirical curve.
    """
    import numpy as np

    if scale not in ("loglog", "semilogy"):
        raise ValueError(f"scale must be 'loglog' or 'semilogy', got {scale!r}")
    ax = _axes(ax)
    x = result.data
    n = x.size
    ccdf = 1.0 - np.arange(n) / n  # P(F >= x_i)
    ax.step(x, ccdf, where="post", color="0.3", lw=1.0, label=f"data (n = {n})")
    frac = result.n_tail / n
    hi = x[-1]
    grid = (
        np.geomspace(result.xmin, hi, 300)
        if scale == "loglog"
        else np.linspace(result.xmin, hi, 300)
    )
    for name, fit in result.fits.items():
        if families is not None and name not in families:
            continue
        col, ls = _TAIL_STYLE.get(name, ("k", "-"))
        ax.plot(
            grid, frac * fit.sf(grid), color=col, ls=ls, lw=1.3, label=_TAIL_LABEL.get(name, name)
        )
    ax.axvline(result.xmin, color="0.6", lw=0.8, ls=":")
    ax.set_yscale("log")
    ax.set_xscale("log" if scale == "loglog" else "linear")
    ax.set_ylim(0.5 / n, 1.5)
    if scale == "semilogy":
        ax.set_xlim(0, hi * 1.02)
    ax.set_xlabel(_tail_xlabel(result))
    ax.set_ylabel(r"$P(F \geq f)$")
    ax.legend(fontsize=6, frameon=False, loc="lower left")
    return ax


def tails_pdf(result, ax=None, *, bins: int = 60, families=None):
    """``P(f/<f>)`` on semi-log axes, as in the granular literature (Mueth et al. 1998).

    Histogram density of all the data with the fitted densities above xmin, each
    scaled by the tail fraction.
    """
    import numpy as np

    ax = _axes(ax)
    x = result.data
    n = x.size
    h, edges = np.histogram(x, bins=bins, range=(0.0, float(x[-1])))
    width = np.diff(edges)
    dens = h / (n * width)
    mid = 0.5 * (edges[1:] + edges[:-1])
    ok = h > 0
    ax.errorbar(
        mid[ok],
        dens[ok],
        yerr=np.sqrt(h[ok]) / (n * width[ok]),
        fmt="o",
        ms=2.5,
        color="0.25",
        lw=0.6,
        label="data",
    )
    frac = result.n_tail / n
    grid = np.linspace(result.xmin, float(x[-1]), 300)
    for name, fit in result.fits.items():
        if families is not None and name not in families:
            continue
        col, ls = _TAIL_STYLE.get(name, ("k", "-"))
        ax.plot(
            grid, frac * fit.pdf(grid), color=col, ls=ls, lw=1.2, label=_TAIL_LABEL.get(name, name)
        )
    ax.axvline(result.xmin, color="0.6", lw=0.8, ls=":")
    ax.set_yscale("log")
    ax.set_ylim(0.3 / (n * width.mean()), dens.max() * 3)
    ax.set_xlim(0, float(x[-1]) * 1.02)
    ax.set_xlabel(_tail_xlabel(result))
    ax.set_ylabel(r"$P(f/\langle f\rangle)$" if result.normalised else "P(f)")
    ax.legend(fontsize=6, frameon=False, loc="upper right")
    return ax


def tails_figure(result):
    """Three panels: CCDF log-log, CCDF semi-log, ``P(f/<f>)``; returns the Figure."""
    import matplotlib.pyplot as plt

    fig, axs = plt.subplots(1, 3, figsize=(10.2, 3.3), constrained_layout=True)
    tails_ccdf(result, axs[0], scale="loglog")
    tails_ccdf(result, axs[1], scale="semilogy")
    tails_pdf(result, axs[2])
    best = result.best()
    fig.suptitle(f"force tail above xmin = {result.xmin:.3g}: best = {best}", fontsize=9)
    return fig


# === network ===
# (the force-network picture of a snapshot is ``force_network`` in the report section)


def _labelled(items, kind):
    """dict label -> result, from a result, a dict or a list of (label, result)."""
    if isinstance(items, dict):
        return list(items.items())
    if isinstance(items, (list, tuple)) and items and isinstance(items[0], tuple):
        return list(items)
    if isinstance(items, (list, tuple)):
        return [(getattr(r, "name", f"{kind} {k}"), r) for k, r in enumerate(items)]
    return [(getattr(items, "name", kind), items)]


def degree_distributions(dists, ax=None, *, ccdf: bool = True, loglog: bool = True):
    """Degree distributions (``P(K >= k)`` or ``P(k)``) of one or several graphs.

    ``dists``: a DegreeDistribution, a dict label -> DegreeDistribution, or a list
    of (label, DegreeDistribution).
    """
    import numpy as np

    ax = _axes(ax)
    for label, d in _labelled(dists, "graph"):
        y = d.ccdf() if ccdf else d.pk
        ok = (y > 0) & (d.k > 0 if loglog else True)
        ax.plot(d.k[ok], y[ok], marker="o", ms=2.5, lw=0.8, label=f"{label} (<k> = {d.mean:.2f})")
    if loglog:
        ax.set_xscale("log")
        ax.set_yscale("log")
    ax.set_xlabel("degree k")
    ax.set_ylabel(r"$P(K \geq k)$" if ccdf else r"$P(k)$")
    ax.legend(fontsize=6, frameon=False)
    del np
    return ax


def _plain_log_ticks(ax, x, integer=False):
    """Readable ticks on a log x axis spanning less than about two decades."""
    import numpy as np
    from matplotlib.ticker import NullFormatter, ScalarFormatter

    x = np.asarray(x, float)
    x = x[x > 0]
    if x.size and x.max() / x.min() < 60:
        if integer:
            ticks = np.unique(np.round(np.geomspace(x.min(), x.max(), 6)))
        else:
            ticks = np.unique(np.round(np.geomspace(x.min(), x.max(), 5), 2))
        ax.set_xticks(ticks)
        ax.xaxis.set_major_formatter(ScalarFormatter())
        ax.xaxis.set_minor_formatter(NullFormatter())


def attachment_kernel(
    estimate, fit=None, ax=None, *, label: str | None = None, color=None, cumulative: bool = False
):
    """A nonparametric attachment kernel (points) with the ML power law (line).

    Parameters
    ----------
    estimate : KernelEstimate
        From :func:`forcenet.attachment.jnb_kernel` or ``newman_kernel``.
    fit : KernelFit, optional
        ML fit; drawn as ``A ~ x^alpha`` through the event-weighted centre of the
        points, with its interval in the legend.
    cumulative : bool
        Plot JNB's cumulative ``kappa(x)`` instead of ``A(x)``.
    """
    import numpy as np

    ax = _axes(ax)
    y = estimate.cumulative if cumulative else estimate.A
    ok = (estimate.events > 0) & np.isfinite(y) & (y > 0) & (estimate.x > 0)
    lab = label or estimate.method
    pts = ax.plot(
        estimate.x[ok],
        y[ok],
        "o",
        ms=3,
        color=color,
        label=f"{lab}: {estimate.method.split(' (')[0]}",
    )[0]
    if fit is not None and ok.sum() >= 2 and not cumulative:
        w = estimate.events[ok]
        lx = np.log(estimate.x[ok])
        ly = np.log(y[ok])
        cx = float(np.average(lx, weights=w))
        cy = float(np.average(ly - fit.alpha * lx, weights=w)) + fit.alpha * cx
        xx = np.exp(np.linspace(lx.min(), lx.max(), 50))
        ax.plot(
            xx,
            np.exp(cy + fit.alpha * (np.log(xx) - cx)),
            "-",
            lw=1.0,
            color=pts.get_color(),
            label=rf"ML $\alpha$ = {fit.alpha:.2f} [{fit.ci[0]:.2f}, {fit.ci[1]:.2f}]",
        )
    ax.set_xscale("log")
    ax.set_yscale("log")
    _plain_log_ticks(ax, estimate.x[ok], integer=estimate.by == "degree")
    var = "k" if estimate.by == "degree" else r"s / \langle s \rangle"
    ax.set_xlabel(f"${var}$")
    ax.set_ylabel(r"$\kappa$" if cumulative else f"$A({var})$ (relative)")
    ax.legend(fontsize=6, frameon=False)
    return ax


def heterogeneity_curves(curves, ax=None, *, stat: str = "gini"):
    """Gini (or CV) of normalised values against the relative load, per system."""
    ax = _axes(ax)
    span = 1.0
    for label, c in _labelled(curves, "series"):
        y = c.gini if stat == "gini" else c.cv
        ax.plot(c.relative_load, y, marker="o", ms=2.5, lw=1.0, label=label)
        span = max(span, float(c.relative_load.max() / max(c.relative_load.min(), 1e-300)))
    if span > 10:
        ax.set_xscale("log")
    ax.set_xlabel("relative load (load / initial load)")
    ax.set_ylabel("Gini of v / <v>" if stat == "gini" else "CV of v / <v>")
    ax.legend(fontsize=6, frameon=False)
    return ax


def persistence_curve(curve, ax=None):
    """Share of contacts still present after a lag (a PersistenceCurve)."""
    ax = _axes(ax)
    ax.plot(curve.lag, curve.fraction, marker="o", ms=3)
    ax.set_xlabel("lag (frames)")
    ax.set_ylabel("persisting share of contacts")
    ax.set_ylim(0, 1.02)
    return ax


def force_chain_picture(snapshot, chains, ax=None, *, color: str = "C0", width: float = 2.0):
    """Force chains (a ForceChains result) drawn over the force network of a snapshot.

    The force network is ``force_network`` (report section); chain links are drawn
    on top in ``color`` through the periodic image each contact uses.
    """
    import numpy as np
    from matplotlib.collections import LineCollection

    ax = force_network(snapshot, ax=ax, particles=False)
    c = snapshot.contacts
    e = np.asarray(chains.links, dtype=np.int64)
    a = snapshot.positions[c.i[e]]
    b = a + c.branch[e]
    bj = snapshot.positions[c.j[e]]
    seg = np.concatenate([np.stack([a, b], 1), np.stack([bj - c.branch[e], bj], 1)])
    ax.add_collection(
        LineCollection(seg, colors=color, linewidths=width, alpha=0.8, capstyle="round")
    )
    ax.set_title(
        f"{len(chains.chains)} force chains (Peters et al. 2005), "
        f"{100 * chains.fraction:.0f}% of particles",
        fontsize=9,
    )
    return ax


def kernel_exponents(table, ax=None, *, column: str = "alpha_k"):
    """ML attachment exponents with intervals, one row per system of a ComparisonTable."""
    import numpy as np

    ax = _axes(ax, figsize=(4.2, 3.0))
    rows = [r for r in table.rows if r.get(column) is not None]
    y = np.arange(len(rows))
    a = np.array([r[column] for r in rows])
    ci = np.array([r[column + "_ci"] for r in rows])
    ax.errorbar(a, y, xerr=[a - ci[:, 0], ci[:, 1] - a], fmt="o", ms=4, capsize=2)
    ax.axvline(1.0, color="0.5", lw=0.8, ls="--")
    ax.axvline(0.0, color="0.8", lw=0.8, ls=":")
    ax.set_yticks(y)
    ax.set_yticklabels([r["system"] for r in rows], fontsize=7)
    ax.invert_yaxis()
    ax.set_xlabel(
        r"attachment exponent $\alpha$ (" + ("degree" if column == "alpha_k" else "strength") + ")"
    )
    return ax


# === report ===


def force_network(
    snapshot,
    ax=None,
    *,
    which: str = "total",
    cmap: str = "inferno_r",
    max_width: float | None = None,
    particles: bool = True,
):
    """Force-network picture of one state, in the manner of a photoelastic image.

    Each contact is drawn as a segment between the two disc centres (through the
    periodic image it uses; segments crossing the cell edge are drawn on both
    sides), with line width and colour proportional to ``|f| / <|f|>``.

    Parameters
    ----------
    snapshot : forcenet.Snapshot
    ax : matplotlib Axes, optional
    which : {"total", "normal"}
        Force magnitude drawn.
    cmap : str
        Colour map of ``|f| / <|f|>`` (dark = strong).
    max_width : float, points, optional
        Line width of the strongest contact (default 3 for N <= 1500, thinner for
        larger packings so that the chains stay distinct).
    particles : bool
        Outline the discs (thin grey) for N up to 20 000.
    """
    import matplotlib.pyplot as plt
    import numpy as np
    from matplotlib.collections import EllipseCollection, LineCollection
    from matplotlib.colors import Normalize

    s = snapshot
    box = s.box
    w_in = 4.6 if s.n_particles <= 2000 else 6.4
    ax = _axes(ax, figsize=(w_in, w_in * box.Ly / box.Lx + 0.4))
    if max_width is None:
        max_width = 3.0 * min(1.0, (1500.0 / max(s.n_particles, 1)) ** 0.5 * w_in / 4.6)
    c = s.contacts
    f = c.magnitude(which)
    mean = float(f.mean()) if len(f) else 1.0
    w = f / mean if mean > 0 else f
    a = s.positions[c.i]
    b = a + c.branch
    # The same segment seen from j's side, for contacts crossing the cell edge.
    bj = s.positions[c.j]
    aj = bj - c.branch
    cross = np.any(np.abs(b - bj) > 1e-12 * max(box.Lx, box.Ly), axis=1)
    seg = np.concatenate([np.stack([a, b], 1), np.stack([aj[cross], bj[cross]], 1)])
    ww = np.concatenate([w, w[cross]])
    order = np.argsort(ww)  # strong chains on top
    wmax = float(np.quantile(ww, 0.995)) if ww.size else 1.0
    norm = Normalize(0.0, max(wmax, 1e-12))
    if particles and s.n_particles <= 20_000:
        d = 2 * s.radii
        ax.add_collection(
            EllipseCollection(
                d,
                d,
                np.zeros_like(d),
                units="x",
                offsets=s.positions,
                offset_transform=ax.transData,
                facecolors="none",
                edgecolors="0.75",
                linewidths=0.25,
            )
        )
    # width grows faster than linearly so the strong chains stand out, as in a
    # photoelastic picture
    lc = LineCollection(
        seg[order],
        linewidths=0.1 + max_width * np.clip(ww[order] / wmax, 0, 1) ** 1.5,
        cmap=cmap,
        norm=norm,
        capstyle="round",
    )
    lc.set_array(ww[order])
    ax.add_collection(lc)
    hx, hy = box.Lx / 2, box.Ly / 2
    ax.plot(
        [-hx, hx, hx + box.xy * box.Ly, -hx + box.xy * box.Ly, -hx],
        [-hy, -hy, hy, hy, -hy],
        color="k",
        lw=0.6,
    )
    ax.set_xlim(-hx - 0.02 * box.Lx, hx + 0.02 * box.Lx + max(box.xy * box.Ly, 0))
    ax.set_ylim(-hy - 0.02 * box.Ly, hy + 0.02 * box.Ly)
    ax.set_aspect("equal")
    ax.set_xticks([])
    ax.set_yticks([])
    for sp in ax.spines.values():
        sp.set_visible(False)
    cb = plt.colorbar(lc, ax=ax, fraction=0.046, pad=0.02, shrink=0.8)
    cb.set_label(
        r"$|f| \,/\, \langle |f| \rangle$"
        if which == "total"
        else r"$f_n \,/\, \langle f_n \rangle$"
    )
    ax.set_title(
        f"N = {s.n_particles}, {len(c)} contacts, p = {s.pressure / 1e3:.3g} kN/m", fontsize=9
    )
    return ax


def report_states(run: dict, ax=None):
    """Loading path of a report's run section, with its equilibrium diagnostics.

    ``run`` is the ``run`` dict of a report (``report.json["run"]``). Top: measured
    sigma_xx and sigma_yy (kN/m) per frame, log scale when they span more than a
    factor 20, equilibrium misses marked. Bottom (only when ``ax`` is None and the
    frames record it): the unbalanced-force ratio per frame against the criterion.
    ``ax`` may be one Axes (top panel only) or a pair; returns the Axes array.
    """
    import matplotlib.pyplot as plt
    import numpy as np

    st = run["states"]
    ub = np.array(
        [np.nan if r["unbalanced_ratio"] is None else r["unbalanced_ratio"] for r in st],
        dtype=float,
    )
    if ax is None:
        if np.isfinite(ub).any():
            _, ax = plt.subplots(
                2,
                1,
                figsize=(3.6, 4.0),
                sharex=True,
                constrained_layout=True,
                gridspec_kw={"height_ratios": [3, 2]},
            )
        else:
            _, ax = plt.subplots(figsize=(3.6, 2.6), constrained_layout=True)
    axes = np.atleast_1d(ax)
    top = axes[0]
    k = np.array([r["frame"] for r in st])
    sx = np.array([np.nan if r["sigma_xx"] is None else r["sigma_xx"] for r in st]) / 1e3
    sy = np.array([np.nan if r["sigma_yy"] is None else r["sigma_yy"] for r in st]) / 1e3
    top.plot(k, sx, "o-", ms=3, label=r"$\sigma_{xx}$")
    top.plot(k, sy, "s--", ms=3, label=r"$\sigma_{yy}$")
    pos = np.r_[sx, sy]
    pos = pos[np.isfinite(pos) & (pos > 0)]
    if pos.size and pos.max() / pos.min() > 20:
        top.set_yscale("log")
    miss = np.array([r["equilibrium_reached"] is False for r in st])
    if miss.any():
        top.plot(k[miss], sy[miss], "x", color="red", ms=7, label="equilibrium not reached")
    top.set_ylabel("measured stress (kN/m)", fontsize=8)
    top.legend(fontsize=7, frameon=False)
    top.tick_params(labelsize=7)
    if len(axes) > 1:
        bot = axes[1]
        bot.semilogy(k, ub, "o-", ms=3, color="0.3", label="unbalanced-force ratio")
        lim = (run.get("equilibrium_criterion") or {}).get("unbalanced_ratio")
        if lim is not None:
            bot.axhline(lim, color="tab:red", ls="--", lw=0.9, label=f"criterion {lim:g}")
        from matplotlib.ticker import NullFormatter

        bot.set_ylabel("unbalanced ratio", fontsize=8)
        bot.legend(fontsize=6, frameon=False)
        # span at least a decade below the criterion so two decades are labelled
        top_v = np.nanmax(np.r_[ub, lim if lim is not None else np.nan])
        bot.set_ylim(min(np.nanmin(ub), top_v / 10) / 1.5, top_v * 1.5)
        bot.yaxis.set_minor_formatter(NullFormatter())
        bot.tick_params(which="both", labelsize=7)
    axes[-1].set_xlabel("frame", fontsize=8)
    return axes


# === ensemble ===


def forest(result, ax=None):
    """Forest plot of a :class:`forcenet.ensemble.PooledResult`.

    One row per member (estimate with its 95% normal interval, marker area by
    random-effects weight), the pooled estimate with its CI as a diamond, and the
    prediction as a dashed line.
    """
    import numpy as np
    from scipy import stats

    m = result.members
    k = len(m)
    ax = _axes(ax, figsize=(3.4, 0.9 + 0.28 * (k + 2)))
    z = stats.norm.ppf(1 - result.alpha / 2)
    ys = np.arange(k, 0, -1) + 1.0
    est = np.array([r["estimate"] for r in m])
    err = z * np.array([r["se"] for r in m])
    w = np.array([r["weight"] for r in m])
    ax.errorbar(est, ys, xerr=err, fmt="none", ecolor="0.3", elinewidth=1, capsize=2)
    ax.scatter(est, ys, s=20 + 200 * w / w.max(), marker="s", color="tab:blue", zorder=3)
    lo, hi = result.ci
    ax.fill(
        [lo, result.estimate, hi, result.estimate],
        [0.5, 0.8, 0.5, 0.2],
        color="tab:red",
        zorder=3,
        label="pooled (random effects)",
    )
    if result.prediction is not None:
        ax.axvline(result.prediction, color="k", ls="--", lw=0.8, label="prediction")
    ax.set_yticks(list(ys) + [0.5])
    ax.set_yticklabels([r["name"] for r in m] + ["pooled"], fontsize=7)
    ax.set_xlabel(result.name)
    ax.set_title(f"I$^2$ = {100 * result.i2:.0f}%, k = {k}", fontsize=8)
    ax.legend(fontsize=6, loc="best", frameon=False)
    return ax
