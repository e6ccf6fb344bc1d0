"""Importers refuse what no packing is: a box that does not fit the contacts, absurd
finite values (1e300 N forces, 1e300 px centres), a force column that is not the
magnitude of its components; each in one line naming the file and the value, with no
RuntimeWarning printed first (the values are checked before anything is computed)."""

import csv
import shutil
import warnings
from pathlib import Path

import numpy as np
import pytest

from forcenet.cli import main

ROOT = Path(__file__).resolve().parents[1]
REF = ROOT / "tests" / "reference"
ISO = ROOT / "data" / "quick-isobaric.gsd"
LAMMPS = REF / "lammps"
YADE = REF / "yade" / "hydrostatic"
PEGS = REF / "pegs" / "Step09-0001_solved.mat"


def _fails(argv, capsys, *needles):
    """Run the CLI with RuntimeWarnings as errors: exit 2, one line holding ``needles``."""
    capsys.readouterr()
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        rc = main([str(a) for a in argv])
    err = capsys.readouterr().err.strip()
    assert rc == 2, err
    assert len(err.splitlines()) == 1, err
    for n in needles:
        assert str(n) in err, (n, err)
    return err


@pytest.fixture(scope="module")
def frame_dir(tmp_path_factory):
    d = tmp_path_factory.mktemp("csv")
    assert main(["export", str(ISO), "--csv", str(d / "fr")]) == 0
    nobox = d / "nobox"  # branch, image and overlap columns, no frame.json
    nobox.mkdir()
    for f in ("particles.csv", "contacts.csv"):
        shutil.copy(d / "fr" / f, nobox / f)
    bare = d / "bare"  # only i, j, fn, ft: the geometry comes from the box
    bare.mkdir()
    shutil.copy(d / "fr" / "particles.csv", bare / "particles.csv")
    with open(d / "fr" / "contacts.csv", newline="") as fh:
        rows = list(csv.reader(fh))
    keep = [k for k, name in enumerate(rows[0]) if name in ("i", "j", "fn", "ft")]
    with open(bare / "contacts.csv", "w", newline="") as fh:
        csv.writer(fh).writerows([[r[k] for k in keep] for r in rows])
    return d


# -- S1: the box of a CSV frame against its contacts ------------------------------------------
@pytest.mark.parametrize(
    "which, box, needles",
    [
        ("nobox", ["10", "10"], ["10 x 10 m", "branch ("]),
        ("nobox", ["0.0574", "0.0574", "0.5"], ["0.0574 x 0.0574 m (xy 0.5)", "branch ("]),
        ("bare", ["0.0574", "0.0574"], ["0.0574 x 0.0574 m", "apart", "radii summing"]),
        ("nobox", ["1e300", "1e300"], ["1e+300 x 1e+300 m"]),
        ("bare", ["1e300", "1e300"], ["1e+300 x 1e+300 m"]),
    ],
)
def test_csv_box_inconsistent_with_the_contacts_is_refused(
    frame_dir, tmp_path, capsys, which, box, needles
):
    d = frame_dir / which
    err = _fails(["convert", tmp_path / "o.gsd", "--csv", d, "--box", *box], capsys, *needles)
    assert str(d) in err
    assert not (tmp_path / "o.gsd").exists()


def test_csv_with_the_right_box_still_imports(frame_dir, tmp_path):
    import forcenet

    with forcenet.open(ISO) as t:
        ref = t[-1]
    b = ref.box
    argv = ["convert", tmp_path / "o.gsd", "--csv", frame_dir / "bare"]
    argv += ["--box", repr(b.Lx), repr(b.Ly), repr(b.xy)]
    assert main([str(a) for a in argv]) == 0
    with forcenet.open(tmp_path / "o.gsd") as t:
        got = t[0]
    np.testing.assert_allclose(got.pressure, ref.pressure, rtol=1e-9)


def test_csv_overlap_column_of_another_state_is_refused(frame_dir, tmp_path, capsys):
    d = tmp_path / "ov"
    shutil.copytree(frame_dir / "fr", d)
    path = d / "contacts.csv"
    rows = list(csv.reader(open(path, newline="")))
    col = rows[0].index("overlap")
    rows[5][col] = repr(float(rows[5][col]) + 1e-4)
    csv.writer(open(path, "w", newline="")).writerows(rows)
    _fails(["convert", tmp_path / "o.gsd", "--csv", d], capsys, str(path), "line 6", "overlap")


def test_csv_absurd_position_is_refused(frame_dir, tmp_path, capsys):
    d = tmp_path / "far"
    shutil.copytree(frame_dir / "fr", d)
    path = d / "particles.csv"
    rows = list(csv.reader(open(path, newline="")))
    rows[3][1] = "1e300"
    csv.writer(open(path, "w", newline="")).writerows(rows)
    _fails(["convert", tmp_path / "o.gsd", "--csv", d], capsys, str(path), "line 4", "1e+300")


