"""`forcenet simulate` keeps the command-line contract.

Bad input is one line on stderr naming the value and what was expected, exit status 2,
before anything is computed or written; nothing the user has is overwritten without
``--force``; an output is never one of the inputs (not even with ``--force``); an
interrupted run is never discarded silently.
"""

import os
import shutil
import signal
import subprocess
import sys
from pathlib import Path

import pytest
from test_safety_faults import TINY  # a preset run of a few seconds

from forcenet.cli import main

DATA = Path(__file__).resolve().parents[1] / "data"
F = [sys.executable, "-m", "forcenet"]


@pytest.fixture
def src(tmp_path):
    """A copy of the shipped 7-frame trajectory (an input the tests may damage)."""
    p = tmp_path / "A.gsd"
    shutil.copyfile(DATA / "quick-hydrostatic.gsd", p)
    return p


def listing(d):
    return sorted(p.name for p in Path(d).iterdir())


def refused(argv, capsys) -> str:
    """Run ``forcenet ARGV``; assert exit 2 and one stderr line; return that line."""
    rc = main([str(a) for a in argv])
    err = capsys.readouterr().err
    assert rc == 2, err
    assert err.count("\n") == 1 and err.startswith("forcenet: error: "), err
    return err


def _from(source, out, *extra):
    return [
        "simulate",
        "--from",
        source,
        "--path",
        "isobaric:5",
        "--out",
        out,
        "--no-progress",
        *extra,
    ]


# 1. an output is never one of the inputs ------------------------------------------------


@pytest.mark.parametrize("force", [[], ["--force"], ["--resume"]])
@pytest.mark.parametrize("link", ["same", "symlink", "hardlink"])
def test_from_out_is_the_input_refused(tmp_path, src, capsys, link, force):
    out = src
    if link == "symlink":
        out = tmp_path / "L.gsd"
        out.symlink_to(src.name)
    elif link == "hardlink":
        out = tmp_path / "H.gsd"
        os.link(src, out)
    before, names = src.read_bytes(), listing(tmp_path)
    err = refused(_from(f"{src}:3", out, *force), capsys)
    assert f"--out {out} is the input" in err
    assert src.read_bytes() == before and listing(tmp_path) == names


def test_from_out_is_the_path_file_refused(tmp_path, src, capsys):
    states = tmp_path / "states.txt"
    states.write_text("900 1100\n")
    argv = ["simulate", "--from", src, "--path", f"file:{states}", "--out", states, "--force"]
    err = refused(argv, capsys)
    assert "is the input" in err and states.read_text() == "900 1100\n"


def test_from_source_is_the_staged_file_refused(tmp_path, src, capsys):
    staged = tmp_path / ".o.gsd.partial.gsd"
    shutil.copyfile(src, staged)
    before = staged.read_bytes()
    err = refused(_from(staged, tmp_path / "o.gsd", "--resume"), capsys)
    assert "is the staged file" in err and staged.read_bytes() == before
    assert not (tmp_path / "o.gsd").exists()


# 2. a frame outside the file ------------------------------------------------------------


@pytest.mark.parametrize("frame", [99, -8, 7])
def test_from_frame_out_of_range(tmp_path, src, capsys, frame):
    names = listing(tmp_path)
    err = refused(_from(f"{src}:{frame}", tmp_path / "s.gsd"), capsys)
    assert f"frame {frame} is out of range" in err and "0..6" in err and "7 frame(s)" in err
    assert listing(tmp_path) == names


# 3. --n bounded, MemoryError one line ---------------------------------------------------


def test_n_above_the_limit(tmp_path, capsys):
    err = refused(
        ["simulate", "--preset", "quick-hydrostatic", "--out", tmp_path / "b.gsd", "--n", 10**11],
        capsys,
    )
    assert "--n must be at most 10000000 particles, got 100000000000" in err
    assert listing(tmp_path) == []


def test_get_preset_bounds_n():
    from forcenet.errors import InputError
    from sims.presets import MAX_PARTICLES, get_preset

    assert get_preset("quick-hydrostatic", n=MAX_PARTICLES)["n"] == MAX_PARTICLES
    with pytest.raises(InputError, match=r"n must be an integer in \[2, 10000000\]"):
        get_preset("quick-hydrostatic", n=MAX_PARTICLES + 1)


