"""Issue #14 items 5 and 6: the report's output set is switched in one step.

- Fault injection: a real process writing a report is SIGKILLed right after every
  rename / link / removal of the switch (``FORCENET_FAULT_KILL_AFTER``); after each kill
  the visible set is entirely the old report or entirely the new one.
- A file-size limit (``ulimit -f``) makes ``forcenet report`` fail with one line naming
  the file, exit 2, and the previous figures stay.
"""

import json
import os
import resource
import shutil
import subprocess
import sys
import textwrap

import pytest

from forcenet.io.gsd import write_trajectory
from forcenet.io.synthetic import make_scaled_trajectory

F = [sys.executable, "-m", "forcenet"]


def _visible(d):
    """name -> bytes of every visible file (links followed; dangling links are absent)."""
    out = {}
    for name in sorted(os.listdir(d)):
        p = os.path.join(d, name)
        if not name.startswith(".") and os.path.isfile(p):
            with open(p, "rb") as fh:
                out[name] = fh.read()
    return out


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    d = tmp_path_factory.mktemp("safety_report")
    write_trajectory(d / "a.gsd", make_scaled_trajectory([100.0, 200.0, 210.0], n=40, seed=1))
    write_trajectory(d / "b.gsd", make_scaled_trajectory([100.0, 200.0, 210.0], n=30, seed=2))
    old = d / "old"
    r = subprocess.run(
        [*F, "report", str(d / "a.gsd"), "--out", str(old), "--no-compare", "--quiet"],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 0, r.stderr
    assert len([n for n in _visible(old) if n.endswith(".png")]) >= 3
    return d


DRIVER = textwrap.dedent(
    """
    import json, os, shutil, sys
    from forcenet.report import build_report, write_report
    src, old, work, modes = sys.argv[1], sys.argv[2], sys.argv[3], sys.argv[4].split(",")
    rep = build_report(src, figures=False, compare=False, progress=False)

    def run(d, kill):
        pid = os.fork()
        if pid == 0:
            if kill:
                os.environ["FORCENET_FAULT_KILL_AFTER"] = str(kill)
            try:
                write_report(rep, d, html=True)
            finally:
                os._exit(0)
        _, status = os.waitpid(pid, 0)
        return os.WIFSIGNALED(status) and os.WTERMSIG(status) == 9

    for mode in modes:
        k = 0
        while True:
            k += 1
            d = os.path.join(work, f"{mode}{k}")
            if mode == "plain":  # the plain files an older forcenet wrote
                os.makedirs(d)
                for name in os.listdir(old):
                    p = os.path.join(old, name)
                    if not name.startswith(".") and os.path.isfile(p):
                        shutil.copyfile(p, os.path.join(d, name))
            else:
                shutil.copytree(old, d, symlinks=True)
            killed = run(d, k)
            print(json.dumps({"mode": mode, "k": k, "killed": killed, "dir": d}), flush=True)
            if not killed:
                break
        # a later run cleans up whatever a kill left and completes the set
        d = os.path.join(work, f"{mode}{max(1, k // 2)}")
        assert not run(d, 0)
        print(json.dumps({"mode": mode, "k": 0, "killed": False, "dir": d}), flush=True)
    """
)


@pytest.mark.parametrize(
    "mode",
    ["staged", pytest.param("plain", marks=pytest.mark.slow)],
    ids=["old-set-staged", "old-set-plain-files"],
)
def test_report_killed_at_every_rename_point_is_all_old_or_all_new(runs, tmp_path, mode):
    old = _visible(runs / "old")
    r = subprocess.run(
        [sys.executable, "-c", DRIVER, str(runs / "b.gsd"), str(runs / "old"), str(tmp_path), mode],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 0, r.stderr
    rows = [json.loads(x) for x in r.stdout.splitlines()]
    n_png = len([n for n in old if n.endswith(".png")])
    mine = [row for row in rows if row["mode"] == mode]
    last, cleanup = mine[-2], mine[-1]
    assert last["killed"] is False  # the last run had no point left to be killed at
    new = _visible(last["dir"])
    assert set(new) == {"report.md", "report.html", "report.json"} and new != old
    kills = [row for row in mine if row["killed"]]
    # links of new names, the switch, one removal per old figure, the old set's
    # removal (plus, for plain files, their adoption into a first generation)
    assert len(kills) >= 3 + n_png + (1 + len(old) if mode == "plain" else 0)
    states = []
    for row in kills:
        seen = _visible(row["dir"]) if row["dir"] != cleanup["dir"] else None
        if seen is None:
            continue
        assert seen == old or seen == new, (mode, row["k"], sorted(seen))
        states.append("new" if seen == new else "old")
    assert "old" in states and "new" in states  # both outcomes were exercised
    assert states == sorted(states, key=["old", "new"].index)  # never back to old
    assert _visible(cleanup["dir"]) == new
    assert len(os.listdir(os.path.join(cleanup["dir"], ".sets"))) == 1


@pytest.mark.slow
def test_cli_report_killed_at_the_switch(runs, tmp_path):
    """The environment hook in a real ``forcenet report`` process (the default suite
    kills real writer processes at every point in the test above)."""
    d = tmp_path / "rep"
    shutil.copytree(runs / "old", d, symlinks=True)
    old = _visible(d)
    trace = tmp_path / "trace"
    cmd = [
        *F,
        "report",
        str(runs / "b.gsd"),
        "--out",
        str(d),
        "--force",
        "--no-figures",
        "--no-compare",
        "--quiet",
    ]
    env = dict(os.environ, FORCENET_FAULT_TRACE=str(trace), FORCENET_FAULT_KILL_AFTER="1")
    r = subprocess.run(cmd, env=env, capture_output=True, text=True)
    assert r.returncode == -9
    assert trace.read_text().splitlines() == ["1 switch .current to the new set"]
    seen = _visible(d)
    assert set(seen) == {"report.md", "report.json"}  # already the complete new set
    assert json.loads(seen["report.json"])["run"]["source"].endswith("b.gsd")
    assert seen != {k: v for k, v in old.items() if k in seen}


def test_report_refuses_existing_without_force(runs, tmp_path, capsys):
    from forcenet.cli import main

    d = tmp_path / "rep"
    shutil.copytree(runs / "old", d, symlinks=True)
    before = _visible(d)
    rc = main(["report", str(runs / "b.gsd"), "--out", str(d), "--quiet", "--no-figures"])
    err = capsys.readouterr().err
    assert rc == 2 and "already holds a report" in err and "--force" in err
    assert _visible(d) == before


def test_report_file_size_limit_is_an_error_and_keeps_old_figures(runs, tmp_path):
    """`ulimit -f 100` (100 KiB) during report: exit 2, one line, figures kept."""
    d = tmp_path / "rep"
    shutil.copytree(runs / "old", d, symlinks=True)
    before = _visible(d)
    big = max(len(v) for v in before.values())
    limit = 100 * 1024
    assert big > limit  # some figure cannot be written under the limit
    r = subprocess.run(
        [*F, "report", str(runs / "a.gsd"), "--out", str(d), "--force", "--no-compare", "--quiet"],
        capture_output=True,
        text=True,
        preexec_fn=lambda: resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit)),
    )
    assert r.returncode == 2, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "Warning" not in r.stderr
    assert "write failed: file too large" in lines[0] and str(d) in lines[0]
    assert ".png" in lines[0] or ".md" in lines[0] or ".json" in lines[0]
    assert _visible(d) == before  # force_network.png, tails.png, ... all still there
    assert len(os.listdir(d / ".sets")) == 1  # the failed stage was removed
