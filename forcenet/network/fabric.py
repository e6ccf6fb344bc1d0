"""Stress-force-fabric: the anisotropies of contact normals, forces and branch lengths.

Rothenburg and Bathurst (Geotechnique 39, 601 (1989)) describe a 2D packing by four
second-order Fourier series over the contact angle ``theta``:

- contact normals, ``E(theta) = (1 + a_c cos 2(theta - theta_c)) / (2 pi)``;
- mean normal force, ``fn(theta) = f0 (1 + a_n cos 2(theta - theta_n))``;
- mean tangential force, ``ft(theta) = -f0 a_t sin 2(theta - theta_t)``;
- mean branch length, ``l(theta) = l0 (1 + a_l cos 2(theta - theta_l))``.

Inserted in the Love-Weber stress ``sigma = (1/A) sum l (fn n + ft t) (x) n`` they give,
to first order in the anisotropies and for coaxial directions, the stress-force-fabric
relation ``q/p = (a_c + a_n + a_t)/2`` (plus ``a_l/2`` where branch lengths are
anisotropic), ``q/p = (sigma_1 - sigma_2)/(sigma_1 + sigma_2)``.

The anisotropies are estimated in tensor form (Ouadfel and Rothenburg, Comput. Geotech.
28, 2001), which is exact for second-order series: the fabric ``phi = <n n>`` gives
``a_c = 4 dev(phi)``; the force and length tensors are contact sums weighted by
``1 / (1 + a_c : n n)`` (dividing out the density of normals), e.g. ``F_n = <fn n n /
(1 + a_c : n n)>``, ``f0 = tr F_n``, ``a_n = 4 dev(F_n) / f0``. Each anisotropy is a
symmetric traceless 2x2 tensor ``a R(theta_a)`` with ``R(t) = [[cos 2t, sin 2t], [sin 2t,
-cos 2t]]``: its magnitude and direction, and its projection ``a cos 2(theta_a -
theta_sigma)`` on the major principal direction of the stress, are reported. The
relation is checked with the sum of the tensors, ``|a_c + a_n + a_t| / 2``, so that
non-coaxial directions count as they do in the stress.

Intervals come from a spatial block bootstrap (contacts grouped by the cell of their
midpoint on a ``blocks x blocks`` grid of the periodic box, blocks resampled): contact
forces are correlated over a few particle diameters, so contacts are not independent
draws. Intervals are given for the components along the stress axis and for the
relation (linear statistics, percentile intervals); a magnitude has none, as resampling
noise biases it upward, most where it is small. Per-packing intervals are
conditional on the packing. Where ``q/p`` is below 0.01 (a hydrostatic state) the
relation has nothing to predict: ``tested`` is False and the relative error is not
meaningful.

:func:`partial_stresses` splits the stress between the weak (``fn <= <fn>``) and strong
contacts (Radjai, Wolf, Jean and Moreau, Phys. Rev. Lett. 80, 61 (1998)): the weak
network carries pressure but almost no deviatoric stress.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from forcenet._results import Result
from forcenet.core.snapshot import Snapshot
from forcenet.errors import DegenerateDataError, InputError
from forcenet.network.rigidity import sliding_contacts

__all__ = [
    "Anisotropy",
    "Fabric",
    "PartialStresses",
    "fabric_anisotropy",
    "partial_stresses",
    "rose",
]

_NAMES = ("contact", "normal_force", "tangential_force", "branch_length")


def _rot(angle_rad: float) -> np.ndarray:
    c, s = math.cos(2 * angle_rad), math.sin(2 * angle_rad)
    return np.array([[c, s], [s, -c]])


def _magnitude_angle(a: np.ndarray) -> tuple[float, float]:
    """Magnitude and direction (rad, in (-pi/2, pi/2]) of a symmetric traceless tensor."""
    c, s = 0.5 * (a[0, 0] - a[1, 1]), 0.5 * (a[0, 1] + a[1, 0])
    return math.hypot(c, s), 0.5 * math.atan2(s, c)


def _tensors(n, t, fn, ft, length, w):
    """(a_c, a_n, a_t, a_l) tensors, f0 and l0 of contacts weighted by ``w``."""
    W = w.sum()
    nn = n[:, :, None] * n[:, None, :]
    phi = np.einsum("c,cij->ij", w, nn) / W
    ac = 4.0 * (phi - 0.5 * np.trace(phi) * np.eye(2))
    g = w / (1.0 + np.einsum("ij,cij->c", ac, nn))  # divide out the density of normals
    Fn = np.einsum("c,cij->ij", g * fn, nn) / W
    f0 = float(np.trace(Fn))
    tn = t[:, :, None] * n[:, None, :]
    Ft = np.einsum("c,cij->ij", g * ft, tn) / W
    L = np.einsum("c,cij->ij", g * length, nn) / W
    l0 = float(np.trace(L))
    an = 4.0 * (Fn - 0.5 * f0 * np.eye(2)) / f0
    at = 2.0 * (Ft + Ft.T) / f0
    at -= 0.5 * np.trace(at) * np.eye(2)
    al = 4.0 * (L - 0.5 * l0 * np.eye(2)) / l0
    return (ac, an, at, al), f0, l0


def _deviator_ratio(sig: np.ndarray) -> tuple[float, float]:
    """q/p and the major principal direction (rad) of a 2x2 stress."""
    s = 0.5 * (sig + sig.T)
    p = 0.5 * (s[0, 0] + s[1, 1])
    q, ang = _magnitude_angle(s - p * np.eye(2))
    return q / p, ang


@dataclass(frozen=True)
class Anisotropy(Result):
    """One Rothenburg-Bathurst anisotropy of a packing.

    Attributes
    ----------
    name : {"contact", "normal_force", "tangential_force", "branch_length"}
    magnitude : float
        ``a`` (dimensionless).
    angle_deg : float
        Direction ``theta_a`` from the x axis, degree in (-90, 90].
    projected : float
        ``a cos 2(theta_a - theta_sigma)``: the part along the stress's major axis.
    projected_ci : (float, float)
        Its interval.
    """

    name: str
    magnitude: float
    angle_deg: float
    projected: float
    projected_ci: tuple[float, float]

    def to_dict(self) -> dict:
        """The anisotropy as a JSON-ready dict.

        Returns
        -------
        dict
            Plain Python types only.
        """
        return {
            "name": self.name,
            "magnitude": self.magnitude,
            "angle_deg": self.angle_deg,
            "projected": self.projected,
            "projected_ci": list(self.projected_ci),
        }


@dataclass(frozen=True)
class Fabric(Result):
    """Anisotropies of one state and the stress-force-fabric check.

    Attributes
    ----------
    contact, normal_force, tangential_force, branch_length : Anisotropy
        ``a_c``, ``a_n``, ``a_t``, ``a_l``.
    q_over_p : float
        Measured ``(sigma_1 - sigma_2)/(sigma_1 + sigma_2)`` of the contacts analysed
        (Love-Weber).
    q_over_p_predicted : float
        ``(a_c + a_n + a_t) / 2`` along the stress axis (the projected components).
    q_over_p_predicted_ci : (float, float)
    relative_error : float
        ``predicted / measured - 1``; meaningful only where ``tested``.
    tested : bool
        ``q_over_p >= 0.01``: the state is deviatoric enough for the relation.
    relative_error_ci : (float, float)
    q_over_p_with_branch : float
        The same with ``a_l``.
    q_over_p_misaligned : float
        Half the part of ``a_c + a_n + a_t`` at 45 degrees to the stress axis, which the
        stress has none of (0 if the anisotropies are coaxial with the stress).
    stress_angle_deg : float
        Major principal direction of the stress, degree in (-90, 90].
    f0 : float, N
        Mean normal force over the angle (``tr F_n``).
    n_contacts : int
        Force-bearing contacts analysed.
    blocks, n_boot : int
        Bootstrap grid (``blocks x blocks`` cells) and replicates.
    alpha : float
        Significance level of the intervals.
    """

    contact: Anisotropy
    normal_force: Anisotropy
    tangential_force: Anisotropy
    branch_length: Anisotropy
    q_over_p: float
    q_over_p_predicted: float
    q_over_p_predicted_ci: tuple[float, float]
    relative_error: float
    relative_error_ci: tuple[float, float]
    tested: bool
    q_over_p_with_branch: float
    q_over_p_misaligned: float
    stress_angle_deg: float
    f0: float
    n_contacts: int
    blocks: int
    n_boot: int
    alpha: float

    def summary(self) -> str:
        """A short text summary: the anisotropies and the check.

        Returns
        -------
        str
            Human-readable text, a few lines.
        """
        pc = f"{100 * (1 - self.alpha):g}%"
        rows = [
            f"  a_{k[0]} = {a.magnitude:.4f} at "
            f"{a.angle_deg:.1f} deg; along the stress axis {a.projected:+.4f} "
            f"[{a.projected_ci[0]:+.4f}, {a.projected_ci[1]:+.4f}]"
            for k, a in zip(("c", "n", "t", "l"), self._all())
        ]
        head = (
            f"stress-force-fabric ({self.n_contacts} contacts, {pc} block-bootstrap CIs, "
            f"stress axis at {self.stress_angle_deg:.1f} deg):"
        )
        pred = (
            f"  q/p measured {self.q_over_p:.4f}; (a_c + a_n + a_t)/2 = "
            f"{self.q_over_p_predicted:.4f} [{self.q_over_p_predicted_ci[0]:.4f}, "
            f"{self.q_over_p_predicted_ci[1]:.4f}]; with a_l {self.q_over_p_with_branch:.4f}"
        )
        if self.tested:
            pred += (
                f"; relative error {100 * self.relative_error:+.1f}% "
                f"[{100 * self.relative_error_ci[0]:+.1f}, "
                f"{100 * self.relative_error_ci[1]:+.1f}]"
            )
        else:
            pred += "; q/p < 0.01: nothing for the relation to predict"
        return "\n".join([head, *rows, pred])

    def _all(self):
        return (self.contact, self.normal_force, self.tangential_force, self.branch_length)

    def to_dict(self) -> dict:
        """The result as a JSON-ready dict.

        Returns
        -------
        dict
            Plain Python types only.
        """
        out = {a.name: a.to_dict() for a in self._all()}
        for k in (  # non-finite numbers (a zero q/p) as None
            "q_over_p",
            "q_over_p_predicted",
            "relative_error",
            "tested",
            "q_over_p_with_branch",
            "q_over_p_misaligned",
            "stress_angle_deg",
            "f0",
            "n_contacts",
            "blocks",
            "n_boot",
            "alpha",
        ):
            v = getattr(self, k)
            out[k] = None if isinstance(v, float) and not math.isfinite(v) else v
        out["q_over_p_predicted_ci"] = list(self.q_over_p_predicted_ci)
        out["relative_error_ci"] = list(self.relative_error_ci)
        return out


def _contact_arrays(snapshot: Snapshot):
    if not isinstance(snapshot, Snapshot):
        raise InputError(f"expected a Snapshot, got {type(snapshot).__name__}")
    c = snapshot.contacts
    keep = c.fn > 0
    if np.count_nonzero(keep) < 10:
        raise DegenerateDataError(
            f"only {int(np.count_nonzero(keep))} force-bearing contact(s); expected >= 10"
        )
    n = np.asarray(c.normal)[keep]
    t = np.stack([-n[:, 1], n[:, 0]], axis=1)
    br = np.asarray(c.branch)[keep]
    length = np.sqrt(np.sum(br * br, axis=1))
    return keep, n, t, np.asarray(c.fn)[keep], np.asarray(c.ft)[keep], length, br


def _block_of(snapshot: Snapshot, keep, br, blocks: int) -> np.ndarray:
    pos = np.asarray(snapshot.positions)[np.asarray(snapshot.contacts.i)[keep]]
    frac = snapshot.box.fractional(pos + 0.5 * br) % 1.0
    cell = np.minimum((frac * blocks).astype(np.int64), blocks - 1)
    return cell[:, 0] * blocks + cell[:, 1]


def _check_int(value, name: str, lo: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < lo:
        raise InputError(f"{name} must be an integer >= {lo}, got {value!r}")
    return int(value)


def fabric_anisotropy(
    snapshot: Snapshot, *, alpha: float = 0.05, n_boot: int = 400, blocks: int = 8, rng=0
) -> Fabric:
    """Rothenburg-Bathurst anisotropies of one state, with the stress-force-fabric check.

    Parameters
    ----------
    snapshot : Snapshot
        One state; its force-bearing contacts (``fn > 0``) are analysed.
    alpha : float
        Significance level of the intervals (confidence ``1 - alpha``).
    n_boot : int
        Block-bootstrap replicates (>= 50).
    blocks : int
        The periodic box is cut into ``blocks x blocks`` cells (>= 2); contacts are
        resampled cell by cell.
    rng : int, Generator or None
        Seed of the bootstrap.

    Returns
    -------
    Fabric

    Raises
    ------
    InputError
        ``snapshot`` is not a Snapshot, or ``alpha``, ``n_boot`` or ``blocks`` is out of
        range.
    DegenerateDataError
        Fewer than 10 force-bearing contacts, or a zero measured pressure.

    Examples
    --------
    >>> from forcenet.io.synthetic import make_packing
    >>> fab = fabric_anisotropy(make_packing(300, seed=1), n_boot=50)
    >>> bool(abs(fab.relative_error) < 0.5)
    True
    """
    from forcenet._deprecate import check_alpha

    alpha = check_alpha(alpha)
    n_boot = _check_int(n_boot, "n_boot", 50)
    blocks = _check_int(blocks, "blocks", 2)
    keep, n, t, fn, ft, length, br = _contact_arrays(snapshot)
    f_vec = fn[:, None] * n + ft[:, None] * t
    sig = np.einsum("ci,cj->ij", f_vec, br) / snapshot.box.area
    if not 0.5 * (sig[0, 0] + sig[1, 1]) > 0:
        raise DegenerateDataError("the contacts carry no pressure (p <= 0)")
    qp, th_sig = _deviator_ratio(sig)
    rot_sig = _rot(th_sig)

    def stats_of(w):
        tens, f0, _ = _tensors(n, t, fn, ft, length, w)
        mags = [_magnitude_angle(a) for a in tens]
        proj = [0.5 * float(np.sum(a * rot_sig)) for a in tens]  # a cos 2(theta_a - th_sig)
        pred = 0.5 * (proj[0] + proj[1] + proj[2])
        with_l = pred + 0.5 * proj[3]
        mis = 0.25 * float(np.sum((tens[0] + tens[1] + tens[2]) * rot_45))
        return mags, proj, pred, with_l, mis, f0

    rot_45 = _rot(th_sig + math.pi / 4)
    mags, proj, pred, with_l, mis, f0 = stats_of(np.ones(fn.size))
    block = _block_of(snapshot, keep, br, blocks)
    uniq, inv = np.unique(block, return_inverse=True)
    gen = np.random.default_rng(rng)
    boot = np.empty((n_boot, 2 * len(_NAMES) + 2))
    for b in range(n_boot):
        counts = np.bincount(gen.integers(0, uniq.size, uniq.size), minlength=uniq.size)
        w = counts[inv].astype(np.float64)
        m_b, p_b, pred_b, _, _, _ = stats_of(w)
        sig_b = np.einsum("c,ci,cj->ij", w, f_vec, br) / snapshot.box.area
        boot[b] = [m for m, _ in m_b] + p_b + [pred_b, pred_b / _deviator_ratio(sig_b)[0] - 1]
    lo, hi = np.quantile(boot, [alpha / 2, 1 - alpha / 2], axis=0)

    def ci(k):
        return (float(lo[k]), float(hi[k]))

    k = len(_NAMES)
    an = [
        Anisotropy(name, mags[i][0], math.degrees(mags[i][1]), proj[i], ci(k + i))
        for i, name in enumerate(_NAMES)
    ]
    return Fabric(
        *an,
        q_over_p=qp,
        q_over_p_predicted=pred,
        q_over_p_predicted_ci=ci(2 * k),
        relative_error=pred / qp - 1 if qp > 0 else math.nan,
        relative_error_ci=ci(2 * k + 1),
        tested=bool(qp >= 0.01),
        q_over_p_with_branch=with_l,
        q_over_p_misaligned=mis,
        stress_angle_deg=math.degrees(th_sig),
        f0=f0,
        n_contacts=int(fn.size),
        blocks=blocks,
        n_boot=n_boot,
        alpha=alpha,
    )


@dataclass(frozen=True)
class PartialStresses(Result):
    """The stress carried by the weak and the strong contacts (Radjai et al. 1998).

    Attributes
    ----------
    weak, strong : (2, 2) ndarray of float64, N/m
        Love-Weber stress of the contacts with ``fn <= <fn>`` and ``fn > <fn>``.
    pressure_share_weak : float
        ``p_weak / p``.
    deviator_share_weak : float
        Share of the deviatoric stress ``(sigma_1 - sigma_2)/2`` carried by the weak
        contacts, along the total stress's principal axes (about 0 in Radjai's packings).
    contact_share_weak : float
        Share of the force-bearing contacts that are weak.
    sliding_share_weak, sliding_share_strong : float
        Share of each subnetwork at the Coulomb limit.
    """

    weak: np.ndarray
    strong: np.ndarray
    pressure_share_weak: float
    deviator_share_weak: float
    contact_share_weak: float
    sliding_share_weak: float
    sliding_share_strong: float

    def summary(self) -> str:
        """A one-line text summary.

        Returns
        -------
        str
            Human-readable text.
        """
        return (
            f"weak contacts (fn <= <fn>, {100 * self.contact_share_weak:.1f}% of them) carry "
            f"{100 * self.pressure_share_weak:.1f}% of p and "
            f"{100 * self.deviator_share_weak:.1f}% of q; sliding: weak "
            f"{100 * self.sliding_share_weak:.2f}%, strong {100 * self.sliding_share_strong:.2f}%"
        )

    def to_dict(self) -> dict:
        """The result as a JSON-ready dict.

        Returns
        -------
        dict
            Plain Python types only.
        """

        def num(v):
            return v if math.isfinite(v) else None

        return {
            "weak": self.weak.tolist(),
            "strong": self.strong.tolist(),
            "pressure_share_weak": num(self.pressure_share_weak),
            "deviator_share_weak": num(self.deviator_share_weak),
            "contact_share_weak": num(self.contact_share_weak),
            "sliding_share_weak": num(self.sliding_share_weak),
            "sliding_share_strong": num(self.sliding_share_strong),
        }


def partial_stresses(snapshot: Snapshot, *, mu: float | None = None) -> PartialStresses:
    """Split the stress between the weak and the strong force network.

    Parameters
    ----------
    snapshot : Snapshot
        One state.
    mu : float, optional
        Friction coefficient of the sliding test; default the snapshot's
        ``metadata["params"]["mu"]`` (see :func:`forcenet.network.sliding_contacts`).

    Returns
    -------
    PartialStresses

    Raises
    ------
    InputError
        ``snapshot`` is not a Snapshot.
    DegenerateDataError
        Fewer than 10 force-bearing contacts, or a zero deviatoric stress.
    """
    keep, n, t, fn, ft, _, br = _contact_arrays(snapshot)
    f_vec = fn[:, None] * n + ft[:, None] * t
    weak = fn <= fn.mean()
    area = snapshot.box.area
    s_w = np.einsum("ci,cj->ij", f_vec[weak], br[weak]) / area
    s_s = np.einsum("ci,cj->ij", f_vec[~weak], br[~weak]) / area
    total = s_w + s_s
    p = 0.5 * np.trace(total)
    q, ang = _magnitude_angle(0.5 * (total + total.T) - p * np.eye(2))
    if not q > 0:
        raise DegenerateDataError("the stress has no deviatoric part: q = 0")
    rot = _rot(ang)
    q_w = 0.5 * float(np.sum(0.5 * (s_w + s_w.T) * rot))
    slide = np.asarray(sliding_contacts(snapshot, mu=mu))[keep]
    return PartialStresses(
        weak=s_w,
        strong=s_s,
        pressure_share_weak=float(0.5 * np.trace(s_w) / p),
        deviator_share_weak=q_w / q,
        contact_share_weak=float(weak.mean()),
        sliding_share_weak=float(slide[weak].mean()) if weak.any() else math.nan,
        sliding_share_strong=float(slide[~weak].mean()) if (~weak).any() else math.nan,
    )


def rose(snapshot: Snapshot, n_bins: int = 18):
    """Histograms over the contact angle in [0, pi) for rose diagrams.

    Parameters
    ----------
    snapshot : Snapshot
        One state; its force-bearing contacts.
    n_bins : int
        Angular bins over [0, pi) (normals are axial: theta and theta + pi coincide).

    Returns
    -------
    dict
        ``edges`` (rad), ``density`` (of normals, integrates to 1 over [0, pi)),
        ``mean_fn``, ``mean_ft`` (N) and ``mean_length`` (m) per bin (NaN where empty).

    Raises
    ------
    InputError
        ``n_bins`` is not an integer >= 4.
    """
    n_bins = _check_int(n_bins, "n_bins", 4)
    _, n, _, fn, ft, length, _ = _contact_arrays(snapshot)
    theta = np.arctan2(n[:, 1], n[:, 0]) % math.pi
    edges = np.linspace(0.0, math.pi, n_bins + 1)
    k = np.minimum(np.searchsorted(edges, theta, "right") - 1, n_bins - 1)
    cnt = np.bincount(k, minlength=n_bins).astype(float)
    with np.errstate(invalid="ignore", divide="ignore"):
        return {
            "edges": edges,
            "density": cnt / (cnt.sum() * (math.pi / n_bins)),
            "mean_fn": np.bincount(k, fn, n_bins) / cnt,
            "mean_ft": np.bincount(k, ft, n_bins) / cnt,
            "mean_length": np.bincount(k, length, n_bins) / cnt,
        }
