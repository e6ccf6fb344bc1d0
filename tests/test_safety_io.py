"""Unit tests of forcenet._safeio: refusals, atomic writes, permissions, locks, staging.

Issue #14 items covered here at the library level: 1 (same inode), 3 (locks), 6 (staged
switch, stale staging folders), 7 (no leftovers), 8 (umask permissions), 18 (errors
name the file).
"""

import errno
import os
import resource
import stat
import subprocess
import sys
import tempfile
import textwrap
from pathlib import Path

import pytest

from forcenet import _safeio as S
from forcenet.errors import (
    FileFormatError,
    LockedError,
    OutputExistsError,
    OutputIsInputError,
    WriteError,
)


def _mode(p):
    return stat.S_IMODE(os.stat(p).st_mode)


@pytest.fixture
def umask027():
    old = os.umask(0o027)
    try:
        yield
    finally:
        os.umask(old)


# -- check_output ---------------------------------------------------------------------------
def test_output_same_file_refused_through_symlink_and_hardlink(tmp_path):
    src = tmp_path / "victim.gsd"
    src.write_bytes(b"precious")
    (tmp_path / "sym.gsd").symlink_to(src)
    os.link(src, tmp_path / "hard.gsd")
    for out in (src, tmp_path / "sym.gsd", tmp_path / "hard.gsd"):
        with pytest.raises(OutputIsInputError, match=r"is the input .*victim\.gsd"):
            S.check_output(out, inputs=[src], force=True, option="--json")
    assert src.read_bytes() == b"precious"


def test_existing_output_needs_force(tmp_path):
    p = tmp_path / "out.json"
    p.write_text("old")
    with pytest.raises(OutputExistsError, match=r"out\.json: already exists \(use --force"):
        S.check_output(p)
    assert S.check_output(p, force=True) == str(p)


def test_missing_directory_and_kind_mismatch(tmp_path):
    with pytest.raises(FileFormatError, match=r"directory .*nope does not exist"):
        S.check_output(tmp_path / "nope" / "x.json")
    with pytest.raises(FileFormatError, match=r"is a directory, expected a file"):
        S.check_output(tmp_path, force=True)
    f = tmp_path / "file"
    f.write_text("")
    with pytest.raises(FileFormatError, match=r"file exists and is not a directory"):
        S.check_output(f, kind="dir")


def test_unwritable_directory_refused_up_front(tmp_path, monkeypatch):
    # the probe file of check_output fails as in a directory without write permission
    # (simulated: the suite may run as root, which ignores permissions)
    def denied(*a, **k):
        raise PermissionError(errno.EACCES, "Permission denied")

    monkeypatch.setattr(tempfile, "mkstemp", denied)
    with pytest.raises(WriteError, match=r"x\.json: write failed: permission denied"):
        S.check_output(tmp_path / "x.json", option="--json")


def test_readonly_existing_file_refused(tmp_path, monkeypatch):
    p = tmp_path / "ro.json"
    p.write_text("{}")
    real = os.access
    monkeypatch.setattr(os, "access", lambda q, m: False if str(q) == str(p) else real(q, m))
    with pytest.raises(WriteError, match=r"ro\.json: write failed: the existing file is read-only"):
        S.check_output(p, force=True)


# -- atomic writes ---------------------------------------------------------------------------
def test_atomic_open_replaces_only_on_success(tmp_path):
    p = tmp_path / "a.json"
    p.write_text("old")
    with pytest.raises(RuntimeError):
        with S.atomic_open(p) as fh:
            fh.write("half")
            raise RuntimeError("boom")
    assert p.read_text() == "old"
    assert sorted(x.name for x in tmp_path.iterdir()) == ["a.json"]  # no temporary left
    with S.atomic_open(p) as fh:
        fh.write("new")
    assert p.read_text() == "new"
    assert sorted(x.name for x in tmp_path.iterdir()) == ["a.json"]


def test_atomic_files_get_the_umask_permissions(tmp_path, umask027):
    p = tmp_path / "perm.txt"
    with S.atomic_open(p) as fh:
        fh.write("x")
    assert _mode(p) == 0o640  # mkstemp alone would give 0o600
    d = S.make_dirs(tmp_path / "sub" / "dir")
    assert _mode(d) == 0o750
    assert S.file_mode() == 0o640 and S.dir_mode() == 0o750


