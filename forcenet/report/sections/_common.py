"""The machinery every collector shares: context, test specs, recording, caveats.

A collector is a function ``f(ctx)`` that calls one family of analysis modules and
records each test with :func:`_ok` or :func:`_skip`; :func:`_collect` runs one and
turns analysis errors into skipped/error entries. :func:`_equilibrium_caveats`
words the equilibrium quality of the frames a test used; :func:`_has_plot` and
:func:`_plot_fig` draw the figures of a test through :mod:`forcenet.plot`.
"""

from __future__ import annotations

import math
import traceback
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from forcenet.errors import ForcenetError
from forcenet.report._format import _num, fmt
from forcenet.report.model import HypothesisTest, ReportOptions
from forcenet.report.runs import Run, equilibrium_criterion


# ---------------------------------------------------------------------------------------
# collecting the tests
# ---------------------------------------------------------------------------------------
@dataclass
class _Context:
    run: Run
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


def _ok(ctx: _Context, spec: _Spec, *, se: float | None = None, **fields) -> HypothesisTest:
    """Record a finished test of ``spec``; ``fields`` are HypothesisTest fields.

    ``estimate`` and ``ci`` are rounded for display; their unrounded values and ``se``
    (the standard error behind ``ci``, where the analysis gives one) go to ``exact``,
    which ensemble pooling reads.
    """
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
    if base.get("estimate") is not None:
        ci = base.get("ci")
        base["exact"] = {
            "estimate": float(base["estimate"]),
            "ci": None if ci is None else tuple(math.nan if v is None else float(v) for v in ci),
            "se": None if se is None else float(se),
        }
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
    run: Run, frames: Sequence[int], rel_increment: float | None = None
) -> list[str]:
    """Caveats on equilibrium quality, sliding and engine of the frames a test used."""
    out = []
    frames = list(frames)
    crit = equilibrium_criterion(run.frames[frames[-1]].metadata) or equilibrium_criterion(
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
# figures of the tests
# ---------------------------------------------------------------------------------------
def _has_plot(name: str) -> bool:
    from forcenet import plot

    return callable(getattr(plot, name, None))


def _plot_fig(name: str, result, **kw):
    from forcenet import plot

    out = getattr(plot, name)(result, **kw)
    if isinstance(out, np.ndarray):  # functions drawing several panels return their Axes
        out = out.ravel()[0]
    return getattr(out, "figure", out)
