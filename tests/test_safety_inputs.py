"""Issue #14: strict inputs. Every bad value gives one line naming it (exit 2 from the CLI).

``BAD_CLI`` and ``BAD_LIB`` are the tables of distinct bad inputs (items 10, 13, 16, 17,
18 and more); each row asserts that the message contains the offending value.
"""

import os
import re

import numpy as np
import pytest

from forcenet.cli import main
from forcenet.errors import ForcenetError
from forcenet.io.gsd import write_trajectory
from forcenet.io.synthetic import make_scaled_trajectory

P = ["simulate", "--preset", "quick-hydrostatic", "--out", "{tmp}/x.gsd", "--no-progress"]
E = ["ensemble", "run", "--preset", "quick-hydrostatic", "--out", "{tmp}/ens"]


@pytest.fixture(scope="module")
def traj(tmp_path_factory):
    p = tmp_path_factory.mktemp("inputs") / "t.gsd"
    write_trajectory(p, make_scaled_trajectory([100.0, 200.0, 210.0], n=40, seed=1))
    return p


# argv (with {traj} and {tmp} placeholders) -> text the one-line message must contain
BAD_CLI = [
    # --set typed by the parameter it sets (items 13, 17, 18)
    ([*P, "--set", "mu=true"], "--set mu=true: expected a number"),
    ([*P, "--set", "mu=false"], "--set mu=false"),
    ([*P, "--set", "mu=abc"], "--set mu=abc"),
    ([*P, "--set", "mu=nan"], "--set mu=nan: expected a finite number"),
    ([*P, "--set", "mu=inf"], "--set mu=inf"),
    ([*P, "--set", "mu="], "--set mu=: empty value"),
    ([*P, "--set", "mu=[1,2]"], "--set mu=[1,2]"),
    ([*P, "--set", "E=-1"], "-1"),
    ([*P, "--set", "pressures=abc"], "--set pressures=abc"),
    ([*P, "--set", 'pressures=[1,"a"]'], 'pressures=[1,"a"]'),
    ([*P, "--set", "pressures=[nan]"], "pressures=[nan]"),
    ([*P, "--set", "min_steps=2.5"], "--set min_steps=2.5: expected an integer"),
    ([*P, "--set", "check_interval=true"], "--set check_interval=true"),
    ([*P, "--set", "relax_method=3"], "--set relax_method=3"),
    ([*P, "--set", "relax_method=sideways"], "'sideways'"),
    ([*P, "--set", "porosity=abc"], "--set porosity=abc"),
    ([*P, "--set", "porosity=1.5"], "1.5"),
    ([*P, "--set", "mu_prep=yes"], "--set mu_prep=yes"),
    ([*P, "--set", "nosuchkey=1"], "'nosuchkey'"),
    ([*P, "--set", "mu"], "'mu'"),
    ([*P, "--seed", "-1"], "-1"),
    ([*P, "--threads", "0"], "--threads must be >= 1, got 0"),
    ([*P, "--n", "1"], "--n must be >= 2 particles, got 1"),
    (["simulate", "--preset", "nope", "--out", "{tmp}/x.gsd"], "'nope'"),
    # seeds, timeout, workers (items 13, 15, 16)
    ([*E, "--seeds", "1,,2"], "--seeds '1,,2': item 2 is empty"),
    ([*E, "--seeds", "1,"], "'1,'"),
    ([*E, "--seeds", "1-100000000"], "--seeds '1-100000000' gives 100000000 seeds; at most 10000"),
    ([*E, "--seeds", "5-1"], "range '5-1' runs backwards"),
    ([*E, "--seeds", "a-b"], "item 'a-b' is not a seed"),
    ([*E, "--seeds", "x"], "item 'x'"),
    ([*E, "--seeds", "1,1"], "repeats seed(s) [1]"),
    ([*E, "--seeds", "1", "--timeout", "-1"], "--timeout must be a number of seconds > 0, got -1"),
    ([*E, "--seeds", "1", "--timeout", "0"], "got 0.0"),
    ([*E, "--seeds", "1", "--timeout", "nan"], "got nan"),
    ([*E, "--seeds", "1", "--workers", "0"], "--workers must be >= 1, got 0"),
    # frame selection by pressure (item 10)
    (
        ["analyze", "growth", "{traj}", "--ref-p", "1e9", "--to", "1"],
        "--ref-p 1e+09 N/m is outside",
    ),
    (["analyze", "growth", "{traj}", "--ref-p", "-200", "--to", "1"], "got -200.0"),
    (["analyze", "growth", "{traj}", "--ref", "0", "--to-p", "1e9"], "--to-p 1e+09"),
    (["analyze", "growth", "{traj}", "--ref-p", "nan", "--to", "1"], "got nan"),
    (["analyze", "growth", "{traj}", "--ref-p", "150", "--to", "1"], "--ref-p 150 N/m is not near"),
    (
        ["analyze", "growth", "{traj}", "--p-tol", "0"],
        "--p-tol must be a finite number > 0, got 0.0",
    ),
    (["analyze", "growth", "{traj}", "--alpha", "1.5"], "got 1.5"),
    (["analyze", "growth", "{traj}", "--bins", "0"], "--bins must be >= 1, got 0"),
    (["analyze", "growth", "{traj}", "--ref", "7", "--to", "1"], "frame 7 out of range"),
    # option names in messages (item 18)
    (
        ["analyze", "tails", "{traj}", "--bootstrap", "-5"],
        "--bootstrap must be >= 0 resamples, got -5",
    ),
    (["report", "{traj}", "--out", "{tmp}/r", "--bootstrap", "-5"], "--bootstrap must be >= 0"),
    (["analyze", "tails", "{traj}", "--xmin", "abc"], "'abc'"),
    (["analyze", "tails", "{traj}", "--xmin", "-1"], "'-1'"),
    (["analyze", "tails", "{traj}", "--frame", "99"], "--frame 99"),
    (["analyze", "attachment", "{traj}", "--level", "2"], "--level must lie in (0, 1), got 2.0"),
    (["analyze", "attachment", "{traj}", "--step", "0"], "--step must be >= 1, got 0"),
    # outputs (items 1, 2)
    (["analyze", "growth", "{traj}", "--json", "{traj}"], "is the input"),
    (["analyze", "tails", "{traj}", "--json", "{tmp}/link.gsd"], "link.gsd is the input"),
    (["analyze", "attachment", "{traj}", "--plot", "{traj}"], "--plot"),
    (["analyze", "growth", "{traj}", "--json", "{tmp}/same", "--plot", "{tmp}/same"], "same"),
    (["analyze", "growth", "{traj}", "--json", "{tmp}/old.json"], "old.json: already exists"),
    (["analyze", "growth", "{traj}", "--json", "{tmp}/nodir/o.json"], "nodir does not exist"),
    (["report", "{traj}", "--out", "{tmp}/old.json"], "old.json"),
    (["report", "{traj}", "--out", "{traj}"], "t.gsd"),
    ([*P[:3], "--out", "{traj}"], "t.gsd: already exists (use --resume"),
]


