"""Rose diagrams of one state with the Rothenburg-Bathurst Fourier fits overlaid."""

from __future__ import annotations

import math

import numpy as np

__all__ = ["rose_diagrams"]


def rose_diagrams(snapshot, fabric=None, *, n_bins: int = 18):
    """Polar histograms of contact normals, mean normal force and mean tangential force.

    Each panel shows the binned data over the full circle (normals are axial, so the
    half-circle histogram is drawn twice) and, if ``fabric`` is given, its second-order
    Fourier fit ``1 + a cos 2(theta - theta_a)`` (or ``-a sin 2(theta - theta_t)``).

    Parameters
    ----------
    snapshot : Snapshot
        One state.
    fabric : Fabric, optional
        :func:`forcenet.network.fabric_anisotropy` of the same state.
    n_bins : int
        Angular bins over [0, pi).

    Returns
    -------
    matplotlib.figure.Figure
        Three polar panels.
    """
    import matplotlib.pyplot as plt

    from forcenet.network.fabric import rose

    r = rose(snapshot, n_bins)
    edges = r["edges"]
    mid = 0.5 * (edges[:-1] + edges[1:])
    width = edges[1] - edges[0]
    f0 = fabric.f0 if fabric is not None else float(np.nanmean(r["mean_fn"]))
    panels = [
        ("contact normals, E(θ)·π", r["density"] * math.pi, "contact", 1.0),
        ("mean normal force / f0", r["mean_fn"] / f0, "normal_force", 1.0),
        ("mean tangential force / f0", r["mean_ft"] / f0, "tangential_force", 0.0),
    ]
    fig, axes = plt.subplots(1, 3, figsize=(10.0, 4.0), subplot_kw={"projection": "polar"})
    th = np.linspace(0.0, 2 * math.pi, 361)
    for ax, (title, values, name, base) in zip(axes, panels):
        colors = np.where(values >= 0, "0.75", "#9ecae1")  # negative (tangential) in blue
        for shift in (0.0, math.pi):
            ax.bar(
                mid + shift,
                np.abs(values),
                width=width,
                bottom=0.0,
                color=colors,
                edgecolor="0.4",
                linewidth=0.5,
            )
        if fabric is not None:
            a = getattr(fabric, name)
            ang = math.radians(a.angle_deg)
            if name == "tangential_force":
                fit = np.abs(a.magnitude * np.sin(2 * (th - ang)))
                title += f"\n|fit| a_t = {a.magnitude:.3f} (blue: ft < 0)"
            else:
                fit = base + a.magnitude * np.cos(2 * (th - ang))
                key = "a_c" if name == "contact" else "a_n"
                title += f"\nfit {key} = {a.magnitude:.3f} at {a.angle_deg:.0f}°"
            ax.plot(th, fit, color="C3", lw=1.2)
        ax.set_title(title, fontsize=9)
        ax.tick_params(labelsize=7)
    if fabric is not None:
        fig.suptitle(
            f"q/p = {fabric.q_over_p:.3f}; (a_c + a_n + a_t)/2 = {fabric.q_over_p_predicted:.3f}",
            fontsize=9,
        )
    fig.tight_layout(rect=(0, 0.03, 1, 1))
    return fig
