"""Statistical test reports of a trajectory: ``report.md``, ``report.json``, figures.

:func:`build_report` gathers every test that applies to a trajectory (growth Eq. 4,
5 and 6, growth kernel, force tails, preferential attachment, model comparison) and a
run section (engine, parameters, seed, N, porosity, coordination, states with their
equilibrium diagnostics) into a frozen :class:`Report`. A report never computes a
statistic itself: every number comes from an analysis module's result object
(:mod:`forcenet.growth`, :mod:`forcenet.tails`, :mod:`forcenet.attachment`, ...), or
from the :class:`~forcenet.snapshot.Snapshot` properties. Tests whose requirements a
trajectory does not meet (one frame, no hydrostatic pair, no deviatoric increment)
are kept in the report as *skipped* with the reason.

:func:`write_report` writes ``DIR/report.md``, ``DIR/report.json`` (keys documented in
``docs/report-json.md``, schema ``forcenet-report/1``), ``DIR/*.png`` and optionally
``DIR/report.html`` with the figures inline, atomically: everything is written into a
temporary sibling directory which then replaces ``DIR``.

Every float in a report is rounded once, to :data:`SIG_DIGITS` significant digits,
when the report is built; the Markdown shows exactly those values, so the numbers in
``report.md`` equal those in ``report.json``.
"""

from __future__ import annotations

import base64
import datetime as _dt
import html as _html
import json
import math
import os
import shutil
import tempfile
import traceback
import warnings
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from forcenet.errors import DegenerateDataError, FileFormatError, ForcenetError, InputError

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
]

SCHEMA = "forcenet-report/1"
#: Significant digits kept for every float of a report (JSON and Markdown alike).
SIG_DIGITS = 4

#: Relative deviatoric ratio |q/p| below which a state counts as hydrostatic.
HYDROSTATIC_QP = 0.02


# ---------------------------------------------------------------------------------------
# number handling: round once, print the same digits everywhere
# ---------------------------------------------------------------------------------------
def _num(x):
    """Round a number to SIG_DIGITS significant digits (None/NaN -> None)."""
    if x is None:
        return None
    if isinstance(x, (bool, np.bool_)):
        return bool(x)
    if isinstance(x, (int, np.integer)):
        return int(x)
    try:
        v = float(x)
    except (TypeError, ValueError):
        return x
    if not math.isfinite(v):
        return None
    return float(f"{v:.{SIG_DIGITS}g}")


