"""report.html in a real browser (Debian's headless chromium): every image loads, every
in-page link reaches an element id, and nothing makes the page wider than 1280 px.

The page is copied with a script appended that writes its findings as JSON into the DOM;
``chromium --headless --dump-dom`` prints the DOM once the page has loaded, and the test
reads the findings back. The same check run on a deliberately broken copy (an image
that does not decode, a link to a missing id, a table wider than the window) shows that
it catches each fault.

Skipped when chromium is not installed, unless ``FORCENET_REQUIRE_BROWSER=1`` (CI sets
it after installing chromium), which turns the absence into a failure.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
from pathlib import Path

import pytest

os.environ.setdefault("MPLBACKEND", "Agg")

from forcenet import report as R  # noqa: E402
from forcenet.io.synthetic import make_packing, make_scaled_trajectory, scaled_sequence  # noqa: E402
from forcenet.workflows.reproduce import paper_claims  # noqa: E402

WIDTH = 1280

_CHECK = """
<script>
window.addEventListener('load', function () {
  var imgs = Array.prototype.slice.call(document.images);
  var broken = imgs.filter(function (i) { return !(i.complete && i.naturalWidth > 0); })
                   .map(function (i) { return i.alt || i.src.slice(0, 40); });
  var links = Array.prototype.slice.call(document.querySelectorAll('a[href^="#"]'));
  var dangling = links.map(function (a) { return a.getAttribute('href').slice(1); })
                      .filter(function (id) { return !document.getElementById(id); });
  var se = document.scrollingElement || document.documentElement;
  var out = {images: imgs.length, broken: broken, links: links.length, dangling: dangling,
             scroll_width: se.scrollWidth, inner_width: window.innerWidth,
             ids: document.querySelectorAll('[id]').length};
  var pre = document.createElement('pre');
  pre.id = 'forcenet-browser-check';
  pre.style.display = 'none';
  pre.textContent = JSON.stringify(out);
  document.body.appendChild(pre);
});
</script>
"""


def _chromium() -> str:
    exe = shutil.which("chromium") or shutil.which("chromium-browser")
    if exe is None and Path("/usr/bin/chromium").exists():
        exe = "/usr/bin/chromium"
    if exe is None:
        if os.environ.get("FORCENET_REQUIRE_BROWSER") == "1":
            pytest.fail("FORCENET_REQUIRE_BROWSER=1 but no chromium is installed")
        pytest.skip("chromium not installed (FORCENET_REQUIRE_BROWSER=1 makes this a failure)")
    return exe


def _start(exe: str, html: str, work: Path) -> tuple[subprocess.Popen, Path]:
    """Start chromium on ``html`` (with the check script) in ``work``."""
    work.mkdir(parents=True, exist_ok=True)
    page = work / "page.html"
    page.write_text(html.replace("</body>", _CHECK + "</body>"), encoding="utf-8")
    argv = [
        exe,
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--disable-quic",
        "--no-first-run",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        f"--user-data-dir={work / 'profile'}",
        f"--window-size={WIDTH},900",
        "--hide-scrollbars",
        "--virtual-time-budget=5000",
        "--dump-dom",
        page.as_uri(),
    ]
    proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    return proc, page


def _result(proc: subprocess.Popen) -> dict:
    try:
        out, err = proc.communicate(timeout=120)
    except subprocess.TimeoutExpired:
        proc.kill()
        out, err = proc.communicate()
    m = re.search(r'<pre id="forcenet-browser-check"[^>]*>(.*?)</pre>', out, re.S)
    assert m, f"chromium printed no check result (exit {proc.returncode}): {err[-1500:]}"
    text = m.group(1).replace("&quot;", '"').replace("&lt;", "<").replace("&gt;", ">")
    return json.loads(text.replace("&amp;", "&"))


def _check(exe: str, pages: dict[str, str], tmp: Path) -> dict[str, dict]:
    """The findings of every page, the browsers run side by side."""
    procs = {name: _start(exe, html, tmp / name)[0] for name, html in pages.items()}
    return {name: _result(p) for name, p in procs.items()}


@pytest.fixture(scope="module")
def report_html(tmp_path_factory):
    """A report over a hydrostatic and a deviatoric run with the paper's claims
    (cards, thumbnails, figures, skipped tests, wide tables): report.html as text."""
    hydro = make_scaled_trajectory(
        [10.0, 200.0, 210.0, 300.0, 500.0, 1000.0], n=300, noise=0.03, seed=4
    )
    s = make_packing(300, seed=5, pressure=1000.0)
    iso = scaled_sequence(
        s, [(1000.0, 1000.0), (950.0, 1050.0), (900.0, 1100.0), (890.0, 1110.0)], noise=0.02, rng=1
    )
    rep = R.build_report({"hydrostatic": hydro, "isobaric": iso}, attachment=False, compare=False)
    rep = rep.with_claims(paper_claims(rep))
    out = tmp_path_factory.mktemp("browser-report")
    R.write_report(rep, out, html=True, dpi=60)  # small figures: quick to draw
    return (out / "report.html").read_text(encoding="utf-8"), len(rep.claims)


def _broken(html: str) -> str:
    """A copy of ``html`` with three faults: an image that does not decode, a link to
    a missing id and a table wider than the window (each shows in its own finding)."""
    first_img = re.search(r"src='data:image/png;base64,[^']*'", html)
    assert first_img, "the report has no inline image to break"
    html = (
        html[: first_img.start()]
        + "src='data:image/png;base64,bm90IGEgcG5n'"
        + html[first_img.end() :]
    )
    wide = (
        "<table><tr>"
        + "".join(f"<td>column_{k}_without_breaks</td>" for k in range(60))
        + "</tr></table>"
    )
    return html.replace(
        "</body>", f"<p><a href='#no-such-section'>a link to nowhere</a></p>{wide}</body>"
    )


def test_report_loads_links_and_fits_in_a_browser(report_html, tmp_path):
    exe = _chromium()
    report_html, _ = report_html
    res = _check(exe, {"report": report_html, "broken": _broken(report_html)}, tmp_path)

    good = res["report"]
    # the real report: something to check, and nothing wrong
    assert good["inner_width"] == WIDTH
    assert good["images"] >= 5 and good["links"] >= 20 and good["ids"] >= 20, good
    assert good["broken"] == [], good["broken"]
    assert good["dangling"] == [], good["dangling"]
    assert good["scroll_width"] <= WIDTH, good

    # the broken copy: each of its three faults is caught, and nothing else
    bad = res["broken"]
    assert bad["images"] == good["images"] and len(bad["broken"]) == 1, bad
    assert bad["dangling"] == ["no-such-section"], bad
    assert bad["scroll_width"] > WIDTH, bad


def test_report_has_a_card_per_claim_and_a_contents(report_html):
    """The structure the browser check walks: one card per claim with a mark and words,
    a contents block, every heading with an id."""
    report_html, n_claims = report_html
    assert n_claims >= 9
    assert len(re.findall(r"<article class='card ", report_html)) == n_claims
    assert re.findall(r"<span class='mark (consistent|differs|not_tested)'>", report_html)
    for label in ("consistent", "differs", "not tested"):
        assert label in report_html
    assert "<nav class='toc'>" in report_html
    headings = re.findall(r"<h([1-4])( id='[^']+')?>", report_html)
    assert headings and all(h[1] for h in headings), "a heading without an id"
