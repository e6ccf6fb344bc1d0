"""Collectors of the network: summary and picture, preferential attachment, models.

The network summary (:mod:`forcenet.network.graph`, no hypothesis test), the attachment
kernel of new contacts (:mod:`forcenet.network.attachment`) and the same statistics on
matched generative network models (:mod:`forcenet.network.comparison`).
"""

from __future__ import annotations

import numpy as np

from forcenet.errors import DegenerateDataError, ForcenetError
from forcenet.report._format import _clean, _num
from forcenet.report.model import ReportOptions
from forcenet.report.runs import Run, run_section
from forcenet.report.sections._common import _Context, _has_plot, _ok, _skip, _Spec


# ---------------------------------------------------------------------------------------
# collector: network summary and the force-network picture (no hypothesis test)
# ---------------------------------------------------------------------------------------
def _picture_frame(run: Run, options: ReportOptions) -> int:
    """Frame drawn as the force-network picture: the one nearest ref_p, else the last."""
    p = np.array([s.pressure for s in run.frames])
    hyd = run.hydrostatic_frames()
    if run.deviatoric_frames():
        return len(run) - 1
    if hyd:
        return int(hyd[int(np.argmin(np.abs(p[hyd] - options.ref_p)))])
    return len(run) - 1


def collect_network(ctx: _Context) -> None:
    """The network summary of the run (degrees, strengths, clustering, chains); no
    hypothesis test.

    Parameters
    ----------
    ctx : forcenet.report.sections._common._Context
        The run, the report options and the list the tests are recorded in; each
        test is recorded as ok or skipped (with the reason), never raised.
    """

    from forcenet.network import chains, distributions, graph

    run = ctx.run
    k = _picture_frame(run, ctx.options)
    s = run.frames[k]
    net = {"frame": k, "pressure": _num(s.pressure), "n_contacts": len(s.contacts)}
    if len(s.contacts):
        dd = distributions.degree_distribution(s)
        dr = distributions.degree_distribution(s, exclude_rattlers=True)
        sd = distributions.strength_distribution(s, ctx.options.which)
        strong, _ = graph.strong_weak(s, ctx.options.which)
        f = s.contacts.magnitude(ctx.options.which)
        net.update(
            {
                "mean_degree": dd.mean,
                "mean_degree_no_rattlers": dr.mean,
                "rattler_fraction": float(np.mean(graph.rattlers(s))),
                "max_degree": int(dd.k[-1]),
                "mean_force": float(f.mean()),
                "max_force_over_mean": float(f.max() / f.mean()) if f.mean() > 0 else None,
                "strength_cv": float(sd.values.std() / sd.values.mean()),
                "strong_contact_fraction": float(np.mean(strong)),
                "strong_force_share": float(f[strong].sum() / f.sum()) if f.sum() > 0 else None,
                "mean_weighted_clustering": float(
                    np.mean(graph.weighted_clustering(s, ctx.options.which))
                ),
            }
        )
        for by in ("degree", "strength"):
            try:
                net[f"assortativity_{by}"] = graph.assortativity(s, by, ctx.options.which)
            except DegenerateDataError:
                net[f"assortativity_{by}"] = None
        try:
            ch = chains.force_chains(s)
            net.update(
                {
                    "force_chains": int(ch.sizes.size),
                    "force_chain_particle_fraction": ch.fraction,
                    "force_chain_mean_length": float(ch.sizes.mean()) if ch.sizes.size else None,
                }
            )
        except ForcenetError:
            pass
    ctx.network[run.label] = _clean(net)

    def picture():
        from forcenet import plot

        return plot.force_network(s, which=ctx.options.which).figure

    ctx.fig(
        "force_network.png",
        f"Force network of frame {k} (p = {s.pressure / 1e3:.3g} kN/m): line width and "
        "colour proportional to |f|/<|f|>, in the manner of the photoelastic image of "
        "the paper's Fig. 1.",
        None,
        picture,
    )
    if len(run) > 1:
        info = run_section(run).to_dict()

        def states():
            from forcenet import plot

            return plot.report_states(info)[0].figure

        ctx.fig(
            "states.png",
            "Measured stresses of the stored states (the loading path) and, below, the "
            "unbalanced-force ratio of each state against the equilibrium criterion.",
            None,
            states,
        )