def _clean(obj):
    """JSON-ready copy of ``obj`` with every float rounded by :func:`_num`."""
    if isinstance(obj, Mapping):
        return {str(k): _clean(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_clean(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return [_clean(v) for v in obj.tolist()]
    if isinstance(obj, (str, type(None))):
        return obj
    if isinstance(obj, (bool, np.bool_, int, np.integer, float, np.floating)):
        return _num(obj)
    return str(obj)


def fmt(x) -> str:
    """Format a report number exactly as stored (``"n/a"`` for None).

    Examples
    --------
    >>> fmt(_num(0.123456)), fmt(None), fmt(12)
    ('0.1235', 'n/a', '12')
    """
    if x is None:
        return "n/a"
    if isinstance(x, bool):
        return "yes" if x else "no"
    if isinstance(x, int):
        return str(x)
    if isinstance(x, float):
        return f"{x:.{SIG_DIGITS}g}"
    return str(x)


def _fmt_ci(ci) -> str:
    if not ci or ci[0] is None or ci[1] is None:
        return "n/a"
    return f"[{fmt(ci[0])}, {fmt(ci[1])}]"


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
    ci : tuple of float or None
        95% confidence interval of ``estimate``.
    p_value : float or None
        p-value of the test against ``prediction`` where the analysis gives one.
    prediction : float or None
        Value predicted by the paper's hypothesis.
    verdict : str
        One line, from the analysis result where it gives one.
    caveats : tuple of str
    frames : tuple of int
        Frame indices used.
    details : dict
        Further numbers of the analysis result (rounded), e.g. R^2, HC3 CI.
    figures : tuple of str
        File names of the figures of this test.
    paper : str or None
        The paper's own number for this claim, when it gives one.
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

    def to_dict(self) -> dict:
        """JSON-ready dict under the keys documented in ``docs/report-json.md``."""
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
        }

    def summary(self) -> str:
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

    ``data`` holds the JSON-ready values (keys in ``docs/report-json.md``).
    """

    label: str
    data: Mapping[str, Any]

    def to_dict(self) -> dict:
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
    figures : tuple of dict
        ``{"file", "caption", "test", "run"}``; the PNGs are produced by
        :func:`write_report` from ``_figure_makers``.
    claims : tuple of dict
        Paper claims next to our numbers (filled by :mod:`forcenet.reproduce`).
    created : str
        UTC time stamp of the report (ISO 8601).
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
        """The test named ``name`` (of run ``run`` if given); KeyError if absent."""
        for t in self.tests:
            if t.name == name and (run is None or t.run == run):
                return t
        raise KeyError(f"no test named {name!r}" + (f" in run {run!r}" if run else ""))

    def to_dict(self) -> dict:
        """The JSON document (schema ``forcenet-report/1``)."""
        from forcenet import __version__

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
        out["claims"] = [_clean(dict(c)) for c in self.claims]
        out["notes"] = list(self.notes)
        return out

    def to_json(self) -> str:
        return json.dumps(self.to_dict(), indent=2, allow_nan=False) + "\n"

    def summary(self) -> str:
        lines = [self.title]
        for t in self.tests:
            lines.append("  " + t.summary())
        return "\n".join(lines)

    def to_markdown(self) -> str:
        return _markdown(self)

    def to_html(self, figure_dir: str | os.PathLike | None = None) -> str:
        return _html_page(self, figure_dir)

    def with_claims(self, claims: Sequence[Mapping], notes: Sequence[str] = ()) -> Report:
        """A copy with the claim-by-claim table (used by :mod:`forcenet.reproduce`)."""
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


# ---------------------------------------------------------------------------------------
# the trajectory seen by a report
# ---------------------------------------------------------------------------------------
class _Run:
    """Frames of one trajectory plus their classification (hydrostatic/deviatoric)."""

    def __init__(self, frames: Sequence, label: str, source: str):
        self.frames = list(frames)
        if not self.frames:
            raise DegenerateDataError(f"trajectory {source!r} holds no frame; expected >= 1")
        self.label = label
        self.source = source
        self.metadata = dict(self.frames[0].metadata)
        self.kinds = [_state_kind(s) for s in self.frames]

    def __len__(self):
        return len(self.frames)

    @property
    def engine(self) -> str:
        return str(self.metadata.get("engine", "unknown"))

    def hydrostatic_frames(self) -> list[int]:
        return [k for k, kind in enumerate(self.kinds) if kind == "hydrostatic"]

    def deviatoric_frames(self) -> list[int]:
        return [k for k, kind in enumerate(self.kinds) if kind == "deviatoric"]


def _state_kind(s) -> str:
    """ "hydrostatic" when the target (else the measured) stress is isotropic."""
    t = s.target_stress
    if t is not None and np.all(np.isfinite(np.diag(t))):
        p = 0.5 * (t[0, 0] + t[1, 1])
        q = 0.5 * abs(t[1, 1] - t[0, 0])
        shear = abs(t[0, 1]) if np.isfinite(t[0, 1]) else 0.0
        if p > 0 and (q + shear) / p < 1e-9:
            return "hydrostatic"
        return "deviatoric"
    p = s.pressure
    if not p > 0:
        return "unloaded"
    return "hydrostatic" if abs(s.deviator_ratio) < HYDROSTATIC_QP else "deviatoric"


def _load(source, label: str | None = None) -> _Run:
    """A trajectory path, an open trajectory or a sequence of Snapshots as a _Run."""
    from forcenet.snapshot import Snapshot

    if isinstance(source, _Run):
        return source
    if isinstance(source, (str, os.PathLike)):
        path = Path(source)
        if not path.exists():
            raise FileFormatError(f"trajectory {str(path)!r} does not exist")
        if path.is_dir():
            raise InputError(
                f"{str(path)!r} is a directory; expected one trajectory file "
                "(use build_report on each file, or the CLI on the directory)"
            )
        import forcenet

        with forcenet.open(path) as traj:
            frames = [traj[k] for k in range(len(traj))]
        return _Run(frames, label or path.stem, str(path))
    if isinstance(source, Snapshot):
        return _Run([source], label or "run", "<snapshot>")
    try:
        frames = list(source)
    except TypeError:
        raise InputError(
            f"expected a trajectory path, a trajectory or a sequence of "
            f"Snapshots, got {type(source).__name__}"
        ) from None
    bad = [type(f).__name__ for f in frames if not isinstance(f, Snapshot)]
    if bad:
        raise InputError(f"expected Snapshots in the sequence, got {bad[0]}")
    return _Run(frames, label or "run", str(getattr(source, "path", "<sequence>")))


# ---------------------------------------------------------------------------------------
# run section
# ---------------------------------------------------------------------------------------
_POROSITY_TARGET_KEYS = ("porosity_target", "target_porosity")


def _first(mapping: Mapping, keys, default=None):
    for k in keys:
        if k in mapping and mapping[k] is not None:
            return mapping[k]
    return default


def _equilibrium_criterion(md: Mapping) -> dict:
    crit = md.get("equilibrium") or md.get("criterion") or {}
    if isinstance(crit, Mapping):
        return dict(crit)
    return {}


def _state_row(k: int, s, kind: str, crit: Mapping) -> dict:
    crit = _equilibrium_criterion(s.metadata) or crit
    c = s.contacts
    m = len(c)
    d = dict(s.diagnostics)
    ub = d.get("unbalanced_ratio")
    se = d.get("stress_error")
    reached = None
    if ub is not None and crit.get("unbalanced_ratio") is not None:
        reached = bool(float(ub) <= float(crit["unbalanced_ratio"]) * (1 + 1e-9))
        if se is not None and crit.get("stress_tolerance") is not None:
            reached = reached and bool(float(se) <= float(crit["stress_tolerance"]) * (1 + 1e-9))
    target = None
    if s.target_stress is not None:
        t = s.target_stress
        target = [_num(t[0, 0]), _num(t[1, 1]), _num(t[0, 1])]
    return {
        "frame": k,
        "step": int(s.step),
        "kind": kind,
        "pressure": _num(s.pressure),
        "sigma_xx": _num(s.stress[0, 0]),
        "sigma_yy": _num(s.stress[1, 1]),
        "sigma_xy": _num(s.stress[0, 1]),
        "q_over_p": _num((s.stress[1, 1] - s.stress[0, 0]) / (2 * s.pressure))
        if s.pressure > 0
        else None,
        "target": target,
        "n_contacts": m,
        "sliding_fraction": _num(float(np.mean(c.sliding)) if m else 0.0),
        "porosity": _num(s.porosity),
        "z": _num(s.coordination()),
        "z_no_rattlers": _num(s.coordination(exclude_rattlers=True)),
        "unbalanced_ratio": _num(ub),
        "stress_error": _num(se),
        "steps": d.get("steps"),
        "stage": s.metadata.get("stage"),
        "equilibrium_reached": reached,
    }


def _run_section(run: _Run) -> RunInfo:
    md = run.metadata
    first = run.frames[0]
    crit = _equilibrium_criterion(md)
    states = [_state_row(k, s, run.kinds[k], crit) for k, s in enumerate(run.frames)]
    # Porosity: the paper quotes it in the first (prepared) state.
    # The target may sit at the top level, in params, or in a nested record of the
    # preparation (e.g. metadata["prepare"] = PrepareResult.to_dict()).
    places = [md] + [v for v in md.values() if isinstance(v, Mapping)]
    target, note = None, None
    for place in places:
        if target is None:
            target = _first(place, _POROSITY_TARGET_KEYS)
        if note is None:
            note = _first(place, ("porosity_note", "deviation_note", "note"))
            if note is not None and "porosity" not in str(note).lower():
                note = None
    reached = first.porosity
    if target is not None and note is None:
        dev = reached - float(target)
        note = f"reached {reached:.4f} vs target {float(target):.4f} (deviation {dev:+.4f})"
    data = {
        "label": run.label,
        "source": run.source,
        "engine": run.engine,
        "preset": md.get("preset"),
        "protocol": md.get("protocol"),
        "seed": md.get("seed"),
        "params": _clean(md.get("params", {})),
        "equilibrium_criterion": _clean(crit),
        "n_particles": first.n_particles,
        "n_frames": len(run),
        "box": _clean(first.box.to_dict()),
        "porosity": {
            "target": _num(target),
            "reached": _num(reached),
            "deviation": _num(None if target is None else reached - float(target)),
            "note": note,
        },
        "coordination": {
            "with_rattlers": _num(first.coordination()),
            "without_rattlers": _num(first.coordination(exclude_rattlers=True)),
        },
        "states": states,
        "metadata": _clean({k: v for k, v in md.items() if k not in ("params",)}),
    }
    return RunInfo(run.label, data)


# ---------------------------------------------------------------------------------------
# collecting the tests
# ---------------------------------------------------------------------------------------
@dataclass
class _Context:
    run: _Run
    options: ReportOptions
    tests: list = field(default_factory=list)
    figures: list = field(default_factory=list)  # (file, caption, test, run, maker)
    network: dict = field(default_factory=dict)
    comparison: dict = field(default_factory=dict)

    def fig(self, file: str, caption: str, test: str | None, maker: Callable) -> str:
        """Register a figure (drawn later by write_report); returns its file name."""
        name = f"{self.run.label}_{file}" if self._multi else file
        self.figures.append((name, caption, test, self.run.label, maker))
        return name

    _multi: bool = False


@dataclass(frozen=True)
class _Spec:
    """The fixed words of one test: what it claims and how it is tested."""

    name: str
    title: str
    hypothesis: str
    equation: str
    method: str
    prediction: float | None = None
    parameter: str = ""
    unit: str = ""
    paper: str | None = None


def _skip(ctx: _Context, spec: _Spec, reason: str, status: str = "skipped") -> None:
    """Record ``spec`` as skipped (or failed) with ``reason``."""
    ctx.tests.append(
        HypothesisTest(
            name=spec.name,
            title=spec.title,
            hypothesis=spec.hypothesis,
            equation=spec.equation,
            method=spec.method,
            status=status,
            run=ctx.run.label,
            reason=reason,
            prediction=spec.prediction,
            parameter=spec.parameter,
            unit=spec.unit,
            paper=spec.paper,
            verdict=("not tested: " if status == "skipped" else "analysis failed: ") + reason,
        )
    )


def _ok(ctx: _Context, spec: _Spec, **fields) -> HypothesisTest:
    """Record a finished test of ``spec``; ``fields`` are HypothesisTest fields."""
    base = dict(
        name=spec.name,
        title=spec.title,
        hypothesis=spec.hypothesis,
        equation=spec.equation,
        method=spec.method,
        run=ctx.run.label,
        prediction=spec.prediction,
        parameter=spec.parameter,
        unit=spec.unit,
        paper=spec.paper,
    )
    base.update(fields)
    if base.get("ci") is not None:
        base["ci"] = (_num(base["ci"][0]), _num(base["ci"][1]))
    for k in ("estimate", "p_value", "prediction"):
        base[k] = _num(base.get(k))
    if not base.get("verdict"):
        base["verdict"] = _verdict_from_ci(base.get("ci"), base.get("prediction"))
    base["caveats"] = tuple(base.get("caveats", ()))
    base["frames"] = tuple(int(k) for k in base.get("frames", ()))
    base["figures"] = tuple(base.get("figures", ()))
    t = HypothesisTest(**base)
    ctx.tests.append(t)
    return t


def _verdict_from_ci(ci, prediction, level: str = "95%") -> str:
    """Fallback verdict when a result object carries none: is the prediction in the CI?"""
    if ci is None or prediction is None or ci[0] is None or ci[1] is None:
        return "no prediction to compare with"
    if ci[0] <= prediction <= ci[1]:
        return f"consistent with {fmt(_num(prediction))} at {level}"
    side = "above" if ci[0] > prediction else "below"
    return f"rejected: CI lies {side} {fmt(_num(prediction))}"


def _equilibrium_caveats(
    run: _Run, frames: Sequence[int], rel_increment: float | None = None
) -> list[str]:
    """Caveats on equilibrium quality, sliding and engine of the frames a test used."""
    out = []
    frames = list(frames)
    crit = _equilibrium_criterion(run.frames[frames[-1]].metadata) or _equilibrium_criterion(
        run.metadata
    )
    ubs, ses = [], []
    for k in frames:
        d = run.frames[k].diagnostics
        ubs.append(d.get("unbalanced_ratio"))
        ses.append(d.get("stress_error"))
    if all(u is None for u in ubs):
        out.append(
            "no equilibrium diagnostics recorded for frames "
            f"{', '.join(str(k) for k in frames)}: static equilibrium is not verified"
            + (" (synthetic data)" if run.engine == "synthetic" else "")
        )
    else:
        lim = crit.get("unbalanced_ratio")
        txt = ", ".join("n/a" if u is None else f"{float(u):.2g}" for u in ubs)
        msg = f"unbalanced-force ratio {txt} in frames {', '.join(map(str, frames))}"
        if lim is not None:
            bad = [k for k, u in zip(frames, ubs) if u is not None and float(u) > float(lim)]
            msg += f" (criterion {float(lim):.2g}: " + (
                "reached)" if not bad else f"NOT reached in frame(s) {bad})"
            )
        out.append(msg)
        if any(s is not None for s in ses):
            tol = crit.get("stress_tolerance")
            txt = ", ".join("n/a" if s is None else f"{float(s):.2g}" for s in ses)
            out.append(
                f"relative stress error {txt}"
                + (f" (tolerance {float(tol):.2g})" if tol is not None else "")
            )
    shares = []
    for k in frames:
        c = run.frames[k].contacts
        shares.append(float(np.mean(c.sliding)) if len(c) else 0.0)
    out.append(
        "sliding contacts: "
        + ", ".join(f"{100 * x:.2g}%" for x in shares)
        + " of contacts in frames "
        + ", ".join(map(str, frames))
    )
    if run.engine.lower().startswith("pymunk"):
        d = [run.frames[k].diagnostics for k in frames]
        r_cold = [
            x.get("indeterminacy_r_cold") for x in d if x.get("indeterminacy_r_cold") is not None
        ]
        eps = [
            x.get("indeterminacy_eps_equal")
            for x in d
            if x.get("indeterminacy_eps_equal") is not None
        ]
        msg = (
            "pymunk contacts are rigid: the force network of a given geometry is not "
            "unique (impulse solver with warm starting)"
        )
        if r_cold:
            msg += (
                f"; re-solving the geometry from cold impulses correlates at r = "
                f"{min(float(c) for c in r_cold):.3g} with the recorded forces"
            )
        if eps:
            e = max(float(x) for x in eps)
            msg += f"; solver noise equals the growth signal at dp/p = {e:.3g}"
            if rel_increment is not None and abs(rel_increment) < 3 * e:
                msg += (
                    f", and this test's relative increment {abs(rel_increment):.3g} is "
                    "NOT well above it: the slope measures solver history, not the "
                    "packing"
                )
        elif not r_cold:
            msg += "; no indeterminacy diagnostic recorded"
        out.append(msg)
    return out


def _collect(ctx: _Context, fn: Callable, specs: Sequence[_Spec]) -> None:
    """Run one collector; analysis errors become skipped/error entries, not crashes.

    A ForcenetError (degenerate data, missing frames) means the test does not apply:
    every spec the collector had not yet recorded is skipped with the message. Any other
    exception is a bug in an analysis: recorded as ``error`` and warned about.
    """
    try:
        fn(ctx)
        return
    except ImportError as exc:  # an analysis module missing from this build
        status, reason = "skipped", f"analysis module unavailable ({exc})"
    except ForcenetError as exc:
        status, reason = "skipped", str(exc).splitlines()[0]
    except Exception as exc:  # noqa: BLE001 - a bug in one analysis must not sink the report
        status = "error"
        reason = traceback.format_exception_only(type(exc), exc)[-1].strip()
        warnings.warn(f"report: {fn.__name__} failed: {reason}", RuntimeWarning, stacklevel=2)
    done = {t.name for t in ctx.tests}
    for spec in specs:
        if spec.name not in done:
            _skip(ctx, spec, reason, status)


# ---------------------------------------------------------------------------------------
# Markdown and HTML
# ---------------------------------------------------------------------------------------
def _md_escape(text: str) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ")


def _table(header: Sequence[str], rows: Sequence[Sequence]) -> list[str]:
    out = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for r in rows:
        out.append("| " + " | ".join(_md_escape(x) for x in r) + " |")
    return out


#: Columns of the summary table of report.md (parsed back by the tests).
SUMMARY_COLUMNS = (
    "test",
    "run",
    "status",
    "n",
    "estimate",
    "95% CI",
    "p-value",
    "prediction",
    "verdict",
)


def _summary_rows(report: Report) -> list[list[str]]:
    """Rows of the summary table: the tests that ran (status ok or error)."""
    rows = []
    for t in report.tests:
        if t.status == "skipped":
            continue
        d = t.to_dict()
        rows.append(
            [
                d["name"],
                d["run"],
                d["status"],
                fmt(d["n"]),
                fmt(d["estimate"]),
                _fmt_ci(d["ci"]),
                fmt(d["p_value"]),
                fmt(d["prediction"]),
                d["verdict"],
            ]
        )
    return rows


def _run_md(run: Mapping) -> list[str]:
    L = []
    por = run["porosity"]
    coord = run["coordination"]
    kv = [
        ("source", run["source"]),
        ("engine", run["engine"]),
        ("preset", run.get("preset") or "n/a"),
        ("protocol", run.get("protocol") or "n/a"),
        ("seed", fmt(run.get("seed"))),
        ("N (particles)", fmt(run["n_particles"])),
        ("frames (states)", fmt(run["n_frames"])),
        ("porosity reached (first state)", fmt(por["reached"])),
        ("porosity target", fmt(por["target"])),
        ("porosity note", por.get("note") or "n/a"),
        ("coordination z (first state, all particles)", fmt(coord["with_rattlers"])),
        ("coordination z (first state, rattlers removed)", fmt(coord["without_rattlers"])),
    ]
    crit = run.get("equilibrium_criterion") or {}
    if crit:
        kv.append(("equilibrium criterion", ", ".join(f"{k} = {fmt(v)}" for k, v in crit.items())))
    L += _table(["quantity", "value"], kv)
    params = run.get("params") or {}
    if params:
        L += ["", "Parameters:", ""]
        L += _table(
            ["parameter", "value"],
            [
                (k, json.dumps(v) if isinstance(v, (list, dict)) else fmt(v))
                for k, v in params.items()
            ],
        )
    L += ["", "States (measured stress in N/m, compression positive):", ""]
    hdr = [
        "frame",
        "kind",
        "p",
        "sigma_xx",
        "sigma_yy",
        "q/p",
        "contacts",
        "sliding",
        "z",
        "z (no rattlers)",
        "porosity",
        "unbalanced ratio",
        "stress error",
        "steps",
        "stage",
        "equilibrium",
    ]
    rows = []
    for r in run["states"]:
        rows.append(
            [
                fmt(r["frame"]),
                r["kind"],
                fmt(r["pressure"]),
                fmt(r["sigma_xx"]),
                fmt(r["sigma_yy"]),
                fmt(r["q_over_p"]),
                fmt(r["n_contacts"]),
                fmt(r["sliding_fraction"]),
                fmt(r["z"]),
                fmt(r["z_no_rattlers"]),
                fmt(r["porosity"]),
                fmt(r["unbalanced_ratio"]),
                fmt(r["stress_error"]),
                fmt(r["steps"]),
                r.get("stage") or "n/a",
                fmt(r["equilibrium_reached"]),
            ]
        )
    L += _table(hdr, rows)
    return L


def _test_md(t: Mapping, k: int) -> list[str]:
    L = [f"### {k}. {t['title']} (`{t['name']}`, run `{t['run']}`)", ""]
    L.append(f"- **Hypothesis**: {t['hypothesis']}")
    L.append(f"- **Equation**: `{t['equation']}`")
    L.append(f"- **Method**: {t['method']}")
    if t["status"] != "ok":
        L.append(f"- **Status**: {t['status']}; reason: {t['reason']}")
        if t.get("paper"):
            L.append(f"- **Paper**: {t['paper']}")
        return L + [""]
    if t["frames"]:
        L.append(f"- **Frames**: {', '.join(str(f) for f in t['frames'])}")
    if t.get("parameter"):
        L.append(f"- **Estimated**: {t['parameter']}" + (f" ({t['unit']})" if t["unit"] else ""))
    L.append("")
    L += _table(
        ["n", "estimate", "95% CI", "p-value", "prediction", "verdict"],
        [
            [
                fmt(t["n"]),
                fmt(t["estimate"]),
                _fmt_ci(t["ci"]),
                fmt(t["p_value"]),
                fmt(t["prediction"]),
                t["verdict"],
            ]
        ],
    )
    if t.get("paper"):
        L += ["", f"Paper: {t['paper']}"]
    det = {k: v for k, v in t["details"].items() if not isinstance(v, (list, dict))}
    if det:
        L += [
            "",
            "Details: "
            + "; ".join(f"{k} = {fmt(v)}{_DETAIL_UNITS.get(k, '')}" for k, v in det.items()),
        ]
    if t["caveats"]:
        L += ["", "Caveats:", ""] + [f"- {c}" for c in t["caveats"]]
    for f in t["figures"]:
        L += ["", f"![{t['name']}]({f})"]
    return L + [""]


#: Units shown after detail values in report.md (the JSON holds SI numbers, no units).
_DETAIL_UNITS = {
    k: " N/m" for k in ("p_ref", "p_cur", "dp", "p0", "p", "sigma", "dsigma", "frame_pressure")
}
_DETAIL_UNITS.update(
    {"mean_force": " N", "angle_deg": " deg", "f_scale": " N", "amplitude": " N", "intercept": " N"}
)
_DETAIL_UNITS.update({k: " N" for k in ("scatter_sim", "scatter_pred", "scatter_residual")})


def _markdown(report: Report) -> str:
    d = report.to_dict()
    L = [
        f"# {d['title']}",
        "",
        f"forcenet {d['forcenet_version']}, report schema `{d['schema']}`, created "
        f"{d['created']}. Every number below is also in `report.json` under the same "
        f"name (keys documented in docs/report-json.md).",
        "",
    ]
    for note in d["notes"]:
        L += [f"> {note}", ""]
    if d["claims"]:
        L += ["## The paper's claims next to our numbers", ""]
        L += _table(
            ["claim", "paper", "ours", "95% CI", "verdict"],
            [
                [
                    c["claim"],
                    c["paper"],
                    fmt(c.get("ours")),
                    _fmt_ci(c.get("ci")),
                    c.get("verdict", ""),
                ]
                for c in d["claims"]
            ],
        )
        L.append("")
    L += ["## Summary of tests", ""]
    L += _table(SUMMARY_COLUMNS, _summary_rows(report))
    L.append("")
    skipped = [t for t in d["tests"] if t["status"] == "skipped"]
    if skipped:
        L += ["Tests that do not apply to these trajectories:", ""]
        L += _table(
            ["test", "run", "reason"], [[t["name"], t["run"], t["reason"]] for t in skipped]
        )
        L.append("")
    for label, run in d["runs"].items():
        L += [f"## Run `{label}`", ""] + _run_md(run) + [""]
        net = d["network"].get(label)
        if net:
            L += [f"### Network summary of run `{label}` (frame {net.get('frame', 'n/a')})", ""]
            L += _table(
                ["quantity", "value"],
                [(k, fmt(v)) for k, v in net.items() if not isinstance(v, (list, dict))],
            )
            L.append("")
        cmp_ = d["comparison"].get(label)
        if cmp_:
            L += [f"### Model comparison of run `{label}`", ""]
            if "skipped" in cmp_:
                L += [f"Not computed: {cmp_['skipped']}", ""]
            else:
                L += [
                    "The same statistics on the contact network and on generative models "
                    "sized like it (forcenet.compare): attachment exponent alpha_k, growth "
                    "slope of df on f dp/p, Gini and CV of v/<v> at the first and last "
                    "stage, tail type.",
                    "",
                ]
                cols = cmp_["columns"]
                L += _table(
                    cols,
                    [
                        [_fmt_ci(r.get(c)) if c.endswith("_ci") else fmt(r.get(c)) for c in cols]
                        for r in cmp_["rows"]
                    ],
                )
                notes = [f"{r['system']}: {r['note']}" for r in cmp_["rows"] if r.get("note")]
                if notes:
                    L += [""] + [f"- {n}" for n in notes]
                L.append("")
    L += ["## Tests", ""]
    for k, t in enumerate(d["tests"], 1):
        L += _test_md(t, k)
    rest = [f for f in d["figures"] if f["test"] is None]
    if rest:
        L += ["## Further figures", ""]
        for f in rest:
            L += [f"![{Path(f['file']).stem}]({f['file']})", "", f"*{f['caption']}*", ""]
    return "\n".join(L).rstrip() + "\n"


def _html_page(report: Report, figure_dir=None) -> str:
    """A self-contained HTML page: the Markdown content, figures inline (base64)."""
    md = _markdown(report)
    out = [
        "<!DOCTYPE html><html><head><meta charset='utf-8'>",
        f"<title>{_html.escape(report.title)}</title>",
        "<style>body{font-family:sans-serif;max-width:70em;margin:2em auto;"
        "line-height:1.4}table{border-collapse:collapse;font-size:90%}"
        "td,th{border:1px solid #bbb;padding:2px 6px}code{background:#eee}"
        "img{max-width:48em;display:block;margin:1em 0}"
        "blockquote{border-left:4px solid #ccc;margin-left:0;padding-left:1em}"
        "</style></head><body>",
    ]
    lines = md.splitlines()
    k = 0
    in_list = False
    while k < len(lines):
        line = lines[k]
        if line.startswith("|"):
            rows = []
            while k < len(lines) and lines[k].startswith("|"):
                rows.append(lines[k])
                k += 1
            out.append(_html_table(rows))
            continue
        if in_list and not line.startswith("- "):
            out.append("</ul>")
            in_list = False
        if line.startswith("#"):
            level = len(line) - len(line.lstrip("#"))
            out.append(f"<h{level}>{_inline(line[level:].strip())}</h{level}>")
        elif line.startswith("!["):
            alt = line[2 : line.index("](")]
            src = line[line.index("](") + 2 : -1]
            out.append(_img_tag(src, alt, figure_dir))
        elif line.startswith("- "):
            if not in_list:
                out.append("<ul>")
                in_list = True
            out.append(f"<li>{_inline(line[2:])}</li>")
        elif line.startswith("> "):
            out.append(f"<blockquote>{_inline(line[2:])}</blockquote>")
        elif line.strip():
            out.append(f"<p>{_inline(line)}</p>")
        k += 1
    if in_list:
        out.append("</ul>")
    out.append("</body></html>")
    return "\n".join(out) + "\n"


def _inline(text: str) -> str:
    """Escape text and render the few inline Markdown marks the report uses."""
    import re

    t = _html.escape(text, quote=False)
    t = re.sub(r"`([^`]*)`", r"<code>\1</code>", t)
    t = re.sub(r"\*\*([^*]*)\*\*", r"<b>\1</b>", t)
    t = re.sub(r"(?<![\w*])\*([^*]+)\*(?![\w*])", r"<i>\1</i>", t)
    return t


def _html_table(rows: Sequence[str]) -> str:
    def cells(r):
        parts, cur, esc = [], "", False
        for ch in r.strip()[1:-1]:
            if esc:
                cur += ch
                esc = False
            elif ch == "\\":
                esc = True
            elif ch == "|":
                parts.append(cur.strip())
                cur = ""
            else:
                cur += ch
        parts.append(cur.strip())
        return parts

    head = cells(rows[0])
    body = [cells(r) for r in rows[2:]]
    h = "".join(f"<th>{_inline(c)}</th>" for c in head)
    b = "".join("<tr>" + "".join(f"<td>{_inline(c)}</td>" for c in r) + "</tr>" for r in body)
    return f"<table><tr>{h}</tr>{b}</table>"


def _img_tag(src: str, alt: str, figure_dir) -> str:
    path = Path(figure_dir or ".") / src
    if path.exists():
        data = base64.b64encode(path.read_bytes()).decode("ascii")
        return f"<img alt='{_html.escape(alt)}' src='data:image/png;base64,{data}'>"
    return f"<p>[figure {_html.escape(src)} not drawn]</p>"


# ---------------------------------------------------------------------------------------
# building and writing
# ---------------------------------------------------------------------------------------
def _sources(source, label) -> list[tuple[str | None, Any]]:
    """Normalise what build_report accepts into (label, source) pairs."""
    from forcenet.snapshot import Snapshot

    if isinstance(source, Mapping):
        return [(str(k), v) for k, v in source.items()]
    if isinstance(source, (str, os.PathLike)):
        p = Path(source)
        if p.is_dir():
            files = sorted(p.glob("*.gsd"))
            if not files:
                raise FileFormatError(f"directory {str(p)!r} holds no *.gsd trajectory")
            return [(f.stem, f) for f in files]
        return [(label, p)]
    if isinstance(source, Snapshot):
        return [(label, [source])]
    if (
        isinstance(source, (list, tuple))
        and source
        and all(isinstance(s, (str, os.PathLike)) for s in source)
    ):
        return [(Path(s).stem, s) for s in source]
    return [(label, source)]


def build_report(
    source,
    *,
    options: ReportOptions | None = None,
    label: str | None = None,
    title: str | None = None,
    progress: bool = False,
    **kwargs,
) -> Report:
    """Run every test that applies to a trajectory and gather the results.

    Parameters
    ----------
    source : path, directory, trajectory, sequence of Snapshot, or mapping
        One trajectory (a GSD path, an open :func:`forcenet.open` trajectory or a list
        of Snapshots), a directory of ``*.gsd`` files, a list of paths, or a mapping
        ``{label: trajectory}``; several trajectories give one report with a run
        section each.
    options : ReportOptions, optional
        What to compute; keyword arguments override its fields (``ref_p=...``).
    label : str, optional
        Run label of a single trajectory (default: file stem or ``"run"``).
    title : str, optional
    progress : bool
        Show a tqdm bar over the tests.

    Returns
    -------
    Report

    Raises
    ------
    FileFormatError
        Missing or unreadable trajectory file.
    InputError
        Something that is not a trajectory, or bad options.

    Examples
    --------
    >>> from forcenet.data import make_scaled_trajectory
    >>> rep = build_report(make_scaled_trajectory([200.0, 210.0], n=60, seed=1),
    ...                    figures=False, attachment=False, compare=False)
    >>> rep.test("hydrostatic_growth").status
    'ok'
    """
    if options is None:
        options = ReportOptions(**kwargs)
    elif kwargs:
        from dataclasses import replace

        options = replace(options, **kwargs)
    pairs = _sources(source, label)
    runs = [_load(src, lab) for lab, src in pairs]
    labels = [r.label for r in runs]
    if len(set(labels)) != len(labels):
        raise InputError(f"run labels must be distinct, got {labels}")
    tests, figures, network, infos, comparison = [], [], {}, [], {}
    steps = [(r, fn, specs) for r in runs for fn, specs in _COLLECTORS]
    bar = None
    if progress:
        from tqdm.auto import tqdm

        bar = tqdm(total=len(steps), desc="report", unit="test", leave=False)
    for run in runs:
        ctx = _Context(run, options, _multi=len(runs) > 1)
        infos.append(_run_section(run))
        for fn, specs in _COLLECTORS:
            if bar is not None:
                bar.set_postfix_str(f"{run.label}: {fn.__name__.lstrip('_')}")
            _collect(ctx, fn, specs)
            if bar is not None:
                bar.update()
        tests += ctx.tests
        figures += ctx.figures
        network.update(ctx.network)
        comparison.update(ctx.comparison)
    if bar is not None:
        bar.close()
    if title is None:
        title = "forcenet report: " + ", ".join(f"{r.label} ({Path(r.source).name})" for r in runs)
    created = _dt.datetime.now(_dt.UTC).strftime("%Y-%m-%dT%H:%M:%SZ")
    figs = tuple({"file": f[0], "caption": f[1], "test": f[2], "run": f[3]} for f in figures)
    return Report(
        title=title,
        runs=tuple(infos),
        tests=tuple(tests),
        network=network,
        comparison=comparison,
        figures=figs if options.figures else (),
        created=created,
        _figure_makers=tuple((f[0], f[4]) for f in figures) if options.figures else (),
    )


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


# Collectors are appended below, one per family of analyses: (function, specs).
_COLLECTORS: list[tuple[Callable, tuple]] = []


# ---------------------------------------------------------------------------------------
# collector: network summary and the force-network picture (no hypothesis test)
# ---------------------------------------------------------------------------------------
def _picture_frame(run: _Run, options: ReportOptions) -> int:
    """Frame drawn as the force-network picture: the one nearest ref_p, else the last."""
    p = np.array([s.pressure for s in run.frames])
    hyd = run.hydrostatic_frames()
    if run.deviatoric_frames():
        return len(run) - 1
    if hyd:
        return int(hyd[int(np.argmin(np.abs(p[hyd] - options.ref_p)))])
    return len(run) - 1


def _network(ctx: _Context) -> None:
    from forcenet import graph

    run = ctx.run
    k = _picture_frame(run, ctx.options)
    s = run.frames[k]
    net = {"frame": k, "pressure": _num(s.pressure), "n_contacts": len(s.contacts)}
    if len(s.contacts):
        dd = graph.degree_distribution(s)
        dr = graph.degree_distribution(s, exclude_rattlers=True)
        sd = graph.strength_distribution(s, ctx.options.which)
        strong, _ = graph.strong_weak(s, ctx.options.which)
        f = s.contacts.magnitude(ctx.options.which)
        net.update(
            {
                "mean_degree": dd.mean,
                "mean_degree_no_rattlers": dr.mean,
                "rattler_fraction": float(np.mean(graph.rattlers(s))),
                "max_degree": int(dd.k[-1]),
                "mean_force": float(f.mean()),
                "max_force_over_mean": float(f.max() / f.mean()) if f.mean() > 0 else None,
                "strength_cv": float(sd.values.std() / sd.values.mean()),
                "strong_contact_fraction": float(np.mean(strong)),
                "strong_force_share": float(f[strong].sum() / f.sum()) if f.sum() > 0 else None,
                "mean_weighted_clustering": float(
                    np.mean(graph.weighted_clustering(s, ctx.options.which))
                ),
            }
        )
        for by in ("degree", "strength"):
            try:
                net[f"assortativity_{by}"] = graph.assortativity(s, by, ctx.options.which)
            except DegenerateDataError:
                net[f"assortativity_{by}"] = None
        try:
            ch = graph.force_chains(s)
            net.update(
                {
                    "force_chains": int(ch.sizes.size),
                    "force_chain_particle_fraction": ch.fraction,
                    "force_chain_mean_length": float(ch.sizes.mean()) if ch.sizes.size else None,
                }
            )
        except ForcenetError:
            pass
    ctx.network[run.label] = _clean(net)

    def picture():
        from forcenet import plot

        return plot.force_network(s, which=ctx.options.which).figure

    ctx.fig(
        "force_network.png",
        f"Force network of frame {k} (p = {s.pressure / 1e3:.3g} kN/m): line width and "
        "colour proportional to |f|/<|f|>, in the manner of the photoelastic image of "
        "the paper's Fig. 1.",
        None,
        picture,
    )
    if len(run) > 1:
        info = _run_section(run).to_dict()

        def states():
            from forcenet import plot

            return plot.report_states(info)[0].figure

        ctx.fig(
            "states.png",
            "Measured stresses of the stored states (the loading path) and, below, the "
            "unbalanced-force ratio of each state against the equilibrium criterion.",
            None,
            states,
        )


_COLLECTORS.append((_network, ()))


# ---------------------------------------------------------------------------------------
# collectors: growth (Eq. 4, 5, 6, kernel, particle level, path profile)
# ---------------------------------------------------------------------------------------
_EQ4 = _Spec(
    "hydrostatic_growth",
    "Preferential growth under hydrostatic loading (Eq. 4)",
    "Under a hydrostatic increment every persisting contact force grows in proportion to "
    "its current value, with the same relative rate as the pressure.",
    "df^c / f^c = dp / p  (regression df = b * f dp/p, prediction b = 1)",
    "OLS of df on x = f dp/p through the origin over the contacts persisting between two "
    "consecutive hydrostatic states (forcenet.growth.hydrostatic_growth); p measured "
    "(Love-Weber); 95% t interval with HC3 heteroscedasticity-robust errors "
    "(particle-clustered interval in the details); p-value of b = 1.",
    1.0,
    "slope b of df on f dp/p",
    "dimensionless",
    "Fig. 2: binned means near the 1-to-1 line with a slight deviation, p = 0.2 -> 0.21 kN/m",
)
_STRENGTH = _Spec(
    "strength_growth",
    "Preferential growth of particle strengths (Eq. 4, particle level)",
    "The strength s = sum |f| of a particle grows in proportion to its current value.",
    "ds / s = dp / p  (prediction slope 1)",
    "OLS of ds on s dp/p through the origin over particles with s > 0 "
    "(forcenet.growth.strength_growth), HC3 95% t interval.",
    1.0,
    "slope of ds on s dp/p",
    "dimensionless",
)
_KERNEL = _Spec(
    "growth_kernel",
    "Growth kernel exponent",
    "The mean increment of a contact force is a power of its current value with exponent "
    "1 (linear preferential growth, Eq. 1); a != 1 would integrate to a power law f(p).",
    "E[df | f] = c f^a  (prediction a = 1)",
    "Nonlinear least squares on the conditional mean with an HC3 sandwich covariance "
    "(forcenet.growth.growth_kernel), same increment as the Eq. 4 test.",
    1.0,
    "exponent a",
    "dimensionless",
)
_EQ5 = _Spec(
    "hydrostatic_collapse",
    "Linear evolution of contact forces with pressure (Eq. 5)",
    "Integrating Eq. 4, each persisting contact force is proportional to the pressure, so "
    "f/f0 against p/p0 collapses onto the 1-to-1 line.",
    "f^c(p) = f0^c p / p0  (pooled slope of f/f0 - 1 on p/p0 - 1, prediction 1)",
    "All hydrostatic states at p >= p0 matched to the reference state p0 "
    "(forcenet.growth.collapse); pooled OLS through (1, 1) with contact-clustered 95% t "
    "interval; per-state median and IQR of (f/f0)/(p/p0) in the details.",
    1.0,
    "pooled slope of f/f0 - 1 on p/p0 - 1",
    "dimensionless",
    "Fig. 3: convincing collapse onto the 1-to-1 line for p0 = 0.2 kN/m, slight "
    "deviation of the binned means at large p",
)
_PERSIST = _Spec(
    "persisting_fraction",
    "Share of contacts persisting over the hydrostatic path",
    "Over the hydrostatic path from p0 the contact network changes little: most contacts "
    "of the reference state persist (the paper reports about 92%).",
    "n_persisting(p) / n_contacts(p0)",
    "Contact matching by particle pair and periodic image (forcenet.matching) between the "
    "reference state p0 and each later hydrostatic state; the estimate is the share at "
    "the last state.",
    None,
    "persisting fraction of the reference contacts at the last state",
    "dimensionless",
    "about 92% of all contacts persist for 0.2 -> 1 kN/m",
)
_EQ6 = {
    axis: _Spec(
        f"deviatoric_growth_{axis}",
        f"Preferential growth along the principal direction {axis} (Eq. 6)",
        f"Under a deviatoric (isobaric) increment the {axis} component of each persisting "
        f"contact force, in the principal frame of the stress, grows in proportion to its "
        f"current value with the relative rate of the principal stress sigma_{axis}.",
        f"df_{axis} / f_{axis} = d sigma_{axis} / sigma_{axis}  (prediction slope 1)",
        "OLS of df_i on f_i d sigma_i / sigma_i through the origin, f_i = |f . e_i| in the "
        "principal frame of the mean measured stress of the two states, over persisting "
        "contacts of the last deviatoric increment (forcenet.growth.deviatoric_growth); "
        "HC3 95% t interval (particle-clustered interval in the details).",
        1.0,
        f"slope along {axis}",
        "dimensionless",
        f"1.0 +/- {'0.066' if axis == 'x' else '0.028'} (Fig. 4 "
        f"{'top' if axis == 'x' else 'bottom'}), q/p = 0.1, d sigma = 0.01 kN/m",
    )
    for axis in "xy"
}
_PATH = _Spec(
    "growth_path",
    "Growth rule along the whole loading path",
    "The Eq. 4 / Eq. 6 slopes stay 1 for every consecutive pair of states of the path "
    "(the paper expects the rule to fail near the peak, where sliding and contact changes "
    "prevail).",
    "share of consecutive-pair fits whose 95% CI contains 1 (about 0.95 if the rule "
    "holds everywhere)",
    "forcenet.growth.growth_path: Eq. 4 and Eq. 6 regressions for every consecutive pair "
    "of stored states, with the shares of sliding contacts and of contact changes.",
    0.95,
    "share of pair fits consistent with slope 1",
    "dimensionless",
)


def _has_plot(name: str) -> bool:
    from forcenet import plot

    return callable(getattr(plot, name, None))


def _hydrostatic_pair(run: _Run, options: ReportOptions) -> tuple[int, int]:
    n = len(run)
    if options.hydrostatic_pair is not None:
        a, b = options.hydrostatic_pair
        if not (-n <= a < n and -n <= b < n):
            raise InputError(
                f"hydrostatic_pair {options.hydrostatic_pair} out of range for {n} frames"
            )
        return a % n, b % n
    if n < 2:
        raise DegenerateDataError(f"Eq. 4 needs two states; the trajectory has {n} frame")
    kinds = run.kinds
    pairs = [
        (k, k + 1)
        for k in range(n - 1)
        if kinds[k] == kinds[k + 1] == "hydrostatic"
        and abs(run.frames[k + 1].pressure - run.frames[k].pressure) > 1e-9 * run.frames[k].pressure
    ]
    if not pairs:
        raise DegenerateDataError(
            f"no two consecutive hydrostatic frames with a pressure change among the {n} "
            f"frames (kinds: {', '.join(sorted(set(kinds)))}); Eq. 4 needs a hydrostatic "
            "increment"
        )
    p = np.array([run.frames[a].pressure for a, _ in pairs])
    return pairs[int(np.argmin(np.abs(np.log(p / options.ref_p))))]


def _fit_details(fit) -> dict:
    return {
        "r2": fit.r2,
        "ci_classical": list(fit.ci_classical),
        "slope_with_intercept": fit.slope_free,
        "slope_with_intercept_ci": list(fit.ci_free),
        "intercept": fit.intercept,
        "intercept_ci": list(fit.intercept_ci),
        "r2_with_intercept": fit.r2_free,
        "halfwidth": fit.halfwidth,
        "ci_dyadic": None if fit.ci_dyadic is None else list(fit.ci_dyadic),
        "n_clusters": fit.n_clusters,
    }


def _growth(ctx: _Context) -> None:
    from forcenet import growth

    run, opt = ctx.run, ctx.options
    a, b = _hydrostatic_pair(run, opt)
    ref, cur = run.frames[a], run.frames[b]
    res = growth.hydrostatic_growth(ref, cur, which=opt.which)
    cav = _equilibrium_caveats(run, (a, b), res.dp / res.p_ref)
    fit = res.fit
    det = {
        "p_ref": res.p_ref,
        "p_cur": res.p_cur,
        "dp": res.dp,
        "dp_over_p": res.dp / res.p_ref,
        "which": res.which,
    }
    det.update(_fit_details(fit))
    m = res.match or {}
    det.update(
        {
            "persisting_fraction_ref": m.get("persisting_fraction_ref"),
            "n_lost": m.get("n_lost"),
            "n_new": m.get("n_new"),
        }
    )
    for nm, ft in (("weak", res.fit_weak), ("strong", res.fit_strong)):
        if ft is not None:
            det[f"slope_{nm}"] = ft.slope
            det[f"slope_{nm}_ci"] = list(ft.ci)
    bins = res.bins
    if bins.count.size:
        det["binned_ratio_weakest"] = float(bins.ratio_mean[0])
        det["binned_ratio_strongest"] = float(bins.ratio_mean[-1])
        det["binned"] = {
            "f_center": bins.f_center,
            "count": bins.count,
            "ratio_mean": bins.ratio_mean,
            "ratio_se": bins.ratio_se,
        }
    cav = list(cav)
    if res.fit_weak is not None and not res.fit_weak.consistent:
        cav.append(
            f"weak contacts (f < <f>) deviate: slope {res.fit_weak.slope:.3g}, CI "
            f"[{res.fit_weak.ci[0]:.3g}, {res.fit_weak.ci[1]:.3g}] "
            "(the paper's weak-force deviation)"
        )
    if fit.r2 < 0.5:
        cav.append(f"R^2 = {fit.r2:.2f}: the increment is dominated by scatter")
    figs = []
    if _has_plot("growth_scatter"):
        figs.append(
            ctx.fig(
                "fig2_hydrostatic_growth.png",
                f"Fig. 2 style: df against f dp/p for {res.n} persisting "
                f"contacts, p = {res.p_ref / 1e3:.3g} -> {res.p_cur / 1e3:.3g} "
                "kN/m, 1-to-1 line (Eq. 4) and binned means with standard "
                "errors.",
                _EQ4.name,
                lambda: _plot_fig("growth_scatter", res),
            )
        )
    _ok(
        ctx,
        _EQ4,
        n=res.n,
        estimate=fit.slope,
        ci=fit.ci,
        p_value=fit.p_value,
        verdict=res.verdict,
        caveats=cav,
        frames=(a, b),
        details=det,
        figures=figs,
    )

    try:
        ker = growth.growth_kernel(ref, cur, which=opt.which)
    except ForcenetError as exc:
        _skip(ctx, _KERNEL, str(exc).splitlines()[0])
    else:
        _ok(
            ctx,
            _KERNEL,
            n=ker.n,
            estimate=ker.exponent,
            ci=ker.ci,
            p_value=ker.p_value,
            verdict=ker.verdict,
            caveats=_equilibrium_caveats(run, (a, b)),
            frames=(a, b),
            details={
                "amplitude": ker.amplitude,
                "amplitude_ci": list(ker.amplitude_ci),
                "f_scale": ker.f_scale,
                "n_dropped": ker.n_dropped,
                "r2": ker.r2,
            },
        )
    try:
        st = growth.strength_growth(ref, cur, which=opt.which)
    except ForcenetError as exc:
        _skip(ctx, _STRENGTH, str(exc).splitlines()[0])
    else:
        _ok(
            ctx,
            _STRENGTH,
            n=st.n,
            estimate=st.fit.slope,
            ci=st.fit.ci,
            p_value=st.fit.p_value,
            verdict=st.verdict,
            frames=(a, b),
            caveats=_equilibrium_caveats(run, (a, b)),
            details=_fit_details(st.fit),
        )


def _plot_fig(name: str, result, **kw):
    from forcenet import plot

    out = getattr(plot, name)(result, **kw)
    if isinstance(out, np.ndarray):  # functions drawing several panels return their Axes
        out = out.ravel()[0]
    return getattr(out, "figure", out)


def _collapse_frames(run: _Run, options: ReportOptions) -> list[int]:
    hyd = run.hydrostatic_frames()
    if len(run) < 2:
        raise DegenerateDataError(
            f"Eq. 5 needs several states; the trajectory has {len(run)} frame"
        )
    if len(hyd) < 2:
        raise DegenerateDataError(
            f"Eq. 5 needs >= 2 hydrostatic states, the trajectory has "
            f"{len(hyd)} hydrostatic frame(s) of {len(run)}"
        )
    p = np.array([run.frames[k].pressure for k in hyd])
    ref = hyd[int(np.argmin(np.abs(np.log(np.maximum(p, 1e-300) / options.ref_p))))]
    p0 = run.frames[ref].pressure
    use = [k for k in hyd if k == ref or run.frames[k].pressure > p0 * (1 + 1e-9)]
    if len(use) < 2:
        raise DegenerateDataError(
            f"no hydrostatic state above the reference p0 = {p0:.4g} "
            "N/m (frame {ref}); Eq. 5 needs states at p > p0"
        )
    return use


def _collapse(ctx: _Context) -> None:
    from forcenet import growth

    run, opt = ctx.run, ctx.options
    use = _collapse_frames(run, opt)
    res = growth.collapse([run.frames[k] for k in use], ref=0, which=opt.which)
    fit = res.fit
    states = [
        {
            "frame": use[s.index],
            "p": s.p,
            "p_ratio": s.p_ratio,
            "n_persisting": s.n_persisting,
            "persisting_fraction_ref": s.persisting_fraction_ref,
            "persisting_fraction_cur": s.persisting_fraction_cur,
            "ratio_median": s.ratio_median,
            "ratio_q25": s.ratio_q25,
            "ratio_q75": s.ratio_q75,
        }
        for s in res.states
    ]
    det = {
        "p0": res.p0,
        "ref_frame": use[0],
        "n_states": len(res.states),
        "n_ref_contacts": res.n_ref_contacts,
        "n_always": res.n_always,
        "persisting_fraction_mean": res.persisting_fraction_mean,
        "persisting_fraction_min": res.persisting_fraction_min,
        "last_ratio_median": res.states[-1].ratio_median,
        "states": states,
    }
    det.update(_fit_details(fit))
    cav = _equilibrium_caveats(run, use)
    meds = ", ".join(f"{st.ratio_median:.3g}" for st in res.states)
    cav.append(
        f"per-state medians of (f/f0)/(p/p0): {meds} (p/p0 = "
        + ", ".join(f"{st.p_ratio:.3g}" for st in res.states)
        + "); the pooled slope "
        "weights every contact's f/f0 equally, so weak contacts (small f0, large "
        "relative changes) pull it away from the medians"
    )
    if res.p0 < 0.5 * opt.ref_p or res.p0 > 2 * opt.ref_p:
        cav.append(
            f"reference p0 = {res.p0:.4g} N/m is far from the requested "
            f"{opt.ref_p:.4g} N/m (nearest stored hydrostatic state)"
        )
    figs = []
    if _has_plot("collapse_cloud"):
        figs.append(
            ctx.fig(
                "fig3_collapse.png",
                f"Fig. 3 style: f/f0 against p/p0 for the contacts persisting "
                f"from p0 = {res.p0 / 1e3:.3g} kN/m, 1-to-1 line (Eq. 5), binned "
                "means; inset: f(p) of five contacts persisting throughout.",
                _EQ5.name,
                lambda: _plot_fig("collapse_cloud", res),
            )
        )
    _ok(
        ctx,
        _EQ5,
        n=fit.n,
        estimate=fit.slope,
        ci=fit.ci,
        p_value=fit.p_value,
        verdict=res.verdict,
        caveats=cav,
        frames=use,
        details=det,
        figures=figs,
    )
    last = res.states[-1]
    frac = last.persisting_fraction_ref
    gap = 100 * (frac - 0.92)
    verdict = (
        f"{100 * frac:.1f}% of the p0 contacts persist at p/p0 = {last.p_ratio:.3g} "
        f"({gap:+.1f} points from the paper's ~92%)"
    )
    _ok(
        ctx,
        _PERSIST,
        n=res.n_ref_contacts,
        estimate=frac,
        verdict=verdict,
        frames=use,
        caveats=[f"the paper's share refers to 0.2 -> 1 kN/m; here p/p0 reaches {last.p_ratio:.3g}"]
        if abs(last.p_ratio - 5.0) > 0.5
        else [],
        details={
            "persisting_fraction_cur_last": last.persisting_fraction_cur,
            "persisting_fraction_mean": res.persisting_fraction_mean,
            "n_always": res.n_always,
            "p_ratio_last": last.p_ratio,
        },
    )


def _deviatoric_pair(run: _Run, options: ReportOptions) -> tuple[int, int]:
    n = len(run)
    if options.deviatoric_pair is not None:
        a, b = options.deviatoric_pair
        if not (-n <= a < n and -n <= b < n):
            raise InputError(
                f"deviatoric_pair {options.deviatoric_pair} out of range for {n} frames"
            )
        return a % n, b % n
    if n < 2:
        raise DegenerateDataError(f"Eq. 6 needs two states; the trajectory has {n} frame")
    pairs = [(k, k + 1) for k in range(n - 1) if run.kinds[k] == run.kinds[k + 1] == "deviatoric"]
    if not pairs:
        raise DegenerateDataError(
            f"no deviatoric increment: no two consecutive deviatoric frames among the {n} "
            f"frames (kinds: {', '.join(sorted(set(run.kinds)))})"
        )
    return pairs[-1]


def _deviatoric(ctx: _Context) -> None:
    from forcenet import growth

    run = ctx.run
    a, b = _deviatoric_pair(run, ctx.options)
    res = growth.deviatoric_growth(run.frames[a], run.frames[b])
    rel = min(abs(d.dsigma / d.sigma) for d in res.directions)
    cav = _equilibrium_caveats(run, (a, b), rel)
    if not res.opposite_signs:
        cav.append(
            "the principal stress increments have the same sign (not the paper's "
            "isobaric d sigma_y = -d sigma_x)"
        )
    if res.frame_source in ("increment", "axes"):
        cav.append(
            f"principal frame fell back to the {res.frame_source} (the measured stress is "
            "isotropic within tolerance)"
        )
    sl = [float(np.mean(run.frames[k].contacts.sliding)) for k in (a, b)]
    if max(sl) > 0.02:
        cav.append(
            f"{100 * max(sl):.1f}% of the contacts slide: the paper assumes sliding "
            "is insignificant at this stress level"
        )
    figs = []
    if _has_plot("deviatoric_panels"):
        figs.append(
            ctx.fig(
                "fig4_deviatoric_growth.png",
                f"Fig. 4 style: df_i against f_i d sigma_i / sigma_i for the x "
                f"(top) and y (bottom) principal directions, q/p = "
                f"{res.q_over_p_ref:.3g}, 1-to-1 line (Eq. 6), binned means.",
                "deviatoric_growth_x",
                lambda: _plot_fig("deviatoric_panels", res),
            )
        )
    for k, axis in enumerate("xy"):
        d = res.directions[k]
        fit = d.fit
        det = {
            "direction": d.label,
            "angle_deg": d.angle_deg,
            "sigma": d.sigma,
            "dsigma": d.dsigma,
            "q_over_p_ref": res.q_over_p_ref,
            "p_ref": res.p_ref,
            "opposite_signs": res.opposite_signs,
            "persisting_fraction_ref": res.match.get("persisting_fraction_ref"),
        }
        det.update(_fit_details(fit))
        c = list(cav)
        if d.label != axis:
            c.append(
                f"principal direction {k + 1} is {d.label} at {d.angle_deg:.1f} deg, "
                f"not the {axis} axis"
            )
        _ok(
            ctx,
            _EQ6[axis],
            n=res.n,
            estimate=fit.slope,
            ci=fit.ci,
            p_value=fit.p_value,
            verdict=fit.verdict,
            caveats=c,
            frames=(a, b),
            details=det,
            figures=figs if axis == "x" else (),
        )


def _path(ctx: _Context) -> None:
    from forcenet import growth

    run = ctx.run
    if len(run) < 3:
        raise DegenerateDataError(
            f"a path profile needs >= 3 states (>= 2 increments); the "
            f"trajectory has {len(run)} frame(s)"
        )
    res = growth.growth_path(run.frames, which=ctx.options.which)
    tested = res.n_tested_eq4 + res.n_tested_eq6
    if tested == 0:
        raise DegenerateDataError("no consecutive pair of states could be fitted")
    share = (res.n_consistent_eq4 + res.n_consistent_eq6) / tested
    pts = [
        {
            "frames": [p.index_ref, p.index_cur],
            "p_mid": p.p_mid,
            "q_over_p_mid": p.q_over_p_mid,
            "eq4_slope": None if p.eq4 is None else p.eq4.slope,
            "eq4_ci": None if p.eq4 is None else list(p.eq4.ci),
            "eq6": [
                {
                    "direction": lab,
                    "dsigma": ds,
                    "slope": None if ft is None else ft.slope,
                    "ci": None if ft is None else list(ft.ci),
                }
                for lab, ds, ft in p.eq6
            ],
            "sliding_share": p.sliding_share,
            "change_share": p.change_share,
            "note": p.note,
        }
        for p in res.points
    ]
    figs = []
    if _has_plot("growth_path_profile"):
        figs.append(
            ctx.fig(
                "growth_path.png",
                "Eq. 4 / Eq. 6 slopes with 95% CIs for every consecutive pair of "
                "states along the path, with the shares of sliding contacts and "
                "contact changes.",
                _PATH.name,
                lambda: _plot_fig("growth_path_profile", res),
            )
        )
    _ok(
        ctx,
        _PATH,
        n=tested,
        estimate=share,
        verdict=res.verdict,
        frames=range(len(run)),
        caveats=[
            f"{res.n_consistent_eq4} of {res.n_tested_eq4} Eq. 4 and "
            f"{res.n_consistent_eq6} of {res.n_tested_eq6} Eq. 6 fits consistent; "
            "consecutive pairs share states, so the fits are not independent"
        ],
        details={
            "kind": res.kind,
            "n_consistent_eq4": res.n_consistent_eq4,
            "n_tested_eq4": res.n_tested_eq4,
            "n_consistent_eq6": res.n_consistent_eq6,
            "n_tested_eq6": res.n_tested_eq6,
            "points": pts,
        },
        figures=figs,
    )


_COLLECTORS += [
    (_growth, (_EQ4, _KERNEL, _STRENGTH)),
    (_collapse, (_EQ5, _PERSIST)),
    (_deviatoric, (_EQ6["x"], _EQ6["y"])),
    (_path, (_PATH,)),
]


# ---------------------------------------------------------------------------------------
# collector: preferential attachment of new contacts
# ---------------------------------------------------------------------------------------
_ATTACH = {
    by: _Spec(
        f"attachment_{by}",
        f"Preferential attachment of new contacts by {by}",
        f"A particle gains new contacts at a rate that grows with its current {by} "
        f"({'k' if by == 'degree' else 's'}), as in growing complex networks; alpha = 0 is "
        "no preference, alpha = 1 the linear (Barabasi-Albert) kernel.",
        f"A({'k' if by == 'degree' else 's'}) ~ {'k' if by == 'degree' else 's'}^alpha  "
        "(prediction for linear preferential attachment: alpha = 1)",
        "Maximum likelihood of a conditional logit over the contacts born between "
        "consecutive frames (forcenet.attachment.fit_kernel, PAFit idea), "
        "profile-likelihood 95% interval; the p-value is the likelihood-ratio test of "
        "alpha = 0 (no preference).",
        1.0,
        "attachment exponent alpha",
        "dimensionless",
    )
    for by in ("degree", "strength")
}


def _attachment(ctx: _Context) -> None:
    from forcenet import attachment

    run = ctx.run
    if not ctx.options.attachment:
        for spec in _ATTACH.values():
            _skip(ctx, spec, "disabled (ReportOptions.attachment=False)")
        return
    if len(run) < 2:
        raise DegenerateDataError(
            f"attachment needs contact births between frames; the trajectory has {len(run)} frame"
        )
    for by, spec in _ATTACH.items():
        try:
            fit = attachment.fit_kernel(run.frames, by, which=ctx.options.which)
        except ForcenetError as exc:
            _skip(ctx, spec, str(exc).splitlines()[0])
            continue
        var = "degree" if by == "degree" else "strength"
        if fit.p_uniform >= 0.05:
            pref = "no significant preference (alpha = 0 not rejected"
        elif fit.alpha > 0:
            pref = f"preferential: new contacts favour high-{var} particles (alpha = 0 rejected"
        else:
            pref = f"anti-preferential: new contacts favour low-{var} particles (alpha = 0 rejected"
        lin = "inside" if fit.covers(1.0) else "outside"
        verdict = f"{pref}, p = {fit.p_uniform:.3g}); alpha = 1 {lin} the 95% CI"
        cav = [
            f"{fit.n_events} attachment events in {fit.n_groups} frame pairs; events of "
            "one frame pair are treated as independent draws"
        ]
        if fit.n_zero_dropped:
            cav.append(f"{fit.n_zero_dropped:g} node entries with value 0 never chosen (dropped)")
        if by == "strength":
            cav.append("A(s) uses strengths in N; alpha does not depend on the unit")
        figs = []
        if _has_plot("attachment_kernel"):
            figs.append(
                ctx.fig(
                    f"attachment_{by}.png",
                    f"Attachment kernel A({'k' if by == 'degree' else 's'}) of the contacts "
                    "born between consecutive frames (Jeong-Neda-Barabasi estimate, points) "
                    "with the maximum-likelihood power law (line).",
                    spec.name,
                    lambda by=by, fit=fit: _attachment_figure(run, by, fit, ctx.options.which),
                )
            )
        _ok(
            ctx,
            spec,
            figures=figs,
            n=fit.n_events,
            estimate=fit.alpha,
            ci=fit.ci,
            p_value=fit.p_uniform,
            verdict=verdict,
            caveats=cav,
            frames=range(len(run)),
            details={
                "se_wald": fit.se,
                "log_a0": fit.log_a0,
                "loglik": fit.loglik,
                "loglik_uniform": fit.loglik_uniform,
                "n_groups": fit.n_groups,
                "ci_method": fit.method,
            },
        )


def _attachment_figure(run: _Run, by: str, fit, which: str):
    import matplotlib.pyplot as plt

    from forcenet import attachment, plot

    est = attachment.jnb_kernel(run.frames, by, which=which)
    fig, ax = plt.subplots(figsize=(4.4, 3.3), constrained_layout=True)
    plot.attachment_kernel(est, fit, ax, label="new contacts")
    ax.set_title(f"{fit.n_events} attachment events in {fit.n_groups} frame pairs", fontsize=8)
    return fig


_COLLECTORS.append((_attachment, tuple(_ATTACH.values())))


# ---------------------------------------------------------------------------------------
# collector: force-distribution tail
# ---------------------------------------------------------------------------------------
_TAIL = _Spec(
    "force_tail",
    "Exponential, not power-law, tail of strong forces",
    "Preferential growth alone would give a power-law tail of P(f); static equilibrium "
    "cuts it, so strong forces (f > <f>) decay exponentially (the paper's Discussion).",
    "P(f/<f>) ~ exp(-lam f/<f>) for f > <f>, against P ~ (f/<f>)^-alpha  (prediction: "
    "the exponential is preferred, z > 0)",
    "Maximum-likelihood fits of six families to f/<f> above xmin = 1 (forcenet.tails."
    "analyze_tails); the estimate is Vuong's normalised log-likelihood ratio z of "
    "exponential vs power law (z > 0 favours the exponential), p-value two-sided; "
    "exponential rate lam with its exact 95% CI in the details.",
    None,
    "Vuong z, exponential vs power law",
    "dimensionless",
    "exponential decay of strong forces (refs. 19, 20 of the paper)",
)


def _tails(ctx: _Context) -> None:
    from forcenet import tails

    run, opt = ctx.run, ctx.options
    n = len(run)
    k = opt.tails_frame % n if -n <= opt.tails_frame < n else None
    if k is None:
        raise InputError(f"tails_frame {opt.tails_frame} out of range for {n} frames")
    s = run.frames[k]
    f = s.contacts.magnitude(opt.which)
    res = tails.analyze_tails(f, xmin=1.0, n_boot=opt.bootstrap, rng=opt.rng)
    lr = res.comparison("exponential", "power_law")
    best = res.best()
    pref = lr.preferred()
    verdict = (
        f"exponential preferred over power law (p = {lr.p:.3g})"
        if pref == "exponential"
        else f"power law preferred (p = {lr.p:.3g})"
        if pref == "power_law"
        else f"undecided between exponential and power law (p = {lr.p:.3g})"
    ) + f"; best of {len(res.fits)} families: {best}"
    ex = res.fits.get("exponential")
    pl = res.fits.get("power_law")
    det = {
        "frame_pressure": s.pressure,
        "xmin": res.xmin,
        "n_tail": res.n_tail,
        "mean_force": res.mean_force,
        "R": lr.R,
        "best_family": best,
        "lam": None if ex is None else ex.params["lam"],
        "lam_ci": None if ex is None else list(ex.ci["lam"]),
        "alpha_power_law": None if pl is None else pl.params["alpha"],
        "loglik": {name: fit.loglik for name, fit in res.fits.items()},
    }
    if res.gof is not None:
        det["gof_family"] = res.gof.family
        det["gof_p"] = res.gof.p
        det["gof_n_boot"] = res.gof.n_boot
    if res.weak is not None:
        det["weak_theta"] = res.weak.theta
        det["weak_theta_ci"] = list(res.weak.ci)
    cav = [
        f"one state (frame {k}, p = {s.pressure:.4g} N/m), {res.n} contact forces, "
        f"{res.n_tail} above <f>"
    ]
    if res.n_tail < 500:
        cav.append(f"only {res.n_tail} forces in the tail: family comparisons have little power")
    if run.engine == "synthetic":
        cav.append("synthetic forces (forcenet.data): not an equilibrium force network")
    figs = []
    if _has_plot("tails_figure"):
        figs.append(
            ctx.fig(
                "tails.png",
                f"Force distribution of frame {k}: complementary CDF of f/<f> on log-log "
                f"and semi-log axes with every family fitted above xmin = {res.xmin:g} "
                "(an exponential is straight on the semi-log panel), and P(f/<f>).",
                _TAIL.name,
                lambda: _plot_fig("tails_figure", res),
            )
        )
    _ok(
        ctx,
        _TAIL,
        n=res.n_tail,
        estimate=lr.statistic,
        p_value=lr.p,
        verdict=verdict,
        caveats=cav,
        frames=(k,),
        details=det,
        figures=figs,
    )


_COLLECTORS.append((_tails, (_TAIL,)))


# ---------------------------------------------------------------------------------------
# collector: the same statistics on matched network models (BA, BBV, Yule, Polya, urns)
# ---------------------------------------------------------------------------------------
#: Columns of the model-comparison table in report.md (all from ComparisonTable rows).
COMPARISON_COLUMNS = (
    "system",
    "n_events",
    "alpha_k",
    "alpha_k_ci",
    "growth_slope",
    "growth_slope_ci",
    "gini_first",
    "gini_last",
    "cv_first",
    "cv_last",
    "tail",
)


def _comparison(ctx: _Context) -> None:
    from forcenet import compare

    run = ctx.run
    if not ctx.options.compare:
        ctx.comparison[run.label] = {"skipped": "disabled (ReportOptions.compare=False)"}
        return
    if len(run) < 2:
        ctx.comparison[run.label] = {
            "skipped": f"model comparison needs >= 2 frames; the trajectory has {len(run)}"
        }
        return
    try:
        tab = compare.compare(run.frames, rng=ctx.options.rng, which=ctx.options.which)
    except ForcenetError as exc:
        ctx.comparison[run.label] = {"skipped": str(exc).splitlines()[0]}
        return
    d = tab.to_dict()
    ctx.comparison[run.label] = _clean({"columns": list(COMPARISON_COLUMNS), "rows": d["rows"]})
    if tab.curves and _has_plot("heterogeneity_curves"):

        def fig():
            import matplotlib.pyplot as plt

            from forcenet import plot

            f, (a, b) = plt.subplots(1, 2, figsize=(7.0, 3.0), constrained_layout=True)
            plot.heterogeneity_curves(tab.curves, a, stat="gini")
            plot.heterogeneity_curves(tab.curves, b, stat="cv")
            b.get_legend().remove()
            return f

        ctx.fig(
            "heterogeneity.png",
            "Heterogeneity of the normalised values v/<v> along the loading (Gini, "
            "left; coefficient of variation, right) for the contact network and the "
            "matched models: preferential growth with exact proportional sharing "
            "(force urn, Eq. 2) keeps it constant, Polya/Yule/BA-type growth raises it.",
            None,
            fig,
        )


_COLLECTORS.append((_comparison, ()))


# ---------------------------------------------------------------------------------------
# collector: the increments against the exact linear (elastic) response
# ---------------------------------------------------------------------------------------
def _elastic_spec(name: str, what: str, eq: str) -> _Spec:
    return _Spec(
        name,
        f"Elastic share of the {what} increment",
        "The simulated force increment is the linear elastic response of the packing to "
        "the stress increment (contact stiffness matrix with the pre-stress terms, sliding "
        "contacts on their cone, no rearrangement); the elastic share says how much of "
        f"the scatter about {eq} that response explains.",
        "df_sim = b df_pred  (prediction b = 1); elastic share = 1 - sum (d_sim - "
        "d_pred)^2 / sum d_sim^2 with d = df - (growth-rule prediction)",
        "forcenet.stiffness.compare_with_increment: sparse stiffness matrix of the "
        "reference state solved for the measured stress increment, then OLS of the "
        "simulated df on the predicted df over the persisting load-bearing contacts "
        "(95% CI).",
        1.0,
        "slope of df_sim on df_pred",
        "dimensionless",
    )


_ELASTIC = {
    "total": _elastic_spec("elastic_response", "hydrostatic (Eq. 4)", "df = f dp/p"),
    "x": _elastic_spec(
        "elastic_response_x", "deviatoric x (Eq. 6)", "df_x = f_x d sigma_x / sigma_x"
    ),
    "y": _elastic_spec(
        "elastic_response_y", "deviatoric y (Eq. 6)", "df_y = f_y d sigma_y / sigma_y"
    ),
}


def _elastic(ctx: _Context) -> None:
    from forcenet import stiffness

    run = ctx.run
    jobs = []
    try:
        jobs.append(("total", _hydrostatic_pair(run, ctx.options)))
    except DegenerateDataError as exc:
        _skip(ctx, _ELASTIC["total"], str(exc).splitlines()[0])
    try:
        pair = _deviatoric_pair(run, ctx.options)
        jobs += [("x", pair), ("y", pair)]
    except DegenerateDataError as exc:
        for w in ("x", "y"):
            _skip(ctx, _ELASTIC[w], str(exc).splitlines()[0])
    response = {}
    for which, (a, b) in jobs:
        spec = _ELASTIC[which]
        try:
            resp = response.get((a, b))
            res = stiffness.compare_with_increment(
                run.frames[a], run.frames[b], which=which, response=resp
            )
            response[(a, b)] = res.response
        except ForcenetError as exc:
            _skip(ctx, spec, str(exc).splitlines()[0])
            continue
        verdict = (
            f"{100 * res.elastic_share:.1f}% of the scatter about the growth rule is "
            f"the elastic response, {100 * res.rearrangement_share:.1f}% "
            f"rearrangement; slope {res.slope:.4g}, R^2 {res.r2:.4g}"
        )
        cav = _equilibrium_caveats(run, (a, b))
        cav.append(
            f"{res.n - res.n_elastic} of {res.n} contacts slide or sit at the Coulomb "
            f"limit; {res.n_lost} lost and {res.n_new} new contacts are not compared"
        )
        _ok(
            ctx,
            spec,
            n=res.n,
            estimate=res.slope,
            ci=res.slope_ci,
            verdict=verdict,
            caveats=cav,
            frames=(a, b),
            details={
                "elastic_share": res.elastic_share,
                "rearrangement_share": res.rearrangement_share,
                "r2": res.r2,
                "slope_with_intercept": res.slope_with_intercept,
                "intercept": res.intercept,
                "rel_error_max": res.rel_error_max,
                "rel_error_rms": res.rel_error_rms,
                "scatter_sim": res.scatter_sim,
                "scatter_pred": res.scatter_pred,
                "scatter_residual": res.scatter_residual,
                "n_elastic": res.n_elastic,
            },
        )


_COLLECTORS.insert(4, (_elastic, tuple(_ELASTIC.values())))
