"""Issue #14: outputs and data checks of convert, export, the GSD writer and matching.

Items 7 (leftovers), 8 (permissions), 9 (frames of different packings), 11 (box and
duplicate pairs), 12 (LAMMPS time steps) and 18 (`convert --csv FILE`).
"""

import os
import stat
import warnings
from pathlib import Path

import numpy as np
import pytest

import forcenet
from forcenet.cli import main
from forcenet.core.matching import MAX_DISPLACEMENT, check_same_system, match_contacts
from forcenet.core.snapshot import Snapshot
from forcenet.errors import InputError
from forcenet.io.gsd import TrajectoryWriter, write_trajectory
from forcenet.io.lammps import read_lammps
from forcenet.io.synthetic import make_scaled_trajectory

DATA = Path(__file__).parent.parent / "data"
REF = Path(__file__).parent / "reference" / "lammps"


def _mode(p):
    return stat.S_IMODE(os.stat(p).st_mode)


@pytest.fixture
def umask027():
    old = os.umask(0o027)
    try:
        yield
    finally:
        os.umask(old)


@pytest.fixture(scope="module")
def mixed(tmp_path_factory):
    """frame 2 of quick-hydrostatic and frame 3 of quick-isobaric in one file."""
    with (
        forcenet.open(DATA / "quick-hydrostatic.gsd") as h,
        forcenet.open(DATA / "quick-isobaric.gsd") as i,
    ):
        a, b = h[2], i[3]
    p = tmp_path_factory.mktemp("mixed") / "mixed.gsd"
    write_trajectory(p, [a, b])
    return p, a, b


# -- nothing half-written -----------------------------------------------------------
def test_writer_with_non_json_metadata_leaves_no_file(tmp_path):
    p = tmp_path / "t.gsd"
    snap = make_scaled_trajectory([100.0], n=20, seed=1)[0]
    bad = snap.with_(metadata={"when": object()})
    with pytest.raises(InputError, match="metadata must be JSON-serialisable"):
        with TrajectoryWriter(p) as w:
            w.append(bad)
    assert not p.exists()
    old = tmp_path / "old.gsd"  # an existing file is kept until a frame replaces it
    write_trajectory(old, [snap])
    before = old.read_bytes()
    with pytest.raises(InputError):
        with TrajectoryWriter(old, "w") as w:
            w.append(bad)
    assert old.read_bytes() == before
    with TrajectoryWriter(tmp_path / "empty.gsd") as w:
        pass  # no frame: an empty trajectory, as before
    with forcenet.open(tmp_path / "empty.gsd") as t:
        assert len(t) == 0


def test_convert_refuses_its_own_input(tmp_path, capsys):
    atoms = tmp_path / "a.dump"
    atoms.write_bytes((REF / "atoms.dump").read_bytes())
    before = atoms.read_bytes()
    rc = main(["convert", str(atoms), "--lammps", str(atoms), str(REF / "pairs.dump"), "--force"])
    err = capsys.readouterr().err
    assert rc == 2 and "OUT " in err and "a.dump is the input" in err
    assert atoms.read_bytes() == before
    (tmp_path / "link.gsd").symlink_to(atoms)
    rc = main(
        [
            "convert",
            str(tmp_path / "link.gsd"),
            "--lammps",
            str(atoms),
            str(REF / "pairs.dump"),
            "--force",
        ]
    )
    assert rc == 2 and "is the input" in capsys.readouterr().err
    assert atoms.read_bytes() == before


# -- the umask's permissions --------------------------------------------------------
def test_outputs_follow_the_umask(tmp_path, umask027, capsys):
    traj = tmp_path / "t.gsd"
    write_trajectory(traj, make_scaled_trajectory([100.0, 200.0], n=30, seed=1))
    assert _mode(traj) == 0o640  # was 0o600 (mkstemp)
    assert main(["export", str(traj), "--csv", str(tmp_path / "frame")]) == 0
    assert _mode(tmp_path / "frame") == 0o750  # was 0o700 (mkdtemp)
    assert _mode(tmp_path / "frame" / "particles.csv") == 0o640
    out = tmp_path / "c.gsd"
    assert main(["convert", str(out), "--csv", str(tmp_path / "frame")]) == 0
    assert _mode(out) == 0o640
    assert main(["analyze", "tails", str(traj), "--json", str(tmp_path / "t.json")]) == 0
    assert _mode(tmp_path / "t.json") == 0o640
    with TrajectoryWriter(tmp_path / "w.gsd") as w:  # the engines' incremental writer
        w.append(make_scaled_trajectory([100.0], n=20, seed=1)[0])
    assert _mode(tmp_path / "w.gsd") == 0o640  # was 0o640 under any umask (gsd's own mode)
    os.umask(0o002)
    with TrajectoryWriter(tmp_path / "w2.gsd") as w:
        w.append(make_scaled_trajectory([100.0], n=20, seed=1)[0])
    assert _mode(tmp_path / "w2.gsd") == 0o664
    capsys.readouterr()