def test_stale_temporaries_of_dead_processes_removed(tmp_path):
    p = tmp_path / "out.json"
    dead = subprocess.run(
        [sys.executable, "-c", "import os; print(os.getpid())"],
        capture_output=True,
        text=True,
        check=True,
    )
    pid = int(dead.stdout)
    stale = tmp_path / f".out.json.{pid}.abc123.tmp.json"
    stale.write_text("{")
    live = tmp_path / f".out.json.{os.getpid()}.xyz.tmp.json"
    live.write_text("{")
    S.check_output(p)
    assert not stale.exists() and live.exists()


def test_write_error_names_the_file():
    e = S.write_error("/data/out.png", OSError(errno.EFBIG, "File too large"))
    assert str(e) == "/data/out.png: write failed: file too large (file-size limit, e.g. ulimit -f)"
    e = S.write_error("x.json", OSError(errno.ENOSPC, "No space left on device"))
    assert str(e) == "x.json: write failed: no space left on device"


def test_file_size_limit_is_one_error_naming_the_output(tmp_path):
    """ulimit -f in a real subprocess: EFBIG becomes a WriteError naming the output."""
    code = textwrap.dedent(
        f"""
        from forcenet._safeio import atomic_open
        try:
            with atomic_open({str(tmp_path / "big.txt")!r}) as fh:
                fh.write("x" * 100000)
        except Exception as exc:
            print(type(exc).__name__, exc)
        """
    )
    r = subprocess.run(
        [sys.executable, "-c", code],
        capture_output=True,
        text=True,
        preexec_fn=lambda: resource.setrlimit(resource.RLIMIT_FSIZE, (4096, 4096)),
    )
    assert r.stdout.startswith("WriteError "), r.stdout + r.stderr
    assert "big.txt: write failed: file too large" in r.stdout
    assert [x.name for x in tmp_path.iterdir()] == []  # no temporary, no truncated file


def test_display_of_undecodable_names():
    name = os.fsdecode(b"r\xffn.gsd")
    assert S.display(name) == "r\\xffn.gsd"


# -- locks -----------------------------------------------------------------------------------
def test_second_writer_gets_locked_by_pid(tmp_path):
    out = tmp_path / "run.gsd"
    code = textwrap.dedent(
        f"""
        import sys, time
        from forcenet._safeio import OutputLock
        with OutputLock({str(out)!r}):
            print("locked", flush=True)
            sys.stdin.readline()
        """
    )
    holder = subprocess.Popen(
        [sys.executable, "-c", code], stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True
    )
    try:
        assert holder.stdout.readline().strip() == "locked"
        with pytest.raises(
            LockedError, match=rf"run\.gsd is locked by PID {holder.pid} \(started "
        ):
            S.OutputLock(out).acquire()
        assert f"PID {holder.pid}" in S.OutputLock.is_locked(out)
    finally:
        holder.stdin.write("\n")
        holder.stdin.flush()
        holder.wait(timeout=30)
    assert S.OutputLock.is_locked(out) is None
    with S.OutputLock(out):
        pass


def test_stale_lock_of_killed_process_is_taken_over(tmp_path):
    out = tmp_path / "run.gsd"
    code = (
        "from forcenet._safeio import OutputLock; import os, signal; "
        f"OutputLock({str(out)!r}).acquire(); os.kill(os.getpid(), signal.SIGKILL)"
    )
    r = subprocess.run([sys.executable, "-c", code])
    assert r.returncode == -9
    assert (tmp_path / "run.gsd.lock").exists()  # left behind by the kill
    with S.OutputLock(out):  # ... and taken over
        assert f"{os.getpid()}\n" in (tmp_path / "run.gsd.lock").read_text()


# -- staged directory switch ---------------------------------------------------------------
def _visible(d):
    """name -> bytes of every visible (non-hidden) file of d, following links."""
    out = {}
    for name in sorted(os.listdir(d)):
        p = os.path.join(d, name)
        if not name.startswith(".") and os.path.isfile(p):
            with open(p, "rb") as fh:
                out[name] = fh.read()
    return out


def _stage(d, files):
    with S.StagedDir(d) as st:
        for name, data in files.items():
            (st.dir / name).write_bytes(data)
        st.commit(last="report.json")


OLD = {"report.md": b"old md", "report.json": b"old json", "a.png": b"old a", "b.png": b"old b"}
NEW = {"report.md": b"new md", "report.json": b"new json", "a.png": b"new a", "c.png": b"new c"}


def test_staged_switch_replaces_the_whole_set(tmp_path):
    (tmp_path / "keep.txt").write_text("user file")
    _stage(tmp_path, OLD)
    assert _visible(tmp_path) == {**OLD, "keep.txt": b"user file"}
    _stage(tmp_path, NEW)
    assert _visible(tmp_path) == {**NEW, "keep.txt": b"user file"}
    assert len(os.listdir(tmp_path / ".sets")) == 1  # the old generation is gone


