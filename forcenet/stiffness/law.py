"""Contact law of the stiffness matrix and rattler removal."""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass

import numpy as np

from forcenet.core.contacts import ContactSet, prune_rattlers
from forcenet.core.snapshot import Snapshot
from forcenet.errors import InputError

#: The three cell (strain / stress) components, in the order the solver uses them.
CELL_COMPONENTS = ("xx", "yy", "xy")
# Keys under which engines store the contact-law parameters in metadata["params"].
_E_KEYS = ("E", "youngs_modulus", "young")
_RATIO_KEYS = ("kt_ratio", "kt_kn", "kt_over_kn", "stiffness_ratio")
_MU_KEYS = ("mu", "friction")
_LAW_KEYS = ("contact_law", "contact_model")
_NU_KEYS = ("poisson", "poisson_ratio", "nu")
#: Contact laws the stiffness matrix knows (``sims.dem.engine.DEMParams.contact_law``).
CONTACT_MODELS = ("linear", "hertz_mindlin")


# ---------------------------------------------------------------------------------
# contact law
# ---------------------------------------------------------------------------------
@dataclass(frozen=True)
class ContactLaw:
    """Contact law of the stiffness matrix: the paper's linear springs or Hertz-Mindlin.

    Parameters
    ----------
    E : float, Pa (N/m^2)
        Linear law: stiffness parameter, ``kn = E * 2 r_i r_j / (r_i + r_j)`` (N/m).
        Hertz-Mindlin: Young's modulus.
    kt_ratio : float, dimensionless
        Linear law: ``kt = kt_ratio * kn``, >= 0 (not used by Hertz-Mindlin).
    mu : float, dimensionless
        Coulomb friction coefficient, >= 0.
    lever : {"contact", "radius"}
        Lever arm of the tangential force about a centre: the distance to the contact
        point ``r - overlap / 2`` (default; the DEM engine's and YADE's choice, which
        keeps the Love-Weber stress symmetric at equilibrium) or the radius ``r``.
    model : {"linear", "hertz_mindlin"}
        ``"hertz_mindlin"``: Hertz normal force of spheres ``fn = 4/3 E* a overlap``
        with ``a = sqrt(R* overlap)``, tangent normal stiffness ``dfn/d overlap =
        2 E* a``, Mindlin's no-slip tangential stiffness ``kt = 8 G* a`` at the current
        overlap (the DEM engine's law, docs/contact-laws.md).
    poisson : float, dimensionless
        Poisson's ratio of the Hertz-Mindlin law, in (-1, 0.5).

    Examples
    --------
    >>> law = ContactLaw(E=7e10, mu=0.5, model="hertz_mindlin", poisson=0.25)
    >>> kn = law.normal_stiffness(1e-3, 1e-3, 1e-6)
    >>> bool(abs(kn - 1.5 * law.normal_force(1e-3, 1e-3, 1e-6) / 1e-6) < 1e-9 * kn)
    True
    """

    E: float
    kt_ratio: float = 1.0
    mu: float = 0.5
    lever: str = "contact"
    model: str = "linear"
    poisson: float = 0.3

    def __post_init__(self):
        for name in ("E", "kt_ratio", "mu"):
            v = getattr(self, name)
            try:
                fv = float(v)
            except (TypeError, ValueError):
                raise InputError(f"contact law {name} must be a number, got {v!r}") from None
            object.__setattr__(self, name, fv)
        if not (math.isfinite(self.E) and self.E > 0):
            raise InputError(f"contact law E must be > 0 Pa, got {self.E!r}")
        if not (math.isfinite(self.kt_ratio) and self.kt_ratio >= 0):
            raise InputError(f"kt_ratio must be >= 0, got {self.kt_ratio!r}")
        if not (math.isfinite(self.mu) and self.mu >= 0):
            raise InputError(f"mu must be >= 0, got {self.mu!r}")
        if self.lever not in ("radius", "contact"):
            raise InputError(f"lever must be 'radius' or 'contact', got {self.lever!r}")
        if self.model not in CONTACT_MODELS:
            raise InputError(
                f"contact law must be one of {list(CONTACT_MODELS)}, got {self.model!r}"
            )
        try:
            nu = float(self.poisson)
        except (TypeError, ValueError):
            raise InputError(f"poisson must be a number, got {self.poisson!r}") from None
        if self.hertz and not (-1.0 < nu < 0.5):
            raise InputError(f"poisson must lie in (-1, 0.5), got {self.poisson!r}")
        object.__setattr__(self, "poisson", nu)

    @property
    def hertz(self) -> bool:
        """Whether this is the Hertz-Mindlin law."""
        return self.model == "hertz_mindlin"

    @property
    def has_tangential(self) -> bool:
        """Whether contacts have a tangential stiffness (Hertz-Mindlin always does)."""
        return self.hertz or self.kt_ratio > 0

    @property
    def hertz_moduli(self) -> tuple[float, float]:
        """``(E*, G*)`` (Pa) of two identical spheres: ``E / (2 (1 - nu^2))``,
        ``G / (2 (2 - nu))`` with ``G = E / (2 (1 + nu))``."""
        nu = self.poisson
        return self.E / (2.0 * (1.0 - nu * nu)), self.E / (4.0 * (2.0 - nu) * (1.0 + nu))

    def kn(self, ri, rj) -> np.ndarray:
        """Normal stiffness (N/m) of linear contacts between radii ``ri`` and ``rj`` (m).

        Parameters
        ----------
        ri, rj : float or array_like of float, m
            Radii of the two discs of each contact (broadcast together).

        Returns
        -------
        ndarray of float64, broadcast shape of ``ri`` and ``rj``, N/m
            ``kn = E * 2 ri rj / (ri + rj)``.

        Raises
        ------
        InputError
            The law is Hertz-Mindlin, whose stiffness depends on the overlap (use
            :meth:`normal_stiffness`).
        """
        if self.hertz:
            raise InputError(
                "kn(ri, rj) is the linear law's; the Hertz-Mindlin stiffness depends on "
                "the overlap: use normal_stiffness(ri, rj, overlap)"
            )
        ri = np.asarray(ri, dtype=np.float64)
        rj = np.asarray(rj, dtype=np.float64)
        return self.E * 2.0 * ri * rj / (ri + rj)

    def _contact_radius(self, ri, rj, overlap):
        ri = np.asarray(ri, dtype=np.float64)
        rj = np.asarray(rj, dtype=np.float64)
        ov = np.maximum(np.asarray(overlap, dtype=np.float64), 0.0)
        return np.sqrt(ri * rj / (ri + rj) * ov)  # Hertz: a = sqrt(R* overlap)

    def normal_force(self, ri, rj, overlap) -> np.ndarray:
        """Elastic normal force (N) at ``overlap`` (m) of radii ``ri``, ``rj`` (m).

        Parameters
        ----------
        ri, rj : float or array_like of float, m
            Radii of the two discs of each contact.
        overlap : float or array_like of float, m
            Overlap of each contact (Hertz: negative overlaps count as 0 in the
            contact radius).

        Returns
        -------
        ndarray of float64, broadcast shape of the inputs, N
            ``kn overlap`` (linear) or ``4/3 E* sqrt(R* overlap) overlap`` (Hertz).
        """
        if self.hertz:
            estar, _ = self.hertz_moduli
            return 4.0 / 3.0 * estar * self._contact_radius(ri, rj, overlap) * np.asarray(overlap)
        return self.kn(ri, rj) * np.asarray(overlap, dtype=np.float64)

    def normal_stiffness(self, ri, rj, overlap) -> np.ndarray:
        """Tangent normal stiffness ``dfn / d overlap`` (N/m): ``kn`` (linear) or
        ``2 E* sqrt(R* overlap)`` (Hertz).

        Parameters
        ----------
        ri, rj : float or array_like of float, m
            Radii of the two discs of each contact.
        overlap : float or array_like of float, m
            Overlap of each contact (not used by the linear law; Hertz clips it at 0).

        Returns
        -------
        ndarray of float64, broadcast shape of the inputs, N/m
            The tangent normal stiffness of each contact.
        """
        if self.hertz:
            estar, _ = self.hertz_moduli
            return 2.0 * estar * self._contact_radius(ri, rj, overlap)
        return self.kn(ri, rj)

    def tangential_stiffness(self, ri, rj, overlap) -> np.ndarray:
        """Tangential stiffness (N/m): ``kt_ratio kn`` (linear) or Mindlin's
        ``8 G* sqrt(R* overlap)`` at the current overlap.

        Parameters
        ----------
        ri, rj : float or array_like of float, m
            Radii of the two discs of each contact.
        overlap : float or array_like of float, m
            Overlap of each contact (not used by the linear law; Hertz clips it at 0).

        Returns
        -------
        ndarray of float64, broadcast shape of the inputs, N/m
            The no-slip tangential stiffness of each contact.
        """
        if self.hertz:
            _, gstar = self.hertz_moduli
            return 8.0 * gstar * self._contact_radius(ri, rj, overlap)
        return self.kt_ratio * self.kn(ri, rj)

    def to_dict(self) -> dict:
        """The law as a JSON-ready dict.

        Returns
        -------
        dict
            ``E`` (Pa), ``kt_ratio``, ``mu`` and ``lever``; for Hertz-Mindlin also
            ``model`` and ``poisson`` (the linear law's dict omits them).
        """
        d = {"E": self.E, "kt_ratio": self.kt_ratio, "mu": self.mu, "lever": self.lever}
        if self.hertz:  # linear output unchanged
            d.update(model=self.model, poisson=self.poisson)
        return d