# ---------------------------------------------------------------------------------------
# collector: preferential attachment of new contacts
# ---------------------------------------------------------------------------------------
SPEC_ATTACH = {
    by: _Spec(
        f"attachment_{by}",
        f"Preferential attachment of new contacts by {by}",
        f"A particle gains new contacts at a rate that grows with its current {by} "
        f"({'k' if by == 'degree' else 's'}), as in growing complex networks; alpha = 0 is "
        "no preference, alpha = 1 the linear (Barabasi-Albert) kernel.",
        f"A({'k' if by == 'degree' else 's'}) ~ {'k' if by == 'degree' else 's'}^alpha  "
        "(prediction for linear preferential attachment: alpha = 1)",
        "Maximum likelihood of a conditional logit over the contacts born between "
        "consecutive frames (forcenet.network.attachment.fit_kernel, PAFit idea), "
        "profile-likelihood 95% interval; the p-value is the likelihood-ratio test of "
        "alpha = 0 (no preference).",
        1.0,
        "attachment exponent alpha",
        "dimensionless",
    )
    for by in ("degree", "strength")
}


def collect_attachment(ctx: _Context) -> None:
    """Preferential attachment of new contacts, by degree and by strength.

    Parameters
    ----------
    ctx : forcenet.report.sections._common._Context
        The run, the report options and the list the tests are recorded in; with
        ``ReportOptions.attachment=False`` both tests are recorded as skipped, and a
        ForcenetError in the fit of one of them skips that test only.

    Raises
    ------
    forcenet.errors.DegenerateDataError
        The run has fewer than 2 frames (the builder then records both tests as
        skipped with the message).
    """

    from forcenet.network import attachment

    run = ctx.run
    if not ctx.options.attachment:
        for spec in SPEC_ATTACH.values():
            _skip(ctx, spec, "disabled (ReportOptions.attachment=False)")
        return
    if len(run) < 2:
        raise DegenerateDataError(
            f"attachment needs contact births between frames; the trajectory has {len(run)} frame"
        )
    for by, spec in SPEC_ATTACH.items():
        try:
            fit = attachment.fit_kernel(run.frames, by, which=ctx.options.which)
        except ForcenetError as exc:
            _skip(ctx, spec, str(exc).splitlines()[0])
            continue
        var = "degree" if by == "degree" else "strength"
        if fit.p_uniform >= 0.05:
            pref = "no significant preference (alpha = 0 not rejected"
        elif fit.exponent > 0:
            pref = f"preferential: new contacts favour high-{var} particles (alpha = 0 rejected"
        else:
            pref = f"anti-preferential: new contacts favour low-{var} particles (alpha = 0 rejected"
        lin = "inside" if fit.covers(1.0) else "outside"
        verdict = f"{pref}, p = {fit.p_uniform:.3g}); alpha = 1 {lin} the 95% CI"
        cav = [
            f"{fit.n_events} attachment events in {fit.n_groups} frame pairs; events of "
            "one frame pair are treated as independent draws"
        ]
        if fit.n_zero_dropped:
            cav.append(f"{fit.n_zero_dropped:g} node entries with value 0 never chosen (dropped)")
        if by == "strength":
            cav.append("A(s) uses strengths in N; alpha does not depend on the unit")
        figs = []
        if _has_plot("attachment_kernel"):
            figs.append(
                ctx.fig(
                    f"attachment_{by}.png",
                    f"Attachment kernel A({'k' if by == 'degree' else 's'}) of the contacts "
                    "born between consecutive frames (Jeong-Neda-Barabasi estimate, points) "
                    "with the maximum-likelihood power law (line).",
                    spec.name,
                    lambda by=by, fit=fit: _attachment_figure(run, by, fit, ctx.options.which),
                )
            )
        _ok(
            ctx,
            spec,
            figures=figs,
            n=fit.n_events,
            estimate=fit.exponent,
            ci=fit.ci,
            p_value=fit.p_uniform,
            verdict=verdict,
            caveats=cav,
            frames=range(len(run)),
            details={
                "se_wald": fit.se,
                "log_a0": fit.log_a0,
                "loglik": fit.loglik,
                "loglik_uniform": fit.loglik_uniform,
                "n_groups": fit.n_groups,
                "ci_method": fit.method,
            },
        )


