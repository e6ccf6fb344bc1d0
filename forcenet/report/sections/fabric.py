"""Collector of the stress-force-fabric test (:mod:`forcenet.network.fabric`)."""

from __future__ import annotations

from forcenet.report.sections._common import _Context, _ok, _Spec
from forcenet.report.sections.growth import deviatoric_pair

SPEC_FABRIC = _Spec(
    "stress_force_fabric",
    "Stress-force-fabric relation at the Eq. 6 reference state",
    "The deviatoric stress of a 2D packing is carried by the anisotropies of its contact "
    "normals (a_c), normal forces (a_n) and tangential forces (a_t): to first order "
    "q/p = (a_c + a_n + a_t)/2 (Rothenburg and Bathurst, Geotechnique 39, 601, 1989). "
    "Not a claim of the paper: it says how the state whose growth Eq. 6 tests holds its "
    "deviator.",
    "q/p = (a_c + a_n + a_t)/2, anisotropies along the stress axis  (prediction: relative error 0)",
    "Tensor estimates of the four second-order anisotropies (forcenet.network."
    "fabric_anisotropy; branch-length a_l in the details), each projected on the major "
    "principal stress axis; the estimate is the relation's relative error (a_c + a_n + "
    "a_t)/(2 q/p) - 1 with a 95% spatial block-bootstrap interval (8 x 8 cells, 400 "
    "replicates); the weak (f_n <= <f_n>) network's shares of p and q (Radjai et al. "
    "1998) in the details.",
    0.0,
    "relative error of (a_c + a_n + a_t)/2 against q/p",
    "dimensionless",
    None,
)


def collect_fabric(ctx: _Context) -> None:
    """Anisotropies and the stress-force-fabric relation at the Eq. 6 reference state.

    Parameters
    ----------
    ctx : forcenet.report.sections._common._Context
        The run, the report options and the list the test is recorded in.

    Raises
    ------
    forcenet.errors.DegenerateDataError
        The run has no deviatoric increment, or its reference state is too close to
        hydrostatic (q/p < 0.01) for the relation to predict anything (the builder
        records the test as skipped with the message).
    """
    from forcenet.errors import DegenerateDataError
    from forcenet.network.fabric import fabric_anisotropy, partial_stresses

    a, _ = deviatoric_pair(ctx.run, ctx.options)
    s = ctx.run.frames[a]
    fab = fabric_anisotropy(s, n_boot=400, rng=ctx.options.rng)
    if not fab.tested:
        raise DegenerateDataError(
            f"frame {a} has q/p = {fab.q_over_p:.3g} < 0.01: nothing for the "
            "stress-force-fabric relation to predict"
        )
    part = partial_stresses(s)
    det = {
        "frame_pressure": s.pressure,
        "q_over_p": fab.q_over_p,
        "q_over_p_predicted": fab.q_over_p_predicted,
        "q_over_p_with_branch": fab.q_over_p_with_branch,
        "stress_angle_deg": fab.stress_angle_deg,
    }
    for key, an in (
        ("a_c", fab.contact),
        ("a_n", fab.normal_force),
        ("a_t", fab.tangential_force),
        ("a_l", fab.branch_length),
    ):
        det[key] = an.projected
        det[f"{key}_ci"] = list(an.projected_ci)
        det[f"{key}_magnitude"] = an.magnitude
        det[f"{key}_angle_deg"] = an.angle_deg
    det["weak_pressure_share"] = part.pressure_share_weak
    det["weak_deviator_share"] = part.deviator_share_weak
    det["weak_contact_share"] = part.contact_share_weak
    det["sliding_share_weak"] = part.sliding_share_weak
    det["sliding_share_strong"] = part.sliding_share_strong
    lo, hi = fab.relative_error_ci
    holds = lo <= 0.0 <= hi
    verdict = (
        f"(a_c + a_n + a_t)/2 = {fab.q_over_p_predicted:.4g} against q/p = {fab.q_over_p:.4g}: "
        f"relative error {100 * fab.relative_error:+.2f}% "
        f"[{100 * lo:+.2f}, {100 * hi:+.2f}], {'consistent with' if holds else 'excludes'} 0; "
        f"a_c {fab.contact.projected:.3g}, a_n {fab.normal_force.projected:.3g}, "
        f"a_t {fab.tangential_force.projected:.3g}; weak contacts carry "
        f"{100 * part.deviator_share_weak:.0f}% of q"
    )
    _ok(
        ctx,
        SPEC_FABRIC,
        n=fab.n_contacts,
        estimate=fab.relative_error,
        ci=fab.relative_error_ci,
        verdict=verdict,
        caveats=[
            f"one state (frame {a}, p = {s.pressure / 1e3:.4g} kN/m); the interval is "
            "conditional on the packing"
        ],
        frames=(a,),
        details=det,
    )
