"""Figures of the growth tests: Eq. 4 scatter, Eq. 5 collapse, Eq. 6 panels, growth
along a path, the elastic-response comparison.
"""

from __future__ import annotations

from forcenet.plot._common import _axes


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
    through-origin fit and the binned means (log-spaced bins of f, 95% error bars).

    Parameters
    ----------
    result : forcenet.growth.GrowthResult
        Of :func:`forcenet.growth.hydrostatic_growth` (or ``strength_growth``).
    ax : matplotlib.axes.Axes, optional
        Axes to draw into; a new single-column figure when None.
    max_points : int
        At most this many points of the scatter are drawn (a seeded random subset); the
        fit and the binned means always use every contact.

    Returns
    -------
    matplotlib.axes.Axes
        The Axes drawn into.
    """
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
    selected contacts' ``f`` against ``p``.

    Parameters
    ----------
    result : forcenet.growth.CollapseResult
        Of :func:`forcenet.growth.collapse`.
    ax : matplotlib.axes.Axes, optional
        Axes to draw into; a new single-column figure when None.
    inset : bool
        Draw the inset of the selected contacts' force against the pressure (N, N/m).
    max_points : int
        At most this many points of the scatter are drawn (a seeded random subset); the
        fit and the binned means always use every contact.

    Returns
    -------
    matplotlib.axes.Axes
        The Axes drawn into.
    """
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

    Parameters
    ----------
    result : forcenet.growth.DeviatoricResult
        Of :func:`forcenet.growth.deviatoric_growth`.
    ax : sequence of two matplotlib.axes.Axes, optional
        The two panels; a new two-panel figure when None.
    max_points : int
        At most this many points of the scatter are drawn (a seeded random subset); the
        fit and the binned means always use every contact.

    Returns
    -------
    ndarray of matplotlib.axes.Axes
        The two panels.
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

    Parameters
    ----------
    result : forcenet.growth.GrowthPathResult
        Of :func:`forcenet.growth.growth_path`.
    ax : sequence of two matplotlib.axes.Axes, optional
        Top (slopes) and bottom (shares) panels; a new figure when None.
    against : {'auto', 'p', 'q/p'}
        Abscissa: pressure (N/m), stress ratio, or chosen by the path kind.

    Returns
    -------
    ndarray of matplotlib.axes.Axes
        The two panels.

    Raises
    ------
    InputError
        If ``against`` is not one of the three choices.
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
    top.legend(fontsize=6, frameon=False, loc="lower left", bbox_to_anchor=(0, 1), ncol=3)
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
    bot.legend(fontsize=6, frameon=False, loc="lower left", bbox_to_anchor=(0, 1), ncol=2)
    bot.tick_params(labelsize=7)
    return np.array([top, bot])


def elastic_response(comparison, ax=None, *, max_points: int = 20000):
    """The Fig. 2 scatter split into elastic response and rearrangement.

    For a :class:`forcenet.stiffness.IncrementComparison`: the deviation of the DEM
    increment from the preferential-growth line, ``df_sim - rate f``, against the
    deviation the exact linear (elastic) response predicts, ``df_pred - rate f``.
    Points on the 1-to-1 line are scatter that is purely elastic.

    Parameters
    ----------
    comparison : forcenet.stiffness.IncrementComparison
        Of :func:`forcenet.stiffness.compare_with_increment`.
    ax : matplotlib.axes.Axes, optional
        Axes to draw into; a new single-column figure when None.
    max_points : int
        At most this many points of the scatter are drawn (a seeded random subset); the
        fit and the binned means always use every contact.

    Returns
    -------
    matplotlib.axes.Axes
        The Axes drawn into.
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
