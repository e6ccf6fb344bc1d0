"""Studies: file validation, local vs Dask, resume after SIGKILL, calibrated pooling."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy import stats

from forcenet.cli import main
from forcenet.errors import InputError
from forcenet.workflows.study import (
    METRICS,
    load_study,
    parse_study,
    pool_level,
    report_study,
    run_study,
    study_table,
)

ROOT = Path(__file__).resolve().parents[1]

# tiny members (N = 60, one ramp state): the tests check plumbing and identity, not physics
TINY = """
name = "tiny"
preset = "quick-isobaric"
n = 60
seeds = [1, 2]
metrics = ["eq6_x", "eq6_y", "elastic_share_y", "sliding_share", "tail_family"]
[fixed]
n_ramp = 1
[[factor]]
name = "dsigma"
levels = [5.0, 10.0]
"""


def _write(tmp_path, text, name="study.toml"):
    p = tmp_path / name
    p.write_text(text)
    return p


def _rows(out):
    return json.loads((Path(out) / "table.json").read_text())["rows"]


@pytest.fixture(scope="module")
def local_run(tmp_path_factory):
    d = tmp_path_factory.mktemp("study")
    spec = load_study(_write(d, TINY))
    res = run_study(spec, d / "local", progress=False)
    report_study(d / "local", figures=False)
    return d, spec, res


# ---------------------------------------------------------------------------------------
# the study file
def test_members_are_levels_times_seeds_seed_major():
    s = parse_study(TINY)
    assert [(m.level, m.seed) for m in s.members()] == [(0, 1), (1, 1), (0, 2), (1, 2)]
    assert s.members()[1].overrides == {"n_ramp": 1, "dsigma": 10.0}
    assert s.members()[0].n == 60


@pytest.mark.parametrize(
    "edit, needle",
    [
        (('name = "dsigma"', 'name = "frobnicate"'), "level dsigma=5"),  # replaced below
        (("levels = [5.0, 10.0]", "levels = []"), "levels must be a non-empty list"),
        (("levels = [5.0, 10.0]", "levels = [5.0, -10.0]"), "level dsigma=-10"),
        (("levels = [5.0, 10.0]", "levels = [5.0, 5.0]"), "duplicate level 5.0"),
        (("seeds = [1, 2]", "seeds = [1, 1]"), "duplicate seed 1"),
        (('preset = "quick-isobaric"', 'preset = "nope"'), "unknown preset"),
        (("[fixed]", "[fixd]"), "unknown entry 'fixd'"),
    ],
)
def test_bad_study_file_one_line_exit_2_nothing_started(tmp_path, capsys, edit, needle):
    text = TINY.replace(*edit)
    if "frobnicate" in text:
        needle = "unknown override 'frobnicate'"
    f = _write(tmp_path, text)
    out = tmp_path / "out"
    rc = main(["study", "run", str(f), "--out", str(out), "--no-progress"])
    err = capsys.readouterr().err.strip()
    assert rc == 2
    assert len(err.splitlines()) == 1 and needle in err, err
    assert str(f) in err
    assert not out.exists()


def test_duplicate_factor_names_rejected(tmp_path):
    text = TINY + '[[factor]]\nname = "dsigma"\nlevels = [1.0, 2.0]\n'
    with pytest.raises(InputError, match="duplicate factor name 'dsigma'"):
        parse_study(text)
    # a duplicated TOML key is a parse error naming the line
    with pytest.raises(InputError, match="not a valid TOML"):
        parse_study(TINY.replace("n = 60", "n = 60\nn = 70"))


def test_factor_machinery_is_generic_over_preset_keys():
    # any get_preset override (DEM parameter, grading, preparation, path) is a factor
    for key, levels in [
        ("kt_ratio", "[0.5, 1.0]"),
        ("rmax", "[1.0e-3, 1.5e-3]"),
        ("jam_ratio", "[1, 10]"),
        ("q_over_p", "[0.05, 0.1]"),
        ("n", "[60, 80]"),
    ]:
        s = parse_study(
            TINY.replace('name = "dsigma"', f'name = "{key}"').replace(
                "levels = [5.0, 10.0]", f"levels = {levels}"
            )
        )
        assert len(s.levels) == 2


# ---------------------------------------------------------------------------------------
# running
def test_local_run_table_and_prep_cache(local_run):
    d, spec, res = local_run
    assert res["failed"] == [] and res["done"] == 4
    rows = _rows(d / "local")
    assert len(rows) == 2 * len(spec.metrics)
    r = [x for x in rows if x["metric"] == "eq6_y"]
    assert [x["k"] for x in r] == [2, 2]
    assert all(x["ci_lo"] < x["estimate"] < x["ci_hi"] for x in r)
    # loading-only factor: one prepared packing per seed, shared by both levels
    assert len(list((d / "local" / "prep-cache").glob("prep-*.npz"))) == 2
    # the two levels of a seed start from the bitwise same packing
    import forcenet

    with (
        forcenet.open(d / "local/members/tiny_dsigma5_s1.gsd") as a,
        forcenet.open(d / "local/members/tiny_dsigma10_s1.gsd") as b,
    ):
        assert np.array_equal(a[0].positions, b[0].positions)
        assert not np.array_equal(a[-1].positions, b[-1].positions)


def test_dask_local_cluster_gives_the_same_table(local_run, tmp_path):
    distributed = pytest.importorskip("distributed")
    d, spec, _ = local_run
    with distributed.LocalCluster(
        n_workers=1,
        threads_per_worker=1,
        processes=False,
        protocol="tcp://",
        host="127.0.0.1",
        dashboard_address=None,
    ) as cluster:
        res = run_study(
            spec, tmp_path / "dask", scheduler=cluster.scheduler_address, progress=False
        )
    assert res["failed"] == [] and res["done"] == 4
    report_study(tmp_path / "dask", figures=False)
    assert _rows(tmp_path / "dask") == _rows(d / "local")


def _group_running(pgid):
    """Whether a process of process group ``pgid`` is still there (zombies excepted)."""
    for d in Path("/proc").iterdir():
        if not d.name.isdigit():
            continue
        try:
            stat = (d / "stat").read_text()
        except OSError:
            continue
        state, _ppid, pgrp = stat[stat.rindex(")") + 2 :].split()[:3]
        if int(pgrp) == pgid and state != "Z":
            return True
    return False


def test_killed_study_completes_only_missing_members(local_run, tmp_path):
    d, spec, _ = local_run
    f = _write(tmp_path, TINY)
    out = tmp_path / "killed"
    cmd = [
        sys.executable,
        "-m",
        "forcenet",
        "study",
        "run",
        str(f),
        "--out",
        str(out),
        "--no-progress",
    ]
    proc = subprocess.Popen(
        cmd,
        cwd=str(ROOT),
        start_new_session=True,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    deadline = time.time() + 300
    killed = False
    while time.time() < deadline and proc.poll() is None:
        done = list((out / "members").glob("*.done.json")) if out.exists() else []
        if 1 <= len(done) < 4:
            os.killpg(proc.pid, signal.SIGKILL)
            killed = True
            break
        time.sleep(0.02)
    proc.wait()
    # the members' processes of the killed group may still be exiting (their lock is then
    # rightly held): wait until none of the group is left
    end = time.time() + 60
    while _group_running(proc.pid) and time.time() < end:
        time.sleep(0.05)
    if not killed:
        pytest.skip("the study finished before it could be killed")
    before = {p.name.replace(".done.json", "") for p in (out / "members").glob("*.done.json")}
    assert 1 <= len(before) < 4
    assert not (out / "run.json").exists()
    rc = main(["study", "run", str(f), "--out", str(out), "--no-progress"])
    assert rc == 0
    st = {r["name"]: r["status"] for r in json.loads((out / "run.json").read_text())["members"]}
    assert {n for n, s in st.items() if s == "skipped"} == before
    assert {n for n, s in st.items() if s == "done"} == set(st) - before
    report_study(out, figures=False)
    assert _rows(out) == _rows(d / "local")


def test_other_study_in_same_directory_needs_force(local_run, tmp_path):
    d, _, _ = local_run
    other = parse_study(TINY.replace("seeds = [1, 2]", "seeds = [3, 4]"))
    with pytest.raises(InputError, match="another --out or --force"):
        run_study(other, d / "local", progress=False)


def test_cli_report_writes_csv_json_and_figure(local_run, capsys):
    d, _, _ = local_run
    assert main(["study", "report", str(d / "local")]) == 0
    text = capsys.readouterr().out
    assert "eq6_x" in text and "table:" in text
    csv = (d / "local" / "table.csv").read_text().splitlines()
    assert csv[0].startswith("study,level_index,level,dsigma,metric,k,estimate")
    assert len(csv) == 1 + 2 * 5
    assert (d / "local" / "study.png").stat().st_size > 10_000


# ---------------------------------------------------------------------------------------
# pooling over seeds: calibration on synthetic members with known effects
@pytest.mark.parametrize("with_ci", [True, False])
def test_pooled_level_ci_is_calibrated(with_ci):
    """Members of a level: true effect mu_l + seed effect (tau) + estimation error (se).
    The pooled 95% CI covers mu_l in ~95% of seeded trials, k = 4 and 8 seeds."""
    rng = np.random.default_rng(7)
    effects = [0.7, 0.9, 1.0, 1.3]
    trials = 250
    for k in (4, 8):
        hits = n = 0
        for _ in range(trials):
            for mu in effects:
                tau = 0.03
                se = rng.uniform(0.01, 0.04, k)
                y = mu + rng.normal(0, tau, k) + rng.normal(0, se)
                cis = [(a - 1.96 * b, a + 1.96 * b) for a, b in zip(y, se)] if with_ci else None
                r = pool_level(y, cis)
                hits += r["ci_lo"] <= mu <= r["ci_hi"]
                n += 1
        cover = hits / n
        # 1000 intervals: binomial sd 0.007; HKSJ at k = 4 is known to run slightly low
        assert 0.91 <= cover <= 0.98, (k, with_ci, cover)


def test_study_table_pools_exactly_as_pool_level(tmp_path):
    """A study directory of synthetic members: the table row equals pool_level's result."""
    spec = parse_study(TINY.replace("seeds = [1, 2]", "seeds = [1, 2, 3, 4]"))
    out = tmp_path / "syn"
    (out / "members").mkdir(parents=True)
    (out / "study.json").write_text(json.dumps({**spec.to_dict(), "source": spec.source}))
    rng = np.random.default_rng(1)
    truth = {0: 0.8, 1: 1.1}
    per = {0: [], 1: []}
    for m in spec.members():
        est = truth[m.level] + rng.normal(0, 0.02)
        ci = [est - 0.03, est + 0.03]
        per[m.level].append((est, ci))
        tests = [
            {"name": "deviatoric_growth_x", "status": "ok", "estimate": est, "ci": ci},
            {
                "name": "force_tail",
                "status": "ok",
                "estimate": 3.0,
                "details": {"best_family": "exponential" if m.seed < 4 else "gaussian"},
            },
        ]
        (out / "members" / f"{m.name}.tests.json").write_text(json.dumps({"tests": tests}))
    tab = study_table(out)
    for lev in (0, 1):
        row = [r for r in tab.select("eq6_x") if r["level_index"] == lev][0]
        ref = pool_level([e for e, _ in per[lev]], [c for _, c in per[lev]])
        assert_allclose(
            [row["estimate"], row["ci_lo"], row["ci_hi"]],
            [ref["estimate"], ref["ci_lo"], ref["ci_hi"]],
            rtol=1e-12,
            atol=0,
        )
        assert row["k"] == 4 and "random effects" in row["method"]
        fam = [r for r in tab.select("tail_family") if r["level_index"] == lev][0]
        assert fam["estimate"] == "exponential" and fam["counts"] == "exponential: 3; gaussian: 1"
        # eq6_y was never measured: the row says so instead of inventing a number
        y = [r for r in tab.select("eq6_y") if r["level_index"] == lev][0]
        assert y["k"] == 0 and y["estimate"] is None


