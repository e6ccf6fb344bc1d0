"""Errors-in-variables Eq. 4 slopes (Deming, SIMEX) for noisy measured forces: known
answers, the option of hydrostatic_growth and the CLI, and their calibration (OLS
biased low by the predicted attenuation, Deming and SIMEX covering the true slope)."""

import json

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.optimize import minimize_scalar

from forcenet.core.contacts import ContactSet
from forcenet.core.matching import match_contacts
from forcenet.errors import DegenerateDataError, InputError
from forcenet.growth import (
    fit_deming_growth,
    fit_proportional,
    fit_simex_growth,
    hydrostatic_growth,
    pegs_force_variance,
)
from forcenet.growth._calibration import eiv_coverage
from forcenet.io.synthetic import make_packing, scaled_sequence


@pytest.fixture(scope="module")
def noisy_pair():
    """A synthetic 200 -> 210 N/m increment (slope 1) with 10% force noise in both states
    (multiplicative, so that no force turns negative), and the RMS noise SD (N)."""
    a, b = scaled_sequence(make_packing(400, seed=5, pressure=200.0), [200.0, 210.0])
    rng = np.random.default_rng(3)
    out = []
    for s in (a, b):
        c = s.contacts
        z = np.clip(rng.standard_normal(c.fn.size), -3, 3)
        fn = c.fn * (1 + 0.1 * z)
        out.append(s.with_(contacts=ContactSet(**{**c.arrays(), "fn": fn})))
    sd = 0.1 * float(np.sqrt(np.mean(a.contacts.fn**2)))
    return out[0], out[1], sd


def _data(seed=0, n=3000, ratio=0.05, noise=0.1):
    rng = np.random.default_rng(seed)
    xi = rng.exponential(1.0, n)
    f0 = xi + noise * rng.standard_normal(n)
    f1 = xi * (1 + ratio) + noise * rng.standard_normal(n)
    return f0, f1, ratio


# ---------------------------------------------------------------------------------------
# known answers
def test_deming_slope_minimises_the_weighted_orthogonal_distance():
    f0, f1, r = _data()
    v0, v1 = 0.01, 0.02
    fit = fit_deming_growth(f0, f1, r, var_ref=v0, var_cur=v1)
    n = f0.size
    opt = minimize_scalar(
        lambda b: np.sum((f1 - b * f0) ** 2) / (n * v1 + b * b * n * v0),
        bounds=(0.5, 1.5),
        method="bounded",
        options={"xatol": 1e-13},
    )
    assert_allclose(fit.slope, (opt.x - 1) / r, rtol=0, atol=1e-7)
    assert fit.method == "deming" and "Deming" in fit.description


def test_deming_without_reference_noise_is_the_ols_slope():
    f0, f1, r = _data(1)
    fit = fit_deming_growth(f0, f1, r, var_ref=0.0, var_cur=0.01)
    ols = fit_proportional(f0 * r, f1 - f0)
    assert_allclose(fit.slope, ols.slope, rtol=0, atol=1e-10)
    assert_allclose(fit.slope_ols, ols.slope, rtol=0, atol=1e-12)


def test_simex_recovers_the_slope_the_naive_fit_misses():
    f0, f1, r = _data(2, n=20000)
    fit = fit_simex_growth(f0, f1, r, var_ref=0.01, rng=0, n_sim=20)
    # OLS limit (b - A/r) / (1 + A) with A = 0.01 / E[xi^2] = 0.005
    assert_allclose(fit.slope_ols, (1 - 0.005 / r) / 1.005, rtol=0, atol=0.05)  # 3 SD
    assert fit.ci[0] < 1.0 < fit.ci[1] and fit.slope_ols < fit.ci[0]
    # the extrapolation starts at the naive fit and falls as noise is added
    assert_allclose(fit.simex_slopes[0], fit.slope_ols, rtol=0, atol=1e-12)
    assert np.all(np.diff(fit.simex_slopes) < 0)
    assert fit.simex_zetas == (0.0, 0.5, 1.0, 1.5, 2.0)
    assert_allclose(fit.reliability, 1 / 1.005, rtol=0, atol=2e-3)


def test_simex_is_reproducible_with_a_seed():
    f0, f1, r = _data(4)
    a = fit_simex_growth(f0, f1, r, var_ref=0.01, rng=7)
    b = fit_simex_growth(f0, f1, r, var_ref=0.01, rng=7)
    assert a.slope == b.slope and a.ci == b.ci


