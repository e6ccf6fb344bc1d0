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
