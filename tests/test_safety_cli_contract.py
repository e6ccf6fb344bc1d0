"""Command-line contract of report, analyze, export and convert (audit items 1-8).

Bad input is one line on stderr naming the value and what was expected, exit status 2,
before anything is computed or written; nothing the user has is replaced without
``--force`` (and special files never); failed writes leave nothing half-written.
"""

import json
import os
import resource
import shutil
import signal
import stat
import subprocess
import sys
import time
from pathlib import Path

import pytest

from forcenet.cli import main
from forcenet.io.gsd import write_trajectory
from forcenet.io.synthetic import make_scaled_trajectory

DATA = Path(__file__).parent.parent / "data"
HYD = DATA / "quick-hydrostatic.gsd"
ISO = DATA / "quick-isobaric.gsd"
LAMMPS = Path(__file__).parent / "reference" / "lammps"
F = [sys.executable, "-m", "forcenet"]


@pytest.fixture(scope="module")
def traj(tmp_path_factory):
    p = tmp_path_factory.mktemp("contract") / "t.gsd"
    write_trajectory(p, make_scaled_trajectory([100.0, 200.0, 210.0, 300.0], n=40, seed=1))
    return p


@pytest.fixture(scope="module")
def csvdir(tmp_path_factory):
    d = tmp_path_factory.mktemp("contract_csv") / "frame"
    assert main(["export", str(HYD), "--frame", "2", "--csv", str(d)]) == 0
    return d


def _err(argv, capsys, rc=2):
    """Run the CLI; assert exit status ``rc`` and one error line; return that line."""
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    lines = [ln for ln in err.splitlines() if not ln.startswith("forcenet: warning:")]
    assert code == rc, (out, err)
    assert len(lines) == 1 and lines[0].startswith("forcenet: error: "), err
    assert "Traceback" not in err and "Errno" not in err and "np.float64" not in err, err
    return lines[0]


def _dead_pid() -> int:
    p = subprocess.Popen([sys.executable, "-c", "pass"])
    p.wait()
    return p.pid


# -- the figure format is checked before anything is computed ---------------------------
@pytest.mark.parametrize("analysis", ["tails", "growth", "attachment"])
def test_bad_plot_format_refused_before_json_is_written(analysis, traj, tmp_path, capsys):
    js, png = tmp_path / "a.json", tmp_path / "x.txt"
    line = _err(["analyze", analysis, traj, "--json", js, "--plot", png], capsys)
    assert "--plot" in line and "x.txt" in line and ".png" in line and ".pdf" in line
    assert not js.exists() and sorted(os.listdir(tmp_path)) == []


def test_plot_without_extension_names_the_users_path(traj, tmp_path, capsys):
    line = _err(["analyze", "tails", traj, "--plot", tmp_path / "noext"], capsys)
    assert "noext" in line and "no file extension" in line and ".png" in line
    assert "tmp" not in line.split("noext")[-1]  # not the temporary file's suffix
    assert os.listdir(tmp_path) == []


def test_plot_with_a_known_format_still_works(traj, tmp_path, capsys):
    assert main(["analyze", "tails", str(traj), "--plot", str(tmp_path / "f.PDF")]) == 0
    assert (tmp_path / "f.PDF").read_bytes().startswith(b"%PDF")


# -- any file the report would replace counts; a failed report leaves nothing ------------
def test_report_does_not_replace_a_users_report_md(traj, tmp_path, capsys):
    d = tmp_path / "r7"
    d.mkdir()
    (d / "report.md").write_text("x\n")
    line = _err(["report", traj, "--out", d, "--quiet", "--no-compare", "--no-figures"], capsys)
    assert "report.md" in line and "--force" in line
    assert (d / "report.md").read_text() == "x\n" and sorted(os.listdir(d)) == ["report.md"]


def test_report_does_not_replace_a_users_figure(traj, tmp_path, capsys):
    d = tmp_path / "rf"
    d.mkdir()
    (d / "tails.png").write_text("mine\n")
    line = _err(["report", traj, "--out", d, "--quiet", "--no-compare"], capsys)
    assert "tails.png" in line and "--force" in line
    assert (d / "tails.png").read_text() == "mine\n" and sorted(os.listdir(d)) == ["tails.png"]
    # with --force it is replaced (the user asked for it)
    assert main(["report", str(traj), "--out", str(d), "--quiet", "--no-compare", "--force"]) == 0
    assert (d / "tails.png").read_bytes().startswith(b"\x89PNG")