def test_memory_error_is_one_line_and_leaves_nothing(tmp_path, capsys, monkeypatch):
    import sims.presets.runner as runner

    def oom(*a, **k):
        raise MemoryError

    monkeypatch.setattr(runner, "make_engine", oom)
    err = refused(
        ["simulate", "--preset", "quick-hydrostatic", "--out", tmp_path / "b.gsd", "--n", 5000],
        capsys,
    )
    assert "5000 particles: out of memory" in err
    assert listing(tmp_path) == []


# 4. --resume of --from checks that OUT is this continuation -----------------------------


def test_from_resume_refuses_an_unrelated_complete_file(tmp_path, src, capsys):
    other = tmp_path / "quick-isobaric.gsd"
    shutil.copyfile(DATA / "quick-isobaric.gsd", other)
    before, names = other.read_bytes(), listing(tmp_path)
    err = refused(_from(src, other, "--resume"), capsys)
    assert "not a complete continuation of this run" in err and "--force" in err
    assert other.read_bytes() == before and listing(tmp_path) == names


def test_from_resume_of_its_own_complete_file(tmp_path, src, capsys):
    out = tmp_path / "c.gsd"
    assert main([str(a) for a in _from(src, out)]) == 0
    capsys.readouterr()
    before = out.read_bytes()
    assert main([str(a) for a in _from(src, out, "--resume")]) == 0
    assert "is complete (2 frames); nothing to resume" in capsys.readouterr().out
    for other in (
        ["--set", "mu=0.3"],
        ["--shear", "stress"],
        ["--path", "isobaric:6"],  # a later --path wins
    ):
        err = refused([*_from(src, out, "--resume"), *other], capsys)
        assert "not a complete continuation of this run" in err
    err = refused(_from(f"{src}:2", out, "--resume"), capsys)
    assert "not a complete continuation" in err
    assert out.read_bytes() == before


# 5. an interrupted run is not discarded without --force ---------------------------------


@pytest.mark.parametrize("name", ["k.gsd.ckpt.npz", ".k.gsd.new.gsd.ckpt.npz"])
def test_preset_refuses_to_discard_a_checkpoint(tmp_path, capsys, name):
    ckpt = tmp_path / name
    ckpt.write_bytes(b"a checkpoint")
    err = refused(["simulate", *TINY, "--out", tmp_path / "k.gsd"], capsys)
    assert f"{name}: an interrupted run of" in err
    assert "use --resume to continue it or --force to start over" in err
    assert ckpt.read_bytes() == b"a checkpoint" and listing(tmp_path) == [name]


def test_preset_killed_in_preparation_is_not_restarted_silently(tmp_path):
    out = tmp_path / "k.gsd"
    env = dict(os.environ, FORCENET_FAULT_KILL_AFTER="3", FORCENET_CHECKPOINT_SECONDS="0")
    r = subprocess.run(
        [*F, "simulate", *TINY, "--out", str(out)], capture_output=True, text=True, env=env
    )
    assert r.returncode == -signal.SIGKILL
    ckpt = tmp_path / "k.gsd.ckpt.npz"
    before = ckpt.read_bytes()
    r = subprocess.run([*F, "simulate", *TINY, "--out", str(out)], capture_output=True, text=True)
    assert r.returncode == 2 and r.stderr.count("\n") == 1, r.stderr
    assert "an interrupted run of" in r.stderr and "--resume" in r.stderr
    assert ckpt.read_bytes() == before
    r = subprocess.run(
        [*F, "simulate", *TINY, "--out", str(out), "--force"], capture_output=True, text=True
    )
    assert r.returncode == 0, r.stderr
    assert listing(tmp_path) == ["k.gsd"]


# 6. options of the other mode refused, --set of --from typed ----------------------------

