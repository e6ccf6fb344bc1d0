"""The mechanism section of docs/preferential-growth-conditions.md agrees with its data.

The section "A tested mechanism" shows two tables made by ``examples/mechanism.py`` from
the shipped ``docs/data/mechanism.json``: the Eq. 4 / Eq. 6 slopes (DEM, predicted from
the jam, the paired difference, the one-step prediction from the DEM reference) and the
state of the packings (contacts, z, force CV, mobilisation). Every number of both
tables is checked against the JSON at the precision the page shows (the JSON value
rounded to the printed significant digits gives the printed number; at least 3 digits,
as the script prints; contact counts as integers), every level of the JSON has its
rows, and the shipped ``mechanism.md`` is the page's tables. Text and JSON only.
"""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "preferential-growth-conditions.md"
DATA = ROOT / "docs" / "data" / "mechanism.json"
MD = ROOT / "docs" / "data" / "mechanism.md"
SECTION = "## A tested mechanism"
NUMBER = r"[-+]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][-+]?\d+)?"
CI = re.compile(rf"^({NUMBER}) \[({NUMBER}), ({NUMBER})\]$")
SLOPES = {"Eq. 4": "eq4", "Eq. 6 x": "eq6_x", "Eq. 6 y": "eq6_y"}
STATES = {"jam": "jam", "Eq. 4 ref": "eq4_ref", "Eq. 6 ref": "eq6_ref"}
MIN_DIGITS = 3


def _section(text: str) -> str:
    start = text.index(SECTION)
    end = text.find("\n## ", start + len(SECTION))
    return text[start : end if end >= 0 else len(text)]


def _tables(text: str) -> list[tuple[list[str], list[tuple[int, list[str]]]]]:
    lines = text.splitlines()
    out, i = [], 0
    while i < len(lines) - 1:
        if lines[i].startswith("|") and re.match(r"^\|[\s:|-]+\|$", lines[i + 1].strip()):
            header = [c.strip() for c in lines[i].strip().strip("|").split("|")]
            rows, j = [], i + 2
            while j < len(lines) and lines[j].startswith("|"):
                rows.append((j, [c.strip() for c in lines[j].strip().strip("|").split("|")]))
                j += 1
            out.append((header, rows))
            i = j
        else:
            i += 1
    return out


def _digits(shown: str) -> int:
    return len(re.split(r"[eE]", shown.lstrip("+-"))[0].replace(".", "").lstrip("0"))


def check_number(shown: str, value, where: str) -> list[str]:
    if value is None or not math.isfinite(float(value)):
        return [] if shown == "n/a" else [f"{where}: page shows {shown}, JSON has {value}"]
    value = float(value)
    d = _digits(shown)
    if d == 0:
        return [] if value == 0 else [f"{where}: page shows {shown}, JSON has {value!r}"]
    want = float(f"{value:.{d}g}")
    errs = []
    if float(shown) != want:
        errs.append(f"{where}: page shows {shown}, JSON {value!r} is {want:.{d}g} there")
    if d < min(MIN_DIGITS, _digits(f"{value:.{MIN_DIGITS}g}")):
        errs.append(f"{where}: page shows {shown}, fewer digits than {value:.{MIN_DIGITS}g}")
    return errs


def _check_ci(cell: str, est, lo, hi, where: str) -> list[str]:
    if est is None:
        return [] if cell == "n/a" else [f"{where}: page shows {cell}, JSON has none"]
    m = CI.match(cell)
    if not m:
        return [f"{where}: cell {cell!r} is not 'estimate [lo, hi]'"]
    errs = []
    for shown, v, what in zip(m.groups(), (est, lo, hi), ("estimate", "lo", "hi")):
        errs += check_number(shown, v, f"{where} {what}")
    return errs