def test_html_name_counts_too(traj, tmp_path, capsys):
    d = tmp_path / "rh"
    d.mkdir()
    (d / "report.html").write_text("mine")
    argv = ["report", traj, "--out", d, "--html", "--quiet", "--no-compare", "--no-figures"]
    assert "report.html" in _err(argv, capsys)
    assert (d / "report.html").read_text() == "mine"


def test_failed_report_leaves_no_empty_sets_folder(traj, tmp_path):
    limit = 100 * 1024  # ulimit -f 100
    for d, existed in ((tmp_path / "fzr", False), (tmp_path / "keep", True)):
        if existed:
            d.mkdir()
            (d / "notes.txt").write_text("mine")
        r = subprocess.run(
            [*F, "report", str(traj), "--out", str(d), "--no-compare", "--quiet"],
            capture_output=True,
            text=True,
            preexec_fn=lambda: resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit)),
        )
        assert r.returncode == 2 and "file too large" in r.stderr, r.stderr
        if existed:
            assert sorted(os.listdir(d)) == ["notes.txt"]
        else:
            assert not d.exists(), sorted(os.listdir(d))


def test_staged_dir_discard_tidies_up(tmp_path):
    from forcenet._safeio import StagedDir

    with pytest.raises(RuntimeError):
        with StagedDir(tmp_path / "new") as st:
            (st.dir / "a.txt").write_text("x")
            raise RuntimeError("boom")
    assert not (tmp_path / "new").exists()
    with StagedDir(tmp_path / "done") as st:  # a committed set stays as it was
        (st.dir / "a.txt").write_text("x")
        st.commit()
    with pytest.raises(RuntimeError):
        with StagedDir(tmp_path / "done") as st:
            raise RuntimeError("boom")
    assert (tmp_path / "done" / "a.txt").read_text() == "x"
    assert len(os.listdir(tmp_path / "done" / ".sets")) == 1


# -- special files are never replaced, not even with --force ----------------------------
@pytest.mark.parametrize("analysis", ["tails", "network"])
def test_force_does_not_replace_a_fifo(analysis, traj, tmp_path, capsys):
    ff = tmp_path / "ff"
    os.mkfifo(ff)
    line = _err(["analyze", analysis, traj, "--json", ff, "--force"], capsys)
    assert "--json" in line and "ff" in line and "FIFO" in line and "regular file" in line
    assert stat.S_ISFIFO(os.lstat(ff).st_mode)


def test_check_output_refuses_special_files(tmp_path):
    import socket

    from forcenet._safeio import check_output
    from forcenet.errors import FileFormatError

    with pytest.raises(FileFormatError, match="character device"):
        check_output("/dev/null", force=True, option="--json")
    sock = tmp_path / "s"
    s = socket.socket(socket.AF_UNIX)
    try:
        s.bind(str(sock))
        with pytest.raises(FileFormatError, match="socket"):
            check_output(sock, force=True)
    finally:
        s.close()
    link = tmp_path / "link"
    os.mkfifo(tmp_path / "fifo")
    link.symlink_to(tmp_path / "fifo")
    with pytest.raises(FileFormatError, match="FIFO"):
        check_output(link, force=True)
    (tmp_path / "plain").write_text("x")  # a regular file is still replaceable
    assert check_output(tmp_path / "plain", force=True) == str(tmp_path / "plain")


# -- --ref-p refused instead of snapped, --seed validated up front ----------------------
def test_report_ref_p_far_from_every_frame_is_refused(tmp_path, capsys):
    line = _err(["report", HYD, "--out", tmp_path / "r", "--ref-p", "1e9"], capsys)
    assert "--ref-p 1e+09 N/m is outside" in line and "quick-hydrostatic.gsd" in line
    line = _err(["report", HYD, "--out", tmp_path / "r", "--ref-p", "150"], capsys)
    assert "--ref-p 150 N/m is not near" in line
    assert "got nan" in _err(["report", HYD, "--out", tmp_path / "r", "--ref-p", "nan"], capsys)
    assert not (tmp_path / "r").exists()


