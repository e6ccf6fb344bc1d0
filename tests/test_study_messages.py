"""Study runs: failed members give exit 2, a taken-over directory reports only this
study's members, and a bad study file is one line naming the file and the entry."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
FORCENET = [sys.executable, "-m", "forcenet"]

TWO = """
name = "tiny"
preset = "quick-isobaric"
n = 60
seeds = [1]
metrics = ["eq6_y"]
[fixed]
n_ramp = 1
[[factor]]
name = "dsigma"
levels = [5.0, 10.0]
"""


def _forcenet(*args, cwd):
    return subprocess.run(
        [*FORCENET, *map(str, args)], cwd=cwd, capture_output=True, text=True, timeout=300
    )


def test_force_over_a_larger_study_analyses_only_the_new_members(tmp_path):
    (tmp_path / "a.toml").write_text(TWO)
    (tmp_path / "b.toml").write_text(TWO.replace("levels = [5.0, 10.0]", "levels = [5.0]"))
    r = _forcenet("study", "run", "a.toml", "--out", "S", "--no-progress", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    r = _forcenet("study", "run", "b.toml", "--out", "S", "--no-progress", "--force", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    run = json.loads((tmp_path / "S" / "run.json").read_text())
    assert run["analysed"] == ["tiny_dsigma5_s1"]
    assert [m["name"] for m in run["members"]] == ["tiny_dsigma5_s1"]
    assert "tests computed for 1;" in r.stdout


def test_failed_members_exit_2(tmp_path):
    (tmp_path / "t.toml").write_text("timeout = 0.3\n" + TWO)
    r = _forcenet("study", "run", "t.toml", "--out", "S", "--no-progress", cwd=tmp_path)
    assert r.returncode == 2, (r.returncode, r.stdout, r.stderr)
    assert "2 failed" in r.stdout and "timed out after 0.3 s" in r.stdout


@pytest.mark.parametrize(
    "text, needles",
    [
        (b'name = "t\xe9st"\n' + TWO.split("\n", 2)[2].encode(), ["t.toml:1", "b'\\xe9'", "UTF-8"]),
        (
            (TWO + "[report]\nn_boot = 3\n").encode(),
            ["t.toml", "[report]", "'n_boot'", "bootstrap"],
        ),
        ((TWO + "[report]\nfigures = true\n").encode(), ["t.toml", "figures = True"]),
    ],
)
def test_bad_study_file_one_line_naming_file_and_entry(tmp_path, text, needles):
    (tmp_path / "t.toml").write_bytes(text)
    r = _forcenet("study", "run", "t.toml", "--out", "S", "--no-progress", cwd=tmp_path)
    assert r.returncode == 2
    err = r.stderr.strip()
    assert len(err.splitlines()) == 1, err
    for n in needles:
        assert n in err, err
    assert "Traceback" not in err and "__init__()" not in err
    assert not (tmp_path / "S").exists()
