"""Tests of forcenet.growth: known answers, calibration, degenerate input."""

import json
import math
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy import stats

from forcenet.core.contacts import ContactSet
from forcenet.errors import DegenerateDataError, InputError
from forcenet.growth import (
    binned_means,
    collapse,
    deviatoric_growth,
    fit_growth_exponent,
    fit_proportional,
    growth_kernel,
    growth_path,
    hydrostatic_growth,
    principal_frame,
    strength_growth,
)
from forcenet.io.synthetic import make_packing, make_scaled_trajectory, scaled_sequence

DATA = Path(__file__).resolve().parents[1] / "data"


@pytest.fixture(scope="module")
def packing():
    return make_packing(400, seed=5, pressure=200.0)


def _with_forces(s, fn, ft=None, stress=None, **kw):
    c = s.contacts
    arrays = {**c.arrays(), "fn": fn}
    if ft is not None:
        arrays["ft"] = ft
    return s.with_(
        contacts=ContactSet(**arrays), stress=s.stress if stress is None else stress, **kw
    )


def _binomial_band(p, n, level=0.999):
    """Central ``level`` acceptance band of an observed coverage for true coverage p."""
    lo, hi = stats.binom.interval(level, n, p)
    return lo / n, hi / n


# ---------------------------------------------------------------------------------------
# known answers
@pytest.mark.parametrize("which", ["total", "normal"])
def test_exact_proportional_scaling_gives_slope_1_and_r2_1(packing, which):
    a, b = scaled_sequence(packing, [200.0, 210.0])
    r = hydrostatic_growth(a, b, which=which)
    assert_allclose(r.fit.slope, 1.0, rtol=0, atol=1e-12)
    assert_allclose(r.fit.slope_free, 1.0, rtol=0, atol=1e-9)
    assert_allclose(r.fit.r2, 1.0, rtol=0, atol=1e-12)
    assert_allclose(r.fit.r2_free, 1.0, rtol=0, atol=1e-12)
    assert r.fit.ci[1] - r.fit.ci[0] < 1e-9
    assert r.n == len(packing.contacts) and r.match["persisting_fraction_ref"] == 1.0
    assert_allclose(r.dp / r.p_ref, 0.05, rtol=1e-12, atol=0)
    assert_allclose(r.bins.ratio_mean, 1.0, rtol=0, atol=1e-9)
    assert r.fit.consistent and r.verdict.startswith("consistent with slope 1")
    assert r.which == which


def test_normal_only_differs_from_total_when_ft_grows_differently(packing):
    a = packing
    c = a.contacts
    # normal forces grow by dp/p, tangential ones do not at all
    b = _with_forces(a, c.fn * 1.1, c.ft, stress=a.stress * 1.1)
    rn = hydrostatic_growth(a, b, which="normal")
    rt = hydrostatic_growth(a, b, which="total")
    assert_allclose(rn.fit.slope, 1.0, rtol=0, atol=1e-12)
    assert rt.fit.slope < 1.0 - 1e-3


def test_uses_measured_not_target_stress(packing):
    a, b = scaled_sequence(packing, [200.0, 220.0])
    b = b.with_(target_stress=np.eye(2) * 1e6)
    r = hydrostatic_growth(a, b)
    assert_allclose(r.p_cur, 220.0, rtol=1e-12, atol=0)
    assert_allclose(r.fit.slope, 1.0, rtol=0, atol=1e-12)


def test_unloading_gives_negative_dp_and_slope_1(packing):
    a, b = scaled_sequence(packing, [200.0, 180.0])
    r = hydrostatic_growth(a, b)
    assert r.dp < 0
    assert_allclose(r.fit.slope, 1.0, rtol=0, atol=1e-12)
    k = growth_kernel(a, b)
    assert_allclose(k.exponent, 1.0, rtol=0, atol=1e-6)
    assert k.amplitude < 0


def test_known_slope_other_than_1_is_recovered_and_rejected(packing):
    a = packing
    f = a.contacts.fn
    b = _with_forces(a, f * (1 + 0.8 * 0.1), stress=a.stress * 1.1)
    r = hydrostatic_growth(a, b, which="normal")
    assert_allclose(r.fit.slope, 0.8, rtol=0, atol=1e-10)
    assert not r.fit.consistent and "rejected" in r.verdict


