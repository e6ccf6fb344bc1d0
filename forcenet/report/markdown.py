"""Rendering a report as Markdown (``report.md``).

Writes the blocks of :func:`forcenet.report._document.build_document`: contents, the
paper's claims (a table with a verdict mark per reading), the summary of tests, one list
of the tests that do not apply with the reason, run sections, one section per test that
ran, further figures. Every section starts with an ``<a id="...">`` anchor, the ids of
the HTML page, so the contents' links work in both.
"""

from __future__ import annotations

from forcenet.report._document import (
    SUMMARY_COLUMNS,
    Cards,
    Figure,
    Heading,
    Items,
    Para,
    Quote,
    Table,
    build_document,
    figure_id,
)
from forcenet.report._format import _fmt_ci, _mark, fmt

__all__ = ["SUMMARY_COLUMNS", "render_markdown"]


def _md_escape(text: str) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ")


def _table(header, rows) -> list[str]:
    out = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for r in rows:
        out.append("| " + " | ".join(_md_escape(x) for x in r) + " |")
    return out


def _items(block: Items, indent: str = "") -> list[str]:
    out = []
    for it in block.items:
        if isinstance(it, tuple):
            text, sub = it
            out.append(f"{indent}- {text}")
            out += _items(sub, indent + "  ")
        else:
            out.append(f"{indent}- {it}")
    return out


def _cards(block: Cards) -> list[str]:
    """The claims as one table (a mark per reading), then each verdict in full."""
    two = any(len(c.readings) > 1 for c in block.cards)
    if two:
        header = [
            "claim",
            "paper",
            "ours, reading 1",
            "95% CI",
            "verdict, reading 1",
            "ours, reading 2",
            "95% CI",
            "verdict, reading 2",
            "figure",
        ]
    else:
        header = ["claim", "paper", "ours", "95% CI", "verdict", "figure"]
    rows = []
    for c in block.cards:
        row = [c.claim, c.paper]
        for k in range(2 if two else 1):
            if k < len(c.readings):
                r = c.readings[k]
                row += [fmt(r.ours), _fmt_ci(r.ci), _mark(r.agreement)]
            else:
                row += ["-", "-", "-"]
        row.append(f"[figure](#{figure_id(c.figure)})" if c.figure else "-")
        rows.append(row)
    out = _table(header, rows) + ["", "Verdicts in full:", ""]
    for k, c in enumerate(block.cards, 1):
        text = "; ".join(
            (f"{r.label}: " if len(c.readings) > 1 else "") + r.verdict for r in c.readings
        )
        link = f" ([test](#{c.test_id}))" if c.test_id else ""
        out.append(f"{k}. {c.claim}: {text}{link}")
    return out


def render_markdown(report) -> str:
    """The Markdown text of a report (what :meth:`Report.to_markdown` returns).

    Parameters
    ----------
    report : Report
        A built report (:func:`forcenet.report.build_report`).

    Returns
    -------
    str
        Markdown: contents, claims table, summary table, the tests that do not apply,
        run sections, one section per test that ran, further figures.
    """
    L: list[str] = []
    for b in build_document(report):
        if isinstance(b, Heading):
            if b.level > 1:
                L.append(f'<a id="{b.id}"></a>')
                L.append("")
            L += ["#" * b.level + " " + b.text, ""]
        elif isinstance(b, Para):
            L += [b.text, ""]
        elif isinstance(b, Quote):
            L += [f"> {b.text}", ""]
        elif isinstance(b, Items):
            L += _items(b) + [""]
        elif isinstance(b, Table):
            L += _table(b.header, b.rows) + [""]
        elif isinstance(b, Figure):
            L += [f'<a id="{b.id}"></a>', "", f"![{b.id}]({b.file})", "", f"*{b.caption}*", ""]
        elif isinstance(b, Cards):
            L += _cards(b) + [""]
    return "\n".join(L).rstrip() + "\n"