def test_legacy_plain_files_adopted(tmp_path):
    for k, v in OLD.items():
        (tmp_path / k).write_bytes(v)
    with S.StagedDir(tmp_path, legacy_names=OLD) as st:
        for k, v in NEW.items():
            (st.dir / k).write_bytes(v)
        st.commit()
    assert _visible(tmp_path) == NEW  # b.png of the old set removed with the switch


@pytest.mark.parametrize("legacy", [False, True])
def test_kill_at_every_commit_step_leaves_old_or_new(tmp_path, legacy):
    """SIGKILL after every rename/link/unlink of the switch: always all-old or all-new."""
    code = textwrap.dedent(
        """
        import sys
        from forcenet._safeio import StagedDir
        d, new = sys.argv[1], eval(sys.argv[2])
        with StagedDir(d, legacy_names=["report.md", "report.json", "a.png", "b.png"]) as st:
            for k, v in new.items():
                (st.dir / k).write_bytes(v)
            st.commit(last="report.json")
        """
    )
    points, k = 0, 0
    while True:
        k += 1
        d = tmp_path / f"k{k}"
        d.mkdir()
        if legacy:
            for name, data in OLD.items():
                (d / name).write_bytes(data)
        else:
            _stage(d, OLD)
        trace = tmp_path / f"trace{k}"
        env = dict(os.environ, FORCENET_FAULT_KILL_AFTER=str(k), FORCENET_FAULT_TRACE=str(trace))
        r = subprocess.run([sys.executable, "-c", code, str(d), repr(NEW)], env=env)
        seen = _visible(d)
        assert seen in (OLD, NEW), (k, seen)
        if r.returncode == 0:
            assert seen == NEW
            break
        assert r.returncode == -9
        points += 1
        assert seen == (NEW if "switch .current to the new set" in trace.read_text() else OLD)
        # the next run cleans up after the killed one and completes
        _stage(d, NEW)
        assert _visible(d) == NEW and len(os.listdir(d / ".sets")) == 1
    assert points >= (6 if legacy else 4)


def test_stale_staging_folders_removed(tmp_path):
    _stage(tmp_path, OLD)
    dead = subprocess.run(
        [sys.executable, "-c", "import os; print(os.getpid())"],
        capture_output=True,
        text=True,
        check=True,
    )
    stale = tmp_path / ".sets" / f"{int(dead.stdout)}-1-abc"
    stale.mkdir()
    (stale / "report.md").write_text("half")
    old_tmp = tmp_path / ".report-tmp-xyz"  # left by the writer before staging existed
    old_tmp.mkdir()
    _stage(tmp_path, NEW)
    assert not stale.exists() and not old_tmp.exists()
    assert _visible(tmp_path) == NEW


def test_failed_stage_changes_nothing(tmp_path):
    _stage(tmp_path, OLD)
    with pytest.raises(RuntimeError):
        with S.StagedDir(tmp_path) as st:
            (st.dir / "report.md").write_bytes(b"half")
            raise RuntimeError("disk on fire")
    assert _visible(tmp_path) == OLD
    assert len(os.listdir(tmp_path / ".sets")) == 1
    assert not (tmp_path / ".forcenet.lock").exists()


def test_an_atomic_write_sweeps_its_outputs_stale_temporaries(tmp_path):
    """Issue #32 L1: a checkpoint (written atomically at every frame, never through the
    output checks) left ``.m.gsd.ckpt.npz.<pid>.<rand>.tmp.npz`` behind when its
    simulation was killed; the next write of the same checkpoint removes it."""
    dead = subprocess.run(
        [sys.executable, "-c", "import os; print(os.getpid())"],
        capture_output=True,
        text=True,
        check=True,
    )
    ckpt = tmp_path / "m.gsd.ckpt.npz"
    stale = tmp_path / f".m.gsd.ckpt.npz.{int(dead.stdout)}.k2j4.tmp.npz"
    stale.write_bytes(b"PK")
    live = tmp_path / f".m.gsd.ckpt.npz.{os.getpid()}.zz9.tmp.npz"
    live.write_bytes(b"PK")
    other = tmp_path / f".m.gsd.{int(dead.stdout)}.aa.tmp.gsd"  # another output's
    other.write_bytes(b"x")
    with S.atomic_path(ckpt) as tmp:
        Path(tmp).write_bytes(b"new")
    assert ckpt.read_bytes() == b"new"
    assert not stale.exists() and live.exists() and other.exists()