def test_export_to_a_directory_named_with_a_trailing_slash(tmp_path, capsys):
    # "--csv out/": the lock goes beside the directory (out.lock), not inside it, so a
    # missing out/ is created and an existing empty one is filled
    traj = tmp_path / "t.gsd"
    write_trajectory(traj, make_scaled_trajectory([100.0, 200.0], n=30, seed=1))
    for name in ("new", "empty"):
        out = tmp_path / name
        if name == "empty":
            out.mkdir()
        assert main(["export", str(traj), "--csv", str(out) + os.sep]) == 0
        assert sorted(p.name for p in out.iterdir()) == [
            "contacts.csv",
            "frame.json",
            "particles.csv",
        ]
        assert not (out / ".lock").exists()
    assert f"to {tmp_path / 'empty'}{os.sep}\n" in capsys.readouterr().out
    back = tmp_path / "back.gsd"
    assert main(["convert", str(back), "--csv", str(tmp_path / "new") + os.sep]) == 0


# -- frames of different packings ----------------------------------------------------
def test_mixed_packings_refused_by_growth_cli(mixed, capsys):
    p, _, _ = mixed
    rc = main(["analyze", "growth", str(p), "--ref", "0", "--to", "1"])
    err = capsys.readouterr().err
    assert rc == 2
    assert "frames are from different runs: metadata preset 'quick-hydrostatic' vs " in err


def test_mixed_packings_refused_by_the_library(mixed):
    from forcenet import growth
    from forcenet.network.dynamics import DynamicNetwork

    _, a, b = mixed
    with pytest.raises(InputError, match="different runs"):
        growth.hydrostatic_growth(a, b)
    with pytest.raises(InputError, match="different runs"):
        match_contacts(a, b)
    with pytest.raises(InputError, match="different runs"):
        DynamicNetwork([a, b])  # the attachment analysis' input
    # without the metadata, the displacement bound still separates the two packings
    a2, b2 = a.with_(metadata={}), b.with_(metadata={})
    with pytest.raises(InputError, match=r"not continuous: the median particle moved 0\.6\d+ mean"):
        growth.hydrostatic_growth(a2, b2)
    with pytest.raises(InputError, match="not continuous"):
        check_same_system(a2, b2)


def test_frames_of_one_run_pass_with_a_wide_margin():
    """The bound is over 40x the largest displacement between frames of one run.

    The factor is a property of the shipped realization (first frame to last, 10 to
    1000 N/m): 0.0017 mean radii (59x) on the files before the CPU-independent state
    path, 0.00219 (46x, quick-hydrostatic) on the regenerated ones; 40x is asserted so
    that the test checks the margin, not one realization's value. On the other side,
    two different packings are 0.68 apart (6.8x above the bound).
    """
    from forcenet.core.matching import _median_displacement

    for name in ("quick-hydrostatic.gsd", "quick-isobaric.gsd"):
        with forcenet.open(DATA / name) as t:
            frames = list(t)
        worst = max(_median_displacement(frames[0], s) for s in frames[1:])
        assert worst < MAX_DISPLACEMENT / 40, (name, worst)
        for s in frames[1:]:
            check_same_system(frames[0], s)


def test_attachment_cli_refuses(mixed, capsys):
    p, _, _ = mixed
    rc = main(["analyze", "attachment", str(p)])
    assert rc == 2 and "different runs" in capsys.readouterr().err