# -- S2: absurd finite values of LAMMPS, YADE and PeGS files ----------------------------------
def _pair_dump(tmp_path, row):
    lines = (LAMMPS / "pairs.dump").read_text().split("\n")
    lines[9] = row  # the first pair of the first step
    out = tmp_path / "pairs.dump"
    out.write_text("\n".join(lines))
    return out


LAMMPS_ROWS = [
    ("1 42 58 1e300 1.848524684 -5.042816181 -0.08 -0.03", ["force 1e+300 N", "row 1"]),
    (
        "1 42 58 53.70943915 1.848524684 -5.042816181 -0.08 -0.03",
        ["force = 53.70943915", "fx = 1.848524684", "magnitude 5.37"],
    ),
    ("1 42 42 5.370943915 1.848524684 -5.042816181 -0.08 -0.03", ["atom id 42 with itself"]),
]


@pytest.mark.parametrize("row, needles", LAMMPS_ROWS)
def test_lammps_absurd_pair_rows_are_refused(tmp_path, capsys, row, needles):
    pairs = _pair_dump(tmp_path, row)
    argv = ["convert", tmp_path / "o.gsd", "--lammps", LAMMPS / "atoms.dump", pairs]
    _fails([*argv, "--unmatched-steps", "drop"], capsys, str(pairs), *needles)


@pytest.mark.parametrize(
    "option, needles",
    [
        (["--length-scale", "1e300"], ["atoms.dump", "radius", "e+296 m"]),
        (["--length-scale", "1e-300"], ["atoms.dump", "radius", "e-304 m"]),
        (["--force-scale", "1e300"], ["pairs.dump", "force 5.370943915e+300 N"]),
    ],
)
def test_lammps_absurd_unit_factors_are_refused(tmp_path, capsys, option, needles):
    argv = ["convert", tmp_path / "o.gsd", "--lammps"]
    argv += [LAMMPS / "atoms.dump", LAMMPS / "pairs.dump", *option]
    _fails(argv, capsys, *needles)


def test_yade_absurd_normal_force_is_refused(tmp_path, capsys):
    text = (YADE / "start-intrs-00000000.vtk").read_text()
    head, sep, rest = text.partition("VECTORS normalForce double\n")
    first, nl, tail = rest.partition("\n")
    bad = tmp_path / "intrs.vtk"
    bad.write_text(head + sep + " ".join(["-1e300", *first.split()[1:]]) + nl + tail)
    argv = ["convert", tmp_path / "o.gsd", "--from", "yade"]
    argv += [YADE / "start-spheres-00000000.vtk", bad, YADE / "start-periCell-00000001.vtk"]
    _fails(argv, capsys, str(bad), "normalForce", "-1e+300")


def _pegs(tmp_path, edit):
    from scipy.io import loadmat, savemat

    pres = loadmat(PEGS, squeeze_me=False)["pres"]
    edit(pres.ravel())
    out = tmp_path / "edited_solved.mat"
    savemat(out, {"pres": pres})
    return out


def _set_x(value):
    def edit(p):
        p[3]["x"] = np.array([[value]])

    return edit


def _big_force(p):
    f = p[4]["forces"].astype(float)
    f.ravel()[0] = 1e300
    p[4]["forces"] = f


@pytest.mark.parametrize(
    "edit, needles",
    [
        (_set_x(np.nan), ["disc 4", "field x = nan"]),
        (_set_x(1e300), ["disc 4", "1e+300"]),
        (_big_force, ["disc 5", "forces entry 1e+300 N"]),
    ],
)
def test_pegs_absurd_values_are_refused(tmp_path, capsys, edit, needles):
    f = _pegs(tmp_path, edit)
    _fails(["convert", tmp_path / "o.gsd", "--from", "pegs", f], capsys, str(f), *needles)


# -- analyze network on a frame with absurd forces ----------------------------------------------
def test_analyze_network_refuses_absurd_forces_instead_of_printing_inf(tmp_path, capsys):
    import forcenet
    from forcenet.core.contacts import ContactSet
    from forcenet.io.gsd import write_trajectory

    with forcenet.open(ISO) as t:
        s = t[-1]
    fn = s.contacts.fn.copy()
    fn[0] = 1e300
    f = tmp_path / "huge.gsd"
    write_trajectory(f, [s.with_(contacts=ContactSet(**{**s.contacts.arrays(), "fn": fn}))])
    for extra in ([], ["--path"]):
        err = _fails(["analyze", "network", f, *extra], capsys, str(f), "frame 0", "fn 1e+300 N")
        assert "inf" not in err
