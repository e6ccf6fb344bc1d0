"""Likelihood-ratio tests of two tail fits: Vuong for non-nested pairs, Wilks (with
the chi-bar-square boundary case) for nested ones."""

from __future__ import annotations

from forcenet._deprecate import renamed_function
from forcenet.errors import InputError
from forcenet.tails._common import (  # noqa: F401 - NESTED: public constant of this module
    BOUNDARY_BOOT,
    BOUNDARY_SEED,
    NESTED,
    _lr,
)
from forcenet.tails._validate import MIN_TAIL, _as_positive, _check_n_boot, _tail_of
from forcenet.tails.results import LikelihoodRatio, TailFit


# (smaller, larger) -> "interior" | "boundary": the smaller family is the larger one
# with one parameter fixed, inside its parameter space or on its boundary.
def compare_families(
    x,
    fit1: TailFit,
    fit2: TailFit,
    *,
    n_boot: int = BOUNDARY_BOOT,
    seed: int | None = BOUNDARY_SEED,
) -> LikelihoodRatio:
    """Likelihood-ratio test of two fits made with the same xmin on the data ``x``.

    Non-nested pairs use Vuong's test: ``z = R / (sqrt(n) s)`` with ``s`` the
    standard deviation of the pointwise log-likelihood differences and the two-sided
    p-value ``2 Phi(-|z|)``. Pairs listed in :data:`NESTED` use the likelihood-ratio
    test of the smaller family: chi2(1) where it is interior to the larger one; where
    it sits on the boundary of the larger one's parameter space (power law in the
    truncated power law and in the lognormal, exponential in the Gaussian tail) a
    parametric bootstrap of the ratio under the fitted smaller family (sequential,
    at most ``n_boot`` replicates, seeded ``seed``). The textbook 50:50
    chi-bar-square mixture is anti-conservative there in finite samples (size 6-8%
    at 5%), see docs/tails.md.

    Parameters
    ----------
    x : (n,) array_like of float64, unit of the fits
        The data both fits were made on (only values >= xmin are used).
    fit1, fit2 : TailFit
        Fits with the same xmin; ``R > 0`` favours ``fit1``.
    n_boot : int
        Most bootstrap replicates of a boundary likelihood ratio; 0 uses the chi2(1)
        reference (conservative there).
    seed : int or None
        Seed of that bootstrap (fixed by default: the same data give the same p).

    Returns
    -------
    LikelihoodRatio

    Raises
    ------
    InputError
        If an argument has the wrong type or value (the message names it and what was
        expected).
    """
    _check_n_boot(n_boot, "n_boot")
    if fit1.xmin != fit2.xmin:
        raise InputError(
            f"fits have different xmin ({fit1.xmin:g} vs {fit2.xmin:g}); "
            "likelihood ratios need the same tail"
        )
    xs = _as_positive(x)
    tail = _tail_of(xs, fit1.xmin, MIN_TAIL)
    fits = {fit1.family: fit1, fit2.family: fit2}
    return _lr(
        fit1.family,
        fit2.family,
        fit1.logpdf(tail),
        fit2.logpdf(tail),
        tail=tail,
        fits=fits,
        n_boot=n_boot,
        seed=seed,
    )


compare = renamed_function(compare_families, "compare")