def test_study_table_pools_the_exact_values_not_the_rounded_display(tmp_path):
    """Members whose intervals are narrower than the 4-digit display: the table pools the
    full-precision ``exact`` fields (the rounded ones would collapse to a point)."""
    spec = parse_study(TINY.replace("seeds = [1, 2]", "seeds = [1, 2, 3]"))
    out = tmp_path / "narrow"
    (out / "members").mkdir(parents=True)
    (out / "study.json").write_text(json.dumps({**spec.to_dict(), "source": spec.source}))
    per = {0: [], 1: []}
    for m in spec.members():
        est = 1.0 + 1e-5 * (m.seed - 2) + 0.1 * m.level
        ci = [est - 5e-5, est + 5e-5]
        per[m.level].append((est, ci))
        shown = [float(f"{v:.4g}") for v in (est, *ci)]
        test = {"name": "deviatoric_growth_x", "status": "ok", "estimate": shown[0]}
        test.update(ci=shown[1:], exact={"estimate": est, "ci": ci, "se": None})
        (out / "members" / f"{m.name}.tests.json").write_text(json.dumps({"tests": [test]}))
    tab = study_table(out)
    for lev in (0, 1):
        row = [r for r in tab.select("eq6_x") if r["level_index"] == lev][0]
        ref = pool_level([e for e, _ in per[lev]], [c for _, c in per[lev]])
        assert "random effects" in row["method"] and row["ci_hi"] > row["ci_lo"]
        assert_allclose([row["ci_lo"], row["ci_hi"]], [ref["ci_lo"], ref["ci_hi"]], rtol=1e-12)


