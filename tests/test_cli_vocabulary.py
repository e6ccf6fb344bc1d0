"""One CLI vocabulary: one meaning per option (docs/cli.md), deprecated spellings with a
warning, did-you-mean, a quiet exit on a closed pipe, presets listed with their run
times, progress that does not look hung, a sensible default pair for `analyze growth`,
and plain HOOMD GSD files brought in by `convert --from hoomd`."""

import argparse
import io
import json
import re
import subprocess
import sys
import time
from pathlib import Path

import gsd.hoomd
import numpy as np
import pytest

import forcenet
from forcenet.cli import build_parser, main
from forcenet.io.gsd import write_trajectory
from forcenet.io.synthetic import make_scaled_trajectory

ROOT = Path(__file__).resolve().parents[1]
QH = ROOT / "data" / "quick-hydrostatic.gsd"


@pytest.fixture(scope="module")
def traj(tmp_path_factory):
    path = tmp_path_factory.mktemp("voc") / "run.gsd"
    write_trajectory(path, make_scaled_trajectory([500.0, 600.0, 800.0], n=60, seed=3))
    return path


def run(argv, capsys):
    rc = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return rc, out, err


def usage_error(argv, capsys):
    """argparse's usage errors exit through SystemExit(2)."""
    with pytest.raises(SystemExit) as exc:
        main([str(a) for a in argv])
    out, err = capsys.readouterr()
    assert exc.value.code == 2 and out == ""
    assert len(err.strip().splitlines()) == 1, err
    return err


def all_parsers():
    """(name, parser) of every command and sub-command."""
    out = []

    def walk(p, name):
        out.append((name, p))
        for a in p._actions:
            if isinstance(a, argparse._SubParsersAction):
                for n, sp in a.choices.items():
                    walk(sp, f"{name} {n}".strip())

    walk(build_parser(), "")
    return out


# --- did you mean ----------------------------------------------------------------------


@pytest.mark.parametrize(
    "argv, hint",
    [
        (["analyse", "growth", "x"], "did you mean 'analyze'?"),
        (["analyze", "growht", "x"], "did you mean 'growth'?"),
        (
            ["simulate", "--preset", "quick-hydrostatic", "--ouput", "x.gsd"],
            "did you mean '--out'?",
        ),
        (["analyze", "growth", "x", "--normal-onyl"], "did you mean '--normal-only'?"),
        (["reproduce", "--preset", "quik", "--out", "d"], "did you mean 'quick'?"),
    ],
)
def test_usage_errors_suggest_the_closest_name(argv, hint, capsys):
    assert hint in usage_error(argv, capsys)


def test_no_suggestion_for_a_word_far_from_every_name(capsys):
    err = usage_error(["zzzzqqq"], capsys)
    assert "invalid choice: 'zzzzqqq'" in err and "did you mean" not in err


def test_unknown_preset_suggests_the_closest(tmp_path, capsys):
    for argv in (
        ["simulate", "--preset", "quick-hydrostatc", "--out", tmp_path / "x.gsd"],
        ["ensemble", "run", "--preset", "quick-hydrostatc", "--seeds", "1-2", "--out", tmp_path],
    ):
        rc, out, err = run(argv, capsys)
        assert rc == 2 and "did you mean 'quick-hydrostatic'?" in err
        assert "--preset 'quick-hydrostatc' is not a preset" in err
    assert not (tmp_path / "x.gsd").exists()


# --- closed pipe, help texts -------------------------------------------------------------


