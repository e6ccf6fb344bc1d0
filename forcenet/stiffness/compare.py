"""Comparison of a simulated (DEM) increment with the linear prediction."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from forcenet._results import Result
from forcenet.core.matching import match_contacts
from forcenet.core.snapshot import Snapshot
from forcenet.errors import DegenerateDataError, InputError
from forcenet.stiffness.response import IncrementalResponse, incremental_response


# ---------------------------------------------------------------------------------
# comparison with a simulated increment
# ---------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class IncrementComparison(Result):
    """Simulated (DEM) versus predicted (linear) force increments of one step.

    Over the persisting contacts between load-bearing discs: the simulated increment
    ``df_sim`` regressed on the predicted one ``df_pred``, and a decomposition of the
    paper's Fig. 2 scatter (the deviation of ``df`` from ``f dp/p``, Eq. 4) into its
    elastic part (what the linear response predicts) and the rest (rearrangements:
    sliding, contact changes, non-linearity, dynamic noise).

    Attributes
    ----------
    which : str
        ``"total"`` (``|f|``), ``"normal"`` (``fn``), ``"x"`` or ``"y"`` (principal components).
    n : int
        Persisting load-bearing contacts compared.
    n_elastic : int
        Of those, contacts that neither slide nor sit at the Coulomb limit.
    slope, slope_ci : float, (float, float)
        Through-origin slope of df_sim on df_pred with its 95% CI (1 = agreement).
    slope_with_intercept, intercept : float, float (N)
    r2 : float
        Squared correlation of df_sim and df_pred.
    rel_error_max, rel_error_rms : float
        ``max |df_sim - df_pred| / max |df_sim|`` and the same with root mean squares,
        over the elastic (non-sliding) contacts.
    elastic_share : float
        ``1 - sum (d_sim - d_pred)^2 / sum d_sim^2`` with ``d = df - f dp/p``: share of
        the Fig. 2 scatter that the elastic response explains (can be < 0 when the
        prediction is worse than Eq. 4 itself).
    rearrangement_share : float
        ``1 - elastic_share``.
    scatter_sim, scatter_pred, scatter_residual : float, N
        Root mean squares of ``d_sim``, ``d_pred`` and ``df_sim - df_pred``.
    p, dp : float, N/m
        Reference pressure and measured increment.
    dsigma : (2, 2) ndarray of float64, N/m
        Measured stress increment ``later.stress - ref.stress``.
    rate : float, dimensionless
        The preferential-growth rate of the reference line ``df = rate * f``: ``dp/p``
        (Eq. 4) or ``d sigma_i / sigma_i`` (Eq. 6).
    n_lost, n_new : int
        Contact changes between the two states (not in the regression).
    response : IncrementalResponse
    f, df_sim, df_pred : (n,) ndarray of float64, N
    elastic : (n,) ndarray of bool
    """

    which: str
    n: int
    n_elastic: int
    slope: float
    slope_ci: tuple
    slope_with_intercept: float
    intercept: float
    r2: float
    rel_error_max: float
    rel_error_rms: float
    elastic_share: float
    rearrangement_share: float
    scatter_sim: float
    scatter_pred: float
    scatter_residual: float
    p: float
    dp: float
    rate: float
    dsigma: np.ndarray
    n_lost: int
    n_new: int
    response: IncrementalResponse = field(repr=False)
    f: np.ndarray = field(repr=False)
    df_sim: np.ndarray = field(repr=False)
    df_pred: np.ndarray = field(repr=False)
    elastic: np.ndarray = field(repr=False)

    def summary(self) -> str:
        """A short text summary (the numbers, the interval, the verdict).

        Returns
        -------
        str
            Human-readable text, one line or a few.
        """
        lo, hi = self.slope_ci
        return (
            f"DEM vs linear response ({self.which} force), {self.n} persisting contacts "
            f"({self.n_elastic} elastic, {self.n_lost} lost, {self.n_new} new), "
            f"p = {self.p:.6g} N/m, dp = {self.dp:.4g} N/m:\n"
            f"  df_sim = {self.slope:.4f} [{lo:.4f}, {hi:.4f}] x df_pred (through origin), "
            f"R^2 = {self.r2:.4f}; with intercept slope {self.slope_with_intercept:.4f}, "
            f"intercept {self.intercept:.3g} N\n"
            f"  elastic contacts: max rel. error {self.rel_error_max:.2e}, rms rel. error "
            f"{self.rel_error_rms:.2e}\n"
            f"  Fig. 2 scatter about df = f dp/p: rms {self.scatter_sim:.3g} N; linear "
            f"response alone {self.scatter_pred:.3g} N; unexplained {self.scatter_residual:.3g}"
            f" N -> elastic share {100 * self.elastic_share:.1f}%, rearrangement "
            f"{100 * self.rearrangement_share:.1f}%"
        )

    def to_dict(self) -> dict:
        """The result as a JSON-ready dict (nested results as dicts, arrays as lists).

        Returns
        -------
        dict
            Plain Python types only, as written to JSON files.
        """
        return {
            "which": self.which,
            "n": self.n,
            "n_elastic": self.n_elastic,
            "slope": self.slope,
            "slope_ci": list(self.slope_ci),
            "slope_with_intercept": self.slope_with_intercept,
            "intercept": self.intercept,
            "r2": self.r2,
            "rel_error_max": self.rel_error_max,
            "rel_error_rms": self.rel_error_rms,
            "elastic_share": self.elastic_share,
            "rearrangement_share": self.rearrangement_share,
            "scatter_sim": self.scatter_sim,
            "scatter_pred": self.scatter_pred,
            "scatter_residual": self.scatter_residual,
            "p": self.p,
            "dp": self.dp,
            "rate": self.rate,
            "dsigma": [[float(x) for x in row] for row in self.dsigma],
            "n_lost": self.n_lost,
            "n_new": self.n_new,
            "response": self.response.to_dict(),
        }


def _checked_response(ref, dsv, response, kwargs) -> IncrementalResponse:
    """The linear prediction for ``ref``: computed here, or the given one checked."""
    if response is None:
        return incremental_response(ref, dsv, **kwargs)
    if response.reference is not ref and not (
        response.reference.step == ref.step
        and response.reference.n_particles == ref.n_particles
        and np.array_equal(response.reference.positions, ref.positions)
        and len(response.reference.contacts) == len(ref.contacts)
    ):
        raise InputError("response was computed for another reference snapshot")
    return response


def _persisting_load_bearing(ref, later, response):
    """Matched contacts between load-bearing discs ``(ir, il)`` and the match."""
    m = match_contacts(ref, later)
    ir, il = m.ref_index, m.cur_index
    cr = ref.contacts
    keep = ~(response.rattler[cr.i[ir]] | response.rattler[cr.j[ir]]) & (cr.fn[ir] > 0)
    ir, il = ir[keep], il[keep]
    if ir.size < 3:
        raise DegenerateDataError(
            f"only {ir.size} persisting load-bearing contacts; need >= 3 to compare"
        )
    return ir, il, m


def _force_increments(which, ref, later, ir, il, response):
    """Force measure ``f0``, its simulated and predicted increments, and the axis ``e``.

    ``e`` is the principal stress direction of ``which`` = "x" or "y" (else None).
    """
    cr, cl = ref.contacts, later.contacts
    e = None
    if which == "total":
        f0 = np.hypot(cr.fn[ir], cr.ft[ir])
        df_sim = np.hypot(cl.fn[il], cl.ft[il]) - f0
        # |f| of the predicted force minus |f| of the reference (exact for weak contacts,
        # where the first-order dmagnitude is not).
        df_pred = np.hypot(cr.fn[ir] + response.dfn[ir], cr.ft[ir] + response.dft[ir]) - f0
    elif which == "normal":
        f0 = cr.fn[ir]
        df_sim = cl.fn[il] - f0
        df_pred = response.dfn[ir]
    else:
        # Eq. 6: |f . e_i| along the principal direction of the reference stress closest
        # to the x (or y) axis.
        w, vec = np.linalg.eigh(0.5 * (ref.stress + ref.stress.T))
        k = int(np.argmax(np.abs(vec[0 if which == "x" else 1])))
        e = vec[:, k]
        fr = cr.forces()[ir]
        f0 = np.abs(fr @ e)
        df_sim = np.abs(cl.forces()[il] @ e) - f0
        df_pred = np.abs((fr + response.df[ir]) @ e) - f0
    return f0, df_sim, df_pred, e


def _elastic_contacts(ref, later, ir, il, response):
    """Compared contacts that neither slide nor sit at the Coulomb limit, in any state."""
    cr, cl = ref.contacts, later.contacts
    at_limit = np.asarray(cr.sliding, bool) | (
        np.abs(cr.ft) >= response.law.mu * cr.fn * (1 - 1e-6)
    )
    return ~(response.sliding[ir] | at_limit[ir] | np.asarray(cl.sliding, bool)[il])


def _slope_fit(df_pred, df_sim):
    """Through-origin slope with its 95% CI, slope and intercept of the free fit, and r."""
    n = df_pred.size
    sxx = float(df_pred @ df_pred)
    if sxx == 0:
        raise DegenerateDataError("the predicted increments are all zero (dsigma = 0?)")
    slope = float(df_pred @ df_sim / sxx)
    res = df_sim - slope * df_pred
    se = math.sqrt(float(res @ res) / max(n - 1, 1) / sxx)
    from scipy import stats

    tq = float(stats.t.ppf(0.975, max(n - 1, 1)))
    A = np.stack([df_pred, np.ones(n)], axis=1)
    (b1, b0), *_ = np.linalg.lstsq(A, df_sim, rcond=None)
    r = np.corrcoef(df_pred, df_sim)[0, 1] if np.std(df_sim) > 0 else 0.0
    return slope, (slope - tq * se, slope + tq * se), b1, b0, r


def _relative_errors(df_sim, df_pred, elastic):
    """Max and rms relative error of the prediction over the elastic contacts (or NaN)."""
    de = df_sim[elastic] - df_pred[elastic]
    if elastic.any() and np.any(df_sim[elastic] != 0):
        rel_max = float(np.max(np.abs(de)) / np.max(np.abs(df_sim[elastic])))
        rel_rms = float(np.linalg.norm(de) / np.linalg.norm(df_sim[elastic]))
    else:
        rel_max = rel_rms = float("nan")
    return rel_max, rel_rms


def _growth_rate(which, e, ds, ref, dp, p):
    """Rate of the preferential-growth reference line ``df = rate * f``."""
    if which in ("x", "y"):
        # Eq. 6 of the paper: df_i/f_i = dsigma_i/sigma_i (the Fig. 4 scatter).
        return float(e @ ds @ e) / float(e @ ref.stress @ e)
    # Eq. 4 of the paper: df/f = dp/p; d = deviation from it (the Fig. 2 scatter).
    return dp / p


def _scatter_decomposition(f0, rate, df_sim, df_pred):
    """Elastic share and rms scatters (sim, pred, residual) about ``df = rate * f``."""
    n = f0.size
    x = f0 * rate
    d_sim, d_pred = df_sim - x, df_pred - x
    ss = float(d_sim @ d_sim)
    share = 1.0 - float((d_sim - d_pred) @ (d_sim - d_pred)) / ss if ss > 0 else float("nan")
    return (
        share,
        math.sqrt(ss / n),
        math.sqrt(float(d_pred @ d_pred) / n),
        math.sqrt(float((df_sim - df_pred) @ (df_sim - df_pred)) / n),
    )


def compare_with_increment(
    ref: Snapshot,
    later: Snapshot,
    *,
    which: str = "total",
    response: IncrementalResponse | None = None,
    **kwargs,
) -> IncrementComparison:
    """Compare a simulated increment ``ref -> later`` with the linear prediction.

    The stress increment is the measured one, ``later.stress - ref.stress``
    (xx, yy and xy all stress-controlled). Contacts are matched with
    :func:`forcenet.core.matching.match_contacts`.

    Parameters
    ----------
    ref, later : Snapshot
        Two equilibrium states of one packing.
    which : {"total", "normal", "x", "y"}
        Force measure: ``|f|``, ``fn``, or the component ``|f . e|`` along the principal
        stress direction nearest to x or y (then the reference line is Eq. 6,
        ``df_i = f_i d sigma_i / sigma_i``, instead of Eq. 4).
    response : IncrementalResponse, optional
        A precomputed prediction for ``ref``; default computed here with ``kwargs``
        (passed to :func:`incremental_response`).
    **kwargs
        Keyword arguments of :func:`incremental_response` (law, geometric, ...), used
        only when ``response`` is None.

    Returns
    -------
    IncrementComparison

    Raises
    ------
    InputError
        ``which`` is not one of the four names, or ``response`` was computed for
        another reference snapshot.
    DegenerateDataError
        Fewer than 3 persisting load-bearing contacts, or every predicted increment
        is zero.
    """
    if which not in ("total", "normal", "x", "y"):
        raise InputError(f"which must be 'total', 'normal', 'x' or 'y', got {which!r}")
    ds = np.asarray(later.stress, float) - np.asarray(ref.stress, float)
    dsv = (ds[0, 0], ds[1, 1], 0.5 * (ds[0, 1] + ds[1, 0]))
    response = _checked_response(ref, dsv, response, kwargs)
    ir, il, m = _persisting_load_bearing(ref, later, response)
    f0, df_sim, df_pred, e = _force_increments(which, ref, later, ir, il, response)
    elastic = _elastic_contacts(ref, later, ir, il, response)
    n = ir.size
    slope, slope_ci, b1, b0, r = _slope_fit(df_pred, df_sim)
    rel_max, rel_rms = _relative_errors(df_sim, df_pred, elastic)
    p, dp = ref.pressure, later.pressure - ref.pressure
    rate = _growth_rate(which, e, ds, ref, dp, p)
    share, scatter_sim, scatter_pred, scatter_residual = _scatter_decomposition(
        f0, rate, df_sim, df_pred
    )
    return IncrementComparison(
        which=which,
        n=int(n),
        n_elastic=int(elastic.sum()),
        slope=slope,
        slope_ci=slope_ci,
        slope_with_intercept=float(b1),
        intercept=float(b0),
        r2=float(r * r),
        rel_error_max=rel_max,
        rel_error_rms=rel_rms,
        elastic_share=share,
        rearrangement_share=1.0 - share,
        scatter_sim=scatter_sim,
        scatter_pred=scatter_pred,
        scatter_residual=scatter_residual,
        p=float(p),
        rate=float(rate),
        dp=float(dp),
        dsigma=ds,
        n_lost=int(m.lost.size),
        n_new=int(m.new.size),
        response=response,
        f=f0,
        df_sim=df_sim,
        df_pred=df_pred,
        elastic=elastic,
    )
