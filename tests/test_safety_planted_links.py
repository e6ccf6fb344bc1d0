"""Cleanup never follows a link out of the output directory, never removes what it did
not create: symbolic links planted at every name a report's output set uses.

The names: the visible files (``report.md``, ``report.json``, ``report.html``, the
figures, the pooled ``ensemble.*`` and ``forest_*.png``), a figure name pointing at a
directory, forcenet's bookkeeping (``.current``, ``.sets``, a dead process's generation
in ``.sets``, its temporary links ``.<name>.<pid>-<random>.link.tmp``), the lock file
``.forcenet.lock`` and ``reproduce``'s ledger and its old fixed temporary name. Every
link points into ``precious/`` beside the output, which holds an unrelated
``thesis.tex``; after each ``--force`` run ``precious/`` is byte for byte what it was.
A planted ``.current``, ``.sets`` or lock file is refused (exit 2, one line naming it);
links at the visible names are replaced by the report's own (what they pointed to stays).
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest

os.environ.setdefault("MPLBACKEND", "Agg")

from forcenet.cli import main  # noqa: E402
from forcenet.io.gsd import write_trajectory  # noqa: E402
from forcenet.io.synthetic import make_packing, make_scaled_trajectory, scaled_sequence  # noqa: E402

pytestmark = pytest.mark.skipif(not hasattr(os, "symlink"), reason="needs symbolic links")

DEAD_PID = 2**22 + 12345  # above Linux's pid_max default: never a live process
FIGURES = ("fig2_hydrostatic_growth.png", "tails.png", "states.png", "force_network.png")


def make_precious(root: Path) -> Path:
    p = root / "precious"
    (p / "figs").mkdir(parents=True)
    (p / "thesis.tex").write_text("\\chapter{Years of work}\n")
    (p / "report.md").write_text("my own notes\n")
    (p / "report.json").write_text('{"mine": 1}\n')
    (p / "figs" / "plot.png").write_bytes(b"\x89PNG mine")
    (p / f"{DEAD_PID}-1-abcd").mkdir()
    (p / f"{DEAD_PID}-1-abcd" / "keep.txt").write_text("keep")
    return p


def tree(root: Path) -> dict:
    """Every entry under ``root``: kind and content (or link text)."""
    out = {}
    for dirpath, dirnames, filenames in os.walk(root):
        for n in dirnames + filenames:
            p = Path(dirpath) / n
            rel = str(p.relative_to(root))
            if p.is_symlink():
                out[rel] = ("link", os.readlink(p))
            elif p.is_dir():
                out[rel] = ("dir", None)
            else:
                out[rel] = ("file", p.read_bytes())
    return out


def plant_visible(out: Path, names) -> None:
    """Links at the visible names of the set, into precious/ (one at a directory)."""
    out.mkdir(exist_ok=True)
    for n in names:
        target = "../precious/figs" if n == "tails.png" else f"../precious/{n}"
        os.symlink(target, out / n)


def plant_staging(out: Path) -> None:
    """Links at the names of a dead process's staging and commit, into precious/."""
    (out / ".sets").mkdir(exist_ok=True)
    os.symlink(f"../../precious/{DEAD_PID}-1-abcd", out / ".sets" / f"{DEAD_PID}-2-efgh")
    os.symlink("../precious/thesis.tex", out / f".report.md.{DEAD_PID}-0a0b0c0d.link.tmp")
    os.symlink("../precious/figs", out / f".symlink-probe.{DEAD_PID}")
    os.symlink("../precious/figs", out / ".report-tmp-old")


@pytest.fixture
def traj(tmp_path):
    p = tmp_path / "in.gsd"
    write_trajectory(p, make_scaled_trajectory([10.0, 200.0, 210.0, 400.0], n=120, seed=2))
    return p


def report(traj, out, *extra):
    return main(["report", str(traj), "--out", str(out), "--no-compare", "--quiet", *extra])


def one_line(capsys) -> str:
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("forcenet: error: "), err
    return err[0]


# -- report --force ---------------------------------------------------------------------
def test_d2_current_link_out_of_the_directory_is_refused(tmp_path, traj, capsys):
    """Issue D2: `.current -> ../precious` with report.md / report.json links into it;
    `report --force` deleted the whole precious/ directory. Now: exit 2, one line naming
    .current and its target, before the computation; nothing changed anywhere."""
    precious = make_precious(tmp_path)
    out = tmp_path / "d6"
    out.mkdir()
    os.symlink("../precious", out / ".current")
    os.symlink(".current/report.md", out / "report.md")
    os.symlink(".current/report.json", out / "report.json")
    before, out_before = tree(precious), tree(out)
    assert report(traj, out, "--force", "--no-figures") == 2
    msg = one_line(capsys)
    assert f"{out}/.current is a symbolic link to ../precious" in msg and "refusing" in msg
    assert tree(precious) == before and tree(out) == out_before


