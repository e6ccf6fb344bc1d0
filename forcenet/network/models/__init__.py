"""Generative "rich get richer" models, recorded so forcenet's estimators run on them.

Every model is seeded through ``rng`` and returns objects the analyses accept
unchanged:

- growing graphs (:func:`barabasi_albert`, :func:`nonlinear_preferential_attachment`,
  :func:`weighted_growth`) return a :class:`GrowthHistory`: the final graph
  (``.graph()`` for the :mod:`forcenet.network.graph` statistics), the attachment events
  (``.attachment(by)`` for :mod:`forcenet.network.attachment`) and value series over the
  growth (``.series()``);
- urns and the Yule process (:func:`yule_process`, :func:`polya_urn`,
  :func:`force_urn`) return results with their scipy reference distribution, a
  goodness-of-fit test and a :class:`ValueSeries`.

A :class:`ValueSeries` (values of a fixed set of items over a loading parameter)
is what :mod:`forcenet.network.comparison` measures growth slopes and heterogeneity on; a
trajectory gives one with :meth:`ValueSeries.from_trajectory` (forces of the
contacts that persist throughout, against the pressure).

Modules: :mod:`~forcenet.network.models.values` (:class:`ValueSeries`),
:mod:`~forcenet.network.models.growing` (growing graphs),
:mod:`~forcenet.network.models.urns` (urns and the Yule process),
:mod:`~forcenet.network.models.gof` (goodness of fit).
"""

from forcenet.network.models.gof import ChiSquareGoodnessOfFit, chisquare_discrete
from forcenet.network.models.growing import (
    EXPONENT_RANGE,
    GrowthHistory,
    barabasi_albert,
    nonlinear_preferential_attachment,
    weighted_growth,
)
from forcenet.network.models.urns import (
    PolyaResult,
    YuleResult,
    force_urn,
    polya_urn,
    yule_process,
)
from forcenet.network.models.values import ValueSeries

__all__ = [
    "ValueSeries",
    "GrowthHistory",
    "EXPONENT_RANGE",
    "barabasi_albert",
    "nonlinear_preferential_attachment",
    "weighted_growth",
    "ChiSquareGoodnessOfFit",
    "chisquare_discrete",
    "YuleResult",
    "yule_process",
    "PolyaResult",
    "polya_urn",
    "force_urn",
]


_RENAMED = {
    "nonlinear_pa": "nonlinear_preferential_attachment",
    "ALPHA_RANGE": "EXPONENT_RANGE",
    "GoFResult": "ChiSquareGoodnessOfFit",
}


def __getattr__(name):
    """Old names, still importable with a DeprecationWarning."""
    if name in _RENAMED:
        import warnings

        new = _RENAMED[name]
        warnings.warn(
            f"forcenet.network.models.{name} is deprecated; use {new}",
            DeprecationWarning,
            stacklevel=2,
        )
        return globals()[new]
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