@pytest.mark.parametrize("argv, expect", BAD_CLI, ids=[" ".join(a[:5]) for a, _ in BAD_CLI])
def test_bad_cli_input_one_line_naming_the_value(argv, expect, traj, tmp_path, capsys):
    (tmp_path / "old.json").write_text("{}")
    (tmp_path / "link.gsd").symlink_to(traj)
    before = traj.read_bytes()
    rc = main([a.format(traj=traj, tmp=tmp_path) for a in argv])
    out, err = capsys.readouterr()
    lines = [ln for ln in err.splitlines() if not ln.startswith("forcenet: warning:")]
    assert rc == 2, (out, err)
    assert len(lines) == 1 and lines[0].startswith("forcenet: error: "), err
    assert expect in lines[0], lines[0]
    assert "Traceback" not in err
    assert traj.read_bytes() == before  # an input is never touched
    assert not (tmp_path / "x.gsd").exists() and not (tmp_path / "r").exists()


def _tails(**kw):
    from forcenet import tails

    return tails.analyze_tails(np.random.default_rng(0).exponential(size=300), **kw)


def _preset(**ov):
    from sims.presets import get_preset

    return get_preset("quick-hydrostatic", overrides=ov)


def _ensemble(**kw):
    from sims.ensemble import Member, run_ensemble

    return run_ensemble([Member("m", "quick-hydrostatic", 1)], "/nonexistent-dir-xyz", **kw)


