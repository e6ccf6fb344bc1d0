"""The study table: every metric of every level pooled over the seeds.

For one level and one metric, the members' estimates are pooled as follows:

- every member gives a 95% CI: random-effects pooling of :func:`forcenet.pooling.pool`
  (Paule-Mandel tau^2, HKSJ t interval on k - 1 degrees of freedom), the member
  standard errors taken from their intervals;
- some member gives no CI (shares, fractions, the Vuong z): the mean over seeds and
  its Student t interval on k - 1 degrees of freedom (each seed one draw of the
  level's population of packings, so the seed-to-seed spread is the whole error);
- a categorical metric (the tail family): the modal value and the counts.

One row per level x metric (a tidy table), written as ``table.csv`` and ``table.json``.
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
from collections import Counter
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from forcenet.errors import DegenerateDataError, InputError
from forcenet.pooling import mean_interval, pool, se_from_ci
from forcenet.workflows.study.metrics import METRICS, extract

__all__ = ["StudyTable", "pool_level", "study_table", "write_table", "COLUMNS"]

#: Columns of ``table.csv`` (``table.json`` rows hold these plus ``values`` and ``seeds``).
COLUMNS = (
    "study",
    "level_index",
    "level",
    "metric",
    "k",
    "estimate",
    "ci_lo",
    "ci_hi",
    "se",
    "method",
    "tau2",
    "i2",
    "prediction",
    "p_value",
    "q_value",
    "diff_vs_first",
    "diff_ci_lo",
    "diff_ci_hi",
    "tost_margin",
    "tost_p",
    "failed",
    "counts",
)


def pool_level(
    values, cis=None, *, alpha: float = 0.05, categorical: bool = False, bounds=None
) -> dict:
    """Pool one metric over the seeds of one level.

    Parameters
    ----------
    values : sequence
        One estimate per member (labels for a categorical metric).
    cis : sequence of (2,) or None, optional
        The members' ``(1 - alpha)`` intervals; None entries (or ``cis=None``) mean a
        member without one.
    alpha : float
    categorical : bool
    bounds : (float, float), optional
        The range of the quantity (e.g. ``(0, 1)`` for a share): an interval reaching
        past it is clipped to it, and ``method`` says so.

    Returns
    -------
    dict
        ``k``, ``estimate``, ``ci_lo``, ``ci_hi``, ``se``, ``method``, ``tau2``, ``i2``
        and, for a categorical metric, ``counts``.

    Examples
    --------
    >>> r = pool_level([1.0, 1.2, 0.9, 1.1])
    >>> r["method"], round(r["estimate"], 3), r["k"]
    ('mean over seeds, t CI', 1.05, 4)
    """
    out = _pool_unbounded(values, cis, alpha, categorical, fraction=_is_unit(bounds))
    if bounds is not None and out["ci_lo"] is not None:
        lo, hi = (float(b) for b in bounds)
        if out["ci_lo"] < lo or out["ci_hi"] > hi:
            out["ci_lo"] = max(out["ci_lo"], lo)
            out["ci_hi"] = min(out["ci_hi"], hi)
            out["method"] += f"; CI clipped to the range [{lo:g}, {hi:g}]"
    return out


def _is_unit(bounds) -> bool:
    return bounds is not None and tuple(float(b) for b in bounds) == (0.0, 1.0)


def _pool_unbounded(values, cis, alpha, categorical, fraction=False) -> dict:
    vals = list(values)
    k = len(vals)
    out = {
        "k": k,
        "estimate": None,
        "ci_lo": None,
        "ci_hi": None,
        "se": None,
        "method": "",
        "tau2": None,
        "i2": None,
        "counts": None,
    }
    if k == 0:
        out["method"] = "no member gave this metric"
        return out
    if categorical:
        c = Counter(vals)
        out.update(
            estimate=c.most_common(1)[0][0],
            method="mode over seeds",
            counts="; ".join(f"{a}: {b}" for a, b in c.most_common()),
        )
        return out
    y = np.asarray(vals, dtype=float)
    cis = [None] * k if cis is None else list(cis)
    if k == 1:
        ci = cis[0]
        out.update(estimate=float(y[0]), method="single member (its own CI)")
        if ci is not None:
            out.update(ci_lo=float(ci[0]), ci_hi=float(ci[1]))
        return out
    if all(ci is not None for ci in cis):
        try:
            ses = [se_from_ci(ci, alpha) for ci in cis]
            # modified HKSJ: with 4 seeds whose estimates happen to agree, plain HKSJ can
            # be narrower than the fixed-effect interval (Roever, Knapp & Friede 2015)
            r = pool(y, ses, alpha=alpha, ci="modified-hksj")
        except (DegenerateDataError, InputError):
            pass
        else:
            out.update(
                estimate=r.estimate,
                ci_lo=r.ci[0],
                ci_hi=r.ci[1],
                se=r.se,
                method="random effects (Paule-Mandel), modified HKSJ t CI",
                tau2=r.tau2,
                i2=r.i2,
            )
            return out
    se = float(y.std(ddof=1) / math.sqrt(k))
    m, (lo, hi), how = mean_interval(y, alpha=alpha, fraction=fraction)
    method = "mean over seeds, t CI"
    if "logit" in how:
        method = "mean over seeds, t CI on the logit scale"
    elif "clipped" in how:  # a seed at exactly 0 or 1
        method = "mean over seeds, t CI; CI clipped to the range [0, 1]"
    out.update(estimate=m, ci_lo=lo, ci_hi=hi, se=se, method=method)
    return out


@dataclass(frozen=True)
class StudyTable:
    """The tidy table of a study: one row per level x metric.

    Attributes
    ----------
    study : str
    factors : tuple of str
    rows : tuple of dict
        Keys :data:`COLUMNS`, the factor values, ``values`` and ``seeds``.
    """

    study: str
    factors: tuple
    rows: tuple

    def to_dict(self) -> dict:
        """The result as a JSON-ready dict (nested results as dicts, arrays as lists).

        Returns
        -------
        dict
            Plain Python types only, as written to JSON files.
        """
        return {
            "schema": "forcenet-study-table/1",
            "study": self.study,
            "factors": list(self.factors),
            "rows": [dict(r) for r in self.rows],
        }

    def summary(self) -> str:
        """A short text summary (the numbers, the interval, the verdict).

        Returns
        -------
        str
            Human-readable text, one line or a few.
        """
        lines = [f"study {self.study}: {len(self.rows)} rows (level x metric)"]
        for r in self.rows:
            if r["estimate"] is None:
                est = "n/a"
            elif isinstance(r["estimate"], str):
                est = f"{r['estimate']} ({r['counts']})"
            elif r["ci_lo"] is None:
                est = f"{r['estimate']:.4g}"
            else:
                est = f"{r['estimate']:.4g} [{r['ci_lo']:.4g}, {r['ci_hi']:.4g}]"
            if r.get("q_value") is not None:
                est += f"  vs {r['prediction']:g}: p {r['p_value']:.2g}, BH q {r['q_value']:.2g}"
            lines.append(f"  {r['level']:<28} {r['metric']:<22} k={r['k']:<3} {est}")
        return "\n".join(lines)

    def select(self, metric: str) -> list[dict]:
        """The rows of one metric, in level order.

        Parameters
        ----------
        metric : str
            A metric name (one of the study's ``metrics``).

        Returns
        -------
        list of dict
            The rows whose ``"metric"`` is ``metric`` (empty for an unknown name).
        """
        return [r for r in self.rows if r["metric"] == metric]

    def to_dataframe(self, values: bool = False):
        """The table as a pandas DataFrame, one row per level x metric (needs pandas).

        Parameters
        ----------
        values : bool, default False
            Also the columns ``values`` and ``seeds``: each row's member estimates and
            their seeds, as lists.

        Returns
        -------
        pandas.DataFrame
            The columns of ``table.csv`` (:data:`COLUMNS` with the factor columns after
            ``level``); a missing value is NaN in a numeric column, None otherwise.

        Raises
        ------
        ImportError
            If pandas is not installed.

        Examples
        --------
        >>> t = StudyTable("s", ("mu",), ({"study": "s", "level_index": 0, "level": "mu=0.1",
        ...                                "mu": 0.1, "metric": "m", "estimate": 1.0},))
        >>> t.to_dataframe()[["level", "mu", "metric", "estimate", "ci_lo"]].values.tolist()
        [['mu=0.1', 0.1, 'm', 1.0, None]]
        """
        from forcenet._tables import pandas

        pd = pandas("StudyTable.to_dataframe()")
        cols = list(COLUMNS[:3]) + list(self.factors) + list(COLUMNS[3:])
        if values:
            cols += ["values", "seeds"]
        return pd.DataFrame([{c: r.get(c) for c in cols} for r in self.rows], columns=cols)

    def to_csv(self) -> str:
        """The result as CSV text.

        Returns
        -------
        str
            CSV with a header row.
        """
        buf = io.StringIO()
        cols = list(COLUMNS[:3]) + list(self.factors) + list(COLUMNS[3:])
        w = csv.DictWriter(buf, fieldnames=cols, extrasaction="ignore", lineterminator="\n")
        w.writeheader()
        for r in self.rows:
            w.writerow({c: "" if r.get(c) is None else r.get(c) for c in cols})
        return buf.getvalue()


def study_table(out, *, alpha: float = 0.05) -> StudyTable:
    """Pool every metric of every level of the study in ``out`` over its seeds.

    Parameters
    ----------
    out : path
        A :func:`~forcenet.workflows.study.runner.run_study` directory.
    alpha : float

    Returns
    -------
    StudyTable

    Raises
    ------
    InputError
        ``out`` is not a study directory, or no member has finished.
    """
    from forcenet.workflows.study.runner import study_status

    out = Path(out)
    st = study_status(out)
    spec = st["spec"]
    if not st["finished"]:
        raise InputError(f"{out}: no member of study {spec.name!r} has finished; run it first")
    fin = set(st["finished"])
    tests = {}
    for name in fin:
        tests[name] = json.loads((out / "members" / f"{name}.tests.json").read_text())["tests"]
    levels = spec.levels
    by_level: dict[int, list] = {k: [] for k in range(len(levels))}
    for m in spec.members():
        by_level[m.level].append(m)
    rows = []
    for k, lev in enumerate(levels):
        done = [m for m in by_level[k] if m.name in fin]
        for metric in spec.metrics:
            mt = METRICS[metric]
            got = [(m, extract(tests[m.name], metric)) for m in done]
            got = [(m, g) for m, g in got if g is not None]
            r = pool_level(
                [g[0] for _, g in got],
                [g[1] for _, g in got],
                alpha=alpha,
                categorical=mt.categorical,
                bounds=mt.bounds,
            )
            rows.append(
                {
                    "study": spec.name,
                    "level_index": k,
                    "level": lev.label,
                    **lev.values,
                    "metric": metric,
                    **r,
                    "prediction": mt.prediction,
                    "failed": len(by_level[k]) - len(done),
                    "values": [g[0] for _, g in got],
                    "seeds": [m.seed for m, _ in got],
                }
            )
    _add_p_and_q(rows)
    _add_paired_equivalence(rows)
    return StudyTable(spec.name, tuple(f.name for f in spec.factors), tuple(rows))


#: Equivalence margin of the paired TOST against the first level, for metrics that are
#: slopes or exponents with prediction 1 (a 2% change of a growth slope: finer than the
#: paper's own Eq. 6 uncertainties, +/- 0.028 and +/- 0.066).
TOST_MARGIN = 0.02


def _add_paired_equivalence(rows: list[dict]) -> None:
    """Each level's paired difference from the first level, seed by seed, and the TOST
    p-value for equivalence within :data:`TOST_MARGIN` (slope-like metrics only): the
    test behind "no difference" claims, which overlapping intervals are not."""
    from forcenet.pooling import paired_equivalence

    first = {r["metric"]: r for r in rows if r.get("level_index") == 0}
    for r in rows:
        for key in ("diff_vs_first", "diff_ci_lo", "diff_ci_hi", "tost_margin", "tost_p"):
            r.setdefault(key, None)
        ref = first.get(r["metric"])
        if ref is None or r is ref or r.get("prediction") != 1.0:
            continue
        a = dict(zip(ref.get("seeds") or [], ref.get("values") or []))
        b = dict(zip(r.get("seeds") or [], r.get("values") or []))
        shared = [s for s in a if s in b]
        vals = [(a[s], b[s]) for s in shared]
        if len(vals) < 2 or not all(isinstance(v, (int, float)) for pair in vals for v in pair):
            continue
        try:
            e = paired_equivalence([x for x, _ in vals], [y for _, y in vals], margin=TOST_MARGIN)
        except (DegenerateDataError, InputError):
            continue
        r.update(
            diff_vs_first=e["difference"],
            diff_ci_lo=e["ci"][0],
            diff_ci_hi=e["ci"][1],
            tost_margin=TOST_MARGIN,
            tost_p=e["p"],
        )


def _add_p_and_q(rows: list[dict]) -> None:
    """Two-sided p-value of each pooled estimate against its metric's prediction (t with
    k - 1 dof on ``se``, the statistic behind its interval) and the Benjamini-Hochberg
    q-value over every such row of the table: with about a hundred level x metric
    verdicts per table, a row is called different from its prediction at false-discovery
    rate q rather than at a per-comparison 5%."""
    from scipy import stats
    from statsmodels.stats.multitest import multipletests

    idx, ps = [], []
    for i, r in enumerate(rows):
        r["p_value"], r["q_value"] = None, None
        est, se, pred, k = r.get("estimate"), r.get("se"), r.get("prediction"), r.get("k", 0)
        if pred is None or not isinstance(est, (int, float)) or isinstance(est, bool):
            continue
        if se is None or not se > 0 or k < 2 or not math.isfinite(est):
            continue
        p = float(2.0 * stats.t.sf(abs(est - pred) / se, k - 1))
        r["p_value"] = p
        idx.append(i)
        ps.append(p)
    if ps:
        q = multipletests(ps, method="fdr_bh")[1]
        for i, qv in zip(idx, q):
            rows[i]["q_value"] = float(qv)


def write_table(table: StudyTable, out) -> dict:
    """Write ``table.csv`` and ``table.json`` into ``out`` (atomic renames).

    Parameters
    ----------
    table : StudyTable
        The pooled table (:func:`study_table`).
    out : str or path-like
        Directory, created if missing; each file is written to ``.<name>.tmp`` there
        and renamed over the old one.

    Returns
    -------
    dict
        ``{"csv": path, "json": path}``.
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    files = {}
    for name, text in (
        ("table.csv", table.to_csv()),
        ("table.json", json.dumps(table.to_dict(), indent=2) + "\n"),
    ):
        tmp = out / f".{name}.tmp"
        tmp.write_text(text)
        os.replace(tmp, out / name)
        files[name.split(".")[1]] = str(out / name)
    return files