def test_report_ref_p_in_a_directory_names_the_file(traj, tmp_path, capsys):
    d = tmp_path / "runs"
    d.mkdir()
    shutil.copy(traj, d / "a.gsd")
    shutil.copy(ISO, d / "iso.gsd")  # every frame at 1000 N/m
    line = _err(["report", d, "--out", tmp_path / "r", "--ref-p", "200"], capsys)
    assert "iso.gsd" in line and "--ref-p 200" in line


def test_report_ref_p_near_a_frame_is_used(traj, tmp_path, capsys):
    out = tmp_path / "r"
    argv = ["report", traj, "--out", out, "--ref-p", "205", "--no-compare", "--no-figures"]
    assert main([*map(str, argv), "--quiet"]) == 0
    assert (out / "report.json").is_file()


@pytest.mark.parametrize(
    "argv",
    [
        ["report", "{traj}", "--out", "{tmp}/r", "--seed", "-1"],
        ["analyze", "tails", "{traj}", "--seed", "-1"],
        ["analyze", "network", "{traj}", "--seed", "-1"],
    ],
    ids=["report", "tails", "network"],
)
def test_negative_seed_names_the_option(argv, traj, tmp_path, capsys):
    line = _err([a.format(traj=traj, tmp=tmp_path) for a in argv], capsys)
    assert "--seed must be an integer >= 0, got -1" in line
    assert not (tmp_path / "r").exists()


# -- staging folders of killed exports are removed by the next run ----------------------
def test_export_removes_the_staging_folder_of_a_dead_writer(traj, tmp_path, capsys):
    dead = tmp_path / f".kx.{_dead_pid()}.abcd1234.tmp"
    dead.mkdir()
    (dead / "particles.csv").write_text("half")
    live = tmp_path / f".kx.{os.getpid()}.live0000.tmp"  # a running writer's: kept
    live.mkdir()
    other = tmp_path / ".forcenet-probe-keep"  # not a staging folder of kx: kept
    other.mkdir()
    assert main(["export", str(traj), "--csv", str(tmp_path / "kx")]) == 0
    assert not dead.exists() and live.exists() and other.exists()
    assert (tmp_path / "kx" / "frame.json").is_file()


def test_sigkilled_export_leftover_is_removed(tmp_path):
    p = subprocess.Popen(
        [*F, "export", str(ISO), "--csv", "kx"],
        cwd=tmp_path,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    staged = []
    deadline = time.time() + 30
    while time.time() < deadline and p.poll() is None:
        # the staging folder (the transient writability probe, .forcenet-probe-*, made
        # and removed before staging starts, is not it: polling could see it first)
        staged = [
            n
            for n in os.listdir(tmp_path)
            if n.startswith(".") and not n.startswith(".forcenet-probe-")
        ]
        if staged:
            break
        time.sleep(0.005)
    if p.poll() is not None:
        pytest.skip("the export finished before it could be killed")
    os.kill(p.pid, signal.SIGKILL)
    if p.wait() != -signal.SIGKILL:
        pytest.skip("the export finished before the kill arrived")
    assert staged and staged[0].startswith(f".kx.{p.pid}."), staged
    assert [n for n in os.listdir(tmp_path) if n.startswith(".")]  # the kill left it
    r = subprocess.run([*F, "export", str(ISO), "--csv", "kx", "--force"], cwd=tmp_path)
    assert r.returncode == 0
    assert [n for n in os.listdir(tmp_path) if n.startswith(".")] == []


# -- write errors name the option and the file ------------------------------------------
def test_export_empty_csv_path(traj, capsys):
    line = _err(["export", traj, "--csv", ""], capsys)
    assert "--csv must name a directory, got an empty path" in line


def test_export_file_size_limit_names_out_and_file(tmp_path):
    limit = 100 * 1024
    r = subprocess.run(
        [*F, "export", str(ISO), "--out", "kx"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        preexec_fn=lambda: resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit)),
    )
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "Errno" not in r.stderr, r.stderr
    assert lines[0].startswith("forcenet: error: --out kx: kx/") and "file too large" in lines[0]
    assert sorted(os.listdir(tmp_path)) == []  # no kx, no staging folder, no lock


