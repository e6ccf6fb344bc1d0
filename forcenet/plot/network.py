"""Figures of the network statistics: degree / strength distributions, attachment
kernels, heterogeneity and persistence curves, force chains and force-network pictures.
"""

from __future__ import annotations

from forcenet.plot._common import _axes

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

    Parameters
    ----------
    dists : DegreeDistribution, dict or list of (str, DegreeDistribution)
        One distribution, or several with their labels.
    ax : matplotlib.axes.Axes, optional
        Axes to draw into; a new single-column figure when None.
    ccdf : bool
        Draw ``P(K >= k)`` (True) or ``P(k)``.
    loglog : bool
        Logarithmic axes.

    Returns
    -------
    matplotlib.axes.Axes
        The Axes drawn into.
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
        From :func:`forcenet.network.attachment.jnb_kernel` or ``newman_kernel``.
    fit : KernelFit, optional
        ML fit; drawn as ``A ~ x^alpha`` through the event-weighted centre of the
        points, with its interval in the legend.
    ax : matplotlib.axes.Axes, optional
        Axes to draw on; default a new single-column figure.
    label : str, optional
        Legend label of the points; default ``estimate.method``.
    color : matplotlib color, optional
        Colour of the points and the line.
    cumulative : bool
        Plot JNB's cumulative ``kappa(x)`` instead of ``A(x)`` (no fit line then).

    Returns
    -------
    matplotlib.axes.Axes
        The axes drawn on (log-log).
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
        cy = float(np.average(ly - fit.exponent * lx, weights=w)) + fit.exponent * cx
        xx = np.exp(np.linspace(lx.min(), lx.max(), 50))
        ax.plot(
            xx,
            np.exp(cy + fit.exponent * (np.log(xx) - cx)),
            "-",
            lw=1.0,
            color=pts.get_color(),
            label=rf"ML $\alpha$ = {fit.exponent:.2f} [{fit.ci[0]:.2f}, {fit.ci[1]:.2f}]",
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
    """Gini (or CV) of normalised values against the relative load, per system.

    Parameters
    ----------
    curves : sequence of HeterogeneityCurve
        Of :func:`forcenet.network.comparison.heterogeneity`, one per system.
    ax : matplotlib.axes.Axes, optional
        Axes to draw into; a new single-column figure when None.
    stat : {'gini', 'cv'}
        Which heterogeneity measure to draw.

    Returns
    -------
    matplotlib.axes.Axes
        The Axes drawn into.
    """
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
    """Share of contacts still present after a lag (a PersistenceCurve).

    Parameters
    ----------
    curve : forcenet.network.dynamics.PersistenceCurve
        Of :func:`forcenet.network.dynamics.persistence_curve`.
    ax : matplotlib.axes.Axes, optional
        Axes to draw into; a new single-column figure when None.

    Returns
    -------
    matplotlib.axes.Axes
        The Axes drawn into.
    """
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

    Parameters
    ----------
    snapshot : forcenet.core.Snapshot
        The state the chains were found on.
    chains : forcenet.network.chains.ForceChains
        Of :func:`forcenet.network.chains.force_chains` on ``snapshot``.
    ax : matplotlib.axes.Axes, optional
        Axes to draw into; a new single-column figure when None.
    color : str
        Matplotlib colour of the chain links.
    width : float
        Line width of the chain links, points.

    Returns
    -------
    matplotlib.axes.Axes
        The Axes drawn into.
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
    """ML attachment exponents with intervals, one row per system of a ComparisonTable.

    Parameters
    ----------
    table : forcenet.network.comparison.ComparisonTable
        Of :func:`forcenet.network.comparison.compare`.
    ax : matplotlib.axes.Axes, optional
        Axes to draw into; a new single-column figure when None.
    column : str
        Exponent column to draw (``alpha_k`` or ``alpha_s``).

    Returns
    -------
    matplotlib.axes.Axes
        The Axes drawn into.
    """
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

    Returns
    -------
    matplotlib.axes.Axes
        The Axes drawn into.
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