def test_particle_clustered_interval_is_wider_with_shared_particle_noise():
    rng = np.random.default_rng(5)
    n_p, n = 500, 1500
    pairs = np.sort(rng.choice(n_p, size=(n, 2), replace=True), axis=1)
    pairs = pairs[pairs[:, 0] != pairs[:, 1]]
    n = pairs.shape[0]
    xi = rng.exponential(1.0, n)
    z = rng.standard_normal(n_p)
    f0 = xi + 0.05 * rng.standard_normal(n)
    f1 = xi * 1.05 + 0.05 * (z[pairs[:, 0]] + z[pairs[:, 1]]) + 0.05 * rng.standard_normal(n)
    plain = fit_deming_growth(f0, f1, 0.05, var_ref=0.0025, var_cur=0.0075)
    clus = fit_deming_growth(f0, f1, 0.05, var_ref=0.0025, var_cur=0.0075, pairs=pairs)
    assert clus.slope == plain.slope and clus.n_clusters == np.unique(pairs).size
    assert clus.se > 1.3 * plain.se and plain.n_clusters is None


def test_input_errors_name_the_value():
    f0, f1, r = _data()
    with pytest.raises(InputError, match="ratio"):
        fit_deming_growth(f0, f1, 0.0, var_ref=0.01, var_cur=0.01)
    with pytest.raises(InputError, match="var_ref"):
        fit_deming_growth(f0, f1, r, var_ref=-1.0, var_cur=0.01)
    with pytest.raises(DegenerateDataError, match="noise"):
        fit_deming_growth(f0, f1, r, var_ref=0.0, var_cur=0.0)
    with pytest.raises(DegenerateDataError, match="SIMEX needs noise"):
        fit_simex_growth(f0, f1, r, var_ref=0.0)
    with pytest.raises(InputError, match="n_sim"):
        fit_simex_growth(f0, f1, r, var_ref=0.01, n_sim=1)
    with pytest.raises(InputError, match="same length"):
        fit_deming_growth(f0[:-1], f1, r, var_ref=0.01, var_cur=0.01)


# ---------------------------------------------------------------------------------------
# the option of hydrostatic_growth
def test_hydrostatic_growth_default_is_unchanged_and_method_adds_the_eiv_fit(noisy_pair):
    a, b, sd = noisy_pair
    base = hydrostatic_growth(a, b, which="normal")
    assert base.fit_eiv is None and "fit_eiv" not in base.to_dict()
    dem = hydrostatic_growth(a, b, which="normal", method="deming", noise=sd)
    # the OLS fit is the same; the verdict is the Deming one
    assert dem.fit.to_dict() == base.fit.to_dict()
    assert dem.fit_eiv.method == "deming" and dem.verdict == dem.fit_eiv.verdict
    assert "deming" in dem.verdict and "errors in variables: deming" in dem.summary()
    assert dem.to_dict()["fit_eiv"]["method"] == "deming"
    # noise attenuates OLS; Deming undoes it (true slope 1)
    assert base.fit.slope < 0.9 and dem.fit_eiv.ci[0] < 1.0 < dem.fit_eiv.ci[1]
    sim = hydrostatic_growth(a, b, which="normal", method="simex", noise=sd, rng=1)
    assert sim.fit_eiv.method == "simex" and sim.fit_eiv.ci[0] < 1.0 < sim.fit_eiv.ci[1]
    assert sim.fit_eiv.n_clusters == dem.fit_eiv.n_clusters == base.fit.n_clusters


def test_pegs_noise_comes_from_the_two_sided_scatter(noisy_pair):
    a, b, _ = noisy_pair
    rng = np.random.default_rng(9)
    states, half = [], []
    for s in (a, b):
        fn = s.contacts.fn
        d = 0.1 * fn.mean() * rng.standard_normal(fn.size)
        states.append(s.with_(extra={"pegs_f_i": fn + d, "pegs_f_j": fn - d}))
        half.append(d)
    a, b = states
    r = hydrostatic_growth(a, b, which="normal", method="deming", noise="pegs")
    m = match_contacts(a, b)
    f0 = a.contacts.fn[m.ref_index]
    f1 = b.contacts.fn[m.cur_index]
    v0 = pegs_force_variance(a, m.ref_index)
    # (f_i - f_j)^2 / 4 = d^2: the variance of the stored mean of the two sides
    assert_allclose(v0, half[0][m.ref_index] ** 2, rtol=1e-9, atol=0)
    pairs = np.column_stack([a.contacts.i[m.ref_index], a.contacts.j[m.ref_index]])
    v1 = pegs_force_variance(b, m.cur_index)
    direct = fit_deming_growth(
        f0, f1, r.dp / r.p_ref, var_ref=v0, var_cur=v1, measured=True, pairs=pairs
    )
    assert r.fit_eiv.slope == direct.slope and r.fit_eiv.ci == direct.ci
    assert "PeGS" in r.fit_eiv.noise_source and "measured" in r.fit_eiv.description


