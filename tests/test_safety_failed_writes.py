"""Failed writes (a file-size limit standing in for a full disk), with real processes.

- A trajectory frame whose write failed leaves bytes no GSD index entry refers to; the
  resumed file must be byte-identical to an uninterrupted one (the writer cuts them off
  when it reopens the file for appending).
- ``convert --force`` failing mid-way says the existing OUT is unchanged (with its frame
  count), not that it "keeps the frames written before" (those were in a temporary file).
- A continuation that blows up names the partial trajectory and checkpoint it leaves,
  and how to resume or remove them.
"""

from __future__ import annotations

import resource
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

import forcenet

pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="RLIMIT_FSIZE")

F = [sys.executable, "-m", "forcenet"]
DATA = Path(__file__).resolve().parents[1] / "data"

WRITER = textwrap.dedent(
    """
    import resource, signal, sys
    signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # EFBIG instead of a signal
    import forcenet
    from forcenet.errors import FileFormatError
    from forcenet.io.gsd import TrajectoryWriter
    from forcenet.io.synthetic import make_packing, scaled_sequence

    base = make_packing(600, seed=1)
    frames = [scaled_sequence(base, [1000.0 + k])[0].with_(step=k) for k in range(8)]
    how, path = sys.argv[1], sys.argv[2]
    if how == "limited":
        lim = int(sys.argv[3])
        resource.setrlimit(resource.RLIMIT_FSIZE, (lim, lim))
        w = TrajectoryWriter(path)
        k = 0
        try:
            for s in frames:
                w.append(s)
                k += 1
        except FileFormatError as exc:
            print(k, exc)
        w.close()
    else:  # "full", or "resume": append what the file lacks
        k = 0
        if how == "resume":
            with forcenet.open(path) as t:
                k = len(t)
        with TrajectoryWriter(path, "a" if k else "w") as w:
            for s in frames[k:]:
                w.append(s)
    """
)


def py(tmp_path, *args):
    script = tmp_path / "writer.py"
    script.write_text(WRITER)
    r = subprocess.run(
        [sys.executable, str(script), *map(str, args)], capture_output=True, text=True
    )
    assert r.returncode == 0, r.stderr
    return r.stdout


@pytest.fixture(scope="module")
def uninterrupted(tmp_path_factory):
    d = tmp_path_factory.mktemp("full")
    py(d, "full", d / "full.gsd")
    return (d / "full.gsd").read_bytes()


@pytest.mark.parametrize("fraction", [0.3, 0.55, 0.8])
def test_resume_after_a_failed_frame_write_is_byte_identical(tmp_path, uninterrupted, fraction):
    """Issue L3: the failed frame's bytes (4-35 KB) stayed inside the GSD after a resume;
    now the resumed file equals the uninterrupted one byte for byte."""
    path = tmp_path / "m.gsd"
    out = py(tmp_path, "limited", path, int(fraction * len(uninterrupted)))
    k = int(out.split(" ", 1)[0])
    assert 0 < k < 8 and f"writing frame {k} failed" in out
    assert path.stat().st_size > 0
    with forcenet.open(path) as t:
        assert len(t) == k and not t.incomplete_frames
    py(tmp_path, "resume", path)
    assert path.read_bytes() == uninterrupted


def test_reopening_a_clean_file_changes_nothing(tmp_path, uninterrupted):
    """No failed write: appending nothing leaves the file as it is."""
    from forcenet.io.gsd import TrajectoryWriter

    path = tmp_path / "c.gsd"
    path.write_bytes(uninterrupted)
    with TrajectoryWriter(path, "a"):
        pass
    assert path.read_bytes() == uninterrupted


# -- convert --force on a full disk -----------------------------------------------------
@pytest.fixture(scope="module")
def csv_dir(tmp_path_factory):
    d = tmp_path_factory.mktemp("csv") / "c0"
    r = subprocess.run(
        [*F, "export", str(DATA / "quick-hydrostatic.gsd"), "--csv", str(d)],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 0, r.stderr
    return d


def limited(limit):
    def pre():
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))

    return pre


def test_convert_force_on_a_full_disk_keeps_the_old_file_and_says_so(tmp_path, csv_dir):
    """The message said the file "keeps the 6 frame(s) written before" while the old
    file (21 frames) was untouched: now it names the frame that failed and the old
    file's own frame count."""
    out = tmp_path / "cc.gsd"
    r = subprocess.run([*F, "convert", str(out), "--csv", str(csv_dir)], capture_output=True)
    assert r.returncode == 0, r.stderr
    old = out.read_bytes()
    frame = len(old)  # about one frame's bytes
    r = subprocess.run(
        [*F, "convert", str(out), "--force", "--csv", *[str(csv_dir)] * 5],
        capture_output=True,
        text=True,
        preexec_fn=limited(int(2.5 * frame)),
    )
    assert r.returncode == 2, r.stdout + r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1, r.stderr
    msg = lines[0]
    assert msg.startswith(f"forcenet: error: {out}: write failed: file too large"), msg
    assert " of 5); " in msg and msg.endswith(f"the existing {out} is unchanged (1 frame(s))")
    assert "written before" not in msg and ".tmp" not in msg
    assert out.read_bytes() == old
    assert sorted(p.name for p in tmp_path.iterdir()) == ["cc.gsd"]


