"""The paper's claims pooled over seeds (forcenet.workflows.seed_pooling)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats

from forcenet.cli import main
from forcenet.errors import InputError
from forcenet.pooling import pool
from forcenet.workflows.seed_pooling import pool_claims, pooled_claims_table


def _report(seed, slope, se, share, slope2=None):
    """A report.json with two claims: a slope with a CI (and a second reading), a share."""
    ci = [slope - 1.96 * se, slope + 1.96 * se]
    tests = [
        {
            "name": "deviatoric_growth_y",
            "run": "isobaric",
            "status": "ok",
            "estimate": round(slope, 4),
            "ci": [round(c, 4) for c in ci],
            "prediction": 1.0,
            "exact": {"estimate": slope, "ci": ci, "se": se},
        }
    ]
    claim = {
        "claim": "Eq. 6 slope along y",
        "paper": "1.0 +/- 0.028",
        "test": "deviatoric_growth_y",
        "run": "isobaric",
        "ours": round(slope, 4),
        "ci": [round(c, 4) for c in ci],
    }
    if slope2 is not None:
        ci2 = [slope2 - 1.96 * se, slope2 + 1.96 * se]
        tests.append(
            {
                **tests[0],
                "run": "isobaric-compressed",
                "estimate": slope2,
                "exact": {"estimate": slope2, "ci": ci2, "se": se},
            }
        )
        claim.update(ours_2=round(slope2, 4), ci_2=ci2)
    share_claim = {
        "claim": "Share elastic",
        "paper": "not measured",
        "test": "elastic_response",
        "run": "hydrostatic",
        "ours": share,
        "ci": None,
    }
    return {"claims": [claim, share_claim], "tests": tests}


SEEDS = {
    1: (0.80, 0.01, 0.97),
    2: (0.84, 0.012, 0.99),
    3: (0.78, 0.009, 0.98),
    4: (0.83, 0.01, 0.96),
}


def test_slope_claim_is_the_random_effects_pool_of_the_unrounded_numbers():
    reps = {s: _report(s, *v) for s, v in SEEDS.items()}
    col = pool_claims(reps)[0]["readings"]["1"]
    y = [v[0] for v in SEEDS.values()]
    se = [v[1] for v in SEEDS.values()]
    want = pool(y, se, prediction=1.0, ci="modified-hksj")
    assert col["k"] == 4
    assert col["pooled"]["estimate"] == pytest.approx(want.estimate, rel=1e-3)
    assert col["pooled"]["ci"] == pytest.approx(list(want.ci), rel=1e-3)
    assert col["pooled"]["tau"] == pytest.approx(math.sqrt(want.tau2), rel=1e-3)
    assert "differs from 1" in col["pooled"]["verdict"]
    assert col["sd"] == pytest.approx(np.std(y, ddof=1), rel=1e-3)
    assert (col["min"], col["max"]) == (0.78, 0.84)
    assert [r["seed"] for r in col["seeds"]] == [1, 2, 3, 4]
    # the seeds disagree far beyond their own intervals: the pooled interval is wider
    # than any seed's, as a protocol-level interval must be
    lo, hi = col["pooled"]["ci"]
    assert hi - lo > 2 * 1.96 * max(se)


def test_claim_without_interval_gets_the_t_interval_of_the_seed_mean():
    reps = {s: _report(s, *v) for s, v in SEEDS.items()}
    col = pool_claims(reps)[1]["readings"]["1"]
    x = np.array([v[2] for v in SEEDS.values()])
    # a share: the t interval of the mean logit, back-transformed (stays inside (0, 1))
    z = np.log(x / (1 - x))
    half = stats.t.ppf(0.975, 3) * z.std(ddof=1) / 2
    want = 1 / (1 + np.exp(-(z.mean() + np.array([-half, half]))))
    assert col["pooled"] is None
    assert col["mean"] == pytest.approx(x.mean(), rel=1e-3)
    assert col["mean_ci"] == pytest.approx(want.tolist(), rel=1e-3)
    assert "logit" in col["mean_ci_method"]
    assert 0 < col["mean_ci"][0] < col["mean"] < col["mean_ci"][1] < 1


def test_unbounded_claim_without_interval_gets_the_plain_t_interval():
    reps = {s: _report(s, *v) for s, v in SEEDS.items()}
    for s, (_, _, z) in zip(reps, [(0, 0, 28.6), (0, 0, 31.3), (0, 0, 29.0), (0, 0, 29.1)]):
        reps[s]["claims"][1].update(test="force_tail", claim="Vuong z", ours=z)
    col = pool_claims(reps)[1]["readings"]["1"]
    x = np.array([28.6, 31.3, 29.0, 29.1])
    half = stats.t.ppf(0.975, 3) * x.std(ddof=1) / 2
    assert col["mean_ci"] == pytest.approx([x.mean() - half, x.mean() + half], rel=1e-3)
    assert col["mean_ci_method"] == "t interval of the mean over seeds"


def test_a_share_of_exactly_one_is_clipped_not_logit():
    reps = {s: _report(s, *v) for s, v in SEEDS.items()}
    reps[2]["claims"][1]["ours"] = 1.0
    col = pool_claims(reps)[1]["readings"]["1"]
    assert col["mean_ci"][1] == 1.0 and "clipped" in col["mean_ci_method"]


def test_second_reading_pooled_from_its_own_run():
    reps = {s: _report(s, *v, slope2=1.0 + 0.01 * s) for s, v in SEEDS.items()}
    e = pool_claims(reps)[0]
    assert set(e["readings"]) == {"1", "2"}
    r2 = e["readings"]["2"]
    assert r2["run"] == "isobaric-compressed"
    assert r2["pooled"]["estimate"] == pytest.approx(1.025, abs=2e-3)
    table = pooled_claims_table(pool_claims(reps))
    assert "| seed 1 [95% CI] | over 4 seeds [95% CI] |" in table
    assert "R1 0.8 [" in table and "; R2 1.01 [" in table


def test_coverage_of_the_pooled_slope_over_synthetic_seeds():
    """Seeds drawn around a known protocol value 0.9 with between-seed sd 0.02 and
    per-seed se 0.01: the pooled 95% interval covers 0.9 in about 95% of 400 trials."""
    rng = np.random.default_rng(7)
    hits = 0
    trials = 400
    for _ in range(trials):
        reps = {}
        for s in range(1, 5):
            true = 0.9 + 0.02 * rng.standard_normal()
            reps[s] = _report(s, true + 0.01 * rng.standard_normal(), 0.01, 0.98)
        lo, hi = pool_claims(reps)[0]["readings"]["1"]["pooled"]["ci"]
        hits += lo <= 0.9 <= hi
    # modified HKSJ is conservative: at least nominal within binomial noise (sd 1.1%)
    assert hits / trials >= 0.92


def test_reports_of_different_claims_are_refused():
    a, b = _report(1, 0.8, 0.01, 0.9), _report(2, 0.8, 0.01, 0.9)
    b["claims"][1]["claim"] = "another"
    with pytest.raises(InputError, match="different claims"):
        pool_claims({1: a, 2: b})


def test_cli_refuses_one_seed_and_seed_with_seeds(tmp_path, capsys):
    assert main(["reproduce", "--seeds", "3", "--out", str(tmp_path / "o")]) == 2
    assert "pooling needs at least 2" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()
    with pytest.raises(SystemExit) as e:
        main(["reproduce", "--seed", "1", "--seeds", "1-2", "--out", str(tmp_path / "o")])
    assert e.value.code == 2
    assert main(["reproduce", "--seeds", "2-1", "--out", str(tmp_path / "o")]) == 2
    assert "runs backwards" in capsys.readouterr().err