def _members(seeds):
    from sims.ensemble import make_members

    return make_members("quick-hydrostatic", seeds)


# library calls -> text the message must contain
BAD_LIB = [
    (lambda: _tails(n_boot=2.5), "n_boot must be an integer >= 0 (bootstrap resamples), got 2.5"),
    (lambda: _tails(n_boot=-1), "got -1"),
    (lambda: _tails(n_boot=True), "got True"),
    (lambda: _preset(mu=True), "--set mu=true"),
    (lambda: _preset(mu=float("nan")), "--set mu=NaN"),
    (lambda: _preset(pressures="abc"), "pressures=abc"),
    (lambda: _preset(min_steps=2.5), "min_steps=2.5"),
    (lambda: _preset(max_steps="many"), "max_steps=many"),
    (lambda: _ensemble(timeout=-1), "timeout must be a number of seconds > 0, got -1"),
    (lambda: _ensemble(timeout=float("inf")), "got inf"),
    (lambda: _members(range(20_000)), "would have 20000 members; at most 10000"),
]


@pytest.mark.parametrize("call, expect", BAD_LIB, ids=[e[:40] for _, e in BAD_LIB])
def test_bad_library_input_names_the_value(call, expect):
    with pytest.raises(ForcenetError) as info:
        call()
    msg = str(info.value)
    assert expect in msg and "\n" not in msg


def test_pressures_scalar_is_one_state_not_a_traceback():
    """--set pressures=5 was a TypeError; now one state at 5 N/m."""
    cfg = _preset(pressures="5")
    assert cfg["pressures"] == [5.0]
    assert _preset(pressures="[10, 300.5]")["pressures"] == [10.0, 300.5]
    assert (
        _preset(mu="0.3")["params"]["mu"] == 0.3
        and _preset(min_steps="300")["equilibrium"]["min_steps"] == 300
    )


def test_threads_above_core_count_warned(tmp_path, capsys):
    """--threads 64 on a small machine is warned about (before anything runs)."""
    n = (os.cpu_count() or 1) + 62
    rc = main(
        ["simulate", "--preset", "nope", "--out", str(tmp_path / "x.gsd"), "--threads", str(n)]
    )
    err = capsys.readouterr().err
    assert rc == 2
    assert f"forcenet: warning: --threads {n} exceeds the {os.cpu_count()} core(s)" in err


def test_non_utf8_file_name(tmp_path, capsys):
    """a non-UTF-8 file name is named with an escape, never a codec error."""
    name = os.fsdecode(b"r\xffn.gsd")
    p = os.path.join(os.fsdecode(bytes(tmp_path)), name)
    write_trajectory(p, make_scaled_trajectory([100.0, 200.0], n=20, seed=1))
    rc = main(["analyze", "growth", p, "--json", p])
    err = capsys.readouterr().err
    assert rc == 2 and "r\\xffn.gsd is the input" in err and "codec" not in err
    rc = main(["info", p])
    out, err = capsys.readouterr()
    assert rc == 0, err


def test_json_to_readonly_path_fails_before_the_computation(traj, tmp_path, monkeypatch, capsys):
    """`analyze --json` to an unwritable place fails up front, not after the work."""
    import forcenet.growth as growth

    called = []
    monkeypatch.setattr(growth, "hydrostatic_growth", lambda *a, **k: called.append(1))

    def denied(*a, **k):
        raise PermissionError(13, "Permission denied")

    import tempfile

    monkeypatch.setattr(tempfile, "mkstemp", denied)
    rc = main(["analyze", "growth", str(traj), "--json", str(tmp_path / "o.json")])
    err = capsys.readouterr().err
    assert rc == 2 and "o.json: write failed: permission denied" in err
    assert called == []  # nothing was computed


