"""The study tables of docs/preferential-growth-conditions.md agree with the shipped data.

Every Markdown table on that page that cites a shipped ``docs/data/studies/X.table.json``
(in the paragraph just above it) is parsed, and every number in it (the k column, each
pooled estimate and both CI bounds) is checked against the JSON at the precision the
page shows: the JSON value rounded to the number of significant digits of the printed
number must give the printed number, and the page may not print fewer digits than
``examples/studies/summary_table.py`` does (3 significant digits). Every level of the
JSON must have its row, in order. A study table that cites no shipped file must say that
it was not re-run ("not re-run with the current code: pending ..."), so that no number
without a shipped source is presented as current.

The two pair tables of docs/contact-laws.md (output of
``examples/studies/compare_contact_laws.py``) are checked the same way against
``docs/data/contact-laws/*.table.json``, at the decimals they show, the difference column
recomputed as the script forms it.

Pure text and JSON parsing: no simulation, no analysis; a second or two.
"""

from __future__ import annotations

import csv
import json
import math
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "preferential-growth-conditions.md"
DATA = ROOT / "docs" / "data" / "studies"

#: Column headers of the study tables -> metric names of ``table.json`` (the labels of
#: ``examples/studies/summary_table.py``).
COLUMNS = {
    "Eq. 4 slope": "eq4_slope",
    "Eq. 6 x": "eq6_x",
    "Eq. 6 y": "eq6_y",
    "elastic share x": "elastic_share_x",
    "elastic share y": "elastic_share_y",
    "sliding share": "sliding_share",
    "contact changes": "contact_change_share",
}
CITE = re.compile(r"docs/data/studies/([A-Za-z0-9_.-]+?)\.table\.json")
PENDING = "not re-run with the current code: pending"
NUMBER = r"[-+]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][-+]?\d+)?"
CELL_CI = re.compile(rf"^({NUMBER}) \[({NUMBER}), ({NUMBER})\]$")
CELL_K = re.compile(rf"^({NUMBER}) \(k=(\d+)\)$")
MIN_DIGITS = 3  # what summary_table.py prints (format ".3g")


# ---------------------------------------------------------------------------------------
# parsing
# ---------------------------------------------------------------------------------------


def _cells(line: str) -> list[str]:
    return [c.strip() for c in line.strip().strip("|").split("|")]


def parse_tables(text: str) -> list[dict]:
    """Every Markdown table of ``text``: its context paragraph, header, rows, line."""
    lines = text.splitlines()
    out = []
    i = 0
    while i < len(lines) - 1:
        if lines[i].lstrip().startswith("|") and re.match(r"^\s*\|[\s:|-]+\|\s*$", lines[i + 1]):
            start = i
            header = _cells(lines[i])
            rows = []
            j = i + 2
            while j < len(lines) and lines[j].lstrip().startswith("|"):
                rows.append((j + 1, _cells(lines[j])))
                j += 1
            # context: the paragraph just above the table (blank lines skipped)
            k = start - 1
            while k >= 0 and not lines[k].strip():
                k -= 1
            para = []
            while k >= 0 and lines[k].strip() and not lines[k].lstrip().startswith("|"):
                para.insert(0, lines[k])
                k -= 1
            out.append(
                {"line": start + 1, "context": " ".join(para), "header": header, "rows": rows}
            )
            i = j
        else:
            i += 1
    return out


def is_study_table(table: dict) -> bool:
    h = table["header"]
    return len(h) > 2 and h[0] == "level" and h[1] == "k" and any(c in COLUMNS for c in h)


def cited_study(table: dict) -> str | None:
    names = set(CITE.findall(table["context"]))
    if len(names) > 1:
        raise AssertionError(f"table at line {table['line']} cites several studies: {names}")
    return names.pop() if names else None


# ---------------------------------------------------------------------------------------
# checking
# ---------------------------------------------------------------------------------------


def significant_digits(shown: str) -> int:
    """Significant digits of a printed number ("0.0383" -> 3, "1" -> 1, "6.36e-05" -> 3)."""
    mantissa = re.split(r"[eE]", shown.lstrip("+-"))[0]
    digits = mantissa.replace(".", "").lstrip("0")
    return len(digits)


def check_number(shown: str, value, where: str) -> list[str]:
    """Errors (empty if none) of the printed ``shown`` against the JSON ``value``."""
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return [f"{where}: page shows {shown}, JSON has {value}"]
    value = float(value)
    d = significant_digits(shown)
    if d == 0:  # a printed zero: the JSON value must be zero
        return [] if value == 0.0 else [f"{where}: page shows {shown}, JSON has {value!r}"]
    expected = float(f"{value:.{d}g}")
    errors = []
    if float(shown) != expected:
        errors.append(f"{where}: page shows {shown}, JSON {value!r} is {expected:.{d}g} there")
    full = significant_digits(f"{value:.{MIN_DIGITS}g}")
    if d < min(MIN_DIGITS, full):
        errors.append(f"{where}: page shows {shown}, fewer digits than {value:.{MIN_DIGITS}g}")
    return errors


