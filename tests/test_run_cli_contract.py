"""Command-line contract of `ensemble run/report`, `study run` and `reproduce`: bad input is
one line on stderr naming the value, exit status 2, before anything is written; a report
never replaces an ensemble run's own records."""

import errno
import json
import tempfile
from dataclasses import asdict

import pytest

from forcenet.cli import main
from forcenet.io.gsd import write_trajectory
from forcenet.io.synthetic import make_scaled_trajectory
from sims.ensemble import Member, run_ensemble

TINY_STUDY = """
name = "tiny"
preset = "quick-isobaric"
n = 60
seeds = [1]
[fixed]
n_ramp = 1
[[factor]]
name = "dsigma"
levels = [5.0]
"""


def _snapshot(d):
    """Every file under ``d`` (links as their target) -> bytes: "nothing changed" checks."""
    out = {}
    for p in sorted(d.rglob("*")):
        rel = str(p.relative_to(d))
        if p.is_symlink():
            out[rel] = ("link", str(p.readlink()))
        elif p.is_file():
            out[rel] = p.read_bytes()
        else:
            out[rel] = "dir"
    return out


def _fake_ensemble(d, n=60, seeds=(1, 2)):
    """An ensemble run directory as `ensemble run` leaves it (cheap: synthetic frames)."""
    d.mkdir(parents=True, exist_ok=True)
    members = [Member(f"quick-hydrostatic_s{s}", "quick-hydrostatic", s, n=n) for s in seeds]
    for k, m in enumerate(members):
        traj = make_scaled_trajectory([100.0, 200.0, 300.0], n=30, seed=k + 1)
        write_trajectory(d / f"{m.name}.gsd", traj)
        (d / f"{m.name}.done.json").write_text(json.dumps({"frames": 3, "member": asdict(m)}))
    summary = run_ensemble(members, d, workers=1, progress=False)  # all skipped: finished
    assert summary["skipped"] == len(members)
    assert "members" in json.loads((d / "ensemble.json").read_text())
    return d


def _one_line(capsys):
    out, err = capsys.readouterr()
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("forcenet: error: ")
    return out, lines[0]


def _run_argv(out, *extra, n="60", preset="quick-hydrostatic"):
    argv = ["ensemble", "run", "--preset", preset, "--seeds", "1", "--n", n, "--out", str(out)]
    return argv + list(extra) + ["--no-progress"]


# -- 1. the pooled report never replaces the run's ensemble.json --------------------------
@pytest.mark.parametrize("split", [False, True])
@pytest.mark.parametrize("spelling", ["same", "slash", "dotdot", "link"])
def test_report_into_the_run_directory_is_refused(tmp_path, capsys, split, spelling):
    en = _fake_ensemble(tmp_path / "en")
    before = _snapshot(en)
    (tmp_path / "lnk").symlink_to(en)
    out = {
        "same": str(en),
        "slash": f"{en}/",
        "dotdot": str(en / ".." / "en"),
        "link": str(tmp_path / "lnk"),
    }[spelling]
    argv = ["ensemble", "report", str(en), "--out", out, "--no-progress"]
    rc = main(argv + (["--split"] if split else []))
    _, err = _one_line(capsys)
    assert rc == 2
    assert "--out" in err and "ensemble run directory" in err and "-report" in err
    assert _snapshot(en) == before  # the run's summary and members byte-identical


def test_report_into_another_run_directory_is_refused(tmp_path, capsys):
    a = _fake_ensemble(tmp_path / "a")
    b = _fake_ensemble(tmp_path / "b", seeds=(3, 4))
    before = _snapshot(b)
    rc = main(["ensemble", "report", str(a), "--out", str(b), "--no-progress"])
    _, err = _one_line(capsys)
    assert rc == 2 and f"--out {b} is an ensemble run directory" in err
    assert _snapshot(b) == before


@pytest.mark.parametrize(
    "content",
    [
        '{"schema": "forcenet-ensemble/1", "pooled": []}',  # an ensemble report's
        '{"note": "my own file"}',  # not ours at all
        "not json",
    ],
)
def test_run_into_a_directory_with_another_ensemble_json_is_refused(tmp_path, capsys, content):
    rep = tmp_path / "rep"
    rep.mkdir()
    (rep / "ensemble.json").write_text(content)
    before = _snapshot(rep)
    rc = main(_run_argv(rep))
    _, err = _one_line(capsys)
    assert rc == 2 and f"--out {rep}" in err and "is not the summary of an ensemble run" in err
    assert _snapshot(rep) == before


def test_run_into_a_staged_report_is_refused(tmp_path, capsys):
    rep = tmp_path / "rep"
    (rep / ".current").mkdir(parents=True)
    (rep / ".current" / "ensemble.json").write_text('{"pooled": []}')
    (rep / "ensemble.json").symlink_to(".current/ensemble.json")
    before = _snapshot(rep)
    rc = main(_run_argv(rep))
    _, err = _one_line(capsys)
    assert rc == 2 and "part of a report" in err
    assert _snapshot(rep) == before