def check_doc(text: str, data: dict) -> list[str]:
    """Every error of the section's two tables against ``data`` (empty if none)."""
    levels = {f"{r['study']}: {r['level']}": r for r in data["levels"]}
    tables = _tables(_section(text))
    if len(tables) != 2:
        return [f"the section holds {len(tables)} tables, expected 2"]
    errs = []
    (h1, rows1), (h2, rows2) = tables
    seen = set()
    for lineno, cells in rows1:
        where = f"line {lineno + 1}"
        row = levels.get(cells[0])
        if row is None or cells[1] not in SLOPES:
            errs.append(f"{where}: no level {cells[0]!r} / slope {cells[1]!r} in the JSON")
            continue
        key = SLOPES[cells[1]]
        seen.add((cells[0], key))
        dem, pred = row["dem"].get(key), row["pred"].get(key)
        k_shown = f"{dem['k'] if dem else 0}/{pred['k'] if pred else 0}"
        if cells[2] != k_shown:
            errs.append(f"{where}: k {cells[2]} != {k_shown}")
        for col, v in ((3, dem), (4, pred), (6, row["pred_ref"].get(key))):
            errs += _check_ci(
                cells[col],
                *((v["estimate"], *v["ci"]) if v else (None, None, None)),
                where=f"{where} col {col}",
            )
        dv = row["pred_minus_dem"].get(key)
        errs += _check_ci(
            cells[5],
            *((dv["mean"], *dv["ci"]) if dv else (None, None, None)),
            where=f"{where} difference",
        )
    for name, row in levels.items():
        for key in row["dem"]:
            if (name, key) not in seen:
                errs.append(f"slope table: no row for {name} {key}")
    seen = set()
    for lineno, cells in rows2:
        where = f"line {lineno + 1}"
        row = levels.get(cells[0])
        if row is None or cells[1] not in STATES:
            errs.append(f"{where}: no level {cells[0]!r} / state {cells[1]!r} in the JSON")
            continue
        st = STATES[cells[1]]
        seen.add((cells[0], st))
        dem = row["states"][f"{st}_dem"]
        pred = row["states"].get(f"{st}_pred")
        getters = [
            lambda s: s["n_contacts"],
            lambda s: s["z"],
            lambda s: s["force_cv"],
            lambda s: s["mean_ft_over_fn"],
        ]
        getters += [lambda s, i=i: s["mobilised_quantiles"][i] for i in range(3)]
        getters += [lambda s: s["at_limit"]]
        for col, get in enumerate(getters, start=2):
            parts = cells[col].split(" / ")
            want = [dem] if pred is None else [dem, pred]
            if len(parts) != len(want):
                errs.append(f"{where} col {col}: {cells[col]!r} needs {len(want)} value(s)")
                continue
            for shown, s in zip(parts, want):
                v = get(s)
                if col == 2:  # contact counts: means over seeds shown as integers
                    if float(shown) != round(v):
                        errs.append(f"{where}: contacts {shown} != {round(v)}")
                else:
                    errs += check_number(shown, v, f"{where} col {col}")
    for name, row in levels.items():
        for st in STATES.values():
            if f"{st}_dem" in row["states"] and (name, st) not in seen:
                errs.append(f"state table: no row for {name} {st}")
    return errs


@pytest.fixture(scope="module")
def shipped():
    return DOC.read_text(), json.loads(DATA.read_text())


def test_mechanism_tables_match_the_shipped_json(shipped):
    text, data = shipped
    assert check_doc(text, data) == []


def test_shipped_md_is_the_page_tables(shipped):
    text, _ = shipped
    section = _section(text)
    for line in MD.read_text().splitlines():
        if line.startswith("|"):
            assert line in section, f"mechanism.md line not on the page: {line}"


def test_a_changed_number_fails(shipped):
    text, data = shipped
    section = _section(text)
    # every numeric cell: change its last digit, the check must notice
    row_lines = [ln for ln in section.splitlines() if ln.startswith("| ") and "---" not in ln]
    body = [ln for ln in row_lines if not ln.startswith("| study")]
    changed = 0
    for ln in body[:: max(1, len(body) // 8)]:
        m = re.search(r"(\d)(?=\D*\|\s*$)", ln)  # last digit of the last cell
        if not m:
            continue
        d = str((int(m.group(1)) + 1) % 10)
        bad = ln[: m.start()] + d + ln[m.end() :]
        assert check_doc(text.replace(ln, bad, 1), data) != [], bad
        changed += 1
    assert changed >= 4
    # a value moved in the JSON fails too
    moved = json.loads(json.dumps(data))
    moved["levels"][0]["dem"]["eq6_x"]["estimate"] += 0.01
    assert check_doc(text, moved) != []


def test_readme_mechanism_sentence_matches_the_json():
    """The README's one-paragraph summary of the mechanism, against docs/data/mechanism.json."""
    import json
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    readme = (root / "README.md").read_text()
    d = json.loads((root / "docs" / "data" / "mechanism.json").read_text())
    jam = [lv for lv in d["levels"] if lv["study"] == "jam-ratio"]
    worst = max(abs(v["mean"]) for lv in jam for v in lv["pred_minus_dem"].values())
    assert round(worst, 3) == 0.016 and "within 0.016" in readme
    kt = next(lv for lv in d["levels"] if lv["study"] == "mechanism-kt001")
    assert round(kt["pred_minus_dem"]["eq6_y"]["mean"], 2) == 0.11 and "by 0.11" in readme
