"""Force-distribution tails: fitted and compared by the standard of Clauset et al.

The Discussion of the paper contrasts the power-law tails that preferential growth
alone would produce with the exponential tails of contact forces in static
equilibrium, and notes that scaling by the mean force ``<f>`` keeps the exponential
shape. This module tests that on data, following Clauset, Shalizi & Newman (2009,
"CSN"):

* six continuous families, each fitted by maximum likelihood to the data above a
  threshold ``xmin`` (every density is normalised on ``[xmin, inf)``):

  =========================  ==========================================  ==============
  family                     density above xmin, up to normalisation     parameters
  =========================  ==========================================  ==============
  ``exponential``            ``exp(-lam x)``                             ``lam``
  ``power_law``              ``x**-alpha``                               ``alpha``
  ``truncated_power_law``    ``x**-alpha exp(-lam x)``                   ``alpha, lam``
  ``lognormal``              ``exp(-(log x - mu)**2 / 2 sigma**2) / x``  ``mu, sigma``
  ``stretched_exponential``  ``x**(beta-1) exp(-(x/scale)**beta)``       ``beta, scale``
  ``gaussian``               ``exp(-(x - mu)**2 / 2 sigma**2)``          ``mu, sigma``
  =========================  ==========================================  ==============

* ``xmin`` by minimum Kolmogorov-Smirnov distance over every distinct data value
  (an exact branch-and-bound scan: a coarse lower bound of every candidate's KS
  distance, exact distances only where the bound can beat the best so far), or fixed
  by the user (e.g. ``xmin = 1`` for ``f > <f>`` on ``f/<f>``);
* the Vuong likelihood-ratio test (normalised statistic, two-sided normal p-value)
  for non-nested pairs and the Wilks test (chi2(1)) for nested pairs; when the
  smaller model sits on the boundary of the larger one (power law as ``lam = 0`` of
  the truncated power law, exponential as ``sigma -> inf`` of the Gaussian tail,
  power law as ``sigma -> inf`` of the lognormal) a seeded parametric bootstrap of
  the ratio under the fitted smaller model (the textbook 50:50 chi-bar-square
  mixture is anti-conservative there in finite samples);
* the CSN semi-parametric bootstrap goodness-of-fit test;
* confidence intervals: exact (pivotal Gamma) for the one-parameter families,
  profile likelihood for the others;
* the weak-force exponent ``theta`` of ``P(f) ~ f**theta`` for ``f < <f>``;
* the scalar q-model of Coppersmith et al. (1996) on a lattice as a reference
  generator (its mean-field force law is ``P(v) = N**N v**(N-1) exp(-N v)/(N-1)!``).

All data are continuous, float64, strictly positive; nothing mutates its input.

Modules: :mod:`~forcenet.tails.fit` (ML fits above xmin, the xmin scan),
:mod:`~forcenet.tails.comparison` (likelihood-ratio tests),
:mod:`~forcenet.tails.gof` (bootstrap goodness of fit),
:mod:`~forcenet.tails.weak` (weak-force exponent),
:mod:`~forcenet.tails.generators` (family samples, q-model),
:mod:`~forcenet.tails.analysis` (:func:`analyze_tails`),
:mod:`~forcenet.tails.results` (result objects); the numerics of the six families are
in the private ``forcenet.tails._families``.
"""

from forcenet.tails._validate import FAMILIES, MIN_TAIL  # noqa: F401 - MIN_TAIL: constant
from forcenet.tails.analysis import analyze_tails
from forcenet.tails.comparison import (  # noqa: F401 - constants
    BOUNDARY_BOOT,
    BOUNDARY_SEED,
    NESTED,
    compare,  # deprecated alias of compare_families
    compare_families,
)
from forcenet.tails.fit import SCAN_FAMILIES, find_xmin, fit_family  # noqa: F401 - constant
from forcenet.tails.generators import q_model, sample_family
from forcenet.tails.gof import goodness_of_fit
from forcenet.tails.results import (
    GoodnessOfFit,
    LikelihoodRatio,
    TailAnalysis,
    TailFit,
    WeakForceExponent,
    XminScan,
)
from forcenet.tails.scaling import rescale_analysis, rescale_fit, rescale_params
from forcenet.tails.weak import weak_force_exponent

__all__ = [
    "FAMILIES",
    "TailFit",
    "XminScan",
    "LikelihoodRatio",
    "GoodnessOfFit",
    "WeakForceExponent",
    "TailAnalysis",
    "find_xmin",
    "fit_family",
    "compare_families",
    "goodness_of_fit",
    "weak_force_exponent",
    "analyze_tails",
    "sample_family",
    "q_model",
    "rescale_analysis",
    "rescale_fit",
    "rescale_params",
]
