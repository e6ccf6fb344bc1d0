"""Goodness of fit of discrete model samples to their scipy reference distribution."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import stats

from forcenet._deprecate import significance_to_alpha
from forcenet._results import Result
from forcenet.errors import DegenerateDataError

__all__ = ["ChiSquareGoodnessOfFit", "chisquare_discrete"]


@dataclass(frozen=True, eq=False)
class ChiSquareGoodnessOfFit(Result):
    """Pearson chi-square goodness-of-fit test of counts against a distribution.

    Attributes
    ----------
    statistic : float
    dof : int
    p_value : float
    n : int
        Sample size.
    bins : list of str
        Bin labels (the last one pools the tail).
    observed, expected : (B,) ndarray of float64
    distribution : str
    """

    statistic: float
    dof: int
    p_value: float
    n: int
    bins: list
    observed: np.ndarray
    expected: np.ndarray
    distribution: str

    @significance_to_alpha
    def rejected(self, alpha: float = 0.01) -> bool:
        """Whether the fit is rejected at significance ``alpha``.

        Parameters
        ----------
        alpha : float, optional
            Significance level; default 0.01.

        Returns
        -------
        bool
            ``p_value < alpha``.
        """
        return self.p_value < alpha

    def summary(self) -> str:
        """A short text summary (the numbers, the interval, the verdict).

        Returns
        -------
        str
            Human-readable text, one line or a few.
        """
        return (
            f"chi-square GoF vs {self.distribution}: X2 = {self.statistic:.4g}, "
            f"dof = {self.dof}, p = {self.p_value:.3g}, n = {self.n}, "
            f"{len(self.bins)} bins"
        )

    def to_dict(self) -> dict:
        """The result as a JSON-ready dict (nested results as dicts, arrays as lists).

        Returns
        -------
        dict
            Plain Python types only, as written to JSON files.
        """
        return {
            "statistic": self.statistic,
            "dof": self.dof,
            "p_value": self.p_value,
            "n": self.n,
            "bins": list(self.bins),
            "observed": self.observed.tolist(),
            "expected": self.expected.tolist(),
            "distribution": self.distribution,
        }


def chisquare_discrete(
    sample,
    dist,
    *,
    support_min: int = 0,
    min_expected: float = 5.0,
    n_params: int = 0,
    name: str = "",
) -> ChiSquareGoodnessOfFit:
    """Chi-square test of an integer sample against a frozen scipy discrete distribution.

    Bins are the integers from ``support_min`` up; bins are merged from the tail (and
    the head) until every expected count is at least ``min_expected``, the last bin
    holding the whole upper tail.

    Parameters
    ----------
    sample : (n,) array_like of int
        The observed integers (cast to int64).
    dist : frozen scipy.stats discrete distribution
        Provides ``pmf`` and ``sf``.
    support_min : int, optional
        Smallest value of the support; default 0.
    min_expected : float, optional
        Smallest expected count of a bin after merging; default 5.
    n_params : int, optional
        Parameters estimated from the sample, subtracted from the degrees of freedom.
    name : str, optional
        Name of the distribution, stored in the result.

    Returns
    -------
    ChiSquareGoodnessOfFit
        Statistic, degrees of freedom ``bins - 1 - n_params``, p-value and the bins.

    Raises
    ------
    DegenerateDataError
        If the sample has fewer than 10 values, or fewer than ``2 + n_params`` bins
        remain after merging.
    """
    x = np.asarray(sample).astype(np.int64).ravel()
    n = x.size
    if n < 10:
        raise DegenerateDataError(f"a chi-square test needs at least 10 values, got {n}")
    kmax = int(x.max())
    ks = np.arange(support_min, kmax + 1)
    p = dist.pmf(ks)
    p[-1] = dist.sf(kmax - 1)
    counts = np.bincount(x - support_min, minlength=ks.size).astype(float)[: ks.size]
    # greedy grouping from the head: a group closes once its expected count reaches
    # min_expected; the open remainder (holding the whole upper tail) joins the last
    obs, exp, labels = [], [], []
    acc_o = acc_e = 0.0
    start = 0
    for idx in range(ks.size):
        acc_o += counts[idx]
        acc_e += n * p[idx]
        if acc_e >= min_expected and idx < ks.size - 1:
            obs.append(acc_o)
            exp.append(acc_e)
            labels.append(str(ks[start]) if start == idx else f"{ks[start]}-{ks[idx]}")
            acc_o = acc_e = 0.0
            start = idx + 1
    if acc_e >= min_expected or not exp:
        obs.append(acc_o)
        exp.append(acc_e)
        labels.append(f">={ks[start]}")
    else:
        obs[-1] += acc_o
        exp[-1] += acc_e
        first = labels[-1].split("-")[0].lstrip(">=")
        labels[-1] = f">={first}"
    obs, exp = np.array(obs), np.array(exp)
    dof = exp.size - 1 - int(n_params)
    if dof < 1:
        raise DegenerateDataError(
            "too few bins with enough expected counts for a chi-square test; use a larger sample"
        )
    stat = float(np.sum((obs - exp) ** 2 / exp))
    return ChiSquareGoodnessOfFit(
        statistic=stat,
        dof=int(dof),
        p_value=float(stats.chi2.sf(stat, dof)),
        n=int(n),
        bins=labels,
        observed=obs,
        expected=exp,
        distribution=name or dist.dist.name,
    )
