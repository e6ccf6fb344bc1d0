"""Growth tests over a whole trajectory: the Eq. 5 collapse and growth along a path.

- :func:`collapse` / :class:`CollapseResult` - Eq. 5, ``f(p) = f0 p / p0``: every
  selected state against one reference state, per-state ratios and a pooled slope
  with contact-clustered errors.
- :func:`growth_path` / :class:`GrowthPathResult` - the Eq. 4 / Eq. 6 slopes for every
  consecutive pair of states, with the shares of sliding contacts and contact changes.

Both are built on ``_TrajectoryAnalysis``, a prepare / per-frame / conclude template
that reads each frame once, in order. The two-state tests they reuse live in
:mod:`forcenet.growth.twostate`, the statistics in :mod:`forcenet.growth.regression`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, fields

import numpy as np
from scipy import stats

from forcenet._deprecate import renamed_parameter
from forcenet.core.matching import check_same_system, match_contacts
from forcenet.core.snapshot import Snapshot
from forcenet.errors import DegenerateDataError, InputError
from forcenet.growth._common import (
    _angle_label,
    _check_alpha,
    _check_which,
    _ci_text,
    _data,
    _frame_for,
    _pairs,
    _pct,
    _Result,
    _verdict,
)
from forcenet.growth.regression import SlopeFit, fit_proportional
from forcenet.growth.twostate import hydrostatic_growth
from forcenet.growth.weighted import WeightedCollapseFit, fit_collapse_weighted

__all__ = [
    "CollapseState",
    "CollapseResult",
    "PathPoint",
    "GrowthPathResult",
    "collapse",
    "growth_path",
]


# ---------------------------------------------------------------------------------------
# Trajectory analyses: prepare / per-frame / conclude
def _frames(traj) -> Sequence:
    if isinstance(traj, Snapshot):
        raise InputError("expected a sequence of Snapshots (a trajectory), got one Snapshot")
    try:
        n = len(traj)
    except TypeError:
        traj = list(traj)
        n = len(traj)
    if n < 2:
        raise DegenerateDataError(f"a trajectory analysis needs >= 2 states, got {n}")
    return traj


def _indices(n: int, start, stop, step) -> list[int]:
    idx = list(range(n))[slice(start, stop, step)]
    if len(idx) < 2:
        raise DegenerateDataError(
            f"frame selection start={start}, stop={stop}, step={step} of {n} frames leaves "
            f"{len(idx)} state(s); need >= 2"
        )
    return idx


class _TrajectoryAnalysis:
    """Template of every analysis over a trajectory (after MDAnalysis' AnalysisBase):
    ``_prepare(first)``, ``_per_frame(index, snapshot)``, ``_conclude() -> result``.
    Frames are read once each, in order, so lazy trajectories stay lazy."""

    def run(self, traj, indices):
        first = None
        for k in indices:
            s = traj[k]
            if first is None:
                first = s
                self._prepare(k, s)
            else:
                check_same_system(first, s)
                self._per_frame(k, s)
        return self._conclude()

    def _prepare(self, index, snapshot):  # pragma: no cover - interface
        raise NotImplementedError

    def _per_frame(self, index, snapshot):  # pragma: no cover - interface
        raise NotImplementedError

    def _conclude(self):  # pragma: no cover - interface
        raise NotImplementedError


# ---------------------------------------------------------------------------------------
# Eq. 5: collapse over a sequence of states
@dataclass(frozen=True)
class CollapseState(_Result):
    """One state of the Eq. 5 collapse against the reference.

    ``ratio = (f / f0) / (p / p0)`` for the contacts persisting from the reference
    (``f0 > 0``): Eq. 5 predicts 1 for every contact.

    Attributes
    ----------
    index, step : int
        Frame index in the trajectory and simulation step of the state.
    p : float, N/m
        Measured pressure of the state.
    p_ratio : float
        ``p / p0``, dimensionless.
    n_persisting : int
        Reference contacts matched in this state.
    persisting_fraction_ref, persisting_fraction_cur : float
        Share of the reference's contacts that persist, and of this state's contacts
        that were in the reference.
    ratio_median, ratio_q25, ratio_q75 : float
        Median and quartiles of ``ratio`` over the persisting contacts with ``f0 > 0``.
    f_ratio_mean, f_ratio_se : float
        Mean of ``f / f0`` over those contacts and its standard error.
    """

    index: int
    step: int
    p: float
    p_ratio: float
    n_persisting: int
    persisting_fraction_ref: float
    persisting_fraction_cur: float
    ratio_median: float
    ratio_q25: float
    ratio_q75: float
    f_ratio_mean: float
    f_ratio_se: float


@dataclass(frozen=True)
class CollapseResult(_Result):
    """Eq. 5 collapse ``f(p) = f0 p / p0`` over a sequence of states.

    Attributes
    ----------
    test : str
        Name of the test.
    which : {"total", "normal"}
        Force magnitude used.
    ref_index, ref_step : int
        Frame index and simulation step of the reference state.
    p0 : float, N/m
        Measured reference pressure.
    n_ref_contacts : int
        Contacts of the reference state.
    states : tuple of CollapseState
        Every state except the reference, ordered by frame index.
    fit : SlopeFit
        Pooled regression of ``f / f0 - 1`` on ``p / p0 - 1`` (through (1, 1)),
        contact-clustered t interval; slope 1 predicted. Every contact's relative
        change counts alike, so weak reference contacts drive it.
    weighted : WeightedCollapseFit
        The well-conditioned headline: ``f`` on ``f0 p / p0`` through the origin over
        every persisting contact and state, contact-clustered interval
        (:func:`forcenet.growth.weighted.fit_collapse_weighted`); 1 predicted.
    persisting_fraction_min, persisting_fraction_mean : float
        Over states, of the reference contacts (the paper: about 92%).
    n_always : int
        Reference contacts persisting in every state.
    tracked_f0 : (k,) ndarray of float64, N
        Reference forces of the tracked contacts, ascending.
    tracked_p : (S,) ndarray, N/m
        Pressures of all states (reference included), sorted by frame.
    tracked_f : (k, S) ndarray, N
        Forces of ``k`` contacts that persist throughout, chosen at evenly spaced
        quantiles of f0 (the paper's inset of five selected contacts).
    prediction : float
        Slope predicted by Eq. 5 (1.0).
    verdict : str
        One sentence: is the pooled slope consistent with the prediction.
    p_ratio, f_ratio : ndarray
        The cloud: ``p / p0`` and ``f / f0`` for every persisting contact and state.
    """

    test: str
    which: str
    ref_index: int
    ref_step: int
    p0: float
    n_ref_contacts: int
    states: tuple[CollapseState, ...]
    fit: SlopeFit
    persisting_fraction_min: float
    persisting_fraction_mean: float
    n_always: int
    tracked_f0: np.ndarray
    tracked_p: np.ndarray
    tracked_f: np.ndarray
    prediction: float
    verdict: str
    p_ratio: np.ndarray = _data()
    f_ratio: np.ndarray = _data()
    weighted: WeightedCollapseFit | None = None

    def summary(self) -> str:
        """Per-state table of ``p / p0``, persisting share and ratio quartiles, the fits.

        Returns
        -------
        str
            Several lines of text ending with the pooled slope and its verdict, then the
            force-weighted headline fit (when computed) with its own verdict.
        """
        lines = [
            f"{self.test}: {len(self.states)} states against the reference (frame "
            f"{self.ref_index}, p0 = {self.p0:.6g} N/m, {self.n_ref_contacts} contacts), "
            f"{self.which} force",
            f"  persisting fraction of reference contacts: mean "
            f"{100 * self.persisting_fraction_mean:.1f}%, min "
            f"{100 * self.persisting_fraction_min:.1f}%; {self.n_always} persist throughout",
            "     p/p0   persisting   median (f/f0)/(p/p0)   IQR",
        ]
        for s in self.states:
            lines.append(
                f"  {s.p_ratio:7.4g}   {100 * s.persisting_fraction_ref:6.1f}%     "
                f"{s.ratio_median:10.4g}           [{s.ratio_q25:.4g}, "
                f"{s.ratio_q75:.4g}]"
            )
        f = self.fit
        lines.append(
            f"  pooled slope of f/f0 - 1 on p/p0 - 1 (driven by the weakest reference "
            f"contacts): {f.slope:.4g} (clustered CI {_ci_text(f.ci)}, n = {f.n}); "
            f"{self.verdict}"
        )
        if self.weighted is not None:
            lines.append("  headline: " + self.weighted.summary())
        return "\n".join(lines)


class _Collapse(_TrajectoryAnalysis):
    def __init__(self, which, alpha, n_track):
        self.which, self.alpha, self.n_track = which, alpha, n_track

    def _prepare(self, index, ref):
        p0 = ref.pressure
        if not p0 > 0:
            raise DegenerateDataError(f"reference pressure must be > 0 N/m, got {p0!r}")
        self.ref, self.ref_index, self.p0 = ref, index, p0
        self.f0 = ref.contacts.magnitude(self.which)
        self.states, self.cloud_p, self.cloud_f, self.groups = [], [], [], []
        self.always = np.ones(len(ref.contacts), bool)
        self.series = {index: (p0, self.f0)}

    def _per_frame(self, index, s):
        m = match_contacts(self.ref, s)
        f1 = np.zeros(len(self.ref.contacts))
        f1[m.ref_index] = s.contacts.magnitude(self.which)[m.cur_index]
        present = np.zeros(len(self.ref.contacts), bool)
        present[m.ref_index] = True
        self.always &= present
        self.series[index] = (s.pressure, f1)
        ri = m.ref_index[self.f0[m.ref_index] > 0]
        pr = s.pressure / self.p0
        fr = f1[ri] / self.f0[ri]
        if ri.size >= 2:
            ratio = fr / pr
            q25, med, q75 = np.percentile(ratio, [25, 50, 75])
            fmean, fse = float(fr.mean()), float(fr.std(ddof=1) / math.sqrt(fr.size))
        else:
            raise DegenerateDataError(
                f"state {index} keeps {ri.size} of the reference contacts; Eq. 5 needs >= 2"
            )
        self.states.append(
            CollapseState(
                index=index,
                step=s.step,
                p=s.pressure,
                p_ratio=pr,
                n_persisting=m.n_persisting,
                persisting_fraction_ref=m.persisting_fraction_ref,
                persisting_fraction_cur=m.persisting_fraction_cur,
                ratio_median=float(med),
                ratio_q25=float(q25),
                ratio_q75=float(q75),
                f_ratio_mean=fmean,
                f_ratio_se=fse,
            )
        )
        self.cloud_p.append(np.full(ri.size, pr))
        self.cloud_f.append(fr)
        self.groups.append(ri)

    def _conclude(self):
        import statsmodels.api as sm

        pr = np.concatenate(self.cloud_p)
        fr = np.concatenate(self.cloud_f)
        g = np.concatenate(self.groups)
        x, y = pr - 1.0, fr - 1.0
        base = fit_proportional(x, y, alpha=self.alpha)
        # the same contacts recur in every state: cluster the errors by contact
        res = sm.OLS(y, x[:, None]).fit()
        if np.unique(g).size >= 2:
            rob = res.get_robustcov_results("cluster", groups=g, use_t=True)
            se = float(rob.bse[0])
            dof = np.unique(g).size - 1
        else:
            se, dof = base.se, base.n - 1
        t = float(stats.t.ppf(1 - self.alpha / 2, dof))
        ci = (base.slope - t * se, base.slope + t * se)
        pv = (
            float(2 * stats.t.sf(abs(base.slope - 1.0) / se, dof))
            if se > 0
            else (1.0 if base.slope == 1.0 else 0.0)
        )
        fit = SlopeFit(
            **{
                **{f.name: getattr(base, f.name) for f in fields(base)},
                "se": se,
                "ci": ci,
                "p_value": pv,
                "method": "OLS of f/f0 - 1 on p/p0 - 1 through the origin, "
                "contact-clustered t interval (classical and "
                "with-intercept columns unclustered)",
                "verdict": _verdict(ci, base.slope, 1.0, self.alpha).replace(
                    "HC3 CI", "clustered CI"
                ),
            }
        )
        order = sorted(self.series)
        tp = np.array([self.series[k][0] for k in order])
        always = np.flatnonzero(self.always & (self.f0 > 0))
        if always.size:
            srt = always[np.argsort(self.f0[always], kind="stable")]
            k = min(self.n_track, srt.size)
            pick = srt[np.unique(((np.arange(k) + 0.5) / k * srt.size).astype(int))]
        else:
            pick = np.zeros(0, np.int64)
        tf = np.array([[self.series[k][1][c] for k in order] for c in pick]).reshape(
            pick.size, len(order)
        )
        fracs = np.array([s.persisting_fraction_ref for s in self.states])
        return CollapseResult(
            test="Eq. 5 collapse f = f0 p/p0",
            which=self.which,
            ref_index=self.ref_index,
            ref_step=self.ref.step,
            p0=self.p0,
            n_ref_contacts=len(self.ref.contacts),
            states=tuple(self.states),
            fit=fit,
            persisting_fraction_min=float(fracs.min()),
            persisting_fraction_mean=float(fracs.mean()),
            n_always=int(always.size),
            tracked_f0=self.f0[pick],
            tracked_p=tp,
            tracked_f=tf,
            prediction=1.0,
            verdict=fit.verdict,
            p_ratio=pr,
            f_ratio=fr,
            # the force-weighted Eq. 5 slope: f on f0 p/p0, clustered by contact
            weighted=fit_collapse_weighted(
                self.f0[g], fr * self.f0[g], pr, g, prediction=1.0, alpha=self.alpha
            ),
        )


@renamed_parameter("ref", "ref_frame")
def collapse(
    traj,
    *,
    ref_frame: int = 0,
    start=None,
    stop=None,
    step=None,
    which: str = "total",
    alpha: float = 0.05,
    n_track: int = 5,
) -> CollapseResult:
    """Eq. 5 of the paper, ``f(p) = f0 p / p0``, over a sequence of states.

    Every selected state is matched against the reference state ``traj[ref_frame]``
    directly (a contact lost and re-formed in between counts as persisting).

    Parameters
    ----------
    traj : sequence of Snapshot
        E.g. ``forcenet.open(path)`` or a list.
    ref_frame : int
        Index of the reference state (p0, f0).
    start, stop, step : int, optional
        Slice of the states compared with the reference (default all).
    which : {"total", "normal"}
    alpha : float
    n_track : int
        Contacts persisting throughout whose f(p) is kept for the inset.

    Returns
    -------
    CollapseResult

    Raises
    ------
    InputError
        If ``traj`` is a single Snapshot, ``ref_frame`` indexes no state, ``which`` or
        ``alpha`` is invalid, or two selected states are not of one packing
        (:func:`forcenet.core.matching.check_same_system`).
    DegenerateDataError
        If the trajectory has fewer than 2 states, no state other than the reference is
        selected, the reference pressure is not > 0, or a state keeps fewer than 2
        reference contacts.

    Examples
    --------
    >>> from forcenet.io.synthetic import make_scaled_trajectory
    >>> traj = make_scaled_trajectory([200.0, 400.0, 600.0, 1000.0], n=100, seed=1)
    >>> r = collapse(traj)
    >>> round(r.fit.slope, 9), [round(s.ratio_median, 9) for s in r.states]
    (1.0, [1.0, 1.0, 1.0])
    """
    which = _check_which(which)
    alpha = _check_alpha(alpha)
    traj = _frames(traj)
    n = len(traj)
    ref = int(ref_frame)
    if not -n <= ref < n:
        raise InputError(f"ref_frame must index one of the {n} states, got {ref}")
    ref %= n
    idx = [k for k in _indices(n, start, stop, step) if k != ref]
    if not idx:
        raise DegenerateDataError("no state other than the reference was selected")
    return _Collapse(which, alpha, int(n_track)).run(traj, [ref] + idx)


# ---------------------------------------------------------------------------------------
# Growth along a path
@dataclass(frozen=True)
class PathPoint(_Result):
    """Eq. 4 and Eq. 6 between two consecutive states of a path.

    ``eq4`` / ``eq6`` are None where the test is degenerate for that pair (``note``
    says why). ``sliding_share``: share of the persisting contacts that are sliding
    in either state; ``change_share``: ``(lost + new) / (n_ref + n_cur)``.

    Attributes
    ----------
    index_ref, index_cur : int
        Frame indices of the two states.
    step_ref, step_cur : int
        Their simulation steps.
    p_ref, p_cur : float, N/m
        Their measured pressures.
    q_over_p_ref, q_over_p_cur : float
        Their deviator ratios ``q / p``, dimensionless.
    principal_angle_deg : float, degree
        Angle of the second principal axis of the Eq. 6 frame from the x axis, folded
        into (-45, 135].
    eq4 : SlopeFit or None
        Eq. 4 slope fit (as in :func:`hydrostatic_growth`), None where skipped.
    eq6 : tuple of (str, float, SlopeFit or None)
        Per principal direction: label, stress change ``d sigma_i`` (N/m) and fit.
    sliding_share : float
        Share of the persisting contacts sliding in either state.
    sliding_share_all : float
        Share of the later state's contacts that are sliding.
    change_share : float
        ``(lost + new) / (n_ref + n_cur)``.
    persisting_fraction_ref : float
        Share of the earlier state's contacts that persist.
    n_lost, n_new : int
        Contacts lost and new between the two states.
    note : str
        Why a test was skipped ("" if none was).
    """

    index_ref: int
    index_cur: int
    step_ref: int
    step_cur: int
    p_ref: float
    p_cur: float
    q_over_p_ref: float
    q_over_p_cur: float
    principal_angle_deg: float
    eq4: SlopeFit | None
    eq6: tuple[tuple[str, float, SlopeFit | None], ...]
    sliding_share: float
    sliding_share_all: float
    change_share: float
    persisting_fraction_ref: float
    n_lost: int
    n_new: int
    note: str

    @property
    def p_mid(self) -> float:
        """Mean pressure of the two states, N/m."""
        return 0.5 * (self.p_ref + self.p_cur)

    @property
    def q_over_p_mid(self) -> float:
        """Mean deviator ratio ``q / p`` of the two states, dimensionless."""
        return 0.5 * (self.q_over_p_ref + self.q_over_p_cur)


@dataclass(frozen=True)
class GrowthPathResult(_Result):
    """The Eq. 4 / Eq. 6 slopes along a trajectory (consecutive pairs of states).

    ``kind`` is ``"hydrostatic"`` when the path changes p more than q (median over
    pairs of ``|dp|`` vs ``|dq|``), else ``"deviatoric"``; it only chooses what the
    profile plot shows first.

    Attributes
    ----------
    test : str
        Name of the test.
    which : {"total", "normal"}
        Force magnitude of the Eq. 4 test.
    kind : {"hydrostatic", "deviatoric"}
        The kind of path (see above).
    points : tuple of PathPoint
        One per consecutive pair of states.
    n_consistent_eq4, n_tested_eq4 : int
        Eq. 4 fits consistent with slope 1, and Eq. 4 fits made.
    n_consistent_eq6, n_tested_eq6 : int
        The same for the Eq. 6 direction fits.
    alpha : float
        Significance level of the intervals.
    verdict : str
        One sentence with the counts.
    """

    test: str
    which: str
    kind: str
    points: tuple[PathPoint, ...]
    n_consistent_eq4: int
    n_tested_eq4: int
    n_consistent_eq6: int
    n_tested_eq6: int
    alpha: float
    verdict: str

    def summary(self) -> str:
        """Per-pair table of p, q/p, Eq. 4 and Eq. 6 slopes, sliding and change shares.

        Returns
        -------
        str
            Several lines of text ending with the verdict.
        """
        lines = [
            f"{self.test}: {len(self.points)} consecutive pairs, {self.kind} path, "
            f"{self.which} force",
            "       p (N/m)   q/p    Eq.4 slope [HC3 CI]        Eq.6 slopes "
            "            sliding  changes",
        ]
        for pt in self.points:
            e4 = f"{pt.eq4.slope:6.3f} {_ci_text(pt.eq4.ci, 3):16s}" if pt.eq4 else f"{'-':24s}"
            e6 = " ".join(f"{lab}:{ft.slope:.3f}" if ft else f"{lab}:-" for lab, _, ft in pt.eq6)
            lines.append(
                f"  {pt.p_mid:11.5g} {pt.q_over_p_mid:6.3f}   {e4}  {e6:22s} "
                f"{100 * pt.sliding_share:5.1f}%  {100 * pt.change_share:5.1f}%"
            )
        lines.append(f"  verdict: {self.verdict}")
        return "\n".join(lines)


def _shear(s: Snapshot) -> float:
    """Deviator magnitude ``q = (sigma_1 - sigma_2) / 2`` of the measured stress, N/m."""
    w = np.linalg.eigvalsh(0.5 * (s.stress + s.stress.T))
    return 0.5 * float(w[1] - w[0])


class _Path(_TrajectoryAnalysis):
    def __init__(self, which, alpha, min_rel, frame):
        self.which, self.alpha, self.min_rel, self.frame = which, alpha, min_rel, frame

    def _prepare(self, index, s):
        self.prev, self.prev_index, self.points = s, index, []

    def _per_frame(self, index, s):
        a, b = self.prev, s
        m = match_contacts(a, b)
        notes = []
        eq4 = None
        p0 = a.pressure
        if m.n_persisting < 3:
            notes.append(f"{m.n_persisting} persisting contacts")
        elif not p0 > 0 or abs(b.pressure - p0) <= self.min_rel * abs(p0):
            notes.append("Eq. 4: dp ~ 0")
        elif abs(b.pressure - p0) < abs(_shear(b) - _shear(a)):
            # Eq. 4 is the hydrostatic claim; for a mainly deviatoric increment dp is
            # servo noise and Eq. 6 is the test (same rule as the CLI's --test auto)
            notes.append("Eq. 4: increment mainly deviatoric (|dp| < |dq|)")
        else:
            try:
                eq4 = hydrostatic_growth(a, b, which=self.which, alpha=self.alpha, match=m).fit
            except DegenerateDataError as exc:
                notes.append(f"Eq. 4: {exc}")
        s0 = 0.5 * (a.stress + a.stress.T)
        ds = 0.5 * (b.stress + b.stress.T) - s0
        e, _ = _frame_for(self.frame, s0, ds)
        eq6 = []
        for k in range(2):
            v = e[:, k]
            lab, _ang = _angle_label(v, k)
            sig, dsig = float(v @ s0 @ v), float(v @ ds @ v)
            ft = None
            if m.n_persisting >= 3 and sig > 0 and abs(dsig) > self.min_rel * sig:
                f = np.abs(a.contacts.components(e)[m.ref_index, k])
                g = np.abs(b.contacts.components(e)[m.cur_index, k])
                try:
                    ft = fit_proportional(
                        f * dsig / sig, g - f, alpha=self.alpha, pairs=_pairs(a, m.ref_index)
                    )
                except DegenerateDataError as exc:
                    notes.append(f"Eq. 6 {lab}: {exc}")
            else:
                notes.append(f"Eq. 6 {lab}: d sigma ~ 0")
            eq6.append((lab, dsig, ft))
        sl_a, sl_b = a.contacts.sliding, b.contacts.sliding
        if m.n_persisting:
            slide = float(np.mean(sl_a[m.ref_index] | sl_b[m.cur_index]))
        else:
            slide = 0.0
        slide_all = float(sl_b.mean()) if len(b.contacts) else 0.0
        _, ang = _angle_label(e[:, 1], 1)
        self.points.append(
            PathPoint(
                index_ref=self.prev_index,
                index_cur=index,
                step_ref=a.step,
                step_cur=b.step,
                p_ref=p0,
                p_cur=b.pressure,
                q_over_p_ref=a.deviator_ratio,
                q_over_p_cur=b.deviator_ratio,
                principal_angle_deg=ang,
                eq4=eq4,
                eq6=tuple(eq6),
                sliding_share=slide,
                sliding_share_all=slide_all,
                change_share=m.change_share,
                persisting_fraction_ref=m.persisting_fraction_ref,
                n_lost=int(m.lost.size),
                n_new=int(m.new.size),
                note="; ".join(notes),
            )
        )
        self.prev, self.prev_index = b, index

    def _conclude(self):
        pts = tuple(self.points)
        dps = [abs(p.p_cur - p.p_ref) for p in pts]
        dqs = [abs(p.q_over_p_cur * p.p_cur - p.q_over_p_ref * p.p_ref) for p in pts]
        kind = "hydrostatic" if np.median(dps) >= np.median(dqs) else "deviatoric"
        t4 = [p.eq4 for p in pts if p.eq4 is not None]
        t6 = [ft for p in pts for _, _, ft in p.eq6 if ft is not None]
        c4 = sum(f.consistent for f in t4)
        c6 = sum(f.consistent for f in t6)
        pc = _pct(self.alpha)
        verdict = (
            f"Eq. 4 consistent with slope 1 at {pc} for {c4} of {len(t4)} pairs; "
            f"Eq. 6 for {c6} of {len(t6)} direction fits (expected share if the rule "
            f"holds everywhere: about {pc})"
        )
        return GrowthPathResult(
            test="growth along a path",
            which=self.which,
            kind=kind,
            points=pts,
            n_consistent_eq4=c4,
            n_tested_eq4=len(t4),
            n_consistent_eq6=c6,
            n_tested_eq6=len(t6),
            alpha=self.alpha,
            verdict=verdict,
        )


def growth_path(
    traj,
    *,
    start=None,
    stop=None,
    step=None,
    which: str = "total",
    alpha: float = 0.05,
    min_rel: float = 1e-6,
    frame="mean",
) -> GrowthPathResult:
    """Eq. 4 and Eq. 6 slopes for every consecutive pair of states along a trajectory.

    Parameters
    ----------
    traj : sequence of Snapshot
    start, stop, step : int, optional
        Slice of the states used (consecutive pairs of the slice).
    which : {"total", "normal"}
        Force magnitude of the Eq. 4 test.
    alpha : float
    min_rel : float
        A test is skipped for a pair (left None, with a note) when its stress change
        ``|dp| / p`` (Eq. 4) or ``|d sigma_i| / sigma_i`` (Eq. 6) is at most this.
        Eq. 4 is also skipped where the increment is mainly deviatoric,
        ``|dp| < |dq|`` with ``q = (sigma_1 - sigma_2) / 2``.
    frame : str or (2, 2) array_like
        Principal frame of each pair's Eq. 6 test, as in :func:`deviatoric_growth`.

    Returns
    -------
    GrowthPathResult

    Examples
    --------
    >>> from forcenet.io.synthetic import make_scaled_trajectory
    >>> traj = make_scaled_trajectory([200.0, 220.0, 250.0], n=100, seed=1)
    >>> r = growth_path(traj)
    >>> [round(p.eq4.slope, 9) for p in r.points], r.kind
    ([1.0, 1.0], 'hydrostatic')
    """
    which = _check_which(which)
    alpha = _check_alpha(alpha)
    traj = _frames(traj)
    idx = _indices(len(traj), start, stop, step)
    return _Path(which, alpha, float(min_rel), frame).run(traj, idx)
