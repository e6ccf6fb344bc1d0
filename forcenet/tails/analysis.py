"""The whole tail analysis of one force sample: xmin, every fit, every pairwise
likelihood ratio, optional bootstrap goodness of fit and the weak-force exponent."""

from __future__ import annotations

from types import MappingProxyType

import numpy as np

from forcenet._deprecate import check_alpha, confidence_to_alpha
from forcenet.errors import DegenerateDataError, InputError
from forcenet.tails._common import BOUNDARY_BOOT, BOUNDARY_SEED, _fit_sorted_tail, _lr
from forcenet.tails._validate import (
    FAMILIES,
    MIN_TAIL,
    _as_positive,
    _check_family,
    _check_n_boot,
    _ro,
    _tail_of,
)
from forcenet.tails.fit import find_xmin
from forcenet.tails.gof import goodness_of_fit
from forcenet.tails.results import TailAnalysis, TailFit
from forcenet.tails.scaling import rescale_analysis
from forcenet.tails.weak import weak_force_exponent


@confidence_to_alpha
def analyze_tails(
    forces,
    *,
    xmin: float | str = "ks",
    normalise: bool = True,
    families=FAMILIES,
    scan_family: str = "power_law",
    min_tail: int = 50,
    alpha: float | None = 0.05,
    n_boot: int = 0,
    gof_family: str | None = None,
    weak: bool = True,
    rng=None,
    lr_boot: int = BOUNDARY_BOOT,
    lr_seed: int | None = BOUNDARY_SEED,
) -> TailAnalysis:
    """Fit, compare and test every tail family on one force sample.

    Parameters
    ----------
    forces : (n,) array_like of float64, N
        Contact-force magnitudes; zeros are dropped (they carry no tail information
        and break the log-likelihoods). Not modified.
    xmin : float or "ks"
        Threshold in the units of the analysed data (``<f>`` if ``normalise``), or
        "ks" for the minimum-KS scan with ``scan_family``.
    normalise : bool
        Analyse ``f/<f>`` (the granular convention) instead of raw f.
    families : sequence of str
        Families to fit, each one of :data:`FAMILIES`. A family whose fit goes to
        its nested limit (e.g. a Gaussian turning exponential) is left out and listed
        in ``skipped``.
    scan_family : str
        Family whose closed-form fit drives the minimum-KS xmin scan (only used
        with ``xmin="ks"``).
    min_tail : int
        Fewest points at or above a candidate xmin in the scan (and in the
        bootstrap's re-scans).
    alpha : float or None
        Significance level: the parameter CIs have confidence ``1 - alpha``; None
        skips them.
    n_boot : int
        Resamples of the bootstrap goodness-of-fit test of ``gof_family``; 0 skips it.
    gof_family : str, optional
        Family tested by the bootstrap; default the :meth:`TailAnalysis.best` family.
    weak : bool
        Also fit the weak-force exponent on ``f < <f>`` (left as None when that range
        is degenerate).
    rng : int, Generator or None
        Seed or generator of the bootstrap, normalised with
        ``np.random.default_rng``.
    lr_boot : int
        Most parametric-bootstrap replicates of each boundary-nested likelihood
        ratio (power law in truncated power law / lognormal, exponential in Gaussian
        tail; see :func:`~forcenet.tails.compare_families`); 0 uses the chi2(1) reference.
    lr_seed : int or None
        Seed of that bootstrap, separate from ``rng`` (fixed by default, so the
        comparisons are reproducible and equal those of ``compare_families``).

    Returns
    -------
    TailAnalysis
        With ``normalise``, data, xmin and parameters are in units of ``<f>``;
        otherwise in the units of ``forces``.

    Raises
    ------
    InputError
        ``n_boot`` or ``lr_boot`` is not an integer >= 0, ``xmin`` is a string other than "ks", a
        number outside ``(0, max]``, a family name is unknown, or ``forces`` has
        negative values (the message names the value and what was expected).
    ShapeError
        ``forces`` cannot be converted to float64 or has non-finite values.
    DegenerateDataError
        No non-zero force, fewer than 10 values at or above ``xmin``, or all of
        them equal.
    """
    if isinstance(n_boot, bool) or not isinstance(n_boot, int | np.integer) or n_boot < 0:
        raise InputError(f"n_boot must be an integer >= 0 (bootstrap resamples), got {n_boot!r}")
    _check_n_boot(lr_boot, "lr_boot")
    level = None if alpha is None else 1.0 - check_alpha(alpha)
    rng = np.random.default_rng(rng)
    xs = _nonzero_forces(forces)
    mean = float(np.mean(xs))
    if not normalise:
        # Fit f/<f> whatever the force unit (root finders and likelihoods are well
        # conditioned at mean 1), then express every result in the data's units.
        inner = analyze_tails(
            xs / mean,
            xmin=xmin if isinstance(xmin, str) else float(xmin) / mean,
            normalise=True,
            families=families,
            scan_family=scan_family,
            min_tail=min_tail,
            alpha=alpha,
            n_boot=n_boot,
            gof_family=gof_family,
            weak=weak,
            rng=rng,
            lr_boot=lr_boot,
            lr_seed=lr_seed,
        )
        return rescale_analysis(inner, mean / inner.mean_force, _ro(xs))
    if normalise:
        xs = _ro(xs / mean)
    xm, scan = _choose_xmin(xs, xmin, scan_family, min_tail)
    tail = _tail_of(xs, xm, MIN_TAIL)
    fits, skipped = _fit_families(tail, families, xm, level)
    res = TailAnalysis(
        data=_ro(xs),
        mean_force=mean,
        normalised=bool(normalise),
        xmin=xm,
        scan=scan,
        fits=MappingProxyType(fits),
        comparisons=_pairwise_ratios(tail, fits, lr_boot, lr_seed),
        gof=None,
        weak=None,
    )
    gof = None
    if n_boot:
        gfam = gof_family or res.best()
        gof = goodness_of_fit(
            xs,
            gfam,
            "ks" if scan is not None else xm,
            n_boot=n_boot,
            scan_family=scan_family,
            min_tail=min_tail,
            rng=rng,
        )
    wk = _weak_exponent_or_none(xs) if weak else None
    return TailAnalysis(
        data=res.data,
        mean_force=mean,
        normalised=bool(normalise),
        xmin=xm,
        scan=scan,
        fits=res.fits,
        comparisons=res.comparisons,
        gof=gof,
        weak=wk,
        skipped=MappingProxyType(skipped),
    )


