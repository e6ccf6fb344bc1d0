"""Tests of the `forcenet info` and `forcenet export` commands."""

import json
import re
import subprocess
import sys
from pathlib import Path

import gsd.hoomd
import numpy as np
import pytest
from test_io import assert_same_snapshot

import forcenet
from forcenet.cli import main
from forcenet.errors import FileFormatError
from forcenet.io.csv import read_csv
from forcenet.io.gsd import write_trajectory
from forcenet.io.synthetic import make_scaled_trajectory


@pytest.fixture(scope="module")
def traj_path(tmp_path_factory):
    path = tmp_path_factory.mktemp("cli") / "run.gsd"
    write_trajectory(path, make_scaled_trajectory([500.0, 600.0, 800.0], n=60, seed=3))
    return path


@pytest.fixture
def bad_file(tmp_path):
    p = tmp_path / "bad.gsd"
    p.write_text("this is not a GSD file\n" * 20)
    return p


def run(argv, capsys):
    rc = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return rc, out, err


def test_info_table(traj_path, capsys):
    rc, out, err = run(["info", traj_path], capsys)
    assert rc == 0 and err == ""
    assert "schema:  forcenet 1.0 (written by forcenet " in out
    assert "frames:  3" in out
    assert "engine:  synthetic, seed 3" in out
    with forcenet.open(traj_path) as t:
        frames = list(t)
    rows = [ln.split() for ln in out.splitlines() if ln.split() and ln.split()[0].isdigit()]
    assert [int(r[0]) for r in rows] == [0, 1, 2]
    for r, s in zip(rows, frames):
        assert int(r[3]) == s.n_particles and int(r[4]) == len(s.contacts)
        assert float(r[6]) == pytest.approx(s.pressure, rel=1e-4)
    assert [float(r[6]) for r in rows] == [500.0, 600.0, 800.0]


def test_info_json(traj_path, capsys):
    rc, out, _ = run(["info", traj_path, "--json"], capsys)
    assert rc == 0
    info = json.loads(out)
    assert info["frames"] == 3 and info["schema"]["version"] == [1, 0]
    assert [r["p"] for r in info["rows"]] == pytest.approx([500.0, 600.0, 800.0], rel=1e-12)
    assert info["metadata"]["params"]["n"] == 60


def test_info_max_rows(tmp_path, capsys):
    path = tmp_path / "long.gsd"
    write_trajectory(path, make_scaled_trajectory(np.linspace(100, 200, 9), n=20, seed=1))
    rc, out, _ = run(["info", path, "--max-rows", "4"], capsys)
    assert rc == 0
    assert "(5 frames not shown)" in out
    rows = [ln.split()[0] for ln in out.splitlines() if ln.split() and ln.split()[0].isdigit()]
    assert rows == ["0", "1", "7", "8"]


@pytest.mark.parametrize(
    "make, match",
    [
        (lambda tmp: tmp / "missing.gsd", r"missing\.gsd: no such file"),
        (
            lambda tmp: (tmp / "bad.gsd").write_text("x" * 300) and tmp / "bad.gsd",
            r"bad\.gsd: not a GSD file",
        ),
    ],
)
def test_info_bad_file_one_line_exit_2(tmp_path, capsys, make, match):
    rc, out, err = run(["info", make(tmp_path)], capsys)
    assert rc == 2 and out == ""
    assert err.count("\n") == 1 and err.startswith("forcenet: error: ")
    assert re.search(match, err)
    assert "Traceback" not in err


def test_info_plain_hoomd_file(tmp_path, capsys):
    path = tmp_path / "plain.gsd"
    with gsd.hoomd.open(str(path), "w") as h:
        f = gsd.hoomd.Frame()
        f.particles.N = 1
        f.particles.position = np.zeros((1, 3), np.float32)
        h.append(f)
    rc, _, err = run(["info", path], capsys)
    assert rc == 2 and "not a forcenet trajectory" in err and err.count("\n") == 1


def test_info_bad_max_rows(traj_path, capsys):
    rc, _, err = run(["info", traj_path, "--max-rows", "-1"], capsys)
    assert rc == 2 and "--max-rows must be >= 0, got -1" in err


def test_debug_shows_the_exception(bad_file):
    with pytest.raises(FileFormatError, match="not a GSD file"):
        main(["--debug", "info", str(bad_file)])


def test_export_round_trip(traj_path, tmp_path, capsys):
    out_dir = tmp_path / "csv"
    rc, out, err = run(["export", traj_path, "--frame", "1", "--out", out_dir], capsys)
    assert rc == 0 and err == ""
    assert "wrote frame 1 (step 1, N=60" in out
    with forcenet.open(traj_path) as t:
        assert_same_snapshot(read_csv(out_dir), t[1])
    # negative frame index; the default is the last frame
    rc, out, _ = run(["export", traj_path, "--csv", tmp_path / "last"], capsys)
    assert rc == 0 and "wrote frame 2" in out


def test_export_frame_out_of_range_creates_nothing(traj_path, tmp_path, capsys):
    out_dir = tmp_path / "never"
    rc, _, err = run(["export", traj_path, "--frame", "3", "--csv", out_dir], capsys)
    assert rc == 2
    assert "--frame 3 out of range: " in err and "has 3 frame(s) (valid -3..2)" in err
    assert not out_dir.exists()


def test_export_from_bad_file_creates_nothing(bad_file, tmp_path, capsys):
    out_dir = tmp_path / "never"
    rc, _, err = run(["export", bad_file, "--csv", out_dir], capsys)
    assert rc == 2 and "not a GSD file" in err and not out_dir.exists()