def test_weak_contact_deviation_shows_in_bins_and_split_fits(packing):
    a = packing
    f = a.contacts.fn
    # weak contacts (below the mean force) grow at 0.5 of the rate, strong ones at 1
    rate = np.where(f < f.mean(), 0.5, 1.0)
    b = _with_forces(a, f * (1 + rate * 0.05), stress=a.stress * 1.05)
    r = hydrostatic_growth(a, b, which="normal", n_bins=8)
    assert_allclose(r.fit_weak.slope, 0.5, rtol=0, atol=1e-10)
    assert_allclose(r.fit_strong.slope, 1.0, rtol=0, atol=1e-10)
    assert r.bins.ratio_mean[0] == pytest.approx(0.5, abs=1e-9)
    assert r.bins.ratio_mean[-1] == pytest.approx(1.0, abs=1e-9)
    assert 0.5 < r.fit.slope < 1.0


def test_strength_growth_exact_and_json(packing):
    a, b = scaled_sequence(packing, [200.0, 230.0])
    r = strength_growth(a, b)
    assert r.level == "particle" and r.match is None
    assert_allclose(r.fit.slope, 1.0, rtol=0, atol=1e-12)
    assert r.n == np.count_nonzero(a.contacts.strength(a.n_particles) > 0)
    json.dumps(r.to_dict())
    assert "particle" in r.summary()


def test_deviatoric_opposite_signed_increments_slope_1_both_axes(packing):
    # the paper's isobaric case: q/p = 0.1 at p = const, then d sigma_y = -d sigma_x
    ref = packing.with_(stress=np.diag([180.0, 220.0]))
    a, b = scaled_sequence(ref, [(180.0, 220.0), (178.0, 222.0)])
    r = deviatoric_growth(a, b)
    assert r.opposite_signs and r.frame_source == "mean stress of the two states"
    assert [d.label for d in r.directions] == ["x", "y"]
    assert_allclose(r.q_over_p_ref, 0.1, rtol=1e-12, atol=0)
    for d in r.directions:
        assert_allclose(d.fit.slope, 1.0, rtol=0, atol=1e-10)
        assert_allclose(d.fit.r2, 1.0, rtol=0, atol=1e-10)
    assert r.directions[0].dsigma < 0 < r.directions[1].dsigma
    assert r.verdict.startswith("consistent")
    json.dumps(r.to_dict())
    d = r.to_dict(include_data=True)
    assert len(d["directions"][0]["x"]) == r.n


def test_deviatoric_in_a_rotated_principal_frame(packing):
    # rotate the whole packing by 30 degrees: the stress and the growth rotate too
    th = math.radians(30.0)
    rot = np.array([[math.cos(th), -math.sin(th)], [math.sin(th), math.cos(th)]])
    c = packing.contacts
    f0 = c.forces()
    # forces of a state whose principal stresses are (180, 220) along rot's columns
    sig0 = rot @ np.diag([180.0, 220.0]) @ rot.T
    sig1 = rot @ np.diag([170.0, 230.0]) @ rot.T
    scale = rot @ np.diag([170.0 / 180.0, 230.0 / 220.0]) @ rot.T
    f1 = f0 @ scale.T

    def state(f, sig):
        fn = np.einsum("ca,ca->c", f, c.normal)
        ft = np.einsum("ca,ca->c", f, c.tangent)
        ok = fn >= 0
        return ok, (fn, ft, sig)

    ok0, s0 = state(f0, sig0)
    ok1, s1 = state(f1, sig1)
    keep = ok0 & ok1
    a = _with_forces(packing.with_(contacts=c.select(keep)), s0[0][keep], s0[1][keep], s0[2])
    b = _with_forces(packing.with_(contacts=c.select(keep)), s1[0][keep], s1[1][keep], s1[2])
    r = deviatoric_growth(a, b)
    assert_allclose([d.angle_deg for d in r.directions], [30.0, 120.0], rtol=0, atol=1e-9)
    assert [d.label for d in r.directions] == ["e1", "e2"]
    for d in r.directions:
        assert_allclose(d.fit.slope, 1.0, rtol=0, atol=1e-9)
    # the x-y frame is the wrong one here
    rx = deviatoric_growth(a, b, frame="axes")
    assert max(abs(d.fit.slope - 1.0) for d in rx.directions) > 0.05


def test_default_frame_survives_a_nearly_isotropic_reference(packing):
    # start of an isobaric path: the reference's eigenvectors are set by noise (a
    # small shear), the increment is along x and y
    ref = packing.with_(stress=np.array([[200.0, 0.3], [0.3, 200.2]]))
    a, b = scaled_sequence(ref, [(200.0, 200.2), (190.0, 210.2)])
    r = deviatoric_growth(a, b)
    assert [d.label for d in r.directions] == ["x", "y"]
    for d in r.directions:
        assert abs(d.fit.slope - 1.0) < 0.02
    noisy = deviatoric_growth(a, b, frame="stress")
    assert [d.label for d in noisy.directions] == ["e1", "e2"]
    # in the noise-set frame the growth rule explains almost nothing of df_i
    assert min(d.fit.r2 for d in r.directions) > 0.95
    assert max(d.fit.r2 for d in noisy.directions) < 0.3