def test_pooled_interval_of_a_share_stays_in_its_range():
    # a fraction near 1 over 4 seeds: the t interval reaches past 1 and is clipped there
    vals = [1.0, 0.9995, 1.0, 0.9990]
    free = pool_level(vals)
    assert free["ci_hi"] > 1.0
    r = pool_level(vals, bounds=(0.0, 1.0))
    assert r["ci_hi"] == 1.0 and r["ci_lo"] == free["ci_lo"] and r["estimate"] == free["estimate"]
    assert r["method"].endswith("CI clipped to the range [0, 1]")
    # strictly inside (0, 1): the t interval of the mean logit, inside the range by
    # construction, centred on the logit scale (asymmetric near 0 or 1)
    inside = pool_level([0.97, 0.99, 0.98, 0.995], bounds=(0.0, 1.0))
    assert inside["method"] == "mean over seeds, t CI on the logit scale"
    assert 0 < inside["ci_lo"] < inside["estimate"] < inside["ci_hi"] < 1
    plain = pool_level([0.97, 0.99, 0.98, 0.995])
    assert inside["ci_hi"] - inside["estimate"] < plain["ci_hi"] - plain["estimate"]
    assert METRICS["persisting_fraction"].bounds == (0.0, 1.0)
    assert METRICS["elastic_share"].bounds[1] == 1.0