# -- box and duplicate pairs -------------------------------------------------------
def test_from_arrays_refuses_a_box_smaller_than_the_particles():
    with pytest.raises(
        InputError, match=r"box 0\.001 x 0\.001 m is smaller than the particles. ext"
    ):
        Snapshot.from_arrays(
            box=(0.001, 0.001),
            positions=[[0, 0], [0.01, 0]],
            radii=[0.005, 0.005],
            pairs=[(0, 1)],
            fn=[1.0],
        )


def test_from_arrays_refuses_duplicate_pairs():
    kw = dict(box=(4.0, 4.0), positions=[[0, 0], [1.9, 0], [0, 1.9]], radii=[1, 1, 1])
    with pytest.raises(InputError, match=r"contact \(0, 1\) 2 times"):
        Snapshot.from_arrays(**kw, pairs=[(0, 1), (1, 0)], fn=[1.0, 1.0])
    Snapshot.from_arrays(**kw, pairs=[(0, 1), (0, 2)], fn=[1.0, 1.0])  # distinct: fine


def test_convert_refuses_a_too_small_box(tmp_path, capsys):
    traj = tmp_path / "t.gsd"
    write_trajectory(traj, make_scaled_trajectory([100.0], n=30, seed=1))
    assert main(["export", str(traj), "--csv", str(tmp_path / "f")]) == 0
    (tmp_path / "f" / "frame.json").unlink()  # a CSV frame without its box
    rc = main(
        [
            "convert",
            str(tmp_path / "c.gsd"),
            "--csv",
            str(tmp_path / "f"),
            "--box",
            "0.001",
            "0.001",
        ]
    )
    err = capsys.readouterr().err
    assert rc == 2 and "box 0.001 x 0.001 m" in err and "porosity would be -91" in err
    assert not (tmp_path / "c.gsd").exists()


# -- LAMMPS dumps with different time steps ----------------------------------------
def _first_step_only(src, dst):
    text = src.read_text()
    blocks = text.split("ITEM: TIMESTEP")
    dst.write_text("ITEM: TIMESTEP" + blocks[1])
    return int(blocks[1].split()[0])


def test_lammps_steps_must_match(tmp_path, capsys):
    pairs = tmp_path / "pairs1.dump"
    kept = _first_step_only(REF / "pairs.dump", pairs)
    n_all = len(read_lammps(REF / "atoms.dump", REF / "pairs.dump"))
    assert n_all >= 2
    with pytest.raises(
        InputError, match=r"time steps differ: 1 common, .*atoms\.dump alone has \["
    ):
        read_lammps(REF / "atoms.dump", pairs, unmatched="error")
    with pytest.warns(RuntimeWarning, match=r"atoms\.dump alone has \[.*keeping the 1 common"):
        snaps = read_lammps(REF / "atoms.dump", pairs)  # the library warns by default
    assert [s.step for s in snaps] == [kept]
    rc = main(["convert", str(tmp_path / "c.gsd"), "--lammps", str(REF / "atoms.dump"), str(pairs)])
    assert rc == 2 and "time steps differ" in capsys.readouterr().err
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        rc = main(
            [
                "convert",
                str(tmp_path / "c.gsd"),
                "--lammps",
                str(REF / "atoms.dump"),
                str(pairs),
                "--unmatched-steps",
                "drop",
            ]
        )
    assert rc == 0


# -- convert --csv FILE --------------------------------------------------------------
def test_convert_csv_of_a_file_says_it_is_a_file(tmp_path, capsys):
    f = tmp_path / "particles.csv"
    f.write_text("id,x,y,radius\n")
    rc = main(["convert", str(tmp_path / "c.gsd"), "--csv", str(f)])
    err = capsys.readouterr().err
    assert rc == 2 and "particles.csv: is a file, expected a directory" in err


def test_hard_link_of_the_input_refused(tmp_path, capsys):
    traj = tmp_path / "victim.gsd"
    write_trajectory(traj, make_scaled_trajectory([100.0, 200.0], n=30, seed=1))
    os.link(traj, tmp_path / "hard.json")
    before = traj.read_bytes()
    for cmd in (["analyze", "growth"], ["analyze", "tails"]):
        rc = main([*cmd, str(traj), "--json", str(tmp_path / "hard.json"), "--force"])
        assert rc == 2 and "victim.gsd (same file)" in capsys.readouterr().err
    assert traj.read_bytes() == before
    assert np.array_equal(forcenet.open(traj)[0].positions, forcenet.open(traj)[0].positions)