def test_closed_stdout_exits_0_quietly():
    """`forcenet info --json F | head`: the reader goes away; no "[Errno 32]", exit 0."""
    proc = subprocess.Popen(
        [sys.executable, "-m", "forcenet", "info", "--json", str(QH)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        cwd=ROOT,
    )
    proc.stdout.close()  # the reader is gone before the first write
    err = proc.stderr.read().decode()
    assert proc.wait(timeout=120) == 0, err
    assert err == ""


def test_no_help_text_shows_a_doubled_percent_sign():
    for name, p in all_parsers():
        text = p.format_help()
        assert "%%" not in text, name
    assert "95% CI" in dict(all_parsers())["reproduce"].format_help().replace("\n", " ")


def test_progress_options_are_the_same_everywhere():
    """Every command with --no-progress also has --quiet (which implies it), both with help."""
    seen = 0
    for name, p in all_parsers():
        opts = {s: a for a in p._actions for s in a.option_strings}
        if "--no-progress" in opts or "--quiet" in opts:
            seen += 1
            assert {"--no-progress", "--quiet"} <= set(opts), name
            assert opts["--no-progress"].help and opts["--quiet"].help, name
    assert seen >= 7


def test_quiet_implies_no_progress(monkeypatch):
    seen = []
    monkeypatch.setattr("forcenet.cli._run", lambda a: seen.append(a.no_progress) or 0)
    assert main(["study", "report", "d", "--quiet"]) == 0
    assert main(["study", "report", "d"]) == 0
    assert seen == [True, False]


# --- presets -----------------------------------------------------------------------------


def test_simulate_help_names_every_preset():
    from forcenet.cli.simulate import PRESET_NAMES
    from sims.presets import PRESETS

    assert sorted(PRESET_NAMES) == sorted(PRESETS)
    text = re.sub(r"-\s+", "-", dict(all_parsers())["simulate"].format_help())  # wrapped at "-"
    for name in PRESETS:
        assert name in text


def test_simulate_list_describes_every_preset_with_its_measured_time(capsys):
    from sims.presets import PRESETS
    from sims.presets.table import DESCRIPTIONS, RUN_TIMES

    rc, out, _ = run(["simulate", "--list"], capsys)
    assert rc == 0
    lines = out.splitlines()
    for name in PRESETS:
        (line,) = [ln for ln in lines if ln.split()[0] == name]
        assert DESCRIPTIONS[name] in line and re.search(r"~\d+ (s|min)", line), line
        assert RUN_TIMES[name] > 0
    assert lines[-1].startswith("run times: wall time of `forcenet simulate --preset")


# --- --json: one meaning -----------------------------------------------------------------


def test_json_dash_or_bare_prints_only_json_on_stdout(traj, capsys):
    for argv in (["info", "--json", traj], ["info", traj, "--json"], ["info", traj, "--json", "-"]):
        rc, out, err = run(argv, capsys)
        assert rc == 0 and err == ""
        assert json.loads(out)["frames"] == 3
    rc, out, err = run(["analyze", "tails", traj, "--json", "-"], capsys)
    assert rc == 0 and json.loads(out)["n"] > 0  # the text summary went to stderr
    assert "tail" in err.lower() and "wrote" not in err


def test_json_path_writes_the_file_beside_the_text(traj, tmp_path, capsys):
    dest = tmp_path / "info.json"
    rc, out, err = run(["info", "--json", dest, traj], capsys)
    assert rc == 0 and "frames:  3" in out and err == ""
    assert json.loads(dest.read_text())["frames"] == 3
    rc, _, err = run(["info", "--json", dest, traj], capsys)  # never overwritten silently
    assert rc == 2 and "already exists" in err


def test_info_without_a_file_is_a_usage_error(capsys):
    assert "required: file" in usage_error(["info", "--json"], capsys)


# --- deprecated spellings ----------------------------------------------------------------


def test_export_takes_out_and_the_old_csv_with_a_warning(traj, tmp_path, capsys):
    rc, out, err = run(["export", traj, "--out", tmp_path / "a"], capsys)
    assert rc == 0 and err == "" and (tmp_path / "a" / "contacts.csv").exists()
    rc, out, err = run(["export", traj, "--csv", tmp_path / "b"], capsys)
    assert rc == 0 and (tmp_path / "b" / "contacts.csv").exists()
    assert err == "forcenet: warning: --csv DIR is deprecated; use --out DIR\n"
    assert "one of the arguments --out --csv is required" in usage_error(["export", traj], capsys)
    err = usage_error(["export", traj, "--out", tmp_path / "c", "--csv", tmp_path / "d"], capsys)
    assert "not allowed with argument" in err


def test_normal_only_is_which_normal_with_a_warning(traj, tmp_path, capsys):
    a, b = tmp_path / "a.json", tmp_path / "b.json"
    rc, _, err = run(["analyze", "tails", traj, "--which", "normal", "--json", a], capsys)
    assert rc == 0 and "deprecated" not in err
    rc, _, err = run(["analyze", "tails", traj, "--normal-only", "--json", b], capsys)
    assert rc == 0 and "--normal-only is deprecated; use --which normal" in err
    assert json.loads(a.read_text()) == json.loads(b.read_text())
    rc, _, err = run(["analyze", "tails", traj, "--normal-only", "--which", "total"], capsys)
    assert rc == 2 and "contradict" in err


def test_simulate_frame_goes_with_from_only(traj, tmp_path, capsys):
    out = tmp_path / "o.gsd"
    rc, _, err = run(
        ["simulate", "--preset", "quick-hydrostatic", "--frame", "1", "--out", out], capsys
    )
    assert rc == 2 and "--frame does not apply to --preset" in err
    base = ["simulate", "--path", "isobaric:2", "--out", out, "--no-progress"]
    rc, _, err = run([*base, "--from", f"{traj}:1", "--frame", "2"], capsys)
    assert rc == 2 and "give the frame once" in err
    rc, _, err = run([*base, "--from", traj, "--frame", "7"], capsys)
    assert rc == 2 and "frame 7 is out of range" in err
    assert not out.exists()


# --- analyze growth: the default pair ----------------------------------------------------


def test_growth_default_is_the_smallest_consecutive_increment(tmp_path, capsys):
    dest = tmp_path / "g.json"
    rc, out, err = run(["analyze", "growth", QH, "--json", dest], capsys)
    assert rc == 0, err
    first = out.splitlines()[0]
    assert first.startswith("frames 2 -> 3 (p = 200 -> 210 N/m, dp/p = 0.05): by default")
    assert "--ref/--to" in first
    doc = json.loads(dest.read_text())
    assert (doc["frames"]["ref"], doc["frames"]["to"]) == (2, 3)
    # explicit frames are used as given, with no default message
    rc, out, _ = run(["analyze", "growth", QH, "--ref", "0", "--to", "1"], capsys)
    assert rc == 0 and "by default" not in out and "frames 0 -> 1" in out
    assert "note: frames 0 -> 1 are a large increment (dp/p = 9)" in out  # the R^2 < 0 hint
    rc, out, _ = run(["analyze", "growth", QH, "--ref", "2", "--to", "3"], capsys)
    assert rc == 0 and "large increment" not in out


# --- convert --from hoomd ----------------------------------------------------------------


def hoomd_file(path, *, n=8, a=1.0, d=1.02, xy=0.0, dims=2, diameter=True, frames=1):
    """A periodic square lattice of discs of diameter d at spacing a, as gsd.hoomd writes."""
    L = n * a
    xs = (np.arange(n) + 0.5) * a - L / 2
    X, Y = np.meshgrid(xs, xs)
    pos = np.zeros((n * n, 3))
    pos[:, 0], pos[:, 1] = X.ravel() + xy * Y.ravel(), Y.ravel()
    with gsd.hoomd.open(str(path), "w") as f:
        for k in range(frames):
            fr = gsd.hoomd.Frame()
            fr.configuration.box = [L, L, 0.0 if dims == 2 else L, xy, 0, 0]
            fr.configuration.dimensions = dims
            fr.configuration.step = 100 * k
            fr.particles.N = n * n
            fr.particles.types = ["A"]
            fr.particles.typeid = np.zeros(n * n, np.uint32)
            p = pos.copy()
            if dims == 3:
                p[:, 2] = 0.25
            fr.particles.position = p
            if diameter:
                fr.particles.diameter = np.full(n * n, d * (1 + 0.01 * k))
            f.append(fr)
    return path


def test_convert_from_hoomd_contacts_from_overlaps_forces_from_the_law(tmp_path, capsys):
    src = hoomd_file(tmp_path / "h.gsd", frames=2, xy=0.1)
    out = tmp_path / "f.gsd"
    rc, text, err = run(["convert", out, "--from", "hoomd", src, "--param", "kn=1000"], capsys)
    assert rc == 0, err
    assert "wrote 2 frame(s)" in text and "contacts 128..128" in text
    with forcenet.open(out) as t:
        s0, s1 = t[0], t[1]
    c = s0.contacts
    assert len(c) == 128  # 64 discs, 4 neighbours each on the (tilted) periodic lattice
    # kn * overlap: horizontal neighbours 1 apart, the others sqrt(1 + xy^2) (the tilt)
    b = np.sqrt(1 + 0.1**2)
    fn = np.sort(c.fn)
    np.testing.assert_allclose(fn[:64], 1000 * (1.02 - b), rtol=1e-5)  # float32 positions
    np.testing.assert_allclose(fn[64:], 1000 * (1.02 - 1.0), rtol=1e-4)
    assert np.all(c.ft == 0)
    # Love-Weber over the area 64: sigma_yy from the 64 tilted contacts, fn (1/b) * 1
    assert s0.stress[1, 1] == pytest.approx(64 * 1000 * (1.02 - b) / b / 64, rel=1e-4)
    assert s1.step == 100 and s1.pressure > s0.pressure  # larger discs, more overlap
    law = s0.metadata["force_law"]
    assert law == {"kind": "linear", "kn": 1000.0, "tangential": 0.0, "contacts": "overlap"}
    assert s0.metadata["engine"] == "hoomd"


@pytest.mark.parametrize(
    "kw, args, message",
    [
        ({}, [], "--from hoomd needs --param kn=N_PER_M"),
        ({}, ["--param", "kn=-1"], "expected a stiffness > 0 N/m"),
        ({"dims": 3}, ["--param", "kn=1"], "a 3D frame"),
        ({}, ["--param", "kn=1", "--box", "1", "1"], "--box 1 1 does not apply to --from hoomd"),
    ],
)
def test_convert_from_hoomd_refusals(tmp_path, capsys, kw, args, message):
    src = hoomd_file(tmp_path / "h.gsd", **kw)
    out = tmp_path / "f.gsd"
    rc, _, err = run(["convert", out, "--from", "hoomd", src, *args], capsys)
    assert rc == 2 and message in err and len(err.splitlines()) == 1, err
    assert not out.exists()


def test_convert_from_hoomd_without_diameters_takes_hoomds_default(tmp_path, capsys):
    """gsd.hoomd stores no particles/diameter equal to its default 1.0 (nor when unset)."""
    src = hoomd_file(tmp_path / "h.gsd", diameter=False, a=0.99)
    out = tmp_path / "f.gsd"
    assert run(["convert", out, "--from", "hoomd", src, "--param", "kn=10"], capsys)[0] == 0
    with forcenet.open(out) as t:
        s = t[0]
    assert np.all(s.radii == 0.5) and len(s.contacts) == 128
    np.testing.assert_allclose(s.contacts.fn, 10 * 0.01, rtol=1e-4)
    assert s.metadata["diameters"].startswith("HOOMD default 1.0")


def test_plain_hoomd_file_refusal_names_the_import(tmp_path, capsys):
    src = hoomd_file(tmp_path / "h.gsd")
    rc, _, err = run(["info", src], capsys)
    assert rc == 2 and "not a forcenet trajectory" in err and "--from hoomd" in err


def test_convert_unknown_format_suggests(tmp_path, capsys):
    rc, _, err = run(["convert", tmp_path / "o.gsd", "--from", "hoomed", "x.gsd"], capsys)
    assert rc == 2 and "did you mean 'hoomd'?" in err


# --- progress ----------------------------------------------------------------------------


def test_compile_notice_says_so_only_when_numba_compiles():
    numba = pytest.importorskip("numba")
    from forcenet._progress import compile_notice

    @numba.njit
    def add(a, b):  # a fresh function: not in any cache
        return a + b

    buf = io.StringIO()
    with compile_notice(file=buf) as st:
        add(1, 2)
    lines = buf.getvalue().splitlines()
    assert lines[0] == "compiling the engine (first run after an install or update) ..."
    assert re.fullmatch(r"compiled the engine in \d+ s", lines[1]) and st["compile_s"] > 0
    buf = io.StringIO()
    with compile_notice(file=buf) as st:
        add(3, 4)  # compiled already: nothing to say
    assert buf.getvalue() == "" and st["compile_s"] == 0


def test_idle_bar_keeps_its_elapsed_time_moving(monkeypatch):
    import forcenet._progress as P

    monkeypatch.setattr(P, "TICK", 0.05)
    monkeypatch.setenv("FORCENET_PROGRESS", "bar")
    buf = io.StringIO()
    bar = P.progress_bar(total=7, desc="run", unit="state", file=buf)
    time.sleep(0.6)  # no update: a long preparation
    drawn = buf.getvalue().count("\r")
    bar.close()
    assert drawn >= 4, buf.getvalue()


def test_progress_lines_in_a_log_carry_an_eta():
    from forcenet._progress import LineProgress

    buf = io.StringIO()
    bar = LineProgress(total=4, desc="run", unit="state", interval=0.0, file=buf)
    bar.update(1)
    bar.close()
    lines = buf.getvalue().splitlines()
    assert re.fullmatch(r"run: 1/4 state in \d+ s, about \d+ s left", lines[1]), lines
    assert lines[-1].startswith("run: 1/4 state done in") and "left" not in lines[-1]


def test_expected_time_shows_when_the_display_starts(monkeypatch):
    from forcenet import _progress as P

    monkeypatch.setattr(P, "EXPECTED", {})
    P.expect("quick-hydrostatic", 7.0)
    buf = io.StringIO()
    bar = P.LineProgress(total=7, desc="quick-hydrostatic", unit="state", interval=0.0, file=buf)
    bar.set_postfix_str("preparing the packing")
    bar.close()
    lines = buf.getvalue().splitlines()
    assert lines[0] == "quick-hydrostatic: 0/7 state started (expected ~7 s) in 0 s"
    assert re.search(r"about \d+ s left \(expected\)$", lines[1]), lines
    assert P.EXPECTED == {}  # used once


def test_refused_simulate_prints_one_line_only(traj, capsys):
    """The expected run time is not printed before a refusal (it shows with the bar)."""
    rc, out, err = run(["simulate", "--preset", "quick-hydrostatic", "--out", traj], capsys)
    assert rc == 2 and len(err.splitlines()) == 1 and "already exists" in err, err
    from forcenet._progress import EXPECTED

    assert EXPECTED == {}


def test_preparation_is_not_shown_as_state_1():
    from sims.presets.runner import _StateProgress

    bar = _StateProgress("q", 7, enabled=False)
    shown = []
    bar._bar = type("B", (), {"set_postfix_str": lambda self, s, refresh=True: shown.append(s)})()
    d = {"sigma_xx": 10.0, "sigma_yy": 10.0, "unbalanced_ratio": 1e-3}
    bar.show(d)
    bar.show(d, 2)
    assert shown[0].startswith("preparing the packing p=10 N/m")
    assert shown[1].startswith("state 3/7 ")


# --- the one table -----------------------------------------------------------------------


def test_docs_cli_table_lists_every_option_of_every_command():
    text = (ROOT / "docs" / "cli.md").read_text()
    rows = {}
    for line in text.split("## Deprecated")[0].splitlines():
        if line.startswith("| `--"):
            first = line.split(" | ")[0]
            for opt in re.findall(r"`(--[a-z-]+)", first):
                rows[opt] = line
    for name, p in all_parsers():
        for a in p._actions:
            for opt in a.option_strings:
                if opt.startswith("--") and opt not in ("--help",) and name:
                    assert opt in rows, f"{opt} of `forcenet {name}` is not in docs/cli.md"
                    assert f"`{name}`" in rows[opt], f"docs/cli.md: {opt} does not name {name}"
    assert "cli.md" in (ROOT / "docs" / "index.md").read_text()
    assert "docs/cli.md" in (ROOT / "README.md").read_text()