def check_cell(cell: str, row: dict | None, where: str) -> list[str]:
    if cell == "n/a":
        if row is None or row.get("estimate") is None:
            return []
        return [f"{where}: page shows n/a, JSON has {row['estimate']!r}"]
    if row is None:
        return [f"{where}: page shows {cell}, JSON has no such row"]
    m = CELL_CI.match(cell)
    if m:
        errors = []
        for shown, key in zip(m.groups(), ("estimate", "ci_lo", "ci_hi")):
            errors += check_number(shown, row.get(key), f"{where} {key}")
        return errors
    m = CELL_K.match(cell)
    if m:
        errors = check_number(m.group(1), row.get("estimate"), f"{where} estimate")
        if row.get("ci_lo") is not None:
            errors.append(f"{where}: page shows no CI, JSON has one")
        if int(m.group(2)) != row.get("k"):
            errors.append(f"{where}: page k={m.group(2)}, JSON k={row.get('k')}")
        return errors
    return [f"{where}: cannot parse the cell {cell!r}"]


def check_table(table: dict, data: dict) -> list[str]:
    """Every number of one parsed study table against its ``table.json`` contents."""
    header = table["header"]
    unknown = [c for c in header[2:] if c not in COLUMNS]
    if unknown:
        return [f"table at line {table['line']}: unknown columns {unknown}"]
    metrics = [COLUMNS[c] for c in header[2:]]
    by = {(r["level"], r["metric"]): r for r in data["rows"]}
    levels = []
    for r in data["rows"]:
        if r["level"] not in levels:
            levels.append(r["level"])
    errors = []
    shown_levels = [cells[0] for _, cells in table["rows"]]
    if shown_levels != levels:
        errors.append(
            f"table at line {table['line']}: levels {shown_levels}, JSON has {levels} "
            f"(study {data['study']})"
        )
    for lineno, cells in table["rows"]:
        if len(cells) != len(header):
            errors.append(f"line {lineno}: {len(cells)} cells, header has {len(header)}")
            continue
        level = cells[0]
        present = [by[(level, m)] for m in metrics if (level, m) in by]
        k = max((r["k"] for r in present), default=0)
        if cells[1] != str(k):
            errors.append(f"line {lineno} ({level}) k: page {cells[1]}, JSON {k}")
        for cell, metric in zip(cells[2:], metrics):
            errors += check_cell(cell, by.get((level, metric)), f"line {lineno} {level} {metric}")
    return errors


def check_doc(text: str, data_dir: Path = DATA) -> list[str]:
    """All errors of a page's study tables against the shipped JSON in ``data_dir``."""
    errors = []
    for table in parse_tables(text):
        if not is_study_table(table):
            continue
        name = cited_study(table)
        if name is None:
            if PENDING not in table["context"]:
                errors.append(
                    f"table at line {table['line']} cites no docs/data/studies/*.table.json "
                    f"and is not marked '{PENDING} ...'"
                )
            continue
        path = data_dir / f"{name}.table.json"
        if not path.is_file():
            errors.append(f"table at line {table['line']} cites {path}, which does not exist")
            continue
        data = json.loads(path.read_text())
        if data.get("study") != name:
            errors.append(f"{path}: study {data.get('study')!r}, file name says {name!r}")
        if f"forcenet study report runs/{name}" not in table["context"]:
            errors.append(f"table at line {table['line']} does not name its command")
        errors += check_table(table, data)
    return errors


# ---------------------------------------------------------------------------------------
# tests
# ---------------------------------------------------------------------------------------

TEXT = DOC.read_text()
TABLES = [t for t in parse_tables(TEXT) if is_study_table(t)]
CITED = [t for t in TABLES if cited_study(t)]


def test_the_page_has_shipped_study_tables():
    assert len(CITED) >= 6, [t["line"] for t in CITED]
    names = [cited_study(t) for t in CITED]
    assert len(names) == len(set(names)), names
    for name in names:
        assert (DATA / f"{name}.table.json").is_file(), name
        assert (DATA / f"{name}.table.csv").is_file(), name


def test_every_study_table_is_shipped_or_marked_pending():
    errors = [e for e in check_doc(TEXT) if "cites no" in e or "does not exist" in e]
    assert not errors, "\n".join(errors)


