"""`report DIR` pools only trajectories of one configuration, as `ensemble report` does.

A directory with one member at mu = 0.3 and two at the default mu = 0.5 was pooled into
ensemble.md without notice (while `ensemble report` refuses the same directory). Now the
per-run report is written, nothing is pooled and one note names the configurations.
"""

from __future__ import annotations

import os

os.environ.setdefault("MPLBACKEND", "Agg")

from forcenet.cli import main  # noqa: E402
from forcenet.io.gsd import write_trajectory  # noqa: E402
from forcenet.io.synthetic import make_scaled_trajectory  # noqa: E402


def members(d, mus):
    d.mkdir()
    for seed, mu in enumerate(mus, 1):
        frames = make_scaled_trajectory([10.0, 200.0, 210.0, 400.0], n=120, seed=seed)
        md = {"preset": "quick-hydrostatic", "n_particles": 120, "params": {"mu": mu, "E": 1e9}}
        write_trajectory(
            d / f"m{seed}.gsd", [s.with_(metadata={**s.metadata, **md}) for s in frames]
        )
    return d


def report(src, out):
    return main(["report", str(src), "--out", str(out), "--no-compare", "--no-figures", "--quiet"])


def test_mixed_mu_is_not_pooled_and_says_so(tmp_path, capsys):
    src = members(tmp_path / "mixed", [0.3, 0.5, 0.5])
    out = tmp_path / "r"
    assert report(src, out) == 0
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    note = err[0]
    assert note.startswith(
        f"forcenet: note: {src}: not pooled: it holds 2 different configurations"
    )
    assert "mu=0.3: 1 member(s)" in note and "mu=0.5: 2 member(s)" in note
    assert "E=" not in note  # only the parameters that differ are named
    assert "--split" in note
    assert (out / "report.json").exists()
    assert not os.path.lexists(out / "ensemble.md") and not os.path.lexists(out / "ensemble.json")
    # the same refusal text as `ensemble report` gives for the directory
    assert (
        main(["ensemble", "report", str(src), "--out", str(tmp_path / "e"), "--no-progress"]) == 2
    )
    assert "mu=0.3: 1 member(s)" in capsys.readouterr().err


def test_one_configuration_is_still_pooled(tmp_path, capsys):
    src = members(tmp_path / "same", [0.5, 0.5])
    out = tmp_path / "r"
    assert report(src, out) == 0
    assert "not pooled" not in capsys.readouterr().err
    assert (out / "ensemble.md").exists() and (out / "ensemble.json").exists()


def test_a_pooled_report_of_an_earlier_run_disappears_with_the_switch(tmp_path, capsys):
    """A rerun over a directory that became mixed does not leave the old pooled files."""
    out = tmp_path / "r"
    same = members(tmp_path / "same", [0.5, 0.5])
    assert report(same, out) == 0 and (out / "ensemble.md").exists()
    mixed = members(tmp_path / "mixed", [0.3, 0.5, 0.5])
    assert (
        main(
            [
                "report",
                str(mixed),
                "--out",
                str(out),
                "--no-compare",
                "--no-figures",
                "--quiet",
                "--force",
            ]
        )
        == 0
    )
    assert not os.path.lexists(out / "ensemble.md")