def _attachment_figure(run: Run, by: str, fit, which: str):
    import matplotlib.pyplot as plt

    from forcenet import plot
    from forcenet.network import attachment

    est = attachment.jnb_kernel(run.frames, by, which=which)
    fig, ax = plt.subplots(figsize=(4.4, 3.3), constrained_layout=True)
    plot.attachment_kernel(est, fit, ax, label="new contacts")
    ax.set_title(f"{fit.n_events} attachment events in {fit.n_groups} frame pairs", fontsize=8)
    return fig


# ---------------------------------------------------------------------------------------
# collector: the same statistics on matched network models (BA, BBV, Yule, Polya, urns)
# ---------------------------------------------------------------------------------------
#: Columns of the model-comparison table in report.md (all from ComparisonTable rows).
COMPARISON_COLUMNS = (
    "system",
    "n_events",
    "alpha_k",
    "alpha_k_ci",
    "growth_slope",
    "growth_slope_ci",
    "gini_first",
    "gini_last",
    "cv_first",
    "cv_last",
    "tail",
)


def collect_comparison(ctx: _Context) -> None:
    """The same statistics on generative models matched to the run
    (:mod:`forcenet.network.comparison`).

    Parameters
    ----------
    ctx : forcenet.report.sections._common._Context
        The run, the report options and the list the tests are recorded in; each
        test is recorded as ok or skipped (with the reason), never raised.
    """

    from forcenet.network import comparison as compare

    run = ctx.run
    if not ctx.options.compare:
        ctx.comparison[run.label] = {"skipped": "disabled (ReportOptions.compare=False)"}
        return
    if len(run) < 2:
        ctx.comparison[run.label] = {
            "skipped": f"model comparison needs >= 2 frames; the trajectory has {len(run)}"
        }
        return
    try:
        tab = compare.compare_with_models(run.frames, rng=ctx.options.rng, which=ctx.options.which)
    except ForcenetError as exc:
        ctx.comparison[run.label] = {"skipped": str(exc).splitlines()[0]}
        return
    d = tab.to_dict()
    ctx.comparison[run.label] = _clean({"columns": list(COMPARISON_COLUMNS), "rows": d["rows"]})
    if tab.curves and _has_plot("heterogeneity_curves"):

        def fig():
            import matplotlib.pyplot as plt

            from forcenet import plot

            f, (a, b) = plt.subplots(1, 2, figsize=(7.0, 3.8), constrained_layout=True)
            plot.heterogeneity_curves(tab.curves, a, stat="gini")
            plot.heterogeneity_curves(tab.curves, b, stat="cv")
            handles, labels = a.get_legend_handles_labels()
            a.get_legend().remove()
            b.get_legend().remove()
            # one legend below both panels, off the curves
            f.legend(handles, labels, loc="outside lower center", ncol=3, fontsize=7, frameon=False)
            return f

        ctx.fig(
            "heterogeneity.png",
            "Heterogeneity of the normalised values v/<v> along the loading (Gini, "
            "left; coefficient of variation, right) for the contact network and the "
            "matched models: preferential growth with exact proportional sharing "
            "(force urn, Eq. 2) keeps it constant, Polya/Yule/BA-type growth raises it.",
            None,
            fig,
        )