@pytest.mark.parametrize("table", CITED, ids=lambda t: cited_study(t))
def test_table_numbers_match_the_shipped_json(table):
    name = cited_study(table)
    data = json.loads((DATA / f"{name}.table.json").read_text())
    assert f"forcenet study report runs/{name}" in table["context"]
    errors = check_table(table, data)
    assert not errors, "\n".join(errors)


@pytest.mark.parametrize("name", sorted({cited_study(t) for t in CITED}))
def test_shipped_csv_is_the_json(name):
    """The .table.csv beside each cited .table.json holds the same pooled numbers."""
    rows = json.loads((DATA / f"{name}.table.json").read_text())["rows"]
    with open(DATA / f"{name}.table.csv", newline="") as fh:
        csv_rows = list(csv.DictReader(fh))
    assert len(csv_rows) == len(rows)
    for c, j in zip(csv_rows, rows):
        assert (c["level"], c["metric"], int(c["k"])) == (j["level"], j["metric"], j["k"])
        for key in ("estimate", "ci_lo", "ci_hi"):
            if j[key] is None or isinstance(j[key], str):
                assert c[key] in ("", str(j[key] or "")), (name, j["level"], j["metric"], key)
            else:
                assert float(c[key]) == pytest.approx(j[key], rel=1e-12, abs=1e-300)


def _positions(table: dict) -> list[tuple]:
    """(line, column, group) of every printed number of a table's data cells (group 0 is
    the estimate, 1 and 2 the CI bounds or the k of an "(k=n)" cell), and the k column."""
    out = []
    for lineno, cells in table["rows"]:
        out.append((lineno, 1, None))
        for col, cell in enumerate(cells[2:], start=2):
            m = CELL_CI.match(cell) or CELL_K.match(cell)
            if m:
                out += [(lineno, col, g) for g in range(len(m.groups()))]
    return out


def _alter(text: str, table: dict, lineno: int, col: int, group) -> str:
    """A copy of ``text`` with the last digit of one printed number changed by one."""
    lines = text.splitlines(keepends=True)
    cells = _cells(lines[lineno - 1])
    cell = cells[col]
    if group is None:
        start, end = 0, len(cell)
    else:
        m = CELL_CI.match(cell) or CELL_K.match(cell)
        start, end = m.span(group + 1)
    shown = cell[start:end]
    mantissa_end = len(re.split(r"[eE]", shown)[0])
    pos = max(i for i, ch in enumerate(shown[:mantissa_end]) if ch.isdigit())
    digit = str((int(shown[pos]) + 1) % 10)
    cells[col] = cell[:start] + shown[:pos] + digit + shown[pos + 1 :] + cell[end:]
    lines[lineno - 1] = "| " + " | ".join(cells) + " |\n"
    return "".join(lines)


def test_a_changed_digit_fails():
    """The checker is not vacuous: the page as shipped passes, and a copy with one digit
    changed (first, last and 8 seeded-random numbers of every cited table, k columns
    included), with a row removed, or with a table's citation removed, fails."""
    import random

    assert check_doc(TEXT) == []
    rng = random.Random(20261225)
    for table in CITED:
        positions = _positions(table)
        picks = {positions[0], positions[-1], *rng.sample(positions, min(8, len(positions)))}
        for lineno, col, group in sorted(picks, key=str):
            altered = _alter(TEXT, table, lineno, col, group)
            assert altered != TEXT
            assert check_doc(altered), f"a changed digit at line {lineno}, column {col} passed"
    # a row left out
    table = CITED[0]
    lines = TEXT.splitlines(keepends=True)
    del lines[table["rows"][-1][0] - 1]
    assert any("levels" in e for e in check_doc("".join(lines)))
    # an uncited study table presented as current
    bare = TEXT.replace(f"docs/data/studies/{cited_study(table)}.table.json", "runs/x/table.json")
    assert any("cites no" in e for e in check_doc(bare))


def test_number_check_precision():
    assert check_number("0.732", 0.7318503, "x") == []
    assert check_number("0.731", 0.7318503, "x")  # a changed digit
    assert check_number("0.73", 0.7318503, "x")  # fewer digits than the table prints
    assert check_number("1", 0.99996, "x") == []
    assert check_number("1", 1.0, "x") == []
    assert check_number("0", 0.0, "x") == []
    assert check_number("0", 1e-6, "x")
    assert check_number("6.36e-05", 6.3559e-05, "x") == []
    assert check_number("6.37e-05", 6.3559e-05, "x")
    assert check_number("0.7319", 0.7318503, "x") == []  # more digits are fine if right
    assert check_number("0.7318", 0.7318503, "x")


# ---------------------------------------------------------------------------------------
# docs/contact-laws.md: the two pair tables of examples/studies/compare_contact_laws.py
# ---------------------------------------------------------------------------------------