def test_q_values_are_benjamini_hochberg_over_the_predicted_rows():
    """p from the pooled estimate's t statistic (the one behind its interval) against
    the metric's prediction; q = Benjamini-Hochberg over the rows that have a p."""
    from statsmodels.stats.multitest import multipletests

    from forcenet.workflows.study.table import _add_p_and_q

    rows = [
        {"estimate": 1.0 + d, "se": 0.01, "prediction": 1.0, "k": 4}
        for d in (0.0, 0.005, 0.03, 0.05, -0.04)
    ]
    rows.append({"estimate": "gaussian", "se": None, "prediction": None, "k": 4})
    rows.append({"estimate": 0.5, "se": 0.01, "prediction": None, "k": 4})
    _add_p_and_q(rows)
    p = [2 * stats.t.sf(abs(r["estimate"] - 1.0) / 0.01, 3) for r in rows[:5]]
    assert [r["p_value"] for r in rows[:5]] == pytest.approx(p)
    assert [r["q_value"] for r in rows[:5]] == pytest.approx(multipletests(p, method="fdr_bh")[1])
    assert rows[5]["q_value"] is None and rows[6]["p_value"] is None


def test_q_values_control_the_false_discovery_rate_on_a_synthetic_table():
    """A table of 80 rows at the prediction and 20 off it (4 seeds each, pooled the way
    the study pools): the share of false calls among rows with q < 0.05, averaged over
    200 tables, stays at or below 5%, and the rows off by 5 member SEs are found."""
    from forcenet.workflows.study.table import _add_p_and_q

    rng = np.random.default_rng(3)
    fdp, power = [], []
    for _ in range(200):
        rows, truth = [], []
        for j in range(100):
            off = j >= 80
            y = 1.0 + (0.05 if off else 0.0) + rng.normal(0, 0.01, 4)
            r = pool_level(list(y), [(v - 0.0196, v + 0.0196) for v in y])
            rows.append({**r, "prediction": 1.0})
            truth.append(off)
        _add_p_and_q(rows)
        called = [r["q_value"] < 0.05 for r in rows]
        n_called = sum(called)
        false = sum(c and not t for c, t in zip(called, truth))
        fdp.append(false / n_called if n_called else 0.0)
        power.append(sum(c and t for c, t in zip(called, truth)) / 20)
    assert np.mean(fdp) <= 0.05 + 0.01, np.mean(fdp)
    assert np.mean(power) > 0.9, np.mean(power)