def _nonzero_forces(forces) -> np.ndarray:
    """A float64 copy of ``forces`` without its zeros, checked positive and finite."""
    f = np.array(forces, dtype=np.float64, copy=True).ravel()
    if f.size and np.all(np.isfinite(f)):
        f = f[f != 0]
    return _as_positive(f, "forces")


def _choose_xmin(xs, xmin, scan_family: str, min_tail: int):
    """The threshold (given, or by the minimum-KS scan) and the scan (or None)."""
    if isinstance(xmin, str):
        if xmin != "ks":
            raise InputError(f"xmin must be a number or 'ks', got {xmin!r}")
        scan = find_xmin(xs, scan_family, min_tail=min_tail)
        return scan.xmin, scan
    return float(xmin), None


def _weak_exponent_or_none(xs):
    """The weak-force exponent on ``f < <f>``, or None where that range is degenerate."""
    try:
        return weak_force_exponent(xs, upper=float(np.mean(xs)))
    except DegenerateDataError:
        return None


def _fit_families(tail, families, xm: float, level: float):
    """Fit of every family to the tail; families at their nested limit go to ``skipped``."""
    fits: dict[str, TailFit] = {}
    skipped: dict[str, str] = {}
    for fam in families:
        try:
            fits[_check_family(fam)] = _fit_sorted_tail(tail, fam, xm, level)
        except DegenerateDataError as exc:  # at its limit: the nested family represents it
            skipped[fam] = str(exc)
    return fits, skipped


def _pairwise_ratios(tail, fits: dict, n_boot: int, seed) -> tuple:
    """Log-likelihood ratio test of every pair of fitted families, in fit order."""
    names = list(fits)
    comps = []
    lp = {k: v.logpdf(tail) for k, v in fits.items()}
    for i, a in enumerate(names):
        for b in names[i + 1 :]:
            comps.append(_lr(a, b, lp[a], lp[b], tail=tail, fits=fits, n_boot=n_boot, seed=seed))
    return tuple(comps)