def test_principal_frame_isotropic_falls_back_to_increment():
    e, src = principal_frame(np.eye(2) * 5.0, [[1.0, 0.0], [0.0, -1.0]])
    assert src == "increment"
    assert_allclose(np.abs(e), np.eye(2), rtol=0, atol=1e-12)
    e, src = principal_frame(np.eye(2) * 5.0)
    assert src == "axes"


def test_collapse_exact_and_persisting_fraction():
    traj = make_scaled_trajectory([200.0, 400.0, 600.0, 800.0, 1000.0], n=300, seed=4)
    r = collapse(traj, ref_frame=0)
    assert len(r.states) == 4
    for s in r.states:
        assert_allclose([s.ratio_median, s.ratio_q25, s.ratio_q75], 1.0, rtol=0, atol=1e-12)
        assert s.persisting_fraction_ref == 1.0
    assert_allclose(r.fit.slope, 1.0, rtol=0, atol=1e-12)
    assert r.tracked_f.shape == (5, 5)
    # the inset contacts grow linearly with p (Eq. 5)
    assert_allclose(
        r.tracked_f / r.tracked_f[:, :1], np.tile(r.tracked_p / r.p0, (5, 1)), rtol=1e-12, atol=0
    )
    assert r.tracked_f0.tolist() == sorted(r.tracked_f0.tolist())
    json.dumps(r.to_dict())


def test_collapse_counts_lost_contacts_per_state():
    traj = make_scaled_trajectory([200.0, 300.0, 400.0], n=300, seed=4)
    rng = np.random.default_rng(3)
    m = len(traj[0].contacts)
    keep1 = rng.random(m) > 0.05
    keep2 = keep1 & (rng.random(m) > 0.05)
    t = [
        traj[0],
        traj[1].with_(contacts=traj[1].contacts.select(keep1)),
        traj[2].with_(contacts=traj[2].contacts.select(keep2)),
    ]
    r = collapse(t)
    assert_allclose(
        [s.persisting_fraction_ref for s in r.states],
        [keep1.mean(), keep2.mean()],
        rtol=0,
        atol=1e-12,
    )
    assert r.n_always == keep2.sum()
    assert_allclose(r.persisting_fraction_min, keep2.mean(), rtol=0, atol=1e-12)


def test_collapse_reference_in_the_middle():
    traj = make_scaled_trajectory([200.0, 400.0, 600.0], n=200, seed=8)
    r = collapse(traj, ref_frame=1)
    assert r.p0 == pytest.approx(400.0, rel=1e-12)
    assert [s.index for s in r.states] == [0, 2]
    assert_allclose([s.p_ratio for s in r.states], [0.5, 1.5], rtol=1e-12, atol=0)


