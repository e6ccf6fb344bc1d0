"""Statistical test reports of a trajectory: ``report.md``, ``report.json``, figures.

:func:`build_report` gathers every test that applies to a trajectory (growth Eq. 4,
5 and 6, growth kernel, force tails, preferential attachment, model comparison) and a
run section (engine, parameters, seed, N, porosity, coordination, states with their
equilibrium diagnostics) into a frozen :class:`Report`. A report never computes a
statistic itself: every number comes from an analysis module's result object
(:mod:`forcenet.growth`, :mod:`forcenet.tails`, :mod:`forcenet.network.attachment`, ...), or
from the :class:`~forcenet.core.snapshot.Snapshot` properties. Tests whose requirements a
trajectory does not meet (one frame, no hydrostatic pair, no deviatoric increment)
are kept in the report as *skipped* with the reason.

:func:`write_report` writes ``DIR/report.md``, ``DIR/report.json`` (keys documented in
``docs/report-json.md``, schema ``forcenet-report/1``), ``DIR/*.png`` and optionally
``DIR/report.html`` with the figures inline, atomically: everything is written into a
temporary sibling directory which then replaces ``DIR``.

Every float in a report is rounded once, to :data:`SIG_DIGITS` significant digits,
when the report is built; the Markdown shows exactly those values, so the numbers in
``report.md`` equal those in ``report.json``, except that pressures and stresses are
shown in kN/m (the JSON's N/m value divided by 1000, same digits).

The package, in the order data flows through it (imports point the other way):
``_format`` (number handling), :mod:`~forcenet.report.markdown` and
:mod:`~forcenet.report.html` (rendering), :mod:`~forcenet.report.model` (the frozen
data model), :mod:`~forcenet.report.runs` (loading trajectories, the run section),
:mod:`~forcenet.report.sections` (the collectors of each family of tests, with their
shared machinery), :mod:`~forcenet.report.builder` (:func:`build_report`),
:mod:`~forcenet.report.writer` (:func:`write_report`, :func:`read_report`) and
:mod:`~forcenet.report.pooled` (pooled ensemble tests).
"""

from __future__ import annotations

from forcenet.report._format import SIG_DIGITS, fmt, fmt_ci, round_sig
from forcenet.report.builder import build_report
from forcenet.report.markdown import SUMMARY_COLUMNS, render_markdown
from forcenet.report.model import (
    SCHEMA,
    HypothesisTest,
    Report,
    ReportOptions,
    RunInfo,
)
from forcenet.report.pooled import pooled_markdown, write_pooled
from forcenet.report.runs import HYDROSTATIC_QP as HYDROSTATIC_QP
from forcenet.report.sections.network import COMPARISON_COLUMNS as COMPARISON_COLUMNS
from forcenet.report.writer import read_report, write_report

__all__ = [
    "SCHEMA",
    "SIG_DIGITS",
    "HypothesisTest",
    "RunInfo",
    "Report",
    "ReportOptions",
    "build_report",
    "write_report",
    "read_report",
    "fmt",
    "fmt_ci",
    "round_sig",
    "SUMMARY_COLUMNS",
    "render_markdown",
    "pooled_markdown",
    "write_pooled",
]
