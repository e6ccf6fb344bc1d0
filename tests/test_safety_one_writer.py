"""One writer per output, with real processes: the output lock is held for the whole run
and the output's existence is checked under it.

Two ``forcenet convert`` runs (and two ``forcenet analyze tails --json``) to one output
without ``--force``: exactly one writes it and exits 0, the other exits 2 with one line
(``... is locked by PID ...`` or ``... already exists``). The interleaving that lost the
first result (the second run checked before the first wrote, and wrote after the first
released its lock) is forced with a FIFO input that keeps the first run reading.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest

import forcenet
from forcenet._safeio import OutputLock

pytestmark = pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="needs FIFOs and flock")

F = [sys.executable, "-m", "forcenet"]
DATA = Path(__file__).resolve().parents[1] / "data"
ENV = dict(os.environ, MPLBACKEND="Agg")


def run(*args, **kw):
    return subprocess.run([*F, *map(str, args)], capture_output=True, text=True, env=ENV, **kw)


def start(*args):
    return subprocess.Popen(
        [*F, *map(str, args)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=ENV,
    )


def one_line_error(err: str) -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("forcenet: error: "), err
    return lines[0]


@pytest.fixture(scope="module")
def csv_frames(tmp_path_factory):
    """Two CSV frames (the last states of the two shipped trajectories)."""
    d = tmp_path_factory.mktemp("csv")
    for name in ("hydrostatic", "isobaric"):
        r = run("export", DATA / f"quick-{name}.gsd", "--csv", d / name)
        assert r.returncode == 0, r.stderr
    return d


def wait_for(path: Path, timeout: float = 60.0) -> None:
    t0 = time.monotonic()
    while not path.exists():
        assert time.monotonic() - t0 < timeout, f"{path} never appeared"
        time.sleep(0.05)


def test_convert_second_writer_cannot_replace_the_first(tmp_path, csv_frames):
    """The first run holds OUT's lock while it reads (blocked on a FIFO input); a second
    run started then exits 2 naming the holder, and OUT holds the first run's frame."""
    slow = tmp_path / "slow"
    slow.mkdir()
    for n in ("particles.csv", "contacts.csv"):
        shutil.copy(csv_frames / "hydrostatic" / n, slow / n)
    os.mkfifo(slow / "frame.json")
    out = tmp_path / "cc.gsd"
    first = start("convert", out, "--csv", slow)
    try:
        wait_for(Path(f"{out}.lock"))  # the first run checked OUT and holds its lock
        second = run("convert", out, "--csv", csv_frames / "isobaric", timeout=120)
        with open(slow / "frame.json", "w") as fh:  # let the first run finish
            fh.write((csv_frames / "hydrostatic" / "frame.json").read_text())
        o, e = first.communicate(timeout=120)
    finally:
        first.kill()
    assert first.returncode == 0, e
    assert second.returncode == 2, second.stdout + second.stderr
    msg = one_line_error(second.stderr)
    assert f"{out} is locked by PID {first.pid}" in msg
    assert "wrote" not in second.stdout
    with forcenet.open(DATA / "quick-hydrostatic.gsd") as t:
        want = t[-1].step
    with forcenet.open(out) as t:  # the first run's frame, not the second's
        assert len(t) == 1 and t[0].step == want
    assert sorted(p.name for p in tmp_path.iterdir()) == ["cc.gsd", "slow"]


def test_convert_refuses_a_locked_or_existing_out(tmp_path, csv_frames):
    """A held lock: exit 2 naming the holder, nothing written; then an existing OUT."""
    out = tmp_path / "cc.gsd"
    with OutputLock(out):  # stands in for a writer that is still running
        r = run("convert", out, "--csv", csv_frames / "isobaric", timeout=120)
    assert r.returncode == 2
    assert f"{out} is locked by PID {os.getpid()}" in one_line_error(r.stderr)
    assert not out.exists()
    assert run("convert", out, "--csv", csv_frames / "hydrostatic").returncode == 0
    r = run("convert", out, "--csv", csv_frames / "isobaric")
    assert r.returncode == 2
    assert one_line_error(r.stderr) == (
        f"forcenet: error: {out}: already exists (use --force to overwrite)"
    )


@pytest.mark.parametrize("trial", range(3))
def test_two_concurrent_converts_exactly_one_succeeds(tmp_path, csv_frames, trial):
    """Both started together (the issue's 3 of 3 trials both exited 0)."""
    out = tmp_path / "cc.gsd"
    procs = [
        start("convert", out, "--csv", csv_frames / name) for name in ("hydrostatic", "isobaric")
    ]
    res = [(p, *p.communicate(timeout=120)) for p in procs]
    codes = sorted(p.returncode for p, _, _ in res)
    assert codes == [0, 2], [(p.returncode, e) for p, _, e in res]
    (loser,) = [e for p, _, e in res if p.returncode == 2]
    msg = one_line_error(loser)
    assert "is locked by PID" in msg or "already exists" in msg
    (winner,) = [o for p, o, _ in res if p.returncode == 0]
    assert winner.startswith(f"wrote 1 frame(s) to {out}")


def test_analyze_tails_json_is_locked_for_the_whole_run(tmp_path):
    """A held lock on --json refuses the run before anything is computed."""
    j = tmp_path / "j.json"
    with OutputLock(j):
        r = run("analyze", "tails", DATA / "quick-hydrostatic.gsd", "--json", j, timeout=120)
    assert r.returncode == 2
    assert f"{j} is locked by PID {os.getpid()}" in one_line_error(r.stderr)
    assert not j.exists() and r.stdout == ""


@pytest.mark.parametrize("trial", range(2))
def test_two_concurrent_analyze_tails_exactly_one_writes(tmp_path, trial):
    j = tmp_path / "j.json"
    procs = [
        start("analyze", "tails", DATA / f"quick-{name}.gsd", "--json", j)
        for name in ("hydrostatic", "isobaric")
    ]
    res = [(p, *p.communicate(timeout=180)) for p in procs]
    assert sorted(p.returncode for p, _, _ in res) == [0, 2], [e for _, _, e in res]
    (loser,) = [e for p, _, e in res if p.returncode == 2]
    msg = one_line_error(loser)
    assert "is locked by PID" in msg or "already exists" in msg
    assert sorted(p.name for p in tmp_path.iterdir()) == ["j.json"]
