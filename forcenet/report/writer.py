"""Writing a report directory atomically (:func:`write_report`) and reading it back."""

from __future__ import annotations

import json
import os
import shutil
import tempfile
import warnings
from pathlib import Path

from forcenet.errors import FileFormatError, InputError
from forcenet.report.model import SCHEMA, Report


def write_report(report: Report, out_dir, *, html: bool = False, dpi: int = 150) -> Path:
    """Write ``report.md``, ``report.json``, the figures and optionally ``report.html``.

    Everything is first written into a temporary directory next to ``out_dir``; each
    file is then moved into place with an atomic rename, ``report.json`` last, so an
    interrupted write never leaves a half-written file and a ``report.json`` always
    belongs to a complete report. Figures of an earlier report in ``out_dir`` that the
    new one does not have are removed; other files in ``out_dir`` are left alone.

    Returns
    -------
    pathlib.Path
        Path of ``report.md``.
    """
    import matplotlib

    if not isinstance(report, Report):
        raise InputError(f"write_report needs a Report, got {type(report).__name__}")
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise InputError(f"--out {str(out)!r} exists and is not a directory")
    out.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=".report-tmp-", dir=out))
    figs_ok = []
    try:
        if report._figure_makers:
            import matplotlib.pyplot as plt

            with matplotlib.rc_context({"font.size": 9, "savefig.dpi": dpi}):
                for name, maker in report._figure_makers:
                    try:
                        fig = maker()
                        fig.savefig(tmp / name, dpi=dpi)
                        plt.close(fig)
                        figs_ok.append(name)
                    except Exception as exc:  # noqa: BLE001 - report the figure as missing
                        plt.close("all")
                        warnings.warn(
                            f"report: figure {name} failed: {exc}", RuntimeWarning, stacklevel=2
                        )
        if len(figs_ok) != len(report._figure_makers):
            from dataclasses import replace

            keep = set(figs_ok)
            report = replace(
                report,
                figures=tuple(f for f in report.figures if f["file"] in keep),
                tests=tuple(
                    replace(t, figures=tuple(x for x in t.figures if x in keep))
                    for t in report.tests
                ),
            )
        (tmp / "report.md").write_text(report.to_markdown(), encoding="utf-8")
        if html:
            (tmp / "report.html").write_text(report.to_html(tmp), encoding="utf-8")
        (tmp / "report.json").write_text(report.to_json(), encoding="utf-8")
        old = set()
        if (out / "report.json").exists():
            try:
                old = {
                    f["file"]
                    for f in json.loads((out / "report.json").read_text()).get("figures", [])
                }
            except (ValueError, KeyError, TypeError, OSError):
                old = set()
        names = figs_ok + ["report.md"] + (["report.html"] if html else []) + ["report.json"]
        for name in names:
            os.replace(tmp / name, out / name)
        for name in old - set(figs_ok):
            if "/" not in name and name.endswith(".png"):
                (out / name).unlink(missing_ok=True)
        if not html:
            (out / "report.html").unlink(missing_ok=True)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return out / "report.md"


def read_report(path) -> dict:
    """Load a ``report.json`` (or the one in a report directory) and check its schema."""
    p = Path(path)
    if p.is_dir():
        p = p / "report.json"
    try:
        d = json.loads(p.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise FileFormatError(f"report {str(p)!r} does not exist") from None
    except ValueError as exc:
        raise FileFormatError(f"report {str(p)!r} is not valid JSON: {exc}") from None
    if not isinstance(d, dict) or d.get("schema") != SCHEMA:
        got = d.get("schema") if isinstance(d, dict) else type(d).__name__
        raise FileFormatError(f"report {str(p)!r} has schema {got!r}; expected {SCHEMA!r}")
    return d
