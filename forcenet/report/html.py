"""Rendering a report as one self-contained HTML page, figures inline (``report.html``).

Writes the blocks of :func:`forcenet.report._document.build_document`, the sections of
``report.md``: at the top one card per paper claim (the paper's number, ours with its 95%
CI, a coloured verdict mark with its words, a thumbnail linking to the figure), a table
of contents, every section with an id. Figures are inlined as base64 PNG; wide tables
scroll inside their own box, so the page never scrolls sideways.
"""

from __future__ import annotations

import base64
import html as _html
import io
import re
from pathlib import Path

from forcenet.report._document import (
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
from forcenet.report._format import AGREEMENT_LABELS, _fmt_ci, _mark, fmt

#: Width in pixels of the claim cards' thumbnails.
THUMB_WIDTH = 256

_CSS = """
*{box-sizing:border-box}
body{font-family:system-ui,-apple-system,'Segoe UI',Roboto,sans-serif;color:#1f2328;
 max-width:1200px;margin:0 auto;padding:1.5em 24px 4em;line-height:1.45;font-size:15px}
h1{font-size:1.6em;margin:.2em 0 .6em}h2{border-bottom:1px solid #d0d7de;padding-bottom:.2em;
 margin-top:2em}h3{margin-top:1.6em}h4{margin-top:1.4em;font-size:1.02em}
code{background:#eff1f3;padding:0 .25em;border-radius:3px;font-size:90%;
 overflow-wrap:anywhere}
a{color:#0969da;text-decoration:none}a:hover{text-decoration:underline}
blockquote{border-left:4px solid #d0d7de;margin:1em 0;padding:.1em 1em;color:#444}
.tw{overflow-x:auto;max-width:100%;margin:.6em 0}
table{border-collapse:collapse;font-size:85%}
td,th{border:1px solid #d0d7de;padding:3px 7px;vertical-align:top;overflow-wrap:break-word}
th{background:#f6f8fa;text-align:left}
td code{overflow-wrap:normal}
table.summary td,table.states td,table.num td{white-space:nowrap}
table.summary td:last-child{white-space:normal;min-width:18em}
table.states{font-size:76%}table.states td,table.states th{padding:2px 5px}
figure{margin:1.2em 0}figure img{max-width:100%;height:auto;display:block}
figcaption{font-size:88%;color:#444;max-width:60em;margin-top:.3em}
nav.toc ul{margin:.2em 0;padding-left:1.4em}nav.toc>ul>li{margin:.25em 0}
nav.toc{background:#f6f8fa;border:1px solid #d0d7de;border-radius:6px;padding:.6em 1em}
.mark{display:inline-block;white-space:nowrap;font-weight:600;border-radius:1em;
 padding:0 .55em;font-size:90%}
.mark.consistent{background:#dafbe1;color:#116329}
.mark.differs{background:#ffebe9;color:#a40e26}
.mark.not_tested{background:#eaeef2;color:#57606a}
.legend{font-size:90%;color:#444}
.cards{display:grid;grid-template-columns:repeat(auto-fill,minmax(440px,1fr));gap:14px}
.card{border:1px solid #d0d7de;border-radius:8px;padding:.7em .8em;background:#fff;
 display:grid;grid-template-columns:minmax(0,1fr) 150px;gap:.2em .9em;min-width:0}
.card .body{display:flex;flex-direction:column;gap:.3em;min-width:0}
.card.consistent{border-top:5px solid #1a7f37}.card.differs{border-top:5px solid #cf222e}
.card.not_tested{border-top:5px solid #8c959f}.card.mixed{border-top:5px solid #bf8700}
.card .claim{font-weight:600;margin:0}.card p{margin:0}
.card .k{color:#57606a;font-size:88%;margin-right:.3em}
.card .reading{display:flex;flex-wrap:wrap;gap:.1em .45em;align-items:baseline}
.card .ci{white-space:nowrap;color:#333;font-size:92%}
.card .thumb img{width:150px;height:auto;max-height:220px;object-fit:contain;
 object-position:top;border:1px solid #eaeef2;display:block}
.card details{font-size:88%;color:#333}.card summary{cursor:pointer;color:#0969da}
.card .links{font-size:88%}
"""


def render_html(report, figure_dir=None) -> str:
    """A self-contained HTML page: the report's sections, figures inline (base64).

    Parameters
    ----------
    report : Report
        A built report (:func:`forcenet.report.build_report`).
    figure_dir : str or os.PathLike, optional
        Directory holding the report's PNG figures; figures found there are inlined.

    Returns
    -------
    str
        The HTML page (what :meth:`Report.to_html` returns).
    """
    fdir = Path(figure_dir or ".")
    out = [
        "<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'>",
        "<meta name='viewport' content='width=device-width, initial-scale=1'>",
        f"<title>{_html.escape(report.title)}</title>",
        f"<style>{_CSS}</style></head><body>",
    ]
    for b in build_document(report):
        if isinstance(b, Heading):
            out.append(f"<h{b.level} id='{b.id}'>{_inline(b.text)}</h{b.level}>")
        elif isinstance(b, Para):
            cls = f" class='{b.cls}'" if b.cls else ""
            out.append(f"<p{cls}>{_inline(b.text)}</p>")
        elif isinstance(b, Quote):
            out.append(f"<blockquote>{_inline(b.text)}</blockquote>")
        elif isinstance(b, Items):
            ul = _items(b)
            out.append(f"<nav class='toc'>{ul}</nav>" if b.cls == "toc" else ul)
        elif isinstance(b, Table):
            out.append(_table(b))
        elif isinstance(b, Figure):
            out.append(_figure(b, fdir))
        elif isinstance(b, Cards):
            out.append(_cards(b, fdir))
    out.append("</body></html>")
    return "\n".join(out) + "\n"


def _inline(text: str) -> str:
    """Escape text and render the inline Markdown marks the report uses."""
    t = _html.escape(str(text), quote=False)
    t = re.sub(r"`([^`]*)`", r"<code>\1</code>", t)
    t = re.sub(r"\[([^\]]+)\]\((#[A-Za-z0-9_-]+)\)", r"<a href='\2'>\1</a>", t)
    t = re.sub(r"\*\*([^*]*)\*\*", r"<b>\1</b>", t)
    t = re.sub(r"(?<![\w*])\*([^*]+)\*(?![\w*])", r"<i>\1</i>", t)
    return t


_MARKS = {_mark(k): k for k in AGREEMENT_LABELS}


def _cell(text: str) -> str:
    if text in _MARKS:
        return _mark_span(_MARKS[text])
    return _inline(text)


def _mark_span(agreement: str) -> str:
    return f"<span class='mark {agreement}'>{_html.escape(_mark(agreement))}</span>"


def _items(block: Items) -> str:
    out = ["<ul>"]
    for it in block.items:
        if isinstance(it, tuple):
            text, sub = it
            out.append(f"<li>{_inline(text)}{_items(sub)}</li>")
        else:
            out.append(f"<li>{_inline(it)}</li>")
    out.append("</ul>")
    return "".join(out)


def _table(b: Table) -> str:
    h = "".join(f"<th>{_inline(c)}</th>" for c in b.header)
    rows = []
    for k, r in enumerate(b.rows):
        cells = [_cell(str(c)) for c in r]
        if b.links is not None and b.links[k]:
            cells[0] = f"<a href='#{b.links[k]}'>{cells[0]}</a>"
        rows.append("<tr>" + "".join(f"<td>{c}</td>" for c in cells) + "</tr>")
    cls = f" class='{b.cls}'" if b.cls else ""
    body = "".join(rows)
    return (
        f"<div class='tw'><table{cls}><thead><tr>{h}</tr></thead><tbody>{body}</tbody>"
        "</table></div>"
    )


def _png(path: Path, width: int | None = None) -> str | None:
    """``data:`` URI of a PNG (scaled down to ``width`` pixels when given), or None."""
    if not path.is_file():
        return None
    data = path.read_bytes()
    if width is not None:
        try:
            from PIL import Image

            with Image.open(io.BytesIO(data)) as im:
                if im.width > width:
                    im = im.convert("RGB")
                    im.thumbnail((width, 10 * width))
                    buf = io.BytesIO()
                    im.save(buf, format="PNG", optimize=True)
                    data = buf.getvalue()
        except Exception:  # noqa: BLE001 - no or a broken Pillow: the full image, scaled by CSS
            pass
    return "data:image/png;base64," + base64.b64encode(data).decode("ascii")


def _figure(b: Figure, fdir: Path) -> str:
    src = _png(fdir / b.file)
    cap = f"<figcaption>{_inline(b.caption)}</figcaption>"
    if src is None:
        return f"<figure id='{b.id}'><p>[figure {_html.escape(b.file)} not drawn]</p>{cap}</figure>"
    alt = _html.escape(re.sub(r"[`*]", "", b.caption), quote=True)
    return f"<figure id='{b.id}'><img alt=\"{alt}\" src='{src}'>{cap}</figure>"


def _cards(block: Cards, fdir: Path) -> str:
    out = [
        "<p class='legend'>A card's top border takes the colour of its mark (amber: the two "
        "readings disagree); the thumbnail links to the figure in the report.</p>",
        "<div class='cards'>",
    ]
    for c in block.cards:
        worst = _overall(c)
        parts = [f"<article class='card {worst}' id='{c.id}'><div class='body'>"]
        parts.append(f"<p class='claim'>{_inline(c.claim)}</p>")
        parts.append(f"<p><span class='k'>paper</span>{_inline(c.paper)}</p>")
        for r in c.readings:
            parts.append(
                f"<div class='reading'>{_mark_span(r.agreement)}<span class='k'>"
                f"{_html.escape(r.label)}</span><b>{_html.escape(fmt(r.ours))}</b>"
                f"<span class='ci'>95% CI {_html.escape(_fmt_ci(r.ci))}</span></div>"
            )
        verdicts = "".join(
            f"<p>{_html.escape(r.label)}: {_inline(r.verdict)}</p>"
            if len(c.readings) > 1
            else f"<p>{_inline(r.verdict)}</p>"
            for r in c.readings
        )
        parts.append(f"<details><summary>verdict in full</summary>{verdicts}</details>")
        if c.test_id:
            words = "test section" if c.test_id.startswith("test-") else "why it did not run"
            parts.append(f"<p class='links'><a href='#{c.test_id}'>{words}</a></p>")
        parts.append("</div>")
        src = _png(fdir / c.figure, THUMB_WIDTH) if c.figure else None
        if src is not None:
            parts.append(
                f"<a class='thumb' href='#{figure_id(c.figure)}' title='go to the figure'>"
                f"<img alt='figure of claim {c.id[6:]}: {_html.escape(c.figure)}' "
                f"src='{src}'></a>"
            )
        parts.append("</article>")
        out.append("".join(parts))
    out.append("</div>")
    return "\n".join(out)


def _overall(card) -> str:
    """The card's colour: the readings' common mark, ``mixed`` when they differ."""
    marks = {r.agreement for r in card.readings}
    return marks.pop() if len(marks) == 1 else "mixed"
