"""Random-effects pooling: known answers, calibration, errors."""

import warnings

import numpy as np
import pytest
from numpy.testing import assert_allclose

from forcenet.errors import DegenerateDataError, InputError
from forcenet.pooling import pool, se_from_ci


def _trials(k, tau, n_trials, seed):
    rng = np.random.default_rng(seed)
    covered = 0
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for _ in range(n_trials):
            se = rng.uniform(0.01, 0.03, k)
            theta = 1.0 + rng.normal(0.0, tau, k)
            y = theta + rng.normal(0.0, se)
            r = pool(y, se)
            covered += r.ci[0] <= 1.0 <= r.ci[1]
    return covered / n_trials


@pytest.mark.parametrize("k,tau", [(4, 0.0), (6, 0.02), (12, 0.01)])
def test_ci_coverage_near_nominal(k, tau):
    # 1000 trials: binomial sd of the coverage is 0.007; HKSJ runs a little below
    # nominal for few members (0.93-0.95 measured), so accept [0.915, 0.975].
    cov = _trials(k, tau, 1000, seed=k)
    assert 0.915 <= cov <= 0.975


def test_identical_members_pool_to_common_value():
    r = pool([1.1, 1.1, 1.1], [0.05, 0.05, 0.05], prediction=1.0)
    assert_allclose(r.estimate, 1.1, rtol=0, atol=1e-12)
    assert_allclose(r.tau2, 0.0, rtol=0, atol=1e-12)
    assert r.k == 3 and len(r.members) == 3
    d = r.to_dict()
    assert d["ci"][0] < 1.1 < d["ci"][1]
    assert "consistent" in r.verdict or "differs" in r.verdict


def test_heterogeneity_detected():
    rng = np.random.default_rng(3)
    y = 1.0 + rng.normal(0, 0.2, 10)
    r = pool(y, np.full(10, 0.01))
    assert r.tau2 > 0.01
    assert r.i2 > 0.9
    assert r.q_pvalue < 1e-6


def test_se_from_ci_inverts_normal_interval():
    assert_allclose(se_from_ci((1 - 1.959963984540054, 1 + 1.959963984540054)), 1.0, rtol=1e-12)


@pytest.mark.parametrize(
    "args,exc,match",
    [
        (([1.0], [0.1]), DegenerateDataError, "at least 2"),
        (([1.0, 2.0], [0.1]), InputError, "standard errors"),
        (([1.0, 2.0], [0.1, -0.1]), InputError, "> 0"),
        (([1.0, np.nan], [0.1, 0.1]), InputError, "finite"),
    ],
)
def test_bad_input(args, exc, match):
    with pytest.raises(exc, match=match):
        pool(*args)


def test_report_on_a_directory_pools_shared_tests(tmp_path):
    import json

    from forcenet.cli import main
    from forcenet.io.gsd import write_trajectory
    from forcenet.io.synthetic import make_scaled_trajectory

    d = tmp_path / "ens"
    d.mkdir()
    for seed in (1, 2, 3):
        traj = make_scaled_trajectory([200.0, 210.0], n=80, seed=seed, noise=0.02)
        write_trajectory(d / f"m{seed}.gsd", traj)
    out = tmp_path / "rep"
    assert (
        main(["report", str(d), "--out", str(out), "--no-compare", "--no-figures", "--quiet"]) == 0
    )
    doc = json.loads((out / "ensemble.json").read_text())
    by_name = {p["name"]: p for p in doc["pooled"]}
    hg = by_name["hydrostatic_growth"]
    assert hg["k"] == 3
    # the members' own full-precision numbers, as written in report.json, were pooled
    rep = json.loads((out / "report.json").read_text())
    mine = [t for t in rep["tests"] if t["name"] == "hydrostatic_growth"]
    ests = sorted(t["exact"]["estimate"] for t in mine)
    assert sorted(m["estimate"] for m in hg["members"]) == ests
    assert sorted(m["se"] for m in hg["members"]) == sorted(t["exact"]["se"] for t in mine)
    for t in mine:  # the display fields are the exact ones rounded
        assert t["estimate"] == float(f"{t['exact']['estimate']:.4g}")
        assert t["ci"] == [float(f"{v:.4g}") for v in t["exact"]["ci"]]
    assert min(ests) <= hg["estimate"] <= max(ests)