LAW_DOC = ROOT / "docs" / "contact-laws.md"
LAW_DATA = ROOT / "docs" / "data" / "contact-laws"
LAW_CITE = re.compile(r"docs/data/contact-laws/([A-Za-z0-9_.-]+?)\.table\.json")
CELL_DIFF = re.compile(rf"^({NUMBER}) \[({NUMBER}), ({NUMBER})\]$")


def check_decimals(shown: str, value, where: str) -> list[str]:
    """``shown`` must be ``value`` printed with as many decimals as ``shown`` has."""
    if value is None:
        return [f"{where}: page shows {shown}, JSON has None"]
    dec = len(shown.split(".")[1]) if "." in shown else 0
    expected = f"{float(value):.{dec}f}"
    if float(shown) != float(expected):
        return [f"{where}: page shows {shown}, JSON {value!r} is {expected}"]
    return []


def check_law_doc(text: str, data_dir: Path = LAW_DATA) -> list[str]:
    """The pair tables of the contact-law page against the shipped study tables: both
    studies' estimates and CIs, and the difference with its CI as the script forms it."""
    from scipy import stats

    errors = []
    tables = [t for t in parse_tables(text) if t["header"][:1] == ["metric"]]
    cited = [(t, LAW_CITE.findall(t["context"])) for t in tables]
    cited = [(t, names) for t, names in cited if names]
    if len(cited) < 2:
        return [f"expected the two cited pair tables, found {len(cited)}"]
    for table, names in cited:
        if len(names) != 2:
            errors.append(f"table at line {table['line']} cites {names}, expected 2 studies")
            continue
        if "compare_contact_laws.py" not in table["context"]:
            errors.append(f"table at line {table['line']} does not name its command")
        rows = []
        for name in names:
            d = json.loads((data_dir / f"{name}.table.json").read_text())
            rows.append({r["metric"]: r for r in d["rows"]})
        base, other = rows
        for lineno, cells in table["rows"]:
            metric = cells[0].split()[0]
            where = f"line {lineno} {metric}"
            for cell, by in zip(cells[1:3], rows):
                m = CELL_CI.match(cell)
                if not m or metric not in by:
                    errors.append(f"{where}: cannot check {cell!r}")
                    continue
                r = by[metric]
                for shown, key in zip(m.groups(), ("estimate", "ci_lo", "ci_hi")):
                    errors += check_decimals(shown, r[key], f"{where} {key}")
            m = CELL_DIFF.match(cells[3])
            b, r = base.get(metric), other.get(metric)
            if not m or b is None or r is None:
                errors.append(f"{where}: cannot check the difference {cells[3]!r}")
                continue
            d = r["estimate"] - b["estimate"]
            q = stats.t.ppf(0.975, min(r["k"], b["k"]) - 1)
            half = q * (r["se"] ** 2 + b["se"] ** 2) ** 0.5
            for shown, value in zip(m.groups(), (d, d - half, d + half)):
                errors += check_decimals(shown, value, f"{where} difference")
    return errors


def test_contact_law_pair_tables_match_the_shipped_json():
    text = LAW_DOC.read_text()
    errors = check_law_doc(text)
    assert not errors, "\n".join(errors)
    # and a changed digit in the first difference cell fails
    table = next(t for t in parse_tables(text) if LAW_CITE.search(t["context"]))
    lineno, cells = table["rows"][0]
    lines = text.splitlines(keepends=True)
    shown = CELL_DIFF.match(cells[3]).group(1)
    altered = shown[:-1] + str((int(shown[-1]) + 1) % 10)
    lines[lineno - 1] = lines[lineno - 1].replace(f"| {shown} [", f"| {altered} [", 1)
    assert check_law_doc("".join(lines))


def test_general_loading_table_is_the_shipped_summary():
    """Section 6's table: each group's pooled slope and CI as in the shipped summary of
    examples/general_loading.py (4 significant digits)."""
    import json
    import re

    root = Path(__file__).resolve().parents[1]
    doc = json.loads((root / "docs" / "data" / "general-loading.summary.json").read_text())
    text = (root / "docs" / "preferential-growth-conditions.md").read_text()
    section = text[text.index("## 6. General loading") : text.index("## 7.")]
    rows = [line for line in section.splitlines() if re.match(r"^\| (rotation|cycle)", line)]
    assert len(rows) == len(doc["summary"]) == 6
    for line, r in zip(rows, doc["summary"]):
        cell = line.split("|")[2].strip()
        want = f"{r['estimate']:.4g} [{r['ci'][0]:.4g}, {r['ci'][1]:.4g}]"
        assert cell == want, (line, want)
