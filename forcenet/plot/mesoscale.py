"""Figures of the mesoscale network measures: communities and rigid clusters drawn on
the force network, persistence diagrams, and the measures along a loading path.

Every function draws a result object of :mod:`forcenet.network` (``f(result, ax=None)
-> Axes``); nothing here computes a statistic.
"""

from __future__ import annotations

from forcenet.plot._common import _axes

__all__ = ["community_picture", "rigid_cluster_picture", "persistence_diagram", "network_series"]


def _segments(s):
    """Contact segments (M', 2, 2) with their contact index, both sides of the cell edge."""
    import numpy as np

    c, box = s.contacts, s.box
    a = s.positions[c.i]
    b = a + c.branch
    bj = s.positions[c.j]
    aj = bj - c.branch
    cross = np.any(np.abs(b - bj) > 1e-12 * max(box.Lx, box.Ly), axis=1)
    seg = np.concatenate([np.stack([a, b], 1), np.stack([aj[cross], bj[cross]], 1)])
    idx = np.concatenate([np.arange(len(c)), np.flatnonzero(cross)])
    return seg, idx


def _frame(ax, s, title):
    import numpy as np

    corners = np.array([[0, 0], [1, 0], [1, 1], [0, 1], [0, 0]], float) - 0.5
    h = s.box.matrix
    ax.plot(*(corners @ h.T).T, color="0.6", lw=0.5)
    ax.set_aspect("equal")
    ax.set_xticks([])
    ax.set_yticks([])
    ax.set_title(title, fontsize=8)


def _labelled_picture(s, label, ax, title, n_colours=10):
    import matplotlib.pyplot as plt
    import numpy as np
    from matplotlib.collections import LineCollection

    w_in = 4.6
    ax = _axes(ax, figsize=(w_in, w_in * s.box.Ly / s.box.Lx + 0.4))
    f = s.contacts.magnitude("total")
    seg, idx = _segments(s)
    lab = label[idx]
    cmap = plt.get_cmap("tab10")
    colours = np.where(
        (lab >= 0)[:, None] & (lab < n_colours)[:, None],
        np.array([cmap(k % 10) for k in np.maximum(lab, 0)]),
        np.array([0.75, 0.75, 0.75, 1.0]),
    )
    width = 0.3 + 2.2 * f[idx] / max(f.max(), 1e-300)
    ax.add_collection(LineCollection(seg, colors=colours, linewidths=width))
    _frame(ax, s, title)
    ax.autoscale_view()
    return ax


def community_picture(snapshot, communities, ax=None, *, n_colours: int = 10):
    """The force network with the contacts inside the ``n_colours`` largest communities
    coloured by community (line width ~ ``|f|``); other contacts grey.

    Parameters
    ----------
    snapshot : Snapshot
    communities : forcenet.network.communities.Communities
        Found on ``snapshot``.
    ax : matplotlib Axes, optional
    n_colours : int
        Communities drawn in colour.

    Returns
    -------
    matplotlib Axes
    """
    m = communities.membership
    c = snapshot.contacts
    label = m[c.i].copy()
    label[m[c.i] != m[c.j]] = -1
    st = communities.stats()
    title = (
        f"{communities.null} communities, gamma = {communities.gamma:g}: Q = "
        f"{communities.quality:.3f}, {st['n_large']} with >= 3 discs"
    )
    return _labelled_picture(snapshot, label, ax, title, n_colours)


def rigid_cluster_picture(snapshot, clusters, ax=None, *, n_colours: int = 10):
    """Contacts coloured by rigid cluster (the largest first), floppy contacts grey.

    Parameters
    ----------
    snapshot : Snapshot
    clusters : forcenet.network.rigidity.RigidClusters
    ax : matplotlib Axes, optional
    n_colours : int
        Clusters drawn in colour.

    Returns
    -------
    matplotlib Axes
    """
    title = (
        f"rigid clusters (pebble game): largest {clusters.largest} discs "
        f"({100 * clusters.largest_fraction:.0f}%), {clusters.n_floppy} floppy, "
        f"{clusters.n_gear} gear modes"
    )
    return _labelled_picture(snapshot, clusters.contact_label, ax, title, n_colours)


