"""Writing a report directory atomically (:func:`write_report`) and reading it back."""

from __future__ import annotations

import json
import warnings
from pathlib import Path

from forcenet._safeio import StagedDir, display, write_error
from forcenet.errors import FileFormatError, InputError
from forcenet.report.model import SCHEMA, Report


def write_report(
    report: Report, out_dir, *, html: bool = False, dpi: int = 150, write_more=None
) -> Path:
    """Write ``report.md``, ``report.json``, the figures and optionally ``report.html``.

    The whole set is staged in ``out_dir/.sets/`` and switched in one step
    (:class:`forcenet._safeio.StagedDir`): a reader of ``out_dir`` sees either the
    complete earlier report or the complete new one, never a mix, also after a kill
    at any moment. Figures of an earlier report that the new one lacks disappear with
    the switch; other files in ``out_dir`` are left alone. The directory is locked
    for the whole write (a second writer gets "locked by PID ...").

    Parameters
    ----------
    report : Report
    out_dir : str or path-like
        Created (with the umask's permissions) if missing.
    html : bool
        Also write ``report.html`` with the figures inline.
    dpi : int
        Resolution of the PNG figures.
    write_more : callable(pathlib.Path), optional
        Writes more files of the same set into the staging folder it is given
        (e.g. the pooled ``ensemble.md``), so they switch together with the report.

    Returns
    -------
    pathlib.Path
        Path of ``report.md``.

    Raises
    ------
    InputError
        ``report`` is not a Report, or ``out_dir`` is a file.
    WriteError
        Disk full, file-size limit or permission while writing any file (the message
        names it); the earlier report stays complete.
    LockedError
        Another process is writing ``out_dir``.
    """
    import matplotlib

    if not isinstance(report, Report):
        raise InputError(f"write_report needs a Report, got {type(report).__name__}")
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise InputError(f"--out {str(out)!r} exists and is not a directory")
    legacy = {"report.md", "report.json", "report.html"}
    if (out / "report.json").is_file() and not (out / "report.json").is_symlink():
        try:  # a report written by an older forcenet: adopt its figures into the set
            old = json.loads((out / "report.json").read_text(encoding="utf-8"))
            legacy |= {
                f["file"]
                for f in old.get("figures", [])
                if "/" not in f["file"] and f["file"].endswith(".png")
            }
        except (ValueError, KeyError, TypeError, OSError):
            pass
    with StagedDir(out, legacy_names=legacy) as stage:
        tmp = stage.dir
        figs_ok = []
        if report._figure_makers:
            import matplotlib.pyplot as plt

            with matplotlib.rc_context({"font.size": 9, "savefig.dpi": dpi}):
                for name, maker in report._figure_makers:
                    try:
                        fig = maker()
                        fig.savefig(tmp / name, dpi=dpi)
                        plt.close(fig)
                        figs_ok.append(name)
                    except OSError as exc:  # disk full, ulimit -f: an error, not a warning
                        plt.close("all")
                        raise write_error(out / name, exc) from None
                    except Exception as exc:  # noqa: BLE001 - report the figure as missing
                        plt.close("all")
                        (tmp / name).unlink(missing_ok=True)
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
        parts = [("report.md", report.to_markdown)]
        if html:
            parts.append(("report.html", lambda: report.to_html(tmp)))
        parts.append(("report.json", report.to_json))
        for name, render in parts:
            try:
                (tmp / name).write_text(render(), encoding="utf-8")
            except OSError as exc:
                raise write_error(out / name, exc) from None
        if write_more is not None:
            try:
                write_more(tmp)
            except FileFormatError as exc:  # name the output, not the staging folder
                raise type(exc)(str(exc).replace(display(tmp), display(out))) from None
            except OSError as exc:
                raise write_error(out / Path(exc.filename or "").name, exc) from None
        stage.commit(last="report.json")
    return out / "report.md"


def read_report(path) -> dict:
    """Load a ``report.json`` (or the one in a report directory) and check its schema.

    Parameters
    ----------
    path : str or os.PathLike
        A ``report.json`` file or a report directory.

    Returns
    -------
    dict
        The report's JSON content (schema ``forcenet-report/1``, keys in ``docs/report-
        json.md``).

    Raises
    ------
    FileFormatError
        If a file is missing, unreadable or not in the expected format.
    """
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