def test_sets_link_is_refused(tmp_path, traj, capsys):
    precious = make_precious(tmp_path)
    out = tmp_path / "d7"
    out.mkdir()
    os.symlink("../precious", out / ".sets")
    before = tree(precious)
    assert report(traj, out, "--force", "--no-figures") == 2
    assert f"{out}/.sets is a symbolic link to ../precious" in one_line(capsys)
    assert tree(precious) == before and sorted(os.listdir(out)) == [".sets"]


def test_current_into_a_linked_generation_is_refused(tmp_path, traj, capsys):
    """`.current -> .sets/G` where G itself links out: not one of ours."""
    precious = make_precious(tmp_path)
    out = tmp_path / "d8"
    (out / ".sets").mkdir(parents=True)
    os.symlink(f"../../precious/{DEAD_PID}-1-abcd", out / ".sets" / "1-2-x")
    os.symlink(".sets/1-2-x", out / ".current")
    before = tree(precious)
    assert report(traj, out, "--force", "--no-figures") == 2
    assert ".current is a symbolic link to .sets/1-2-x" in one_line(capsys)
    assert tree(precious) == before


def test_lock_file_link_is_refused_and_its_target_kept(tmp_path, traj, capsys):
    """`.forcenet.lock -> ../precious/thesis.tex`: the lock would have emptied it."""
    precious = make_precious(tmp_path)
    out = tmp_path / "d9"
    out.mkdir()
    os.symlink("../precious/thesis.tex", out / ".forcenet.lock")
    before = tree(precious)
    assert report(traj, out, "--force", "--no-figures") == 2
    msg = one_line(capsys)
    assert f"{out}/.forcenet.lock is a symbolic link" in msg, msg
    assert tree(precious) == before


def test_every_visible_and_staging_name_planted_report_force(tmp_path, traj):
    """Links at report.md/json/html, the figures (tails.png at a directory) and at a
    dead process's staging names: `report --force` writes its set, replaces only the
    links at its visible names, leaves precious/ and the foreign links alone."""
    precious = make_precious(tmp_path)
    out = tmp_path / "d10"
    visible = ("report.md", "report.json", "report.html", *FIGURES)
    plant_visible(out, visible)
    plant_staging(out)
    before = tree(precious)
    staged_links = {
        n: os.readlink(out / n)
        for n in (f".report.md.{DEAD_PID}-0a0b0c0d.link.tmp", f".symlink-probe.{DEAD_PID}")
    }
    assert report(traj, out, "--force", "--html") == 0
    assert tree(precious) == before
    for n in visible:  # the report's own links now, resolving inside out/.sets
        assert os.readlink(out / n) == f".current/{n}"
        assert (out / n).resolve().is_relative_to(out.resolve() / ".sets")
    assert json.loads((out / "report.json").read_text())["schema"].startswith("forcenet-report")
    for n, target in staged_links.items():  # not ours: left as they were
        assert os.readlink(out / n) == target
    assert os.readlink(out / ".sets" / f"{DEAD_PID}-2-efgh").endswith(f"{DEAD_PID}-1-abcd")
    assert os.readlink(out / ".report-tmp-old") == "../precious/figs"
    # and again over our own report, with a dead generation's real folder to sweep
    (out / ".sets" / f"{DEAD_PID}-9-dead").mkdir()
    assert report(traj, out, "--force", "--no-figures") == 0
    assert not (out / ".sets" / f"{DEAD_PID}-9-dead").exists()
    assert tree(precious) == before
    assert not os.path.lexists(out / "tails.png")  # the new set has no figures


def test_a_directory_at_a_visible_name_is_refused(tmp_path, traj, capsys):
    out = tmp_path / "d11"
    (out / "report.md").mkdir(parents=True)
    (out / "report.md" / "mine.txt").write_text("mine")
    assert report(traj, out, "--force", "--no-figures") == 2
    assert f"{out}/report.md is a directory" in one_line(capsys)
    assert (out / "report.md" / "mine.txt").read_text() == "mine"


def test_file_lock_link_is_refused_by_convert(tmp_path, capsys):
    """`cc.gsd.lock -> precious/thesis.tex`: a single-file output's lock, not followed."""
    precious = make_precious(tmp_path)
    r = main(
        [
            "export",
            str(Path(__file__).parents[1] / "data" / "quick-hydrostatic.gsd"),
            "--csv",
            str(tmp_path / "c"),
        ]
    )
    assert r == 0
    capsys.readouterr()
    os.symlink("precious/thesis.tex", tmp_path / "cc.gsd.lock")
    before = tree(precious)
    assert main(["convert", str(tmp_path / "cc.gsd"), "--csv", str(tmp_path / "c")]) == 2
    assert "cc.gsd.lock is a symbolic link" in one_line(capsys)
    assert tree(precious) == before and not (tmp_path / "cc.gsd").exists()


