"""The report of a study directory: the tidy table files and the figure of all metrics."""

from __future__ import annotations

import os
from pathlib import Path

from forcenet.workflows.study.metrics import METRICS
from forcenet.workflows.study.table import study_table, write_table

__all__ = ["report_study"]


def report_study(out, *, figures: bool = True, alpha: float = 0.05) -> dict:
    """Pool a study over its seeds and write ``table.csv``, ``table.json``, ``study.png``.

    Parameters
    ----------
    out : path
        A study directory (``forcenet study run ... --out DIR``); the files go there.
    figures : bool
        Draw ``study.png`` (one panel per metric: pooled estimate vs level, 95% CI band).
    alpha : float
        1 - confidence level.

    Returns
    -------
    dict
        ``table`` (StudyTable), ``csv``, ``json`` and ``figure`` (path or None).

    Raises
    ------
    InputError
        ``out`` is not a study directory or no member has finished.
    """
    table = study_table(out, alpha=alpha)
    files = write_table(table, out)
    fig_path = None
    if figures:
        from forcenet.plot import save
        from forcenet.plot.study import study_panels

        titles = {k: m.title for k, m in METRICS.items()}
        fig = study_panels(table, titles=titles)
        fig_path = Path(out) / "study.png"
        tmp = Path(out) / ".study.tmp.png"
        save(fig, tmp)
        os.replace(tmp, fig_path)
        fig_path = str(fig_path)
    return {"table": table, **files, "figure": fig_path}