@pytest.mark.parametrize("content", [b"", b"PK\x03\x04 truncated", b"\x80\x04garbage pickle"])
def test_damaged_checkpoint_is_one_line_naming_it(tmp_path, capsys, content):
    """Truncated or garbage OUT.ckpt.npz: no BadZipFile, no pickle text."""
    out = tmp_path / "run.gsd"
    write_trajectory(out, make_scaled_trajectory([100.0], n=20, seed=1))
    (tmp_path / "run.gsd.ckpt.npz").write_bytes(content)
    rc = main(
        [
            "simulate",
            "--preset",
            "quick-hydrostatic",
            "--out",
            str(out),
            "--resume",
            "--no-progress",
        ]
    )
    err = capsys.readouterr().err
    assert rc == 2 and err.count("\n") == 1
    assert "run.gsd.ckpt.npz is damaged" in err
    assert not re.search(r"BadZipFile|pickle|allow_pickle", err)


def test_truncated_real_checkpoint(tmp_path):
    """A real checkpoint cut in half is reported as damaged, naming the file."""
    from forcenet.errors import FileFormatError
    from sims.presets import get_preset, make_engine
    from sims.presets._checkpoint import load_checkpoint, save_checkpoint

    eng = make_engine(get_preset("quick-hydrostatic", n=20), 1)
    p = tmp_path / "c.ckpt.npz"
    save_checkpoint(p, eng, {"x": 1})
    assert sorted(x.name for x in tmp_path.iterdir()) == ["c.ckpt.npz"]  # no .tmp left
    data = p.read_bytes()
    p.write_bytes(data[: len(data) // 2])
    with pytest.raises(FileFormatError, match=r"checkpoint .*c\.ckpt\.npz is damaged"):
        load_checkpoint(p)


@pytest.mark.parametrize("scale", [1e15, 1e20, 1e-200])
def test_tails_at_any_force_scale(scale):
    """raw-unit tails of forces >= 1e15 N or <= 1e-200 N no longer fail in a
    root finder; the fits of x and c*x agree (parameters mapped by the family's units)."""
    from forcenet import tails
    from forcenet.tails.fit import fit_family

    x = np.random.default_rng(3).exponential(2.0, size=1500) * 1e3  # forces of ~kN
    a = tails.analyze_tails(x, normalise=False, rng=0)
    b = tails.analyze_tails(x * scale, normalise=False, rng=0)
    assert b.best() == a.best() and b.normalised is False
    np.testing.assert_allclose(b.xmin, a.xmin * scale, rtol=1e-9)
    np.testing.assert_allclose(b.mean_force, a.mean_force * scale, rtol=1e-12)
    fa, fb = a.fits["exponential"], b.fits["exponential"]
    np.testing.assert_allclose(fb.params["lam"] * scale, fa.params["lam"], rtol=1e-9)
    np.testing.assert_allclose(fb.loglik, fa.loglik - fa.n_tail * np.log(scale), rtol=1e-9)
    ln_a, ln_b = a.fits["lognormal"].params, b.fits["lognormal"].params
    np.testing.assert_allclose(ln_b["mu"], ln_a["mu"] + np.log(scale), rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(ln_b["sigma"], ln_a["sigma"], rtol=1e-7)
    # numerical optimisers (stretched exponential, ...) stop at ~1e-6 of their optimum
    assert [c.p for c in b.comparisons] == pytest.approx([c.p for c in a.comparisons], rel=1e-4)
    # independent reference: a direct fit on the raw kN data (no internal rescaling)
    ref = fit_family(x, "exponential", a.xmin)
    np.testing.assert_allclose(fa.params["lam"], ref.params["lam"], rtol=1e-9)
    np.testing.assert_allclose(fa.loglik, ref.loglik, rtol=1e-9)
    ref = fit_family(x, "power_law", a.xmin)
    np.testing.assert_allclose(a.fits["power_law"].params["alpha"], ref.params["alpha"], rtol=1e-9)
