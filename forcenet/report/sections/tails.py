"""Collector of the force-distribution tail test (:mod:`forcenet.tails`)."""

from __future__ import annotations

from forcenet.errors import InputError
from forcenet.report.sections._common import _Context, _has_plot, _ok, _plot_fig, _Spec

# ---------------------------------------------------------------------------------------
# collector: force-distribution tail
# ---------------------------------------------------------------------------------------
SPEC_TAIL = _Spec(
    "force_tail",
    "Exponential, not power-law, tail of strong forces",
    "Preferential growth alone would give a power-law tail of P(f); static equilibrium "
    "cuts it, so strong forces (f > <f>) decay exponentially (the paper's Discussion).",
    "P(f/<f>) ~ exp(-lam f/<f>) for f > <f>, against P ~ (f/<f>)^-alpha  (prediction: "
    "the exponential is preferred, z > 0)",
    "Maximum-likelihood fits of six families to f/<f> above xmin = 1 (forcenet.tails."
    "analyze_tails); the estimate is Vuong's normalised log-likelihood ratio z of "
    "exponential vs power law (z > 0 favours the exponential), p-value two-sided; "
    "exponential rate lam with its exact 95% CI in the details.",
    None,
    "Vuong z, exponential vs power law",
    "dimensionless",
    "exponential decay of strong forces (refs. 19, 20 of the paper)",
)

SPEC_TAIL_SHAPE = _Spec(
    "force_tail_shape",
    "Shape of the strong-force tail: exponential (beta = 1) or faster",
    "The paper's Discussion: strong forces (f > <f>) decay exponentially. A stretched "
    "exponential P ~ (f/<f>)^(beta-1) exp(-(f/<f>/s)^beta) contains the exponential "
    "(beta = 1) and a Gaussian-like tail (beta = 2, reported for 2D frictional "
    "packings, e.g. van Eerd et al., PRE 75, 060302, 2007).",
    "P(f/<f>) ~ (f/<f>)^(beta-1) exp(-(f/(s <f>))^beta) for f > <f>  (prediction: beta = 1)",
    "Maximum-likelihood stretched-exponential (Weibull) fit to f/<f> above xmin = 1 "
    "(forcenet.tails.analyze_tails); the estimate is beta with its profile-likelihood 95% "
    "CI; the details give the likelihood-ratio test of the exponential nested in it "
    "(beta = 1) and the family of the six with the largest likelihood.",
    1.0,
    "stretched-exponential shape beta",
    "dimensionless",
    "exponential decay of strong forces (beta = 1)",
)


def collect_tails(ctx: _Context) -> None:
    """The tail of the strong forces: exponential against power law, best family.

    Parameters
    ----------
    ctx : forcenet.report.sections._common._Context
        The run, the report options and the list the test is recorded in.

    Raises
    ------
    forcenet.errors.InputError
        ``ReportOptions.tails_frame`` is out of range for the run (the builder then
        records the test as skipped with the message, as for any error of the tail
        analysis).
    """

    from forcenet import tails

    run, opt = ctx.run, ctx.options
    n = len(run)
    k = opt.tails_frame % n if -n <= opt.tails_frame < n else None
    if k is None:
        raise InputError(f"tails_frame {opt.tails_frame} out of range for {n} frames")
    s = run.frames[k]
    f = s.contacts.magnitude(opt.which)
    res = tails.analyze_tails(f, xmin=1.0, n_boot=opt.bootstrap, rng=opt.rng)
    lr = res.comparison("exponential", "power_law")
    best = res.best()
    pref = lr.preferred()
    verdict = (
        f"exponential preferred over power law (p = {lr.p:.3g})"
        if pref == "exponential"
        else f"power law preferred (p = {lr.p:.3g})"
        if pref == "power_law"
        else f"undecided between exponential and power law (p = {lr.p:.3g})"
    ) + f"; best of {len(res.fits)} families: {best}"
    ex = res.fits.get("exponential")
    pl = res.fits.get("power_law")
    det = {
        "frame_pressure": s.pressure,
        "xmin": res.xmin,
        "n_tail": res.n_tail,
        "mean_force": res.mean_force,
        "R": lr.R,
        "best_family": best,
        "lam": None if ex is None else ex.params["lam"],
        "lam_ci": None if ex is None else list(ex.ci["lam"]),
        "alpha_power_law": None if pl is None else pl.params["alpha"],
        "loglik": {name: fit.loglik for name, fit in res.fits.items()},
    }
    se_fit = res.fits.get("stretched_exponential")
    if res.gof is not None:
        det["gof_family"] = res.gof.family
        det["gof_p"] = res.gof.p
        det["gof_n_boot"] = res.gof.n_boot
    if res.weak is not None:
        det["weak_theta"] = res.weak.theta
        det["weak_theta_ci"] = list(res.weak.ci)
    cav = [
        f"one state (frame {k}, p = {s.pressure / 1e3:.4g} kN/m), {res.n} contact forces, "
        f"{res.n_tail} above <f>"
    ]
    if res.n_tail < 500:
        cav.append(f"only {res.n_tail} forces in the tail: family comparisons have little power")
    if run.engine == "synthetic":
        cav.append("synthetic forces (forcenet.io.synthetic): not an equilibrium force network")
    figs = []
    if _has_plot("tails_figure"):
        figs.append(
            ctx.fig(
                "tails.png",
                f"Force distribution of frame {k}: complementary CDF of f/<f> on log-log "
                f"and semi-log axes with every family fitted above xmin = {res.xmin:g} "
                "(an exponential is straight on the semi-log panel), and P(f/<f>).",
                SPEC_TAIL.name,
                lambda: _plot_fig("tails_figure", res),
            )
        )
    _record_shape(ctx, res, se_fit, cav, k)
    _ok(
        ctx,
        SPEC_TAIL,
        n=res.n_tail,
        estimate=lr.statistic,
        p_value=lr.p,
        verdict=verdict,
        caveats=cav,
        frames=(k,),
        details=det,
        figures=figs,
    )


def _record_shape(ctx: _Context, res, fit, caveats, k: int) -> None:
    """The stretched-exponential shape beta of the tail, against the exponential."""
    if fit is None:
        return
    beta, ci = fit.params["beta"], tuple(fit.ci["beta"])
    nested = res.comparison("exponential", "stretched_exponential")
    best = res.best()
    inside = ci[0] <= 1.0 <= ci[1]
    gauss = ci[0] <= 2.0 <= ci[1]
    verdict = (
        f"beta = {beta:.3g} [{ci[0]:.3g}, {ci[1]:.3g}]: the exponential (beta = 1) is "
        + ("consistent" if inside else "rejected")
        + f" at 95% (likelihood ratio p = {nested.p:.3g}); a Gaussian tail (beta = 2) "
        + ("consistent" if gauss else "rejected")
        + f"; best of {len(res.fits)} families by likelihood: {best}"
    )
    _ok(
        ctx,
        SPEC_TAIL_SHAPE,
        n=res.n_tail,
        estimate=beta,
        ci=ci,
        p_value=nested.p,
        verdict=verdict,
        caveats=list(caveats),
        frames=(k,),
        details={
            "best_family": best,
            "scale": fit.params["scale"],
            "lr_exponential_vs_stretched_p": nested.p,
            "loglik_exponential": res.fits["exponential"].loglik
            if "exponential" in res.fits
            else None,
            "loglik_stretched_exponential": fit.loglik,
        },
    )
