"""Collector comparing the increments with the exact linear (elastic) response.

Uses :mod:`forcenet.stiffness` on the same frame pairs as the Eq. 4 and Eq. 6 tests.
"""

from __future__ import annotations

from forcenet.errors import DegenerateDataError, ForcenetError
from forcenet.report.sections._common import _Context, _equilibrium_caveats, _ok, _skip, _Spec
from forcenet.report.sections.growth import deviatoric_pair, hydrostatic_pair


# ---------------------------------------------------------------------------------------
# collector: the increments against the exact linear (elastic) response
# ---------------------------------------------------------------------------------------
def _elastic_spec(name: str, what: str, eq: str) -> _Spec:
    return _Spec(
        name,
        f"Elastic share of the {what} increment",
        "The simulated force increment is the linear elastic response of the packing to "
        "the stress increment (contact stiffness matrix with the pre-stress terms, sliding "
        "contacts on their cone, no rearrangement); the elastic share says how much of "
        f"the scatter about {eq} that response explains.",
        "df_sim = b df_pred  (prediction b = 1); elastic share = 1 - sum (d_sim - "
        "d_pred)^2 / sum d_sim^2 with d = df - (growth-rule prediction)",
        "forcenet.stiffness.compare_with_increment: sparse stiffness matrix of the "
        "reference state solved for the measured stress increment, then OLS of the "
        "simulated df on the predicted df over the persisting load-bearing contacts "
        "(95% CI).",
        1.0,
        "slope of df_sim on df_pred",
        "dimensionless",
    )


SPEC_ELASTIC = {
    "total": _elastic_spec("elastic_response", "hydrostatic (Eq. 4)", "df = f dp/p"),
    "x": _elastic_spec(
        "elastic_response_x", "deviatoric x (Eq. 6)", "df_x = f_x d sigma_x / sigma_x"
    ),
    "y": _elastic_spec(
        "elastic_response_y", "deviatoric y (Eq. 6)", "df_y = f_y d sigma_y / sigma_y"
    ),
}


#: Largest share of the compared contacts the sliding/opening iteration may leave
#: inconsistent for the linear answer to be reported. Measured: settled increments leave
#: 0-6 of ~1500 contacts (<= 0.4%) cycling between states; an increment near the stress
#: peak (q/p = 0.4) left 965 of 1475, with a prediction 40 times the simulated change.
MAX_INCONSISTENT_SHARE = 0.05


def _unsettled_reason(res) -> str | None:
    """Why the linear response of ``res`` is not an answer (too many contacts left
    inconsistent by the sliding-state iteration), or None."""
    resp = res.response
    if resp.converged or resp.n_inconsistent <= MAX_INCONSISTENT_SHARE * res.n:
        return None
    return (
        f"the sliding-state iteration did not settle: {resp.n_inconsistent} of {res.n} "
        f"contacts still inconsistent after {resp.slip_iterations} iterations (more than "
        f"{MAX_INCONSISTENT_SHARE:.0%}); expected a small increment (this one has no "
        "linear elastic answer)"
    )


def collect_elastic(ctx: _Context) -> None:
    """The DEM increments against the linear elastic prediction
    (:mod:`forcenet.stiffness`).

    Parameters
    ----------
    ctx : forcenet.report.sections._common._Context
        The run, the report options and the list the tests are recorded in; each
        test is recorded as ok or skipped (with the reason), never raised.
    """

    from forcenet import stiffness

    run = ctx.run
    jobs = []
    try:
        jobs.append(("total", hydrostatic_pair(run, ctx.options)))
    except DegenerateDataError as exc:
        _skip(ctx, SPEC_ELASTIC["total"], str(exc).splitlines()[0])
    try:
        pair = deviatoric_pair(run, ctx.options)
        jobs += [("x", pair), ("y", pair)]
    except DegenerateDataError as exc:
        for w in ("x", "y"):
            _skip(ctx, SPEC_ELASTIC[w], str(exc).splitlines()[0])
    response = {}
    for which, (a, b) in jobs:
        spec = SPEC_ELASTIC[which]
        try:
            resp = response.get((a, b))
            res = stiffness.compare_with_increment(
                run.frames[a], run.frames[b], which=which, response=resp
            )
            response[(a, b)] = res.response
        except ForcenetError as exc:
            _skip(ctx, spec, str(exc).splitlines()[0])
            continue
        unsettled = _unsettled_reason(res)
        if unsettled:
            _skip(ctx, spec, unsettled)
            continue
        verdict = (
            f"{100 * res.elastic_share:.1f}% of the scatter about the growth rule is "
            f"the elastic response, {100 * res.rearrangement_share:.1f}% "
            f"rearrangement; slope {res.slope:.4g}, R^2 {res.r2:.4g}"
        )
        cav = _equilibrium_caveats(run, (a, b))
        cav.append(
            f"{res.n - res.n_elastic} of {res.n} contacts slide or sit at the Coulomb "
            f"limit; {res.n_lost} lost and {res.n_new} new contacts are not compared"
        )
        _ok(
            ctx,
            spec,
            n=res.n,
            estimate=res.slope,
            ci=res.slope_ci,
            verdict=verdict,
            caveats=cav,
            frames=(a, b),
            details={
                "elastic_share": res.elastic_share,
                "rearrangement_share": res.rearrangement_share,
                "r2": res.r2,
                "slope_with_intercept": res.slope_with_intercept,
                "intercept": res.intercept,
                "rel_error_max": res.rel_error_max,
                "rel_error_rms": res.rel_error_rms,
                "scatter_sim": res.scatter_sim,
                "scatter_pred": res.scatter_pred,
                "scatter_residual": res.scatter_residual,
                "n_elastic": res.n_elastic,
            },
        )