def test_tail_llr_per_contact_does_not_grow_with_the_sample():
    """Vuong's z grows as sqrt(n) at a fixed per-contact preference; R / n with SE
    |R| / (|z| n) does not: exponential samples of 500 and 20 000 tail forces, fitted by
    forcenet.tails, give z far apart and per-contact ratios that agree within their CIs."""
    from forcenet import tails
    from forcenet.workflows.study.metrics import extract

    rng = np.random.default_rng(0)
    got = {}
    for n in (500, 20000):
        res = tails.analyze_tails(1.0 + rng.exponential(1.0, n), xmin=1.0)
        lr = res.comparison("exponential", "power_law")
        test = {"name": "force_tail", "status": "ok", "estimate": lr.statistic,
                "details": {"R": lr.R, "n_tail": res.n_tail}}  # fmt: skip
        got[n] = (lr.statistic, extract([test], "tail_llr_per_contact"))
    (z1, (m1, c1)), (z2, (m2, c2)) = got[500], got[20000]
    assert z2 / z1 > 3  # sqrt(40) = 6.3 in expectation
    se1, se2 = (c1[1] - c1[0]) / 3.92, (c2[1] - c2[0]) / 3.92
    assert abs(m1 - m2) < 1.96 * np.hypot(se1, se2)  # the same effect at both sizes
    assert se2 < se1 / 3  # known better with more contacts, as an estimate should be


def test_levels_are_compared_with_the_first_by_a_paired_tost():
    from forcenet.pooling import paired_equivalence
    from forcenet.workflows.study.table import TOST_MARGIN, _add_paired_equivalence

    base = {"metric": "eq6_x", "prediction": 1.0, "seeds": [1, 2, 3, 4]}
    rows = [
        {**base, "level_index": 0, "values": [0.72, 0.75, 0.70, 0.73]},
        {**base, "level_index": 1, "values": [0.721, 0.751, 0.702, 0.731]},
        {**base, "level_index": 2, "values": [0.80, 0.84, 0.77, 0.82], "seeds": [1, 2, 3, 4]},
        {
            "metric": "sliding_share",
            "prediction": None,
            "level_index": 1,
            "seeds": [1, 2],
            "values": [0.1, 0.2],
        },  # fmt: skip
    ]
    _add_paired_equivalence(rows)
    want = paired_equivalence(rows[0]["values"], rows[1]["values"], margin=TOST_MARGIN)
    assert rows[1]["tost_p"] == pytest.approx(want["p"]) and rows[1]["tost_p"] < 0.05
    assert rows[1]["diff_ci_lo"] < rows[1]["diff_vs_first"] < rows[1]["diff_ci_hi"]
    assert rows[2]["tost_p"] > 0.5  # a real change is not called equivalent
    assert rows[0]["tost_p"] is None and rows[3]["tost_p"] is None