def _first(params, keys):
    for k in keys:
        if k in params and params[k] is not None:
            return params[k]
    return None


def contact_law(
    snapshot: Snapshot | None = None,
    *,
    E=None,
    kt_ratio=None,
    mu=None,
    lever=None,
    model=None,
    poisson=None,
) -> ContactLaw:
    """The contact law of a snapshot: its ``metadata["params"]``, else the arguments.

    Values stored in the snapshot take precedence; an argument fills in what is
    missing. The law is ``params["contact_law"]`` (the DEM engine's key; absent:
    linear) with ``params["poisson"]`` for Hertz-Mindlin.

    Parameters
    ----------
    snapshot : Snapshot, optional
        Its ``metadata["params"]`` is searched for ``E`` (or ``youngs_modulus``,
        ``young``), ``kt_ratio`` (or ``kt_kn``, ``kt_over_kn``, ``stiffness_ratio``),
        ``mu`` (or ``friction``), ``lever``, ``contact_law`` (or ``contact_model``) and,
        only when a contact law is named, ``poisson`` (or ``poisson_ratio``, ``nu``).
    E : float, optional, Pa
        Stiffness parameter / Young's modulus if the snapshot has none.
    kt_ratio : float, optional, dimensionless
        ``kt / kn`` of the linear law (default 1).
    mu : float, optional, dimensionless
        Friction coefficient (default 0.5).
    lever : {"contact", "radius"}, optional
        Lever arm of the tangential force (default ``"contact"``).
    model : {"linear", "hertz_mindlin"}, optional
        Contact law (default ``"linear"``).
    poisson : float, optional, dimensionless
        Poisson's ratio of the Hertz-Mindlin law (default 0.3).

    Returns
    -------
    ContactLaw

    Raises
    ------
    InputError
        E is neither in the snapshot nor given, or a value is invalid for
        :class:`ContactLaw` (e.g. E <= 0, an unknown law, poisson outside (-1, 0.5)
        for Hertz-Mindlin).
    """
    params = {}
    if snapshot is not None:
        params = dict(snapshot.metadata.get("params", {}) or {})
    vals = {
        "E": _first(params, _E_KEYS),
        "kt_ratio": _first(params, _RATIO_KEYS),
        "mu": _first(params, _MU_KEYS),
        "lever": params.get("lever"),
        "model": _first(params, _LAW_KEYS),
        # other codes' linear laws reuse the name (YADE's FrictMat: a stiffness ratio)
        "poisson": _first(params, _NU_KEYS) if _first(params, _LAW_KEYS) else None,
    }
    args = (("E", E), ("kt_ratio", kt_ratio), ("mu", mu), ("lever", lever))
    for name, arg in args + (("model", model), ("poisson", poisson)):
        if vals[name] is None:
            vals[name] = arg
    if vals["E"] is None:
        raise InputError(
            "no contact stiffness: snapshot.metadata['params'] has no 'E' and no E= was given"
        )
    defaults = {"kt_ratio": 1.0, "mu": 0.5, "lever": "contact", "model": "linear", "poisson": 0.3}
    return ContactLaw(
        **{k: (defaults[k] if v is None and k in defaults else v) for k, v in vals.items()}
    )