def test_growth_path_hydrostatic_and_isobaric_segments(packing):
    ref = packing.with_(stress=np.diag([200.0, 200.0]))
    seq = scaled_sequence(ref, [(200.0, 200.0), (210.0, 210.0), (205.0, 215.0), (200.0, 220.0)])
    c = seq[3].contacts
    sliding = np.zeros(len(c), bool)
    sliding[: len(c) // 10] = True
    seq[3] = seq[3].with_(contacts=ContactSet(**{**c.arrays(), "sliding": sliding}))
    r = growth_path(seq)
    assert len(r.points) == 3
    assert_allclose(r.points[0].eq4.slope, 1.0, rtol=0, atol=1e-12)
    # the last two pairs keep p constant: Eq. 4 is skipped, Eq. 6 is exact
    for pt in r.points[1:]:
        assert pt.eq4 is None and "dp" in pt.note
    # a servo-noise dp on a deviatoric increment does not make Eq. 4 testable
    noisy = [seq[1], seq[2].with_(stress=seq[2].stress * (1 + 1e-4))]
    pt = growth_path(noisy).points[0]
    assert pt.eq4 is None and "mainly deviatoric" in pt.note
    for pt in r.points[1:]:
        for _, _dsig, ft in pt.eq6:
            assert ft is not None
            assert_allclose(ft.slope, 1.0, rtol=0, atol=1e-9)
    assert r.points[0].sliding_share == 0.0
    assert_allclose(r.points[2].sliding_share, sliding.mean(), rtol=0, atol=1e-12)
    assert all(p.change_share == 0.0 for p in r.points)
    assert r.n_tested_eq4 == 1 and r.n_consistent_eq4 == 1
    json.dumps(r.to_dict())
    assert "growth along a path" in r.summary()


# ---------------------------------------------------------------------------------------
# calibration on seeded synthetic data
def _slope_trial(rng, n, slope):
    f = rng.exponential(1.0, n)
    x = 0.05 * f
    # heteroscedastic: scatter proportional to x plus a floor
    y = slope * x + (0.3 * x + 0.003) * rng.standard_normal(n)
    return x, y


def test_hc3_slope_ci_calibrated_1000_trials():
    rng = np.random.default_rng(20261213)
    trials, n, slope = 1000, 300, 0.97
    hit = hit_c = hit_free = 0
    for _ in range(trials):
        x, y = _slope_trial(rng, n, slope)
        r = fit_proportional(x, y, prediction=slope)
        hit += r.ci[0] <= slope <= r.ci[1]
        hit_c += r.ci_classical[0] <= slope <= r.ci_classical[1]
        hit_free += r.ci_free[0] <= slope <= r.ci_free[1]
    cov, cov_c, cov_free = hit / trials, hit_c / trials, hit_free / trials
    assert 0.93 <= cov <= 0.97, cov
    assert 0.93 <= cov_free <= 0.97, cov_free
    # the classical interval ignores the heteroscedasticity and under-covers badly
    assert cov_c < 0.85, cov_c


def test_kernel_exponent_ci_calibrated():
    rng = np.random.default_rng(7)
    trials, n, a_true = 1000, 300, 1.3
    hit = 0
    est = []
    for _ in range(trials):
        f = rng.exponential(1.0, n)
        mu = -0.05 * f**a_true  # decreasing forces: every mean increment negative
        y = mu + (0.5 * np.abs(mu) + 0.005) * rng.standard_normal(n)
        r = fit_growth_exponent(f, y)
        hit += r.ci[0] <= a_true <= r.ci[1]
        est.append(r.exponent)
    cov = hit / trials
    assert 0.93 <= cov <= 0.97, cov
    assert abs(np.mean(est) - a_true) < 0.01


def test_snapshot_level_coverage_with_multiplicative_noise(packing):
    rng = np.random.default_rng(9)
    trials = 200
    hit = 0
    for _ in range(trials):
        a, b = scaled_sequence(packing, [200.0, 210.0], noise=0.01, rng=rng)
        r = hydrostatic_growth(a, b)
        hit += r.fit.ci[0] <= 1.0 <= r.fit.ci[1]
    lo, hi = _binomial_band(0.95, trials)
    assert lo <= hit / trials <= hi, hit / trials


def test_kernel_on_linear_growth_consistent_with_1(packing):
    rng = np.random.default_rng(12)
    a, b = scaled_sequence(packing, [200.0, 210.0], noise=0.02, rng=rng)
    k = growth_kernel(a, b)
    # the data are linear growth (true exponent 1): within 5 standard errors, and the
    # standard error small enough for that to mean something
    assert abs(k.exponent - 1.0) < 5 * k.se and k.se < 0.05
    # independent: the unweighted fit equals scipy's nonlinear least squares of
    # df = c f**a on the same persisting contacts
    from scipy.optimize import curve_fit

    from forcenet.core.matching import match_contacts

    m = match_contacts(a, b)
    f = a.contacts.magnitude()[m.ref_index]
    df = b.contacts.magnitude()[m.cur_index] - f
    u = growth_kernel(a, b, weights="none")
    scale = f.mean()
    (c_ref, a_ref), _ = curve_fit(
        lambda x, c, e: c * (x / scale) ** e, f, df, p0=(df.mean(), 1.0), xtol=1e-14, ftol=1e-14
    )
    assert_allclose(u.exponent, a_ref, rtol=0, atol=1e-6)
    assert "exponent" in k.summary()
    json.dumps(k.to_dict())


# ---------------------------------------------------------------------------------------
# degenerate input: clear errors, never NaN
def test_dp_zero_raises(packing):
    with pytest.raises(DegenerateDataError, match="dp = 0"):
        hydrostatic_growth(packing, packing)
    with pytest.raises(DegenerateDataError, match="dp = 0"):
        strength_growth(packing, packing)


def test_fewer_than_3_persisting_contacts_raises(packing):
    a, b = scaled_sequence(packing, [200.0, 210.0])
    b2 = b.with_(contacts=b.contacts.select(np.arange(2)))
    with pytest.raises(DegenerateDataError, match="at least 3 persisting"):
        hydrostatic_growth(a, b2)
    with pytest.raises(DegenerateDataError, match="3 persisting"):
        deviatoric_growth(a, b2)


def test_different_systems_raise(packing):
    other = make_packing(401, seed=5, pressure=210.0)
    with pytest.raises(InputError, match="particle numbers"):
        hydrostatic_growth(packing, other)
    same_n = make_packing(400, seed=6, pressure=210.0)
    with pytest.raises(InputError, match="different systems"):
        hydrostatic_growth(packing, same_n)
    with pytest.raises(InputError, match="different systems"):
        collapse([packing, same_n])


def test_deviatoric_zero_increment_along_one_axis_raises(packing):
    ref = packing.with_(stress=np.diag([180.0, 220.0]))
    a, b = scaled_sequence(ref, [(180.0, 220.0), (180.0, 225.0)])
    with pytest.raises(DegenerateDataError, match="d sigma = 0 along x"):
        deviatoric_growth(a, b)


def test_fit_proportional_degenerate_inputs():
    with pytest.raises(DegenerateDataError, match="at least 3"):
        fit_proportional([1.0, 2.0], [1.0, 2.0])
    with pytest.raises(DegenerateDataError, match="no spread"):
        fit_proportional([0.0, 0.0, 0.0], [1.0, 2.0, 3.0])
    with pytest.raises(DegenerateDataError, match="no spread"):
        fit_proportional([1.0, 2.0, 3.0], [1.0, 1.0, 1.0])
    with pytest.raises(DegenerateDataError, match="leverage"):
        fit_proportional([0.0, 0.0, 5.0], [0.1, -0.1, 5.0])
    with pytest.raises(InputError, match="finite"):
        fit_proportional([1.0, np.nan, 3.0], [1.0, 2.0, 3.0])
    with pytest.raises(InputError, match="same length"):
        fit_proportional([1.0, 2.0, 3.0], [1.0, 2.0])
    with pytest.raises(InputError, match="alpha"):
        fit_proportional([1.0, 2.0, 3.0], [1.0, 2.0, 3.5], alpha=1.5)


def test_fit_growth_exponent_degenerate_inputs():
    with pytest.raises(DegenerateDataError, match=">= 5"):
        fit_growth_exponent([1.0, 2.0, 3.0], [1.0, 2.0, 3.0])
    with pytest.raises(DegenerateDataError, match="no spread"):
        fit_growth_exponent(np.ones(20), np.arange(20.0))
    with pytest.raises(DegenerateDataError, match="no spread"):
        fit_growth_exponent(np.arange(1.0, 21.0), np.ones(20))


def test_results_never_contain_nan(packing):
    a, b = scaled_sequence(packing, [200.0, 210.0], noise=0.05, rng=1)
    for r in (hydrostatic_growth(a, b), strength_growth(a, b), growth_kernel(a, b)):
        txt = json.dumps(r.to_dict())
        assert "NaN" not in txt and "Infinity" not in txt


def test_binned_means_input_checks():
    with pytest.raises(DegenerateDataError):
        binned_means([0.0, 0.0, 1.0], [1.0, 1.0, 1.0], [1.0, 1.0, 1.0])
    with pytest.raises(InputError, match="n_bins"):
        binned_means([1.0, 2.0], [1.0, 2.0], [1.0, 2.0], n_bins=0)


# ---------------------------------------------------------------------------------------
# engine output (produced by the DEM runs; skipped until the file exists)
@pytest.mark.skipif(
    not (DATA / "quick-hydrostatic.gsd").exists(),
    reason="data/quick-hydrostatic.gsd not generated yet",
)
def test_quick_hydrostatic_increment_slope_near_1():
    import forcenet

    traj = forcenet.open(DATA / "quick-hydrostatic.gsd")
    p = np.array([s.pressure for s in traj])
    k = int(np.argmin(np.abs(p - 200.0)))
    k2 = int(np.argmin(np.abs(p - 210.0)))
    assert abs(p[k] - 200.0) < 5.0 and abs(p[k2] - 210.0) < 5.0 and k2 != k
    r = hydrostatic_growth(traj[k], traj[k2])
    assert 0.95 <= r.fit.slope <= 1.05, r.summary()


# ---------------------------------------------------------------------------------------
# figures and command line
def test_figures_draw_the_result(packing):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from forcenet import plot

    a, b = scaled_sequence(packing, [200.0, 210.0], noise=0.02, rng=3)
    r = hydrostatic_growth(a, b)
    ax = plot.growth_scatter(r)
    assert "(N)" in ax.get_xlabel() and "(N)" in ax.get_ylabel()
    # binned means drawn at the result's values
    pts = [c for c in ax.containers if hasattr(c, "lines")][0].lines[0]
    assert_allclose(pts.get_xdata(), r.bins.x_mean, rtol=1e-12, atol=0)
    ref = packing.with_(stress=np.diag([180.0, 220.0]))
    a, b = scaled_sequence(ref, [(180.0, 220.0), (178.0, 222.0)], noise=0.01, rng=4)
    d = deviatoric_growth(a, b)
    axes = plot.deviatoric_panels(d)
    assert len(axes) == 2 and "(m)" in axes[1].get_xlabel()
    traj = scaled_sequence(packing, [200.0, 300.0, 400.0], noise=0.02, rng=5)
    c = collapse(traj)
    ax = plot.collapse_cloud(c)
    assert len(ax.child_axes) == 1  # the inset of selected contacts
    assert len(ax.child_axes[0].lines) == 2 * c.tracked_f.shape[0]
    axes = plot.growth_path_profile(growth_path(traj))
    assert axes[1].get_xlabel() == "p (kN/m)"
    plt.close("all")


def test_cli_growth_json_plot_and_errors(tmp_path, packing, capsys):
    from forcenet.cli import main
    from forcenet.io.gsd import write_trajectory

    path = tmp_path / "syn.gsd"
    write_trajectory(path, scaled_sequence(packing, [200.0, 210.0, 300.0]))
    out = tmp_path / "g.json"
    png = tmp_path / "g.png"
    rc = main(
        [
            "analyze",
            "growth",
            str(path),
            "--ref-p",
            "199",
            "--to-p",
            "212",
            "--json",
            str(out),
            "--plot",
            str(png),
        ]
    )
    assert rc == 0 and png.stat().st_size > 10_000
    d = json.loads(out.read_text())
    assert d["frames"]["ref"] == 0 and d["frames"]["to"] == 1 and d["test"] == "hydrostatic"
    assert_allclose(d["results"]["eq4"]["fit"]["slope"], 1.0, rtol=0, atol=1e-12)
    assert_allclose(d["results"]["kernel"]["exponent"], 1.0, rtol=0, atol=1e-6)
    assert_allclose(d["results"]["strength"]["fit"]["slope"], 1.0, rtol=0, atol=1e-12)
    rc = main(
        ["analyze", "growth", str(path), "--path", "--normal-only", "--json", str(out), "--force"]
    )
    d = json.loads(out.read_text())
    assert rc == 0 and len(d["results"]["path"]["points"]) == 2 and d["which"] == "normal"
    rc = main(["analyze", "growth", str(path), "--test", "collapse", "--json", str(out), "--force"])
    d = json.loads(out.read_text())
    assert rc == 0 and len(d["results"]["collapse"]["states"]) == 2
    capsys.readouterr()
    assert main(["analyze", "growth", str(path), "--ref", "0", "--to", "0"]) == 2
    assert "same" in capsys.readouterr().err
    assert main(["analyze", "growth", str(path), "--ref", "1", "--ref-p", "200"]) == 2


def test_dyadic_interval_calibrated_when_contacts_of_a_particle_share_noise():
    # increments with a particle-level random effect: contacts sharing a particle are
    # correlated, HC3 (independent errors) under-covers, the dyadic interval does not
    s = make_packing(600, seed=1, pressure=200.0)
    c = s.contacts
    x = c.magnitude() * 0.05
    pairs = np.column_stack([c.i, c.j])
    rng = np.random.default_rng(31)
    trials = 500
    hit = hit_d = 0
    for _ in range(trials):
        u = 0.01 * rng.standard_normal(s.n_particles)
        y = x + (u[c.i] + u[c.j]) * np.sqrt(x / 0.05) + 0.15 * x * rng.standard_normal(x.size)
        r = fit_proportional(x, y, pairs=pairs)
        assert r.se_dyadic >= r.se and r.n_clusters == np.unique(pairs).size
        hit += r.ci[0] <= 1.0 <= r.ci[1]
        hit_d += r.ci_dyadic[0] <= 1.0 <= r.ci_dyadic[1]
    lo, hi = _binomial_band(0.95, trials)
    assert lo <= hit_d / trials <= hi, hit_d / trials
    assert hit / trials < 0.9, hit / trials


def _hc3_scores(x, y):
    sxx = x @ x
    b = (x @ y) / sxx
    return x * (y - b * x) / (1 - x * x / sxx) / sxx


def _dyadic_brute(sc, pairs):
    """O(n^2) dyadic variance: sum of s_a s_b over all point pairs (a, b), a = b
    included, whose particle sets share at least one particle (each pair once)."""
    P = np.asarray(pairs)
    share = np.zeros((len(sc), len(sc)), dtype=bool)
    for u in range(2):
        for v in range(2):
            share |= P[:, None, u] == P[None, :, v]
    return float(sc @ share @ sc)


def test_dyadic_variance_counts_points_sharing_both_particles_once():
    # repeated particle pairs (both force components of a contact, two contacts of one
    # pair, pairs given as (j, i)) and a point with i == j: against the brute force
    from forcenet.growth.regression import _dyadic_variance

    rng = np.random.default_rng(5)
    for _ in range(20):
        n_part, n = 40, 150
        base = np.array([rng.choice(n_part, 2, replace=False) for _ in range(n)])
        rep = base[rng.integers(0, n, 60)]
        pairs = np.vstack([base, rep[:, ::-1], base[:30], [[3, 3], [3, 7]]])
        sc = rng.standard_normal(len(pairs)) * rng.exponential(1.0, len(pairs))
        v, n_cl = _dyadic_variance(sc, pairs)
        assert n_cl == np.unique(pairs).size
        vb = _dyadic_brute(sc, pairs)
        assert_allclose(v, vb, rtol=1e-12, atol=1e-12 * float(np.abs(sc).sum()) ** 2)
    # through fit_proportional: the stacked components of the audit's correlated case
    x = rng.exponential(1.0, 2 * n)
    z1 = rng.standard_normal(n)
    z2 = 0.9 * z1 + math.sqrt(1 - 0.81) * rng.standard_normal(n)
    y = x + 0.3 * np.r_[z1, z2] * x
    P = np.vstack([base, base])
    r = fit_proportional(x, y, pairs=P)
    sc = _hc3_scores(x, y)
    assert_allclose(r.se_dyadic, math.sqrt(max(_dyadic_brute(sc, P), sc @ sc)), rtol=1e-12)


def test_dyadic_variance_unchanged_with_one_point_per_pair(packing):
    # one point per particle pair: exactly the former sum_p S_p^2 - sum_c s_c^2
    from forcenet.growth.regression import _dyadic_variance

    rng = np.random.default_rng(6)
    c = packing.contacts
    pairs = np.column_stack([c.i, c.j])
    assert np.unique(np.sort(pairs, axis=1), axis=0).shape[0] == len(pairs)
    for _ in range(5):
        sc = rng.standard_normal(len(pairs))
        ids, inv = np.unique(pairs, return_inverse=True)
        inv = inv.reshape(-1, 2)
        S = np.bincount(inv[:, 0], sc, ids.size) + np.bincount(inv[:, 1], sc, ids.size)
        old = float(S @ S) - float(sc @ sc)
        assert _dyadic_variance(sc, pairs) == (old, ids.size)
        assert_allclose(old, _dyadic_brute(sc, pairs), rtol=1e-12)
    x = 0.05 * c.magnitude()
    y = x * (1 + 0.1 * rng.standard_normal(x.size))
    r = fit_proportional(x, y, pairs=pairs)
    sc = _hc3_scores(x, y)
    S = np.bincount(inv[:, 0], sc, ids.size) + np.bincount(inv[:, 1], sc, ids.size)
    old = max(float(S @ S) - float(sc @ sc), float(sc @ sc))
    assert r.n_clusters == ids.size
    assert_allclose(r.se_dyadic, math.sqrt(old), rtol=1e-13)


def _eq6_null_rejections(trials, seed):
    """Seeded Eq. 6 increments with true slope 1 (400 particles, q/p = 0.1, per-contact
    noise 1%): rejection rates of x, y, of 'either outside its own 95% CI' (the former
    verdict) and of the joint verdict."""
    s = make_packing(400, seed=2).with_(stress=np.diag([900.0, 1100.0]))
    rng = np.random.default_rng(seed)
    rx = ry = either = joint = 0
    for _ in range(trials):
        a, b = scaled_sequence(s, [(900.0, 1100.0), (930.0, 1070.0)], noise=0.01, rng=rng)
        r = deviatoric_growth(a, b)
        cx, cy = (d.fit.consistent for d in r.directions)
        rx += not cx
        ry += not cy
        either += not (cx and cy)
        rej = r.verdict.startswith("slope 1 on both principal directions rejected")
        assert rej == (r.joint_p_value < 0.05)
        joint += rej
    return rx / trials, ry / trials, either / trials, joint / trials


def test_deviatoric_joint_verdict_has_nominal_size():
    # the former verdict (both separate 95% CIs hold 1) rejects 12.3% here; the joint
    # Wald test 7.3% (4.75% in 2000 trials, see the slow test below)
    trials = 300
    rx, ry, either, joint = _eq6_null_rejections(trials, seed=1)
    lo, hi = _binomial_band(0.05, trials)
    assert lo <= joint <= hi, joint
    assert either > hi, either  # the old rule fails the same band
    assert lo <= rx <= hi and lo <= ry <= hi, (rx, ry)


@pytest.mark.slow
def test_deviatoric_joint_verdict_has_nominal_size_2000_trials():
    trials = 2000
    rx, ry, either, joint = _eq6_null_rejections(trials, seed=7)
    lo, hi = _binomial_band(0.05, trials)
    assert lo <= joint <= hi, joint  # 0.0475
    assert either > 0.08, either  # 0.097: about twice the nominal 5%


def test_deviatoric_joint_wald_matches_a_direct_computation(packing):
    import statsmodels.api as sm

    from forcenet.growth.twostate import _joint_wald

    ref = packing.with_(stress=np.diag([180.0, 220.0]))
    a, b = scaled_sequence(ref, [(180.0, 220.0), (176.0, 224.0)], noise=0.02, rng=3)
    r = deviatoric_growth(a, b)
    d = r.directions
    S = np.array([_hc3_scores(q.x, q.df) for q in d])
    V = S @ S.T
    for k in range(2):  # diagonal: statsmodels HC3 of each direction
        hc3 = sm.OLS(d[k].df, d[k].x[:, None]).fit().get_robustcov_results("HC3").bse[0]
        assert_allclose(V[k, k], hc3**2, rtol=1e-10)
    dev = np.array([q.fit.slope - 1.0 for q in d])
    F = float(dev @ np.linalg.solve(V, dev)) / 2
    assert_allclose(r.joint_statistic, F, rtol=1e-9)
    assert_allclose(r.joint_p_value, stats.f.sf(F, 2, r.n - 1), rtol=1e-9)
    assert_allclose(r.slope_correlation, V[0, 1] / math.sqrt(V[0, 0] * V[1, 1]), rtol=1e-9)
    assert "joint HC3 Wald test" in r.verdict
    # one direction alone: F is the square of its t statistic, p its two-sided p-value
    f1, p1, _ = _joint_wald([d[0].fit], [d[0].x], [d[0].df], 1.0)
    assert_allclose(f1, ((d[0].fit.slope - 1) / d[0].fit.se) ** 2, rtol=1e-12)
    assert_allclose(p1, d[0].fit.p_value, rtol=1e-9)


@pytest.mark.skipif(
    not (DATA / "quick-isobaric.gsd").exists(), reason="data/quick-isobaric.gsd not generated yet"
)
def test_quick_isobaric_increment_regression_values():
    """Eq. 6 on the shipped isobaric increment (q/p = 0.1, d sigma_y = -d sigma_x =
    10 N/m). Regression guard, not evidence of correctness: the slopes are read off
    forcenet's own output of data/quick-isobaric.gsd (frames 10 -> 11 of the file
    regenerated with the CPU-independent state path, porosity 0.1548): x 0.7084
    [0.664, 0.753], y 0.8246 [0.785, 0.864] (HC3 half-widths ~0.04, so the paper's
    slope 1 is rejected on both axes). Re-pin when the file is regenerated (the
    earlier file gave 0.7426, 0.8319). The external reference is YADE's increment on
    the packing of that earlier file, stored with the reference
    (tests/test_yade_crosscode.py, test_quick_isobaric_eq6_slopes_match_yade)."""
    import forcenet

    traj = forcenet.open(DATA / "quick-isobaric.gsd")
    a, b = traj[len(traj) - 2], traj[len(traj) - 1]
    r = deviatoric_growth(a, b)
    assert r.opposite_signs and [d.label for d in r.directions] == ["x", "y"]
    assert_allclose(r.q_over_p_ref, 0.1, rtol=0, atol=1e-3)
    # regression guard: values read off forcenet's output of data/quick-isobaric.gsd
    assert_allclose([d.fit.slope for d in r.directions], [0.7084, 0.8246], rtol=0, atol=2e-3)
    assert all(d.fit.halfwidth < 0.06 for d in r.directions)
    assert not any(d.fit.consistent for d in r.directions)


def test_cli_growth_warns_on_rigid_pymunk_frames(tmp_path, capsys):
    import json

    from forcenet.cli import main
    from forcenet.io.gsd import write_trajectory
    from forcenet.io.synthetic import make_scaled_trajectory

    frames = make_scaled_trajectory([200.0, 210.0], n=80, seed=3)
    diag = {"indeterminacy_r_cold": 0.68, "indeterminacy_eps_equal": 0.73}
    frames = [s.with_(metadata={"engine": "pymunk"}, diagnostics=diag) for s in frames]
    path = tmp_path / "pm.gsd"
    write_trajectory(path, frames)
    out = tmp_path / "g.json"
    assert main(["analyze", "growth", str(path), "--json", str(out)]) == 0
    text = capsys.readouterr().out
    assert "WARNING: rigid pymunk contacts" in text and "NOT well above" in text
    assert "r = 0.68" in json.loads(out.read_text())["warnings"][0]
    # elastic (DEM) frames carry no such warning
    plain = tmp_path / "dem.gsd"
    write_trajectory(plain, make_scaled_trajectory([200.0, 210.0], n=80, seed=3))
    assert main(["analyze", "growth", str(plain), "--json", str(out), "--force"]) == 0
    assert "WARNING" not in capsys.readouterr().out
    assert "warnings" not in json.loads(out.read_text())