P = ["simulate", "--preset", "quick-hydrostatic", "--out", "{tmp}/z.gsd", "--no-progress"]
R = ["simulate", "--from", "{src}", "--path", "isobaric:5", "--out", "{tmp}/z.gsd", "--no-progress"]
BAD = [
    ([*P, "--path", "isobaric:5"], "--path does not apply to --preset"),
    ([*P, "--shear", "stress"], "--shear does not apply to --preset"),
    ([*R, "--n", "-5"], "--n does not apply to --from"),
    ([*R, "--seed", "-3"], "--seed does not apply to --from"),
    ([*R, "--engine", "pymunk"], "--engine does not apply to --from"),
    ([*R, "--prep-cache", "{tmp}/cache"], "--prep-cache does not apply to --from"),
    ([*R, "--threads", "0"], "--threads must be >= 1, got 0"),
    ([*R, "--set", "min_steps=2.5"], "--set min_steps=2.5: expected an integer"),
    ([*R, "--set", "mu=true"], "--set mu=true: expected a number"),
    ([*R, "--set", "mu=nan"], "--set mu=nan"),
    ([*R, "--set", "nosuchkey=1"], "--set nosuchkey=1: unknown key 'nosuchkey' for --from"),
    ([*R, "--set", "mu=-1"], "mu must be >= 0, got -1.0"),
    ([*R, "--set", "contact_law=sideways"], "'sideways'"),
    ([*R, "--set", "relax_method=3"], "--set relax_method=3"),
]


@pytest.mark.parametrize("argv,text", BAD, ids=[" ".join(a[-2:]) for a, _ in BAD])
def test_bad_options(tmp_path, src, capsys, argv, text):
    argv = [a.format(tmp=tmp_path, src=src) for a in argv]
    before, names = src.read_bytes(), listing(tmp_path)
    err = refused(argv, capsys)
    assert text in err
    assert src.read_bytes() == before and listing(tmp_path) == names


def test_from_set_is_typed_by_the_field(tmp_path, src, capsys, monkeypatch):
    import sims.continuation

    seen = {}

    def fake(out, snap, states, **kw):
        seen.update(kw)
        return {"frames": 2, "out": str(out), "complete": False, "resumed_at": 0}

    monkeypatch.setattr(sims.continuation, "continue_into", fake)
    argv = _from(src, tmp_path / "z.gsd", "--set", "contact_law=hertz_mindlin")
    argv += ["--set", "min_steps=300", "--set", "mu=0.4", "--set", "max_steps=1e6"]
    assert main([str(a) for a in argv]) == 0, capsys.readouterr().err
    assert seen["params"] == {"contact_law": "hertz_mindlin", "mu": 0.4}
    crit = seen["criterion"]
    assert (crit.min_steps, crit.max_steps) == (300, 1_000_000)
    assert isinstance(crit.min_steps, int) and isinstance(crit.max_steps, int)
    assert seen["shear"] == "strain" and seen["run_key"]["set"]["min_steps"] == 300


# 7. --prep-cache, pressures, a missing --out directory ----------------------------------


def test_prep_cache_that_is_a_file(tmp_path, capsys):
    cache = tmp_path / "exist.json"
    cache.write_text("{}")
    err = refused(["simulate", *TINY, "--out", tmp_path / "s.gsd", "--prep-cache", cache], capsys)
    assert f"--prep-cache {cache} exists and is not a directory" in err
    assert listing(tmp_path) == ["exist.json"] and cache.read_text() == "{}"


@pytest.mark.parametrize("value", ["-10,20", "[-10, 20]", "10,abc", "0"])
def test_pressures_must_be_positive(tmp_path, capsys, value):
    argv = ["simulate", "--preset", "quick-hydrostatic", "--out", tmp_path / "s.gsd"]
    err = refused([*argv, "--set", f"pressures={value}"], capsys)
    assert (
        f"--set pressures={value}: pressures must be a list of pressures > 0 N/m (positive numbers"
        in err
    )
    assert listing(tmp_path) == []


def test_pressures_comma_list_accepted():
    from sims.presets import get_preset

    cfg = get_preset("quick-hydrostatic", overrides={"pressures": "10,200,210"})
    assert cfg["pressures"] == [10.0, 200.0, 210.0]


@pytest.mark.parametrize("mode", ["preset", "from"])
def test_out_in_a_missing_directory_names_out(tmp_path, src, capsys, mode):
    out = tmp_path / "nodir" / "s.gsd"
    argv = ["simulate", *TINY, "--out", out] if mode == "preset" else _from(src, out)
    err = refused(argv, capsys)
    assert f"--out {out}: directory" in err and "does not exist" in err and ".lock" not in err
    assert not (tmp_path / "nodir").exists()
