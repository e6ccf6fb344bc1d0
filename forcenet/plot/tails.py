"""Figures of the force-distribution tails: CCDF and PDF with the fitted families."""

from __future__ import annotations

from forcenet.plot._common import _axes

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

    Parameters
    ----------
    result : forcenet.tails.TailAnalysis
        Of :func:`forcenet.tails.analyze_tails`.
    ax : matplotlib.axes.Axes, optional
        Axes to draw into; a new single-column figure when None.
    scale : {'loglog', 'semilogy'}
        Axis scales: power laws are straight on log-log axes, exponentials on semi-log
        ones.
    families : sequence of str, optional
        Fitted families to draw; all of the result's fits when None.

    Returns
    -------
    matplotlib.axes.Axes
        The Axes drawn into.

    Raises
    ------
    ValueError
        If ``scale`` is not one of the two choices.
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

    Parameters
    ----------
    result : forcenet.tails.TailAnalysis
        Of :func:`forcenet.tails.analyze_tails`.
    ax : matplotlib.axes.Axes, optional
        Axes to draw into; a new single-column figure when None.
    bins : int
        Number of histogram bins.
    families : sequence of str, optional
        Fitted families to draw; all of the result's fits when None.

    Returns
    -------
    matplotlib.axes.Axes
        The Axes drawn into.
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
    """Three panels: CCDF log-log, CCDF semi-log, ``P(f/<f>)``; returns the Figure.

    Parameters
    ----------
    result : forcenet.tails.TailAnalysis
        Of :func:`forcenet.tails.analyze_tails`.

    Returns
    -------
    matplotlib.figure.Figure
        The three-panel figure.
    """
    import matplotlib.pyplot as plt

    fig, axs = plt.subplots(1, 3, figsize=(11.4, 3.3), constrained_layout=True)
    tails_ccdf(result, axs[0], scale="loglog")
    tails_ccdf(result, axs[1], scale="semilogy")
    tails_pdf(result, axs[2])
    # one legend beside the panels instead of one over the data of each
    handles, labels = axs[1].get_legend_handles_labels()
    h2, l2 = axs[2].get_legend_handles_labels()
    handles += [h for h, lab in zip(h2, l2) if lab == "data"]
    labels += ["data (histogram)" for lab in l2 if lab == "data"]
    for a in axs:
        a.get_legend().remove()
    fig.legend(handles, labels, loc="outside right center", fontsize=7, frameon=False)
    best = result.best()
    fig.suptitle(f"force tail above xmin = {result.xmin:.3g}: best = {best}", fontsize=9)
    return fig