def test_export_disk_full_names_csv_and_file(traj, tmp_path, capsys, monkeypatch):
    import errno

    import forcenet.io.csv as fcsv

    real = fcsv.csv.writer

    class Full:
        def __init__(self, fh):
            self.w = real(fh)

        def writerow(self, row):
            if row and row[0] == 3:
                raise OSError(errno.ENOSPC, "No space left on device")
            return self.w.writerow(row)

    monkeypatch.setattr(fcsv.csv, "writer", Full)
    line = _err(["export", traj, "--csv", tmp_path / "kx"], capsys)
    assert "--csv" in line and "kx/particles.csv: write failed: no space left on device" in line
    assert sorted(os.listdir(tmp_path)) == []


# -- convert validates what applies and refuses what does not ---------------------------
CONVERT_CSV = [
    (["--friction", "-1"], "--friction -1 does not apply to --csv"),
    (["--friction", "nan"], "--friction nan does not apply"),
    (["--length-scale", "-1"], "--length-scale -1 does not apply"),
    (["--param", "E=abc"], "--param E=abc does not apply"),
    (["--param", "foo"], "--param foo"),
    (["--pair-columns", "a,b"], "--pair-columns a,b"),
    (["--timestep", "-1"], "--timestep -1"),
    (["--force-scale", "2"], "--force-scale 2"),
    (["--attractive", "drop"], "--attractive drop"),
    (["--box", "nan", "1"], "--box nan 1: expected finite lengths"),
    (["--box", "1", "-2"], "--box 1 -2"),
    (["--box", "1"], "--box takes Lx Ly [xy], got 1 value(s)"),
]


@pytest.mark.parametrize("extra, expect", CONVERT_CSV, ids=[" ".join(e) for e, _ in CONVERT_CSV])
def test_convert_csv_options(extra, expect, csvdir, tmp_path, capsys):
    line = _err(["convert", tmp_path / "o.gsd", "--csv", csvdir, *extra], capsys)
    assert expect in line, line
    assert not (tmp_path / "o.gsd").exists()


CONVERT_LAMMPS = [
    (["--param", "E=1"], "--param E=1 does not apply to --lammps"),
    (["--box", "1", "1"], "--box 1 1 does not apply"),
    (["--timestep", "-1"], "--timestep must be a finite number > 0, got -1"),
    (["--timestep", "nan"], "got nan"),
    (["--friction", "-1"], "--friction must be a finite number >= 0, got -1"),
    (["--friction", "nan"], "--friction must be a finite number >= 0, got nan"),
    (["--length-scale", "0"], "--length-scale must be a finite number > 0, got 0"),
    (["--time-scale", "inf"], "--time-scale must be a finite number > 0, got inf"),
    (["--pair-columns", "a,b"], "--pair-columns 'a,b'"),
]


@pytest.mark.parametrize(
    "extra, expect", CONVERT_LAMMPS, ids=[" ".join(e) for e, _ in CONVERT_LAMMPS]
)
def test_convert_lammps_options(extra, expect, tmp_path, capsys):
    argv = ["convert", tmp_path / "o.gsd", "--lammps", LAMMPS / "atoms.dump", LAMMPS / "pairs.dump"]
    assert expect in _err([*argv, *extra], capsys)
    assert not (tmp_path / "o.gsd").exists()


def test_convert_pegs_param_values(tmp_path, capsys):
    argv = ["convert", tmp_path / "o.gsd", "--from", "pegs", tmp_path / "x.mat"]
    assert "--param E=abc: expected KEY=NUMBER" in _err([*argv, "--param", "E=abc"], capsys)
    assert "--param E=nan: expected a finite number" in _err([*argv, "--param", "E=nan"], capsys)
    assert "--param expects KEY=NUMBER, got 'foo'" in _err([*argv, "--param", "foo"], capsys)
    assert "--friction 0.5 does not apply to --from pegs" in _err(
        [*argv, "--friction", "0.5"], capsys
    )


