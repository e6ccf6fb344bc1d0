"""Preferential growth predicted from a jammed state and the linear response.

The paper's Eq. 4 and Eq. 6 slopes are regressions of a force increment on the
reference forces. If a packing deforms elastically (no contact forms, the sliding
contacts stay on the Coulomb cone), both are fixed by the forces of the packing where
the loading started and the incremental response of the contact network: the
reference forces are the starting forces plus the response integrated along the
loading path, and the test increment is the response at the reference. This module
integrates :func:`~forcenet.stiffness.incremental_response` along a stress path
(piecewise linear, the geometry, the tangential springs and the sliding set updated
after every sub-step) and runs the same regressions the DEM tests run
(:func:`forcenet.growth.hydrostatic_growth`, :func:`forcenet.growth.deviatoric_growth`)
on the predicted states, so predicted and simulated slopes are one statistic of two
sets of forces.

What it cannot contain: contacts that form along the path (the linear response keeps
the contact set of the start, minus those that open), rearrangements and dynamic
relaxation. :class:`ResponsePath` counts the contacts lost; compare the contact
numbers of the predicted and simulated states for the ones formed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from forcenet._results import Result as _Result
from forcenet.core.contacts import prune_rattlers
from forcenet.core.snapshot import Snapshot
from forcenet.errors import DegenerateDataError, InputError
from forcenet.stiffness.law import contact_law
from forcenet.stiffness.response import incremental_response

__all__ = [
    "ResponsePath",
    "integrate_response",
    "Mobilisation",
    "mobilisation",
    "GrowthPrediction",
    "predict_growth",
]


def _stress_vector(x, where: str) -> np.ndarray:
    """``(sigma_xx, sigma_yy, sigma_xy)`` of a Snapshot (measured stress) or a stress."""
    if isinstance(x, Snapshot):
        s = np.asarray(x.stress, dtype=float)
        return np.array([s[0, 0], s[1, 1], 0.5 * (s[0, 1] + s[1, 0])])
    a = np.asarray(x, dtype=float)
    if a.shape == (2, 2):
        return np.array([a[0, 0], a[1, 1], 0.5 * (a[0, 1] + a[1, 0])])
    if a.shape == (2,):
        return np.array([a[0], a[1], 0.0])
    if a.shape == (3,):
        return a.copy()
    raise InputError(
        f"{where}: a waypoint must be a Snapshot, (sxx, syy), (sxx, syy, sxy) or a (2, 2) "
        f"stress in N/m, got shape {a.shape}"
    )


# ---------------------------------------------------------------------------------
# integration along a stress path
# ---------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class ResponsePath(_Result):
    """Linear response integrated along a stress path.

    Attributes
    ----------
    states : list of Snapshot
        ``states[0]`` is the start, ``states[k]`` the predicted packing at waypoint k
        (forces, geometry, cell and the linearised stress moved by the response).
    targets : (K + 1, 3) ndarray of float64, N/m
        ``(sigma_xx, sigma_yy, sigma_xy)`` of the start and of every waypoint.
    n_steps : (K,) ndarray of int
        Sub-steps (one linear solve each) of every leg.
    n_solves : int
        Total linear solves.
    n_not_converged : int
        Sub-steps whose sliding/opening iterations did not reach a consistent set.
    n_opened : int
        Contacts that opened (force released onto the network) along the path.
    n_contacts : (K + 1,) ndarray of int
        Contacts of every state.
    n_sliding : (K,) ndarray of int
        Sliding contacts in the last sub-step of every leg.
    max_residual : float
        Largest relative residual of the linear systems.
    rel_step : float
        Bound on every sub-step, ``|d sigma_ab| <= rel_step * p``.
    """

    states: list = field(repr=False, metadata={"data": True})
    targets: np.ndarray
    n_steps: np.ndarray
    n_solves: int
    n_not_converged: int
    n_opened: int
    n_contacts: np.ndarray
    n_sliding: np.ndarray
    max_residual: float
    rel_step: float

    def summary(self) -> str:
        """A short text summary (the path, the solves, what was lost).

        Returns
        -------
        str
            Human-readable text, one line or a few.
        """
        t = self.targets
        p0 = 0.5 * (t[0, 0] + t[0, 1])
        p1 = 0.5 * (t[-1, 0] + t[-1, 1])
        return (
            f"linear response integrated over {len(t) - 1} legs (p {p0:.4g} -> {p1:.4g} N/m), "
            f"{self.n_solves} solves (sub-steps <= {self.rel_step:g} p), "
            f"{self.n_not_converged} not converged; contacts {self.n_contacts[0]} -> "
            f"{self.n_contacts[-1]} ({self.n_opened} opened), max residual "
            f"{self.max_residual:.2e}"
        )


def integrate_response(
    snapshot: Snapshot,
    path,
    *,
    rel_step: float = 0.05,
    params=None,
    max_substeps: int = 10_000,
    **response_kw,
) -> ResponsePath:
    """Integrate the linear response of a packing along a stress path.

    Each leg, from the stress of the current state to the next waypoint, is split into
    sub-steps: each is the remaining increment divided by
    ``ceil(max |d sigma_ab| / (rel_step p))`` with ``p`` the current mean stress
    (geometric steps along a compression); every sub-step is one
    :func:`~forcenet.stiffness.incremental_response` on the state the previous one
    predicted, so the geometry, the tangential springs, the sliding set and the
    contacts that opened follow the path.

    Parameters
    ----------
    snapshot : Snapshot
        Static packing where the path starts (its measured stress is the start).
    path : sequence
        Waypoints: Snapshots (their measured stress is the target, e.g. the later
        frames of a DEM trajectory), ``(sxx, syy)``, ``(sxx, syy, sxy)`` or (2, 2)
        stresses in N/m, compression positive.
    rel_step : float
        Sub-step bound relative to the mean stress, in (0, 1].
    params : dict, optional
        Entries replacing those of ``snapshot.metadata["params"]`` (e.g.
        ``{"mu": 0.0}`` or ``{"kt_ratio": 0.01}``: the response of another contact law
        from the same forces).
    max_substeps : int
        Cap on the sub-steps of one leg.
    **response_kw
        Passed to :func:`~forcenet.stiffness.incremental_response`.

    Returns
    -------
    ResponsePath

    Raises
    ------
    InputError
        An empty path, a malformed waypoint, ``rel_step`` outside (0, 1] or a start
        with ``p <= 0``.
    DegenerateDataError
        A leg needs more than ``max_substeps`` sub-steps, or the network collapses
        (from :func:`~forcenet.stiffness.incremental_response`).

    Examples
    --------
    >>> from forcenet.stiffness import hexagonal_lattice
    >>> s = hexagonal_lattice(4, 4, radius=1e-3, pressure=200.0, E=1e9)
    >>> r = integrate_response(s, [(210.0, 210.0)], E=1e9, kt_ratio=1.0, mu=0.5)
    >>> int(r.n_solves), round(float(r.states[-1].stress[0, 0]), 6)
    (1, 210.0)
    """
    if not (isinstance(rel_step, (int, float)) and 0 < rel_step <= 1):
        raise InputError(f"rel_step must be a number in (0, 1], got {rel_step!r}")
    path = list(path)
    if not path:
        raise InputError("path must hold at least one waypoint, got an empty sequence")
    cur = snapshot
    if params:
        meta = dict(snapshot.metadata)
        meta["params"] = {**dict(meta.get("params", {}) or {}), **dict(params)}
        cur = snapshot.with_(metadata=meta)
    targets = [_stress_vector(cur, "start")]
    targets += [_stress_vector(w, f"waypoint {k + 1}") for k, w in enumerate(path)]
    states = [cur]
    n_steps, n_sliding = [], []
    n_solves = n_nc = n_open = 0
    max_res = 0.0
    for goal in targets[1:]:
        n = 0
        last = None
        while True:
            # a sub-step of at most rel_step times the current p, aimed at the waypoint
            # from where the last one actually arrived (geometric steps on a compression)
            s_now = _stress_vector(cur, "state")
            p = 0.5 * (s_now[0] + s_now[1])
            if not p > 0:
                raise InputError(f"the mean stress must be > 0 N/m along the path, got {p!r}")
            left = int(math.ceil(float(np.abs(goal - s_now).max()) / (rel_step * p)))
            if left == 0:  # already there (a waypoint equal to the current stress)
                break
            last = incremental_response(cur, tuple((goal - s_now) / max(left, 1)), **response_kw)
            cur = last.predicted
            n += 1
            n_solves += 1
            n_nc += int(not last.converged)
            n_open += int(last.n_opening)
            max_res = max(max_res, float(last.residual))
            if left <= 1:
                break
            if n >= max_substeps:
                raise DegenerateDataError(
                    f"the response did not reach the waypoint {goal.tolist()} N/m within "
                    f"{max_substeps} sub-steps (now at {s_now.tolist()})"
                )
        n_steps.append(n)
        n_sliding.append(
            int(last.n_sliding) if last is not None else (n_sliding[-1] if n_sliding else 0)
        )
        states.append(cur)
    return ResponsePath(
        states=states,
        targets=np.array(targets),
        n_steps=np.array(n_steps, dtype=int),
        n_solves=n_solves,
        n_not_converged=n_nc,
        n_opened=n_open,
        n_contacts=np.array([len(s.contacts.fn) for s in states], dtype=int),
        n_sliding=np.array(n_sliding, dtype=int),
        max_residual=max_res,
        rel_step=float(rel_step),
    )


# ---------------------------------------------------------------------------------
# state of a packing: coordination, force spread, friction mobilisation
# ---------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class Mobilisation(_Result):
    """Coordination, force spread and friction mobilisation of one packing.

    Attributes
    ----------
    z : float
        Mean coordination number of the non-rattlers, ``2 M_active / N_active``
        (rattlers removed iteratively with ``min_contacts`` = 2 with friction, 3
        without).
    n_active, n_contacts : int
        Non-rattler discs and their force-bearing contacts.
    force_cv : float
        Coefficient of variation of ``|f|`` over those contacts (std / mean).
    mu : float
        Friction coefficient of the contact law.
    quantiles : tuple of float
        The quantile levels of ``mobilised``.
    mobilised : tuple of float
        Quantiles of ``m = |ft| / (mu fn)`` (NaN when ``mu = 0``).
    mean_mobilised : float
        Mean of ``m`` (NaN when ``mu = 0``).
    at_limit : float
        Share of the contacts at the Coulomb limit, ``|ft| >= mu fn (1 - slide_tol)``
        (NaN when ``mu = 0``).
    mean_ft_over_fn : float
        Mean ``|ft| / fn`` (defined for every mu).
    """

    z: float
    n_active: int
    n_contacts: int
    force_cv: float
    mu: float
    quantiles: tuple
    mobilised: tuple
    mean_mobilised: float
    at_limit: float
    mean_ft_over_fn: float

    def summary(self) -> str:
        """A one-line summary.

        Returns
        -------
        str
            Human-readable text.
        """
        q = ", ".join(f"q{100 * a:g} {v:.3g}" for a, v in zip(self.quantiles, self.mobilised))
        return (
            f"z = {self.z:.4g} ({self.n_active} discs, {self.n_contacts} contacts), force CV "
            f"{self.force_cv:.4g}; |ft|/(mu fn) mean {self.mean_mobilised:.3g} ({q}), "
            f"{100 * self.at_limit:.3g}% at the Coulomb limit (mu = {self.mu:g})"
        )


def mobilisation(
    snapshot: Snapshot, *, mu=None, quantiles=(0.5, 0.9, 0.99), slide_tol: float = 1e-6
) -> Mobilisation:
    """Coordination number, force CV and the mobilisation ``|ft| / (mu fn)`` of a packing.

    Parameters
    ----------
    snapshot : Snapshot
    mu : float, optional
        Friction coefficient; default that of ``snapshot.metadata["params"]``
        (:func:`~forcenet.stiffness.contact_law`), else 0.5.
    quantiles : sequence of float
        Quantile levels in [0, 1] of the mobilisation.
    slide_tol : float
        Relative tolerance of the Coulomb-limit test (that of
        :func:`~forcenet.stiffness.assemble_stiffness`).

    Returns
    -------
    Mobilisation

    Raises
    ------
    InputError
        A quantile outside [0, 1], ``mu < 0``, or no force-bearing contact between
        non-rattlers.

    Examples
    --------
    >>> from forcenet.stiffness import hexagonal_lattice
    >>> m = mobilisation(hexagonal_lattice(4, 4, radius=1e-3, pressure=200.0, E=1e9))
    >>> round(m.z, 6), round(m.force_cv, 6), m.at_limit
    (6.0, 0.0, 0.0)
    """
    qs = tuple(float(a) for a in quantiles)
    if any(not 0 <= a <= 1 for a in qs):
        raise InputError(f"quantiles must lie in [0, 1], got {quantiles!r}")
    if mu is None:
        params = dict(snapshot.metadata.get("params", {}) or {})
        mu = contact_law(snapshot, E=params.get("E", 1.0)).mu
    mu = float(mu)
    if not mu >= 0:
        raise InputError(f"mu must be >= 0, got {mu!r}")
    c = snapshot.contacts
    rattler, active = prune_rattlers(
        c.i, c.j, len(snapshot.radii), 2 if mu > 0 else 3, keep=c.fn > 0
    )
    n_active = int((~rattler).sum())
    m_active = int(active.sum())
    if m_active == 0:
        raise InputError("the packing has no force-bearing contact between non-rattlers")
    fn = np.asarray(c.fn, dtype=float)[active]
    ft = np.abs(np.asarray(c.ft, dtype=float)[active])
    f = c.magnitude("total")[active]
    nan = float("nan")
    if mu > 0:
        m = ft / (mu * fn)
        mob = tuple(float(v) for v in np.quantile(m, qs))
        mean_m = float(m.mean())
        at = float(np.mean(ft >= mu * fn * (1 - slide_tol)))
    else:
        mob, mean_m, at = tuple(nan for _ in qs), nan, nan
    return Mobilisation(
        z=2.0 * m_active / n_active,
        n_active=n_active,
        n_contacts=m_active,
        force_cv=float(f.std() / f.mean()),
        mu=mu,
        quantiles=qs,
        mobilised=mob,
        mean_mobilised=mean_m,
        at_limit=at,
        mean_ft_over_fn=float(np.mean(ft / fn)),
    )


# ---------------------------------------------------------------------------------
# the Eq. 4 / Eq. 6 slopes of the predicted states
# ---------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class GrowthPrediction(_Result):
    """Eq. 4 and Eq. 6 slopes of the states the integrated linear response predicts.

    Attributes
    ----------
    slopes : dict
        ``"eq4"``, ``"eq6_x"``, ``"eq6_y"`` (those requested) -> dict with ``slope``,
        ``se`` (HC3) and ``ci``, from the same regressions the DEM tests run.
    eq4 : GrowthResult or None
        :func:`forcenet.growth.hydrostatic_growth` of the predicted states.
    eq6 : DeviatoricResult or None
        :func:`forcenet.growth.deviatoric_growth` of the predicted states.
    eq4_states, eq6_states : (int, int) or None
        Waypoint indices (0 = start) of the two states of each test.
    path : ResponsePath
    """

    slopes: dict
    eq4: object = field(repr=False)
    eq6: object = field(repr=False)
    eq4_states: tuple | None
    eq6_states: tuple | None
    path: ResponsePath = field(repr=False)

    def summary(self) -> str:
        """The predicted slopes, one line each, and the path.

        Returns
        -------
        str
            Human-readable text.
        """
        lines = ["preferential growth predicted by the integrated linear response:"]
        for k, v in self.slopes.items():
            lo, hi = v["ci"]
            lines.append(f"  {k}: {v['slope']:.4f} [{lo:.4f}, {hi:.4f}] (HC3)")
        lines.append("  " + self.path.summary())
        return "\n".join(lines)


def _slope(fit) -> dict:
    return {"slope": float(fit.slope), "se": float(fit.se), "ci": [float(v) for v in fit.ci]}


def _check_pair(pair, n_states: int, name: str):
    if pair is None:
        return None
    try:
        a, b = (int(v) for v in pair)
    except (TypeError, ValueError):
        raise InputError(f"{name} must be a pair of waypoint indices, got {pair!r}") from None
    if not (0 <= a < b < n_states):
        raise InputError(
            f"{name} = {pair!r}: expected 0 <= ref < cur <= {n_states - 1} (0 = the start)"
        )
    return a, b


def predict_growth(
    snapshot: Snapshot,
    path,
    *,
    eq4=None,
    eq6=None,
    rel_step: float = 0.05,
    alpha: float = 0.05,
    params=None,
    **response_kw,
) -> GrowthPrediction:
    """Predict the Eq. 4 / Eq. 6 slopes from a packing and its linear response.

    The response is integrated along ``path`` (:func:`integrate_response`); the
    regressions of :func:`forcenet.growth.hydrostatic_growth` (``eq4``) and
    :func:`forcenet.growth.deviatoric_growth` (``eq6``) then run on the predicted
    states, exactly as on two DEM frames.

    Parameters
    ----------
    snapshot : Snapshot
        Where the loading starts (e.g. the jammed state).
    path : sequence
        Waypoints, see :func:`integrate_response`. With ``snapshot = t[0]`` and
        ``path = t[1:]`` of a trajectory ``t``, waypoint k is frame k.
    eq4, eq6 : (int, int), optional
        Reference and later waypoint (0 = the start) of each test.
    rel_step, params, **response_kw
        See :func:`integrate_response`.
    alpha : float
        1 - confidence level of the slopes' intervals.

    Returns
    -------
    GrowthPrediction

    Raises
    ------
    InputError
        Neither test requested, or a waypoint index out of range.

    Examples
    --------
    A square lattice pre-stressed to sigma = (100, 300) N/m carries f = 100 d and 300 d
    (d the diameter) on its two contact families, and a hydrostatic dp adds dp d to
    both, so the Eq. 4 slope is ``p (100 + 300) / (100^2 + 300^2) = 0.8``:

    >>> from forcenet.stiffness import square_lattice
    >>> s = square_lattice(4, 4, radius=1e-3, sigma=(100.0, 300.0), E=1e12)
    >>> g = predict_growth(s, [(110.0, 310.0)], eq4=(0, 1))
    >>> round(g.slopes["eq4"]["slope"], 4)
    0.8
    """
    from forcenet.growth import deviatoric_growth, hydrostatic_growth

    if eq4 is None and eq6 is None:
        raise InputError("predict_growth: give eq4=(ref, cur), eq6=(ref, cur) or both")
    n_states = len(list(path)) + 1
    eq4 = _check_pair(eq4, n_states, "eq4")
    eq6 = _check_pair(eq6, n_states, "eq6")
    rp = integrate_response(snapshot, path, rel_step=rel_step, params=params, **response_kw)
    st = rp.states
    slopes = {}
    r4 = r6 = None
    if eq4 is not None:
        r4 = hydrostatic_growth(st[eq4[0]], st[eq4[1]], alpha=alpha)
        slopes["eq4"] = _slope(r4.fit)
    if eq6 is not None:
        r6 = deviatoric_growth(st[eq6[0]], st[eq6[1]], alpha=alpha)
        for axis, d in zip("xy", r6.directions):
            slopes[f"eq6_{axis}"] = _slope(d.fit)
    return GrowthPrediction(slopes=slopes, eq4=r4, eq6=r6, eq4_states=eq4, eq6_states=eq6, path=rp)