def test_convert_on_a_full_disk_without_an_old_file(tmp_path, csv_dir):
    out = tmp_path / "new.gsd"
    r = subprocess.run(
        [*F, "convert", str(out), "--csv", *[str(csv_dir)] * 3],
        capture_output=True,
        text=True,
        preexec_fn=limited(150_000),
    )
    assert r.returncode == 2
    msg = r.stderr.strip()
    assert "\n" not in msg and msg.endswith(f"{out} was not created"), msg
    assert list(tmp_path.iterdir()) == []


# -- a continuation that blows up -------------------------------------------------------
def test_blow_up_names_the_partial_trajectory_and_checkpoint(tmp_path, monkeypatch):
    """Issue L3: a deterministic blow-up left `.X.partial.gsd` (661 KB) and its
    checkpoint with no word about them."""
    import sims.continuation as C
    from forcenet.errors import BlowUpError

    def blow_up_after_one_state(eng, full, *, on_state, **kw):
        on_state(0, full[0], eng.snapshot())
        raise BlowUpError("DEM integration blew up at step 7: overlap above 0.1 of a radius")

    monkeypatch.setattr(C, "run_path", blow_up_after_one_state)
    with forcenet.open(DATA / "quick-hydrostatic.gsd") as t:
        snap = t[-1]
    out = tmp_path / "x.gsd"
    with pytest.raises(BlowUpError) as e:
        C.continue_into(out, snap, "isobaric:2", run_key={"t": 1})
    msg = str(e.value)
    staged, ckpt = tmp_path / ".x.gsd.partial.gsd", tmp_path / ".x.gsd.partial.gsd.ckpt.npz"
    assert staged.exists() and ckpt.exists()
    assert msg.startswith("DEM integration blew up at step 7")
    assert f"{out} was not written" in msg
    assert f"{staged} (the partial trajectory, 1 frame(s))" in msg
    assert f"{ckpt} (its checkpoint)" in msg
    assert "--resume" in msg and "--force" in msg and "removing both files" in msg
    assert "\n" not in msg


def test_preset_blow_up_names_the_trajectory_and_checkpoint_it_leaves(tmp_path, monkeypatch):
    """A preset run that blows up on its loading path says what stays on disk: the
    frames written so far and the checkpoint, and how to resume or start over."""
    import sims.presets.runner as R
    from forcenet.errors import BlowUpError

    def blow_up_after_one_state(eng, path, *, on_state, **kw):
        on_state(0, path[0], eng.snapshot())
        raise BlowUpError("DEM integration blew up at step 9: overlap above 0.1 of a radius")

    monkeypatch.setattr(R, "run_path", blow_up_after_one_state)
    out = tmp_path / "run.gsd"
    with pytest.raises(BlowUpError) as e:
        R.run_preset("quick-hydrostatic", seed=1, out=out, n=60, progress=False)
    msg = str(e.value)
    ckpt = tmp_path / "run.gsd.ckpt.npz"
    assert out.exists() and ckpt.exists()
    assert msg.startswith("DEM integration blew up at step 9")
    assert f"{out} (2 frame(s))" in msg and f"its checkpoint {ckpt}" in msg
    assert "--resume" in msg and "--force" in msg and "\n" not in msg


# -- the same through `simulate` (slow: two small simulations) ------------------------------
TINY = [
    "--preset",
    "quick-hydrostatic",
    "--seed",
    "3",
    "--n",
    "40",
    "--set",
    "pressures=[10,20]",
    "--set",
    "porosity=null",
    "--set",
    "fast_pressure=null",
    "--set",
    "max_strain_step=2e-4",
    "--no-progress",
]


@pytest.mark.slow
def test_simulate_resume_after_a_full_disk_is_byte_identical(tmp_path):
    ref = tmp_path / "ref.gsd"
    r = subprocess.run([*F, "simulate", *TINY, "--out", str(ref)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    size = ref.stat().st_size
    out = tmp_path / "m.gsd"
    r = subprocess.run(
        [*F, "simulate", *TINY, "--out", str(out)],
        capture_output=True,
        text=True,
        preexec_fn=limited(size - 2000),  # room for the first frame, not the second
    )
    assert r.returncode == 2, r.stdout + r.stderr
    assert "file too large" in r.stderr.lower() or "File too large" in r.stderr
    assert out.exists() and out.stat().st_size > 0
    r = subprocess.run(
        [*F, "simulate", *TINY, "--out", str(out), "--resume"], capture_output=True, text=True
    )
    assert r.returncode == 0, r.stderr
    assert out.read_bytes() == ref.read_bytes()
