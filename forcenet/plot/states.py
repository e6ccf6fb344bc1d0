"""Figure of a run's loading history (the states of a report run)."""

from __future__ import annotations


def report_states(run: dict, ax=None):
    """Loading path of a report's run section, with its equilibrium diagnostics.

    ``run`` is the ``run`` dict of a report (``report.json["run"]``). Top: measured
    sigma_xx and sigma_yy (kN/m) per frame, log scale when they span more than a
    factor 20, equilibrium misses marked. Bottom (only when ``ax`` is None and the
    frames record it): the unbalanced-force ratio per frame against the criterion.
    ``ax`` may be one Axes (top panel only) or a pair; returns the Axes array.

    Parameters
    ----------
    run : dict
        The ``run`` section of a report (``report.json['run']``).
    ax : matplotlib.axes.Axes or sequence of two, optional
        Stress panel, or the stress and diagnostics panels; a new figure when None.

    Returns
    -------
    matplotlib.axes.Axes or ndarray of Axes
        The panel(s) drawn into.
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
    # legends above the panels, never over the points
    top.legend(fontsize=7, frameon=False, loc="lower left", bbox_to_anchor=(0, 1), ncol=3)
    top.tick_params(labelsize=7)
    if len(axes) > 1:
        bot = axes[1]
        bot.semilogy(k, ub, "o-", ms=3, color="0.3", label="unbalanced-force ratio")
        lim = (run.get("equilibrium_criterion") or {}).get("unbalanced_ratio")
        if lim is not None:
            bot.axhline(lim, color="tab:red", ls="--", lw=0.9, label=f"criterion {lim:g}")
        from matplotlib.ticker import NullFormatter

        bot.set_ylabel("unbalanced ratio", fontsize=8)
        bot.legend(fontsize=6, frameon=False, loc="lower left", bbox_to_anchor=(0, 1), ncol=2)
        # span at least a decade below the criterion so two decades are labelled
        top_v = np.nanmax(np.r_[ub, lim if lim is not None else np.nan])
        bot.set_ylim(min(np.nanmin(ub), top_v / 10) / 1.5, top_v * 1.5)
        bot.yaxis.set_minor_formatter(NullFormatter())
        bot.tick_params(which="both", labelsize=7)
    from matplotlib.ticker import MaxNLocator

    axes[-1].set_xlabel("frame", fontsize=8)
    axes[-1].xaxis.set_major_locator(MaxNLocator(integer=True))  # frames are whole numbers
    return axes
