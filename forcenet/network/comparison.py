"""The same statistics on a contact-network trajectory and on matched generative models.

:func:`compare` measures, for a trajectory and for models sized like it,

- the attachment-kernel exponent ``alpha`` of ``A(k) = k^alpha`` (maximum
  likelihood, :func:`forcenet.network.attachment.fit_kernel`) for degree and strength;
- the growth slope: the through-origin slope of ``df`` against ``f dp / p``
  (Eq. 4 of the paper predicts 1), with :func:`forcenet.growth.fit_proportional`;
- heterogeneity growth: Gini coefficient and coefficient of variation of the
  normalised values ``f / <f>`` at the first and last stage of the loading;
- the tail type of the final normalised values (exponential vs power law,
  Vuong's likelihood-ratio test above the median).

and returns a :class:`ComparisonTable` (rows of dicts, ``to_markdown()``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy import stats

from forcenet._deprecate import renamed_function, significance_to_alpha
from forcenet._results import Result
from forcenet.errors import DegenerateDataError, ForcenetError, InputError
from forcenet.network.models import ValueSeries

__all__ = [
    "gini",
    "coefficient_of_variation",
    "HeterogeneityCurve",
    "heterogeneity",
    "TailType",
    "tail_type",
    "growth_slope",
    "ComparisonTable",
    "compare_with_models",
    "MODELS",
]

MODELS = (
    "barabasi-albert",
    "nonlinear-pa",
    "weighted-growth",
    "yule",
    "polya",
    "force-urn",
    "force-urn-noisy",
)


def gini(x) -> float:
    """Gini coefficient of non-negative values (0: all equal; -> 1: one holds all).

    Parameters
    ----------
    x : (n,) array_like of float
        Non-negative values (any unit).

    Returns
    -------
    float
        The Gini coefficient, in [0, 1).

    Raises
    ------
    InputError
        If an argument has the wrong type or value (the message names it and what was
        expected).

    Examples
    --------
    >>> gini([1, 1, 1, 1]), gini([0, 0, 0, 4])
    (0.0, 0.75)
    """
    v = np.sort(np.asarray(x, dtype=np.float64).ravel())
    if v.size == 0 or np.any(v < 0) or not np.all(np.isfinite(v)):
        raise InputError("gini needs a non-empty array of finite values >= 0")
    tot = v.sum()
    if tot == 0:
        return 0.0
    n = v.size
    return float((2 * np.arange(1, n + 1) - n - 1) @ v / (n * tot))


def coefficient_of_variation(x) -> float:
    """Coefficient of variation ``std / mean`` (population std).

    Parameters
    ----------
    x : (n,) array_like of float
        Non-negative values (any unit).

    Returns
    -------
    float
        ``std / mean`` (dimensionless).

    Raises
    ------
    InputError
        If an argument has the wrong type or value (the message names it and what was
        expected).

    Examples
    --------
    >>> round(coefficient_of_variation([1.0, 3.0]), 6)
    0.5
    """
    v = np.asarray(x, dtype=np.float64).ravel()
    if v.size == 0 or v.mean() == 0:
        raise InputError("cv needs a non-empty array with a non-zero mean")
    return float(v.std() / v.mean())


@dataclass(frozen=True, eq=False)
class HeterogeneityCurve(Result):
    """Gini and CV of the normalised values ``v / <v>`` at every stage.

    Attributes
    ----------
    load : (T,) ndarray of float64
    relative_load : (T,) ndarray of float64
        ``load / load[0]``.
    gini, cv : (T,) ndarray of float64
    name : str
    """

    load: np.ndarray
    relative_load: np.ndarray
    gini: np.ndarray
    cv: np.ndarray
    name: str

    def summary(self) -> str:
        """A short text summary (the numbers, the interval, the verdict).

        Returns
        -------
        str
            Human-readable text, one line or a few.
        """
        return (
            f"heterogeneity of {self.name}: Gini {self.gini[0]:.3f} -> {self.gini[-1]:.3f}, "
            f"CV {self.cv[0]:.3f} -> {self.cv[-1]:.3f} over load x"
            f"{self.relative_load[-1]:.3g}"
        )

    def to_dict(self) -> dict:
        """The result as a JSON-ready dict (nested results as dicts, arrays as lists).

        Returns
        -------
        dict
            Plain Python types only, as written to JSON files.
        """
        return {
            "name": self.name,
            "load": self.load.tolist(),
            "gini": self.gini.tolist(),
            "cv": self.cv.tolist(),
        }


def heterogeneity(series: ValueSeries, name: str | None = None) -> HeterogeneityCurve:
    """Gini and CV of a value series at each stage.

    Parameters
    ----------
    series : forcenet.network.models.ValueSeries
        Values of a fixed set of items over the loading parameter.
    name : str
        Label of the curve (the system it belongs to).

    Returns
    -------
    HeterogeneityCurve
        Gini and CV of ``v / <v>`` per stage, against the relative load.

    Raises
    ------
    InputError
        If an argument has the wrong type or value (the message names it and what was
        expected).

    Examples
    --------
    >>> from forcenet.network.models import force_urn
    >>> h = heterogeneity(force_urn([1.0, 2.0, 3.0], [6.0, 6.0]))
    >>> bool(np.allclose(h.gini, h.gini[0], rtol=0, atol=1e-12))  # Eq. 5 keeps f/<f>
    True
    """
    if not isinstance(series, ValueSeries):
        raise InputError(f"expected a ValueSeries, got {type(series).__name__}")
    V = series.values
    if np.any(V < 0):
        raise InputError("heterogeneity needs values >= 0 (magnitudes, counts, weights)")
    g = np.array([gini(v) for v in V])
    c = np.array([coefficient_of_variation(v) if v.mean() > 0 else np.nan for v in V])
    p = series.load
    return HeterogeneityCurve(
        load=p, relative_load=p / p[0] if p[0] else p, gini=g, cv=c, name=name or series.name
    )


@dataclass(frozen=True, eq=False)
class TailType(Result):
    """Exponential vs power-law tail of normalised values above a threshold.

    Attributes
    ----------
    kind : {"exponential", "power-law", "undecided"}
    xmin : float
        Threshold (the median of ``x / <x>``).
    n_tail : int
    rate : float
        Exponential rate of ``x - xmin`` (in units of the mean).
    exponent : float
        Power-law exponent of the density above xmin.
    llr : float
        Log-likelihood ratio power law minus exponential.
    p_value : float
        Vuong's two-sided p-value for ``llr != 0``.
    """

    kind: str
    xmin: float
    n_tail: int
    rate: float
    exponent: float
    llr: float
    p_value: float

    def summary(self) -> str:
        """A short text summary (the numbers, the interval, the verdict).

        Returns
        -------
        str
            Human-readable text, one line or a few.
        """
        return (
            f"tail above x/<x> = {self.xmin:.3g} ({self.n_tail} values): {self.kind} "
            f"(LLR power-law - exponential = {self.llr:.3g}, Vuong p = {self.p_value:.3g}; "
            f"exp rate {self.rate:.3g}, power exponent {self.exponent:.3g})"
        )

    def to_dict(self) -> dict:
        """The result as a JSON-ready dict (nested results as dicts, arrays as lists).

        Returns
        -------
        dict
            Plain Python types only, as written to JSON files.
        """
        return dict(self.__dict__)


@significance_to_alpha
def tail_type(x, *, alpha: float = 0.05) -> TailType:
    """Classify the upper tail of positive values as exponential or power law.

    Values are normalised by their mean; above ``xmin`` = the median, a shifted
    exponential (MLE rate ``1 / mean(x - xmin)``) and a Pareto law (MLE exponent
    ``1 + n / sum log(x / xmin)``) are compared with Vuong's normalised
    log-likelihood-ratio test (Q. H. Vuong, Econometrica 57, 307 (1989); A. Clauset,
    C. R. Shalizi, M. E. J. Newman, SIAM Rev. 51, 661 (2009)).

    Parameters
    ----------
    x : (n,) array_like of float
        Positive values (any unit; normalised by their mean).
    alpha : float
        Significance level of the Vuong test.

    Returns
    -------
    TailType
        The verdict, the log-likelihood ratio and its p-value.

    Raises
    ------
    DegenerateDataError
        If the data cannot support the computation (too few points, no variation, a zero
        denominator); the message says which.

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> tail_type(rng.exponential(size=4000)).kind
    'exponential'
    >>> tail_type(rng.pareto(1.5, size=4000) + 1).kind
    'power-law'
    """
    v = np.asarray(x, dtype=np.float64).ravel()
    v = v[np.isfinite(v) & (v > 0)]
    if v.size < 20:
        raise DegenerateDataError(f"tail_type needs at least 20 positive values, got {v.size}")
    v = v / v.mean()
    xmin = float(np.median(v))
    t = v[v > xmin]
    n = t.size
    if n < 10 or np.ptp(t) == 0:
        raise DegenerateDataError("too few distinct values above the median for a tail fit")
    lam = 1.0 / np.mean(t - xmin)
    le = np.log(lam) - lam * (t - xmin)
    lg = np.log(t / xmin)
    a = 1.0 + n / lg.sum()
    lp = np.log((a - 1) / xmin) - a * lg
    d = lp - le
    R = float(d.sum())
    sd = float(d.std())
    p = float(2 * stats.norm.sf(abs(R) / (math.sqrt(n) * sd))) if sd > 0 else 1.0
    kind = "undecided" if p >= alpha else ("power-law" if R > 0 else "exponential")
    return TailType(
        kind=kind, xmin=xmin, n_tail=int(n), rate=float(lam), exponent=float(a), llr=R, p_value=p
    )


def growth_slope(series: ValueSeries, *, alpha: float = 0.05):
    """Through-origin slope of ``df`` on ``f dp / p`` pooled over stages (Eq. 4: 1).

    Uses :func:`forcenet.growth.fit_proportional` (HC3 interval); returns its
    ``SlopeFit``.

    Parameters
    ----------
    series : forcenet.network.models.ValueSeries
        Values of a fixed set of items over the loading parameter.
    alpha : float
        One minus the confidence level of the interval.

    Returns
    -------
    forcenet.growth.SlopeFit
        Slope of ``df`` on ``f dp / p`` over every stage, HC3 interval.
    """
    from forcenet.growth import fit_proportional

    x, y = series.increments()
    return fit_proportional(x, y, prediction=1.0, alpha=alpha)


# --------------------------------------------------------------------------------------
# the table
# --------------------------------------------------------------------------------------
COLUMNS = (
    "system",
    "n_nodes",
    "n_items",
    "n_events",
    "alpha_k",
    "alpha_k_ci",
    "alpha_s",
    "alpha_s_ci",
    "growth_slope",
    "growth_slope_ci",
    "gini_first",
    "gini_last",
    "cv_first",
    "cv_last",
    "tail",
    "note",
)


def _fmt(v) -> str:
    if v is None:
        return "-"
    if isinstance(v, float):
        return "-" if not math.isfinite(v) else f"{v:.3g}"
    if isinstance(v, (tuple, list)) and len(v) == 2:
        if any(x is None or not math.isfinite(x) for x in v):
            return "-"
        return f"[{v[0]:.3g}, {v[1]:.3g}]"
    return str(v)


@dataclass(frozen=True, eq=False)
class ComparisonTable(Result):
    """Rows of the comparison, one per system (the trajectory first).

    Attributes
    ----------
    rows : list of dict
        Keys: see ``columns``. Missing statistics are None (with the reason in
        ``note``).
    columns : tuple of str
    curves : dict of str to HeterogeneityCurve
    kernels : dict of str to KernelFit
    degree_distributions : dict of str to DegreeDistribution
    """

    rows: list
    columns: tuple = COLUMNS
    curves: dict = field(default_factory=dict)
    kernels: dict = field(default_factory=dict)
    degree_distributions: dict = field(default_factory=dict)

    def row(self, system: str) -> dict:
        """The row of one system.

        Parameters
        ----------
        system : str
            Its name, as in the ``"system"`` column.

        Returns
        -------
        dict
            The row (the table's own dict, not a copy).

        Raises
        ------
        KeyError
            If no row has that system name.
        """
        for r in self.rows:
            if r["system"] == system:
                return r
        raise KeyError(system)

    def to_markdown(self) -> str:
        """The result as Markdown text.

        Returns
        -------
        str
            Markdown.
        """
        head = "| " + " | ".join(self.columns) + " |"
        sep = "|" + "|".join("---" for _ in self.columns) + "|"
        body = ["| " + " | ".join(_fmt(r.get(c)) for c in self.columns) + " |" for r in self.rows]
        return "\n".join([head, sep, *body])

    def summary(self) -> str:
        """A short text summary (the numbers, the interval, the verdict).

        Returns
        -------
        str
            Human-readable text, one line or a few.
        """
        return self.to_markdown()

    def to_dict(self) -> dict:
        """The result as a JSON-ready dict (nested results as dicts, arrays as lists).

        Returns
        -------
        dict
            Plain Python types only, as written to JSON files.
        """

        def clean(v):
            if isinstance(v, float) and not math.isfinite(v):
                return None
            if isinstance(v, tuple):
                return [clean(x) for x in v]
            return v

        return {
            "columns": list(self.columns),
            "rows": [{k: clean(v) for k, v in r.items()} for r in self.rows],
            "curves": {k: c.to_dict() for k, c in self.curves.items()},
        }


def _safe(fn, note: list, what: str):
    try:
        return fn()
    except ForcenetError as exc:
        note.append(f"{what}: {str(exc).splitlines()[0]}")
        return None


def _row(
    system,
    *,
    n_nodes=None,
    n_items=None,
    n_events=None,
    kernel_k=None,
    kernel_s=None,
    series=None,
    tail_values=None,
    note=None,
    table=None,
):
    note = [] if note is None else note
    r = {"system": system, "n_nodes": n_nodes, "n_items": n_items, "n_events": n_events}
    for key, fit in (("alpha_k", kernel_k), ("alpha_s", kernel_s)):
        r[key] = None if fit is None else fit.exponent
        r[key + "_ci"] = None if fit is None else tuple(fit.ci)
    if kernel_k is not None and table is not None:
        table["kernels"][system] = kernel_k
    r["growth_slope"] = r["growth_slope_ci"] = None
    r["gini_first"] = r["gini_last"] = r["cv_first"] = r["cv_last"] = None
    if series is not None:
        sl = _safe(lambda: growth_slope(series), note, "growth slope")
        if sl is not None:
            r["growth_slope"], r["growth_slope_ci"] = sl.slope, tuple(sl.ci)
        h = _safe(lambda: heterogeneity(series, system), note, "heterogeneity")
        if h is not None:
            r.update(
                gini_first=float(h.gini[0]),
                gini_last=float(h.gini[-1]),
                cv_first=float(h.cv[0]),
                cv_last=float(h.cv[-1]),
            )
            if table is not None:
                table["curves"][system] = h
    r["tail"] = None
    if tail_values is not None:
        tt = _safe(lambda: tail_type(tail_values), note, "tail")
        r["tail"] = None if tt is None else tt.kind
    r["note"] = "; ".join(note) if note else ""
    return r


def compare_with_models(
    trajectory, *, models=MODELS, rng=None, which: str = "total", name: str = "contact network"
) -> ComparisonTable:
    """Run the same statistics on a trajectory and on models matched to it.

    Parameters
    ----------
    trajectory : sequence of Snapshot (>= 2 frames) or DynamicNetwork
    models : sequence of str
        Any of :data:`MODELS`. Matching: ``barabasi-albert`` and ``weighted-growth``
        (BBV, ``delta = 1``) get ``n`` = the number of particles and ``m =
        round(z / 2)`` (z: mean degree of the last frame, so the edge count
        matches); ``nonlinear-pa`` the same with the trajectory's degree exponent
        clipped to [0, 3]; ``yule`` ``2 M`` steps with ``p_new = 1/2`` (about M
        genera, M = contacts in the last frame), followed from the step where the
        number of members is the final one divided by the trajectory's load ratio;
        ``polya`` one urn whose colours start with the persisting contacts'
        initial forces (in units of their mean) and whose draws grow the total by
        the trajectory's load ratio;
        ``force-urn`` the same initial forces and relative load increments, shared
        exactly in proportion (Eq. 2), ``force-urn-noisy`` with log-normal noise
        whose spread matches that of ``r = df / (f dp / p)`` in the trajectory
        (``exp(sigma^2) - 1 = var(r)``, with a robust 1.4826 MAD spread per frame
        pair and the median over pairs).
    rng : int, numpy.random.Generator or None
    which : {"total", "normal"}
    name : str
        Label of the trajectory row.

    Returns
    -------
    ComparisonTable

    Raises
    ------
    DegenerateDataError
        Fewer than two frames.
    InputError
        Unknown model name.
    """
    from forcenet.network.dynamics import dynamic_network

    unknown = [m for m in models if m not in MODELS]
    if unknown:
        raise InputError(f"unknown model(s) {unknown}; expected some of {list(MODELS)}")
    rng = np.random.default_rng(rng)
    seeds = rng.spawn(len(MODELS))
    net = dynamic_network(trajectory, which=which)
    table = {"curves": {}, "kernels": {}, "dd": {}}
    data = _data_row(net, which, name, table)
    rows = [data["row"]]
    for k, model in enumerate(MODELS):
        if model not in models:
            continue
        if model in ("barabasi-albert", "nonlinear-pa", "weighted-growth"):
            rows.append(_graph_model_row(model, seeds[k], data, table))
        elif model == "yule":
            rows.append(_yule_row(seeds[k], data, table))
        elif data["series"] is None:
            rows.append(
                {
                    "system": model,
                    "note": "needs contacts persisting through the trajectory to match",
                    **{c: None for c in COLUMNS[1:-1]},
                }
            )
        else:
            rows.append(_urn_row(model, seeds[k], data, table))
    return ComparisonTable(
        rows=rows,
        curves=table["curves"],
        kernels=table["kernels"],
        degree_distributions=table["dd"],
    )


def _data_row(net, which, name, table) -> dict:
    """The contact network's own row, and what the models are matched to."""
    from forcenet.network import attachment, distributions, graph
    from forcenet.network import models as mdl

    note: list[str] = []
    kk = _safe(lambda: attachment.fit_kernel(net, "degree"), note, "degree kernel")
    ks = _safe(lambda: attachment.fit_kernel(net, "strength"), note, "strength kernel")
    series = _safe(lambda: ValueSeries.from_trajectory(net, which=which), note, "series")
    last_i, last_j, last_w = net.i[-1], net.j[-1], net.weight[-1]
    N = net.n_particles
    M = int(last_i.size)
    z = 2.0 * M / N
    births = int(sum(e.born.size for e in net.events))
    table["dd"][name] = distributions.degree_distribution(
        graph.EdgeArrays(N, last_i, last_j, last_w)
    )
    row = _row(
        name,
        n_nodes=N,
        n_items=None if series is None else series.n_items,
        n_events=2 * births,
        kernel_k=kk,
        kernel_s=ks,
        series=series,
        tail_values=last_w,
        note=note,
        table=table,
    )
    m_edges = max(1, int(round(z / 2)))
    out = {
        "row": row,
        "series": series,
        "M": M,
        "m_edges": m_edges,
        "n_nodes": max(N, m_edges + 2),
        "alpha_hat": 1.0 if kk is None else float(np.clip(kk.exponent, *mdl.EXPONENT_RANGE)),
    }
    if series is not None:
        f0 = series.values[0]
        ok = f0 > 0
        out["f0"] = f0[ok] / f0[ok].mean()
        out["ratio"] = series.load / series.load[0]
        out["sigma"] = _sharing_noise(series, ok)
    return out


def _sharing_noise(series, ok) -> float:
    """Sharing noise of the force urn matched to a trajectory.

    ``w_i / f_i ~ LogNormal(-s^2/2, s)`` makes ``r = df / (f dp/p)`` have mean 1 and
    variance ``exp(s^2) - 1``; per stage a robust spread (1.4826 MAD: weak contacts
    near f = 0 give huge r), then the median over the stages.
    """
    fx = series.values[:-1, ok]
    dp_p = (np.diff(series.load) / series.load[:-1])[:, None]
    with np.errstate(divide="ignore", invalid="ignore"):
        r = np.diff(series.values[:, ok], axis=0) / (fx * dp_p)
    per_stage = []
    for row in r:
        row = row[np.isfinite(row)]
        if row.size > 1:
            mad = 1.4826 * np.median(np.abs(row - np.median(row)))
            per_stage.append(np.sqrt(np.log1p(mad**2)))
    return float(np.median(per_stage)) if per_stage else 0.0


def _graph_model_row(model, seed, data, table) -> dict:
    """Row of a growing-graph model (BA, nonlinear PA, BBV) sized like the data."""
    from forcenet.network import attachment, distributions
    from forcenet.network import models as mdl

    note: list[str] = []
    n_nodes, m_edges, alpha_hat = data["n_nodes"], data["m_edges"], data["alpha_hat"]
    if model == "barabasi-albert":
        h = mdl.barabasi_albert(n_nodes, m_edges, rng=seed)
        label = f"Barabasi-Albert (m={m_edges})"
    elif model == "nonlinear-pa":
        h = mdl.nonlinear_preferential_attachment(n_nodes, m_edges, alpha_hat, rng=seed)
        label = f"nonlinear PA (alpha={alpha_hat:.2f})"
    else:
        h = mdl.weighted_growth(n_nodes, m_edges, 1.0, rng=seed)
        label = f"weighted growth BBV (m={m_edges}, delta=1)"
    fk = _safe(lambda: attachment.fit_kernel(h, "degree"), note, "degree kernel")
    fs = None
    if h.strength_data is not None:
        fs = _safe(lambda: attachment.fit_kernel(h, "strength"), note, "strength kernel")
    ser = h.series("weight") if model == "weighted-growth" else h.series("degree")
    tail = h.weights if h.weights is not None else h.degrees()
    table["dd"][label] = distributions.degree_distribution(h.graph())
    return _row(
        label,
        n_nodes=h.n_nodes,
        n_items=ser.n_items,
        n_events=h.degree_data.n_events,
        kernel_k=fk,
        kernel_s=fs,
        series=ser,
        tail_values=tail,
        note=note,
        table=table,
    )


def _yule_row(seed, data, table) -> dict:
    """Row of the Yule-Simon process run to the data's load ratio."""
    from forcenet.network import models as mdl

    series = data["series"]
    n_y = max(2 * data["M"], 10)
    r_load = 10.0 if series is None else float(max(data["ratio"][-1], 1.0 + 1e-9))
    y = mdl.yule_process(
        n_y,
        0.5,
        rng=seed,
        start=int(round(n_y / r_load)),
        n_stages=20 if series is None else max(series.n_stages, 2),
    )
    return _row(
        "Yule-Simon (p_new=0.5)",
        n_nodes=int(y.sizes.size),
        n_items=int(y.size_series.shape[1]),
        n_events=y.n_steps,
        series=y.series(),
        tail_values=y.sizes,
        note=[],
        table=table,
    )


def _urn_row(model, seed, data, table) -> dict:
    """Row of the Polya urn or the (exact or noisy) force urn started from the data."""
    from forcenet.network import models as mdl

    series, f0, ratio = data["series"], data["f0"], data["ratio"]
    if model == "polya":
        n_draws = max(1, int(round(f0.sum() * (ratio[-1] - 1.0))))
        u = mdl.polya_urn(n_draws, f0, n_urns=1, rng=seed, n_stages=max(series.n_stages, 2))
        return _row(
            "Polya urn",
            n_nodes=None,
            n_items=int(f0.size),
            n_events=n_draws,
            series=u.series(),
            tail_values=u.ball_series[-1],
            note=[],
            table=table,
        )
    noisy = model == "force-urn-noisy"
    sigma = data["sigma"]
    rel_inc = np.diff(ratio)
    s = mdl.force_urn(
        f0,
        f0.sum() * rel_inc,
        noise=sigma if noisy else 0.0,
        rng=seed,
        load0=float(series.load[0]),
    )
    label = f"force urn (noise={sigma:.3g})" if noisy else "force urn (exact Eq. 2)"
    return _row(
        label,
        n_nodes=None,
        n_items=int(f0.size),
        n_events=int(rel_inc.size),
        series=s,
        tail_values=s.values[-1],
        note=[],
        table=table,
    )


compare = renamed_function(compare_with_models, "compare")
cv = renamed_function(coefficient_of_variation, "cv")