# -- reproduce --force ------------------------------------------------------------------
def _fake_simulate(preset, seed, path, progress, threads, force=False):
    if preset.endswith("hydrostatic"):
        frames = make_scaled_trajectory([10.0, 200.0, 210.0, 400.0], n=150, seed=seed)
    else:
        s = make_packing(150, seed=seed, pressure=1000.0)
        frames = scaled_sequence(
            s, [(1000.0, 1000.0), (950.0, 1050.0), (900.0, 1100.0)], noise=0.03, rng=seed
        )
    write_trajectory(path, frames)
    return {}


def test_every_name_planted_reproduce_force(tmp_path, monkeypatch):
    """`reproduce --force` over links at its report names, its trajectories, its ledger
    and the ledger's old fixed temporary name `reproduce.json.tmp` (written through
    before): precious/ stays byte for byte, the outputs are forcenet's own files."""
    from forcenet.workflows import reproduce as RP

    monkeypatch.setattr(RP, "_simulate", _fake_simulate)
    precious = make_precious(tmp_path)
    out = tmp_path / "rp"
    names = ("report.md", "report.json", "report.html")
    plant_visible(out, names)
    plant_staging(out)
    for n in ("reproduce.json", "reproduce.json.tmp", "quick-hydrostatic.gsd"):
        os.symlink("../precious/thesis.tex", out / n)
    before = tree(precious)
    RP.reproduce(
        "quick",
        out,
        progress=False,
        force=True,
        echo=None,
        report_options={"compare": False, "figures": False, "mesoscale": False},
    )
    assert tree(precious) == before
    assert json.loads((out / "reproduce.json").read_text())["report_written"] is True
    assert not (out / "reproduce.json").is_symlink()
    assert not (out / "quick-hydrostatic.gsd").is_symlink()
    for n in ("report.md", "report.json"):
        assert os.readlink(out / n) == f".current/{n}"


def test_reproduce_refuses_a_planted_current(tmp_path, monkeypatch, capsys):
    from forcenet.workflows import reproduce as RP

    calls = []
    monkeypatch.setattr(RP, "_simulate", lambda *a, **k: calls.append(a))
    precious = make_precious(tmp_path)
    out = tmp_path / "rp2"
    out.mkdir()
    os.symlink("../precious", out / ".current")
    before = tree(precious)
    assert main(["reproduce", "--out", str(out), "--force", "--no-progress"]) == 2
    assert ".current is a symbolic link to ../precious" in one_line(capsys)
    assert tree(precious) == before and calls == []


# -- ensemble report --force ------------------------------------------------------------
@pytest.fixture
def ensemble_dir(tmp_path):
    d = tmp_path / "ens"
    d.mkdir()
    member = {"preset": "quick-hydrostatic", "n": 120, "overrides": {}}
    for seed in (1, 2):
        write_trajectory(
            d / f"m{seed}.gsd",
            make_scaled_trajectory([10.0, 200.0, 210.0, 400.0], n=120, seed=seed),
        )
        (d / f"m{seed}.done.json").write_text(json.dumps({"frames": 4, "member": member}))
    return d


def test_every_name_planted_ensemble_report_force(tmp_path, ensemble_dir, capsys):
    precious = make_precious(tmp_path)
    out = tmp_path / "er"
    names = ("report.md", "report.json", "ensemble.md", "ensemble.json")
    plant_visible(out, names)
    plant_staging(out)
    os.symlink("../precious/figs/plot.png", out / "forest_hydrostatic_growth.png")
    before = tree(precious)
    args = ["ensemble", "report", str(ensemble_dir), "--out", str(out), "--no-progress"]
    assert main([*args, "--force"]) == 0, capsys.readouterr().err
    assert tree(precious) == before
    for n in names:
        assert os.readlink(out / n) == f".current/{n}"
    assert json.loads((out / "ensemble.json").read_text())["schema"] == "forcenet-ensemble/1"
    forest = sorted(p.name for p in out.glob("forest_*.png"))
    assert "forest_hydrostatic_growth.png" in forest  # the pooled figures: the set's own
    assert all(os.readlink(out / n) == f".current/{n}" for n in forest)
    # a planted .current: refused before any member is read
    os.replace(out / ".current", out / "cur-saved")
    os.symlink("../precious", out / ".current")
    capsys.readouterr()
    assert main([*args, "--force"]) == 2
    assert ".current is a symbolic link to ../precious" in one_line(capsys)
    assert tree(precious) == before