# ---------------------------------------------------------------------------------
# rattlers
# ---------------------------------------------------------------------------------
def find_rattlers(contacts: ContactSet, n_particles: int, min_contacts: int = 2):
    """Deprecated: ``forcenet.core.prune_rattlers(c.i, c.j, n, m, keep=c.fn > 0)``.

    forcenet has one rattler rule: :func:`forcenet.core.prune_rattlers` on arrays, and
    :func:`forcenet.network.rattlers` on a Snapshot or graph (threshold from the friction).

    Parameters
    ----------
    contacts : ContactSet
        The contacts; only those with ``fn > 0`` bear force.
    n_particles : int
        Number of discs N.
    min_contacts : int
        A disc with fewer force-bearing contacts (among non-rattlers) is a rattler.

    Returns
    -------
    rattler : (N,) ndarray of bool
    active_contact : (M,) ndarray of bool
        Contacts with ``fn > 0`` between two non-rattlers.
    """
    warnings.warn(
        "forcenet.stiffness.find_rattlers is deprecated; use forcenet.core.prune_rattlers"
        "(c.i, c.j, n, min_contacts, keep=c.fn > 0)",
        DeprecationWarning,
        stacklevel=2,
    )
    return prune_rattlers(contacts.i, contacts.j, n_particles, min_contacts, keep=contacts.fn > 0)