def test_hydrostatic_growth_option_errors(noisy_pair):
    a, b, _ = noisy_pair
    with pytest.raises(InputError, match="'ols', 'deming' or 'simex'"):
        hydrostatic_growth(a, b, method="odr", noise=0.1)
    with pytest.raises(InputError, match="needs noise"):
        hydrostatic_growth(a, b, method="deming")
    with pytest.raises(InputError, match="used only by"):
        hydrostatic_growth(a, b, noise=0.1)
    with pytest.raises(InputError, match="SD >= 0"):
        hydrostatic_growth(a, b, method="simex", noise=-0.1)
    with pytest.raises(InputError, match="pegs_f_i"):
        hydrostatic_growth(a, b, method="deming", noise="pegs")


def test_cli_method_option(tmp_path, noisy_pair, capsys):
    from forcenet.cli import main
    from forcenet.io.gsd import write_trajectory

    path = tmp_path / "noisy.gsd"
    a, b, sd = noisy_pair
    write_trajectory(path, [a, b])
    out = tmp_path / "g.json"
    args = ["analyze", "growth", str(path), "--test", "hydrostatic", "--normal-only"]
    rc = main(args + ["--method", "simex", "--noise", f"{sd!r}", "--json", str(out)])
    assert rc == 0
    eq4 = json.loads(out.read_text())["results"]["eq4"]
    direct = hydrostatic_growth(a, b, which="normal", method="simex", noise=sd, rng=0)
    assert eq4["fit_eiv"]["method"] == "simex"
    assert_allclose(eq4["fit_eiv"]["slope"], direct.fit_eiv.slope, rtol=0, atol=1e-12)
    capsys.readouterr()
    assert main(args + ["--noise", "0.1"]) == 2
    assert "--noise 0.1 needs --method" in capsys.readouterr().err
    assert main(args + ["--method", "deming"]) == 2
    assert "needs --noise" in capsys.readouterr().err
    assert main(args + ["--method", "deming", "--noise", "a,b"]) == 2
    assert "'a,b'" in capsys.readouterr().err
    assert (
        main(["analyze", "growth", str(path), "--path", "--method", "deming", "--noise", "1"]) == 2
    )
    assert "Eq. 4 test only" in capsys.readouterr().err
    # PeGS extras survive the trajectory file: --noise pegs reads them back
    pegs = []
    for s in (a, b):
        fn = s.contacts.fn
        pegs.append(s.with_(extra={"pegs_f_i": 1.1 * fn, "pegs_f_j": 0.9 * fn}))
    path2 = tmp_path / "pegs.gsd"
    write_trajectory(path2, pegs)
    args2 = ["analyze", "growth", str(path2), "--test", "hydrostatic", "--normal-only"]
    out2 = tmp_path / "p.json"
    assert main(args2 + ["--method", "deming", "--noise", "pegs", "--json", str(out2)]) == 0
    eq4 = json.loads(out2.read_text())["results"]["eq4"]
    direct = hydrostatic_growth(*pegs, which="normal", method="deming", noise="pegs")
    assert_allclose(eq4["fit_eiv"]["slope"], direct.fit_eiv.slope, rtol=0, atol=1e-12)
    assert "PeGS" in eq4["fit_eiv"]["noise_source"]


# ---------------------------------------------------------------------------------------
# calibration
def _check_calibration(res, n_rep):
    se_mean = {m: res[m]["sd_slope"] / np.sqrt(n_rep) for m in ("ols", "deming", "simex")}
    # OLS: biased low by the predicted attenuation (b - A/r) / (1 + A)
    assert res["expected_ols"] < 0.93
    assert abs(res["ols"]["mean_slope"] - res["expected_ols"]) < 4 * se_mean["ols"] + 0.005
    assert res["ols"]["coverage"] < 0.8
    for m in ("deming", "simex"):
        assert abs(res[m]["mean_slope"] - 1.0) < 4 * se_mean[m] + 0.005, (m, res[m])
        assert 0.9 <= res[m]["coverage"] <= 0.98, (m, res[m])


def test_eiv_calibration_200_replicates():
    _check_calibration(eiv_coverage(200, seed=11, kind="stated", n_sim=10), 200)


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["stated", "pegs"])
def test_eiv_calibration_1000_replicates(kind):
    kw = dict(ratio=0.1, noise=0.1) if kind == "pegs" else {}
    res = eiv_coverage(1000, seed=21, kind=kind, **kw)
    _check_calibration(res, 1000)
    for m in ("deming", "simex"):
        assert 0.93 <= res[m]["coverage"] <= 0.97
