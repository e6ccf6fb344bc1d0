"""Frozen result objects of :mod:`forcenet.tails`: fits, the xmin scan, likelihood
ratios, goodness of fit, the weak-force exponent and the whole analysis."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from forcenet._deprecate import check_alpha, significance_to_alpha
from forcenet._results import Result
from forcenet.errors import InputError
from forcenet.tails._families import _FAM


def _f(v):
    v = float(v)
    return v if math.isfinite(v) else (None if math.isnan(v) else ("inf" if v > 0 else "-inf"))


@dataclass(frozen=True)
class TailFit(Result):
    """Maximum-likelihood fit of one family to the data above ``xmin``.

    Attributes
    ----------
    family : str
    params : mapping str -> float
        Fitted parameters, in the units of the data (``lam`` in 1/[x], ``mu``,
        ``sigma``, ``scale`` in [x]; lognormal ``mu``, ``sigma`` of ``log x``).
    ci : mapping str -> (float, float)
        ``level`` confidence interval of each parameter.
    ci_method : str
    level : float
    xmin : float, same unit as the data
    n_tail : int
    loglik : float
        Log-likelihood of the tail data (density in 1/[x]).
    ks : float
        Kolmogorov-Smirnov distance between the tail data and the fit.
    """

    family: str
    params: Mapping[str, float]
    ci: Mapping[str, tuple[float, float]]
    ci_method: str
    level: float
    xmin: float
    n_tail: int
    loglik: float
    ks: float

    @property
    def _values(self) -> tuple[float, ...]:
        return tuple(self.params[k] for k in _FAM[self.family].params)

    def logpdf(self, x) -> np.ndarray:
        """Log density (1/[x]) of the fit at ``x >= xmin``.

        Parameters
        ----------
        x : float or array_like of float, unit of the data
            Points at or above ``xmin`` (the density is normalised on
            ``[xmin, inf)``).

        Returns
        -------
        ndarray of float64, same shape as ``x``
            ``log p(x)``, p in 1/[x].
        """
        return np.asarray(_FAM[self.family].logpdf(np.asarray(x, float), self._values, self.xmin))

    def pdf(self, x) -> np.ndarray:
        """Density (1/[x]) of the fit, normalised on ``[xmin, inf)``.

        Parameters
        ----------
        x : float or array_like of float, unit of the data
            Points at or above ``xmin``.

        Returns
        -------
        ndarray of float64, same shape as ``x``
            ``p(x) = exp(logpdf(x))``, 1/[x].
        """
        return np.exp(self.logpdf(x))

    def sf(self, x) -> np.ndarray:
        """Survival function ``P(X > x | X >= xmin)``.

        Parameters
        ----------
        x : float or array_like of float, unit of the data
            Points at or above ``xmin``.

        Returns
        -------
        ndarray of float64, same shape as ``x``
            Probabilities in [0, 1] (dimensionless).
        """
        return np.exp(_FAM[self.family].logsf(np.asarray(x, float), self._values, self.xmin))

    def summary(self) -> str:
        """A short text summary (the numbers, the interval, the verdict).

        Returns
        -------
        str
            Human-readable text, one line or a few.
        """
        ps = ", ".join(
            f"{k} = {v:.5g} [{self.ci[k][0]:.4g}, {self.ci[k][1]:.4g}]"
            for k, v in self.params.items()
        )
        return (
            f"{self.family:<22s} {ps}; logL = {self.loglik:.2f}, KS D = {self.ks:.4f} "
            f"(n_tail = {self.n_tail}, xmin = {self.xmin:.4g}, {int(self.level * 100)}% "
            f"CI: {self.ci_method})"
        )

    def to_dict(self) -> dict[str, Any]:
        """The result as a JSON-ready dict (nested results as dicts, arrays as lists).

        Returns
        -------
        dict
            Plain Python types only, as written to JSON files.
        """
        return {
            "family": self.family,
            "params": {k: _f(v) for k, v in self.params.items()},
            "ci": {k: [_f(a), _f(b)] for k, (a, b) in self.ci.items()},
            "ci_method": self.ci_method,
            "level": _f(self.level),
            "xmin": self.xmin,
            "n_tail": self.n_tail,
            "loglik": self.loglik,
            "ks": self.ks,
        }


@dataclass(frozen=True)
class XminScan(Result):
    """Result of the minimum-KS threshold scan.

    Attributes
    ----------
    xmin : float, unit of the data
    ks : float
        KS distance of the scan family at ``xmin`` (the minimum over candidates).
    family : str
        Family whose closed-form MLE is fitted at every candidate.
    n_tail : int
    n_candidates : int
        Distinct data values tried as xmin.
    n_exact : int
        Candidates whose KS distance had to be computed exactly (the rest were ruled
        out by a lower bound).
    param : float
        Scan-family parameter at ``xmin`` (alpha or lam).
    """

    xmin: float
    ks: float
    family: str
    n_tail: int
    n_candidates: int
    n_exact: int
    param: float

    def summary(self) -> str:
        """A short text summary (the numbers, the interval, the verdict).

        Returns
        -------
        str
            Human-readable text, one line or a few.
        """
        return (
            f"xmin = {self.xmin:.5g} by minimum KS distance of the {self.family} fit "
            f"(D = {self.ks:.4f}, n_tail = {self.n_tail}, {self.n_candidates} candidates, "
            f"{self.n_exact} evaluated exactly)"
        )

    def to_dict(self) -> dict[str, Any]:
        """The result as a JSON-ready dict (nested results as dicts, arrays as lists).

        Returns
        -------
        dict
            Plain Python types only, as written to JSON files.
        """
        return dict(self.__dict__)


@dataclass(frozen=True)
class LikelihoodRatio(Result):
    """Likelihood-ratio comparison of two fits on the same tail data.

    Attributes
    ----------
    first, second : str
        Families compared; ``R > 0`` favours ``first``.
    R : float
        Log-likelihood ratio ``sum(log p1 - log p2)``.
    statistic : float
        Vuong's normalised ``R / (sqrt(n) s)`` (non-nested) or Wilks' ``2 |R|``
        (nested, oriented larger minus smaller model).
    p : float
        Non-nested: two-sided ``2 Phi(-|z|)``, small p means the sign of R is
        significant. Nested: p of the smaller model against the larger one:
        chi2(1) for interior nesting; on the boundary a parametric-bootstrap p-value
        under the fitted smaller model (``n_sim`` replicates; chi2(1) when
        ``n_sim == 0``, i.e. without a bootstrap or far in its tail; 1 when the
        larger fit gains nothing).
    method : str
        ``"vuong"``, ``"wilks"`` or ``"wilks-boundary"``.
    nested : str or None
        Name of the smaller (nested) family, or None.
    n : int
    n_sim : int
        Bootstrap replicates behind a boundary p-value (0: asymptotic).
    """

    first: str
    second: str
    R: float
    statistic: float
    p: float
    method: str
    nested: str | None
    n: int
    n_sim: int = 0

    @significance_to_alpha
    def preferred(self, alpha: float = 0.05) -> str | None:
        """Family favoured at significance ``alpha``, or None if undecided.

        Nested: the larger family if the smaller one is rejected, else the smaller
        (parsimony). Non-nested: the family with higher likelihood if p < alpha.

        Parameters
        ----------
        alpha : float
            Significance level, in (0, 1); ``p < alpha`` decides.

        Returns
        -------
        str or None
            The favoured family name; None only for a non-nested pair with
            ``p >= alpha`` (a nested pair always names one family).
        """
        if self.nested is not None:
            larger = self.second if self.nested == self.first else self.first
            return larger if self.p < alpha else self.nested
        if self.p < alpha:
            return self.first if self.R > 0 else self.second
        return None

    def summary(self) -> str:
        """A short text summary (the numbers, the interval, the verdict).

        Returns
        -------
        str
            Human-readable text, one line or a few.
        """
        stat = "z" if self.method == "vuong" else "2 dlogL"
        pref = self.preferred()
        return (
            f"{self.first} vs {self.second}: R = {self.R:+.3f}, {stat} = "
            f"{self.statistic:.3f}, p = {self.p:.3g} ({self.method}) -> "
            f"{pref if pref else 'undecided'}"
        )

    def to_dict(self) -> dict[str, Any]:
        """The result as a JSON-ready dict (nested results as dicts, arrays as lists).

        Returns
        -------
        dict
            Plain Python types only, as written to JSON files.
        """
        d = dict(self.__dict__)
        d["preferred"] = self.preferred()
        return d


@dataclass(frozen=True)
class GoodnessOfFit(Result):
    """CSN semi-parametric bootstrap goodness-of-fit test.

    Attributes
    ----------
    family : str
    ks : float
        Observed KS distance.
    p : float
        Fraction of synthetic data sets whose KS distance is >= the observed one.
    n_boot : int
    xmin_scanned : bool
        Whether each synthetic set re-ran the xmin scan (CSN) or used a fixed xmin.
    seed_entropy : int or None
        Entropy of the generator used, for reproducibility.
    ks_boot : ndarray of float64
    """

    family: str
    ks: float
    p: float
    n_boot: int
    xmin_scanned: bool
    seed_entropy: int | None
    ks_boot: np.ndarray = field(repr=False)

    def summary(self) -> str:
        """A short text summary (the numbers, the interval, the verdict).

        Returns
        -------
        str
            Human-readable text, one line or a few.
        """
        how = "xmin re-scanned" if self.xmin_scanned else "xmin fixed"
        return (
            f"goodness of fit ({self.family}): KS D = {self.ks:.4f}, bootstrap p = "
            f"{self.p:.3f} ({self.n_boot} resamples, {how}); p < 0.1 rules the family out"
        )

    @property
    def p_value(self) -> float:
        """The bootstrap p-value (:attr:`p`), under the name every forcenet test uses."""
        return self.p

    def rejected(self, alpha: float = 0.1) -> bool:
        """Whether the family is ruled out at significance ``alpha``.

        Parameters
        ----------
        alpha : float, optional
            Significance level; default 0.1 (Clauset, Shalizi and Newman's convention).

        Returns
        -------
        bool
            ``p < alpha``.
        """
        return self.p < check_alpha(alpha)

    def to_dict(self) -> dict[str, Any]:
        """The result as a JSON-ready dict (nested results as dicts, arrays as lists).

        Returns
        -------
        dict
            Plain Python types only, as written to JSON files.
        """
        d = {k: v for k, v in self.__dict__.items() if k != "ks_boot"}
        d["ks_boot_quantiles"] = [_f(q) for q in np.quantile(self.ks_boot, [0.5, 0.9, 0.99])]
        return d


@dataclass(frozen=True)
class WeakForceExponent(Result):
    """Exponent ``theta`` of ``P(f) ~ f**theta`` for ``lower <= f < upper``.

    Attributes
    ----------
    theta : float
    ci : (float, float)
    level : float
    lower, upper : float
        Fitted range, unit of the data.
    n : int
        Points in the range.
    method : str
    """

    theta: float
    ci: tuple[float, float]
    level: float
    lower: float
    upper: float
    n: int
    method: str

    def summary(self) -> str:
        """A short text summary (the numbers, the interval, the verdict).

        Returns
        -------
        str
            Human-readable text, one line or a few.
        """
        return (
            f"weak forces: P(f) ~ f^theta with theta = {self.theta:.3f} "
            f"[{self.ci[0]:.3f}, {self.ci[1]:.3f}] ({int(self.level * 100)}% CI, "
            f"{self.method}) on [{self.lower:.3g}, {self.upper:.3g}), n = {self.n}"
        )

    def to_dict(self) -> dict[str, Any]:
        """The result as a JSON-ready dict (nested results as dicts, arrays as lists).

        Returns
        -------
        dict
            Plain Python types only, as written to JSON files.
        """
        d = dict(self.__dict__)
        d["ci"] = list(self.ci)
        return d


@dataclass(frozen=True)
class TailAnalysis(Result):
    """Every fit and comparison of one force sample.

    Attributes
    ----------
    data : (n,) ndarray of float64
        Sorted, possibly normalised, data (read-only copy).
    mean_force : float
        ``<f>`` of the raw data, N (or the unit of the input).
    normalised : bool
        Whether ``data`` is ``f/<f>`` (then xmin and the parameters are in units of
        ``<f>``).
    xmin : float
    scan : XminScan or None
    fits : mapping family -> TailFit
    comparisons : tuple of LikelihoodRatio
    gof : GoodnessOfFit or None
    weak : WeakForceExponent or None
    skipped : mapping family -> str
        Families left out and why (a Gaussian or lognormal fit that went to its
        exponential or power-law limit is represented by that nested family).
    """

    data: np.ndarray = field(repr=False)
    mean_force: float
    normalised: bool
    xmin: float
    scan: XminScan | None
    fits: Mapping[str, TailFit]
    comparisons: tuple[LikelihoodRatio, ...]
    gof: GoodnessOfFit | None
    weak: WeakForceExponent | None
    skipped: Mapping[str, str] = field(default_factory=dict)

    @property
    def n(self) -> int:
        """Number of data points (whole sample, not only the tail)."""
        return int(self.data.size)

    @property
    def n_tail(self) -> int:
        """Number of data points ``>= xmin``."""
        return int(np.count_nonzero(self.data >= self.xmin))

    def comparison(self, a: str, b: str) -> LikelihoodRatio:
        """The comparison of families ``a`` and ``b`` (oriented ``a`` vs ``b``).

        Parameters
        ----------
        a, b : str
            Family names, as keys of :attr:`fits`.

        Returns
        -------
        LikelihoodRatio
            The stored comparison if it was computed as ``(a, b)``; if it was
            computed as ``(b, a)``, a copy with ``first``/``second`` swapped and ``R``
            negated (the non-nested Vuong statistic negated too; the nested
            statistic and every p value unchanged).

        Raises
        ------
        InputError
            No comparison of ``a`` with ``b`` (in either order) is in
            :attr:`comparisons`.
        """
        for c in self.comparisons:
            if (c.first, c.second) == (a, b):
                return c
            if (c.first, c.second) == (b, a):
                return LikelihoodRatio(
                    a,
                    b,
                    -c.R,
                    c.statistic if c.nested else -c.statistic,
                    c.p,
                    c.method,
                    c.nested,
                    c.n,
                    c.n_sim,
                )
        raise InputError(f"no comparison of {a!r} with {b!r} in this analysis")

    @significance_to_alpha
    def best(self, alpha: float = 0.05) -> str:
        """The preferred family at significance ``alpha``.

        Among the families no other family beats significantly (non-nested pairs by
        Vuong's test; nested pairs by the nested test, which keeps the smaller family
        unless it is rejected), those with the fewest parameters, and of these the
        one with the highest log-likelihood. If every family is beaten (cyclic
        preferences), the highest log-likelihood overall.

        Parameters
        ----------
        alpha : float
            Significance level of the pairwise tests, in (0, 1).

        Returns
        -------
        str
            A key of :attr:`fits`.
        """
        names = list(self.fits)
        unbeaten = []
        for a in names:
            beaten = False
            for b in names:
                if a != b and self.comparison(a, b).preferred(alpha) == b:
                    beaten = True
            if not beaten:
                unbeaten.append(a)
        pool = unbeaten or names
        k = min(len(_FAM[a].params) for a in pool)
        pool_k = [a for a in pool if len(_FAM[a].params) == k] if unbeaten else pool
        return max(pool_k, key=lambda a: self.fits[a].loglik)

    def summary(self) -> str:
        """A short text summary (the numbers, the interval, the verdict).

        Returns
        -------
        str
            Human-readable text, one line or a few.
        """
        unit = "<f>" if self.normalised else "data units"
        lines = [
            f"Force-distribution tail: n = {self.n}, <f> = {self.mean_force:.5g}, "
            f"xmin = {self.xmin:.5g} ({unit}), n_tail = {self.n_tail}",
        ]
        if self.scan is not None:
            lines.append("  " + self.scan.summary())
        lines.append("fits:")
        lines += ["  " + f.summary() for f in self.fits.values()]
        lines.append("likelihood ratios (R > 0 favours the first):")
        lines += ["  " + c.summary() for c in self.comparisons]
        if self.gof is not None:
            lines.append(self.gof.summary())
        if self.weak is not None:
            lines.append(self.weak.summary())
        for k, why in self.skipped.items():
            lines.append(f"skipped {k}: {why}")
        lines.append(f"best family: {self.best()}")
        return "\n".join(lines)

    def to_dict(self) -> dict[str, Any]:
        """The result as a JSON-ready dict (nested results as dicts, arrays as lists).

        Returns
        -------
        dict
            Plain Python types only, as written to JSON files.
        """
        return {
            "n": self.n,
            "mean_force": self.mean_force,
            "normalised": self.normalised,
            "xmin": self.xmin,
            "n_tail": self.n_tail,
            "scan": None if self.scan is None else self.scan.to_dict(),
            "fits": {k: v.to_dict() for k, v in self.fits.items()},
            "comparisons": [c.to_dict() for c in self.comparisons],
            "gof": None if self.gof is None else self.gof.to_dict(),
            "weak": None if self.weak is None else self.weak.to_dict(),
            "skipped": dict(self.skipped),
            "best": self.best(),
        }
