"""The README's claims table is the shipped result files, digit for digit.

``docs/data/claims/paper.json`` and ``quick.json`` are written by the commands the README
names (``forcenet reproduce --preset paper --seeds 1-4`` and ``--preset quick --seeds
1-8``); each records the digest of every trajectory it analysed. This file checks that

- the README's table is made of those files' numbers (run this file as a script to
  print the table the files give);
- the quick seed-1 trajectories are the shipped ``data/*.gsd`` files and what the
  commands give here, so ``make demo`` (``reproduce --preset quick``, seed 1) prints the
  README's quick column on any machine (the analysis is the same code on the same
  numbers).
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from forcenet.io import trajectory_digest
from forcenet.report._format import _fmt_ci, fmt

ROOT = Path(__file__).resolve().parents[1]
CLAIMS = ROOT / "docs" / "data" / "claims"


def _load(name: str) -> dict:
    doc = json.loads((CLAIMS / f"{name}.json").read_text())
    assert doc["schema"] == "forcenet.pooled-claims/1"
    return doc


def _seed_cell(col: dict, seed: int) -> str:
    row = next(r for r in col["seeds"] if r["seed"] == seed)
    return fmt(row["ours"]) + (f" {_fmt_ci(row['ci'])}" if row["ci"] else "")


def _pooled_cell(col: dict) -> str:
    if col["pooled"] is not None:
        est, ci = col["pooled"]["estimate"], col["pooled"]["ci"]
    else:
        est, ci = col["mean"], col["mean_ci"]
    return f"{fmt(est)} {_fmt_ci(ci)}, SD {fmt(col['sd'])}"


def _join(entry: dict, cell) -> str:
    cols = entry["readings"]
    if len(cols) == 1:
        return cell(cols["1"])
    return "; ".join(f"R{k} {cell(c)}" for k, c in cols.items())


def readme_claims_table(paper: dict, quick: dict) -> str:
    """The README's claims table from the two pooled-claims files."""
    kp, kq = len(paper["seeds"]), len(quick["seeds"])
    sp, sq = paper["seeds"][0], quick["seeds"][0]
    lines = [
        f"| claim | paper | N = 5000, seed {sp} [95% CI] | N = 5000, {kp} seeds [95% CI], "
        f"between-seed SD | N = 1000, seed {sq} [95% CI] | N = 1000, {kq} seeds [95% CI], "
        "between-seed SD |",
        "|---|---|---|---|---|---|",
    ]
    assert [e["claim"] for e in paper["claims"]] == [e["claim"] for e in quick["claims"]]
    for ep, eq in zip(paper["claims"], quick["claims"]):
        cells = [
            ep["claim"],
            ep["paper"],
            _join(ep, lambda c: _seed_cell(c, sp)),
            _join(ep, _pooled_cell),
            _join(eq, lambda c: _seed_cell(c, sq)),
            _join(eq, _pooled_cell),
        ]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def test_readme_table_is_the_shipped_claims():
    table = readme_claims_table(_load("paper"), _load("quick"))
    readme = (ROOT / "README.md").read_text()
    assert table in readme, (
        "README.md's claims table differs from docs/data/claims/*.json; the table they "
        f"give (python tests/test_readme_claims.py):\n{table}"
    )


def test_claim_files_name_their_commands():
    for name, k in (("paper", 4), ("quick", 8)):
        doc = _load(name)
        assert doc["preset"] == name and len(doc["seeds"]) == k
        assert doc["command"].startswith(f"forcenet reproduce --preset {name} --seeds ")
        readme = (ROOT / "README.md").read_text()
        assert f"forcenet reproduce --preset {name} --seeds" in readme


def test_quick_seed1_trajectories_are_the_shipped_data():
    d = _load("quick")["trajectory_digests"]["1"]
    assert d["hydrostatic"] == trajectory_digest(ROOT / "data" / "quick-hydrostatic.gsd")
    assert d["isobaric"] == trajectory_digest(ROOT / "data" / "quick-isobaric.gsd")


@pytest.mark.parametrize("kind", ["isobaric-compressed"])
def test_quick_seed1_trajectory_is_what_its_command_gives(tmp_path, kind):
    """The third quick run (not shipped as data) re-simulated here, compared bitwise."""
    out = tmp_path / f"quick-{kind}.gsd"
    r = subprocess.run(
        [sys.executable, "-m", "forcenet", "simulate", "--preset", f"quick-{kind}",
         "--seed", "1", "--out", str(out), "--no-progress"],
        capture_output=True, text=True, cwd=ROOT,
    )  # fmt: skip
    assert r.returncode == 0, r.stderr[-2000:]
    assert trajectory_digest(out) == _load("quick")["trajectory_digests"]["1"][kind]


if __name__ == "__main__":
    print(readme_claims_table(_load("paper"), _load("quick")))