def persistence_diagram(diagrams, ax=None):
    """beta_0 and beta_1 persistence diagrams (birth against death, force units).

    Classes alive at the end of the filtration (death 0) sit on the horizontal axis.

    Parameters
    ----------
    diagrams : forcenet.network.homology.PersistenceDiagrams
    ax : matplotlib Axes, optional

    Returns
    -------
    matplotlib Axes
    """
    ax = _axes(ax)
    d0, d1 = diagrams.dgm0, diagrams.dgm1
    top = max(d0[:, 0].max() if d0.size else 1.0, d1[:, 0].max() if d1.size else 1.0)
    ax.plot([0, top], [0, top], color="0.5", lw=0.6)
    ax.scatter(d1[:, 0], d1[:, 1], s=5, alpha=0.5, label=rf"$\beta_1$ ({len(d1)})", color="C1")
    ax.scatter(d0[:, 0], d0[:, 1], s=7, alpha=0.7, label=rf"$\beta_0$ ({len(d0)})", color="C0")
    unit = r"$f/\langle f\rangle$" if diagrams.scale != 1.0 else "f (N)"
    ax.set_xlabel(f"birth, {unit}")
    ax.set_ylabel(f"death, {unit}")
    ax.legend(fontsize=7, frameon=False, loc="upper left")
    return ax


def network_series(series, fig=None):
    """Six panels of the mesoscale measures along a path, against the frame (or p).

    Modularity, fraction of discs in communities and total beta_1 persistence are
    drawn with their force-shuffled null (dashed) when the series has one.

    Parameters
    ----------
    series : forcenet.network.series.NetworkSeries
    fig : matplotlib Figure, optional

    Returns
    -------
    matplotlib Figure
    """
    import matplotlib.pyplot as plt
    import numpy as np

    if fig is None:
        fig = plt.figure(figsize=(7.2, 4.6), constrained_layout=True)
    axs = fig.subplots(2, 3).ravel()
    v, sh = series.values, series.shuffled
    x = series.frames
    panels = [
        ("gini", "Gini of |f|", None, "Gini coefficient"),
        ("modularity", "modularity Q (geographical)", "modularity", "modularity Q"),
        ("fraction_in_large", "discs in communities >= 3", "fraction_in_large", "share of discs"),
        (
            "triangle_force_share",
            "force share on triangles",
            "triangle_force_share",
            "share of total |f|",
        ),
        ("largest_rigid_fraction", "largest rigid cluster", None, "share of discs"),
        (
            "total_persistence1",
            r"total $\beta_1$ persistence",
            "total_persistence1",
            r"persistence ($f/\langle f\rangle$)",
        ),
    ]
    from matplotlib.ticker import MaxNLocator

    for ax, (key, label, null, ylabel) in zip(axs, panels):
        ax.plot(x, v[key], marker="o", ms=3, lw=1, label="network")
        if sh is not None and null is not None:
            ax.plot(x, sh[null], ls="--", color="0.4", lw=1, label="force-shuffled null")
        ax.set_title(label, fontsize=8)
        ax.set_ylabel(ylabel, fontsize=7)
        ax.tick_params(labelsize=7)
        ax.set_xlabel("frame", fontsize=7)
        ax.xaxis.set_major_locator(MaxNLocator(integer=True))  # frames are whole numbers
    if series.bottleneck1.size:
        t = axs[5].twinx()
        t.plot(x[1:], series.bottleneck1, color="C3", lw=0.8, marker=".", ms=3)
        t.set_ylabel(r"$d_B(\beta_1)$ to previous", fontsize=7, color="C3")
        t.tick_params(labelsize=7, colors="C3")
    if sh is not None:
        handles, labels = axs[1].get_legend_handles_labels()
        fig.legend(handles, labels, loc="outside lower center", ncol=2, fontsize=7, frameon=False)
    del np
    return fig
