"""Ensemble statistics: pooling one test over many simulations.

The paper's results come from a single simulation "and no ensemble averaging has
been performed". With several members (seeds, parameters) each giving an estimate
and its standard error, :func:`pool` combines them with a random-effects
meta-analysis (statsmodels ``combine_effects``): the between-member variance tau^2
is estimated (Paule-Mandel by default) and the confidence interval of the pooled
estimate uses the Hartung-Knapp-Sidik-Jonkman (HKSJ) variance with a t distribution
on k - 1 degrees of freedom, which keeps its coverage close to nominal for the
handful of members an ensemble usually has (measured in ``tests/test_ensemble_stats``:
0.93-0.95 for k = 4-12; the normal-theory random-effects interval falls to 0.84-0.89
there, and the "modified" HKSJ, never narrower than it, rises to 0.98-1.0).
DerSimonian-Laird (``method_re="chi2"``) is computed here with tau^2 truncated at 0
(statsmodels keeps a negative value). :func:`pool_tests` pools the members'
full-precision numbers (the ``exact`` entry of a report test), not the rounded ones.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Mapping
from dataclasses import asdict, dataclass

import numpy as np
from scipy import stats

from forcenet._results import Result
from forcenet.errors import DegenerateDataError, InputError

__all__ = ["PooledResult", "pool", "se_from_ci", "mean_interval", "paired_equivalence"]


@dataclass(frozen=True)
class PooledResult(Result):
    """A random-effects pooled estimate over ensemble members.

    Attributes
    ----------
    name : str
        The statistic pooled (e.g. ``"hydrostatic_growth.slope"``).
    estimate : float
        Random-effects pooled estimate.
    ci : tuple of float
        ``(1 - alpha)`` confidence interval: by default HKSJ, t with k - 1 dof (the
        ``ci`` argument of :func:`pool` also gives the modified HKSJ or the normal
        random-effects interval; ``method`` says which).
    se : float
        Standard error behind ``ci``.
    fixed_estimate, fixed_ci
        Fixed-effect (inverse-variance) estimate and its normal CI.
    tau2 : float
        Between-member variance of the true effects.
    i2 : float
        Share of the total variance due to between-member heterogeneity, in [0, 1].
    q, q_pvalue : float
        Cochran's Q and its chi-square(k - 1) p-value (homogeneity test).
    k : int
        Number of members pooled.
    members : list of dict
        Per-member ``name``, ``estimate``, ``se``, ``weight`` (random effects).
    method : str
        The tau^2 estimator (Paule-Mandel or DerSimonian-Laird) and the kind of ``ci``.
    alpha : float
        Significance level of ``ci``.
    prediction : float or None
        The value the hypothesis predicts; ``verdict`` says whether ``ci`` contains it.
    verdict : str
        Whether ``ci`` contains ``prediction`` ("no prediction given" without one).
    """

    name: str
    estimate: float
    ci: tuple[float, float]
    se: float
    fixed_estimate: float
    fixed_ci: tuple[float, float]
    tau2: float
    i2: float
    q: float
    q_pvalue: float
    k: int
    members: list
    method: str
    alpha: float
    prediction: float | None
    verdict: str

    def summary(self) -> str:
        """A short text summary (the numbers, the interval, the verdict).

        Returns
        -------
        str
            Human-readable text, one line or a few.
        """
        lo, hi = self.ci
        lines = [
            f"{self.name}: random-effects pooled estimate over k={self.k} members",
            f"  estimate {self.estimate:.4g}, {100 * (1 - self.alpha):.0f}% CI "
            f"[{lo:.4g}, {hi:.4g}] ({self.method})",
            f"  fixed effect {self.fixed_estimate:.4g} "
            f"[{self.fixed_ci[0]:.4g}, {self.fixed_ci[1]:.4g}]",
            f"  heterogeneity tau^2 {self.tau2:.3g}, I^2 {100 * self.i2:.1f}%, "
            f"Q {self.q:.3g} (p = {self.q_pvalue:.3g})",
            f"  verdict: {self.verdict}",
        ]
        return "\n".join(lines)

    def to_dict(self) -> dict:
        """The result as a JSON-ready dict (nested results as dicts, arrays as lists).

        Returns
        -------
        dict
            Plain Python types only, as written to JSON files.
        """
        d = asdict(self)
        d["ci"] = list(self.ci)
        d["fixed_ci"] = list(self.fixed_ci)
        return d


def se_from_ci(ci, alpha: float = 0.05, dof: float | None = None) -> float:
    """Standard error implied by a symmetric ``(1 - alpha)`` interval (normal or t).

    Parameters
    ----------
    ci : (2,) sequence of float
        The interval ``(lo, hi)``, unit of the estimate.
    alpha : float
        One minus its confidence level.
    dof : float, optional
        Degrees of freedom of a t interval; a normal interval when None.

    Returns
    -------
    float
        The standard error, unit of the estimate.

    Raises
    ------
    InputError
        If an argument has the wrong type or value (the message names it and what was
        expected).
    """
    lo, hi = (float(v) for v in ci)
    if not (math.isfinite(lo) and math.isfinite(hi) and hi >= lo):
        raise InputError(f"ci must be a finite interval (lo <= hi), got {ci!r}")
    crit = stats.norm.ppf(1 - alpha / 2) if dof is None else stats.t.ppf(1 - alpha / 2, dof)
    return (hi - lo) / (2.0 * crit)


def _dersimonian_laird(y: np.ndarray, v: np.ndarray) -> tuple:
    """DerSimonian-Laird random effects with tau^2 truncated at 0.

    Returns ``(estimate, normal RE se, HKSJ se, fixed estimate, its se, Q, tau^2,
    raw I^2, relative RE weights)``; the HKSJ variance is statsmodels'
    ``sum w_i (y_i - mu)^2 / ((k - 1) sum w_i)``.
    """
    k = y.size
    w = 1.0 / v
    sw = float(w.sum())
    fe = float(w @ y) / sw
    q = float(w @ (y - fe) ** 2)
    c = sw - float(w @ w) / sw
    tau2 = max(0.0, (q - (k - 1)) / c) if c > 0 else 0.0
    wr = 1.0 / (v + tau2)
    swr = float(wr.sum())
    est = float(wr @ y) / swr
    var_hksj = float(wr @ (y - est) ** 2) / ((k - 1) * swr)
    i2 = 1.0 - (k - 1) / q if q > 0 else 0.0
    return (
        est,
        math.sqrt(1.0 / swr),
        math.sqrt(var_hksj),
        fe,
        math.sqrt(1.0 / sw),
        q,
        float(tau2),
        i2,
        wr / swr,
    )


def pool(
    estimates,
    ses,
    *,
    names=None,
    name: str = "estimate",
    prediction=None,
    alpha: float = 0.05,
    method_re: str = "iterated",
    ci: str = "hksj",
) -> PooledResult:
    """Random-effects pooling of per-member estimates.

    Parameters
    ----------
    estimates : (k,) array_like
        One estimate per member (k >= 2).
    ses : (k,) array_like
        Their standard errors, > 0.
    names : list of str, optional
        Member names, for the forest plot and the table.
    name : str
        Name of the pooled statistic.
    prediction : float, optional
        Value predicted by the hypothesis (e.g. 1.0 for Eq. 4's slope).
    alpha : float
        1 - confidence level.
    method_re : {"iterated", "chi2"}
        tau^2 estimator: Paule-Mandel ("iterated", statsmodels ``combine_effects``) or
        DerSimonian-Laird ("chi2", truncated at 0; estimate, weights and interval all
        use the truncated value).
    ci : {"hksj", "modified-hksj", "normal"}
        Interval for the pooled estimate: HKSJ with t(k - 1) (default), HKSJ never
        narrower than the normal random-effects interval (conservative), or the
        normal random-effects interval (anti-conservative for small k).

    Returns
    -------
    PooledResult

    Raises
    ------
    DegenerateDataError
        If the data cannot support the computation (too few points, no variation, a zero
        denominator); the message says which.
    InputError
        If an argument has the wrong type or value (the message names it and what was
        expected).

    Examples
    --------
    >>> r = pool([1.0, 1.02, 0.98, 1.01], [0.01, 0.01, 0.01, 0.01], prediction=1.0)
    >>> round(r.estimate, 4), r.k
    (1.0025, 4)
    """
    from statsmodels.stats.meta_analysis import combine_effects

    y = np.asarray(estimates, dtype=np.float64).ravel()
    s = np.asarray(ses, dtype=np.float64).ravel()
    k = y.size
    if k < 2:
        raise DegenerateDataError(f"pooling needs at least 2 members, got {k}")
    if s.size != k:
        raise InputError(f"got {k} estimates but {s.size} standard errors")
    if not (np.all(np.isfinite(y)) and np.all(np.isfinite(s))):
        raise InputError("estimates and standard errors must be finite")
    if np.any(s <= 0):
        raise InputError(f"standard errors must be > 0, got min {s.min()!r}")
    if not 0 < alpha < 1:
        raise InputError(f"alpha must lie in (0, 1), got {alpha!r}")
    if method_re not in ("iterated", "chi2"):
        raise InputError(f"method_re must be 'iterated' or 'chi2', got {method_re!r}")
    if ci not in ("hksj", "modified-hksj", "normal"):
        raise InputError(f"ci must be 'hksj', 'modified-hksj' or 'normal', got {ci!r}")
    names = [f"member {m}" for m in range(k)] if names is None else [str(n) for n in names]
    if len(names) != k:
        raise InputError(f"got {k} estimates but {len(names)} names")
    if method_re == "iterated":
        res = combine_effects(y, s * s, method_re=method_re, row_names=names, alpha=alpha)
        est = float(res.mean_effect_re)
        sd_re = float(res.sd_eff_w_re)
        sd_hksj = float(res.sd_eff_w_re_hksj)
        fe, sd_fe = float(res.mean_effect_fe), float(res.sd_eff_w_fe)
        q, tau2 = float(res.q), float(max(res.tau2, 0.0))
        i2_raw = float(res.i2)
        w = np.asarray(res.weights_rel_re, dtype=float)
    else:
        # statsmodels' DerSimonian-Laird keeps a negative tau^2 (weights, estimate and
        # CI then come from it); the estimator truncates it at 0
        est, sd_re, sd_hksj, fe, sd_fe, q, tau2, i2_raw, w = _dersimonian_laird(y, s * s)
    if ci == "normal":
        se = sd_re
        crit = stats.norm.ppf(1 - alpha / 2)
    else:
        se = sd_hksj
        if ci == "modified-hksj":
            se = max(se, sd_re)
        crit = stats.t.ppf(1 - alpha / 2, k - 1)
    ci_kind = ci
    ci = (est - crit * se, est + crit * se)
    zc = stats.norm.ppf(1 - alpha / 2)
    fci = (fe - zc * sd_fe, fe + zc * sd_fe)
    qp = float(stats.chi2.sf(q, k - 1))
    i2 = float(min(max(i2_raw, 0.0), 1.0)) if np.isfinite(i2_raw) else 0.0
    members = [
        {"name": n, "estimate": float(a), "se": float(b), "weight": float(c)}
        for n, a, b, c in zip(names, y, s, w)
    ]
    if prediction is None:
        verdict = "no prediction given"
    else:
        inside = ci[0] <= prediction <= ci[1]
        verdict = (
            f"consistent with {prediction:g} at {100 * (1 - alpha):.0f}%"
            if inside
            else f"differs from {prediction:g} at {100 * (1 - alpha):.0f}% "
            f"(CI [{ci[0]:.4g}, {ci[1]:.4g}])"
        )
    method = f"random effects ({'Paule-Mandel' if method_re == 'iterated' else 'DerSimonian-Laird'}"
    method += {
        "hksj": " tau^2), HKSJ t CI",
        "modified-hksj": " tau^2), modified HKSJ t CI",
        "normal": " tau^2), normal CI",
    }[ci_kind]
    return PooledResult(
        name=name,
        estimate=est,
        ci=ci,
        se=se,
        fixed_estimate=fe,
        fixed_ci=fci,
        tau2=tau2,
        i2=i2,
        q=q,
        q_pvalue=qp,
        k=k,
        members=members,
        method=method,
        alpha=alpha,
        prediction=None if prediction is None else float(prediction),
        verdict=verdict,
    )


def mean_interval(values, *, alpha: float = 0.05, fraction: bool = False) -> tuple:
    """The mean over members and its t interval (k - 1 dof), for values without their own CI.

    Parameters
    ----------
    values : (k,) array_like
        One value per member (k >= 2), e.g. a share of contacts per seed.
    alpha : float
        1 - confidence level.
    fraction : bool
        The values are fractions in [0, 1]: the interval is formed on the logit scale and
        transformed back, so that it stays inside (0, 1) and is asymmetric near 0 or 1;
        if a member is exactly 0 or 1 (the logit undefined), the plain interval clipped
        to [0, 1].

    Returns
    -------
    tuple
        ``(mean, (lo, hi), method)``, ``method`` saying which interval it is.

    Raises
    ------
    DegenerateDataError
        Fewer than 2 values.

    Examples
    --------
    >>> m, (lo, hi), how = mean_interval([0.97, 0.99, 0.98, 0.96], fraction=True)
    >>> round(m, 3), 0 < lo < m < hi < 1, how.startswith("t interval of the mean logit")
    (0.975, True, True)
    """
    y = np.asarray(values, dtype=np.float64).ravel()
    k = y.size
    if k < 2:
        raise DegenerateDataError(f"an interval over members needs at least 2, got {k}")
    t = float(stats.t.ppf(1 - alpha / 2, k - 1))
    mean = float(np.mean(y))
    if fraction and np.all((y > 0) & (y < 1)):
        z = np.log(y / (1 - y))
        half = t * float(np.std(z, ddof=1)) / math.sqrt(k)
        zm = float(np.mean(z))
        lo, hi = (1.0 / (1.0 + math.exp(-(zm + s * half))) for s in (-1.0, 1.0))
        return mean, (lo, hi), "t interval of the mean logit over members, back-transformed"
    half = t * float(np.std(y, ddof=1)) / math.sqrt(k)
    lo, hi = mean - half, mean + half
    if fraction:
        return (
            mean,
            (max(lo, 0.0), min(hi, 1.0)),
            "t interval of the mean over members, clipped to [0, 1] (a member at 0 or 1)",
        )
    return mean, (lo, hi), "t interval of the mean over members"


def paired_equivalence(a, b, *, margin: float, alpha: float = 0.05) -> dict:
    """Is ``b`` equivalent to ``a`` within ``margin``? Paired by member (TOST).

    Two one-sided t tests (Schuirmann) on the per-member differences ``d = b - a``
    (members paired, e.g. two levels of a loading factor run on the same seed's
    preparation, which pairing uses rather than ignores): equivalence is shown at level
    ``alpha`` when the ``1 - 2 alpha`` t interval of the mean difference lies inside
    ``(-margin, margin)``. Overlapping confidence intervals are not evidence that
    nothing changes; this is.

    Parameters
    ----------
    a, b : (k,) array_like
        The same quantity at the reference and the compared condition, member by member
        (k >= 2).
    margin : float
        The largest difference that counts as no difference (> 0), in the units of the
        quantity; state why it is the practical one.
    alpha : float
        Level of each one-sided test.

    Returns
    -------
    dict
        ``k``, ``difference`` (mean of ``b - a``), ``ci`` (its ``1 - 2 alpha`` t
        interval), ``p`` (TOST p-value: the larger one-sided p), ``margin``,
        ``equivalent`` (bool), ``verdict``.

    Raises
    ------
    InputError
        Unequal lengths, ``margin <= 0`` or ``alpha`` outside (0, 0.5).
    DegenerateDataError
        Fewer than 2 pairs.

    Examples
    --------
    >>> r = paired_equivalence([0.72, 0.74, 0.70, 0.73], [0.721, 0.742, 0.699, 0.733],
    ...                        margin=0.02)
    >>> r["equivalent"], round(r["difference"], 4)
    (True, 0.0013)
    """
    x = np.asarray(a, dtype=np.float64).ravel()
    y = np.asarray(b, dtype=np.float64).ravel()
    if x.size != y.size:
        raise InputError(f"paired_equivalence needs pairs: got {x.size} and {y.size} values")
    if not margin > 0:
        raise InputError(f"margin must be > 0, got {margin!r}")
    if not 0 < alpha < 0.5:
        raise InputError(f"alpha must lie in (0, 0.5), got {alpha!r}")
    d = y - x
    k = d.size
    if k < 2:
        raise DegenerateDataError(f"an equivalence test needs at least 2 pairs, got {k}")
    m = float(d.mean())
    se = float(d.std(ddof=1) / math.sqrt(k))
    t = float(stats.t.ppf(1 - alpha, k - 1))
    ci = (m - t * se, m + t * se)
    if se == 0.0:
        p = 0.0 if abs(m) < margin else 1.0
    else:
        p_lo = float(stats.t.sf((m + margin) / se, k - 1))  # H0: d <= -margin
        p_hi = float(stats.t.cdf((m - margin) / se, k - 1))  # H0: d >= +margin
        p = max(p_lo, p_hi)
    eq = p < alpha
    verdict = (
        f"equivalent within +/- {margin:g} (TOST p = {p:.3g}; {100 * (1 - 2 * alpha):.0f}% "
        f"CI of the paired difference [{ci[0]:.4g}, {ci[1]:.4g}])"
        if eq
        else f"equivalence within +/- {margin:g} not shown (TOST p = {p:.3g}; "
        f"{100 * (1 - 2 * alpha):.0f}% CI [{ci[0]:.4g}, {ci[1]:.4g}])"
    )
    return {
        "k": k,
        "difference": m,
        "ci": ci,
        "p": p,
        "margin": float(margin),
        "equivalent": bool(eq),
        "verdict": verdict,
    }


def _member_numbers(t) -> dict:
    """Name, run, status, prediction and the unrounded estimate, ci, se of one test.

    ``t`` is a :class:`~forcenet.report.HypothesisTest` (its attributes are read, not
    the rounded :meth:`~forcenet.report.HypothesisTest.to_dict`) or a ``report.json``
    test dict; the full-precision ``exact`` entry is used where present, else (older
    reports) the rounded ``estimate`` and ``ci``.
    """
    if not isinstance(t, Mapping) and not hasattr(t, "estimate"):
        t = t.to_dict() if hasattr(t, "to_dict") else dict(t)
    if isinstance(t, Mapping):
        get = t.get
    else:

        def get(key, default=None):
            return getattr(t, key, default)

    exact = get("exact")
    src = exact if isinstance(exact, Mapping) and exact.get("estimate") is not None else None
    return {
        "name": get("name"),
        "run": get("run"),
        "status": get("status", "ok"),
        "prediction": get("prediction"),
        "estimate": src["estimate"] if src else get("estimate"),
        "ci": src.get("ci") if src else get("ci"),
        "se": src.get("se") if src else None,
    }


def _finite(v) -> bool:
    return isinstance(v, numbers.Real) and not isinstance(v, bool) and math.isfinite(v)


def pool_tests(tests, *, alpha: float = 0.05, min_members: int = 2) -> list[PooledResult]:
    """Pool every test that several ensemble members share.

    Parameters
    ----------
    tests : iterable of mapping or HypothesisTest
        Per-member test results: :class:`~forcenet.report.HypothesisTest` objects
        (e.g. the ``tests`` of a :func:`forcenet.report.build_report` over an ensemble
        directory) or their ``report.json`` dicts (keys ``name``, ``run``, ``status``,
        ``estimate``, ``ci``, ``prediction``, ``exact``). The unrounded numbers of
        ``exact`` are pooled (the member's own standard error ``se`` where it gives
        one, else the one implied by its ``ci`` as a normal interval); a dict without
        ``exact`` (older reports) pools its rounded ``estimate`` and ``ci``.
    alpha : float
        1 - confidence level of the members' intervals and of the pooled one.
    min_members : int
        Tests present (status ``ok``, finite CI) in fewer members are left out.

    Returns
    -------
    list of PooledResult
        One per test name, in the order the names first appear.
    """
    groups: dict[str, list[dict]] = {}
    for t in tests:
        d = _member_numbers(t)
        ci, est = d["ci"], d["estimate"]
        if d["status"] != "ok" or ci is None or est is None:
            continue
        if not all(_finite(v) for v in (*ci, est)):
            continue
        if not ci[1] > ci[0]:
            continue
        se = d["se"]
        d["se"] = float(se) if _finite(se) and se > 0 else se_from_ci(ci, alpha)
        groups.setdefault(d["name"], []).append(d)
    out = []
    for name, rows in groups.items():
        if len(rows) < min_members:
            continue
        out.append(
            pool(
                [float(r["estimate"]) for r in rows],
                [r["se"] for r in rows],
                names=[r["run"] or f"member {m}" for m, r in enumerate(rows)],
                name=name,
                prediction=rows[0]["prediction"],
                alpha=alpha,
            )
        )
    return out