def test_convert_out_after_sources_explains_the_order(csvdir, tmp_path, capsys):
    line = _err(["convert", "--csv", csvdir, tmp_path / "o.gsd"], capsys)
    assert "OUT.gsd is missing: give it before the sources" in line and "--csv DIR" in line


def test_convert_valid_options_still_work(csvdir, tmp_path, capsys):
    import forcenet

    argv = [str(a) for a in ("convert", tmp_path / "c.gsd", "--csv", csvdir, csvdir)]
    assert main(argv) == 0
    argv = ["convert", tmp_path / "l.gsd", "--lammps", LAMMPS / "atoms.dump", LAMMPS / "pairs.dump"]
    assert main([*map(str, argv), "--timestep", "0.001", "--friction", "0.5"]) == 0
    with forcenet.open(tmp_path / "l.gsd") as t:
        assert all(s.time >= 0 for s in t)


# -- the smaller messages ---------------------------------------------------------------
def test_xmin_message_agrees_with_the_check(traj, capsys):
    line = _err(["analyze", "tails", traj, "--xmin", "0"], capsys)
    assert "--xmin must be a finite number > 0 or 'ks', got '0'" in line


def _edit_contacts(src, dst, row, column, value):
    shutil.copytree(src, dst)
    lines = (dst / "contacts.csv").read_text().splitlines()
    header = lines[0].split(",")
    cells = lines[row].split(",")
    cells[header.index(column)] = value if value != "same" else cells[header.index("i")]
    lines[row] = ",".join(cells)
    (dst / "contacts.csv").write_text("\n".join(lines) + "\n")
    return dst


@pytest.mark.parametrize(
    "column, value, expect",
    [
        ("fn", "nan", "contacts.csv:6: column fn holds the non-finite value nan"),
        ("ft", "inf", "contacts.csv:6: column ft holds the non-finite value inf"),
        ("j", "same", "contacts.csv:6: contact pairs particle"),
        ("j", "1000", "contacts.csv:6: j = 1000 is not a particle id; expected 0..999"),
        ("i", "-1", "contacts.csv:6: i = -1 is not a particle id"),
    ],
)
def test_csv_contact_errors_name_file_and_row(
    column, value, expect, csvdir, tmp_path, capsys
):
    d = _edit_contacts(csvdir, tmp_path / "bad", 5, column, value)
    line = _err(["convert", tmp_path / "o.gsd", "--csv", d], capsys)
    assert str(d) in line and expect in line, line


def test_export_non_empty_dir_names_force(traj, tmp_path, capsys):
    d = tmp_path / "kx"
    d.mkdir()
    (d / "mine.txt").write_text("x")
    line = _err(["export", traj, "--csv", d], capsys)
    assert "--csv" in line and "--force" in line and "overwrite=True" not in line


def test_convert_csv_without_frame_json_names_box(csvdir, tmp_path, capsys):
    d = tmp_path / "nobox"
    shutil.copytree(csvdir, d)
    (d / "frame.json").unlink()
    line = _err(["convert", tmp_path / "o.gsd", "--csv", d], capsys)
    assert "--box Lx Ly" in line and "box=(" not in line
    box = json.loads((csvdir / "frame.json").read_text())["box"]
    argv = ["convert", tmp_path / "o.gsd", "--csv", d, "--box", box["Lx"], box["Ly"], box["xy"]]
    assert main([str(a) for a in argv]) == 0


def test_collapse_message_has_plain_numbers(capsys):
    line = _err(["analyze", "growth", HYD, "--test", "collapse", "--to", "1"], capsys)
    assert "no spread" in line and "np." not in line


@pytest.mark.parametrize(
    "opt, value, expect",
    [
        ("--start", "-100", "--start -100 out of range for 4 frame(s)"),
        ("--stop", "100", "--stop 100 out of range for 4 frame(s)"),
        ("--start", "4", "--start 4 out of range"),
    ],
)
def test_attachment_refuses_out_of_range_frames(opt, value, expect, traj, capsys):
    assert expect in _err(["analyze", "attachment", traj, opt, value], capsys)
