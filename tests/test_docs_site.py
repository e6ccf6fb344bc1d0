"""The Sphinx site: the user guides (MyST) beside the API reference, public import paths.

Builds the site as ``make docs`` does (``-W``: a warning fails), into a temporary
directory; about a minute, so marked slow.
"""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.slow
def test_site_builds_with_guides_public_paths_and_footer(tmp_path):
    pytest.importorskip("myst_parser")
    out = tmp_path / "html"
    r = subprocess.run(
        [sys.executable, "-m", "sphinx", "-W", "--keep-going", "-b", "html", "-q",
         "-c", str(ROOT / "docs" / "api"), str(ROOT / "docs"), str(out)],
        capture_output=True, text=True, timeout=1200,
    )  # fmt: skip
    assert r.returncode == 0, r.stderr[-4000:]
    guides = sorted(p.stem for p in (ROOT / "docs").glob("*.md"))
    assert len(guides) >= 10
    for g in guides:
        assert (out / f"{g}.html").is_file(), g
    index = (out / "index.html").read_text()
    assert 'href="growth.html"' in index and 'href="api/index.html"' in index
    gen = out / "api" / "generated"
    assert (gen / "forcenet.growth.hydrostatic_growth.html").is_file()
    assert (gen / "forcenet.datasets.open_dataset.html").is_file()
    assert not list(gen.glob("forcenet.growth.twostate*"))  # no internal paths
    footer = re.search(r'<div class="footer">(.*?)</div>', index, re.S).group(1)
    assert "the forcenet developers" in footer and "(c). |" not in footer
