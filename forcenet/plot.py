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


# === tails ===


# === network ===


# === report ===


def force_network(snapshot, ax=None, *, which: str = "total", cmap: str = "inferno_r",
                  max_width: float = 3.0, particles: bool = True):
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
    max_width : float, points
        Line width of the strongest contact.
    particles : bool
        Outline the discs (thin grey) for N up to 20 000.
    """
    import matplotlib.pyplot as plt
    import numpy as np
    from matplotlib.collections import EllipseCollection, LineCollection
    from matplotlib.colors import Normalize

    s = snapshot
    box = s.box
    ax = _axes(ax, figsize=(4.6, 4.6 * box.Ly / box.Lx + 0.4))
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
        ax.add_collection(EllipseCollection(d, d, np.zeros_like(d), units="x",
                                            offsets=s.positions, offset_transform=ax.transData,
                                            facecolors="none", edgecolors="0.75",
                                            linewidths=0.25))
    lc = LineCollection(seg[order], linewidths=0.15 + max_width * np.clip(ww[order] / wmax, 0, 1),
                        cmap=cmap, norm=norm, capstyle="round")
    lc.set_array(ww[order])
    ax.add_collection(lc)
    hx, hy = box.Lx / 2, box.Ly / 2
    ax.plot([-hx, hx, hx + box.xy * box.Ly, -hx + box.xy * box.Ly, -hx],
            [-hy, -hy, hy, hy, -hy], color="k", lw=0.6)
    ax.set_xlim(-hx - 0.02 * box.Lx, hx + 0.02 * box.Lx + max(box.xy * box.Ly, 0))
    ax.set_ylim(-hy - 0.02 * box.Ly, hy + 0.02 * box.Ly)
    ax.set_aspect("equal")
    ax.set_xticks([])
    ax.set_yticks([])
    for sp in ax.spines.values():
        sp.set_visible(False)
    cb = plt.colorbar(lc, ax=ax, fraction=0.046, pad=0.02, shrink=0.8)
    cb.set_label(r"$|f| \,/\, \langle |f| \rangle$" if which == "total"
                 else r"$f_n \,/\, \langle f_n \rangle$")
    ax.set_title(f"N = {s.n_particles}, {len(c)} contacts, p = {s.pressure / 1e3:.3g} kN/m",
                 fontsize=9)
    return ax


def report_states(run: dict, ax=None):
    """Loading path of a report's run section: measured sigma_xx, sigma_yy per frame.

    ``run`` is the ``run`` dict of a report (``report.json["run"]``); plots its
    ``states`` (kN/m) against the frame index, with the equilibrium criterion's
    misses marked.
    """
    import numpy as np

    ax = _axes(ax, figsize=(3.4, 2.6))
    st = run["states"]
    k = np.array([r["frame"] for r in st])
    sx = np.array([np.nan if r["sigma_xx"] is None else r["sigma_xx"] for r in st]) / 1e3
    sy = np.array([np.nan if r["sigma_yy"] is None else r["sigma_yy"] for r in st]) / 1e3
    ax.plot(k, sx, "o-", ms=3, label=r"$\sigma_{xx}$")
    ax.plot(k, sy, "s--", ms=3, label=r"$\sigma_{yy}$")
    miss = np.array([r["equilibrium_reached"] is False for r in st])
    if miss.any():
        ax.plot(k[miss], sy[miss], "x", color="red", ms=7, label="equilibrium not reached")
    ax.set_xlabel("frame")
    ax.set_ylabel("measured stress (kN/m)")
    ax.legend(fontsize=7, frameon=False)
    return ax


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
    ax.fill([lo, result.estimate, hi, result.estimate], [0.5, 0.8, 0.5, 0.2],
            color="tab:red", zorder=3, label="pooled (random effects)")
    if result.prediction is not None:
        ax.axvline(result.prediction, color="k", ls="--", lw=0.8, label="prediction")
    ax.set_yticks(list(ys) + [0.5])
    ax.set_yticklabels([r["name"] for r in m] + ["pooled"], fontsize=7)
    ax.set_xlabel(result.name)
    ax.set_title(f"I$^2$ = {100 * result.i2:.0f}%, k = {k}", fontsize=8)
    ax.legend(fontsize=6, loc="best", frameon=False)
    return ax
