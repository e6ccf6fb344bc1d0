"""Urns and the Yule process: Yule, Polya and the force urn, with their reference
distributions and goodness of fit.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import stats

from forcenet._results import Result
from forcenet.errors import InputError
from forcenet.network.models._common import _int
from forcenet.network.models.gof import ChiSquareGoodnessOfFit, chisquare_discrete
from forcenet.network.models.values import ValueSeries

__all__ = ["YuleResult", "yule_process", "PolyaResult", "polya_urn", "force_urn"]


@dataclass(frozen=True, eq=False)
class YuleResult(Result):
    """Outcome of a Yule-Simon process.

    Attributes
    ----------
    sizes : (G,) ndarray of int64
        Final size of every genus (in order of foundation).
    p_new : float
        Probability that a step founds a new genus.
    rho : float
        ``1 / (1 - p_new)``: the shape of the limiting ``scipy.stats.yulesimon``.
    n_steps : int
    stages : (C,) ndarray of int64
        Steps at which ``size_series`` was recorded.
    size_series : (C, G0) ndarray of int64
        Sizes of the genera that existed at the first stage.
    """

    sizes: np.ndarray
    p_new: float
    rho: float
    n_steps: int
    stages: np.ndarray
    size_series: np.ndarray

    def reference(self):
        """The limiting distribution ``scipy.stats.yulesimon(rho)``.

        Returns
        -------
        scipy.stats frozen discrete distribution
            ``yulesimon(rho)``.
        """
        return stats.yulesimon(self.rho)

    def gof(self, *, exclude_first: int = 0) -> ChiSquareGoodnessOfFit:
        """Chi-square test of the genus sizes against ``yulesimon(rho)``.

        ``exclude_first`` leaves out the oldest genera (finite-time effects).

        Parameters
        ----------
        exclude_first : int, optional
            Number of oldest genera left out; default 0.

        Returns
        -------
        ChiSquareGoodnessOfFit
            See :func:`forcenet.network.models.gof.chisquare_discrete`.
        """
        return chisquare_discrete(
            self.sizes[int(exclude_first) :],
            self.reference(),
            support_min=1,
            name=f"yulesimon(rho={self.rho:.4g})",
        )

    def series(self) -> ValueSeries:
        """Sizes of the early genera against the total number of members.

        Returns
        -------
        ValueSeries
            ``size_series`` (stages x genera) against ``stages + 1``.
        """
        return ValueSeries(
            self.size_series.astype(float),
            self.stages + 1.0,
            name="genus size",
            load_name="members",
        )

    def summary(self) -> str:
        """A short text summary (the numbers, the interval, the verdict).

        Returns
        -------
        str
            Human-readable text, one line or a few.
        """
        return (
            f"Yule-Simon process: {self.n_steps} steps, p_new = {self.p_new:g}, "
            f"{self.sizes.size} genera, largest {self.sizes.max()}; limit "
            f"yulesimon(rho = {self.rho:.4g})"
        )

    def to_dict(self) -> dict:
        """The result as a JSON-ready dict (nested results as dicts, arrays as lists).

        Returns
        -------
        dict
            Plain Python types only, as written to JSON files.
        """
        return {
            "n_steps": self.n_steps,
            "p_new": self.p_new,
            "rho": self.rho,
            "n_genera": int(self.sizes.size),
            "max_size": int(self.sizes.max()),
        }


def yule_process(
    n_steps: int, p_new: float, *, rng=None, n_stages: int = 20, start: int | None = None
) -> YuleResult:
    """Simon's version of the Yule process (H. A. Simon, Biometrika 42, 425 (1955)).

    Start with one genus of one member. At each step one member is added: with
    probability ``p_new`` it founds a new genus, otherwise it joins an existing
    genus chosen with probability proportional to its size (a uniformly chosen
    existing member's genus) - preferential attachment with ``A(k) = k``
    (G. U. Yule, Phil. Trans. R. Soc. B 213, 21 (1925)). The share of genera of
    size k tends to ``scipy.stats.yulesimon(rho).pmf(k)``, ``rho = 1 / (1 - p_new)``.

    Parameters
    ----------
    n_steps : int
        Members added, >= 1.
    p_new : float
        In (0, 1).
    rng : int, numpy.random.Generator or None
    n_stages : int
        Stages recorded for :meth:`YuleResult.series`.
    start : int, optional
        Step of the first stage (default a tenth of the run); the series follows the
        genera that exist then.

    Returns
    -------
    YuleResult

    Raises
    ------
    InputError
        If an argument has the wrong type or value (the message names it and what was
        expected).

    Examples
    --------
    >>> r = yule_process(20000, 0.5, rng=1)
    >>> r.rho, bool(r.sizes.sum() == 20001)
    (2.0, True)
    """
    n_steps = _int(n_steps, "n_steps", 1)
    p_new = float(p_new)
    if not 0.0 < p_new < 1.0:
        raise InputError(f"p_new must lie in (0, 1), got {p_new!r}")
    rng = np.random.default_rng(rng)
    new = rng.random(n_steps) < p_new
    pick = rng.random(n_steps)
    owner = np.zeros(n_steps + 1, np.int64)  # genus of every member
    n_members, n_genera = 1, 1
    first = max(1, n_steps // 10) if start is None else min(max(1, int(start)), n_steps)
    stages = np.unique(np.linspace(first, n_steps, int(n_stages)).astype(np.int64))
    series, g0 = [], None
    si = 0
    own = owner  # local alias for speed
    for t in range(n_steps):
        if new[t]:
            own[n_members] = n_genera
            n_genera += 1
        else:
            own[n_members] = own[int(pick[t] * n_members)]
        n_members += 1
        if si < stages.size and t + 1 == stages[si]:
            sz = np.bincount(own[:n_members], minlength=n_genera)
            if g0 is None:
                g0 = n_genera
            series.append(sz[:g0])
            si += 1
    sizes = np.bincount(own[:n_members], minlength=n_genera)
    return YuleResult(
        sizes=sizes,
        p_new=p_new,
        rho=1.0 / (1.0 - p_new),
        n_steps=n_steps,
        stages=stages[: len(series)],
        size_series=np.array(series),
    )


@dataclass(frozen=True, eq=False)
class PolyaResult(Result):
    """Outcome of independent Polya urns.

    Attributes
    ----------
    draws : (U, K) ndarray of int64
        Number of draws of each colour in each urn.
    initial : (K,) ndarray of float64
        Initial balls of each colour.
    add : float
        Balls of the drawn colour added per draw.
    n_draws : int
    stages : (C,) ndarray of int64
        Draw counts at which ``ball_series`` was recorded.
    ball_series : (C, K) ndarray of float64
        Balls of each colour in urn 0 at each stage.
    """

    draws: np.ndarray
    initial: np.ndarray
    add: float
    n_draws: int
    stages: np.ndarray
    ball_series: np.ndarray

    def reference(self, colour: int = 0):
        """``scipy.stats.betabinom(n, a_c / add, (A - a_c) / add)`` for one colour.

        Parameters
        ----------
        colour : int, optional
            Colour index ``c``; default 0.

        Returns
        -------
        scipy.stats frozen discrete distribution
            The exact law of the colour's draw count after ``n_draws`` draws.
        """
        a = self.initial[colour] / self.add
        b = (self.initial.sum() - self.initial[colour]) / self.add
        return stats.betabinom(self.n_draws, a, b)

    def limit(self, colour: int = 0):
        """Limit law of the colour's share of balls: ``scipy.stats.beta(a_c, A - a_c)``
        (in units of ``add``).

        Parameters
        ----------
        colour : int, optional
            Colour index ``c``; default 0.

        Returns
        -------
        scipy.stats frozen continuous distribution
            ``beta(a_c / add, (A - a_c) / add)``.
        """
        a = self.initial[colour] / self.add
        return stats.beta(a, self.initial.sum() / self.add - a)

    def gof(self, colour: int = 0) -> ChiSquareGoodnessOfFit:
        """Chi-square test of the urns' draw counts against the beta-binomial law.

        Parameters
        ----------
        colour : int, optional
            Colour index; default 0.

        Returns
        -------
        ChiSquareGoodnessOfFit
            See :func:`forcenet.network.models.gof.chisquare_discrete`.
        """
        return chisquare_discrete(
            self.draws[:, colour], self.reference(colour), name=f"betabinom(n={self.n_draws})"
        )

    def limit_test(self, colour: int = 0):
        """KS test of the drawn share ``X / n`` against the Beta limit (exact only as
        ``n -> inf``; at finite n the share is discrete).

        Parameters
        ----------
        colour : int, optional
            Colour index; default 0.

        Returns
        -------
        scipy.stats KstestResult
            ``statistic`` and ``pvalue`` of the one-sample KS test over the urns.
        """
        return stats.kstest(self.draws[:, colour] / self.n_draws, self.limit(colour).cdf)

    def series(self) -> ValueSeries:
        """Balls of every colour of urn 0 against the total number of balls.

        Returns
        -------
        ValueSeries
            ``ball_series`` (stages x colours) against its row sums.
        """
        return ValueSeries(
            self.ball_series, self.ball_series.sum(axis=1), name="balls", load_name="total balls"
        )

    def summary(self) -> str:
        """A short text summary (the numbers, the interval, the verdict).

        Returns
        -------
        str
            Human-readable text, one line or a few.
        """
        return (
            f"Polya urn: {self.draws.shape[0]} urns x {self.n_draws} draws, "
            f"{self.initial.size} colours, initial {self.initial.tolist()[:4]}"
            f"{'...' if self.initial.size > 4 else ''}, add {self.add:g}"
        )

    def to_dict(self) -> dict:
        """The result as a JSON-ready dict (nested results as dicts, arrays as lists).

        Returns
        -------
        dict
            Plain Python types only, as written to JSON files.
        """
        return {
            "n_urns": int(self.draws.shape[0]),
            "n_draws": self.n_draws,
            "initial": self.initial.tolist(),
            "add": self.add,
        }


def polya_urn(
    n_draws: int,
    initial=(1.0, 1.0),
    *,
    add: float = 1.0,
    n_urns: int = 1,
    rng=None,
    n_stages: int = 20,
    method: str = "auto",
) -> PolyaResult:
    """Polya urns (F. Eggenberger, G. Polya, ZAMM 3, 279 (1923)).

    Each draw picks a colour with probability proportional to its balls and adds
    ``add`` balls of that colour: the urn's "rich get richer". The number of draws
    of colour c after n draws is ``betabinom(n, a_c / add, (A - a_c) / add)`` and the
    colour's share tends to the Beta law; with K colours the draw counts are
    Dirichlet-multinomial.

    Parameters
    ----------
    n_draws : int
    initial : sequence of float
        Initial balls per colour (> 0; real values allowed).
    add : float
        Balls added per draw, > 0.
    n_urns : int
        Independent urns run side by side.
    rng : int, numpy.random.Generator or None
    n_stages : int
        Stages of urn 0 recorded for :meth:`PolyaResult.series`.
    method : {"auto", "sequential", "definetti"}
        ``"sequential"`` plays the urn draw by draw; ``"definetti"`` samples the
        limit shares ``p ~ Dirichlet(a / add)`` and multinomial draws given ``p``
        between stages (exact in distribution by de Finetti's theorem, since the
        draws are exchangeable; much faster for many colours and draws).
        ``"auto"``: sequential up to ``n_draws * K * n_urns = 2e7``. The tests
        against scipy use the sequential urn.

    Returns
    -------
    PolyaResult

    Raises
    ------
    InputError
        If an argument has the wrong type or value (the message names it and what was
        expected).

    Examples
    --------
    >>> r = polya_urn(50, (1, 1), n_urns=2000, rng=0)
    >>> r.draws.shape, bool(r.draws.sum(axis=1).max() == 50)
    ((2000, 2), True)
    """
    n_draws = _int(n_draws, "n_draws", 1)
    n_urns = _int(n_urns, "n_urns", 1)
    a = np.asarray(initial, dtype=np.float64).ravel()
    if a.size < 2 or not np.all(np.isfinite(a)) or np.any(a <= 0):
        raise InputError(f"initial must hold >= 2 positive ball counts, got {initial!r}")
    add = float(add)
    if not (np.isfinite(add) and add > 0):
        raise InputError(f"add must be > 0, got {add!r}")
    rng = np.random.default_rng(rng)
    K = a.size
    if method not in ("auto", "sequential", "definetti"):
        raise InputError(f"method must be 'auto', 'sequential' or 'definetti', got {method!r}")
    if method == "auto":
        method = "sequential" if n_draws * K * n_urns <= 20_000_000 else "definetti"
    stages = np.unique(np.linspace(0, n_draws, int(n_stages)).astype(np.int64))
    if method == "definetti":
        # de Finetti: the draws are exchangeable, multinomial given the limit shares
        # p ~ Dirichlet(a / add); exact in distribution at every stage, O(K) per stage
        p = rng.dirichlet(a / add, size=n_urns)
        counts = np.zeros((n_urns, K), np.int64)
        series = [a.copy()]
        for lo, hi in zip(stages[:-1], stages[1:]):
            for u in range(n_urns):
                counts[u] += rng.multinomial(int(hi - lo), p[u])
            series.append(a + add * counts[0])
        return PolyaResult(
            draws=counts,
            initial=a,
            add=add,
            n_draws=n_draws,
            stages=stages,
            ball_series=np.array(series),
        )
    balls = np.tile(a, (n_urns, 1))
    draws = np.zeros((n_urns, K), np.int64)
    series = []
    rows = np.arange(n_urns)
    si = 0
    for t in range(n_draws + 1):
        if si < stages.size and t == stages[si]:
            series.append(balls[0].copy())
            si += 1
        if t == n_draws:
            break
        if K == 2:
            c = (rng.random(n_urns) * balls.sum(axis=1) >= balls[:, 0]).astype(np.int64)
        else:
            cum = np.cumsum(balls, axis=1)
            u = rng.random(n_urns) * cum[:, -1]
            c = np.minimum((cum < u[:, None]).sum(axis=1), K - 1)
        balls[rows, c] += add
        draws[rows, c] += 1
    return PolyaResult(
        draws=draws,
        initial=a,
        add=add,
        n_draws=n_draws,
        stages=stages,
        ball_series=np.array(series),
    )


def force_urn(
    f0, increments, *, noise: float = 0.0, rng=None, load0: float | None = None
) -> ValueSeries:
    """A continuous urn: load increments shared in proportion to current values.

    The paper's mechanism without mechanics. At every stage the increment ``dF`` of
    the total is shared out as ``df_i = dF w_i / sum_j w_j`` with
    ``w_i = f_i exp(noise xi_i - noise^2 / 2)``, ``xi_i ~ N(0, 1)``. Without noise
    this is Eq. 2 of the paper exactly (``df / f = dF / F``, so ``f = f0 F / F0``,
    Eq. 5): the normalised values never change. Multiplicative noise makes the
    heterogeneity grow (Gibrat's law).

    Parameters
    ----------
    f0 : int or (K,) array_like of float
        Initial values (> 0), or a number K of values drawn from ``Exp(1)`` (the
        exponential tail of granular contact forces).
    increments : sequence of float
        Increments ``dF`` of the total, one per stage (>= 0 each).
    noise : float
        Log-normal sharing noise, >= 0.
    rng : int, numpy.random.Generator or None
    load0 : float, optional
        Load (e.g. pressure, N/m) at stage 0; the load then scales with the total
        (``p = load0 F / F0``). Default: the total itself.

    Returns
    -------
    ValueSeries
        ``len(increments) + 1`` stages.

    Raises
    ------
    InputError
        If an argument has the wrong type or value (the message names it and what was
        expected).

    Examples
    --------
    >>> s = force_urn([1.0, 3.0], [4.0])
    >>> s.values.tolist(), s.load.tolist()
    ([[1.0, 3.0], [2.0, 6.0]], [4.0, 8.0])
    """
    rng = np.random.default_rng(rng)
    if np.ndim(f0) == 0:
        K = _int(f0, "f0 (number of values)", 2)
        f = rng.exponential(1.0, K)
    else:
        f = np.array(f0, dtype=np.float64).ravel()
        if f.size < 2 or not np.all(np.isfinite(f)) or np.any(f <= 0):
            raise InputError("f0 must hold >= 2 positive finite values")
    inc = np.asarray(increments, dtype=np.float64).ravel()
    if inc.size < 1 or not np.all(np.isfinite(inc)) or np.any(inc < 0):
        raise InputError("increments must be a non-empty sequence of finite values >= 0")
    noise = float(noise)
    if not (np.isfinite(noise) and noise >= 0):
        raise InputError(f"noise must be >= 0, got {noise!r}")
    vals = [f.copy()]
    for dF in inc:
        w = f * np.exp(noise * rng.standard_normal(f.size) - 0.5 * noise**2) if noise else f
        f = f + dF * w / w.sum()  # Eq. 2: the increment follows the current shares
        vals.append(f.copy())
    V = np.array(vals)
    tot = V.sum(axis=1)
    load = tot if load0 is None else float(load0) * tot / tot[0]
    return ValueSeries(V, load, name="force urn value", load_name="load")