def test_export_refuses_non_empty_dir_unless_forced(traj_path, tmp_path, capsys):
    out_dir = tmp_path / "full"
    out_dir.mkdir()
    (out_dir / "keep.txt").write_text("mine")
    rc, _, err = run(["export", traj_path, "--csv", out_dir], capsys)
    assert rc == 2 and "exists and is not empty" in err
    assert sorted(p.name for p in out_dir.iterdir()) == ["keep.txt"]
    rc, _, _ = run(["export", traj_path, "--csv", out_dir, "--force"], capsys)
    assert rc == 0
    assert sorted(p.name for p in out_dir.iterdir()) == [
        "contacts.csv",
        "frame.json",
        "keep.txt",
        "particles.csv",
    ]


def test_export_requires_csv(traj_path, capsys):
    with pytest.raises(SystemExit) as exc:
        main(["export", str(traj_path)])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "one of the arguments --out --csv is required" in err


def test_python_m_forcenet_subprocess(bad_file, traj_path):
    bad = subprocess.run(
        [sys.executable, "-m", "forcenet", "info", str(bad_file)], capture_output=True, text=True
    )
    assert bad.returncode == 2 and bad.stdout == ""
    assert bad.stderr.count("\n") == 1 and "not a GSD file" in bad.stderr
    good = subprocess.run(
        [sys.executable, "-m", "forcenet", "info", str(traj_path)], capture_output=True, text=True
    )
    assert good.returncode == 0 and "frames:  3" in good.stdout


# -- convert ----------------------------------------------------------------------------------
LAMMPS = Path(__file__).parent / "reference" / "lammps"


def test_convert_lammps_then_info(tmp_path, capsys):
    out = tmp_path / "lammps.gsd"
    rc, text, err = run(
        [
            "convert",
            out,
            "--lammps",
            LAMMPS / "atoms.dump",
            LAMMPS / "pairs.dump",
            "--friction",
            "0.5",
        ],
        capsys,
    )
    assert rc == 0 and err == "" and "wrote 4 frame(s)" in text
    with forcenet.open(out) as t:
        assert [s.step for s in t] == [240000, 260000, 280000, 300000]
        assert t[0].metadata["engine"] == "lammps"
        assert int(t[0].contacts.sliding.sum()) == 1
    rc, text, _ = run(["info", out], capsys)
    assert rc == 0 and "engine:  lammps" in text
    # refuses to overwrite, keeps the file
    rc, _, err = run(
        ["convert", out, "--lammps", LAMMPS / "atoms.dump", LAMMPS / "pairs.dump"], capsys
    )
    assert rc == 2 and "already exists (use --force" in err


def test_convert_lammps_attractive_pairs(tmp_path, capsys):
    out = tmp_path / "c.gsd"
    args = [
        "convert",
        out,
        "--lammps",
        LAMMPS / "colname" / "atoms.dump",
        LAMMPS / "colname" / "pairs.dump",
    ]
    rc, _, err = run(args, capsys)
    assert rc == 2 and "attractive normal force" in err and err.count("\n") == 1
    assert not out.exists()
    rc, _, _ = run([*args, "--attractive", "drop"], capsys)
    assert rc == 0
    with forcenet.open(out) as t:
        assert len(t[0].contacts) == 115


def test_convert_csv_round_trip(traj_path, tmp_path, capsys):
    dirs = []
    for k in (0, 2):
        d = tmp_path / f"f{k}"
        assert run(["export", traj_path, "--frame", k, "--csv", d], capsys)[0] == 0
        dirs.append(d)
    out = tmp_path / "back.gsd"
    rc, _, _ = run(["convert", out, "--csv", *dirs], capsys)
    assert rc == 0
    with forcenet.open(traj_path) as a, forcenet.open(out) as b:
        assert len(b) == 2
        assert_same_snapshot(b[0], a[0])
        assert_same_snapshot(b[1], a[2])


def test_convert_bad_inputs(tmp_path, capsys):
    rc, _, err = run(["convert", tmp_path / "o.gsd", "--csv", tmp_path / "nowhere"], capsys)
    assert rc == 2 and "no such directory" in err
    rc, _, err = run(["convert", tmp_path / "o.gsd", "--csv", tmp_path, "--box", "1"], capsys)
    assert rc == 2 and "--box takes Lx Ly [xy], got 1 value(s)" in err
    rc, _, err = run(
        [
            "convert",
            tmp_path / "o.gsd",
            "--lammps",
            LAMMPS / "atoms.dump",
            LAMMPS / "pairs.dump",
            "--pair-columns",
            "id1,id2,force",
        ],
        capsys,
    )
    assert rc == 2 and "pair_columns has 3 roles" in err
    assert not (tmp_path / "o.gsd").exists()


def test_export_while_another_writer_holds_the_directory_is_refused(traj_path, tmp_path, capsys):
    """One writer per output: an export into a DIR another process is writing gets
    'locked by PID', exit 2, and DIR is not created."""
    import subprocess
    import sys
    import textwrap

    out_dir = tmp_path / "csv"
    code = textwrap.dedent(
        f"""
        import sys
        from forcenet._safeio import OutputLock
        with OutputLock({str(out_dir)!r}):
            print("locked", flush=True)
            sys.stdin.readline()
        """
    )
    holder = subprocess.Popen(
        [sys.executable, "-c", code], stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True
    )
    try:
        assert holder.stdout.readline().strip() == "locked"
        rc, _, err = run(["export", traj_path, "--csv", out_dir], capsys)
        assert rc == 2 and f"is locked by PID {holder.pid}" in err
        assert not out_dir.exists()
    finally:
        holder.stdin.write("\n")
        holder.stdin.flush()
        holder.wait(timeout=30)
    rc, _, _ = run(["export", traj_path, "--csv", out_dir], capsys)
    assert rc == 0 and (out_dir / "contacts.csv").exists()
    assert not (tmp_path / "csv.lock").exists()
