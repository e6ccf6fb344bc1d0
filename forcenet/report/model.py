"""The report data model: HypothesisTest, RunInfo, Report, ReportOptions.

The number handling every part of a report shares (round once to
:data:`~forcenet.report._format.SIG_DIGITS` significant digits, print exactly those
digits) is in :mod:`forcenet.report._format`; the renderers in
:mod:`forcenet.report.markdown` and :mod:`forcenet.report.html`.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from forcenet.errors import InputError
from forcenet.report._document import FIGURE_OF
from forcenet.report._format import _agreement, _clean, _fmt_ci, _num, fmt
from forcenet.report.html import render_html
from forcenet.report.markdown import render_markdown

SCHEMA = "forcenet-report/1"

#: Run of the second reading of a two-reading claim when the claim does not name it
#: (``ours_2`` of :func:`forcenet.workflows.reproduce.paper_claims`).
SECOND_READING_RUN = "isobaric-compressed"


def _full(v):
    """A float at full precision for JSON (None/non-finite -> None)."""
    if v is None:
        return None
    v = float(v)
    return v if math.isfinite(v) else None


def _exact_dict(exact) -> dict | None:
    """The ``exact`` field of a test as JSON: unrounded ``estimate``, ``ci``, ``se``."""
    if exact is None:
        return None
    ci = exact.get("ci")
    return {
        "estimate": _full(exact.get("estimate")),
        "ci": None if ci is None else [_full(ci[0]), _full(ci[1])],
        "se": _full(exact.get("se")),
    }


# ---------------------------------------------------------------------------------------
# the report data model
# ---------------------------------------------------------------------------------------
@dataclass(frozen=True)
class HypothesisTest:
    """One test of a report: a claim, how it was tested and what came out.

    Parameters
    ----------
    name : str
        Stable identifier (``hydrostatic_growth``, ``deviatoric_growth_x``, ...).
    title, hypothesis, equation, method : str
        The claim in words, as an equation, and the statistical method.
    status : {"ok", "skipped", "error"}
        ``skipped``: the trajectory lacks what the test needs (``reason`` says what);
        ``error``: the analysis raised an unexpected exception (``reason`` holds it).
    run : str
        Label of the run (trajectory) the test was applied to.
    n : int or None
        Sample size (contacts, particles or events).
    estimate : float or None
        The tested quantity (``parameter`` names it, ``unit`` gives its unit).
    parameter : str
        Name of the estimated quantity (e.g. the slope of Eq. 4).
    unit : str
        Unit of ``estimate``, ``ci`` and ``prediction`` ("" for dimensionless).
    ci : tuple of float or None
        95% confidence interval of ``estimate``.
    p_value : float or None
        p-value of the test against ``prediction`` where the analysis gives one.
    prediction : float or None
        Value predicted by the paper's hypothesis.
    verdict : str
        One line, from the analysis result where it gives one.
    reason : str or None
        Why the test was skipped or what error it hit (None when ``status`` is ok).
    caveats : tuple of str
    frames : tuple of int
        Frame indices used.
    details : dict
        Further numbers of the analysis result (rounded), e.g. R^2, HC3 CI.
    figures : tuple of str
        File names of the figures of this test.
    paper : str or None
        The paper's own number for this claim, when it gives one.
    exact : dict or None
        The unrounded ``estimate``, ``ci`` and standard error ``se`` (None where the
        analysis gives none, e.g. a profile-likelihood CI), for pooling over ensemble
        members (:func:`forcenet.pooling.pool_tests`); ``estimate`` and ``ci`` above
        are rounded for display.
    """

    name: str
    title: str
    hypothesis: str
    equation: str
    method: str
    status: str = "ok"
    run: str = "run"
    n: int | None = None
    estimate: float | None = None
    ci: tuple | None = None
    p_value: float | None = None
    prediction: float | None = None
    parameter: str = ""
    unit: str = ""
    verdict: str = ""
    reason: str | None = None
    caveats: tuple = ()
    frames: tuple = ()
    details: Mapping[str, Any] = field(default_factory=dict)
    figures: tuple = ()
    paper: str | None = None
    exact: Mapping[str, Any] | None = None

    def to_dict(self) -> dict:
        """JSON-ready dict under the keys documented in ``docs/report-json.md``.

        Returns
        -------
        dict
            Every field; numbers rounded once (non-finite ones as None), ``ci`` as a
            two-element list, tuples as lists.
        """
        ci = None if self.ci is None else [_num(self.ci[0]), _num(self.ci[1])]
        return {
            "name": self.name,
            "title": self.title,
            "run": self.run,
            "status": self.status,
            "reason": self.reason,
            "hypothesis": self.hypothesis,
            "equation": self.equation,
            "method": self.method,
            "parameter": self.parameter,
            "unit": self.unit,
            "n": None if self.n is None else int(self.n),
            "estimate": _num(self.estimate),
            "ci": ci,
            "p_value": _num(self.p_value),
            "prediction": _num(self.prediction),
            "verdict": self.verdict,
            "caveats": list(self.caveats),
            "frames": [int(f) for f in self.frames],
            "paper": self.paper,
            "details": _clean(dict(self.details)),
            "figures": list(self.figures),
            "exact": _exact_dict(self.exact),
        }

    def summary(self) -> str:
        """One line: the estimate with its 95% CI, n, p, prediction and verdict.

        Returns
        -------
        str
            ``"<name>: <status> (<reason>)"`` for a test that did not run.
        """
        if self.status != "ok":
            return f"{self.name}: {self.status} ({self.reason})"
        return (
            f"{self.name}: {self.parameter} = {fmt(self.estimate)} "
            f"95% CI {_fmt_ci(self.ci)} (n={fmt(self.n)}, p={fmt(self.p_value)}, "
            f"prediction {fmt(self.prediction)}): {self.verdict}"
        )


@dataclass(frozen=True)
class RunInfo:
    """The run section of a report: what was simulated and in which states.

    Parameters
    ----------
    label : str
        Run label (the report's key of this run).
    data : mapping str -> Any
        The JSON-ready values (keys in ``docs/report-json.md``).
    """

    label: str
    data: Mapping[str, Any]

    def to_dict(self) -> dict:
        """The run section as a dict.

        Returns
        -------
        dict
            A shallow copy of ``data``.
        """
        return dict(self.data)


@dataclass(frozen=True)
class Report:
    """A complete report of one or several trajectories.

    Attributes
    ----------
    title : str
    runs : tuple of RunInfo
    tests : tuple of HypothesisTest
    network : dict
        Network summary per run label (degree, strength, clustering, ...).
    comparison : dict
        Per run label, the table of the contact network against the matched network
        models, or ``{"skipped": reason}``.
    figures : tuple of dict
        ``{"file", "caption", "test", "run"}``; the PNGs are produced by
        :func:`write_report` from ``_figure_makers``.
    claims : tuple of dict
        Paper claims next to our numbers (filled by :mod:`forcenet.workflows.reproduce`).
    created : str
        UTC time stamp of the report (ISO 8601).
    notes : tuple of str
        Free-text notes printed with the report.
    _figure_makers : tuple of (str, callable)
        Internal: file name and a function drawing the matplotlib figure of each
        figure, used by :func:`write_report`.
    """

    title: str
    runs: tuple
    tests: tuple
    network: Mapping[str, Any] = field(default_factory=dict)
    comparison: Mapping[str, Any] = field(default_factory=dict)
    figures: tuple = ()
    claims: tuple = ()
    created: str = ""
    notes: tuple = ()
    _figure_makers: tuple = field(default=(), repr=False, compare=False)

    def test(self, name: str, run: str | None = None) -> HypothesisTest:
        """The test named ``name`` (of run ``run`` if given); KeyError if absent.

        Parameters
        ----------
        name : str
            Test name (e.g. ``hydrostatic_growth``).
        run : str, optional
            Run label, for a report over several runs.

        Returns
        -------
        HypothesisTest
            The first matching test.

        Raises
        ------
        KeyError
            If the requested entry does not exist.
        """
        for t in self.tests:
            if t.name == name and (run is None or t.run == run):
                return t
        raise KeyError(f"no test named {name!r}" + (f" in run {run!r}" if run else ""))

    def to_dict(self) -> dict:
        """The JSON document (schema ``forcenet-report/1``).

        Returns
        -------
        dict
            ``schema``, ``forcenet_version``, ``title``, ``created``, ``runs`` (by
            label; also ``run`` for a single run), ``tests``, ``network``,
            ``comparison``, ``figures``, ``claims`` and ``notes``.
        """
        from forcenet._version import __version__

        out = {
            "schema": SCHEMA,
            "forcenet_version": __version__,
            "title": self.title,
            "created": self.created,
            "runs": {r.label: r.to_dict() for r in self.runs},
        }
        if len(self.runs) == 1:
            out["run"] = self.runs[0].to_dict()
        out["tests"] = [t.to_dict() for t in self.tests]
        out["network"] = _clean(dict(self.network))
        out["comparison"] = _clean(dict(self.comparison))
        out["figures"] = [dict(f) for f in self.figures]
        out["claims"] = [_clean(self._claim_view(c)) for c in self.claims]
        out["notes"] = list(self.notes)
        return out

    def _claim_view(self, claim: Mapping) -> dict:
        """A claim with what the renderers show beside it: ``agreement`` (the test's
        prediction inside / outside the claim's 95% CI, or ``not_tested``) and
        ``figure`` (the figure of its test), ``agreement_2`` / ``figure_2`` for a
        second reading."""
        c = dict(claim)
        readings = [("", c.get("run"))]
        if "ours_2" in c:
            readings.append(("_2", c.get("run_2") or SECOND_READING_RUN))
        for suffix, run in readings:
            t = None
            if c.get("test") and run:
                try:
                    t = self.test(c["test"], run)
                except KeyError:
                    t = None
            ci = c.get(f"ci{suffix}")
            pred = t.prediction if t is not None and t.status == "ok" else None
            exact = (t.exact or {}).get("ci") if t is not None else None
            if exact is not None and ci is not None and tuple(ci) == tuple(t.ci or ()):
                ci = exact  # the claim is the test's estimate: judge on the unrounded CI
            if c.get(f"ours{suffix}") is None:
                ci = None
            c[f"agreement{suffix}"] = _agreement(ci, pred)
            c[f"figure{suffix}"] = self._figure_of(c.get("test"), run, FIGURE_OF)
        return c

    def _figure_of(self, test: str | None, run: str | None, fallback: Mapping) -> str | None:
        """The first figure of ``test`` on ``run`` (or of the test it borrows a figure
        from); the run's force-network picture for a claim without a test."""
        for name in (test, fallback.get(test)):
            for t in self.tests:
                if name and t.name == name and t.run == run and t.figures:
                    return t.figures[0]
        for f in self.figures:
            if f["run"] == run and f["test"] is None and f["file"].endswith("force_network.png"):
                return f["file"]
        return None

    def to_json(self) -> str:
        """:meth:`to_dict` as JSON text.

        Returns
        -------
        str
            Indented JSON (no NaN or infinity literals), ending in a newline.
        """
        return json.dumps(self.to_dict(), indent=2, allow_nan=False) + "\n"

    def summary(self) -> str:
        """The title and one :meth:`HypothesisTest.summary` line per test.

        Returns
        -------
        str
            Human-readable text, one line per test.
        """
        lines = [self.title]
        for t in self.tests:
            lines.append("  " + t.summary())
        return "\n".join(lines)

    def to_markdown(self) -> str:
        """The report as Markdown (:func:`~forcenet.report.markdown.render_markdown`).

        Returns
        -------
        str
            Markdown: claims table, summary table, run sections, one section per test.
        """
        return render_markdown(self)

    def to_html(self, figure_dir: str | os.PathLike | None = None) -> str:
        """The report as one self-contained HTML page.

        Parameters
        ----------
        figure_dir : str or os.PathLike, optional
            Directory holding the report's PNG figures; those found there are
            inlined (base64).

        Returns
        -------
        str
            The HTML page (:func:`~forcenet.report.html.render_html`).
        """
        return render_html(self, figure_dir)

    def with_claims(self, claims: Sequence[Mapping], notes: Sequence[str] = ()) -> Report:
        """A copy with the claim-by-claim table (used by :mod:`forcenet.workflows.reproduce`).

        Parameters
        ----------
        claims : sequence of mapping
            Rows of the claims table
            (:func:`forcenet.workflows.reproduce.paper_claims`).
        notes : sequence of str
            Notes added to the report's.

        Returns
        -------
        Report
            The copy.
        """
        from dataclasses import replace

        return replace(
            self, claims=tuple(dict(c) for c in claims), notes=tuple(self.notes) + tuple(notes)
        )


@dataclass(frozen=True)
class ReportOptions:
    """What a report computes and draws.

    Parameters
    ----------
    ref_p : float, N/m
        Reference pressure of the hydrostatic tests: the Eq. 4 increment starts at the
        hydrostatic frame whose measured pressure is nearest (paper: 0.2 kN/m), and it
        is p0 of the Eq. 5 collapse.
    hydrostatic_pair : tuple of int, optional
        Frame indices (ref, to) of the Eq. 4 test, overriding ``ref_p``.
    deviatoric_pair : tuple of int, optional
        Frame indices of the Eq. 6 test (default: the last pair of consecutive
        deviatoric frames, i.e. the final increment of an isobaric run).
    tails_frame : int
        Frame whose force distribution the tail test fits (default -1, the last).
    bootstrap : int
        Bootstrap resamples of the tail goodness-of-fit (0: none, faster).
    figures : bool
        Draw the figures.
    rng : int, Generator or None
        Seed of every randomised analysis (bootstrap, null models).
    which : {"total", "normal"}
        Force magnitude used by the growth tests.
    mesoscale : bool
        Compute the mesoscale network measures (communities, cycles, rigid clusters,
        persistence; :mod:`forcenet.report.sections.mesoscale`). Off by default (it
        adds about a second per frame at N = 1000); ``forcenet report --mesoscale``.
    attachment : bool
        Run the preferential-attachment tests of new contacts (False: recorded as
        skipped).
    compare : bool
        Compare the contact network with the matched network models (False: the
        comparison is recorded as skipped).

    Raises
    ------
    InputError
        ``ref_p`` is not a number > 0, ``which`` is not "total" or "normal", a frame
        pair is not two ints, or ``bootstrap`` is not an int >= 0.
    """

    ref_p: float = 200.0
    hydrostatic_pair: tuple | None = None
    deviatoric_pair: tuple | None = None
    tails_frame: int = -1
    bootstrap: int = 0
    figures: bool = True
    rng: Any = 0
    which: str = "total"
    attachment: bool = True
    compare: bool = True
    mesoscale: bool = False

    def __post_init__(self):
        if not (
            isinstance(self.ref_p, (int, float)) and math.isfinite(self.ref_p) and self.ref_p > 0
        ):
            raise InputError(f"ref_p must be a pressure > 0 N/m, got {self.ref_p!r}")
        if self.which not in ("total", "normal"):
            raise InputError(f"which must be 'total' or 'normal', got {self.which!r}")
        for name in ("hydrostatic_pair", "deviatoric_pair"):
            v = getattr(self, name)
            if v is not None and (len(v) != 2 or not all(isinstance(k, int) for k in v)):
                raise InputError(f"{name} must be two frame indices, got {v!r}")
        if not isinstance(self.bootstrap, int) or self.bootstrap < 0:
            raise InputError(f"bootstrap must be an int >= 0, got {self.bootstrap!r}")