# -- 2. bad preset / grid / n: refused before anything is written --------------------------
@pytest.mark.parametrize(
    "extra, preset, n, expect",
    [
        ([], "nope", "60", "--preset 'nope' is not a preset; expected one of ["),
        (["--grid", "mu=abc"], None, "60", "--grid mu=abc: expected a number, got str 'abc'"),
        (["--grid", "mu=nan"], None, "60", "--grid mu=nan: expected a finite number"),
        (["--grid", "mu=-1"], None, "60", "--grid mu=-1: mu must be >= 0"),
        (["--grid", "zzz=1,2"], None, "60", "--grid zzz=1,2: unknown override 'zzz'"),
        (["--grid", "mu=0.3,abc"], None, "60", "--grid mu=abc"),
        (
            ["--grid", "rmin=0.0007", "--grid", "rmax=0.0005"],
            None,
            "60",
            "--grid point rmax=0.0005, rmin=0.0007: need rmin <= rmax",
        ),
        (["--grid", "mu=0.3,0.3"], None, "60", "repeats value(s) ['0.3']"),
        (["--grid", "mu=0.3", "--grid", "mu=0.4"], None, "60", "key 'mu' is given twice"),
        ([], None, "1", "--n must be >= 2 particles, got 1"),
    ],
)
def test_bad_run_values_are_one_line_and_write_nothing(tmp_path, capsys, extra, preset, n, expect):
    out = tmp_path / "en"
    rc = main(_run_argv(out, *extra, n=n, preset=preset or "quick-hydrostatic"))
    stdout, err = _one_line(capsys)
    assert rc == 2 and expect in err and stdout == ""
    assert not out.exists()  # no ensemble.json, no *.log


def test_grid_values_valid_together_are_accepted():
    from sims.ensemble import make_members

    ms = make_members("quick-hydrostatic", [1], {"rmin": ["0.002"], "rmax": ["0.003"]}, n=60)
    assert [m.name for m in ms] == ["quick-hydrostatic_rmax0.003_rmin0.002_s1"]


def test_rerun_with_another_n_is_refused_up_front(tmp_path, capsys):
    en = _fake_ensemble(tmp_path / "en", seeds=(1,))
    before = _snapshot(en)
    rc = main(_run_argv(en, n="70"))
    stdout, err = _one_line(capsys)
    assert rc == 2 and stdout == ""
    assert "quick-hydrostatic_s1.gsd holds a finished run of another configuration" in err
    assert "(n 60 there, 70 asked)" in err
    assert _snapshot(en) == before  # ensemble.json untouched, no .log


def test_study_member_of_another_configuration_is_refused_before_study_json(tmp_path):
    from forcenet.errors import InputError
    from forcenet.workflows.study import parse_study, run_study

    spec = parse_study(TINY_STUDY)
    (name,) = [m.name for m in spec.members()]
    mdir = tmp_path / "out" / "members"
    mdir.mkdir(parents=True)
    other = Member(name, "quick-isobaric", 1, n=70)
    (mdir / f"{name}.done.json").write_text(json.dumps({"frames": 2, "member": asdict(other)}))
    before = _snapshot(tmp_path / "out")
    with pytest.raises(InputError, match=r"another configuration \(n 70 there, 60 asked"):
        run_study(spec, tmp_path / "out", progress=False)
    assert _snapshot(tmp_path / "out") == before  # no study.json, no run.json


# -- 3. --out an existing file, or not writable: one line naming --out ---------------------
def _commands(tmp_path, out):
    study = tmp_path / "study.toml"
    study.write_text(TINY_STUDY)
    return {
        "ensemble": _run_argv(out),
        "study": ["study", "run", str(study), "--out", str(out), "--no-progress"],
        "reproduce": ["reproduce", "--out", str(out), "--no-progress"],
    }


@pytest.mark.parametrize("command", ["ensemble", "study", "reproduce"])
def test_out_is_an_existing_file(tmp_path, capsys, command):
    f = tmp_path / "exist.json"
    f.write_text('{"mine": 1}')
    before = _snapshot(tmp_path)
    rc = main(_commands(tmp_path, f)[command])
    _, err = _one_line(capsys)
    assert rc == 2 and f"--out {f} exists and is not a directory" in err
    assert "Errno" not in err
    assert f.read_text() == '{"mine": 1}'
    after = _snapshot(tmp_path)
    after.pop("study.toml", None), before.pop("study.toml", None)
    assert after == before


@pytest.mark.parametrize("exists", [True, False])
@pytest.mark.parametrize("command", ["ensemble", "study", "reproduce"])
def test_out_on_a_read_only_file_system(tmp_path, capsys, monkeypatch, command, exists):
    out = tmp_path / "ro" / ("out" if not exists else "")
    out.mkdir(parents=True, exist_ok=True)
    argv = _commands(tmp_path, out)[command]
    before = _snapshot(tmp_path)

    def read_only(*a, **k):  # what a read-only mount answers (also for root)
        raise OSError(errno.EROFS, "Read-only file system")

    monkeypatch.setattr(tempfile, "mkstemp", read_only)
    if not exists:
        out.rmdir()
        before = _snapshot(tmp_path)
    rc = main(argv)
    _, err = _one_line(capsys)
    assert rc == 2 and f"--out {out}" in err and "read-only file system" in err
    assert "Errno" not in err
    assert _snapshot(tmp_path) == before  # nothing created
